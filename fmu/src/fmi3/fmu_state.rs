//! FMU states: get, set, free, serialize, deserialize.

use super::*;
use crate::ffi::{free_state, slice, slice_mut, state_ref, store_state};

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
            unsafe { free_state(state) };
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
