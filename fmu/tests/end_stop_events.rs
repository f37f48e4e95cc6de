//! The end stops' state events under Model Exchange, as an importer places them: a root finder
//! stops just short of a crossing, exactly on it (fmpy's CVODE: theta_max - theta = 0.0), or
//! just past it. Whatever it does, the contact switches once per crossing, every event indicator
//! is nonzero when Event Mode ends (FMI 2.0.4 section 3.2.2), and the derivatives carry the
//! contact torque exactly while the contact holds.

mod common;

use common::*;

const THETA: usize = 4;
const OMEGA_EL: usize = 5;
const N: usize = 9;

struct Me {
    f: Fmu,
    table: Vec<Var>,
}

impl Me {
    /// GimbalPlant under Model Exchange with el_stops, in Continuous-Time Mode at t = 0.
    fn new() -> Me {
        Me::with_stops(true)
    }

    fn with_stops(on: bool) -> Me {
        let v = variant("GimbalPlant");
        let f = Fmu::of_kind(v, "stops", 0);
        let table = tables().swap_remove(v);
        assert_eq!(f.setup(None), OK);
        assert_eq!(
            f.set_boolean(&[vr_of(&table, "el_stops")], &[i32::from(on)]),
            OK
        );
        assert_eq!(f.enter(), OK);
        assert_eq!(f.exit(), OK);
        let me = Me { f, table };
        me.event();
        me
    }

    fn states(&self) -> [f64; N] {
        let mut x = [0.0; N];
        assert_eq!(
            unsafe { fmi2GetContinuousStates(self.f.c, x.as_mut_ptr(), N) },
            OK
        );
        x
    }

    /// Continuous-Time Mode: the states `x`.
    fn set_states(&self, x: &[f64; N]) {
        assert_eq!(
            unsafe { fmi2SetContinuousStates(self.f.c, x.as_ptr(), N) },
            OK
        );
    }

    /// Continuous-Time Mode: theta set to `theta` (the rest as it is).
    fn set_theta(&self, theta: f64) {
        let mut x = self.states();
        x[THETA] = theta;
        assert_eq!(
            unsafe { fmi2SetContinuousStates(self.f.c, x.as_ptr(), N) },
            OK
        );
    }

    fn indicators(&self) -> [f64; 2] {
        let mut z = [f64::NAN; 2];
        assert_eq!(
            unsafe { fmi2GetEventIndicators(self.f.c, z.as_mut_ptr(), 2) },
            OK
        );
        z
    }

    fn at_stop(&self) -> i32 {
        let vr = vr_of(&self.table, "at_stop");
        let mut x = i32::MIN;
        assert_eq!(unsafe { fmi2GetInteger(self.f.c, &vr, 1, &mut x) }, OK);
        x
    }

    fn der_omega_el(&self) -> f64 {
        let mut dx = [0.0; N];
        assert_eq!(
            unsafe { fmi2GetDerivatives(self.f.c, dx.as_mut_ptr(), N) },
            OK
        );
        dx[OMEGA_EL]
    }

    /// An event here (from Continuous-Time Mode, or the one initialization leaves): the event
    /// iteration, back to Continuous-Time Mode; every indicator must then be nonzero.
    fn event(&self) {
        unsafe {
            let _ = fmi2EnterEventMode(self.f.c);
            for _ in 0..10 {
                let mut info = EventInfo2::default();
                assert_eq!(fmi2NewDiscreteStates(self.f.c, &mut info), OK);
                if info.new_discrete_states_needed == 0 {
                    break;
                }
            }
            assert_eq!(
                fmi2EnterContinuousTimeMode(self.f.c),
                OK,
                "{:?}",
                self.f.errors()
            );
        }
        let z = self.indicators();
        assert!(
            z.iter().all(|&g| g != 0.0),
            "an indicator is zero after the event: {z:?}"
        );
    }
}

/// The default travel's upper limit [rad], and the stop's stiffness there [N.m/rad].
const THETA_MAX: f64 = 0.6;

fn stiffness(me: &Me) -> f64 {
    let (s, k) = me.f.get_real(&[vr_of(&me.table, "stop_stiffness")]);
    assert_eq!(s, OK);
    k[0]
}

#[test]
fn each_crossing_of_a_stop_switches_the_contact_once_wherever_the_importer_stops() {
    // (where the root finder leaves theta on the way in, on the way out)
    let placements = [
        ("short of the limit", -1e-12, 1e-12),
        ("on the limit", 0.0, 0.0),
        ("past the limit", 1e-12, -1e-12),
    ];
    // The same plant without stops, for the derivative at the same state.
    let unbounded = Me::with_stops(false);
    let free_at = |me: &Me| {
        unbounded.set_states(&me.states());
        unbounded.der_omega_el()
    };
    for (how, inward, outward) in placements {
        let me = Me::new();
        // Towards theta_max: the event where the root finder stops.
        me.set_theta(THETA_MAX + inward);
        me.event();
        if me.at_stop() == 0 {
            // Short of it: the crossing is met again just after.
            assert!(inward < 0.0, "{how}: still free at theta_max + {inward}");
            me.set_theta(THETA_MAX + 1e-12);
            assert!(
                me.indicators()[1] < 0.0,
                "{how}: the crossing is not seen again"
            );
            me.event();
        }
        assert_eq!(me.at_stop(), 1, "{how}: not in contact after the crossing");
        // Deep in: the contact torque -k (theta - theta_max), the rate zero.
        me.set_theta(THETA_MAX + 1e-3);
        let (pressed, free) = (me.der_omega_el(), free_at(&me));
        let (s, j) = me.f.get_real(&[vr_of(&me.table, "el_J")]);
        assert_eq!(s, OK);
        let expected = -stiffness(&me) * 1e-3 / j[0];
        assert!(
            ((pressed - free) - expected).abs() < 1e-9 * expected.abs(),
            "{how}: the contact adds {} rad/s2, -k 1e-3/J = {expected}",
            pressed - free
        );
        assert!(
            me.indicators().iter().all(|&g| g > 0.0),
            "{how}: {:?}",
            me.indicators()
        );
        // Out again: the contact ends 1e-10 rad inside the travel (the hysteresis).
        me.set_theta(THETA_MAX + outward);
        assert!(
            me.indicators()[1] > 0.0,
            "{how}: leaves before the hysteresis"
        );
        me.event();
        assert_eq!(me.at_stop(), 1, "{how}: left the stop on the limit");
        me.set_theta(THETA_MAX - 0.5e-10);
        me.event();
        assert_eq!(me.at_stop(), 1, "{how}: left within the hysteresis");
        me.set_theta(THETA_MAX - 2e-8);
        assert!(me.indicators()[1] < 0.0, "{how}: the end is not seen");
        me.event();
        assert_eq!(
            me.at_stop(),
            0,
            "{how}: still pressed 2e-8 rad inside the travel"
        );
        assert_eq!(me.der_omega_el(), free_at(&me), "{how}: a torque is left");
    }
}

#[test]
fn a_sample_or_any_event_away_from_a_crossing_leaves_the_contact_alone() {
    let me = Me::new();
    for theta in [THETA_MAX - 5e-9, THETA_MAX - 1e-3, -2.0 + 1e-12] {
        me.set_theta(theta);
        me.event();
        assert_eq!(me.at_stop(), 0, "theta = {theta}");
    }
    // Set beyond theta_min without an event in between (a jump): the next event presses it.
    me.set_theta(-2.1);
    me.event();
    assert_eq!(me.at_stop(), -1);
}
