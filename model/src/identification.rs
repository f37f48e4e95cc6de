//! Identification of the static elevation unbalance (Sec. II-D): the least-squares fit of
//! eq 17, u(theta) = A sin(theta) + B cos(theta) + C, to samples taken while the rate loop
//! turns the gimbal at constant rate.

use nalgebra::{Matrix3, Vector3};

/// The fitted coefficients of eq 17 [V] and the residual RMS [V].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnbalanceFit {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub residual_rms: f64,
}

/// Why a fit is refused.
#[derive(Clone, Debug, PartialEq)]
pub enum FitError {
    /// Different numbers of angles and voltages, or fewer than three samples.
    BadInput(String),
    /// The angles cover too little of a turn to separate A from B (and from C).
    PoorCoverage { span_rad: f64, smallest_eigenvalue: f64 },
}

impl std::fmt::Display for FitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadInput(m) => write!(f, "{m}"),
            Self::PoorCoverage { span_rad, smallest_eigenvalue } => write!(
                f,
                "the samples cover {:.0} degrees of elevation, too little to separate A from B \
                 (normalized information {smallest_eigenvalue:.1e} < {MIN_EIGENVALUE:.0e}); \
                 record at least half a turn, better several full turns",
                span_rad.to_degrees()
            ),
        }
    }
}

impl std::error::Error for FitError {}

/// Smallest accepted eigenvalue of the normalized normal matrix (1/n) sum phi phi^T with
/// phi = (sin, cos, 1): 0.5 for full turns, about 0.1 for half a turn, 1e-3 at a quarter.
pub const MIN_EIGENVALUE: f64 = 0.02;

/// Fits eq 17 to samples (`theta` [rad], `u` [V]).
pub fn fit_unbalance(theta: &[f64], u: &[f64]) -> Result<UnbalanceFit, FitError> {
    if theta.len() != u.len() || theta.len() < 3 {
        return Err(FitError::BadInput(format!(
            "need at least 3 pairs of angle and voltage, got {} angles and {} voltages",
            theta.len(),
            u.len()
        )));
    }
    if !theta.iter().chain(u).all(|v| v.is_finite()) {
        return Err(FitError::BadInput("the samples contain a non-finite value".into()));
    }
    let n = theta.len() as f64;
    let mut normal = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for (&th, &v) in theta.iter().zip(u) {
        let phi = Vector3::new(th.sin(), th.cos(), 1.0);
        normal += phi * phi.transpose();
        rhs += phi * v;
    }
    let (lo, hi) = theta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| (a.min(t), b.max(t)));
    let smallest = (normal / n).symmetric_eigenvalues().min();
    if smallest < MIN_EIGENVALUE {
        return Err(FitError::PoorCoverage { span_rad: hi - lo, smallest_eigenvalue: smallest });
    }
    // 3x3 and well conditioned once coverage is checked: the closed-form inverse is exact
    // enough and, unlike nalgebra's Cholesky, clean under Miri's Stacked Borrows.
    let x = normal.try_inverse().expect("invertible once coverage is checked") * rhs;
    let ss: f64 = theta.iter().zip(u).map(|(&th, &v)| (v - x[0] * th.sin() - x[1] * th.cos() - x[2]).powi(2)).sum();
    Ok(UnbalanceFit { a: x[0], b: x[1], c: x[2], residual_rms: (ss / n).sqrt() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(span: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let theta: Vec<f64> = (0..n).map(|k| -1.0 + span * k as f64 / (n - 1) as f64).collect();
        let u = theta.iter().map(|t| 3.4 * t.sin() + 1.7 * t.cos() + 2.5 + 0.01 * (37.0 * t).sin()).collect();
        (theta, u)
    }

    #[test]
    fn recovers_a_sine_over_several_turns() {
        let (theta, u) = samples(4.0 * std::f64::consts::PI, 2000);
        let fit = fit_unbalance(&theta, &u).unwrap();
        assert!((fit.a - 3.4).abs() < 1e-3 && (fit.b - 1.7).abs() < 1e-3 && (fit.c - 2.5).abs() < 1e-3);
        assert!((fit.residual_rms - 0.01 / 2f64.sqrt()).abs() < 1e-3);
    }

    #[test]
    fn refuses_a_short_arc_and_says_why() {
        let (theta, u) = samples(0.5, 200);
        let err = fit_unbalance(&theta, &u).unwrap_err();
        assert!(matches!(err, FitError::PoorCoverage { .. }));
        assert!(err.to_string().contains("too little to separate A from B"), "{err}");
        assert!(fit_unbalance(&theta[..2], &u[..2]).is_err());
        assert!(fit_unbalance(&theta, &u[..10]).is_err());
    }

    #[test]
    fn half_a_turn_is_enough() {
        let (theta, u) = samples(std::f64::consts::PI, 500);
        assert!(fit_unbalance(&theta, &u).is_ok());
    }
}
