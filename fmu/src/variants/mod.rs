//! The three FMUs of the interface contract, each a [`Variant`](crate::variant::Variant) of
//! the one generic FMI layer:
//! [`GimbalPlant`], [`GimbalController`] and [`GimbalClosedLoop`].

mod closed_loop;
mod controller;
mod plant;
mod rows;
mod state_space;

pub use closed_loop::GimbalClosedLoop;
pub use controller::GimbalController;
pub use plant::GimbalPlant;

use crate::variant::{DefaultExperiment, StepError, TimeEvent};
use gimbal_model::closed_loop::SampledController;
use gimbal_model::controller::Measurements;
use gimbal_model::integrator::SolverError;

/// Every variant `fmi2Instantiate` accepts, found by GUID (declared in the crate root).
pub use crate::VARIANTS;

/// 10 s at the controller's 5 ms period, the paper's run length.
const DEFAULT_EXPERIMENT: DefaultExperiment = DefaultExperiment {
    start_time: 0.0,
    stop_time: 10.0,
    tolerance: gimbal_model::plant::DEFAULT_RTOL,
    step_size: 0.005,
};

/// The most controller samples one fmi2DoStep executes (5000 s at the default 5 ms period).
/// Without a bound a huge step (h = 1e6 s with T_sample = 1e-6 s, or any h when the step is
/// unbounded) loops for hours: the FMU must answer, so such a step is refused up front.
pub const MAX_SAMPLES_PER_DO_STEP: f64 = 1e6;

/// `Variant::check_step` of the variants with a controller.
fn check_samples(h: f64, t_sample: f64) -> Result<(), String> {
    let n = h / t_sample;
    if n > MAX_SAMPLES_PER_DO_STEP {
        Err(format!(
            "communicationStepSize {h} s spans {n:.3e} controller samples (T_sample = {t_sample} s); one fmi2DoStep executes at most {MAX_SAMPLES_PER_DO_STEP:e}: take smaller steps"
        ))
    } else {
        Ok(())
    }
}

/// The Model Exchange discrete update of the variants with a controller: every sample due at
/// `t`, as many as one fmi2DoStep may execute at most.
fn run_samples(c: &mut SampledController, t: f64, m: &Measurements) -> Result<(), String> {
    if c.run_through(t, m, MAX_SAMPLES_PER_DO_STEP as u64) {
        Ok(())
    } else {
        Err(format!(
            "more than {MAX_SAMPLES_PER_DO_STEP:e} controller samples fall on t = {t} s: the time axis cannot resolve T_sample = {} s there; start nearer to 0 or sample slower",
            c.controller().params.t_sample
        ))
    }
}

/// The Model Exchange time event of the variants with a controller: the next sample
/// t_k = t_0 + k T_sample, from the sample counter.
fn next_sample_event(c: &SampledController) -> TimeEvent {
    let (time, tolerance) = c.next_sample();
    TimeEvent {
        time,
        tolerance,
        period: c.period(),
    }
}

/// A solver failure as a step discard at the time the integrator reached.
fn discard((t, e): (f64, SolverError)) -> StepError {
    StepError::Discard {
        message: format!("{e}; the step is discarded at t = {t} s"),
        last_successful_time: t,
    }
}

/// The error for a step before initialization (the layer's state table prevents it).
fn not_initialized() -> StepError {
    StepError::Error("doStep before fmi2ExitInitializationMode".into())
}
