//! The gimbal mounted in an aircraft: the base's motion (a_B in the paper's sign, w_B, both in
//! base axes, as [`crate::carrier`] takes them) from the aircraft's motion at its reference
//! point in body axes, the lever arm to the gimbal's origin and the mount's orientation.
//!
//! Body axes x forward, y right, z down. For a point P fixed in the rigid airframe at `r` from
//! the reference point, the inertial acceleration is a_P = a + dw x r + w x (w x r) (all in
//! body axes: the body-frame derivative of w is its inertial one, as w x w = 0), so the
//! specific force an accelerometer at P reads is f_P = f + dw x r + w x (w x r). The paper's
//! a_B is gravity minus acceleration, the negative of the specific force: (0, 0, g) at rest.
//! The base turns with the airframe, so its rate is the body rate in base axes.

use crate::carrier::CarrierState;
use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// Where the base's motion comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CarrierFrame {
    /// The base's motion is given directly.
    #[default]
    Base,
    /// The base's motion follows from the aircraft's through [`Mount::base_motion`].
    Aircraft,
}

impl CarrierFrame {
    /// In code order: 0 base, 1 aircraft.
    pub const ALL: [CarrierFrame; 2] = [CarrierFrame::Base, CarrierFrame::Aircraft];
}

/// The aircraft's motion at its reference point, in body axes, and the structure's vibration
/// at the mount.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AircraftMotion {
    /// Specific force f [m/s2] (what an accelerometer reads: (0, 0, -g) at rest and level).
    pub f: Vector3<f64>,
    /// Body rates w = (p, q, r) [rad/s].
    pub w: Vector3<f64>,
    /// Body angular acceleration dw/dt [rad/s2].
    pub dw: Vector3<f64>,
    /// Extra specific force at the mount [m/s2], in base axes (the structure's vibration).
    pub f_mount: Vector3<f64>,
}

impl AircraftMotion {
    /// An aircraft at rest and level under gravity `g` [m/s2].
    pub fn at_rest(g: f64) -> Self {
        Self { f: Vector3::new(0.0, 0.0, -g), ..Self::zero() }
    }

    /// Every component zero (also the rate of a motion that does not change).
    pub fn zero() -> Self {
        Self { f: Vector3::zeros(), w: Vector3::zeros(), dw: Vector3::zeros(), f_mount: Vector3::zeros() }
    }

    /// The components as one vector in [`MountJacobian`]'s column order: f, w, dw, f_mount.
    pub fn as_vector(&self) -> SMatrix<f64, N_AIRCRAFT, 1> {
        let mut v = SMatrix::<f64, N_AIRCRAFT, 1>::zeros();
        for (k, part) in [self.f, self.w, self.dw, self.f_mount].iter().enumerate() {
            v.fixed_rows_mut::<3>(3 * k).copy_from(part);
        }
        v
    }
}

/// Number of scalar aircraft inputs: f, w, dw, f_mount.
pub const N_AIRCRAFT: usize = 12;

/// The partial derivatives of the base's motion by the aircraft's, columns f, w, dw, f_mount.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MountJacobian {
    pub da_b: SMatrix<f64, 3, N_AIRCRAFT>,
    pub dw_b: SMatrix<f64, 3, N_AIRCRAFT>,
}

/// The gimbal's mount in the airframe.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mount {
    /// The gimbal's origin relative to the reference point, body axes [m].
    pub r: Vector3<f64>,
    /// The base frame relative to the body axes, Z-Y-X (yaw, then pitch, then roll) [rad].
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

/// The frame rotation about x by `phi`, of the form of eqs (1)-(2).
pub fn rot_x(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// [v]x: the matrix with [v]x u = v x u.
fn cross_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The aerospace Z-Y-X (yaw, pitch, roll) frame rotation R_x(roll) R_y(pitch) R_z(yaw), of the
/// form of eqs (1)-(2) (R_z is eq 1's matrix, R_y eq 2's): the mount's C, the navigation's C_N.
pub fn zyx(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    rot_x(roll) * crate::kinematics::rot_azimuth_to_elevation(pitch) * crate::kinematics::rot_base_to_azimuth(yaw)
}

impl Mount {
    /// C = R_x(roll) R_y(pitch) R_z(yaw) ([`zyx`]): body coordinates into base coordinates.
    pub fn body_to_base(&self) -> Matrix3<f64> {
        zyx(self.roll, self.pitch, self.yaw)
    }

    /// a_B = -(C f_P + f_mount) with f_P = f + dw x r + w x (w x r), and w_B = C w.
    pub fn base_motion(&self, m: &AircraftMotion) -> CarrierState {
        let c = self.body_to_base();
        let f_p = m.f + m.dw.cross(&self.r) + m.w.cross(&m.w.cross(&self.r));
        CarrierState { a_b: -(c * f_p + m.f_mount), w_b: c * m.w }
    }

    /// d(a_B, w_B) / d(f, w, dw, f_mount) at `m` (the transform is linear but for w x (w x r)).
    pub fn jacobian(&self, m: &AircraftMotion) -> MountJacobian {
        let c = self.body_to_base();
        let r = self.r;
        // d(w x (w x r))/dw of w (w.r) - r (w.w).
        let centripetal = Matrix3::identity() * m.w.dot(&r) + m.w * r.transpose() - 2.0 * r * m.w.transpose();
        let mut da_b = SMatrix::<f64, 3, N_AIRCRAFT>::zeros();
        da_b.fixed_columns_mut::<3>(0).copy_from(&-c);
        da_b.fixed_columns_mut::<3>(3).copy_from(&(-c * centripetal));
        // dw x r = -[r]x dw.
        da_b.fixed_columns_mut::<3>(6).copy_from(&(c * cross_matrix(&r)));
        da_b.fixed_columns_mut::<3>(9).copy_from(&-Matrix3::identity());
        let mut dw_b = SMatrix::<f64, 3, N_AIRCRAFT>::zeros();
        dw_b.fixed_columns_mut::<3>(3).copy_from(&c);
        MountJacobian { da_b, dw_b }
    }

    /// The base's rate of change when the aircraft's inputs change at `rate` (first order:
    /// a master's input derivatives extrapolate linearly).
    pub fn base_rate(&self, m: &AircraftMotion, rate: &AircraftMotion) -> CarrierState {
        let j = self.jacobian(m);
        let d = rate.as_vector();
        CarrierState { a_b: j.da_b * d, w_b: j.dw_b * d }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const G: f64 = 9.81;

    fn close(a: Vector3<f64>, b: Vector3<f64>) {
        assert!((a - b).norm() < 1e-12 * (1.0 + b.norm()), "{a:?} != {b:?}");
    }

    fn rest() -> AircraftMotion {
        AircraftMotion::at_rest(G)
    }

    #[test]
    fn at_rest_and_level_the_base_sees_gravity_down() {
        let b = Mount::default().base_motion(&rest());
        assert_eq!(b, CarrierState::at_rest(G));
    }

    #[test]
    fn a_quarter_turn_about_each_axis_permutes_the_axes() {
        // A body vector along each axis, and where it lands in base axes after a frame
        // rotation of +90 deg: the base's axes are the body's turned by +90 deg.
        let w = Vector3::new(0.1, 0.2, 0.3);
        let m = AircraftMotion { w, ..rest() };
        let cases = [
            // roll: y_B = z_b, z_B = -y_b.
            (Mount { roll: FRAC_PI_2, ..Default::default() }, Vector3::new(0.1, 0.3, -0.2), Vector3::new(0.0, G, 0.0)),
            // pitch: x_B = -z_b, z_B = x_b.
            (
                Mount { pitch: FRAC_PI_2, ..Default::default() },
                Vector3::new(-0.3, 0.2, 0.1),
                Vector3::new(-G, 0.0, 0.0),
            ),
            // yaw: x_B = y_b, y_B = -x_b.
            (Mount { yaw: FRAC_PI_2, ..Default::default() }, Vector3::new(0.2, -0.1, 0.3), Vector3::new(0.0, 0.0, G)),
        ];
        for (mount, w_b, a_b) in cases {
            let b = mount.base_motion(&m);
            close(b.w_b, w_b);
            close(b.a_b, a_b);
        }
    }

    #[test]
    fn a_lever_arm_under_constant_rate_adds_the_centripetal_acceleration() {
        // Yawing at r = 2 rad/s, a point 3 m forward moves on a circle: acceleration w^2 d
        // towards the reference point (aft), so it reads a specific force -12 m/s2 along x
        // and a_B = -f_P has +12 along x.
        let mount = Mount { r: Vector3::new(3.0, 0.0, 0.0), ..Default::default() };
        let m = AircraftMotion { w: Vector3::new(0.0, 0.0, 2.0), ..rest() };
        close(mount.base_motion(&m).a_b, Vector3::new(12.0, 0.0, G));
        // Rolling at p = 1 rad/s, a point 0.8 m below: w^2 d up, f_P = (0, 0, -g - 0.8).
        let mount = Mount { r: Vector3::new(0.0, 0.0, 0.8), ..Default::default() };
        let m = AircraftMotion { w: Vector3::new(1.0, 0.0, 0.0), ..rest() };
        close(mount.base_motion(&m).a_b, Vector3::new(0.0, 0.0, G + 0.8));
    }

    #[test]
    fn a_lever_arm_under_angular_acceleration_adds_the_tangential_acceleration() {
        // Yaw acceleration 5 rad/s2 at rest, a point 2 m forward accelerates to the right at
        // 10 m/s2: f_P = (0, 10, -g), a_B = (0, -10, g).
        let mount = Mount { r: Vector3::new(2.0, 0.0, 0.0), ..Default::default() };
        let m = AircraftMotion { dw: Vector3::new(0.0, 0.0, 5.0), ..rest() };
        close(mount.base_motion(&m).a_b, Vector3::new(0.0, -10.0, G));
        // Pitch acceleration 4 rad/s2, a point 0.5 m below: dw x r = (0.5 q', 0, 0) forward.
        let mount = Mount { r: Vector3::new(0.0, 0.0, 0.5), ..Default::default() };
        let m = AircraftMotion { dw: Vector3::new(0.0, 4.0, 0.0), ..rest() };
        close(mount.base_motion(&m).a_b, Vector3::new(-2.0, 0.0, G));
    }

    #[test]
    fn a_turret_mounted_upside_down_sees_gravity_up_and_rates_mirrored() {
        // Rolled 180 deg: y_B = -y_b, z_B = -z_b; gravity points along -z_B.
        let mount = Mount { roll: std::f64::consts::PI, ..Default::default() };
        let m = AircraftMotion { w: Vector3::new(0.1, 0.2, 0.3), f_mount: Vector3::new(0.0, 0.0, 1.5), ..rest() };
        let b = mount.base_motion(&m);
        close(b.a_b, Vector3::new(0.0, 0.0, -G - 1.5));
        close(b.w_b, Vector3::new(0.1, -0.2, -0.3));
    }

    #[test]
    fn gravity_at_a_banked_and_pitched_attitude() {
        // Unaccelerated flight at bank phi and pitch theta: the accelerometer reads -g
        // resolved in body axes, f = -g (-sin theta, sin phi cos theta, cos phi cos theta);
        // the mount aligned with the body sees a_B = -f.
        let (phi, theta) = (0.4_f64, -0.25_f64);
        let down = Vector3::new(-theta.sin(), phi.sin() * theta.cos(), phi.cos() * theta.cos());
        let m = AircraftMotion { f: -G * down, ..rest() };
        close(Mount::default().base_motion(&m).a_b, G * down);
        // Any mount: C is a rotation, and the base sees the same gravity in its own axes.
        let mount = Mount { roll: 0.3, pitch: -0.7, yaw: 1.1, ..Default::default() };
        let c = mount.body_to_base();
        assert!((c.transpose() * c - Matrix3::identity()).norm() < 1e-15);
        close(mount.base_motion(&m).a_b, c * G * down);
        // C in Z-Y-X order is the attitude matrix of aerospace: a base rolled by phi and
        // pitched by theta in a level aircraft sees gravity as the banked aircraft above.
        let attitude = Mount { roll: phi, pitch: theta, ..Default::default() };
        close(attitude.base_motion(&rest()).a_b, G * down);
    }

    #[test]
    fn the_jacobian_matches_central_differences_and_the_rate_is_it_applied() {
        let mount = Mount { r: Vector3::new(2.5, -0.3, 0.8), roll: 0.2, pitch: -0.4, yaw: 0.9 };
        let m = AircraftMotion {
            f: Vector3::new(0.3, -0.2, -9.5),
            w: Vector3::new(0.4, -0.6, 0.7),
            dw: Vector3::new(1.0, -2.0, 0.5),
            f_mount: Vector3::new(0.1, 0.2, -0.3),
        };
        let j = mount.jacobian(&m);
        let x = m.as_vector();
        let from = |x: SMatrix<f64, N_AIRCRAFT, 1>| {
            let part = |k: usize| Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
            mount.base_motion(&AircraftMotion { f: part(0), w: part(1), dw: part(2), f_mount: part(3) })
        };
        let h = 1e-6;
        for c in 0..N_AIRCRAFT {
            let mut up = x;
            up[c] += h;
            let mut down = x;
            down[c] -= h;
            let (u, d) = (from(up), from(down));
            // Central differences carry rounding of order 1e-16 / h.
            let fd_close = |fd: Vector3<f64>, exact: Vector3<f64>| {
                assert!((fd - exact).norm() < 1e-8 * (1.0 + exact.norm()), "column {c}: {fd:?} != {exact:?}")
            };
            fd_close((u.a_b - d.a_b) / (2.0 * h), j.da_b.column(c).into_owned());
            fd_close((u.w_b - d.w_b) / (2.0 * h), j.dw_b.column(c).into_owned());
        }
        let rate =
            AircraftMotion { f: Vector3::new(1.0, 0.0, 0.0), w: Vector3::new(0.0, 0.0, 2.0), ..AircraftMotion::zero() };
        let b = mount.base_rate(&m, &rate);
        let d = rate.as_vector();
        close(b.a_b, j.da_b * d);
        close(b.w_b, j.dw_b * d);
    }
}
