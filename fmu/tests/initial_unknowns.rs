//! InitialUnknowns' dependencies (FMI 2.0 section 2.2.8), for every variant: in Initialization Mode,
//! moving an input that an initial unknown does not list leaves it unchanged (to rounding),
//! and every listed input moves it at some generic point. Without the attribute FMI assumes every
//! known, so importers saw an algebraic loop through plant and controller at initialization.

mod common;

use common::*;
use gimbal_fmu::variants::VARIANTS;
use std::collections::BTreeSet;

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    tag[at..].split('"').next()
}

/// (unknown name, names of the inputs among its listed dependencies) of the Real unknowns
/// (at_stop, an Integer, starts from theta_0 alone), and the inputs' names.
fn initial_unknowns(xml: &str) -> (Vec<(String, BTreeSet<String>)>, Vec<String>) {
    let chunks: Vec<&str> = xml.split("<ScalarVariable").skip(1).collect();
    let vars: Vec<(String, String)> = chunks
        .iter()
        .map(|c| {
            let tag = &c[..c.find('>').unwrap()];
            let causality = attr(tag, "causality").unwrap_or("local");
            (attr(tag, "name").unwrap().to_owned(), causality.to_owned())
        })
        .collect();
    let inputs: Vec<String> = vars
        .iter()
        .filter(|v| v.1 == "input")
        .map(|v| v.0.clone())
        .collect();
    let start = xml.find("<InitialUnknowns>").expect("InitialUnknowns");
    let end = xml.find("</InitialUnknowns>").unwrap();
    let unknowns = xml[start..end]
        .split("<Unknown")
        .skip(1)
        .map(|u| {
            let index: usize = attr(u, "index").unwrap().parse().unwrap();
            let deps = attr(u, "dependencies")
                .unwrap_or_else(|| panic!("{}: no dependencies", vars[index - 1].0));
            let listed: BTreeSet<String> = deps
                .split_whitespace()
                .map(|d| vars[d.parse::<usize>().unwrap() - 1].clone())
                .filter(|v| v.1 == "input")
                .map(|v| v.0)
                .collect();
            (index, vars[index - 1].0.clone(), listed)
        })
        .filter(|(index, _, _)| chunks[index - 1].contains("<Real"))
        .map(|(_, name, listed)| (name, listed))
        .collect();
    (unknowns, inputs)
}

/// An instance in Initialization Mode at generic point `k` (0, 1 in the base frame, 2 in the
/// aircraft frame): feedforward on, unbalance off every axis, every input away from zero; at
/// 0 and 2 small enough that no voltage saturates.
fn at_point(variant: usize, k: usize, table: &[Var]) -> Fmu {
    let f = Fmu::of(variant, "initial");
    assert_eq!(f.setup(None), OK);
    if has(table, "ff_mode") {
        assert_eq!(
            f.set_integer(&[vr_of(table, "ff_mode")], &[1 + (k % 2) as i32]),
            OK
        );
    }
    for (n, x) in [
        ("r_A_x", 0.01),
        ("r_A_y", -0.02),
        ("r_E_y", 2e-4),
        ("omega_el_0", 0.05),
        ("theta_0", 0.3),
        ("psi_0", -0.2),
        // A standing draw, so that i_bus = P_bus/u_bus depends on u_bus.
        ("P_idle", 5.0),
        // The azimuth feedforward (0 by default), so that u_ff_az depends on something.
        ("ff_az_P_x0", 0.3),
        ("ff_az_P_xc", -0.2),
        ("ff_az_P_xs", 0.1),
        ("ff_az_P_y", 0.4),
    ] {
        if has(table, n) {
            assert_eq!(f.set_real(&[vr_of(table, n)], &[x]), OK, "{n}");
        }
    }
    // The pointing loop (MODES): a target at the first point (in the base frame, the gyros on
    // the payload, as at the third), rate references at the second and fourth, joint angles at the third (in the
    // aircraft frame) and the fifth (in the base frame); a slow outer loop, so that no voltage
    // saturates.
    if has(table, "pointing_mode") {
        assert_eq!(
            f.set_integer(&[vr_of(table, "pointing_mode")], &[MODES[k]]),
            OK
        );
        assert_eq!(f.set_real(&[vr_of(table, "point_K")], &[0.05]), OK);
    }
    if (k == 0 || k == 2) && has(table, "gyro_placement") {
        assert_eq!(f.set_integer(&[vr_of(table, "gyro_placement")], &[1]), OK);
    }
    // The two-body plant at every other point: ModelStructure's dependencies are those of
    // every value of the fixed parameters (the base's rates reach the azimuth's acceleration).
    if k != 1 && has(table, "rigid_body") {
        assert_eq!(f.set_boolean(&[vr_of(table, "rigid_body")], &[1]), OK);
    }
    // The third point in the aircraft frame, the mount off every axis and turned about
    // every axis, so that the aircraft's inputs are read (at the small scale).
    if k == 2 && has(table, "carrier_frame") {
        assert_eq!(f.set_integer(&[vr_of(table, "carrier_frame")], &[1]), OK);
        for (n, x) in [
            ("mount_x", 2.5),
            ("mount_y", -0.3),
            ("mount_z", 0.8),
            ("mount_roll", 0.2),
            ("mount_pitch", -0.3),
            ("mount_yaw", 0.4),
        ] {
            assert_eq!(f.set_real(&[vr_of(table, n)], &[x]), OK, "{n}");
        }
    }
    assert_eq!(f.enter(), OK);
    // The aircraft's inputs (ac_*, mount_f_*) numbered apart, so that the others keep their
    // values whatever the table's order.
    let aircraft = |v: &Var| v.name.starts_with("ac_") || v.name.starts_with("mount_f_");
    let inputs: Vec<&Var> = table
        .iter()
        .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Input)
        .collect();
    let numbered = inputs
        .iter()
        .filter(|v| !aircraft(v))
        .enumerate()
        .chain(inputs.iter().filter(|v| aircraft(v)).enumerate());
    for (j, v) in numbered {
        // Two scales: small inputs keep every voltage off its limit, larger ones lift the
        // derivatives of the (steady) bristle deflections above rounding.
        let scale = if k == 1 { 10.0 } else { 1.0 };
        let s = scale * if j % 2 == 0 { 1.0 } else { -1.0 };
        let x = match v.name {
            "a_B_z" => 9.81,
            // The nominal bus, and at the large scale a bus sagged below every voltage.
            "u_bus" if k == 1 => 5e-3,
            "u_bus" => 28.0,
            _ => 1e-3 * (1.0 + j as f64) * s,
        };
        assert_eq!(f.set_real(&[v.vr], &[x]), OK, "{}", v.name);
    }
    // The target far ahead: its line turns slowly, its direction near the boresight's.
    if has(table, "target_n") {
        assert_eq!(f.set_real(&[vr_of(table, "target_n")], &[1e3]), OK);
    }
    f
}

/// pointing_mode at each point.
const MODES: [i32; 5] = [2, 0, 1, 0, 1];

fn read(f: &Fmu, vr: u32) -> f64 {
    let (s, y) = f.get_real(&[vr]);
    assert_eq!(s, OK, "{:?}", f.errors());
    y[0]
}

#[test]
fn initial_unknowns_depend_on_exactly_the_inputs_they_list() {
    let tables = tables();
    let mut pairs = 0;
    for (variant, table) in tables.iter().enumerate() {
        let id = VARIANTS[variant].model_identifier;
        let (unknowns, inputs) = initial_unknowns(&(VARIANTS[variant].model_description)());
        let mut problems = Vec::new();
        for (unknown, listed) in &unknowns {
            let uvr = vr_of(table, unknown);
            for input in &inputs {
                let ivr = vr_of(table, input);
                let moved = (0..MODES.len()).any(|k| {
                    let f = at_point(variant, k, table);
                    let before = read(&f, uvr);
                    if *input == "pointing_mode" {
                        // The only Integer input: the next mode.
                        assert_eq!(f.set_integer(&[ivr], &[(MODES[k] + 1) % 4]), OK);
                    } else {
                        let x = read(&f, ivr);
                        assert_eq!(f.set_real(&[ivr], &[x + 1e-3 + 0.1 * x.abs()]), OK);
                    }
                    // Beyond rounding: a quantity that is 0 in exact arithmetic (the steady
                    // bristles' dz/dt) may move by 1e-17 without depending on anything.
                    let after = read(&f, uvr);
                    (after - before).abs() > 1e-12 * (after.abs() + before.abs()) + 1e-15
                });
                if moved != listed.contains(input) {
                    problems.push(format!(
                        "{unknown} on {input}: {} but moving it {} the value",
                        if listed.contains(input) {
                            "listed"
                        } else {
                            "not listed"
                        },
                        if moved { "changes" } else { "does not change" }
                    ));
                }
                pairs += 1;
            }
        }
        assert!(problems.is_empty(), "{id}:\n  {}", problems.join("\n  "));
    }
    assert!(pairs > 200, "{pairs}");
    eprintln!("initial unknowns: {pairs} (unknown, input) pairs in Initialization Mode match their dependencies");
}
