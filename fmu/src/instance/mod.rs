//! `Instance<V>`: the FMI 2.0 state machines (Co-Simulation and, for variants with continuous
//! states, Model Exchange) and the safe methods behind every exported `fmi2*` function,
//! generic over the variant.
//!
//! One shared state, split by interface as [`crate::component`] is: this file holds the
//! instance and what it captures as an FMU state (`Instance<V>`, `Dynamic<V>`), the state
//! table's check and the reports every interface makes ([`Component`]); each interface is one
//! file, the impl of its trait with the helpers only it uses:
//!
//! ```text
//! values          Values         get, set, their checks, time, the output groups on demand
//! lifecycle       Lifecycle      debug logging, setup, initialization, terminate, reset, free
//! co_simulation   CoSimulation   doStep, the status queries, the inputs' derivatives
//! model_exchange  ModelExchange  mode changes, the discrete update, setTime, continuous states
//! fmu_state       FmuState       get, set, free, serialize, deserialize an FMU state
//! derivatives     Derivatives    the directional derivative
//! ```

mod co_simulation;
mod derivatives;
mod fmu_state;
mod lifecycle;
mod model_exchange;
mod values;

use serde::{Deserialize, Serialize};

use crate::abi::Fmi2Status;
use crate::component::Component;
use crate::info::{self, Info};
use crate::logging::{Category, Logger};
use crate::snapshot::OwnerOf;
use crate::state_table::{Func, Kind, State};
use crate::variant::Variant;

/// Tolerance for comparing communication points: 1 ns, or 1e-10 relative beyond 10 s.
/// Covers `t0 + n*h` versus `t += h` and nanosecond round trips; a real gap is far larger.
pub fn time_tolerance(t: f64) -> f64 {
    (1e-10 * t.abs()).max(1e-9)
}

/// Everything that changes during a simulation: what `fmi2GetFMUstate` captures.
#[derive(Clone, Serialize, Deserialize)]
pub struct Dynamic<V> {
    model: V,
    /// The interface of the instance the state was taken from: the states of the state
    /// table, and so an FMU state, belong to one of them.
    kind: Kind,
    state: State,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    /// A set happened since the outputs were last computed.
    outputs_stale: bool,
    /// Model Exchange: the time of the last Event Mode entry (initialization included) and of
    /// the last two accepted integrator steps; fmi2SetTime may not go before the first and the
    /// earlier of the two (FMI 3.0 section 3.2.1). Part of an FMU state, so restoring one
    /// restores its own.
    last_event_time: f64,
    completed_steps: [f64; 2],
    /// Model Exchange, in Event Mode: the model as it was when the event began (at
    /// fmi2EnterEventMode, or after fmi2ExitInitializationMode), from which every discrete
    /// update of the event iteration recomputes the samples due on the inputs as set then (the
    /// event iteration is a fixed point). `None` in every other state.
    event_start: Option<Box<V>>,
}

impl<V: Variant> Dynamic<V> {
    fn fresh(kind: Kind) -> Self {
        Dynamic {
            model: V::default(),
            kind,
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            outputs_stale: true,
            last_event_time: f64::NEG_INFINITY,
            completed_steps: [f64::NEG_INFINITY; 2],
            event_start: None,
        }
    }
}

/// One FMU instance of variant `V`.
pub struct Instance<V: Variant> {
    info: &'static Info<V>,
    log: Logger,
    /// Names the FMU a foreign serialized state belongs to, for the refusal message.
    owner_of: OwnerOf,
    /// What fmi2GetFMUstate captures, with the interface the instance was instantiated for.
    d: Dynamic<V>,
    /// Room for the derivatives while fmi2SetContinuousStates checks a state vector.
    scratch: Vec<f64>,
    /// The output groups (`Variant::OUTPUT_GROUPS`) not computed since the model last
    /// changed (a doStep, a get that computed only others): what they would show is what the
    /// model gives now. Not part of an FMU state, which is taken with every group computed.
    behind: u32,
}

impl<V: Variant> Instance<V> {
    pub fn new(log: Logger, kind: Kind, owner_of: OwnerOf) -> Self {
        Instance {
            info: info::of::<V>(),
            log,
            owner_of,
            d: Dynamic::fresh(kind),
            scratch: Vec::new(),
            behind: 0,
        }
    }

    /// Between steps (CS) or after initialization (ME): fixed parameters are frozen.
    fn running(&self) -> bool {
        matches!(
            self.d.state,
            State::StepComplete | State::EventMode | State::ContinuousTimeMode
        )
    }

    #[cfg(test)]
    pub fn model(&self) -> &V {
        &self.d.model
    }

    #[cfg(test)]
    pub fn state(&self) -> State {
        self.d.state
    }

    /// The state table's verdict on `func` now: a few compares on the hot path (inlined with
    /// a constant `func`), the message only on refusal.
    #[inline]
    fn check_state(&self, func: Func) -> Result<(), Fmi2Status> {
        if self.allowed(func).contains(&self.d.state) {
            Ok(())
        } else {
            Err(self.refuse_state(func))
        }
    }

    #[inline]
    fn allowed(&self, func: Func) -> &'static [State] {
        match self.d.kind {
            Kind::CoSimulation => func.allowed_in(),
            Kind::ModelExchange => func.allowed_in_model_exchange(),
        }
    }

    #[cold]
    fn refuse_state(&self, func: Func) -> Fmi2Status {
        let allowed = self.allowed(func);
        if allowed.is_empty() {
            let other = match self.d.kind {
                Kind::CoSimulation => "Model Exchange",
                Kind::ModelExchange => "Co-Simulation",
            };
            return self.fail(
                func,
                &format!(
                    "a {other} function, not available: this instance was instantiated as {:?}",
                    self.d.kind
                ),
            );
        }
        let names: Vec<String> = allowed.iter().map(|s| format!("{s:?}")).collect();
        self.fail(
            func,
            &format!(
                "not allowed in state {:?} (allowed in: {})",
                self.d.state,
                names.join(", ")
            ),
        )
    }

    fn event(&self, message: impl FnOnce() -> String) {
        self.log.log(Category::Events, message);
    }
}

impl<V: Variant> Component for Instance<V> {
    fn logger(&self) -> &Logger {
        &self.log
    }

    fn fail(&self, func: Func, message: &str) -> Fmi2Status {
        self.log.log(Category::StatusError, || {
            format!("{}: {message}", func.name())
        });
        Fmi2Status::Error
    }

    fn panicked(&mut self, func: Func, message: &str) -> Fmi2Status {
        self.d.state = State::Error;
        self.fail(
            func,
            &format!("internal error (panic: {message}); the instance is now in state Error, only fmi2Reset, fmi2SetFMUstate and fmi2FreeInstance help"),
        )
    }

    fn unsupported(&self, func: Func, why: &str) -> Fmi2Status {
        self.fail(func, &format!("not supported by this FMU ({why})"))
    }
}
