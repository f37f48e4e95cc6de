//! Same FMU, same inputs: bit-identical outputs. The paper's closed-loop run (10 s, chirp
//! vibration, feedforward on) twice in one process, plus its hash printed with the build
//! profile, so a debug and a release run can be compared:
//!   cargo test -p fmu --test determinism -- --nocapture             (debug)
//!   cargo test -p fmu --test determinism --release -- --nocapture   (release)
//! Rust never contracts a*b+c into an FMA without an explicit mul_add, and libm is the same,
//! so both profiles must print the same hash.

mod common;

use common::*;

/// The hash of every Real output after each 5 ms step of the paper's run of variant `id`.
fn paper_run(id: &str, seconds: f64) -> u64 {
    let t = &tables()[variant(id)];
    let f = Fmu::new(id, "determinism");
    assert_eq!(f.setup(Some(seconds)), OK);
    let params: &[(&str, f64)] = match id {
        "GimbalPlant" => &[("omega_el_0", 0.2), ("theta_0", 0.1)],
        "GimbalController" => &[("el_K_p", 130.0), ("el_K_i", 1600.0)],
        _ => &[("el_K_p", 130.0), ("el_K_i", 1600.0), ("omega_el_0", 0.2)],
    };
    for &(name, x) in params {
        assert_eq!(f.set_real(&[vr_of(t, name)], &[x]), OK);
    }
    if has(t, "ff_mode") {
        assert_eq!(f.set_integer(&[vr_of(t, "ff_mode")], &[1]), OK);
    }
    assert_eq!(f.enter(), OK);
    let a_b_z = |t: f64| {
        9.81 + 8.0 * (2.0 * std::f64::consts::PI * (0.1 * t + (10.0 - 0.1) * t * t / 20.0)).sin()
    };
    type Signal = (&'static str, fn(f64) -> f64);
    let inputs: Vec<Signal> = match id {
        "GimbalPlant" => vec![
            ("u_el", |t| 1.5 + 2.0 * (7.0 * t).sin()),
            ("u_az", |t| 0.5 * (3.0 * t).cos()),
        ],
        "GimbalController" => vec![
            ("omega_el", |t| 0.2 + 0.01 * (40.0 * t).sin()),
            ("theta", |t| 0.1 + 0.2 * t),
            ("omega_el_ref", |_| 0.2),
        ],
        _ => vec![
            ("omega_el_ref", |_| 0.2),
            ("omega_az_ref", |t| 0.01 * t.sin()),
        ],
    };
    // The outputs the pinned hashes were taken over: every Real output but the adaptive
    // feedforward's estimates, which equal the given coefficients here (checked in
    // fmu/tests/adaptive.rs), and the line of sight and the power bus, which came later
    // (their value references 530-533 and 540-547; checked against their formulas in
    // fmu/tests/aircraft.rs and fmu/tests/power.rs), and the pointing's (550-599, zero in
    // pointing_mode 0 but the line of sight in N; checked in fmu/tests/pointing.rs).
    let outputs: Vec<u32> = t
        .iter()
        .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Output)
        .filter(|v| {
            !v.name.ends_with("_hat")
                && !(530..=533).contains(&v.vr)
                && !(540..=547).contains(&v.vr)
                && !(550..=599).contains(&v.vr)
        })
        .map(|v| v.vr)
        .collect();
    let az = vr_of(t, "a_B_z");
    let mut hash = FNV_OFFSET;
    let n = (seconds / 5e-3).round() as usize;
    for k in 0..n {
        let time = k as f64 * 5e-3;
        for (name, u) in &inputs {
            assert_eq!(f.set_real(&[vr_of(t, name)], &[u(time)]), OK);
        }
        assert_eq!(f.set_real(&[az], &[a_b_z(time)]), OK);
        if k == 0 {
            assert_eq!(f.exit(), OK);
        }
        assert_eq!(f.step(time, 5e-3), OK, "{:?}", f.errors());
        let (s, y) = f.get_real(&outputs);
        assert_eq!(s, OK);
        hash_reals(&mut hash, &y);
    }
    hash
}

#[test]
fn the_same_run_twice_is_bit_identical_and_its_hash_is_printed() {
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    for (id, _) in guids() {
        let seconds = 10.0;
        let a = paper_run(id, seconds);
        let b = paper_run(id, seconds);
        assert_eq!(a, b, "{id}: two identical runs differ");
        eprintln!("determinism {profile}: {id} {seconds} s paper run output hash {a:016x}");
        // The hashes of the paper's run before the adaptive feedforward: its
        // defaults must keep every result bit-identical. The plant's two were re-pinned when
        // its integrator became ROS4 (a different method, so different rounding and
        // truncation error); the controller's never saw the integrator. The plant's and the
        // closed loop's were re-pinned when the armature transient began to carry the bristle's
        // part of its mode (issue 31; 0xdcf03f8c08274098 and 0x51209b95106646a2 before): their
        // azimuth creeps (u_az = 0.5 cos 3t sticks; omega_az_ref = 0.01 sin t), so the
        // integrator's steps there changed, the rates within 1e-7 rad/s of an rtol 1e-12 run
        // either way (model/tests/integrator.rs). The paper's own scenario, the azimuth idle and
        // the elevation sliding, carries no bristle part and is unchanged to the bit
        // (model/tests/paper.rs, adaptation_off.rs).
        let pinned = match id {
            "GimbalPlant" => 0xd40a1282a97eae4a,
            "GimbalController" => 0xfac37580be3dd29f,
            _ => 0xc061f5b930143fa8,
        };
        assert_eq!(a, pinned, "{id}: the paper run's hash changed");
    }
}
