//! The body of the fmi3Instantiate* functions (the exported functions themselves are generated
//! with the variant list, see `crate::export`), Scheduled Execution's refusal and
//! `fmi3FreeInstance`.

use std::ffi::c_void;
use std::ptr;

use super::messages::logger;
use super::*;
use crate::ffi::{c_str, name, quietly};
use crate::registry::VariantEntry;
use crate::snapshot::OwnerOf;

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
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: FMI 3.0: the strings are NULL or NUL-terminated and valid during the call.
        let (name, token, resources) = unsafe {
            (
                name(request.instance_name),
                c_str(request.instantiation_token),
                c_str(request.resource_path),
            )
        };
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
            event_indicators: (entry.event_indicator_count)(),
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
    quietly(|| {
        // SAFETY: FMI 3.0: the name is NULL or a NUL-terminated string valid during the call.
        let name = unsafe { c_str(instance_name) }
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "gimbal-fmu".to_owned());
        let current = Rc::new(Cell::new("fmi3InstantiateScheduledExecution"));
        logger(log_message, instance_environment, &name, logging_on != 0, &current).error(
            "fmi3InstantiateScheduledExecution: this FMU offers Co-Simulation (and Model Exchange if it has continuous states), not Scheduled Execution",
        );
    });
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
    quietly(move || {
        inst.comp.free_instance();
        drop(inst);
    });
}
