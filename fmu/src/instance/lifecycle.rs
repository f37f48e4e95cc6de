//! Debug logging and the life of an instance, common to both interfaces: setup,
//! initialization, termination, reset, free.

use std::ffi::CStr;

use super::{Dynamic, Instance};
use crate::abi::Fmi2Status;
use crate::component::{Component, Lifecycle};
use crate::logging::Category;
use crate::state_table::{Func, Kind, State};
use crate::variant::Variant;

/// With the `panic-probe` feature (test builds only, never a shipped FMU), this debug-logging
/// category makes fmi2SetDebugLogging / fmi3SetDebugLogging panic inside the FMI guard, so a test
/// can show on each platform that a panic becomes an error status and not an abort.
#[cfg(feature = "panic-probe")]
pub const PANIC_PROBE: &str = "gimbal-panic-probe";

impl<V: Variant> Lifecycle for Instance<V> {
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
}
