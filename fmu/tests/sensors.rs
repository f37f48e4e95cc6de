//! The sensors' parameters through the C API: off by default, the same
//! noisy run twice bit-identical and the same at h = 5 ms and h = 1 ms communication steps
//! (the noise is keyed by the sample index, not by the steps), a gyro bias showing up as
//! K_p times its offset in the feedback voltage, and bandwidth only where the signals
//! between samples exist (the closed loop). The statistics and the physics of each effect
//! are checked on the model crate (model/tests/sensors.rs).

mod common;

use common::*;

/// The presets (MEMS accelerometer, FOG gyro, 19-bit encoders) as the FMUs take them.
const PRESETS: [(&str, f64); 5] = [
    ("sensor_seed", 11.0),
    ("gyro_noise_psd", 8.46e-12),
    ("acc_noise_psd", 9.62e-7),
    ("acc_bandwidth", 400.0),
    ("encoder_bits", 19.0),
];

fn started(variant: usize, params: &[(&str, f64)]) -> Fmu {
    let t = &tables()[variant];
    let f = Fmu::of(variant, "sensors");
    assert_eq!(f.setup(None), OK);
    assert_eq!(f.set_integer(&[vr_of(t, "ff_mode")], &[3]), OK);
    for &(name, x) in params {
        assert_eq!(f.set_real(&[vr_of(t, name)], &[x]), OK, "{name}");
    }
    if has(t, "omega_el_0") {
        assert_eq!(f.set_real(&[vr_of(t, "omega_el_0")], &[0.2]), OK);
    }
    assert_eq!(f.set_real(&[vr_of(t, "omega_el_ref")], &[0.2]), OK);
    assert_eq!(f.enter(), OK);
    assert_eq!(f.exit(), OK);
    f
}

/// The closed loop over 0.3 s in steps of `h`, the carrier at rest (inputs constant, so
/// the step does not change what the plant sees); u_el and u_fb_el every 5 ms.
fn closed_loop_run(params: &[(&str, f64)], h: f64) -> Vec<(f64, f64)> {
    let v = variant("GimbalClosedLoop");
    let t = &tables()[v];
    let f = started(v, params);
    let per = (0.005 / h).round() as usize;
    let mut out = Vec::new();
    for k in 0..60 * per {
        assert_eq!(f.step(k as f64 * h, h), OK, "{:?}", f.errors());
        if (k + 1) % per == 0 {
            let (s, y) = f.get_real(&[vr_of(t, "u_el"), vr_of(t, "u_fb_el")]);
            assert_eq!(s, OK);
            out.push((y[0], y[1]));
        }
    }
    out
}

#[test]
fn noisy_closed_loop_runs_are_bit_identical_twice_and_agree_at_1_and_5_ms_steps() {
    let ideal = closed_loop_run(&[], 0.005);
    let off = closed_loop_run(&[("sensor_seed", 5.0)], 0.005);
    assert_eq!(
        ideal, off,
        "a seed alone leaves ideal sensors ideal, to the bit"
    );
    let a = closed_loop_run(&PRESETS, 0.005);
    assert_eq!(a, closed_loop_run(&PRESETS, 0.005), "the same run twice");
    let b = closed_loop_run(&PRESETS, 0.001);
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        // The plant's integration lands on other instants (the accelerometer's low-pass no
        // longer stops it at its grid points): the integrator's tolerance apart, as with ideal
        // sensors; the noise is the same sample by sample.
        assert!(
            (x.0 - y.0).abs() < 1e-7 && (x.1 - y.1).abs() < 1e-7,
            "sample {k}: {x:?} vs {y:?}"
        );
    }
    // The noise shows: the gyro's sigma N/sqrt(T) = 4.1e-5 rad/s is about K_p sigma = 5 mV.
    let diff = a
        .iter()
        .zip(&ideal)
        .map(|(x, y)| (x.1 - y.1).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-4, "sensors on must change the feedback: {diff}");
    let mut reseeded = PRESETS;
    reseeded[0].1 = 12.0;
    let other = closed_loop_run(&reseeded, 0.005);
    assert_ne!(a, other, "another seed, other noise");
}

#[test]
fn a_gyro_bias_offsets_the_first_feedback_voltage_by_k_p_times_the_bias() {
    let v = variant("GimbalController");
    let t = &tables()[v];
    let f = started(v, &[("gyro_bias_el", 1e-3)]);
    // The gyro reads the reference exactly: the rate error is -bias at the sample at t_0.
    for (name, x) in [("omega_el", 0.2), ("a_B_z", 9.81)] {
        assert_eq!(f.set_real(&[vr_of(t, name)], &[x]), OK);
    }
    assert_eq!(f.step(0.0, 0.005), OK, "{:?}", f.errors());
    let (s, y) = f.get_real(&[vr_of(t, "u_fb_el"), vr_of(t, "el_K_p")]);
    assert_eq!(s, OK);
    assert!(
        (y[0] + y[1] * 1e-3).abs() < 1e-12,
        "u_fb_el {} vs -K_p bias {}",
        y[0],
        -y[1] * 1e-3
    );
}

#[test]
fn the_sensor_rows_have_their_value_references_and_bandwidth_is_the_closed_loops_alone() {
    let names = [
        ("sensor_seed", 330),
        ("gyro_noise_psd", 331),
        ("gyro_bias_az", 332),
        ("gyro_bias_el", 333),
        ("acc_noise_psd", 335),
        ("acc_bias_x", 336),
        ("acc_bias_y", 337),
        ("acc_bias_z", 338),
        ("encoder_bits", 340),
    ];
    for id in ["GimbalController", "GimbalClosedLoop"] {
        let t = &tables()[variant(id)];
        for (name, vr) in names {
            assert_eq!(vr_of(t, name), vr, "{id}: {name}");
        }
    }
    let cl = &tables()[variant("GimbalClosedLoop")];
    assert_eq!(
        (vr_of(cl, "gyro_bandwidth"), vr_of(cl, "acc_bandwidth")),
        (334, 339)
    );
    let c = &tables()[variant("GimbalController")];
    assert!(
        !has(c, "gyro_bandwidth") && !has(c, "acc_bandwidth"),
        "its inputs arrive sampled"
    );
    assert!(!has(&tables()[variant("GimbalPlant")], "sensor_seed"));
}
