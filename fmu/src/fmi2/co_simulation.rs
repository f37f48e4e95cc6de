//! The functions only Co-Simulation has: the step, input and output derivatives, the status
//! getters.

use super::*;
use crate::ffi::slice;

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

/// The five status getters, one line each: C name(value type) state-table entry => what the
/// instance reports.
macro_rules! status_getters {
    ($($c:ident($t:ty) $func:ident => |$comp:ident, $kind:ident| $body:expr;)*) => {$(
        #[cfg_attr(feature = "fmi2", no_mangle)]
        pub extern "C" fn $c(c: Fmi2Component, kind: Fmi2StatusKind, value: *mut $t) -> Fmi2Status {
            status_of(c, Func::$func, kind, value, |$comp| {
                let $kind = kind;
                $body
            })
        }
    )*};
}

status_getters! {
    fmi2GetStatus(Fmi2Status) GetStatus => |comp, kind| Err(comp.no_status(Func::GetStatus, kind));
    fmi2GetRealStatus(Fmi2Real) GetRealStatus => |comp, kind| comp.real_status(kind);
    fmi2GetIntegerStatus(Fmi2Integer) GetIntegerStatus => |comp, kind| Err(comp.no_status(Func::GetIntegerStatus, kind));
    fmi2GetBooleanStatus(Fmi2Boolean) GetBooleanStatus => |comp, kind| comp.boolean_status(kind).map(i32::from);
    fmi2GetStringStatus(Fmi2String) GetStringStatus => |comp, kind| Err(comp.no_status(Func::GetStringStatus, kind));
}
