//! A Model Exchange master of our own, call by call through the exported C functions of both
//! standards, for the sampled FMUs (GimbalController, GimbalClosedLoop): the samples
//! t_k = t_0 + k T_sample are time events (nextEventTime from the sample counter), executed in
//! Event Mode once, whatever the importer's habits: the event iteration's flags, an arrival
//! within the tolerance of t_k (early or late), a time event on a communication point, an importer that
//! overshoots t_k and rolls back with an FMU state, tunable parameters changed between events,
//! fmi2Reset / fmi3Reset, and an FMU state taken between two events and serialized. The
//! voltages are those of the Co-Simulation run at the same instants.
#![allow(non_snake_case)]

mod common;

use common::*;
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::null;

use gimbal_fmu::variant::{Causality, Variability};
use gimbal_fmu::variants::VARIANTS;

/// What one discrete update returned, in either standard.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Event {
    needed: bool,
    terminate: bool,
    nominals_changed: bool,
    values_changed: bool,
    next: Option<f64>,
}

#[derive(Clone, Copy, Debug)]
enum Std {
    Fmi2,
    Fmi3,
}

/// One instance of either standard, Model Exchange or Co-Simulation, with its messages.
struct Inst2or3 {
    std: Std,
    c: *mut c_void,
    sink: Box<Sink>,
    table: Vec<Var>,
    states: usize,
}

unsafe extern "C" fn log3(
    env: *mut c_void,
    status: i32,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    let sink = unsafe { &*env.cast::<Sink>() };
    sink.records.lock().unwrap().push(Record {
        instance: String::new(),
        status,
        category: text(category),
        message: text(message),
    });
}

impl Inst2or3 {
    fn new(std: Std, id: &str, model_exchange: bool) -> Self {
        let v = variant(id);
        let sink = Box::<Sink>::default();
        let env: *mut c_void = (&*sink as *const Sink).cast_mut().cast();
        let c = match std {
            Std::Fmi2 => {
                let guid = CString::new((VARIANTS[v].guid)()).unwrap();
                let callbacks = Callbacks {
                    logger: Some(record_logger),
                    allocate_memory: None,
                    free_memory: None,
                    step_finished: None,
                    component_environment: env,
                };
                let kind = if model_exchange { 0 } else { 1 };
                unsafe {
                    fmi2Instantiate(c"m".as_ptr(), kind, guid.as_ptr(), null(), &callbacks, 0, 1)
                }
            }
            Std::Fmi3 => {
                let token = CString::new((VARIANTS[v].instantiation_token)()).unwrap();
                unsafe {
                    if model_exchange {
                        fmi3InstantiateModelExchange(
                            c"m".as_ptr(),
                            token.as_ptr(),
                            null(),
                            0,
                            1,
                            env,
                            Some(log3),
                        )
                    } else {
                        fmi3InstantiateCoSimulation(
                            c"m".as_ptr(),
                            token.as_ptr(),
                            null(),
                            0,
                            1,
                            0,
                            0,
                            null(),
                            0,
                            env,
                            Some(log3),
                            None,
                        )
                    }
                }
            }
        };
        assert!(!c.is_null(), "{id} {std:?}: {:?}", sink.since(0));
        Self {
            std,
            c,
            sink,
            table: tables().swap_remove(v),
            states: (VARIANTS[v].continuous_state_count)(),
        }
    }

    fn vr(&self, name: &str) -> u32 {
        vr_of(&self.table, name)
    }

    fn set(&self, name: &str, x: f64) -> i32 {
        let vr = self.vr(name);
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetReal(self.c, &vr, 1, &x),
                Std::Fmi3 => fmi3SetFloat64(self.c, &vr, 1, &x, 1),
            }
        }
    }

    fn set_int(&self, name: &str, x: i32) -> i32 {
        let vr = self.vr(name);
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetInteger(self.c, &vr, 1, &x),
                Std::Fmi3 => fmi3SetInt32(self.c, &vr, 1, &x, 1),
            }
        }
    }

    fn set_bool(&self, name: &str, x: bool) -> i32 {
        let vr = self.vr(name);
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetBoolean(self.c, &vr, 1, &(x as i32)),
                Std::Fmi3 => fmi3SetBoolean(self.c, &vr, 1, &u8::from(x), 1),
            }
        }
    }

    fn get(&self, name: &str) -> f64 {
        let vr = self.vr(name);
        let mut x = f64::NAN;
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2GetReal(self.c, &vr, 1, &mut x),
                Std::Fmi3 => fmi3GetFloat64(self.c, &vr, 1, &mut x, 1),
            }
        };
        assert_eq!(s, OK, "get {name}: {:?}", self.sink.since(0));
        x
    }

    /// Through Initialization Mode (stop time `stop`), the parameters and inputs `start` set
    /// there.
    fn initialize(&self, stop: Option<f64>, start: &dyn Fn(&Self)) {
        unsafe {
            match self.std {
                Std::Fmi2 => {
                    let (d, t) = (stop.is_some() as i32, stop.unwrap_or(0.0));
                    assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, d, t), OK);
                    assert_eq!(fmi2EnterInitializationMode(self.c), OK);
                }
                Std::Fmi3 => {
                    let (d, t) = (stop.is_some() as u8, stop.unwrap_or(0.0));
                    assert_eq!(fmi3EnterInitializationMode(self.c, 0, 0.0, 0.0, d, t), OK);
                }
            }
        }
        start(self);
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2ExitInitializationMode(self.c),
                Std::Fmi3 => fmi3ExitInitializationMode(self.c),
            }
        };
        assert_eq!(s, OK, "{:?}", self.sink.since(0));
    }

    fn enter_event_mode(&self) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2EnterEventMode(self.c),
                Std::Fmi3 => fmi3EnterEventMode(self.c),
            }
        }
    }

    fn update(&self) -> (i32, Event) {
        unsafe {
            match self.std {
                Std::Fmi2 => {
                    let mut i = EventInfo2::default();
                    let s = fmi2NewDiscreteStates(self.c, &mut i);
                    let e = Event {
                        needed: i.new_discrete_states_needed != 0,
                        terminate: i.terminate_simulation != 0,
                        nominals_changed: i.nominals_changed != 0,
                        values_changed: i.values_changed != 0,
                        next: (i.next_event_time_defined != 0).then_some(i.next_event_time),
                    };
                    (s, e)
                }
                Std::Fmi3 => {
                    let (mut a, mut b, mut c, mut d, mut e, mut t) = (1, 1, 1, 1, 0, f64::NAN);
                    let s = fmi3UpdateDiscreteStates(
                        self.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t,
                    );
                    let e = Event {
                        needed: a != 0,
                        terminate: b != 0,
                        nominals_changed: c != 0,
                        values_changed: d != 0,
                        next: (e != 0).then_some(t),
                    };
                    (s, e)
                }
            }
        }
    }

    /// The event iteration as the standard has it: update until no new discrete states are
    /// needed (an update that changed an output asks for one more, which on the same inputs
    /// changes nothing), then the flags of a time event.
    fn event_iteration(&self) -> Event {
        let (s, mut e) = self.update();
        assert_eq!(s, OK, "{:?}", self.sink.since(0));
        if e.needed {
            let (s, again) = self.update();
            assert_eq!(s, OK, "{:?}", self.sink.since(0));
            assert!(
                !again.needed,
                "a repeat on the same inputs changed an output"
            );
            assert_eq!(again.next, e.next);
            e = again;
        }
        assert!(
            !e.terminate && !e.nominals_changed && !e.values_changed,
            "{e:?}"
        );
        e
    }

    fn enter_continuous_time_mode(&self) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2EnterContinuousTimeMode(self.c),
                Std::Fmi3 => fmi3EnterContinuousTimeMode(self.c),
            }
        }
    }

    fn set_time(&self, t: f64) {
        assert_eq!(self.try_set_time(t), OK, "{:?}", self.sink.since(0));
    }

    fn try_set_time(&self, t: f64) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetTime(self.c, t),
                Std::Fmi3 => fmi3SetTime(self.c, t),
            }
        }
    }

    /// fmi2CompletedIntegratorStep: (status, enterEventMode, terminateSimulation).
    fn completed(&self) -> (i32, bool, bool) {
        unsafe {
            match self.std {
                Std::Fmi2 => {
                    let (mut e, mut t) = (7, 7);
                    let s = fmi2CompletedIntegratorStep(self.c, 1, &mut e, &mut t);
                    (s, e != 0, t != 0)
                }
                Std::Fmi3 => {
                    let (mut e, mut t) = (1, 1);
                    let s = fmi3CompletedIntegratorStep(self.c, 1, &mut e, &mut t);
                    (s, e != 0, t != 0)
                }
            }
        }
    }

    fn states(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.states];
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2GetContinuousStates(self.c, x.as_mut_ptr(), x.len()),
                Std::Fmi3 => fmi3GetContinuousStates(self.c, x.as_mut_ptr(), x.len()),
            }
        };
        assert_eq!(s, OK);
        x
    }

    fn set_states(&self, x: &[f64]) {
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetContinuousStates(self.c, x.as_ptr(), x.len()),
                Std::Fmi3 => fmi3SetContinuousStates(self.c, x.as_ptr(), x.len()),
            }
        };
        assert_eq!(s, OK, "{:?}", self.sink.since(0));
    }

    fn derivatives(&self) -> Vec<f64> {
        let mut dx = vec![0.0; self.states];
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2GetDerivatives(self.c, dx.as_mut_ptr(), dx.len()),
                Std::Fmi3 => fmi3GetContinuousStateDerivatives(self.c, dx.as_mut_ptr(), dx.len()),
            }
        };
        assert_eq!(s, OK);
        dx
    }

    fn get_state(&self) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        let status = unsafe {
            match self.std {
                Std::Fmi2 => fmi2GetFMUstate(self.c, &mut s),
                Std::Fmi3 => fmi3GetFMUState(self.c, &mut s),
            }
        };
        assert_eq!(status, OK);
        s
    }

    fn set_state(&self, s: *mut c_void) {
        let status = unsafe {
            match self.std {
                Std::Fmi2 => fmi2SetFMUstate(self.c, s),
                Std::Fmi3 => fmi3SetFMUState(self.c, s),
            }
        };
        assert_eq!(status, OK, "{:?}", self.sink.since(0));
    }

    fn free_state(&self, mut s: *mut c_void) {
        let status = unsafe {
            match self.std {
                Std::Fmi2 => fmi2FreeFMUstate(self.c, &mut s),
                Std::Fmi3 => fmi3FreeFMUState(self.c, &mut s),
            }
        };
        assert_eq!(status, OK);
    }

    fn serialize(&self, s: *mut c_void) -> Vec<u8> {
        let mut n = 0;
        unsafe {
            match self.std {
                Std::Fmi2 => {
                    assert_eq!(fmi2SerializedFMUstateSize(self.c, s, &mut n), OK);
                    let mut b = vec![0u8; n];
                    assert_eq!(
                        fmi2SerializeFMUstate(self.c, s, b.as_mut_ptr().cast(), n),
                        OK
                    );
                    b
                }
                Std::Fmi3 => {
                    assert_eq!(fmi3SerializedFMUStateSize(self.c, s, &mut n), OK);
                    let mut b = vec![0u8; n];
                    assert_eq!(fmi3SerializeFMUState(self.c, s, b.as_mut_ptr(), n), OK);
                    b
                }
            }
        }
    }

    fn deserialize(&self, b: &[u8]) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        let status = unsafe {
            match self.std {
                Std::Fmi2 => fmi2DeSerializeFMUstate(self.c, b.as_ptr().cast(), b.len(), &mut s),
                Std::Fmi3 => fmi3DeserializeFMUState(self.c, b.as_ptr(), b.len(), &mut s),
            }
        };
        assert_eq!(status, OK, "{:?}", self.sink.since(0));
        s
    }

    fn do_step(&self, t: f64, h: f64) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2DoStep(self.c, t, h, 1),
                Std::Fmi3 => {
                    let (mut a, mut b, mut c, mut last) = (0, 0, 0, 0.0);
                    fmi3DoStep(self.c, t, h, 1, &mut a, &mut b, &mut c, &mut last)
                }
            }
        }
    }

    fn reset(&self) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2Reset(self.c),
                Std::Fmi3 => fmi3Reset(self.c),
            }
        }
    }

    fn terminate(&self) -> i32 {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2Terminate(self.c),
                Std::Fmi3 => fmi3Terminate(self.c),
            }
        }
    }

    /// The last error logged since message `mark`.
    fn last_error(&self, mark: usize) -> String {
        let errors: Vec<Record> = self
            .sink
            .since(mark)
            .into_iter()
            .filter(|r| r.status == ERROR)
            .collect();
        errors.last().map(|r| r.message.clone()).unwrap_or_default()
    }
}

impl Drop for Inst2or3 {
    fn drop(&mut self) {
        unsafe {
            match self.std {
                Std::Fmi2 => fmi2FreeInstance(self.c),
                Std::Fmi3 => fmi3FreeInstance(self.c),
            }
        }
    }
}

const T: f64 = 0.005;
const STANDARDS: [Std; 2] = [Std::Fmi2, Std::Fmi3];
const VOLTAGES: [&str; 6] = ["u_az", "u_el", "u_ff_az", "u_ff_el", "u_fb_az", "u_fb_el"];

fn voltages(i: &Inst2or3) -> Vec<f64> {
    VOLTAGES.iter().map(|n| i.get(n)).collect()
}

/// The controller's sensor inputs at time `t`: gyros, encoders and a vibrating a_B.
fn sensors(i: &Inst2or3, t: f64) {
    let w = 2.0 * std::f64::consts::PI * 7.0 * t;
    for (n, x) in [
        ("omega_az", 0.01 * w.sin()),
        ("omega_el", 0.2 + 0.02 * (1.3 * w).cos()),
        ("psi", 0.3 + 0.01 * t),
        ("theta", 0.1 + 0.2 * t),
        ("a_B_x", 0.5 * w.cos()),
        ("a_B_z", 9.81 + 4.0 * w.sin()),
    ] {
        assert_eq!(i.set(n, x), OK, "{n}");
    }
}

/// The controller's settings of these runs: feedforward mode `mode`, a PI with some gain, the
/// azimuth feedforward coefficients given, noisy and quantized sensors.
fn controller_setup(mode: i32, delay: bool) -> impl Fn(&Inst2or3) {
    move |i: &Inst2or3| {
        assert_eq!(i.set_int("ff_mode", mode), OK);
        assert_eq!(i.set_bool("computation_delay", delay), OK);
        for (n, x) in [
            ("omega_el_ref", 0.2),
            ("ff_az_P_xc", 0.4),
            ("gyro_noise_psd", 1e-9),
            ("acc_noise_psd", 1e-6),
            ("gyro_bias_el", 1e-3),
            ("encoder_bits", 12.0),
        ] {
            assert_eq!(i.set(n, x), OK, "{n}");
        }
        sensors(i, 0.0);
    }
}

/// The controller under Model Exchange, driven event by event, and under Co-Simulation at
/// h = T_sample: the same voltages after each sample t_k (the same inputs read at t_k, noise
/// and quantization included), bit for bit; every ff_mode, with and without the computation
/// delay, a tunable gain changed between two events as between two steps; the event flags; an
/// arrival within the tolerance of t_k; a communication point on t_k; and no sample runs twice.
#[test]
fn controller_under_model_exchange_gives_the_co_simulation_voltages_at_each_sample() {
    for std in STANDARDS {
        for mode in 0..4 {
            for delay in [false, true] {
                let setup = controller_setup(mode, delay);
                let me = Inst2or3::new(std, "GimbalController", true);
                let cs = Inst2or3::new(std, "GimbalController", false);
                me.initialize(None, &setup);
                cs.initialize(None, &setup);
                assert_eq!(voltages(&me), voltages(&cs), "the same preview of t_0");
                // Continuous-Time Mode before the sample at t_0 has executed is refused.
                let mark = me.sink.len();
                assert_eq!(me.enter_continuous_time_mode(), ERROR);
                assert!(
                    me.last_error(mark).contains("is due"),
                    "{}",
                    me.last_error(mark)
                );
                let mut next = Some(0.0);
                for k in 0..40u32 {
                    let tk = k as f64 * T;
                    assert_eq!(next, Some(tk), "nextEventTime = t_0 + k T from the counter");
                    if k > 0 {
                        // The communication points t_k - T/2 and t_k: no event at the first.
                        me.set_time(tk - T / 2.0);
                        assert_eq!(me.completed(), (OK, false, false));
                        // The importer arrives 1e-12 s early or late at some samples: still
                        // t_k, and the next event stays t_0 + (k + 1) T.
                        let arrival = match k % 3 {
                            0 => tk - 1e-12,
                            1 => tk + 1e-12,
                            _ => tk,
                        };
                        me.set_time(arrival);
                        let before = voltages(&me);
                        assert_eq!(
                            me.completed(),
                            (OK, false, false),
                            "t_k is due: a time event, entered by the importer, not a step event"
                        );
                        assert_eq!(
                            voltages(&me),
                            before,
                            "discrete: nothing moves before the event"
                        );
                        assert_eq!(me.enter_event_mode(), OK);
                    }
                    sensors(&me, tk);
                    sensors(&cs, tk);
                    if k == 20 {
                        // A tunable gain between two events / two steps.
                        assert_eq!(me.set("el_K_p", 50.0), OK);
                        assert_eq!(cs.set("el_K_p", 50.0), OK);
                    }
                    next = me.event_iteration().next;
                    assert_eq!(cs.do_step(tk, T), OK);
                    let u = voltages(&me);
                    assert_eq!(
                        u,
                        voltages(&cs),
                        "{std:?} ff_mode {mode} delay {delay}: sample {k}"
                    );
                    // A second update at t_k executes nothing.
                    assert_eq!(me.event_iteration().next, next);
                    assert_eq!(voltages(&me), u, "the sample at t_k ran twice");
                    assert_eq!(me.enter_continuous_time_mode(), OK);
                }
                assert_eq!(me.terminate(), OK);
            }
        }
    }
}

/// The closed loop's sample settings: the paper's operating point with the elevation turning,
/// feedforward on, the sensors' low-passes on (their states are continuous states too).
fn closed_loop_setup(i: &Inst2or3) {
    assert_eq!(i.set_int("ff_mode", 1), OK);
    for (n, x) in [
        ("omega_el_ref", 0.2),
        ("omega_el_0", 0.2),
        ("el_K_p", 130.0),
        ("el_K_i", 1600.0),
        ("gyro_bandwidth", 300.0),
        ("acc_bandwidth", 400.0),
        ("gyro_noise_psd", 1e-10),
        ("a_B_z", 12.0),
    ] {
        assert_eq!(i.set(n, x), OK, "{n}");
    }
}

/// Classical Runge-Kutta from `t0` to `t1` in `n` steps, through the FMU's states and
/// derivatives (Continuous-Time Mode).
fn rk4(i: &Inst2or3, t0: f64, t1: f64, n: u32) {
    integrate(i, t0, t1, n, Clock::Stages);
}

/// The FMU's time while [`integrate`] evaluates the derivatives.
#[derive(Clone, Copy)]
enum Clock {
    /// Set to each stage's time, and to `t1` at the end.
    Stages,
    /// Left at the step's start, as OMSimulator 3.0's right-hand side leaves it (its
    /// updateInputs sets the system's time, the start of the step, in every evaluation).
    Frozen,
}

/// RK4 from `t0` to `t1` in `n` steps; the final states set, the time as `clock` leaves it.
fn integrate(i: &Inst2or3, t0: f64, t1: f64, n: u32, clock: Clock) {
    let h = (t1 - t0) / n as f64;
    let mut x = i.states();
    let f = |t: f64, x: &[f64]| {
        i.set_time(match clock {
            Clock::Stages => t,
            Clock::Frozen => t0,
        });
        i.set_states(x);
        i.derivatives()
    };
    let axpy = |x: &[f64], a: f64, d: &[f64]| -> Vec<f64> {
        x.iter().zip(d).map(|(x, d)| x + a * d).collect()
    };
    for s in 0..n {
        let t = t0 + s as f64 * h;
        let k1 = f(t, &x);
        let k2 = f(t + h / 2.0, &axpy(&x, h / 2.0, &k1));
        let k3 = f(t + h / 2.0, &axpy(&x, h / 2.0, &k2));
        let k4 = f(t + h, &axpy(&x, h, &k3));
        for j in 0..x.len() {
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    if let Clock::Stages = clock {
        i.set_time(if n == 0 { t0 } else { t1 });
    }
    i.set_states(&x);
}

/// RK4 steps per sample interval: the LuGre bristles are stiff, the step inside RK4's
/// stability region.
const SUBSTEPS: u32 = 200;

/// One sample interval of the Model Exchange master: integrate to t_k (the nextEventTime),
/// enter Event Mode there, update.
fn interval(me: &Inst2or3, t: f64, tk: f64) -> Option<f64> {
    rk4(me, t, tk, SUBSTEPS);
    assert_eq!(me.completed(), (OK, false, false), "no step event at t_k");
    assert_eq!(me.enter_event_mode(), OK);
    let next = me.event_iteration().next;
    assert_eq!(me.enter_continuous_time_mode(), OK);
    next
}

/// What a run of the closed loop's master records after each event: states and voltages.
type Record2 = (Vec<f64>, Vec<f64>);

/// The closed loop's Model Exchange master over `samples` sample intervals from an instance
/// just initialized. With `overshoot`, it integrates past t_3 first, is refused, rolls back
/// with the FMU state it took and retries; at t_4 it always stops half-way and takes an FMU
/// state there, which `check_state` (if given) serializes into a new instance and continues.
fn drive(me: &Inst2or3, samples: u32, overshoot: bool, check_state: bool) -> Vec<Record2> {
    assert_eq!(
        me.event_iteration().next,
        Some(T),
        "t_0 ran at initialization"
    );
    assert_eq!(me.enter_continuous_time_mode(), OK);
    let (mut t, mut next) = (0.0, Some(T));
    let mut run = vec![(me.states(), voltages(me))];
    for k in 1..=samples {
        let tk = next.expect("a next sample");
        assert_eq!(
            tk,
            k as f64 * T,
            "nextEventTime = t_0 + k T from the counter"
        );
        if overshoot && k == 3 {
            let before = me.get_state();
            rk4(me, t, tk + 0.3 * T, SUBSTEPS);
            let mark = me.sink.len();
            assert_eq!(me.completed().0, ERROR);
            assert!(
                me.last_error(mark).contains("was passed"),
                "{}",
                me.last_error(mark)
            );
            assert_eq!(me.enter_event_mode(), ERROR, "no late event either");
            me.set_state(before);
            me.free_state(before);
        }
        let mut from = t;
        if k == 4 {
            from = t + T / 2.0;
            rk4(me, t, from, SUBSTEPS / 2);
            let s = me.get_state();
            if check_state {
                let bytes = me.serialize(s);
                let other = Inst2or3::new(me.std, "GimbalClosedLoop", true);
                let restored = other.deserialize(&bytes);
                other.set_state(restored);
                other.free_state(restored);
                let n = interval(&other, from, tk);
                me.set_state(s);
                assert_eq!(interval(me, from, tk), n);
                assert_eq!(
                    (me.states(), voltages(me)),
                    (other.states(), voltages(&other))
                );
                me.set_state(s);
            }
            me.free_state(s);
        }
        next = interval(me, from, tk);
        t = tk;
        run.push((me.states(), voltages(me)));
    }
    run
}

/// The closed loop under Model Exchange (our RK4 master) follows its Co-Simulation run: the
/// voltages of each sample and the rates agree to the integrators' accuracy. An importer that
/// overshoots t_k is refused (completedIntegratorStep and Event Mode), rolls back with the FMU
/// state it took before the step and retries to t_k: the run is then bit-identical to one that
/// never overshot. An FMU state taken between two events, serialized and restored into a new
/// instance continues identically; fmi2Reset starts over identically. Both standards.
#[test]
fn closed_loop_events_rollback_and_state_follow_the_co_simulation_run() {
    let samples: u32 = if cfg!(debug_assertions) { 6 } else { 30 };
    let stop = samples as f64 * T;
    for std in STANDARDS {
        let me = Inst2or3::new(std, "GimbalClosedLoop", true);
        me.initialize(Some(stop), &closed_loop_setup);
        assert_eq!(
            me.states, 14,
            "the plant's 8 states, E_bus and the 5 low-passes"
        );
        let run = drive(&me, samples, true, true);
        // The Co-Simulation run: after doStep(t_k-1, T) it shows the sample held over the
        // step (u_k-1) and the state at t_k.
        let cs = Inst2or3::new(std, "GimbalClosedLoop", false);
        cs.initialize(Some(stop), &closed_loop_setup);
        let (mut du, mut dx) = (0.0f64, 0.0f64);
        for k in 1..=samples as usize {
            assert_eq!(cs.do_step((k - 1) as f64 * T, T), OK);
            let (x, u) = (&run[k].0, &run[k - 1].1);
            for (a, b) in u.iter().zip(voltages(&cs)) {
                du = du.max((a - b).abs());
                assert!(
                    (a - b).abs() < 2e-5,
                    "{std:?} sample {}: ME {u:?} CS {:?}",
                    k - 1,
                    voltages(&cs)
                );
            }
            for (n, j) in [
                ("psi", 0),
                ("omega_az", 1),
                ("i_az", 2),
                ("theta", 4),
                ("omega_el", 5),
                ("i_el", 6),
            ] {
                let y = cs.get(n);
                dx = dx.max((x[j] - y).abs());
                assert!(
                    (x[j] - y).abs() < 1e-6,
                    "{std:?} t = {}: {n} ME {} CS {y}",
                    k as f64 * T,
                    x[j]
                );
            }
        }
        eprintln!("{std:?}: ME (RK4) vs CS over {samples} samples: voltages within {du:.1e} V, states within {dx:.1e}");
        // fmi2Reset / fmi3Reset, then a master that never overshoots: the same run, bit for bit.
        assert_eq!(me.terminate(), OK);
        assert_eq!(me.reset(), OK);
        me.initialize(Some(stop), &closed_loop_setup);
        assert_eq!(drive(&me, samples, false, false), run, "{std:?}");
    }
}

/// Far from t_0 = 0 the time axis cannot resolve a short sample period: at t_0 = 1e17 s (one
/// ulp is 16 s) millions of samples at T_sample = 1 us fall on each representable instant. The
/// discrete update executes at most as many as one doStep may, then refuses with what to do,
/// instead of looping; the instance is then in state Error.
#[test]
fn samples_the_time_axis_cannot_resolve_are_refused_not_looped_on() {
    let me = Inst2or3::new(Std::Fmi2, "GimbalController", true);
    unsafe {
        assert_eq!(fmi2SetupExperiment(me.c, 0, 0.0, 1e17, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(me.c), OK);
        assert_eq!(me.set("T_sample", 1e-6), OK);
        assert_eq!(fmi2ExitInitializationMode(me.c), OK);
    }
    let mark = me.sink.len();
    assert_eq!(me.update().0, ERROR);
    let message = me.last_error(mark);
    assert!(
        message.contains("cannot resolve T_sample") && message.contains("state Error"),
        "{message}"
    );
    assert_eq!(me.enter_continuous_time_mode(), ERROR);
}

/// providesEvaluateDiscreteStates="false": fmi3EvaluateDiscreteStates is ignored (fmi3OK, the
/// outputs untouched, no sample executed) in Event Mode and Continuous-Time Mode of Model
/// Exchange and in Step Mode of Co-Simulation, and refused with the states it is allowed in
/// elsewhere (before initialization, after fmi3Terminate).
#[test]
fn evaluate_discrete_states_is_ignored_where_legal_and_refused_elsewhere() {
    for id in ["GimbalController", "GimbalClosedLoop"] {
        for model_exchange in [true, false] {
            let i = Inst2or3::new(Std::Fmi3, id, model_exchange);
            let evaluate = || unsafe { fmi3EvaluateDiscreteStates(i.c) };
            let mark = i.sink.len();
            assert_eq!(evaluate(), ERROR, "{id}: in Instantiated");
            let message = i.last_error(mark);
            assert!(
                message
                    .starts_with("fmi3EvaluateDiscreteStates: not allowed in state Instantiated"),
                "{message}"
            );
            if id == "GimbalController" {
                i.initialize(None, &|i: &Inst2or3| sensors(i, 0.0));
            } else {
                i.initialize(None, &closed_loop_setup);
            }
            if model_exchange {
                // Event Mode after initialization: the sample at t_0 is due, not executed.
                let preview = voltages(&i);
                assert_eq!(evaluate(), OK);
                assert_eq!(voltages(&i), preview);
                assert_eq!(i.update().0, OK);
                assert_eq!(i.enter_continuous_time_mode(), OK);
                let u0 = voltages(&i);
                assert_eq!(evaluate(), OK, "{id}: in Continuous-Time Mode");
                assert_eq!(voltages(&i), u0);
                assert_eq!(i.update().0, ERROR, "still Continuous-Time Mode");
            } else {
                let u = voltages(&i);
                assert_eq!(evaluate(), OK, "{id}: in Step Mode");
                assert_eq!(voltages(&i), u);
                assert_eq!(i.do_step(0.0, T), OK);
            }
            assert_eq!(i.terminate(), OK);
            let mark = i.sink.len();
            assert_eq!(evaluate(), ERROR, "{id}: in Terminated");
            assert!(i.last_error(mark).contains("state Terminated"));
        }
    }
}

impl Inst2or3 {
    /// fmi2GetDirectionalDerivative / fmi3GetDirectionalDerivative: J seed.
    fn directional(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> Vec<f64> {
        let mut out = vec![f64::NAN; unknowns.len()];
        let (u, k) = (unknowns.len(), knowns.len());
        let s = unsafe {
            match self.std {
                Std::Fmi2 => fmi2GetDirectionalDerivative(
                    self.c,
                    unknowns.as_ptr(),
                    u,
                    knowns.as_ptr(),
                    k,
                    seed.as_ptr(),
                    out.as_mut_ptr(),
                ),
                Std::Fmi3 => fmi3GetDirectionalDerivative(
                    self.c,
                    unknowns.as_ptr(),
                    u,
                    knowns.as_ptr(),
                    k,
                    seed.as_ptr(),
                    k,
                    out.as_mut_ptr(),
                    u,
                ),
            }
        };
        assert_eq!(s, OK, "{:?}", self.sink.since(0));
        out
    }

    /// fmi3GetAdjointDerivative: J^T seed.
    fn adjoint(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> Vec<f64> {
        let mut out = vec![f64::NAN; knowns.len()];
        let (u, k) = (unknowns.len(), knowns.len());
        let s = unsafe {
            fmi3GetAdjointDerivative(
                self.c,
                unknowns.as_ptr(),
                u,
                knowns.as_ptr(),
                k,
                seed.as_ptr(),
                u,
                out.as_mut_ptr(),
                k,
            )
        };
        assert_eq!(s, OK, "{:?}", self.sink.since(0));
        out
    }
}

/// The ModelExchange element of a model description.
fn model_exchange_element(xml: &str) -> Option<&str> {
    let at = xml.find("<ModelExchange")?;
    Some(&xml[at..at + xml[at..].find('>').unwrap()])
}

/// Every FMU declares directional derivatives for Model Exchange (FMI 2.0 and 3.0) and adjoint
/// ones (FMI 3.0), and answers them in Continuous-Time Mode for every output by every Real
/// input: each column matches the central difference of the outputs read through get (zero
/// for the sampled outputs, held between samples), a combined seed gives J seed and the
/// adjoint J^T seed; in Event Mode a sampled output's derivative is refused with what to do.
#[test]
fn every_fmu_declaring_directional_derivatives_answers_them() {
    let mut checked = 0;
    for entry in VARIANTS.iter() {
        let id = entry.model_identifier;
        let md2 = (entry.model_description)();
        let md3 = (entry.model_description_fmi3)();
        let (Some(me2), Some(me3)) = (model_exchange_element(&md2), model_exchange_element(&md3))
        else {
            panic!("{id}: every FMU offers Model Exchange");
        };
        assert!(
            me2.contains(r#"providesDirectionalDerivative="true""#),
            "{id}: {me2}"
        );
        assert!(
            me3.contains(r#"providesDirectionalDerivatives="true""#),
            "{id}: {me3}"
        );
        assert!(
            me3.contains(r#"providesAdjointDerivatives="true""#),
            "{id}: {me3}"
        );
        for std in STANDARDS {
            let i = Inst2or3::new(std, id, true);
            match id {
                "GimbalController" => i.initialize(None, &|i: &Inst2or3| sensors(i, 0.0)),
                "GimbalClosedLoop" => i.initialize(None, &closed_loop_setup),
                _ => i.initialize(None, &|_: &Inst2or3| {}),
            }
            let outputs: Vec<&Var> = i
                .table
                .iter()
                .filter(|v| v.causality == Causality::Output && v.ty == Ty::Real)
                .collect();
            let inputs: Vec<&Var> = i
                .table
                .iter()
                .filter(|v| v.causality == Causality::Input && v.ty == Ty::Real)
                .collect();
            let unknowns: Vec<u32> = outputs.iter().map(|v| v.vr).collect();
            let knowns: Vec<u32> = inputs.iter().map(|v| v.vr).collect();
            if let Some(sampled) = outputs
                .iter()
                .find(|v| v.variability == Variability::Discrete)
            {
                let mark = i.sink.len();
                let mut out = f64::NAN;
                let s = unsafe {
                    match std {
                        Std::Fmi2 => fmi2GetDirectionalDerivative(
                            i.c,
                            &sampled.vr,
                            1,
                            &knowns[0],
                            1,
                            &1.0,
                            &mut out,
                        ),
                        Std::Fmi3 => fmi3GetDirectionalDerivative(
                            i.c,
                            &sampled.vr,
                            1,
                            &knowns[0],
                            1,
                            &1.0,
                            1,
                            &mut out,
                            1,
                        ),
                    }
                };
                assert_eq!(s, ERROR, "{id}: Event Mode");
                assert!(i.last_error(mark).contains("Continuous-Time Mode"));
            }
            assert_eq!(i.update().0, OK);
            assert_eq!(i.enter_continuous_time_mode(), OK, "{:?}", i.sink.since(0));
            let y0: Vec<f64> = outputs.iter().map(|v| i.get(v.name)).collect();
            let mut columns = Vec::new();
            for (j, input) in inputs.iter().enumerate() {
                let col = i.directional(&unknowns, &[input.vr], &[1.0]);
                let x0 = i.get(input.name);
                let h = 1e-6 * x0.abs().max(1e-3);
                assert_eq!(i.set(input.name, x0 + h), OK);
                let up: Vec<f64> = outputs.iter().map(|v| i.get(v.name)).collect();
                assert_eq!(i.set(input.name, x0 - h), OK);
                let down: Vec<f64> = outputs.iter().map(|v| i.get(v.name)).collect();
                assert_eq!(i.set(input.name, x0), OK);
                for (r, out) in outputs.iter().enumerate() {
                    let fd = (up[r] - down[r]) / (2.0 * h);
                    let d = col[r];
                    assert!(
                        (fd - d).abs() <= 1e-5 * d.abs().max(fd.abs()) + 1e-7,
                        "{id} {std:?}: d {} / d {}: {d:e}, central difference {fd:e}",
                        out.name,
                        input.name
                    );
                    if out.variability == Variability::Discrete {
                        assert_eq!(d, 0.0, "{id}: {} is held", out.name);
                    }
                    checked += 1;
                }
                assert_eq!(
                    outputs.iter().map(|v| i.get(v.name)).collect::<Vec<_>>(),
                    y0
                );
                columns.push((j, col));
            }
            let seed_in: Vec<f64> = (0..knowns.len()).map(|j| 0.3 - 0.07 * j as f64).collect();
            let combined = i.directional(&unknowns, &knowns, &seed_in);
            let seed_out: Vec<f64> = (0..unknowns.len()).map(|r| 1.1 - 0.13 * r as f64).collect();
            for (r, &c) in combined.iter().enumerate() {
                let want: f64 = columns.iter().map(|(j, col)| col[r] * seed_in[*j]).sum();
                assert!(
                    (c - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{id}: J seed"
                );
            }
            if let Std::Fmi3 = std {
                let adjoint = i.adjoint(&unknowns, &knowns, &seed_out);
                for (j, col) in &columns {
                    let want: f64 = col.iter().zip(&seed_out).map(|(a, b)| a * b).sum();
                    let a = adjoint[*j];
                    assert!(
                        (a - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{id}: J^T seed"
                    );
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} pairs");
}

/// The event tolerance follows fmpy's relative one (math.isclose, rel_tol = 1e-9) far from
/// t_0: the controller started at t_0 = 1e3 s and at 1e8 s (where 1e-6 T = 5 ns is below the
/// float spacing, 15 ns) and an importer that arrives late at t_1 by 0.9e-9 |t_1| (1e3 s) or by
/// 3 ulps (1e8 s): t_1 is due, executes once and nextEventTime is t_2; a time past t_1 by
/// 1e-3 T plus a little is refused as passed.
#[test]
fn the_event_tolerance_is_relative_far_from_t0() {
    for std in STANDARDS {
        for (t0, late) in [(1e3, 0.9e-9 * (1e3 + T)), (1e8, 3.0 * f64::EPSILON * 1e8)] {
            let me = Inst2or3::new(std, "GimbalController", true);
            unsafe {
                match std {
                    Std::Fmi2 => {
                        assert_eq!(fmi2SetupExperiment(me.c, 0, 0.0, t0, 0, 0.0), OK);
                        assert_eq!(fmi2EnterInitializationMode(me.c), OK);
                    }
                    Std::Fmi3 => {
                        assert_eq!(fmi3EnterInitializationMode(me.c, 0, 0.0, t0, 0, 0.0), OK)
                    }
                }
            }
            sensors(&me, 0.0);
            unsafe {
                match std {
                    Std::Fmi2 => assert_eq!(fmi2ExitInitializationMode(me.c), OK),
                    Std::Fmi3 => assert_eq!(fmi3ExitInitializationMode(me.c), OK),
                }
            }
            let t1 = me.event_iteration().next.expect("t_1");
            assert_eq!(t1, t0 + T);
            assert_eq!(me.enter_continuous_time_mode(), OK);
            let state = me.get_state();
            me.set_time(t1 + late);
            assert_eq!(me.completed(), (OK, false, false), "{std:?} t_0 = {t0}");
            assert_eq!(me.enter_event_mode(), OK);
            assert_eq!(me.event_iteration().next, Some(t0 + 2.0 * T));
            // Past t_1 by more than the tolerance: passed.
            me.set_state(state);
            me.free_state(state);
            me.set_time(t1 + 1.1e-3 * T);
            let mark = me.sink.len();
            assert_eq!(me.completed().0, ERROR, "{std:?} t_0 = {t0}");
            assert!(me.last_error(mark).contains("was passed"));
        }
    }
}

/// fmi2SetTime / fmi3SetTime never go before the last Event Mode entry (initialization
/// included) or the second-to-last accepted integrator step (FMI 3.0 section 3.2.1): refused
/// with what to do. Between those and now the importer may go back (a rejected solver step);
/// an FMU state restores its own limits.
#[test]
fn set_time_refuses_to_go_before_the_last_event_or_the_second_to_last_step() {
    for std in STANDARDS {
        let me = Inst2or3::new(std, "GimbalController", true);
        me.initialize(None, &|i: &Inst2or3| sensors(i, 0.0));
        me.event_iteration();
        assert_eq!(me.enter_continuous_time_mode(), OK);
        let refused = |t: f64, why: &str| {
            let mark = me.sink.len();
            assert_eq!(me.try_set_time(t), ERROR, "{std:?} t = {t}");
            let message = me.last_error(mark);
            assert!(
                message.contains(why) && message.contains("restore it"),
                "{message}"
            );
        };
        refused(-1e-3, "the last Event Mode at t = 0 s");
        me.set_time(2e-3);
        assert_eq!(me.completed(), (OK, false, false));
        me.set_time(1e-3);
        me.set_time(3e-3);
        assert_eq!(me.completed(), (OK, false, false));
        me.set_time(2.5e-3);
        refused(1.9e-3, "second-to-last accepted integrator step");
        let state = me.get_state();
        assert_eq!(me.enter_event_mode(), OK);
        refused(2.4e-3, "the last Event Mode at t = 0.0025 s");
        me.set_state(state);
        me.free_state(state);
        me.set_time(2.2e-3);
        assert_eq!(
            me.enter_continuous_time_mode(),
            ERROR,
            "the state restored is in Continuous-Time Mode"
        );
    }
}

/// The event iteration is a fixed point: inputs changed in Event Mode after an update give,
/// at the next update, the sample of the new inputs (computed from the state before the
/// sample: integrator, estimates and noise generator as if it ran once), equal to a run where
/// they were set before the event; the flags ask for another update after one that changed an
/// output and not after one that changed nothing. The controller at t_0 (the update that
/// follows initialization) and t_1; the closed loop at t_0 (its carrier input a_B).
#[test]
fn the_event_iteration_recomputes_the_sample_on_inputs_changed_in_event_mode() {
    let changed = |i: &Inst2or3| sensors(i, 0.37);
    for std in STANDARDS {
        let setup = controller_setup(2, false);
        let (a, b) = (
            Inst2or3::new(std, "GimbalController", true),
            Inst2or3::new(std, "GimbalController", true),
        );
        a.initialize(None, &setup);
        b.initialize(None, &setup);
        for (k, tk) in [(0, 0.0), (1, T)] {
            if k > 0 {
                for i in [&a, &b] {
                    i.set_time(tk);
                    assert_eq!(i.enter_event_mode(), OK);
                }
            }
            sensors(&a, tk);
            let before = voltages(&a);
            let (s, first) = a.update();
            assert_eq!(s, OK);
            let u_first = voltages(&a);
            // At t_0 the outputs showed its preview on these inputs already: unchanged.
            assert_eq!(first.needed, u_first != before, "{std:?} t_{k}");
            assert_eq!(first.needed, k > 0, "{std:?} t_{k}");
            changed(&a);
            let (s, second) = a.update();
            assert_eq!(s, OK);
            assert!(
                second.needed,
                "{std:?} t_{k}: the new inputs changed them again"
            );
            assert_ne!(voltages(&a), u_first);
            assert_eq!(second.next, first.next, "the sample ran once");
            let (s, third) = a.update();
            assert_eq!(s, OK);
            assert!(!third.needed, "{std:?} t_{k}: converged");
            changed(&b);
            b.event_iteration();
            assert_eq!(
                voltages(&a),
                voltages(&b),
                "{std:?} t_{k}: u_k of the new inputs"
            );
            for i in [&a, &b] {
                assert_eq!(i.enter_continuous_time_mode(), OK);
            }
        }
        // The samples after it agree too: one integrator step and one noise draw per sample.
        for k in 2..6 {
            let tk = k as f64 * T;
            for i in [&a, &b] {
                i.set_time(tk);
                assert_eq!(i.enter_event_mode(), OK);
                sensors(i, tk);
                i.event_iteration();
                assert_eq!(i.enter_continuous_time_mode(), OK);
            }
            assert_eq!(voltages(&a), voltages(&b), "{std:?} t_{k}");
        }
        // The closed loop at t_1: a_B (read directly: no accelerometer low-pass) changed after
        // the first update (its t_0 runs in fmi2ExitInitializationMode, on the inputs of
        // Initialization Mode).
        let (a, b) = (
            Inst2or3::new(std, "GimbalClosedLoop", true),
            Inst2or3::new(std, "GimbalClosedLoop", true),
        );
        let setup = |i: &Inst2or3| {
            closed_loop_setup(i);
            assert_eq!(i.set("acc_bandwidth", 0.0), OK);
        };
        for i in [&a, &b] {
            i.initialize(None, &setup);
            assert_eq!(i.event_iteration().next, Some(T));
            assert_eq!(i.enter_continuous_time_mode(), OK);
            rk4(i, 0.0, T, SUBSTEPS / 4);
            assert_eq!(i.completed(), (OK, false, false));
            assert_eq!(i.enter_event_mode(), OK);
        }
        let (s, first) = a.update();
        assert_eq!(
            (s, first.needed),
            (OK, true),
            "{std:?}: u_1 differs from u_0"
        );
        let u_first = voltages(&a);
        assert_eq!(a.set("a_B_z", 15.0), OK);
        let (s, e) = a.update();
        assert_eq!(
            (s, e.needed),
            (OK, true),
            "{std:?}: the feedforward of the new a_B"
        );
        assert_ne!(voltages(&a), u_first);
        assert!(!a.update().1.needed);
        assert_eq!(b.set("a_B_z", 15.0), OK);
        b.event_iteration();
        assert_eq!(voltages(&a), voltages(&b), "{std:?}: u_1 of the new a_B");
        assert_eq!(a.states(), b.states());
    }
}

/// An importer that ignores nextEventTime is told: the sampled FMUs declare that they need
/// fmi2CompletedIntegratorStep (which refuses a step past a sample), and fmi2Terminate /
/// fmi3Terminate past a sample never executed returns a warning that counts the samples
/// missed and says what to do. The plant, without events, needs neither.
#[test]
fn an_importer_that_ignores_next_event_time_is_warned_at_terminate() {
    for entry in VARIANTS.iter() {
        let sampled = entry.model_identifier != "GimbalPlant";
        let me2 = (entry.model_description)();
        let me3 = (entry.model_description_fmi3)();
        let not_needed = format!(r#"completedIntegratorStepNotNeeded="{}""#, !sampled);
        let needs = format!(r#"needsCompletedIntegratorStep="{sampled}""#);
        assert!(model_exchange_element(&me2).unwrap().contains(&not_needed));
        assert!(model_exchange_element(&me3).unwrap().contains(&needs));
    }
    for std in STANDARDS {
        let me = Inst2or3::new(std, "GimbalController", true);
        me.initialize(None, &|i: &Inst2or3| sensors(i, 0.0));
        me.event_iteration();
        assert_eq!(me.enter_continuous_time_mode(), OK);
        // Straight to 3.2 T, as if there were no events.
        me.set_time(3.2 * T);
        let mark = me.sink.len();
        assert_eq!(me.terminate(), WARNING, "{std:?}");
        let warnings: Vec<String> = me
            .sink
            .since(mark)
            .into_iter()
            .filter(|r| r.status == WARNING)
            .map(|r| r.message)
            .collect();
        let name = match std {
            Std::Fmi2 => "fmi2Terminate",
            Std::Fmi3 => "fmi3Terminate",
        };
        assert!(
            warnings.len() == 1
                && warnings[0].starts_with(&format!("{name}: 3 samples at t_k = 0.005 s .. 0.015 s were never executed: the importer ignored nextEventTime")),
            "{warnings:?}"
        );
        // A run that executed every sample terminates with fmi2OK.
        let ok = Inst2or3::new(std, "GimbalController", true);
        ok.initialize(None, &|i: &Inst2or3| sensors(i, 0.0));
        ok.event_iteration();
        assert_eq!(ok.enter_continuous_time_mode(), OK);
        ok.set_time(0.5 * T);
        assert_eq!(ok.terminate(), OK);
    }
}

/// The ModelStructure Outputs of an FMI 2.0 model description: output name -> the names of
/// its dependencies.
fn output_dependencies(xml: &str) -> Vec<(String, Vec<String>)> {
    let attr = |tag: &str, name: &str| -> Option<String> {
        let key = format!(" {name}=\"");
        let at = tag.find(&key)? + key.len();
        tag[at..].split('"').next().map(str::to_owned)
    };
    let names: Vec<String> = xml
        .split("<ScalarVariable")
        .skip(1)
        .map(|c| attr(&c[..c.find('>').unwrap()], "name").unwrap())
        .collect();
    let outputs = &xml[xml.find("<Outputs>").unwrap()..xml.find("</Outputs>").unwrap()];
    outputs
        .split("<Unknown")
        .skip(1)
        .map(|u| {
            let index: usize = attr(u, "index").unwrap().parse().unwrap();
            let deps = attr(u, "dependencies").expect("dependencies listed");
            let deps = deps
                .split_whitespace()
                .map(|d| names[d.parse::<usize>().unwrap() - 1].clone())
                .collect();
            (names[index - 1].clone(), deps)
        })
        .collect()
}

/// The sampled outputs' ModelStructure dependencies are what a sample reads in Event Mode (FMI
/// 2.0 defines them in Continuous-Time and Event Mode): every Real input that, changed in Event
/// Mode at t_k, changes a voltage or estimate at the repeated update is listed for it (the
/// controller adapting, every ff_mode; the closed loop with the accelerometer read directly),
/// and the closed loop's list its measured states too. The plant's outputs that the controller
/// reads list states only (no voltage input), so plant + controller have no algebraic loop.
#[test]
fn the_sampled_outputs_depend_on_what_the_sample_reads_in_event_mode() {
    let mut changes = 0;
    for (id, mode) in [
        ("GimbalController", 0),
        ("GimbalController", 1),
        ("GimbalController", 2),
        ("GimbalController", 3),
        ("GimbalClosedLoop", 1),
    ] {
        let v = variant(id);
        let deps = output_dependencies(&(VARIANTS[v].model_description)());
        let i = Inst2or3::new(Std::Fmi2, id, true);
        if id == "GimbalController" {
            let setup = controller_setup(mode, false);
            i.initialize(None, &|i: &Inst2or3| {
                setup(i);
                assert_eq!(i.set_bool("ff_adapt", true), OK);
            });
            i.event_iteration();
            for k in 1..=10 {
                assert_eq!(i.enter_continuous_time_mode(), OK);
                i.set_time(k as f64 * T);
                assert_eq!(i.enter_event_mode(), OK);
                sensors(&i, k as f64 * T);
                if k < 10 {
                    i.event_iteration();
                }
            }
        } else {
            i.initialize(None, &|i: &Inst2or3| {
                closed_loop_setup(i);
                assert_eq!(i.set("acc_bandwidth", 0.0), OK);
            });
            i.event_iteration();
            assert_eq!(i.enter_continuous_time_mode(), OK);
            rk4(&i, 0.0, T, SUBSTEPS / 4);
            assert_eq!(i.enter_event_mode(), OK);
            for (n, list) in &deps {
                if n.starts_with("u_") || n.ends_with("_hat") {
                    for x in ["x_psi", "x_omega_az", "x_theta", "x_omega_el", "x_gyro_el"] {
                        assert!(list.iter().any(|d| d == x), "{id}: {n} reads {x}");
                    }
                }
            }
        }
        i.event_iteration();
        let sampled: Vec<&Var> = i
            .table
            .iter()
            .filter(|v| {
                v.causality == Causality::Output
                    && v.variability == Variability::Discrete
                    && v.ty == Ty::Real
            })
            .collect();
        let inputs: Vec<&Var> = i
            .table
            .iter()
            .filter(|v| v.causality == Causality::Input && v.ty == Ty::Real)
            .collect();
        let u0: Vec<f64> = sampled.iter().map(|v| i.get(v.name)).collect();
        for input in &inputs {
            let x = i.get(input.name);
            assert_eq!(i.set(input.name, x + 1e-2 * x.abs().max(1.0)), OK);
            assert_eq!(i.update().0, OK);
            for (out, &before) in sampled.iter().zip(&u0) {
                if i.get(out.name) != before {
                    changes += 1;
                    let list = &deps.iter().find(|(n, _)| n == out.name).unwrap().1;
                    assert!(
                        list.iter().any(|d| d == input.name),
                        "{id} ff_mode {mode}: {} changes with {} in Event Mode, dependencies {list:?}",
                        out.name,
                        input.name
                    );
                }
            }
            assert_eq!(i.set(input.name, x), OK);
            assert_eq!(i.update().0, OK);
            let back: Vec<f64> = sampled.iter().map(|v| i.get(v.name)).collect();
            assert_eq!(
                back, u0,
                "{id}: the sample recomputed on the restored input"
            );
        }
    }
    assert!(changes > 30, "only {changes} changes seen");
    // The plant's outputs that the controller reads (its sensors): states only, never the
    // plant's voltage inputs. (The power outputs, u i, do list them; nothing reads them back.)
    let controller = Inst2or3::new(Std::Fmi2, "GimbalController", true);
    let read: Vec<&str> = controller
        .table
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| v.name)
        .collect();
    let plant = output_dependencies(&(VARIANTS[variant("GimbalPlant")].model_description)());
    let mut sensed = 0;
    for (n, list) in plant.iter().filter(|(n, _)| read.contains(&n.as_str())) {
        sensed += 1;
        assert!(
            !list.iter().any(|d| d == "u_az" || d == "u_el"),
            "{n}: {list:?}"
        );
    }
    assert!(
        sensed >= 4,
        "the controller reads only {sensed} plant outputs"
    );
}

/// OpenModelica's OMSimulator 3.0 as a Model Exchange master, call by call
/// (src/OMSimulatorLib/SystemSC.cpp, `SystemSC::doStep`; `ComponentFMUME::initialize` and
/// `doEventIteration`), for one FMU. Its habits: it steps to
/// `tnext = min(time + maximumStepSize, nextEventTime)`, so a rounding error can stop it just
/// short of t_k and send it on an almost empty second step; its right-hand side leaves the FMU
/// at the step's start; it calls fmi2CompletedIntegratorStep before fmi2SetTime; it enters
/// Event Mode when that call's enterEventMode is set or `time == nextEventTime`, and it never
/// clears the flag inside its event loop. What the master records after each event.
struct OmsRun {
    /// (t_k, voltages, states) after each event, t_0's (at initialization) first.
    events: Vec<(f64, Vec<f64>, Vec<f64>)>,
}

/// Runs `me` (initialized by `start` in Initialization Mode) to `stop` with OMSimulator 3.0's
/// loop at `maximum_step_size`; `inputs(t)` plays its updateInputs after each step. A flag that
/// asks for the same event again and again fails the run instead of hanging it.
fn omsimulator_3_0(
    me: &Inst2or3,
    stop: f64,
    maximum_step_size: f64,
    start: &dyn Fn(&Inst2or3),
    inputs: &dyn Fn(&Inst2or3, f64),
) -> OmsRun {
    // The closed loop's two (the end stops', constant while el_stops is off), the
    // controller's none.
    let n = if has(&me.table, "stop_gap_min") { 2 } else { 0 };
    let event_indicators = |me: &Inst2or3| {
        let mut z = [0.0; 2];
        let s = unsafe {
            match me.std {
                Std::Fmi2 => fmi2GetEventIndicators(me.c, z.as_mut_ptr(), n),
                Std::Fmi3 => fmi3GetEventIndicators(me.c, z.as_mut_ptr(), n),
            }
        };
        assert_eq!(s, OK, "numberOfEventIndicators = {n}");
        assert!(z[..n].iter().all(|&g| g == 1.0), "{z:?}");
    };
    // doEventIteration: update until newDiscreteStatesNeeded is false (at most its 100).
    let event_iteration = |me: &Inst2or3| -> Option<f64> {
        for _ in 0..100 {
            let (s, e) = me.update();
            assert_eq!(s, OK, "{:?}", me.sink.since(0));
            if !e.needed {
                return e.next;
            }
        }
        panic!("the event iteration did not converge in 100 updates");
    };
    me.initialize(Some(stop), start);
    // fmi2ExitInitializationMode leaves the FMU in Event Mode: t_0's event.
    let mut next = event_iteration(me);
    assert_eq!(me.enter_continuous_time_mode(), OK);
    let mut run = OmsRun {
        events: vec![(0.0, voltages(me), me.states())],
    };
    let (mut time, mut call_event_update) = (0.0_f64, false);
    while time < stop {
        let tlast = time;
        let mut tnext = time + maximum_step_size;
        me.set_time(time);
        event_indicators(me);
        let mut served_here = 0;
        // for (i = 0; ...) { if (callEventUpdate[i] || ... time == nextEventTime) {...; i = -1; continue;} }
        while call_event_update || next == Some(time) {
            served_here += 1;
            assert!(
                served_here == 1,
                "{:?}: the event at t = {time} s served again (OMSimulator 3.0 never clears callEventUpdate: it would loop here forever)",
                me.std
            );
            assert_eq!(me.enter_event_mode(), OK, "{:?}", me.sink.since(0));
            next = event_iteration(me);
            assert_eq!(
                me.enter_continuous_time_mode(),
                OK,
                "{:?}",
                me.sink.since(0)
            );
            let x = me.states();
            let _ = me.derivatives();
            event_indicators(me);
            run.events.push((time, voltages(me), x));
        }
        if let Some(te) = next {
            if tnext >= te {
                tnext = te;
            }
        }
        let mut hcur = tnext - tlast;
        if tnext > stop - hcur / 1e16 {
            tnext = stop;
            hcur = tnext - tlast;
        }
        if me.states > 0 {
            let n = (hcur / (T / SUBSTEPS as f64)).ceil().max(1.0) as u32;
            integrate(me, tlast, tnext, n, Clock::Frozen);
        }
        time = tnext;
        let (s, enter, terminate) = me.completed();
        assert_eq!(s, OK, "{:?}", me.sink.since(0));
        assert!(!terminate);
        call_event_update = enter;
        // updateInputs(simulationGraph): the time, then the wired inputs.
        me.set_time(time);
        inputs(me, time);
    }
    assert_eq!(
        me.terminate(),
        OK,
        "OMSimulator fails on any status but fmi2OK"
    );
    run
}

/// Under OMSimulator 3.0's loop (above) the sampled FMUs run to the end in both standards, at
/// step sizes that stop a rounding error short of t_k (5 ms from 0.03 s gives
/// 0.034999999999999996), its default 1 ms and one that divides no sample: each sample is served
/// once, at t_k = k T, and the voltages equal the Co-Simulation run's (the controller's bit for
/// bit; the closed loop's and its states to the RK4 integration's accuracy).
#[test]
fn omsimulator_3_0s_loop_runs_the_sampled_fmus_to_the_end() {
    let samples: u32 = if cfg!(debug_assertions) { 12 } else { 400 };
    let stop = samples as f64 * T;
    for std in STANDARDS {
        for h in [5e-3, 1e-3, 7e-4] {
            // The controller: sensor inputs wired from outside, updated after each step.
            let setup = controller_setup(1, false);
            let me = Inst2or3::new(std, "GimbalController", true);
            let run = omsimulator_3_0(&me, stop, h, &setup, &sensors);
            let cs = Inst2or3::new(std, "GimbalController", false);
            cs.initialize(Some(stop), &setup);
            assert_eq!(
                run.events.len(),
                samples as usize,
                "{std:?} h = {h}: every sample once"
            );
            for (k, (tk, u, _)) in run.events.iter().enumerate() {
                assert_eq!(*tk, k as f64 * T, "{std:?} h = {h}: the event at t_{k}");
                sensors(&cs, *tk);
                assert_eq!(cs.do_step(*tk, T), OK);
                assert_eq!(*u, voltages(&cs), "{std:?} h = {h}: sample {k}");
            }
            // The closed loop: nothing wired.
            let me = Inst2or3::new(std, "GimbalClosedLoop", true);
            let run = omsimulator_3_0(&me, stop, h, &closed_loop_setup, &|_, _| {});
            let cs = Inst2or3::new(std, "GimbalClosedLoop", false);
            cs.initialize(Some(stop), &closed_loop_setup);
            assert_eq!(
                run.events.len(),
                samples as usize,
                "{std:?} h = {h}: every sample once"
            );
            let mut du = 0.0f64;
            for (k, (tk, u, x)) in run.events.iter().enumerate() {
                assert_eq!(*tk, k as f64 * T, "{std:?} h = {h}: the event at t_{k}");
                for (n, j) in [("omega_az", 1), ("omega_el", 5), ("theta", 4)] {
                    let y = cs.get(n);
                    assert!(
                        (x[j] - y).abs() < 1e-6,
                        "{std:?} h = {h} t = {tk}: {n} ME {} CS {y}",
                        x[j]
                    );
                }
                assert_eq!(cs.do_step(*tk, T), OK);
                for (a, b) in u.iter().zip(voltages(&cs)) {
                    du = du.max((a - b).abs());
                }
            }
            assert!(du < 2e-5, "{std:?} h = {h}: voltages within {du:.1e} V");
        }
    }
}
