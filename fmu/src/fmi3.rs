//! The FMI 3.0 ABI over the same instance as FMI 2.0: every function of `fmi3Functions.h`
//! (the instantiate functions are generated in the crate root by [`export_instantiate`]).
//! Each one checks its pointers, catches panics and forwards to the [`Component`] that
//! `fmi2*` drives, so both standards share one state machine, one validation and one set of
//! FMU-state blobs. What FMI 3.0 adds that this FMU has no use for (other scalar types,
//! clocks, Configuration Mode, Scheduled Execution, intermediate update, per-element
//! dependencies) is refused with a logged error.
//!
//! Co-Simulation is declared without Event Mode (`hasEventMode="false"`): the controller's
//! 200 Hz sampling stays inside `fmi3DoStep`, exactly as in FMI 2.0, instead of being exposed
//! as clocks (see the README, "FMI 2 or FMI 3").
//!
//! Messages the instance writes name FMI 2.0 functions; [`fmi3_text`] renames them to the
//! FMI 3.0 function the importer called before they reach its `fmi3LogMessageCallback`.
//! The exports carry their C names only with the cargo feature `fmi3`.
#![allow(non_snake_case)]
#![cfg_attr(not(feature = "fmi3"), allow(dead_code))]

use std::cell::Cell;
use std::ffi::{c_void, CStr, CString};
use std::panic::{self, AssertUnwindSafe};
use std::ptr;
use std::rc::Rc;

use crate::abi::{Fmi2Status, STATUS_KIND_LAST_SUCCESSFUL_TIME};
pub use crate::abi3::*;
use crate::component::Component;
use crate::fmi2::{c_str, panic_message, slice, slice_mut, state_ref, store_state, StateBox};
use crate::logging::{Category, Logger};
use crate::registry::VariantEntry;
use crate::snapshot::OwnerOf;
use crate::state_table::{Func, Kind};
use crate::xml3::TIME_VALUE_REFERENCE;

/// What an `fmi3Instance` points to.
pub struct Instance3 {
    comp: Box<dyn Component>,
    /// The FMI 3.0 function being called, shared with the logger's renaming.
    current: Rc<Cell<&'static str>>,
    kind: Kind,
    continuous_states: usize,
}

/// FMI 2.0 names in the instance's messages and their FMI 3.0 counterparts (the first
/// match wins, so longer names come first).
const RENAMED: &[(&str, &str)] = &[
    ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
    ("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
    ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
    ("fmi2GetFMUstate", "fmi3GetFMUState"),
    ("fmi2SetFMUstate", "fmi3SetFMUState"),
    ("fmi2LastSuccessfulTime", "lastSuccessfulTime"),
    ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
    ("fmi2GetReal", "fmi3GetFloat64"),
    ("fmi2SetReal", "fmi3SetFloat64"),
    ("fmi2GetInteger", "fmi3GetInt32"),
    ("fmi2SetInteger", "fmi3SetInt32"),
    ("fmi2", "fmi3"),
    ("a Real variable", "a Float64 variable"),
    ("not a Real", "not a Float64"),
    ("a Integer variable", "an Int32 variable"),
    ("not a Integer", "not an Int32"),
    ("state StepComplete", "state StepMode"),
    ("StepComplete,", "StepMode,"),
    ("StepFailed", "StepDiscarded"),
];

/// `message` as an FMI 3.0 importer should read it: a leading `fmi2Xxx:` becomes the function
/// it called (`current`), every other FMI 2.0 name its FMI 3.0 counterpart.
pub fn fmi3_text(current: &str, message: &str) -> String {
    let body = match message.split_once(": ") {
        Some((head, rest)) if head.starts_with("fmi2") && !head.contains(' ') => {
            format!("{current}: {rest}")
        }
        _ => message.to_owned(),
    };
    let mut out = String::with_capacity(body.len());
    let mut rest = body.as_str();
    'scan: while !rest.is_empty() {
        for (from, to) in RENAMED {
            if let Some(after) = rest.strip_prefix(from) {
                out.push_str(to);
                rest = after;
                continue 'scan;
            }
        }
        let mut chars = rest.chars();
        out.extend(chars.next());
        rest = chars.as_str();
    }
    out
}

/// The logger of an FMI 3.0 instance: the importer's callback (or none), messages renamed.
fn logger(
    log_message: Option<Fmi3LogMessageCallback>,
    env: Fmi3InstanceEnvironment,
    name: &str,
    logging_on: bool,
    current: &Rc<Cell<&'static str>>,
) -> Logger {
    let Some(callback) = log_message else {
        return Logger::new(None, ptr::null_mut(), name, logging_on);
    };
    let current = Rc::clone(current);
    let deliver = move |status: Fmi2Status, category: &CStr, message: &str| {
        let text = fmi3_text(current.get(), message).replace('\0', "\u{fffd}");
        let text = CString::new(text).expect("interior NULs were replaced");
        // SAFETY: the importer's fmi3LogMessageCallback, called as declared: both strings are
        // NUL-terminated and outlive the call, `env` is passed back as given.
        unsafe { callback(env, status, category.as_ptr(), text.as_ptr()) };
    };
    Logger::with_callback(Box::new(deliver), name, logging_on)
}

/// The common boundary of every function that takes an instance: `name` is the FMI 3.0
/// function, `func` the state-table entry it shares with FMI 2.0 (used if a panic escapes).
fn call(
    instance: Fmi3Instance,
    name: &'static str,
    func: Func,
    args: impl FnOnce() -> String,
    body: impl FnOnce(&mut Instance3) -> Fmi3Status,
) -> Fmi3Status {
    if instance.is_null() {
        return Fmi2Status::Error;
    }
    // SAFETY: a non-NULL fmi3Instance is what an fmi3Instantiate* function returned and has not
    // been freed (FMI 3.0: calls on one instance are not concurrent).
    let inst: &mut Instance3 = unsafe { &mut *instance.cast::<Instance3>() };
    inst.current.set(name);
    let result = panic::catch_unwind(AssertUnwindSafe(|| {
        inst.comp
            .logger()
            .log(Category::Calls, || format!("{name}({})", args()));
        body(inst)
    }));
    match result {
        Ok(status) => status,
        Err(payload) => panic::catch_unwind(AssertUnwindSafe(|| {
            inst.comp.panicked(func, panic_message(&*payload))
        }))
        .unwrap_or(Fmi2Status::Fatal),
    }
}

impl Instance3 {
    /// Log `message` as the error of the current function and return fmi3Error.
    fn refuse(&self, message: &str) -> Fmi3Status {
        let name = self.current.get();
        self.comp.logger().error(&format!("{name}: {message}"));
        Fmi2Status::Error
    }

    fn null(&self, what: &str) -> Fmi3Status {
        self.refuse(&format!("{what} is NULL"))
    }

    /// Model Exchange functions on a Co-Simulation instance.
    fn model_exchange_only(&self) -> Result<(), Fmi3Status> {
        match self.kind {
            Kind::ModelExchange => Ok(()),
            Kind::CoSimulation => Err(self.refuse(
                "a Model Exchange function: this instance was instantiated for Co-Simulation",
            )),
        }
    }

    /// Event Mode functions: Model Exchange only, the Co-Simulation interface has no Event Mode.
    fn event_mode_only(&self) -> Result<(), Fmi3Status> {
        match self.kind {
            Kind::ModelExchange => Ok(()),
            Kind::CoSimulation => Err(self.refuse(
                "this FMU's Co-Simulation interface has no Event Mode (hasEventMode=\"false\"): \
                 the controller samples inside fmi3DoStep",
            )),
        }
    }
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const std::ffi::c_char {
    c"3.0".as_ptr()
}

/// Exports `fmi3InstantiateCoSimulation` and `fmi3InstantiateModelExchange` from the crate
/// root, over the `INSTANTIABLE` list and `owner_of` that `fmi2::export_variants!` declared
/// there: both ABIs serve the same variants.
macro_rules! export_instantiate {
    () => {
        /// `fmi3InstantiateCoSimulation` over the exported variants.
        #[cfg_attr(feature = "fmi3", no_mangle)]
        #[allow(
            non_snake_case,
            clippy::not_unsafe_ptr_arg_deref,
            clippy::too_many_arguments
        )]
        pub extern "C" fn fmi3InstantiateCoSimulation(
            instance_name: $crate::fmi3::Fmi3String,
            instantiation_token: $crate::fmi3::Fmi3String,
            resource_path: $crate::fmi3::Fmi3String,
            visible: $crate::fmi3::Fmi3Boolean,
            logging_on: $crate::fmi3::Fmi3Boolean,
            event_mode_used: $crate::fmi3::Fmi3Boolean,
            early_return_allowed: $crate::fmi3::Fmi3Boolean,
            required_intermediate_variables: *const $crate::fmi3::Fmi3ValueReference,
            n_required_intermediate_variables: usize,
            instance_environment: $crate::fmi3::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi3::Fmi3LogMessageCallback>,
            _intermediate_update: $crate::fmi3::Fmi3IntermediateUpdateCallback,
        ) -> $crate::fmi3::Fmi3Instance {
            let _ = (
                visible,
                early_return_allowed,
                required_intermediate_variables,
            );
            let request = $crate::fmi3::Request {
                function: "fmi3InstantiateCoSimulation",
                kind: $crate::fmi3::RequestedKind::CoSimulation {
                    event_mode_used: event_mode_used != 0,
                    n_required_intermediate_variables,
                },
                instance_name,
                instantiation_token,
                resource_path,
                logging_on: logging_on != 0,
                instance_environment,
                log_message,
            };
            // SAFETY: the importer's arguments, as fmi3InstantiateCoSimulation received them.
            unsafe { $crate::fmi3::instantiate(INSTANTIABLE, owner_of, request) }
        }

        /// `fmi3InstantiateModelExchange` over the exported variants.
        #[cfg_attr(feature = "fmi3", no_mangle)]
        #[allow(non_snake_case, clippy::not_unsafe_ptr_arg_deref)]
        pub extern "C" fn fmi3InstantiateModelExchange(
            instance_name: $crate::fmi3::Fmi3String,
            instantiation_token: $crate::fmi3::Fmi3String,
            resource_path: $crate::fmi3::Fmi3String,
            visible: $crate::fmi3::Fmi3Boolean,
            logging_on: $crate::fmi3::Fmi3Boolean,
            instance_environment: $crate::fmi3::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi3::Fmi3LogMessageCallback>,
        ) -> $crate::fmi3::Fmi3Instance {
            let _ = visible;
            let request = $crate::fmi3::Request {
                function: "fmi3InstantiateModelExchange",
                kind: $crate::fmi3::RequestedKind::ModelExchange,
                instance_name,
                instantiation_token,
                resource_path,
                logging_on: logging_on != 0,
                instance_environment,
                log_message,
            };
            // SAFETY: the importer's arguments, as fmi3InstantiateModelExchange received them.
            unsafe { $crate::fmi3::instantiate(INSTANTIABLE, owner_of, request) }
        }
    };
}
pub(crate) use export_instantiate;

/// The interface an importer asks for.
pub enum RequestedKind {
    CoSimulation {
        event_mode_used: bool,
        n_required_intermediate_variables: usize,
    },
    ModelExchange,
}

/// The arguments of an fmi3Instantiate* call.
pub struct Request {
    pub function: &'static str,
    pub kind: RequestedKind,
    pub instance_name: Fmi3String,
    pub instantiation_token: Fmi3String,
    pub resource_path: Fmi3String,
    pub logging_on: bool,
    pub instance_environment: Fmi3InstanceEnvironment,
    pub log_message: Option<Fmi3LogMessageCallback>,
}

/// The body of the fmi3Instantiate* functions: the instance of the variant in `variants`
/// whose FMI 3.0 instantiation token is the requested one.
///
/// # Safety
/// The strings are NULL or NUL-terminated and valid during the call; the callback is NULL or
/// an `fmi3LogMessageCallback` valid for the instance's life.
pub unsafe fn instantiate(
    variants: &'static [VariantEntry],
    owner_of: OwnerOf,
    request: Request,
) -> Fmi3Instance {
    panic::catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: FMI 3.0: the strings are NULL or NUL-terminated and valid during the call.
        let (name, token, resources) = unsafe {
            (
                c_str(request.instance_name),
                c_str(request.instantiation_token),
                c_str(request.resource_path),
            )
        };
        let name = name
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty());
        let current = Rc::new(Cell::new(request.function));
        let log = |name: &str| {
            logger(
                request.log_message,
                request.instance_environment,
                name,
                request.logging_on,
                &current,
            )
        };
        let refuse = |message: String| {
            log(name.as_deref().unwrap_or("gimbal-fmu"))
                .error(&format!("{}: {message}", request.function));
            ptr::null_mut()
        };
        let token = token
            .map(|t| t.to_string_lossy().into_owned())
            .unwrap_or_default();
        let Some(entry) = variants
            .iter()
            .find(|e| (e.instantiation_token)() == token)
        else {
            let fmi2 = variants.iter().find(|e| (e.guid)() == token).map(|e| {
                format!(
                    " ('{token}' is the FMI 2.0 GUID of {}: use the FMI 3.0 FMU's modelDescription.xml)",
                    e.model_identifier
                )
            });
            let known: Vec<String> = variants
                .iter()
                .map(|e| format!("{} {}", e.model_identifier, (e.instantiation_token)()))
                .collect();
            return refuse(format!(
                "unknown instantiationToken '{token}'{}; this binary implements: {}. Use the modelDescription.xml shipped with this binary",
                fmi2.unwrap_or_default(),
                if known.is_empty() { "nothing".to_owned() } else { known.join(", ") }
            ));
        };
        let kind = match request.kind {
            RequestedKind::ModelExchange if !(entry.model_exchange)() => {
                return refuse(format!(
                    "{} is Co-Simulation only (it has no continuous states); use fmi3InstantiateCoSimulation",
                    entry.model_identifier
                ));
            }
            RequestedKind::ModelExchange => Kind::ModelExchange,
            RequestedKind::CoSimulation { event_mode_used: true, .. } => {
                return refuse(
                    "eventModeUsed = true, but this FMU declares hasEventMode=\"false\": the controller samples inside fmi3DoStep; instantiate with eventModeUsed = false".into(),
                );
            }
            RequestedKind::CoSimulation { n_required_intermediate_variables: n, .. } if n > 0 => {
                return refuse(format!(
                    "{n} required intermediate variables requested, but this FMU declares providesIntermediateUpdate=\"false\"; pass none"
                ));
            }
            RequestedKind::CoSimulation { .. } => Kind::CoSimulation,
        };
        let name = name.as_deref().unwrap_or(entry.model_identifier);
        let comp = (entry.instantiate)(log(name), kind, owner_of);
        comp.logger().log(Category::Events, || {
            format!(
                "{}: {} instance '{name}', resources {resources:?}",
                request.function, entry.model_identifier
            )
        });
        let instance = Instance3 {
            comp,
            current,
            kind,
            continuous_states: (entry.continuous_state_count)(),
        };
        Box::into_raw(Box::new(instance)).cast::<c_void>()
    }))
    .unwrap_or(ptr::null_mut())
}

/// Scheduled Execution is not offered (`ScheduledExecution` is not in the model description).
#[cfg_attr(feature = "fmi3", no_mangle)]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _clock_update: Fmi3ClockUpdateCallback,
    _lock_preemption: Fmi3PreemptionCallback,
    _unlock_preemption: Fmi3PreemptionCallback,
) -> Fmi3Instance {
    let _ = panic::catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: FMI 3.0: the name is NULL or a NUL-terminated string valid during the call.
        let name = unsafe { c_str(instance_name) }
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "gimbal-fmu".to_owned());
        let current = Rc::new(Cell::new("fmi3InstantiateScheduledExecution"));
        logger(log_message, instance_environment, &name, logging_on != 0, &current).error(
            "fmi3InstantiateScheduledExecution: this FMU offers Co-Simulation (and Model Exchange if it has continuous states), not Scheduled Execution",
        );
    }));
    ptr::null_mut()
}

/// Accepted in every state (and with NULL), so an importer can always clean up.
#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3FreeInstance(instance: Fmi3Instance) {
    if instance.is_null() {
        return;
    }
    // SAFETY: `instance` came from an fmi3Instantiate* function and is freed once, here.
    let inst = unsafe { Box::from_raw(instance.cast::<Instance3>()) };
    inst.current.set("fmi3FreeInstance");
    // A panic while logging or dropping must not unwind into the importer (the memory leaks).
    let _ = panic::catch_unwind(AssertUnwindSafe(move || {
        inst.comp.free_instance();
        drop(inst);
    }));
}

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

/// `nValues` equals `nValueReferences`: every variable is a scalar.
fn scalar_count(inst: &Instance3, nvr: usize, n_values: usize) -> Result<(), Fmi3Status> {
    if nvr == n_values {
        Ok(())
    } else {
        Err(inst.refuse(&format!(
            "nValues = {n_values}, but {nvr} value references are given: every variable of this FMU is a scalar"
        )))
    }
}

/// How a typed get/set treats the independent variable `time` (value reference 0).
#[derive(Clone, Copy, PartialEq)]
enum Time {
    /// fmi3GetFloat64: its value, as the standard allows ("the actual value can be inquired
    /// with fmi3Get{VariableType}").
    Read,
    /// Every set, and the gets of other types: refused.
    Refused,
}

/// The independent variable in a call that may not touch it: refused, with what to do instead.
fn refuse_time(inst: &Instance3, vr: &[u32]) -> Result<(), Fmi3Status> {
    if !vr.contains(&TIME_VALUE_REFERENCE) {
        return Ok(());
    }
    let what = if inst.current.get().starts_with("fmi3Set") {
        "it is set only by the importer's time arguments (fmi3EnterInitializationMode's startTime, fmi3SetTime, fmi3DoStep)"
    } else {
        "a Float64 variable: read it with fmi3GetFloat64"
    };
    Err(inst.refuse(&format!(
        "value reference {TIME_VALUE_REFERENCE} is the independent variable 'time', {what}"
    )))
}

/// fmi3GetFloat64: the variables of the table through the instance, `time` from its clock.
fn get_float64(comp: &mut dyn Component, vr: &[u32], out: &mut [f64]) -> Fmi3Status {
    if !vr.contains(&TIME_VALUE_REFERENCE) {
        return comp.get_real(vr, out);
    }
    let time = match comp.time() {
        Ok(time) => time,
        Err(status) => return status,
    };
    let others: Vec<u32> = vr
        .iter()
        .copied()
        .filter(|&r| r != TIME_VALUE_REFERENCE)
        .collect();
    let mut values = vec![0.0; others.len()];
    let status = comp.get_real(&others, &mut values);
    if status != Fmi2Status::OK {
        return status;
    }
    let mut values = values.into_iter();
    for (slot, &r) in out.iter_mut().zip(vr) {
        *slot = if r == TIME_VALUE_REFERENCE {
            time
        } else {
            values.next().expect("one value per other reference")
        };
    }
    Fmi2Status::OK
}

/// The boundary of the typed get/set functions this FMU has variables for.
#[allow(clippy::too_many_arguments)]
fn access<T, P: Copy>(
    instance: Fmi3Instance,
    name: &'static str,
    func: Func,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    value: P,
    n_values: usize,
    time: Time,
    to_slice: unsafe fn(P, usize) -> Option<T>,
    body: impl FnOnce(&mut dyn Component, &[u32], T) -> Fmi3Status,
) -> Fmi3Status {
    let args = || format!("nValueReferences={nvr}, nValues={n_values}");
    call(instance, name, func, args, |inst| {
        if let Err(status) = scalar_count(inst, nvr, n_values) {
            return status;
        }
        // SAFETY: FMI: `vr` and `value` point to `nvr` elements.
        match unsafe { (slice(vr, nvr), to_slice(value, nvr)) } {
            (Some(vr), Some(value)) => {
                if time == Time::Refused {
                    if let Err(status) = refuse_time(inst, vr) {
                        return status;
                    }
                }
                body(inst.comp.as_mut(), vr, value)
            }
            _ => inst.refuse(&format!(
                "valueReferences or values is NULL with nValueReferences = {nvr}"
            )),
        }
    })
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetFloat64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3GetFloat64";
    access(
        instance,
        name,
        Func::GetReal,
        vr,
        nvr,
        values,
        n_values,
        Time::Read,
        slice_mut,
        get_float64,
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetFloat64(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3SetFloat64";
    access(
        instance,
        name,
        Func::SetReal,
        vr,
        nvr,
        values,
        n_values,
        Time::Refused,
        slice,
        |comp, vr, v| comp.set_real(vr, v),
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetInt32(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Int32,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3GetInt32";
    access(
        instance,
        name,
        Func::GetInteger,
        vr,
        nvr,
        values,
        n_values,
        Time::Refused,
        slice_mut,
        |comp, vr, v| comp.get_integer(vr, v),
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetInt32(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Int32,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3SetInt32";
    access(
        instance,
        name,
        Func::SetInteger,
        vr,
        nvr,
        values,
        n_values,
        Time::Refused,
        slice,
        |comp, vr, v| comp.set_integer(vr, v),
    )
}

/// `fmi3Boolean` is one byte; the instance's booleans are FMI 2.0's ints.
#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetBoolean(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Boolean,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3GetBoolean";
    access(
        instance,
        name,
        Func::GetBoolean,
        vr,
        nvr,
        values,
        n_values,
        Time::Refused,
        slice_mut,
        |comp, vr, out| {
            let mut ints = vec![0; vr.len()];
            let status = comp.get_boolean(vr, &mut ints);
            if status == Fmi2Status::OK {
                for (o, i) in out.iter_mut().zip(ints) {
                    *o = u8::from(i != 0);
                }
            }
            status
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetBoolean(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Boolean,
    n_values: usize,
) -> Fmi3Status {
    let name = "fmi3SetBoolean";
    access(
        instance,
        name,
        Func::SetBoolean,
        vr,
        nvr,
        values,
        n_values,
        Time::Refused,
        slice,
        |comp, vr, v| {
            let ints: Vec<i32> = v.iter().map(|&b| i32::from(b != 0)).collect();
            comp.set_boolean(vr, &ints)
        },
    )
}

/// The get/set functions of the FMI 3.0 types this FMU has no variable of: the state is
/// checked as for any get/set (through the String path, which has no variables either), an
/// empty call succeeds, any value reference is refused.
fn no_variables_of(
    instance: Fmi3Instance,
    name: &'static str,
    get: bool,
    what: &str,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values_null: bool,
) -> Fmi3Status {
    let func = if get {
        Func::GetString
    } else {
        Func::SetString
    };
    call(
        instance,
        name,
        func,
        || format!("nValueReferences={nvr}"),
        |inst| {
            let status = inst.comp.string_access(func, &[]);
            if status != Fmi2Status::OK {
                return status;
            }
            // SAFETY: FMI: `vr` points to `nvr` value references.
            match unsafe { slice(vr, nvr) } {
                Some([]) => Fmi2Status::OK,
                Some(_) if values_null => inst.null("values"),
                Some(vrs) => inst.refuse(&format!(
                    "this FMU has no {what} (value reference {} requested): its variables are Float64, Int32 and Boolean",
                    vrs[0]
                )),
                None => inst.null("valueReferences"),
            }
        },
    )
}

/// The typed get/set functions of FMI 3.0 that this FMU has no variables for.
macro_rules! no_variables {
    ($($get:ident / $set:ident: $t:ty, $what:literal;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $get(
            instance: Fmi3Instance,
            vr: *const Fmi3ValueReference,
            nvr: usize,
            values: *mut $t,
            _n_values: usize,
        ) -> Fmi3Status {
            no_variables_of(instance, stringify!($get), true, $what, vr, nvr, values.is_null())
        }

        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $set(
            instance: Fmi3Instance,
            vr: *const Fmi3ValueReference,
            nvr: usize,
            values: *const $t,
            _n_values: usize,
        ) -> Fmi3Status {
            no_variables_of(instance, stringify!($set), false, $what, vr, nvr, values.is_null())
        }
    )*};
}

no_variables! {
    fmi3GetFloat32 / fmi3SetFloat32: f32, "Float32 variables";
    fmi3GetInt8 / fmi3SetInt8: i8, "Int8 variables";
    fmi3GetUInt8 / fmi3SetUInt8: u8, "UInt8 variables";
    fmi3GetInt16 / fmi3SetInt16: i16, "Int16 variables";
    fmi3GetUInt16 / fmi3SetUInt16: u16, "UInt16 variables";
    fmi3GetUInt32 / fmi3SetUInt32: u32, "UInt32 variables";
    fmi3GetInt64 / fmi3SetInt64: i64, "Int64 variables";
    fmi3GetUInt64 / fmi3SetUInt64: u64, "UInt64 variables";
    fmi3GetString / fmi3SetString: Fmi3String, "String variables";
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetBinary(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    value_sizes: *mut usize,
    values: *mut *const Fmi3Byte,
    _n_values: usize,
) -> Fmi3Status {
    let null = value_sizes.is_null() || values.is_null();
    no_variables_of(
        instance,
        "fmi3GetBinary",
        true,
        "Binary variables",
        vr,
        nvr,
        null,
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetBinary(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    value_sizes: *const usize,
    values: *const *const Fmi3Byte,
    _n_values: usize,
) -> Fmi3Status {
    let null = value_sizes.is_null() || values.is_null();
    no_variables_of(
        instance,
        "fmi3SetBinary",
        false,
        "Binary variables",
        vr,
        nvr,
        null,
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetClock(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Boolean,
) -> Fmi3Status {
    let null = values.is_null();
    no_variables_of(instance, "fmi3GetClock", true, "clocks", vr, nvr, null)
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetClock(
    instance: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Boolean,
) -> Fmi3Status {
    let null = values.is_null();
    no_variables_of(instance, "fmi3SetClock", false, "clocks", vr, nvr, null)
}

/// The functions for what this FMU does not have: refused with the reason, in every state.
macro_rules! refused {
    ($($c:ident($($arg:ident: $t:ty),*) => $why:literal;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $c(instance: Fmi3Instance, $($arg: $t),*) -> Fmi3Status {
            let _ = ($($arg,)*);
            call(instance, stringify!($c), Func::CancelStep, String::new, |inst| {
                inst.refuse(concat!("not supported by this FMU (", $why, ")"))
            })
        }
    )*};
}

refused! {
    fmi3GetNumberOfVariableDependencies(_vr: Fmi3ValueReference, _n: *mut usize)
        => "providesPerElementDependencies=\"false\": the dependencies are in modelDescription.xml's ModelStructure";
    fmi3GetVariableDependencies(
        _dependent: Fmi3ValueReference,
        _element_indices_of_dependent: *mut usize,
        _independents: *mut Fmi3ValueReference,
        _element_indices_of_independents: *mut usize,
        _dependency_kinds: *mut i32,
        _n: usize
    ) => "providesPerElementDependencies=\"false\": the dependencies are in modelDescription.xml's ModelStructure";
    fmi3EnterConfigurationMode() => "there are no structural parameters, hence no Configuration Mode";
    fmi3ExitConfigurationMode() => "there are no structural parameters, hence no Configuration Mode";
    fmi3GetIntervalDecimal(_vr: *const Fmi3ValueReference, _n: usize, _intervals: *mut f64, _qualifiers: *mut i32)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetIntervalFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *mut u64, _resolutions: *mut u64, _qualifiers: *mut i32)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetShiftDecimal(_vr: *const Fmi3ValueReference, _n: usize, _shifts: *mut f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetShiftFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *mut u64, _resolutions: *mut u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetIntervalDecimal(_vr: *const Fmi3ValueReference, _n: usize, _intervals: *const f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetIntervalFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *const u64, _resolutions: *const u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetShiftDecimal(_vr: *const Fmi3ValueReference, _n: usize, _shifts: *const f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetShiftFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *const u64, _resolutions: *const u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3EvaluateDiscreteStates() => "providesEvaluateDiscreteStates=\"false\": there are no discrete states";
    fmi3EnterStepMode() => "hasEventMode=\"false\": a Co-Simulation instance is in Step Mode from fmi3ExitInitializationMode on";
    fmi3GetOutputDerivatives(_vr: *const Fmi3ValueReference, _n: usize, _orders: *const i32, _values: *mut f64, _n_values: usize)
        => "maxOutputDerivativeOrder=\"0\"";
    fmi3ActivateModelPartition(_clock: Fmi3ValueReference, _activation_time: f64)
        => "there is no Scheduled Execution interface";
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetFMUState(instance: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status {
    call(
        instance,
        "fmi3GetFMUState",
        Func::GetFMUstate,
        String::new,
        |inst| {
            // SAFETY: FMI: `state` points to the importer's fmi3FMUState variable.
            let Some(slot) = (unsafe { state.as_mut() }) else {
                return inst.null("FMUState");
            };
            match inst.comp.get_state() {
                // SAFETY: FMI: `*slot` is NULL or a state previously returned for this instance.
                Ok(value) => unsafe { store_state(slot, value) },
                Err(status) => return status,
            }
            Fmi2Status::OK
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SetFMUState(instance: Fmi3Instance, state: Fmi3FMUState) -> Fmi3Status {
    call(
        instance,
        "fmi3SetFMUState",
        Func::SetFMUstate,
        String::new,
        |inst| {
            // SAFETY: FMI: `state` was returned by fmi3GetFMUState/fmi3DeserializeFMUState.
            match unsafe { state_ref(state) } {
                Some(state) => inst.comp.set_state(state),
                None => inst.null("FMUState"),
            }
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3FreeFMUState(instance: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status {
    call(
        instance,
        "fmi3FreeFMUState",
        Func::FreeFMUstate,
        String::new,
        |inst| {
            let status = inst.comp.free_state();
            // SAFETY: FMI: `state` is NULL or points to the importer's fmi3FMUState variable, which
            // is NULL or a state from this library; it is freed once and set to NULL.
            if let Some(slot) = unsafe { state.as_mut() } {
                if !slot.is_null() {
                    // SAFETY: a non-NULL state is a StateBox this library boxed.
                    drop(unsafe { Box::from_raw(slot.cast::<StateBox>()) });
                    *slot = ptr::null_mut();
                }
            }
            status
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SerializedFMUStateSize(
    instance: Fmi3Instance,
    state: Fmi3FMUState,
    size: *mut usize,
) -> Fmi3Status {
    let func = Func::SerializedFMUstateSize;
    call(
        instance,
        "fmi3SerializedFMUStateSize",
        func,
        String::new,
        |inst| {
            // SAFETY: FMI: `state` comes from this library, `size` points to a size_t.
            let (Some(state), Some(size)) = (unsafe { (state_ref(state), size.as_mut()) }) else {
                return inst.null("FMUState or size");
            };
            match inst.comp.serialize_state(func, state) {
                Ok(bytes) => {
                    *size = bytes.len();
                    Fmi2Status::OK
                }
                Err(status) => status,
            }
        },
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3SerializeFMUState(
    instance: Fmi3Instance,
    state: Fmi3FMUState,
    bytes: *mut Fmi3Byte,
    size: usize,
) -> Fmi3Status {
    let func = Func::SerializeFMUstate;
    let args = || format!("size={size}");
    call(instance, "fmi3SerializeFMUState", func, args, |inst| {
        // SAFETY: FMI: `state` comes from this library, `bytes` holds `size` bytes.
        let (Some(state), Some(out)) = (unsafe { (state_ref(state), slice_mut(bytes, size)) })
        else {
            return inst.null("FMUState or serializedState");
        };
        match inst.comp.serialize_state(func, state) {
            Ok(blob) if blob.len() <= out.len() => {
                out[..blob.len()].copy_from_slice(&blob);
                Fmi2Status::OK
            }
            Ok(blob) => inst.refuse(&format!(
                "size {size} is too small: the state needs {} bytes (fmi3SerializedFMUStateSize)",
                blob.len()
            )),
            Err(status) => status,
        }
    })
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3DeserializeFMUState(
    instance: Fmi3Instance,
    bytes: *const Fmi3Byte,
    size: usize,
    state: *mut Fmi3FMUState,
) -> Fmi3Status {
    let func = Func::DeSerializeFMUstate;
    let args = || format!("size={size}");
    call(instance, "fmi3DeserializeFMUState", func, args, |inst| {
        // SAFETY: FMI: `bytes` holds `size` bytes, `state` points to an fmi3FMUState variable.
        let (Some(blob), Some(slot)) = (unsafe { (slice(bytes, size), state.as_mut()) }) else {
            return inst.null("serializedState or FMUState");
        };
        match inst.comp.deserialize_state(blob) {
            // SAFETY: FMI: `*slot` is NULL or a state previously returned for this instance.
            Ok(value) => unsafe { store_state(slot, value) },
            Err(status) => return status,
        }
        Fmi2Status::OK
    })
}

/// The arrays of the two derivative functions, checked against their lengths.
struct DerivativeArrays<'a> {
    unknowns: &'a [u32],
    knowns: &'a [u32],
    seed: &'a [f64],
    sensitivity: &'a mut [f64],
}

#[allow(clippy::too_many_arguments)]
fn derivative_call(
    instance: Fmi3Instance,
    name: &'static str,
    adjoint: bool,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
    body: impl FnOnce(&mut dyn Component, DerivativeArrays<'_>) -> Fmi3Status,
) -> Fmi3Status {
    let args = || {
        format!("nUnknowns={n_unknowns}, nKnowns={n_knowns}, nSeed={n_seed}, nSensitivity={n_sensitivity}")
    };
    let func = Func::GetDirectionalDerivative;
    call(instance, name, func, args, |inst| {
        // Directional: the seed is over the knowns; adjoint: over the unknowns.
        let (want_seed, want_sensitivity) = if adjoint {
            (n_unknowns, n_knowns)
        } else {
            (n_knowns, n_unknowns)
        };
        if (n_seed, n_sensitivity) != (want_seed, want_sensitivity) {
            return inst.refuse(&format!(
                "nSeed = {n_seed} and nSensitivity = {n_sensitivity}, but the variables are scalars: {want_seed} and {want_sensitivity} expected"
            ));
        }
        if adjoint && inst.kind == Kind::CoSimulation {
            return inst.refuse(
                "not supported by this FMU (providesAdjointDerivatives=\"false\" for Co-Simulation)",
            );
        }
        // SAFETY: FMI: the arrays hold the numbers of elements given with them.
        let arrays = unsafe {
            (
                slice(unknowns, n_unknowns),
                slice(knowns, n_knowns),
                slice(seed, n_seed),
                slice_mut(sensitivity, n_sensitivity),
            )
        };
        match arrays {
            (Some(unknowns), Some(knowns), Some(seed), Some(sensitivity)) => {
                let arrays = DerivativeArrays {
                    unknowns,
                    knowns,
                    seed,
                    sensitivity,
                };
                body(inst.comp.as_mut(), arrays)
            }
            _ => inst.refuse("an array argument is NULL"),
        }
    })
}

/// `sensitivity = J seed`, J = d unknowns / d knowns: the plant's analytic Jacobian.
#[cfg_attr(feature = "fmi3", no_mangle)]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3GetDirectionalDerivative(
    instance: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    let name = "fmi3GetDirectionalDerivative";
    derivative_call(
        instance,
        name,
        false,
        unknowns,
        n_unknowns,
        knowns,
        n_knowns,
        seed,
        n_seed,
        sensitivity,
        n_sensitivity,
        |comp, a| comp.get_directional_derivative(a.unknowns, a.knowns, a.seed, a.sensitivity),
    )
}

/// `sensitivity = J^T seed`, from the same exact Jacobian: column j of J is the directional
/// derivative along known j, so each sensitivity is that column's dot product with the seed.
#[cfg_attr(feature = "fmi3", no_mangle)]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3GetAdjointDerivative(
    instance: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    let name = "fmi3GetAdjointDerivative";
    derivative_call(
        instance,
        name,
        true,
        unknowns,
        n_unknowns,
        knowns,
        n_knowns,
        seed,
        n_seed,
        sensitivity,
        n_sensitivity,
        |comp, a| {
            let mut column = vec![0.0; a.unknowns.len()];
            for (out, known) in a.sensitivity.iter_mut().zip(a.knowns) {
                let known = std::slice::from_ref(known);
                let status =
                    comp.get_directional_derivative(a.unknowns, known, &[1.0], &mut column);
                if status != Fmi2Status::OK {
                    return status;
                }
                *out = column.iter().zip(a.seed).map(|(j, s)| j * s).sum();
            }
            Fmi2Status::OK
        },
    )
}

/// Model Exchange: the event iteration ends at once (no discrete states, no time events).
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
            let status = inst.comp.model_exchange_mode(func);
            if status == Fmi2Status::OK {
                (*a, *b, *c, *d, *e, *t) = (0, 0, 0, 0, 0, 0.0);
            }
            status
        },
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
            let status = inst.comp.model_exchange_mode(func);
            if status == Fmi2Status::OK {
                (*enter, *terminate) = (0, 0);
            }
            status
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

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: Fmi3Instance,
    derivatives: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    let name = "fmi3GetContinuousStateDerivatives";
    vector(instance, name, Func::GetDerivatives, derivatives, nx)
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetEventIndicators(
    instance: Fmi3Instance,
    indicators: *mut Fmi3Float64,
    ni: usize,
) -> Fmi3Status {
    let name = "fmi3GetEventIndicators";
    vector(instance, name, Func::GetEventIndicators, indicators, ni)
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetContinuousStates(
    instance: Fmi3Instance,
    x: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    vector(
        instance,
        "fmi3GetContinuousStates",
        Func::GetContinuousStates,
        x,
        nx,
    )
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: Fmi3Instance,
    nominals: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    let name = "fmi3GetNominalsOfContinuousStates";
    vector(
        instance,
        name,
        Func::GetNominalsOfContinuousStates,
        nominals,
        nx,
    )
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
                    *out = if states { inst.continuous_states } else { 0 };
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

/// fmi3DoStep: the same step as fmi2DoStep. The FMU never returns early and raises no event;
/// after fmi3Discard it asks the importer to stop (`terminateSimulation`), since the instance
/// accepts no further step from its last successful time (restore an FMU state to retry).
#[cfg_attr(feature = "fmi3", no_mangle)]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: Fmi3Float64,
    communication_step_size: Fmi3Float64,
    no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut Fmi3Float64,
) -> Fmi3Status {
    let (t, h) = (current_communication_point, communication_step_size);
    let args = || {
        format!("currentCommunicationPoint={t}, communicationStepSize={h}, noSetFMUStatePriorToCurrentPoint={no_set_fmu_state_prior_to_current_point}")
    };
    call(instance, "fmi3DoStep", Func::DoStep, args, |inst| {
        // SAFETY: FMI: each points to one of the importer's variables.
        let outputs = unsafe {
            (
                event_handling_needed.as_mut(),
                terminate_simulation.as_mut(),
                early_return.as_mut(),
                last_successful_time.as_mut(),
            )
        };
        let (Some(event), Some(terminate), Some(early), Some(last)) = outputs else {
            return inst.null(
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime",
            );
        };
        let status = inst.comp.do_step(t, h);
        if matches!(status, Fmi2Status::OK | Fmi2Status::Discard) {
            match inst.comp.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME) {
                Ok(time) => *last = time,
                Err(status) => return status,
            }
            (*event, *early) = (0, 0);
            *terminate = u8::from(status == Fmi2Status::Discard);
        }
        status
    })
}

#[cfg(test)]
mod tests {
    use super::fmi3_text;

    #[test]
    fn instance_messages_name_the_fmi3_functions() {
        let panic = "fmi2DoStep: internal error (panic: x); only fmi2Reset, fmi2SetFMUstate and fmi2FreeInstance help";
        assert_eq!(
            fmi3_text("fmi3DoStep", panic),
            "fmi3DoStep: internal error (panic: x); only fmi3Reset, fmi3SetFMUState and fmi3FreeInstance help"
        );
        // The leading name is the function called, whichever FMI 2.0 path served it.
        assert_eq!(
            fmi3_text("fmi3GetUInt8", "fmi2GetString: not allowed in state Instantiated (allowed in: InitializationMode, StepComplete, StepFailed)"),
            "fmi3GetUInt8: not allowed in state Instantiated (allowed in: InitializationMode, StepMode, StepDiscarded)"
        );
        assert_eq!(
            fmi3_text(
                "fmi3GetInt32",
                "fmi2GetInteger: value reference 3 is 'x', a Real variable, not a Integer"
            ),
            "fmi3GetInt32: value reference 3 is 'x', a Float64 variable, not an Int32"
        );
        assert_eq!(
            fmi3_text(
                "fmi3SerializeFMUState",
                "x (fmi2SerializedFMUstateSize), fmi2LastSuccessfulTime"
            ),
            "x (fmi3SerializedFMUStateSize), lastSuccessfulTime"
        );
        assert_eq!(fmi3_text("fmi3Reset", "reset: 100% ok"), "reset: 100% ok");
    }
}
