//! The sight as the aircraft commands it (interface contract, "Pointing"): where the boresight
//! x_E points in the local north-east-down frame N, the direction the mission system commands
//! (joint angles, a point on the ground, a line held in space), and the outer loop that turns
//! the pointing error into the rate loops' references at each sample.
//!
//! Frames: C_N = R_x(roll) R_y(pitch) R_z(yaw) maps N into the reference axes (the aircraft's
//! body axes in carrier_frame 1, the base's in 0), C maps those into base coordinates, R_B^E
//! (eq 3) base into elevation coordinates. The boresight in base coordinates is the first row
//! of R_B^E, (cos psi cos theta, sin psi cos theta, -sin theta).
//!
//! The outer loop works in joint space. The commanded direction d (base coordinates) has two
//! joint solutions, (psi, theta) with |theta| <= pi/2 and (psi + pi, +-pi - theta); the loop takes
//! the first unless only the second lies inside the travel [theta_min + margin, theta_max -
//! margin] (clamping theta where neither does), and commands the joint rates
//! dpsi/dt = dpsi_d/dt + K (psi_d - psi), dtheta/dt = dtheta_d/dt + K (theta_d - theta),
//! with the direction's own joint rates dpsi_d/dt, dtheta_d/dt as feedforward (modes 2 and 3).
//! The rate loops regulate inertial rates, so the references add the base's rate (eqs 8-9's
//! v = Omega - w): Omega_az_ref = dpsi/dt + w_Bz, Omega_el_ref = dtheta/dt + (R_B^A w_B)_y; with
//! the gyros on the payload the azimuth loop's reference is the cross-elevation rate
//! cos(theta) Omega_az_ref + sin(theta) (R_B^A w_B)_x. Each is bounded by point_rate_max, so
//! near the keyhole (theta = +-pi/2, where dpsi_d/dt grows as 1/cos(theta)) every reference stays
//! finite and bounded, and the error recovers once the azimuth has turned.
//!
//! A mode change is bumpless: the references continue from the last sample's and the
//! difference fades with the time constant `fade`.

use crate::kinematics::{rot_azimuth_to_elevation, rot_base_to_azimuth, Pose};
use crate::mount::{rot_x, zyx};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What the sight follows (the `pointing_mode` input).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PointingMode {
    /// 0: the rate loops follow omega_az_ref, omega_el_ref (no outer loop).
    #[default]
    Rate,
    /// 1: the joint angles follow psi_cmd, theta_cmd.
    Body,
    /// 2: the boresight follows the direction from the gimbal centre to the target.
    Target,
    /// 3: the boresight holds the direction in N it had when the mode began.
    Hold,
}

impl PointingMode {
    /// In code order 0 to 3.
    pub const ALL: [Self; 4] = [Self::Rate, Self::Body, Self::Target, Self::Hold];
}

/// Where the gyros sit (the `gyro_placement` parameter).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum GyroPlacement {
    /// 0: the azimuth gyro on the azimuth frame, measuring Omega_az.
    #[default]
    AzimuthFrame,
    /// 1: both gyros on the payload: the azimuth loop regulates the cross-elevation rate
    /// omega_los_xel, its voltage scaled by 1/cos(theta) (bounded by `secant_max`).
    Payload,
}

impl GyroPlacement {
    /// In code order 0, 1.
    pub const ALL: [Self; 2] = [Self::AzimuthFrame, Self::Payload];
}

/// The outer loop's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointingParams {
    /// Outer-loop gain K [1/s]: the bandwidth of the angle loop over the rate loops.
    pub gain: f64,
    /// Bound on each rate reference in modes 1-3 [rad/s].
    pub rate_max: f64,
    /// The elevation's travel [rad] (the plant's end stops).
    pub theta_min: f64,
    pub theta_max: f64,
    /// The command stays this far inside the travel [rad].
    pub margin: f64,
    /// Time constant of the bumpless transfer at a mode change [s] (0: none).
    pub fade: f64,
    pub placement: GyroPlacement,
    /// Bound on the payload-gyro azimuth loop's 1/|cos(theta)| [1].
    pub secant_max: f64,
}

impl PointingParams {
    /// theta_min < theta_max, both finite: the travel the loop keeps to.
    pub fn validate(&self) -> Result<(), String> {
        if self.theta_min.is_finite() && self.theta_max.is_finite() && self.theta_min < self.theta_max {
            Ok(())
        } else {
            Err(format!(
                "theta_min = {} must be below theta_max = {}: they are the elevation's travel, which the pointing keeps to (with el_stops off too); set theta_min below theta_max",
                self.theta_min, self.theta_max
            ))
        }
    }
}

impl Default for PointingParams {
    /// K = 8/s (a settling to 1 mrad of a 0.3 rad step in about 0.8 s, a tenth of the rate
    /// loops' 10 Hz crossover), 2 rad/s, the default end stops' travel with 0.05 rad margin,
    /// a 0.1 s fade, the gyro on the azimuth frame, secant bound 5.
    fn default() -> Self {
        let stops = crate::params::EndStopParams::default();
        Self {
            gain: 8.0,
            rate_max: 2.0,
            theta_min: stops.theta_min,
            theta_max: stops.theta_max,
            margin: 0.05,
            fade: 0.1,
            placement: GyroPlacement::AzimuthFrame,
            secant_max: 5.0,
        }
    }
}

/// An inertial navigation solution: attitude (Z-Y-X) of the reference axes relative to N,
/// position and velocity of the reference point in N.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Navigation {
    /// roll, pitch, yaw [rad].
    pub attitude: Vector3<f64>,
    /// [m], north-east-down.
    pub position: Vector3<f64>,
    /// [m/s].
    pub velocity: Vector3<f64>,
}

/// A point in N and its velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// [m].
    pub position: Vector3<f64>,
    /// [m/s].
    pub velocity: Vector3<f64>,
}

/// What the mission system gives the outer loop, and where the gimbal sits in the aircraft.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aim {
    pub mode: PointingMode,
    /// Mode 1's joint angles [rad].
    pub psi_cmd: f64,
    pub theta_cmd: f64,
    pub nav: Navigation,
    pub target: Target,
    /// C: the reference axes (body in carrier_frame 1, base in 0) into base coordinates.
    pub reference_to_base: Matrix3<f64>,
    /// The gimbal centre relative to the navigation's reference point, reference axes [m]
    /// (the mount offset in carrier_frame 1, zero in 0).
    pub lever_arm: Vector3<f64>,
}

impl Default for Aim {
    /// Mode 0, everything zero, the base axes.
    fn default() -> Self {
        Self {
            mode: PointingMode::Rate,
            psi_cmd: 0.0,
            theta_cmd: 0.0,
            nav: Navigation::default(),
            target: Target::default(),
            reference_to_base: Matrix3::identity(),
            lever_arm: Vector3::zeros(),
        }
    }
}

/// The gimbal in N at a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Platform {
    /// N coordinates into base coordinates, C C_N.
    pub n_to_base: Matrix3<f64>,
    /// The gimbal centre p_O [m] and its velocity [m/s] in N.
    pub centre: Vector3<f64>,
    pub centre_velocity: Vector3<f64>,
    /// The base's angular rate w_B, base coordinates [rad/s].
    pub w_b: Vector3<f64>,
}

impl Aim {
    /// The gimbal in N with the base turning at `w_b` [rad/s]: p_O = p + C_N^T r and
    /// dp_O/dt = v + C_N^T (w x r), with w = C^T w_B the reference axes' rate.
    pub fn platform(&self, w_b: &Vector3<f64>) -> Platform {
        let a = self.nav.attitude;
        let c_n = zyx(a.x, a.y, a.z);
        let r = self.lever_arm;
        let w = self.reference_to_base.transpose() * w_b;
        Platform {
            n_to_base: self.reference_to_base * c_n,
            centre: self.nav.position + c_n.transpose() * r,
            centre_velocity: self.nav.velocity + c_n.transpose() * w.cross(&r),
            w_b: *w_b,
        }
    }
}

/// The boresight x_E in base coordinates at `pose`: (R_B^E)^T (1, 0, 0).
pub fn boresight(pose: &Pose) -> Vector3<f64> {
    Vector3::new(pose.cos_psi * pose.cos_theta, pose.sin_psi * pose.cos_theta, -pose.sin_theta)
}

/// The boresight's bearing atan2(b_e, b_n) and elevation atan2(-b_d, hypot(b_n, b_e)) [rad]
/// (positive up) of a direction `b` in N.
pub fn bearing_elevation(b: &Vector3<f64>) -> (f64, f64) {
    (b.y.atan2(b.x), (-b.z).atan2(b.x.hypot(b.y)))
}

/// The line of sight in N for the gimbal at (`psi`, `theta`) with `c` the reference axes into
/// base coordinates and the navigation's `attitude` (roll, pitch, yaw): the bearing and
/// elevation ([`bearing_elevation`]) of b = C_N^T C^T (R_B^E)^T (1, 0, 0).
pub fn line_of_sight_in_n(psi: f64, theta: f64, c: &Matrix3<f64>, attitude: &Vector3<f64>) -> (f64, f64) {
    let to_n = (c * zyx(attitude.x, attitude.y, attitude.z)).transpose();
    bearing_elevation(&(to_n * boresight(&Pose::new(psi, theta))))
}

/// The partial derivatives of [`line_of_sight_in_n`] (bearing, elevation) by psi, theta and the
/// attitude's roll, pitch, yaw.
pub fn line_of_sight_in_n_partials(psi: f64, theta: f64, c: &Matrix3<f64>, attitude: &Vector3<f64>) -> [[f64; 5]; 2] {
    let pose = Pose::new(psi, theta);
    let (sp, cp, st, ct) = (pose.sin_psi, pose.cos_psi, pose.sin_theta, pose.cos_theta);
    let (rx, ry, rz) = (rot_x(attitude.x), rot_azimuth_to_elevation(attitude.y), rot_base_to_azimuth(attitude.z));
    let (drx, dry, drz) = (d_rot_x(attitude.x), d_rot_y(attitude.y), d_rot_z(attitude.z));
    let u = c.transpose() * boresight(&pose);
    let to_n = (rx * ry * rz).transpose();
    let b = to_n * u;
    let db = [
        to_n * c.transpose() * Vector3::new(-sp * ct, cp * ct, 0.0),
        to_n * c.transpose() * Vector3::new(-cp * st, -sp * st, -ct),
        (drx * ry * rz).transpose() * u,
        (rx * dry * rz).transpose() * u,
        (rx * ry * drz).transpose() * u,
    ];
    let h2 = b.x * b.x + b.y * b.y;
    let h = h2.sqrt();
    // d atan2(b_e, b_n) and d atan2(-b_d, h), with |b| = 1; straight up or down the bearing has
    // no derivative (atan2(0, 0) is held at 0), so its row is 0 there.
    let d_bearing = |d: &Vector3<f64>| if h2 > 0.0 { (b.x * d.y - b.y * d.x) / h2 } else { 0.0 };
    let d_elevation = |d: &Vector3<f64>| {
        if h > 0.0 {
            let dh = (b.x * d.x + b.y * d.y) / h;
            -h * d.z + b.z * dh
        } else {
            0.0
        }
    };
    [db.each_ref().map(d_bearing), db.each_ref().map(d_elevation)]
}

/// The derivatives by their angle of the frame rotations R_x ([`rot_x`]), R_y (eq 2's form) and
/// R_z (eq 1's).
fn d_rot_x(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, c, 0.0, -c, -s)
}

fn d_rot_y(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(-s, 0.0, -c, 0.0, 0.0, 0.0, c, 0.0, -s)
}

fn d_rot_z(psi: f64) -> Matrix3<f64> {
    let (s, c) = psi.sin_cos();
    Matrix3::new(-s, c, 0.0, -c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// The outputs of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointingOutputs {
    /// Angle between the boresight and the commanded direction [rad] (0 in mode 0).
    pub error: f64,
    /// Its components about y_E and z_E [rad].
    pub error_el: f64,
    pub error_xel: f64,
    /// |p_target - p_O| [m].
    pub range: f64,
}

/// The pointing error from the boresight `b` to the commanded direction `d` (unit vectors in
/// base coordinates): the angle, and its rotation vector's components about y_E and z_E.
pub fn error(pose: &Pose, b: &Vector3<f64>, d: &Vector3<f64>) -> (f64, f64, f64) {
    let axis = b.cross(d);
    let s = axis.norm();
    let angle = angle_of(b.dot(d), s);
    if s == 0.0 {
        return (angle, 0.0, 0.0);
    }
    let e = pose.rot_base_to_elevation() * axis * (angle / s);
    (angle, e.y, e.z)
}

/// The outer loop's memory between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointingMemory {
    /// The mode of the last sample.
    mode: PointingMode,
    /// Mode 3's direction in N.
    held: Vector3<f64>,
    /// The references' offsets (az, el) still fading after a mode change [rad/s].
    fade: [f64; 2],
    /// The last sample's references (az, el) [rad/s].
    refs: [f64; 2],
    /// Whether a sample ran.
    started: bool,
}

impl PointingMemory {
    /// The rate loops' references (az, el) of the last sample [rad/s].
    pub fn references(&self) -> [f64; 2] {
        self.refs
    }
}

/// The joint angles and joint rates the outer loop steers to.
struct JointGoal {
    psi: f64,
    theta: f64,
    dpsi: f64,
    dtheta: f64,
}

/// The joint solution of the direction `d` (base coordinates, unit) moving at `dd` [1/s] inside
/// the travel `[lo, hi]`: the one with theta within +-pi/2, or the second (psi + pi, +-pi -
/// theta) where only that one reaches `d` closer, theta clamped to the travel. psi_d is within
/// pi of the measured `psi` (the azimuth turns the short way): psi plus the angle from psi's
/// direction to d's in the x-y plane, one arc tangent of their cross and dot products (no wrap
/// of a difference of angles). theta_1 = atan2(-d_z, h), with h = hypot(d_x, d_y), is the
/// measured `theta` plus the small angle from it where there is one ([`small_angle`]) and
/// |theta| < pi (no whole turn between the two then). `pose` holds the measured angles' sines
/// and cosines. The joint rates are dpsi = (d_x dd_y - d_y dd_x)/h^2 and dtheta = -dd_z/h,
/// zero where theta is clamped; on the azimuth axis (h = 0) psi is kept.
fn joint_goal(
    d: &Vector3<f64>,
    dd: &Vector3<f64>,
    pose: &Pose,
    (psi, theta): (f64, f64),
    lo: f64,
    hi: f64,
) -> JointGoal {
    let h2 = d.x * d.x + d.y * d.y;
    let h = h2.sqrt();
    let on_axis = h < 1e-12;
    // (h, -d_z) turned back by theta: the angle from theta to theta_1.
    let (ct, st) = (pose.cos_theta, pose.sin_theta);
    let theta1 = match small_angle(h * ct - d.z * st, -d.z * ct - h * st) {
        Some(delta) if theta.abs() < PI => theta + delta,
        _ => (-d.z).atan2(h),
    };
    let (dpsi, dtheta1) = if on_axis { (0.0, 0.0) } else { ((d.x * dd.y - d.y * dd.x) / h2, -dd.z / h) };
    // The second solution's theta, the representative nearest the travel's middle.
    let mid = 0.5 * (lo + hi);
    let theta2 = [PI - theta1, -PI - theta1]
        .into_iter()
        .min_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()))
        .expect("two candidates");
    // The first solution (theta within +-pi/2) unless only the second reaches closer (by more
    // than 1 urad) inside the travel: one rule, no switching back and forth between the two.
    let miss = |t: f64| (t.clamp(lo, hi) - t).abs();
    let second = miss(theta2) < miss(theta1) - 1e-6;
    let (t, dt, sign) = if second { (theta2, -dtheta1, -1.0) } else { (theta1, dtheta1, 1.0) };
    // The second solution's azimuth points the other way: (-d_x, -d_y).
    let (x, y) = (sign * d.x, sign * d.y);
    let (c, s) = (pose.cos_psi, pose.sin_psi);
    let clamped = t.clamp(lo, hi);
    JointGoal {
        psi: if on_axis { psi } else { psi + angle_of(c * x + s * y, c * y - s * x) },
        theta: clamped,
        dpsi: if on_axis { 0.0 } else { dpsi },
        dtheta: if clamped == t { dt } else { 0.0 },
    }
}

/// The angle atan2(`y`, `x`) [rad] of the vector (x, y), by [`small_angle`] where that applies.
fn angle_of(x: f64, y: f64) -> f64 {
    small_angle(x, y).unwrap_or_else(|| y.atan2(x))
}

/// The angle atan2(`y`, `x`) [rad] of the vector (x, y) where it is small, x > 0 and
/// |y| < x/1024, as the loops hold the boresight on its command: the arc tangent's series
/// q - q^3/3 + q^5/5 - q^7/7 in q = y/x leaves out less than q^9/9 < 2^-83 |q|, so the result
/// is within an ulp or so of the library's atan2 (the rounding of q and of the sum), at a
/// fraction of its cost. `None` elsewhere (also for NaN).
fn small_angle(x: f64, y: f64) -> Option<f64> {
    (x > 0.0 && y.abs() < x * (1.0 / 1024.0)).then(|| {
        let q = y / x;
        let q2 = q * q;
        q - q * q2 * (1.0 / 3.0 - q2 * (1.0 / 5.0 - q2 * (1.0 / 7.0)))
    })
}

/// The rate loops' references (az, el) [rad/s] at a sample and the pointing outputs.
///
/// `pose` is at the measured angles `psi`, `theta`; `rate_refs` are omega_az_ref, omega_el_ref
/// (mode 0's references, passed through unchanged while no fade is left); `t_sample` [s] is
/// the sample period, for the fade.
pub fn references(
    p: &PointingParams,
    aim: &Aim,
    platform: &Platform,
    (psi, theta, pose): (f64, f64, &Pose),
    rate_refs: [f64; 2],
    t_sample: f64,
    mem: &mut PointingMemory,
) -> ([f64; 2], PointingOutputs) {
    let first = !mem.started;
    mem.started = true;
    let b_base = boresight(pose);
    let to_n = || platform.n_to_base.tr_mul(&b_base);
    let line = aim.target.position - platform.centre;
    let range = line.norm();
    let mode = aim.mode;
    if mode == PointingMode::Hold && (first || mem.mode != PointingMode::Hold) {
        mem.held = to_n();
    }
    // The commanded direction in base coordinates and its rate there, with the joint goal.
    let (refs, d) = match mode {
        PointingMode::Rate => (rate_refs, None),
        _ => {
            let margin = p.margin.min(0.5 * (p.theta_max - p.theta_min)).max(0.0);
            // An empty travel is refused before the loop runs (PointingParams::validate); here it
            // collapses onto theta_min rather than panic.
            let lo = p.theta_min + margin;
            let hi = (p.theta_max - margin).max(lo);
            let (goal, d) = match mode {
                PointingMode::Body => {
                    let goal =
                        JointGoal { psi: aim.psi_cmd, theta: aim.theta_cmd.clamp(lo, hi), dpsi: 0.0, dtheta: 0.0 };
                    (goal, boresight(&Pose::new(aim.psi_cmd, aim.theta_cmd)))
                }
                _ => {
                    // Mode 2 without a distinct target keeps the boresight where it is.
                    let (d_n, omega_n) = match mode {
                        PointingMode::Target if range > 1e-9 => {
                            let per_range = 1.0 / range;
                            let d_n = line * per_range;
                            let v = aim.target.velocity - platform.centre_velocity;
                            (d_n, d_n.cross(&v) * per_range)
                        }
                        PointingMode::Target => (to_n(), Vector3::zeros()),
                        _ => (mem.held, Vector3::zeros()),
                    };
                    let d = platform.n_to_base * d_n;
                    // Coordinates in the turning base: dd_B/dt = C C_N (omega_N x d_N) - w_B x d_B.
                    let dd = platform.n_to_base * omega_n.cross(&d_n) - platform.w_b.cross(&d);
                    (joint_goal(&d, &dd, pose, (psi, theta), lo, hi), d)
                }
            };
            let w_a = pose.rot_base_to_azimuth() * platform.w_b;
            let k = p.gain;
            let dpsi = goal.dpsi + k * (goal.psi - psi);
            let dtheta = goal.dtheta + k * (goal.theta - theta);
            let az = dpsi + platform.w_b.z;
            let el = dtheta + w_a.y;
            let az = match p.placement {
                GyroPlacement::AzimuthFrame => az,
                GyroPlacement::Payload => pose.cos_theta * az + pose.sin_theta * w_a.x,
            };
            // Finite and bounded: a reference that overflowed (inputs near f64's range) is 0,
            // the line of sight held still.
            let bound = |x: f64| if x.is_finite() { x.clamp(-p.rate_max, p.rate_max) } else { 0.0 };
            ([bound(az), bound(el)], Some(d))
        }
    };
    // Bumpless transfer: at a change the references continue from the last sample's.
    if !first && mode != mem.mode && p.fade > 0.0 {
        mem.fade = [mem.refs[0] - refs[0], mem.refs[1] - refs[1]];
    }
    let refs = if mem.fade == [0.0, 0.0] {
        refs
    } else {
        let out = [refs[0] + mem.fade[0], refs[1] + mem.fade[1]];
        let decay = if p.fade > 0.0 { (-t_sample / p.fade).exp() } else { 0.0 };
        mem.fade = mem.fade.map(|f| if (f * decay).abs() < 1e-12 { 0.0 } else { f * decay });
        match mode {
            PointingMode::Rate => out,
            _ => out.map(|x| x.clamp(-p.rate_max, p.rate_max)),
        }
    };
    mem.mode = mode;
    mem.refs = refs;
    let (error, error_el, error_xel) = d.map_or((0.0, 0.0, 0.0), |d| self::error(pose, &b_base, &d));
    (refs, PointingOutputs { error, error_el, error_xel, range })
}

/// 1/cos(theta) bounded by `secant_max` in magnitude (positive at cos(theta) = 0): the
/// payload-gyro azimuth loop's voltage scale.
pub fn bounded_secant(cos_theta: f64, secant_max: f64) -> f64 {
    let floor = 1.0 / secant_max;
    if cos_theta.abs() >= floor {
        1.0 / cos_theta
    } else if cos_theta < 0.0 {
        -secant_max
    } else {
        secant_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(psi: f64, theta: f64) -> (f64, f64, Pose) {
        (psi, theta, Pose::new(psi, theta))
    }

    fn still() -> Platform {
        Aim::default().platform(&Vector3::zeros())
    }

    fn run(
        p: &PointingParams,
        aim: &Aim,
        platform: &Platform,
        psi: f64,
        theta: f64,
        mem: &mut PointingMemory,
    ) -> ([f64; 2], PointingOutputs) {
        let (a, b, pose) = at(psi, theta);
        references(p, aim, platform, (a, b, &pose), [0.0, 0.0], 0.005, mem)
    }

    #[test]
    fn the_boresight_in_n_points_at_the_joint_angles_on_a_level_base() {
        for (psi, theta) in [(0.0, 0.0), (0.7, 0.3), (-2.0, -0.5), (3.0, 1.2)] {
            let (b, e) = bearing_elevation(&boresight(&Pose::new(psi, theta)));
            assert!((b - psi).abs() < 1e-15 && (e - theta).abs() < 1e-15);
        }
        // An aircraft heading east (yaw pi/2) with the mount turned 0.3 rad right: bearing
        // pi/2 + 0.3 + psi.
        let aim = Aim {
            nav: Navigation { attitude: Vector3::new(0.0, 0.0, PI / 2.0), ..Default::default() },
            reference_to_base: zyx(0.0, 0.0, 0.3),
            ..Default::default()
        };
        let pl = aim.platform(&Vector3::zeros());
        let (b, e) = bearing_elevation(&(pl.n_to_base.transpose() * boresight(&Pose::new(0.2, -0.4))));
        assert!((b - (PI / 2.0 + 0.5)).abs() < 1e-14 && (e + 0.4).abs() < 1e-14, "{b} {e}");
    }

    #[test]
    fn the_line_of_sight_in_n_and_its_partials_against_central_differences() {
        let c = zyx(0.2, -0.3, 0.4);
        let args = [0.7, -0.4, 0.1, 0.25, -2.0];
        let f = |a: [f64; 5]| {
            let (b, e) = line_of_sight_in_n(a[0], a[1], &c, &Vector3::new(a[2], a[3], a[4]));
            [b, e]
        };
        let j = line_of_sight_in_n_partials(args[0], args[1], &c, &Vector3::new(args[2], args[3], args[4]));
        for k in 0..5 {
            let h = 1e-6;
            let (mut up, mut down) = (args, args);
            up[k] += h;
            down[k] -= h;
            for (r, row) in j.iter().enumerate() {
                let d = (f(up)[r] - f(down)[r]) / (2.0 * h);
                assert!((d - row[k]).abs() < 1e-8, "row {r} column {k}: {d} vs {}", row[k]);
            }
        }
    }

    #[test]
    fn the_error_components_turn_the_boresight_onto_the_command() {
        // A command 0.01 rad above and 0.02 rad right: positive about y_E is up (x_E to -z_E),
        // about z_E right.
        let pose = Pose::new(0.3, 0.2);
        let b = boresight(&pose);
        let d = boresight(&Pose::new(0.3 + 0.02 / 0.2_f64.cos(), 0.21));
        let (angle, el, xel) = error(&pose, &b, &d);
        assert!((el - 0.01).abs() < 2e-4 && (xel - 0.02).abs() < 2e-4, "{el} {xel}");
        assert!((angle - el.hypot(xel)).abs() < 1e-12);
    }

    #[test]
    fn body_mode_steers_the_joints_within_the_travel_and_the_rate_bound() {
        let p = PointingParams::default();
        let mut mem = PointingMemory { mode: PointingMode::Body, started: true, ..Default::default() };
        let aim = Aim { mode: PointingMode::Body, psi_cmd: 0.1, theta_cmd: -0.05, ..Default::default() };
        let (refs, out) = run(&p, &aim, &still(), 0.0, 0.0, &mut mem);
        assert!((refs[0] - 0.8).abs() < 1e-15 && (refs[1] + 0.4).abs() < 1e-15, "{refs:?}");
        assert!((out.error - 0.1_f64.hypot(0.05)).abs() < 1e-3, "{out:?}");
        // Far: bounded by point_rate_max; past the travel: held at theta_max - margin.
        let aim = Aim { psi_cmd: 3.0, theta_cmd: 1.5, ..aim };
        let (refs, _) = run(&p, &aim, &still(), 0.0, 0.0, &mut mem);
        assert_eq!(refs, [2.0, 2.0]);
        let (refs, _) = run(&p, &aim, &still(), 3.0, p.theta_max - p.margin, &mut mem);
        assert!(refs[1].abs() < 1e-15 && refs[0].abs() < 1e-15, "{refs:?}");
        // A base turning: the references add its rate, so the joints see the command alone.
        let w_b = Vector3::new(0.05, -0.1, 0.2);
        let pl = Aim::default().platform(&w_b);
        let aim = Aim { psi_cmd: 0.0, theta_cmd: 0.0, ..aim };
        let (refs, _) = run(&p, &aim, &pl, 0.0, 0.0, &mut mem);
        assert!((refs[0] - 0.2).abs() < 1e-15 && (refs[1] + 0.1).abs() < 1e-15, "{refs:?}");
    }

    /// A target circling the gimbal at 0.1 rad/s in the horizontal plane, the boresight on it:
    /// no error, and the references are the line's rate exactly (the feedforward).
    #[test]
    fn target_mode_feeds_the_lines_rate_forward() {
        let p = PointingParams::default();
        let (r, w) = (1000.0, 0.1);
        let phi: f64 = 0.4;
        let aim = Aim {
            mode: PointingMode::Target,
            target: Target {
                position: Vector3::new(r * phi.cos(), r * phi.sin(), 0.0),
                velocity: Vector3::new(-r * w * phi.sin(), r * w * phi.cos(), 0.0),
            },
            ..Default::default()
        };
        let mut mem = PointingMemory { mode: PointingMode::Target, started: true, ..Default::default() };
        let (refs, out) = run(&p, &aim, &still(), phi, 0.0, &mut mem);
        assert!(out.error < 1e-15 && (out.range - r).abs() < 1e-9, "{out:?}");
        assert!((refs[0] - w).abs() < 1e-14 && refs[1].abs() < 1e-14, "{refs:?}");
        // Below the gimbal, 300 m down and 1000 m north, moving east: dpsi/dt = v/(r cos) etc.
        let aim = Aim {
            target: Target { position: Vector3::new(1000.0, 0.0, 300.0), velocity: Vector3::new(0.0, 10.0, 0.0) },
            ..aim
        };
        let theta = -(0.3_f64).atan();
        let (refs, out) = run(&p, &aim, &still(), 0.0, theta, &mut mem);
        assert!(out.error < 1e-15, "{out:?}");
        assert!((refs[0] - 10.0 / 1000.0).abs() < 1e-14 && refs[1].abs() < 1e-14, "{refs:?}");
    }

    #[test]
    fn hold_keeps_the_entry_direction_against_the_bases_turning() {
        let p = PointingParams { fade: 0.0, ..Default::default() };
        let w_b = Vector3::new(0.0, 0.0, 0.3);
        let pl = Aim::default().platform(&w_b);
        let mut mem = PointingMemory::default();
        let aim = Aim { mode: PointingMode::Hold, ..Default::default() };
        let (refs, out) = run(&p, &aim, &pl, 0.5, -0.2, &mut mem);
        // No error at entry; the joint must turn at -w_Bz, so the inertial reference is 0.
        assert!(out.error == 0.0 && refs[0].abs() < 1e-15 && refs[1].abs() < 1e-15, "{refs:?} {out:?}");
        // The base has turned the gimbal by 0.01 rad: the loop steers it back.
        let (refs, out) = run(&p, &aim, &pl, 0.51, -0.2, &mut mem);
        assert!((out.error - 0.01 * 0.2_f64.cos()).abs() < 1e-6, "{out:?}");
        assert!((refs[0] + p.gain * 0.01).abs() < 1e-12, "{refs:?}");
    }

    #[test]
    fn a_mode_change_continues_the_references_and_fades() {
        let p = PointingParams::default();
        let mut mem = PointingMemory::default();
        let (a, b, pose) = at(0.0, 0.0);
        let rate = Aim::default();
        let r0 = references(&p, &rate, &still(), (a, b, &pose), [0.5, -0.3], 0.005, &mut mem).0;
        assert_eq!(r0, [0.5, -0.3]);
        let body = Aim { mode: PointingMode::Body, ..Default::default() };
        let r1 = references(&p, &body, &still(), (a, b, &pose), [0.5, -0.3], 0.005, &mut mem).0;
        assert_eq!(r1, [0.5, -0.3], "bumpless");
        let mut last = r1;
        for _ in 0..1200 {
            last = references(&p, &body, &still(), (a, b, &pose), [0.5, -0.3], 0.005, &mut mem).0;
        }
        assert_eq!(last, [0.0, 0.0], "faded out exactly");
        // Back to mode 0: continues from 0, ends on the given references exactly.
        let r = references(&p, &rate, &still(), (a, b, &pose), [0.5, -0.3], 0.005, &mut mem).0;
        assert_eq!(r, [0.0, 0.0]);
        for _ in 0..1200 {
            last = references(&p, &rate, &still(), (a, b, &pose), [0.5, -0.3], 0.005, &mut mem).0;
        }
        assert_eq!(last, [0.5, -0.3]);
    }

    /// The azimuth goal is the direction's bearing atan2(d_y, d_x) moved by whole turns to within
    /// pi of the measured psi, for psi many turns away too.
    #[test]
    fn the_azimuth_goal_is_the_bearing_nearest_the_measured_azimuth() {
        let (lo, hi) = (-1.5, 0.5);
        for (i, psi) in [-20.3, -3.0, -0.2, 0.0, 0.7, 3.1, 3.2, 7.9, 41.0].into_iter().enumerate() {
            let bearing = 0.9 * i as f64 - 3.0;
            let d = Vector3::new(0.8 * bearing.cos(), 0.8 * bearing.sin(), 0.6);
            let g = joint_goal(&d, &Vector3::zeros(), &Pose::new(psi, 0.3), (psi, 0.3), lo, hi);
            let turns = (g.psi - bearing) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-12, "psi {psi}: goal {} for bearing {bearing}", g.psi);
            assert!((g.psi - psi).abs() <= PI + 1e-12, "psi {psi}: goal {}", g.psi);
            // 45 degrees up with a travel [0.9, 2.5] rad (over the top): only the second solution,
            // theta 3 pi/4, reaches it, its azimuth the bearing plus pi.
            let r = 0.5f64.sqrt();
            let up = Vector3::new(r * bearing.cos(), r * bearing.sin(), -r);
            let g = joint_goal(&up, &Vector3::zeros(), &Pose::new(psi, 2.0), (psi, 2.0), 0.9, 2.5);
            let turns = (g.psi - bearing - PI) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-12, "psi {psi}: second goal {} for bearing {bearing}", g.psi);
            assert!((g.psi - psi).abs() <= PI + 1e-12, "psi {psi}: second goal {}", g.psi);
            assert!((g.theta - 0.75 * PI).abs() < 1e-12, "{}", g.theta);
        }
    }

    /// The small angle's series against the library's atan2, over the range it takes (x > 0,
    /// |y| < x/1024) and the scales of x, to 2 ulps (the library's own rounding included);
    /// outside that range, and for NaN, no small angle.
    #[test]
    fn the_small_angle_is_the_arc_tangent_within_two_ulps() {
        let mut worst: f64 = 0.0;
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let x = 10f64.powf(12.0 * uniform() - 6.0);
            // |y/x| spread over 1e-12 .. 8e-4 in magnitude, either sign, and next to the bound.
            let q = if uniform() < 0.1 { 0.999_999 / 1024.0 } else { 10f64.powf(-12.0 + 8.9 * uniform()) };
            let y = if uniform() < 0.5 { -q * x } else { q * x };
            let a = small_angle(x, y).expect("in range");
            let exact = y.atan2(x);
            worst = worst.max((a - exact).abs() / (exact.abs() * f64::EPSILON));
        }
        assert!(worst <= 2.0, "{worst} ulps");
        assert_eq!(small_angle(1.0, 0.0), Some(0.0));
        for (x, y) in [(1.0, 1.0 / 1024.0), (1.0, -0.01), (0.0, 0.0), (-1.0, 1e-9), (f64::NAN, 0.0), (1.0, f64::NAN)] {
            assert_eq!(small_angle(x, y), None, "({x}, {y})");
        }
        assert_eq!(angle_of(-1.0, 1e-9), 1e-9f64.atan2(-1.0));
    }

    /// The elevation goal through the small angle from the measured theta is atan2(-d_z, h),
    /// and stays it where the measured theta is a whole turn away (travel over 2 pi wide).
    #[test]
    fn the_elevation_goal_from_near_the_measured_angle_is_the_direction_s() {
        let (lo, hi) = (-10.0, 10.0);
        for theta1 in [-1.2f64, -0.3, 0.0, 0.4, 1.5] {
            let d = Vector3::new(0.6 * theta1.cos(), 0.8 * theta1.cos(), -theta1.sin());
            for theta in
                [theta1 + 3e-4, theta1 - 1e-7, theta1, theta1 + 2.0 * PI + 1e-5, theta1 - 2.0 * PI, theta1 + 0.5]
            {
                let g = joint_goal(&d, &Vector3::zeros(), &Pose::new(0.9, theta), (0.9, theta), lo, hi);
                assert!((g.theta - theta1).abs() < 4e-16, "theta {theta}: goal {} for {theta1}", g.theta);
            }
        }
    }

    /// Through the keyhole: a direction on the azimuth axis, and next to it, keep every
    /// reference finite and bounded; of the two joint solutions the one inside the travel.
    #[test]
    fn the_keyhole_and_the_second_solution() {
        let p = PointingParams::default();
        let (lo, hi) = (p.theta_min + p.margin, p.theta_max - p.margin);
        let down = Vector3::new(0.0, 0.0, 1.0);
        let g = joint_goal(&down, &Vector3::new(1.0, 0.0, 0.0), &Pose::new(0.4, 0.0), (0.4, 0.0), lo, hi);
        assert!(g.psi == 0.4 && (g.theta + PI / 2.0).abs() < 1e-15 && g.dpsi == 0.0, "{}", g.theta);
        // Aft and 80 degrees down, the gimbal looking forward and down: the first solution
        // (psi pi, theta -80 degrees), although the second (psi 0, theta -100) is inside too.
        let t = 80_f64.to_radians();
        let aft = Vector3::new(-t.cos(), 0.0, t.sin());
        let g = joint_goal(&aft, &Vector3::zeros(), &Pose::new(0.0, 0.0), (0.0, 0.0), lo, hi);
        assert!((g.psi.abs() - PI).abs() < 1e-14 && (g.theta + t).abs() < 1e-14, "{} {}", g.psi, g.theta);
        // 45 degrees above and behind with a travel [0.9, 2.5] rad (over the top): only the
        // second reaches it.
        let up = Vector3::new(-(0.5_f64).sqrt(), 0.0, -(0.5_f64).sqrt());
        let g = joint_goal(&up, &Vector3::zeros(), &Pose::new(0.0, 0.0), (0.0, 0.0), 0.9, 2.5);
        assert!(g.psi.abs() < 1e-15 && (g.theta - 0.75 * PI).abs() < 1e-14, "{} {}", g.psi, g.theta);
        // 30 degrees down aft: only psi = pi reaches it.
        let t = 30_f64.to_radians();
        let aft = Vector3::new(-t.cos(), 0.0, t.sin());
        let g = joint_goal(&aft, &Vector3::zeros(), &Pose::new(0.0, 0.0), (0.0, 0.0), lo, hi);
        assert!((g.psi.abs() - PI).abs() < 1e-14 && (g.theta + t).abs() < 1e-14, "{} {}", g.psi, g.theta);
        // A target passing 1e-9 m beside the nadir: the references stay bounded.
        let mut mem = PointingMemory { mode: PointingMode::Target, started: true, ..Default::default() };
        let aim = Aim {
            mode: PointingMode::Target,
            target: Target { position: Vector3::new(0.0, 1e-9, 300.0), velocity: Vector3::new(50.0, 0.0, 0.0) },
            ..Default::default()
        };
        let (refs, out) = run(&p, &aim, &still(), 0.0, -1.5, &mut mem);
        assert!(refs.iter().all(|r| r.is_finite() && r.abs() <= p.rate_max) && out.error.is_finite(), "{refs:?}");
    }

    #[test]
    fn the_payload_gyros_reference_is_the_cross_elevation_rate() {
        let p = PointingParams { placement: GyroPlacement::Payload, ..Default::default() };
        let w_b = Vector3::new(0.1, 0.0, 0.0);
        let pl = Aim::default().platform(&w_b);
        let mut mem = PointingMemory { mode: PointingMode::Body, started: true, ..Default::default() };
        let aim = Aim { mode: PointingMode::Body, psi_cmd: 0.0, theta_cmd: -0.5, ..Default::default() };
        let (refs, _) = run(&p, &aim, &pl, 0.0, -0.5, &mut mem);
        // On target: the joints hold, so the line of sight turns with the base's roll, sin(theta) w_x.
        assert!((refs[0] - (-0.5_f64).sin() * 0.1).abs() < 1e-15, "{refs:?}");
        assert_eq!(bounded_secant(0.5, 5.0), 2.0);
        assert_eq!(bounded_secant(-0.1, 5.0), -5.0);
        assert_eq!(bounded_secant(0.0, 5.0), 5.0);
    }
}
