//! A stiff integrator for co-simulation steps: the Rosenbrock method ROS4 (Hairer & Wanner,
//! "Solving ODEs II", Sec. IV.7, Table 7.2, the L-stable coefficient set): 4 stages and 3
//! evaluations of f (the fourth stage reuses the third's), order 4 with an embedded order-3
//! error estimate, L-stable.
//!
//! Why this method for the gimbal: the plant has 8 states with two stiff modes, the electrical
//! pole R/L (about 2600 1/s) and the LuGre bristle relaxation |v|/g(v) (about 1e4 1/s at
//! 1 rad/s), so explicit methods need steps of a few tenths of a millisecond. A Rosenbrock
//! method needs no Newton iteration: one Jacobian and one factorization of the 8x8 stage
//! matrix per step ([`OdeSystem::Factor`]: a dense LU, or the plant's sparse elimination in
//! `stage_matrix`), four linear solves and two more right-hand sides, all on the stack
//! (`SMatrix`), so a step allocates nothing and is deterministic bit for bit. The
//! co-simulation grid forces a step boundary, and a voltage jump, at every controller sample
//! (5 ms); the plant carries the armature transient that follows analytically (`armature`),
//! which leaves the integrator one step per sample on the paper's scenario.
//!
//! At that one step per sample the work per step is what counts. Measured on 100 s of the
//! paper's closed loop (`cargo bench -p model`, mode 1, 5 ms output grid), largest rate error
//! against rtol 1e-12 over 10 s (`model/tests/integrator.rs`), both at rtol 1e-6:
//!
//! | method | stages / f evaluations | steps per sample | error [rad/s] | wall [ms] |
//! |---|---|---|---|---|
//! | RODAS (H&W, 6 stages, stiffly accurate) | 6 / 6 | 1.19 | 1.3e-8 | 20.7 |
//! | RODAS3 (Sandu et al., order 3, stiffly accurate) | 4 / 3 | 2.58 with the carrier held (the others 1.00) | 3.7e-7 | |
//! | ROS4 (this) | 4 / 3 | 1.18 | 8.7e-9 | 15.2 |
//!
//! The price of ROS4 against RODAS: it is not stiffly accurate, so on a stiff component driven
//! by a time-varying input it converges at order 2, not 4 (tested below on Prothero-Robinson).
//! On the plant that is the bristle state following its steady value; the open-loop run with
//! inputs jumping every 20 ms (`model/tests/integrator.rs`) shows 1.2e-7 rad/s against its
//! rtol 1e-12 reference, 2.4e-8 with RODAS. Its second stage lies at t + 1.146 h, past the
//! step's end: the inputs are evaluated a little beyond it (held, ramped or smooth, so
//! defined there).
//!
//! Solver family choice, measured before the sparse factorization and the analytic armature
//! transient (both would serve any of these methods), against diffsol 0.19 (nalgebra back
//! end, our analytic Jacobian, our per-state absolute tolerances, landing on each sample with
//! `set_stop_time` and a restart after each voltage jump) on the paper's closed loop over
//! 10 s, error = largest rate difference from RODAS at rtol 1e-12, best wall time on the
//! 2-core development machine:
//!
//! | method | rtol | error [rad/s] | wall [ms] | steps | allocations |
//! |---|---|---|---|---|---|
//! | RODAS (then) | 1e-6 | 3.1e-7 | 10.0 | 9 619 | none |
//! | diffsol esdirk34 | 1e-6 | 1.2e-7 | 25.7 | 15 318 | 2 per Jacobian update |
//! | diffsol bdf | 1e-8 | 4.3e-8 | 74.3 | 76 363 | 2 per Jacobian update |
//! | diffsol tr_bdf2 | 1e-8 | 1.2e-7 | 71.5 | 78 261 | 2 per Jacobian update |
//!
//! At the same accuracy the Rosenbrock method was about 2.5 times faster than the best of them
//! and never allocates. Most of the difference comes from the voltage jump every 5 ms: the
//! multistep method restarts at order 1, the SDIRK methods need their stage derivative reset
//! and reject steps after each jump. The method's order and stability are tested below
//! against analytic solutions.

use nalgebra::{Const, DimMin, SMatrix, SVector, LU};
use serde::{Deserialize, Serialize};

/// A first-order ODE system dy/dt = f(t, y) with an analytic Jacobian.
pub trait OdeSystem<const N: usize> {
    /// How the stage matrix d I - df/dy is factored: [`DenseLu`] for any system, or a
    /// factorization that knows the system's sparsity.
    type Factor: StageFactor<N>;
    /// f(t, y).
    fn rhs(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N>;
    /// (f, df/dy, df/dt) at (t, y), what each step starts with (f comes almost free with the
    /// partials in a system like the plant's).
    fn linearize(&self, t: f64, y: &SVector<f64, N>) -> (SVector<f64, N>, SMatrix<f64, N, N>, SVector<f64, N>);
}

/// A factorization of the stage matrix W = d I - J (d = 1/(gamma h)) that every stage of a
/// step solves with.
pub trait StageFactor<const N: usize>: Sized {
    /// Factors d I - `jac`; `None` when it is singular.
    fn factor(jac: &SMatrix<f64, N, N>, d: f64) -> Option<Self>;
    /// W^-1 b; `None` when W turned out singular.
    fn solve(&self, b: &SVector<f64, N>) -> Option<SVector<f64, N>>;
}

/// LU decomposition with partial pivoting: the factorization for systems without a structure
/// to exploit.
pub struct DenseLu<const N: usize>(LU<f64, Const<N>, Const<N>>)
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>;

impl<const N: usize> StageFactor<N> for DenseLu<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    fn factor(jac: &SMatrix<f64, N, N>, d: f64) -> Option<Self> {
        let lu = (SMatrix::<f64, N, N>::identity() * d - jac).lu();
        lu.is_invertible().then_some(Self(lu))
    }

    fn solve(&self, b: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        self.0.solve(b)
    }
}

/// Error control: a step is accepted when the embedded error e satisfies
/// sqrt(mean((e_i / (atol_i + rtol max(|y_i|, |y_new_i|)))^2)) <= 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance<const N: usize> {
    pub rtol: f64,
    pub atol: SVector<f64, N>,
}

/// Why an integration stopped short of its end time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SolverError {
    /// The step size fell below the resolution of the time axis.
    StepTooSmall { t: f64, h: f64 },
    /// More steps than [`Rosenbrock::max_steps`] within one call.
    TooManySteps { t: f64, steps: u32 },
    /// The Newton matrix was singular or the state became non-finite and could not be
    /// recovered by smaller steps.
    NonFinite { t: f64 },
}

impl std::fmt::Display for SolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::StepTooSmall { t, h } => write!(f, "integrator step size {h:e} s too small at t = {t} s"),
            Self::TooManySteps { t, steps } => {
                write!(f, "the integrator reached its work bound ({steps} steps) at t = {t} s")
            }
            Self::NonFinite { t } => write!(f, "state became non-finite at t = {t} s"),
        }
    }
}

/// Step counters, for benchmarks and diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    pub accepted: u64,
    pub rejected: u64,
}

/// The ROS4 integrator with its step-size memory: the proposed next step carries over between calls, so a
/// sequence of co-simulation steps costs the same as one long integration with landings.
///
/// A call that starts at a discontinuity of the inputs (a new held voltage, say) begins instead
/// with the first step that worked after the previous discontinuity, grown or shrunk by the
/// error it had: the step that suits the start of a sample is not the one that ended the
/// previous sample, and guessing from the latter costs rejected steps (on 100 s of the paper's
/// scenario with a continuous chirp 420 instead of 210).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rosenbrock {
    /// Proposed size of the next step [s]; 0 means "choose one".
    pub h_next: f64,
    /// First step after a discontinuity [s]; 0 means "not known yet".
    pub h_restart: f64,
    /// Upper bound on the step size [s].
    pub h_max: f64,
    /// Bound on the work of one [`Rosenbrock::integrate`] call (accepted plus rejected steps).
    pub max_steps: u32,
    pub stats: Stats,
}

impl Default for Rosenbrock {
    fn default() -> Self {
        Self { h_next: 0.0, h_restart: 0.0, h_max: f64::INFINITY, max_steps: 100_000, stats: Stats::default() }
    }
}

// Coefficients of ROS4 (Hairer & Wanner, Table IV.7.2, the L-stable set, as in ROS4.f METH = 4
// and KPP's Ros4), in the form where the stage unknowns k_i are increments of y:
// W k_i = f(t + C_i h, y + sum_j A_ij k_j) + sum_j (C_ij / h) k_j + h D_i f_t; the fourth stage
// evaluates f where the third does.
const GAMMA: f64 = 0.572_82;
const C2: f64 = 1.145_64;
const C3: f64 = 0.655_216_863_815_59;
const A21: f64 = 2.0;
const A31: f64 = 1.867_943_637_803_922;
const A32: f64 = 0.234_444_971_139_915_6;
const C21: f64 = -7.137_615_036_412_31;
const C31: f64 = 2.580_708_087_951_457;
const C32: f64 = 0.651_595_007_644_797_5;
const C41: f64 = -2.137_148_994_382_534;
const C42: f64 = -0.321_466_969_123_762_6;
const C43: f64 = -0.694_974_250_178_177_9;
const D1: f64 = GAMMA;
const D2: f64 = -1.769_193_891_319_233;
const D3: f64 = 0.759_263_343_792_048_2;
const D4: f64 = -0.104_902_108_710_045;
const M1: f64 = 2.255_570_073_418_735;
const M2: f64 = 0.287_049_326_218_679_2;
const M3: f64 = 0.435_317_943_184_018;
const M4: f64 = 1.093_502_252_409_163;
const E1: f64 = -0.281_543_193_214_115_5;
const E2: f64 = -0.072_761_991_249_389_2;
const E3: f64 = -0.108_219_620_149_531_1;
const E4: f64 = -1.093_502_252_409_163;

/// Resolution of an event's time located by [`Rosenbrock::integrate_until`], relative to
/// max(1, |t|) [s/s].
pub const EVENT_TIME_TOLERANCE: f64 = 1e-12;
/// Bound on the trial steps of one event's location (Illinois converges superlinearly: a
/// dozen suffice).
const MAX_EVENT_ITERATIONS: usize = 100;

/// Step-size controller: h_new = h * clamp(SAFETY * err^(-1/4), FAC_MIN, FAC_MAX).
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 6.0;

impl Rosenbrock {
    /// Integrates `y` from `t0` to exactly `t1` (the last step is shortened to land on it);
    /// `discontinuity` says that the inputs jumped at `t0`. On error `y` holds the state at
    /// the returned time of the last accepted step.
    pub fn integrate<const N: usize, S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        t0: f64,
        t1: f64,
        y: &mut SVector<f64, N>,
        tol: &Tolerance<N>,
        discontinuity: bool,
    ) -> Result<(), (f64, SolverError)> {
        self.integrate_until(sys, t0, t1, y, tol, discontinuity, |_, _| 1.0).map(|_| ())
    }

    /// As [`Rosenbrock::integrate`], stopping early where `event` (t, y), positive at `t0`,
    /// first turns negative: `Ok(Some(t_e))` with `y` just past the root at t_e, located to
    /// [`EVENT_TIME_TOLERANCE`] by the Illinois method on the size of the step that crosses
    /// it, so no accepted step straddles the root. `Ok(None)` is `t1` reached.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_until<const N: usize, S: OdeSystem<N>, E: Fn(f64, &SVector<f64, N>) -> f64>(
        &mut self,
        sys: &S,
        t0: f64,
        t1: f64,
        y: &mut SVector<f64, N>,
        tol: &Tolerance<N>,
        discontinuity: bool,
        event: E,
    ) -> Result<Option<f64>, (f64, SolverError)> {
        let mut t = t0;
        if t1 <= t0 {
            return Ok(None);
        }
        if discontinuity && self.h_restart > 0.0 {
            self.h_next = self.h_restart;
        }
        if self.h_next.is_nan() || self.h_next <= 0.0 {
            self.h_next = (1e-4f64).min(t1 - t0);
        }
        let mut steps = 0u32;
        let mut last_failed = false;
        let mut first = discontinuity;
        while t < t1 {
            if steps >= self.max_steps {
                return Err((t, SolverError::TooManySteps { t, steps }));
            }
            steps += 1;
            let remaining = t1 - t;
            let mut h = self.h_next.min(self.h_max);
            // Land exactly on t1; avoid leaving a sliver shorter than 1 % of a step.
            let landing = h >= remaining * 0.99;
            if landing {
                h = remaining;
            }
            if h <= 16.0 * f64::EPSILON * t.abs().max(1.0) {
                return Err((t, SolverError::StepTooSmall { t, h }));
            }
            match self.step(sys, t, h, y, tol) {
                Some((y_new, err)) if err <= 1.0 => {
                    let t_new = if landing { t1 } else { t + h };
                    if event(t_new, &y_new) < 0.0 {
                        self.stats.accepted += 1;
                        let (h_e, y_e) = self.locate(sys, t, h, y, tol, &event, y_new)?;
                        *y = y_e;
                        return Ok(Some(if h_e == h { t_new } else { t + h_e }));
                    }
                    *y = y_new;
                    t = t_new;
                    self.stats.accepted += 1;
                    let mut fac = (SAFETY * err.sqrt().sqrt().recip()).clamp(FAC_MIN, FAC_MAX);
                    if last_failed {
                        fac = fac.min(1.0);
                    }
                    last_failed = false;
                    // A landing step may be much shorter than the controller would choose; do
                    // not let it shrink the step proposed for the next call.
                    let h_ctrl = h * fac;
                    if first {
                        self.h_restart = h_ctrl;
                        first = false;
                    }
                    self.h_next = if landing { h_ctrl.max(self.h_next) } else { h_ctrl };
                }
                Some((_, err)) => {
                    self.stats.rejected += 1;
                    last_failed = true;
                    self.h_next = h * (SAFETY * err.sqrt().sqrt().recip()).clamp(FAC_MIN, 1.0);
                }
                None => {
                    self.stats.rejected += 1;
                    last_failed = true;
                    self.h_next = h * FAC_MIN;
                    if self.h_next <= 16.0 * f64::EPSILON * t.abs().max(1.0) {
                        return Err((t, SolverError::NonFinite { t }));
                    }
                }
            }
        }
        Ok(None)
    }

    /// The root of `event` within the step of size `h` from (t, y) whose end `y_h` it is
    /// negative at: (h_e, y(t + h_e)) with the event negative there and positive at
    /// h_e - [`EVENT_TIME_TOLERANCE`] (Illinois on h -> event(step(t, y, h))). The shorter
    /// trial steps are not error-checked: the step of size h passed, and ROS4's local error
    /// falls as h^4 below it.
    #[allow(clippy::too_many_arguments)]
    fn locate<const N: usize, S: OdeSystem<N>, E: Fn(f64, &SVector<f64, N>) -> f64>(
        &self,
        sys: &S,
        t: f64,
        h: f64,
        y: &SVector<f64, N>,
        tol: &Tolerance<N>,
        event: &E,
        y_h: SVector<f64, N>,
    ) -> Result<(f64, SVector<f64, N>), (f64, SolverError)> {
        let (mut lo, mut g_lo) = (0.0, event(t, y));
        let (mut hi, mut g_hi, mut y_hi) = (h, event(t + h, &y_h), y_h);
        // Which end moved last: the Illinois method halves the other end's value when it repeats.
        let mut side = 0i8;
        let resolution = EVENT_TIME_TOLERANCE * t.abs().max(1.0);
        for _ in 0..MAX_EVENT_ITERATIONS {
            if hi - lo <= resolution {
                break;
            }
            let secant = lo + (hi - lo) * g_lo / (g_lo - g_hi);
            let mid = if secant > lo && secant < hi { secant } else { 0.5 * (lo + hi) };
            let (y_m, _) = self.step(sys, t, mid, y, tol).ok_or((t, SolverError::NonFinite { t }))?;
            let g = event(t + mid, &y_m);
            if g < 0.0 {
                (hi, g_hi, y_hi) = (mid, g, y_m);
                if side < 0 {
                    g_lo *= 0.5;
                }
                side = -1;
            } else {
                (lo, g_lo) = (mid, g);
                if side > 0 {
                    g_hi *= 0.5;
                }
                side = 1;
            }
        }
        Ok((hi, y_hi))
    }

    /// One ROS4 step of size `h`: the new state and the scaled error norm, or `None` when
    /// the linear system is singular or the result is not finite.
    fn step<const N: usize, S: OdeSystem<N>>(
        &self,
        sys: &S,
        t: f64,
        h: f64,
        y: &SVector<f64, N>,
        tol: &Tolerance<N>,
    ) -> Option<(SVector<f64, N>, f64)> {
        let (f0, jac, dfdt) = sys.linearize(t, y);
        let w = S::Factor::factor(&jac, 1.0 / (GAMMA * h))?;
        let solve = |b: SVector<f64, N>| w.solve(&b);
        let inv_h = 1.0 / h;

        let k1 = solve(f0 + dfdt * (h * D1))?;
        let f2 = sys.rhs(t + C2 * h, &(y + k1 * A21));
        let k2 = solve(f2 + dfdt * (h * D2) + k1 * (C21 * inv_h))?;
        let f3 = sys.rhs(t + C3 * h, &(y + k1 * A31 + k2 * A32));
        let k3 = solve(f3 + dfdt * (h * D3) + (k1 * C31 + k2 * C32) * inv_h)?;
        let k4 = solve(f3 + dfdt * (h * D4) + (k1 * C41 + k2 * C42 + k3 * C43) * inv_h)?;
        let y_new = y + k1 * M1 + k2 * M2 + k3 * M3 + k4 * M4;
        let error = k1 * E1 + k2 * E2 + k3 * E3 + k4 * E4;

        let mut sum = 0.0;
        for i in 0..N {
            let sc = tol.atol[i] + tol.rtol * y[i].abs().max(y_new[i].abs());
            let e = error[i] / sc;
            sum += e * e;
        }
        let err = (sum / N as f64).sqrt();
        if !err.is_finite() || !y_new.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some((y_new, err))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// Prothero-Robinson: y' = lambda (y - phi(t)) + phi'(t), non-autonomous, exact solution
    /// y = phi(t) from y(0) = phi(0), stiff for lambda << 0.
    struct ProtheroRobinson {
        lambda: f64,
    }
    fn phi(t: f64) -> Vector2<f64> {
        Vector2::new(t.sin(), (2.0 * t).cos())
    }
    fn dphi(t: f64) -> Vector2<f64> {
        Vector2::new(t.cos(), -2.0 * (2.0 * t).sin())
    }
    fn ddphi(t: f64) -> Vector2<f64> {
        Vector2::new(-t.sin(), -4.0 * (2.0 * t).cos())
    }
    impl OdeSystem<2> for ProtheroRobinson {
        type Factor = DenseLu<2>;
        fn rhs(&self, t: f64, y: &Vector2<f64>) -> Vector2<f64> {
            (y - phi(t)) * self.lambda + dphi(t)
        }
        fn linearize(&self, t: f64, y: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>, Vector2<f64>) {
            (self.rhs(t, y), Matrix2::identity() * self.lambda, -dphi(t) * self.lambda + ddphi(t))
        }
    }

    /// The Brusselator, a nonlinear oscillator; reference from a very fine run.
    struct Brusselator;
    impl OdeSystem<2> for Brusselator {
        type Factor = DenseLu<2>;
        fn rhs(&self, _t: f64, y: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(1.0 + y[0] * y[0] * y[1] - 4.0 * y[0], 3.0 * y[0] - y[0] * y[0] * y[1])
        }
        fn linearize(&self, t: f64, y: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>, Vector2<f64>) {
            (
                self.rhs(t, y),
                Matrix2::new(2.0 * y[0] * y[1] - 4.0, y[0] * y[0], 3.0 - 2.0 * y[0] * y[1], -y[0] * y[0]),
                Vector2::zeros(),
            )
        }
    }

    fn fixed_steps<S: OdeSystem<2>>(sys: &S, n: usize, t1: f64, y0: Vector2<f64>) -> Vector2<f64> {
        let mut y = y0;
        let h = t1 / n as f64;
        let tol = Tolerance { rtol: 1e300, atol: Vector2::repeat(1e300) }; // never reject
        let mut r = Rosenbrock::default();
        for k in 0..n {
            r.h_next = h;
            r.integrate(sys, k as f64 * h, (k + 1) as f64 * h, &mut y, &tol, false).unwrap();
        }
        y
    }

    #[test]
    fn order_four_on_a_nonlinear_problem() {
        let y0 = Vector2::new(1.5, 3.0);
        let reference = fixed_steps(&Brusselator, 40_000, 2.0, y0);
        let errors: Vec<f64> =
            [40, 80, 160].iter().map(|&n| (fixed_steps(&Brusselator, n, 2.0, y0) - reference).norm()).collect();
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 3.7 && order < 4.6, "observed order {order} (errors {errors:?})");
        }
    }

    #[test]
    fn stiff_prothero_robinson_damps_the_transient_and_converges_at_order_two() {
        // lambda h from -1e5 to -1e6: L-stable, the method damps the unit transient completely
        // (the result equals the run that starts on phi(0)); not being stiffly accurate, it
        // follows phi(t) at the stiff order 2, not 4 (Hairer & Wanner IV.15): about 0.3 h^2 phi''.
        let sys = ProtheroRobinson { lambda: -1e7 };
        let errors: Vec<f64> = [10, 20, 40]
            .iter()
            .map(|&n| {
                let y = fixed_steps(&sys, n, 1.0, phi(0.0) + Vector2::new(1.0, -1.0));
                let smooth = fixed_steps(&sys, n, 1.0, phi(0.0));
                assert!((y - smooth).norm() < 1e-12, "transient left: {}", (y - smooth).norm());
                (y - phi(1.0)).norm()
            })
            .collect();
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 1.8 && order < 2.2, "observed stiff order {order} (errors {errors:?})");
        }
        assert!(errors[0] < 4e-3, "errors {errors:?}");
    }

    #[test]
    fn adaptive_steps_meet_the_tolerance_and_land_exactly() {
        let sys = ProtheroRobinson { lambda: -50.0 };
        let mut y = phi(0.0);
        let mut r = Rosenbrock::default();
        let tol = Tolerance { rtol: 1e-8, atol: Vector2::repeat(1e-10) };
        let mut t = 0.0;
        for k in 1..=7 {
            let t1 = k as f64 * 0.3;
            r.integrate(&sys, t, t1, &mut y, &tol, k % 2 == 0).unwrap();
            t = t1;
        }
        assert!((y - phi(2.1)).norm() < 1e-8, "error {}", (y - phi(2.1)).norm());
        assert!(r.stats.accepted > 7);
    }

    #[test]
    fn work_is_bounded() {
        let sys = ProtheroRobinson { lambda: -50.0 };
        let mut y = phi(0.0);
        let mut r = Rosenbrock { max_steps: 5, ..Default::default() };
        let tol = Tolerance { rtol: 1e-12, atol: Vector2::repeat(1e-14) };
        let err = r.integrate(&sys, 0.0, 100.0, &mut y, &tol, false).unwrap_err();
        assert!(matches!(err.1, SolverError::TooManySteps { .. }));
    }
}
