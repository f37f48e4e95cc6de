//! `GimbalPlant`: the double gimbal alone, driven by motor voltages and the carrier's motion.

use super::rows::{self, CarrierInputs, Gravity, PlantSide};
use super::{check_plant, discard, effective_rtol, not_initialized, DEFAULT_EXPERIMENT};
use crate::variant::{DefaultExperiment, StepError, Variable, Variant};
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::params::PlantParams;
use gimbal_model::plant::{Plant, PlantOutputs, Voltages, DEFAULT_RTOL};
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GimbalPlant {
    params: PlantParams,
    rtol: f64,
    setup_tolerance: Option<f64>,
    start_time: f64,
    u: Voltages,
    carrier: CarrierState,
    /// The running plant, from fmi2ExitInitializationMode on.
    plant: Option<Plant>,
    outputs: PlantOutputs,
}

impl Default for GimbalPlant {
    fn default() -> Self {
        let params = PlantParams::default();
        Self {
            params,
            rtol: DEFAULT_RTOL,
            setup_tolerance: None,
            start_time: 0.0,
            u: Voltages::default(),
            carrier: CarrierState::at_rest(params.g),
            plant: None,
            outputs: PlantOutputs::default(),
        }
    }
}

impl CarrierInputs for GimbalPlant {
    fn carrier(&self) -> &CarrierState {
        &self.carrier
    }
    fn carrier_mut(&mut self) -> &mut CarrierState {
        &mut self.carrier
    }
}

impl PlantSide for GimbalPlant {
    fn plant_params(&self) -> &PlantParams {
        &self.params
    }
    fn plant_params_mut(&mut self) -> &mut PlantParams {
        &mut self.params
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

impl Gravity for GimbalPlant {
    fn g(&self) -> f64 {
        self.params.g
    }
    fn set_g(&mut self, g: f64) {
        self.params.g = g;
    }
}

static VARIABLES: LazyLock<Vec<Variable<GimbalPlant>>> = LazyLock::new(|| {
    let mut v = vec![
        rows::input("u_az", 1, "V", "Azimuth motor voltage", |m: &GimbalPlant| m.u.az, |m, x| m.u.az = x),
        rows::input("u_el", 2, "V", "Elevation motor voltage", |m: &GimbalPlant| m.u.el, |m, x| m.u.el = x),
    ];
    v.extend(rows::acceleration_inputs());
    v.extend(rows::rotation_inputs());
    v.extend(rows::plant_outputs());
    v.extend(rows::plant_parameters());
    v.push(rows::gravity());
    v
});

impl Variant for GimbalPlant {
    const MODEL_IDENTIFIER: &'static str = "GimbalPlant";
    const DESCRIPTION: &'static str =
        "Az-El double gimbal with DC direct drives, LuGre friction and static mass unbalance, driven by motor voltages and carrier motion";

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn default_experiment() -> DefaultExperiment {
        DEFAULT_EXPERIMENT
    }

    fn documentation_html() -> &'static str {
        include_str!("doc/plant.html")
    }

    fn setup_experiment(&mut self, start_time: f64, tolerance: Option<f64>) {
        self.start_time = start_time;
        self.setup_tolerance = tolerance;
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        check_plant(&self.params)?;
        let mut plant = Plant::new(self.params, self.start_time, &self.carrier);
        plant.set_rtol(effective_rtol(self.rtol, self.setup_tolerance));
        self.plant = Some(plant);
        self.refresh_outputs();
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        self.outputs = match &self.plant {
            Some(p) => p.outputs(&self.carrier),
            // Initialization Mode: the state the plant will start from.
            None => Plant::new(self.params, self.start_time, &self.carrier).outputs(&self.carrier),
        };
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let plant = self.plant.as_mut().ok_or_else(not_initialized)?;
        let result = plant.advance(t + h, self.u, &Held(self.carrier));
        self.refresh_outputs();
        result.map_err(discard)
    }
}
