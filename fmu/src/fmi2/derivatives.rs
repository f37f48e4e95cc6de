//! `fmi2GetDirectionalDerivative`: the variant's exact partial derivatives (Model Exchange).

use super::*;
use crate::ffi::{slice, slice_mut};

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
