//! `GimbalController`: the sampled rate controller with acceleration feedforward alone.
//! In doStep(t, h) it executes every sample t_k in [t, t+h) on the inputs as set, the sample at
//! t_0 included (fmi2ExitInitializationMode only previews it). Under Model Exchange each t_k is
//! a time event (no continuous states): the sample executes in Event Mode at t_k on the inputs
//! as set then, t_0's in the event iteration after initialization, as the first doStep does.

use super::rows::{self, row, AircraftPart, ControllerPart};
use super::state_space;
use super::{check_samples, next_sample_event, not_initialized, run_samples, DEFAULT_EXPERIMENT};
use crate::variant::{DefaultExperiment, StepError, TimeEvent, Variable, Variant};
use gimbal_model::carrier::CarrierState;
use gimbal_model::closed_loop::SampledController;
use gimbal_model::controller::Measurements;
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;

/// The gyro and encoder inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Sensors {
    omega_az: f64,
    omega_el: f64,
    /// The payload's cross-elevation gyro (read in place of omega_az with gyro_placement 1).
    omega_los_xel: f64,
    psi: f64,
    theta: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GimbalController {
    controller: ControllerPart,
    start_time: f64,
    sensors: Sensors,
    /// a_B, and w_B (read by the pointing loop, modes 1-3).
    carrier: CarrierState,
    /// The accelerometer reads the base's motion as the plant sees it.
    aircraft: AircraftPart,
    /// The running controller, from fmi2ExitInitializationMode on.
    live: Option<SampledController>,
}

impl Default for GimbalController {
    fn default() -> Self {
        let controller = ControllerPart::default();
        Self {
            carrier: CarrierState::at_rest(controller.params.g),
            aircraft: AircraftPart::at_rest(controller.params.g),
            controller,
            start_time: 0.0,
            sensors: Sensors::default(),
            live: None,
        }
    }
}

impl GimbalController {
    fn measurements(&self) -> Measurements {
        let s = self.sensors;
        let base = self.aircraft.base(&self.carrier);
        Measurements {
            omega_az: s.omega_az,
            omega_el: s.omega_el,
            omega_los_xel: s.omega_los_xel,
            psi: s.psi,
            theta: s.theta,
            a_b: base.a_b,
            omega_az_ref: self.controller.refs.omega_az,
            omega_el_ref: self.controller.refs.omega_el,
            u_bus: self.aircraft.u_bus,
            aim: self.controller.references(&self.aircraft).aim,
            w_b: base.w_b,
        }
    }
}

impl GimbalController {
    /// The controller at t_0, its sample at t_0 previewed on the current inputs, not executed.
    fn preview(&self) -> SampledController {
        SampledController::with_preview(
            self.controller.params,
            self.start_time,
            &self.measurements(),
        )
    }
}

static VARIABLES: LazyLock<Vec<Variable<GimbalController>>> = LazyLock::new(|| {
    type C = GimbalController;
    let mut v = vec![
        row!(C; input "omega_az", 104, "rad/s", .sensors.omega_az, "Azimuth gyro: inertial rate"),
        row!(C; input "omega_el", 105, "rad/s", .sensors.omega_el, "Elevation gyro: inertial rate"),
        row!(C; input "psi", 100, "rad", .sensors.psi, "Azimuth encoder"),
        row!(C; input "theta", 101, "rad", .sensors.theta, "Elevation encoder"),
        row!(C; input "omega_los_xel", 533, "rad/s", .sensors.omega_los_xel, "Cross-elevation gyro on the payload, read in place of omega_az with gyro_placement 1 (the plant's omega_los_xel)"),
    ];
    v.extend(rows::acceleration_inputs!(C));
    v.extend(rows::rotation_inputs!(C));
    v.extend(rows::aircraft_inputs!(C));
    v.push(rows::bus_input!(C));
    v.extend(rows::reference_inputs!(C));
    v.extend(rows::nav_attitude_inputs!(C));
    v.extend(rows::pointing_inputs!(C));
    v.extend(rows::controller_outputs!(C));
    v.extend(rows::pointing_outputs!(C));
    v.extend(rows::controller_parameters!(C));
    // Noise, bias and quantization only: its inputs arrive sampled, so no bandwidth.
    v.extend(rows::sensor_parameters!(C));
    v.push(row!(C; parameter "g", 280, fixed, "m/s2", [0.0, 100.0], .controller.params.g, rows::G));
    v.extend(rows::mount_parameters!(C));
    v.extend(rows::pointing_parameters!(C));
    // The travel the pointing loop keeps to (the plant's end stops).
    v.push(row!(C; parameter "theta_min", 606, fixed, "rad", [-1e3, 1e3], .controller.params.pointing.theta_min, rows::THETA_MIN));
    v.push(row!(C; parameter "theta_max", 607, fixed, "rad", [-1e3, 1e3], .controller.params.pointing.theta_max, rows::THETA_MAX));
    v
});

impl Variant for GimbalController {
    const MODEL_IDENTIFIER: &'static str = "GimbalController";
    const DESCRIPTION: &'static str =
        "Sampled inertial rate controller (PI per axis, anti-windup) with accelerometer feedforward of the unbalance of both axes, optionally adaptive";

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    const DEFAULT_EXPERIMENT: DefaultExperiment = DEFAULT_EXPERIMENT;

    const DOCUMENTATION_HTML: &'static str = concat!(
        include_str!("doc/controller.html"),
        include_str!("doc/aircraft.html"),
        include_str!("doc/pointing.html"),
        include_str!("doc/power.html")
    );

    fn setup_experiment(&mut self, start_time: f64, _tolerance: Option<f64>) {
        self.start_time = start_time;
    }

    /// The outputs show a preview of the sample at t_0 on the inputs of Initialization Mode;
    /// the first doStep executes that sample on the inputs as set then (interface contract,
    /// controller-only FMU), so a master that sets the sensor inputs only before each doStep
    /// gets the same first sample as one that also sets them here.
    fn exit_initialization(&mut self) -> Result<(), String> {
        self.controller.params.pointing.validate()?;
        let c = self.preview();
        self.controller.show(c.command(), c.controller());
        self.live = Some(c);
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        if self.live.is_none() {
            // Initialization Mode: the preview of the sample at t_0 on the inputs as they are.
            let c = self.preview();
            self.controller.show(c.command(), c.controller());
        }
    }

    /// The preview of the sample at t_0: each voltage from the gyro and reference of its axis
    /// and the bus voltage it saturates to, each feedforward (any ff_mode) from the encoders and the accelerometer (the azimuth's from
    /// its horizontal components); the estimates are the given coefficients until the first
    /// sample executes.
    fn initial_dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        let ff = [&["psi", "theta"][..], &rows::ACCELEROMETER_EL].concat();
        // Eq 7: the azimuth's torque plane is horizontal, a_B_z makes no azimuth torque.
        let ff_az = [&["psi", "theta"][..], &rows::ACCELEROMETER_AZ].concat();
        // The pointing loop's references (modes 1-3): the encoders, the command, the
        // navigation, the target and the base's rate (C ac_w in the aircraft frame).
        // The elevation's reference reads (R_B^A w_B)_y, the azimuth's also w_Bz.
        let rates = ["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"];
        // Joint space: the azimuth's command is psi_cmd, the elevation's theta_cmd.
        let refs = [
            &["pointing_mode", "psi", "theta"][..],
            rows::POINTING_REALS.split_at(2).1,
            &rates,
        ]
        .concat();
        let fb_az = [
            &[
                "omega_az",
                "omega_los_xel",
                "omega_az_ref",
                "psi_cmd",
                "w_B_z",
            ][..],
            &refs,
        ]
        .concat();
        let fb_el = [&["omega_el", "omega_el_ref", "theta_cmd"][..], &refs].concat();
        let dedup = |v: Vec<&'static str>| {
            let mut out: Vec<&'static str> = Vec::with_capacity(v.len());
            for n in v {
                if !out.contains(&n) {
                    out.push(n);
                }
            }
            out
        };
        Some(match unknown {
            "u_fb_az" => fb_az,
            "u_az" => dedup([&ff_az[..], &fb_az, &["u_bus"]].concat()),
            "u_fb_el" => fb_el,
            "u_ff_el" => ff,
            "u_el" => dedup([&ff[..], &fb_el, &["u_bus"]].concat()),
            "u_ff_az" => ff_az,
            "point_error" | "point_error_el" | "point_error_xel" => [
                &["pointing_mode", "psi", "theta"][..],
                &rows::POINTING_GEOMETRY,
            ]
            .concat(),
            "target_range" => rows::TARGET_RANGE_READS.to_vec(),
            n if n.ends_with("_hat") => vec![],
            _ => return None,
        })
    }

    /// What a sample reads in Event Mode: each voltage what its preview does, each axis'
    /// estimates what its voltage does (constant in Continuous-Time Mode: zero rows there).
    fn dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        match unknown {
            n if n.starts_with("ff_el_") => Self::initial_dependencies("u_el"),
            n if n.starts_with("ff_az_") => Self::initial_dependencies("u_az"),
            n => Self::initial_dependencies(n),
        }
    }

    fn check_step(&self, _t: f64, h: f64) -> Result<(), String> {
        check_samples(h, self.controller.params.t_sample)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let m = self.measurements();
        let c = self.live.as_mut().ok_or_else(not_initialized)?;
        c.controller_mut().params = self.controller.params;
        c.run_until(t + h, &m);
        self.controller.show(c.command(), c.controller());
        Ok(())
    }

    const MODEL_EXCHANGE: bool = true;
    const TIME_EVENTS: bool = true;

    /// Continuous-Time Mode: the outputs are held between samples, every row zero.
    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        _dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), String> {
        state_space::discrete_directional_derivative(&VARIABLES, unknowns, knowns, dv_unknown)
    }

    /// The next sample t_k = t_0 + k T_sample, from the sample counter.
    fn time_event(&self) -> Option<TimeEvent> {
        Some(next_sample_event(self.live.as_ref()?))
    }

    /// The samples due at `t` on the inputs and tunable parameters as set (what doStep does for
    /// the samples of its step); the outputs change only here.
    fn update_discrete_states(&mut self, t: f64) -> Result<(), String> {
        let m = self.measurements();
        let c = self
            .live
            .as_mut()
            .ok_or("no controller before initialization")?;
        c.controller_mut().params = self.controller.params;
        let result = run_samples(c, t, &m);
        self.controller.show(c.command(), c.controller());
        result
    }
}
