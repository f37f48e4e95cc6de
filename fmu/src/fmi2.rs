//! The FMI 2.0 ABI over the instance: the 44 exported FMI 2.0 functions, the 34 of
//! Co-Simulation and the 10 that only Model Exchange has (`fmi2Instantiate` is generated in
//! the crate root by [`export_variants`], which hands the layer its variants). One
//! library serves every variant, so it exports the union; a Co-Simulation-only variant refuses
//! fmuType fmi2ModelExchange at instantiation, and its instances refuse the ME functions.
//!
//! Every function is a thin boundary: check the instance pointer, turn raw pointers into
//! slices (NULL with length 0 is fine), catch panics, and forward to a safe method of
//! [`Component`]. This module holds the `unsafe` boundary helpers that `crate::fmi3` shares.
//!
//! The functions carry their C names only with the cargo feature `fmi2` (default): the FMI 3.0
//! build (`--no-default-features --features fmi3`) exports no fmi2* symbol.
#![allow(non_snake_case)]
#![cfg_attr(not(feature = "fmi2"), allow(dead_code))]

use std::any::Any;
use std::ffi::{c_char, c_void, CStr};
use std::panic::{self, AssertUnwindSafe};
use std::ptr;

pub use crate::abi::*;
use crate::component::Component;
use crate::logging::{Category, Logger};
use crate::registry::VariantEntry;
use crate::snapshot::OwnerOf;
use crate::state_table::{Func, Kind};

pub(crate) type StateBox = Box<dyn Any>;

pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown payload")
}

/// The common boundary of every function that takes an instance.
fn call(
    c: Fmi2Component,
    func: Func,
    args: impl FnOnce() -> String,
    body: impl FnOnce(&mut dyn Component) -> Fmi2Status,
) -> Fmi2Status {
    if c.is_null() {
        return Fmi2Status::Error;
    }
    // SAFETY: a non-NULL fmi2Component is what fmi2Instantiate returned and has not been freed
    // (FMI 2.0: calls on one instance are not concurrent).
    let comp: &mut Box<dyn Component> = unsafe { &mut *c.cast::<Box<dyn Component>>() };
    let result = panic::catch_unwind(AssertUnwindSafe(|| {
        comp.logger()
            .log(Category::Calls, || format!("{}({})", func.name(), args()));
        body(comp.as_mut())
    }));
    match result {
        Ok(status) => status,
        Err(payload) => panic::catch_unwind(AssertUnwindSafe(|| {
            comp.panicked(func, panic_message(&*payload))
        }))
        .unwrap_or(Fmi2Status::Fatal),
    }
}

/// `n` elements at `p`; `None` for NULL with `n > 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` initialized elements valid for `'a`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    match n {
        0 => Some(&[]),
        // SAFETY: guaranteed by the caller.
        _ => (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts(p, n) }),
    }
}

/// # Safety
/// A non-NULL `p` points to `n` writable elements valid for `'a`, aliased by nothing else.
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    match n {
        0 => Some(&mut []),
        // SAFETY: guaranteed by the caller.
        _ => (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts_mut(p, n) }),
    }
}

/// # Safety
/// A non-NULL `p` is a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    // SAFETY: guaranteed by the caller.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) })
}

fn null_argument(comp: &dyn Component, func: Func, what: &str) -> Fmi2Status {
    comp.fail(func, &format!("{what} is NULL"))
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// Exports `fmi2Instantiate` for a list of variants, from the crate root: the layer itself
/// names no variant. `exported` is the public `VARIANTS` list (what `build-fmu` packages);
/// `test_only` variants are instantiable in the crate's unit tests as well.
macro_rules! export_variants {
    (exported: [$($v:ty),* $(,)?] test_only: [$($t:ty),* $(,)?]) => {
        /// Every variant this library exports, each found by its GUID at `fmi2Instantiate`.
        pub const VARIANTS: &[$crate::registry::VariantEntry] = &[$($crate::registry::entry::<$v>()),*];

        /// What `fmi2Instantiate` accepts.
        #[cfg(not(test))]
        const INSTANTIABLE: &[$crate::registry::VariantEntry] = VARIANTS;
        /// What `fmi2Instantiate` accepts: in unit tests the test variants too.
        #[cfg(test)]
        const INSTANTIABLE: &[$crate::registry::VariantEntry] =
            &[$($crate::registry::entry::<$v>(),)* $($crate::registry::entry::<$t>(),)*];

        fn owner_of(guid: &str) -> Option<&'static str> {
            $crate::registry::owner_of(INSTANTIABLE, guid)
        }

        /// `fmi2Instantiate` over [`VARIANTS`]. Like every exported function it takes what
        /// FMI 2.0 allows an importer to pass and checks each pointer before use.
        #[cfg_attr(feature = "fmi2", no_mangle)]
        #[allow(non_snake_case, clippy::not_unsafe_ptr_arg_deref)]
        pub extern "C" fn fmi2Instantiate(
            instance_name: $crate::fmi2::Fmi2String,
            fmu_type: $crate::fmi2::Fmi2Type,
            fmu_guid: $crate::fmi2::Fmi2String,
            fmu_resource_location: $crate::fmi2::Fmi2String,
            functions: *const $crate::fmi2::Fmi2CallbackFunctions,
            visible: $crate::fmi2::Fmi2Boolean,
            logging_on: $crate::fmi2::Fmi2Boolean,
        ) -> $crate::fmi2::Fmi2Component {
            // SAFETY: the importer's arguments, as fmi2Instantiate received them.
            unsafe { $crate::fmi2::instantiate(
                INSTANTIABLE,
                owner_of,
                instance_name,
                fmu_type,
                fmu_guid,
                fmu_resource_location,
                functions,
                visible,
                logging_on,
            ) }
        }
    };
}
pub(crate) use export_variants;

/// The body of `fmi2Instantiate` (see [`export_variants`]): the instance of the variant in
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
    panic::catch_unwind(|| {
        // SAFETY: FMI 2.0: `functions` is NULL or the importer's callbacks (copied here), the
        // strings are NULL or NUL-terminated and valid during the call.
        let (callbacks, name, guid, resources) =
            unsafe { (functions.as_ref(), c_str(instance_name), c_str(fmu_guid), c_str(fmu_resource_location)) };
        let (logger, env) = callbacks.map_or((None, ptr::null_mut()), |f| (f.logger, f.component_environment));
        let name = name.map(|n| n.to_string_lossy().into_owned()).filter(|n| !n.is_empty());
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
    let _ = panic::catch_unwind(AssertUnwindSafe(move || {
        comp.free_instance();
        drop(comp);
    }));
}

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

/// The boundary of the six get/set functions: `vr` and `value` each hold `nvr` elements.
fn access<T, P: Copy>(
    c: Fmi2Component,
    func: Func,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: P,
    to_slice: unsafe fn(P, usize) -> Option<T>,
    body: impl FnOnce(&mut dyn Component, &[u32], T) -> Fmi2Status,
) -> Fmi2Status {
    call(
        c,
        func,
        || format!("nvr={nvr}"),
        |comp| {
            // SAFETY: FMI: `vr` and `value` point to `nvr` elements.
            match unsafe { (slice(vr, nvr), to_slice(value, nvr)) } {
                (Some(vr), Some(value)) => body(comp, vr, value),
                _ => comp.fail(func, &format!("vr or value is NULL with nvr = {nvr}")),
            }
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    access(
        c,
        Func::GetReal,
        vr,
        nvr,
        value,
        slice_mut,
        |comp, vr, value| comp.get_real(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    access(
        c,
        Func::GetInteger,
        vr,
        nvr,
        value,
        slice_mut,
        |comp, vr, value| comp.get_integer(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    access(
        c,
        Func::GetBoolean,
        vr,
        nvr,
        value,
        slice_mut,
        |comp, vr, value| comp.get_boolean(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    access(
        c,
        Func::GetString,
        vr,
        nvr,
        value,
        slice_mut,
        |comp, vr, _| comp.string_access(Func::GetString, vr),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    access(
        c,
        Func::SetReal,
        vr,
        nvr,
        value,
        slice,
        |comp, vr, value| comp.set_real(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    access(
        c,
        Func::SetInteger,
        vr,
        nvr,
        value,
        slice,
        |comp, vr, value| comp.set_integer(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    access(
        c,
        Func::SetBoolean,
        vr,
        nvr,
        value,
        slice,
        |comp, vr, value| comp.set_boolean(vr, value),
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    access(c, Func::SetString, vr, nvr, value, slice, |comp, vr, _| {
        comp.string_access(Func::SetString, vr)
    })
}

/// Store `state` in the importer's `fmi2FMUstate` slot, reusing the box it already holds.
///
/// # Safety
/// `*slot` is NULL or an fmi2FMUstate from this library that has not been freed.
pub(crate) unsafe fn store_state(slot: &mut Fmi2FMUstate, state: StateBox) {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(state)).cast::<c_void>();
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { *slot.cast::<StateBox>() = state };
    }
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FMUstate) -> Fmi2Status {
    let func = Func::GetFMUstate;
    call(c, func, String::new, |comp| {
        // SAFETY: FMI: `state` points to the importer's fmi2FMUstate variable.
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return null_argument(comp, func, "FMUstate");
        };
        match comp.get_state() {
            // SAFETY: FMI: `*slot` is NULL or a state previously returned for this instance.
            Ok(value) => unsafe { store_state(slot, value) },
            Err(status) => return status,
        }
        Fmi2Status::OK
    })
}

/// # Safety
/// A non-NULL `state` is an fmi2FMUstate from this library that has not been freed.
pub(crate) unsafe fn state_ref<'a>(state: Fmi2FMUstate) -> Option<&'a dyn Any> {
    // SAFETY: guaranteed by the caller.
    unsafe { state.cast::<StateBox>().as_ref() }.map(|b| b.as_ref())
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FMUstate) -> Fmi2Status {
    let func = Func::SetFMUstate;
    call(c, func, String::new, |comp| {
        // SAFETY: FMI: `state` was returned by fmi2GetFMUstate/fmi2DeSerializeFMUstate.
        match unsafe { state_ref(state) } {
            Some(state) => comp.set_state(state),
            None => null_argument(comp, func, "FMUstate"),
        }
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FMUstate) -> Fmi2Status {
    call(c, Func::FreeFMUstate, String::new, |comp| {
        let status = comp.free_state();
        // SAFETY: FMI: `state` is NULL or points to the importer's fmi2FMUstate variable, which
        // is NULL or a state from this library; it is freed once and set to NULL.
        if let Some(slot) = unsafe { state.as_mut() } {
            if !slot.is_null() {
                // SAFETY: a non-NULL state is a StateBox this library boxed.
                drop(unsafe { Box::from_raw(slot.cast::<StateBox>()) });
                *slot = ptr::null_mut();
            }
        }
        status
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FMUstate,
    size: *mut usize,
) -> Fmi2Status {
    let func = Func::SerializedFMUstateSize;
    call(c, func, String::new, |comp| {
        // SAFETY: FMI: `state` comes from this library, `size` points to a size_t.
        let (Some(state), Some(size)) = (unsafe { (state_ref(state), size.as_mut()) }) else {
            return null_argument(comp, func, "FMUstate or size");
        };
        match comp.serialize_state(func, state) {
            Ok(bytes) => {
                *size = bytes.len();
                Fmi2Status::OK
            }
            Err(status) => status,
        }
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FMUstate,
    bytes: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    let func = Func::SerializeFMUstate;
    call(
        c,
        func,
        || format!("size={size}"),
        |comp| {
            // SAFETY: FMI: `state` comes from this library, `bytes` holds `size` bytes.
            let (Some(state), Some(out)) =
                (unsafe { (state_ref(state), slice_mut(bytes.cast::<u8>(), size)) })
            else {
                return null_argument(comp, func, "FMUstate or serializedState");
            };
            match comp.serialize_state(func, state) {
            Ok(blob) if blob.len() <= out.len() => {
                out[..blob.len()].copy_from_slice(&blob);
                Fmi2Status::OK
            }
            Ok(blob) => comp.fail(func, &format!("size {size} is too small: the state needs {} bytes (fmi2SerializedFMUstateSize)", blob.len())),
            Err(status) => status,
        }
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FMUstate,
) -> Fmi2Status {
    let func = Func::DeSerializeFMUstate;
    call(
        c,
        func,
        || format!("size={size}"),
        |comp| {
            // SAFETY: FMI: `bytes` holds `size` bytes, `state` points to an fmi2FMUstate variable.
            let (Some(blob), Some(slot)) =
                (unsafe { (slice(bytes.cast::<u8>(), size), state.as_mut()) })
            else {
                return null_argument(comp, func, "serializedState or FMUstate");
            };
            match comp.deserialize_state(blob) {
                // SAFETY: FMI: `*slot` is NULL or a state previously returned for this instance.
                Ok(value) => unsafe { store_state(slot, value) },
                Err(status) => return status,
            }
            Fmi2Status::OK
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    v_unknown_ref: *const Fmi2ValueReference,
    n_unknown: usize,
    v_known_ref: *const Fmi2ValueReference,
    n_known: usize,
    dv_known: *const Fmi2Real,
    dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    let func = Func::GetDirectionalDerivative;
    let args = || format!("nUnknown={n_unknown}, nKnown={n_known}");
    call(c, func, args, |comp| {
        // SAFETY: FMI: the arrays hold n_unknown, n_known, n_known and n_unknown elements.
        let arrays = unsafe {
            (
                slice(v_unknown_ref, n_unknown),
                slice(v_known_ref, n_known),
                slice(dv_known, n_known),
                slice_mut(dv_unknown, n_unknown),
            )
        };
        match arrays {
            (Some(u), Some(k), Some(dk), Some(du)) => comp.get_directional_derivative(u, k, dk, du),
            _ => comp.fail(func, "an array argument is NULL"),
        }
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *const Fmi2Real,
) -> Fmi2Status {
    let func = Func::SetRealInputDerivatives;
    call(
        c,
        func,
        || format!("nvr={nvr}"),
        |comp| {
            // SAFETY: FMI: the three arrays hold `nvr` elements.
            match unsafe { (slice(vr, nvr), slice(order, nvr), slice(value, nvr)) } {
                (Some(vr), Some(order), Some(value)) => {
                    comp.set_real_input_derivatives(vr, order, value)
                }
                _ => comp.fail(
                    func,
                    &format!("vr, order or value is NULL with nvr = {nvr}"),
                ),
            }
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Fmi2Status {
    let func = Func::GetRealOutputDerivatives;
    call(c, func, String::new, |comp| {
        comp.unsupported(func, "maxOutputDerivativeOrder=\"0\"")
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    let (t, h) = (current_communication_point, communication_step_size);
    let args = || {
        format!("t={t}, h={h}, noSetFMUStatePriorToCurrentPoint={no_set_fmu_state_prior_to_current_point}")
    };
    call(c, Func::DoStep, args, |comp| comp.do_step(t, h))
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    let func = Func::CancelStep;
    call(c, func, String::new, |comp| {
        comp.unsupported(
            func,
            "fmi2DoStep completes before it returns: there is no step to cancel",
        )
    })
}

/// The boundary of the five status getters: write the value on success.
fn status_of<T>(
    c: Fmi2Component,
    func: Func,
    kind: Fmi2StatusKind,
    value: *mut T,
    body: impl FnOnce(&mut dyn Component) -> Result<T, Fmi2Status>,
) -> Fmi2Status {
    call(
        c,
        func,
        || format!("kind={kind}"),
        |comp| {
            // SAFETY: FMI: `value` points to one value of the status type.
            let Some(slot) = (unsafe { value.as_mut() }) else {
                return null_argument(comp, func, "value");
            };
            match body(comp) {
                Ok(v) => {
                    *slot = v;
                    Fmi2Status::OK
                }
                Err(status) => status,
            }
        },
    )
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    status_of(c, Func::GetStatus, kind, value, |comp| {
        Err(comp.no_status(Func::GetStatus, kind))
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    status_of(c, Func::GetRealStatus, kind, value, |comp| {
        comp.real_status(kind)
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    status_of(c, Func::GetIntegerStatus, kind, value, |comp| {
        Err(comp.no_status(Func::GetIntegerStatus, kind))
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    status_of(c, Func::GetBooleanStatus, kind, value, |comp| {
        comp.boolean_status(kind).map(i32::from)
    })
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: Fmi2StatusKind,
    value: *mut Fmi2String,
) -> Fmi2Status {
    status_of(c, Func::GetStringStatus, kind, value, |comp| {
        Err(comp.no_status(Func::GetStringStatus, kind))
    })
}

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
        let status = comp.model_exchange_mode(func);
        if status == Fmi2Status::OK {
            // No discrete states, no time events: the event iteration ends at once.
            *info = Fmi2EventInfo {
                new_discrete_states_needed: 0,
                terminate_simulation: 0,
                nominals_of_continuous_states_changed: 0,
                values_of_continuous_states_changed: 0,
                next_event_time_defined: 0,
                next_event_time: 0.0,
            };
        }
        status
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
        let status = comp.model_exchange_mode(func);
        if status == Fmi2Status::OK {
            *enter = 0;
            *terminate = 0;
        }
        status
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

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetDerivatives(
    c: Fmi2Component,
    derivatives: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    vector(c, Func::GetDerivatives, derivatives, nx)
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetEventIndicators(
    c: Fmi2Component,
    event_indicators: *mut Fmi2Real,
    ni: usize,
) -> Fmi2Status {
    vector(c, Func::GetEventIndicators, event_indicators, ni)
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetContinuousStates(
    c: Fmi2Component,
    x: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    vector(c, Func::GetContinuousStates, x, nx)
}

#[cfg_attr(feature = "fmi2", no_mangle)]
pub extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: Fmi2Component,
    x_nominal: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    vector(c, Func::GetNominalsOfContinuousStates, x_nominal, nx)
}
