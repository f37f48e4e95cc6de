//! Steps the integrator cannot complete must end, quickly, in fmi2Discard or fmi2Error with
//! fmi2LastSuccessfulTime answered and a log line: never a hang, never a NaN with fmi2OK.
//! Prints the wall time of the slowest doStep of each case (`--nocapture`).
//!
//! Work per doStep is bounded: the plant makes one integrator call (at most 100 000 ROS4
//! steps); the controller executes at most 1e6 samples; the closed loop at most 1e6 samples
//! and 2e6 integrator steps in all.

mod common;

use common::*;
use std::time::{Duration, Instant};

/// Generous for a slow CI machine; the measured worst case is printed.
const LIMIT: Duration = Duration::from_secs(30);

struct Case {
    name: &'static str,
    variant: &'static str,
    params: &'static [(&'static str, f64)],
    inputs: &'static [(&'static str, f64)],
    h: f64,
    steps: usize,
}

const CASES: &[Case] = &[
    Case {
        name: "a_B_z = 1e6 m/s2",
        variant: "GimbalPlant",
        params: &[],
        inputs: &[("a_B_z", 1e6)],
        h: 5e-3,
        steps: 20,
    },
    Case {
        name: "a_B_z = 1e300",
        variant: "GimbalPlant",
        params: &[],
        inputs: &[("a_B_z", 1e300)],
        h: 5e-3,
        steps: 5,
    },
    Case {
        name: "u_el = 1e300 V",
        variant: "GimbalPlant",
        params: &[],
        // The bus as absurd as the voltage, which it would clip otherwise.
        inputs: &[("u_bus", 1e300), ("u_el", 1e300)],
        h: 5e-3,
        steps: 5,
    },
    Case {
        name: "w_B_z = 1e300 rad/s",
        variant: "GimbalPlant",
        params: &[],
        inputs: &[("w_B_z", 1e300)],
        h: 5e-3,
        steps: 5,
    },
    Case {
        name: "el_L = 1e-12, el_J = 1e-9",
        variant: "GimbalPlant",
        params: &[("el_L", 1e-12), ("el_J", 1e-9)],
        inputs: &[("u_el", 5.0)],
        h: 5e-3,
        steps: 20,
    },
    Case {
        name: "plant, one 1e6 s step, stiff",
        variant: "GimbalPlant",
        params: &[("el_L", 1e-12), ("el_J", 1e-9)],
        inputs: &[("u_el", 5.0), ("a_B_x", 1e3)],
        h: 1e6,
        steps: 1,
    },
    Case {
        name: "closed loop, el_L = 1e-12, el_J = 1e-9",
        variant: "GimbalClosedLoop",
        params: &[("el_L", 1e-12), ("el_J", 1e-9)],
        inputs: &[("omega_el_ref", 0.2)],
        h: 5e-3,
        steps: 20,
    },
    Case {
        name: "closed loop, a_B_z = 1e6",
        variant: "GimbalClosedLoop",
        params: &[],
        inputs: &[("a_B_z", 1e6)],
        h: 0.1,
        steps: 5,
    },
    Case {
        name: "closed loop, a_B_x = 1e300",
        variant: "GimbalClosedLoop",
        params: &[],
        inputs: &[("a_B_x", 1e300)],
        h: 0.1,
        steps: 3,
    },
    Case {
        name: "closed loop, h = 1000 s, w_B_z = 2.7e46",
        variant: "GimbalClosedLoop",
        params: &[],
        inputs: &[("w_B_z", 2.7e46)],
        h: 1000.0,
        steps: 1,
    },
    // The slow ones (seconds each) run with GIMBAL_SOLVER_LIMITS_FULL=1.
    Case {
        name: "FULL closed loop, h = 5000 s (1e6 samples)",
        variant: "GimbalClosedLoop",
        params: &[],
        inputs: &[("omega_el_ref", 0.2)],
        h: 4999.0,
        steps: 1,
    },
    Case {
        name: "FULL closed loop, T_sample = 1e-6, h = 1 s",
        variant: "GimbalClosedLoop",
        params: &[("T_sample", 1e-6), ("el_L", 1e-12), ("el_J", 1e-9)],
        inputs: &[("omega_el_ref", 0.2)],
        h: 0.999_999,
        steps: 1,
    },
    Case {
        name: "controller, 1e6 samples in one step",
        variant: "GimbalController",
        params: &[("T_sample", 1e-6)],
        inputs: &[("omega_el", 1e300)],
        h: 0.999_999,
        steps: 2,
    },
];

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "bounded but minutes long unoptimized; tests/run runs it in release (cargo test --release)"
)]
fn hard_steps_end_in_discard_or_error_within_a_bounded_time() {
    let tables = tables();
    let mut worst = (Duration::ZERO, "");
    let full = std::env::var("GIMBAL_SOLVER_LIMITS_FULL").is_ok_and(|v| v == "1");
    for case in CASES.iter().filter(|c| full || !c.name.starts_with("FULL")) {
        let t = &tables[variant(case.variant)];
        let f = Fmu::new(case.variant, case.name);
        assert_eq!(f.setup(None), OK);
        for &(name, x) in case.params {
            assert_eq!(
                f.set_real(&[vr_of(t, name)], &[x]),
                OK,
                "{}: {name}",
                case.name
            );
        }
        assert_eq!(f.enter(), OK);
        for &(name, x) in case.inputs {
            assert_eq!(
                f.set_real(&[vr_of(t, name)], &[x]),
                OK,
                "{}: {name}",
                case.name
            );
        }
        let outputs: Vec<u32> = t
            .iter()
            .filter(|v| v.ty == Ty::Real && v.causality == gimbal_fmu::variant::Causality::Output)
            .map(|v| v.vr)
            .collect();
        let exit = f.exit();
        let mut slowest = Duration::ZERO;
        let mut last = exit;
        let mut time = 0.0;
        assert!(
            f.errors().is_empty() || exit != OK,
            "{}: {:?}",
            case.name,
            f.errors()
        );
        if exit == OK {
            for _ in 0..case.steps {
                let t0 = Instant::now();
                last = f.step(time, case.h);
                let dt = t0.elapsed();
                slowest = slowest.max(dt);
                assert!(dt < LIMIT, "{}: one doStep took {dt:?}", case.name);
                match last {
                    OK => {
                        time += case.h;
                        let (s, y) = f.get_real(&outputs);
                        assert_eq!(s, OK);
                        assert!(
                            y.iter().all(|x| !x.is_nan()),
                            "{}: NaN output after fmi2OK: {y:?}",
                            case.name
                        );
                    }
                    DISCARD => {
                        let (s, t_ok) = f.last_successful_time();
                        assert_eq!(s, OK, "{}", case.name);
                        assert!(
                            t_ok.is_finite() && t_ok >= time && t_ok <= time + case.h,
                            "{}: {t_ok}",
                            case.name
                        );
                        assert!(
                            f.errors().iter().any(|r| r.status == DISCARD),
                            "{}: no log line",
                            case.name
                        );
                        break;
                    }
                    ERROR => {
                        assert!(!f.errors().is_empty(), "{}: no log line", case.name);
                        break;
                    }
                    s => panic!("{}: status {s}", case.name),
                }
            }
        } else {
            assert_eq!(exit, ERROR);
            assert!(!f.errors().is_empty());
        }
        let msg = f
            .errors()
            .last()
            .map(|r| r.message.clone())
            .unwrap_or_default();
        eprintln!(
            "{:<45} slowest doStep {:>9.3} ms, last status {last}: {}",
            case.name,
            slowest.as_secs_f64() * 1e3,
            &msg[..msg.len().min(150)]
        );
        if slowest > worst.0 {
            worst = (slowest, case.name);
        }
    }
    eprintln!("worst doStep: {:.3} s ({})", worst.0.as_secs_f64(), worst.1);
}
