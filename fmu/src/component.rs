//! The object-safe face of an instance that the exported functions call: one method per FMI
//! operation, safe arguments only (slices, not pointers). `crate::instance::Instance<V>`
//! implements it for every variant; an ABI module (`crate::fmi2`, `crate::fmi3`) calls it
//! through `Box<dyn Component>` and never sees the variant.
//!
//! The face is split by interface, as the instance is (one file of `crate::instance` per
//! trait): [`Component`] itself (the reports every interface makes) over [`Lifecycle`],
//! [`Values`], [`CoSimulation`], [`ModelExchange`], [`FmuState`] and [`Derivatives`]. Through
//! `dyn Component` every method is at hand; code that holds an `Instance<V>` itself (the in-crate
//! tests) brings the traits it calls into scope.

use std::any::Any;
use std::ffi::CStr;

use crate::abi::Fmi2Status;
use crate::logging::Logger;
use crate::state_table::Func;

/// What one discrete update tells the importer. The continuous states never jump (the held
/// voltages are discrete, the states are integrated through the event); nothing asks to
/// terminate (the importer's stop time ends a run).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventInfo {
    /// newDiscreteStatesNeeded / discreteStatesNeedUpdate: the update changed an output, so
    /// the importer re-reads the outputs, re-propagates and updates again (the event iteration
    /// ends when an update changes nothing).
    pub needed: bool,
    /// The next time event, if the FMU has any.
    pub next_event_time: Option<f64>,
}

/// The object-safe face of `Instance<V>` that the exported functions call: every interface,
/// and the reports they share.
pub trait Component:
    Lifecycle + Values + CoSimulation + ModelExchange + FmuState + Derivatives
{
    fn logger(&self) -> &Logger;
    /// Log `message` as the error of `func` and return fmi2Error.
    fn fail(&self, func: Func, message: &str) -> Fmi2Status;
    /// A panic escaped the variant during `func`: log it, go to Error.
    fn panicked(&mut self, func: Func, message: &str) -> Fmi2Status;
    fn unsupported(&self, func: Func, why: &str) -> Fmi2Status;
}

/// Debug logging and the life of an instance, common to both interfaces: setup,
/// initialization, termination, reset, free.
pub trait Lifecycle {
    fn set_debug_logging(&mut self, on: bool, categories: &[&CStr]) -> Fmi2Status;
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Fmi2Status;
    fn enter_initialization_mode(&mut self) -> Fmi2Status;
    fn exit_initialization_mode(&mut self) -> Fmi2Status;
    fn terminate(&mut self) -> Fmi2Status;
    fn reset(&mut self) -> Fmi2Status;
    fn free_instance(&self);
}

/// The values of the variable table, and the independent variable.
pub trait Values {
    fn get_real(&mut self, vr: &[u32], value: &mut [f64]) -> Fmi2Status;
    fn get_integer(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status;
    fn get_boolean(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status;
    fn set_real(&mut self, vr: &[u32], value: &[f64]) -> Fmi2Status;
    fn set_integer(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status;
    fn set_boolean(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status;
    /// `fmi2GetString`/`fmi2SetString`: there are no String variables.
    fn string_access(&mut self, func: Func, vr: &[u32]) -> Fmi2Status;
    /// The value of the independent variable, read where a Real may be read: the start time
    /// in Initialization Mode, the last `fmi2SetTime` under Model Exchange, the end of the
    /// last successful step under Co-Simulation.
    fn time(&mut self) -> Result<f64, Fmi2Status>;
}

/// Co-Simulation: the step, the status queries, the inputs' derivatives.
pub trait CoSimulation {
    fn do_step(&mut self, t: f64, h: f64) -> Fmi2Status;
    fn real_status(&mut self, kind: i32) -> Result<f64, Fmi2Status>;
    fn boolean_status(&mut self, kind: i32) -> Result<bool, Fmi2Status>;
    /// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`: nothing to report.
    fn no_status(&mut self, func: Func, kind: i32) -> Fmi2Status;
    fn set_real_input_derivatives(
        &mut self,
        vr: &[u32],
        order: &[i32],
        value: &[f64],
    ) -> Fmi2Status;
}

/// Model Exchange: the mode changes, the discrete update, time and the continuous states.
pub trait ModelExchange {
    /// `fmi2EnterEventMode` and `fmi2EnterContinuousTimeMode`: the mode changes of Model
    /// Exchange. Neither may leave a time event behind: one passed is refused, and Continuous-Time
    /// Mode is refused while one is due and not yet executed.
    fn model_exchange_mode(&mut self, func: Func) -> Fmi2Status;
    /// `fmi2NewDiscreteStates` / `fmi3UpdateDiscreteStates`: the discrete update at the current
    /// time, every time event due there executed at once, from the state at the start of the
    /// event on the inputs as set now (a fixed point: a repeated update with changed inputs
    /// recomputes the sample).
    fn new_discrete_states(&mut self) -> Result<EventInfo, Fmi2Status>;
    /// `fmi2CompletedIntegratorStep`: whether the importer must enter Event Mode now (a time
    /// event is due).
    fn completed_integrator_step(&mut self) -> Result<bool, Fmi2Status>;
    /// `fmi3EvaluateDiscreteStates` with providesEvaluateDiscreteStates="false": ignored
    /// (FMI 3.0) where it is legal, refused elsewhere.
    fn evaluate_discrete_states(&mut self) -> Fmi2Status;
    fn set_time(&mut self, t: f64) -> Fmi2Status;
    fn set_continuous_states(&mut self, x: &[f64]) -> Fmi2Status;
    /// `fmi2GetDerivatives`, `fmi2GetContinuousStates`, `fmi2GetNominalsOfContinuousStates`,
    /// `fmi2GetEventIndicators`: a vector of the given length.
    fn get_vector(&mut self, func: Func, out: &mut [f64]) -> Fmi2Status;
}

/// The FMU state: take, restore, free, serialize, deserialize.
pub trait FmuState {
    fn get_state(&mut self) -> Result<Box<dyn Any>, Fmi2Status>;
    fn set_state(&mut self, state: &dyn Any) -> Fmi2Status;
    fn free_state(&mut self) -> Fmi2Status;
    fn serialize_state(&mut self, func: Func, state: &dyn Any) -> Result<Vec<u8>, Fmi2Status>;
    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<Box<dyn Any>, Fmi2Status>;
}

/// The partial derivatives.
pub trait Derivatives {
    fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Fmi2Status;
}
