//! Variable rows, one line each: [`row!`] takes the field path once and makes the getter and
//! (for parameters and inputs) the setter. The rows shared by several variants are macros
//! over the variant type ([`plant_parameters!`] etc.), expanded in each variant's module, so
//! the closed loop's table is the union of the plant's and the controller's rows, not a copy,
//! and no accessor traits stand between a row and its field. Every variant keeps its data in
//! the same fields: `plant: PlantPart`, `controller: ControllerPart`, `carrier: CarrierState`.
//!
//! Value references are the same for the same name in every FMU: inputs 1-29 (with the
//! controller's voltages), the controller's coefficient estimates 30-39, plant outputs
//! 100-111, plant parameters 200-299, controller parameters 300-399 (the azimuth feedforward
//! 312-316, the adaptation 320-329, the sensors 330-340), the aircraft boundary 500-549
//! (`carrier_frame` and the mount 500-506, the aircraft's inputs 510-521, the line of sight
//! 530-533, the power bus 540-547), the pointing 550-599 (the command and the navigation 550-567,
//! the loop's parameters 570-575, its outputs 580-585), the two-body plant and the end stops
//! 600-609.

use crate::variant::{Accessor, Causality, Initial, Variability, Variable};
use gimbal_model::adaptive::Estimates;
use gimbal_model::carrier::CarrierState;
use gimbal_model::closed_loop::References;
use gimbal_model::controller::{Command, Controller, ControllerParams, FeedforwardMode};
use gimbal_model::end_stops::Contact;
use gimbal_model::line_of_sight::{LineOfSight, Pointing};
use gimbal_model::mount::{AircraftMotion, CarrierFrame, Mount, N_AIRCRAFT};
use gimbal_model::params::PlantParams;
use gimbal_model::plant::{Plant, PlantOutputs, DEFAULT_RTOL};
use gimbal_model::pointing::{line_of_sight_in_n, Aim, GyroPlacement, Navigation, PointingMode};
use gimbal_model::power::{BusPower, DEFAULT_BUS_VOLTAGE};
use gimbal_model::state::Voltages;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The plant's share of a variant's data.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantPart {
    pub params: PlantParams,
    /// The `rtol` parameter, `None` until the importer sets it.
    pub rtol: Option<f64>,
    /// The tolerance given to fmi2SetupExperiment, if any.
    pub setup_tolerance: Option<f64>,
    pub outputs: PlantOutputs,
    /// The line of sight at the outputs' state.
    pub los: LineOfSight,
    /// The power flows at the outputs' state, and E_bus.
    pub power: BusPower,
    pub energy: f64,
    /// The line of sight's bearing and elevation in N at the outputs' state [rad].
    pub los_bearing: f64,
    pub los_elevation: f64,
}

impl PlantPart {
    /// The gimbal's pointing at the outputs' state under the base rate `carrier.w_b`.
    pub fn pointing(&self, carrier: &CarrierState) -> Pointing {
        let o = &self.outputs;
        Pointing {
            psi: o.psi,
            theta: o.theta,
            omega_az: o.omega_az,
            omega_el: o.omega_el,
            w_b: carrier.w_b,
        }
    }

    /// Sets the power outputs from `plant` driven by the commanded voltages `u`.
    pub fn show_power(&mut self, plant: &Plant, u: Voltages, aircraft: &AircraftPart) {
        self.power = plant.power(u, aircraft.u_bus);
        self.energy = plant.energy();
    }

    /// Sets the line of sight from the outputs (after they are set), in the reference axes and
    /// in N.
    pub fn show_line_of_sight(&mut self, carrier: &CarrierState, aircraft: &AircraftPart) {
        let c = aircraft.reference_to_base();
        self.los = LineOfSight::of(&self.pointing(carrier), &c);
        (self.los_bearing, self.los_elevation) = line_of_sight_in_n(
            self.outputs.psi,
            self.outputs.theta,
            &c,
            &aircraft.nav.attitude,
        );
    }

    /// The integrator tolerance, one documented source: the `rtol` parameter if the importer
    /// set it, else the tolerance given to fmi2SetupExperiment (clamped to `rtol`'s range),
    /// else `rtol`'s start value. Masters that pass the DefaultExperiment's tolerance whenever
    /// the user gives none (fmpy does) thus cannot silently override an explicit `rtol`.
    pub fn effective_rtol(&self) -> f64 {
        self.rtol
            .or(self
                .setup_tolerance
                .map(|t| t.clamp(RTOL_RANGE.0, RTOL_RANGE.1)))
            .unwrap_or(DEFAULT_RTOL)
    }
}

/// The controller's share of a variant's data.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerPart {
    pub params: ControllerParams,
    pub refs: References,
    /// The last sample's command (what the outputs show).
    pub command: Command,
    /// The coefficients' estimates after the last sample (the `*_hat` outputs).
    pub estimates: Estimates,
}

impl ControllerPart {
    /// The references with the pointing command placed in the aircraft: its navigation
    /// solution, the axes it is given in and the gimbal centre's offset from its reference point.
    pub fn references(&self, aircraft: &AircraftPart) -> References {
        References {
            aim: aircraft.aim(&self.refs.aim),
            ..self.refs
        }
    }

    /// Shows `controller`'s last sample (or, before the first, its preview `command`) in the
    /// outputs.
    pub fn show(&mut self, command: &Command, controller: &Controller) {
        self.command = *command;
        self.estimates = controller.estimates();
    }
}

/// The aircraft boundary of every variant: which frame the carrier inputs are in, the mount,
/// the aircraft's motion and its power bus (interface contract, "The aircraft boundary").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AircraftPart {
    pub frame: CarrierFrame,
    pub mount: Mount,
    pub motion: AircraftMotion,
    /// The drives' supply u_bus [V] (the `u_bus` input).
    pub u_bus: f64,
    /// The navigation solution (the `nav_*` inputs).
    pub nav: Navigation,
}

impl AircraftPart {
    /// Base frame, the mount at the reference point, the aircraft at rest and level, the
    /// bus at its nominal voltage.
    pub fn at_rest(g: f64) -> Self {
        Self {
            frame: CarrierFrame::Base,
            mount: Mount::default(),
            motion: AircraftMotion::at_rest(g),
            u_bus: DEFAULT_BUS_VOLTAGE,
            nav: Navigation::default(),
        }
    }

    /// `command` with the navigation solution, the reference axes' C and the gimbal centre's
    /// offset from the navigation's reference point (the mount's in the aircraft frame; the
    /// navigation gives the gimbal centre itself in the base frame).
    pub fn aim(&self, command: &Aim) -> Aim {
        let lever_arm = match self.frame {
            CarrierFrame::Base => Vector3::zeros(),
            CarrierFrame::Aircraft => self.mount.r,
        };
        Aim {
            nav: self.nav,
            reference_to_base: self.reference_to_base(),
            lever_arm,
            ..*command
        }
    }

    /// The matrix mapping the axes the line of sight is given in into base coordinates: the
    /// base's own (identity) in the base frame, the body axes' (C) in the aircraft frame.
    pub fn reference_to_base(&self) -> Matrix3<f64> {
        match self.frame {
            CarrierFrame::Base => Matrix3::identity(),
            CarrierFrame::Aircraft => self.mount.body_to_base(),
        }
    }

    /// The base's angular acceleration dw_B/dt [rad/s2] that Model Exchange's derivatives
    /// read (with `rigid_body`): in the aircraft frame the aircraft's, C ac_dw (the mount is
    /// fixed in the airframe); in the base frame none is given, so zero.
    pub fn base_angular_acceleration(&self) -> Vector3<f64> {
        match self.frame {
            CarrierFrame::Base => Vector3::zeros(),
            CarrierFrame::Aircraft => self.mount.body_to_base() * self.motion.dw,
        }
    }

    /// The base's motion: `given` (the a_B, w_B inputs) in the base frame, else the aircraft's
    /// motion through the mount.
    pub fn base(&self, given: &CarrierState) -> CarrierState {
        match self.frame {
            CarrierFrame::Base => *given,
            CarrierFrame::Aircraft => self.mount.base_motion(&self.motion),
        }
    }
}

/// An Integer variable backed by an enum: one list gives the codes (positions in the list),
/// their decoding and the row's range, so every code in [min, max] means a value.
pub trait IntegerEnum: Copy + PartialEq + 'static {
    const ALL: &'static [Self];

    fn code(self) -> i32 {
        let i = Self::ALL.iter().position(|x| *x == self);
        i.map_or(-1, |i| i as i32)
    }

    fn decode(code: i32) -> Option<Self> {
        Self::ALL.get(usize::try_from(code).ok()?).copied()
    }

    /// `(min, max)` of the row.
    fn range() -> (f64, f64) {
        (0.0, (Self::ALL.len() - 1) as f64)
    }
}

impl IntegerEnum for FeedforwardMode {
    const ALL: &'static [Self] = &FeedforwardMode::ALL;
}

impl IntegerEnum for CarrierFrame {
    const ALL: &'static [Self] = &CarrierFrame::ALL;
}

impl IntegerEnum for PointingMode {
    const ALL: &'static [Self] = &PointingMode::ALL;
}

impl IntegerEnum for GyroPlacement {
    const ALL: &'static [Self] = &GyroPlacement::ALL;
}

/// A row with the attributes the macro computes: outputs get initial calculated, a unit ""
/// (Integer, Boolean) is none.
#[allow(clippy::too_many_arguments)]
pub fn variable<V>(
    name: &'static str,
    value_reference: u32,
    causality: Causality,
    variability: Variability,
    unit: &'static str,
    range: Option<(f64, f64)>,
    depends_on: Option<&'static [&'static str]>,
    description: &'static str,
    access: Accessor<V>,
) -> Variable<V> {
    Variable {
        name,
        value_reference,
        causality,
        variability,
        initial: (causality == Causality::Output).then_some(Initial::Calculated),
        unit: (!unit.is_empty()).then_some(unit),
        min: range.map(|r| r.0),
        max: range.map(|r| r.1),
        description,
        depends_on,
        access,
    }
}

/// One variable row of variant `$V`:
///
/// ```text
/// row!(V; input  "name", vr, "unit", .field.path, "description")
/// row!(V; output "name", vr, continuous|discrete, "unit", .field.path, ["input", ...], "description")
/// row!(V; parameter "name", vr, fixed|tunable, "unit", [min, max], .field.path, "description")
/// row!(V; parameter "name", vr, fixed|tunable, "unit", [min, max], get |v| .., set |v, x| .., "description")
/// row!(V; boolean "name", vr, fixed|tunable, .field.path, "description")
/// row!(V; integer "name", vr, fixed|tunable, Enum, .field.path, "description")
/// row!(V; integer input "name", vr, Enum, .field.path, "description")
/// row!(V; integer output "name", vr, get |v| .., "description")
/// row!(V; local "name", vr, "unit", get |v| .., "description")
/// ```
macro_rules! row {
    (@variability fixed) => { $crate::variant::Variability::Fixed };
    (@variability tunable) => { $crate::variant::Variability::Tunable };
    (@variability discrete) => { $crate::variant::Variability::Discrete };
    (@variability continuous) => { $crate::variant::Variability::Continuous };
    ($V:ty; input $name:expr, $vr:expr, $unit:literal, $(.$f:ident)+, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Input, $crate::variant::Variability::Continuous,
            $unit, None, None, $desc,
            $crate::variant::Accessor::Real { get: |v: &$V| v$(.$f)+, set: Some(|v: &mut $V, x| v$(.$f)+ = x) },
        )
    };
    ($V:ty; output $name:expr, $vr:expr, $var:ident, $unit:literal, $(.$f:ident)+, [$($dep:literal),*], $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Output, $crate::variants::rows::row!(@variability $var),
            $unit, None, Some(&[$($dep),*]), $desc,
            $crate::variant::Accessor::Real { get: |v: &$V| v$(.$f)+, set: None },
        )
    };
    ($V:ty; parameter $name:expr, $vr:expr, $var:ident, $unit:literal, [$min:expr, $max:expr], $(.$f:ident)+, $desc:expr) => {
        $crate::variants::rows::row!($V; parameter $name, $vr, $var, $unit, [$min, $max], get |v| v$(.$f)+, set |v, x| v$(.$f)+ = x, $desc)
    };
    ($V:ty; parameter $name:expr, $vr:expr, $var:ident, $unit:literal, [$min:expr, $max:expr], get |$g:ident| $get:expr, set |$s:ident, $x:ident| $set:expr, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Parameter, $crate::variants::rows::row!(@variability $var),
            $unit, Some(($min, $max)), None, $desc,
            $crate::variant::Accessor::Real { get: |$g: &$V| $get, set: Some(|$s: &mut $V, $x| $set) },
        )
    };
    ($V:ty; boolean $name:expr, $vr:expr, $var:ident, $(.$f:ident)+, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Parameter, $crate::variants::rows::row!(@variability $var),
            "", None, None, $desc,
            $crate::variant::Accessor::Boolean { get: |v: &$V| v$(.$f)+, set: Some(|v: &mut $V, x| v$(.$f)+ = x) },
        )
    };
    // The accessor of an Integer backed by the enum `$E` at the field path.
    (@integer $V:ty, $E:ty, $(.$f:ident)+) => {
        $crate::variant::Accessor::Integer {
            get: |v: &$V| $crate::variants::rows::IntegerEnum::code(v$(.$f)+),
            // The layer has checked the range, which is exactly the decodable codes.
            set: Some(|v: &mut $V, x| {
                if let Some(e) = <$E as $crate::variants::rows::IntegerEnum>::decode(x) {
                    v$(.$f)+ = e;
                }
            }),
        }
    };
    ($V:ty; integer input $name:expr, $vr:expr, $E:ty, $(.$f:ident)+, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Input, $crate::variant::Variability::Discrete,
            "", Some(<$E as $crate::variants::rows::IntegerEnum>::range()), None, $desc,
            $crate::variants::rows::row!(@integer $V, $E, $(.$f)+),
        )
    };
    ($V:ty; integer $name:expr, $vr:expr, $var:ident, $E:ty, $(.$f:ident)+, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Parameter, $crate::variants::rows::row!(@variability $var),
            "", Some(<$E as $crate::variants::rows::IntegerEnum>::range()), None, $desc,
            $crate::variants::rows::row!(@integer $V, $E, $(.$f)+),
        )
    };
    ($V:ty; integer output $name:expr, $vr:expr, get $get:expr, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Output, $crate::variant::Variability::Discrete,
            "", None, Some(&[]), $desc,
            $crate::variant::Accessor::Integer { get: $get, set: None },
        )
    };
    ($V:ty; local $name:expr, $vr:expr, $unit:expr, get $get:expr, $desc:expr) => {
        $crate::variants::rows::variable::<$V>(
            $name, $vr, $crate::variant::Causality::Local, $crate::variant::Variability::Continuous,
            $unit, None, None, $desc,
            $crate::variant::Accessor::Real { get: $get, set: None },
        )
    };
}
pub(crate) use row;

/// Description of a_B_x, a_B_y, a_B_z.
pub const A_B: &str = "Base acceleration a_B in base coordinates (x forward, y starboard, z down), gravity included: (0, 0, g) at rest";
/// Description of w_B_x, w_B_y, w_B_z.
pub const W_B: &str = "Angular rate w_B of the base (carrier) in base coordinates";
/// Description of `g`.
pub const G: &str = "Gravity; the plant's and the accelerometer scaling of eq 21";
/// Descriptions of theta_min, theta_max (the plant's stops, the controller's travel).
pub const THETA_MIN: &str = "Elevation's lower end of travel: the plant's stop (with el_stops), the pointing loop's command stays point_margin above it; below theta_max";
pub const THETA_MAX: &str = "Elevation's upper end of travel: the plant's stop (with el_stops), the pointing loop's command stays point_margin below it; above theta_min";
/// The range of `rtol`, to which an experiment's tolerance is clamped too.
pub const RTOL_RANGE: (f64, f64) = (1e-12, 1e-2);

/// a_B_x, a_B_y, a_B_z (every variant reads the accelerometer).
macro_rules! acceleration_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; input "a_B_x", 3, "m/s2", .carrier.a_b.x, $crate::variants::rows::A_B),
            $crate::variants::rows::row!($V; input "a_B_y", 4, "m/s2", .carrier.a_b.y, $crate::variants::rows::A_B),
            $crate::variants::rows::row!($V; input "a_B_z", 5, "m/s2", .carrier.a_b.z, $crate::variants::rows::A_B),
        ]
    };
}
pub(crate) use acceleration_inputs;

/// w_B_x, w_B_y, w_B_z (the variants with the plant).
macro_rules! rotation_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; input "w_B_x", 6, "rad/s", .carrier.w_b.x, $crate::variants::rows::W_B),
            $crate::variants::rows::row!($V; input "w_B_y", 7, "rad/s", .carrier.w_b.y, $crate::variants::rows::W_B),
            $crate::variants::rows::row!($V; input "w_B_z", 8, "rad/s", .carrier.w_b.z, $crate::variants::rows::W_B),
        ]
    };
}
pub(crate) use rotation_inputs;

/// Description of the aircraft's specific force, rates, angular acceleration, mount vibration.
pub const AC_F: &str = "Aircraft specific force at its reference point in body axes (x forward, y right, z down), what an accelerometer there reads: (0, 0, -g) at rest and level; read when carrier_frame = 1";
pub const AC_W: &str = "Aircraft body rates (p, q, r) in body axes; read when carrier_frame = 1";
pub const AC_DW: &str = "Aircraft body angular acceleration (dp/dt, dq/dt, dr/dt) in body axes; read when carrier_frame = 1";
pub const MOUNT_F: &str = "Structural vibration at the mount as extra specific force, in base axes; read when carrier_frame = 1";
pub const MOUNT_R: &str =
    "Gimbal origin (where its axes meet) relative to the aircraft reference point, in body axes";
pub const MOUNT_ANGLE: &str = "Base frame relative to the body axes, Z-Y-X order: C = R_x(mount_roll) R_y(mount_pitch) R_z(mount_yaw) maps body into base coordinates";

/// The aircraft's inputs in `gimbal_model::mount`'s order (its `N_AIRCRAFT` columns): the
/// aircraft's motion at its reference point, then the mount's vibration in base axes.
pub const AIRCRAFT_INPUTS: [&str; N_AIRCRAFT] = [
    "ac_f_x",
    "ac_f_y",
    "ac_f_z",
    "ac_w_x",
    "ac_w_y",
    "ac_w_z",
    "ac_dw_x",
    "ac_dw_y",
    "ac_dw_z",
    "mount_f_x",
    "mount_f_y",
    "mount_f_z",
];

/// The inputs the accelerometer reading a_B depends on, in either frame: all of a_B (the
/// elevation's feedforward, eq 21), the aircraft's motion through the lever arm, and the
/// mount's vibration in base axes.
pub const ACCELEROMETER_EL: [&str; 15] = join(&[&["a_B_x", "a_B_y", "a_B_z"], &AIRCRAFT_INPUTS]);
/// The same for the azimuth's feedforward (eq 7), which reads only a_B's x, y: the mount's
/// vibration along z_B (the last aircraft input) cannot reach them.
pub const ACCELEROMETER_AZ: [&str; 13] = join(&[
    &["a_B_x", "a_B_y"],
    AIRCRAFT_INPUTS.split_at(N_AIRCRAFT - 1).0,
]);

/// The names of `parts`, one after the other; N must be their total count (checked when the
/// constant is evaluated, so a wrong N does not compile).
pub const fn join<const N: usize>(parts: &[&[&'static str]]) -> [&'static str; N] {
    concat(parts, "")
}

/// `parts` one after the other in one array of `N` (a const list built from others), e.g. a
/// variant's state list from the plant's; `fill` only initializes.
pub const fn concat<T: Copy, const N: usize>(parts: &[&[T]], fill: T) -> [T; N] {
    let mut out = [fill; N];
    let (mut n, mut p) = (0, 0);
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[n] = parts[p][i];
            n += 1;
            i += 1;
        }
        p += 1;
    }
    assert!(n == N, "concat: N is not the number of elements");
    out
}

/// carrier_frame and the mount (every variant: the controller's accelerometer reads the same
/// base motion as the plant).
macro_rules! mount_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; integer "carrier_frame", 500, fixed, gimbal_model::mount::CarrierFrame, .aircraft.frame, "Frame of the carrier inputs: 0 the base's motion a_B_*, w_B_*; 1 the aircraft's motion ac_f_*, ac_w_*, ac_dw_*, mount_f_* through the mount (a_B_*, w_B_* not read): a_B = -(C (f + dw x r + w x (w x r)) + mount_f), w_B = C w"),
            $crate::variants::rows::row!($V; parameter "mount_x", 501, fixed, "m", [-1e3, 1e3], .aircraft.mount.r.x, $crate::variants::rows::MOUNT_R),
            $crate::variants::rows::row!($V; parameter "mount_y", 502, fixed, "m", [-1e3, 1e3], .aircraft.mount.r.y, $crate::variants::rows::MOUNT_R),
            $crate::variants::rows::row!($V; parameter "mount_z", 503, fixed, "m", [-1e3, 1e3], .aircraft.mount.r.z, $crate::variants::rows::MOUNT_R),
            $crate::variants::rows::row!($V; parameter "mount_roll", 504, fixed, "rad", [-10.0, 10.0], .aircraft.mount.roll, $crate::variants::rows::MOUNT_ANGLE),
            $crate::variants::rows::row!($V; parameter "mount_pitch", 505, fixed, "rad", [-10.0, 10.0], .aircraft.mount.pitch, $crate::variants::rows::MOUNT_ANGLE),
            $crate::variants::rows::row!($V; parameter "mount_yaw", 506, fixed, "rad", [-10.0, 10.0], .aircraft.mount.yaw, $crate::variants::rows::MOUNT_ANGLE),
        ]
    };
}
pub(crate) use mount_parameters;

/// The aircraft's motion inputs (every variant).
macro_rules! aircraft_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; input "ac_f_x", 510, "m/s2", .aircraft.motion.f.x, $crate::variants::rows::AC_F),
            $crate::variants::rows::row!($V; input "ac_f_y", 511, "m/s2", .aircraft.motion.f.y, $crate::variants::rows::AC_F),
            $crate::variants::rows::row!($V; input "ac_f_z", 512, "m/s2", .aircraft.motion.f.z, $crate::variants::rows::AC_F),
            $crate::variants::rows::row!($V; input "ac_w_x", 513, "rad/s", .aircraft.motion.w.x, $crate::variants::rows::AC_W),
            $crate::variants::rows::row!($V; input "ac_w_y", 514, "rad/s", .aircraft.motion.w.y, $crate::variants::rows::AC_W),
            $crate::variants::rows::row!($V; input "ac_w_z", 515, "rad/s", .aircraft.motion.w.z, $crate::variants::rows::AC_W),
            $crate::variants::rows::row!($V; input "ac_dw_x", 516, "rad/s2", .aircraft.motion.dw.x, $crate::variants::rows::AC_DW),
            $crate::variants::rows::row!($V; input "ac_dw_y", 517, "rad/s2", .aircraft.motion.dw.y, $crate::variants::rows::AC_DW),
            $crate::variants::rows::row!($V; input "ac_dw_z", 518, "rad/s2", .aircraft.motion.dw.z, $crate::variants::rows::AC_DW),
            $crate::variants::rows::row!($V; input "mount_f_x", 519, "m/s2", .aircraft.motion.f_mount.x, $crate::variants::rows::MOUNT_F),
            $crate::variants::rows::row!($V; input "mount_f_y", 520, "m/s2", .aircraft.motion.f_mount.y, $crate::variants::rows::MOUNT_F),
            $crate::variants::rows::row!($V; input "mount_f_z", 521, "m/s2", .aircraft.motion.f_mount.z, $crate::variants::rows::MOUNT_F),
        ]
    };
}
pub(crate) use aircraft_inputs;

/// The least `u_bus` [V] an FMU takes: the bus must be positive (i_bus = P_bus / u_bus), and
/// a dead bus is no operating point of the drives.
pub const U_BUS_MIN: f64 = 1e-3;

/// The `u_bus` input (every variant): its row with the lower bound [`U_BUS_MIN`].
macro_rules! bus_input {
    ($V:ty) => {{
        let mut v = $crate::variants::rows::row!($V; input "u_bus", 540, "V", .aircraft.u_bus, "Supply voltage of the drive amplifiers (the aircraft's DC bus, nominal 28 V): no motor voltage exceeds +-min(u_max, u_bus); the controller saturates to it, the plant's amplifiers clip to +-u_bus. Positive (at least 1e-3 V): i_bus = P_bus/u_bus");
        v.min = Some($crate::variants::rows::U_BUS_MIN);
        v
    }};
}
pub(crate) use bus_input;

/// The power outputs of the variants with the plant; the three lists are the inputs that P_az,
/// P_el and P_bus, i_bus depend on directly (the commanded voltages where they are inputs,
/// and u_bus, which clips them).
macro_rules! power_outputs {
    ($V:ty, [$($az:literal),*], [$($el:literal),*], [$($all:literal),*]) => {
        [
            $crate::variants::rows::row!($V; output "P_az", 541, continuous, "W", .plant.power.p_az, [$($az),*], "Electrical power into the azimuth armature, u i with u the voltage the drive delivers (clipped to +-u_bus); negative when braking"),
            $crate::variants::rows::row!($V; output "P_el", 542, continuous, "W", .plant.power.p_el, [$($el),*], "Electrical power into the elevation armature, u i; negative when braking"),
            $crate::variants::rows::row!($V; output "P_bus", 543, continuous, "W", .plant.power.p_bus, [$($all),*], "Power the bus delivers: sum over the axes of P/drive_efficiency when P > 0 and P drive_efficiency when P < 0 (braking returns energy), plus P_idle"),
            $crate::variants::rows::row!($V; output "i_bus", 544, continuous, "A", .plant.power.i_bus, [$($all),*], "Bus current P_bus/u_bus"),
            $crate::variants::rows::row!($V; output "E_bus", 545, continuous, "J", .plant.energy, [], "Energy the bus delivered since the start, the integral of P_bus: exact from the armature equation over each held voltage (Co-Simulation), a continuous state under Model Exchange"),
        ]
    };
}
pub(crate) use power_outputs;

/// The drives' parameters (the variants with the plant).
macro_rules! drive_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; parameter "drive_efficiency", 546, fixed, "1", [1e-3, 1.0], .plant.params.drive.efficiency, "Efficiency eta of each drive amplifier: the bus delivers P/eta for an armature power P > 0 and takes back P eta when braking"),
            $crate::variants::rows::row!($V; parameter "P_idle", 547, fixed, "W", [0.0, 1e6], .plant.params.drive.p_idle, "Standing draw of the drive electronics, added to P_bus"),
        ]
    };
}
pub(crate) use drive_parameters;

/// What the end stops show, in every variant with the plant.
pub trait EndStops {
    /// The contact as the plant runs, or (before initialization) as it will start.
    fn contact(&self) -> Contact;
    /// Model Exchange's event indicators, [`gimbal_model::plant::Plant::event_indicators`].
    fn stop_gaps(&self) -> [f64; 2];
}

/// at_stop and the two event indicators (Model Exchange's; FMI 3.0 names them in its
/// ModelStructure), of a variant with [`EndStops`].
macro_rules! end_stop_rows {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; integer output "at_stop", 112, get |v: &$V| $crate::variants::rows::EndStops::contact(v).at_stop(), "Elevation end stop in contact: -1 at theta_min, 0 free, 1 at theta_max (always 0 without el_stops); under Model Exchange it changes at an event where stop_gap_min or stop_gap_max is zero or negative (the state event of its crossing)"),
            $crate::variants::rows::row!($V; local "stop_gap_min", 440, "rad", get |v: &$V| $crate::variants::rows::EndStops::stop_gaps(v)[0], "Event indicator: theta - theta_min, pressed into theta_min theta_min + 1e-10 - theta; positive while the contact holds (1 without el_stops: no event)"),
            $crate::variants::rows::row!($V; local "stop_gap_max", 441, "rad", get |v: &$V| $crate::variants::rows::EndStops::stop_gaps(v)[1], "Event indicator: theta_max - theta, pressed into theta_max theta - theta_max + 1e-10; positive while the contact holds (1 without el_stops: no event)"),
        ]
    };
}
pub(crate) use end_stop_rows;

/// The event indicators' names (the variables of [`end_stop_rows`]), in order.
pub const STOP_INDICATORS: [&str; 2] = ["stop_gap_min", "stop_gap_max"];

/// Model Exchange's dependencies of [`end_stop_rows`]' variables: theta alone (at_stop is set
/// from it at the state events).
pub fn stop_dependencies(unknown: &str) -> Option<Vec<&'static str>> {
    (unknown == "at_stop" || STOP_INDICATORS.contains(&unknown)).then(|| vec!["x_theta"])
}

/// omega_az_ref, omega_el_ref.
macro_rules! reference_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; input "omega_az_ref", 20, "rad/s", .controller.refs.omega_az, "Azimuth inertial rate reference"),
            $crate::variants::rows::row!($V; input "omega_el_ref", 21, "rad/s", .controller.refs.omega_el, "Elevation inertial rate reference"),
        ]
    };
}
pub(crate) use reference_inputs;

/// `row` with the range [`lo`, `hi`]: the pointing's inputs have no physical bound, but theirs
/// keep its arithmetic (differences of positions, velocities over ranges) finite.
pub fn bounded<V>(mut row: Variable<V>, lo: f64, hi: f64) -> Variable<V> {
    row.min = Some(lo);
    row.max = Some(hi);
    row
}

/// Descriptions of the navigation and target inputs.
pub const NAV_ATTITUDE: &str = "Navigation attitude relative to the local north-east-down frame N (flat earth), Z-Y-X: C_N = R_x(nav_roll) R_y(nav_pitch) R_z(nav_yaw) maps N into the body axes (carrier_frame = 1) or the base axes (0)";
pub const NAV_POSITION: &str = "Navigation position in N of the aircraft's reference point (carrier_frame = 1) or of the gimbal centre (0)";
pub const NAV_VELOCITY: &str = "Navigation velocity in N of the aircraft's reference point (carrier_frame = 1) or of the gimbal centre (0)";
pub const TARGET_POSITION: &str = "Target position in N (pointing_mode 2)";
pub const TARGET_VELOCITY: &str =
    "Target velocity in N (pointing_mode 2: the line's rate is fed forward)";

/// The navigation's attitude (every variant: the plant's and the closed loop's los_bearing,
/// los_elevation, the controller's boresight in N).
macro_rules! nav_attitude_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_roll", 553, "rad", .aircraft.nav.attitude.x, $crate::variants::rows::NAV_ATTITUDE), -1e6, 1e6),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_pitch", 554, "rad", .aircraft.nav.attitude.y, $crate::variants::rows::NAV_ATTITUDE), -1e6, 1e6),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_yaw", 555, "rad", .aircraft.nav.attitude.z, $crate::variants::rows::NAV_ATTITUDE), -1e6, 1e6),
        ]
    };
}
pub(crate) use nav_attitude_inputs;

/// The pointing command, the navigation's position and velocity and the target (the variants
/// with the controller).
macro_rules! pointing_inputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; integer input "pointing_mode", 550, gimbal_model::pointing::PointingMode, .controller.refs.aim.mode, "What the sight follows, read at each sample: 0 the rate references omega_az_ref, omega_el_ref; 1 the joint angles psi_cmd, theta_cmd; 2 the direction from the gimbal centre to the target; 3 the direction in N the boresight had when the mode began. A change is bumpless (the rate references continue and the difference fades in point_fade)"),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "psi_cmd", 551, "rad", .controller.refs.aim.psi_cmd, "Azimuth joint angle command (pointing_mode 1)"), -1e6, 1e6),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "theta_cmd", 552, "rad", .controller.refs.aim.theta_cmd, "Elevation joint angle command (pointing_mode 1), kept within [theta_min + point_margin, theta_max - point_margin]"), -1e3, 1e3),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_pos_n", 556, "m", .aircraft.nav.position.x, $crate::variants::rows::NAV_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_pos_e", 557, "m", .aircraft.nav.position.y, $crate::variants::rows::NAV_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_pos_d", 558, "m", .aircraft.nav.position.z, $crate::variants::rows::NAV_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_vel_n", 559, "m/s", .aircraft.nav.velocity.x, $crate::variants::rows::NAV_VELOCITY), -1e5, 1e5),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_vel_e", 560, "m/s", .aircraft.nav.velocity.y, $crate::variants::rows::NAV_VELOCITY), -1e5, 1e5),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "nav_vel_d", 561, "m/s", .aircraft.nav.velocity.z, $crate::variants::rows::NAV_VELOCITY), -1e5, 1e5),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_n", 562, "m", .controller.refs.aim.target.position.x, $crate::variants::rows::TARGET_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_e", 563, "m", .controller.refs.aim.target.position.y, $crate::variants::rows::TARGET_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_d", 564, "m", .controller.refs.aim.target.position.z, $crate::variants::rows::TARGET_POSITION), -1e9, 1e9),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_vel_n", 565, "m/s", .controller.refs.aim.target.velocity.x, $crate::variants::rows::TARGET_VELOCITY), -1e5, 1e5),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_vel_e", 566, "m/s", .controller.refs.aim.target.velocity.y, $crate::variants::rows::TARGET_VELOCITY), -1e5, 1e5),
            $crate::variants::rows::bounded($crate::variants::rows::row!($V; input "target_vel_d", 567, "m/s", .controller.refs.aim.target.velocity.z, $crate::variants::rows::TARGET_VELOCITY), -1e5, 1e5),
        ]
    };
}
pub(crate) use pointing_inputs;

/// The real inputs of [`pointing_inputs!`] (pointing_mode is an Integer), and the navigation's
/// attitude: what a sample reads of the pointing command.
pub const POINTING_REALS: [&str; 17] = [
    "psi_cmd",
    "theta_cmd",
    "nav_roll",
    "nav_pitch",
    "nav_yaw",
    "nav_pos_n",
    "nav_pos_e",
    "nav_pos_d",
    "nav_vel_n",
    "nav_vel_e",
    "nav_vel_d",
    "target_n",
    "target_e",
    "target_d",
    "target_vel_n",
    "target_vel_e",
    "target_vel_d",
];

/// What the pointing error reads besides the mode and the encoders: the attitude, the
/// positions and the commanded angles (not the velocities, which only feed forward); the first
/// nine are what target_range reads ([`TARGET_RANGE_READS`]).
pub const POINTING_GEOMETRY: [&str; 11] = [
    "nav_roll",
    "nav_pitch",
    "nav_yaw",
    "nav_pos_n",
    "nav_pos_e",
    "nav_pos_d",
    "target_n",
    "target_e",
    "target_d",
    "psi_cmd",
    "theta_cmd",
];

/// What target_range reads: the gimbal centre p + C_N^T r and the target.
pub const TARGET_RANGE_READS: &[&str] = POINTING_GEOMETRY.split_at(9).0;

/// The outer pointing loop's parameters (the variants with the controller).
macro_rules! pointing_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; parameter "point_rate_max", 570, tunable, "rad/s", [1e-6, 1e3], .controller.params.pointing.rate_max, "Bound on each rate reference in pointing_mode 1-3 (near the keyhole theta = +-pi/2 the azimuth's needed rate grows as 1/cos(theta))"),
            $crate::variants::rows::row!($V; parameter "point_K", 571, tunable, "1/s", [0.0, 1e3], .controller.params.pointing.gain, "Outer-loop gain K: joint-rate command K (angle error) plus the commanded direction's own joint rate (default 8/s, a tenth of the rate loops' crossover)"),
            $crate::variants::rows::row!($V; parameter "point_margin", 572, tunable, "rad", [0.0, 10.0], .controller.params.pointing.margin, "The elevation command stays this far inside [theta_min, theta_max]"),
            $crate::variants::rows::row!($V; parameter "point_fade", 573, tunable, "s", [0.0, 1e3], .controller.params.pointing.fade, "Time constant in which the rate references' jump at a pointing_mode change fades (bumpless transfer; 0: none)"),
            $crate::variants::rows::row!($V; integer "gyro_placement", 574, fixed, gimbal_model::pointing::GyroPlacement, .controller.params.pointing.placement, "Where the gyros sit: 0 the azimuth gyro on the azimuth frame (omega_az); 1 both on the payload: the azimuth loop regulates omega_los_xel and its feedback voltage is scaled by 1/cos(theta), bounded by secant_max (with pointing_mode 0, omega_az_ref is then the cross-elevation rate's reference)"),
            $crate::variants::rows::row!($V; parameter "secant_max", 575, fixed, "1", [1.0, 1e3], .controller.params.pointing.secant_max, "Bound on 1/|cos(theta)| of the payload-gyro azimuth loop (gyro_placement 1)"),
        ]
    };
}
pub(crate) use pointing_parameters;

/// The pointing outputs of the last sample (the variants with the controller).
macro_rules! pointing_outputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; output "point_error", 580, discrete, "rad", .controller.command.pointing.error, [], "Angle between the boresight and the commanded direction at the last sample (0 in pointing_mode 0)"),
            $crate::variants::rows::row!($V; output "point_error_el", 581, discrete, "rad", .controller.command.pointing.error_el, [], "point_error's component about y_E: positive where the boresight must turn positively (up) about y_E"),
            $crate::variants::rows::row!($V; output "point_error_xel", 582, discrete, "rad", .controller.command.pointing.error_xel, [], "point_error's component about z_E: positive where the boresight must turn positively (right) about z_E"),
            $crate::variants::rows::row!($V; output "target_range", 583, discrete, "m", .controller.command.pointing.range, [], "Distance |p_target - p_O| from the gimbal centre to the target at the last sample"),
        ]
    };
}
pub(crate) use pointing_outputs;

/// The line of sight in N (the variants with the plant).
macro_rules! ned_outputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; output "los_bearing", 584, continuous, "rad", .plant.los_bearing, ["nav_roll", "nav_pitch", "nav_yaw"], "Bearing of the line of sight in N: atan2(b_e, b_n) with b = C_N^T C^T (R_B^E)^T (1, 0, 0)"),
            $crate::variants::rows::row!($V; output "los_elevation", 585, continuous, "rad", .plant.los_elevation, ["nav_roll", "nav_pitch"], "Elevation of the line of sight in N (the yaw does not change it), positive up: atan2(-b_d, hypot(b_n, b_e))"),
        ]
    };
}
pub(crate) use ned_outputs;

/// The plant's outputs (eqs 6-12 at the current state), with their direct input dependencies.
macro_rules! plant_outputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; output "psi", 100, continuous, "rad", .plant.outputs.psi, [], "Azimuth joint angle psi"),
            $crate::variants::rows::row!($V; output "theta", 101, continuous, "rad", .plant.outputs.theta, [], "Elevation joint angle theta"),
            $crate::variants::rows::row!($V; output "psi_dot", 102, continuous, "rad/s", .plant.outputs.psi_dot, ["w_B_z", "ac_w_x", "ac_w_y", "ac_w_z"], "Azimuth joint rate dpsi/dt = omega_az - w_Bz"),
            $crate::variants::rows::row!($V; output "theta_dot", 103, continuous, "rad/s", .plant.outputs.theta_dot, ["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"], "Elevation joint rate dtheta/dt = omega_el - (R_B^A w_B)_y"),
            $crate::variants::rows::row!($V; output "omega_az", 104, continuous, "rad/s", .plant.outputs.omega_az, [], "Azimuth inertial rate (the azimuth gyro signal)"),
            $crate::variants::rows::row!($V; output "omega_el", 105, continuous, "rad/s", .plant.outputs.omega_el, [], "Elevation inertial rate (the elevation gyro signal)"),
            $crate::variants::rows::row!($V; output "i_az", 106, continuous, "A", .plant.outputs.i_az, [], "Azimuth motor current"),
            $crate::variants::rows::row!($V; output "i_el", 107, continuous, "A", .plant.outputs.i_el, [], "Elevation motor current"),
            $crate::variants::rows::row!($V; output "T_bal_az", 108, continuous, "N.m", .plant.outputs.t_bal_az, ["a_B_x", "a_B_y", "ac_f_x", "ac_f_y", "ac_f_z", "ac_w_x", "ac_w_y", "ac_w_z", "ac_dw_x", "ac_dw_y", "ac_dw_z", "mount_f_x", "mount_f_y"], "Azimuth unbalance torque T_Az (eq 7)"),
            $crate::variants::rows::row!($V; output "T_bal_el", 109, continuous, "N.m", .plant.outputs.t_bal_el, ["a_B_x", "a_B_y", "a_B_z", "ac_f_x", "ac_f_y", "ac_f_z", "ac_w_x", "ac_w_y", "ac_w_z", "ac_dw_x", "ac_dw_y", "ac_dw_z", "mount_f_x", "mount_f_y", "mount_f_z"], "Elevation unbalance torque T_Ey (eq 6)"),
            $crate::variants::rows::row!($V; output "T_fric_az", 110, continuous, "N.m", .plant.outputs.t_fric_az, ["w_B_z", "ac_w_x", "ac_w_y", "ac_w_z"], "Azimuth LuGre friction torque (eq 12)"),
            $crate::variants::rows::row!($V; output "T_fric_el", 111, continuous, "N.m", .plant.outputs.t_fric_el, ["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"], "Elevation LuGre friction torque (eq 12)"),
            $crate::variants::rows::row!($V; output "los_az", 530, continuous, "rad", .plant.los.az, [], "Line of sight (x_E) azimuth relative to the body axes (the base axes when carrier_frame = 0): l = C^T (R_B^E)^T (1, 0, 0), los_az = atan2(l_y, l_x)"),
            $crate::variants::rows::row!($V; output "los_el", 531, continuous, "rad", .plant.los.el, [], "Line of sight elevation relative to the body axes (the base axes when carrier_frame = 0), positive up: atan2(-l_z, hypot(l_x, l_y))"),
            $crate::variants::rows::row!($V; output "omega_los_el", 532, continuous, "rad/s", .plant.los.omega_el, [], "Inertial rate of the line of sight about y_E (what smears an image): omega_el"),
            $crate::variants::rows::row!($V; output "omega_los_xel", 533, continuous, "rad/s", .plant.los.omega_xel, ["w_B_x", "w_B_y", "ac_w_x", "ac_w_y", "ac_w_z"], "Inertial rate of the line of sight about z_E, cross-elevation (what smears an image): sin(theta) (R_B^A w_B)_x + cos(theta) omega_az"),
        ]
    };
}
pub(crate) use plant_outputs;

/// The controller's outputs: held from the last sample, so they depend on no input between
/// steps.
macro_rules! controller_outputs {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; output "u_az", 1, discrete, "V", .controller.command.u_az, [], "Azimuth motor voltage (what the motor receives)"),
            $crate::variants::rows::row!($V; output "u_el", 2, discrete, "V", .controller.command.u_el, [], "Elevation motor voltage (what the motor receives)"),
            $crate::variants::rows::row!($V; output "u_ff_az", 10, discrete, "V", .controller.command.u_ff_az, [], "Azimuth feedforward voltage of the last sample (eq 7; 0 while the ff_az_P_* coefficients and their estimates are 0)"),
            $crate::variants::rows::row!($V; output "u_ff_el", 11, discrete, "V", .controller.command.u_ff_el, [], "Elevation feedforward voltage of the last sample"),
            $crate::variants::rows::row!($V; output "u_fb_az", 12, discrete, "V", .controller.command.u_fb_az, [], "Azimuth PI feedback voltage of the last sample"),
            $crate::variants::rows::row!($V; output "u_fb_el", 13, discrete, "V", .controller.command.u_fb_el, [], "Elevation PI feedback voltage of the last sample"),
            $crate::variants::rows::row!($V; output "ff_el_A_hat", 30, discrete, "V", .controller.estimates.el_a, [], "Estimate of ff_el_A after the last sample: starts at ff_el_A, restarts there whenever ff_el_A is set, moves only while ff_adapt is true"),
            $crate::variants::rows::row!($V; output "ff_el_B_hat", 31, discrete, "V", .controller.estimates.el_b, [], "Estimate of ff_el_B after the last sample: starts at ff_el_B, restarts there whenever ff_el_B is set, moves only while ff_adapt is true"),
            $crate::variants::rows::row!($V; output "ff_az_P_x0_hat", 32, discrete, "V", .controller.estimates.az.p_x0, [], "Estimate of ff_az_P_x0 after the last sample: starts at ff_az_P_x0, restarts there whenever ff_az_P_x0 is set, moves only while ff_adapt is true"),
            $crate::variants::rows::row!($V; output "ff_az_P_xc_hat", 33, discrete, "V", .controller.estimates.az.p_xc, [], "Estimate of ff_az_P_xc after the last sample: starts at ff_az_P_xc, restarts there whenever ff_az_P_xc is set, moves only while ff_adapt is true"),
            $crate::variants::rows::row!($V; output "ff_az_P_xs_hat", 34, discrete, "V", .controller.estimates.az.p_xs, [], "Estimate of ff_az_P_xs after the last sample: starts at ff_az_P_xs, restarts there whenever ff_az_P_xs is set, moves only while ff_adapt is true"),
            $crate::variants::rows::row!($V; output "ff_az_P_y_hat", 35, discrete, "V", .controller.estimates.az.p_y, [], "Estimate of ff_az_P_y after the last sample: starts at ff_az_P_y, restarts there whenever ff_az_P_y is set, moves only while ff_adapt is true"),
        ]
    };
}
pub(crate) use controller_outputs;

/// Largest sensor seed: every integer up to 2^53 is a Real exactly.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

/// The sensors' noise, bias and encoder rows of every variant with the controller
/// ([`gimbal_model::sensors`]; all 0 = ideal sensors). Noise is given as the one-sided power
/// spectral density N^2, since FMI units take integer exponents and N's sqrt(Hz) has none: N
/// [unit/sqrt(Hz)] is its square root, the per-sample standard deviation N / sqrt(T_sample).
/// The seed and the encoder resolution are integers held in Real rows (rounded when set).
macro_rules! sensor_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; parameter "sensor_seed", 330, fixed, "1", [0.0, $crate::variants::rows::MAX_SEED], get |v| v.controller.params.sensors.seed as f64, set |v, x| v.controller.params.sensors.seed = x.round() as u64, "Seed of the sensor noise (an integer, rounded): noise sample k of each channel is a function of (seed, k, channel) alone, so the same seed gives the same run whatever the communication step"),
            $crate::variants::rows::row!($V; parameter "gyro_noise_psd", 331, fixed, "rad2/s", [0.0, 1e3], .controller.params.sensors.gyro_noise_psd, "Power spectral density N^2 of both gyros' white rate noise (0: none); per-sample standard deviation N/sqrt(T_sample). Fibre-optic gyro preset: ARW 0.01 deg/sqrt(h), N = 2.909e-6 rad/s/sqrt(Hz), 8.46e-12 rad2/s"),
            $crate::variants::rows::row!($V; parameter "gyro_bias_az", 332, fixed, "rad/s", [-1e3, 1e3], .controller.params.sensors.gyro_bias_az, "Azimuth gyro bias (added to the rate it reads)"),
            $crate::variants::rows::row!($V; parameter "gyro_bias_el", 333, fixed, "rad/s", [-1e3, 1e3], .controller.params.sensors.gyro_bias_el, "Elevation gyro bias (added to the rate it reads)"),
            $crate::variants::rows::row!($V; parameter "acc_noise_psd", 335, fixed, "m2/s3", [0.0, 1e6], .controller.params.sensors.acc_noise_psd, "Power spectral density N^2 of the accelerometer's white noise on each axis (0: none); per-sample standard deviation N/sqrt(T_sample). MEMS preset: 100 ug/sqrt(Hz), N = 9.807e-4 m/s2/sqrt(Hz), 9.62e-7 m2/s3"),
            $crate::variants::rows::row!($V; parameter "acc_bias_x", 336, fixed, "m/s2", [-1e3, 1e3], get |v| v.controller.params.sensors.acc_bias[0], set |v, x| v.controller.params.sensors.acc_bias[0] = x, "Accelerometer bias on the base x axis"),
            $crate::variants::rows::row!($V; parameter "acc_bias_y", 337, fixed, "m/s2", [-1e3, 1e3], get |v| v.controller.params.sensors.acc_bias[1], set |v, x| v.controller.params.sensors.acc_bias[1] = x, "Accelerometer bias on the base y axis"),
            $crate::variants::rows::row!($V; parameter "acc_bias_z", 338, fixed, "m/s2", [-1e3, 1e3], get |v| v.controller.params.sensors.acc_bias[2], set |v, x| v.controller.params.sensors.acc_bias[2] = x, "Accelerometer bias on the base z axis"),
            $crate::variants::rows::row!($V; parameter "encoder_bits", 340, fixed, "1", [0.0, 52.0], get |v| v.controller.params.sensors.encoder_bits as f64, set |v, x| v.controller.params.sensors.encoder_bits = x.round() as u32, "Encoder resolution in bits (an integer, rounded; 0: ideal): the encoders read round(angle/q) q, q = 2 pi/2^bits (preset 19 bits: q = 1.2e-5 rad)"),
        ]
    };
}
pub(crate) use sensor_parameters;

/// The sensors' bandwidth rows, only where the signals between samples exist (the
/// closed loop): a first-order low-pass per gyro and accelerometer axis before the sample.
macro_rules! sensor_bandwidth_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; parameter "gyro_bandwidth", 334, fixed, "Hz", [0.0, 1e9], .controller.params.sensors.gyro_bandwidth, "Cutoff of both gyros' first-order low-pass before the sample (0: ideal)"),
            $crate::variants::rows::row!($V; parameter "acc_bandwidth", 339, fixed, "Hz", [0.0, 1e9], .controller.params.sensors.acc_bandwidth, "Cutoff of the accelerometer's first-order low-pass on each axis before the sample (0: ideal; MEMS preset 400 Hz)"),
        ]
    };
}
pub(crate) use sensor_bandwidth_parameters;

/// The rows of one drive axis, `$p` being "az_" or "el_" and `$a` the field `az` or `el`.
/// T_c and T_s are positive: g(v) (eq 11) is at least min(T_c, T_s)/sigma_0, and LuGre divides
/// by it (dz/dt = v - |v| z/g), so a zero made the friction torque NaN (no friction at all is
/// `friction = false`).
macro_rules! axis_parameters {
    ($V:ty, $p:literal, $a:ident, $base:literal, $axis:literal) => {
        [
            $crate::variants::rows::row!($V; parameter concat!($p, "J"), $base, fixed, "kg.m2", [1e-9, 1e6], .plant.params.$a.j, concat!($axis, " moment of inertia J")),
            $crate::variants::rows::row!($V; parameter concat!($p, "k_t"), $base + 1, fixed, "N.m/A", [1e-9, 1e6], .plant.params.$a.k_t, concat!($axis, " motor torque constant k_t")),
            $crate::variants::rows::row!($V; parameter concat!($p, "k_e"), $base + 2, fixed, "V.s/rad", [0.0, 1e6], .plant.params.$a.k_e, concat!($axis, " back-EMF constant k_e")),
            $crate::variants::rows::row!($V; parameter concat!($p, "R"), $base + 3, fixed, "Ohm", [1e-9, 1e9], .plant.params.$a.r, concat!($axis, " armature resistance R")),
            $crate::variants::rows::row!($V; parameter concat!($p, "L"), $base + 4, fixed, "H", [1e-12, 1e6], .plant.params.$a.l, concat!($axis, " armature inductance L")),
            $crate::variants::rows::row!($V; parameter concat!($p, "T_c"), $base + 5, fixed, "N.m", [1e-9, 1e6], .plant.params.$a.friction.t_c, concat!($axis, " Coulomb friction torque T_c (eq 11)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "T_s"), $base + 6, fixed, "N.m", [1e-9, 1e6], .plant.params.$a.friction.t_s, concat!($axis, " Stribeck (static) friction torque T_s >= T_c (eq 11)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "omega_s"), $base + 7, fixed, "rad/s", [1e-9, 1e6], .plant.params.$a.friction.omega_s, concat!($axis, " Stribeck velocity omega_s (eq 11)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "sigma_0"), $base + 8, fixed, "N.m/rad", [1e-9, 1e12], .plant.params.$a.friction.sigma_0, concat!($axis, " LuGre bristle stiffness sigma_0 (eq 12)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "sigma_1"), $base + 9, fixed, "N.m.s/rad", [0.0, 1e6], .plant.params.$a.friction.sigma_1, concat!($axis, " LuGre bristle damping sigma_1 (eq 12); Table I's 2.97 exceeds the passivity bound sigma_2 T_c/(T_s - T_c)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "sigma_2"), $base + 10, fixed, "N.m.s/rad", [0.0, 1e6], .plant.params.$a.friction.sigma_2, concat!($axis, " viscous friction sigma_2 (eq 12)")),
            $crate::variants::rows::row!($V; parameter concat!($p, "v_d"), $base + 11, fixed, "rad/s", [1e-9, 1e6], .plant.params.$a.friction.v_d, concat!($axis, " decay velocity of the velocity-dependent damping sigma_1 exp(-(v/v_d)^2)")),
            $crate::variants::rows::row!($V; boolean concat!($p, "friction"), $base + 12, fixed, .plant.params.$a.friction.enabled, concat!($axis, " LuGre friction on (false: no friction torque at all)")),
            $crate::variants::rows::row!($V; boolean concat!($p, "sigma_1_decay"), $base + 13, fixed, .plant.params.$a.friction.velocity_dependent_damping, concat!($axis, " use sigma_1(v) = sigma_1 exp(-(v/v_d)^2), a passive LuGre variant (off: the paper's constant sigma_1)")),
        ]
    };
}
pub(crate) use axis_parameters;

/// The plant's parameters: both axes, the unbalance, the initial state and the tolerance.
macro_rules! plant_parameters {
    ($V:ty) => {{
        let mut rows = Vec::from($crate::variants::rows::axis_parameters!($V, "az_", az, 200, "Azimuth"));
        rows.extend($crate::variants::rows::axis_parameters!($V, "el_", el, 220, "Elevation"));
        rows.extend([
            $crate::variants::rows::row!($V; parameter "m_E", 260, fixed, "kg", [0.0, 1e6], .plant.params.unbalance.m_e, "Mass of the elevation gimbal with payload m_E"),
            $crate::variants::rows::row!($V; parameter "r_E_x", 261, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_e.x, "Elevation centre-of-mass offset r_E, x in E coordinates"),
            $crate::variants::rows::row!($V; parameter "r_E_y", 262, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_e.y, "Elevation centre-of-mass offset r_E, y in E coordinates"),
            $crate::variants::rows::row!($V; parameter "r_E_z", 263, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_e.z, "Elevation centre-of-mass offset r_E, z in E coordinates"),
            $crate::variants::rows::row!($V; parameter "m_A", 264, fixed, "kg", [0.0, 1e6], .plant.params.unbalance.m_a, "Mass of the azimuth gimbal m_A"),
            $crate::variants::rows::row!($V; parameter "r_A_x", 265, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_a.x, "Azimuth centre-of-mass offset r_A, x in A coordinates"),
            $crate::variants::rows::row!($V; parameter "r_A_y", 266, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_a.y, "Azimuth centre-of-mass offset r_A, y in A coordinates"),
            $crate::variants::rows::row!($V; parameter "r_A_z", 267, fixed, "m", [-100.0, 100.0], .plant.params.unbalance.r_a.z, "Azimuth centre-of-mass offset r_A, z in A coordinates"),
            $crate::variants::rows::row!($V; parameter "psi_0", 270, fixed, "rad", [-1e6, 1e6], .plant.params.initial.psi, "Initial azimuth angle"),
            $crate::variants::rows::row!($V; parameter "theta_0", 271, fixed, "rad", [-1e6, 1e6], .plant.params.initial.theta, "Initial elevation angle"),
            $crate::variants::rows::row!($V; parameter "omega_az_0", 272, fixed, "rad/s", [-1e3, 1e3], .plant.params.initial.omega_az, "Initial azimuth inertial rate (friction starts in steady sliding)"),
            $crate::variants::rows::row!($V; parameter "omega_el_0", 273, fixed, "rad/s", [-1e3, 1e3], .plant.params.initial.omega_el, "Initial elevation inertial rate (friction starts in steady sliding)"),
            $crate::variants::rows::row!($V; boolean "rigid_body", 600, fixed, .plant.params.rigid.enabled, "The two-body gimbal: the azimuth frame and the elevation frame with the payload as rigid bodies about the gimbal centre, with the gyroscopic coupling and the base's angular acceleration (false: the paper's per-axis eqs 8-9, bit for bit)"),
            $crate::variants::rows::row!($V; parameter "az_J_x", 601, fixed, "kg.m2", [1e-9, 1e6], .plant.params.rigid.az_j_x, "Azimuth frame's inertia about x_A (with rigid_body)"),
            $crate::variants::rows::row!($V; parameter "az_J_y", 602, fixed, "kg.m2", [1e-9, 1e6], .plant.params.rigid.az_j_y, "Azimuth frame's inertia about y_A (with rigid_body); about z_A it is az_J - el_J_z"),
            $crate::variants::rows::row!($V; parameter "el_J_x", 603, fixed, "kg.m2", [1e-9, 1e6], .plant.params.rigid.el_j_x, "Elevation frame's (with the payload) inertia about x_E (with rigid_body); about y_E it is el_J"),
            $crate::variants::rows::row!($V; parameter "el_J_z", 604, fixed, "kg.m2", [1e-9, 1e6], .plant.params.rigid.el_j_z, "Elevation frame's (with the payload) inertia about z_E (with rigid_body); must be below az_J"),
            $crate::variants::rows::row!($V; boolean "el_stops", 605, fixed, .plant.params.stops.enabled, "End stops of the elevation: beyond [theta_min, theta_max] the contact torque -k (theta - limit) - c dtheta/dt acts (false: theta unbounded)"),
            $crate::variants::rows::row!($V; parameter "theta_min", 606, fixed, "rad", [-1e3, 1e3], .plant.params.stops.theta_min, $crate::variants::rows::THETA_MIN),
            $crate::variants::rows::row!($V; parameter "theta_max", 607, fixed, "rad", [-1e3, 1e3], .plant.params.stops.theta_max, $crate::variants::rows::THETA_MAX),
            $crate::variants::rows::row!($V; parameter "stop_stiffness", 608, fixed, "N.m/rad", [1e-9, 1e12], .plant.params.stops.stiffness, "End stop contact stiffness k (default el_J (120 rad/s)^2: arriving at 2 rad/s, the elevation stops within 10 mrad of the limit)"),
            $crate::variants::rows::row!($V; parameter "stop_damping", 609, fixed, "N.m.s/rad", [0.0, 1e9], .plant.params.stops.damping, "End stop contact damping c (default 2 el_J 120 rad/s: critically damped)"),
            // See PlantPart::effective_rtol.
            $crate::variants::rows::row!($V; parameter "rtol", 290, fixed, "1", [$crate::variants::rows::RTOL_RANGE.0, $crate::variants::rows::RTOL_RANGE.1], get |v| v.plant.rtol.unwrap_or(gimbal_model::plant::DEFAULT_RTOL), set |v, x| v.plant.rtol = Some(x), "Relative tolerance of the plant integrator (ROS4). Set explicitly, it is used whatever tolerance fmi2SetupExperiment gives; never set, the experiment's tolerance is used (clamped to this range), or this start value without one"),
        ]);
        rows
    }};
}
pub(crate) use plant_parameters;

/// The controller's parameters. Gains, feedforward settings and the computation delay are
/// tunable (the paper switches the feedforward on and off mid-experiment, Fig. 13).
macro_rules! controller_parameters {
    ($V:ty) => {
        [
            $crate::variants::rows::row!($V; parameter "T_sample", 300, fixed, "s", [1e-6, 1e3], .controller.params.t_sample, "Controller sample period T; samples at t_k = t_0 + k T"),
            $crate::variants::rows::row!($V; parameter "u_max", 301, tunable, "V", [1e-9, 1e6], .controller.params.u_max, "Voltage limit: u = sat(u_fb + u_ff, +-min(u_max, u_bus))"),
            $crate::variants::rows::row!($V; parameter "az_K_p", 302, tunable, "V.s/rad", [0.0, 1e9], .controller.params.az.k_p, "Azimuth rate loop proportional gain (default: 10 Hz crossover design)"),
            $crate::variants::rows::row!($V; parameter "az_K_i", 303, tunable, "V/rad", [0.0, 1e12], .controller.params.az.k_i, "Azimuth rate loop integral gain"),
            $crate::variants::rows::row!($V; parameter "el_K_p", 304, tunable, "V.s/rad", [0.0, 1e9], .controller.params.el.k_p, "Elevation rate loop proportional gain (default: 10 Hz crossover design)"),
            $crate::variants::rows::row!($V; parameter "el_K_i", 305, tunable, "V/rad", [0.0, 1e12], .controller.params.el.k_i, "Elevation rate loop integral gain"),
            $crate::variants::rows::row!($V; integer "ff_mode", 306, tunable, gimbal_model::controller::FeedforwardMode, .controller.params.ff_mode, "Feedforward of both axes (the azimuth's with the ff_az_P_* coefficients): 0 off, 1 the paper's reduced feedforward (eq 21), 2 eq 20 with a low-passed derivative, 3 eq 21 on encoders and accelerometer extrapolated over the hold and armature delay"),
            $crate::variants::rows::row!($V; parameter "ff_el_A", 307, tunable, "V", [-1e6, 1e6], .controller.params.ff_el_a, "Eq 17 coefficient A = m_E g r_Ez R/k_t (default: the default plant's)"),
            $crate::variants::rows::row!($V; parameter "ff_el_B", 308, tunable, "V", [-1e6, 1e6], .controller.params.ff_el_b, "Eq 17 coefficient B = m_E g r_Ex R/k_t (default: the default plant's)"),
            $crate::variants::rows::row!($V; boolean "computation_delay", 309, tunable, .controller.params.computation_delay, "Apply u_k from t_k+1 instead of t_k (one-sample delay)"),
            $crate::variants::rows::row!($V; parameter "ff_tau_e", 310, tunable, "s", [0.0, 1e3], .controller.params.ff_tau_e, "Armature time constant L/R assumed by ff_mode 2 and 3"),
            $crate::variants::rows::row!($V; parameter "ff_cutoff", 311, tunable, "Hz", [1e-6, 1e9], .controller.params.ff_cutoff, "Cutoff of the derivative low-pass of ff_mode 2"),
            $crate::variants::rows::row!($V; parameter "ff_az_P_x0", 312, tunable, "V", [-1e6, 1e6], .controller.params.ff_az.p_x0, "Azimuth feedforward (eq 7) coefficient P_x0 = g m_A r_Ax R/k_t of the azimuth drive (default 0: no azimuth feedforward; with ff_adapt, the estimate's start value)"),
            $crate::variants::rows::row!($V; parameter "ff_az_P_xc", 313, tunable, "V", [-1e6, 1e6], .controller.params.ff_az.p_xc, "Azimuth feedforward coefficient P_xc = g m_E r_Ex R/k_t of the azimuth drive, multiplying cos(theta) (default 0)"),
            $crate::variants::rows::row!($V; parameter "ff_az_P_xs", 314, tunable, "V", [-1e6, 1e6], .controller.params.ff_az.p_xs, "Azimuth feedforward coefficient P_xs = g m_E r_Ez R/k_t of the azimuth drive, multiplying sin(theta) (default 0)"),
            $crate::variants::rows::row!($V; parameter "ff_az_P_y", 315, tunable, "V", [-1e6, 1e6], .controller.params.ff_az.p_y, "Azimuth feedforward coefficient P_y = g (m_A r_Ay + m_E r_Ey) R/k_t of the azimuth drive (default 0); u_ff_az = (P_y a_Ax - (P_x0 + P_xc cos(theta) + P_xs sin(theta)) a_Ay)/g"),
            $crate::variants::rows::row!($V; parameter "ff_az_tau_e", 316, tunable, "s", [0.0, 1e3], .controller.params.ff_az_tau_e, "Armature time constant L/R of the azimuth drive assumed by ff_mode 2 and 3"),
            $crate::variants::rows::row!($V; boolean "ff_adapt", 320, tunable, .controller.params.adapt.enabled, "Estimate the feedforward coefficients of both axes online (RLS on the rate error), starting from ff_el_A, ff_el_B, ff_az_P_*; restarts whenever those are set to new values. false: the given coefficients, bit-identical to no estimator"),
            $crate::variants::rows::row!($V; parameter "ff_adapt_memory", 321, tunable, "s", [1e-3, 1e6], .controller.params.adapt.memory, "Forgetting time constant of the estimator: data older than this weigh 1/e"),
            $crate::variants::rows::row!($V; parameter "ff_adapt_gain", 322, tunable, "1", [1e-9, 1e6], .controller.params.adapt.gain, "Initial and largest covariance per coefficient (coefficients normalized by the loop's K_p): larger converges faster from a poor start and trusts the start values less"),
            $crate::variants::rows::row!($V; parameter "ff_adapt_bound", 323, tunable, "V", [0.0, 1e3], .controller.params.adapt.bound, "The estimates stay within the start values +- this bound"),
            $crate::variants::rows::row!($V; parameter "ff_adapt_a_min", 324, tunable, "m/s2", [0.0, 1e3], .controller.params.adapt.a_min, "Vibration level (RMS of the high-passed accelerometer in the axis' torque plane) below which the axis' estimates freeze"),
            $crate::variants::rows::row!($V; parameter "ff_adapt_v_min", 325, tunable, "rad/s", [0.0, 1e3], .controller.params.adapt.v_min, "Joint rate (from the encoder) below which the axis' estimates freeze for 0.25 s (stick-slip); a saturated voltage freezes them likewise"),
            $crate::variants::rows::row!($V; parameter "el_adapt_K_J", 326, tunable, "V.s2/rad", [1e-9, 1e6], .controller.params.el_model.k_j, "Estimator's model of the elevation drive: K_J = R J/k_t (default: the default plant's)"),
            $crate::variants::rows::row!($V; parameter "el_adapt_K_v", 327, tunable, "V.s/rad", [0.0, 1e6], .controller.params.el_model.k_v, "Estimator's model of the elevation drive: K_v = k_e + R sigma_2/k_t (default: the default plant's)"),
            $crate::variants::rows::row!($V; parameter "az_adapt_K_J", 328, tunable, "V.s2/rad", [1e-9, 1e6], .controller.params.az_model.k_j, "Estimator's model of the azimuth drive: K_J = R J/k_t (default: the default plant's)"),
            $crate::variants::rows::row!($V; parameter "az_adapt_K_v", 329, tunable, "V.s/rad", [0.0, 1e6], .controller.params.az_model.k_v, "Estimator's model of the azimuth drive: K_v = k_e + R sigma_2/k_t (default: the default plant's)"),
        ]
    };
}
pub(crate) use controller_parameters;
