//! The functions of Model Exchange: Event Mode, continuous time, states and their counts.

use super::*;
use crate::ffi::{slice, slice_mut};

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3EnterEventMode(instance: Fmi3Instance) -> Fmi3Status {
    call(
        instance,
        "fmi3EnterEventMode",
        Func::EnterEventMode,
        String::new,
        |inst| match inst.event_mode_only() {
            Ok(()) => inst.comp.model_exchange_mode(Func::EnterEventMode),
            Err(status) => status,
        },
    )
}

/// Model Exchange: the discrete update, one step of the event iteration (see
/// `Component::new_discrete_states`).
#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3UpdateDiscreteStates(
    instance: Fmi3Instance,
    discrete_states_need_update: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    nominals_changed: *mut Fmi3Boolean,
    values_changed: *mut Fmi3Boolean,
    next_event_time_defined: *mut Fmi3Boolean,
    next_event_time: *mut Fmi3Float64,
) -> Fmi3Status {
    let func = Func::NewDiscreteStates;
    call(
        instance,
        "fmi3UpdateDiscreteStates",
        func,
        String::new,
        |inst| {
            if let Err(status) = inst.event_mode_only() {
                return status;
            }
            // SAFETY: FMI: each points to one of the importer's variables.
            let outputs = unsafe {
                (
                    discrete_states_need_update.as_mut(),
                    terminate_simulation.as_mut(),
                    nominals_changed.as_mut(),
                    values_changed.as_mut(),
                    next_event_time_defined.as_mut(),
                    next_event_time.as_mut(),
                )
            };
            let (Some(a), Some(b), Some(c), Some(d), Some(e), Some(t)) = outputs else {
                return inst.null("an output argument");
            };
            match inst.comp.new_discrete_states() {
                Ok(event) => {
                    let next = event.next_event_time;
                    (*a, *b, *c, *d) = (event.needed.into(), 0, 0, 0);
                    (*e, *t) = (next.is_some().into(), next.unwrap_or(0.0));
                    Fmi2Status::OK
                }
                Err(status) => status,
            }
        },
    )
}

/// providesEvaluateDiscreteStates="false": the standard has the call ignored (fmi3OK) where it
/// is legal; the discrete states (the controller's) change only in Event Mode or fmi3DoStep.
#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3EvaluateDiscreteStates(instance: Fmi3Instance) -> Fmi3Status {
    call(
        instance,
        "fmi3EvaluateDiscreteStates",
        Func::NewDiscreteStates,
        String::new,
        |inst| inst.comp.evaluate_discrete_states(),
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3EnterContinuousTimeMode(instance: Fmi3Instance) -> Fmi3Status {
    let func = Func::EnterContinuousTimeMode;
    call(
        instance,
        "fmi3EnterContinuousTimeMode",
        func,
        String::new,
        |inst| match inst.model_exchange_only() {
            Ok(()) => inst.comp.model_exchange_mode(func),
            Err(status) => status,
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3CompletedIntegratorStep(
    instance: Fmi3Instance,
    _no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    enter_event_mode: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
) -> Fmi3Status {
    let func = Func::CompletedIntegratorStep;
    call(
        instance,
        "fmi3CompletedIntegratorStep",
        func,
        String::new,
        |inst| {
            if let Err(status) = inst.model_exchange_only() {
                return status;
            }
            // SAFETY: FMI: both point to the importer's fmi3Boolean variables.
            let (Some(enter), Some(terminate)) =
                (unsafe { (enter_event_mode.as_mut(), terminate_simulation.as_mut()) })
            else {
                return inst.null("enterEventMode or terminateSimulation");
            };
            match inst.comp.completed_integrator_step() {
                Ok(due) => {
                    (*enter, *terminate) = (due.into(), 0);
                    Fmi2Status::OK
                }
                Err(status) => status,
            }
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetTime(instance: Fmi3Instance, time: Fmi3Float64) -> Fmi3Status {
    let args = || format!("time={time}");
    call(
        instance,
        "fmi3SetTime",
        Func::SetTime,
        args,
        |inst| match inst.model_exchange_only() {
            Ok(()) => inst.comp.set_time(time),
            Err(status) => status,
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetContinuousStates(
    instance: Fmi3Instance,
    x: *const Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    let func = Func::SetContinuousStates;
    let args = || format!("nContinuousStates={nx}");
    call(instance, "fmi3SetContinuousStates", func, args, |inst| {
        if let Err(status) = inst.model_exchange_only() {
            return status;
        }
        // SAFETY: FMI: `x` holds `nx` values.
        match unsafe { slice(x, nx) } {
            Some(x) => inst.comp.set_continuous_states(x),
            None => inst.null("continuousStates"),
        }
    })
}

/// The boundary of the four functions that fill a vector of `n` reals.
fn vector(
    instance: Fmi3Instance,
    name: &'static str,
    func: Func,
    out: *mut Fmi3Float64,
    n: usize,
) -> Fmi3Status {
    call(
        instance,
        name,
        func,
        || format!("n={n}"),
        |inst| {
            if let Err(status) = inst.model_exchange_only() {
                return status;
            }
            // SAFETY: FMI: `out` has room for `n` values.
            match unsafe { slice_mut(out, n) } {
                Some(out) => inst.comp.get_vector(func, out),
                None => inst.null("the output array"),
            }
        },
    )
}

/// The four functions that fill a vector, one line each: C name => state-table entry.
macro_rules! vectors {
    ($($c:ident => $func:ident;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $c(instance: Fmi3Instance, out: *mut Fmi3Float64, n: usize) -> Fmi3Status {
            vector(instance, stringify!($c), Func::$func, out, n)
        }
    )*};
}

vectors! {
    fmi3GetContinuousStateDerivatives => GetDerivatives;
    fmi3GetEventIndicators => GetEventIndicators;
    fmi3GetContinuousStates => GetContinuousStates;
    fmi3GetNominalsOfContinuousStates => GetNominalsOfContinuousStates;
}

/// The two counts of Model Exchange, known from instantiation on.
fn count(instance: Fmi3Instance, name: &'static str, out: *mut usize, states: bool) -> Fmi3Status {
    call(
        instance,
        name,
        Func::GetNominalsOfContinuousStates,
        String::new,
        |inst| {
            if let Err(status) = inst.model_exchange_only() {
                return status;
            }
            // SAFETY: FMI: `out` points to the importer's size_t.
            match unsafe { out.as_mut() } {
                Some(out) => {
                    *out = if states {
                        inst.continuous_states
                    } else {
                        inst.event_indicators
                    };
                    Fmi2Status::OK
                }
                None => inst.null("the count"),
            }
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    count(instance, "fmi3GetNumberOfEventIndicators", n, false)
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    count(instance, "fmi3GetNumberOfContinuousStates", n, true)
}
