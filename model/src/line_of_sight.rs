//! The line of sight: the direction of the elevation gimbal's x axis x_E (the camera's
//! boresight) and its inertial rates about y_E and z_E, what smears an image.
//!
//! x_E in base coordinates is the first row of R_B^E (eq 3), (R_B^E)^T (1, 0, 0); a frame C
//! mapping the reference axes into base coordinates gives l = C^T (R_B^E)^T (1, 0, 0) in the
//! reference axes (x forward, y right, z down). The elevation gimbal's angular velocity in E is
//! R_A^E (R_B^A w_B + dpsi/dt z_A) + dtheta/dt y_E: its y component is Omega_el, its z component
//! sin(theta) (R_B^A w_B)_x + cos(theta) Omega_az.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The line of sight's direction and inertial rates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LineOfSight {
    /// Azimuth atan2(l_y, l_x) [rad].
    pub az: f64,
    /// Elevation atan2(-l_z, hypot(l_x, l_y)) [rad], positive up.
    pub el: f64,
    /// Inertial rate about y_E [rad/s]: Omega_el.
    pub omega_el: f64,
    /// Inertial rate about z_E [rad/s] (cross-elevation).
    pub omega_xel: f64,
}

/// The gimbal's joint angles and inertial rates, and the base's rate, the line of sight
/// depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pointing {
    pub psi: f64,
    pub theta: f64,
    pub omega_az: f64,
    pub omega_el: f64,
    /// w_B [rad/s], base coordinates.
    pub w_b: Vector3<f64>,
}

/// Number of the line of sight's arguments: psi, theta, Omega_az, Omega_el, w_B (x, y, z).
pub const N_POINTING: usize = 7;

/// d(az, el, omega_el, omega_xel) / d(psi, theta, Omega_az, Omega_el, w_B), row per output.
pub type Partials = [[f64; N_POINTING]; 4];

impl LineOfSight {
    /// The line of sight of `p`, its direction in the axes `c` maps into base coordinates.
    pub fn of(p: &Pointing, c: &Matrix3<f64>) -> Self {
        let l = direction(p, c);
        Self {
            az: l.y.atan2(l.x),
            el: (-l.z).atan2(l.x.hypot(l.y)),
            omega_el: p.omega_el,
            omega_xel: cross_elevation_rate(p),
        }
    }

    /// The partial derivatives of [`LineOfSight::of`] by `p` (`c` is a parameter).
    pub fn partials(p: &Pointing, c: &Matrix3<f64>) -> Partials {
        let (sp, cp) = p.psi.sin_cos();
        let (st, ct) = p.theta.sin_cos();
        let l = direction(p, c);
        let ct_ = c.transpose();
        let dl_dpsi = ct_ * Vector3::new(-sp * ct, cp * ct, 0.0);
        let dl_dtheta = ct_ * Vector3::new(-cp * st, -sp * st, -ct);
        let h2 = l.x * l.x + l.y * l.y;
        let h = h2.sqrt();
        // d atan2(l_y, l_x) and d atan2(-l_z, h), with |l| = 1.
        let d_az = |d: Vector3<f64>| (l.x * d.y - l.y * d.x) / h2;
        let d_el = |d: Vector3<f64>| {
            let dh = (l.x * d.x + l.y * d.y) / h;
            (-h * d.z + l.z * dh) / (h2 + l.z * l.z)
        };
        let w_a_x = cp * p.w_b.x + sp * p.w_b.y;
        [
            [d_az(dl_dpsi), d_az(dl_dtheta), 0.0, 0.0, 0.0, 0.0, 0.0],
            [d_el(dl_dpsi), d_el(dl_dtheta), 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [st * (-sp * p.w_b.x + cp * p.w_b.y), ct * w_a_x - st * p.omega_az, ct, 0.0, st * cp, st * sp, 0.0],
        ]
    }
}

/// The line of sight's inertial rate about z_E [rad/s]: sin(theta) (R_B^A w_B)_x + cos(theta) Omega_az
/// (what a gyro on the payload about z_E reads).
pub fn cross_elevation_rate(p: &Pointing) -> f64 {
    let (sp, cp) = p.psi.sin_cos();
    let (st, ct) = p.theta.sin_cos();
    st * (cp * p.w_b.x + sp * p.w_b.y) + ct * p.omega_az
}

/// l = C^T (R_B^E)^T (1, 0, 0).
fn direction(p: &Pointing, c: &Matrix3<f64>) -> Vector3<f64> {
    let (sp, cp) = p.psi.sin_cos();
    let (st, ct) = p.theta.sin_cos();
    c.transpose() * Vector3::new(cp * ct, sp * ct, -st)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{rot_azimuth_to_elevation, rot_base_to_azimuth, rot_base_to_elevation};

    fn pointing() -> Pointing {
        Pointing { psi: 0.7, theta: -0.4, omega_az: 0.3, omega_el: -0.2, w_b: Vector3::new(0.05, -0.08, 0.11) }
    }

    fn turned() -> Matrix3<f64> {
        // A mount rolled, pitched and yawed (Z-Y-X): R_x(0.2) R_y(-0.3) R_z(0.4).
        let (s, c) = 0.2_f64.sin_cos();
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c) * rot_azimuth_to_elevation(-0.3) * rot_base_to_azimuth(0.4)
    }

    #[test]
    fn in_the_base_axes_the_line_of_sight_points_at_the_joint_angles() {
        // Positive psi turns right, positive theta up: the line of sight is (psi, theta).
        for (psi, theta) in [(0.0, 0.0), (0.7, 0.3), (-2.0, -0.5), (3.0, 1.2)] {
            let p = Pointing { psi, theta, ..pointing() };
            let los = LineOfSight::of(&p, &Matrix3::identity());
            assert!((los.az - psi).abs() < 1e-15 && (los.el - theta).abs() < 1e-15, "{los:?}");
        }
        // A mount yawed by 0.5 rad right adds 0.5 rad to the azimuth in body axes.
        let los = LineOfSight::of(&pointing(), &rot_base_to_azimuth(0.5));
        assert!((los.az - 1.2).abs() < 1e-15 && (los.el + 0.4).abs() < 1e-15, "{los:?}");
    }

    #[test]
    fn the_rates_are_the_elevation_gimbals_angular_velocity_about_y_e_and_z_e() {
        // w_E = R_A^E (R_B^A w_B + dpsi/dt z_A) + dtheta/dt y_E with the joint rates of the
        // contract: dpsi/dt = Omega_az - w_Bz, dtheta/dt = Omega_el - (R_B^A w_B)_y.
        let p = pointing();
        let w_a = rot_base_to_azimuth(p.psi) * p.w_b;
        let psi_dot = p.omega_az - p.w_b.z;
        let theta_dot = p.omega_el - w_a.y;
        let w_e = rot_azimuth_to_elevation(p.theta) * (w_a + Vector3::z() * psi_dot) + Vector3::y() * theta_dot;
        let los = LineOfSight::of(&p, &turned());
        assert!((los.omega_el - w_e.y).abs() < 1e-15);
        assert!((los.omega_xel - w_e.z).abs() < 1e-15);
    }

    #[test]
    fn the_rates_are_the_finite_difference_of_the_direction_in_inertial_space() {
        // Carry the base's attitude along with w_B over a short time and difference the
        // boresight in inertial axes: its rate of turn about y_E and z_E.
        let p = pointing();
        let (psi_dot, theta_dot) = (p.omega_az - p.w_b.z, p.omega_el - (rot_base_to_azimuth(p.psi) * p.w_b).y);
        let dt = 1e-6;
        // Inertial axes: the base's at t = 0; the base turns at the constant w_B (in its own
        // axes), so a vector v fixed in the base has inertial coordinates exp([w_B t]x) v.
        let boresight = |t: f64| {
            let (psi, theta) = (p.psi + psi_dot * t, p.theta + theta_dot * t);
            let in_base = rot_base_to_elevation(psi, theta).transpose() * Vector3::x();
            nalgebra::Rotation3::new(p.w_b * t) * in_base
        };
        let (a, b) = (boresight(-dt), boresight(dt));
        let rate = (b - a) / (2.0 * dt);
        // The boresight's inertial rate is w_E x x_E = (0, w_Ez, -w_Ey) in E: project on E's
        // axes at t = 0 (inertial = base at t = 0).
        let e = rot_base_to_elevation(p.psi, p.theta);
        let rate_e = e * rate;
        let los = LineOfSight::of(&p, &Matrix3::identity());
        assert!(rate_e.x.abs() < 1e-9, "{rate_e:?}");
        assert!((rate_e.y - los.omega_xel).abs() < 1e-8, "{rate_e:?} {los:?}");
        assert!((-rate_e.z - los.omega_el).abs() < 1e-8, "{rate_e:?} {los:?}");
    }

    #[test]
    fn the_partials_match_central_differences() {
        let c = turned();
        let p = pointing();
        let j = LineOfSight::partials(&p, &c);
        let h = 1e-6;
        let value = |p: &Pointing| {
            let l = LineOfSight::of(p, &c);
            [l.az, l.el, l.omega_el, l.omega_xel]
        };
        for k in 0..N_POINTING {
            let shifted = |d: f64| {
                let mut q = p;
                match k {
                    0 => q.psi += d,
                    1 => q.theta += d,
                    2 => q.omega_az += d,
                    3 => q.omega_el += d,
                    _ => q.w_b[k - 4] += d,
                }
                value(&q)
            };
            let (up, down) = (shifted(h), shifted(-h));
            for (r, row) in j.iter().enumerate() {
                let fd = (up[r] - down[r]) / (2.0 * h);
                assert!((fd - row[k]).abs() < 1e-8, "d{r}/d{k}: {fd} vs {}", row[k]);
            }
        }
    }
}
