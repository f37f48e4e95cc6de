//! The paper's vibration-rejection simulation (Sec. IV) on the model crate alone.
//!
//! ```text
//! cargo run --release -p model --example paper                 # the results table
//! cargo run --release -p model --example paper -- --json       # the same, as JSON
//! cargo run --release -p model --example paper -- --ff-mode 1 --hold 0.0005 --csv out.csv
//! ```
//! `--hold H --csv F` writes the run with a_B held on a grid of H seconds (what a
//! co-simulation master feeding the closed-loop FMU does): columns
//! `time,a_B_z,omega_el,theta,u_el,omega_az,psi,u_az`; row n holds the a_Bz applied on
//! [t_n, t_n+1) and the outputs at t_n.

use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::{rejection_table, PaperScenario, Rejection, Vibration};
use std::io::Write;
use std::process::ExitCode;

const USAGE: &str = "usage: paper [--t-end SECONDS] [--json] | [--ff-mode 0..3] [--delay] --hold SECONDS --csv FILE";

struct Options {
    t_end: f64,
    json: bool,
    ff_mode: FeedforwardMode,
    delay: bool,
    hold: Option<f64>,
    csv: Option<String>,
}

fn parse() -> Result<Options, String> {
    let mut o =
        Options { t_end: 10.0, json: false, ff_mode: FeedforwardMode::Off, delay: false, hold: None, csv: None };
    let mut args = std::env::args().skip(1);
    let number = |name: &str, v: Option<String>| -> Result<f64, String> {
        let v = v.ok_or_else(|| format!("{name} needs a value"))?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| format!("{name}: '{v}' is not a positive number"))
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--t-end" => o.t_end = number("--t-end", args.next())?,
            "--json" => o.json = true,
            "--delay" => o.delay = true,
            "--hold" => o.hold = Some(number("--hold", args.next())?),
            "--csv" => o.csv = Some(args.next().ok_or("--csv needs a file name")?),
            "--ff-mode" => {
                let v = args.next().ok_or("--ff-mode needs a value")?;
                o.ff_mode = v
                    .parse()
                    .ok()
                    .and_then(FeedforwardMode::from_code)
                    .ok_or_else(|| format!("--ff-mode: '{v}' is not one of 0, 1, 2, 3"))?;
            }
            "-h" | "--help" => return Err(String::new()),
            other => return Err(format!("unknown option '{other}'")),
        }
    }
    if o.hold.is_some() != o.csv.is_some() {
        return Err("--hold and --csv go together".into());
    }
    Ok(o)
}

fn write_csv(o: &Options, hold: f64, path: &str) -> Result<(), String> {
    let s = PaperScenario {
        ff_mode: o.ff_mode,
        computation_delay: o.delay,
        vibration: Vibration::Held,
        output_step: hold,
        ..PaperScenario::paper(o.t_end)
    };
    let trace = s.run().map_err(|(t, e)| format!("simulation failed at t = {t} s: {e}"))?;
    let file = std::fs::File::create(path).map_err(|e| format!("cannot create '{path}': {e}"))?;
    let mut w = std::io::BufWriter::new(file);
    let mut rows = String::from("time,a_B_z,omega_el,theta,u_el,omega_az,psi,u_az\n");
    for ((t, a), (out, cmd)) in trace.time.iter().zip(&trace.a_b_z).zip(trace.outputs.iter().zip(&trace.commands)) {
        rows += &format!(
            "{t:e},{a:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            out.omega_el, out.theta, cmd.u_el, out.omega_az, out.psi, cmd.u_az
        );
    }
    w.write_all(rows.as_bytes()).and_then(|_| w.flush()).map_err(|e| format!("cannot write '{path}': {e}"))
}

fn table(base: &PaperScenario) -> Result<Vec<Rejection>, String> {
    let modes = [FeedforwardMode::Reduced, FeedforwardMode::Proper, FeedforwardMode::Predictive];
    rejection_table(base, &modes).map_err(|(t, e)| format!("simulation failed at t = {t} s: {e}"))
}

fn print_table(o: &Options) -> Result<(), String> {
    let base = PaperScenario::paper(o.t_end);
    if o.json {
        let rows: Vec<String> = table(&base)?
            .iter()
            .map(|r| {
                format!(
                    "{{\"ff_mode\":{},\"rms_rad_s\":{:e},\"attenuation_db\":{}}}",
                    r.ff_mode.code(),
                    r.rms,
                    r.attenuation_db
                )
            })
            .collect();
        println!("{{\"modes\":[{}]}}", rows.join(","));
        return Ok(());
    }
    println!("Vibration rejection, paper Sec. IV: elevation at 0.2 rad/s, vertical chirp 8 m/s2, 0.1 to 10 Hz");
    println!(
        "over {} s, 200 Hz controller, K_p = 130 V.s/rad, K_i = 1600 V/rad; RMS of omega_el - 0.2 after 1 s.",
        o.t_end
    );
    println!("{:<44} {:>8} {:>18} {:>12}", "case", "ff_mode", "RMS error [rad/s]", "attenuation");
    let cases = [
        ("exact A, B", base),
        ("A, B 10 % too large", PaperScenario { ff_coefficient_error: 0.1, ..base }),
        ("A, B 30 % too large", PaperScenario { ff_coefficient_error: 0.3, ..base }),
        ("one-sample computation delay", PaperScenario { computation_delay: true, ..base }),
        (
            "vibration held per sample (co-simulation)",
            PaperScenario { vibration: Vibration::Held, output_step: 0.005, ..base },
        ),
    ];
    for (name, s) in cases {
        for r in table(&s)? {
            println!("{name:<44} {:>8} {:>18.3e} {:>9.1} dB", r.ff_mode.code(), r.rms, r.attenuation_db);
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let result = parse().and_then(|o| match (o.hold, o.csv.as_deref()) {
        (Some(h), Some(path)) => write_csv(&o, h, path),
        _ => print_table(&o),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is_empty() => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("paper: {e}\n{USAGE}");
            ExitCode::from(2)
        }
    }
}
