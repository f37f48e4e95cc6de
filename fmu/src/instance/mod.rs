//! `Instance<V>`: the FMI 2.0 state machines (Co-Simulation and, for variants with continuous
//! states, Model Exchange) and the safe methods behind every exported `fmi2*` function,
//! generic over the variant.

use std::any::Any;
use std::ffi::CStr;

use serde::{Deserialize, Serialize};

use crate::abi::{
    Fmi2Status, STATUS_KIND_DO_STEP, STATUS_KIND_LAST_SUCCESSFUL_TIME, STATUS_KIND_PENDING,
    STATUS_KIND_TERMINATED,
};
use crate::component::{Component, EventInfo};
use crate::info::{self, Info};
use crate::logging::{Category, Logger};
use crate::scalar::{type_mismatch, Access, Scalar, Setter};
use crate::snapshot::{self, OwnerOf};
use crate::state_table::{Func, Kind, State};
use crate::text::{fmt_real, range_text, type_name};
use crate::variant::{Accessor, Causality, StepError, Variability, Variable, Variant};

/// Tolerance for comparing communication points: 1 ns, or 1e-10 relative beyond 10 s.
/// Covers `t0 + n*h` versus `t += h` and nanosecond round trips; a real gap is far larger.
pub fn time_tolerance(t: f64) -> f64 {
    (1e-10 * t.abs()).max(1e-9)
}

/// Where the time stands to the next time event (Model Exchange).
enum Due {
    No,
    /// Within the tolerance of the event at this time [s]: Event Mode must execute it.
    Now(f64),
    /// Beyond it: the message that says so and what to do.
    Passed(String),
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

/// With the `panic-probe` feature (test builds only, never a shipped FMU), this debug-logging
/// category makes fmi2SetDebugLogging / fmi3SetDebugLogging panic inside the FMI guard, so a test
/// can show on each platform that a panic becomes an error status and not an abort.
#[cfg(feature = "panic-probe")]
pub const PANIC_PROBE: &str = "gimbal-panic-probe";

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

    /// The variable with value reference `vr`, if it has type `want`.
    fn lookup(&self, vr: u32, want: &str) -> Result<&'static Variable<V>, String> {
        let var = self.find(vr)?;
        if type_name(&var.access) != want {
            return Err(type_mismatch(vr, var, want));
        }
        Ok(var)
    }

    /// The variable with value reference `vr` and its accessors, if it has type `T` (the
    /// get/set path: no string comparison).
    fn lookup_as<T: Scalar>(
        &self,
        vr: u32,
    ) -> Result<(&'static Variable<V>, Access<V, T>), String> {
        self.access_of::<T>(vr)
            .ok_or_else(|| self.lookup_error::<T>(vr))
    }

    /// `lookup_as` without the message: two indexings and a match.
    #[inline]
    fn access_of<T: Scalar>(&self, vr: u32) -> Option<(&'static Variable<V>, Access<V, T>)> {
        let var = self.info.find(vr)?;
        Some((var, T::access(&var.access)?))
    }

    #[cold]
    fn lookup_error<T: Scalar>(&self, vr: u32) -> String {
        match self.find(vr) {
            Ok(var) => type_mismatch(vr, var, T::TYPE),
            Err(message) => message,
        }
    }

    fn find(&self, vr: u32) -> Result<&'static Variable<V>, String> {
        self.info
            .find(vr)
            .ok_or_else(|| format!("unknown value reference {vr}"))
    }

    /// The outputs up to date for a get of the output groups `groups`: all of them after a
    /// set (only those asked for, while on demand; the others are then behind), else the
    /// groups asked for that are behind.
    fn refresh_for(&mut self, groups: u32) {
        if self.d.outputs_stale {
            let all = Info::<V>::all_groups();
            self.d.model.release_inputs();
            if all != 0 && self.d.model.outputs_on_demand() {
                self.d.model.refresh_output_groups(groups);
                self.behind = all & !groups;
            } else {
                self.d.model.refresh_outputs();
                self.behind = 0;
            }
            self.d.outputs_stale = false;
        } else {
            self.catch_up(groups);
        }
    }

    /// Compute the groups of `groups` that are behind (with those they are computed from
    /// that are behind too), with the values they would have had since they fell behind.
    #[inline]
    fn catch_up(&mut self, groups: u32) {
        let due = groups & self.behind;
        if due != 0 {
            let todo = Info::<V>::with_sources(due) & self.behind;
            self.d.model.refresh_output_groups(todo);
            self.behind &= !todo;
        }
    }

    /// Every output group computed: before anything that could see or change what a group
    /// behind would show, other than a get or set (which know what they touch).
    fn settle(&mut self) {
        self.catch_up(self.behind);
    }

    /// After the variant stepped (or discarded): with output groups, all of them behind
    /// while on demand, else computed now; without, the variant computed its outputs.
    fn stepped(&mut self) {
        let all = Info::<V>::all_groups();
        if all == 0 {
            return;
        }
        self.d.model.release_inputs();
        if self.d.model.outputs_on_demand() {
            self.behind = all;
        } else {
            self.d.model.refresh_outputs();
            self.behind = 0;
        }
    }

    fn get<T: Scalar>(&mut self, vrs: &[u32], out: &mut [T::C]) -> Fmi2Status {
        if let Err(status) = self.check_state(T::GET) {
            return status;
        }
        let mut groups = 0;
        for &vr in vrs {
            if self.access_of::<T>(vr).is_none() {
                return self.fail(T::GET, &self.lookup_error::<T>(vr));
            }
            groups |= self.info.needs(vr);
        }
        self.refresh_for(groups);
        for (slot, &vr) in out.iter_mut().zip(vrs) {
            let (_, (get, _)) = self.access_of::<T>(vr).expect("checked above");
            *slot = get(&self.d.model).to_c();
        }
        Fmi2Status::OK
    }

    /// Why `value` may not be written to `vr` now, or its variable and setter: on the common
    /// path a lookup and a few compares; anything else goes through [`Self::check_settable`].
    #[inline]
    fn settable<T: Scalar>(
        &self,
        vr: u32,
        value: T,
    ) -> Result<(&'static Variable<V>, Setter<V, T>), String> {
        if let Some((var, (_, Some(set)))) = self.access_of::<T>(vr) {
            let writable = match var.causality {
                Causality::Input => true,
                Causality::Parameter => {
                    !(var.variability == Variability::Fixed && self.running())
                        && self.d.state != State::ContinuousTimeMode
                }
                Causality::Output | Causality::Local => false,
            };
            let in_range = value.number().is_none_or(|x| {
                x.is_finite()
                    && !var.min.is_some_and(|min| x < min)
                    && !var.max.is_some_and(|max| x > max)
            });
            if writable && in_range {
                return Ok((var, set));
            }
        }
        self.check_settable(vr, value)
    }

    /// [`Self::settable`]'s checks one by one, in their order, each with its message: the
    /// path of a refusal.
    #[cold]
    fn check_settable<T: Scalar>(
        &self,
        vr: u32,
        value: T,
    ) -> Result<(&'static Variable<V>, Setter<V, T>), String> {
        let (var, (_, set)) = self.lookup_as::<T>(vr)?;
        let name = var.name;
        let kind = match var.causality {
            Causality::Output => Some("an output"),
            Causality::Local => Some("a local variable"),
            Causality::Parameter | Causality::Input => None,
        };
        if let Some(kind) = kind {
            return Err(format!("'{name}' is {kind} and cannot be set"));
        }
        if var.causality == Causality::Parameter
            && var.variability == Variability::Fixed
            && self.running()
        {
            return Err(format!(
                "'{name}' is a fixed parameter: it can be set only before fmi2ExitInitializationMode"
            ));
        }
        if var.causality == Causality::Parameter && self.d.state == State::ContinuousTimeMode {
            return Err(format!(
                "'{name}' is a tunable parameter: in Model Exchange it changes only in Event Mode"
            ));
        }
        let set = set.ok_or_else(|| format!("'{name}' has no setter"))?;
        if let Some(x) = value.number() {
            if !x.is_finite() {
                return Err(format!("value {x} for '{name}' is not finite"));
            }
            if var.min.is_some_and(|min| x < min) || var.max.is_some_and(|max| x > max) {
                return Err(format!(
                    "value {} for '{name}' is outside {}",
                    fmt_real(x),
                    range_text(var.min, var.max)
                ));
            }
        }
        Ok((var, set))
    }

    /// Validate every element, then apply all; tunable parameters set between steps are
    /// checked by `V::check_tunable` and rolled back together on failure.
    fn set<T: Scalar>(&mut self, vrs: &[u32], values: &[T::C]) -> Fmi2Status {
        if let Err(status) = self.check_state(T::SET) {
            return status;
        }
        let mut tunable_between_steps = false;
        let mut only_inputs = true;
        for (&vr, &value) in vrs.iter().zip(values) {
            match self.settable(vr, T::from_c(value)) {
                Ok((var, _)) => {
                    tunable_between_steps |=
                        var.causality == Causality::Parameter && self.running();
                    only_inputs &= var.causality == Causality::Input;
                }
                Err(message) => return self.fail(T::SET, &message),
            }
        }
        // What the groups that read these variables showed before, kept for the FMU state:
        // the inputs they read, where the variant keeps them, else their values.
        let read = vrs.iter().fold(0, |m, &vr| m | self.info.read_by(vr)) & self.behind;
        let compute = if only_inputs && read != 0 {
            self.d.model.hold_inputs(read)
        } else {
            read
        };
        self.catch_up(compute);
        let backup = tunable_between_steps.then(|| self.d.model.clone());
        for (&vr, &value) in vrs.iter().zip(values) {
            let value = T::from_c(value);
            let set = self.access_of::<T>(vr).and_then(|(_, (_, set))| set);
            set.expect("validated above")(&mut self.d.model, value);
        }
        self.d.outputs_stale = true;
        if let Some(backup) = backup {
            if let Err(message) = self.d.model.check_tunable() {
                self.d.model = backup;
                return self.fail(T::SET, &format!("{message} (nothing was changed)"));
            }
        }
        Fmi2Status::OK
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

    fn set_debug_logging(&mut self, on: bool, categories: &[&CStr]) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::SetDebugLogging) {
            return status;
        }
        #[cfg(feature = "panic-probe")]
        if categories
            .iter()
            .any(|c| c.to_bytes() == PANIC_PROBE.as_bytes())
        {
            panic!("the panic probe was asked for");
        }
        match self.log.set_debug_logging(on, categories) {
            Ok(()) => Fmi2Status::OK,
            Err(message) => self.fail(Func::SetDebugLogging, &message),
        }
    }

    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Fmi2Status {
        let func = Func::SetupExperiment;
        if let Err(status) = self.check_state(func) {
            return status;
        }
        if !start.is_finite() {
            return self.fail(func, &format!("startTime {start} is not finite"));
        }
        if let Some(stop) = stop.filter(|&stop| !(stop.is_finite() && stop >= start)) {
            return self.fail(
                func,
                &format!("stopTime {stop} must be finite and >= startTime {start}"),
            );
        }
        if let Some(tol) = tolerance.filter(|&tol| !(tol.is_finite() && tol > 0.0)) {
            return self.fail(
                func,
                &format!("tolerance {tol} must be positive and finite"),
            );
        }
        self.d.start_time = start;
        self.d.time = start;
        self.d.stop_time = stop;
        self.d.model.setup_experiment(start, tolerance);
        self.event(|| format!("experiment: start {start}, stop {stop:?}, tolerance {tolerance:?}"));
        Fmi2Status::OK
    }

    fn enter_initialization_mode(&mut self) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::EnterInitializationMode) {
            return status;
        }
        self.d.state = State::InitializationMode;
        self.event(|| "entered initialization mode".into());
        Fmi2Status::OK
    }

    fn exit_initialization_mode(&mut self) -> Fmi2Status {
        let func = Func::ExitInitializationMode;
        if let Err(status) = self.check_state(func) {
            return status;
        }
        self.settle();
        match self.d.model.exit_initialization() {
            Ok(()) => {
                if self.d.kind == Kind::ModelExchange {
                    self.d.event_start = Some(Box::new(self.d.model.clone()));
                }
                self.d.state = match self.d.kind {
                    Kind::CoSimulation => State::StepComplete,
                    Kind::ModelExchange => State::EventMode,
                };
                self.d.time = self.d.start_time;
                self.d.last_event_time = self.d.start_time;
                self.d.outputs_stale = false;
                self.behind = 0;
                self.event(|| format!("initialized at t = {}", self.d.time));
                Fmi2Status::OK
            }
            Err(message) => {
                self.d.state = State::Error;
                self.fail(
                    func,
                    &format!(
                        "{message}; the instance is now in state Error (fmi2Reset to start over)"
                    ),
                )
            }
        }
    }

    fn terminate(&mut self) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::Terminate) {
            return status;
        }
        let t = self.d.time;
        let missed = match self.d.model.time_event() {
            Some(e) if self.d.kind == Kind::ModelExchange && t > e.time + e.tolerance => Some(e),
            _ => None,
        };
        self.d.state = State::Terminated;
        self.d.event_start = None;
        self.event(|| format!("terminated at t = {t}"));
        let Some(e) = missed else {
            return Fmi2Status::OK;
        };
        let n = ((t + e.tolerance - e.time) / e.period).floor() + 1.0;
        let last = e.time + (n - 1.0) * e.period;
        self.log.log(Category::StatusWarning, || {
            format!("fmi2Terminate: {n} samples at t_k = {} s .. {last} s were never executed: the importer ignored nextEventTime, so the outputs held the sample before t = {} s up to t = {t} s. Integrate to each nextEventTime, enter Event Mode there and call fmi2NewDiscreteStates / fmi3UpdateDiscreteStates (fmi2CompletedIntegratorStep reports a sample passed)", e.time, e.time)
        });
        Fmi2Status::Warning
    }

    fn reset(&mut self) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::Reset) {
            return status;
        }
        self.d = Dynamic::fresh(self.d.kind);
        self.behind = 0;
        self.event(|| "reset to the freshly instantiated state".into());
        Fmi2Status::OK
    }

    fn free_instance(&self) {
        self.event(|| "freed".into());
    }

    fn get_real(&mut self, vr: &[u32], value: &mut [f64]) -> Fmi2Status {
        self.get::<f64>(vr, value)
    }

    fn get_integer(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status {
        self.get::<i32>(vr, value)
    }

    fn get_boolean(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status {
        self.get::<bool>(vr, value)
    }

    fn set_real(&mut self, vr: &[u32], value: &[f64]) -> Fmi2Status {
        self.set::<f64>(vr, value)
    }

    fn set_integer(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status {
        self.set::<i32>(vr, value)
    }

    fn set_boolean(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status {
        self.set::<bool>(vr, value)
    }

    fn string_access(&mut self, func: Func, vrs: &[u32]) -> Fmi2Status {
        if let Err(status) = self.check_state(func) {
            return status;
        }
        match vrs.first() {
            None => Fmi2Status::OK,
            Some(&vr) => {
                let message = self
                    .lookup(vr, "String")
                    .err()
                    .expect("there are no String variables");
                self.fail(func, &message)
            }
        }
    }

    fn do_step(&mut self, t: f64, h: f64) -> Fmi2Status {
        let func = Func::DoStep;
        if let Err(status) = self.check_state(func) {
            return status;
        }
        let now = self.d.time;
        if !(h.is_finite() && h > 0.0) {
            return self.fail(
                func,
                &format!("communicationStepSize {h} must be positive and finite"),
            );
        }
        let tol = time_tolerance(now);
        if !t.is_finite() || (t - now).abs() > tol {
            return self.fail(
                func,
                &format!("currentCommunicationPoint {t} is not the FMU's time {now} (difference {:e}, tolerance {tol:e}): a step was skipped or repeated", t - now),
            );
        }
        // Start at the internal time, end where the importer expects: noise never accumulates.
        let end = t + h;
        if let Some(stop) = self
            .d
            .stop_time
            .filter(|&stop| end > stop + time_tolerance(stop))
        {
            return self.fail(
                func,
                &format!("the step to t = {end} passes the stop time {stop}"),
            );
        }
        if end <= now {
            return self.fail(
                func,
                &format!("the step from {t} by {h} does not advance the FMU's time {now}"),
            );
        }
        if let Err(message) = self.d.model.check_step(now, end - now) {
            return self.fail(func, &message);
        }
        match self.d.model.do_step(now, end - now) {
            Ok(()) => {
                self.stepped();
                self.d.time = end;
                self.d.outputs_stale = false;
                Fmi2Status::OK
            }
            Err(StepError::Discard {
                message,
                last_successful_time,
            }) => {
                self.stepped();
                self.d.state = State::StepFailed;
                self.d.time = last_successful_time;
                self.log.log(Category::StatusDiscard, || {
                    format!("fmi2DoStep: step from {now} to {end} discarded at t = {last_successful_time}: {message}")
                });
                Fmi2Status::Discard
            }
            Err(StepError::Error(message)) => {
                self.d.state = State::Error;
                self.fail(func, &format!("step from {now} to {end} failed: {message}; the instance is now in state Error"))
            }
        }
    }

    fn real_status(&mut self, kind: i32) -> Result<f64, Fmi2Status> {
        self.check_state(Func::GetRealStatus)?;
        match kind {
            STATUS_KIND_LAST_SUCCESSFUL_TIME => Ok(self.d.time),
            _ => Err(self.no_status(Func::GetRealStatus, kind)),
        }
    }

    fn boolean_status(&mut self, kind: i32) -> Result<bool, Fmi2Status> {
        self.check_state(Func::GetBooleanStatus)?;
        match kind {
            STATUS_KIND_TERMINATED => Ok(matches!(
                self.d.state,
                State::StepFailed | State::Terminated
            )),
            _ => Err(self.no_status(Func::GetBooleanStatus, kind)),
        }
    }

    fn no_status(&mut self, func: Func, kind: i32) -> Fmi2Status {
        if let Err(status) = self.check_state(func) {
            return status;
        }
        match (func, kind) {
            (Func::GetStatus, STATUS_KIND_DO_STEP)
            | (Func::GetStringStatus, STATUS_KIND_PENDING) => {
                self.log.log(Category::StatusDiscard, || {
                    format!(
                        "{}: no step is pending: fmi2DoStep completes before it returns",
                        func.name()
                    )
                });
                Fmi2Status::Discard
            }
            _ => self.fail(
                func,
                &format!("status kind {kind} is not available through this function"),
            ),
        }
    }

    fn get_state(&mut self) -> Result<Box<dyn Any>, Fmi2Status> {
        self.check_state(Func::GetFMUstate)?;
        self.settle();
        self.event(|| format!("FMU state taken at t = {}", self.d.time));
        Ok(Box::new(self.d.clone()))
    }

    fn set_state(&mut self, state: &dyn Any) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::SetFMUstate) {
            return status;
        }
        let Some(state) = state.downcast_ref::<Dynamic<V>>() else {
            return self.fail(
                Func::SetFMUstate,
                &format!(
                    "the FMU state was not taken from a {} instance",
                    V::MODEL_IDENTIFIER
                ),
            );
        };
        if state.kind != self.d.kind {
            return self.fail(
                Func::SetFMUstate,
                &format!(
                    "the FMU state was taken from a {:?} instance; this one is {:?}",
                    state.kind, self.d.kind
                ),
            );
        }
        self.d = state.clone();
        self.behind = 0;
        self.event(|| {
            format!(
                "FMU state restored: t = {}, state {:?}",
                self.d.time, self.d.state
            )
        });
        Fmi2Status::OK
    }

    fn free_state(&mut self) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::FreeFMUstate) {
            return status;
        }
        Fmi2Status::OK
    }

    fn serialize_state(&mut self, func: Func, state: &dyn Any) -> Result<Vec<u8>, Fmi2Status> {
        self.check_state(func)?;
        let state = state.downcast_ref::<Dynamic<V>>().ok_or_else(|| {
            self.fail(
                func,
                &format!(
                    "the FMU state was not taken from a {} instance",
                    V::MODEL_IDENTIFIER
                ),
            )
        })?;
        snapshot::encode(&self.info.guid, state).map_err(|message| self.fail(func, &message))
    }

    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<Box<dyn Any>, Fmi2Status> {
        let func = Func::DeSerializeFMUstate;
        self.check_state(func)?;
        let state: Dynamic<V> = snapshot::decode(&self.info.guid, bytes, self.owner_of)
            .map_err(|message| self.fail(func, &message))?;
        Ok(Box::new(state))
    }

    fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Fmi2Status {
        let func = Func::SetRealInputDerivatives;
        if !V::CAN_INTERPOLATE_INPUTS {
            return self.unsupported(
                func,
                "canInterpolateInputs=\"false\": inputs are held over a step",
            );
        }
        if let Err(status) = self.check_state(func) {
            return status;
        }
        self.settle();
        let mut names = Vec::with_capacity(vrs.len());
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let var = match self.lookup(vr, "Real") {
                Ok(var) => var,
                Err(message) => return self.fail(func, &message),
            };
            let problem = if var.causality != Causality::Input
                || var.variability != Variability::Continuous
            {
                Some(format!("'{}' is not a continuous Real input", var.name))
            } else if order != 1 {
                Some(format!("order {order} for '{}': only first derivatives are used (inputs are interpolated linearly)", var.name))
            } else if !value.is_finite() {
                Some(format!(
                    "derivative {value} for '{}' is not finite",
                    var.name
                ))
            } else {
                None
            };
            if let Some(message) = problem {
                return self.fail(func, &message);
            }
            names.push(var.name);
        }
        for (name, &value) in names.into_iter().zip(values) {
            if let Err(message) = self.d.model.set_input_derivative(name, value) {
                return self.fail(func, &message);
            }
        }
        Fmi2Status::OK
    }

    fn model_exchange_mode(&mut self, func: Func) -> Fmi2Status {
        if let Err(status) = self.check_state(func) {
            return status;
        }
        self.settle();
        match (func, self.due()) {
            (_, Due::Passed(message)) => return self.fail(func, &message),
            (Func::EnterEventMode, _) => {
                if self.d.state != State::EventMode {
                    self.d.event_start = Some(Box::new(self.d.model.clone()));
                }
                self.d.state = State::EventMode;
                self.d.last_event_time = self.d.time;
            }
            (Func::EnterContinuousTimeMode, Due::Now(tk)) => {
                let t = self.d.time;
                return self.fail(
                    func,
                    &format!("the time event at t = {tk} s is due at t = {t} s and has not been executed: call fmi2NewDiscreteStates / fmi3UpdateDiscreteStates first"),
                );
            }
            (Func::EnterContinuousTimeMode, Due::No) => {
                self.d.state = State::ContinuousTimeMode;
                self.d.event_start = None;
            }
            _ => return self.fail(func, "not a mode change"),
        }
        Fmi2Status::OK
    }

    fn new_discrete_states(&mut self) -> Result<EventInfo, Fmi2Status> {
        let func = Func::NewDiscreteStates;
        self.check_state(func)?;
        self.settle();
        if let Due::Passed(message) = self.due() {
            return Err(self.fail(func, &message));
        }
        let t = self.d.time;
        // Every update of the event recomputes it from its start on the inputs as set now, so
        // inputs changed after an earlier update of the same event count (a fixed point).
        let mut model = match &self.d.event_start {
            Some(start) => {
                let mut model = V::clone(start);
                copy_settable(&self.d.model, &mut model);
                model.set_time(t);
                model
            }
            None => self.d.model.clone(),
        };
        if let Err(message) = model.update_discrete_states(t) {
            return Err(self.enter_error(func, &message));
        }
        model.refresh_outputs();
        if self.d.outputs_stale {
            self.d.model.refresh_outputs();
        }
        let changed = self
            .info
            .outputs()
            .any(|(_, get)| get(&model).to_bits() != get(&self.d.model).to_bits());
        self.d.model = model;
        self.d.outputs_stale = false;
        self.behind = 0;
        let next_event_time = self.d.model.time_event().map(|e| e.time);
        self.event(|| {
            format!(
                "discrete update at t = {t}: outputs {}; next time event {next_event_time:?}",
                if changed {
                    "changed (update again)"
                } else {
                    "unchanged"
                }
            )
        });
        Ok(EventInfo {
            needed: changed,
            next_event_time,
        })
    }

    /// enterEventMode is the FMU's request for a step event, one the importer cannot know of
    /// (FMI 2.0.4 section 3.2.2, FMI 3.0 section 3.2.4). The FMUs have none: their only events
    /// are the samples, time events handed over as nextEventTime, which the importer enters at
    /// itself. So it is always false, also within the tolerance of a t_k: an importer that
    /// stops a rounding error short of t_k (OMSimulator 3.0's `time + maximumStepSize`), calls
    /// this before fmi2SetTime and never clears the flag inside its event loop would serve the
    /// same event forever. A step past t_k is still refused.
    fn completed_integrator_step(&mut self) -> Result<bool, Fmi2Status> {
        let func = Func::CompletedIntegratorStep;
        self.check_state(func)?;
        if let Due::Passed(message) = self.due() {
            return Err(self.fail(func, &message));
        }
        self.d.completed_steps = [self.d.completed_steps[1], self.d.time];
        Ok(false)
    }

    fn evaluate_discrete_states(&mut self) -> Fmi2Status {
        // Continuous-Time Mode and Event Mode of Model Exchange, Step Mode of Co-Simulation.
        let legal: &[State] = match self.d.kind {
            Kind::CoSimulation => &[State::StepComplete],
            Kind::ModelExchange => &[State::EventMode, State::ContinuousTimeMode],
        };
        if legal.contains(&self.d.state) {
            self.event(|| {
                "providesEvaluateDiscreteStates=\"false\": the call is ignored (the samples execute in Event Mode / fmi3DoStep)".into()
            });
            return Fmi2Status::OK;
        }
        let names: Vec<String> = legal.iter().map(|s| format!("{s:?}")).collect();
        self.fail(
            Func::NewDiscreteStates,
            &format!(
                "not allowed in state {:?} (allowed in: {}); a {:?} instance",
                self.d.state,
                names.join(", "),
                self.d.kind
            ),
        )
    }

    fn set_time(&mut self, t: f64) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::SetTime) {
            return status;
        }
        if !t.is_finite() {
            return self.fail(Func::SetTime, &format!("time {t} is not finite"));
        }
        let (event, step) = (self.d.last_event_time, self.d.completed_steps[0]);
        if t < event || t < step {
            let earliest = if event >= step {
                format!("the last Event Mode at t = {event} s")
            } else {
                format!("the second-to-last accepted integrator step (fmi2CompletedIntegratorStep) at t = {step} s")
            };
            return self.fail(
                Func::SetTime,
                &format!("time {t} s is before {earliest}: the FMU cannot go back past it by itself. To redo a step, take an FMU state (fmi2GetFMUstate / fmi3GetFMUState) before it and restore it (fmi2SetFMUstate / fmi3SetFMUState)"),
            );
        }
        self.settle();
        self.d.time = t;
        self.d.model.set_time(t);
        self.d.outputs_stale = true;
        Fmi2Status::OK
    }

    fn time(&mut self) -> Result<f64, Fmi2Status> {
        self.check_state(Func::GetReal)?;
        Ok(self.d.time)
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Fmi2Status {
        let func = Func::SetContinuousStates;
        if let Err(status) = self.check_state(func) {
            return status;
        }
        if let Err(message) = self.check_length(x.len()) {
            return self.fail(func, &message);
        }
        if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
            return self.fail(func, &format!("state value {bad} is not finite"));
        }
        self.settle();
        // The states are tried on a copy, so a refused vector leaves the instance as it was
        // (outputs, integrator and all).
        let mut candidate = self.d.model.clone();
        candidate.set_states(x);
        candidate.refresh_outputs();
        let mut dx = std::mem::take(&mut self.scratch);
        dx.resize(x.len(), 0.0);
        candidate.get_derivatives(&mut dx);
        let problem = self.non_finite_values(&candidate, x, &dx);
        self.scratch = dx;
        if let Some(message) = problem {
            return self.fail(func, &message);
        }
        self.d.model = candidate;
        self.d.outputs_stale = false;
        Fmi2Status::OK
    }

    fn get_vector(&mut self, func: Func, out: &mut [f64]) -> Fmi2Status {
        if let Err(status) = self.check_state(func) {
            return status;
        }
        if func == Func::GetEventIndicators {
            return if out.is_empty() {
                Fmi2Status::OK
            } else {
                self.fail(func, &format!("{} event indicators requested; this FMU has none (numberOfEventIndicators=0)", out.len()))
            };
        }
        if let Err(message) = self.check_length(out.len()) {
            return self.fail(func, &message);
        }
        self.settle();
        match func {
            Func::GetDerivatives => self.d.model.get_derivatives(out),
            Func::GetContinuousStates => self.d.model.get_states(out),
            Func::GetNominalsOfContinuousStates => self.d.model.nominals(out),
            _ => return self.fail(func, "not a state vector"),
        }
        Fmi2Status::OK
    }

    fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Fmi2Status {
        let func = Func::GetDirectionalDerivative;
        if self.d.kind == Kind::CoSimulation {
            return self.unsupported(
                func,
                "providesDirectionalDerivative=\"false\" for Co-Simulation",
            );
        }
        if let Err(status) = self.check_state(func) {
            return status;
        }
        self.settle();
        if self.d.state == State::EventMode {
            let sampled = unknowns.iter().find_map(|&vr| {
                V::variables().iter().find(|v| {
                    v.value_reference == vr
                        && v.causality == Causality::Output
                        && v.variability == Variability::Discrete
                })
            });
            if let Some(v) = sampled {
                return self.fail(
                    func,
                    &format!("'{}' is a sampled output: its partial derivatives at a sample (Event Mode) are not provided; call in Continuous-Time Mode, where it is held (its row is zero)", v.name),
                );
            }
        }
        match self
            .d
            .model
            .directional_derivative(unknowns, knowns, dv_known, dv_unknown)
        {
            Ok(()) => Fmi2Status::OK,
            Err(message) => self.fail(func, &message),
        }
    }
}

/// The values of every input and tunable parameter of `from` set into `to` (what the importer
/// may have set since `to` was taken), through the variable table.
fn copy_settable<V: Variant>(from: &V, to: &mut V) {
    let settable = V::variables().iter().filter(|v| {
        v.causality == Causality::Input
            || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
    });
    for v in settable {
        match v.access {
            Accessor::Real {
                get,
                set: Some(set),
            } => set(to, get(from)),
            Accessor::Integer {
                get,
                set: Some(set),
            } => set(to, get(from)),
            Accessor::Boolean {
                get,
                set: Some(set),
            } => set(to, get(from)),
            _ => {}
        }
    }
}

impl<V: Variant> Instance<V> {
    /// A discrete update failed: the instance goes to state Error.
    fn enter_error(&mut self, func: Func, message: &str) -> Fmi2Status {
        self.d.state = State::Error;
        self.fail(
            func,
            &format!("{message}; the instance is now in state Error"),
        )
    }

    /// FMI requires finite values of every variable: a finite state vector (such as f64::MIN
    /// in a LuGre bristle deflection) can still overflow the model to inf - inf. The message
    /// names the states `x` and the state derivatives (`dx`) and outputs of `model` that are
    /// not finite.
    fn non_finite_values(&self, model: &V, x: &[f64], dx: &[f64]) -> Option<String> {
        let states = V::CONTINUOUS_STATES;
        let finite = dx.iter().all(|v| v.is_finite())
            && self.info.outputs().all(|(_, get)| get(model).is_finite());
        if finite {
            return None;
        }
        let derivatives = states
            .iter()
            .zip(dx)
            .map(|(&(_, name), &value)| (name, value));
        let outputs = self.info.outputs().map(|(name, get)| (name, get(model)));
        let bad: Vec<String> = derivatives
            .chain(outputs)
            .filter(|(_, value)| !value.is_finite())
            .map(|(name, value)| format!("{name} = {value}"))
            .collect();
        let x: Vec<String> = states
            .iter()
            .zip(x)
            .map(|(&(name, _), &value)| format!("{name} = {}", fmt_real(value)))
            .collect();
        Some(format!(
            "the continuous states {} give {}: refused, the states keep their previous values (set states within the model's physical range)",
            x.join(", "),
            bad.join(", ")
        ))
    }

    /// Where the current time stands to the variant's next time event.
    fn due(&self) -> Due {
        let t = self.d.time;
        match self.d.model.time_event() {
            Some(e) if t > e.time + e.tolerance => Due::Passed(format!(
                "the time event at t = {} s (the nextEventTime given) was passed: the FMU is at t = {t} s. Restore an FMU state taken before it (fmi2SetFMUstate / fmi3SetFMUState) and integrate to t = {} s, then enter Event Mode there",
                e.time, e.time
            )),
            Some(e) if t >= e.time - e.tolerance => Due::Now(e.time),
            _ => Due::No,
        }
    }

    /// A state vector of `n` elements is what the variant has.
    fn check_length(&self, n: usize) -> Result<(), String> {
        let want = V::CONTINUOUS_STATES.len();
        if n == want {
            Ok(())
        } else {
            Err(format!(
                "nx = {n}, but this FMU has {want} continuous states"
            ))
        }
    }
}
