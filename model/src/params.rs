//! Physical parameters of the double gimbal, with the paper's Table I as defaults.
//!
//! Units are SI and named in each field's doc. Both axes default to Table I (the paper's
//! elevation gimbal); the azimuth inertia defaults to 0.08 kg.m2 as the interface contract says.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// LuGre friction parameters (eqs 10-12) of one joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuGreParams {
    /// `false` switches friction off entirely: no torque, the bristle state is frozen.
    pub enabled: bool,
    /// Coulomb friction torque T_c [N.m].
    pub t_c: f64,
    /// Stribeck (static) friction torque T_s [N.m].
    pub t_s: f64,
    /// Stribeck velocity omega_s [rad/s].
    pub omega_s: f64,
    /// Bristle stiffness sigma_0 [N.m/rad].
    pub sigma_0: f64,
    /// Bristle damping sigma_1 [N.m.s/rad].
    pub sigma_1: f64,
    /// Viscous friction sigma_2 [N.m.s/rad].
    pub sigma_2: f64,
    /// Use the velocity-dependent damping sigma_1(v) = sigma_1 exp(-(v/v_d)^2) instead of a
    /// constant sigma_1. Off by default, so the default reproduces the paper.
    pub velocity_dependent_damping: bool,
    /// Decay velocity v_d [rad/s] of the velocity-dependent damping.
    pub v_d: f64,
}

impl Default for LuGreParams {
    /// Table I.
    fn default() -> Self {
        Self {
            enabled: true,
            t_c: 0.03,
            t_s: 0.0664,
            omega_s: 0.05,
            sigma_0: 328.0,
            sigma_1: 2.97,
            sigma_2: 0.0644,
            velocity_dependent_damping: false,
            v_d: 0.05,
        }
    }
}

/// One direct-drive axis: DC motor (eq 9) on a rigid load (eq 8) with LuGre friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisParams {
    /// Moment of inertia about the joint axis J [kg.m2].
    pub j: f64,
    /// Motor torque constant k_t [N.m/A].
    pub k_t: f64,
    /// Back-EMF constant k_e [V.s/rad].
    pub k_e: f64,
    /// Armature resistance R [Ohm].
    pub r: f64,
    /// Armature inductance L [H].
    pub l: f64,
    pub friction: LuGreParams,
}

impl Default for AxisParams {
    /// Table I.
    fn default() -> Self {
        Self { j: 0.0455, k_t: 0.284, k_e: 0.284, r: 16.5, l: 6.3e-3, friction: LuGreParams::default() }
    }
}

impl LuGreParams {
    /// The conditions eqs 10-12 need, for the axis whose parameters are named `{axis}_T_c`
    /// etc.: T_c > 0 (g(v) of eq 11 tends to T_c/sigma_0 and is divided by), T_s >= T_c,
    /// omega_s, sigma_0 and v_d positive, sigma_1 and sigma_2 not negative. Nothing is
    /// required when friction is off.
    pub fn validate(&self, axis: &str) -> Result<(), String> {
        if !self.enabled {
            return Ok(());
        }
        positive(
            axis,
            "T_c",
            self.t_c,
            "g(v) of eq 11 falls to T_c/sigma_0 at high rates; no friction at all is friction = false",
        )?;
        positive(axis, "omega_s", self.omega_s, "the Stribeck velocity scales eq 11")?;
        positive(axis, "sigma_0", self.sigma_0, "the bristle stiffness divides eq 11")?;
        positive(axis, "v_d", self.v_d, "the decay velocity of sigma_1(v)")?;
        for (name, v) in [("sigma_1", self.sigma_1), ("sigma_2", self.sigma_2)] {
            if v.is_nan() || v < 0.0 {
                return Err(format!("{axis}_{name} = {v} must not be negative"));
            }
        }
        if self.t_s.is_nan() || self.t_s < self.t_c {
            return Err(format!(
                "{axis}_T_s = {} is below {axis}_T_c = {}: the LuGre model needs T_s >= T_c (set {axis}_T_s >= {})",
                self.t_s, self.t_c, self.t_c
            ));
        }
        Ok(())
    }
}

/// `Err` naming `{axis}_{name}` unless `value` is positive and finite.
fn positive(axis: &str, name: &str, value: f64, why: &str) -> Result<(), String> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(format!("{axis}_{name} = {value} must be positive: {why}"))
    }
}

impl AxisParams {
    /// The conditions of eqs 8-12 for the axis `axis` ("az" or "el"): J, k_t, R, L positive,
    /// k_e not negative, and the friction's [`LuGreParams::validate`].
    pub fn validate(&self, axis: &str) -> Result<(), String> {
        positive(axis, "J", self.j, "the inertia divides eq 8")?;
        positive(axis, "k_t", self.k_t, "the motor must produce torque")?;
        positive(axis, "R", self.r, "the resistance sets the electrical pole R/L")?;
        positive(axis, "L", self.l, "the inductance divides eq 9")?;
        if self.k_e.is_nan() || self.k_e < 0.0 {
            return Err(format!("{axis}_k_e = {} must not be negative", self.k_e));
        }
        self.friction.validate(axis)
    }

    /// Electrical time constant L/R [s].
    pub fn electrical_time_constant(&self) -> f64 {
        self.l / self.r
    }
}

/// Static mass unbalance (eqs 6-7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnbalanceParams {
    /// Mass of the elevation gimbal with payload m_E [kg].
    pub m_e: f64,
    /// Centre-of-mass offset of the elevation gimbal r_E, in E coordinates [m].
    pub r_e: Vector3<f64>,
    /// Mass of the azimuth gimbal m_A [kg].
    pub m_a: f64,
    /// Centre-of-mass offset of the azimuth gimbal r_A, in A coordinates [m].
    pub r_a: Vector3<f64>,
}

impl Default for UnbalanceParams {
    fn default() -> Self {
        Self { m_e: 3.0, r_e: Vector3::new(1e-3, 0.0, 2e-3), m_a: 5.0, r_a: Vector3::zeros() }
    }
}

/// Initial joint angles and inertial rates of the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InitialState {
    /// Azimuth angle psi_0 [rad].
    pub psi: f64,
    /// Elevation angle theta_0 [rad].
    pub theta: f64,
    /// Azimuth inertial rate [rad/s].
    pub omega_az: f64,
    /// Elevation inertial rate [rad/s].
    pub omega_el: f64,
}

/// Standard gravity used by the paper [m/s2].
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Everything that defines the plant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    pub az: AxisParams,
    pub el: AxisParams,
    pub unbalance: UnbalanceParams,
    /// Gravity g [m/s2]; used to relate accelerations to the fit of eq 17.
    pub g: f64,
    pub initial: InitialState,
    /// The drive amplifiers between the power bus and the armatures.
    pub drive: DriveParams,
    /// The two-body dynamics (`rigid_body`), off by default.
    pub rigid: RigidBodyParams,
    /// The elevation's end stops (`el_stops`), off by default.
    pub stops: EndStopParams,
}

/// The azimuth frame A and the elevation frame E as rigid bodies about the gimbal centre
/// (interface contract, "Rigid-body coupling and end stops"). Their inertia tensors about O
/// are diagonal in their own axes: A: diag(az_J_x, az_J_y, az_J - el_J_z), E: diag(el_J_x,
/// el_J, el_J_z); az_J and el_J ([`AxisParams::j`]) keep their per-axis meaning.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidBodyParams {
    /// `rigid_body`: `false` keeps the paper's per-axis eqs 8-9, bit for bit.
    pub enabled: bool,
    /// A's inertia about x_A, az_J_x [kg.m2].
    pub az_j_x: f64,
    /// A's inertia about y_A, az_J_y [kg.m2].
    pub az_j_y: f64,
    /// E's inertia about x_E, el_J_x [kg.m2].
    pub el_j_x: f64,
    /// E's inertia about z_E, el_J_z [kg.m2].
    pub el_j_z: f64,
}

impl Default for RigidBodyParams {
    fn default() -> Self {
        Self { enabled: false, az_j_x: 0.05, az_j_y: 0.06, el_j_x: 0.035, el_j_z: 0.03 }
    }
}

impl RigidBodyParams {
    /// All four inertias positive and az_J > el_J_z (A's own inertia about z_A is
    /// az_J - el_J_z); nothing is required while `rigid_body` is off.
    pub fn validate(&self, az_j: f64) -> Result<(), String> {
        if !self.enabled {
            return Ok(());
        }
        let why = "an inertia of the two-body model";
        positive("az", "J_x", self.az_j_x, why)?;
        positive("az", "J_y", self.az_j_y, why)?;
        positive("el", "J_x", self.el_j_x, why)?;
        positive("el", "J_z", self.el_j_z, why)?;
        if az_j > self.el_j_z {
            Ok(())
        } else {
            Err(format!(
                "az_J = {az_j} must exceed el_J_z = {}: the azimuth frame's own inertia about z_A is az_J - el_J_z; raise az_J or lower el_J_z",
                self.el_j_z
            ))
        }
    }
}

/// The elevation's end stops (interface contract, "Rigid-body coupling and end stops"):
/// beyond a limit the contact torque -k (theta - limit) - c dtheta/dt acts on the elevation.
///
/// The defaults make the contact a critically damped oscillator on the elevation inertia J
/// (Table I's 0.0455 kg.m2) at the natural frequency w_n = [`STOP_FREQUENCY`]:
/// k = J w_n^2, c = 2 J w_n. Arriving at v0, it penetrates by x(t) = v0 t e^(-w_n t), at most
/// v0 / (e w_n) at t = 1/w_n: 6.1 mrad at 2 rad/s. A motor pushing at its stall torque
/// k_t u_max / R = 0.45 N.m adds at most its static deflection T/k = 0.7 mrad, within the
/// contract's 10 mrad at 2 rad/s. Critical damping never rebounds past the limit while a
/// torque pushes in: resting on a stop does not chatter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndStopParams {
    /// `el_stops`: `false` leaves theta unbounded, as the per-axis model.
    pub enabled: bool,
    /// Lower limit theta_min [rad].
    pub theta_min: f64,
    /// Upper limit theta_max [rad].
    pub theta_max: f64,
    /// Contact stiffness k [N.m/rad].
    pub stiffness: f64,
    /// Contact damping c [N.m.s/rad].
    pub damping: f64,
}

/// Natural frequency w_n [rad/s] of the default contact on the elevation inertia.
pub const STOP_FREQUENCY: f64 = 120.0;

impl EndStopParams {
    /// The critically damped contact at [`STOP_FREQUENCY`] for the elevation inertia `el_j`
    /// [kg.m2]: k = J w_n^2, c = 2 J w_n.
    pub fn critically_damped(el_j: f64) -> Self {
        let w = STOP_FREQUENCY;
        Self { enabled: false, theta_min: -2.0, theta_max: 0.6, stiffness: el_j * w * w, damping: 2.0 * el_j * w }
    }

    /// theta_min < theta_max, k positive, c not negative; nothing while `el_stops` is off.
    pub fn validate(&self) -> Result<(), String> {
        if !self.enabled {
            return Ok(());
        }
        if !(self.theta_min < self.theta_max && self.theta_min.is_finite() && self.theta_max.is_finite()) {
            return Err(format!(
                "theta_min = {} must be below theta_max = {}: the elevation's travel is [theta_min, theta_max]",
                self.theta_min, self.theta_max
            ));
        }
        positive("stop", "stiffness", self.stiffness, "the stop's spring holds the elevation")?;
        if self.damping.is_nan() || self.damping < 0.0 {
            return Err(format!("stop_damping = {} must not be negative", self.damping));
        }
        Ok(())
    }
}

impl Default for EndStopParams {
    fn default() -> Self {
        Self::critically_damped(AxisParams::default().j)
    }
}

/// The drive amplifiers' losses as the bus sees them (interface contract, "The aircraft
/// boundary"): a drive delivering P = u i to its armature draws P / eta from the bus when
/// P > 0 and returns P eta when braking; the electronics draw `p_idle` on top.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveParams {
    /// Efficiency eta of each drive amplifier [1], in (0, 1].
    pub efficiency: f64,
    /// The drive electronics' standing draw P_idle [W].
    pub p_idle: f64,
}

impl Default for DriveParams {
    fn default() -> Self {
        Self { efficiency: 0.9, p_idle: 0.0 }
    }
}

impl DriveParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.efficiency > 0.0 && self.efficiency <= 1.0) {
            return Err(format!("drive_efficiency = {} must be in (0, 1]", self.efficiency));
        }
        if !self.p_idle.is_finite() {
            return Err(format!("P_idle = {} must be finite", self.p_idle));
        }
        Ok(())
    }
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            az: AxisParams { j: 0.08, ..AxisParams::default() },
            el: AxisParams::default(),
            unbalance: UnbalanceParams::default(),
            g: STANDARD_GRAVITY,
            initial: InitialState::default(),
            drive: DriveParams::default(),
            rigid: RigidBodyParams::default(),
            stops: EndStopParams::default(),
        }
    }
}

impl PlantParams {
    /// Whether the plant equations are well defined for these parameters; the message names
    /// the offending parameter as the FMUs do (e.g. `el_T_s`).
    pub fn validate(&self) -> Result<(), String> {
        self.az.validate("az")?;
        self.el.validate("el")?;
        self.drive.validate()?;
        self.rigid.validate(self.az.j)?;
        self.stops.validate()
    }

    /// The eq 17 coefficients (A, B) [V] of the elevation axis that these parameters imply,
    /// with the erratum of the interface contract: A = m_E g r_Ez R/k_t, B = m_E g r_Ex R/k_t.
    pub fn elevation_unbalance_coefficients(&self) -> (f64, f64) {
        let scale = self.unbalance.m_e * self.g * self.el.r / self.el.k_t;
        (scale * self.unbalance.r_e.z, scale * self.unbalance.r_e.x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_each_broken_condition_is_named() {
        assert_eq!(PlantParams::default().validate(), Ok(()));
        type Breaks = fn(&mut PlantParams);
        let broken: [(&str, Breaks); 14] = [
            ("az_J = 0.02 must exceed el_J_z", |p| {
                p.rigid.enabled = true;
                p.az.j = 0.02
            }),
            ("el_J_x", |p| {
                p.rigid.enabled = true;
                p.rigid.el_j_x = 0.0
            }),
            ("theta_min", |p| {
                p.stops.enabled = true;
                p.stops.theta_min = 1.0
            }),
            ("stop_damping", |p| {
                p.stops.enabled = true;
                p.stops.damping = -1.0
            }),
            ("drive_efficiency", |p| p.drive.efficiency = 0.0),
            ("drive_efficiency", |p| p.drive.efficiency = 1.5),
            ("el_T_c", |p| p.el.friction.t_c = 0.0),
            ("az_T_s", |p| p.az.friction.t_s = 0.01),
            ("el_omega_s", |p| p.el.friction.omega_s = -1.0),
            ("el_sigma_0", |p| p.el.friction.sigma_0 = f64::NAN),
            ("az_sigma_1", |p| p.az.friction.sigma_1 = -0.1),
            ("el_J", |p| p.el.j = 0.0),
            ("az_L", |p| p.az.l = 0.0),
            ("el_R", |p| p.el.r = -16.5),
        ];
        for (name, breaks) in broken {
            let mut p = PlantParams::default();
            breaks(&mut p);
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(name), "{name}: {e}");
        }
        // Switched off, the two-body inertias and the stops are not read.
        let mut p = PlantParams::default();
        p.az.j = 0.01;
        p.stops.theta_min = 3.0;
        assert_eq!(p.validate(), Ok(()));
        // Without friction its parameters do not matter.
        let mut p = PlantParams::default();
        p.el.friction = LuGreParams { enabled: false, t_c: 0.0, ..p.el.friction };
        assert_eq!(p.validate(), Ok(()));
    }
}
