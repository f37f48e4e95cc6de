//! FMU states: get, set, free, serialize, deserialize.

use super::*;
use crate::ffi::{free_state, slice, slice_mut, state_ref, store_state};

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
        unsafe { free_state(state) };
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
