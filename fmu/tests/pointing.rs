//! Pointing through the FMI 2.0 interface of GimbalClosedLoop and GimbalController
//! (fmu/CONTRACT.md, "Pointing"): a mode change is bumpless, the held line is part of the FMU
//! state, a target straight below (the keyhole) leaves every output finite and every rate
//! bounded, and the controller alone points as the closed loop's sample does.

mod common;

use common::*;
use gimbal_fmu::variant::Causality;

fn vr(f: &Fmu, name: &str) -> u32 {
    vr_of(&tables()[f.table], name)
}

fn set(f: &Fmu, name: &str, x: f64) {
    assert_eq!(
        f.set_real(&[vr(f, name)], &[x]),
        OK,
        "{name}: {:?}",
        f.errors()
    );
}

fn mode(f: &Fmu, m: i32) {
    assert_eq!(
        f.set_integer(&[vr(f, "pointing_mode")], &[m]),
        OK,
        "{:?}",
        f.errors()
    );
}

fn read(f: &Fmu, name: &str) -> f64 {
    let (s, y) = f.get_real(&[vr(f, name)]);
    assert_eq!(s, OK, "{name}: {:?}", f.errors());
    y[0]
}

const H: f64 = 0.005;

/// The closed loop slewing in mode 0 at 0.2 rad/s in elevation, switched at 1 s to mode 1 with
/// the command where it is: the voltage's jump at the switch with the fade on and off.
fn jump_at_the_switch(fade: f64) -> f64 {
    let f = Fmu::new("GimbalClosedLoop", "bumpless");
    assert_eq!(f.setup(Some(2.0)), OK);
    set(&f, "point_fade", fade);
    set(&f, "omega_el_0", 0.2);
    assert_eq!(f.enter(), OK);
    set(&f, "omega_el_ref", 0.2);
    assert_eq!(f.exit(), OK);
    let mut last = 0.0;
    let mut jump = 0.0;
    for k in 0..300 {
        if k == 200 {
            set(&f, "psi_cmd", read(&f, "psi"));
            set(&f, "theta_cmd", read(&f, "theta"));
            mode(&f, 1);
        }
        assert_eq!(f.step(k as f64 * H, H), OK, "{:?}", f.errors());
        let u = read(&f, "u_fb_el");
        if k == 200 {
            jump = (u - last).abs();
        }
        last = u;
    }
    // Settled onto the command (the elevation stops where the switch found it).
    assert!(
        read(&f, "theta_dot").abs() < 1e-2,
        "{}",
        read(&f, "theta_dot")
    );
    jump
}

#[test]
fn a_mode_change_is_bumpless() {
    let (smooth, abrupt) = (jump_at_the_switch(0.1), jump_at_the_switch(0.0));
    eprintln!("pointing: u_fb_el's jump at a switch from 0.2 rad/s to hold-in-place {smooth:.3e} V with the fade, {abrupt:.3} V without");
    // Without the fade the reference drops by 0.2 rad/s: K_p 0.2 (about 30 V, saturating).
    assert!(abrupt > 10.0 && smooth < 0.05 * abrupt, "{smooth} {abrupt}");
}

#[test]
fn the_held_line_is_part_of_the_fmu_state() {
    let f = Fmu::new("GimbalClosedLoop", "hold");
    assert_eq!(f.setup(Some(4.0)), OK);
    assert_eq!(f.enter(), OK);
    assert_eq!(f.exit(), OK);
    // Hold from t = 0 while the base yaws at 0.3 rad/s and rolls at 0.1 rad/s (Z-Y-X Euler
    // rates): the navigation's attitude, and the body rates p = 0.1, q = 0.3 sin(roll),
    // r = 0.3 cos(roll) as the base's rate.
    mode(&f, 3);
    let drive = |f: &Fmu, k: usize| {
        let t = k as f64 * H;
        let roll = 0.1 * t;
        set(f, "w_B_x", 0.1);
        set(f, "w_B_y", 0.3 * roll.sin());
        set(f, "w_B_z", 0.3 * roll.cos());
        set(f, "nav_yaw", 0.3 * t);
        set(f, "nav_roll", roll);
        assert_eq!(f.step(t, H), OK, "{:?}", f.errors());
    };
    for k in 0..200 {
        drive(&f, k);
    }
    let blob = f.snapshot();
    let run = |f: &Fmu| -> Vec<f64> {
        (200..400)
            .map(|k| {
                drive(f, k);
                read(f, "point_error")
            })
            .collect()
    };
    let first = run(&f);
    f.restore(&blob);
    let again = run(&f);
    assert_eq!(first, again);
    let peak = first.iter().fold(0.0_f64, |m, e| m.max(*e));
    eprintln!("pointing: hold on a base yawing at 0.3 rad/s and rolling at 0.1 rad/s: point_error at most {peak:.2e} rad");
    assert!(peak < 2e-3, "{peak}");
}

#[test]
fn a_target_straight_below_keeps_everything_finite_and_bounded() {
    let f = Fmu::new("GimbalClosedLoop", "keyhole");
    assert_eq!(f.setup(Some(10.0)), OK);
    set(&f, "theta_0", -1.0);
    assert_eq!(f.enter(), OK);
    assert_eq!(f.exit(), OK);
    mode(&f, 2);
    let t = &tables()[f.table];
    let outputs: Vec<u32> = t
        .iter()
        .filter(|v| v.ty == Ty::Real && v.causality == Causality::Output)
        .map(|v| v.vr)
        .collect();
    let mut fastest = 0.0_f64;
    // Flying north at 40 m/s, 300 m up, over a target 1 m east of the track at t = 4 s.
    for k in 0..1600 {
        let time = k as f64 * H;
        set(&f, "nav_pos_n", 40.0 * (time - 4.0));
        set(&f, "nav_pos_d", -300.0);
        set(&f, "nav_vel_n", 40.0);
        set(&f, "target_e", 1.0);
        assert_eq!(f.step(time, H), OK, "{:?}", f.errors());
        let (s, y) = f.get_real(&outputs);
        assert_eq!(s, OK);
        assert!(y.iter().all(|x| x.is_finite()), "t = {time}: {y:?}");
        fastest = fastest
            .max(read(&f, "omega_az").abs())
            .max(read(&f, "omega_el").abs());
    }
    let error = read(&f, "point_error");
    eprintln!("pointing: a flyover 1 m beside the target: fastest gimbal rate {fastest:.3} rad/s, point_error {error:.2e} rad 4 s after");
    assert!(fastest < 2.1 && error < 2e-3, "{fastest} {error}");
}

/// The controller FMU fed the plant's states as its encoders and gyros computes the pointing
/// outputs the closed loop's sample shows.
#[test]
fn the_controller_alone_points_as_the_closed_loop_samples() {
    let (cl, c) = (
        Fmu::new("GimbalClosedLoop", "cl"),
        Fmu::new("GimbalController", "c"),
    );
    for f in [&cl, &c] {
        assert_eq!(f.setup(Some(1.0)), OK);
    }
    set(&cl, "psi_0", 0.4);
    set(&cl, "theta_0", -0.3);
    for f in [&cl, &c] {
        assert_eq!(f.set_integer(&[vr(f, "carrier_frame")], &[1]), OK);
        set(f, "mount_x", 2.0);
        set(f, "mount_z", 1.0);
        set(f, "mount_yaw", 0.2);
        assert_eq!(f.enter(), OK);
        mode(f, 2);
        for (n, x) in [
            ("nav_roll", 0.1),
            ("nav_pitch", -0.05),
            ("nav_yaw", 1.2),
            ("nav_pos_n", 300.0),
            ("nav_pos_e", -200.0),
            ("nav_pos_d", -500.0),
            ("target_n", 20.0),
            ("target_e", 50.0),
        ] {
            set(f, n, x);
        }
    }
    set(&c, "psi", 0.4);
    set(&c, "theta", -0.3);
    for f in [&cl, &c] {
        assert_eq!(f.exit(), OK);
    }
    let names = [
        "point_error",
        "point_error_el",
        "point_error_xel",
        "target_range",
        "u_fb_az",
        "u_fb_el",
    ];
    for n in names {
        let (a, b) = (read(&cl, n), read(&c, n));
        assert!(
            (a - b).abs() <= 1e-12 * a.abs().max(1.0),
            "{n}: closed loop {a}, controller {b}"
        );
    }
    let range = read(&c, "target_range");
    assert!(range > 500.0 && read(&c, "point_error") > 0.1, "{range}");
}

/// An empty travel is refused at fmi2ExitInitializationMode, saying so, in both FMUs with the
/// pointing loop (with el_stops off too: the travel is the pointing's); positions beyond the
/// inputs' range are refused where they are set.
#[test]
fn an_empty_travel_and_out_of_range_positions_are_refused() {
    for id in ["GimbalController", "GimbalClosedLoop"] {
        let f = Fmu::new(id, "travel");
        assert_eq!(f.setup(Some(1.0)), OK);
        set(&f, "theta_min", 1.0);
        set(&f, "theta_max", 0.5);
        assert_eq!(f.enter(), OK);
        assert_ne!(f.exit(), OK, "{id}");
        let errors = f.errors();
        assert!(
            errors.iter().any(|r| r
                .message
                .contains("theta_min = 1 must be below theta_max = 0.5")),
            "{id}: {errors:?}"
        );
        let f = Fmu::new(id, "range");
        assert_eq!(f.setup(Some(1.0)), OK);
        assert_eq!(f.enter(), OK);
        assert_ne!(f.set_real(&[vr(&f, "target_n")], &[1e12]), OK, "{id}");
        assert_ne!(f.set_real(&[vr(&f, "nav_vel_e")], &[-1e300]), OK, "{id}");
    }
}
