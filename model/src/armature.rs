//! The armature transient after a voltage change, carried analytically.
//!
//! With the voltage u held, the current of eq 9, L di/dt = u - R i - k_e v, relaxes to its
//! quasi-steady value (u - k_e v)/R with the time constant L/R (0.38 ms for Table I). After
//! every controller sample u jumps, and resolving that transient to the tolerance was what set
//! the integrator's step size: four to seven steps per 5 ms sample.
//!
//! The transient is the fast mode of eqs 8-9 linearized in (Omega, i) at the start of the
//! integration, with the friction's slope d = dT_f/dv (eq 12):
//!
//! J dOmega/dt = k_t i - d Omega,  L di/dt = -R i - k_e Omega,
//!
//! whose fast eigenvalue lambda (about -R/L) and eigenvector (w, 1) give the homogeneous
//! solution c e^(lambda s) (w, 1), s = t - t0. The plant is integrated in shifted coordinates
//! x = x~ + shift(t), per axis
//!
//! - current:  c e
//! - rate:     c w (e - 1)
//! - angle:    c w ((e - 1)/lambda - s)    (the rate's shift integrated), e = e^(lambda s),
//! - bristle:  c zeta (e - 1), only where the bristle state is a spring (at rest and
//!   creeping; see [`AxisTransient::new`]), the mode then that of (Omega, i, z),
//!
//! with c = i(t0) - (u - k_e v(t0))/R, so that x~ starts on the quasi-steady current and every
//! state is continuous at t0. The change of variables is exact whatever c, lambda and w are:
//! the shifted system f~(t, x~) = f(t, x~ + shift(t)) - shift'(t) is the plant itself,
//! evaluated at the true state. With the eigenmode the fast terms cancel in f~ to first order,
//! motor torque against rate, back-EMF and viscous friction alike, so the integrator's error
//! estimate measures the smooth dynamics only: on the paper's scenario with inputs held per
//! 5 ms step, one step per sample, 4.3 before. (Carrying the bare armature pole, c e^(-sR/L),
//! left the friction's part of the mode to the integrator: 1.5 steps per sample.) With the
//! sensor presets' gyro noise the idle azimuth creeps back and forth in its bristles, and the
//! bristle's part of the mode took it from 4.0 to 1.6 ROS4 steps per sample, the stick-slip
//! scenario from 3.3 to 2.2 (both scenarios of `cargo bench -p fmu --bench do_step_latency`).

use crate::friction::FrictionEval;
use crate::integrator::OdeSystem;
use crate::params::{AxisParams, PlantParams};
use crate::state::{index::*, State, Voltages, N_STATES};
use nalgebra::SMatrix;

/// One axis' transient: the fast mode c e^(lambda s) (1, w, zeta) of (current, rate, bristle).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct AxisTransient {
    /// Current amplitude [A].
    c: f64,
    /// Fast eigenvalue [1/s], negative.
    lambda: f64,
    /// Rate per current of the fast mode [rad/(s.A)].
    w: f64,
    /// Amplitude [rad] of the bristle state's part c zeta, 0 when within its tolerance.
    zc: f64,
}

/// Fixed-point passes for the fast eigenvalue with the bristle's damping (each gains about
/// the factor sigma_0 / (J lambda^2) ~ 1e-3 for Table I).
const BRISTLE_PASSES: usize = 3;

/// The bristle state counts as a spring, not stiff itself, while its own relaxation |b| =
/// |v|/g is below this fraction of |lambda|: there its part of the mode is carried.
const SPRING: f64 = 0.1;

impl AxisTransient {
    /// The transient of an axis whose current is `i` at joint rate `v` under voltage `u`, with
    /// the friction's slopes `f` there (eqs 10 and 12); none if its amplitude is within
    /// `negligible` [A].
    ///
    /// The fast mode is that of eqs 8-9 linearized in (Omega, i), d = dT_f/dv:
    /// J dOmega/dt = k_t i - d Omega, L di/dt = -R i - k_e Omega, whose eigenvalues solve
    /// lambda^2 + (d/J + R/L) lambda + (d R + k_t k_e)/(J L) = 0.
    ///
    /// The bristle state follows the mode's rate through eq 10, dz/dt = a Omega + b z
    /// (a = d(dz/dt)/dv, b = d(dz/dt)/dz = -|v|/g), and its torque (dT_f/dz = sigma_0 + sigma_1 b)
    /// acts back on the rate. Where z is stiff itself (sliding: |b| near |lambda|) the integrator
    /// resolves its part. At rest and creeping (|b| < [`SPRING`] |lambda|), where the bristle is
    /// a spring, it would otherwise resolve the fast term a c w e of dz/dt: with a noisy gyro
    /// on the idle azimuth, 4.0 ROS4 steps per 5 ms sample instead of 1.6. There, when the bristle's
    /// part c zeta, zeta = a w / (lambda - b), exceeds `negligible_z` [rad], the mode is that
    /// of the linearization in (Omega, i, z) and z is shifted by c zeta (e - 1): the quadratic
    /// above with the damping d + (dT_f/dz) a / (lambda - b) that the bristle adds at lambda,
    /// solved by [`BRISTLE_PASSES`] fixed-point passes.
    fn new(p: &AxisParams, u: f64, v: f64, i: f64, f: &FrictionEval, [negligible, negligible_z]: [f64; 2]) -> Self {
        let c = i - (u - p.k_e * v) / p.r;
        let mode = |d: f64| {
            let (sum, product) = (d / p.j + p.r / p.l, (d * p.r + p.k_t * p.k_e) / (p.j * p.l));
            let discriminant = sum * sum - 4.0 * product;
            let lambda = -(sum + discriminant.sqrt()) / 2.0;
            (lambda, p.k_t / (p.j * lambda + d), discriminant)
        };
        let usable = |x: f64| x.is_finite();
        let real_fast = |(lambda, w, discriminant): (f64, f64, f64)| {
            usable(lambda) && usable(w) && lambda < 0.0 && discriminant > 0.0
        };
        let (mut lambda, mut w, discriminant) = mode(f.dtorque_dv);
        let bristle = |lambda: f64, w: f64| f.dz_dot_dv * w / (lambda - f.dz_dot_dz);
        let mut zeta = 0.0;
        let spring = f.dz_dot_dz.abs() < SPRING * lambda.abs();
        if spring && usable(c * bristle(lambda, w)) && (c * bristle(lambda, w)).abs() > negligible_z {
            let mut m = (lambda, w, discriminant);
            for _ in 0..BRISTLE_PASSES {
                m = mode(f.dtorque_dv + f.dtorque_dz * f.dz_dot_dv / (m.0 - f.dz_dot_dz));
            }
            // Should the bristle's mode have no real fast eigenvalue, the (Omega, i) mode is
            // carried alone and the integrator resolves the bristle's part.
            if real_fast(m) && usable(bristle(m.0, m.1)) {
                (lambda, w, zeta) = (m.0, m.1, bristle(m.0, m.1));
            }
        }
        if usable(c) && real_fast((lambda, w, discriminant)) && c.abs() > negligible {
            Self { c, lambda, w, zc: c * zeta }
        } else {
            Self::default()
        }
    }

    /// (shift, d shift/dt, d2 shift/dt2) of (angle, rate, current, bristle) at `s` [s] after
    /// t0: current c e, rate c w (e - 1), angle c w ((e - 1)/lambda - s), bristle
    /// zc (e - 1), e = e^(lambda s).
    fn at(&self, s: f64) -> [[f64; 4]; 3] {
        if self.c == 0.0 {
            return [[0.0; 4]; 3];
        }
        let zc = self.zc;
        let (c, l) = (self.c, self.lambda);
        let cw = c * self.w;
        // At t0 (the start of every integration and its first Jacobian) e is 1 exactly.
        let e = if s == 0.0 { 1.0 } else { (l * s).exp() };
        let em1 = e - 1.0;
        [
            [cw * (em1 / l - s), cw * em1, c * e, zc * em1],
            [cw * em1, cw * l * e, c * l * e, zc * l * e],
            [cw * l * e, cw * l * l * e, c * l * l * e, zc * l * l * e],
        ]
    }
}

/// The two axes' transients from time `t0` [s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmatureTransient {
    t0: f64,
    az: AxisTransient,
    el: AxisTransient,
}

impl ArmatureTransient {
    /// The transient of the state `x` at `t0` under voltages `u`, with joint rates
    /// `v` = (v_az, v_el) [rad/s] and, per axis, the friction with its slopes there (eqs 10
    /// and 12). An axis whose transient is within
    /// the current's absolute tolerance `atol[axis][0]` [A] gets none: the integrator resolves
    /// it, and nothing is evaluated for it; its bristle part likewise within `atol[axis][1]`
    /// [rad].
    pub fn new(
        params: &PlantParams,
        t0: f64,
        x: &State,
        u: Voltages,
        v: [f64; 2],
        [f_az, f_el]: &[FrictionEval; 2],
        atol: [[f64; 2]; 2],
    ) -> Self {
        Self {
            t0,
            az: AxisTransient::new(&params.az, u.az, v[0], x[I_AZ], f_az, atol[0]),
            el: AxisTransient::new(&params.el, u.el, v[1], x[I_EL], f_el, atol[1]),
        }
    }

    /// The elevation angle's shift at time `t` [s] alone, what the end stops' event reads
    /// ([`Self::shift`]'s THETA entry; one axis, no state vector).
    pub fn theta_shift(&self, t: f64) -> f64 {
        self.el.at(t - self.t0)[0][0]
    }

    /// A bound on |[`Self::theta_shift`]| over [t0, `t1`]: |c w| (t1 - t0 + 1/|lambda|), as
    /// (e - 1)/lambda lies in [0, 1/|lambda|) for s >= 0.
    pub fn theta_shift_bound(&self, t1: f64) -> f64 {
        let el = &self.el;
        if el.c == 0.0 {
            return 0.0;
        }
        (el.c * el.w).abs() * ((t1 - self.t0) + 1.0 / el.lambda.abs())
    }

    /// (shift, d shift/dt, d2 shift/dt2) at time `t` [s], the first `K` of them (K <= 3).
    pub fn shift<const K: usize>(&self, t: f64) -> [State; K] {
        let s = t - self.t0;
        let mut out = [State::zeros(); K];
        for (axis, states) in [(&self.az, [PSI, OMEGA_AZ, I_AZ, Z_AZ]), (&self.el, [THETA, OMEGA_EL, I_EL, Z_EL])] {
            let v = axis.at(s);
            for (order, row) in v.iter().take(K).enumerate() {
                for (&k, &value) in states.iter().zip(row) {
                    out[order][k] = value;
                }
            }
        }
        out
    }
}

/// A plant ODE in the coordinates x~ = x - shift(t) of an [`ArmatureTransient`].
pub struct Shifted<'a, S> {
    pub ode: &'a S,
    pub transient: ArmatureTransient,
}

impl<S: OdeSystem<N_STATES>> OdeSystem<N_STATES> for Shifted<'_, S> {
    type Factor = S::Factor;

    fn rhs(&self, t: f64, y: &State) -> State {
        let [s, ds] = self.transient.shift(t);
        self.ode.rhs(t, &(y + s)) - ds
    }

    /// J~ = J(t, x); df~/dt = df/dt + J shift' - shift''.
    fn linearize(&self, t: f64, y: &State) -> (State, SMatrix<f64, N_STATES, N_STATES>, State) {
        let [s, ds, dds] = self.transient.shift(t);
        let (f, jac, dfdt) = self.ode.linearize(t, &(y + s));
        let dfdt = dfdt + times_nonzero(&jac, &ds) - dds;
        (f - ds, jac, dfdt)
    }
}

/// `jac` `v` summed column by column as the full product is, over the columns where `v` is
/// not zero: the rates and currents of the axes with a transient (and, after t0, their angles
/// and, where carried, bristle states).
fn times_nonzero(jac: &SMatrix<f64, N_STATES, N_STATES>, v: &State) -> State {
    let mut out = State::zeros();
    for (j, &vj) in v.iter().enumerate() {
        if vj != 0.0 {
            out += jac.column(j) * vj;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::{CarrierState, Held};
    use crate::params::LuGreParams;
    use crate::plant::PlantOde;

    /// The friction of both axes at the joint rates `v` and the bristle states of `x`.
    fn slopes(params: &PlantParams, x: &State, v: [f64; 2]) -> [FrictionEval; 2] {
        [params.az.friction.evaluate(v[0], x[Z_AZ]), params.el.friction.evaluate(v[1], x[Z_EL])]
    }

    fn transient(params: &PlantParams, x: &State, u: Voltages) -> ArmatureTransient {
        let v = [x[OMEGA_AZ], x[OMEGA_EL]];
        ArmatureTransient::new(params, 0.3, x, u, v, &slopes(params, x, v), [[0.0; 2]; 2])
    }

    #[test]
    fn the_shift_derivatives_are_its_time_derivatives() {
        let p = PlantParams::default();
        // Both axes sliding (the bristles not shifted), then the azimuth creeping (shifted).
        let sliding = State::from([0.1, 0.2, 0.5, 0.0, -0.3, -0.1, -0.4, 0.0]);
        let creeping = State::from([0.1, 2e-5, 0.5, 3e-6, -0.3, -0.1, -0.4, 0.0]);
        for x in [sliding, creeping] {
            shift_derivatives_at(&p, &x);
        }
        let [s] = transient(&p, &sliding, Voltages { az: 3.0, el: -2.0 }).shift(0.301);
        assert_eq!([s[Z_AZ], s[Z_EL]], [0.0; 2]);
        let [s] = transient(&p, &creeping, Voltages { az: 3.0, el: -2.0 }).shift(0.301);
        assert!(s[Z_AZ] != 0.0 && s[Z_EL] == 0.0);
    }

    fn shift_derivatives_at(p: &PlantParams, x: &State) {
        let x = *x;
        let tr = transient(p, &x, Voltages { az: 3.0, el: -2.0 });
        let dt = 1e-8;
        for t in [0.3, 0.3001, 0.3004, 0.302, 0.31] {
            let [s, ds, dds] = tr.shift(t);
            let [sp, dsp] = tr.shift(t + dt);
            let [sm, dsm] = tr.shift(t - dt);
            // Central differences: truncation ~ dt^2, rounding ~ eps |value| / dt.
            let fd_tol = |d: f64, value: f64| 1e-6 * d.abs() + 1e-15 * (value.abs() + 1e-3) / dt;
            for k in 0..N_STATES {
                let (fd1, fd2) = ((sp[k] - sm[k]) / (2.0 * dt), (dsp[k] - dsm[k]) / (2.0 * dt));
                assert!((fd1 - ds[k]).abs() <= fd_tol(ds[k], s[k]), "shift'[{k}] at {t}: {fd1} vs {}", ds[k]);
                assert!((fd2 - dds[k]).abs() <= fd_tol(dds[k], ds[k]), "shift''[{k}] at {t}: {fd2} vs {}", dds[k]);
            }
        }
        // At t0 the shift is the current's distance from its quasi-steady value, nothing else.
        let [s0] = tr.shift(0.3);
        let qs = |a: &AxisParams, u: f64, v: f64| (u - a.k_e * v) / a.r;
        assert_eq!(s0[I_AZ], x[I_AZ] - qs(&p.az, 3.0, x[OMEGA_AZ]));
        assert_eq!(s0[I_EL], x[I_EL] - qs(&p.el, -2.0, x[OMEGA_EL]));
        assert_eq!([s0[PSI], s0[OMEGA_AZ], s0[Z_AZ], s0[THETA], s0[OMEGA_EL], s0[Z_EL]], [0.0; 6]);
    }

    /// At rest the bristle is a spring: the mode is an eigenvector (w, 1, zeta) of eqs 8-10
    /// linearized in (Omega, i, z), and the shifted bristle equation keeps no e^(lambda s) term
    /// to first order, where without its shift it would carry a c w e. (Unloaded, z = 0: a
    /// loaded bristle adds |v| z/g, the kink of eq 10 at v = 0, which no linear mode carries.)
    #[test]
    fn at_rest_the_bristle_follows_the_fast_mode() {
        let p = PlantParams::default();
        let x = State::from([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let u = Voltages { az: 1.0, el: 0.0 };
        let f = p.az.friction.evaluate(0.0, x[Z_AZ]);
        let m = AxisTransient::new(&p.az, u.az, 0.0, 0.0, &f, [0.0; 2]);
        let (a, j) = (&p.az, p.az.j);
        let zeta = m.zc / m.c;
        assert!(zeta != 0.0);
        let rate = (-f.dtorque_dv * m.w + a.k_t - f.dtorque_dz * zeta) / j - m.lambda * m.w;
        let current = (-a.k_e * m.w - a.r) / a.l - m.lambda;
        let bristle = f.dz_dot_dv * m.w + f.dz_dot_dz * zeta - m.lambda * zeta;
        assert!(rate.abs() < 1e-9 * a.k_t / j, "{rate}");
        assert!(current.abs() < 1e-9 * a.r / a.l, "{current}");
        assert!(bristle.abs() < 1e-9 * m.w.abs(), "{bristle}");
        // dz~/dt at a fixed x~ over the transient: it changes by far less than c w.
        let tr = transient(&p, &x, u);
        let rest = Held(CarrierState::at_rest(9.81));
        let ode = PlantOde::new(&p, u, &rest);
        let shifted = Shifted { ode: &ode, transient: tr };
        let [s0] = tr.shift(0.3);
        let y0 = x - s0;
        let z0 = shifted.rhs(0.3, &y0)[Z_AZ];
        for t in [0.3001, 0.3003, 0.301] {
            let change = (shifted.rhs(t, &y0)[Z_AZ] - z0).abs();
            assert!(change < 1e-3 * (m.c * m.w).abs(), "dz~/dt at {t} moved {change}, c w = {}", m.c * m.w);
        }
    }

    /// Friction and unbalance off: each axis is linear, x' = A x + b with angle' = Omega,
    /// J Omega' = k_t i, L i' = u - R i - k_e Omega. The shift is A's fast eigenmode, so
    /// A shift - shift' keeps no e^(lambda s) term: at a fixed x~ the shifted right-hand side
    /// does not change in time (only the constant k_e c w / L of the rate's offset is left).
    #[test]
    fn the_shift_carries_the_exact_transient_of_eqs_8_and_9() {
        let mut p = PlantParams::default();
        for a in [&mut p.az, &mut p.el] {
            a.friction = LuGreParams { enabled: false, ..Default::default() };
        }
        let u = Voltages { az: 4.0, el: -6.0 };
        let x = State::from([0.1, 0.2, -0.3, 0.0, -0.3, -0.1, 0.2, 0.0]);
        let tr = transient(&p, &x, u);
        let rest = Held(CarrierState::default());
        let ode = PlantOde::new(&p, u, &rest);
        let shifted = Shifted { ode: &ode, transient: tr };
        let [s0] = tr.shift(0.3);
        let y0 = x - s0;
        let f0 = shifted.rhs(0.3, &y0);
        let plain = ode.rhs(0.3, &x);
        for t in [0.3001, 0.3005, 0.301, 0.305] {
            let f = shifted.rhs(t, &y0);
            for k in 0..N_STATES {
                assert!((f[k] - f0[k]).abs() < 1e-12 * (1.0 + plain[k].abs()), "f~[{k}] at {t}: {} vs {}", f[k], f0[k]);
            }
        }
        // The plant itself sees the transient: its current derivative is the jump over L.
        assert!((plain[I_EL] - f0[I_EL]).abs() > 100.0 * f0[I_EL].abs());
    }

    #[test]
    fn the_fast_mode_is_an_eigenmode_of_eqs_8_and_9_with_the_friction_slope() {
        let p = PlantParams::default();
        for (v, z) in [(0.2, 9e-5), (-0.01, -2e-5), (0.0, 0.0), (1.5, 1e-4)] {
            // The bristle's part left to the integrator (its tolerance infinite).
            let f = p.el.friction.evaluate(v, z);
            let (d, m) = (f.dtorque_dv, AxisTransient::new(&p.el, 1.0, v, 0.5, &f, [0.0, f64::INFINITY]));
            assert_eq!(m.zc, 0.0);
            let a = &p.el;
            // A (w, 1) = lambda (w, 1) for A = [[-d/J, k_t/J], [-k_e/L, -R/L]].
            let rate = (-d / a.j) * m.w + a.k_t / a.j - m.lambda * m.w;
            let current = (-a.k_e / a.l) * m.w - a.r / a.l - m.lambda;
            assert!(
                rate.abs() < 1e-9 * (a.k_t / a.j) && current.abs() < 1e-9 * (a.r / a.l),
                "v = {v}: {rate}, {current}"
            );
            assert!(m.lambda < -0.9 * a.r / a.l, "the fast one: {}", m.lambda);
        }
        // An oscillatory electromechanical mode has no real fast eigenvalue: no transient is
        // carried, and the integrator resolves it.
        let mut q = p.el;
        q.j = 1e-7;
        assert_eq!(AxisTransient::new(&q, 1.0, 0.0, 0.5, &FrictionEval::default(), [0.0; 2]), AxisTransient::default());
    }

    #[test]
    fn the_product_over_nonzero_columns_is_the_full_product_bit_for_bit() {
        let jac = SMatrix::<f64, N_STATES, N_STATES>::from_fn(|i, j| ((i * 7 + j * 3) as f64 * 0.37).sin() * 1e3);
        let v = State::from([0.0, 1.7e-3, -2.5, 0.0, 3.1e-9, 0.0, 4.4e2, 0.0]);
        assert_eq!(times_nonzero(&jac, &v), jac * v);
    }

    /// The end stops' event skips the shift where the angle is farther from a limit than the
    /// bound: it must hold over the whole integration, for either sign of the jump, sliding
    /// and creeping.
    #[test]
    fn the_angle_shift_stays_within_its_bound() {
        let p = PlantParams::default();
        let sliding = State::from([0.0, 0.0, 0.0, 0.0, 0.3, 0.2, 0.1, 9e-5]);
        let creeping = State::from([0.0, 0.0, 0.0, 0.0, 0.3, 1e-5, 0.1, 2e-6]);
        for x in [sliding, creeping] {
            for u_el in [-20.0, -0.3, 0.4, 25.0] {
                let tr = transient(&p, &x, Voltages { az: 0.0, el: u_el });
                let t1 = 0.3 + 0.005;
                let bound = tr.theta_shift_bound(t1);
                assert!(bound > 0.0);
                for k in 0..=1000 {
                    let t = 0.3 + 0.005 * k as f64 / 1000.0;
                    let shift = tr.theta_shift(t);
                    assert_eq!(shift, tr.shift::<1>(t)[0][THETA]);
                    assert!(shift.abs() <= bound, "u_el {u_el}, t {t}: {shift} beyond {bound}");
                }
            }
        }
    }

    #[test]
    fn a_negligible_transient_is_left_to_the_integrator() {
        let p = PlantParams::default();
        let x = State::from([0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, 0.5, 0.0]);
        let tr = ArmatureTransient::new(
            &p,
            0.0,
            &x,
            Voltages::default(),
            [0.0; 2],
            &slopes(&p, &x, [0.0; 2]),
            [[1e-6; 2]; 2],
        );
        let [s, ds, dds] = tr.shift(1e-4);
        assert_eq!([s[PSI], s[OMEGA_AZ], s[I_AZ], ds[I_AZ], dds[I_AZ]], [0.0; 5]);
        assert!(s[I_EL] > 0.0);
    }
}
