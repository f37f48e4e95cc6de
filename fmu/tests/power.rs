//! The power bus (interface contract, "The aircraft boundary"): no motor voltage exceeds
//! +-min(u_max, u_bus) as the bus sags below the rate loop's demand, which then saturates; the
//! power outputs against u i and the drive losses; the plant's clip against the same run with
//! the voltage given already clipped; E_bus under Model Exchange as a state of derivative
//! P_bus; a bus that is not positive refused.

mod common;

use common::*;
use std::ffi::CString;

const H: f64 = 5e-3;
const ETA: f64 = 0.9;

fn read(f: &Fmu, t: &[Var], names: &[&str]) -> Vec<f64> {
    let vrs: Vec<u32> = names.iter().map(|n| vr_of(t, n)).collect();
    let (s, y) = f.get_real(&vrs);
    assert_eq!(s, OK, "{:?}", f.errors());
    y
}

/// P_bus from the armature powers, as the contract writes it.
fn p_bus(p: &[f64], p_idle: f64) -> f64 {
    p.iter()
        .map(|&p| if p > 0.0 { p / ETA } else { p * ETA })
        .sum::<f64>()
        + p_idle
}

const NAMES: [&str; 10] = [
    "u_az", "u_el", "i_az", "i_el", "P_az", "P_el", "P_bus", "i_bus", "omega_el", "E_bus",
];

/// The closed loop holding omega_el = 0.2 rad/s against the unbalance on a bus at
/// `u_bus_at(t)`: the outputs [`NAMES`] after each of 500 steps.
fn closed_loop_on(u_bus_at: impl Fn(f64) -> f64) -> Vec<Vec<f64>> {
    let id = "GimbalClosedLoop";
    let t = &tables()[variant(id)];
    let f = Fmu::new(id, "sag");
    assert_eq!(f.setup(None), OK);
    for (n, x) in [("omega_el_0", 0.2), ("P_idle", 2.0)] {
        assert_eq!(f.set_real(&[vr_of(t, n)], &[x]), OK, "{n}");
    }
    assert_eq!(f.enter(), OK);
    assert_eq!(f.set_real(&[vr_of(t, "omega_el_ref")], &[0.2]), OK);
    (0..500)
        .map(|k| {
            let time = k as f64 * H;
            assert_eq!(f.set_real(&[vr_of(t, "u_bus")], &[u_bus_at(time)]), OK);
            if k == 0 {
                assert_eq!(f.exit(), OK);
            }
            assert_eq!(f.step(time, H), OK, "{:?}", f.errors());
            read(&f, t, &NAMES)
        })
        .collect()
}

/// The bus sagging from 28 V to 0.5 V over 2 s under the closed loop: the voltages stay
/// within +-u_bus at every step; until the bus first falls below a voltage the loop asks for,
/// the run is the one on a steady 28 V bus to the bit (but for i_bus); then the elevation voltage sits at
/// u_bus and the rate falls away from its reference. The power outputs are u i and the
/// contract's P_bus throughout.
#[test]
fn a_sagging_bus_saturates_the_rate_loop_and_no_voltage_exceeds_it() {
    let u_bus_at = |time: f64| (28.0 - 27.5 * time / 2.0).max(0.5);
    let sag = closed_loop_on(u_bus_at);
    let steady = closed_loop_on(|_| 28.0);
    let (mut saturated, mut error_late, mut e_sum) = (0, 0.0f64, 0.0);
    let mut identical = 0;
    let mut last_p_bus = None;
    for (k, y) in sag.iter().enumerate() {
        let time = k as f64 * H;
        let u_bus = u_bus_at(time);
        if identical == k && steady[k][..2].iter().all(|u| u.abs() < u_bus) {
            // All but i_bus = P_bus/u_bus.
            let (mut a, mut b) = (y.clone(), steady[k].clone());
            a.remove(7);
            b.remove(7);
            assert_eq!(a, b, "t = {time}: the bus has not limited anything yet");
            identical += 1;
        }
        let [u_az, u_el, i_az, i_el, p_az, p_el, pb, ib, omega_el, e] = y[..] else {
            unreachable!()
        };
        assert!(
            u_az.abs() <= u_bus && u_el.abs() <= u_bus,
            "t = {time}: u = ({u_az}, {u_el}) on a {u_bus} V bus"
        );
        assert_eq!((p_az, p_el), (u_az * i_az, u_el * i_el), "t = {time}");
        let want = p_bus(&[p_az, p_el], 2.0);
        assert!((pb - want).abs() <= 1e-12 * want.abs(), "{pb} vs {want}");
        assert_eq!(ib, pb / u_bus);
        saturated += usize::from(u_el.abs() == u_bus);
        if time > 2.0 {
            error_late = error_late.max((omega_el - 0.2).abs());
        }
        // The voltage is held over each step, so P_bus is continuous inside it but jumps at
        // the samples: the trapezoid is a rough check of E_bus only.
        if let Some(p0) = last_p_bus {
            e_sum += 0.5 * (p0 + pb) * H;
        }
        last_p_bus = Some(pb);
        if k == 499 {
            eprintln!(
                "sagging bus: bit-identical to a steady bus for {identical} steps (to u_bus = {:.2} V), {saturated} steps saturated at u_bus, rate error {error_late:.3} rad/s after 2 s; E_bus {e:.4} J, trapezoid of the samples {e_sum:.4} J",
                u_bus_at(identical as f64 * H)
            );
            assert!(
                e > 0.0 && (e - e_sum).abs() < 0.1 * e,
                "E_bus {e} vs {e_sum}"
            );
        }
    }
    assert!(saturated > 100, "{saturated} steps at u_bus");
    assert!(identical > 50 && identical < 400, "{identical}");
    assert!(error_late > 0.1, "{error_late}");
}

/// The controller alone on a 5 V bus: a rate error that would ask for 130 V gets 5 V, of
/// either sign, instead of u_max.
#[test]
fn the_controller_saturates_to_the_bus_below_u_max() {
    let id = "GimbalController";
    let t = &tables()[variant(id)];
    for sign in [1.0, -1.0] {
        let f = Fmu::new(id, "controller bus");
        assert_eq!(f.setup(None), OK);
        assert_eq!(f.enter(), OK);
        assert_eq!(f.set_real(&[vr_of(t, "u_bus")], &[5.0]), OK);
        assert_eq!(f.set_real(&[vr_of(t, "omega_el_ref")], &[sign]), OK);
        assert_eq!(f.exit(), OK);
        assert_eq!(read(&f, t, &["u_el"])[0], 5.0 * sign, "the preview");
        assert_eq!(f.step(0.0, H), OK);
        assert_eq!(read(&f, t, &["u_el"])[0], 5.0 * sign);
        // Above u_max the bus does not limit.
        assert_eq!(f.set_real(&[vr_of(t, "u_bus")], &[100.0]), OK);
        assert_eq!(f.step(H, H), OK);
        assert_eq!(read(&f, t, &["u_el", "u_max"])[..], [26.0 * sign, 26.0]);
    }
}

/// The plant given 20 V on a 12 V bus runs as the plant given 12 V, to the bit; P_el is
/// 12 V times the current.
#[test]
fn the_plants_amplifier_clips_to_the_bus() {
    let id = "GimbalPlant";
    let t = &tables()[variant(id)];
    let run = |u_el: f64, u_bus: f64| {
        let f = Fmu::new(id, "clip");
        assert_eq!(f.setup(None), OK);
        assert_eq!(f.enter(), OK);
        assert_eq!(f.set_real(&[vr_of(t, "u_bus")], &[u_bus]), OK);
        assert_eq!(f.set_real(&[vr_of(t, "u_el")], &[u_el]), OK);
        assert_eq!(f.exit(), OK);
        for k in 0..40 {
            assert_eq!(f.step(k as f64 * H, H), OK);
        }
        read(&f, t, &["omega_el", "i_el", "theta", "P_el", "E_bus"])
    };
    let clipped = run(20.0, 12.0);
    let given = run(12.0, 28.0);
    assert_eq!(clipped, given);
    assert_eq!(clipped[3], 12.0 * clipped[1]);
    assert!(clipped[4] > 0.0);
}

/// Under Model Exchange E_bus is the ninth continuous state, x_E_bus, and its derivative is
/// P_bus at the states and inputs set; the output E_bus is the state.
#[test]
fn under_model_exchange_e_bus_is_a_state_whose_derivative_is_p_bus() {
    let id = "GimbalPlant";
    let v = variant(id);
    let t = &tables()[v];
    let sink = Box::<Sink>::default();
    let guid = CString::new((gimbal_fmu::variants::VARIANTS[v].guid)()).unwrap();
    let callbacks = Callbacks {
        logger: Some(record_logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: (&*sink as *const Sink).cast_mut().cast(),
    };
    unsafe {
        let c = fmi2Instantiate(
            c"me".as_ptr(),
            0,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        assert_eq!(fmi2EnterContinuousTimeMode(c), OK);
        let mut x = [0.0; 9];
        assert_eq!(fmi2GetContinuousStates(c, x.as_mut_ptr(), 9), OK);
        assert_eq!(x[8], 0.0, "E_bus starts at 0");
        // Currents of both signs, a voltage above a sagged bus on the elevation.
        x[2] = 0.4;
        x[6] = -0.7;
        x[8] = 12.5;
        assert_eq!(fmi2SetTime(c, 0.3), OK);
        assert_eq!(fmi2SetContinuousStates(c, x.as_ptr(), 9), OK);
        let set = |n: &str, value: f64| {
            let vr = vr_of(t, n);
            assert_eq!(fmi2SetReal(c, &vr, 1, &value), OK, "{n}");
        };
        set("u_az", 3.0);
        set("u_el", 20.0);
        set("u_bus", 15.0);
        let mut dx = [0.0; 9];
        assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), 9), OK);
        let get = |n: &str| {
            let (vr, mut y) = (vr_of(t, n), f64::NAN);
            assert_eq!(fmi2GetReal(c, &vr, 1, &mut y), OK, "{n}");
            y
        };
        let (p_az, p_el) = (3.0 * 0.4, 15.0 * -0.7);
        assert_eq!((get("P_az"), get("P_el")), (p_az, p_el));
        let want = p_bus(&[p_az, p_el], 0.0);
        assert!(
            (dx[8] - want).abs() < 1e-12 * want.abs(),
            "{} vs {want}",
            dx[8]
        );
        assert_eq!(get("P_bus"), dx[8]);
        assert_eq!(get("E_bus"), 12.5);
        fmi2FreeInstance(c);
    }
    drop(sink);
}

/// A bus at 0 V, below zero or not a number is refused when set, with a message naming it;
/// the instance keeps its bus and steps on.
#[test]
fn a_bus_voltage_that_is_not_positive_is_refused() {
    for (id, _) in guids() {
        let t = &tables()[variant(id)];
        let f = Fmu::new(id, "bad bus");
        assert_eq!(f.setup(None), OK);
        assert_eq!(f.enter(), OK);
        assert_eq!(f.exit(), OK);
        let vr = vr_of(t, "u_bus");
        for bad in [0.0, -28.0, f64::NAN, 1e-4] {
            assert_eq!(f.set_real(&[vr], &[bad]), ERROR, "{id}: u_bus = {bad}");
            let message = f
                .errors()
                .last()
                .map(|r| r.message.clone())
                .unwrap_or_default();
            assert!(message.contains("'u_bus'"), "{id}: {message}");
        }
        assert_eq!(read(&f, t, &["u_bus"])[0], 28.0, "{id}");
    }
}
