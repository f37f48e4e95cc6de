//! `GimbalClosedLoop`: plant and controller in one FMU, the controller sampled exactly at
//! t_k whatever communication step the importer takes.

use super::rows::{self, CarrierInputs, ControllerSide, Gravity, PlantSide};
use super::{check_samples, check_plant, discard, effective_rtol, not_initialized, DEFAULT_EXPERIMENT};
use crate::variant::{DefaultExperiment, StepError, Variable, Variant};
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{measure, ClosedLoop, References, SampledController};
use gimbal_model::controller::{Command, ControllerParams};
use gimbal_model::params::PlantParams;
use gimbal_model::plant::{Plant, PlantOutputs, DEFAULT_RTOL};
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GimbalClosedLoop {
    plant_params: PlantParams,
    controller_params: ControllerParams,
    rtol: f64,
    setup_tolerance: Option<f64>,
    start_time: f64,
    refs: References,
    carrier: CarrierState,
    /// The running loop, from fmi2ExitInitializationMode on.
    live: Option<ClosedLoop>,
    outputs: PlantOutputs,
    command: Command,
}

impl Default for GimbalClosedLoop {
    fn default() -> Self {
        let plant_params = PlantParams::default();
        Self {
            plant_params,
            controller_params: ControllerParams::default(),
            rtol: DEFAULT_RTOL,
            setup_tolerance: None,
            start_time: 0.0,
            refs: References::default(),
            carrier: CarrierState::at_rest(plant_params.g),
            live: None,
            outputs: PlantOutputs::default(),
            command: Command::default(),
        }
    }
}

impl CarrierInputs for GimbalClosedLoop {
    fn carrier(&self) -> &CarrierState {
        &self.carrier
    }
    fn carrier_mut(&mut self) -> &mut CarrierState {
        &mut self.carrier
    }
}

impl PlantSide for GimbalClosedLoop {
    fn plant_params(&self) -> &PlantParams {
        &self.plant_params
    }
    fn plant_params_mut(&mut self) -> &mut PlantParams {
        &mut self.plant_params
    }
    fn plant_outputs(&self) -> &PlantOutputs {
        &self.outputs
    }
    fn rtol(&self) -> f64 {
        self.rtol
    }
    fn rtol_mut(&mut self) -> &mut f64 {
        &mut self.rtol
    }
}

impl ControllerSide for GimbalClosedLoop {
    fn controller_params(&self) -> &ControllerParams {
        &self.controller_params
    }
    fn controller_params_mut(&mut self) -> &mut ControllerParams {
        &mut self.controller_params
    }
    fn command(&self) -> &Command {
        &self.command
    }
    fn references(&self) -> &References {
        &self.refs
    }
    fn references_mut(&mut self) -> &mut References {
        &mut self.refs
    }
}

impl Gravity for GimbalClosedLoop {
    fn g(&self) -> f64 {
        self.plant_params.g
    }
    /// One `g` for the plant's gravity and the controller's accelerometer scaling.
    fn set_g(&mut self, g: f64) {
        self.plant_params.g = g;
        self.controller_params.g = g;
    }
}

static VARIABLES: LazyLock<Vec<Variable<GimbalClosedLoop>>> = LazyLock::new(|| {
    let mut v = rows::reference_inputs();
    v.extend(rows::acceleration_inputs());
    v.extend(rows::rotation_inputs());
    v.extend(rows::plant_outputs());
    v.extend(rows::controller_outputs());
    v.extend(rows::plant_parameters());
    v.extend(rows::controller_parameters());
    v.push(rows::gravity());
    v
});

impl Variant for GimbalClosedLoop {
    const MODEL_IDENTIFIER: &'static str = "GimbalClosedLoop";
    const DESCRIPTION: &'static str =
        "Stabilized Az-El double gimbal: plant and sampled rate controller with accelerometer feedforward, sampled exactly inside";

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn default_experiment() -> DefaultExperiment {
        DEFAULT_EXPERIMENT
    }

    fn documentation_html() -> &'static str {
        include_str!("doc/closed_loop.html")
    }

    fn setup_experiment(&mut self, start_time: f64, tolerance: Option<f64>) {
        self.start_time = start_time;
        self.setup_tolerance = tolerance;
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        check_plant(&self.plant_params)?;
        let mut live =
            ClosedLoop::new(self.plant_params, self.controller_params, self.start_time, &self.refs, &self.carrier);
        live.plant_mut().set_rtol(effective_rtol(self.rtol, self.setup_tolerance));
        self.live = Some(live);
        self.refresh_outputs();
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        match &self.live {
            Some(live) => {
                self.outputs = live.plant().outputs(&self.carrier);
                self.command = *live.command();
            }
            None => {
                // Initialization Mode: the initial state and the sample at t_0 that
                // ExitInitializationMode will execute.
                let plant = Plant::new(self.plant_params, self.start_time, &self.carrier);
                self.outputs = plant.outputs(&self.carrier);
                let m = measure(&self.outputs, &self.carrier, &self.refs);
                self.command = *SampledController::new(self.controller_params, self.start_time, &m).command();
            }
        }
    }

    fn check_step(&self, _t: f64, h: f64) -> Result<(), String> {
        check_samples(h, self.controller_params.t_sample)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let live = self.live.as_mut().ok_or_else(not_initialized)?;
        live.controller_mut().params = self.controller_params;
        // Bounded work: ClosedLoop::advance stops after DEFAULT_MAX_STEPS_PER_ADVANCE
        // integrator steps over all the samples of the step.
        let result = live.advance(t + h, &self.refs, &Held(self.carrier));
        self.refresh_outputs();
        result.map_err(discard)
    }
}
