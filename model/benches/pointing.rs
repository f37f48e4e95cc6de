//! What the outer pointing loop costs a controller sample: `cargo bench -p model --bench
//! pointing` times 2 million samples per pointing mode (feedforward mode 1, the encoders and the
//! target moving, the base turning), best of 5 rounds interleaved, and prints each mode's time
//! per sample and its ratio to mode 0 measured in the same run. The closed loop's doStep of the
//! paper's scenario takes about 0.7-0.8 us with one sample in it (README, Performance), so the
//! difference per sample is what pointing adds to a doStep.

use gimbal_model::controller::{Controller, ControllerParams, FeedforwardMode, Measurements};
use gimbal_model::pointing::{Aim, PointingMode, Target};
use nalgebra::Vector3;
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
}
