//! The carrier's motion as the plant sees it: base acceleration a_B (gravity included,
//! `[0, 0, g]` at rest) and base angular rate w_B, both in base coordinates.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Carrier acceleration [m/s2] and angular rate [rad/s] at one instant (or their time
/// derivatives, [m/s3] and [rad/s2], when used as a rate).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CarrierState {
    pub a_b: Vector3<f64>,
    pub w_b: Vector3<f64>,
}

impl CarrierState {
    /// A carrier at rest under gravity `g` [m/s2].
    pub fn at_rest(g: f64) -> Self {
        Self { a_b: Vector3::new(0.0, 0.0, g), w_b: Vector3::zeros() }
    }
}

/// Carrier motion as a function of time, with its time derivative (the Rosenbrock integrator
/// needs df/dt of the non-autonomous plant).
pub trait CarrierMotion {
    /// (value, d value / dt) at time `t` [s].
    fn at(&self, t: f64) -> (CarrierState, CarrierState);
}

/// The carrier held constant, as a co-simulation master holds inputs over a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Held(pub CarrierState);

impl CarrierMotion for Held {
    fn at(&self, _t: f64) -> (CarrierState, CarrierState) {
        (self.0, CarrierState::default())
    }
}
