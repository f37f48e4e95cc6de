//! The typed get/set functions: one line each, over one boundary.

use super::*;
use crate::ffi::{slice, slice_mut};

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

/// One exported get/set function per line: C name(pointer type), its state-table entry, how
/// the pointer becomes a slice, and the instance's method.
macro_rules! get_set {
    ($($c:ident($p:ty) $func:ident, $to_slice:ident => |$comp:ident, $vr:ident, $v:pat_param| $body:expr;)*) => {$(
        #[cfg_attr(feature = "fmi2", no_mangle)]
        pub extern "C" fn $c(c: Fmi2Component, vr: *const Fmi2ValueReference, nvr: usize, value: $p) -> Fmi2Status {
            access(c, Func::$func, vr, nvr, value, $to_slice, |$comp, $vr, $v| $body)
        }
    )*};
}

get_set! {
    fmi2GetReal(*mut Fmi2Real) GetReal, slice_mut => |comp, vr, v| comp.get_real(vr, v);
    fmi2GetInteger(*mut Fmi2Integer) GetInteger, slice_mut => |comp, vr, v| comp.get_integer(vr, v);
    fmi2GetBoolean(*mut Fmi2Boolean) GetBoolean, slice_mut => |comp, vr, v| comp.get_boolean(vr, v);
    fmi2GetString(*mut Fmi2String) GetString, slice_mut => |comp, vr, _| comp.string_access(Func::GetString, vr);
    fmi2SetReal(*const Fmi2Real) SetReal, slice => |comp, vr, v| comp.set_real(vr, v);
    fmi2SetInteger(*const Fmi2Integer) SetInteger, slice => |comp, vr, v| comp.set_integer(vr, v);
    fmi2SetBoolean(*const Fmi2Boolean) SetBoolean, slice => |comp, vr, v| comp.set_boolean(vr, v);
    fmi2SetString(*const Fmi2String) SetString, slice => |comp, vr, _| comp.string_access(Func::SetString, vr);
}
