//! Accuracy, step-size independence, determinism and allocation-free stepping of the plant
//! integrator on the paper's scenario.

use gimbal_model::carrier::{CarrierMotion, Held};
use gimbal_model::closed_loop::{measure, ClosedLoop};
use gimbal_model::controller::{Controller, FeedforwardMode};
use gimbal_model::integrator::OdeSystem;
use gimbal_model::plant::{Plant, PlantOde};
use gimbal_model::scenario::PaperScenario;
use gimbal_model::state::{index::*, State, Voltages};
use nalgebra::Vector3;

const SAMPLES: usize = 2000; // 10 s at 200 Hz

/// The scenario (mode 1, continuous chirp) with the plant integrator at `rtol`: (omega_az, omega_el) at each
/// sample instant.
fn rodas_run(rtol: f64) -> Vec<[f64; 2]> {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let motion = s.motion();
    let refs = s.references();
    let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
    cl.plant_mut().set_rtol(rtol);
    let t = s.controller_params().t_sample;
    (1..=SAMPLES)
        .map(|k| {
            cl.advance(k as f64 * t, &refs, &motion).unwrap();
            let x = cl.plant().state();
            [x[OMEGA_AZ], x[OMEGA_EL]]
        })
        .collect()
}

/// The same closed loop written independently with classical explicit RK4 at a fixed
/// 10 us step (well inside its stability region for the 2600 1/s electrical pole).
fn rk4_run() -> Vec<[f64; 2]> {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let motion = s.motion();
    let refs = s.references();
    let params = s.plant_params();
    let mut x: State = *Plant::new(params, 0.0, &motion.at(0.0).0).state();
    let mut ctrl = Controller::new(s.controller_params());
    let substeps = 500;
    let period = s.controller_params().t_sample;
    let h = period / substeps as f64;
    let mut result = Vec::with_capacity(SAMPLES);
    for k in 0..SAMPLES {
        let tk = k as f64 * period;
        let cmd = ctrl.sample(&measure(&x, &motion.at(tk).0, &refs));
        let ode = PlantOde::new(&params, Voltages { az: cmd.u_az, el: cmd.u_el }, &motion);
        for j in 0..substeps {
            let t = tk + j as f64 * h;
            let k1 = ode.rhs(t, &x);
            let k2 = ode.rhs(t + h / 2.0, &(x + k1 * (h / 2.0)));
            let k3 = ode.rhs(t + h / 2.0, &(x + k2 * (h / 2.0)));
            let k4 = ode.rhs(t + h, &(x + k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        result.push([x[OMEGA_AZ], x[OMEGA_EL]]);
    }
    result
}

fn max_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).flat_map(|(p, q)| [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()]).fold(0.0, f64::max)
}

#[test]
fn default_tolerance_is_within_1e_7_rad_s_of_two_independent_references() {
    let tight = rodas_run(1e-12);
    let rk4 = rk4_run();
    let default = rodas_run(gimbal_model::plant::DEFAULT_RTOL);
    let cross = max_diff(&tight, &rk4);
    let err = max_diff(&default, &tight);
    println!("rtol 1e-12 vs RK4 10 us: {cross:.2e} rad/s; rtol 1e-6 vs reference: {err:.2e} rad/s");
    assert!(cross < 1e-9, "the two references disagree by {cross}");
    assert!(err < 1e-7, "default tolerance error {err} rad/s");
}

#[test]
fn the_same_inputs_on_a_20_ms_grid_give_the_same_states_whatever_the_step() {
    let s = PaperScenario::default();
    let chirp = s.motion();
    let run_at = |step_ms: u32, rtol: f64| -> Vec<State> {
        let mut plant = Plant::new(s.plant_params(), 0.0, &chirp.at(0.0).0);
        plant.set_rtol(rtol);
        let mut states = Vec::new();
        let per_grid = 20 / step_ms;
        for n in 0..100u32 {
            // Inputs piecewise constant on the 20 ms grid.
            let tn = n as f64 * 0.02;
            let mut carrier = chirp.at(tn).0;
            carrier.w_b = Vector3::new(0.02, -0.01, 0.03) * (3.0 * tn).sin();
            let u = Voltages { az: (5.0 * tn).cos(), el: 2.0 + 3.0 * (8.0 * tn).sin() };
            for j in 1..=per_grid {
                let t = (n * 20 + j * step_ms) as f64 * 1e-3;
                plant.advance(t, u, &Held(carrier)).unwrap();
            }
            states.push(*plant.state());
        }
        states
    };
    let run = |step_ms: u32| run_at(step_ms, gimbal_model::plant::DEFAULT_RTOL);
    let (a, b, c) = (run(1), run(5), run(20));
    // Differences in units of atol_i + rtol |x_i| with rtol 1e-6 and atol 1e-6 times 1 rad,
    // 0.1 rad/s, 0.1 A and T_c/sigma_0 (stricter than the integrator's own, which allows
    // more current error): a few local tolerances of global error, nothing that depends on
    // where the steps fall.
    let p = s.plant_params();
    let atol = State::from([
        1.0,
        0.1,
        0.1,
        p.az.friction.t_c / p.az.friction.sigma_0,
        1.0,
        0.1,
        0.1,
        p.el.friction.t_c / p.el.friction.sigma_0,
    ]) * 1e-6;
    let worst = |p: &[State], q: &[State]| {
        p.iter().zip(q).map(|(x, y)| (x - y).abs().component_div(&(atol + x.abs() * 1e-6)).max()).fold(0.0, f64::max)
    };
    let rates = |p: &[State], q: &[State]| {
        p.iter()
            .zip(q)
            .map(|(x, y)| (x[OMEGA_AZ] - y[OMEGA_AZ]).abs().max((x[OMEGA_EL] - y[OMEGA_EL]).abs()))
            .fold(0.0, f64::max)
    };
    let (ab, ac) = (worst(&a, &b), worst(&a, &c));
    let (rab, rac) = (rates(&a, &b), rates(&a, &c));
    println!("largest difference in tolerance units: 1 vs 5 ms {ab:.2}, 1 vs 20 ms {ac:.2}; in the rates {rab:.1e}, {rac:.1e} rad/s");
    assert!(ab < 10.0 && ac < 10.0);
    // Against a tight run each is within 2e-7 rad/s: the rate inputs jump every 20 ms and the
    // bristle states follow them at the integrator's stiff order 2 (see gimbal_model::integrator).
    let reference = run_at(1, 1e-12);
    let errors = [rates(&a, &reference), rates(&b, &reference), rates(&c, &reference)];
    println!(
        "rate errors against rtol 1e-12, 1 / 5 / 20 ms steps: {:.1e}, {:.1e}, {:.1e} rad/s",
        errors[0], errors[1], errors[2]
    );
    assert!(errors.iter().all(|e| *e < 2e-7), "{errors:?}");
    assert!(rab < 2e-7 && rac < 2e-7);
}

#[test]
fn runs_are_deterministic() {
    let s = PaperScenario { ff_mode: FeedforwardMode::Predictive, ..Default::default() };
    let (a, b) = (s.run().unwrap(), s.run().unwrap());
    assert!(a.outputs.iter().zip(&b.outputs).all(|(x, y)| x == y));
    assert!(a.outputs.iter().map(|o| o.omega_el.to_bits()).eq(b.outputs.iter().map(|o| o.omega_el.to_bits())));
}

/// The armature transient after each voltage jump is carried analytically
/// (gimbal_model::armature), so the integrator's steps follow the smooth dynamics. On the
/// paper's scenario (10 s, the chirp to 10 Hz): with the carrier held per 5 ms sample, as a
/// co-simulation master gives it, one step per sample; with the chirp continuous inside the
/// samples 1.3, the second steps where the 6-10 Hz chirp itself needs them. Resolving the
/// transient numerically took 4.3. Step counts are deterministic, so this is a regression check
/// of the work, not a timing.
#[test]
fn the_armature_transient_costs_no_steps() {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let motion = s.motion();
    let refs = s.references();
    let t = s.controller_params().t_sample;
    for held in [true, false] {
        let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        for k in 1..=SAMPLES {
            let t1 = k as f64 * t;
            if held {
                cl.advance(t1, &refs, &Held(motion.at(t1 - t).0)).unwrap();
            } else {
                cl.advance(t1, &refs, &motion).unwrap();
            }
        }
        let st = cl.plant().solver_stats();
        let per_sample = st.accepted as f64 / SAMPLES as f64;
        println!("carrier held {held}: accepted steps per sample {per_sample:.3}, rejected {}", st.rejected);
        let bound = if held { 1.01 } else { 1.5 };
        assert!(per_sample < bound, "{per_sample} accepted steps per sample");
        assert!(st.rejected * 10 < st.accepted, "{} rejected of {} accepted steps", st.rejected, st.accepted);
    }
}

/// With the sensor presets (FOG noise, the 400 Hz accelerometer, 19-bit encoders) the idle
/// azimuth creeps in its bristles under the noisy gyro's feedback: 4.0 ROS4 steps per sample
/// until the armature transient carried the bristle's part of its mode (gimbal_model::armature),
/// and 20 before the accelerometer's low-pass stopped stopping the plant at its grid points.
/// The step count is deterministic (a check of the work, not a timing); the rates stay within
/// the tolerance of an rtol 1e-12 run with the same noise.
#[test]
fn the_sensor_presets_cost_under_two_steps_per_sample_at_the_default_accuracy() {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let mut params = s.controller_params();
    params.sensors = gimbal_model::sensors::SensorParams { seed: 11, ..gimbal_model::sensors::SensorParams::typical() };
    let motion = s.motion();
    let refs = s.references();
    let t = params.t_sample;
    let run = |rtol: f64| {
        let mut cl = ClosedLoop::new(s.plant_params(), params, 0.0, &refs, &motion.at(0.0).0);
        cl.plant_mut().set_rtol(rtol);
        let rates: Vec<[f64; 2]> = (1..=400)
            .map(|k| {
                let t1 = k as f64 * t;
                cl.advance(t1, &refs, &Held(motion.at(t1 - t).0)).unwrap();
                [cl.plant().state()[OMEGA_AZ], cl.plant().state()[OMEGA_EL]]
            })
            .collect();
        (rates, cl.plant().solver_stats())
    };
    let (default, stats) = run(gimbal_model::plant::DEFAULT_RTOL);
    let (tight, _) = run(1e-12);
    let per_sample = (stats.accepted + stats.rejected) as f64 / 400.0;
    let err = max_diff(&default, &tight);
    println!("sensor presets: {per_sample:.2} ROS4 steps per sample, rate error against rtol 1e-12 {err:.1e} rad/s");
    assert!(per_sample < 2.0, "{per_sample} steps per sample");
    assert!(err < 1e-7, "{err} rad/s");
}
