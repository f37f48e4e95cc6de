//! With adaptation off (the default) and the azimuth coefficients at 0, the controller is
//! bit-identical to the one before adaptive feedforward existed: the traces of the paper's
//! run hash to the values recorded before the change (commit 7c81d86), re-recorded when the
//! plant's integrator became ROS4 (the controller unchanged).

use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::{PaperScenario, Trace, Vibration};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

fn hash(trace: &Trace) -> u64 {
    let mut h = FNV_OFFSET;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    };
    for (o, c) in trace.outputs.iter().zip(&trace.commands) {
        for x in [o.psi, o.theta, o.omega_az, o.omega_el, o.i_az, o.i_el, o.t_bal_el] {
            eat(x);
        }
        for x in [c.u_az, c.u_el, c.u_ff_az, c.u_ff_el, c.u_fb_az, c.u_fb_el] {
            eat(x);
        }
    }
    h
}

#[test]
fn adaptation_off_reproduces_the_pre_adaptive_traces_bit_for_bit() {
    let base = PaperScenario::paper(4.0);
    let cases = [
        ("mode 0", PaperScenario { ff_mode: FeedforwardMode::Off, ..base }),
        ("mode 1", PaperScenario { ff_mode: FeedforwardMode::Reduced, ..base }),
        ("mode 2 +30 %", PaperScenario { ff_mode: FeedforwardMode::Proper, ff_coefficient_error: 0.3, ..base }),
        ("mode 3 delayed", PaperScenario { ff_mode: FeedforwardMode::Predictive, computation_delay: true, ..base }),
        (
            "mode 3 held",
            PaperScenario {
                ff_mode: FeedforwardMode::Predictive,
                vibration: Vibration::Held,
                output_step: 0.005,
                ..base
            },
        ),
    ];
    let recorded = [
        0x11d0_f8a7_8a48_377e,
        0x3698_d977_8697_1abc,
        0x1ffc_cc9d_eacc_4754,
        0x367f_936f_7bd4_d8c3,
        0xe32c_58c1_a2ea_0e18,
    ];
    for ((name, s), want) in cases.into_iter().zip(recorded) {
        assert!(!s.adapt.enabled, "adaptation is off by default");
        let h = hash(&s.run().unwrap());
        println!("{name}: {h:016x}");
        assert_eq!(h, want, "{name}: the trace changed with adaptation off");
    }
}
