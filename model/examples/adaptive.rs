//! Adaptive unbalance feedforward on the paper's chirp (Sec. IV) and on the
//! azimuth case, on the model crate alone.
//!
//! ```text
//! cargo run --release -p model --example adaptive                        # all tables
//! cargo run --release -p model --example adaptive -- --memory 1 --gain 10
//! ```
//! Elevation table: RMS of omega_el - 0.2 over t in [5, 10] s and its attenuation against
//! feedforward off over the same window, per mode, start (exact, +30 %, zero) and adaptation
//! (off, on), with the estimates reached at 10 s; the same with the one-sample computation
//! delay, and with the chirp held per 0.5 ms as an FMU importer feeds it. Azimuth table: the lateral chirp at several
//! elevation angles (and with the elevation turning at 0.2 rad/s, which separates all four
//! coefficients), RMS of omega_az - 0.2 over [5, 10] s: feedforward off, modes 1 and 3 with
//! the exact coefficients, and adapting from zero.

use gimbal_model::adaptive::{AdaptParams, AzimuthCoefficients};
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::{Axis, PaperScenario, Vibration};
use std::process::ExitCode;

const WINDOW: (f64, f64) = (5.0, 10.0);

fn parse() -> Result<AdaptParams, String> {
    let mut p = AdaptParams { enabled: true, ..AdaptParams::default() };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || -> Result<f64, String> {
            let v = args.next().ok_or_else(|| format!("{a} needs a value"))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| format!("{a}: '{v}' is not a number >= 0"))
        };
        match a.as_str() {
            "--memory" => p.memory = value()?,
            "--gain" => p.gain = value()?,
            "--bound" => p.bound = value()?,
            "--a-min" => p.a_min = value()?,
            "--v-min" => p.v_min = value()?,
            other => return Err(format!("unknown option '{other}'")),
        }
    }
    Ok(p)
}

fn run(s: &PaperScenario, axis: Axis, reference: f64) -> Result<(f64, gimbal_model::adaptive::Estimates), String> {
    let trace = s.run().map_err(|(t, e)| format!("simulation failed at t = {t} s: {e}"))?;
    Ok((trace.rms_between(axis, reference, WINDOW.0, WINDOW.1), *trace.estimates.last().expect("a trace has points")))
}

fn main() -> ExitCode {
    let adapt = match parse() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("adaptive: {e}\nusage: adaptive [--memory S] [--gain G] [--bound V] [--a-min M] [--v-min R]");
            return ExitCode::from(2);
        }
    };
    let paper = PaperScenario::paper(10.0);
    let cases = [
        ("paper chirp, continuous in the plant", paper),
        ("one-sample computation delay", PaperScenario { computation_delay: true, ..paper }),
        (
            "chirp held per 0.5 ms (what an FMU importer feeds)",
            PaperScenario { vibration: Vibration::Held, output_step: 5e-4, ..paper },
        ),
    ];
    let result = cases
        .iter()
        .try_for_each(|(case, base)| elevation_table(case, base, &adapt))
        .and_then(|()| azimuth_table(&adapt));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("adaptive: {e}");
            ExitCode::FAILURE
        }
    }
}

fn elevation_table(case: &str, base: &PaperScenario, adapt: &AdaptParams) -> Result<(), String> {
    let (off, _) = run(base, Axis::Elevation, 0.2)?;
    println!("\nElevation, {case}; RMS of omega_el - 0.2 over [5, 10] s; ff off: {off:.3e} rad/s; {adapt:?}");
    println!(
        "{:<6} {:<7} {:>12} {:>8} {:>12} {:>8} {:>9} {:>9}",
        "mode", "start", "RMS fixed", "dB", "RMS adapt", "dB", "A_hat", "B_hat"
    );
    for mode in [FeedforwardMode::Reduced, FeedforwardMode::Proper, FeedforwardMode::Predictive] {
        for (name, error) in [("exact", 0.0), ("+30 %", 0.3), ("zero", -1.0)] {
            let s = PaperScenario { ff_mode: mode, ff_coefficient_error: error, ..*base };
            let (fixed, _) = run(&s, Axis::Elevation, 0.2)?;
            let (adapted, est) = run(&PaperScenario { adapt: *adapt, ..s }, Axis::Elevation, 0.2)?;
            let db = |r: f64| 20.0 * (off / r).log10();
            println!(
                "{:<6} {name:<7} {fixed:>12.3e} {:>8.1} {adapted:>12.3e} {:>8.1} {:>9.4} {:>9.4}",
                mode.code(),
                db(fixed),
                db(adapted),
                est.el_a,
                est.el_b
            );
        }
    }
    Ok(())
}

fn azimuth_table(adapt: &AdaptParams) -> Result<(), String> {
    let truth = AzimuthCoefficients::of(&PaperScenario::azimuth(10.0, 0.0).plant_params());
    println!(
        "\nAzimuth, lateral chirp a_B_y, azimuth at 0.2 rad/s; RMS of omega_az - 0.2 over [5, 10] s; true {truth:?}"
    );
    println!(
        "{:<10} {:>12} {:>6} {:>12} {:>12} {:>8}  estimates (p_x0, p_xc, p_xs, p_y)",
        "theta", "RMS ff off", "mode", "RMS exact", "RMS adapt", "dB"
    );
    let held = [-0.6, 0.0, 0.5, 1.2].map(|theta| (format!("{theta}"), PaperScenario::azimuth(10.0, theta)));
    let turning = ("0.2 rad/s".to_string(), PaperScenario { omega_el_ref: 0.2, ..PaperScenario::azimuth(10.0, 0.0) });
    for (theta, az) in held.into_iter().chain([turning]) {
        let (off, _) = run(&az, Axis::Azimuth, 0.2)?;
        for mode in [FeedforwardMode::Reduced, FeedforwardMode::Predictive] {
            let s = PaperScenario { ff_mode: mode, ..az };
            let (exact, _) = run(&PaperScenario { ff_az: truth, ..s }, Axis::Azimuth, 0.2)?;
            let (adapted, est) = run(&PaperScenario { adapt: *adapt, ..s }, Axis::Azimuth, 0.2)?;
            let a = est.az;
            println!(
                "{theta:<10} {off:>12.3e} {:>6} {exact:>12.3e} {adapted:>12.3e} {:>8.1}  ({:.3}, {:.3}, {:.3}, {:.3})",
                mode.code(),
                20.0 * (off / adapted).log10(),
                a.p_x0,
                a.p_xc,
                a.p_xs,
                a.p_y
            );
        }
    }
    Ok(())
}
