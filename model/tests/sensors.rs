//! Sensors as a real platform has them: noise statistics, determinism and
//! step independence, the low-pass against its analytic step response, bias and quantization,
//! each checked against what the physics says, not against the code's own output.

use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{ClosedLoop, References, SampledController};
use gimbal_model::controller::{Controller, ControllerParams, FeedforwardMode, Measurements};
use gimbal_model::params::PlantParams;
use gimbal_model::sensors::{arw_to_density, encoder_step, gaussian, quantize, Channel, Lag, Readings, SensorParams};
use nalgebra::Vector3;
use std::f64::consts::PI;

#[test]
fn gaussian_noise_has_zero_mean_unit_variance_and_uncorrelated_channels_and_samples() {
    let n = 200_000u64;
    let (mut s, mut s2, mut cross, mut lag1) = (0.0, 0.0, 0.0, 0.0);
    let mut prev = 0.0;
    for k in 0..n {
        let x = gaussian(42, k, Channel::GyroEl);
        let y = gaussian(42, k, Channel::AccZ);
        s += x;
        s2 += x * x;
        cross += x * y;
        lag1 += x * prev;
        prev = x;
    }
    let nf = n as f64;
    // Sampling errors: 1/sqrt(n) = 2.2e-3 for the mean and correlations, sqrt(2/n) for the variance.
    assert!((s / nf).abs() < 5.0 / nf.sqrt(), "mean {}", s / nf);
    assert!((s2 / nf - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "variance {}", s2 / nf);
    assert!((cross / nf).abs() < 5.0 / nf.sqrt(), "channel correlation {}", cross / nf);
    assert!((lag1 / nf).abs() < 5.0 / nf.sqrt(), "lag-1 correlation {}", lag1 / nf);
    // Another seed, another sequence; the same key, the same number.
    assert_ne!(gaussian(42, 7, Channel::GyroEl), gaussian(43, 7, Channel::GyroEl));
    assert_eq!(gaussian(42, 7, Channel::GyroEl).to_bits(), gaussian(42, 7, Channel::GyroEl).to_bits());
}

fn truth() -> Readings {
    Readings { omega_az: 0.0, omega_el: 0.2, psi: 0.0, theta: 0.1, a_b: Vector3::new(0.0, 0.0, 9.81) }
}

#[test]
fn a_sampled_white_noise_density_gives_n_over_sqrt_t_per_sample_and_the_bias_its_offset() {
    let t = 0.005;
    let p = SensorParams {
        seed: 3,
        gyro_noise_psd: 1e-8,
        gyro_bias_el: 2e-3,
        acc_noise_psd: 1e-6,
        acc_bias: [0.0, 0.0, -0.05],
        ..Default::default()
    };
    let n = 100_000;
    let (mut s, mut s2, mut sa, mut sa2) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let r = p.read(k, t, &truth(), None);
        let e = r.omega_el - 0.2;
        let ea = r.a_b.z - 9.81;
        s += e;
        s2 += e * e;
        sa += ea;
        sa2 += ea * ea;
        assert_eq!((r.psi, r.theta, r.omega_az - r.omega_az), (0.0, 0.1, 0.0), "no encoder effect set");
    }
    let nf = n as f64;
    let check = |s: f64, s2: f64, bias: f64, sigma: f64| {
        let mean = s / nf;
        let std = (s2 / nf - mean * mean).sqrt();
        assert!((mean - bias).abs() < 5.0 * sigma / nf.sqrt(), "bias {bias}: mean {mean}");
        assert!((std / sigma - 1.0).abs() < 5.0 * (0.5 / nf).sqrt(), "std {std} vs N/sqrt(T) = {sigma}");
    };
    check(s, s2, 2e-3, 1e-4 / t.sqrt());
    check(sa, sa2, -0.05, 1e-3 / t.sqrt());
    // The FOG preset's angle random walk 0.01 deg/sqrt(h) is 0.01 pi/180 / 60 rad/s/sqrt(Hz).
    assert!((arw_to_density(0.01) - 0.01 * PI / 180.0 / 60.0).abs() < 1e-20);
    assert!((SensorParams::typical().gyro_noise_density() - 2.908882e-6).abs() < 1e-12);
}

#[test]
fn the_controller_reads_through_its_sensors_at_each_sample() {
    // Rate reference 0 and a true rate 0: at the first sample (I_0 = 0) the feedback voltage
    // is -K_p times the gyro reading, which is the bias plus the noise of sample 0.
    let sensors = SensorParams { seed: 9, gyro_noise_psd: 1e-8, gyro_bias_el: 1e-3, ..Default::default() };
    let params = ControllerParams { sensors, ..Default::default() };
    let m = Measurements { a_b: Vector3::new(0.0, 0.0, 9.81), ..Default::default() };
    let c = SampledController::new(params, 0.0, &m);
    let reading = 1e-3 + 1e-4 / 0.005f64.sqrt() * gaussian(9, 0, Channel::GyroEl);
    let expected = -params.el.k_p * reading;
    assert!((c.command().u_fb_el - expected).abs() < 1e-12 * expected.abs(), "{} vs {expected}", c.command().u_fb_el);
    // Ideal sensors: the true zero rate, no voltage.
    let ideal = SampledController::new(ControllerParams::default(), 0.0, &m);
    assert_eq!(ideal.command().u_fb_el, 0.0);
}

#[test]
fn encoders_quantize_to_two_pi_over_two_to_the_bits() {
    let q = encoder_step(19);
    assert_eq!(q, 2.0 * PI / 524_288.0);
    assert_eq!(encoder_step(0), 0.0);
    assert_eq!(quantize(0.3, 0.0), 0.3, "0 bits: ideal");
    for &a in &[0.0, 1e-7, 0.1, -0.7, 3.0, 2.5 * q, 0.49 * q, -0.51 * q] {
        let r = quantize(a, q);
        assert!((r - a).abs() <= 0.5 * q * (1.0 + 1e-12), "{a}: error {} > q/2", r - a);
        let steps = r / q;
        assert!((steps - steps.round()).abs() < 1e-9, "{a}: {r} is not a multiple of q");
    }
    assert_eq!(quantize(0.49 * q, q), 0.0);
    assert_eq!(quantize(-0.51 * q, q), -q);
    let p = SensorParams { encoder_bits: 19, ..Default::default() };
    let r = p.read(0, 0.005, &truth(), None);
    assert_eq!((r.psi, r.theta), (0.0, (0.1 / q).round() * q));
    assert_eq!(r.omega_el, 0.2, "quantization alone leaves the gyros alone");
}

#[test]
fn the_low_pass_step_response_is_one_minus_exp_of_minus_t_over_tau() {
    let tau = 1.0 / (2.0 * PI * 400.0);
    // A unit step at t = 0: y(0) = 0, the input 1 on every interval.
    let mut lag = Lag { y: 0.0 };
    let h = 0.005 / 20.0;
    for j in 1..=40 {
        lag.update(1.0, 1.0, h, tau);
        let exact = 1.0 - (-(j as f64) * h / tau).exp();
        assert!((lag.y - exact).abs() < 1e-14, "t = {}: {} vs {exact}", j as f64 * h, lag.y);
    }
    // A ramp u = t: y = t - tau (1 - exp(-t/tau)) from y(0) = 0.
    let mut lag = Lag::default();
    for j in 1..=40 {
        let t = j as f64 * h;
        lag.update(t - h, t, h, tau);
        let exact = t - tau * (1.0 - (-t / tau).exp());
        assert!((lag.y - exact).abs() < 1e-15, "ramp t = {t}: {} vs {exact}", lag.y);
    }
}

fn loop_with(sensors: SensorParams, carrier: &CarrierState) -> (ClosedLoop, References) {
    let refs = References { omega_az: 0.0, omega_el: 0.2, ..Default::default() };
    let params = ControllerParams { sensors, ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    (ClosedLoop::new(PlantParams::default(), params, 0.0, &refs, carrier), refs)
}

#[test]
fn the_accelerometer_low_pass_in_the_loop_answers_a_step_in_acceleration_as_one_minus_exp() {
    // Carrier at rest, then from t = 0 on 1 m/s2 more up: the feedforward sees the filtered
    // step, u_ff(t_k) - u_ff(0) proportional to 1 - exp(-t_k / tau) with the gain of a pure
    // a_Ez change at theta = 0: B / g (eq 21).
    let g = 9.81;
    let rest = CarrierState::at_rest(g);
    let sensors = SensorParams { acc_bandwidth: 40.0, ..Default::default() };
    let (mut cl, refs) = loop_with(sensors, &rest);
    let mut up = rest;
    up.a_b.z += 1.0;
    let tau = 1.0 / (2.0 * PI * 40.0);
    let u0 = cl.command().u_ff_el;
    let (mut ideal, _) = loop_with(SensorParams::default(), &rest);
    for k in 1..=8 {
        let t = k as f64 * 0.005;
        // Sample k runs at the start of the next advance: step to just past t_k.
        cl.advance(t + 1e-4, &refs, &Held(up)).unwrap();
        ideal.advance(t + 1e-4, &refs, &Held(up)).unwrap();
        let full = ideal.command().u_ff_el - u0;
        let seen = (cl.command().u_ff_el - u0) / full;
        let exact = 1.0 - (-t / tau).exp();
        // theta moves by < 1e-3 rad over 40 ms: the gain B cos(theta) / g changes far less.
        assert!((seen - exact).abs() < 1e-3, "t_k = {t}: {seen} vs {exact}");
    }
}

#[test]
fn a_noisy_run_is_bit_identical_twice_and_whatever_the_step() {
    let motion = gimbal_model::signals::VerticalVibration { g: 9.81, signal: gimbal_model::signals::Chirp::paper(1.0) };
    use gimbal_model::carrier::CarrierMotion;
    let run = |sensors: SensorParams, h: f64| {
        let (mut cl, refs) = loop_with(sensors, &motion.at(0.0).0);
        let n = (0.2 / h).round() as usize;
        for k in 1..=n {
            cl.advance(k as f64 * h, &refs, &motion).unwrap();
        }
        cl
    };
    let p = SensorParams { seed: 5, ..SensorParams::typical() };
    let a = run(p, 0.005);
    let b = run(p, 0.005);
    assert_eq!(a, b, "the same run twice");
    let c = run(p, 0.001);
    // The plant's integration lands on other instants (the accelerometer's low-pass does not
    // stop it: its input is the carrier's alone), so the two runs differ by the integrator's
    // tolerance (rtol 1e-6), as ideal sensors do (u_az 6.8e-7 V apart, the states within 1e-7); the
    // noise (sigma K_p = 5 mV on u_el) is the same, sample by sample.
    let (u, v) = (a.command(), c.command());
    for (p, q) in [(u.u_el, v.u_el), (u.u_az, v.u_az), (u.u_ff_el, v.u_ff_el)] {
        assert!((p - q).abs() <= 1e-6 * (1.0 + p.abs()), "h = 1 ms vs 5 ms: {p} vs {q}");
    }
    let (x, y) = (a.plant().state(), c.plant().state());
    for i in 0..x.len() {
        assert!((x[i] - y[i]).abs() <= 1e-7 * (1.0 + x[i].abs()), "state {i}: {} vs {}", x[i], y[i]);
    }
    // The accelerometer's low-pass depends on the carrier's motion and the grid alone: the same
    // to the bit whatever the step.
    assert_eq!(a.sampler().lags().map(|l| l.acc), c.sampler().lags().map(|l| l.acc));
    let other = run(SensorParams { seed: 6, ..p }, 0.005);
    assert_ne!(other.command(), a.command(), "another seed, other noise");
    // Off: as ideal as the default loop, to the bit.
    assert_eq!(
        run(SensorParams { seed: 77, ..Default::default() }, 0.005).plant().state(),
        run(SensorParams::default(), 0.005).plant().state()
    );
}

#[test]
fn the_predictive_mode_looks_ahead_by_the_accelerometer_lag_as_well() {
    // a_Bz quadratic in time, theta = 0 held: mode 3 predicts the encoders at
    // t_k + T/2 + tau_e and the accelerometer 1/(2 pi f_c) further, exactly for a quadratic;
    // at theta = 0, eq 21 is B a_Ez / g with a_Ez = a_Bz.
    let sensors = SensorParams { acc_bandwidth: 100.0, ..Default::default() };
    let params = ControllerParams { ff_mode: FeedforwardMode::Predictive, sensors, ..Default::default() };
    let mut c = Controller::new(params);
    let t = params.t_sample;
    let a_z = |time: f64| 9.81 + 3.0 * time + 40.0 * time * time;
    let mut last = None;
    for k in 0..4 {
        let m = Measurements { a_b: Vector3::new(0.0, 0.0, a_z(k as f64 * t)), ..Default::default() };
        last = Some(c.sample(&m));
    }
    let lag = 1.0 / (2.0 * PI * 100.0);
    assert_eq!(sensors.acc_lag(), lag);
    let ahead = 3.0 * t + 0.5 * t + params.ff_tau_e + lag;
    let expected = params.ff_el_b * a_z(ahead) / params.g;
    let u = last.unwrap().u_ff_el;
    assert!((u - expected).abs() < 1e-12, "{u} vs {expected}");
    // Without the lag the horizon is the plain one: a different voltage.
    let plain = params.ff_el_b * a_z(ahead - lag) / params.g;
    assert!((u - plain).abs() > 1e-4);
}

/// Attenuation [dB] over [5, 10] s of the paper's chirp with `sensors`, mode `mode` against
/// mode 0 with the same sensors.
fn paper_attenuation(sensors: SensorParams, mode: FeedforwardMode) -> f64 {
    use gimbal_model::scenario::{Axis, PaperScenario};
    let rms = |ff_mode| {
        let s = PaperScenario { sensors, ff_mode, ..PaperScenario::paper(10.0) };
        s.run().unwrap().rms_between(Axis::Elevation, 0.2, 5.0, 10.0)
    };
    20.0 * (rms(FeedforwardMode::Off) / rms(mode)).log10()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long: cargo test -p model --release --test sensors")]
fn with_the_presets_every_mode_keeps_its_rejection_within_the_accelerometer_lag() {
    // The presets cost the feedforward what the accelerometer's 400 Hz lag costs (about
    // 1 dB in every mode, measured), not more: the noise lies far below the residual.
    let typical = SensorParams { seed: 1, ..SensorParams::typical() };
    for (mode, ideal_floor) in [(FeedforwardMode::Reduced, 17.5), (FeedforwardMode::Predictive, 41.5)] {
        let ideal = paper_attenuation(SensorParams::default(), mode);
        let real = paper_attenuation(typical, mode);
        println!("mode {}: {ideal:.1} dB ideal, {real:.1} dB with the presets", mode.code());
        assert!(ideal > ideal_floor, "mode {mode:?} ideal {ideal}");
        assert!(real < ideal && real > ideal - 2.0, "mode {mode:?}: {real:.2} dB vs ideal {ideal:.2} dB");
    }
}

/// A step the integrator's budget cuts short leaves the accelerometer's low-pass where the plant
/// stopped: integrated through the grid points up to the time reached, not to the step's end.
#[test]
fn a_step_cut_short_leaves_the_low_pass_with_the_plant() {
    let g = 9.81;
    let rest = CarrierState::at_rest(g);
    // A slow low-pass (tau = 40 ms), so that the time reached and the step's end differ in it.
    let sensors = SensorParams { acc_bandwidth: 4.0, ..Default::default() };
    let (mut cl, refs) = loop_with(sensors, &rest);
    let mut up = rest;
    up.a_b.z += 10.0;
    cl.set_max_steps_per_advance(3);
    // Ordered over 1 s, which takes far more than 3 integrator steps.
    let (reached, _) = cl.advance(1.0, &refs, &Held(up)).unwrap_err();
    assert!(reached > 0.0 && reached < 0.5 && cl.time() == reached, "{reached}");
    let h = 0.005 / gimbal_model::sensors::SUBSTEPS as f64;
    let points = ((reached + 1e-12) / h).floor();
    let tau = 1.0 / (2.0 * PI * 4.0);
    let exact = up.a_b.z - 10.0 * (-points * h / tau).exp();
    let lag = cl.sampler().lags().expect("the bandwidth is on").acc[2].y;
    assert!((lag - exact).abs() < 1e-9, "{points} grid points to {reached} s: {lag} vs {exact}");
    assert!(exact < up.a_b.z - 1.0, "the low-pass is still rising at {reached} s");
}
