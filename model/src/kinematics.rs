//! Frames, rotations and unbalance torques (eqs 1-7).
//!
//! Base B (x forward, y starboard, z down), azimuth gimbal A (rotated by psi about z_B),
//! elevation gimbal E (rotated by theta about y_A). `R_X^Y` maps X coordinates into Y
//! coordinates. The base acceleration `a_B` includes gravity (`[0, 0, g]` at rest).

use crate::params::UnbalanceParams;
use nalgebra::{Matrix3, RowVector3, Vector3};

/// R_B^A(psi), eq 1.
pub fn rot_base_to_azimuth(psi: f64) -> Matrix3<f64> {
    let (s, c) = psi.sin_cos();
    azimuth_rotation(s, c)
}

/// R_B^A from sin(psi), cos(psi).
fn azimuth_rotation(s: f64, c: f64) -> Matrix3<f64> {
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// R_A^E(theta), eq 2.
pub fn rot_azimuth_to_elevation(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// R_B^E(psi, theta) = R_A^E R_B^A, written out as eq 3.
pub fn rot_base_to_elevation(psi: f64, theta: f64) -> Matrix3<f64> {
    Pose::new(psi, theta).rot_base_to_elevation()
}

/// Sines and cosines of the joint angles, computed once per evaluation of the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub sin_psi: f64,
    pub cos_psi: f64,
    pub sin_theta: f64,
    pub cos_theta: f64,
}

impl Pose {
    pub fn new(psi: f64, theta: f64) -> Self {
        let (sin_psi, cos_psi) = psi.sin_cos();
        let (sin_theta, cos_theta) = theta.sin_cos();
        Self { sin_psi, cos_psi, sin_theta, cos_theta }
    }

    /// R_B^A(psi), eq 1.
    pub fn rot_base_to_azimuth(&self) -> Matrix3<f64> {
        azimuth_rotation(self.sin_psi, self.cos_psi)
    }

    /// R_B^E(psi, theta), eq 3.
    pub fn rot_base_to_elevation(&self) -> Matrix3<f64> {
        let (sp, cp, st, ct) = (self.sin_psi, self.cos_psi, self.sin_theta, self.cos_theta);
        Matrix3::new(cp * ct, ct * sp, -st, -sp, cp, 0.0, cp * st, sp * st, ct)
    }

    /// a_A = R_B^A a_B (eq 4).
    fn to_azimuth(self, a_b: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = (self.sin_psi, self.cos_psi);
        Vector3::new(c * a_b.x + s * a_b.y, -s * a_b.x + c * a_b.y, a_b.z)
    }

    /// x and z of R_A^E a_A (eq 5 from eq 4): the y component is unchanged.
    fn to_elevation_xz(self, a_a: &Vector3<f64>) -> (f64, f64) {
        let (s, c) = (self.sin_theta, self.cos_theta);
        (c * a_a.x - s * a_a.z, s * a_a.x + c * a_a.z)
    }
}

/// A pose with its angles, from which nearby poses follow by the angle-addition formulas:
/// the integrator's stages all lie within a step of one state, so their sines and cosines
/// need no libm call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    psi: f64,
    theta: f64,
    pose: Pose,
}

/// Largest angle increment [rad] taken by series; beyond it [`Anchor::pose`] calls libm.
/// Within one 5 ms co-simulation step the angles move by rate times 5 ms, a few mrad.
const MAX_INCREMENT: f64 = 0.01;

/// (sin d, cos d) by their Taylor series, for |d| <= MAX_INCREMENT: the first omitted terms,
/// d^7/7! and d^8/8!, are below 2e-18, under a fiftieth of an ulp of 1.
fn sin_cos_small(d: f64) -> (f64, f64) {
    let d2 = d * d;
    let s = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0));
    let c = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
    (s, c)
}

impl Anchor {
    pub fn new(psi: f64, theta: f64) -> Self {
        Self { psi, theta, pose: Pose::new(psi, theta) }
    }

    /// The anchor's own pose.
    pub fn at_anchor(&self) -> &Pose {
        &self.pose
    }

    /// Whether the anchor lies at (psi, theta) exactly, bit for bit.
    pub fn is_at(&self, psi: f64, theta: f64) -> bool {
        self.psi.to_bits() == psi.to_bits() && self.theta.to_bits() == theta.to_bits()
    }

    /// The pose at (psi, theta): sin(a + d) = sin a cos d + cos a sin d and
    /// cos(a + d) = cos a cos d - sin a sin d, within a few ulps of libm.
    pub fn pose(&self, psi: f64, theta: f64) -> Pose {
        let (dp, dt) = (psi - self.psi, theta - self.theta);
        if !(dp.abs() <= MAX_INCREMENT && dt.abs() <= MAX_INCREMENT) {
            return Pose::new(psi, theta);
        }
        let p = &self.pose;
        let (sp, cp) = sin_cos_small(dp);
        let (st, ct) = sin_cos_small(dt);
        Pose {
            sin_psi: p.sin_psi * cp + p.cos_psi * sp,
            cos_psi: p.cos_psi * cp - p.sin_psi * sp,
            sin_theta: p.sin_theta * ct + p.cos_theta * st,
            cos_theta: p.cos_theta * ct - p.sin_theta * st,
        }
    }
}

/// Unbalance torques about the two joint axes [N.m], and their partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnbalanceTorques {
    /// T_Az of eq 7, about z_A.
    pub az: f64,
    /// T_Ey of eq 6, about y_E.
    pub el: f64,
    /// d(az, el)/d psi.
    pub d_psi: [f64; 2],
    /// d(az, el)/d theta.
    pub d_theta: [f64; 2],
    /// d az / d a_B and d el / d a_B (the torques are linear in a_B).
    pub d_a_az: RowVector3<f64>,
    pub d_a_el: RowVector3<f64>,
}

impl UnbalanceParams {
    /// First moment p = m_A r_A + m_E r_EA(theta) in A coordinates, r_EA = (R_A^E)^T r_E:
    /// (p_x, p_y) and d p_x / d theta (p_y does not depend on theta).
    fn azimuth_moment(&self, pose: &Pose) -> (f64, f64, f64) {
        let (s, c) = (pose.sin_theta, pose.cos_theta);
        let r = &self.r_e;
        (
            self.m_a * self.r_a.x + self.m_e * (c * r.x + s * r.z),
            self.m_a * self.r_a.y + self.m_e * r.y,
            self.m_e * (-s * r.x + c * r.z),
        )
    }

    /// (T_Az, T_Ey) [N.m] at `pose` under base acceleration `a_b` [m/s2, base frame,
    /// gravity included]: eqs 4-7,
    /// T_Ey = m_E (r_Ez a_Ex - r_Ex a_Ez), T_Az = (p x a_A)_z = p_x a_Ay - p_y a_Ax.
    pub fn torque_values(&self, pose: &Pose, a_b: &Vector3<f64>) -> (f64, f64) {
        let a_a = pose.to_azimuth(a_b);
        let (a_ex, a_ez) = pose.to_elevation_xz(&a_a);
        let (p_x, p_y, _) = self.azimuth_moment(pose);
        (p_x * a_a.y - p_y * a_a.x, self.m_e * (self.r_e.z * a_ex - self.r_e.x * a_ez))
    }

    /// The torques at joint angles (psi, theta) [rad] with their partial derivatives.
    pub fn torques(&self, psi: f64, theta: f64, a_b: &Vector3<f64>) -> UnbalanceTorques {
        self.torques_at(&Pose::new(psi, theta), a_b)
    }

    /// [`Self::torques`] at a precomputed pose.
    pub fn torques_at(&self, pose: &Pose, a_b: &Vector3<f64>) -> UnbalanceTorques {
        let (sp, cp, st, ct) = (pose.sin_psi, pose.cos_psi, pose.sin_theta, pose.cos_theta);
        let a_a = pose.to_azimuth(a_b);
        let (a_ex, a_ez) = pose.to_elevation_xz(&a_a);
        let (p_x, p_y, dp_x) = self.azimuth_moment(pose);
        let (m, r) = (self.m_e, &self.r_e);
        // d a_A / d psi = (a_Ay, -a_Ax, 0); d(a_Ex, a_Ez)/d theta = (-a_Ez, a_Ex).
        UnbalanceTorques {
            az: p_x * a_a.y - p_y * a_a.x,
            el: m * (r.z * a_ex - r.x * a_ez),
            d_psi: [-(p_x * a_a.x + p_y * a_a.y), m * (r.z * ct - r.x * st) * a_a.y],
            d_theta: [dp_x * a_a.y, -m * (r.z * a_ez + r.x * a_ex)],
            d_a_az: RowVector3::new(-p_y * cp - p_x * sp, -p_y * sp + p_x * cp, 0.0),
            d_a_el: RowVector3::new(cp * ct, ct * sp, -st) * (m * r.z)
                - RowVector3::new(cp * st, sp * st, ct) * (m * r.x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const ANGLES: [f64; 7] = [-3.0, -1.2, -0.3, 0.0, 0.4, 1.5, 2.9];

    #[test]
    fn poses_near_an_anchor_match_libm() {
        for &a in &ANGLES {
            let anchor = Anchor::new(a, -a);
            assert_eq!(anchor.pose(a, -a), Pose::new(a, -a));
            for d in [1e-12, -3e-7, 1e-4, -2e-3, 0.007, -0.00999, 0.01, 0.03, -0.0999, 0.25, -4.0, f64::NAN] {
                let (near, libm) = (anchor.pose(a + d, -a + d), Pose::new(a + d, -a + d));
                let diff = [
                    near.sin_psi - libm.sin_psi,
                    near.cos_psi - libm.cos_psi,
                    near.sin_theta - libm.sin_theta,
                    near.cos_theta - libm.cos_theta,
                ];
                if d.is_nan() {
                    assert!(diff.iter().all(|x| x.is_nan()));
                } else {
                    assert!(diff.iter().all(|x| x.abs() <= 4.0 * f64::EPSILON), "a {a}, d {d}: {diff:?}");
                }
            }
        }
    }

    #[test]
    fn eq3_is_the_product_of_eqs_1_and_2_and_rotations_are_orthonormal() {
        for &psi in &ANGLES {
            for &theta in &ANGLES {
                let product = rot_azimuth_to_elevation(theta) * rot_base_to_azimuth(psi);
                let r = rot_base_to_elevation(psi, theta);
                assert!((product - r).norm() < 1e-15, "eq 3 differs from R_A^E R_B^A");
                for m in [rot_base_to_azimuth(psi), rot_azimuth_to_elevation(theta), r] {
                    assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-15);
                    assert!((m.determinant() - 1.0).abs() < 1e-15);
                }
            }
        }
    }

    #[test]
    fn positive_angles_turn_right_and_up() {
        // Azimuth right for positive psi: the forward axis x_A points to starboard (+y_B).
        let x_a_in_b = rot_base_to_azimuth(PI / 2.0).transpose() * Vector3::x();
        assert!((x_a_in_b - Vector3::y()).norm() < 1e-15);
        // Elevation up for positive theta: x_E points up, i.e. to -z_B (z down).
        let x_e_in_b = rot_base_to_elevation(0.0, PI / 2.0).transpose() * Vector3::x();
        assert!((x_e_in_b + Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn gravity_gives_eq_15() {
        let g = 9.81;
        let u = UnbalanceParams { m_e: 3.0, r_e: Vector3::new(1.3e-3, 0.7e-3, 2.1e-3), ..Default::default() };
        for &psi in &ANGLES {
            for &theta in &ANGLES {
                let t = u.torques(psi, theta, &Vector3::new(0.0, 0.0, g));
                let eq15 = -u.m_e * g * (u.r_e.z * theta.sin() + u.r_e.x * theta.cos());
                assert!((t.el - eq15).abs() < 1e-15, "eq 15 at theta={theta}");
                // Gravity is along the azimuth axis: it exerts no azimuth torque.
                assert!(t.az.abs() < 1e-15);
            }
        }
    }

    #[test]
    fn azimuth_torque_is_the_cross_product_of_eq_7() {
        let u = UnbalanceParams {
            m_e: 3.0,
            r_e: Vector3::new(1e-3, -2e-3, 3e-3),
            m_a: 5.0,
            r_a: Vector3::new(-4e-3, 5e-3, 1e-3),
        };
        let a_b = Vector3::new(1.5, -2.0, 9.81 + 3.0);
        for &psi in &ANGLES {
            for &theta in &ANGLES {
                let a_a = rot_base_to_azimuth(psi) * a_b;
                let r_ea = rot_azimuth_to_elevation(theta).transpose() * u.r_e;
                let expected = (u.r_a.cross(&(a_a * u.m_a))).z + (r_ea.cross(&(a_a * u.m_e))).z;
                let a_e = rot_base_to_elevation(psi, theta) * a_b;
                let expected_el = u.r_e.cross(&(a_e * u.m_e)).y;
                let t = u.torques(psi, theta, &a_b);
                assert!((t.az - expected).abs() < 1e-15);
                assert!((t.el - expected_el).abs() < 1e-15);
                let (az, el) = u.torque_values(&Pose::new(psi, theta), &a_b);
                assert!((az - expected).abs() < 1e-15 && (el - expected_el).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn partial_derivatives_match_central_differences() {
        let u = UnbalanceParams {
            m_e: 3.0,
            r_e: Vector3::new(1e-3, -2e-3, 3e-3),
            m_a: 5.0,
            r_a: Vector3::new(-4e-3, 5e-3, 1e-3),
        };
        let a = Vector3::new(1.5, -2.0, 12.0);
        let (psi, theta) = (0.7, -0.4);
        let h = 1e-6;
        let t = u.torques(psi, theta, &a);
        let dp = |f: &dyn Fn(&UnbalanceTorques) -> f64, p: f64, q: f64, aa: Vector3<f64>| f(&u.torques(p, q, &aa));
        let az = |t: &UnbalanceTorques| t.az;
        let el = |t: &UnbalanceTorques| t.el;
        for (k, f) in [az, el].iter().enumerate() {
            let d_psi = (dp(f, psi + h, theta, a) - dp(f, psi - h, theta, a)) / (2.0 * h);
            let d_theta = (dp(f, psi, theta + h, a) - dp(f, psi, theta - h, a)) / (2.0 * h);
            assert!((d_psi - t.d_psi[k]).abs() < 1e-9);
            assert!((d_theta - t.d_theta[k]).abs() < 1e-9);
            for i in 0..3 {
                let mut ap = a;
                ap[i] += 1.0;
                let slope = dp(f, psi, theta, ap) - dp(f, psi, theta, a);
                let analytic = if k == 0 { t.d_a_az[i] } else { t.d_a_el[i] };
                assert!((slope - analytic).abs() < 1e-15);
            }
        }
    }
}
