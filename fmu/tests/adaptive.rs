//! The adaptive feedforward through the C API, in every variant with the
//! controller: off, the estimates are the given coefficients and nothing else moves; on, they
//! move under vibration (also with ff_mode 0, feeding nothing forward) and freeze to the bit
//! at rest, an FMU state taken mid-adaptation resumes bit-identically (in the same instance
//! and, serialized, in another), and setting a coefficient restarts its estimate.
//! The rejection it reaches is checked on the closed-loop FMU in tests/test_adaptive.py.

mod common;

use common::*;

/// The estimates' outputs and the coefficients they start from.
const ESTIMATES: [(&str, &str); 6] = [
    ("ff_el_A_hat", "ff_el_A"),
    ("ff_el_B_hat", "ff_el_B"),
    ("ff_az_P_x0_hat", "ff_az_P_x0"),
    ("ff_az_P_xc_hat", "ff_az_P_xc"),
    ("ff_az_P_xs_hat", "ff_az_P_xs"),
    ("ff_az_P_y_hat", "ff_az_P_y"),
];

const H: f64 = 5e-3;

/// The paper's vertical chirp (gravity included) plus a lateral one for the azimuth.
fn a_b(t: f64) -> [f64; 3] {
    let chirp =
        |f0: f64, f1: f64| (2.0 * std::f64::consts::PI * (f0 * t + (f1 - f0) * t * t / 20.0)).sin();
    [0.0, 3.0 * chirp(0.3, 5.0), 9.81 + 8.0 * chirp(0.1, 10.0)]
}

/// An instance of `variant` after ExitInitializationMode at t = 0 with ff_mode 1, the given
/// coefficients `given` (name, value) and ff_adapt = `adapt`.
fn started(variant: usize, adapt: bool, given: &[(&str, f64)]) -> Fmu {
    let t = &tables()[variant];
    let f = Fmu::of(variant, "adaptive");
    assert_eq!(f.setup(None), OK);
    assert_eq!(f.set_integer(&[vr_of(t, "ff_mode")], &[1]), OK);
    let flag = i32::from(adapt);
    assert_eq!(
        unsafe { fmi2SetBoolean(f.c, &vr_of(t, "ff_adapt"), 1, &flag) },
        OK
    );
    for &(name, x) in given {
        assert_eq!(f.set_real(&[vr_of(t, name)], &[x]), OK, "{name}");
    }
    if has(t, "omega_el_0") {
        // The closed loop: the elevation turning at 0.2 rad/s from the start.
        assert_eq!(f.set_real(&[vr_of(t, "omega_el_0")], &[0.2]), OK);
    }
    assert_eq!(f.enter(), OK);
    assert_eq!(f.exit(), OK);
    f
}

/// Sets the inputs of step `k` and takes it; returns every Real output afterwards.
fn step(f: &Fmu, k: usize) -> Vec<f64> {
    let t = &tables()[f.table];
    let time = k as f64 * H;
    let mut inputs = vec![("omega_el_ref", 0.2)];
    for (name, x) in ["a_B_x", "a_B_y", "a_B_z"].iter().zip(a_b(time)) {
        inputs.push((name, x));
    }
    if has(t, "theta") && !has(t, "omega_el_0") {
        // The controller alone: gyros and encoders of an elevation turning at 0.2 rad/s and
        // an azimuth swinging, with a small rate error.
        inputs.extend([
            ("omega_el", 0.2 + 0.01 * (40.0 * time).sin()),
            ("theta", 0.1 + 0.2 * time),
            ("omega_az", 0.005 * (25.0 * time).sin()),
            ("psi", 0.3 * (0.5 * time).sin()),
        ]);
    } else {
        inputs.push(("omega_az_ref", 0.15 * (0.5 * time).cos()));
    }
    for (name, x) in inputs {
        assert_eq!(f.set_real(&[vr_of(t, name)], &[x]), OK, "{name}");
    }
    assert_eq!(f.step(time, H), OK, "{:?}", f.errors());
    let outputs: Vec<u32> = t
        .iter()
        .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Output)
        .map(|v| v.vr)
        .collect();
    let (s, y) = f.get_real(&outputs);
    assert_eq!(s, OK);
    y
}

fn read(f: &Fmu, name: &str) -> f64 {
    let (s, y) = f.get_real(&[vr_of(&tables()[f.table], name)]);
    assert_eq!(s, OK, "{name}: {:?}", f.errors());
    y[0]
}

const GIVEN: [(&str, f64); 6] = [
    ("ff_el_A", 2.5),
    ("ff_el_B", -0.7),
    ("ff_az_P_x0", 0.3),
    ("ff_az_P_xc", -0.2),
    ("ff_az_P_xs", 0.1),
    ("ff_az_P_y", 0.4),
];

#[test]
fn adaptation_off_shows_the_given_coefficients_and_the_azimuth_feedforward_is_off_by_default() {
    for variant in variants_with("ff_adapt") {
        let f = started(variant, false, &GIVEN);
        for (hat, given) in ESTIMATES {
            let x = GIVEN.iter().find(|g| g.0 == given).unwrap().1;
            assert_eq!(read(&f, hat).to_bits(), x.to_bits(), "{hat} at t_0");
        }
        for k in 0..40 {
            step(&f, k);
        }
        for (hat, given) in ESTIMATES {
            let x = GIVEN.iter().find(|g| g.0 == given).unwrap().1;
            assert_eq!(read(&f, hat).to_bits(), x.to_bits(), "{hat} after 0.2 s");
        }
        assert!(
            read(&f, "u_ff_az") != 0.0,
            "the given azimuth coefficients feed forward"
        );
        // Defaults: no azimuth feedforward under the same lateral chirp.
        let d = started(variant, false, &[]);
        for k in 0..40 {
            step(&d, k);
            assert_eq!(read(&d, "u_ff_az").to_bits(), 0, "u_ff_az at step {k}");
        }
    }
}

#[test]
fn a_state_taken_mid_adaptation_resumes_bit_identically() {
    for variant in variants_with("ff_adapt") {
        let f = started(variant, true, &[("ff_el_A", 0.0), ("ff_el_B", 0.0)]);
        for k in 0..200 {
            step(&f, k);
        }
        let a = read(&f, "ff_el_A_hat");
        assert!(
            a.abs() > 0.1,
            "ff_el_A_hat = {a} after 1 s of vibration: not adapting"
        );
        let blob = f.snapshot();
        let ahead: Vec<Vec<f64>> = (200..260).map(|k| step(&f, k)).collect();
        assert!(
            ahead[59][..] != ahead[0][..],
            "the outputs do not move after the snapshot"
        );
        // Back in the same instance, and in a fresh one of the same variant.
        f.restore(&blob);
        let other = started(variant, false, &[]);
        other.restore(&blob);
        for g in [&f, &other] {
            for (i, k) in (200..260).enumerate() {
                let y = step(g, k);
                let same = y
                    .iter()
                    .zip(&ahead[i])
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "step {k} after the restored state differs");
            }
        }
    }
}

#[test]
fn setting_a_coefficient_restarts_its_estimate_from_it() {
    for variant in variants_with("ff_adapt") {
        let t = &tables()[variant];
        let f = started(variant, true, &[("ff_el_A", 0.0), ("ff_el_B", 0.0)]);
        for k in 0..200 {
            step(&f, k);
        }
        let moved = read(&f, "ff_el_A_hat");
        assert!(moved.abs() > 0.1, "ff_el_A_hat = {moved}");
        assert_eq!(f.set_real(&[vr_of(t, "ff_el_A")], &[-5.0]), OK);
        step(&f, 200);
        // One sample after the restart: at -5 up to one update, far from where it was.
        let a = read(&f, "ff_el_A_hat");
        assert!(
            (a + 5.0).abs() < 0.2 * (moved + 5.0).abs(),
            "ff_el_A_hat = {a}"
        );
        // Switched off, the estimates freeze where they are (and the feedforward uses the
        // given coefficients).
        let off = 0;
        assert_eq!(
            unsafe { fmi2SetBoolean(f.c, &vr_of(t, "ff_adapt"), 1, &off) },
            OK
        );
        let frozen = [read(&f, "ff_el_A_hat"), read(&f, "ff_el_B_hat")];
        for k in 201..240 {
            step(&f, k);
            assert_eq!([read(&f, "ff_el_A_hat"), read(&f, "ff_el_B_hat")], frozen);
        }
        // On again with the coefficients unchanged: from the frozen estimates, not restarted
        // (a restart would put ff_el_B_hat back at its given 0 with a fresh covariance).
        let on = 1;
        assert_eq!(
            unsafe { fmi2SetBoolean(f.c, &vr_of(t, "ff_adapt"), 1, &on) },
            OK
        );
        step(&f, 240);
        assert!(
            frozen[1].abs() > 0.1,
            "ff_el_B_hat = {} never moved",
            frozen[1]
        );
        let b = read(&f, "ff_el_B_hat");
        assert!(
            (b - frozen[1]).abs() < 0.1 * frozen[1].abs(),
            "ff_el_B_hat = {b}, frozen at {}",
            frozen[1]
        );
    }
}

#[test]
fn at_rest_the_estimates_freeze_and_with_ff_mode_0_they_learn_feeding_nothing_forward() {
    for variant in variants_with("ff_adapt") {
        let t = &tables()[variant];
        // The carrier at rest (gravity only): no information, the estimates keep their start.
        let f = started(variant, true, &GIVEN);
        for k in 0..100 {
            let time = k as f64 * H;
            assert_eq!(f.set_real(&[vr_of(t, "a_B_y")], &[0.0]), OK);
            assert_eq!(f.set_real(&[vr_of(t, "a_B_z")], &[9.81]), OK);
            assert_eq!(f.set_real(&[vr_of(t, "omega_el_ref")], &[0.2]), OK);
            if has(t, "theta") && !has(t, "omega_el_0") {
                assert_eq!(f.set_real(&[vr_of(t, "theta")], &[0.1 + 0.2 * time]), OK);
            }
            assert_eq!(f.step(time, H), OK, "{:?}", f.errors());
            for (hat, given) in ESTIMATES {
                let x = GIVEN.iter().find(|g| g.0 == given).unwrap().1;
                assert_eq!(
                    read(&f, hat).to_bits(),
                    x.to_bits(),
                    "{hat} at rest, step {k}"
                );
            }
        }
        // ff_mode 0: nothing fed forward, but the elevation's estimates learn from zero.
        let f = started(variant, true, &[("ff_el_A", 0.0), ("ff_el_B", 0.0)]);
        assert_eq!(f.set_integer(&[vr_of(t, "ff_mode")], &[0]), OK);
        for k in 0..200 {
            step(&f, k);
            assert_eq!(read(&f, "u_ff_el"), 0.0);
            assert_eq!(read(&f, "u_ff_az"), 0.0);
        }
        let a = read(&f, "ff_el_A_hat");
        assert!(a > 0.1, "ff_el_A_hat = {a}: not learning with ff_mode 0");
    }
}
