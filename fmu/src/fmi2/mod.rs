//! The FMI 2.0 ABI over the instance: the 44 exported FMI 2.0 functions, the 34 of
//! Co-Simulation and the 10 that only Model Exchange has (`fmi2Instantiate` is generated in
//! the crate root by `crate::export::export_variants!`, which hands the layer its variants).
//! One library serves every variant, so it exports the union; a Co-Simulation-only variant
//! refuses fmuType fmi2ModelExchange at instantiation, and its instances refuse the ME
//! functions.
//!
//! Every function is a thin boundary: check the instance pointer, turn raw pointers into
//! slices ([`crate::ffi`]), catch panics, and forward to a safe method of [`Component`]. The
//! files follow the groups of the standard's function list: [`instantiate`], [`lifecycle`],
//! [`values`], [`fmu_state`], [`co_simulation`], [`model_exchange`], [`derivatives`].
//!
//! The functions carry their C names only with the cargo feature `fmi2` (default): the FMI 3.0
//! build (`--no-default-features --features fmi3`) exports no fmi2* symbol.
#![allow(non_snake_case)]
#![cfg_attr(not(feature = "fmi2"), allow(dead_code))]

mod co_simulation;
mod derivatives;
mod fmu_state;
mod instantiate;
mod lifecycle;
mod model_exchange;
mod values;

use std::ffi::c_char;

pub use crate::abi::*;
use crate::component::Component;
use crate::ffi::guard;
use crate::logging::Category;
use crate::state_table::Func;

pub use instantiate::instantiate;
/// The in-crate tests (`crate::testing`) call the exported functions by name.
#[cfg(test)]
pub use {co_simulation::*, derivatives::*, fmu_state::*, instantiate::*, lifecycle::*, values::*};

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
    guard(
        comp,
        |comp| {
            comp.logger()
                .log(Category::Calls, || format!("{}({})", func.name(), args()));
            body(comp.as_mut())
        },
        |comp, message| comp.panicked(func, message),
    )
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
