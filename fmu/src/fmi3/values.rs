//! The typed get/set functions: one line each for the types this FMU has variables of, one
//! for each of the others, and the independent variable `time`.

use super::*;
use crate::ffi::{slice, slice_mut};
use crate::xml3::TIME_VALUE_REFERENCE;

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

/// fmi3GetBoolean: `fmi3Boolean` is one byte, the instance's booleans are FMI 2.0's ints.
fn get_boolean(comp: &mut dyn Component, vr: &[u32], out: &mut [Fmi3Boolean]) -> Fmi3Status {
    let mut ints = vec![0; vr.len()];
    let status = comp.get_boolean(vr, &mut ints);
    if status == Fmi2Status::OK {
        for (o, i) in out.iter_mut().zip(ints) {
            *o = u8::from(i != 0);
        }
    }
    status
}

fn set_boolean(comp: &mut dyn Component, vr: &[u32], values: &[Fmi3Boolean]) -> Fmi3Status {
    let ints: Vec<i32> = values.iter().map(|&b| i32::from(b != 0)).collect();
    comp.set_boolean(vr, &ints)
}

/// One exported get/set function per line: C name(pointer type), its state-table entry, how
/// the pointer becomes a slice, how it treats `time`, and the instance's method.
macro_rules! get_set {
    ($($c:ident($p:ty) $func:ident, $to_slice:ident, $time:ident => $body:expr;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $c(
            instance: Fmi3Instance,
            vr: *const Fmi3ValueReference,
            nvr: usize,
            values: $p,
            n_values: usize,
        ) -> Fmi3Status {
            let name = stringify!($c);
            let func = Func::$func;
            access(instance, name, func, vr, nvr, values, n_values, Time::$time, $to_slice, $body)
        }
    )*};
}

get_set! {
    fmi3GetFloat64(*mut Fmi3Float64) GetReal, slice_mut, Read => get_float64;
    fmi3SetFloat64(*const Fmi3Float64) SetReal, slice, Refused => |comp, vr, v| comp.set_real(vr, v);
    fmi3GetInt32(*mut Fmi3Int32) GetInteger, slice_mut, Refused => |comp, vr, v| comp.get_integer(vr, v);
    fmi3SetInt32(*const Fmi3Int32) SetInteger, slice, Refused => |comp, vr, v| comp.set_integer(vr, v);
    fmi3GetBoolean(*mut Fmi3Boolean) GetBoolean, slice_mut, Refused => get_boolean;
    fmi3SetBoolean(*const Fmi3Boolean) SetBoolean, slice, Refused => set_boolean;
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
