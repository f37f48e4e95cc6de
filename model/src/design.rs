//! Rate-loop PI design from the frequency response of the sampled loop.
//!
//! The axis, linearized in sliding (friction reduced to its viscous part sigma_2, no
//! unbalance), has the voltage-to-rate transfer function (eqs 8-9)
//! P(s) = k_t / ((L s + R)(J s + sigma_2) + k_t k_e).
//! The discrete PI of the contract, u_k = K_p e_k + I_k with I_k+1 = I_k + K_i T e_k, is
//! C(z) = K_p + K_i T / (z - 1). Sampling and the zero-order hold add
//! H(jw) = (1 - exp(-jwT)) / (jwT) (the hold's exact response; the sampler's aliases are
//! neglected, which is accurate well below the Nyquist frequency). The loop gain is
//! L(jw) = C(exp(jwT)) H(jw) P(jw).
//!
//! [`design_pi`] places the PI zero a factor [`ZERO_RATIO`] below the wanted crossover
//! (K_i = K_p w_c / ZERO_RATIO) and scales K_p so that |L(j w_c)| = 1. For Table I at
//! 10 Hz and 200 Hz this gives K_p of about 169 V.s/rad and a phase margin near 70 degrees
//! (the hold costs 9 degrees at 10 Hz, the PI zero 11); [`loop_margins`] evaluates any gains.

use crate::params::AxisParams;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// PI gains of one rate loop: u_k = K_p e_k + I_k, I_k+1 = I_k + K_i T e_k.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PiGains {
    /// Proportional gain K_p [V.s/rad].
    pub k_p: f64,
    /// Integral gain K_i [V/rad].
    pub k_i: f64,
}

/// Crossover over PI zero frequency.
pub const ZERO_RATIO: f64 = 5.0;

/// A PI design and the margins of the loop it gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Design {
    pub gains: PiGains,
    /// Gain crossover frequency [Hz].
    pub crossover_hz: f64,
    /// Phase margin at the crossover [deg].
    pub phase_margin_deg: f64,
}

/// P(jw) of the linearized axis.
fn plant_response(a: &AxisParams, w: f64) -> Complex<f64> {
    let s = Complex::new(0.0, w);
    let viscous = if a.friction.enabled { a.friction.sigma_2 } else { 0.0 };
    Complex::new(a.k_t, 0.0) / ((s * a.l + a.r) * (s * a.j + viscous) + a.k_t * a.k_e)
}

/// The loop gain L(jw) for gains `g` and sample period `t` [s].
pub fn loop_gain(a: &AxisParams, g: &PiGains, t: f64, w: f64) -> Complex<f64> {
    let z = Complex::new(0.0, w * t).exp();
    let c = Complex::new(g.k_p, 0.0) + Complex::new(g.k_i * t, 0.0) / (z - 1.0);
    let hold = (Complex::new(1.0, 0.0) - Complex::new(0.0, -w * t).exp()) / Complex::new(0.0, w * t);
    c * hold * plant_response(a, w)
}

/// Crossover frequency [Hz] and phase margin [deg] of the loop with gains `g`: the first
/// frequency below Nyquist where |L| falls through 1, found by bisection on a log grid.
pub fn loop_margins(a: &AxisParams, g: &PiGains, t: f64) -> Option<(f64, f64)> {
    let nyquist = PI / t;
    let mag = |w: f64| loop_gain(a, g, t, w).norm();
    let mut lo = 1e-3;
    if mag(lo) < 1.0 {
        return None;
    }
    let mut hi = lo;
    while mag(hi) >= 1.0 {
        lo = hi;
        hi *= 1.05;
        if hi > nyquist {
            return None;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mag(mid) >= 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let wc = 0.5 * (lo + hi);
    let pm = 180.0 + loop_gain(a, g, t, wc).arg().to_degrees();
    Some((wc / (2.0 * PI), pm))
}

/// PI gains for crossover `crossover_hz` [Hz] at sample period `t_sample` [s].
pub fn design_pi(a: &AxisParams, crossover_hz: f64, t_sample: f64) -> Design {
    let wc = 2.0 * PI * crossover_hz;
    let unit = PiGains { k_p: 1.0, k_i: wc / ZERO_RATIO };
    let k_p = 1.0 / loop_gain(a, &unit, t_sample, wc).norm();
    let gains = PiGains { k_p, k_i: k_p * wc / ZERO_RATIO };
    let pm = 180.0 + loop_gain(a, &gains, t_sample, wc).arg().to_degrees();
    Design { gains, crossover_hz, phase_margin_deg: pm }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControllerParams;
    use crate::params::PlantParams;

    #[test]
    fn default_gains_cross_over_near_10_hz_with_45_degrees_margin() {
        let plant = PlantParams::default();
        let c = ControllerParams::default();
        for (axis, gains) in [(&plant.el, &c.el), (&plant.az, &c.az)] {
            let (fc, pm) = loop_margins(axis, gains, c.t_sample).expect("loop crosses over");
            println!(
                "K_p = {:.1} V.s/rad, K_i = {:.0} V/rad: crossover {fc:.2} Hz, PM {pm:.1} deg",
                gains.k_p, gains.k_i
            );
            assert!((fc - 10.0).abs() < 0.5, "crossover {fc} Hz");
            assert!(pm >= 45.0, "phase margin {pm} deg");
        }
        assert!((c.el.k_p - 169.0).abs() < 2.0, "elevation K_p {}", c.el.k_p);
    }

    #[test]
    fn hold_costs_half_a_sample_of_phase() {
        // |H| ~ 1 and arg H = -wT/2 exactly for the zero-order hold.
        let plant = PlantParams::default();
        let g = PiGains { k_p: 1.0, k_i: 0.0 };
        let w = 2.0 * PI * 10.0;
        let with = loop_gain(&plant.el, &g, 0.005, w);
        let without = plant_response(&plant.el, w);
        assert!(((with / without).arg() + w * 0.005 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn paper_gains_are_stable_too() {
        let plant = PlantParams::default();
        let (fc, pm) = loop_margins(&plant.el, &PiGains { k_p: 130.0, k_i: 1600.0 }, 0.005).unwrap();
        println!("paper gains K_p = 130, K_i = 1600: crossover {fc:.2} Hz, PM {pm:.1} deg");
        assert!(fc > 6.0 && fc < 10.0 && pm > 45.0);
    }
}
