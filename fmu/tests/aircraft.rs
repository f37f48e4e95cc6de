//! The aircraft boundary (interface contract, "The aircraft boundary"): each FMU driven in
//! the aircraft frame (`carrier_frame` = 1, the aircraft's motion and a mount off every axis)
//! equals, to the bit, the same FMU driven in the base frame by the base's motion the mount's
//! transform gives (`gimbal_model::mount`, itself checked against hand-derived cases), while
//! the a_B_*, w_B_* inputs it no longer reads carry nonsense, but for the line of sight's
//! direction, which is relative to the body axes in one and to the base axes in the other
//! (l = C^T l_B). The plant's input derivatives are checked the same way: aircraft ramps
//! against the base ramps they transform to. The line of sight against the contract's
//! formulas; a serialized FMU state carries the frame, the mount and the aircraft inputs.

mod common;

use common::*;
use gimbal_model::carrier::CarrierState;
use gimbal_model::mount::{AircraftMotion, Mount};
use nalgebra::Vector3;
use std::f64::consts::PI;

const H: f64 = 5e-3;

fn mount() -> Mount {
    Mount {
        r: Vector3::new(2.5, -0.3, 0.8),
        roll: 0.1,
        pitch: -0.2,
        yaw: 0.3,
    }
}

/// A helicopter-like motion: attitude wander, rates with their consistent angular
/// acceleration, a 4-per-rev vibration at the mount.
fn aircraft_at(t: f64) -> AircraftMotion {
    let w = Vector3::new(
        0.05 * (2.0 * t).sin(),
        0.03 * (1.5 * t).cos(),
        0.04 * t.sin(),
    );
    let dw = Vector3::new(
        0.1 * (2.0 * t).cos(),
        -0.045 * (1.5 * t).sin(),
        0.04 * t.cos(),
    );
    let f = Vector3::new(
        0.5 * (3.0 * t).sin(),
        0.3 * (5.0 * t).cos(),
        -9.81 + 2.0 * (2.0 * PI * 17.0 * t).sin(),
    );
    let f_mount = Vector3::new(
        0.2 * (2.0 * PI * 21.0 * t).sin(),
        -0.1 * (2.0 * PI * 21.0 * t).cos(),
        0.4 * (2.0 * PI * 21.0 * t).sin(),
    );
    AircraftMotion { f, w, dw, f_mount }
}

const AIRCRAFT: [&str; 12] = [
    "ac_f_x",
    "ac_f_y",
    "ac_f_z",
    "ac_w_x",
    "ac_w_y",
    "ac_w_z",
    "ac_dw_x",
    "ac_dw_y",
    "ac_dw_z",
    "mount_f_x",
    "mount_f_y",
    "mount_f_z",
];
const BASE: [&str; 6] = ["a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z"];

fn base_values(b: &CarrierState) -> [f64; 6] {
    [b.a_b.x, b.a_b.y, b.a_b.z, b.w_b.x, b.w_b.y, b.w_b.z]
}

/// The inputs of `table` among `names`, with their values.
fn present(table: &[Var], names: &[&str], values: &[f64]) -> (Vec<u32>, Vec<f64>) {
    names
        .iter()
        .zip(values)
        .filter(|(n, _)| has(table, n))
        .map(|(n, &x)| (vr_of(table, n), x))
        .unzip()
}

/// The line of sight's direction, relative to the body axes in the aircraft frame and to the
/// base axes in the base frame, so the two instances differ there by the mount's C.
const DIRECTION: [&str; 5] = [
    "los_az",
    "los_el",
    "los_bearing",
    "los_elevation",
    "target_range",
];

/// Every Real output of `table` but the line of sight's direction.
fn outputs(table: &[Var]) -> Vec<u32> {
    table
        .iter()
        .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Output)
        .filter(|v| !DIRECTION.contains(&v.name))
        .map(|v| v.vr)
        .collect()
}

/// (los_az, los_el) of `f` if it has them.
fn direction(t: &[Var], f: &Fmu) -> Option<(f64, f64)> {
    has(t, "los_az").then(|| {
        let (s, y) = f.get_real(&[vr_of(t, "los_az"), vr_of(t, "los_el")]);
        assert_eq!(s, OK);
        (y[0], y[1])
    })
}

/// The unit vector at azimuth `az` and elevation `el` (positive up), z down.
fn unit(az: f64, el: f64) -> Vector3<f64> {
    Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), -el.sin())
}

/// An instance in Initialization Mode, in the aircraft frame or not, the feedforward on.
fn instance(id: &str, aircraft: bool) -> Fmu {
    let t = &tables()[variant(id)];
    let f = Fmu::new(id, "aircraft");
    assert_eq!(f.setup(None), OK);
    if has(t, "ff_mode") {
        assert_eq!(f.set_integer(&[vr_of(t, "ff_mode")], &[1]), OK);
    }
    for (n, x) in [
        ("omega_el_0", 0.1),
        ("theta_0", 0.2),
        ("r_A_x", 0.01),
        ("ff_az_P_x0", 0.3),
    ] {
        if has(t, n) {
            assert_eq!(f.set_real(&[vr_of(t, n)], &[x]), OK, "{n}");
        }
    }
    if aircraft {
        assert_eq!(f.set_integer(&[vr_of(t, "carrier_frame")], &[1]), OK);
        let m = mount();
        let (vr, x) = present(
            t,
            &[
                "mount_x",
                "mount_y",
                "mount_z",
                "mount_roll",
                "mount_pitch",
                "mount_yaw",
            ],
            &[m.r.x, m.r.y, m.r.z, m.roll, m.pitch, m.yaw],
        );
        assert_eq!(f.set_real(&vr, &x), OK);
    }
    assert_eq!(f.enter(), OK);
    f
}

/// The inputs other than the carrier's at time `t` (voltages, sensors, references).
fn own_inputs(id: &str, t: f64) -> Vec<(&'static str, f64)> {
    match id {
        "GimbalPlant" => vec![
            ("u_el", 1.5 + 2.0 * (7.0 * t).sin()),
            ("u_az", 0.5 * (3.0 * t).cos()),
        ],
        "GimbalController" => vec![
            ("omega_el", 0.2 + 0.01 * (40.0 * t).sin()),
            ("omega_az", 0.01 * (9.0 * t).cos()),
            ("theta", 0.1 + 0.2 * t),
            ("psi", 0.3 * t.sin()),
            ("omega_el_ref", 0.2),
        ],
        _ => vec![("omega_el_ref", 0.2), ("omega_az_ref", 0.01 * t.sin())],
    }
}

#[test]
fn every_fmu_in_the_aircraft_frame_equals_it_driven_by_the_transformed_base_motion() {
    for (id, _) in guids() {
        let t = &tables()[variant(id)];
        let (air, base) = (instance(id, true), instance(id, false));
        let y = outputs(t);
        let mut moved = 0.0_f64;
        let mut first = None;
        for k in 0..400 {
            let time = k as f64 * H;
            for (n, x) in own_inputs(id, time) {
                for f in [&air, &base] {
                    assert_eq!(f.set_real(&[vr_of(t, n)], &[x]), OK, "{n}");
                }
            }
            let m = aircraft_at(time);
            let v = m.as_vector();
            let (vr, x) = present(t, &AIRCRAFT, v.as_slice());
            assert_eq!(air.set_real(&vr, &x), OK);
            // Not read in the aircraft frame: nonsense.
            let (vr, x) = present(t, &BASE, &[40.0, -30.0, 100.0, 5.0, -7.0, 3.0]);
            assert_eq!(air.set_real(&vr, &x), OK);
            let (vr, x) = present(t, &BASE, &base_values(&mount().base_motion(&m)));
            assert_eq!(base.set_real(&vr, &x), OK);
            if k == 0 {
                assert_eq!(air.exit(), OK, "{id}: {:?}", air.errors());
                assert_eq!(base.exit(), OK, "{id}: {:?}", base.errors());
            }
            for f in [&air, &base] {
                assert_eq!(f.step(time, H), OK, "{id}: {:?}", f.errors());
            }
            let (s, a) = air.get_real(&y);
            assert_eq!(s, OK);
            let (s, b) = base.get_real(&y);
            assert_eq!(s, OK);
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&a),
                bits(&b),
                "{id} at t = {time}: aircraft {a:?} base {b:?}"
            );
            // The same line of sight, in body axes (aircraft) and in base axes: l = C^T l_B.
            if let (Some((az, el)), Some((az_b, el_b))) = (direction(t, &air), direction(t, &base))
            {
                let l = mount().body_to_base().transpose() * unit(az_b, el_b);
                assert!(
                    (unit(az, el) - l).norm() < 1e-14,
                    "{id} at t = {time}: ({az}, {el}) vs {l:?}"
                );
            }
            let first = first.get_or_insert(a.clone());
            moved = moved.max(
                a.iter()
                    .zip(first.iter())
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max),
            );
        }
        // The run is not trivial: the outputs move.
        assert!(moved > 1e-3, "{id}: outputs moved by {moved} only");
    }
}

#[test]
fn the_plants_aircraft_input_ramps_are_the_base_ramps_they_transform_to() {
    let id = "GimbalPlant";
    let t = &tables()[variant(id)];
    let (air, base) = (instance(id, true), instance(id, false));
    let y = outputs(t);
    let ramp = |f: &Fmu, names: &[&str], rates: &[f64]| {
        let (vr, x) = present(t, names, rates);
        let order = vec![1; vr.len()];
        let s = unsafe {
            fmi2SetRealInputDerivatives(f.c, vr.as_ptr(), vr.len(), order.as_ptr(), x.as_ptr())
        };
        assert_eq!(s, OK, "{:?}", f.errors());
    };
    for k in 0..100 {
        let time = k as f64 * H;
        let (m, dm) = (aircraft_at(time), aircraft_at(time + 0.01));
        // Rates of the aircraft inputs (any values: the ramp's slope).
        let mut rate = AircraftMotion::zero();
        for (r, (a, b)) in [&mut rate.f, &mut rate.w, &mut rate.dw, &mut rate.f_mount]
            .into_iter()
            .zip([
                (m.f, dm.f),
                (m.w, dm.w),
                (m.dw, dm.dw),
                (m.f_mount, dm.f_mount),
            ])
        {
            *r = (b - a) / 0.01;
        }
        let (vr, x) = present(t, &AIRCRAFT, m.as_vector().as_slice());
        assert_eq!(air.set_real(&vr, &x), OK);
        ramp(&air, &AIRCRAFT, rate.as_vector().as_slice());
        let (vr, x) = present(t, &BASE, &base_values(&mount().base_motion(&m)));
        assert_eq!(base.set_real(&vr, &x), OK);
        ramp(&base, &BASE, &base_values(&mount().base_rate(&m, &rate)));
        for f in [&air, &base] {
            assert_eq!(
                f.set_real(&[vr_of(t, "u_el")], &[1.0 + (5.0 * time).sin()]),
                OK
            );
        }
        if k == 0 {
            assert_eq!(air.exit(), OK);
            assert_eq!(base.exit(), OK);
        }
        for f in [&air, &base] {
            assert_eq!(f.step(time, H), OK, "{:?}", f.errors());
        }
        // The aircraft inputs continue as ramps: they show their value at t + h, and the
        // outputs the transform of it; the base instance is shown the same base motion.
        let (vr, _) = present(t, &AIRCRAFT, &[0.0; 12]);
        let (s, now) = air.get_real(&vr);
        assert_eq!(s, OK);
        let expected = m.as_vector() + rate.as_vector() * H;
        for (n, (x, e)) in AIRCRAFT.iter().zip(now.iter().zip(expected.iter())) {
            assert!(
                (x - e).abs() <= 1e-14 * (1.0 + e.abs()),
                "{n}: {x} after the step, the ramp gives {e}"
            );
        }
        let part = |i: usize| Vector3::new(now[i], now[i + 1], now[i + 2]);
        let shown = AircraftMotion {
            f: part(0),
            w: part(3),
            dw: part(6),
            f_mount: part(9),
        };
        let (vr, x) = present(t, &BASE, &base_values(&mount().base_motion(&shown)));
        assert_eq!(base.set_real(&vr, &x), OK);
        let (_, a) = air.get_real(&y);
        let (_, b) = base.get_real(&y);
        let (az, el) = direction(t, &air).unwrap();
        let (az_b, el_b) = direction(t, &base).unwrap();
        let l = mount().body_to_base().transpose() * unit(az_b, el_b);
        assert!((unit(az, el) - l).norm() < 1e-14, "t = {time}");
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "t = {time}: aircraft {a:?} base {b:?}");
    }
}

#[test]
fn the_line_of_sight_outputs_follow_the_contracts_formulas() {
    for id in ["GimbalPlant", "GimbalClosedLoop"] {
        let t = &tables()[variant(id)];
        let air = instance(id, true);
        let read = |n: &str| {
            let (s, y) = air.get_real(&[vr_of(t, n)]);
            assert_eq!(s, OK);
            y[0]
        };
        let c = mount().body_to_base();
        for k in 0..200 {
            let time = k as f64 * H;
            for (n, x) in own_inputs(id, time) {
                assert_eq!(air.set_real(&[vr_of(t, n)], &[x]), OK, "{n}");
            }
            let m = aircraft_at(time);
            let (vr, x) = present(t, &AIRCRAFT, m.as_vector().as_slice());
            assert_eq!(air.set_real(&vr, &x), OK);
            if k == 0 {
                assert_eq!(air.exit(), OK);
            }
            assert_eq!(air.step(time, H), OK, "{:?}", air.errors());
            let (psi, theta) = (read("psi"), read("theta"));
            let w_b = c * m.w;
            // x_E in base axes is the first row of R_B^E (eq 3), then into body axes.
            let l = c.transpose()
                * Vector3::new(
                    psi.cos() * theta.cos(),
                    psi.sin() * theta.cos(),
                    -theta.sin(),
                );
            let az = l.y.atan2(l.x);
            let el = (-l.z).atan2(l.x.hypot(l.y));
            let xel = theta.sin() * (psi.cos() * w_b.x + psi.sin() * w_b.y)
                + theta.cos() * read("omega_az");
            for (n, want) in [
                ("los_az", az),
                ("los_el", el),
                ("omega_los_el", read("omega_el")),
                ("omega_los_xel", xel),
            ] {
                let got = read(n);
                assert!(
                    (got - want).abs() < 1e-14,
                    "{id} {n} at t = {time}: {got} vs {want}"
                );
            }
        }
        // The sight moves: the run is not trivial.
        assert!(read("omega_los_xel").abs() > 1e-4, "{id}");
    }
}

/// A serialized FMU state carries the frame, the mount and the aircraft inputs: restored into an
/// instance initialized in the base frame with no mount, the run continues to the bit as the
/// original's.
#[test]
fn a_serialized_state_carries_the_aircraft_frame_and_mount() {
    for (id, _) in guids() {
        let t = &tables()[variant(id)];
        let y = outputs(t);
        let drive = |f: &Fmu, k: usize, exit: bool| {
            let time = k as f64 * H;
            for (n, x) in own_inputs(id, time) {
                assert_eq!(f.set_real(&[vr_of(t, n)], &[x]), OK, "{n}");
            }
            let (vr, x) = present(t, &AIRCRAFT, aircraft_at(time).as_vector().as_slice());
            assert_eq!(f.set_real(&vr, &x), OK);
            if exit {
                assert_eq!(f.exit(), OK);
            }
            assert_eq!(f.step(time, H), OK, "{id}: {:?}", f.errors());
            let (s, out) = f.get_real(&y);
            assert_eq!(s, OK);
            out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        let air = instance(id, true);
        for k in 0..50 {
            drive(&air, k, k == 0);
        }
        let blob = air.snapshot();
        let fresh = instance(id, false);
        drive(&fresh, 0, true);
        fresh.restore(&blob);
        let frame = vr_of(t, "carrier_frame");
        let mut back = 0;
        assert_eq!(unsafe { fmi2GetInteger(fresh.c, &frame, 1, &mut back) }, OK);
        assert_eq!(back, 1, "{id}");
        for k in 50..100 {
            assert_eq!(
                drive(&air, k, false),
                drive(&fresh, k, false),
                "{id} step {k}"
            );
        }
    }
}
