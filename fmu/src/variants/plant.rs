//! `GimbalPlant`: the double gimbal alone, driven by motor voltages and the carrier's motion.

use super::rows::{self, row, AircraftPart, PlantPart};
use super::state_space::{self, Jacobians, Layout, StateSpace};
use super::{discard, not_initialized, DEFAULT_EXPERIMENT};
use crate::variant::{DefaultExperiment, StepError, Variable, Variant};
use gimbal_model::carrier::{CarrierMotion, CarrierState, Held, Linear};
use gimbal_model::end_stops::Contact;
use gimbal_model::line_of_sight::{LineOfSight, Pointing};
use gimbal_model::mount::{AircraftMotion, CarrierFrame, Mount, N_AIRCRAFT};
use gimbal_model::params::PlantParams;
use gimbal_model::plant::{Plant, N_DERIVED};
use gimbal_model::pointing::line_of_sight_in_n_partials;
use gimbal_model::power::BusPower;
use gimbal_model::state::{column, index, State, Voltages, N_INPUTS, N_KNOWNS, N_STATES};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::sync::LazyLock;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GimbalPlant {
    plant: PlantPart,
    start_time: f64,
    u: Voltages,
    carrier: CarrierState,
    /// First time derivatives of the inputs (fmi2SetRealInputDerivatives): over a step each
    /// input is the ramp value + rate (t - t_step).
    u_rate: Voltages,
    carrier_rate: CarrierState,
    aircraft: AircraftPart,
    /// The aircraft inputs' first time derivatives, as `carrier_rate`.
    aircraft_rate: AircraftMotion,
    /// The navigation attitude's first time derivatives [rad/s] (roll, pitch, yaw).
    nav_attitude_rate: Vector3<f64>,
    /// The running plant, from fmi2ExitInitializationMode on.
    live: Option<Plant>,
}

impl Default for GimbalPlant {
    fn default() -> Self {
        let plant = PlantPart::default();
        Self {
            carrier: CarrierState::at_rest(plant.params.g),
            aircraft: AircraftPart::at_rest(plant.params.g),
            aircraft_rate: AircraftMotion::zero(),
            nav_attitude_rate: Vector3::zeros(),
            plant,
            start_time: 0.0,
            u: Voltages::default(),
            u_rate: Voltages::default(),
            carrier_rate: CarrierState::default(),
            live: None,
        }
    }
}

/// Model Exchange's states: the plant's, then E_bus.
pub(super) const N_ME: usize = N_STATES + 1;
/// E_bus's position among them.
pub(super) const E_BUS: usize = N_STATES;

/// Model Exchange: (state, derivative) names in the model's state-vector order
/// (`gimbal_model::state::index`), then E_bus (its derivative is P_bus).
const STATES: [(&str, &str); N_ME] = [
    ("x_psi", "der(x_psi)"),
    ("x_omega_az", "der(x_omega_az)"),
    ("x_i_az", "der(x_i_az)"),
    ("x_z_az", "der(x_z_az)"),
    ("x_theta", "der(x_theta)"),
    ("x_omega_el", "der(x_omega_el)"),
    ("x_i_el", "der(x_i_el)"),
    ("x_z_el", "der(x_z_el)"),
    ("x_E_bus", "der(x_E_bus)"),
];
/// (unit of the state, unit of its derivative, description).
const STATE_INFO: [(&str, &str, &str); N_ME] = [
    ("rad", "rad/s", "azimuth angle psi"),
    ("rad/s", "rad/s2", "azimuth inertial rate"),
    ("A", "A/s", "azimuth current"),
    ("rad", "rad/s", "azimuth LuGre bristle deflection z"),
    ("rad", "rad/s", "elevation angle theta"),
    ("rad/s", "rad/s2", "elevation inertial rate"),
    ("A", "A/s", "elevation current"),
    ("rad", "rad/s", "elevation LuGre bristle deflection z"),
    (
        "J",
        "W",
        "energy the bus delivered, E_bus (its derivative is P_bus)",
    ),
];
/// The inputs in the column order of the Jacobians after the states: the plant's
/// (`gimbal_model::state::column`), then the aircraft's in `gimbal_model::mount`'s order,
/// then u_bus.
const INPUTS: [&str; N_INPUTS + N_AIRCRAFT + 4] = rows::join(&[
    &["u_az", "u_el"],
    &CARRIER_INPUTS,
    &["u_bus"],
    &NAV_ATTITUDE,
]);

/// The navigation's attitude, the last Jacobian columns (only los_bearing and los_elevation
/// read them).
pub(super) const NAV_ATTITUDE: [&str; 3] = ["nav_roll", "nav_pitch", "nav_yaw"];

/// The position of input `name` in [`INPUTS`].
fn input_index(name: &str) -> usize {
    INPUTS
        .iter()
        .position(|i| *i == name)
        .expect("a plant input")
}

/// The inputs after the voltages: the carrier's and the aircraft's, in Jacobian column order.
pub(super) const CARRIER_INPUTS: [&str; N_INPUTS - 2 + N_AIRCRAFT] = rows::join(&[
    &["a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z"],
    &rows::AIRCRAFT_INPUTS,
]);

impl StateSpace for GimbalPlant {
    const LAYOUT: Layout = Layout {
        states: &STATES,
        info: &STATE_INFO,
        state_vr: 400,
        derivative_vr: 420,
        inputs: &INPUTS,
        // The rows of `Plant::output_jacobian`, in `DerivedOutput` order.
        derived_outputs: &[
            "psi_dot",
            "theta_dot",
            "T_bal_az",
            "T_bal_el",
            "T_fric_az",
            "T_fric_el",
            // Then the rows of `LineOfSight::partials`.
            "los_az",
            "los_el",
            "omega_los_el",
            "omega_los_xel",
            // Then the rows of `BusPower::partials`.
            "P_az",
            "P_el",
            "P_bus",
            "i_bus",
            // Then the line of sight in N.
            "los_bearing",
            "los_elevation",
        ],
        state_outputs: &[
            ("psi", index::PSI),
            ("theta", index::THETA),
            ("omega_az", index::OMEGA_AZ),
            ("omega_el", index::OMEGA_EL),
            ("i_az", index::I_AZ),
            ("i_el", index::I_EL),
            ("E_bus", E_BUS),
        ],
    };

    fn state(&self, k: usize) -> f64 {
        self.me_states()[k]
    }

    fn derivative(&self, k: usize) -> f64 {
        self.me_derivatives()[k]
    }

    fn jacobians(&self) -> Jacobians {
        self.with_plant(|p| jacobians_at(p, self.u, &self.base(), &self.aircraft))
    }

    /// The plant at a generic point `k`: unbalance on both gimbals off every axis, passive
    /// friction damping on, states, inputs and carrier motion all nonzero.
    fn generic_point(k: usize) -> GimbalPlant {
        let s = 1.0 + 0.37 * k as f64;
        let mut m = GimbalPlant::default();
        let p = &mut m.plant.params;
        let (r_a, r_e) = (&mut p.unbalance.r_a, &mut p.unbalance.r_e);
        (r_a.x, r_a.y, r_a.z) = (0.01 * s, -0.02 * s, 0.03 * s);
        (r_e.x, r_e.y, r_e.z) = (1e-3 * s, 2e-4 * s, 2e-3 * s);
        for a in [&mut p.az, &mut p.el] {
            a.friction.velocity_dependent_damping = k % 2 == 1;
        }
        // The two-body coupling at two points (so ModelStructure has its dependencies: the
        // base's rates reach the azimuth's acceleration), the stops at two, in contact at one.
        p.rigid.enabled = k == 1 || k == 2;
        p.stops.enabled = k >= 2;
        m.u = Voltages {
            az: 1.3 * s,
            el: -2.1 * s,
        };
        // A sagging bus at two points: clipping the elevation (|u_el| = 3.65 V), then both.
        m.aircraft.u_bus = match k {
            2 => 3.0,
            3 => 2.5,
            _ => 28.0 * s,
        };
        let (a, w) = (&mut m.carrier.a_b, &mut m.carrier.w_b);
        (a.x, a.y, a.z) = (0.7 * s, -0.4 * s, 9.81 * s);
        (w.x, w.y, w.z) = (0.03 * s, -0.05 * s, 0.02 * s);
        // Every other point in the aircraft frame, the mount off every axis.
        if k % 2 == 1 {
            m.aircraft.frame = CarrierFrame::Aircraft;
            m.aircraft.mount = Mount {
                r: Vector3::new(2.5 * s, -0.3 * s, 0.8 * s),
                roll: 0.2 * s,
                pitch: -0.3 * s,
                yaw: 0.4 * s,
            };
            m.aircraft.motion = AircraftMotion {
                f: Vector3::new(0.5 * s, -0.3 * s, -9.81 * s),
                w: Vector3::new(0.04 * s, -0.03 * s, 0.05 * s),
                dw: Vector3::new(0.2 * s, 0.1 * s, -0.3 * s),
                f_mount: Vector3::new(0.1 * s, -0.2 * s, 0.3 * s),
            };
        }
        let mut plant = Plant::new(m.plant.params, 0.0, &m.base());
        let mut x = State::from_fn(|i, _| {
            (0.1 + 0.07 * i as f64) * s * if i % 2 == 0 { 1.0 } else { -1.0 }
        });
        // Bristle deflections inside their steady range (about T_c / sigma_0).
        let p = &m.plant.params;
        for (z, a) in [(index::Z_AZ, &p.az), (index::Z_EL, &p.el)] {
            x[z] = 0.3 * s * a.friction.t_c / a.friction.sigma_0;
        }
        plant.set_state(0.0, x);
        // theta = 0.38 s: beyond theta_max = 0.6 at k = 3.
        plant.update_contact();
        plant.set_energy(5.0 * s);
        m.live = Some(plant);
        m
    }
}

impl rows::EndStops for GimbalPlant {
    fn contact(&self) -> Contact {
        self.with_plant(Plant::contact)
    }

    fn stop_gaps(&self) -> [f64; 2] {
        self.with_plant(Plant::event_indicators)
    }
}

impl GimbalPlant {
    /// What a variant that contains the plant takes over from it: its parameters and outputs,
    /// the carrier and aircraft inputs, and the running plant (at a generic point, say).
    pub(super) fn into_parts(self) -> (PlantPart, CarrierState, AircraftPart, Option<Plant>) {
        (self.plant, self.carrier, self.aircraft, self.live)
    }

    /// The base's motion the plant sees.
    fn base(&self) -> CarrierState {
        self.aircraft.base(&self.carrier)
    }

    /// The plant as it runs, or (before fmi2ExitInitializationMode) as it will start.
    fn with_plant<T>(&self, f: impl FnOnce(&Plant) -> T) -> T {
        match &self.live {
            Some(p) => f(p),
            None => f(&Plant::new(
                self.plant.params,
                self.start_time,
                &self.base(),
            )),
        }
    }

    /// The Model Exchange states: the plant's, then E_bus.
    fn me_states(&self) -> [f64; N_ME] {
        self.with_plant(me_states_of)
    }

    /// Their derivatives: the plant's, then P_bus.
    fn me_derivatives(&self) -> [f64; N_ME] {
        self.with_plant(|p| me_derivatives_of(p, self.u, &self.aircraft, &self.base()))
    }
}

/// [df/dx | df/du | df/da_B | df/dw_B | df/d(aircraft) | df/du_bus] and the output Jacobian,
/// over the plant's knowns (`gimbal_model::state::column`) with E_bus after the states, the
/// aircraft's inputs and u_bus: in the aircraft frame a_B and w_B are not read, and their
/// columns go through the mount's. Nothing depends on E_bus; its derivative is P_bus's row.
/// For the plant `p` driven by the voltages `u` (clipped to the bus) and the base motion
/// `carrier`.
pub(super) fn jacobians_at(
    p: &Plant,
    u: Voltages,
    carrier: &CarrierState,
    aircraft: &AircraftPart,
) -> Jacobians {
    let u_bus = aircraft.u_bus;
    let (dfdx, inputs) = p.jacobians_in(u, u_bus, &me_motion(p, aircraft, carrier));
    let mut f: Vec<Vec<f64>> = (0..N_STATES)
        .map(|r| {
            let mut row = vec![0.0; N_KNOWNS];
            for c in 0..N_STATES {
                row[c] = dfdx[(r, c)];
            }
            row[column::U_AZ] = inputs.du[(r, 0)];
            row[column::U_EL] = inputs.du[(r, 1)];
            for k in 0..3 {
                row[column::A_B + k] = inputs.da_b[(r, k)];
                row[column::W_B + k] = inputs.dw_b[(r, k)];
            }
            let mut row = widened(aircraft, row, inputs.du_bus[r]);
            // In the aircraft frame the base's angular acceleration is C ac_dw.
            if aircraft.frame == CarrierFrame::Aircraft {
                let ddw = inputs.ddw_b.row(r) * aircraft.mount.body_to_base();
                let ac_dw = N_ME + input_index("ac_dw_x");
                for k in 0..3 {
                    row[ac_dw + k] += ddw[k];
                }
            }
            row
        })
        .collect();
    let o = p.output_jacobian(carrier);
    let mut outputs: Vec<Vec<f64>> = (0..N_DERIVED)
        .map(|r| widened(aircraft, (0..N_KNOWNS).map(|c| o[(r, c)]).collect(), 0.0))
        .collect();
    let x = p.state();
    outputs.extend(
        line_of_sight_rows(x, carrier, aircraft)
            .into_iter()
            .map(|row| widened(aircraft, row, 0.0)),
    );
    let i = [x[index::I_AZ], x[index::I_EL]];
    let power: Vec<Vec<f64>> = BusPower::partials(&p.params().drive, u_bus, u, i)
        .iter()
        .map(|d| {
            let mut row = vec![0.0; N_KNOWNS];
            row[index::I_AZ] = d[0];
            row[index::I_EL] = d[1];
            row[column::U_AZ] = d[2];
            row[column::U_EL] = d[3];
            widened(aircraft, row, d[4])
        })
        .collect();
    // der(x_E_bus) = P_bus, the third of (P_az, P_el, P_bus, i_bus).
    f.push(power[2].clone());
    outputs.extend(power);
    let c = aircraft.reference_to_base();
    let ned =
        line_of_sight_in_n_partials(x[index::PSI], x[index::THETA], &c, &aircraft.nav.attitude);
    let nav = N_ME + input_index(NAV_ATTITUDE[0]);
    outputs.extend(ned.iter().map(|d| {
        let mut row = widened(aircraft, vec![0.0; N_KNOWNS], 0.0);
        row[index::PSI] = d[0];
        row[index::THETA] = d[1];
        row[nav..nav + 3].copy_from_slice(&d[2..]);
        row
    }));
    Jacobians { f, outputs }
}

/// The partial derivatives of the line of sight (`LineOfSight::partials`: los_az, los_el,
/// omega_los_el, omega_los_xel) at the plant state `x` under the base rate `carrier.w_b`, each
/// a row over the plant's knowns before [`widened`].
pub(super) fn line_of_sight_rows(
    x: &State,
    carrier: &CarrierState,
    aircraft: &AircraftPart,
) -> [Vec<f64>; 4] {
    let pointing = Pointing {
        psi: x[index::PSI],
        theta: x[index::THETA],
        omega_az: x[index::OMEGA_AZ],
        omega_el: x[index::OMEGA_EL],
        w_b: carrier.w_b,
    };
    // The columns of Pointing's arguments.
    let columns = [
        index::PSI,
        index::THETA,
        index::OMEGA_AZ,
        index::OMEGA_EL,
        column::W_B,
        column::W_B + 1,
        column::W_B + 2,
    ];
    LineOfSight::partials(&pointing, &aircraft.reference_to_base()).map(|partials| {
        let mut row = vec![0.0; N_KNOWNS];
        for (&c, &d) in columns.iter().zip(&partials) {
            row[c] = d;
        }
        row
    })
}

/// A Jacobian row over the plant's knowns in the Model Exchange layout: E_bus's column (zero)
/// after the states, the aircraft's columns ([`through_mount`]), then u_bus's `d_u_bus`, then
/// the navigation's attitude (zero: only the line of sight in N reads it).
pub(super) fn widened(aircraft: &AircraftPart, row: Vec<f64>, d_u_bus: f64) -> Vec<f64> {
    let mut row = through_mount(aircraft, row);
    row.insert(E_BUS, 0.0);
    row.push(d_u_bus);
    row.extend([0.0; NAV_ATTITUDE.len()]);
    row
}

/// The Model Exchange states of the plant `p`: its own, then E_bus.
pub(super) fn me_states_of(p: &Plant) -> [f64; N_ME] {
    let mut x = [0.0; N_ME];
    x[..N_STATES].copy_from_slice(p.state().as_slice());
    x[E_BUS] = p.energy();
    x
}

/// Their derivatives with the voltages `u` on the aircraft's bus, the base motion `carrier`
/// and the base's angular acceleration of [`AircraftPart::base_angular_acceleration`]: the
/// plant's, then P_bus.
pub(super) fn me_derivatives_of(
    p: &Plant,
    u: Voltages,
    aircraft: &AircraftPart,
    carrier: &CarrierState,
) -> [f64; N_ME] {
    let u_bus = aircraft.u_bus;
    let mut dx = [0.0; N_ME];
    let motion = me_motion(p, aircraft, carrier);
    dx[..N_STATES].copy_from_slice(p.derivatives_in(u, u_bus, &motion).as_slice());
    dx[E_BUS] = p.power(u, u_bus).p_bus;
    dx
}

/// The base's motion as Model Exchange's derivatives see it at the plant's time: `carrier`,
/// turning with [`AircraftPart::base_angular_acceleration`].
fn me_motion(p: &Plant, aircraft: &AircraftPart, carrier: &CarrierState) -> Linear {
    let rate = CarrierState {
        a_b: Vector3::zeros(),
        w_b: aircraft.base_angular_acceleration(),
    };
    Linear {
        value: *carrier,
        rate,
        t0: p.time(),
    }
}

/// Sets the Model Exchange states `x` (the plant's, then E_bus) of the plant `p`.
pub(super) fn set_me_states(p: &mut Plant, x: &[f64]) {
    p.set_state(p.time(), State::from_column_slice(&x[..N_STATES]));
    p.set_energy(x[E_BUS]);
}

/// A Jacobian row over the plant's knowns, extended by the aircraft's columns: zero in
/// the base frame; in the aircraft frame df/da_B da_B/d(aircraft) + df/dw_B dw_B/d(aircraft),
/// a_B and w_B themselves unread.
pub(super) fn through_mount(aircraft: &AircraftPart, mut row: Vec<f64>) -> Vec<f64> {
    let mut columns = [0.0; N_AIRCRAFT];
    if aircraft.frame == CarrierFrame::Aircraft {
        let j = aircraft.mount.jacobian(&aircraft.motion);
        for (c, d) in columns.iter_mut().enumerate() {
            *d = (0..3)
                .map(|k| {
                    row[column::A_B + k] * j.da_b[(k, c)] + row[column::W_B + k] * j.dw_b[(k, c)]
                })
                .sum();
        }
        row[column::A_B..column::W_B + 3].fill(0.0);
    }
    row.extend(columns);
    row
}

/// The plant states' nominal magnitudes: the bristle deflection is ~T_c/sigma_0 (1e-5 rad for
/// Table I), the rest (E_bus in J included) O(1).
pub(super) fn nominals_of(params: &PlantParams, n: &mut [f64]) {
    n.fill(1.0);
    for (k, a) in [(index::Z_AZ, &params.az), (index::Z_EL, &params.el)] {
        let z = a.friction.t_c / a.friction.sigma_0;
        n[k] = if z.is_finite() && z > 0.0 { z } else { 1.0 };
    }
}

/// ModelStructure of Model Exchange, from the Jacobians' sparsity at generic points.
static STRUCTURE: LazyLock<Vec<(&'static str, Vec<&'static str>)>> =
    LazyLock::new(|| state_space::structure::<GimbalPlant>(&VARIABLES));

static VARIABLES: LazyLock<Vec<Variable<GimbalPlant>>> = LazyLock::new(|| {
    type P = GimbalPlant;
    let mut v = vec![
        row!(P; input "u_az", 1, "V", .u.az, "Azimuth motor voltage"),
        row!(P; input "u_el", 2, "V", .u.el, "Elevation motor voltage"),
    ];
    v.extend(rows::acceleration_inputs!(P));
    v.extend(rows::rotation_inputs!(P));
    v.extend(rows::aircraft_inputs!(P));
    v.push(rows::bus_input!(P));
    v.extend(rows::nav_attitude_inputs!(P));
    v.extend(rows::plant_outputs!(P));
    v.extend(rows::ned_outputs!(P));
    v.extend(rows::end_stop_rows!(P));
    v.extend(rows::power_outputs!(
        P,
        ["u_az", "u_bus"],
        ["u_el", "u_bus"],
        ["u_az", "u_el", "u_bus"]
    ));
    v.extend(rows::plant_parameters!(P));
    v.extend(rows::drive_parameters!(P));
    v.push(row!(P; parameter "g", 280, fixed, "m/s2", [0.0, 100.0], .plant.params.g, rows::G));
    v.extend(rows::mount_parameters!(P));
    v.extend(state_space::rows::<P>());
    v
});

impl Variant for GimbalPlant {
    const MODEL_IDENTIFIER: &'static str = "GimbalPlant";
    const DESCRIPTION: &'static str =
        "Az-El double gimbal with DC direct drives, LuGre friction and static mass unbalance, driven by motor voltages and carrier motion";

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    const DEFAULT_EXPERIMENT: DefaultExperiment = DEFAULT_EXPERIMENT;

    const DOCUMENTATION_HTML: &'static str = concat!(
        include_str!("doc/plant.html"),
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
        let mut plant = Plant::new(self.plant.params, self.start_time, &self.base());
        plant.set_rtol(self.plant.effective_rtol());
        plant.set_bus_voltage(self.aircraft.u_bus)?;
        self.live = Some(plant);
        self.refresh_outputs();
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        let carrier = self.base();
        let (plant, aircraft, u) = (&mut self.plant, &self.aircraft, self.u);
        match &self.live {
            Some(p) => {
                plant.outputs = p.outputs(&carrier);
                plant.show_power(p, u, aircraft);
            }
            // Initialization Mode: the state the plant will start from.
            None => {
                let p = Plant::new(plant.params, self.start_time, &carrier);
                plant.outputs = p.outputs(&carrier);
                plant.show_power(&p, u, aircraft);
            }
        }
        self.plant.show_line_of_sight(&carrier, &self.aircraft);
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        // The base's motion and its rate: in the aircraft frame, the mount's transform and its
        // first-order change under the aircraft inputs' derivatives.
        let (value, rate) = match self.aircraft.frame {
            CarrierFrame::Base => (self.carrier, self.carrier_rate),
            CarrierFrame::Aircraft => (
                self.base(),
                (self.aircraft.mount).base_rate(&self.aircraft.motion, &self.aircraft_rate),
            ),
        };
        let plant = self.live.as_mut().ok_or_else(not_initialized)?;
        plant
            .set_bus_voltage(self.aircraft.u_bus)
            .map_err(StepError::Error)?;
        let held = self.u_rate == Voltages::default() && rate == CarrierState::default();
        let result = if held {
            plant.advance(t + h, self.u, &Held(value))
        } else {
            let motion = Linear { value, rate, t0: t };
            let result = plant.advance_with_voltage_rate(t + h, self.u, self.u_rate, &motion);
            // The inputs continue as ramps: they now show their value where the plant is.
            let dt = plant.time() - t;
            self.u.az += self.u_rate.az * dt;
            self.u.el += self.u_rate.el * dt;
            match self.aircraft.frame {
                CarrierFrame::Base => self.carrier = motion.at(plant.time()).0,
                CarrierFrame::Aircraft => {
                    let (m, r) = (&mut self.aircraft.motion, &self.aircraft_rate);
                    for (x, dx) in [
                        (&mut m.f, r.f),
                        (&mut m.w, r.w),
                        (&mut m.dw, r.dw),
                        (&mut m.f_mount, r.f_mount),
                    ] {
                        *x += dx * dt;
                    }
                }
            }
            result
        };
        // The navigation's attitude continues as a ramp too (it reaches only the outputs).
        if let Some(p) = &self.live {
            self.aircraft.nav.attitude += self.nav_attitude_rate * (p.time() - t);
        }
        self.refresh_outputs();
        result.map_err(discard)
    }

    const CAN_INTERPOLATE_INPUTS: bool = true;

    fn set_input_derivative(&mut self, name: &str, value: f64) -> Result<(), String> {
        let slot = match name {
            "u_az" => &mut self.u_rate.az,
            "u_el" => &mut self.u_rate.el,
            "a_B_x" => &mut self.carrier_rate.a_b.x,
            "a_B_y" => &mut self.carrier_rate.a_b.y,
            "a_B_z" => &mut self.carrier_rate.a_b.z,
            "w_B_x" => &mut self.carrier_rate.w_b.x,
            "w_B_y" => &mut self.carrier_rate.w_b.y,
            "w_B_z" => &mut self.carrier_rate.w_b.z,
            "ac_f_x" => &mut self.aircraft_rate.f.x,
            "ac_f_y" => &mut self.aircraft_rate.f.y,
            "ac_f_z" => &mut self.aircraft_rate.f.z,
            "ac_w_x" => &mut self.aircraft_rate.w.x,
            "ac_w_y" => &mut self.aircraft_rate.w.y,
            "ac_w_z" => &mut self.aircraft_rate.w.z,
            "ac_dw_x" => &mut self.aircraft_rate.dw.x,
            "ac_dw_y" => &mut self.aircraft_rate.dw.y,
            "ac_dw_z" => &mut self.aircraft_rate.dw.z,
            "mount_f_x" => &mut self.aircraft_rate.f_mount.x,
            "mount_f_y" => &mut self.aircraft_rate.f_mount.y,
            "mount_f_z" => &mut self.aircraft_rate.f_mount.z,
            "nav_roll" => &mut self.nav_attitude_rate.x,
            "nav_pitch" => &mut self.nav_attitude_rate.y,
            "nav_yaw" => &mut self.nav_attitude_rate.z,
            _ => return Err(format!("'{name}' has no input derivative")),
        };
        *slot = value;
        Ok(())
    }

    const CONTINUOUS_STATES: &'static [(&'static str, &'static str)] = &STATES;

    fn set_time(&mut self, t: f64) {
        if let Some(p) = &mut self.live {
            p.set_time(t);
        }
    }

    fn get_states(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.me_states());
    }

    fn set_states(&mut self, x: &[f64]) {
        if let Some(p) = &mut self.live {
            set_me_states(p, x);
        }
    }

    fn get_derivatives(&self, dx: &mut [f64]) {
        dx.copy_from_slice(&self.me_derivatives());
    }

    fn nominals(&self, n: &mut [f64]) {
        nominals_of(&self.plant.params, n);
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

    /// A state event: the end stops' contact from theta as it is now.
    fn update_discrete_states(&mut self, _t: f64) -> Result<(), String> {
        if let Some(p) = &mut self.live {
            p.update_contact();
        }
        Ok(())
    }

    /// The initial state comes from the parameters, except the bristle deflections z, which
    /// start at their steady value for the initial joint rate, so depend on w_B (contract:
    /// v_az = Omega_az - w_Bz, v_el = Omega_el - (R_B^A w_B)_y), in the aircraft frame on the
    /// body rates (w_B = C w). An output or derivative
    /// depends on its input dependencies and on those of the states it depends on.
    fn initial_dependencies(unknown: &str) -> Option<Vec<&'static str>> {
        fn of_state(x: &str) -> &'static [&'static str] {
            match x {
                "x_z_az" => &["w_B_z", "ac_w_x", "ac_w_y", "ac_w_z"],
                "x_z_el" => &["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"],
                _ => &[],
            }
        }
        // z starts in steady sliding, z = sgn(v) g(v), where dz/dt = v - |v| z / g(v) = 0
        // whatever the joint rate: its derivative starts at 0 (to rounding) from any input.
        if unknown == "der(x_z_az)" || unknown == "der(x_z_el)" {
            return Some(vec![]);
        }
        // The currents start at zero: so do P_az, P_el, and P_bus is P_idle, i_bus
        // P_idle/u_bus; E_bus starts at zero.
        match unknown {
            "P_az" | "P_el" | "P_bus" | "der(x_E_bus)" | "E_bus" | "x_E_bus" => {
                return Some(vec![])
            }
            "i_bus" => return Some(vec!["u_bus"]),
            _ => {}
        }
        let deps = match Self::dependencies(unknown) {
            Some(deps) => deps,
            None if STATES.iter().any(|(x, _)| *x == unknown) => vec![],
            None => return None,
        };
        let inputs: std::collections::BTreeSet<&'static str> = deps
            .iter()
            .flat_map(|d| {
                if INPUTS.contains(d) {
                    std::slice::from_ref(d)
                } else {
                    of_state(d)
                }
            })
            .chain(of_state(unknown))
            .copied()
            .collect();
        Some(inputs.into_iter().collect())
    }
}
