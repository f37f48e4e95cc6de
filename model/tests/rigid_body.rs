//! The two-body gimbal (`rigid_body`) against what physics guarantees, not against its own
//! output: conservation laws of free motion computed from the full inertia tensors, the
//! per-axis limit, a hand-calculated gyroscopic torque, the impulse of a stepping base rate as
//! the limit of a ramp, and an independent integration of Euler's equations.
//!
//! The reference here never calls `rigid_body`: it builds w_A, w_E and their derivatives from
//! the rotations (eqs 1-2), applies Euler's equation I dw/dt + w x (I w) = tau to each body
//! with its full 3x3 tensor, and solves the two joint-axis projections for the joint
//! accelerations.

use gimbal_model::carrier::{CarrierMotion, CarrierState, Held, Linear};
use gimbal_model::kinematics::{rot_azimuth_to_elevation, rot_base_to_azimuth};
use gimbal_model::params::{LuGreParams, PlantParams, UnbalanceParams};
use gimbal_model::plant::Plant;
use gimbal_model::state::{index::*, Voltages};
use nalgebra::{Matrix2, Matrix3, SVector, Vector2, Vector3};

/// The inertia tensors about O in their own axes: I_A, I_E.
fn tensors(p: &PlantParams) -> (Matrix3<f64>, Matrix3<f64>) {
    let r = &p.rigid;
    (
        Matrix3::from_diagonal(&Vector3::new(r.az_j_x, r.az_j_y, p.az.j - r.el_j_z)),
        Matrix3::from_diagonal(&Vector3::new(r.el_j_x, p.el.j, r.el_j_z)),
    )
}

/// w_A and w_E in their own axes from the joint angles and rates and the base rate.
fn body_rates(psi: f64, theta: f64, psi_dot: f64, theta_dot: f64, w_b: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let w_a = rot_base_to_azimuth(psi) * w_b + Vector3::z() * psi_dot;
    let w_e = rot_azimuth_to_elevation(theta) * w_a + Vector3::y() * theta_dot;
    (w_a, w_e)
}

/// Kinetic energy [J] and the angular momentum about z_B [N.m.s] of the two bodies.
fn energy_and_momentum(p: &PlantParams, x: &SVector<f64, 8>, w_b: &Vector3<f64>) -> (f64, f64) {
    let (i_a, i_e) = tensors(p);
    let (psi, theta) = (x[PSI], x[THETA]);
    let r_ba = rot_base_to_azimuth(psi);
    // The joint rates from the inertial ones: dpsi/dt = Omega_az - w_Bz, dtheta/dt = Omega_el - (w_A)_y.
    let psi_dot = x[OMEGA_AZ] - w_b.z;
    let theta_dot = x[OMEGA_EL] - (r_ba * w_b).y;
    let (w_a, w_e) = body_rates(psi, theta, psi_dot, theta_dot, w_b);
    let energy = 0.5 * (w_a.dot(&(i_a * w_a)) + w_e.dot(&(i_e * w_e)));
    let r_eb = (rot_azimuth_to_elevation(theta) * r_ba).transpose();
    let h_b = r_ba.transpose() * (i_a * w_a) + r_eb * (i_e * w_e);
    (energy, h_b.z)
}

/// Friction, unbalance and motor torques off: u = 0, no back-EMF, zero current stays zero.
fn torque_free(mut p: PlantParams) -> PlantParams {
    for a in [&mut p.az, &mut p.el] {
        a.friction = LuGreParams { enabled: false, ..a.friction };
        a.k_e = 0.0;
    }
    p.unbalance = UnbalanceParams { m_e: 0.0, m_a: 0.0, ..p.unbalance };
    p.rigid.enabled = true;
    p
}

#[test]
fn free_motion_conserves_energy_and_the_momentum_about_z_b() {
    let mut p = torque_free(PlantParams::default());
    p.initial.theta = 0.3;
    p.initial.omega_az = 2.0;
    p.initial.omega_el = 1.5;
    let rest = Held(CarrierState::at_rest(9.81));
    let mut plant = Plant::new(p, 0.0, &rest.0);
    plant.set_rtol(1e-12);
    let w0 = Vector3::zeros();
    let (e0, h0) = energy_and_momentum(&p, plant.state(), &w0);
    let (mut de, mut dh) = (0.0f64, 0.0f64);
    for k in 1..=500 {
        plant.advance(k as f64 * 0.01, Voltages::default(), &rest).unwrap();
        let (e, h) = energy_and_momentum(&p, plant.state(), &w0);
        de = de.max(((e - e0) / e0).abs());
        dh = dh.max(((h - h0) / h0).abs());
    }
    // The motion is not trivial: the azimuth rate swings as theta turns (M(theta) changes).
    assert!(plant.state()[THETA] > 5.0, "theta {}", plant.state()[THETA]);
    println!("free motion over 5 s: energy {de:e}, momentum about z_B {dh:e} (relative)");
    assert!(de < 1e-9 && dh < 1e-9, "energy {de:e}, momentum {dh:e}");
}

/// The base's motion of the comparisons: vertical vibration and, when `turning`, a rate
/// about all three axes that varies (so the base's angular acceleration acts too).
struct Base {
    turning: bool,
}

impl CarrierMotion for Base {
    fn at(&self, t: f64) -> (CarrierState, CarrierState) {
        let w = 2.0 * std::f64::consts::PI * 5.0;
        let a_b = Vector3::new(0.0, 0.0, 9.81 + 8.0 * (w * t).sin());
        let da_b = Vector3::new(0.0, 0.0, 8.0 * w * (w * t).cos());
        let (w_b, dw_b) = if self.turning {
            (
                Vector3::new(0.5 + 0.1 * (2.0 * t).sin(), 0.35 + 0.1 * (3.0 * t).cos(), 0.25 + 0.1 * t.sin()),
                Vector3::new(0.2 * (2.0 * t).cos(), -0.3 * (3.0 * t).sin(), 0.1 * t.cos()),
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        (CarrierState { a_b, w_b }, CarrierState { a_b: da_b, w_b: dw_b })
    }
}

/// Voltage steps every 0.2 s that slew both axes back and forth.
fn slewing(t: f64) -> Voltages {
    let k = (t / 0.2).floor() as i64;
    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
    Voltages { az: 12.0 * sign, el: -8.0 * sign }
}

/// Runs the plant over `t_end` [s] in 5 ms co-simulation steps and returns the inertial rates
/// at each step's end.
fn run(plant: &mut Plant, motion: &Base, t_end: f64) -> Vec<(f64, f64)> {
    let n = (t_end / 0.005).round() as usize;
    (1..=n)
        .map(|k| {
            let t0 = (k - 1) as f64 * 0.005;
            plant.advance(k as f64 * 0.005, slewing(t0), motion).unwrap();
            (plant.state()[OMEGA_AZ], plant.state()[OMEGA_EL])
        })
        .collect()
}

#[test]
fn symmetric_bodies_on_a_base_at_rest_are_the_per_axis_model() {
    let mut p = PlantParams::default();
    p.initial.theta = 0.4;
    p.rigid.el_j_x = p.rigid.el_j_z;
    p.rigid.az_j_y = p.rigid.az_j_x;
    let rigid = PlantParams { rigid: gimbal_model::params::RigidBodyParams { enabled: true, ..p.rigid }, ..p };
    let base = Base { turning: false };
    let c0 = base.at(0.0).0;
    let (mut a, mut b) = (Plant::new(p, 0.0, &c0), Plant::new(rigid, 0.0, &c0));
    let (ra, rb) = (run(&mut a, &base, 1.0), run(&mut b, &base, 1.0));
    let d = ra.iter().zip(&rb).map(|(x, y)| (x.0 - y.0).abs().max((x.1 - y.1).abs())).fold(0.0, f64::max);
    println!("per-axis limit: largest rate difference {d:e} rad/s");
    assert!(d <= 1e-14, "{d:e}");
    assert!((a.state() - b.state()).abs().max() <= 1e-13);
}

#[test]
fn the_gyroscopic_elevation_torque_is_the_hand_calculation() {
    // A base turning at w = 0.5 rad/s about x_B, psi = 0, the azimuth at Omega_az = 3 rad/s,
    // the elevation at rest relative to A, no motor, friction or unbalance.
    // theta = 0: E's axes are A's, w_E = (w, Omega_el, Omega_az); Euler's y row gives
    // el_J dOmega_el/dt = -(el_J_x - el_J_z) w Omega_az = -(0.035 - 0.03) 0.5 3 = -0.0075 N.m.
    // theta = pi/2: x_E = -z_A and z_E = x_A, w_E = (-Omega_az, Omega_el, w): +0.0075 N.m.
    let p = torque_free(PlantParams::default());
    let carrier = CarrierState { a_b: Vector3::new(0.0, 0.0, 9.81), w_b: Vector3::new(0.5, 0.0, 0.0) };
    for (theta, torque) in [(0.0, -0.0075), (std::f64::consts::FRAC_PI_2, 0.0075)] {
        let mut plant = Plant::new(p, 0.0, &carrier);
        let mut x = *plant.state();
        x[THETA] = theta;
        x[OMEGA_AZ] = 3.0;
        x[OMEGA_EL] = 0.0; // (R_B^A w_B)_y = 0 at psi = 0: no joint rate either
        plant.set_state(0.0, x);
        let dx = plant.derivatives(Voltages::default(), 28.0, &carrier);
        let expected = torque / 0.0455;
        assert!((dx[OMEGA_EL] - expected).abs() < 1e-15, "theta {theta}: {} vs {expected}", dx[OMEGA_EL]);
    }
}

#[test]
fn a_stepping_base_rate_is_the_limit_of_a_ramp_at_order_one() {
    let mut p = PlantParams::default();
    for a in [&mut p.az, &mut p.el] {
        a.friction.enabled = false;
    }
    p.rigid.enabled = true;
    p.initial = gimbal_model::params::InitialState { psi: 0.3, theta: 0.5, omega_az: 0.4, omega_el: -0.2 };
    let (w0, w1) = (Vector3::new(0.1, -0.2, 0.05), Vector3::new(0.6, 0.2, -0.1));
    let c0 = CarrierState { a_b: Vector3::new(0.0, 0.0, 9.81), w_b: w0 };
    let c1 = CarrierState { w_b: w1, ..c0 };
    let (t_s, t_end) = (0.1, 0.3);
    let u = Voltages { az: 2.0, el: -1.0 };
    let before = || {
        let mut plant = Plant::new(p, 0.0, &c0);
        plant.set_rtol(1e-11);
        plant.advance(t_s, u, &Held(c0)).unwrap();
        plant
    };
    let rates = |plant: &Plant| Vector2::new(plant.state()[OMEGA_AZ], plant.state()[OMEGA_EL]);
    // The held rate steps at t_s: the impulse.
    let mut step = before();
    step.advance(t_end, u, &Held(c1)).unwrap();
    // The same step without the impulse (Omega continuous, as the per-axis model).
    let mut no_impulse = before();
    let (t, x) = (no_impulse.time(), *no_impulse.state());
    no_impulse.set_state(t, x);
    no_impulse.advance(t_end, u, &Held(c1)).unwrap();
    let wrong = (rates(&no_impulse) - rates(&step)).norm();
    // Ramps over a shrinking interval delta.
    let errors: Vec<f64> = [8e-3, 4e-3, 2e-3, 1e-3]
        .iter()
        .map(|&delta| {
            let mut ramp = before();
            let motion =
                Linear { value: c0, rate: CarrierState { a_b: Vector3::zeros(), w_b: (w1 - w0) / delta }, t0: t_s };
            ramp.advance(t_s + delta, u, &motion).unwrap();
            ramp.advance(t_end, u, &Held(c1)).unwrap();
            (rates(&ramp) - rates(&step)).norm()
        })
        .collect();
    let slopes: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("impulse vs ramps: errors {errors:?}, slopes {slopes:?}; without the impulse {wrong:e}");
    assert!(slopes.iter().all(|s| (0.85..1.15).contains(s)), "slopes {slopes:?} (errors {errors:?})");
    assert!(errors[3] < 1e-2 * wrong, "the impulse matters: {wrong:e} vs {}", errors[3]);
}

/// The reference: joint angles and rates, currents and bristle states, integrated by RK4 at
/// a fixed step with Euler's equations of both bodies.
struct Reference {
    p: PlantParams,
    i_a: Matrix3<f64>,
    i_e: Matrix3<f64>,
}

/// [psi, theta, dpsi/dt, dtheta/dt, i_az, i_el, z_az, z_el].
type Q = SVector<f64, 8>;

impl Reference {
    fn new(p: PlantParams) -> Self {
        let (i_a, i_e) = tensors(&p);
        Self { p, i_a, i_e }
    }

    /// The joint-axis residuals of Euler's equations for joint accelerations `qdd`: z_A of
    /// (A + E) and y_E of E, minus the joint torques `tau`.
    #[allow(clippy::too_many_arguments)]
    fn residual(
        &self,
        q: &Q,
        qdd: Vector2<f64>,
        w_b: &Vector3<f64>,
        dw_b: &Vector3<f64>,
        tau: Vector2<f64>,
    ) -> Vector2<f64> {
        let (r_ba, r_ae) = (rot_base_to_azimuth(q[0]), rot_azimuth_to_elevation(q[1]));
        let (w_a, w_e) = body_rates(q[0], q[1], q[2], q[3], w_b);
        // A rotates relative to B at dpsi/dt z_A, E relative to A at dtheta/dt y_E: the
        // components of a vector fixed in the parent change at -w_rel x (.).
        let r_w = r_ba * w_b;
        let dw_a = -(Vector3::z() * q[2]).cross(&r_w) + r_ba * dw_b + Vector3::z() * qdd[0];
        let dw_e = -(Vector3::y() * q[3]).cross(&(r_ae * w_a)) + r_ae * dw_a + Vector3::y() * qdd[1];
        let m_a = self.i_a * dw_a + w_a.cross(&(self.i_a * w_a));
        let m_e = self.i_e * dw_e + w_e.cross(&(self.i_e * w_e));
        Vector2::new(m_a.z + (r_ae * Vector3::z()).dot(&m_e), m_e.y) - tau
    }

    fn rhs(&self, q: &Q, u: Voltages, c: &CarrierState, dc: &CarrierState) -> Q {
        let p = &self.p;
        let (v_az, v_el) = (q[2], q[3]);
        let f_az = p.az.friction.evaluate(v_az, q[6]);
        let f_el = p.el.friction.evaluate(v_el, q[7]);
        let tb = p.unbalance.torques(q[0], q[1], &c.a_b);
        let tau = Vector2::new(p.az.k_t * q[4] + tb.az - f_az.torque, p.el.k_t * q[5] + tb.el - f_el.torque);
        // The residual is affine in the joint accelerations: r = M qdd + b.
        let b = self.residual(q, Vector2::zeros(), &c.w_b, &dc.w_b, tau);
        let m0 = self.residual(q, Vector2::x(), &c.w_b, &dc.w_b, tau) - b;
        let m1 = self.residual(q, Vector2::y(), &c.w_b, &dc.w_b, tau) - b;
        let qdd = Matrix2::from_columns(&[m0, m1]).lu().solve(&(-b)).unwrap();
        Q::from([
            v_az,
            v_el,
            qdd[0],
            qdd[1],
            (u.az - p.az.r * q[4] - p.az.k_e * v_az) / p.az.l,
            (u.el - p.el.r * q[5] - p.el.k_e * v_el) / p.el.l,
            f_az.z_dot,
            f_el.z_dot,
        ])
    }

    /// RK4 from `t0` to `t1` in steps of about `h`.
    fn advance<M: CarrierMotion>(&self, q: &mut Q, t0: f64, t1: f64, h: f64, u: Voltages, m: &M) {
        let n = ((t1 - t0) / h).ceil() as usize;
        let h = (t1 - t0) / n as f64;
        let f = |t: f64, q: &Q| {
            let (c, dc) = m.at(t);
            self.rhs(q, u, &c, &dc)
        };
        for k in 0..n {
            let t = t0 + k as f64 * h;
            let k1 = f(t, q);
            let k2 = f(t + h / 2.0, &(*q + k1 * (h / 2.0)));
            let k3 = f(t + h / 2.0, &(*q + k2 * (h / 2.0)));
            let k4 = f(t + h, &(*q + k3 * h));
            *q += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
    }

    /// (Omega_az, Omega_el) = ((w_A)_z, (w_E)_y).
    fn rates(&self, q: &Q, w_b: &Vector3<f64>) -> (f64, f64) {
        let (w_a, w_e) = body_rates(q[0], q[1], q[2], q[3], w_b);
        (w_a.z, w_e.y)
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test rigid_body")]
fn matches_an_independent_integration_of_eulers_equations() {
    let mut p = PlantParams::default();
    p.rigid.enabled = true;
    p.initial = gimbal_model::params::InitialState { psi: 0.2, theta: 0.3, omega_az: 0.0, omega_el: 0.0 };
    let base = Base { turning: true };
    let c0 = base.at(0.0).0;
    let mut plant = Plant::new(p, 0.0, &c0);
    let x0 = *plant.state();
    let reference = Reference::new(p);
    let q0 = Q::from([
        x0[PSI],
        x0[THETA],
        x0[OMEGA_AZ] - c0.w_b.z,
        x0[OMEGA_EL] - (rot_base_to_azimuth(x0[PSI]) * c0.w_b).y,
        0.0,
        0.0,
        x0[Z_AZ],
        x0[Z_EL],
    ]);
    let t_end = 3.0;
    let rates = run(&mut plant, &base, t_end);
    // The reference at 5 us, and at 10 us to bound its own error: RK4 converges here at about
    // order 2.4 (LuGre's |v| kinks where a joint rate reverses), so the finer run's error is
    // below a third of their distance.
    let (mut q, mut coarse) = (q0, q0);
    let (mut worst, mut per_axis, mut own) = (0.0f64, 0.0f64, 0.0f64);
    let mut per_axis_plant = Plant::new(PlantParams { rigid: Default::default(), ..p }, 0.0, &c0);
    let per_axis_rates = run(&mut per_axis_plant, &base, t_end);
    for (k, (plant_rates, axis_rates)) in rates.iter().zip(&per_axis_rates).enumerate() {
        let (t0, t1) = (k as f64 * 0.005, (k + 1) as f64 * 0.005);
        reference.advance(&mut q, t0, t1, 5e-6, slewing(t0), &base);
        reference.advance(&mut coarse, t0, t1, 1e-5, slewing(t0), &base);
        let w_b = base.at(t1).0.w_b;
        let (oa, oe) = reference.rates(&q, &w_b);
        let (ca, ce) = reference.rates(&coarse, &w_b);
        own = own.max((ca - oa).abs()).max((ce - oe).abs());
        worst = worst.max((plant_rates.0 - oa).abs()).max((plant_rates.1 - oe).abs());
        per_axis = per_axis.max((axis_rates.0 - oa).abs()).max((axis_rates.1 - oe).abs());
    }
    println!(
        "two-body plant at rtol 1e-6 vs the reference: {worst:e} rad/s; the per-axis plant departs by {per_axis:e}; \
         reference at 10 us vs 5 us: {own:e}"
    );
    assert!(own < 1e-8, "the reference is not converged: {own:e}");
    assert!(worst < 1e-6, "{worst:e}");
    assert!(per_axis > 1e-3, "the coupling matters here: {per_axis:e}");
}
