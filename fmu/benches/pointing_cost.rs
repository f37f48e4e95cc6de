//! What the outer pointing loop adds to GimbalClosedLoop's doStep, where users run it: each run
//! of `POINTING_RUNS` (pointing modes 1, 2 and 3 on the paper's chirp) through the exported C
//! functions of FMI 2.0 and FMI 3.0, against its replay, the same FMU in pointing_mode 0
//! given as its rate inputs the references that the pointing loop computed (the model crate's
//! mirror records them). The two drive the same plant bit for bit (asserted at the end of every
//! pass), so the difference of their doStep times is the pointing loop's own work, with what
//! the FMI layer does for it. Passes alternate between the two; each step's minimum over the
//! passes is taken (the same work every pass), and their mean and median compared.
//!
//! `cargo bench -p fmu --bench pointing_cost [-- --steps N --passes P]` (defaults: 120 000
//! steps, four passes of the 30 s flights, and 5 passes).

#[path = "common/machine.rs"]
mod machine;
#[path = "do_step_latency/scenarios.rs"]
mod scenarios;

use machine::{cpu, load};
use scenarios::{
    pointed_references, replay, vr, with_references, Instance, Scenario, Standard, H, POINTING_RUNS,
};

/// Wall time [ns] of each doStep of `steps` steps of `s`, its rate inputs replaced by `refs`
/// where given, and the plant's states at the end.
fn timed(
    standard: Standard,
    s: &Scenario,
    refs: Option<&[[f64; 2]]>,
    steps: usize,
) -> (Vec<u64>, [f64; 6]) {
    let inputs = |k: usize| {
        let u = (s.inputs)(k as f64 * H);
        refs.map_or(u, |r| with_references(u, r[k]))
    };
    let f = Instance::start_with(standard, s, &inputs(0));
    let times = f.timed_steps(steps, inputs);
    let states = ["psi", "theta", "omega_az", "omega_el", "i_az", "i_el"].map(vr);
    let mut x = [f64::NAN; 6];
    f.get_reals(&states, &mut x);
    (times, x)
}

/// Each step's minimum over `passes`.
fn minima(passes: &[Vec<u64>]) -> Vec<u64> {
    (0..passes[0].len())
        .map(|k| passes.iter().map(|p| p[k]).min().unwrap())
        .collect()
}

/// (mean, median) of `xs` [ns].
fn mean_median(mut xs: Vec<u64>) -> (f64, f64) {
    xs.sort_unstable();
    let mean = xs.iter().sum::<u64>() as f64 / xs.len() as f64;
    (mean, xs[xs.len() / 2] as f64)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut steps, mut passes) = (120_000, 5);
    while let Some(a) = args.next() {
        let mut value = || -> usize {
            args.next()
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{a} needs a positive number"))
        };
        match a.as_str() {
            "--steps" => steps = value(),
            "--passes" => passes = value(),
            "--bench" => {} // what cargo bench adds
            other => panic!("unknown argument {other}: use --steps N or --passes P"),
        }
    }
    assert!(
        steps > 0 && passes > 0,
        "--steps and --passes must be positive"
    );
    println!("GimbalClosedLoop doStep (h = 5 ms) with the pointing loop against its replay in pointing_mode 0");
    println!(
        "{} steps x {passes} passes each; {}; load {}",
        steps,
        cpu(),
        load()
    );
    println!("each step's minimum over the passes [us]: mean and median; pointed / replayed");
    println!(
        "{:<9} {:<5} {:>8} {:>8} | {:>8} {:>8} | {:>6} {:>6}  load",
        "run", "std", "mean", "median", "mean", "median", "mean", "median"
    );
    for s in POINTING_RUNS {
        let refs = pointed_references(s, steps);
        let twin = replay(s);
        for standard in [Standard::Fmi2, Standard::Fmi3] {
            let load = load();
            let (mut pointed, mut replayed) = (Vec::new(), Vec::new());
            for pass in 0..passes {
                let pointed_run = || timed(standard, s, None, steps);
                let replayed_run = || timed(standard, &twin, Some(&refs), steps);
                // Alternating which runs first, so neither always meets a warmer machine.
                let (p, r) = if pass % 2 == 0 {
                    let p = pointed_run();
                    (p, replayed_run())
                } else {
                    let r = replayed_run();
                    (pointed_run(), r)
                };
                assert_eq!(
                    p.1, r.1,
                    "{} {standard:?}: the replay drove the plant elsewhere",
                    s.name
                );
                pointed.push(p.0);
                replayed.push(r.0);
            }
            let (pm, pmed) = mean_median(minima(&pointed));
            let (rm, rmed) = mean_median(minima(&replayed));
            let name = match standard {
                Standard::Fmi2 => "fmi2",
                Standard::Fmi3 => "fmi3",
            };
            println!(
                "{:<9} {name:<5} {:8.3} {:8.3} | {:8.3} {:8.3} | {:5.3}x {:5.3}x  {load}",
                s.name,
                pm * 1e-3,
                pmed * 1e-3,
                rm * 1e-3,
                rmed * 1e-3,
                pm / rm,
                pmed / rmed
            );
        }
    }
    println!("load at the end {}", load());
}
