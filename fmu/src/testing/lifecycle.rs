//! The state machine, setters, stepping, discards and status queries, on the Lag variant.

use super::fixtures::*;
use crate::component::{CoSimulation, Lifecycle, Values};
use crate::fmi2::*;
use crate::state_table::{Func, State};

#[test]
fn a_co_simulation_instance_refuses_every_model_exchange_function() {
    use State::*;
    for state in [
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ] {
        for &func in Func::MODEL_EXCHANGE {
            let (mut i, records) = in_state(state);
            invoke(&mut i, func);
            let message = last_error(&records);
            assert!(
                message.starts_with(&func.name())
                    && message.contains("a Model Exchange function, not available"),
                "{func:?} in {state:?}: {message}"
            );
            assert_eq!(
                i.state(),
                state,
                "{func:?} refused in {state:?} changed the state"
            );
        }
    }
}

#[test]
fn state_table_is_enforced_for_every_function_in_every_state() {
    use State::*;
    let unsupported = [
        Func::GetDirectionalDerivative,
        Func::SetRealInputDerivatives,
        Func::GetRealOutputDerivatives,
        Func::CancelStep,
    ];
    for state in [
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ] {
        for &func in Func::ALL {
            if unsupported.contains(&func) {
                continue;
            }
            let (mut i, records) = in_state(state);
            invoke(&mut i, func);
            let refused = last_error(&records);
            let refused = refused.contains("not allowed in state");
            assert_eq!(
                refused,
                !func.allowed_in().contains(&state),
                "{func:?} in {state:?}: {:?}",
                records.borrow()
            );
            if refused {
                assert_eq!(
                    i.state(),
                    state,
                    "{func:?} refused in {state:?} changed the state"
                );
                let message = last_error(&records);
                assert!(
                    message.starts_with(&func.name()) && message.contains(&format!("{state:?}")),
                    "{message}"
                );
            }
        }
    }
    // Spot checks against the FMI 2.0 table.
    assert!(Func::SetReal.allowed_in().contains(&Instantiated));
    assert!(!Func::SetReal.allowed_in().contains(&StepFailed));
    assert!(Func::GetReal.allowed_in().contains(&Error));
    assert!(!Func::DoStep.allowed_in().contains(&InitializationMode));
    assert!(Func::Reset.allowed_in().contains(&Terminated));
}

#[test]
fn bad_sets_change_nothing_and_say_why() {
    let (mut i, records) = lag();
    let before = i.model().clone();
    let cases: [(Fmi2Status, &str); 6] = [
        (
            i.set_real(&[TAU], &[f64::NAN]),
            "value NaN for 'tau' is not finite",
        ),
        (
            i.set_real(&[TAU], &[0.0]),
            "value 0 for 'tau' is outside [1e-6, 1000000]",
        ),
        (i.set_real(&[99], &[1.0]), "unknown value reference 99"),
        (
            i.set_real(&[GAIN], &[1.0]),
            "value reference 20 is 'gain', a Integer variable, not a Real",
        ),
        (
            i.set_integer(&[GAIN], &[4]),
            "value 4 for 'gain' is outside [0, 3]",
        ),
        (
            i.set_real(&[Y], &[1.0]),
            "'y' is an output and cannot be set",
        ),
    ];
    for (status, message) in cases {
        assert_eq!(status, Fmi2Status::Error);
        assert!(
            records.borrow().iter().any(|r| r.2.contains(message)),
            "missing {message:?} in {:?}",
            records.borrow()
        );
    }
    // One bad element in a multi-value set: nothing is applied.
    assert_eq!(
        i.set_real(&[U, TAU, Y0], &[5.0, -1.0, 7.0]),
        Fmi2Status::Error
    );
    assert_eq!(*i.model(), before);
    assert_eq!(i.set_real(&[U, TAU], &[5.0, 2.0]), Fmi2Status::OK);
    assert_eq!((i.model().u, i.model().tau), (5.0, 2.0));
    assert!(
        records.borrow().iter().all(|r| r.2.starts_with("fmi2Set")),
        "{:?}",
        records.borrow()
    );
}

#[test]
fn setters_work_before_and_after_setup_and_fixed_parameters_freeze_at_init() {
    let (mut i, records) = lag();
    assert_eq!(i.set_real(&[TAU], &[2.0]), Fmi2Status::OK);
    assert_eq!(i.setup_experiment(Some(1e-6), 0.0, None), Fmi2Status::OK);
    assert_eq!(i.set_real(&[TAU, U], &[3.0, 1.0]), Fmi2Status::OK);
    i.enter_initialization_mode();
    assert_eq!(i.set_real(&[TAU], &[4.0]), Fmi2Status::OK);
    let mut y_ff = [0.0];
    assert_eq!(i.get_real(&[Y_FF], &mut y_ff), Fmi2Status::OK);
    assert_eq!(y_ff, [1.0], "outputs are up to date in initialization mode");
    i.exit_initialization_mode();
    assert_eq!(i.set_real(&[TAU], &[5.0]), Fmi2Status::Error);
    assert!(last_error(&records).contains("'tau' is a fixed parameter"));
    assert_eq!(i.model().tau, 4.0);
    assert_eq!(
        i.set_integer(&[GAIN], &[2]),
        Fmi2Status::OK,
        "tunable between steps"
    );
    assert_eq!(i.set_real(&[U], &[3.0]), Fmi2Status::OK);
    let refreshes = i.model().refreshes;
    i.get_real(&[Y_FF], &mut y_ff);
    i.get_real(&[Y_FF], &mut y_ff);
    assert_eq!(y_ff, [6.0]);
    assert_eq!(i.model().refreshes, refreshes + 1, "refreshed lazily, once");
}

#[test]
fn tunable_set_failing_check_tunable_rolls_back_all_values() {
    let (mut i, records) = initialized();
    assert_eq!(i.set_boolean(&[ENABLED], &[0]), Fmi2Status::OK);
    let before = i.model().clone();
    assert_eq!(i.set_integer(&[GAIN], &[3]), Fmi2Status::Error);
    assert!(last_error(&records).contains("'gain' = 3 needs 'enabled'"));
    assert_eq!(*i.model(), before);
    let mut b = [7];
    assert_eq!(i.get_boolean(&[ENABLED], &mut b), Fmi2Status::OK);
    assert_eq!(b, [0]);
}

#[test]
fn do_step_tolerates_noise_and_rejects_gaps_and_the_stop_time() {
    let (mut i, records) = initialized();
    let h = 0.1;
    let mut t = 0.0;
    for n in 0..9 {
        // The importer's time drifts by a few ulps from t0 + n h.
        assert_eq!(
            i.do_step(t, h),
            Fmi2Status::OK,
            "{n}: {:?}",
            records.borrow()
        );
        t += h;
    }
    assert_eq!(i.do_step(0.9 + 1e-12, 0.05), Fmi2Status::OK);
    assert_eq!(i.do_step(1.1, 0.05), Fmi2Status::Error, "a gap");
    assert!(last_error(&records).contains("is not the FMU's time"));
    assert_eq!(i.do_step(0.95, 0.0), Fmi2Status::Error);
    assert_eq!(
        i.do_step(0.95, 0.2),
        Fmi2Status::Error,
        "passes stop time 1"
    );
    assert!(last_error(&records).contains("passes the stop time 1"));
    assert_eq!(
        i.do_step(0.95, 0.05 + 1e-12),
        Fmi2Status::OK,
        "final partial step within tolerance"
    );
    assert_eq!(
        i.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME),
        Ok(0.95 + (0.05 + 1e-12)),
        "the importer's end point"
    );
    assert_eq!(i.model().steps, 11);
    assert_eq!(i.state(), State::StepComplete);
    assert_eq!(i.boolean_status(STATUS_KIND_TERMINATED), Ok(false));
}

#[test]
fn discard_reports_last_successful_time_and_terminated() {
    let (mut i, records) = initialized();
    i.do_step(0.0, 0.25);
    i.set_real(&[U], &[5e3]);
    assert_eq!(i.do_step(0.25, 0.25), Fmi2Status::Discard);
    assert!(records
        .borrow()
        .iter()
        .any(|r| r.0 == Fmi2Status::Discard && r.1 == "logStatusDiscard"));
    assert_eq!(i.state(), State::StepFailed);
    assert_eq!(i.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME), Ok(0.25));
    assert_eq!(i.boolean_status(STATUS_KIND_TERMINATED), Ok(true));
    assert_eq!(
        i.no_status(Func::GetStatus, STATUS_KIND_DO_STEP),
        Fmi2Status::Discard
    );
    assert_eq!(i.terminate(), Fmi2Status::OK);
}

#[test]
fn exit_initialization_failure_is_an_error_state() {
    let (mut i, records) = lag();
    i.set_real(&[Y0], &[200.0]);
    i.enter_initialization_mode();
    assert_eq!(i.exit_initialization_mode(), Fmi2Status::Error);
    assert!(last_error(&records).contains("'y0' = 200 must be <= 100"));
    assert_eq!(i.state(), State::Error);
    assert_eq!(i.reset(), Fmi2Status::OK);
    assert_eq!(i.state(), State::Instantiated);
}

#[test]
fn strings_and_status_kinds() {
    let (mut i, records) = initialized();
    assert_eq!(i.string_access(Func::GetString, &[]), Fmi2Status::OK);
    assert_eq!(i.string_access(Func::SetString, &[U]), Fmi2Status::Error);
    assert!(last_error(&records).contains("'u', a Real variable, not a String"));
    assert_eq!(
        i.real_status(STATUS_KIND_TERMINATED),
        Err(Fmi2Status::Error)
    );
}

// ---- through the C ABI (NULL logger: nothing may dereference it) ----
