//! Adaptive unbalance feedforward: convergence on the paper's chirp, freezing
//! where the data carry no information, bounds, and the azimuth feedforward.
//!
//! The long runs are release-only (ignored in debug builds):
//!   cargo test -p model --release --test adaptive

use gimbal_model::adaptive::{AdaptParams, AzimuthCoefficients, Estimates};
use gimbal_model::carrier::{CarrierMotion, CarrierState};
use gimbal_model::closed_loop::{measure, SampledController};
use gimbal_model::controller::{Controller, ControllerParams, FeedforwardMode, Measurements};
use gimbal_model::plant::Plant;
use gimbal_model::scenario::{Axis, PaperScenario};
use gimbal_model::signals::{Chirp, Signal};
use nalgebra::Vector3;

const ADAPT: AdaptParams = AdaptParams { enabled: true, memory: 2.0, gain: 1.0, bound: 10.0, a_min: 0.05, v_min: 0.05 };
const WINDOW: (f64, f64) = (5.0, 10.0);

fn elevation_rms(s: &PaperScenario) -> f64 {
    s.run().unwrap().rms_between(Axis::Elevation, s.omega_el_ref, WINDOW.0, WINDOW.1)
}

fn db(off: f64, rms: f64) -> f64 {
    20.0 * (off / rms).log10()
}

/// The eq 17 coefficients of the paper's plant: A = m_E g r_Ez R/k_t, B = m_E g r_Ex R/k_t.
fn true_coefficients() -> (f64, f64) {
    PaperScenario::default().plant_params().elevation_unbalance_coefficients()
}

/// From A, B 30 % too large and from zero, the adapted feedforward rejects the chirp over
/// [5, 10] s within 1 dB of the exact coefficients, and the estimates come near the plant's
/// A, B (mode 1 settles about 1 % below them: the value that minimizes its rate error, whose
/// feedforward lags by the hold and the armature).
fn converges(mode: FeedforwardMode) {
    converges_in(&PaperScenario { ff_mode: mode, ..PaperScenario::paper(10.0) });
}

fn converges_in(base: &PaperScenario) {
    let (base, mode) = (*base, base.ff_mode);
    let off = elevation_rms(&PaperScenario { ff_mode: FeedforwardMode::Off, ..base });
    let exact = db(off, elevation_rms(&base));
    let (a, b) = true_coefficients();
    for (start, error) in [("+30 %", 0.3), ("zero", -1.0)] {
        let s = PaperScenario { ff_coefficient_error: error, adapt: ADAPT, ..base };
        let trace = s.run().unwrap();
        let adapted = db(off, trace.rms_between(Axis::Elevation, 0.2, WINDOW.0, WINDOW.1));
        // With the computation delay the optimum lies further from the plant's A, B.
        let tolerance = if base.computation_delay { 0.08 } else { 0.02 };
        let fixed = db(off, elevation_rms(&PaperScenario { adapt: AdaptParams::default(), ..s }));
        let est = trace.estimates.last().unwrap();
        println!(
            "mode {} from {start}: {fixed:.1} dB fixed, {adapted:.1} dB adapting (exact {exact:.1} dB); A^ {:.4} B^ {:.4} (true {a:.4} {b:.4})",
            mode.code(),
            est.el_a,
            est.el_b
        );
        assert!(adapted >= exact - 1.0, "mode {mode:?} from {start}: {adapted:.2} dB vs exact {exact:.2} dB");
        assert!(adapted - fixed > 0.5 * (exact - fixed), "adaptation must recover what the start lost");
        assert!((est.el_a / a - 1.0).abs() < tolerance && (est.el_b / b - 1.0).abs() < tolerance, "{est:?}");
    }
}

#[test]
fn mode_1_converges_from_30_percent_and_from_zero() {
    converges(FeedforwardMode::Reduced);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test adaptive")]
fn modes_2_and_3_converge_from_30_percent_and_from_zero() {
    converges(FeedforwardMode::Proper);
    converges(FeedforwardMode::Predictive);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test adaptive")]
fn convergence_holds_with_the_computation_delay_and_with_the_chirp_held_per_half_millisecond() {
    // The delay changes the path (G^ carries it); holding a_B per 0.5 ms is what the
    // closed-loop FMU sees from its importers.
    for mode in [FeedforwardMode::Reduced, FeedforwardMode::Predictive] {
        converges_in(&PaperScenario { ff_mode: mode, computation_delay: true, ..PaperScenario::paper(10.0) });
        let held = PaperScenario {
            vibration: gimbal_model::scenario::Vibration::Held,
            output_step: 5e-4,
            ..PaperScenario::paper(10.0)
        };
        converges_in(&PaperScenario { ff_mode: mode, ..held });
    }
}

/// A controller adapting from A, B 30 % off, fed `n` samples of `m(k)`; returns its start
/// and final estimates and how many samples adapted (az, el).
fn sampled(m: impl Fn(usize) -> Measurements, n: usize) -> (Estimates, Estimates, [usize; 2]) {
    let d = ControllerParams::default();
    let params = ControllerParams {
        ff_mode: FeedforwardMode::Reduced,
        ff_el_a: 1.3 * d.ff_el_a,
        ff_el_b: 1.3 * d.ff_el_b,
        ff_az: AzimuthCoefficients { p_x0: 0.5, p_xc: 1.0, p_xs: -1.0, p_y: 2.0 },
        adapt: ADAPT,
        ..d
    };
    let mut c = Controller::new(params);
    let start = Estimates { el_a: params.ff_el_a, el_b: params.ff_el_b, az: params.ff_az };
    let mut adapted = [0, 0];
    for k in 0..n {
        c.sample(&m(k));
        for (count, on) in adapted.iter_mut().zip(c.adapting()) {
            *count += usize::from(on);
        }
    }
    (start, c.estimates(), adapted)
}

fn bits(e: &Estimates) -> [u64; 6] {
    [e.el_a, e.el_b, e.az.p_x0, e.az.p_xc, e.az.p_xs, e.az.p_y].map(f64::to_bits)
}

#[test]
fn adaptation_freezes_at_rest_and_at_zero_joint_rate_and_moves_otherwise() {
    let t = 0.005;
    let vibrating = |k: usize| Vector3::new(3.0, -2.0, 9.81) * (1.0 + 0.5 * (2.0 * 3.1 * k as f64 * t).sin());
    // A rate error that the regression would try to explain, in every case.
    let error = |k: usize| 0.01 * (2.0 * 2.7 * k as f64 * t).cos();
    let m = |k: usize, a_b: Vector3<f64>, rate: f64| Measurements {
        omega_az: 0.1 + error(k),
        omega_el: rate + error(k),
        psi: 0.1 * k as f64 * t,
        theta: 0.3 + rate * k as f64 * t,
        a_b,
        omega_az_ref: 0.1,
        omega_el_ref: rate,
        ..Default::default()
    };
    // The carrier at rest, theta constant, and theta moving (gravity alone): frozen, to the bit.
    for rate in [0.0, 0.2] {
        let (start, end, adapted) = sampled(|k| m(k, Vector3::new(0.0, 0.0, 9.81), rate), 2000);
        assert_eq!(bits(&start), bits(&end), "carrier at rest, elevation rate {rate}");
        assert_eq!(adapted, [0, 0]);
    }
    // Vibrating but the elevation at rest (stick-slip): the elevation freezes, the azimuth
    // (turning) adapts.
    let (start, end, adapted) = sampled(|k| m(k, vibrating(k), 0.0), 2000);
    assert_eq!(bits(&start)[..2], bits(&end)[..2], "elevation at zero joint rate");
    assert_eq!(adapted[1], 0);
    assert!(adapted[0] > 1500, "the azimuth adapts once the vibration level has built up: {adapted:?}");
    assert_ne!(bits(&start)[2..], bits(&end)[2..], "the azimuth turns and vibrates: it adapts");
    // Vibrating and turning: both adapt.
    let (start, end, adapted) = sampled(|k| m(k, vibrating(k), 0.2), 2000);
    assert_ne!(bits(&start)[..2], bits(&end)[..2]);
    assert!(adapted[1] > 1500, "{adapted:?}");
}

#[test]
fn the_azimuth_estimator_stays_frozen_under_the_vertical_chirp() {
    // The paper's vertical vibration has no component in the azimuth's x-y plane.
    let s = PaperScenario {
        ff_mode: FeedforwardMode::Reduced,
        ff_az: AzimuthCoefficients { p_x0: 0.3, p_xc: -0.2, p_xs: 0.1, p_y: 0.4 },
        adapt: ADAPT,
        omega_az_ref: 0.2,
        ..PaperScenario::paper(3.0)
    };
    let trace = s.run().unwrap();
    let (first, last) = (trace.estimates[0], *trace.estimates.last().unwrap());
    assert_eq!(bits(&first)[2..], bits(&last)[2..], "azimuth estimates moved: {last:?}");
    assert_ne!(bits(&first)[..2], bits(&last)[..2], "the elevation adapts meanwhile");
}

/// The paper's chirp with its amplitude multiplied by `factor` over [from, to).
#[derive(Clone, Copy)]
struct Burst {
    chirp: Chirp,
    from: f64,
    to: f64,
    factor: f64,
}

impl Signal for Burst {
    fn value(&self, t: f64) -> f64 {
        let k = if (self.from..self.to).contains(&t) { self.factor } else { 1.0 };
        k * self.chirp.value(t)
    }
    fn rate(&self, t: f64) -> f64 {
        let k = if (self.from..self.to).contains(&t) { self.factor } else { 1.0 };
        k * self.chirp.rate(t)
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test adaptive")]
fn a_saturating_burst_neither_moves_the_estimates_out_of_their_box_nor_spoils_the_rejection() {
    // Between 3 and 4 s the vibration is 12 times the paper's (96 m/s2): the voltage
    // saturates at its peaks. Box of 1.5 V around a start 30 % too large.
    let adapt = AdaptParams { bound: 1.5, ..ADAPT };
    let base = PaperScenario { ff_mode: FeedforwardMode::Predictive, ..PaperScenario::paper(10.0) };
    let burst = gimbal_model::signals::VerticalVibration {
        g: 9.81,
        signal: Burst { chirp: base.chirp, from: 3.0, to: 4.0, factor: 12.0 },
    };
    let rms = |s: &PaperScenario| s.run_with(&burst).unwrap();
    let off =
        rms(&PaperScenario { ff_mode: FeedforwardMode::Off, ..base }).rms_between(Axis::Elevation, 0.2, 6.0, 10.0);
    let exact = rms(&base).rms_between(Axis::Elevation, 0.2, 6.0, 10.0);
    let s = PaperScenario { ff_coefficient_error: 0.3, adapt, ..base };
    let trace = rms(&s);
    let saturated = trace.commands.iter().filter(|c| c.u_el.abs() >= 26.0).count();
    assert!(saturated > 10, "the burst must saturate the voltage ({saturated} points)");
    let (a0, b0) = (trace.estimates[0].el_a, trace.estimates[0].el_b);
    for e in &trace.estimates {
        assert!((e.el_a - a0).abs() <= 1.5 && (e.el_b - b0).abs() <= 1.5, "{e:?} left the box");
    }
    let adapted = trace.rms_between(Axis::Elevation, 0.2, 6.0, 10.0);
    println!("after the burst: off {off:.3e}, exact {exact:.3e}, adapted {adapted:.3e} rad/s");
    assert!(db(off, adapted) >= db(off, exact) - 1.0);
    // Never worse than off, in any second of the run.
    let off_trace = rms(&PaperScenario { ff_mode: FeedforwardMode::Off, ..base });
    for k in 0..10 {
        let (a, b) = (k as f64, k as f64 + 1.0);
        let (x, o) = (trace.rms_between(Axis::Elevation, 0.2, a, b), off_trace.rms_between(Axis::Elevation, 0.2, a, b));
        assert!(x < o, "[{a}, {b}] s: {x:.3e} adapting vs {o:.3e} off");
    }
}

/// The paper's run with the accelerometer mounted upside down (it reads -a_B): returns the
/// RMS elevation rate error over [5, 10] s and the final estimates.
fn upside_down(params: ControllerParams) -> (f64, Estimates) {
    let s = PaperScenario::paper(10.0);
    let motion = s.motion();
    let refs = s.references();
    let flipped = |c: CarrierState| CarrierState { a_b: -c.a_b, ..c };
    let mut plant = Plant::new(s.plant_params(), 0.0, &motion.at(0.0).0);
    let mut controller =
        SampledController::new(params, 0.0, &measure(plant.state(), &flipped(motion.at(0.0).0), &refs));
    let (mut sum, mut n) = (0.0, 0);
    for k in 1..=2000 {
        let t = k as f64 * params.t_sample;
        plant.advance(t, controller.voltages(), &motion).unwrap();
        controller.sample(&measure(plant.state(), &flipped(motion.at(t).0), &refs));
        if t >= WINDOW.0 {
            sum += (plant.state()[gimbal_model::state::index::OMEGA_EL] - 0.2f64).powi(2);
            n += 1;
        }
    }
    ((sum / n as f64).sqrt(), controller.controller().estimates())
}

#[test]
fn an_upside_down_accelerometer_is_learnt_instead_of_doubling_the_disturbance() {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..PaperScenario::paper(10.0) };
    let params = s.controller_params();
    let (off, _) = upside_down(ControllerParams { ff_mode: FeedforwardMode::Off, ..params });
    let (fixed, _) = upside_down(params);
    let (adapted, est) = upside_down(ControllerParams { adapt: ADAPT, ..params });
    println!("upside-down accelerometer: off {off:.3e}, fixed {fixed:.3e}, adapting {adapted:.3e} rad/s; {est:?}");
    // Fixed coefficients add the disturbance instead of cancelling it: about 6 dB worse.
    assert!(db(off, fixed) < -4.0, "{} dB", db(off, fixed));
    // Adapting, the estimates change sign and the feedforward rejects again.
    let (a, b) = true_coefficients();
    assert!(db(off, adapted) > 15.0, "{} dB", db(off, adapted));
    assert!((est.el_a / -a - 1.0).abs() < 0.05 && (est.el_b / -b - 1.0).abs() < 0.05, "{est:?}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test adaptive")]
fn the_azimuth_feedforward_rejects_a_lateral_chirp_by_20_db_once_estimated_from_zero() {
    for theta in [-0.6, 0.0, 0.5, 1.2] {
        let az = PaperScenario { ff_mode: FeedforwardMode::Predictive, ..PaperScenario::azimuth(10.0, theta) };
        let truth = AzimuthCoefficients::of(&az.plant_params());
        assert!(truth.p_y != 0.0 && truth.p_xs != 0.0, "T_bal_az depends on every coefficient");
        let rms = |s: &PaperScenario| s.run().unwrap().rms_between(Axis::Azimuth, 0.2, WINDOW.0, WINDOW.1);
        let off = rms(&PaperScenario { ff_mode: FeedforwardMode::Off, ..az });
        let trace = PaperScenario { adapt: ADAPT, ..az }.run().unwrap();
        let adapted = trace.rms_between(Axis::Azimuth, 0.2, WINDOW.0, WINDOW.1);
        let est = trace.estimates.last().unwrap().az;
        // At a fixed elevation only p_x(theta) = p_x0 + p_xc cos + p_xs sin and p_y are seen.
        let p_x = |c: &AzimuthCoefficients| c.p_x0 + c.p_xc * theta.cos() + c.p_xs * theta.sin();
        println!("theta {theta}: off {off:.3e}, adapted {adapted:.3e} ({:.1} dB); p_x {:.4} (true {:.4}), p_y {:.4} (true {:.4})",
            db(off, adapted), p_x(&est), p_x(&truth), est.p_y, truth.p_y);
        assert!(db(off, adapted) >= 20.0, "theta {theta}: {:.1} dB", db(off, adapted));
        assert!((p_x(&est) - p_x(&truth)).abs() < 0.02 * truth.p_xs && (est.p_y / truth.p_y - 1.0).abs() < 0.02);
    }
}

#[test]
fn setting_the_coefficients_restarts_the_estimates_from_them() {
    let t = 0.005;
    let m = |k: usize| Measurements {
        omega_el: 0.2 + 0.01 * (2.0 * 2.7 * k as f64 * t).cos(),
        theta: 0.3 + 0.2 * k as f64 * t,
        a_b: Vector3::new(0.0, 0.0, 9.81 + 4.0 * (2.0 * 3.1 * k as f64 * t).sin()),
        omega_el_ref: 0.2,
        ..Default::default()
    };
    let params = ControllerParams { ff_mode: FeedforwardMode::Reduced, adapt: ADAPT, ..ControllerParams::default() };
    let mut c = Controller::new(params);
    for k in 0..1000 {
        c.sample(&m(k));
    }
    assert_ne!(c.estimates().el_a, params.ff_el_a, "the estimates moved");
    // New coefficients with adaptation off: the estimates are exactly them.
    c.params.ff_el_a = 7.0;
    c.params.adapt.enabled = false;
    c.sample(&m(1000));
    assert_eq!((c.estimates().el_a, c.estimates().el_b), (7.0, params.ff_el_b));
    // Adaptation on again: it continues from there.
    c.params.adapt.enabled = true;
    c.sample(&m(1001));
    assert!((c.estimates().el_a - 7.0).abs() < 0.5 && c.estimates().el_a != 7.0);
}

#[test]
fn the_estimates_stay_in_their_box_and_still_help_at_its_edge() {
    // Start 30 % too large, box of 0.2 V: the estimates cannot reach the plant's A, B; B^ (1.71 V
    // true) stops at the box's edge, which is still better than the start.
    let base =
        PaperScenario { ff_mode: FeedforwardMode::Reduced, ff_coefficient_error: 0.3, ..PaperScenario::paper(5.0) };
    let fixed = base.run().unwrap().rms_between(Axis::Elevation, 0.2, 3.0, 5.0);
    let trace = PaperScenario { adapt: AdaptParams { bound: 0.2, ..ADAPT }, ..base }.run().unwrap();
    let start = trace.estimates[0];
    for e in &trace.estimates {
        assert!((e.el_a - start.el_a).abs() <= 0.2 + 1e-12 && (e.el_b - start.el_b).abs() <= 0.2 + 1e-12, "{e:?}");
    }
    let end = trace.estimates.last().unwrap();
    assert!(end.el_b - (start.el_b - 0.2) < 1e-12, "B^ rests on the box's lower edge: {end:?}");
    assert!(trace.rms_between(Axis::Elevation, 0.2, 3.0, 5.0) < fixed);
}

#[test]
fn an_elevation_held_still_under_vibration_does_not_adapt() {
    // The rate loop holds the elevation at rest (reference 0) while the carrier vibrates: the
    // joint sticks and slips around zero rate, where friction is not the linear path the
    // estimator models. Its estimates stay where they started, to the bit.
    let s = PaperScenario {
        ff_mode: FeedforwardMode::Reduced,
        ff_coefficient_error: 0.3,
        adapt: ADAPT,
        omega_el_ref: 0.0,
        ..PaperScenario::paper(4.0)
    };
    let trace = s.run().unwrap();
    let rate = trace.outputs.iter().map(|o| o.theta_dot.abs()).fold(0.0, f64::max);
    assert!(rate < ADAPT.v_min, "the joint stays below v_min: {rate}");
    let (first, last) = (trace.estimates[0], *trace.estimates.last().unwrap());
    assert_eq!(bits(&first), bits(&last), "{last:?}");
}

#[test]
fn with_the_feedforward_off_the_estimates_still_learn_mode_1s_coefficients() {
    // ff_mode 0 with adaptation: nothing is fed forward, the estimator learns from the rate
    // error alone (mode 1's regressor), so switching the feedforward on later starts right.
    let s = PaperScenario { ff_coefficient_error: -1.0, adapt: ADAPT, ..PaperScenario::paper(6.0) };
    assert_eq!(s.ff_mode, FeedforwardMode::Off);
    let trace = s.run().unwrap();
    assert!(trace.commands.iter().all(|c| c.u_ff_el == 0.0 && c.u_ff_az == 0.0));
    let est = trace.estimates.last().unwrap();
    let (a, b) = true_coefficients();
    assert!((est.el_a / a - 1.0).abs() < 0.03 && (est.el_b / b - 1.0).abs() < 0.03, "{est:?} vs {a}, {b}");
}
