//! Co-Simulation: the step, the status queries and the inputs' derivatives.

use super::{time_tolerance, Instance};
use crate::abi::{
    Fmi2Status, STATUS_KIND_DO_STEP, STATUS_KIND_LAST_SUCCESSFUL_TIME, STATUS_KIND_PENDING,
    STATUS_KIND_TERMINATED,
};
use crate::component::{CoSimulation, Component};
use crate::logging::Category;
use crate::state_table::{Func, State};
use crate::variant::{Causality, StepError, Variability, Variant};

impl<V: Variant> CoSimulation for Instance<V> {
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
}
