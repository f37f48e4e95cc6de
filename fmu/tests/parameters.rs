//! Parameter validation through the C API, for every variant: each parameter declares its
//! range; a value outside it (non-positive inertia, resistance, inductance, sample period,
//! negative friction coefficients, non-finite gains) is an fmi2Error with a log line naming the
//! variable and the allowed range, and changes nothing; T_s < T_c is refused at
//! ExitInitializationMode. Whatever was refused, the instance then runs without a NaN.

mod common;

use common::*;
use gimbal_fmu::variant::{Causality, Variability};
use gimbal_fmu::xml::fmt_real;

#[test]
fn every_parameter_declares_a_finite_range() {
    for (t, (id, _)) in tables().iter().zip(guids()) {
        for v in t
            .iter()
            .filter(|v| v.causality == Causality::Parameter && v.ty != Ty::Boolean)
        {
            let (Some(min), Some(max)) = (v.min, v.max) else {
                panic!("{id}.{}: no min/max", v.name)
            };
            assert!(
                min.is_finite() && max.is_finite() && min < max,
                "{id}.{}: [{min}, {max}]",
                v.name
            );
        }
    }
}

/// The range text of the layer's messages, e.g. "[1e-9, 1000000]".
fn range(v: &Var) -> String {
    format!(
        "[{}, {}]",
        fmt_real(v.min.unwrap()),
        fmt_real(v.max.unwrap())
    )
}

/// Reals to try per parameter name: each must be refused.
fn bad_values(name: &str) -> &'static [f64] {
    let base = name.trim_start_matches("az_").trim_start_matches("el_");
    match base {
        "J" | "R" | "L" | "T_sample" | "k_t" | "omega_s" | "sigma_0" | "v_d" | "u_max" | "T_c"
        | "T_s" => &[0.0, -1.0, -1e-300],
        "sigma_1" | "sigma_2" | "k_e" | "K_p" | "K_i" | "m_E" | "m_A" | "ff_tau_e" => {
            &[-1.0, -1e-300]
        }
        _ => &[],
    }
}

fn assert_no_nan(f: &Fmu, when: &str) {
    let t = &tables()[f.table];
    let vrs: Vec<u32> = t
        .iter()
        .filter(|v| v.ty == Ty::Real)
        .map(|v| v.vr)
        .collect();
    let (s, x) = f.get_real(&vrs);
    assert_eq!(s, OK, "{when}");
    for (v, x) in vrs.iter().zip(x) {
        assert!(!x.is_nan(), "{when}: vr {v} is NaN");
    }
}

/// Run 40 steps of 5 ms from initialization; every output finite.
fn run_clean(f: &Fmu, when: &str) {
    assert_eq!(f.exit(), OK, "{when}: {:?}", f.errors());
    for k in 0..40 {
        assert_eq!(
            f.step(k as f64 * 5e-3, 5e-3),
            OK,
            "{when}: {:?}",
            f.errors()
        );
    }
    assert_no_nan(f, when);
}

#[test]
fn out_of_range_and_non_finite_values_are_logged_errors_naming_variable_and_range() {
    let tables = tables();
    let mut checked = 0;
    for (variant, t) in tables.iter().enumerate() {
        let f = Fmu::of(variant, "params");
        assert_eq!(f.setup(None), OK);
        assert_eq!(f.enter(), OK);
        for v in t
            .iter()
            .filter(|v| v.causality == Causality::Parameter && v.ty == Ty::Real)
        {
            let mut values: Vec<f64> = bad_values(v.name).to_vec();
            values.extend([
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                v.max.unwrap() * 2.0 + 1.0,
            ]);
            for x in values {
                let before = f.snapshot();
                let n = f.sink.len();
                assert_eq!(f.set_real(&[v.vr], &[x]), ERROR, "{}: {x} accepted", v.name);
                let log = f.sink.since(n);
                let text = log
                    .iter()
                    .map(|r| r.message.as_str())
                    .collect::<Vec<_>>()
                    .join(" | ");
                assert!(
                    log.iter()
                        .all(|r| r.status == ERROR && r.category == "logStatusError"),
                    "{text}"
                );
                assert!(
                    text.contains(&format!("'{}'", v.name)),
                    "{}: {text}",
                    v.name
                );
                if x.is_finite() {
                    assert!(
                        text.contains(&range(v)),
                        "{} = {x}: no range {} in: {text}",
                        v.name,
                        range(v)
                    );
                } else {
                    assert!(text.contains("not finite"), "{text}");
                }
                assert_eq!(
                    f.snapshot(),
                    before,
                    "{}: a refused value changed the instance",
                    v.name
                );
                checked += 1;
            }
        }
        assert_no_nan(&f, "initialization mode after refusals");
        run_clean(&f, "after refusals");
        // Tunable parameters between steps: the same checks, still nothing changes.
        for v in t.iter().filter(|v| {
            v.causality == Causality::Parameter
                && v.variability == Variability::Tunable
                && v.ty == Ty::Real
        }) {
            for x in [f64::NAN, f64::INFINITY, v.max.unwrap() * 2.0 + 1.0] {
                let before = f.snapshot();
                assert_eq!(
                    f.set_real(&[v.vr], &[x]),
                    ERROR,
                    "{} = {x} between steps",
                    v.name
                );
                assert_eq!(f.snapshot(), before);
            }
        }
        assert_eq!(f.step(0.2, 5e-3), OK);
        assert_no_nan(&f, "stepping after refused tunable sets");
    }
    assert!(checked > 150, "{checked}");
}

#[test]
fn non_positive_physical_parameters_are_refused_by_name() {
    // The physical parameters that must be positive, by name (the generic test above covers
    // every parameter).
    const PLANT: &str = "GimbalPlant";
    const CONTROLLER: &str = "GimbalController";
    const CLOSED_LOOP: &str = "GimbalClosedLoop";
    let cases: &[(&str, &str, f64)] = &[
        (PLANT, "el_J", 0.0),
        (PLANT, "az_J", -0.08),
        (PLANT, "el_R", 0.0),
        (CLOSED_LOOP, "az_R", -16.5),
        (PLANT, "el_L", 0.0),
        (CLOSED_LOOP, "el_L", -1e-3),
        (CONTROLLER, "T_sample", 0.0),
        (CLOSED_LOOP, "T_sample", -0.005),
        (PLANT, "el_T_c", -0.03),
        (PLANT, "el_T_s", -0.1),
        (CLOSED_LOOP, "az_sigma_0", -1.0),
        (CLOSED_LOOP, "el_sigma_1", -1.0),
        (PLANT, "az_sigma_2", -0.1),
        (CONTROLLER, "el_K_p", f64::NAN),
        (CLOSED_LOOP, "az_K_i", f64::INFINITY),
        (CONTROLLER, "u_max", 0.0),
    ];
    let tables = tables();
    for &(id, name, x) in cases {
        let f = Fmu::new(id, "named");
        assert_eq!(f.setup(None), OK);
        let v = tables[variant(id)].iter().find(|v| v.name == name).unwrap();
        assert_eq!(f.set_real(&[v.vr], &[x]), ERROR, "{name} = {x}");
        let msg = &f.errors()[0].message;
        assert!(msg.contains(name), "{msg}");
        assert!(
            if x.is_finite() {
                msg.contains(&range(v))
            } else {
                msg.contains("not finite")
            },
            "{msg}"
        );
        assert_eq!(f.enter(), OK);
        run_clean(&f, name);
    }
}

#[test]
fn stribeck_below_coulomb_is_refused_at_exit_initialization_naming_both() {
    let tables = tables();
    for variant in variants_with("el_T_s") {
        for axis in ["az", "el"] {
            let t = &tables[variant];
            let f = Fmu::of(variant, "cross");
            assert_eq!(f.setup(None), OK);
            assert_eq!(f.enter(), OK);
            let (tc, ts) = (
                vr_of(t, &format!("{axis}_T_c")),
                vr_of(t, &format!("{axis}_T_s")),
            );
            assert_eq!(f.set_real(&[tc, ts], &[0.05, 0.04]), OK);
            assert_no_nan(&f, "initialization mode with T_s < T_c");
            assert_eq!(f.exit(), ERROR);
            let msg = f.errors().last().unwrap().message.clone();
            assert!(
                msg.contains(&format!("{axis}_T_s"))
                    && msg.contains(&format!("{axis}_T_c"))
                    && msg.contains(">="),
                "{msg}"
            );
            // Error state: no stepping, but reset and a legal set start over cleanly.
            assert_eq!(f.step(0.0, 5e-3), ERROR);
            assert_eq!(unsafe { fmi2Reset(f.c) }, OK);
            assert_eq!(f.setup(None), OK);
            assert_eq!(f.enter(), OK);
            assert_eq!(f.set_real(&[tc, ts], &[0.04, 0.04]), OK);
            run_clean(&f, "T_s = T_c");
        }
    }
}

#[test]
fn a_refused_integer_or_boolean_changes_nothing() {
    let tables = tables();
    for variant in variants_with("ff_mode") {
        let f = Fmu::of(variant, "ints");
        assert_eq!(f.setup(None), OK);
        let ff = vr_of(&tables[variant], "ff_mode");
        let row = tables[variant].iter().find(|v| v.vr == ff).unwrap();
        let (min, max) = (row.min.unwrap() as i32, row.max.unwrap() as i32);
        for x in [min - 1, max + 1, i32::MIN, i32::MAX] {
            let before = f.snapshot();
            assert_eq!(f.set_integer(&[ff], &[x]), ERROR);
            assert!(f.errors().last().unwrap().message.contains("ff_mode"));
            assert_eq!(f.snapshot(), before);
        }
        assert_eq!(f.enter(), OK);
        run_clean(&f, "after refused ff_mode");
    }
}
