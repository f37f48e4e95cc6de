//! Shared by the layer's unit tests: a Lag instance in each state, and one call of each function.

use super::*;
use crate::component::{CoSimulation, Component, FmuState, Lifecycle, ModelExchange, Values};
use crate::fmi2::*;
use crate::instance::Instance;
use crate::logging::{Logger, Records};
use crate::state_table::{Func, Kind, State};

pub(super) const U: u32 = 1;
pub(super) const Y: u32 = 2;
pub(super) const Y_FF: u32 = 3;
pub(super) const TAU: u32 = 10;
pub(super) const Y0: u32 = 11;
pub(super) const GAIN: u32 = 20;
pub(super) const ENABLED: u32 = 30;

pub(super) fn lag() -> (Instance<Lag>, Records) {
    let (log, records) = Logger::capture("lag", true);
    (
        Instance::new(log, Kind::CoSimulation, crate::owner_of),
        records,
    )
}

pub(super) fn last_error(records: &Records) -> String {
    records
        .borrow()
        .iter()
        .rev()
        .find(|r| r.0 == Fmi2Status::Error)
        .map(|r| r.2.clone())
        .unwrap_or_default()
}

pub(super) fn initialized() -> (Instance<Lag>, Records) {
    let (mut i, r) = lag();
    assert_eq!(i.setup_experiment(None, 0.0, Some(1.0)), Fmi2Status::OK);
    assert_eq!(i.enter_initialization_mode(), Fmi2Status::OK);
    assert_eq!(i.exit_initialization_mode(), Fmi2Status::OK);
    (i, r)
}

pub(super) fn in_state(state: State) -> (Instance<Lag>, Records) {
    let (mut i, r) = match state {
        State::Instantiated => lag(),
        State::InitializationMode => {
            let (mut i, r) = lag();
            i.enter_initialization_mode();
            (i, r)
        }
        _ => initialized(),
    };
    match state {
        State::StepFailed => {
            i.set_real(&[U], &[2e3]);
            assert_eq!(i.do_step(0.0, 0.1), Fmi2Status::Discard);
        }
        State::Error => {
            i.set_real(&[U], &[-2e3]);
            assert_eq!(i.do_step(0.0, 0.1), Fmi2Status::Error);
        }
        State::Terminated => assert_eq!(i.terminate(), Fmi2Status::OK),
        _ => {}
    }
    assert_eq!(i.state(), state);
    r.borrow_mut().clear();
    (i, r)
}

/// Call `func` on `i` with harmless arguments.
pub(super) fn invoke(i: &mut Instance<Lag>, func: Func) {
    let (mut other, _) = initialized();
    let state = other.get_state().unwrap();
    let blob = other
        .serialize_state(Func::SerializeFMUstate, state.as_ref())
        .unwrap();
    let _ = match func {
        Func::SetDebugLogging => i.set_debug_logging(true, &[]),
        Func::SetupExperiment => i.setup_experiment(None, 0.0, None),
        Func::EnterInitializationMode => i.enter_initialization_mode(),
        Func::ExitInitializationMode => i.exit_initialization_mode(),
        Func::Terminate => i.terminate(),
        Func::Reset => i.reset(),
        Func::GetReal => i.get_real(&[], &mut []),
        Func::GetInteger => i.get_integer(&[], &mut []),
        Func::GetBoolean => i.get_boolean(&[], &mut []),
        Func::GetString | Func::SetString => i.string_access(func, &[]),
        Func::SetReal => i.set_real(&[], &[]),
        Func::SetInteger => i.set_integer(&[], &[]),
        Func::SetBoolean => i.set_boolean(&[], &[]),
        Func::GetFMUstate => i.get_state().map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::SetFMUstate => i.set_state(state.as_ref()),
        Func::FreeFMUstate => i.free_state(),
        Func::SerializedFMUstateSize | Func::SerializeFMUstate => i
            .serialize_state(func, state.as_ref())
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::DeSerializeFMUstate => i
            .deserialize_state(&blob)
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::DoStep => i.do_step(0.0, 0.1),
        Func::GetStatus => i.no_status(func, STATUS_KIND_DO_STEP),
        Func::GetIntegerStatus => i.no_status(func, 0),
        Func::GetStringStatus => i.no_status(func, STATUS_KIND_PENDING),
        Func::GetRealStatus => i
            .real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME)
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::GetBooleanStatus => i
            .boolean_status(STATUS_KIND_TERMINATED)
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::GetDirectionalDerivative
        | Func::SetRealInputDerivatives
        | Func::GetRealOutputDerivatives
        | Func::CancelStep => i.unsupported(func, "test"),
        Func::EnterEventMode | Func::EnterContinuousTimeMode => i.model_exchange_mode(func),
        Func::NewDiscreteStates => i
            .new_discrete_states()
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::CompletedIntegratorStep => i
            .completed_integrator_step()
            .map_or_else(|s| s, |_| Fmi2Status::OK),
        Func::SetTime => i.set_time(0.0),
        Func::SetContinuousStates => i.set_continuous_states(&[]),
        Func::GetDerivatives
        | Func::GetEventIndicators
        | Func::GetContinuousStates
        | Func::GetNominalsOfContinuousStates => i.get_vector(func, &mut []),
    };
}
