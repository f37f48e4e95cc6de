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

/// The carrier moving linearly from `t0`: `value + rate (t - t0)`, as a co-simulation master
/// describes an input over a step with its first time derivative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Linear {
    pub value: CarrierState,
    pub rate: CarrierState,
    pub t0: f64,
}

impl CarrierMotion for Linear {
    fn at(&self, t: f64) -> (CarrierState, CarrierState) {
        let dt = t - self.t0;
        let v = CarrierState { a_b: self.value.a_b + self.rate.a_b * dt, w_b: self.value.w_b + self.rate.w_b * dt };
        (v, self.rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_motion_is_value_plus_rate_times_elapsed_time() {
        let value = CarrierState { a_b: Vector3::new(1.0, 2.0, 9.81), w_b: Vector3::new(0.1, 0.0, -0.2) };
        let rate = CarrierState { a_b: Vector3::new(0.5, -1.0, 40.0), w_b: Vector3::new(0.0, 0.3, 1.0) };
        let m = Linear { value, rate, t0: 2.0 };
        assert_eq!(m.at(2.0), (value, rate));
        let (v, r) = m.at(2.5);
        assert_eq!(r, rate);
        assert!((v.a_b - Vector3::new(1.25, 1.5, 29.81)).norm() < 1e-12);
        assert!((v.w_b - Vector3::new(0.1, 0.15, 0.3)).norm() < 1e-12);
        // Zero rate: the held carrier.
        assert_eq!(Linear { value, rate: CarrierState::default(), t0: 0.0 }.at(7.0), Held(value).at(7.0));
    }
}
