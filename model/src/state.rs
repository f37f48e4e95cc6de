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

/// Number of the plant's Real inputs: u_az, u_el, a_B (x, y, z), w_B (x, y, z).
pub const N_INPUTS: usize = 8;
/// The knowns of the plant's Jacobians: the states, then the inputs.
pub const N_KNOWNS: usize = N_STATES + N_INPUTS;

/// Columns of the plant's Jacobians after the states ([`N_KNOWNS`] in all).
pub mod column {
    use super::N_STATES;
    /// The azimuth and elevation voltages.
    pub const U_AZ: usize = N_STATES;
    pub const U_EL: usize = N_STATES + 1;
    /// a_B x, y, z.
    pub const A_B: usize = N_STATES + 2;
    /// w_B x, y, z.
    pub const W_B: usize = N_STATES + 5;
}
