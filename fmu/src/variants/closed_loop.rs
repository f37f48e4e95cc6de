//! `GimbalClosedLoop`: plant and controller in one FMU, the controller sampled exactly at
//! t_k whatever communication step the importer takes. Under Model Exchange the continuous
//! states are the plant's and the sensors' low-passes, each t_k is a time event and the sample
//! (with the sensors' sampling, noise and quantization) executes in Event Mode; the voltages
//! it holds are discrete.

use super::plant::{self, GimbalPlant};
use super::rows::{self, row, AircraftPart, ControllerPart, PlantPart};
use super::state_space::{self, Jacobians, Layout, StateSpace};
use super::{
    check_samples, discard, next_sample_event, not_initialized, run_samples, DEFAULT_EXPERIMENT,
};
use crate::variant::{Causality, DefaultExperiment, StepError, TimeEvent, Variable, Variant};
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{gyro_truths, measure, ClosedLoop, References, SampledController};
use gimbal_model::controller::ControllerParams;
use gimbal_model::controller::Measurements;
use gimbal_model::end_stops::Contact;
use gimbal_model::plant::Plant;
use gimbal_model::pointing::GyroPlacement;
use gimbal_model::sensors::{Lag, SensorParams, SensorStates};
use gimbal_model::state::{column, index, N_KNOWNS};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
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
    /// Model Exchange: the low-pass states while no bandwidth is on (the loop then keeps none;
    /// they are not integrated and not read).
    idle_lags: SensorStates,
    /// The base's motion that the plant's outputs read while they are behind and their inputs
    /// have been set since (`Variant::hold_inputs`); not part of an FMU state, which is taken
    /// with every output computed.
    #[serde(skip)]
    held_base: Option<CarrierState>,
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
            idle_lags: SensorStates::default(),
            held_base: None,
        }
    }
}

/// The output groups (`Variant::OUTPUT_GROUPS`), by bit.
const PLANT_OUTPUTS: u32 = 1;
const CONTROLLER_OUTPUTS: u32 = 2;
const POWER_OUTPUTS: u32 = 4;
const LINE_OF_SIGHT: u32 = 8;
/// The plant's outputs that are its states (angles, inertial rates, currents).
const PLANT_STATES: u32 = 16;
const ALL_OUTPUTS: u32 = 31;

/// The plant's state space, whatever states it has: the closed loop's states start with them.
const PLANT: Layout = <GimbalPlant as StateSpace>::LAYOUT;
const N_PLANT: usize = PLANT.states.len();
const _: () = assert!(
    N_PLANT == plant::N_ME,
    "GimbalClosedLoop reads the plant's states through plant::me_states_of: give it the new ones"
);
const N_LAGS: usize = 5;
/// The sensors' first-order low-passes tau dy/dt = u - y (`gimbal_model::sensors`), in
/// `SensorStates` order: the gyros on the inertial rates, the accelerometer on a_B.
const LAGS: [(&str, &str); N_LAGS] = [
    ("x_gyro_az", "der(x_gyro_az)"),
    ("x_gyro_el", "der(x_gyro_el)"),
    ("x_acc_x", "der(x_acc_x)"),
    ("x_acc_y", "der(x_acc_y)"),
    ("x_acc_z", "der(x_acc_z)"),
];
const LAG_INFO: [(&str, &str, &str); N_LAGS] = [
    (
        "rad/s",
        "rad/s2",
        "azimuth gyro's low-pass output (gyro_bandwidth; constant while 0)",
    ),
    (
        "rad/s",
        "rad/s2",
        "elevation gyro's low-pass output (gyro_bandwidth; constant while 0)",
    ),
    (
        "m/s2",
        "m/s3",
        "accelerometer's low-pass output, base x (acc_bandwidth; constant while 0)",
    ),
    (
        "m/s2",
        "m/s3",
        "accelerometer's low-pass output, base y (acc_bandwidth; constant while 0)",
    ),
    (
        "m/s2",
        "m/s3",
        "accelerometer's low-pass output, base z (acc_bandwidth; constant while 0)",
    ),
];
const STATES: [(&str, &str); N_PLANT + N_LAGS] = rows::concat(&[PLANT.states, &LAGS], ("", ""));
const STATE_INFO: [(&str, &str, &str); N_PLANT + N_LAGS] =
    rows::concat(&[PLANT.info, &LAG_INFO], ("", "", ""));
/// The Jacobians' input columns: the plant's after its voltages (which are discrete here: the
/// carrier's, the aircraft's, u_bus), then the references (read only at the samples: zero
/// columns).
const INPUTS: [&str; plant::CARRIER_INPUTS.len() + 4 + SAMPLED.len()] = rows::join(&[
    &plant::CARRIER_INPUTS,
    &["u_bus"],
    &plant::NAV_ATTITUDE,
    &SAMPLED,
]);
/// The inputs only the samples read: the rate references and the pointing command's reals
/// but the navigation's attitude (which los_bearing and los_elevation read too).
const SAMPLED: [&str; 16] = rows::join(&[
    &["omega_az_ref", "omega_el_ref"],
    rows::POINTING_REALS.split_at(5).1,
    &["psi_cmd", "theta_cmd"],
]);

/// 1/tau = 2 pi f_c of a low-pass, 0 while it is off (its state then stays constant).
fn inverse_tau(bandwidth: f64) -> f64 {
    if bandwidth > 0.0 {
        2.0 * PI * bandwidth
    } else {
        0.0
    }
}

fn lag_vector(l: &SensorStates) -> [f64; N_LAGS] {
    [l.gyro_az.y, l.gyro_el.y, l.acc[0].y, l.acc[1].y, l.acc[2].y]
}

fn lags_of(x: &[f64]) -> SensorStates {
    SensorStates {
        gyro_az: Lag { y: x[0] },
        gyro_el: Lag { y: x[1] },
        acc: [Lag { y: x[2] }, Lag { y: x[3] }, Lag { y: x[4] }],
    }
}

/// A plant Jacobian row ([x, E_bus | u_az, u_el | carrier inputs, u_bus, attitude]) over the closed loop's
/// columns ([x, E_bus | low-passes | carrier inputs, u_bus, attitude | sampled]): the voltages are not
/// knowns here.
fn widen(row: &[f64]) -> Vec<f64> {
    let mut r = Vec::with_capacity(STATES.len() + INPUTS.len());
    r.extend_from_slice(&row[..N_PLANT]);
    r.extend([0.0; N_LAGS]);
    r.extend_from_slice(&row[N_PLANT + 2..]);
    r.extend([0.0; SAMPLED.len()]);
    r
}

impl StateSpace for GimbalClosedLoop {
    const LAYOUT: Layout = Layout {
        states: &STATES,
        info: &STATE_INFO,
        state_vr: PLANT.state_vr,
        derivative_vr: PLANT.derivative_vr,
        inputs: &INPUTS,
        derived_outputs: PLANT.derived_outputs,
        state_outputs: PLANT.state_outputs,
    };

    fn state(&self, k: usize) -> f64 {
        self.with_loop(|live, lags| match k.checked_sub(N_PLANT) {
            None => plant::me_states_of(live.plant())[k],
            Some(j) => lag_vector(lags)[j],
        })
    }

    fn derivative(&self, k: usize) -> f64 {
        self.with_loop(|live, lags| match k.checked_sub(N_PLANT) {
            None => self.plant_derivatives(live)[k],
            Some(j) => self.lag_derivatives(live, lags)[j],
        })
    }

    /// The plant's Jacobians at the held voltages, and the low-passes':
    /// d(dy/dt)/dy = -1/tau, d(dy/dt)/du = 1/tau with u the inertial rate (a state) or a_B (in
    /// the aircraft frame through the mount's Jacobian, as the plant's a_B columns).
    fn jacobians(&self) -> Jacobians {
        self.with_loop(|live, _| {
            let carrier = self.base();
            let p = plant::jacobians_at(
                live.plant(),
                live.sampler().voltages(),
                &carrier,
                &self.aircraft,
            );
            let mut f: Vec<Vec<f64>> = p.f.iter().map(|r| widen(r)).collect();
            let s = &self.controller.params.sensors;
            let (g, a) = (inverse_tau(s.gyro_bandwidth), inverse_tau(s.acc_bandwidth));
            // The gyros' inputs: the inertial rates, or on the payload the azimuth loop's
            // cross-elevation rate (LineOfSight's omega_xel row, w_B through the mount).
            let x = live.plant().state();
            let truths: [Vec<f64>; 2] = match self.controller.params.pointing.placement {
                GyroPlacement::AzimuthFrame => [index::OMEGA_AZ, index::OMEGA_EL].map(|k| {
                    let mut row = vec![0.0; N_KNOWNS];
                    row[k] = 1.0;
                    row
                }),
                GyroPlacement::Payload => {
                    let [_, _, _, xel] = plant::line_of_sight_rows(x, &carrier, &self.aircraft);
                    let mut el = vec![0.0; N_KNOWNS];
                    el[index::OMEGA_EL] = 1.0;
                    [xel, el]
                }
            };
            for (j, truth) in truths.into_iter().enumerate() {
                let mut row = widen(&plant::widened(
                    &self.aircraft,
                    truth.into_iter().map(|d| g * d).collect(),
                    0.0,
                ));
                row[N_PLANT + j] = -g;
                f.push(row);
            }
            for i in 0..3 {
                let mut over_plant = vec![0.0; N_KNOWNS];
                over_plant[column::A_B + i] = a;
                let mut row = widen(&plant::widened(&self.aircraft, over_plant, 0.0));
                row[N_PLANT + 2 + i] = -a;
                f.push(row);
            }
            let outputs = p.outputs.iter().map(|r| widen(r)).collect();
            Jacobians { f, outputs }
        })
    }

    /// The plant's generic point with both low-passes on and away from their inputs.
    /// The gyros and encoders (the angle and rate states, through their low-passes), the
    /// accelerometer (the carrier inputs, through its low-passes) and the references.
    fn sample_reads() -> Vec<&'static str> {
        let measured = ["x_psi", "x_omega_az", "x_theta", "x_omega_el"];
        let lags = LAGS.iter().map(|(x, _)| *x);
        measured
            .into_iter()
            .chain(lags)
            .chain(INPUTS)
            .chain(["pointing_mode"])
            .collect()
    }

    fn generic_point(k: usize) -> Self {
        let (plant, carrier, aircraft, p) = GimbalPlant::generic_point(k).into_parts();
        let s = 1.0 + 0.37 * k as f64;
        let mut m = GimbalClosedLoop {
            plant,
            carrier,
            aircraft,
            ..Default::default()
        };
        m.controller.params.g = m.plant.params.g;
        // References the loop at rest must follow: the sample at t_0 commands voltages (up to
        // the bus at the plant's sagging points), so the power outputs see them.
        m.controller.refs.omega_az = 0.01 * s;
        m.controller.refs.omega_el = -0.02 * s;
        // The gyros on the payload in the aircraft frame (odd points) and in the base frame
        // (the third): the azimuth gyro's low-pass then reads the cross-elevation rate (the
        // angles and the base's rate, w_B or ac_w).
        if k % 2 == 1 || k == 2 {
            m.controller.params.pointing.placement = GyroPlacement::Payload;
        }
        m.controller.params.sensors = SensorParams {
            gyro_bandwidth: 40.0 * s,
            acc_bandwidth: 60.0 * s,
            ..SensorParams::default()
        };
        // The sample at t_0 on a full bus; at the plant's sagging points the bus has fallen
        // below its voltages since, so the plant clips them.
        let sagged = m.aircraft.u_bus;
        m.aircraft.u_bus = 28.0;
        let mut live = m.start().expect("the generic point's bus is valid");
        m.aircraft.u_bus = sagged;
        live.set_bus_voltage(sagged)
            .expect("the generic point's bus is valid");
        let p = p.expect("the plant's generic point runs");
        live.plant_mut().set_state(0.0, *p.state());
        if let Some(l) = live.sampler_mut().lags_mut() {
            *l = lags_of(&[0.1 * s, -0.2 * s, 0.3 * s, -0.4 * s, 9.0 * s]);
        }
        m.live = Some(live);
        m
    }
}

impl GimbalClosedLoop {
    /// The base's motion the plant and the accelerometer see.
    fn base(&self) -> CarrierState {
        self.aircraft.base(&self.carrier)
    }

    /// The controller's parameters, the pointing loop's travel the plant's end stops (one
    /// theta_min, theta_max in the closed loop).
    fn controller_params(&self) -> ControllerParams {
        let mut p = self.controller.params;
        p.pointing.theta_min = self.plant.params.stops.theta_min;
        p.pointing.theta_max = self.plant.params.stops.theta_max;
        p
    }

    /// The references with the pointing command placed in the aircraft.
    fn references(&self) -> References {
        self.controller.references(&self.aircraft)
    }

    /// The loop at the start time on its bus, after its sample at t_0; a bus voltage that is
    /// not finite and positive is refused.
    fn start(&self) -> Result<ClosedLoop, String> {
        ClosedLoop::on_bus(
            self.plant.params,
            self.controller_params(),
            self.start_time,
            &self.references(),
            &self.base(),
            self.aircraft.u_bus,
        )
    }

    /// The plant's Model Exchange derivatives at the held voltages, E_bus's included.
    fn plant_derivatives(&self, live: &ClosedLoop) -> [f64; plant::N_ME] {
        let u = live.sampler().voltages();
        plant::me_derivatives_of(live.plant(), u, &self.aircraft, &self.base())
    }

    /// The loop and its low-pass states as they run, or (before fmi2ExitInitializationMode)
    /// as they will start: settled on the initial rates and a_B.
    fn with_loop<T>(&self, f: impl FnOnce(&ClosedLoop, &SensorStates) -> T) -> T {
        match &self.live {
            Some(live) => f(live, live.sampler().lags().unwrap_or(&self.idle_lags)),
            None => {
                // A bus the layer would not admit (it takes finite u_bus >= 1e-3 V only):
                // the nominal one, until ExitInitializationMode refuses it.
                let live = self.start().unwrap_or_else(|_| {
                    ClosedLoop::new(
                        self.plant.params,
                        self.controller_params(),
                        self.start_time,
                        &self.references(),
                        &self.base(),
                    )
                });
                let lags = self.settled_lags(&live);
                f(&live, &lags)
            }
        }
    }

    /// The low-passes settled on the loop's true gyro rates and a_B.
    fn settled_lags(&self, live: &ClosedLoop) -> SensorStates {
        let base = self.base();
        let placement = self.controller.params.pointing.placement;
        SensorStates::settled(
            gyro_truths(live.plant().state(), &base.w_b, placement),
            &base.a_b,
        )
    }

    /// tau dy/dt = u - y for each low-pass that is on, 0 for the others.
    fn lag_derivatives(&self, live: &ClosedLoop, lags: &SensorStates) -> [f64; N_LAGS] {
        let s = &self.controller.params.sensors;
        let (g, a) = (inverse_tau(s.gyro_bandwidth), inverse_tau(s.acc_bandwidth));
        let base = self.base();
        let a_b = base.a_b;
        let gyros = gyro_truths(
            live.plant().state(),
            &base.w_b,
            self.controller.params.pointing.placement,
        );
        let y = lag_vector(lags);
        [
            g * (gyros[0] - y[0]),
            g * (gyros[1] - y[1]),
            a * (a_b.x - y[2]),
            a * (a_b.y - y[3]),
            a * (a_b.z - y[4]),
        ]
    }
}

/// ModelStructure of Model Exchange, from the Jacobians' sparsity at generic points.
static STRUCTURE: LazyLock<Vec<(&'static str, Vec<&'static str>)>> =
    LazyLock::new(|| state_space::structure::<GimbalClosedLoop>(&VARIABLES));

static VARIABLES: LazyLock<Vec<Variable<GimbalClosedLoop>>> = LazyLock::new(|| {
    type L = GimbalClosedLoop;
    let mut v = Vec::from(rows::reference_inputs!(L));
    v.extend(rows::acceleration_inputs!(L));
    v.extend(rows::rotation_inputs!(L));
    v.extend(rows::aircraft_inputs!(L));
    v.push(rows::bus_input!(L));
    v.extend(rows::nav_attitude_inputs!(L));
    v.extend(rows::pointing_inputs!(L));
    v.extend(rows::plant_outputs!(L));
    v.extend(rows::ned_outputs!(L));
    v.extend(rows::end_stop_rows!(L));
    // The voltages are the controller's, inside; u_bus clips a held voltage it has fallen
    // below since the last sample.
    v.extend(rows::power_outputs!(L, ["u_bus"], ["u_bus"], ["u_bus"]));
    v.extend(rows::controller_outputs!(L));
    v.extend(rows::pointing_outputs!(L));
    v.extend(rows::plant_parameters!(L));
    v.extend(rows::drive_parameters!(L));
    v.extend(rows::controller_parameters!(L));
    v.extend(rows::sensor_parameters!(L));
    v.extend(rows::sensor_bandwidth_parameters!(L));
    v.extend(rows::mount_parameters!(L));
    v.extend(rows::pointing_parameters!(L));
    // One g for the plant's gravity and the controller's accelerometer scaling.
    v.push(row!(L; parameter "g", 280, fixed, "m/s2", [0.0, 100.0], get |v| v.plant.params.g, set |v, x| { v.plant.params.g = x; v.controller.params.g = x }, rows::G));
    v.extend(state_space::rows::<L>());
    v
});

impl rows::EndStops for GimbalClosedLoop {
    fn contact(&self) -> Contact {
        self.with_loop(|live, _| live.plant().contact())
    }

    fn stop_gaps(&self) -> [f64; 2] {
        self.with_loop(|live, _| live.plant().event_indicators())
    }
}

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
        include_str!("doc/rigid_body.html"),
        include_str!("doc/pointing.html"),
        include_str!("doc/power.html")
    );

    fn setup_experiment(&mut self, start_time: f64, tolerance: Option<f64>) {
        self.start_time = start_time;
        self.plant.setup_tolerance = tolerance;
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.plant.params.validate()?;
        self.controller_params().pointing.validate()?;
        let mut live = self.start()?;
        live.plant_mut().set_rtol(self.plant.effective_rtol());
        self.idle_lags = self.settled_lags(&live);
        self.live = Some(live);
        self.refresh_outputs();
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        self.refresh_output_groups(ALL_OUTPUTS);
    }

    /// While the loop runs, each group alone (in bit order): the plant's outputs that are not
    /// states, the controller's last sample, the power flows, the line of sight (from the
    /// plant's states), the plant's states.
    const OUTPUT_GROUPS: &'static [u32] = &[
        PLANT_OUTPUTS,
        CONTROLLER_OUTPUTS,
        POWER_OUTPUTS,
        LINE_OF_SIGHT | PLANT_STATES,
        PLANT_STATES,
    ];

    fn output_group(name: &str) -> u32 {
        match name {
            "psi" | "theta" | "omega_az" | "omega_el" | "i_az" | "i_el" => PLANT_STATES,
            "psi_dot" | "theta_dot" | "T_bal_az" | "T_bal_el" | "T_fric_az" | "T_fric_el" => {
                PLANT_OUTPUTS
            }
            "u_az" | "u_el" | "u_ff_az" | "u_ff_el" | "u_fb_az" | "u_fb_el" => CONTROLLER_OUTPUTS,
            n if n.ends_with("_hat") => CONTROLLER_OUTPUTS,
            "P_az" | "P_el" | "P_bus" | "i_bus" | "E_bus" => POWER_OUTPUTS,
            "los_az" | "los_el" | "omega_los_el" | "omega_los_xel" | "los_bearing"
            | "los_elevation" => LINE_OF_SIGHT,
            "point_error" | "point_error_el" | "point_error_xel" | "target_range" => {
                CONTROLLER_OUTPUTS
            }
            // Read from the running plant itself, as the states.
            "at_stop" => PLANT_STATES,
            _ => ALL_OUTPUTS,
        }
    }

    /// While the loop runs: the plant's outputs read the base's motion (every input, to be
    /// safe), the line of sight its rate w_B (in either frame), the power flows u_bus, the
    /// controller's outputs only its last sample. Tunable parameters: every group, to be safe.
    fn groups_reading(name: &str) -> u32 {
        let rates = ["w_B_x", "w_B_y", "w_B_z"];
        match name {
            n if rates.contains(&n) || rows::AIRCRAFT_INPUTS.contains(&n) => {
                PLANT_OUTPUTS | LINE_OF_SIGHT
            }
            "u_bus" => PLANT_OUTPUTS | POWER_OUTPUTS,
            n if plant::NAV_ATTITUDE.contains(&n) => PLANT_OUTPUTS | LINE_OF_SIGHT,
            n if VARIABLES
                .iter()
                .any(|v| v.name == n && v.causality == Causality::Input) =>
            {
                PLANT_OUTPUTS
            }
            _ => ALL_OUTPUTS,
        }
    }

    fn outputs_on_demand(&self) -> bool {
        self.live.is_some()
    }

    /// The plant's outputs read the base's motion and the plant's state alone: the motion is
    /// kept (the first time since they fell behind), so that a master setting a_B every step
    /// does not pay for them unread. The others compute now.
    fn hold_inputs(&mut self, groups: u32) -> u32 {
        if groups & PLANT_OUTPUTS == 0 || self.live.is_none() {
            return groups;
        }
        if self.held_base.is_none() {
            self.held_base = Some(self.base());
        }
        groups & !PLANT_OUTPUTS
    }

    fn release_inputs(&mut self) {
        self.held_base = None;
    }

    fn refresh_output_groups(&mut self, groups: u32) {
        let carrier = self.aircraft.base(&self.carrier);
        match &self.live {
            Some(live) => {
                let o = &mut self.plant.outputs;
                if groups & PLANT_OUTPUTS != 0 {
                    let base = self.held_base.take().unwrap_or(carrier);
                    let d = live.plant().outputs(&base);
                    (o.psi_dot, o.theta_dot) = (d.psi_dot, d.theta_dot);
                    (o.t_bal_az, o.t_bal_el, o.t_fric_az, o.t_fric_el) =
                        (d.t_bal_az, d.t_bal_el, d.t_fric_az, d.t_fric_el);
                }
                if groups & PLANT_STATES != 0 {
                    let x = live.plant().state();
                    use index::{I_AZ, I_EL, OMEGA_AZ, OMEGA_EL, PSI, THETA};
                    (o.psi, o.theta, o.omega_az, o.omega_el) =
                        (x[PSI], x[THETA], x[OMEGA_AZ], x[OMEGA_EL]);
                    (o.i_az, o.i_el) = (x[I_AZ], x[I_EL]);
                }
                if groups & CONTROLLER_OUTPUTS != 0 {
                    self.controller.show(live.command(), live.controller());
                }
                if groups & POWER_OUTPUTS != 0 {
                    let u = live.controller_voltages();
                    self.plant.show_power(live.plant(), u, &self.aircraft);
                }
                if groups & LINE_OF_SIGHT != 0 {
                    self.plant.show_line_of_sight(&carrier, &self.aircraft);
                }
            }
            None => {
                // Initialization Mode: the initial state and the sample at t_0 that
                // ExitInitializationMode will execute.
                let plant = Plant::new(self.plant.params, self.start_time, &carrier);
                self.plant.outputs = plant.outputs(&carrier);
                let m = Measurements {
                    u_bus: self.aircraft.u_bus,
                    ..measure(plant.state(), &carrier, &self.references())
                };
                let c = SampledController::new(self.controller_params(), self.start_time, &m);
                self.controller.show(c.command(), c.controller());
                self.plant.show_power(&plant, c.voltages(), &self.aircraft);
                self.plant.show_line_of_sight(&carrier, &self.aircraft);
            }
        }
    }

    /// The plant's outputs as in `GimbalPlant`; the sample at t_0 reads the gyros and encoders
    /// from the initial state (parameters), so its voltages depend on the references and, for
    /// the feedforwards, the accelerometer. The estimates are the given coefficients at t_0 (the
    /// vibration level starts at zero, so the first sample never adapts).
    fn initial_dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        use rows::{ACCELEROMETER_AZ as A_AZ, ACCELEROMETER_EL as A_EL};
        // The pointing loop's references at t_0 (modes 1-3): the command, the navigation, the
        // target and the base's rate (C ac_w in the aircraft frame; on the payload the
        // azimuth gyro reads it too).
        // The elevation's reference reads (R_B^A w_B)_y, the azimuth's also w_Bz.
        let rates = ["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"];
        // Joint space: the azimuth's command is psi_cmd, the elevation's theta_cmd.
        let pointing = [
            &["pointing_mode"][..],
            rows::POINTING_REALS.split_at(2).1,
            &rates,
        ]
        .concat();
        let fb_az = [&["omega_az_ref", "psi_cmd", "w_B_z"][..], &pointing].concat();
        let fb_el = [&["omega_el_ref", "theta_cmd"][..], &pointing].concat();
        let union = |parts: &[&[&'static str]]| {
            let set: std::collections::BTreeSet<&'static str> =
                parts.iter().flat_map(|p| p.iter().copied()).collect();
            set.into_iter().collect::<Vec<_>>()
        };
        Some(match unknown {
            "u_fb_az" => fb_az,
            "u_az" => union(&[&A_AZ, &fb_az, &["u_bus"]]),
            "u_fb_el" => fb_el,
            "u_ff_el" => A_EL.to_vec(),
            "u_el" => union(&[&A_EL, &fb_el, &["u_bus"]]),
            "u_ff_az" => A_AZ.to_vec(),
            "point_error" | "point_error_el" | "point_error_xel" => {
                [&["pointing_mode"][..], &rows::POINTING_GEOMETRY].concat()
            }
            "target_range" => rows::TARGET_RANGE_READS.to_vec(),
            n if n.ends_with("_hat") => vec![],
            // The low-passes start settled: the gyros' on the initial rates (parameters), the
            // accelerometer's on a_B, so their derivatives start at 0.
            "x_acc_x" | "x_acc_y" | "x_acc_z" => {
                let der = format!("der({unknown})");
                let deps = Self::dependencies(&der)?;
                deps.into_iter().filter(|d| INPUTS.contains(d)).collect()
            }
            // On the payload the azimuth gyro's settles on the cross-elevation rate, which the
            // base's rate reaches (sin(theta) (R_B^A w_B)_x).
            "x_gyro_az" => vec!["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"],
            n if LAGS.iter().any(|(x, der)| *x == n || *der == n) => vec![],
            // The plant's, where the voltages it would read are the sample's at t_0.
            _ => {
                let deps = GimbalPlant::initial_dependencies(unknown)?;
                let inputs: std::collections::BTreeSet<&'static str> = deps
                    .into_iter()
                    .flat_map(|d| match d {
                        "u_az" | "u_el" => Self::initial_dependencies(d).unwrap_or_default(),
                        _ => vec![d],
                    })
                    .collect();
                inputs.into_iter().collect()
            }
        })
    }

    fn check_step(&self, _t: f64, h: f64) -> Result<(), String> {
        check_samples(h, self.controller.params.t_sample)
    }

    /// The outputs are the layer's to compute (`OUTPUT_GROUPS`); an Error changes nothing.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let (params, refs) = (self.controller_params(), self.references());
        let live = self.live.as_mut().ok_or_else(not_initialized)?;
        live.set_bus_voltage(self.aircraft.u_bus)
            .map_err(StepError::Error)?;
        live.controller_mut().params = params;
        // Bounded work: ClosedLoop::advance stops after DEFAULT_MAX_STEPS_PER_ADVANCE
        // integrator steps over all the samples of the step.
        let carrier = self.aircraft.base(&self.carrier);
        live.advance(t + h, &refs, &Held(carrier)).map_err(discard)
    }

    const CONTINUOUS_STATES: &'static [(&'static str, &'static str)] = &STATES;

    fn set_time(&mut self, t: f64) {
        if let Some(live) = &mut self.live {
            live.plant_mut().set_time(t);
        }
    }

    fn get_states(&self, x: &mut [f64]) {
        for (k, x) in x.iter_mut().enumerate() {
            *x = self.state(k);
        }
    }

    fn set_states(&mut self, x: &[f64]) {
        let (plant, lags) = x.split_at(N_PLANT);
        if let Some(live) = &mut self.live {
            plant::set_me_states(live.plant_mut(), plant);
            match live.sampler_mut().lags_mut() {
                Some(l) => *l = lags_of(lags),
                None => self.idle_lags = lags_of(lags),
            }
        }
    }

    fn get_derivatives(&self, dx: &mut [f64]) {
        self.with_loop(|live, lags| {
            let (plant, rest) = dx.split_at_mut(N_PLANT);
            plant.copy_from_slice(&self.plant_derivatives(live));
            rest.copy_from_slice(&self.lag_derivatives(live, lags));
        });
    }

    fn nominals(&self, n: &mut [f64]) {
        let (plant, lags) = n.split_at_mut(N_PLANT);
        plant::nominals_of(&self.plant.params, plant);
        lags.fill(1.0);
    }

    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), String> {
        state_space::directional_derivative(
            self, &VARIABLES, unknowns, knowns, dv_known, dv_unknown,
        )
    }

    fn dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        rows::stop_dependencies(unknown).or_else(|| state_space::dependencies(&STRUCTURE, unknown))
    }

    const EVENT_INDICATORS: &'static [&'static str] = &rows::STOP_INDICATORS;

    /// The next sample t_k = t_0 + k T_sample, from the sample counter.
    const TIME_EVENTS: bool = true;

    fn time_event(&self) -> Option<TimeEvent> {
        Some(next_sample_event(self.live.as_ref()?.sampler()))
    }

    /// The sample due at `t` on the plant's states and the low-passes as the importer set them,
    /// with the references, a_B and the tunable parameters as set (what doStep does at each t_k).
    fn update_discrete_states(&mut self, t: f64) -> Result<(), String> {
        let carrier = self.base();
        let (params, refs) = (self.controller_params(), self.references());
        let live = self.live.as_mut().ok_or("no loop before initialization")?;
        // A state event: the end stops' contact from theta as it is now (before the sample,
        // which does not read it).
        live.plant_mut().update_contact();
        live.controller_mut().params = params;
        live.set_bus_voltage(self.aircraft.u_bus)?;
        let m = Measurements {
            u_bus: self.aircraft.u_bus,
            ..measure(live.plant().state(), &carrier, &refs)
        };
        run_samples(live.sampler_mut(), t, &m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::info::{Info, RealGetter};

    /// After a step over a sample (which leaves the outputs to the layer), each output group computed alone
    /// (with its sources) gives its outputs the values of a full refresh and leaves every
    /// other output as it was; every output is in exactly one group.
    #[test]
    fn each_output_group_computes_exactly_its_outputs() {
        let outputs: Vec<RealGetter<GimbalClosedLoop>> =
            crate::info::of::<GimbalClosedLoop>().outputs().collect();
        for (name, _) in &outputs {
            let g = GimbalClosedLoop::output_group(name);
            assert!(g.is_power_of_two() && g & ALL_OUTPUTS == g, "{name}: {g}");
        }
        for k in 0..4 {
            let mut stepped = GimbalClosedLoop::generic_point(k);
            stepped.refresh_outputs();
            stepped
                .do_step(0.0, 0.0075)
                .expect("the generic point steps");
            let mut full = stepped.clone();
            full.refresh_outputs();
            for g in 0..GimbalClosedLoop::OUTPUT_GROUPS.len() {
                let groups = Info::<GimbalClosedLoop>::with_sources(1 << g);
                let mut alone = stepped.clone();
                alone.refresh_output_groups(groups);
                let mut changed = false;
                for (name, get) in &outputs {
                    let (value, stale) = (get(&alone).to_bits(), get(&stepped).to_bits());
                    if GimbalClosedLoop::output_group(name) & groups != 0 {
                        assert_eq!(value, get(&full).to_bits(), "point {k}, group {g}: {name}");
                        changed |= value != stale;
                    } else {
                        assert_eq!(value, stale, "point {k}, group {g}: {name} was computed");
                    }
                }
                assert!(changed, "point {k}: the step changed nothing in group {g}");
            }
        }
    }
}
