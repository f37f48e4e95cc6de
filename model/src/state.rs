//! The plant's state vector and its inputs' voltages: the layout every part of the plant
//! (armature, stage matrix, sensors, closed loop) shares, so that none of them needs the
//! plant itself. Per axis the states are the angle, the inertial rate Omega, the motor current
//! and the LuGre bristle deflection z (eqs 8-12).

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Number of plant states.
pub const N_STATES: usize = 8;
/// The plant state vector, laid out as [`index`] says.
pub type State = SVector<f64, N_STATES>;

/// Positions in [`State`].
pub mod index {
    /// Azimuth angle psi [rad].
    pub const PSI: usize = 0;
    /// Azimuth inertial rate [rad/s].
    pub const OMEGA_AZ: usize = 1;
    /// Azimuth current [A].
    pub const I_AZ: usize = 2;
    /// Azimuth LuGre bristle state [rad].
    pub const Z_AZ: usize = 3;
    /// Elevation angle theta [rad].
    pub const THETA: usize = 4;
    /// Elevation inertial rate [rad/s].
    pub const OMEGA_EL: usize = 5;
    /// Elevation current [A].
    pub const I_EL: usize = 6;
    /// Elevation LuGre bristle state [rad].
    pub const Z_EL: usize = 7;
}

/// Motor voltages [V] applied to the azimuth and elevation drives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Voltages {
    pub az: f64,
    pub el: f64,
}
