//! Scenario signals for tests and examples: the paper's vibration (a linear chirp), sines,
//! steps, and the vertical vibration of the carrier built from any of them.

use crate::carrier::{CarrierMotion, CarrierState};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A scalar signal of time with its derivative.
pub trait Signal {
    fn value(&self, t: f64) -> f64;
    /// d value / dt.
    fn rate(&self, t: f64) -> f64;
}

/// A sine whose frequency sweeps linearly from `f0` to `f1` [Hz] over `duration` [s]:
/// amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / (2 duration))). Beyond `duration` the sweep
/// continues at the same rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chirp {
    pub amplitude: f64,
    pub f0: f64,
    pub f1: f64,
    pub duration: f64,
}

impl Chirp {
    /// The paper's vibration (Sec. IV): 8 m/s2, 0.1 to 10 Hz over `duration` [s].
    pub fn paper(duration: f64) -> Self {
        Self { amplitude: 8.0, f0: 0.1, f1: 10.0, duration }
    }

    /// Instantaneous frequency [Hz] at `t`.
    pub fn frequency(&self, t: f64) -> f64 {
        self.f0 + (self.f1 - self.f0) * t / self.duration
    }

    fn phase(&self, t: f64) -> f64 {
        2.0 * PI * (self.f0 * t + (self.f1 - self.f0) * t * t / (2.0 * self.duration))
    }
}

impl Signal for Chirp {
    #[inline]
    fn value(&self, t: f64) -> f64 {
        self.amplitude * self.phase(t).sin()
    }
    fn rate(&self, t: f64) -> f64 {
        self.amplitude * self.phase(t).cos() * 2.0 * PI * self.frequency(t)
    }
}

/// amplitude sin(2 pi frequency t + phase).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sine {
    pub amplitude: f64,
    /// [Hz].
    pub frequency: f64,
    /// [rad].
    pub phase: f64,
}

impl Signal for Sine {
    fn value(&self, t: f64) -> f64 {
        self.amplitude * (2.0 * PI * self.frequency * t + self.phase).sin()
    }
    fn rate(&self, t: f64) -> f64 {
        self.amplitude * 2.0 * PI * self.frequency * (2.0 * PI * self.frequency * t + self.phase).cos()
    }
}

/// `before` until `time` [s], `after` from then on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub time: f64,
    pub before: f64,
    pub after: f64,
}

impl Signal for Step {
    fn value(&self, t: f64) -> f64 {
        if t < self.time {
            self.before
        } else {
            self.after
        }
    }
    fn rate(&self, _t: f64) -> f64 {
        0.0
    }
}

/// The carrier vibrating vertically: a_B = (0, 0, g + s(t)), no rotation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VerticalVibration<S> {
    /// Gravity [m/s2].
    pub g: f64,
    /// Vertical acceleration on top of gravity [m/s2] (z down: positive is downwards).
    pub signal: S,
}

impl<S: Signal> CarrierMotion for VerticalVibration<S> {
    #[inline]
    fn at(&self, t: f64) -> (CarrierState, CarrierState) {
        (
            CarrierState { a_b: Vector3::new(0.0, 0.0, self.g + self.signal.value(t)), w_b: Vector3::zeros() },
            CarrierState { a_b: Vector3::new(0.0, 0.0, self.signal.rate(t)), w_b: Vector3::zeros() },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_rate<S: Signal>(s: &S, times: &[f64]) {
        for &t in times {
            let h = 1e-6;
            let fd = (s.value(t + h) - s.value(t - h)) / (2.0 * h);
            assert!((fd - s.rate(t)).abs() < 1e-6 * s.rate(t).abs().max(1.0), "rate at {t}");
        }
    }

    #[test]
    fn chirp_sweeps_linearly_and_its_rate_is_its_derivative() {
        let c = Chirp::paper(10.0);
        assert_eq!(c.frequency(0.0), 0.1);
        assert!((c.frequency(10.0) - 10.0).abs() < 1e-12);
        check_rate(&c, &[0.0, 0.3, 4.9, 9.99]);
        // The instantaneous frequency is the phase's derivative over 2 pi.
        for t in [0.5, 5.0, 9.5] {
            let h = 1e-6;
            let f = (c.phase(t + h) - c.phase(t - h)) / (2.0 * h) / (2.0 * PI);
            assert!((f - c.frequency(t)).abs() < 1e-6);
        }
    }

    #[test]
    fn sine_and_step() {
        let s = Sine { amplitude: 2.0, frequency: 3.0, phase: 0.4 };
        check_rate(&s, &[0.0, 0.1, 1.7]);
        let st = Step { time: 1.0, before: -1.0, after: 2.0 };
        assert_eq!((st.value(0.999), st.value(1.0), st.rate(3.0)), (-1.0, 2.0, 0.0));
    }
}
