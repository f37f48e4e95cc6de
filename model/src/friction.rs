//! LuGre friction (eqs 10-13) on the joint rate v.
//!
//! dz/dt = v - |v| z / g(v)                         (eq 10)
//! g(v)  = (T_c + (T_s - T_c) exp(-(v/omega_s)^2)) / sigma_0   (eq 11)
//! T_f   = sigma_0 z + sigma_1(v) dz/dt + sigma_2 v (eq 12)
//!
//! With Table I, sigma_1 = 2.97 N.m.s/rad is far above the passivity bound
//! sigma_1 <= sigma_2 T_c / (T_s - T_c) (about 0.053): the model is then not dissipative for all
//! motions. [`LuGreParams::velocity_dependent_damping`] switches to
//! sigma_1(v) = sigma_1 exp(-(v/v_d)^2), which keeps the damping of the bristles near zero
//! velocity (where it matters for the stiction dynamics) and removes it in sliding.

use crate::params::LuGreParams;

/// Friction at one joint state, with the partial derivatives the integrator's Jacobian needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionEval {
    /// dz/dt [rad/s].
    pub z_dot: f64,
    /// Friction torque T_f [N.m], opposing positive v.
    pub torque: f64,
    pub dz_dot_dv: f64,
    pub dz_dot_dz: f64,
    pub dtorque_dv: f64,
    pub dtorque_dz: f64,
}

impl LuGreParams {
    /// The coefficients every evaluation uses, computed once.
    pub fn lugre(&self) -> LuGre {
        LuGre {
            enabled: self.enabled,
            g_c: self.t_c / self.sigma_0,
            g_s: (self.t_s - self.t_c) / self.sigma_0,
            inv_omega_s: 1.0 / self.omega_s,
            sigma_0: self.sigma_0,
            sigma_1: self.sigma_1,
            sigma_2: self.sigma_2,
            damping_decays: self.velocity_dependent_damping,
            inv_v_d: 1.0 / self.v_d,
        }
    }

    /// Eq 11: g(v) [rad], the steady bristle deflection.
    pub fn g(&self, v: f64) -> f64 {
        self.lugre().g_and_slope(v).0
    }

    /// The bristle state in steady sliding at joint rate `v`: sgn(v) g(v) (0 at rest).
    pub fn steady_state_z(&self, v: f64) -> f64 {
        if !self.enabled || v == 0.0 {
            0.0
        } else {
            v.signum() * self.g(v)
        }
    }

    /// Eq 13: steady-state friction torque [N.m] at constant joint rate `v` [rad/s].
    pub fn steady_state_torque(&self, v: f64) -> f64 {
        if !self.enabled {
            return 0.0;
        }
        let sgn = if v == 0.0 { 0.0 } else { v.signum() };
        let x = v / self.omega_s;
        self.t_c * sgn + (self.t_s - self.t_c) * sgn * (-x * x).exp() + self.sigma_2 * v
    }

    /// Largest sigma_1 [N.m.s/rad] for which the LuGre model is passive:
    /// sigma_2 T_c / (T_s - T_c).
    pub fn passivity_bound(&self) -> f64 {
        self.sigma_2 * self.t_c / (self.t_s - self.t_c)
    }

    /// Eqs 10 and 12 without derivatives: (dz/dt [rad/s], T_f [N.m]).
    pub fn rate_and_torque(&self, v: f64, z: f64) -> (f64, f64) {
        self.lugre().rate_and_torque(v, z)
    }

    /// Eqs 10 and 12 at joint rate `v` [rad/s] and bristle state `z` [rad], with partials.
    pub fn evaluate(&self, v: f64, z: f64) -> FrictionEval {
        self.lugre().evaluate(v, z)
    }
}

/// [`LuGreParams`] as the evaluations need them: g(v) = g_c + g_s exp(-(v/omega_s)^2)
/// (eq 11 divided through by sigma_0), reciprocals instead of divisors, so an evaluation
/// divides only by g(v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuGre {
    enabled: bool,
    /// T_c / sigma_0 [rad].
    g_c: f64,
    /// (T_s - T_c) / sigma_0 [rad].
    g_s: f64,
    /// 1 / omega_s [s/rad].
    inv_omega_s: f64,
    sigma_0: f64,
    sigma_1: f64,
    sigma_2: f64,
    damping_decays: bool,
    /// 1 / v_d [s/rad].
    inv_v_d: f64,
}

/// exp(-x^2), without the call at rest (x = 0, an axis that does not move), where it is 1
/// exactly.
fn gaussian(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        (-x * x).exp()
    }
}

impl LuGre {
    /// Eq 11 and its derivative: (g(v) [rad], g'(v) [s]).
    fn g_and_slope(&self, v: f64) -> (f64, f64) {
        let x = v * self.inv_omega_s;
        let stribeck = self.g_s * gaussian(x);
        (self.g_c + stribeck, stribeck * (-2.0 * x * self.inv_omega_s))
    }

    /// sigma_1(v) [N.m.s/rad] and its derivative.
    fn damping(&self, v: f64) -> (f64, f64) {
        if self.damping_decays {
            let x = v * self.inv_v_d;
            let s = self.sigma_1 * gaussian(x);
            (s, s * (-2.0 * x * self.inv_v_d))
        } else {
            (self.sigma_1, 0.0)
        }
    }

    /// Eqs 10 and 12 without derivatives: (dz/dt [rad/s], T_f [N.m]).
    pub fn rate_and_torque(&self, v: f64, z: f64) -> (f64, f64) {
        if !self.enabled {
            return (0.0, 0.0);
        }
        let z_dot = v - v.abs() * z / self.g_and_slope(v).0;
        (z_dot, self.sigma_0 * z + self.damping(v).0 * z_dot + self.sigma_2 * v)
    }

    /// Eqs 10 and 12 at joint rate `v` [rad/s] and bristle state `z` [rad], with partials.
    pub fn evaluate(&self, v: f64, z: f64) -> FrictionEval {
        if !self.enabled {
            return FrictionEval::default();
        }
        let (g, dg) = self.g_and_slope(v);
        let inv_g = 1.0 / g;
        let abs_v = v.abs();
        let sgn = if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        };
        let z_dot = v - abs_v * z / g;
        let dz_dot_dz = -abs_v * inv_g;
        let dz_dot_dv = 1.0 - z * inv_g * (sgn - abs_v * dg * inv_g);
        let (s1, ds1) = self.damping(v);
        FrictionEval {
            z_dot,
            torque: self.sigma_0 * z + s1 * z_dot + self.sigma_2 * v,
            dz_dot_dv,
            dz_dot_dz,
            dtorque_dv: ds1 * z_dot + s1 * dz_dot_dv + self.sigma_2,
            dtorque_dz: self.sigma_0 + s1 * dz_dot_dz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_violates_the_passivity_bound() {
        let p = LuGreParams::default();
        let bound = p.passivity_bound();
        assert!((bound - 0.0644 * 0.03 / 0.0364).abs() < 1e-15);
        assert!((bound - 0.053).abs() < 1e-3);
        assert!(p.sigma_1 > bound);
    }

    #[test]
    fn steady_state_z_makes_the_bristles_stationary_and_gives_eq_13() {
        for vd in [false, true] {
            let p = LuGreParams { velocity_dependent_damping: vd, ..Default::default() };
            for v in [-2.0, -0.3, -0.05, -1e-3, 1e-3, 0.02, 0.2, 1.7] {
                let f = p.evaluate(v, p.steady_state_z(v));
                assert!(f.z_dot.abs() < 1e-15);
                let eq13 = p.steady_state_torque(v);
                assert!((f.torque - eq13).abs() < 1e-14 * eq13.abs().max(1.0));
                assert_eq!(p.rate_and_torque(v, p.steady_state_z(v)), (f.z_dot, f.torque));
            }
        }
    }

    #[test]
    fn partials_match_central_differences() {
        for vd in [false, true] {
            let p = LuGreParams { velocity_dependent_damping: vd, ..Default::default() };
            for (v, z) in [(0.2, 5e-5), (-0.03, -1e-4), (0.7, -2e-5), (-1.3, 9e-5)] {
                let f = p.evaluate(v, z);
                let (hv, hz) = (1e-7, 1e-10);
                let fv = |dv: f64| p.evaluate(v + dv, z);
                let fz = |dz: f64| p.evaluate(v, z + dz);
                let num_zv = (fv(hv).z_dot - fv(-hv).z_dot) / (2.0 * hv);
                let num_tv = (fv(hv).torque - fv(-hv).torque) / (2.0 * hv);
                let num_zz = (fz(hz).z_dot - fz(-hz).z_dot) / (2.0 * hz);
                let num_tz = (fz(hz).torque - fz(-hz).torque) / (2.0 * hz);
                assert!((num_zv - f.dz_dot_dv).abs() < 1e-6 * f.dz_dot_dv.abs().max(1.0));
                assert!((num_tv - f.dtorque_dv).abs() < 1e-6 * f.dtorque_dv.abs().max(1.0));
                assert!((num_zz - f.dz_dot_dz).abs() < 1e-6 * f.dz_dot_dz.abs().max(1.0));
                assert!((num_tz - f.dtorque_dz).abs() < 1e-6 * f.dtorque_dz.abs().max(1.0));
            }
        }
    }

    #[test]
    fn disabled_friction_is_zero() {
        let p = LuGreParams { enabled: false, ..Default::default() };
        assert_eq!(p.evaluate(0.3, 1e-4), FrictionEval::default());
        assert_eq!(p.steady_state_torque(0.3), 0.0);
    }
}
