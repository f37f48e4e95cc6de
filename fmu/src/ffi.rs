//! What both ABIs do at the C boundary, below both: raw pointers and C strings turned into
//! slices and `CStr`s (NULL with length 0 is fine), the boxes an FMU state travels in, and the
//! panic guard that keeps a panic from crossing into the importer.

use std::any::Any;
use std::ffi::{c_char, c_void, CStr};
use std::panic::{self, AssertUnwindSafe};
use std::ptr;

use crate::abi::Fmi2Status;

/// What an `fmi2FMUstate` / `fmi3FMUState` points to: the instance's state, type-erased.
pub type StateBox = Box<dyn Any>;

/// `n` elements at `p`; `None` for NULL with `n > 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` initialized elements valid for `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    match n {
        0 => Some(&[]),
        // SAFETY: guaranteed by the caller.
        _ => (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts(p, n) }),
    }
}

/// # Safety
/// A non-NULL `p` points to `n` writable elements valid for `'a`, aliased by nothing else.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    match n {
        0 => Some(&mut []),
        // SAFETY: guaranteed by the caller.
        _ => (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts_mut(p, n) }),
    }
}

/// # Safety
/// A non-NULL `p` is a NUL-terminated string valid for `'a`.
pub unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    // SAFETY: guaranteed by the caller.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) })
}

/// The instance name an importer passed, `None` for NULL or empty.
///
/// # Safety
/// As [`c_str`].
pub unsafe fn name(p: *const c_char) -> Option<String> {
    // SAFETY: guaranteed by the caller.
    unsafe { c_str(p) }
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty())
}

/// Store `state` in the importer's FMU-state slot, reusing the box it already holds.
///
/// # Safety
/// `*slot` is NULL or an FMU state from this library that has not been freed.
pub unsafe fn store_state(slot: &mut *mut c_void, state: StateBox) {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(state)).cast::<c_void>();
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { *slot.cast::<StateBox>() = state };
    }
}

/// The state an FMU-state pointer holds, `None` for NULL.
///
/// # Safety
/// A non-NULL `state` is an FMU state from this library that has not been freed.
pub unsafe fn state_ref<'a>(state: *mut c_void) -> Option<&'a dyn Any> {
    // SAFETY: guaranteed by the caller.
    unsafe { state.cast::<StateBox>().as_ref() }.map(|b| b.as_ref())
}

/// Free the state in the importer's slot (if any) and set the slot to NULL.
///
/// # Safety
/// `slot` is NULL or points to the importer's FMU-state variable, which is NULL or a state
/// from this library; it is freed once.
pub unsafe fn free_state(slot: *mut *mut c_void) {
    // SAFETY: guaranteed by the caller.
    if let Some(slot) = unsafe { slot.as_mut() } {
        if !slot.is_null() {
            // SAFETY: a non-NULL state is a StateBox this library boxed.
            drop(unsafe { Box::from_raw(slot.cast::<StateBox>()) });
            *slot = ptr::null_mut();
        }
    }
}

/// The text of a panic's payload.
pub fn panic_message(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown payload")
}

/// `body(target)`, with a panic turned into `panicked(target, message)` and a panic of that
/// into fmi2Fatal: nothing unwinds into the importer.
pub fn guard<T: ?Sized>(
    target: &mut T,
    body: impl FnOnce(&mut T) -> Fmi2Status,
    panicked: impl FnOnce(&mut T, &str) -> Fmi2Status,
) -> Fmi2Status {
    match panic::catch_unwind(AssertUnwindSafe(|| body(&mut *target))) {
        Ok(status) => status,
        Err(payload) => panic::catch_unwind(AssertUnwindSafe(|| {
            panicked(target, panic_message(&*payload))
        }))
        .unwrap_or(Fmi2Status::Fatal),
    }
}

/// Run `f` (freeing an instance, logging a refusal) without letting a panic unwind into the
/// importer: where there is no status to return, a panic is dropped (freed memory then leaks).
pub fn quietly(f: impl FnOnce()) {
    let _ = panic::catch_unwind(AssertUnwindSafe(f));
}
