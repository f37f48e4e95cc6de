//! What the outer pointing loop costs a controller sample: `cargo bench -p model --bench
//! pointing` times 2 million samples per pointing mode (feedforward mode 1, the encoders and the
//! target moving, the base turning), best of 5 rounds interleaved, and prints each mode's time
//! per sample and its ratio to mode 0 measured in the same run. The closed loop's doStep of the
//! paper's scenario takes about 0.7-0.8 us with one sample in it (README, Performance), so the
//! difference per sample is what pointing adds to a doStep. `fmu/benches/pointing_cost.rs`
//! measures the same through the FMU's doStep.

use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{ClosedLoop, References};
use gimbal_model::controller::{Controller, ControllerParams, FeedforwardMode, Measurements};
use gimbal_model::params::PlantParams;
use gimbal_model::pointing::{Aim, Navigation, PointingMode, Target};
use gimbal_model::state::State;
use nalgebra::Vector3;
use std::f64::consts::PI;
use std::time::Instant;

mod common;
use common::machine;

const SAMPLES: usize = 2_000_000;
const ROUNDS: usize = 5;

/// Wall time per sample [ns] of `SAMPLES` samples in `mode`.
fn per_sample(mode: PointingMode) -> f64 {
    let mut c = Controller::new(ControllerParams { ff_mode: FeedforwardMode::Reduced, ..Default::default() });
    let start = Instant::now();
    for k in 0..SAMPLES {
        let t = k as f64 * 0.005;
        let m = Measurements {
            omega_el: 0.2,
            omega_az: 0.01 * t.sin(),
            psi: 0.3 + 0.01 * t,
            theta: -0.4 + 0.001 * t,
            a_b: Vector3::new(0.1, 0.0, 9.81 + (60.0 * t).sin()),
            omega_el_ref: 0.2,
            w_b: Vector3::new(0.01, 0.02, 0.03),
            aim: Aim {
                mode,
                psi_cmd: 0.3,
                theta_cmd: -0.4,
                target: Target {
                    position: Vector3::new(1000.0, 300.0 + t, 300.0),
                    velocity: Vector3::new(0.0, 1.0, 0.0),
                },
                ..Default::default()
            },
            ..Default::default()
        };
        std::hint::black_box(c.sample(std::hint::black_box(&m)));
    }
    start.elapsed().as_secs_f64() / SAMPLES as f64 * 1e9
}

fn main() {
    println!("pointing: controller samples, best of {ROUNDS} rounds of {SAMPLES} ({})", machine());
    let mut best = [f64::INFINITY; 4];
    for _ in 0..ROUNDS {
        for (b, mode) in best.iter_mut().zip(PointingMode::ALL) {
            *b = b.min(per_sample(mode));
        }
    }
    for (b, mode) in best.iter().zip(PointingMode::ALL) {
        println!("  {mode:?}: {b:.0} ns per sample, {:.2}x mode 0 (+{:.0} ns)", b / best[0], b - best[0]);
    }
    closed_loop_costs();
}

/// The closed loop over `SECONDS` of a flight past a target with the carrier vibrating, in
/// 5 ms steps: in pointing mode `mode`, or (`replay`) in mode 0 with each step's rate references
/// given as the inputs that the pointing loop computed. Both runs then apply the same voltages
/// to the same plant, bit for bit, so their difference in wall time is the pointing loop's own.
/// Returns (wall [s], the references of each sample, the final plant state).
fn flight(mode: PointingMode, replay: Option<&[[f64; 2]]>) -> (f64, Vec<[f64; 2]>, State) {
    let params = ControllerParams { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let aim_at = |t: f64| Aim {
        mode,
        psi_cmd: 0.5,
        theta_cmd: -0.6,
        nav: Navigation {
            attitude: Vector3::new(0.02, 0.05, 0.05 * t),
            position: Vector3::new(40.0 * t - 600.0, -300.0, -300.0),
            velocity: Vector3::new(40.0, 0.0, 0.0),
        },
        target: Target { position: Vector3::new(0.0, 0.0, 0.0), velocity: Vector3::zeros() },
        ..Default::default()
    };
    let carrier = |t: f64| CarrierState {
        a_b: Vector3::new(0.0, 0.0, 9.81 + 8.0 * (2.0 * PI * 3.0 * t).sin()),
        w_b: Vector3::new(0.0, 0.0, 0.05),
    };
    let refs_at = |k: usize, t: f64| match replay {
        Some(r) => {
            References { omega_az: r[k][0], omega_el: r[k][1], aim: Aim { mode: PointingMode::Rate, ..aim_at(t) } }
        }
        None => References { aim: aim_at(t), ..Default::default() },
    };
    let steps = (SECONDS / 0.005) as usize;
    let mut seen = Vec::with_capacity(steps + 1);
    let start = Instant::now();
    let mut cl = ClosedLoop::new(PlantParams::default(), params, 0.0, &refs_at(0, 0.0), &carrier(0.0));
    seen.push(cl.controller().rate_references());
    for k in 1..=steps {
        let t = (k - 1) as f64 * 0.005;
        cl.advance(k as f64 * 0.005, &refs_at(k, t), &Held(carrier(t))).expect("the flight runs");
        seen.push(cl.controller().rate_references());
    }
    (start.elapsed().as_secs_f64(), seen, *cl.plant().state())
}

const SECONDS: f64 = 30.0;

fn closed_loop_costs() {
    println!("\nthe closed loop over {SECONDS} s of a flight past a target, 5 ms steps, best of {ROUNDS}:");
    println!("each mode against mode 0 given the same rate references (the same plant run, bit for bit)");
    for mode in [PointingMode::Body, PointingMode::Target, PointingMode::Hold] {
        let (_, refs, x) = flight(mode, None);
        let (_, _, y) = flight(PointingMode::Rate, Some(&refs));
        assert_eq!(x, y, "{mode:?}: the replay drove the plant elsewhere");
        let (mut pointed, mut replayed) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..ROUNDS {
            pointed = pointed.min(flight(mode, None).0);
            replayed = replayed.min(flight(PointingMode::Rate, Some(&refs)).0);
        }
        let per_step = |w: f64| w / (SECONDS / 0.005) * 1e9;
        println!(
            "  {mode:?}: {:.0} ns per step against {:.0} ns, {:.3}x mode 0",
            per_step(pointed),
            per_step(replayed),
            pointed / replayed
        );
    }
}
