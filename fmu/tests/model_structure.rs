//! ModelStructure against the FMU's own partial derivatives (FMI 2.0 section 2.2.8), for
//! every variant with continuous states (the plant and the closed loop): the `dependencies` of each output and state
//! derivative in modelDescription.xml (knowns: the continuous states and the inputs) must be
//! exactly the pairs whose fmi2GetDirectionalDerivative is nonzero at generic points, and
//! every pair's directional derivative (zero for an unlisted one) must match central
//! differences of the variables themselves, read through fmi2GetReal. The discrete outputs
//! (held between samples) list what their sample reads in Event Mode; here their derivatives
//! must all be zero (fmu/tests/model_exchange_events.rs checks their list in Event Mode).

mod common;

use common::*;
use gimbal_fmu::variants::VARIANTS;
use std::collections::{BTreeMap, BTreeSet};
use std::ffi::CString;

/// The value of attribute `name` in the tag text `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    tag[at..].split('"').next()
}

struct Structure {
    /// ModelVariables in order: (name, value reference, causality).
    vars: Vec<(String, u32, String)>,
    /// Model variable indices of the discrete outputs.
    discrete: BTreeSet<usize>,
    /// Model variable indices of the Integer variables (at_stop).
    integers: BTreeSet<usize>,
    /// Model variable index (1-based) of each state, in derivative order.
    states: Vec<usize>,
    /// unknown index -> its dependencies (indices), for Outputs and Derivatives.
    unknowns: BTreeMap<usize, BTreeSet<usize>>,
}

fn parse(xml: &str) -> Structure {
    let mut vars = Vec::new();
    let mut states = Vec::new();
    let mut discrete = BTreeSet::new();
    let mut integers = BTreeSet::new();
    for chunk in xml.split("<ScalarVariable").skip(1) {
        let tag = &chunk[..chunk.find('>').unwrap()];
        if attr(tag, "variability") == Some("discrete") {
            discrete.insert(vars.len() + 1);
        }
        let body = &chunk[..chunk.find("</ScalarVariable>").unwrap_or(chunk.len())];
        if body.contains("<Integer") {
            integers.insert(vars.len() + 1);
        }
        vars.push((
            attr(tag, "name").unwrap().to_owned(),
            attr(tag, "valueReference").unwrap().parse().unwrap(),
            attr(tag, "causality").unwrap_or("local").to_owned(),
        ));
        let body = &chunk[..chunk.find("</ScalarVariable>").unwrap_or(chunk.len())];
        if let Some(state) = body
            .find("<Real")
            .and_then(|i| attr(&body[i..], "derivative"))
        {
            states.push(state.parse().unwrap());
        }
    }
    let mut unknowns = BTreeMap::new();
    for section in ["Outputs", "Derivatives"] {
        let Some(start) = xml.find(&format!("<{section}>")) else {
            continue;
        };
        let end = xml.find(&format!("</{section}>")).unwrap();
        for u in xml[start..end].split("<Unknown").skip(1) {
            let deps = attr(u, "dependencies")
                .unwrap_or_else(|| panic!("{section}: an Unknown without dependencies: {u}"));
            unknowns.insert(
                attr(u, "index").unwrap().parse().unwrap(),
                deps.split_whitespace()
                    .map(|d| d.parse().unwrap())
                    .collect(),
            );
        }
    }
    Structure {
        vars,
        discrete,
        integers,
        states,
        unknowns,
    }
}

/// A Model Exchange instance in Continuous-Time Mode at a generic point `k`.
struct Me {
    c: Comp,
    sink: Box<Sink>,
}

impl Drop for Me {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

fn me_at(variant: usize, s: &Structure, k: usize) -> Me {
    let sink = Box::<Sink>::default();
    let guid = CString::new((VARIANTS[variant].guid)()).unwrap();
    let callbacks = Callbacks {
        logger: Some(record_logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: (&*sink as *const Sink).cast_mut().cast(),
    };
    let name = c"structure";
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            0,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        )
    };
    assert!(!c.is_null(), "{:?}", sink.since(0));
    let me = Me { c, sink };
    let vr = |n: &str| s.vars.iter().find(|v| v.0 == n).map(|v| v.1);
    let scale = 1.0 + 0.31 * k as f64;
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        // Unbalance off every axis of both gimbals, so no term vanishes by symmetry.
        for (n, x) in [
            ("r_A_x", 0.01),
            ("r_A_y", -0.02),
            ("r_A_z", 0.03),
            ("r_E_y", 2e-4),
            // The sensors' low-passes on (the closed loop's states beyond the plant's).
            ("gyro_bandwidth", 40.0),
            ("acc_bandwidth", 60.0),
        ] {
            if let Some(vr) = vr(n) {
                assert_eq!(fmi2SetReal(c, &vr, 1, &(x * scale)), OK, "{n}");
            }
        }
        // The two-body plant at the first two points, in the base frame and in the aircraft's
        // (ModelStructure's dependencies are those of every value of the fixed parameters: the
        // base's rates, and in the aircraft frame its angular acceleration C ac_dw, reach the
        // azimuth's acceleration), and at the third the elevation pressed into its upper stop.
        if k < 2 {
            if let Some(vr) = vr("rigid_body") {
                assert_eq!(fmi2SetBoolean(c, &vr, 1, &1), OK, "rigid_body");
            }
        }
        if k == 2 {
            // The gyros on the payload in the base frame too (w_B reaches their low-pass).
            if let Some(vr) = vr("gyro_placement") {
                assert_eq!(fmi2SetInteger(c, &vr, 1, &1), OK, "gyro_placement");
            }
            if let (Some(on), Some(max)) = (vr("el_stops"), vr("theta_max")) {
                assert_eq!(fmi2SetBoolean(c, &on, 1, &1), OK, "el_stops");
                assert_eq!(fmi2SetReal(c, &max, 1, &-0.1), OK, "theta_max");
            }
        }
        if k % 2 == 1 {
            for n in ["az_sigma_1_decay", "el_sigma_1_decay"] {
                if let Some(vr) = vr(n) {
                    assert_eq!(fmi2SetBoolean(c, &vr, 1, &1), OK, "{n}");
                }
            }
            // The gyros on the payload: the azimuth gyro's low-pass reads the cross-elevation
            // rate (the angles and the base's rate).
            if let Some(vr) = vr("gyro_placement") {
                assert_eq!(fmi2SetInteger(c, &vr, 1, &1), OK, "gyro_placement");
            }
            // In the aircraft frame, the mount off every axis: the aircraft inputs are read.
            if let Some(vr) = vr("carrier_frame") {
                assert_eq!(fmi2SetInteger(c, &vr, 1, &1), OK, "carrier_frame");
            }
            for (n, x) in AIRCRAFT_MOUNT {
                if let Some(vr) = vr(n) {
                    assert_eq!(fmi2SetReal(c, &vr, 1, &(x * scale)), OK, "{n}");
                }
            }
        }
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        // Every Real input away from zero.
        for (j, v) in s
            .vars
            .iter()
            .enumerate()
            .filter(|(i, v)| v.2 == "input" && !s.integers.contains(&(i + 1)))
            .map(|(_, v)| v)
            .enumerate()
        {
            let x = scale * (0.2 + 0.13 * j as f64) * if j % 2 == 0 { 1.0 } else { -1.0 };
            let x = if v.0 == "u_bus" { 28.0 * scale } else { x };
            assert_eq!(fmi2SetReal(c, &v.1, 1, &x), OK, "{}", v.0);
        }
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        // The bus at the third point sagging below both voltages after the sample at t_0 (in
        // the Event Mode that follows initialization), so that the plant clips them whoever
        // commands them.
        if let (2, Some(vr)) = (k, vr("u_bus")) {
            assert_eq!(fmi2SetReal(c, &vr, 1, &0.25), OK, "u_bus");
        }
        assert_eq!(fmi2EnterContinuousTimeMode(c), OK);
        let n = s.states.len();
        let mut x = vec![0.0; n];
        assert_eq!(fmi2GetContinuousStates(c, x.as_mut_ptr(), n), OK);
        for (i, xi) in x.iter_mut().enumerate() {
            // Angles, rates, currents O(0.1-1); bristle deflections stay at their own scale.
            let magnitude = if xi.abs() > 0.0 && xi.abs() < 1e-3 {
                xi.abs()
            } else {
                0.1
            };
            *xi += magnitude * scale * (1.0 + 0.17 * i as f64);
        }
        assert_eq!(fmi2SetContinuousStates(c, x.as_ptr(), n), OK);
    }
    me
}

/// A mount away from the reference point on every axis and turned about every axis.
const AIRCRAFT_MOUNT: [(&str, f64); 6] = [
    ("mount_x", 2.5),
    ("mount_y", -0.3),
    ("mount_z", 0.8),
    ("mount_roll", 0.2),
    ("mount_pitch", -0.3),
    ("mount_yaw", 0.4),
];

/// The aircraft's inputs, read only in the aircraft frame (odd points).
fn aircraft_input(name: &str) -> bool {
    name.starts_with("ac_") || name.starts_with("mount_f_")
}

fn directional(me: &Me, unknown: u32, known: u32) -> f64 {
    let mut out = f64::NAN;
    let s = unsafe { fmi2GetDirectionalDerivative(me.c, &unknown, 1, &known, 1, &1.0, &mut out) };
    assert_eq!(s, OK, "d {unknown} / d {known}");
    out
}

fn read(me: &Me, vr: u32) -> f64 {
    let mut x = f64::NAN;
    assert_eq!(unsafe { fmi2GetReal(me.c, &vr, 1, &mut x) }, OK);
    x
}

/// The known at model-variable index `known` moved by `dx` (a state or an input).
fn shift(me: &Me, s: &Structure, known: usize, dx: f64) {
    if let Some(p) = s.states.iter().position(|&i| i == known) {
        let n = s.states.len();
        let mut x = vec![0.0; n];
        unsafe {
            assert_eq!(fmi2GetContinuousStates(me.c, x.as_mut_ptr(), n), OK);
            x[p] += dx;
            assert_eq!(fmi2SetContinuousStates(me.c, x.as_ptr(), n), OK);
        }
    } else {
        let vr = s.vars[known - 1].1;
        let x = read(me, vr) + dx;
        assert_eq!(unsafe { fmi2SetReal(me.c, &vr, 1, &x) }, OK);
    }
}

#[test]
fn model_exchange_dependencies_are_the_nonzero_partial_derivatives_and_match_differences() {
    let mut checked = 0;
    for variant in (0..VARIANTS.len()).filter(|&v| (VARIANTS[v].continuous_state_count)() > 0) {
        let id = VARIANTS[variant].model_identifier;
        let s = parse(&(VARIANTS[variant].model_description)());
        assert!(!s.states.is_empty() && !s.unknowns.is_empty(), "{id}");
        let knowns: Vec<usize> = (1..=s.vars.len())
            .filter(|i| {
                s.states.contains(i) || (s.vars[i - 1].2 == "input" && !s.integers.contains(i))
            })
            .collect();
        let name = |i: usize| s.vars[i - 1].0.as_str();
        let points: Vec<Me> = (0..3).map(|k| me_at(variant, &s, k)).collect();
        let mut problems = Vec::new();
        for (&u, listed) in &s.unknowns {
            for &k in &knowns {
                let (uvr, kvr) = (s.vars[u - 1].1, s.vars[k - 1].1);
                let values: Vec<f64> = points.iter().map(|m| directional(m, uvr, kvr)).collect();
                let nonzero = values.iter().any(|&d| d != 0.0);
                // A discrete output lists what its sample reads in Event Mode; here, between
                // samples, it is held: every partial derivative zero.
                if s.discrete.contains(&u) {
                    if nonzero {
                        problems.push(format!(
                            "{} on {}: a held output with directional derivatives {values:?}",
                            name(u),
                            name(k)
                        ));
                    }
                } else if nonzero != listed.contains(&k) {
                    problems.push(format!(
                        "{} on {}: dependency {} but directional derivatives {values:?}",
                        name(u),
                        name(k),
                        if listed.contains(&k) {
                            "listed"
                        } else {
                            "missing"
                        }
                    ));
                }
                // at_stop, an Integer, moves at state events only.
                if s.integers.contains(&u) {
                    continue;
                }
                // Central differences on the variable itself (a fresh point per pair, in the
                // frame that reads the known), for every pair: a listed one must match, an
                // unlisted one must be zero.
                let m = me_at(variant, &s, usize::from(aircraft_input(name(k))));
                let d = directional(&m, uvr, kvr);
                let x0 = if s.states.contains(&k) {
                    let n = s.states.len();
                    let mut x = vec![0.0; n];
                    unsafe { fmi2GetContinuousStates(m.c, x.as_mut_ptr(), n) };
                    x[s.states.iter().position(|&i| i == k).unwrap()]
                } else {
                    read(&m, kvr)
                };
                let h = 1e-6 * x0.abs().max(1e-3);
                shift(&m, &s, k, h);
                let up = read(&m, uvr);
                shift(&m, &s, k, -2.0 * h);
                let down = read(&m, uvr);
                let fd = (up - down) / (2.0 * h);
                if (fd - d).abs() > 1e-5 * d.abs().max(fd.abs()) + 1e-7 {
                    problems.push(format!(
                        "{} on {}: directional derivative {d:e}, central difference {fd:e}",
                        name(u),
                        name(k)
                    ));
                }
                checked += 1;
            }
        }
        assert!(problems.is_empty(), "{id}:\n  {}", problems.join("\n  "));
    }
    assert!(checked > 300, "only {checked} pairs checked");
    eprintln!("model structure: {checked} (unknown, known) pairs: the dependencies listed are the nonzero directional derivatives, and each matches central differences");
}

/// fmi2SetContinuousStates refuses a finite state vector that makes a state derivative or an
/// output non-finite (each state in turn at f64::MIN), names the states in its message and
/// keeps the previous states; whatever it accepts reads finite everywhere.
#[test]
fn model_exchange_refuses_states_that_give_non_finite_values() {
    for variant in (0..VARIANTS.len()).filter(|&v| (VARIANTS[v].continuous_state_count)() > 0) {
        let id = VARIANTS[variant].model_identifier;
        let s = parse(&(VARIANTS[variant].model_description)());
        let me = me_at(variant, &s, 0);
        let n = s.states.len();
        let reals: Vec<u32> = s
            .vars
            .iter()
            .enumerate()
            .filter(|(i, v)| v.2 == "output" && !s.integers.contains(&(i + 1)))
            .map(|(_, v)| v.1)
            .collect();
        let mut refused = 0;
        for k in 0..n {
            let mut before = vec![0.0; n];
            let mut x = vec![0.0; n];
            unsafe {
                assert_eq!(fmi2GetContinuousStates(me.c, before.as_mut_ptr(), n), OK);
                x.copy_from_slice(&before);
                x[k] = f64::MIN;
                let mark = me.sink.len();
                match fmi2SetContinuousStates(me.c, x.as_ptr(), n) {
                    OK => {
                        let mut dx = vec![0.0; n];
                        assert_eq!(fmi2GetDerivatives(me.c, dx.as_mut_ptr(), n), OK);
                        let mut out = vec![0.0; reals.len()];
                        assert_eq!(
                            fmi2GetReal(me.c, reals.as_ptr(), reals.len(), out.as_mut_ptr()),
                            OK
                        );
                        assert!(
                            dx.iter().chain(&out).all(|v| v.is_finite()),
                            "{id}: {x:?} accepted: {dx:?} {out:?}"
                        );
                        assert_eq!(fmi2SetContinuousStates(me.c, before.as_ptr(), n), OK);
                    }
                    status => {
                        assert_eq!(status, ERROR, "{id}");
                        refused += 1;
                        let mut after = vec![0.0; n];
                        assert_eq!(fmi2GetContinuousStates(me.c, after.as_mut_ptr(), n), OK);
                        assert_eq!(before, after, "{id}: a refused vector changes nothing");
                        let message = &me.sink.since(mark)[0].message;
                        let state = &s.vars[s.states[k] - 1].0;
                        assert!(
                            message.starts_with("fmi2SetContinuousStates: the continuous states")
                                && message.contains(&format!("{state} = -1.797")),
                            "{id}: {message}"
                        );
                    }
                }
            }
        }
        assert!(refused > 0, "{id}: no state at f64::MIN was refused");
    }
}
