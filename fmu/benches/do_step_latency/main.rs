//! The distribution of GimbalClosedLoop's doStep wall time, for real-time use: each scenario of
//! `scenarios.rs` (the paper's, and hostile but legal ones) through the exported C functions of
//! FMI 2.0 and of FMI 3.0, `--steps` communication steps of 5 ms per pass (default one million)
//! and `--passes` passes (default 3). Only the doStep call is timed (inputs are set and checked
//! outside the timer).
//!
//! `cargo bench -p fmu --bench do_step_latency [-- --steps N --passes P --scenario NAME
//! --standard fmi2|fmi3]`
//!
//! On a shared machine the max and p99.9 of single steps measure preemption as much as the
//! FMU; two figures that are not: the distribution of each step's minimum over the passes
//! (the same inputs every pass, so the same work), and the integrator work per doStep, which
//! the model crate's mirror of each scenario counts (`Mirror`). The work bound the code
//! enforces is printed in steps and, at this machine's measured cost per integrator step, in
//! time.

#[path = "../common/machine.rs"]
mod machine;
mod scenarios;

use std::time::Instant;

use gimbal_fmu::variants::MAX_SAMPLES_PER_DO_STEP;
use gimbal_model::closed_loop::DEFAULT_MAX_STEPS_PER_ADVANCE;
use gimbal_model::integrator::Rosenbrock;
use machine::{cpu, load};
use scenarios::{Instance, Mirror, Scenario, Standard, Work, H, SCENARIOS};

struct Options {
    steps: usize,
    passes: usize,
    only: Option<String>,
    standards: Vec<Standard>,
}

fn options() -> Options {
    let mut o = Options {
        steps: 1_000_000,
        passes: 3,
        only: None,
        standards: vec![Standard::Fmi2, Standard::Fmi3],
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |what: &str| args.next().unwrap_or_else(|| panic!("{a} needs {what}"));
        match a.as_str() {
            "--steps" => o.steps = value("a number of steps").parse().expect("--steps N"),
            "--passes" => o.passes = value("a number of passes").parse().expect("--passes P"),
            "--scenario" => o.only = Some(value("a scenario name")),
            "--standard" => {
                o.standards = match value("fmi2 or fmi3").as_str() {
                    "fmi2" => vec![Standard::Fmi2],
                    "fmi3" => vec![Standard::Fmi3],
                    other => panic!("--standard {other}: use fmi2 or fmi3"),
                }
            }
            "--bench" => {} // what cargo bench adds
            other => panic!(
                "unknown argument {other}: use --steps N, --passes P, --standard fmi2|fmi3 or --scenario NAME (one of {})",
                SCENARIOS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
            ),
        }
    }
    assert!(
        o.steps > 0 && o.passes > 0,
        "--steps and --passes must be positive"
    );
    o
}

/// The value at quantile `q` of sorted `xs` (nearest rank).
fn quantile<T: Copy>(sorted: &[T], q: f64) -> T {
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

/// "median p99 p99.9 max" of `xs` (ns), in us.
fn distribution(mut xs: Vec<u64>) -> String {
    xs.sort_unstable();
    let us = |q: f64| quantile(&xs, q) as f64 * 1e-3;
    format!(
        "{:7.2} {:7.2} {:8.2} {:9.1}",
        us(0.5),
        us(0.99),
        us(0.999),
        *xs.last().unwrap() as f64 * 1e-3
    )
}

/// The smallest interval two successive clock reads show, in ns: the timer's own cost.
fn timer_resolution() -> u64 {
    (0..10_000)
        .map(|_| {
            let a = Instant::now();
            a.elapsed().as_nanos() as u64
        })
        .min()
        .unwrap()
}

/// Per step and pass, the wall time [ns] of each doStep of `passes` runs of `steps` steps.
fn time_passes(standard: Standard, scenario: &Scenario, o: &Options) -> Vec<Vec<u64>> {
    (0..o.passes)
        .map(|_| {
            Instance::start(standard, scenario)
                .timed_steps(o.steps, |k| (scenario.inputs)(k as f64 * H))
        })
        .collect()
}

/// The mirror's work in each of `steps` steps.
fn work(scenario: &Scenario, steps: usize) -> Vec<Work> {
    let mut m = Mirror::new(scenario);
    (0..steps as u64).map(|k| m.step(k)).collect()
}

/// Least squares t = a + b n of each step's time `t` [ns] on its ROS4 steps `n`: the fixed
/// cost of a doStep and the cost of one ROS4 step [ns], or `None` when n hardly varies.
fn cost_fit(t: &[u64], work: &[Work]) -> Option<(f64, f64)> {
    let n: Vec<f64> = work.iter().map(|w| f64::from(w.attempts)).collect();
    let len = n.len() as f64;
    let (mn, mt) = (
        n.iter().sum::<f64>() / len,
        t.iter().sum::<u64>() as f64 / len,
    );
    let snn: f64 = n.iter().map(|x| (x - mn).powi(2)).sum();
    let snt: f64 = n
        .iter()
        .zip(t)
        .map(|(x, &y)| (x - mn) * (y as f64 - mt))
        .sum();
    // At least a few percent of the steps with other work than the mean.
    (snn / len > 0.05).then(|| (mt - snt / snn * mn, snt / snn))
}

fn main() {
    let o = options();
    println!(
        "GimbalClosedLoop doStep (h = 5 ms), {} steps x {} passes per scenario and standard",
        o.steps, o.passes
    );
    println!(
        "{}; clock read {} ns; load {}",
        cpu(),
        timer_resolution(),
        load()
    );
    println!();
    println!(
        "wall time per doStep [us]: all steps of all passes | each step's minimum over the passes"
    );
    println!(
        "{:<11} {:<5} {:>7} {:>7} {:>8} {:>9} | {:>7} {:>7} {:>8} {:>9} {:>8}  load",
        "scenario",
        "std",
        "median",
        "p99",
        "p99.9",
        "max",
        "median",
        "p99",
        "p99.9",
        "max",
        "at step"
    );
    let mut work_rows = Vec::new();
    for s in SCENARIOS
        .iter()
        .filter(|s| o.only.as_deref().is_none_or(|n| n == s.name))
    {
        let w = work(s, o.steps);
        let mut fit = None;
        for &standard in &o.standards {
            let load = load();
            let passes = time_passes(standard, s, &o);
            let minima: Vec<u64> = (0..o.steps)
                .map(|k| passes.iter().map(|p| p[k]).min().unwrap())
                .collect();
            if fit.is_none() {
                fit = cost_fit(&minima, &w);
            }
            let worst = (0..o.steps).max_by_key(|&k| minima[k]).unwrap();
            let all: Vec<u64> = passes.into_iter().flatten().collect();
            let name = match standard {
                Standard::Fmi2 => "fmi2",
                Standard::Fmi3 => "fmi3",
            };
            println!(
                "{:<11} {name:<5} {} | {} {worst:>8}  {load}",
                s.name,
                distribution(all),
                distribution(minima)
            );
        }
        work_rows.push((s, w, fit));
    }
    println!();
    println!("integrator work per doStep (the model crate's mirror of each scenario, same steps):");
    println!("ROS4 steps tried n (each: 1 f+Jacobian, 1 stage factorization, 2 f, 4 solves), rejected, samples;");
    println!("fit: each step's minimum time (the first standard) = a + b n, least squares");
    println!(
        "{:<11} {:>6} {:>6} {:>6} {:>5} | {:>9} {:>5} | {:>7} | {:>14}  scenario",
        "scenario", "mean", "p99.9", "max", "", "rej mean", "max", "samples", "fit [ns]"
    );
    for (s, w, fit) in &work_rows {
        let mut a: Vec<u32> = w.iter().map(|w| w.attempts).collect();
        a.sort_unstable();
        let n = w.len() as f64;
        let mean = a.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let rej = w.iter().map(|w| f64::from(w.rejected)).sum::<f64>() / n;
        let rej_max = w.iter().map(|w| w.rejected).max().unwrap();
        let samples = w.iter().map(|w| w.samples).max().unwrap();
        let fit = fit.map_or("n constant".to_owned(), |(a, b)| {
            format!("{a:.0} + {b:.0} n")
        });
        println!(
            "{:<11} {mean:6.2} {:6} {:6} {:>5} | {rej:9.4} {rej_max:5} | {samples:7} | {fit:>14}  {}",
            s.name,
            quantile(&a, 0.999),
            a.last().unwrap(),
            "",
            s.what
        );
    }
    // The dearest ROS4 step and doStep overhead that any scenario's fit shows.
    let (fixed, per_step) = work_rows
        .iter()
        .filter_map(|r| r.2)
        .fold((0.0, 0.0), |(a, b), (x, y)| {
            (f64::max(a, x), f64::max(b, y))
        });
    println!();
    let seconds = |steps: f64| (fixed + steps * per_step) * 1e-9;
    let closed = DEFAULT_MAX_STEPS_PER_ADVANCE as f64;
    let plant = f64::from(Rosenbrock::default().max_steps);
    println!("work bounds in the code, in time at the dearest fit above ({fixed:.0} + {per_step:.0} n ns):");
    if per_step == 0.0 {
        println!("  (not in time: no scenario run here has a work that varies enough for a fit)");
    }
    println!("  GimbalClosedLoop: {closed:e} ROS4 steps per doStep, any h (ClosedLoop::advance): {:.2} s", seconds(closed));
    println!("  and at most {MAX_SAMPLES_PER_DO_STEP:e} controller samples per doStep (1 at h = T_sample)");
    println!(
        "  GimbalPlant: {plant:e} ROS4 steps per doStep (Rosenbrock::max_steps): {:.3} s",
        seconds(plant)
    );
    println!("load at the end {}", load());
}
