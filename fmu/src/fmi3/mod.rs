//! The FMI 3.0 ABI over the same instance as FMI 2.0: every function of `fmi3Functions.h`
//! (the instantiate functions are generated in the crate root by `crate::export::export_variants!`).
//! Each one checks its pointers, catches panics and forwards to the [`Component`] that
//! `fmi2*` drives, so both standards share one state machine, one validation and one set of
//! FMU-state blobs. What FMI 3.0 adds that this FMU has no use for (other scalar types,
//! clocks, Configuration Mode, Scheduled Execution, intermediate update, per-element
//! dependencies) is refused with a logged error.
//!
//! Co-Simulation is declared without Event Mode (`hasEventMode="false"`): the controller's
//! 200 Hz sampling stays inside `fmi3DoStep`, exactly as in FMI 2.0, instead of being exposed
//! as clocks (see the README, "FMI 2 or FMI 3").
//!
//! Messages the instance writes name FMI 2.0 functions; [`messages::fmi3_text`] renames them to the
//! FMI 3.0 function the importer called before they reach its `fmi3LogMessageCallback`.
//! The files follow the groups of the standard: [`instantiate`], [`lifecycle`], [`values`],
//! [`fmu_state`], [`co_simulation`], [`model_exchange`], [`derivatives`], what this FMU does
//! not offer in [`unsupported`], and the renaming in [`messages`]. The exports carry their C
//! names only with the cargo feature `fmi3`.
#![allow(non_snake_case)]
#![cfg_attr(not(feature = "fmi3"), allow(dead_code))]

mod co_simulation;
mod derivatives;
mod fmu_state;
mod instantiate;
mod lifecycle;
mod messages;
mod model_exchange;
mod unsupported;
mod values;

use std::cell::Cell;
use std::rc::Rc;

use crate::abi::Fmi2Status;
pub use crate::abi3::*;
use crate::component::Component;
use crate::ffi::guard;
use crate::logging::Category;
use crate::state_table::{Func, Kind};

pub use instantiate::{instantiate, Request, RequestedKind};

/// What an `fmi3Instance` points to.
pub struct Instance3 {
    comp: Box<dyn Component>,
    /// The FMI 3.0 function being called, shared with the logger's renaming.
    current: Rc<Cell<&'static str>>,
    kind: Kind,
    continuous_states: usize,
    event_indicators: usize,
}

/// The common boundary of every function that takes an instance: `name` is the FMI 3.0
/// function, `func` the state-table entry it shares with FMI 2.0 (used if a panic escapes).
fn call(
    instance: Fmi3Instance,
    name: &'static str,
    func: Func,
    args: impl FnOnce() -> String,
    body: impl FnOnce(&mut Instance3) -> Fmi3Status,
) -> Fmi3Status {
    if instance.is_null() {
        return Fmi2Status::Error;
    }
    // SAFETY: a non-NULL fmi3Instance is what an fmi3Instantiate* function returned and has not
    // been freed (FMI 3.0: calls on one instance are not concurrent).
    let inst: &mut Instance3 = unsafe { &mut *instance.cast::<Instance3>() };
    inst.current.set(name);
    guard(
        inst,
        |inst| {
            inst.comp
                .logger()
                .log(Category::Calls, || format!("{name}({})", args()));
            body(inst)
        },
        |inst, message| inst.comp.panicked(func, message),
    )
}

impl Instance3 {
    /// Log `message` as the error of the current function and return fmi3Error.
    fn refuse(&self, message: &str) -> Fmi3Status {
        let name = self.current.get();
        self.comp.logger().error(&format!("{name}: {message}"));
        Fmi2Status::Error
    }

    fn null(&self, what: &str) -> Fmi3Status {
        self.refuse(&format!("{what} is NULL"))
    }

    /// Model Exchange functions on a Co-Simulation instance.
    fn model_exchange_only(&self) -> Result<(), Fmi3Status> {
        match self.kind {
            Kind::ModelExchange => Ok(()),
            Kind::CoSimulation => Err(self.refuse(
                "a Model Exchange function: this instance was instantiated for Co-Simulation",
            )),
        }
    }

    /// Event Mode functions: Model Exchange only, the Co-Simulation interface has no Event Mode.
    fn event_mode_only(&self) -> Result<(), Fmi3Status> {
        match self.kind {
            Kind::ModelExchange => Ok(()),
            Kind::CoSimulation => Err(self.refuse(
                "this FMU's Co-Simulation interface has no Event Mode (hasEventMode=\"false\"): \
                 the controller samples inside fmi3DoStep",
            )),
        }
    }
}

#[cfg_attr(feature = "fmi3", no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const std::ffi::c_char {
    c"3.0".as_ptr()
}
