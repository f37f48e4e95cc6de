//! Real-time factor of the closed-loop double gimbal over 100 s of the paper's scenario
//! (vertical chirp 0.1 to 10 Hz swept over the 100 s, continuous in the plant).
//!
//! `cargo bench -p model` prints, per feedforward mode, adaptation (off, on) and output grid, the
//! best wall time of several runs, the real-time factor and the integrator's steps per
//! controller sample; then, in eq 20's mode at the 5 ms grid, what the two-body plant
//! (`rigid_body`) and the end stops (`el_stops`: free of contact, and pressed into theta_max)
//! cost against the per-axis plant, as ratios of the best times measured in the same run.

use gimbal_model::adaptive::AdaptParams;
use gimbal_model::carrier::CarrierMotion;
use gimbal_model::closed_loop::ClosedLoop;
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::params::PlantParams;
use gimbal_model::scenario::PaperScenario;
use std::time::Instant;

mod common;
use common::machine;

const SIMULATED: f64 = 100.0;
const RUNS: usize = 5;

/// What a case changes in the scenario's plant.
type PlantChange = fn(&mut PlantParams);

/// One run, the plant changed by `plant`: returns (wall seconds, accepted steps, rejected steps).
fn run(mode: FeedforwardMode, adapt: bool, output_step: f64, plant: PlantChange) -> (f64, u64, u64) {
    let adapt = AdaptParams { enabled: adapt, ..AdaptParams::default() };
    let s = PaperScenario { ff_mode: mode, adapt, ..PaperScenario::paper(SIMULATED) };
    let motion = s.motion();
    let refs = s.references();
    let mut params = s.plant_params();
    plant(&mut params);
    let start = Instant::now();
    let mut cl = ClosedLoop::new(params, s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
    let n = (SIMULATED / output_step).round() as u64;
    for k in 1..=n {
        cl.advance(k as f64 * output_step, &refs, &motion).expect("the scenario runs");
    }
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(cl.plant().state());
    let st = cl.plant().solver_stats();
    (wall, st.accepted, st.rejected)
}

fn main() {
    println!("closed-loop gimbal, {SIMULATED} s of the paper's scenario, best of {RUNS} runs; {}", machine());
    println!(
        "{:<8} {:>6} {:>12} {:>10} {:>12} {:>16}",
        "ff_mode", "adapt", "output step", "wall [ms]", "real-time x", "steps/sample"
    );
    let cases = [
        (FeedforwardMode::Off, false),
        (FeedforwardMode::Reduced, false),
        (FeedforwardMode::Reduced, true),
        (FeedforwardMode::Predictive, false),
        (FeedforwardMode::Predictive, true),
    ];
    for (mode, adapt) in cases {
        for output_step in [0.005, 0.0005] {
            let best = best_of(|| run(mode, adapt, output_step, |_| {}));
            let samples = SIMULATED / 0.005;
            println!(
                "{:<8} {:>6} {:>10} ms {:>10.1} {:>12.0} {:>10.2} (+{} rejected)",
                mode.code(),
                adapt,
                output_step * 1e3,
                best.0 * 1e3,
                SIMULATED / best.0,
                best.1 as f64 / samples,
                best.2
            );
        }
    }
    // The scenario turns the elevation at 0.2 rad/s: theta reaches the default theta_max, 0.6
    // rad, at 3 s and is then driven into the stop. "free" widens the travel past the run's
    // 20 rad, so the stops are checked and never touched; "pressed" keeps the defaults.
    let plants: [(&str, PlantChange); 5] = [
        ("per-axis (eqs 8-9)", |_| {}),
        ("rigid_body", |p| p.rigid.enabled = true),
        ("el_stops, free", free_stops),
        ("rigid_body + free", |p| {
            p.rigid.enabled = true;
            free_stops(p);
        }),
        ("el_stops, pressed", |p| p.stops.enabled = true),
    ];
    println!("\nthe plant, ff_mode 2 at the 5 ms grid (ratios to the per-axis plant, this run)");
    let mut per_axis = None;
    for (name, change) in plants {
        let best = best_of(|| run(FeedforwardMode::Proper, false, 0.005, change));
        let base = *per_axis.get_or_insert(best.0);
        println!(
            "{:<20} {:>10.1} ms {:>10.0} x real time {:>8.3} x per-axis {:>8.2} steps/sample",
            name,
            best.0 * 1e3,
            SIMULATED / best.0,
            best.0 / base,
            best.1 as f64 / (SIMULATED / 0.005)
        );
    }
}

/// The end stops on, with a travel the scenario never leaves.
fn free_stops(p: &mut PlantParams) {
    p.stops.enabled = true;
    p.stops.theta_max = 25.0;
}

/// The fastest of [`RUNS`] runs of `run`.
fn best_of(run: impl Fn() -> (f64, u64, u64)) -> (f64, u64, u64) {
    (0..RUNS).map(|_| run()).min_by(|a, b| a.0.total_cmp(&b.0)).expect("RUNS > 0")
}
