//! The elevation's end stops (`el_stops`) against the physics of the contact: the critically
//! damped arrival in closed form, the contract's 10 mrad at 2 rad/s, the energy the damping
//! takes, resting on a stop under gravity without chatter, and slews into both stops in
//! Co-Simulation against a Model Exchange importer's integration with its state events.

use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::end_stops::Contact;
use gimbal_model::params::{EndStopParams, LuGreParams, PlantParams, UnbalanceParams, STOP_FREQUENCY};
use gimbal_model::plant::Plant;
use gimbal_model::state::{index::*, State, Voltages};
use nalgebra::Vector3;

fn rest() -> Held {
    Held(CarrierState::at_rest(9.81))
}

fn with_stops(mut p: PlantParams) -> PlantParams {
    p.stops.enabled = true;
    p
}

/// No friction, unbalance or motor torque: the elevation coasts into the stop.
fn coasting(theta: f64, omega_el: f64, stops: EndStopParams) -> Plant {
    let mut p = PlantParams::default();
    for a in [&mut p.az, &mut p.el] {
        a.friction = LuGreParams { enabled: false, ..a.friction };
        a.k_e = 0.0;
    }
    p.unbalance = UnbalanceParams { m_e: 0.0, m_a: 0.0, ..p.unbalance };
    p.stops = EndStopParams { enabled: true, ..stops };
    p.initial.theta = theta;
    p.initial.omega_el = omega_el;
    let mut plant = Plant::new(p, 0.0, &rest().0);
    plant.set_rtol(1e-10);
    plant
}

#[test]
fn a_critically_damped_arrival_follows_the_closed_form() {
    // Arriving at v0 = 2 rad/s at t_c = 5 ms, the penetration is x = v0 s e^(-w s), s = t - t_c.
    let stops = EndStopParams::default();
    let (v0, w) = (2.0, STOP_FREQUENCY);
    let mut plant = coasting(stops.theta_max - 0.01, v0, stops);
    let t_c = 0.005;
    let mut worst = 0.0f64;
    let mut deepest = 0.0f64;
    for k in 1..=1000 {
        let t = k as f64 * 1e-4;
        plant.advance(t, Voltages::default(), &rest()).unwrap();
        let s = t - t_c;
        let expected =
            if s <= 0.0 { stops.theta_max - 0.01 + v0 * t } else { stops.theta_max + v0 * s * (-w * s).exp() };
        worst = worst.max((plant.state()[THETA] - expected).abs());
        deepest = deepest.max(plant.state()[THETA] - stops.theta_max);
        assert_eq!(plant.contact(), if s > 0.0 { Contact::Max } else { Contact::Free }, "t = {t}");
    }
    let bound = v0 / (w * std::f64::consts::E);
    println!("closed form: largest error {worst:e} rad; penetration {deepest:e} rad (v0/(e w) = {bound:e})");
    assert!(worst < 1e-8, "{worst:e}");
    assert!(deepest <= bound && deepest > 0.999 * bound);
}

#[test]
fn the_defaults_stop_a_driven_elevation_arriving_at_2_rad_s_within_10_mrad() {
    // The full plant (friction, unbalance under gravity, back-EMF) with the motor pushing at
    // full voltage into each stop, arriving faster than 2 rad/s; 5 ms steps at the default
    // rtol, the state read every 0.5 ms.
    for (theta_0, omega, u) in [(0.5, 2.0, 26.0), (-1.9, -2.0, -26.0)] {
        let mut p = with_stops(PlantParams::default());
        p.initial.theta = theta_0;
        p.initial.omega_el = omega;
        let mut plant = Plant::new(p, 0.0, &rest().0);
        let (mut deepest, mut arrival) = (0.0f64, None);
        for k in 1..=400 {
            plant.advance(k as f64 * 5e-4, Voltages { az: 0.0, el: u }, &rest()).unwrap();
            let x = plant.state();
            let past = (x[THETA] - p.stops.theta_max).max(p.stops.theta_min - x[THETA]);
            if past > 0.0 && arrival.is_none() {
                arrival = Some(x[OMEGA_EL]);
            }
            deepest = deepest.max(past);
        }
        println!("driven at {u} V: arrived at {:?} rad/s, {deepest:e} rad past the limit", arrival);
        assert!(arrival.unwrap().abs() >= 2.0);
        assert!(deepest < 0.01, "{deepest:e}");
        assert_eq!(plant.contact().at_stop(), u.signum() as i32);
    }
}

#[test]
fn the_damping_takes_the_energy_the_rebound_lacks() {
    // An underdamped contact (zeta = 0.2): the elevation leaves the stop after pi/w_d at
    // -v0 exp(-zeta pi / sqrt(1 - zeta^2)), and the kinetic energy lost is the integral of
    // c v^2 over the contact (the spring's energy is zero again at the limit).
    let zeta = 0.2;
    let j = PlantParams::default().el.j;
    let w = STOP_FREQUENCY;
    let stops = EndStopParams { damping: zeta * 2.0 * j * w, ..Default::default() };
    let v0 = 2.0;
    let mut plant = coasting(stops.theta_max - 0.01, v0, stops);
    let h = 2e-6;
    let (mut dissipated, mut contacts, mut last) = (0.0, 0, Contact::Free);
    let mut v_prev = v0;
    for k in 1..=20_000 {
        plant.advance(k as f64 * h, Voltages::default(), &rest()).unwrap();
        let v = plant.state()[OMEGA_EL];
        let contact = plant.contact();
        if contact != last {
            contacts += 1;
            last = contact;
        }
        // Trapezoid over the steps that lie in contact (the contact's start and end fall
        // within a step: that step's share is at most h c v0^2, 4e-6 of the total).
        if contact == Contact::Max {
            dissipated += 0.5 * h * stops.damping * (v * v + v_prev * v_prev);
        }
        v_prev = v;
    }
    let v_exit = plant.state()[OMEGA_EL];
    let expected = -v0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let lost = 0.5 * j * (v0 * v0 - v_exit * v_exit);
    println!(
        "rebound at {v_exit} rad/s (closed form {expected}); energy lost {lost:e} J, c v^2 integrated {dissipated:e} J"
    );
    assert_eq!(contacts, 2, "one contact, begun and ended");
    assert_eq!(plant.contact(), Contact::Free);
    assert!((v_exit - expected).abs() < 1e-8 * v0, "{v_exit} vs {expected}");
    assert!((dissipated - lost).abs() < 1e-4 * lost, "{dissipated} vs {lost}");
}

#[test]
fn resting_on_a_stop_under_gravity_does_not_chatter() {
    // The unbalance pushes the elevation up into theta_max with 0.12 N.m, more than static
    // friction holds (T_s = 0.066 N.m); the motor is off.
    let mut p = with_stops(PlantParams::default());
    p.unbalance.r_e = Vector3::new(-5e-3, 0.0, 0.0);
    p.initial.theta = 0.5;
    let mut plant = Plant::new(p, 0.0, &rest().0);
    let mut changes = 0;
    let mut last = plant.contact();
    let mut thetas = Vec::new();
    for k in 1..=1000 {
        plant.advance(k as f64 * 0.005, Voltages::default(), &rest()).unwrap();
        if plant.contact() != last {
            changes += 1;
            last = plant.contact();
        }
        thetas.push(plant.state()[THETA]);
    }
    let tail = &thetas[200..];
    let spread = tail.iter().cloned().fold(f64::MIN, f64::max) - tail.iter().cloned().fold(f64::MAX, f64::min);
    let deflection = thetas.last().unwrap() - p.stops.theta_max;
    println!(
        "resting: {changes} contact change(s), deflection {deflection:e} rad, spread over the last 4 s {spread:e}"
    );
    assert_eq!(changes, 1);
    assert_eq!(plant.contact(), Contact::Max);
    // Held by the spring against the unbalance less what the bristles carry: between
    // (T_bal - T_s)/k and (T_bal + T_s)/k.
    let t_bal = 3.0 * 9.81 * 5e-3 * 0.6f64.cos();
    let k = p.stops.stiffness;
    assert!(deflection > (t_bal - 0.0664) / k && deflection < (t_bal + 0.0664) / k, "{deflection:e}");
    assert!(spread < 1e-6, "{spread:e}");
}

/// A Model Exchange importer in miniature: RK4 at a fixed step on the plant's derivatives,
/// the event indicators watched after each step, a crossing located by bisection and the
/// contact updated there (the derivatives keep the contact between events).
fn model_exchange(plant: &mut Plant, t1: f64, u: Voltages, h: f64) {
    let c = rest().0;
    let f = |pl: &Plant, t: f64, x: &State| {
        let mut p = pl.clone();
        p.set_state(t, *x);
        p.derivatives(u, 28.0, &c)
    };
    let rk4 = |pl: &Plant, t: f64, x: &State, h: f64| {
        let k1 = f(pl, t, x);
        let k2 = f(pl, t + h / 2.0, &(x + k1 * (h / 2.0)));
        let k3 = f(pl, t + h / 2.0, &(x + k2 * (h / 2.0)));
        let k4 = f(pl, t + h, &(x + k3 * h));
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    };
    let signs = |pl: &Plant| pl.event_indicators().map(|g| g > 0.0);
    while plant.time() < t1 - 1e-12 {
        let (t, x) = (plant.time(), *plant.state());
        let step = h.min(t1 - t);
        let before = signs(plant);
        let mut trial = plant.clone();
        trial.set_state(t + step, rk4(plant, t, &x, step));
        if signs(&trial) == before {
            *plant = trial;
            continue;
        }
        // Bisect the step for the crossing, and land just past it.
        let (mut lo, mut hi) = (0.0, step);
        while hi - lo > 1e-13 {
            let mid = 0.5 * (lo + hi);
            let mut p = plant.clone();
            p.set_state(t + mid, rk4(plant, t, &x, mid));
            if signs(&p) == before {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let next = rk4(plant, t, &x, hi);
        plant.set_state(t + hi, next);
        plant.update_contact();
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test end_stops")]
fn slews_into_both_stops_agree_in_co_simulation_and_model_exchange() {
    for rigid in [false, true] {
        let mut p = with_stops(PlantParams::default());
        p.rigid.enabled = rigid;
        p.initial.theta = 0.3;
        p.initial.omega_az = 1.0;
        slew_into_both_stops(p);
    }
}

/// +10 V into theta_max, then -10 V across the travel into theta_min.
fn slew_into_both_stops(p: PlantParams) {
    let legs = [(0.6, 10.0), (3.0, -10.0)];
    let mut cs = Plant::new(p, 0.0, &rest().0);
    cs.set_rtol(1e-9);
    let mut me = cs.clone();
    let mut seen = Vec::new();
    let mut worst = 0.0f64;
    let mut t0 = 0.0;
    for (t_end, u_el) in legs {
        let u = Voltages { az: 0.0, el: u_el };
        let n = ((t_end - t0) / 0.005f64).round() as usize;
        for k in 1..=n {
            let t = t0 + k as f64 * 0.005;
            cs.advance(t, u, &rest()).unwrap();
            model_exchange(&mut me, t, u, 2e-5);
            worst = worst.max((cs.state()[THETA] - me.state()[THETA]).abs());
            assert_eq!(cs.contact(), me.contact(), "t = {t}");
            if seen.last() != Some(&cs.contact()) {
                seen.push(cs.contact());
            }
        }
        t0 = t_end;
    }
    println!(
        "slews (rigid_body {}): contacts {seen:?}; CS vs ME largest theta difference {worst:e} rad",
        p.rigid.enabled
    );
    assert_eq!(seen, [Contact::Free, Contact::Max, Contact::Free, Contact::Min]);
    assert!(worst < 1e-6, "{worst:e}");
}
