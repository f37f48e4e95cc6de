//! The armature transient after a voltage change, carried analytically.
//!
//! With the voltage u held, the current of eq 9, L di/dt = u - R i - k_e v, relaxes to its
//! quasi-steady value (u - k_e v)/R with the time constant tau = L/R (0.38 ms for Table I).
//! After every controller sample u jumps, and resolving that transient to the tolerance was
//! what set the integrator's step size: four to seven steps per 5 ms sample.
//!
//! The homogeneous solution c e^(-s/tau), s = t - t0, solves eq 9 exactly for any c. So the
//! plant is integrated in shifted coordinates x = x~ + shift(t), where per axis
//!
//! - current:  c e^(-s/tau)
//! - rate:     b (1 - e^(-s/tau)),            b = k_t c tau / J (what that current adds to
//!   J dOmega/dt, eq 8, integrated)
//! - angle:    b (s - tau (1 - e^(-s/tau)))   (the rate's shift integrated)
//!
//! and c = i(t0) - (u - k_e v(t0))/R, so that x~ starts on the quasi-steady current. The change
//! of variables is exact whatever c is: the shifted system f~(t, x~) = f(t, x~ + shift(t)) -
//! shift'(t) is the plant itself, evaluated at the true state. What is left for the
//! integrator is smooth; the fast part reaches it only through friction and back-EMF at the
//! joint rate, some hundred times smaller. The integrator's error estimate then measures the
//! smooth dynamics, and one or two steps cover a sample.

use crate::integrator::OdeSystem;
use crate::params::{AxisParams, PlantParams};
use crate::plant::{index::*, State, Voltages, N_STATES};
use nalgebra::SMatrix;

/// One axis' transient: amplitude c [A], time constant tau [s], and rate amplitude b [rad/s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct AxisTransient {
    c: f64,
    tau: f64,
    b: f64,
}

impl AxisTransient {
    /// The transient of an axis whose current is `i` at joint rate `v` under voltage `u`;
    /// none if its amplitude is within `negligible` [A].
    fn new(p: &AxisParams, u: f64, v: f64, i: f64, negligible: f64) -> Self {
        let tau = p.electrical_time_constant();
        let c = i - (u - p.k_e * v) / p.r;
        let b = p.k_t * c * tau / p.j;
        if c.is_finite() && b.is_finite() && tau > 0.0 && c.abs() > negligible {
            Self { c, tau, b }
        } else {
            Self::default()
        }
    }

    /// (shift, d shift/dt, d2 shift/dt2) of (angle, rate, current) at `s` [s] after t0.
    fn at(&self, s: f64) -> [[f64; 3]; 3] {
        if self.c == 0.0 {
            return [[0.0; 3]; 3];
        }
        let (c, tau, b) = (self.c, self.tau, self.b);
        let e = (-s / tau).exp();
        let rise = 1.0 - e;
        [
            [b * (s - tau * rise), b * rise, c * e],
            [b * rise, b * e / tau, -c * e / tau],
            [b * e / tau, -b * e / (tau * tau), c * e / (tau * tau)],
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
    /// The transient of the state `x` at `t0` under voltages `u`, with joint rates `v_az`,
    /// `v_el` [rad/s]. An axis whose transient is within the current's absolute tolerance
    /// `atol` [A] gets none: the integrator resolves it, and nothing is evaluated for it.
    pub fn new(params: &PlantParams, t0: f64, x: &State, u: Voltages, v: [f64; 2], atol: [f64; 2]) -> Self {
        Self {
            t0,
            az: AxisTransient::new(&params.az, u.az, v[0], x[I_AZ], atol[0]),
            el: AxisTransient::new(&params.el, u.el, v[1], x[I_EL], atol[1]),
        }
    }

    /// (shift, d shift/dt, d2 shift/dt2) at time `t` [s]; the bristle states are not shifted.
    pub fn shift(&self, t: f64) -> [State; 3] {
        let s = t - self.t0;
        let mut out = [State::zeros(); 3];
        for (axis, [angle, rate, current]) in [(&self.az, [PSI, OMEGA_AZ, I_AZ]), (&self.el, [THETA, OMEGA_EL, I_EL])] {
            let v = axis.at(s);
            for (order, row) in v.iter().enumerate() {
                out[order][angle] = row[0];
                out[order][rate] = row[1];
                out[order][current] = row[2];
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
        let [s, ds, _] = self.transient.shift(t);
        self.ode.rhs(t, &(y + s)) - ds
    }

    fn jacobian(&self, t: f64, y: &State) -> (SMatrix<f64, N_STATES, N_STATES>, State) {
        let (_, jac, dfdt) = self.linearize(t, y);
        (jac, dfdt)
    }

    /// J~ = J(t, x); df~/dt = df/dt + J shift' - shift''.
    fn linearize(&self, t: f64, y: &State) -> (State, SMatrix<f64, N_STATES, N_STATES>, State) {
        let [s, ds, dds] = self.transient.shift(t);
        let (f, jac, dfdt) = self.ode.linearize(t, &(y + s));
        let dfdt = dfdt + jac * ds - dds;
        (f - ds, jac, dfdt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::{CarrierState, Held};
    use crate::params::LuGreParams;
    use crate::plant::PlantOde;

    fn transient(params: &PlantParams, x: &State, u: Voltages) -> ArmatureTransient {
        ArmatureTransient::new(params, 0.3, x, u, [x[OMEGA_AZ], x[OMEGA_EL]], [0.0; 2])
    }

    #[test]
    fn the_shift_derivatives_are_its_time_derivatives() {
        let p = PlantParams::default();
        let x = State::from([0.1, 0.2, 0.5, 0.0, -0.3, -0.1, -0.4, 0.0]);
        let tr = transient(&p, &x, Voltages { az: 3.0, el: -2.0 });
        let dt = 1e-8;
        for t in [0.3, 0.3001, 0.3004, 0.302, 0.31] {
            let [s, ds, dds] = tr.shift(t);
            let [sp, dsp, _] = tr.shift(t + dt);
            let [sm, dsm, _] = tr.shift(t - dt);
            // Central differences: truncation ~ dt^2, rounding ~ eps |value| / dt.
            let fd_tol = |d: f64, value: f64| 1e-6 * d.abs() + 1e-15 * (value.abs() + 1e-3) / dt;
            for k in 0..N_STATES {
                let (fd1, fd2) = ((sp[k] - sm[k]) / (2.0 * dt), (dsp[k] - dsm[k]) / (2.0 * dt));
                assert!((fd1 - ds[k]).abs() <= fd_tol(ds[k], s[k]), "shift'[{k}] at {t}: {fd1} vs {}", ds[k]);
                assert!((fd2 - dds[k]).abs() <= fd_tol(dds[k], ds[k]), "shift''[{k}] at {t}: {fd2} vs {}", dds[k]);
            }
            assert_eq!(s[Z_AZ], 0.0);
            assert_eq!(s[Z_EL], 0.0);
        }
        // At t0 the shift is the current's distance from its quasi-steady value, nothing else.
        let [s0, _, _] = tr.shift(0.3);
        let qs = |a: &AxisParams, u: f64, v: f64| (u - a.k_e * v) / a.r;
        assert_eq!(s0[I_AZ], x[I_AZ] - qs(&p.az, 3.0, x[OMEGA_AZ]));
        assert_eq!(s0[I_EL], x[I_EL] - qs(&p.el, -2.0, x[OMEGA_EL]));
        assert_eq!([s0[PSI], s0[OMEGA_AZ], s0[THETA], s0[OMEGA_EL]], [0.0; 4]);
    }

    /// Friction and unbalance off and k_e = 0: each axis is J dOmega/dt = k_t i,
    /// L di/dt = u - R i, whose solution from i0 is the quasi-steady current u/R plus
    /// (i0 - u/R) e^(-s/tau). The shifted coordinates then carry the whole transient: their
    /// right-hand side is that of the quasi-steady motion, constant in time.
    #[test]
    fn the_shift_carries_the_exact_transient_of_eqs_8_and_9() {
        let mut p = PlantParams::default();
        for a in [&mut p.az, &mut p.el] {
            a.k_e = 0.0;
            a.friction = LuGreParams { enabled: false, ..Default::default() };
        }
        let u = Voltages { az: 4.0, el: -6.0 };
        let x = State::from([0.1, 0.2, -0.3, 0.0, -0.3, -0.1, 0.2, 0.0]);
        let tr = transient(&p, &x, u);
        let rest = Held(CarrierState::default());
        let ode = PlantOde::new(&p, u, &rest);
        let shifted = Shifted { ode: &ode, transient: tr };
        let y0 = x - tr.shift(0.3)[0];
        let f0 = shifted.rhs(0.3, &y0);
        let quasi_steady = |a: &AxisParams, uv: f64| a.k_t * uv / a.r / a.j;
        assert!((f0[OMEGA_AZ] - quasi_steady(&p.az, u.az)).abs() < 1e-12);
        assert!((f0[OMEGA_EL] - quasi_steady(&p.el, u.el)).abs() < 1e-12);
        assert!(f0[I_AZ].abs() < 1e-12 && f0[I_EL].abs() < 1e-12, "x~ starts on the quasi-steady current");
        for t in [0.3001, 0.3005, 0.301, 0.305] {
            // x~ moves as the quasi-steady motion: the rates ramp, the angles follow them.
            let mut y = y0;
            y[OMEGA_AZ] += f0[OMEGA_AZ] * (t - 0.3);
            y[OMEGA_EL] += f0[OMEGA_EL] * (t - 0.3);
            let f = shifted.rhs(t, &y);
            for k in [OMEGA_AZ, I_AZ, OMEGA_EL, I_EL] {
                assert!((f[k] - f0[k]).abs() < 1e-10 * (1.0 + f0[k].abs()), "f~[{k}] at {t}: {} vs {}", f[k], f0[k]);
            }
        }
    }

    #[test]
    fn a_negligible_transient_is_left_to_the_integrator() {
        let p = PlantParams::default();
        let x = State::from([0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, 0.5, 0.0]);
        let tr = ArmatureTransient::new(&p, 0.0, &x, Voltages::default(), [0.0; 2], [1e-6; 2]);
        let [s, ds, dds] = tr.shift(1e-4);
        assert_eq!([s[PSI], s[OMEGA_AZ], s[I_AZ], ds[I_AZ], dds[I_AZ]], [0.0; 5]);
        assert!(s[I_EL] > 0.0);
    }
}
