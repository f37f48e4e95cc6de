//! The scenarios of the doStep latency bench (`fmu/benches/do_step_latency`) are what their
//! names claim, so that the bench keeps measuring what README says it measures: the voltage
//! saturates, stick-slip reverses the rates, the shock reaches 50 g in the plant, the sensors
//! add noise, the estimator moves; and the model crate's mirror, which counts the bench's
//! integrator work, steps bit for bit as the FMU does in both standards. The pointing runs of
//! `fmu/benches/pointing_cost.rs` keep their commands, and each one's replay in pointing_mode 0
//! drives the same plant, so that the bench compares the same work. A few hundred steps each:
//! quick in the debug profile. Nothing here is timed.

#[path = "../benches/do_step_latency/scenarios.rs"]
mod scenarios;

use gimbal_model::state::index::{I_AZ, I_EL, OMEGA_AZ, OMEGA_EL, PSI, THETA};
use scenarios::*;

fn scenario(name: &str) -> &'static Scenario {
    SCENARIOS.iter().find(|s| s.name == name).unwrap()
}

/// `steps` steps of `s` through `standard`; after each, the outputs `names`.
fn run(s: &Scenario, standard: Standard, steps: u64, names: &[&str]) -> Vec<Vec<f64>> {
    run_with(s, standard, steps, names, |k| (s.inputs)(k as f64 * H))
}

/// As [`run`], with the inputs `inputs(k)` at step k.
fn run_with(
    s: &Scenario,
    standard: Standard,
    steps: u64,
    names: &[&str],
    inputs: impl Fn(usize) -> Inputs,
) -> Vec<Vec<f64>> {
    let f = Instance::start_with(standard, s, &inputs(0));
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    (0..steps)
        .map(|k| {
            let t = k as f64 * H;
            f.set_inputs(t, &inputs(k as usize));
            check(f.do_step(t), "doStep");
            let mut y = vec![f64::NAN; vrs.len()];
            f.get_reals(&vrs, &mut y);
            y
        })
        .collect()
}

/// Sign changes of a sequence, zeros skipped.
fn reversals(xs: impl Iterator<Item = f64>) -> usize {
    let signs: Vec<bool> = xs.filter(|x| *x != 0.0).map(|x| x > 0.0).collect();
    signs.windows(2).filter(|w| w[0] != w[1]).count()
}

#[test]
fn the_mirror_steps_bit_for_bit_as_the_fmu_in_both_standards() {
    let names = [
        "psi", "theta", "omega_az", "omega_el", "i_az", "i_el", "u_az", "u_el",
    ];
    for s in SCENARIOS {
        let steps = 300;
        let fmi2 = run(s, Standard::Fmi2, steps, &names);
        assert_eq!(
            fmi2,
            run(s, Standard::Fmi3, steps, &names),
            "{}: FMI 3.0 differs",
            s.name
        );
        let mut m = Mirror::new(s);
        for (k, y) in fmi2.iter().enumerate() {
            let work = m.step(k as u64);
            // The sample at t_0 runs in initialization, each later one at its step's start.
            assert_eq!(work.samples, u32::from(k > 0), "{}: step {k}", s.name);
            assert!(work.attempts >= 1, "{}: a step integrates", s.name);
            let x = m.cl.plant().state();
            let c = m.cl.command();
            let mirror = [
                x[PSI],
                x[THETA],
                x[OMEGA_AZ],
                x[OMEGA_EL],
                x[I_AZ],
                x[I_EL],
                c.u_az,
                c.u_el,
            ];
            assert_eq!(y[..], mirror, "{}: step {k}: FMU vs mirror", s.name);
        }
    }
}

#[test]
fn the_saturation_scenario_holds_both_voltages_at_u_max_of_either_sign() {
    let y = run(
        scenario("saturation"),
        Standard::Fmi2,
        200,
        &["u_az", "u_el", "u_max"],
    );
    let u_max = y[0][2];
    for (axis, name) in [(0, "u_az"), (1, "u_el")] {
        let high = y.iter().filter(|r| r[axis] == u_max).count();
        let low = y.iter().filter(|r| r[axis] == -u_max).count();
        assert!(
            high > 20 && low > 20,
            "{name}: {high} steps at +u_max, {low} at -u_max of 200"
        );
    }
}

#[test]
fn the_stick_slip_scenario_reverses_both_rates_below_the_stribeck_velocity() {
    // 3 s: the reference crosses zero at 1 s and 2 s, the rates a little later (friction
    // holds them near zero first).
    let y = run(
        scenario("stick-slip"),
        Standard::Fmi2,
        600,
        &["psi_dot", "theta_dot", "el_omega_s"],
    );
    let omega_s = y[0][2];
    for (axis, name) in [(0, "psi_dot"), (1, "theta_dot")] {
        let n = reversals(y.iter().map(|r| r[axis]));
        let peak = y.iter().map(|r| r[axis].abs()).fold(0.0, f64::max);
        assert!(n >= 2, "{name} reverses {n} times");
        assert!(
            peak < omega_s,
            "{name} peaks at {peak} rad/s, above omega_s {omega_s}"
        );
        assert!(
            peak > 0.5 * CREEP_AMPLITUDE,
            "{name} barely moves: {peak} rad/s"
        );
    }
}

#[test]
fn the_shock_reaches_the_plant_at_50_g() {
    let s = scenario("shock");
    let peak = (s.inputs)(H).a_b[2] - G;
    assert!(
        (peak - 50.0 * G).abs() < 1e-9 * peak,
        "the master's peak sample {peak} m/s2"
    );
    // The unbalance torque scales with the carrier's acceleration: 51 g against 1 g.
    let y = run(s, Standard::Fmi2, 3, &["T_bal_el"]);
    let ratio = y[1][0] / y[0][0];
    assert!(
        (45.0..57.0).contains(&ratio),
        "T_bal_el grows {ratio} times in the shock"
    );
}

#[test]
fn the_sensor_scenario_adds_noise_and_integrates_the_low_pass_grid() {
    let names = ["u_fb_el"];
    let ideal = run(scenario("paper"), Standard::Fmi2, 100, &names);
    let noisy = run(scenario("sensors"), Standard::Fmi2, 100, &names);
    let diff = ideal
        .iter()
        .zip(&noisy)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        diff > 1e-4,
        "the sensors change the feedback by {diff} V only"
    );
    // The 400 Hz accelerometer low-pass is integrated on its grid of 20 points per sample from
    // the carrier's motion alone, so the plant is not stopped at the grid points (it was: 20
    // integrator steps per sample). With a_B held over each step it is the filter's exact
    // solution y_(k+1) = a_k + (y_k - a_k) e^(-H/tau), from y_0 = a_0 (settled).
    let mut m = Mirror::new(scenario("sensors"));
    let tau = 1.0 / (2.0 * std::f64::consts::PI * 400.0);
    let mut exact = G + scenarios::chirp(0.0);
    let mut attempts = 0;
    for k in 0..200 {
        attempts += m.step(k).attempts;
        let a = G + scenarios::chirp(k as f64 * H);
        exact = a + (exact - a) * (-H / tau).exp();
        let lag = m.cl.sampler().lags().expect("the bandwidth is on").acc[2].y;
        assert!(
            (lag - exact).abs() < 1e-12 * exact.abs(),
            "step {k}: the low-pass reads {lag}, its exact solution {exact}"
        );
    }
    assert!(
        attempts < 200 * 4,
        "{attempts} integrator steps in 200 samples"
    );
}

#[test]
fn the_adaptation_scenario_moves_the_estimates_from_zero() {
    let y = run(
        scenario("adaptation"),
        Standard::Fmi2,
        1000,
        &["ff_el_A_hat", "ff_el_B_hat"],
    );
    assert_eq!(y[0], [0.0, 0.0], "the estimates start at the given 0");
    let last = y.last().unwrap();
    assert!(
        last[0] != 0.0 || last[1] != 0.0,
        "after 5 s the estimates still read {last:?}"
    );
}

#[test]
fn free_stops_change_nothing_and_the_two_body_plant_does() {
    let names = ["theta", "omega_el", "omega_az", "u_el", "u_az"];
    let paper = run(scenario("paper"), Standard::Fmi2, 400, &names);
    // Free of contact the stops add nothing to eqs 8: the same run to the bit.
    assert_eq!(
        paper,
        run(scenario("stops-free"), Standard::Fmi2, 400, &names)
    );
    // The two-body plant's coupling needs the azimuth or the base turning: here neither does,
    // so the paper's run comes out the same through the two-body equations (the bench times
    // their evaluation, not a different motion).
    assert_eq!(
        paper,
        run(scenario("rigid-body"), Standard::Fmi2, 400, &names)
    );
}

#[test]
fn the_slew_presses_into_both_stops() {
    let s = scenario("stops-slew");
    let y = run(s, Standard::Fmi2, 2400, &["theta"]);
    let theta = y.iter().map(|r| r[0]);
    let (lo, hi) = theta.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    // Pressed by the saturated loop, the contact (k = 1e4 N.m/rad) yields by millirads.
    assert!(
        hi > 0.6 && hi < 0.62 && lo < -2.0 && lo > -2.02,
        "theta within [{lo}, {hi}]"
    );
    // Pressed at each end of the 2 s half periods.
    let pressed = y.iter().filter(|r| r[0] > 0.6 || r[0] < -2.0).count();
    assert!(pressed > 300, "{pressed} of 2400 steps in contact");
}

#[test]
fn the_flyover_turns_the_azimuth_through_the_keyhole() {
    let s = scenario("keyhole");
    // The pass is at 15 s: the target from ahead-below to behind-below.
    let y = run(s, Standard::Fmi2, 4000, &["psi", "theta", "point_error"]);
    assert!(y.iter().flatten().all(|x| x.is_finite()));
    let psi_before = y[2000][0];
    let psi_after = y[3999][0];
    let turn = (psi_after - psi_before).abs();
    assert!(
        (turn - std::f64::consts::PI).abs() < 0.1,
        "the azimuth turned {turn} rad"
    );
    // Acquired before the pass and again after it.
    assert!(
        y[2000][2] < 1e-3 && y[3999][2] < 1e-3,
        "{:?} {:?}",
        y[2000],
        y[3999]
    );
}

#[test]
fn the_pointing_runs_replayed_in_mode_0_drive_the_same_plant_in_both_standards() {
    let names = [
        "psi", "theta", "omega_az", "omega_el", "i_az", "i_el", "u_az", "u_el",
    ];
    let steps = 300;
    for s in POINTING_RUNS {
        let refs = pointed_references(s, steps);
        // The references are the pointing loop's, not the rate inputs passed through.
        let passed = (s.inputs)(0.0);
        assert!(
            refs.iter()
                .all(|r| *r != [passed.omega_az_ref, passed.omega_el_ref]),
            "{}",
            s.name
        );
        let twin = replay(s);
        assert_eq!(twin.pointing_mode, 0);
        for standard in [Standard::Fmi2, Standard::Fmi3] {
            let pointed = run(s, standard, steps as u64, &names);
            let replayed = run_with(&twin, standard, steps as u64, &names, |k| {
                with_references((s.inputs)(k as f64 * H), refs[k])
            });
            assert_eq!(pointed, replayed, "{} {standard:?}", s.name);
        }
    }
}

#[test]
fn the_pointing_runs_keep_their_commands() {
    let run_of = |name: &str| {
        let s = POINTING_RUNS.iter().find(|s| s.name == name).unwrap();
        run(s, Standard::Fmi2, 1000, &["psi", "theta", "point_error"])
    };
    // Mode 1 turns the joints to (0, 0) from the paper's 0.2 rad/s and holds them there.
    let body = run_of("body");
    assert!(body[500..]
        .iter()
        .all(|y| y[0].abs() < 1e-3 && y[1].abs() < 1e-3 && y[2] < 1e-3));
    // Mode 2 acquires the target 300 m beside the track within 2.5 s and keeps it. The
    // steps' ends at 2.5 s and 5 s are 500 m and 400 m before it: the line of sight's bearing
    // is atan2(-300, x), its elevation -atan(300 / hypot(x, 300)).
    let tracking = run_of("tracking");
    assert!(
        tracking[499..].iter().all(|y| y[2] < 1e-3),
        "{:?}",
        tracking[499]
    );
    for (k, x) in [(499, 500.0f64), (999, 400.0)] {
        let (psi, theta) = ((-300.0f64).atan2(x), -(300.0f64).atan2(x.hypot(300.0)));
        assert!(
            (tracking[k][0] - psi).abs() < 1e-3,
            "{k}: {:?}",
            tracking[k]
        );
        assert!(
            (tracking[k][1] - theta).abs() < 1e-3,
            "{k}: {:?}",
            tracking[k]
        );
    }
    // Mode 3 holds the boresight's entry direction in N, the base not turning: the joints
    // come back to the initial (0, 0).
    let hold = run_of("hold");
    assert!(hold[500..]
        .iter()
        .all(|y| y[2] < 1e-3 && y[0].abs() < 1e-3 && y[1].abs() < 1e-3));
}
