//! Invariants over every variant table, so the next variable cannot slip:
//! - every Integer code in [min, max] round-trips through fmi2SetInteger / fmi2GetInteger and
//!   changes what the FMU computes (no in-range code is silently ignored);
//! - a name shared by several FMUs has the same value reference, type and unit in each, and
//!   the same causality, or output in one and input in the other (a connection).

mod common;

use common::*;
use gimbal_fmu::variant::Causality;
use gimbal_fmu::variants::VARIANTS;
use std::collections::BTreeMap;

/// Every Real output after each of `steps` 5 ms steps with every Real input a sine (a_B_z
/// around g), so that rates, accelerations and their derivatives are all nonzero.
fn trace(variant: usize, table: &[Var], set: impl Fn(&Fmu), steps: usize) -> Vec<u64> {
    let f = Fmu::of(variant, "invariants");
    assert_eq!(f.setup(None), OK);
    set(&f);
    assert_eq!(f.enter(), OK);
    let inputs: Vec<&Var> = table
        .iter()
        .filter(|v| v.causality == Causality::Input && v.ty == Ty::Real)
        .collect();
    let outputs: Vec<u32> = table
        .iter()
        .filter(|v| v.causality == Causality::Output && v.ty == Ty::Real)
        .map(|v| v.vr)
        .collect();
    let mut out = Vec::new();
    for k in 0..steps {
        let t = k as f64 * 5e-3;
        for (j, v) in inputs.iter().enumerate() {
            let x = 0.05 * ((7.0 + 3.0 * j as f64) * t + j as f64).sin();
            let x = match v.name {
                "a_B_z" => 9.81 + 40.0 * x,
                // A positive bus, the nominal one.
                "u_bus" => 28.0 + x,
                _ => x,
            };
            assert_eq!(f.set_real(&[v.vr], &[x]), OK);
        }
        if k == 0 {
            assert_eq!(f.exit(), OK, "{:?}", f.errors());
        }
        assert_eq!(f.step(t, 5e-3), OK, "{:?}", f.errors());
        let (s, y) = f.get_real(&outputs);
        assert_eq!(s, OK);
        out.extend(y.iter().map(|x| x.to_bits()));
    }
    out
}

#[test]
fn every_integer_code_round_trips_and_changes_the_result() {
    let tables = tables();
    let mut checked = 0;
    for (variant, table) in tables.iter().enumerate() {
        let id = VARIANTS[variant].model_identifier;
        // The Integer parameters (at_stop is an output).
        for v in table
            .iter()
            .filter(|v| v.ty == Ty::Integer && v.causality == Causality::Parameter)
        {
            let (min, max) = (v.min.unwrap() as i32, v.max.unwrap() as i32);
            assert!(max > min, "{id}: {} has a range of one value", v.name);
            let mut traces: Vec<(i32, Vec<u64>)> = Vec::new();
            for code in min..=max {
                let f = Fmu::of(variant, "round trip");
                assert_eq!(
                    f.set_integer(&[v.vr], &[code]),
                    OK,
                    "{id}: {} = {code}",
                    v.name
                );
                let mut back = i32::MIN;
                assert_eq!(f.enter(), OK);
                assert_eq!(unsafe { fmi2GetInteger(f.c, &v.vr, 1, &mut back) }, OK);
                assert_eq!(back, code, "{id}: {} set to {code} reads {back}", v.name);
                // The feedforward on while another code is checked: the controller reads the
                // accelerometer (whose frame carrier_frame picks) only for the feedforward.
                let set = |f: &Fmu| {
                    if v.name != "ff_mode" && has(table, "ff_mode") {
                        assert_eq!(f.set_integer(&[vr_of(table, "ff_mode")], &[1]), OK);
                    }
                    assert_eq!(f.set_integer(&[v.vr], &[code]), OK)
                };
                let t = trace(variant, table, set, 40);
                if let Some((other, _)) = traces.iter().find(|(_, u)| *u == t) {
                    panic!(
                        "{id}: {} = {code} computes exactly what {} = {other} does: a code the FMU ignores",
                        v.name, v.name
                    );
                }
                traces.push((code, t));
                checked += 1;
            }
        }
    }
    assert!(checked >= 8, "{checked} integer codes checked");
}

#[test]
fn a_shared_name_means_the_same_variable_in_every_fmu() {
    let tables = tables();
    let mut seen: BTreeMap<&str, (&str, &Var, Option<&str>)> = BTreeMap::new();
    let mut shared = 0;
    let mut problems = Vec::new();
    for (variant, table) in tables.iter().enumerate() {
        let id = VARIANTS[variant].model_identifier;
        let units: BTreeMap<&str, Option<&str>> = (VARIANTS[variant].variables)()
            .into_iter()
            .map(|s| (s.name, s.unit))
            .collect();
        for v in table {
            let unit = units[v.name];
            let Some(&(first, w, w_unit)) = seen.get(v.name) else {
                seen.insert(v.name, (id, v, unit));
                continue;
            };
            shared += 1;
            let connection = matches!(
                (w.causality, v.causality),
                (Causality::Output, Causality::Input) | (Causality::Input, Causality::Output)
            );
            if w.vr != v.vr || w.ty != v.ty || w_unit != unit {
                problems.push(format!(
                    "'{}': {first} has vr {} {:?} {w_unit:?}, {id} has vr {} {:?} {unit:?}",
                    v.name, w.vr, w.ty, v.vr, v.ty
                ));
            }
            if w.causality != v.causality && !connection {
                problems.push(format!(
                    "'{}': {:?} in {first}, {:?} in {id}",
                    v.name, w.causality, v.causality
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(shared > 50, "{shared} shared names");
}
