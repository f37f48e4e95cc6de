//! The paper's chirp with real sensors: RMS elevation rate error over
//! [5, 10] s and its attenuation against feedforward off with the same sensors, for every
//! feedforward mode, with the given (exact) A, B and adapting from A, B 30 % too large.
//!
//! ```text
//! cargo run --release -p model --example sensors
//! ```
//! Rows: ideal sensors; the three presets together ([`SensorParams::typical`]: MEMS
//! accelerometer 100 ug/sqrt(Hz), 400 Hz; FOG gyro 0.01 deg/sqrt(h); 19-bit encoders); and
//! each preset alone, to tell which one costs what.

use gimbal_model::adaptive::AdaptParams;
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::{Axis, PaperScenario};
use gimbal_model::sensors::SensorParams;

/// The adaptive tests' estimator settings.
const ADAPT: AdaptParams = AdaptParams { enabled: true, memory: 2.0, gain: 1.0, bound: 10.0, a_min: 0.05, v_min: 0.05 };

fn rms(s: &PaperScenario) -> f64 {
    s.run().expect("the paper run integrates").rms_between(Axis::Elevation, s.omega_el_ref, 5.0, 10.0)
}

fn main() {
    let d = SensorParams { seed: 1, ..SensorParams::default() };
    let cases = [
        ("ideal", SensorParams::default()),
        ("all presets", SensorParams { seed: 1, ..SensorParams::typical() }),
        ("MEMS accelerometer", d.mems_accelerometer()),
        ("  its 400 Hz bandwidth alone", SensorParams { acc_bandwidth: 400.0, ..d }),
        ("  its noise alone", SensorParams { acc_bandwidth: 0.0, ..d.mems_accelerometer() }),
        ("FOG gyro", d.fibre_optic_gyro()),
        ("19-bit encoders", d.encoders_19_bit()),
        (
            "noise x10 (1 mg/sqrt(Hz), 0.1 deg/sqrt(h))",
            SensorParams {
                acc_noise_psd: 100.0 * d.mems_accelerometer().acc_noise_psd,
                gyro_noise_psd: 100.0 * d.fibre_optic_gyro().gyro_noise_psd,
                ..d
            },
        ),
        (
            "noise x30",
            SensorParams {
                acc_noise_psd: 900.0 * d.mems_accelerometer().acc_noise_psd,
                gyro_noise_psd: 900.0 * d.fibre_optic_gyro().gyro_noise_psd,
                ..d
            },
        ),
    ];
    println!("sensors | adapt | mode 0 RMS [rad/s] | mode 1 | mode 2 | mode 3 (RMS [rad/s], attenuation [dB])");
    for (name, sensors) in cases {
        for (label, adapt, error) in [("off", AdaptParams::default(), 0.0), ("on from +30 %", ADAPT, 0.3)] {
            let base = PaperScenario { sensors, adapt, ff_coefficient_error: error, ..PaperScenario::paper(10.0) };
            let off = rms(&PaperScenario { ff_mode: FeedforwardMode::Off, ..base });
            let mut row = format!("{name} | {label} | {off:.3e}");
            for mode in [FeedforwardMode::Reduced, FeedforwardMode::Proper, FeedforwardMode::Predictive] {
                let r = rms(&PaperScenario { ff_mode: mode, ..base });
                row += &format!(" | {r:.3e} {:.1} dB", 20.0 * (off / r).log10());
            }
            println!("{row}");
        }
    }
    // The noise floor alone: the carrier at rest, so the rate error is what the noise makes of
    // it through each mode (mode 3's extrapolation multiplies the accelerometer's noise).
    println!("noise only, carrier at rest: RMS rate error [rad/s] over [5, 10] s, modes 0-3");
    for (name, n) in [("presets' noise", 1.0), ("noise x10", 10.0)] {
        let sensors = SensorParams {
            acc_noise_psd: n * n * d.mems_accelerometer().acc_noise_psd,
            gyro_noise_psd: n * n * d.fibre_optic_gyro().gyro_noise_psd,
            ..d
        };
        let mut row = name.to_string();
        for mode in FeedforwardMode::ALL {
            let s = PaperScenario { sensors, ff_mode: mode, ..PaperScenario::paper(10.0) };
            let rest = Held(CarrierState::at_rest(s.plant_params().g));
            let trace = s.run_with(&rest).expect("the run integrates");
            row += &format!(" | {:.3e}", trace.rms_between(Axis::Elevation, s.omega_el_ref, 5.0, 10.0));
        }
        println!("{row}");
    }
}
