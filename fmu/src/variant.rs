//! What a model variant supplies to the generic FMI layer.
//!
//! A variant is plain safe Rust: its variables (one table, the single source of truth for
//! value references, names, types, causality, variability, ranges, units, descriptions and
//! output dependencies), how it initializes and how it advances by one communication step.
//! It never sees a raw pointer, a C string or the FMI state machine; the layer in
//! `crate::instance` (private) does all of that for every variant alike.

use serde::{de::DeserializeOwned, Serialize};

/// FMI 2.0 causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
    Local,
}

/// FMI 2.0 variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization (settable only before `fmi2ExitInitializationMode`).
    Fixed,
    /// May change between steps (settable in every state but Terminated/Error).
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// Typed access to one variable of a variant `V`.
///
/// `set` is `None` for variables the importer may not set (outputs, locals).
/// The layer checks finiteness, `min`/`max` and the state machine before it calls `set`.
pub enum Accessor<V> {
    Real {
        get: fn(&V) -> f64,
        set: Option<fn(&mut V, f64)>,
    },
    Integer {
        get: fn(&V) -> i32,
        set: Option<fn(&mut V, i32)>,
    },
    Boolean {
        get: fn(&V) -> bool,
        set: Option<fn(&mut V, bool)>,
    },
}

/// One row of a variant's variable table.
pub struct Variable<V> {
    pub name: &'static str,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` where FMI forbids the attribute (inputs) or the default applies.
    pub initial: Option<Initial>,
    /// Unit name as declared in `UnitDefinitions` (see [`crate::units`]), e.g. `"rad/s"`.
    pub unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
    /// For outputs: the names of the inputs this output depends on directly at a
    /// communication point (direct feedthrough). `Some(&[])` means "depends on no input",
    /// `None` means "unknown: omit the attribute" (FMI then assumes all).
    pub depends_on: Option<&'static [&'static str]>,
    pub access: Accessor<V>,
}

/// How a step went, as the variant sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The step could not be completed (e.g. the integrator gave up); the state is left at the
    /// last successful time, reported through `fmi2LastSuccessfulTime`.
    Discard {
        message: String,
        last_successful_time: f64,
    },
    /// Unrecoverable: the instance goes to the Error state.
    Error(String),
}

/// A Model Exchange time event: t_k, how close a time must be to count as t_k, and the period
/// of the events that follow it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeEvent {
    pub time: f64,
    pub tolerance: f64,
    pub period: f64,
}

/// The default experiment written into modelDescription.xml.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub tolerance: f64,
    pub step_size: f64,
}

/// A model variant: plant, controller or closed loop.
///
/// The start value of every parameter and input is what its getter returns on
/// `V::default()`: the defaults live in one place, the model's parameter structs.
pub trait Variant: Default + Clone + Serialize + DeserializeOwned + Send + 'static {
    /// FMI modelIdentifier and modelName, e.g. `"GimbalPlant"`.
    const MODEL_IDENTIFIER: &'static str;
    /// One-line description for modelDescription.xml.
    const DESCRIPTION: &'static str;

    /// The variable table, ordered as it appears in ModelVariables.
    fn variables() -> &'static [Variable<Self>];

    /// The DefaultExperiment of modelDescription.xml.
    const DEFAULT_EXPERIMENT: DefaultExperiment;

    /// An HTML fragment (paragraphs, no `<html>`/`<body>`) describing what the variant models
    /// and how to use it; the layer wraps it with the generated variables table into
    /// `documentation/index.html`.
    const DOCUMENTATION_HTML: &'static str;

    /// `fmi2SetupExperiment`: the start time and, when the importer gives one, the relative
    /// tolerance. Called in Instantiated; nothing may be latched here that a later setter
    /// should change.
    fn setup_experiment(&mut self, start_time: f64, tolerance: Option<f64>);

    /// `fmi2ExitInitializationMode`: check cross-parameter constraints (a message naming the
    /// variables and the allowed range on failure), build the initial state from the
    /// parameters and compute the outputs at the start time.
    fn exit_initialization(&mut self) -> Result<(), String>;

    /// Called by the layer after a successful set of a tunable variable in StepComplete, so
    /// the variant can re-check cross-parameter constraints. Returning `Err` makes the layer
    /// restore the previous value and report fmi2Error.
    fn check_tunable(&self) -> Result<(), String> {
        Ok(())
    }

    /// Why `fmi2DoStep` may not take a step of `h` from `t` at all, checked by the layer before
    /// anything changes (`Err`: fmi2Error, the instance stays as it was). Bounds the work of
    /// one call, e.g. the number of controller samples in it.
    fn check_step(&self, _t: f64, _h: f64) -> Result<(), String> {
        Ok(())
    }

    /// Bring outputs up to date with the current inputs (called by the layer before any get
    /// after a set). Must be cheap and must not advance time.
    fn refresh_outputs(&mut self);

    /// `fmi2DoStep(t, h)`: advance from `t` to `t + h` with the inputs as set. On `Err` the
    /// layer restores nothing itself: a Discard must leave the variant at its last successful
    /// time, an Error may leave it anywhere (the instance is then unusable). With
    /// [`Self::OUTPUT_GROUPS`] it leaves the outputs to the layer, and an Error changes nothing.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError>;

    /// Outputs on demand: the output groups by bit, each with the groups it is computed from
    /// (its own bit included; those it reads the fields of). Empty (the default): the outputs
    /// are computed whole, and `do_step` computes them itself. With groups, the layer computes
    /// after a doStep only the groups a get reads, and the others when anything could see or
    /// change what they would show (a set of what they read, an FMU state, Model Exchange).
    const OUTPUT_GROUPS: &'static [u32] = &[];

    /// The groups output `name` belongs to (with groups only).
    fn output_group(_name: &str) -> u32 {
        u32::MAX
    }

    /// The groups whose computation reads the input or parameter `name` directly (not
    /// through another group's fields) while [`Self::outputs_on_demand`] (with groups only).
    fn groups_reading(_name: &str) -> u32 {
        u32::MAX
    }

    /// Whether the outputs may now be computed group by group (with groups only).
    fn outputs_on_demand(&self) -> bool {
        false
    }

    /// Compute the groups in `groups` as [`Self::refresh_outputs`] would, each from the
    /// current state and the fields of the groups it is computed from (those of them in
    /// `groups` first), and nothing else (with groups, while on demand).
    fn refresh_output_groups(&mut self, _groups: u32) {
        self.refresh_outputs();
    }

    /// Inputs that the output groups `groups` (behind) read are about to be set: keep, for
    /// those groups it can, what they read now, so that they compute later what they would
    /// have shown before the set; returns the groups it did not keep, which the layer
    /// computes now (with groups only; the default keeps none).
    fn hold_inputs(&mut self, groups: u32) -> u32 {
        groups
    }

    /// Forget the inputs kept by [`Self::hold_inputs`]: the groups behind compute from the
    /// inputs as they are from now on.
    fn release_inputs(&mut self) {}

    /// Co-Simulation `canInterpolateInputs`: the variant accepts first-order derivatives of its
    /// continuous Real inputs (fmi2SetRealInputDerivatives) and treats each input as the ramp
    /// value + derivative (t - t_set) over the following steps, until either is set again.
    const CAN_INTERPOLATE_INPUTS: bool = false;

    /// The first time derivative of the continuous Real input `name` (checked by the layer).
    fn set_input_derivative(&mut self, _name: &str, _value: f64) -> Result<(), String> {
        Err("canInterpolateInputs=\"false\": inputs are held over a step".into())
    }

    // ---- Model Exchange: optional continuous-state access and time events. A variant that
    // lists continuous states, or has time events, is offered as Model Exchange too; the same
    // instance then serves both entry paths.

    /// `(state, derivative)` variable names, in state-vector order. Empty (the default): no
    /// continuous states, and the state methods below are never called.
    const CONTINUOUS_STATES: &'static [(&'static str, &'static str)] = &[];

    /// Whether the FMU declares Model Exchange: by default when it has continuous states; a
    /// sampled variant without them (only time events) sets it.
    const MODEL_EXCHANGE: bool = !Self::CONTINUOUS_STATES.is_empty();

    /// Whether the variant has time events ([`Self::time_event`]): Model Exchange then declares
    /// that it needs fmi2CompletedIntegratorStep, which reports a time event passed.
    const TIME_EVENTS: bool = false;

    /// Model Exchange: the next time event (fmi2EventInfo.nextEventTime), `None` when there is
    /// none. An event is due once the time is within its tolerance of it; past that, it was
    /// passed and the layer refuses to go on (the importer must roll back).
    fn time_event(&self) -> Option<TimeEvent> {
        None
    }

    /// Model Exchange Event Mode at time `t` (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates):
    /// execute every time event due at `t` on the current inputs and states, so that
    /// [`Self::time_event`] then names a later one. Calling it again at the same `t` changes
    /// nothing. The discrete outputs change here and nowhere else. `Err`: the update could not
    /// be completed (the instance goes to the Error state).
    fn update_discrete_states(&mut self, _t: f64) -> Result<(), String> {
        Ok(())
    }

    /// Model Exchange's event indicators: the names of the continuous Real variables (local or
    /// output) whose values they are, in order (FMI 3.0's ModelStructure names them, FMI 2.0
    /// counts them; the layer reads them through the table). A state event is where one changes
    /// sign; the importer then enters Event Mode, where [`Self::update_discrete_states`] acts
    /// on it, and must leave every indicator nonzero.
    const EVENT_INDICATORS: &'static [&'static str] = &[];

    /// `fmi2SetTime` (Model Exchange).
    fn set_time(&mut self, _t: f64) {}

    /// The continuous state vector (`x.len()` = number of states).
    fn get_states(&self, _x: &mut [f64]) {}

    /// `fmi2SetContinuousStates`.
    fn set_states(&mut self, _x: &[f64]) {}

    /// dx/dt at the current time, state and inputs.
    fn get_derivatives(&self, _dx: &mut [f64]) {}

    /// Nominal magnitudes of the states (for the importer's error control).
    fn nominals(&self, n: &mut [f64]) {
        n.fill(1.0);
    }

    /// Model Exchange ModelStructure: the continuous states and Real inputs (by name) that the
    /// output or state derivative `unknown` depends on, from the structure of the partial
    /// derivatives [`Self::directional_derivative`] returns; for a discrete output, what its
    /// sample reads in Event Mode (a superset of `depends_on`). `None`: only the output's
    /// `depends_on` (inputs) is known.
    fn dependencies(_unknown: &str) -> Option<Vec<&'static str>> {
        None
    }

    /// InitialUnknowns: the inputs (by name) that the output, state or state derivative
    /// `unknown` depends on at initialization, whatever the parameters (which the XML lists
    /// as knowns of every initial unknown). `None`: unknown, the attribute is omitted (FMI then
    /// assumes every known, which makes importers see algebraic loops through connections).
    fn initial_dependencies(_unknown: &str) -> Option<Vec<&'static str>> {
        None
    }

    /// `fmi2GetDirectionalDerivative`: `dv_unknown = J dv_known` with J the partial derivatives
    /// of the variables `unknowns` (derivatives, outputs) w.r.t. `knowns` (states, inputs), by
    /// value reference. `Err`: a pair the variant has no partial derivative for.
    fn directional_derivative(
        &self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _dv_known: &[f64],
        _dv_unknown: &mut [f64],
    ) -> Result<(), String> {
        Err("this FMU provides no directional derivatives".into())
    }
}
