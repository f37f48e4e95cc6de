//! The pointing goals of the interface's "Pointing" section, flown by the model's closed loop
//! as a co-simulation master would drive it: every 5 ms the navigation inputs are set from the
//! flight's truth and held over the step, while the plant sees the aircraft's motion
//! continuously through the mount. The pointing error is measured here from the plant's
//! state and the flight's truth (eqs 1-3 and the Z-Y-X attitude), not from the controller's
//! outputs. Release-only (`cargo test --release -p model --test pointing`): 100 s of flight.

use gimbal_model::carrier::{CarrierMotion, CarrierState};
use gimbal_model::closed_loop::{ClosedLoop, References};
use gimbal_model::controller::{ControllerParams, FeedforwardMode};
use gimbal_model::kinematics::rot_base_to_elevation;
use gimbal_model::mount::{zyx, AircraftMotion, Mount};
use gimbal_model::params::PlantParams;
use gimbal_model::pointing::{Aim, GyroPlacement, Navigation, PointingMode, Target};
use gimbal_model::state::index;
use nalgebra::Vector3;
use std::f64::consts::PI;

const G: f64 = 9.81;
const H: f64 = 0.005;

/// The truth of a flight at time t: navigation (attitude, position, velocity) and the
/// aircraft's motion at its reference point (specific force, rates, angular acceleration and
/// the rotor's vibration at the mount).
trait Flight {
    fn nav(&self, t: f64) -> Navigation;
    /// Body rates p, q, r [rad/s].
    fn rates(&self, t: f64) -> Vector3<f64>;
    /// Inertial acceleration of the reference point in N [m/s2].
    fn acceleration(&self, t: f64) -> Vector3<f64>;
    fn vibration(&self, t: f64) -> Vector3<f64> {
        // A four-blade rotor's 21 Hz at the mount, base axes.
        let w = 2.0 * PI * 21.0;
        Vector3::new(0.3 * (w * t).sin(), 0.2 * (w * t + 1.0).sin(), 1.0 * (w * t + 0.5).sin())
    }

    fn motion(&self, t: f64) -> AircraftMotion {
        let a = self.nav(t).attitude;
        let c_n = zyx(a.x, a.y, a.z);
        let f = c_n * (self.acceleration(t) - Vector3::new(0.0, 0.0, G));
        let e = 1e-4;
        let dw = (self.rates(t + e) - self.rates(t - e)) / (2.0 * e);
        AircraftMotion { f, w: self.rates(t), dw, f_mount: self.vibration(t) }
    }
}

/// Body rates from Z-Y-X Euler angles and their rates.
fn euler_rates(a: Vector3<f64>, da: Vector3<f64>) -> Vector3<f64> {
    let (sr, cr) = a.x.sin_cos();
    let (sp, cp) = a.y.sin_cos();
    Vector3::new(da.x - da.z * sp, da.y * cr + da.z * cp * sr, -da.y * sr + da.z * cp * cr)
}

/// The plant sees the flight through the mount, continuously.
struct Through<'a, F: Flight> {
    flight: &'a F,
    mount: Mount,
}

impl<F: Flight> CarrierMotion for Through<'_, F> {
    fn at(&self, t: f64) -> (CarrierState, CarrierState) {
        let e = 1e-6;
        let at = |t: f64| self.mount.base_motion(&self.flight.motion(t));
        let (a, b) = (at(t + e), at(t - e));
        let rate = CarrierState { a_b: (a.a_b - b.a_b) / (2.0 * e), w_b: (a.w_b - b.w_b) / (2.0 * e) };
        (at(t), rate)
    }
}

/// An orbit of radius r [m] at height h [m] and speed v [m/s] about the origin, clockwise seen
/// from above (turning right), in a coordinated turn.
struct Orbit {
    r: f64,
    h: f64,
    v: f64,
}

impl Orbit {
    fn omega(&self) -> f64 {
        self.v / self.r
    }
}

impl Flight for Orbit {
    fn nav(&self, t: f64) -> Navigation {
        let w = self.omega();
        let phi = w * t;
        let bank = (self.v * w / G).atan();
        Navigation {
            attitude: Vector3::new(bank, 0.0, phi + PI / 2.0),
            position: Vector3::new(self.r * phi.cos(), self.r * phi.sin(), -self.h),
            velocity: Vector3::new(-self.v * phi.sin(), self.v * phi.cos(), 0.0),
        }
    }
    fn rates(&self, t: f64) -> Vector3<f64> {
        euler_rates(self.nav(t).attitude, Vector3::new(0.0, 0.0, self.omega()))
    }
    fn acceleration(&self, t: f64) -> Vector3<f64> {
        -self.nav(t).position.xy().push(0.0) * self.omega().powi(2)
    }
}

/// A hover whose attitude wanders by a few degrees.
struct Hover;

impl Hover {
    fn angles(t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let d = PI / 180.0;
        let terms = [
            (3.0 * d, 0.21, 0.0, 2.0 * d, 0.13, 1.0, 2.0 * d, 0.07, 2.0),
            (1.5 * d, 0.53, 1.3, 1.0 * d, 0.41, 0.3, 1.0 * d, 0.29, 0.7),
        ];
        let (mut a, mut da) = (Vector3::zeros(), Vector3::zeros());
        for (ar, fr, pr, ap, fp, pp, ay, fy, py) in terms {
            for (k, (amp, f, p)) in [(ar, fr, pr), (ap, fp, pp), (ay, fy, py)].into_iter().enumerate() {
                let w = 2.0 * PI * f;
                a[k] += amp * (w * t + p).sin();
                da[k] += amp * w * (w * t + p).cos();
            }
        }
        (a, da)
    }
}

impl Flight for Hover {
    fn nav(&self, t: f64) -> Navigation {
        Navigation { attitude: Self::angles(t).0, position: Vector3::new(0.0, 0.0, -300.0), velocity: Vector3::zeros() }
    }
    fn rates(&self, t: f64) -> Vector3<f64> {
        let (a, da) = Self::angles(t);
        euler_rates(a, da)
    }
    fn acceleration(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// Straight and level north at v [m/s], h [m] up, over the point `offset` [m] east of the
/// origin at t = t_over.
struct Flyover {
    v: f64,
    h: f64,
    offset: f64,
    t_over: f64,
}

impl Flight for Flyover {
    fn nav(&self, t: f64) -> Navigation {
        Navigation {
            attitude: Vector3::zeros(),
            position: Vector3::new(self.v * (t - self.t_over), self.offset, -self.h),
            velocity: Vector3::new(self.v, 0.0, 0.0),
        }
    }
    fn rates(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn acceleration(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// The gimbal under the nose: 2 m ahead of and 1 m below the reference point.
fn mount() -> Mount {
    Mount { r: Vector3::new(2.0, 0.0, 1.0), ..Default::default() }
}

/// The state after a step.
struct Sample {
    t: f64,
    /// The boresight and the gimbal centre in N.
    b: Vector3<f64>,
    centre: Vector3<f64>,
    /// Joint angles [rad], the gimbal's inertial rates (az, el) and the line of sight's
    /// cross-elevation rate [rad/s].
    psi: f64,
    theta: f64,
    omega: [f64; 2],
    xel: f64,
}

/// One flight: the loop stepped at 5 ms with the navigation truth held over each step;
/// `command(t)` gives the pointing command over the step from t.
fn fly<F: Flight>(
    flight: &F,
    plant: PlantParams,
    controller: ControllerParams,
    seconds: f64,
    command: impl Fn(f64) -> Aim,
) -> Vec<Sample> {
    let mount = mount();
    let motion = Through { flight, mount };
    let aim_at =
        |t: f64| Aim { nav: flight.nav(t), reference_to_base: mount.body_to_base(), lever_arm: mount.r, ..command(t) };
    let refs = |t: f64| References { aim: aim_at(t), ..Default::default() };
    let mut cl = ClosedLoop::new(plant, controller, 0.0, &refs(0.0), &motion.at(0.0).0);
    let n = (seconds / H).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * H;
        cl.advance(t + H, &refs(t), &motion).expect("the loop runs");
        let t1 = t + H;
        let x = cl.plant().state();
        let nav = flight.nav(t1);
        let c_n = zyx(nav.attitude.x, nav.attitude.y, nav.attitude.z);
        let n_to_base = mount.body_to_base() * c_n;
        let b =
            n_to_base.transpose() * rot_base_to_elevation(x[index::PSI], x[index::THETA]).transpose() * Vector3::x();
        let centre = nav.position + c_n.transpose() * mount.r;
        let w_b = motion.at(t1).0.w_b;
        let (psi, theta) = (x[index::PSI], x[index::THETA]);
        let xel = theta.sin() * (psi.cos() * w_b.x + psi.sin() * w_b.y) + theta.cos() * x[index::OMEGA_AZ];
        out.push(Sample { t: t1, b, centre, psi, theta, omega: [x[index::OMEGA_AZ], x[index::OMEGA_EL]], xel });
    }
    out
}

fn controller() -> ControllerParams {
    ControllerParams { ff_mode: FeedforwardMode::Reduced, ..Default::default() }
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt()
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, e| m.max(e.abs()))
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only: 25 s of an orbit")]
fn release_target_pointing_from_an_orbit() {
    let orbit = Orbit { r: 1500.0, h: 300.0, v: 40.0 };
    let target = Target::default();
    let trace = fly(&orbit, PlantParams::default(), controller(), 25.0, |_| Aim {
        mode: PointingMode::Target,
        target,
        ..Default::default()
    });
    let errors: Vec<f64> =
        trace.iter().filter(|s| s.t >= 3.0).map(|s| angle(&s.b, &(target.position - s.centre).normalize())).collect();
    let (r, p) = (rms(&errors), peak(&errors));
    eprintln!("orbit: pointing error after 3 s: {r:.3e} rad RMS, {p:.3e} rad peak");
    assert!(r <= 1e-3 && p <= 5e-3, "{r} {p}");
}

/// On the ground, level and still.
struct Still;

impl Flight for Still {
    fn nav(&self, _t: f64) -> Navigation {
        Navigation::default()
    }
    fn rates(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn acceleration(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn vibration(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn release_body_angle_steps_settle_without_overshoot() {
    let c = controller();
    let t_step = 0.5;
    for (psi, theta) in [(0.3, 0.0), (0.0, -0.3), (1.0, 0.4), (-0.5, -1.2), (0.05, 0.02)] {
        let trace = fly(&Still, PlantParams::default(), c, t_step + 2.0, |t| Aim {
            mode: PointingMode::Body,
            psi_cmd: if t >= t_step { psi } else { 0.0 },
            theta_cmd: if t >= t_step { theta } else { 0.0 },
            ..Default::default()
        });
        let error = |s: &Sample| (s.psi - psi).hypot(s.theta - theta);
        let settled = trace.iter().rposition(|s| error(s) > 1e-3).map_or(0.0, |k| trace[k].t - t_step);
        let overshoot = |goal: f64, x: &dyn Fn(&Sample) -> f64| {
            if goal == 0.0 {
                return 0.0;
            }
            trace.iter().map(|s| (x(s) - goal) / goal).fold(0.0_f64, f64::max)
        };
        let over = overshoot(psi, &|s| s.psi).max(overshoot(theta, &|s| s.theta));
        let fast = trace.iter().fold(0.0_f64, |m, s| m.max(s.omega[0].abs()).max(s.omega[1].abs()));
        eprintln!("body step ({psi}, {theta}) rad: within 1 mrad after {settled:.3} s, overshoot {:.2} %, fastest rate {fast:.3} rad/s", 100.0 * over);
        assert!(settled < 1.5 && over <= 0.05 && fast <= 1.05 * c.pointing.rate_max, "{settled} {over} {fast}");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only: 16 s of a hover")]
fn release_hold_keeps_the_line_in_space() {
    let held_from = 1.0;
    let trace = fly(&Hover, PlantParams::default(), controller(), held_from + 15.0, |t| Aim {
        mode: if t >= held_from { PointingMode::Hold } else { PointingMode::Rate },
        ..Default::default()
    });
    let k0 = trace.iter().position(|s| s.t >= held_from).unwrap();
    let start = trace[k0 - 1].b;
    let errors: Vec<f64> = trace[k0..].iter().map(|s| angle(&s.b, &start)).collect();
    let (r, p) = (rms(&errors), peak(&errors));
    eprintln!("hold: drift of the line of sight over 15 s: {r:.3e} rad RMS, {p:.3e} rad peak");
    assert!(r <= 1e-3 && p <= 3e-3, "{r} {p}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn release_a_flyover_through_the_keyhole_recovers() {
    for offset in [0.0, 5.0, 30.0] {
        let f = Flyover { v: 40.0, h: 300.0, offset, t_over: 12.0 };
        let target = Target::default();
        let p = controller();
        let trace = fly(&f, PlantParams::default(), p, 20.0, |_| Aim {
            mode: PointingMode::Target,
            target,
            ..Default::default()
        });
        let errors: Vec<(f64, f64)> =
            trace.iter().map(|s| (s.t, angle(&s.b, &(target.position - s.centre).normalize()))).collect();
        assert!(trace.iter().all(|s| s.b.iter().all(|x| x.is_finite())));
        let fast = trace.iter().fold(0.0_f64, |m, s| m.max(s.omega[0].abs()).max(s.omega[1].abs()));
        let late: Vec<f64> = errors.iter().filter(|(t, _)| *t >= f.t_over + 3.0).map(|e| e.1).collect();
        let near = |e: &&(f64, f64)| (e.0 - f.t_over).abs() <= 3.0;
        let worst = errors.iter().filter(near).fold(0.0_f64, |m, e| m.max(e.1));
        let before = errors.iter().filter(|e| e.0 >= 5.0 && e.0 <= f.t_over - 3.0).fold(0.0_f64, |m, e| m.max(e.1));
        eprintln!(
            "flyover offset {offset} m: error before the pass {before:.3e} rad, worst within 3 s of it {worst:.3e} rad, from 3 s after it {:.3e} rad peak; fastest gimbal rate {fast:.3} rad/s",
            peak(&late)
        );
        assert!(peak(&late) < 2e-3 && before < 1e-3, "{} {before}", peak(&late));
    }
}

/// The helicopter's hover, stabilized (mode 0, zero references) looking 35 degrees down: the
/// payload's gyro sees the base's roll that sin(theta) couples into the cross-elevation rate.
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn release_payload_gyros_lower_the_cross_elevation_rate() {
    let mut rms_of = [0.0; 2];
    for (i, placement) in [GyroPlacement::AzimuthFrame, GyroPlacement::Payload].into_iter().enumerate() {
        let mut c = controller();
        c.pointing.placement = placement;
        let mut plant = PlantParams::default();
        plant.initial.theta = -0.6;
        let trace = fly(&Hover, plant, c, 10.0, |_| Aim::default());
        let xel: Vec<f64> = trace.iter().filter(|s| s.t >= 1.0).map(|s| s.xel).collect();
        rms_of[i] = rms(&xel);
    }
    eprintln!(
        "hover: omega_los_xel {:.3e} rad/s RMS with the gyro on the azimuth frame, {:.3e} on the payload ({:.1}x)",
        rms_of[0],
        rms_of[1],
        rms_of[0] / rms_of[1]
    );
    assert!(rms_of[0] >= 2.0 * rms_of[1], "{rms_of:?}");
}
