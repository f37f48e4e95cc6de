//! Variable rows shared by the variants, written once and generic over small accessor traits:
//! the closed loop's table is the union of the plant's and the controller's rows, not a copy.
//!
//! Value references are the same for the same name in every FMU: inputs 1-29, plant outputs
//! 100-111, plant parameters 200-299, controller parameters 300-399.

use crate::variant::{Accessor, Causality, Initial, Variability, Variable};
use gimbal_model::carrier::CarrierState;
use gimbal_model::closed_loop::References;
use gimbal_model::controller::{Command, ControllerParams, FeedforwardMode};
use gimbal_model::params::PlantParams;
use gimbal_model::plant::{PlantOutputs, DEFAULT_RTOL};
use serde::{Deserialize, Serialize};

/// The carrier inputs a variant reads (all three read a_B; plant and closed loop w_B too).
pub trait CarrierInputs {
    fn carrier(&self) -> &CarrierState;
    fn carrier_mut(&mut self) -> &mut CarrierState;
}

/// The plant's share of a variant's data.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantPart {
    pub params: PlantParams,
    /// The `rtol` parameter, `None` until the importer sets it.
    pub rtol: Option<f64>,
    /// The tolerance given to fmi2SetupExperiment, if any.
    pub setup_tolerance: Option<f64>,
    pub outputs: PlantOutputs,
}

impl PlantPart {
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
}

/// A variant that contains the plant.
pub trait PlantSide: CarrierInputs {
    fn plant(&self) -> &PlantPart;
    fn plant_mut(&mut self) -> &mut PlantPart;
}

/// A variant that contains the controller.
pub trait ControllerSide: CarrierInputs {
    fn controller(&self) -> &ControllerPart;
    fn controller_mut(&mut self) -> &mut ControllerPart;
}

/// The gravity parameter `g`, one variable even where plant and controller both use it.
pub trait Gravity {
    fn g(&self) -> f64;
    fn set_g(&mut self, g: f64);
}

/// A Real row; the fields not given here are filled in by the caller with `..`.
#[allow(clippy::too_many_arguments)]
pub fn real<V>(
    name: &'static str,
    value_reference: u32,
    causality: Causality,
    variability: Variability,
    unit: &'static str,
    description: &'static str,
    get: fn(&V) -> f64,
    set: Option<fn(&mut V, f64)>,
) -> Variable<V> {
    let initial = match causality {
        Causality::Output => Some(Initial::Calculated),
        _ => None,
    };
    Variable {
        name,
        value_reference,
        causality,
        variability,
        initial,
        unit: (!unit.is_empty()).then_some(unit),
        min: None,
        max: None,
        description,
        depends_on: None,
        access: Accessor::Real { get, set },
    }
}

/// A Boolean parameter row.
pub fn boolean_parameter<V>(
    name: &'static str,
    value_reference: u32,
    variability: Variability,
    description: &'static str,
    get: fn(&V) -> bool,
    set: fn(&mut V, bool),
) -> Variable<V> {
    Variable {
        access: Accessor::Boolean {
            get,
            set: Some(set),
        },
        ..real(
            name,
            value_reference,
            Causality::Parameter,
            variability,
            "",
            description,
            |_| 0.0,
            None,
        )
    }
}

/// A parameter row with its allowed range (`unit` "1" for a dimensionless Real, "" for an
/// Integer, which has no unit).
#[allow(clippy::too_many_arguments)]
pub fn parameter<V>(
    name: &'static str,
    value_reference: u32,
    variability: Variability,
    unit: &'static str,
    (min, max): (f64, f64),
    description: &'static str,
    get: fn(&V) -> f64,
    set: fn(&mut V, f64),
) -> Variable<V> {
    Variable {
        min: Some(min),
        max: Some(max),
        ..real(
            name,
            value_reference,
            Causality::Parameter,
            variability,
            unit,
            description,
            get,
            Some(set),
        )
    }
}

/// An output row with its direct dependencies on inputs.
pub fn output<V>(
    name: &'static str,
    value_reference: u32,
    variability: Variability,
    unit: &'static str,
    description: &'static str,
    depends_on: &'static [&'static str],
    get: fn(&V) -> f64,
) -> Variable<V> {
    Variable {
        depends_on: Some(depends_on),
        ..real(
            name,
            value_reference,
            Causality::Output,
            variability,
            unit,
            description,
            get,
            None,
        )
    }
}

/// An input row (start value from the variant's default).
pub fn input<V>(
    name: &'static str,
    value_reference: u32,
    unit: &'static str,
    description: &'static str,
    get: fn(&V) -> f64,
    set: fn(&mut V, f64),
) -> Variable<V> {
    real(
        name,
        value_reference,
        Causality::Input,
        Variability::Continuous,
        unit,
        description,
        get,
        Some(set),
    )
}

/// a_B_x, a_B_y, a_B_z.
pub fn acceleration_inputs<V: CarrierInputs>() -> Vec<Variable<V>> {
    const D: &str = "Base acceleration a_B in base coordinates (x forward, y starboard, z down), gravity included: (0, 0, g) at rest";
    vec![
        input(
            "a_B_x",
            3,
            "m/s2",
            D,
            |v| v.carrier().a_b.x,
            |v, x| v.carrier_mut().a_b.x = x,
        ),
        input(
            "a_B_y",
            4,
            "m/s2",
            D,
            |v| v.carrier().a_b.y,
            |v, x| v.carrier_mut().a_b.y = x,
        ),
        input(
            "a_B_z",
            5,
            "m/s2",
            D,
            |v| v.carrier().a_b.z,
            |v, x| v.carrier_mut().a_b.z = x,
        ),
    ]
}

/// w_B_x, w_B_y, w_B_z.
pub fn rotation_inputs<V: PlantSide>() -> Vec<Variable<V>> {
    const D: &str = "Angular rate w_B of the base (carrier) in base coordinates";
    vec![
        input(
            "w_B_x",
            6,
            "rad/s",
            D,
            |v| v.carrier().w_b.x,
            |v, x| v.carrier_mut().w_b.x = x,
        ),
        input(
            "w_B_y",
            7,
            "rad/s",
            D,
            |v| v.carrier().w_b.y,
            |v, x| v.carrier_mut().w_b.y = x,
        ),
        input(
            "w_B_z",
            8,
            "rad/s",
            D,
            |v| v.carrier().w_b.z,
            |v, x| v.carrier_mut().w_b.z = x,
        ),
    ]
}

/// omega_az_ref, omega_el_ref.
pub fn reference_inputs<V: ControllerSide>() -> Vec<Variable<V>> {
    vec![
        input(
            "omega_az_ref",
            20,
            "rad/s",
            "Azimuth inertial rate reference",
            |v| v.controller().refs.omega_az,
            |v, x| v.controller_mut().refs.omega_az = x,
        ),
        input(
            "omega_el_ref",
            21,
            "rad/s",
            "Elevation inertial rate reference",
            |v| v.controller().refs.omega_el,
            |v, x| v.controller_mut().refs.omega_el = x,
        ),
    ]
}

const W_Z: &[&str] = &["w_B_z"];
const W_XY: &[&str] = &["w_B_x", "w_B_y"];
const A_B: &[&str] = &["a_B_x", "a_B_y", "a_B_z"];

/// The plant's outputs (eqs 6-12 at the current state).
pub fn plant_outputs<V: PlantSide>() -> Vec<Variable<V>> {
    use Variability::Continuous as C;
    vec![
        output("psi", 100, C, "rad", "Azimuth joint angle psi", &[], |v| {
            v.plant().outputs.psi
        }),
        output(
            "theta",
            101,
            C,
            "rad",
            "Elevation joint angle theta",
            &[],
            |v| v.plant().outputs.theta,
        ),
        output(
            "psi_dot",
            102,
            C,
            "rad/s",
            "Azimuth joint rate dpsi/dt = omega_az - w_Bz",
            W_Z,
            |v| v.plant().outputs.psi_dot,
        ),
        output(
            "theta_dot",
            103,
            C,
            "rad/s",
            "Elevation joint rate dtheta/dt = omega_el - (R_B^A w_B)_y",
            W_XY,
            |v| v.plant().outputs.theta_dot,
        ),
        output(
            "omega_az",
            104,
            C,
            "rad/s",
            "Azimuth inertial rate (the azimuth gyro signal)",
            &[],
            |v| v.plant().outputs.omega_az,
        ),
        output(
            "omega_el",
            105,
            C,
            "rad/s",
            "Elevation inertial rate (the elevation gyro signal)",
            &[],
            |v| v.plant().outputs.omega_el,
        ),
        output("i_az", 106, C, "A", "Azimuth motor current", &[], |v| {
            v.plant().outputs.i_az
        }),
        output("i_el", 107, C, "A", "Elevation motor current", &[], |v| {
            v.plant().outputs.i_el
        }),
        output(
            "T_bal_az",
            108,
            C,
            "N.m",
            "Azimuth unbalance torque T_Az (eq 7)",
            A_B,
            |v| v.plant().outputs.t_bal_az,
        ),
        output(
            "T_bal_el",
            109,
            C,
            "N.m",
            "Elevation unbalance torque T_Ey (eq 6)",
            A_B,
            |v| v.plant().outputs.t_bal_el,
        ),
        output(
            "T_fric_az",
            110,
            C,
            "N.m",
            "Azimuth LuGre friction torque (eq 12)",
            W_Z,
            |v| v.plant().outputs.t_fric_az,
        ),
        output(
            "T_fric_el",
            111,
            C,
            "N.m",
            "Elevation LuGre friction torque (eq 12)",
            W_XY,
            |v| v.plant().outputs.t_fric_el,
        ),
    ]
}

/// The controller's outputs: held from the last sample, so they depend on no input between
/// steps.
pub fn controller_outputs<V: ControllerSide>() -> Vec<Variable<V>> {
    use Variability::Discrete as D;
    vec![
        output(
            "u_az",
            1,
            D,
            "V",
            "Azimuth motor voltage (what the motor receives)",
            &[],
            |v| v.controller().command.u_az,
        ),
        output(
            "u_el",
            2,
            D,
            "V",
            "Elevation motor voltage (what the motor receives)",
            &[],
            |v| v.controller().command.u_el,
        ),
        output(
            "u_ff_az",
            10,
            D,
            "V",
            "Azimuth feedforward voltage (always 0: no azimuth feedforward)",
            &[],
            |v| v.controller().command.u_ff_az,
        ),
        output(
            "u_ff_el",
            11,
            D,
            "V",
            "Elevation feedforward voltage of the last sample",
            &[],
            |v| v.controller().command.u_ff_el,
        ),
        output(
            "u_fb_az",
            12,
            D,
            "V",
            "Azimuth PI feedback voltage of the last sample",
            &[],
            |v| v.controller().command.u_fb_az,
        ),
        output(
            "u_fb_el",
            13,
            D,
            "V",
            "Elevation PI feedback voltage of the last sample",
            &[],
            |v| v.controller().command.u_fb_el,
        ),
    ]
}

/// `g`.
pub fn gravity<V: Gravity>() -> Variable<V> {
    parameter(
        "g",
        280,
        Variability::Fixed,
        "m/s2",
        (0.0, 100.0),
        "Gravity; the plant's and the accelerometer scaling of eq 21",
        |v| v.g(),
        |v, x| v.set_g(x),
    )
}

/// The range of `rtol`, to which an experiment's tolerance is clamped too.
const RTOL_RANGE: (f64, f64) = (1e-12, 1e-2);

/// `rtol` (see [`PlantPart::effective_rtol`]).
pub fn tolerance<V: PlantSide>() -> Variable<V> {
    parameter(
        "rtol",
        290,
        Variability::Fixed,
        "1",
        RTOL_RANGE,
        "Relative tolerance of the plant integrator (RODAS). Set explicitly, it is used whatever tolerance fmi2SetupExperiment gives; never set, the experiment's tolerance is used (clamped to this range), or this start value without one",
        |v| v.plant().rtol.unwrap_or(DEFAULT_RTOL),
        |v, x| v.plant_mut().rtol = Some(x),
    )
}

/// The rows of one drive axis, `$p` being "az_" or "el_" and `$a` the field `az` or `el`.
/// T_c and T_s are positive: g(v) (eq 11) is at least min(T_c, T_s)/sigma_0, and LuGre divides
/// by it (dz/dt = v - |v| z/g), so a zero made the friction torque NaN (no friction at all is
/// `friction = false`).
macro_rules! axis_parameters {
    ($V:ident, $p:literal, $a:ident, $base:literal, $axis:literal) => {{
        use Variability::Fixed as F;
        vec![
            parameter::<$V>(concat!($p, "J"), $base, F, "kg.m2", (1e-9, 1e6), concat!($axis, " moment of inertia J"), |v| v.plant().params.$a.j, |v, x| v.plant_mut().params.$a.j = x),
            parameter::<$V>(concat!($p, "k_t"), $base + 1, F, "N.m/A", (1e-9, 1e6), concat!($axis, " motor torque constant k_t"), |v| v.plant().params.$a.k_t, |v, x| v.plant_mut().params.$a.k_t = x),
            parameter::<$V>(concat!($p, "k_e"), $base + 2, F, "V.s/rad", (0.0, 1e6), concat!($axis, " back-EMF constant k_e"), |v| v.plant().params.$a.k_e, |v, x| v.plant_mut().params.$a.k_e = x),
            parameter::<$V>(concat!($p, "R"), $base + 3, F, "Ohm", (1e-9, 1e9), concat!($axis, " armature resistance R"), |v| v.plant().params.$a.r, |v, x| v.plant_mut().params.$a.r = x),
            parameter::<$V>(concat!($p, "L"), $base + 4, F, "H", (1e-12, 1e6), concat!($axis, " armature inductance L"), |v| v.plant().params.$a.l, |v, x| v.plant_mut().params.$a.l = x),
            parameter::<$V>(concat!($p, "T_c"), $base + 5, F, "N.m", (1e-9, 1e6), concat!($axis, " Coulomb friction torque T_c (eq 11)"), |v| v.plant().params.$a.friction.t_c, |v, x| v.plant_mut().params.$a.friction.t_c = x),
            parameter::<$V>(concat!($p, "T_s"), $base + 6, F, "N.m", (1e-9, 1e6), concat!($axis, " Stribeck (static) friction torque T_s >= T_c (eq 11)"), |v| v.plant().params.$a.friction.t_s, |v, x| v.plant_mut().params.$a.friction.t_s = x),
            parameter::<$V>(concat!($p, "omega_s"), $base + 7, F, "rad/s", (1e-9, 1e6), concat!($axis, " Stribeck velocity omega_s (eq 11)"), |v| v.plant().params.$a.friction.omega_s, |v, x| v.plant_mut().params.$a.friction.omega_s = x),
            parameter::<$V>(concat!($p, "sigma_0"), $base + 8, F, "N.m/rad", (1e-9, 1e12), concat!($axis, " LuGre bristle stiffness sigma_0 (eq 12)"), |v| v.plant().params.$a.friction.sigma_0, |v, x| v.plant_mut().params.$a.friction.sigma_0 = x),
            parameter::<$V>(concat!($p, "sigma_1"), $base + 9, F, "N.m.s/rad", (0.0, 1e6), concat!($axis, " LuGre bristle damping sigma_1 (eq 12); Table I's 2.97 exceeds the passivity bound sigma_2 T_c/(T_s - T_c)"), |v| v.plant().params.$a.friction.sigma_1, |v, x| v.plant_mut().params.$a.friction.sigma_1 = x),
            parameter::<$V>(concat!($p, "sigma_2"), $base + 10, F, "N.m.s/rad", (0.0, 1e6), concat!($axis, " viscous friction sigma_2 (eq 12)"), |v| v.plant().params.$a.friction.sigma_2, |v, x| v.plant_mut().params.$a.friction.sigma_2 = x),
            parameter::<$V>(concat!($p, "v_d"), $base + 11, F, "rad/s", (1e-9, 1e6), concat!($axis, " decay velocity of the velocity-dependent damping sigma_1 exp(-(v/v_d)^2)"), |v| v.plant().params.$a.friction.v_d, |v, x| v.plant_mut().params.$a.friction.v_d = x),
            boolean_parameter::<$V>(concat!($p, "friction"), $base + 12, F, concat!($axis, " LuGre friction on (false: no friction torque at all)"), |v| v.plant().params.$a.friction.enabled, |v, x| v.plant_mut().params.$a.friction.enabled = x),
            boolean_parameter::<$V>(concat!($p, "sigma_1_decay"), $base + 13, F, concat!($axis, " use sigma_1(v) = sigma_1 exp(-(v/v_d)^2), a passive LuGre variant (off: the paper's constant sigma_1)"), |v| v.plant().params.$a.friction.velocity_dependent_damping, |v, x| v.plant_mut().params.$a.friction.velocity_dependent_damping = x),
        ]
    }};
}

/// The plant's parameters: both axes, the unbalance and the initial state.
pub fn plant_parameters<V: PlantSide>() -> Vec<Variable<V>> {
    use Variability::Fixed as F;
    let mut rows = axis_parameters!(V, "az_", az, 200, "Azimuth");
    rows.extend(axis_parameters!(V, "el_", el, 220, "Elevation"));
    rows.extend([
        parameter::<V>(
            "m_E",
            260,
            F,
            "kg",
            (0.0, 1e6),
            "Mass of the elevation gimbal with payload m_E",
            |v| v.plant().params.unbalance.m_e,
            |v, x| v.plant_mut().params.unbalance.m_e = x,
        ),
        parameter::<V>(
            "r_E_x",
            261,
            F,
            "m",
            (-100.0, 100.0),
            "Elevation centre-of-mass offset r_E, x in E coordinates",
            |v| v.plant().params.unbalance.r_e.x,
            |v, x| v.plant_mut().params.unbalance.r_e.x = x,
        ),
        parameter::<V>(
            "r_E_y",
            262,
            F,
            "m",
            (-100.0, 100.0),
            "Elevation centre-of-mass offset r_E, y in E coordinates",
            |v| v.plant().params.unbalance.r_e.y,
            |v, x| v.plant_mut().params.unbalance.r_e.y = x,
        ),
        parameter::<V>(
            "r_E_z",
            263,
            F,
            "m",
            (-100.0, 100.0),
            "Elevation centre-of-mass offset r_E, z in E coordinates",
            |v| v.plant().params.unbalance.r_e.z,
            |v, x| v.plant_mut().params.unbalance.r_e.z = x,
        ),
        parameter::<V>(
            "m_A",
            264,
            F,
            "kg",
            (0.0, 1e6),
            "Mass of the azimuth gimbal m_A",
            |v| v.plant().params.unbalance.m_a,
            |v, x| v.plant_mut().params.unbalance.m_a = x,
        ),
        parameter::<V>(
            "r_A_x",
            265,
            F,
            "m",
            (-100.0, 100.0),
            "Azimuth centre-of-mass offset r_A, x in A coordinates",
            |v| v.plant().params.unbalance.r_a.x,
            |v, x| v.plant_mut().params.unbalance.r_a.x = x,
        ),
        parameter::<V>(
            "r_A_y",
            266,
            F,
            "m",
            (-100.0, 100.0),
            "Azimuth centre-of-mass offset r_A, y in A coordinates",
            |v| v.plant().params.unbalance.r_a.y,
            |v, x| v.plant_mut().params.unbalance.r_a.y = x,
        ),
        parameter::<V>(
            "r_A_z",
            267,
            F,
            "m",
            (-100.0, 100.0),
            "Azimuth centre-of-mass offset r_A, z in A coordinates",
            |v| v.plant().params.unbalance.r_a.z,
            |v, x| v.plant_mut().params.unbalance.r_a.z = x,
        ),
        parameter::<V>(
            "psi_0",
            270,
            F,
            "rad",
            (-1e6, 1e6),
            "Initial azimuth angle",
            |v| v.plant().params.initial.psi,
            |v, x| v.plant_mut().params.initial.psi = x,
        ),
        parameter::<V>(
            "theta_0",
            271,
            F,
            "rad",
            (-1e6, 1e6),
            "Initial elevation angle",
            |v| v.plant().params.initial.theta,
            |v, x| v.plant_mut().params.initial.theta = x,
        ),
        parameter::<V>(
            "omega_az_0",
            272,
            F,
            "rad/s",
            (-1e3, 1e3),
            "Initial azimuth inertial rate (friction starts in steady sliding)",
            |v| v.plant().params.initial.omega_az,
            |v, x| v.plant_mut().params.initial.omega_az = x,
        ),
        parameter::<V>(
            "omega_el_0",
            273,
            F,
            "rad/s",
            (-1e3, 1e3),
            "Initial elevation inertial rate (friction starts in steady sliding)",
            |v| v.plant().params.initial.omega_el,
            |v, x| v.plant_mut().params.initial.omega_el = x,
        ),
        tolerance(),
    ]);
    rows
}

/// The controller's parameters. Gains, feedforward settings and the computation delay are
/// tunable (the paper switches the feedforward on and off mid-experiment, Fig. 13).
pub fn controller_parameters<V: ControllerSide>() -> Vec<Variable<V>> {
    use Variability::{Fixed as F, Tunable as T};
    vec![
        parameter::<V>("T_sample", 300, F, "s", (1e-6, 1e3), "Controller sample period T; samples at t_k = t_0 + k T", |v| v.controller().params.t_sample, |v, x| v.controller_mut().params.t_sample = x),
        parameter::<V>("u_max", 301, T, "V", (1e-9, 1e6), "Voltage limit: u = sat(u_fb + u_ff, +-u_max)", |v| v.controller().params.u_max, |v, x| v.controller_mut().params.u_max = x),
        parameter::<V>("az_K_p", 302, T, "V.s/rad", (0.0, 1e9), "Azimuth rate loop proportional gain (default: 10 Hz crossover design)", |v| v.controller().params.az.k_p, |v, x| v.controller_mut().params.az.k_p = x),
        parameter::<V>("az_K_i", 303, T, "V/rad", (0.0, 1e12), "Azimuth rate loop integral gain", |v| v.controller().params.az.k_i, |v, x| v.controller_mut().params.az.k_i = x),
        parameter::<V>("el_K_p", 304, T, "V.s/rad", (0.0, 1e9), "Elevation rate loop proportional gain (default: 10 Hz crossover design)", |v| v.controller().params.el.k_p, |v, x| v.controller_mut().params.el.k_p = x),
        parameter::<V>("el_K_i", 305, T, "V/rad", (0.0, 1e12), "Elevation rate loop integral gain", |v| v.controller().params.el.k_i, |v, x| v.controller_mut().params.el.k_i = x),
        Variable {
            access: Accessor::Integer {
                get: |v| v.controller().params.ff_mode.code(),
                set: Some(|v, x| {
                    // The layer has checked the declared range 0..=3.
                    if let Some(m) = FeedforwardMode::from_code(x) {
                        v.controller_mut().params.ff_mode = m;
                    }
                }),
            },
            ..parameter("ff_mode", 306, T, "", (0.0, 3.0), "Elevation feedforward: 0 off, 1 the paper's reduced feedforward (eq 21), 2 eq 20 with a low-passed derivative, 3 eq 21 on encoders and accelerometer extrapolated over the hold and armature delay", |_| 0.0, |_, _| ())
        },
        parameter::<V>("ff_el_A", 307, T, "V", (-1e6, 1e6), "Eq 17 coefficient A = m_E g r_Ez R/k_t (default: the default plant's)", |v| v.controller().params.ff_el_a, |v, x| v.controller_mut().params.ff_el_a = x),
        parameter::<V>("ff_el_B", 308, T, "V", (-1e6, 1e6), "Eq 17 coefficient B = m_E g r_Ex R/k_t (default: the default plant's)", |v| v.controller().params.ff_el_b, |v, x| v.controller_mut().params.ff_el_b = x),
        boolean_parameter::<V>("computation_delay", 309, T, "Apply u_k from t_k+1 instead of t_k (one-sample delay)", |v| v.controller().params.computation_delay, |v, x| v.controller_mut().params.computation_delay = x),
        parameter::<V>("ff_tau_e", 310, T, "s", (0.0, 1e3), "Armature time constant L/R assumed by ff_mode 2 and 3", |v| v.controller().params.ff_tau_e, |v, x| v.controller_mut().params.ff_tau_e = x),
        parameter::<V>("ff_cutoff", 311, T, "Hz", (1e-6, 1e9), "Cutoff of the derivative low-pass of ff_mode 2", |v| v.controller().params.ff_cutoff, |v, x| v.controller_mut().params.ff_cutoff = x),
    ]
}
