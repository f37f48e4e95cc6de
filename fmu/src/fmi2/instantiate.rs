//! `fmi2Instantiate`'s body (the exported function itself is generated with the variant list,
//! see `crate::export`) and `fmi2FreeInstance`.

use std::ffi::c_void;
use std::ptr;

use super::*;
use crate::ffi::{c_str, name, quietly};
use crate::logging::Logger;
use crate::registry::VariantEntry;
use crate::snapshot::OwnerOf;
use crate::state_table::Kind;

/// The body of `fmi2Instantiate` (see `crate::export`): the instance of the variant in
/// `variants` whose GUID is `fmu_guid`.
///
/// # Safety
/// The pointers are what FMI 2.0 allows an importer to pass to `fmi2Instantiate`: NULL, or
/// NUL-terminated strings and a callbacks struct valid during the call.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate(
    variants: &'static [VariantEntry],
    owner_of: OwnerOf,
    instance_name: Fmi2String,
    fmu_type: Fmi2Type,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    std::panic::catch_unwind(|| {
        // SAFETY: FMI 2.0: `functions` is NULL or the importer's callbacks (copied here), the
        // strings are NULL or NUL-terminated and valid during the call.
        let (callbacks, name, guid, resources) =
            unsafe { (functions.as_ref(), name(instance_name), c_str(fmu_guid), c_str(fmu_resource_location)) };
        let (logger, env) = callbacks.map_or((None, ptr::null_mut()), |f| (f.logger, f.component_environment));
        let log = |name: &str| Logger::new(logger, env, name, logging_on != 0);
        let refuse = |message: String| {
            log(name.as_deref().unwrap_or("gimbal-fmu")).error(&format!("fmi2Instantiate: {message}"));
            ptr::null_mut()
        };
        if fmu_type != FMI2_CO_SIMULATION && fmu_type != FMI2_MODEL_EXCHANGE {
            return refuse(format!("fmuType {fmu_type} requested; FMI 2.0 knows fmi2ModelExchange (0) and fmi2CoSimulation (1)"));
        }
        let guid = guid.map(|g| g.to_string_lossy().into_owned()).unwrap_or_default();
        let Some(entry) = crate::registry::find(variants, &guid) else {
            let known: Vec<String> = variants.iter().map(|e| format!("{} {}", e.model_identifier, (e.guid)())).collect();
            return refuse(format!(
                "unknown GUID '{guid}'; this binary implements: {}. Use the modelDescription.xml shipped with this binary",
                if known.is_empty() { "nothing".to_owned() } else { known.join(", ") }
            ));
        };
        let kind = if fmu_type == FMI2_MODEL_EXCHANGE {
            if !(entry.model_exchange)() {
                return refuse(format!(
                    "fmuType fmi2ModelExchange (0) requested; {} supports only fmi2CoSimulation (1)",
                    entry.model_identifier
                ));
            }
            Kind::ModelExchange
        } else {
            Kind::CoSimulation
        };
        let name = name.as_deref().unwrap_or(entry.model_identifier);
        let comp = (entry.instantiate)(log(name), kind, owner_of);
        comp.logger().log(Category::Events, || {
            format!("fmi2Instantiate: {} instance '{name}', resources {resources:?}", entry.model_identifier)
        });
        Box::into_raw(Box::new(comp)).cast::<c_void>()
    })
    .unwrap_or(ptr::null_mut())
}

/// Accepted in every state (and with NULL), so an importer can always clean up.
#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` came from fmi2Instantiate and is freed exactly once, here.
    let comp = unsafe { Box::from_raw(c.cast::<Box<dyn Component>>()) };
    // A panic while logging or dropping must not unwind into the importer; the memory is then leaked.
    quietly(move || {
        comp.free_instance();
        drop(comp);
    });
}
