//! Model Exchange: the mode changes, the discrete update of an event (a fixed point from the
//! event's start), fmi2SetTime and the continuous states, and where the time stands to the
//! next time event.

use super::Instance;
use crate::abi::Fmi2Status;
use crate::component::{Component, EventInfo, ModelExchange};
use crate::state_table::{Func, Kind, State};
use crate::text::fmt_real;
use crate::variant::{Accessor, Causality, Variability, Variant};

/// Where the time stands to the next time event (Model Exchange).
enum Due {
    No,
    /// Within the tolerance of the event at this time [s]: Event Mode must execute it.
    Now(f64),
    /// Beyond it: the message that says so and what to do.
    Passed(String),
}

impl<V: Variant> ModelExchange for Instance<V> {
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
            let want = V::EVENT_INDICATORS.len();
            if out.len() != want {
                return self.fail(
                    func,
                    &format!("ni = {} event indicators requested, but this FMU has {want} (numberOfEventIndicators)", out.len()),
                );
            }
            self.settle();
            for (z, get) in out.iter_mut().zip(self.info.event_indicators()) {
                *z = get(&self.d.model);
            }
            return Fmi2Status::OK;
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
