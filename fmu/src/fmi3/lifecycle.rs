//! Debug logging, initialization (with FMI 2.0's experiment folded in), termination and reset.

use std::ffi::CStr;

use super::*;
use crate::ffi::{c_str, slice};

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n_categories: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    let args = || format!("loggingOn={logging_on}, nCategories={n_categories}");
    call(
        instance,
        "fmi3SetDebugLogging",
        Func::SetDebugLogging,
        args,
        |inst| {
            // SAFETY: FMI: `categories` holds `n_categories` strings.
            let Some(pointers) = (unsafe { slice(categories, n_categories) }) else {
                return inst.null("categories");
            };
            // SAFETY: each entry is NULL or a NUL-terminated string.
            let names: Option<Vec<&CStr>> = pointers.iter().map(|&p| unsafe { c_str(p) }).collect();
            match names {
                Some(names) => inst.comp.set_debug_logging(logging_on != 0, &names),
                None => inst.null("a category name"),
            }
        },
    )
}

/// FMI 3.0 folds fmi2SetupExperiment into this call: the experiment is checked and set
/// first, so a refused one leaves the instance in Instantiated.
#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    tolerance_defined: Fmi3Boolean,
    tolerance: Fmi3Float64,
    start_time: Fmi3Float64,
    stop_time_defined: Fmi3Boolean,
    stop_time: Fmi3Float64,
) -> Fmi3Status {
    let args = || {
        format!("toleranceDefined={tolerance_defined}, tolerance={tolerance}, startTime={start_time}, stopTimeDefined={stop_time_defined}, stopTime={stop_time}")
    };
    call(
        instance,
        "fmi3EnterInitializationMode",
        Func::EnterInitializationMode,
        args,
        |inst| {
            let status = inst.comp.setup_experiment(
                (tolerance_defined != 0).then_some(tolerance),
                start_time,
                (stop_time_defined != 0).then_some(stop_time),
            );
            if status != Fmi2Status::OK {
                return status;
            }
            inst.comp.enter_initialization_mode()
        },
    )
}

/// The functions without arguments that forward to one method of the instance.
macro_rules! forward {
    ($($c:ident => $func:ident, |$comp:ident| $body:expr;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $c(instance: Fmi3Instance) -> Fmi3Status {
            call(instance, stringify!($c), Func::$func, String::new, |inst| {
                let $comp = &mut inst.comp;
                $body
            })
        }
    )*};
}

forward! {
    fmi3ExitInitializationMode => ExitInitializationMode, |comp| comp.exit_initialization_mode();
    fmi3Terminate => Terminate, |comp| comp.terminate();
    fmi3Reset => Reset, |comp| comp.reset();
}
