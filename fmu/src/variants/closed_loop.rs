//! `GimbalClosedLoop`: plant and controller in one FMU, the controller sampled exactly at
//! t_k whatever communication step the importer takes.

use super::rows::{self, row, AircraftPart, ControllerPart, PlantPart};
use super::{check_samples, discard, not_initialized, DEFAULT_EXPERIMENT};
use crate::variant::{DefaultExperiment, StepError, Variable, Variant};
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{measure, ClosedLoop, SampledController};
use gimbal_model::controller::Measurements;
use gimbal_model::plant::Plant;
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GimbalClosedLoop {
    plant: PlantPart,
    controller: ControllerPart,
    start_time: f64,
    carrier: CarrierState,
    aircraft: AircraftPart,
    /// The running loop, from fmi2ExitInitializationMode on.
    live: Option<ClosedLoop>,
}

impl Default for GimbalClosedLoop {
    fn default() -> Self {
        let plant = PlantPart::default();
        Self {
            carrier: CarrierState::at_rest(plant.params.g),
            aircraft: AircraftPart::at_rest(plant.params.g),
            plant,
            controller: ControllerPart::default(),
            start_time: 0.0,
            live: None,
        }
    }
}

static VARIABLES: LazyLock<Vec<Variable<GimbalClosedLoop>>> = LazyLock::new(|| {
    type L = GimbalClosedLoop;
    let mut v = Vec::from(rows::reference_inputs!(L));
    v.extend(rows::acceleration_inputs!(L));
    v.extend(rows::rotation_inputs!(L));
    v.extend(rows::aircraft_inputs!(L));
    v.push(rows::bus_input!(L));
    v.extend(rows::plant_outputs!(L));
    // The voltages are the controller's, inside; u_bus clips a held voltage it has fallen
    // below since the last sample.
    v.extend(rows::power_outputs!(L, ["u_bus"], ["u_bus"], ["u_bus"]));
    v.extend(rows::controller_outputs!(L));
    v.extend(rows::plant_parameters!(L));
    v.extend(rows::drive_parameters!(L));
    v.extend(rows::controller_parameters!(L));
    v.extend(rows::sensor_parameters!(L));
    v.extend(rows::sensor_bandwidth_parameters!(L));
    v.extend(rows::mount_parameters!(L));
    // One g for the plant's gravity and the controller's accelerometer scaling.
    v.push(row!(L; parameter "g", 280, fixed, "m/s2", [0.0, 100.0], get |v| v.plant.params.g, set |v, x| { v.plant.params.g = x; v.controller.params.g = x }, rows::G));
    v
});

impl Variant for GimbalClosedLoop {
    const MODEL_IDENTIFIER: &'static str = "GimbalClosedLoop";
    const DESCRIPTION: &'static str =
        "Stabilized Az-El double gimbal: plant and sampled rate controller with accelerometer feedforward, sampled exactly inside";

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    const DEFAULT_EXPERIMENT: DefaultExperiment = DEFAULT_EXPERIMENT;

    const DOCUMENTATION_HTML: &'static str = concat!(
        include_str!("doc/closed_loop.html"),
        include_str!("doc/aircraft.html"),
        include_str!("doc/power.html")
    );

    fn setup_experiment(&mut self, start_time: f64, tolerance: Option<f64>) {
        self.start_time = start_time;
        self.plant.setup_tolerance = tolerance;
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.plant.params.validate()?;
        let mut live = ClosedLoop::on_bus(
            self.plant.params,
            self.controller.params,
            self.start_time,
            &self.controller.refs,
            &self.aircraft.base(&self.carrier),
            self.aircraft.u_bus,
        )?;
        live.plant_mut().set_rtol(self.plant.effective_rtol());
        self.live = Some(live);
        self.refresh_outputs();
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        let carrier = self.aircraft.base(&self.carrier);
        match &self.live {
            Some(live) => {
                self.plant.outputs = live.plant().outputs(&carrier);
                self.controller.show(live.command(), live.controller());
                let u = live.controller_voltages();
                self.plant.show_power(live.plant(), u, &self.aircraft);
            }
            None => {
                // Initialization Mode: the initial state and the sample at t_0 that
                // ExitInitializationMode will execute.
                let plant = Plant::new(self.plant.params, self.start_time, &carrier);
                self.plant.outputs = plant.outputs(&carrier);
                let m = Measurements {
                    u_bus: self.aircraft.u_bus,
                    ..measure(plant.state(), &carrier, &self.controller.refs)
                };
                let c = SampledController::new(self.controller.params, self.start_time, &m);
                self.controller.show(c.command(), c.controller());
                self.plant.show_power(&plant, c.voltages(), &self.aircraft);
            }
        }
        self.plant.show_line_of_sight(&carrier, &self.aircraft);
    }

    /// The plant's outputs as in `GimbalPlant`; the sample at t_0 reads the gyros and encoders
    /// from the initial state (parameters), so its voltages depend on the references and, for
    /// the feedforwards, the accelerometer. The estimates are the given coefficients at t_0 (the
    /// vibration level starts at zero, so the first sample never adapts).
    fn initial_dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        use rows::{ACCELEROMETER_AZ as A_AZ, ACCELEROMETER_EL as A_EL};
        Some(match unknown {
            "u_fb_az" => vec!["omega_az_ref"],
            "u_az" => [&A_AZ[..], &["omega_az_ref", "u_bus"]].concat(),
            "u_fb_el" => vec!["omega_el_ref"],
            "u_ff_el" => A_EL.to_vec(),
            "u_el" => [&A_EL[..], &["omega_el_ref", "u_bus"]].concat(),
            "u_ff_az" => A_AZ.to_vec(),
            n if n.ends_with("_hat") => vec![],
            _ => return super::GimbalPlant::initial_dependencies(unknown),
        })
    }

    fn check_step(&self, _t: f64, h: f64) -> Result<(), String> {
        check_samples(h, self.controller.params.t_sample)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let live = self.live.as_mut().ok_or_else(not_initialized)?;
        live.controller_mut().params = self.controller.params;
        live.set_bus_voltage(self.aircraft.u_bus)
            .map_err(StepError::Error)?;
        // Bounded work: ClosedLoop::advance stops after DEFAULT_MAX_STEPS_PER_ADVANCE
        // integrator steps over all the samples of the step.
        let carrier = self.aircraft.base(&self.carrier);
        let result = live.advance(t + h, &self.controller.refs, &Held(carrier));
        self.refresh_outputs();
        result.map_err(discard)
    }
}
