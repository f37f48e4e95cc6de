//! The elevation's end stops (interface contract, "Rigid-body coupling and end stops"):
//! beyond a limit the contact torque -k (theta - limit) - c dtheta/dt acts on the elevation.
//!
//! The right-hand side is only piecewise smooth, so the contact is a mode, fixed over an
//! integration segment and changed only where an indicator crosses zero: theta - theta_min
//! and theta_max - theta while free (Model Exchange's event indicators), theta - theta_max
//! or theta_min - theta while in contact. Each mode's torque is smooth (linear) in the state,
//! so each branch's Jacobian is exact and the error control never straddles a kink.

use crate::params::EndStopParams;
use serde::{Deserialize, Serialize};

/// Which stop the elevation rests on (`at_stop`: -1, 0, 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Contact {
    /// Beyond theta_min.
    Min,
    /// Within the travel.
    #[default]
    Free,
    /// Beyond theta_max.
    Max,
}

impl Contact {
    /// `at_stop`: -1 at theta_min, 0 free, 1 at theta_max.
    pub fn at_stop(self) -> i32 {
        match self {
            Self::Min => -1,
            Self::Free => 0,
            Self::Max => 1,
        }
    }
}

/// A contact torque [N.m] with its partials by theta [N.m/rad] and dtheta/dt [N.m.s/rad].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StopTorque {
    pub torque: f64,
    pub d_theta: f64,
    pub d_rate: f64,
}

impl EndStopParams {
    /// The contact at joint angle `theta` [rad]: beyond a limit, strictly.
    pub fn contact_at(&self, theta: f64) -> Contact {
        if !self.enabled {
            Contact::Free
        } else if theta > self.theta_max {
            Contact::Max
        } else if theta < self.theta_min {
            Contact::Min
        } else {
            Contact::Free
        }
    }

    /// The torque of `contact` at `theta` [rad] and joint rate `theta_dot` [rad/s]:
    /// -k (theta - limit) - c theta_dot, or none while free.
    pub fn torque(&self, contact: Contact, theta: f64, theta_dot: f64) -> StopTorque {
        let limit = match contact {
            Contact::Free => return StopTorque::default(),
            Contact::Min => self.theta_min,
            Contact::Max => self.theta_max,
        };
        StopTorque {
            torque: -self.stiffness * (theta - limit) - self.damping * theta_dot,
            d_theta: -self.stiffness,
            d_rate: -self.damping,
        }
    }

    /// Model Exchange's event indicators (theta - theta_min, theta_max - theta) [rad]: both
    /// positive within the travel.
    pub fn indicators(&self, theta: f64) -> [f64; 2] {
        [theta - self.theta_min, self.theta_max - theta]
    }

    /// Positive while `contact` holds at `theta` [rad]; its zero is where it ends.
    pub fn holds(&self, contact: Contact, theta: f64) -> f64 {
        match contact {
            Contact::Free => (theta - self.theta_min).min(self.theta_max - theta),
            Contact::Max => theta - self.theta_max,
            Contact::Min => self.theta_min - theta,
        }
    }

    /// The contact that follows `contact` where [`EndStopParams::holds`] crossed zero at `theta`.
    pub fn next(&self, contact: Contact, theta: f64) -> Contact {
        match contact {
            Contact::Free => self.contact_at(theta),
            _ => Contact::Free,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_indicators_and_torques() {
        let p = EndStopParams { enabled: true, ..Default::default() };
        assert_eq!(p.contact_at(0.0), Contact::Free);
        assert_eq!(p.contact_at(0.61), Contact::Max);
        assert_eq!(p.contact_at(-2.01), Contact::Min);
        assert_eq!(p.contact_at(0.6), Contact::Free);
        assert_eq!(EndStopParams::default().contact_at(5.0), Contact::Free);
        assert_eq!(p.indicators(0.1), [2.1, 0.5]);
        assert!(p.holds(Contact::Free, 0.1) > 0.0 && p.holds(Contact::Free, 0.7) < 0.0);
        assert!(p.holds(Contact::Max, 0.7) > 0.0 && p.holds(Contact::Max, 0.5) < 0.0);
        assert_eq!(p.next(Contact::Free, 0.7), Contact::Max);
        assert_eq!(p.next(Contact::Max, 0.5), Contact::Free);
        let t = p.torque(Contact::Max, 0.61, 2.0);
        assert!((t.torque - (-p.stiffness * 0.01 - p.damping * 2.0)).abs() < 1e-12);
        assert_eq!(p.torque(Contact::Free, 0.61, 2.0), StopTorque::default());
        assert_eq!([Contact::Min, Contact::Free, Contact::Max].map(Contact::at_stop), [-1, 0, 1]);
    }
}
