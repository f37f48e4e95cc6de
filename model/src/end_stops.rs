//! The elevation's end stops (interface contract, "Rigid-body coupling and end stops"):
//! beyond a limit the contact torque -k (theta - limit) - c dtheta/dt acts on the elevation.
//!
//! The right-hand side is only piecewise smooth, so the contact is a mode, fixed over an
//! integration segment and changed only where an indicator crosses zero: theta - theta_min
//! and theta_max - theta while free, theta - theta_max or theta_min - theta while in contact
//! ([`EndStopParams::holds`], Co-Simulation's). Each mode's torque is smooth (linear) in the
//! state, so each branch's Jacobian is exact and the error control never straddles a kink.
//! Model Exchange's event indicators ([`EndStopParams::indicators`]) are the same with a
//! hysteresis of [`EVENT_HYSTERESIS`], so that none is zero when an event has switched the
//! contact.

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

/// Model Exchange's hysteresis [rad] of a contact's end ([`EndStopParams::indicators`]): any
/// positive h keeps the indicators nonzero after an event, so it is small against what it
/// moves (the contact ends h later than Co-Simulation's, where the damping -c dtheta/dt still
/// acts: at 1e-8 rad the slews of tests/end_stops.rs drifted 1.2e-6 rad apart, at 1e-10
/// 1.2e-8 rad) and far above rounding (theta - theta_max at 0.6 rad: 1e-16 rad).
pub const EVENT_HYSTERESIS: f64 = 1e-10;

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

    /// Model Exchange's event indicators in `contact` at `theta` [rad], both positive while
    /// `contact` holds: free, (theta - theta_min, theta_max - theta); pressed into theta_max,
    /// the second is theta - theta_max + h; into theta_min, the first theta_min + h - theta, with
    /// h = [`EVENT_HYSTERESIS`]. A contact so ends h inside the travel, so that every indicator
    /// is nonzero after the event that switched it (FMI 2.0.4 section 3.2.2 and FMI 3.0
    /// section 3.1: z_j != 0 at a restart), and an importer that stops short of a crossing
    /// just meets it again.
    pub fn indicators(&self, contact: Contact, theta: f64) -> [f64; 2] {
        let h = EVENT_HYSTERESIS;
        match contact {
            Contact::Free => [theta - self.theta_min, self.theta_max - theta],
            Contact::Max => [theta - self.theta_min, theta - self.theta_max + h],
            Contact::Min => [self.theta_min + h - theta, self.theta_max - theta],
        }
    }

    /// The contact after a Model Exchange event at `theta` [rad] in `contact`: a zero or
    /// negative indicator of [`EndStopParams::indicators`] switches it (into the stop it
    /// watches while free, out of it while pressed); otherwise it stays.
    pub fn after_event(&self, contact: Contact, theta: f64) -> Contact {
        if !self.enabled {
            return Contact::Free;
        }
        let [low, high] = self.indicators(contact, theta);
        match contact {
            Contact::Free if high <= 0.0 => Contact::Max,
            Contact::Free if low <= 0.0 => Contact::Min,
            Contact::Max if high <= 0.0 => self.contact_at(theta),
            Contact::Min if low <= 0.0 => self.contact_at(theta),
            _ => contact,
        }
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
        assert_eq!(p.indicators(Contact::Free, 0.1), [2.1, 0.5]);
        // Pressed, each contact's indicator ends EVENT_HYSTERESIS inside the travel.
        let h = EVENT_HYSTERESIS;
        assert_eq!(p.indicators(Contact::Max, 0.6)[1], h);
        assert!((p.indicators(Contact::Min, -2.0)[0] - h).abs() < 1e-15);
        // An event switches where an indicator is zero or negative, else keeps the contact.
        assert_eq!(p.after_event(Contact::Free, 0.6), Contact::Max);
        assert_eq!(p.after_event(Contact::Free, 0.6 - 1e-12), Contact::Free);
        assert_eq!(p.after_event(Contact::Max, 0.6 - 0.5 * h), Contact::Max);
        assert_eq!(p.after_event(Contact::Max, 0.6 - 2.0 * h), Contact::Free);
        assert_eq!(p.after_event(Contact::Free, -2.0), Contact::Min);
        assert_eq!(p.after_event(Contact::Min, -2.0 + 2.0 * h), Contact::Free);
        assert_eq!(EndStopParams::default().after_event(Contact::Max, 5.0), Contact::Free);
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
