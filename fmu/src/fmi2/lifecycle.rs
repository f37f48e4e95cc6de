//! Debug logging, the experiment, initialization, termination and reset.

use std::ffi::CStr;

use super::*;
use crate::ffi::{c_str, slice};

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    let func = Func::SetDebugLogging;
    call(
        c,
        func,
        || format!("loggingOn={logging_on}, nCategories={n_categories}"),
        |comp| {
            // SAFETY: FMI: `categories` holds `n_categories` strings.
            let Some(pointers) = (unsafe { slice(categories, n_categories) }) else {
                return null_argument(comp, func, "categories");
            };
            // SAFETY: each entry is NULL or a NUL-terminated string.
            let names: Option<Vec<&CStr>> = pointers.iter().map(|&p| unsafe { c_str(p) }).collect();
            match names {
                Some(names) => comp.set_debug_logging(logging_on != 0, &names),
                None => null_argument(comp, func, "a category name"),
            }
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Fmi2Status {
    let args = || {
        format!("toleranceDefined={tolerance_defined}, tolerance={tolerance}, startTime={start_time}, stopTimeDefined={stop_time_defined}, stopTime={stop_time}")
    };
    call(c, Func::SetupExperiment, args, |comp| {
        comp.setup_experiment(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        )
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::EnterInitializationMode, String::new, |comp| {
        comp.enter_initialization_mode()
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::ExitInitializationMode, String::new, |comp| {
        comp.exit_initialization_mode()
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::Terminate, String::new, |comp| comp.terminate())
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::Reset, String::new, |comp| comp.reset())
}
