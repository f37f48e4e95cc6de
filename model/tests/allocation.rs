//! The hot path allocates nothing: advancing the closed loop, the plant and the controller.

use gimbal_model::carrier::{CarrierMotion, Held};
use gimbal_model::closed_loop::ClosedLoop;
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::PaperScenario;
mod counting;
use counting::allocations;

#[test]
fn advancing_the_closed_loop_allocates_nothing() {
    for mode in [FeedforwardMode::Off, FeedforwardMode::Proper, FeedforwardMode::Predictive] {
        let s = PaperScenario { ff_mode: mode, ..Default::default() };
        let motion = s.motion();
        let refs = s.references();
        let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        let before = allocations();
        for k in 1..=2000 {
            let t = k as f64 * 0.0005;
            cl.advance(t, &refs, &motion).unwrap();
            cl.advance(t + 0.0005, &refs, &Held(motion.at(t).0)).unwrap();
        }
        assert_eq!(allocations() - before, 0, "mode {mode:?} allocated");
    }
}

#[test]
fn the_two_body_plant_with_its_end_stops_allocates_nothing() {
    use gimbal_model::carrier::{CarrierState, Linear};
    use gimbal_model::plant::Plant;
    use gimbal_model::state::Voltages;
    use nalgebra::Vector3;
    let mut p = gimbal_model::params::PlantParams::default();
    p.rigid.enabled = true;
    p.stops.enabled = true;
    p.initial.theta = 0.5;
    p.initial.omega_el = 2.0;
    let c = CarrierState { a_b: Vector3::new(0.0, 0.0, 9.81), w_b: Vector3::new(0.5, 0.35, 0.25) };
    let mut plant = Plant::new(p, 0.0, &c);
    let before = allocations();
    for k in 1..=400 {
        let t = k as f64 * 0.005;
        // A base rate stepping each step (an impulse), through contact with theta_max.
        let value = CarrierState { w_b: c.w_b * (1.0 + 0.01 * (k % 2) as f64), ..c };
        let rate = CarrierState { a_b: Vector3::zeros(), w_b: Vector3::new(0.1, -0.1, 0.2) };
        let motion = Linear { value, rate, t0: t - 0.005 };
        plant.advance(t, Voltages { az: 5.0, el: 3.0 }, &motion).unwrap();
    }
    assert_eq!(plant.contact(), gimbal_model::end_stops::Contact::Max);
    assert_eq!(allocations() - before, 0, "allocated");
}

/// Everything on at once: the sensor presets with both low-passes, the two-body plant, the
/// end stops and the pointing loop on a target (issue 31's cases).
#[test]
fn the_closed_loop_with_sensors_pointing_and_the_two_body_plant_allocates_nothing() {
    use gimbal_model::closed_loop::References;
    use gimbal_model::pointing::{Aim, PointingMode, Target};
    use gimbal_model::sensors::SensorParams;
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let motion = s.motion();
    let mut plant = s.plant_params();
    plant.rigid.enabled = true;
    plant.stops.enabled = true;
    let mut params = s.controller_params();
    params.sensors = SensorParams { seed: 4, gyro_bandwidth: 200.0, ..SensorParams::typical() };
    let target = Target { position: nalgebra::Vector3::new(400.0, 100.0, 300.0), ..Default::default() };
    let refs = References { aim: Aim { mode: PointingMode::Target, target, ..Default::default() }, ..s.references() };
    let mut cl = ClosedLoop::new(plant, params, 0.0, &refs, &motion.at(0.0).0);
    let before = allocations();
    for k in 1..=400 {
        cl.advance(k as f64 * 0.005, &refs, &Held(motion.at(k as f64 * 0.005).0)).unwrap();
    }
    assert_eq!(allocations() - before, 0, "allocated");
    assert!(cl.command().pointing.error.is_finite());
}
