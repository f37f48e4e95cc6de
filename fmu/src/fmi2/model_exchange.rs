//! The ten functions only Model Exchange has.

use super::*;
use crate::ffi::{slice, slice_mut};

// ---- The ten functions only Model Exchange has.

/// `fmi2EventInfo`.
#[repr(C)]
pub struct Fmi2EventInfo {
    pub new_discrete_states_needed: Fmi2Boolean,
    pub terminate_simulation: Fmi2Boolean,
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    pub values_of_continuous_states_changed: Fmi2Boolean,
    pub next_event_time_defined: Fmi2Boolean,
    pub next_event_time: Fmi2Real,
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status {
    let func = Func::EnterEventMode;
    call(c, func, String::new, |comp| comp.model_exchange_mode(func))
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2NewDiscreteStates(
    c: Fmi2Component,
    event_info: *mut Fmi2EventInfo,
) -> Fmi2Status {
    let func = Func::NewDiscreteStates;
    call(c, func, String::new, |comp| {
        // SAFETY: FMI: `event_info` points to the importer's fmi2EventInfo.
        let Some(info) = (unsafe { event_info.as_mut() }) else {
            return null_argument(comp, func, "fmi2EventInfo");
        };
        match comp.new_discrete_states() {
            Ok(event) => {
                *info = Fmi2EventInfo {
                    new_discrete_states_needed: event.needed.into(),
                    terminate_simulation: 0,
                    nominals_of_continuous_states_changed: 0,
                    values_of_continuous_states_changed: 0,
                    next_event_time_defined: event.next_event_time.is_some().into(),
                    next_event_time: event.next_event_time.unwrap_or(0.0),
                };
                Fmi2Status::OK
            }
            Err(status) => status,
        }
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status {
    let func = Func::EnterContinuousTimeMode;
    call(c, func, String::new, |comp| comp.model_exchange_mode(func))
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2CompletedIntegratorStep(
    c: Fmi2Component,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
    enter_event_mode: *mut Fmi2Boolean,
    terminate_simulation: *mut Fmi2Boolean,
) -> Fmi2Status {
    let func = Func::CompletedIntegratorStep;
    call(c, func, String::new, |comp| {
        // SAFETY: FMI: both point to the importer's fmi2Boolean variables.
        let (Some(enter), Some(terminate)) = (unsafe { enter_event_mode.as_mut() }, unsafe {
            terminate_simulation.as_mut()
        }) else {
            return null_argument(comp, func, "enterEventMode or terminateSimulation");
        };
        match comp.completed_integrator_step() {
            Ok(due) => {
                *enter = due.into();
                *terminate = 0;
                Fmi2Status::OK
            }
            Err(status) => status,
        }
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetTime(c: Fmi2Component, time: Fmi2Real) -> Fmi2Status {
    call(
        c,
        Func::SetTime,
        || format!("time={time}"),
        |comp| comp.set_time(time),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetContinuousStates(
    c: Fmi2Component,
    x: *const Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    let func = Func::SetContinuousStates;
    call(
        c,
        func,
        || format!("nx={nx}"),
        |comp| {
            // SAFETY: FMI: `x` holds `nx` values.
            match unsafe { slice(x, nx) } {
                Some(x) => comp.set_continuous_states(x),
                None => null_argument(comp, func, "x"),
            }
        },
    )
}

/// The boundary of the four functions that fill a vector of `n` reals.
fn vector(c: Fmi2Component, func: Func, out: *mut Fmi2Real, n: usize) -> Fmi2Status {
    call(
        c,
        func,
        || format!("n={n}"),
        |comp| {
            // SAFETY: FMI: `out` has room for `n` values.
            match unsafe { slice_mut(out, n) } {
                Some(out) => comp.get_vector(func, out),
                None => null_argument(comp, func, "the output array"),
            }
        },
    )
}

/// The four functions that fill a vector, one line each: C name => state-table entry.
macro_rules! vectors {
    ($($c:ident => $func:ident;)*) => {$(
        #[cfg_attr(feature = "fmi2", no_mangle)]
        pub extern "C" fn $c(c: Fmi2Component, out: *mut Fmi2Real, n: usize) -> Fmi2Status {
            vector(c, Func::$func, out, n)
        }
    )*};
}

vectors! {
    fmi2GetDerivatives => GetDerivatives;
    fmi2GetEventIndicators => GetEventIndicators;
    fmi2GetContinuousStates => GetContinuousStates;
    fmi2GetNominalsOfContinuousStates => GetNominalsOfContinuousStates;
}
