//! A seeded random-sequence fuzzer over the exported C APIs, FMI 2.0 and FMI 3.0 (runs on stable,
//! no dependency). One generator, driver and set of checks, parametrized by [`Api`]: the FMU
//! state functions, blobs, steps' arguments, value references and values are drawn and checked
//! by the same code for both ABIs; only the calls that exist in one standard only differ.
//!
//! Random sequences of every fmi2 function, and of the fmi3 ones the FMUs implement or refuse
//! (Instantiate{CoSimulation,ModelExchange}, Enter/ExitInitializationMode, Float64/Int32/
//! Boolean/UInt64/String get/set, DoStep, Enter{Event,Step,Configuration,ContinuousTime}Mode,
//! UpdateDiscreteStates, SetTime, continuous states and derivatives, CompletedIntegratorStep,
//! directional and adjoint derivatives, FMU states, Reset, Terminate, FreeInstance), with random
//! arguments: NULL pointers, unknown value references, wrong types, wrong nValues, NaN/Inf/huge
//! values, zero/negative/huge steps, out-of-order calls, FMU states and serialized blobs cut,
//! flipped or from another variant, the three real GUIDs / instantiation tokens and wrong ones.
//! Properties checked after every call:
//! - the process does not crash or abort, and no call runs longer than the watchdog limit;
//! - every call returns a valid status (0..=4), and no panic reached the boundary;
//! - a call that returned Error logged an error (instances with a logger), and left the
//!   instance as it was (serialized FMU state equal before and after), except the two calls
//!   documented to move to state Error (ExitInitializationMode's cross-checks, a failed step);
//! - after a call that returned OK, no Real / Float64 variable reads NaN;
//! - after fmi2Discard, fmi2LastSuccessfulTime and fmi2Terminated are answered; after fmi3DoStep
//!   returned fmi3OK or fmi3Discard, lastSuccessfulTime is finite, terminateSimulation says
//!   whether it discarded, eventHandlingNeeded and earlyReturn are false;
//! - fmi3's derivatives (directional, adjoint) are finite after fmi3OK with a finite seed;
//! - freed instances and FMU states are never passed again (the driver forgets them).
//!
//! A run prints the statuses per function, to show which paths it reached.
//!
//! Environment: GIMBAL_FUZZ_SECONDS (total budget, default 20, half for each ABI),
//! GIMBAL_FUZZ_SEED (first seed, default 1, the same seeds for both ABIs), GIMBAL_FUZZ_SEEDS
//! (only that many seeds), GIMBAL_FUZZ_CALLS (calls per seed, default 3000), GIMBAL_FUZZ_TRACE=1
//! (print every call before making it: to replay a crash), GIMBAL_FUZZ_CALL_LIMIT (watchdog
//! seconds per call, default 20, times PROFILE_SLOWDOWN in the debug profile), GIMBAL_FUZZ_ABI
//! (`fmi2` or `fmi3`: only that ABI, with the whole budget halved all the same).

mod common;

use common::*;
use gimbal_fmu::variant::Causality;
use std::collections::BTreeMap;
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The fmi3 logger: files the message in the instance's [`Sink`] like [`record_logger`].
unsafe extern "C" fn record_logger3(
    env: *mut c_void,
    status: i32,
    category: *const c_char,
    message: *const c_char,
) {
    assert!(
        !env.is_null(),
        "logger called with a NULL instanceEnvironment"
    );
    assert!(
        !category.is_null() && !message.is_null(),
        "NULL category or message"
    );
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    let record = Record {
        instance: String::new(),
        status,
        category: text(category),
        message: text(message),
    };
    let sink = unsafe { &*env.cast::<Sink>() };
    sink.records.lock().unwrap().push(record);
}

/// Which ABI a fuzz run drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Abi {
    Fmi2,
    Fmi3,
}

/// The functions both ABIs share with the same C signature (up to the byte type), so that the FMU-state, blob and
/// free paths of the fuzzer are one piece of code.
struct Api {
    abi: Abi,
    get_state: unsafe extern "C" fn(Comp, *mut State) -> i32,
    set_state: unsafe extern "C" fn(Comp, State) -> i32,
    free_state: unsafe extern "C" fn(Comp, *mut State) -> i32,
    state_size: unsafe extern "C" fn(Comp, State, *mut usize) -> i32,
    serialize: unsafe extern "C" fn(Comp, State, *mut c_char, usize) -> i32,
    deserialize: unsafe extern "C" fn(Comp, *const c_char, usize, *mut State) -> i32,
    free_instance: unsafe extern "C" fn(Comp),
}

const FMI2: Api = Api {
    abi: Abi::Fmi2,
    get_state: fmi2GetFMUstate,
    set_state: fmi2SetFMUstate,
    free_state: fmi2FreeFMUstate,
    state_size: fmi2SerializedFMUstateSize,
    serialize: fmi2SerializeFMUstate,
    deserialize: fmi2DeSerializeFMUstate,
    free_instance: fmi2FreeInstance,
};

/// `fmi3SerializeFMUState` on the fmi2 byte type (fmi3Byte is uint8_t, fmi2Byte char).
unsafe extern "C" fn serialize3(c: Comp, s: State, bytes: *mut c_char, size: usize) -> i32 {
    unsafe { fmi3SerializeFMUState(c, s, bytes.cast(), size) }
}

/// `fmi3DeserializeFMUState` on the fmi2 byte type.
unsafe extern "C" fn deserialize3(
    c: Comp,
    bytes: *const c_char,
    size: usize,
    s: *mut State,
) -> i32 {
    unsafe { fmi3DeserializeFMUState(c, bytes.cast(), size, s) }
}

const FMI3: Api = Api {
    abi: Abi::Fmi3,
    get_state: fmi3GetFMUState,
    set_state: fmi3SetFMUState,
    free_state: fmi3FreeFMUState,
    state_size: fmi3SerializedFMUStateSize,
    serialize: serialize3,
    deserialize: deserialize3,
    free_instance: fmi3FreeInstance,
};

impl Api {
    /// The function's name in this ABI.
    fn name(&self, fmi2: &'static str, fmi3: &'static str) -> &'static str {
        match self.abi {
            Abi::Fmi2 => fmi2,
            Abi::Fmi3 => fmi3,
        }
    }

    /// The instance's serialized FMU state (allowed in every state), for before/after checks.
    fn snapshot(&self, c: Comp) -> Vec<u8> {
        unsafe {
            let mut s: State = null_mut();
            assert_eq!((self.get_state)(c, &mut s), OK);
            let mut n = 0usize;
            assert_eq!((self.state_size)(c, s, &mut n), OK);
            let mut buf = vec![0u8; n];
            assert_eq!((self.serialize)(c, s, buf.as_mut_ptr().cast(), n), OK);
            assert_eq!((self.free_state)(c, &mut s), OK);
            assert!(s.is_null());
            buf
        }
    }

    /// Read Real / Float64 variables.
    fn get_reals(&self, c: Comp, vrs: &[u32], out: &mut [f64]) -> i32 {
        unsafe {
            match self.abi {
                Abi::Fmi2 => fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                Abi::Fmi3 => {
                    fmi3GetFloat64(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len())
                }
            }
        }
    }
}

/// What the watchdog prints if a call never returns.
struct Watch {
    busy: AtomicBool,
    started_ms: AtomicU64,
    what: Mutex<String>,
    /// The slowest call so far: (seconds, what).
    slowest: Mutex<(f64, String)>,
}

struct Inst {
    c: Comp,
    sink: Option<Box<Sink>>,
    variant: usize,
    /// fmi3: a Model Exchange instance (fmi2 instances are all Co-Simulation here).
    me: bool,
    /// fmi3: the instance's time as its last fmi3DoStep or fmi3EnterInitializationMode said.
    now: f64,
}

struct World<'a> {
    api: &'static Api,
    rng: Rng,
    tables: &'a [Vec<Var>],
    /// fmi2: the GUIDs; fmi3: the instantiation tokens.
    guids: &'a [(&'static str, CString)],
    insts: Vec<Inst>,
    /// FMU states with the variant of the instance that made them.
    states: Vec<(State, usize)>,
    blobs: Vec<(Vec<u8>, usize)>,
    trace: Vec<String>,
    print: bool,
    calls: u64,
    statuses: [u64; 5],
    /// Statuses per function (checked calls only): which paths the run reached.
    by_name: BTreeMap<&'static str, [u64; 5]>,
    watch: Arc<Watch>,
    seed: u64,
}

const CATEGORIES: [&str; 7] = [
    "logStatusError",
    "logStatusDiscard",
    "logStatusWarning",
    "logEvents",
    "logCalls",
    "bogus",
    "",
];

impl World<'_> {
    fn note(&mut self, s: String) {
        if self.print {
            eprintln!("[seed {} call {}] {s}", self.seed, self.calls);
        }
        *self.watch.what.lock().unwrap() = format!("seed {} call {}: {s}", self.seed, self.calls);
        if self.trace.len() >= 80 {
            self.trace.remove(0);
        }
        self.trace.push(s);
    }

    fn fail(&self, why: String) -> ! {
        panic!(
            "fuzz property violated (seed {}, call {}): {why}\nlast calls:\n  {}",
            self.seed,
            self.calls,
            self.trace.join("\n  ")
        );
    }

    fn real_value(&mut self, v: Option<&Var>) -> f64 {
        let (min, max) = v.map_or((None, None), |v| (v.min, v.max));
        let r = &mut self.rng;
        match r.below(16) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => *r.pick(&[
                1e300,
                -1e300,
                1e-300,
                -1e-300,
                5e-324,
                f64::MAX,
                f64::MIN,
                -0.0,
            ]),
            4 => f64::from_bits(r.u64()),
            5 => min.unwrap_or(0.0),
            6 => max.unwrap_or(1.0),
            7 => min.map_or(-1.0, |m| m - m.abs().max(1.0) * 1e-3),
            8 => max.map_or(1e6, |m| m + m.abs().max(1.0) * 1e-3),
            9 => *r.pick(&[0.0, 1.0, -1.0, 9.81, 0.2, 1e6, -1e6]),
            _ => match (min, max) {
                (Some(lo), Some(hi)) if lo > 0.0 && hi / lo > 1e3 => {
                    (lo.ln() + (hi.ln() - lo.ln()) * r.unit()).exp()
                }
                (Some(lo), Some(hi)) => r.range(lo, hi),
                _ => r.range(-30.0, 30.0),
            },
        }
    }

    fn vrs(&mut self, variant: Option<usize>) -> Vec<(u32, Option<Var>)> {
        let n = *self.rng.pick(&[0usize, 1, 1, 1, 2, 3, 5]);
        (0..n)
            .map(|_| {
                let t = variant.unwrap_or_else(|| self.rng.below(self.tables.len()));
                if self.rng.chance(0.1) {
                    {
                        let any = self.rng.u64() as u32;
                        (
                            *self.rng.pick(&[0u32, 9, 99, 399, 1000, u32::MAX, any]),
                            None,
                        )
                    }
                } else {
                    let v = self.rng.pick(&self.tables[t]).clone();
                    (v.vr, Some(v))
                }
            })
            .collect()
    }

    /// An instance index, or None for "call with NULL".
    fn target(&mut self) -> Option<usize> {
        if self.insts.is_empty() || self.rng.chance(0.02) {
            None
        } else {
            Some(self.rng.below(self.insts.len()))
        }
    }

    fn instantiate(&mut self) {
        let r = &mut self.rng;
        let variant = r.below(self.tables.len());
        let guid: Option<CString> = match r.below(10) {
            0 => None,
            1 => Some(CString::new("{00000000-0000-0000-0000-000000000000}").unwrap()),
            2 => Some(CString::new("").unwrap()),
            3 => {
                let mut g = self.guids[variant].1.as_bytes().to_vec();
                let i = r.below(g.len());
                g[i] = b'x';
                Some(CString::new(g).unwrap())
            }
            _ => Some(self.guids[variant].1.clone()),
        };
        let fmu_type = if r.chance(0.9) {
            1
        } else {
            *r.pick(&[0, 2, -1, i32::MAX])
        };
        let name = match r.below(6) {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new("50% %s %n name").unwrap()),
            _ => Some(CString::new(format!("i{}", self.calls)).unwrap()),
        };
        let resources = if r.chance(0.5) {
            Some(CString::new("file:///nonexistent%20dir/").unwrap())
        } else {
            None
        };
        let with_callbacks = r.below(10);
        let logging = r.below(3) as i32;
        let sink = (with_callbacks >= 2).then(Box::<Sink>::default);
        let callbacks = Callbacks {
            logger: sink.as_ref().map(|_| record_logger as LoggerFn),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: sink
                .as_ref()
                .map_or(null_mut(), |s| (&**s as *const Sink).cast_mut().cast()),
        };
        let cb: *const Callbacks = if with_callbacks == 0 {
            null()
        } else {
            &callbacks
        };
        let cs = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        self.note(format!(
            "fmi2Instantiate(name={name:?}, type={fmu_type}, guid={guid:?}, callbacks={}, logging={logging}) [variant {variant}]",
            ["NULL", "no logger", "logger"][with_callbacks.min(2)]
        ));
        let c = self.guarded(|| unsafe {
            fmi2Instantiate(
                cs(&name),
                fmu_type,
                cs(&guid),
                cs(&resources),
                cb,
                0,
                logging,
            )
        });
        // fmi2ModelExchange (0) is accepted by the variants that declare it (all three).
        let me_ok = fmu_type == 0 && (gimbal_fmu::variants::VARIANTS[variant].model_exchange)();
        let good = (fmu_type == 1 || me_ok) && guid.as_ref() == Some(&self.guids[variant].1);
        if c.is_null() {
            if good {
                self.fail("fmi2Instantiate with a real GUID returned NULL".into());
            }
            if let Some(sink) = &sink {
                if !sink.since(0).iter().any(|r| r.status == ERROR) {
                    self.fail("a refused fmi2Instantiate logged no error".into());
                }
            }
        } else {
            if !good {
                self.fail("fmi2Instantiate accepted a wrong GUID or type".into());
            }
            self.insts.push(Inst {
                c,
                sink,
                variant,
                me: false,
                now: 0.0,
            });
        }
    }

    /// Run `f` under the watchdog.
    fn guarded<T>(&mut self, f: impl FnOnce() -> T) -> T {
        self.watch.started_ms.store(now_ms(), Ordering::SeqCst);
        self.watch.busy.store(true, Ordering::SeqCst);
        let t0 = Instant::now();
        let out = f();
        let dt = t0.elapsed().as_secs_f64();
        self.watch.busy.store(false, Ordering::SeqCst);
        let mut slowest = self.watch.slowest.lock().unwrap();
        if dt > slowest.0 {
            *slowest = (dt, self.watch.what.lock().unwrap().clone());
        }
        self.calls += 1;
        out
    }

    /// One random call on the API; returns nothing, checks everything.
    fn act(&mut self) {
        let roll = self.rng.below(100);
        if roll < 4 || self.insts.is_empty() && roll < 60 {
            return match self.api.abi {
                Abi::Fmi2 => self.instantiate(),
                Abi::Fmi3 => self.instantiate3(),
            };
        }
        if roll < 6 {
            return self.free_instance();
        }
        if roll < 7 && self.api.abi == Abi::Fmi2 {
            let p = self.guarded(|| unsafe { (fmi2GetTypesPlatform(), fmi2GetVersion()) });
            assert!(!p.0.is_null() && !p.1.is_null());
            return;
        }
        let Some(i) = self.target() else {
            return match self.api.abi {
                Abi::Fmi2 => self.null_call(),
                Abi::Fmi3 => self.null_call3(),
            };
        };
        // A quarter of the time, a well-ordered burst (reset, setup, init, set, exit, steps) so
        // the deep states are reached as often as the illegal orders.
        let script: &[usize] = if self.rng.chance(0.25) {
            match self.api.abi {
                // Model Exchange: reset, enter, set, exit (into Event Mode), update the
                // discrete states, continuous-time mode, then time, states, derivatives.
                Abi::Fmi3 if self.insts[i].me => &[
                    17, 8, 18, 12, 96, 97, 93, 93, 98, 93, 93, 98, 66, 93, 93, 98,
                ],
                Abi::Fmi2 => &[
                    17, 3, 8, 18, 18, 12, 42, 42, 42, 42, 42, 42, 18, 42, 42, 66, 42,
                ],
                // Reset, enter (with the experiment), set, exit, then steps (or, for Model
                // Exchange, the mode changes and continuous-time calls the same numbers map to).
                Abi::Fmi3 => &[
                    17, 8, 18, 18, 12, 42, 42, 42, 42, 42, 42, 18, 42, 92, 42, 66, 42,
                ],
            }
        } else {
            &[100]
        };
        for &forced in script {
            if self.insts.is_empty() || i >= self.insts.len() {
                return;
            }
            self.checked_call(i, (forced < 100).then_some(forced));
        }
    }

    fn checked_call(&mut self, i: usize, forced: Option<usize>) {
        let c = self.insts[i].c;
        let variant = self.insts[i].variant;
        let before = self.api.snapshot(c);
        let logged = self.insts[i].sink.as_ref().map(|s| s.len());
        let (name, status) = match self.api.abi {
            Abi::Fmi2 => self.call_on(i, variant, forced),
            Abi::Fmi3 => self.call_on3(i, variant, forced),
        };
        if !(0..=4).contains(&status) {
            self.fail(format!("{name} returned {status}, not an fmi2Status"));
        }
        self.statuses[status as usize] += 1;
        self.by_name.entry(name).or_default()[status as usize] += 1;
        let new: Vec<Record> = match (&self.insts[i].sink, logged) {
            (Some(s), Some(n)) => s.since(n),
            _ => vec![],
        };
        if let Some(r) = new.iter().find(|r| r.message.contains("panic")) {
            self.fail(format!(
                "{name}: a panic reached the FMI boundary: {}",
                r.message
            ));
        }
        let has_sink = self.insts[i].sink.is_some();
        if status == ERROR {
            if has_sink
                && !new
                    .iter()
                    .any(|r| r.status == ERROR && r.category == "logStatusError")
            {
                self.fail(format!(
                    "{name} returned fmi2Error without logging an error"
                ));
            }
            let state_change_documented = matches!(
                name,
                "fmi2ExitInitializationMode"
                    | "fmi2DoStep"
                    | "fmi2NewDiscreteStates"
                    | "fmi3ExitInitializationMode"
                    | "fmi3DoStep"
                    | "fmi3UpdateDiscreteStates"
            ) && (!has_sink
                || new.iter().any(|r| r.message.contains("now in state Error")));
            if !state_change_documented && self.api.snapshot(c) != before {
                self.fail(format!(
                    "{name} returned fmi2Error but changed the instance: {new:?}"
                ));
            }
        }
        if status == DISCARD && name == "fmi2DoStep" {
            if has_sink && !new.iter().any(|r| r.status == DISCARD) {
                self.fail("fmi2DoStep returned fmi2Discard without a log line".into());
            }
            let mut t = f64::NAN;
            let mut term = -1;
            let (s1, s2) = self.guarded(|| unsafe {
                (
                    fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, &mut t),
                    fmi2GetBooleanStatus(c, TERMINATED, &mut term),
                )
            });
            if s1 != OK || !t.is_finite() || s2 != OK {
                self.fail(format!(
                    "after fmi2Discard: LastSuccessfulTime -> {s1} {t}, Terminated -> {s2}"
                ));
            }
        }
        if status == OK {
            self.check_no_nan(i, name);
        }
        if let Some(s) = &self.insts[i].sink {
            if s.len() > 5000 {
                s.clear();
            }
        }
    }

    fn check_no_nan(&mut self, i: usize, after: &str) {
        let c = self.insts[i].c;
        let vrs: Vec<u32> = self.tables[self.insts[i].variant]
            .iter()
            .filter(|v| v.ty == Ty::Real)
            .map(|v| v.vr)
            .collect();
        let mut out = vec![0.0; vrs.len()];
        let api = self.api;
        let s = self.guarded(|| api.get_reals(c, &vrs, &mut out));
        if s == OK {
            if let Some(k) = out.iter().position(|x| x.is_nan()) {
                let var = &self.tables[self.insts[i].variant]
                    .iter()
                    .find(|v| v.vr == vrs[k])
                    .unwrap()
                    .name;
                self.fail(format!("after {after} returned OK, '{var}' reads NaN"));
            }
        }
    }

    fn free_instance(&mut self) {
        let (name, free) = (
            self.api.name("fmi2FreeInstance", "fmi3FreeInstance"),
            self.api.free_instance,
        );
        if self.insts.is_empty() || self.rng.chance(0.1) {
            self.note(format!("{name}(NULL)"));
            self.guarded(|| unsafe { free(null_mut()) });
            return;
        }
        let k = self.rng.below(self.insts.len());
        let inst = self.insts.swap_remove(k);
        self.note(format!("{name}(#{k})"));
        self.guarded(|| unsafe { free(inst.c) });
        drop(inst.sink);
    }

    /// Every instance function with a NULL component must return fmi2Error.
    fn null_call(&mut self) {
        let c = null_mut();
        let mut x = 0.0;
        let mut n = 0i32;
        let mut s: State = null_mut();
        let k = self.rng.below(12);
        self.note(format!("null-instance call {k}"));
        let status = self.guarded(|| unsafe {
            match k {
                0 => fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
                1 => fmi2EnterInitializationMode(c),
                2 => fmi2ExitInitializationMode(c),
                3 => fmi2DoStep(c, 0.0, 1e-3, 1),
                4 => fmi2GetReal(c, null(), 0, &mut x),
                5 => fmi2SetInteger(c, null(), 0, &n),
                6 => fmi2GetFMUstate(c, &mut s),
                7 => fmi2Reset(c),
                8 => fmi2Terminate(c),
                9 => fmi2GetBooleanStatus(c, TERMINATED, &mut n),
                10 => fmi2SetDebugLogging(c, 1, 0, null()),
                _ => fmi2CancelStep(c),
            }
        });
        if status != ERROR {
            self.fail(format!("null-instance call {k} returned {status}"));
        }
    }

    /// A random call on instance `i`; returns its name and status.
    fn call_on(&mut self, i: usize, variant: usize, forced: Option<usize>) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let r = forced.unwrap_or_else(|| self.rng.below(100));
        macro_rules! go {
            ($name:literal, $desc:expr, $body:expr) => {{
                let d = $desc;
                self.note(format!("#{i} {}({})", $name, d));
                let s = self.guarded(|| unsafe { $body });
                ($name, s)
            }};
        }
        match r {
            0..=2 => {
                let on = self.rng.below(3) as i32;
                let n = self.rng.below(4);
                let names: Vec<CString> = (0..n)
                    .map(|_| CString::new(*self.rng.pick(&CATEGORIES)).unwrap())
                    .collect();
                let mut ptrs: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
                if n > 0 && self.rng.chance(0.2) {
                    ptrs[0] = null();
                }
                let p = if n > 0 && self.rng.chance(0.1) {
                    null()
                } else {
                    ptrs.as_ptr()
                };
                go!(
                    "fmi2SetDebugLogging",
                    format!("{on}, {names:?}, null={}", p.is_null()),
                    fmi2SetDebugLogging(c, on, n, p)
                )
            }
            3..=7 => {
                let tol_def = self.rng.below(2) as i32;
                let tol =
                    *self
                        .rng
                        .pick(&[1e-6, 1e-4, 0.0, -1.0, f64::NAN, 1e-20, 0.5, f64::INFINITY]);
                let start = *self.rng.pick(&[
                    0.0,
                    0.0,
                    0.0,
                    1.5,
                    -3.0,
                    1e6,
                    1e20,
                    -1e300,
                    f64::NAN,
                    f64::INFINITY,
                    1e9,
                ]);
                let stop_def = self.rng.below(2) as i32;
                let stop =
                    *self
                        .rng
                        .pick(&[1.0, 10.0, 0.0, -1.0, f64::NAN, 1e300, start, start + 0.05]);
                go!(
                    "fmi2SetupExperiment",
                    format!("{tol_def}, {tol}, {start}, {stop_def}, {stop}"),
                    fmi2SetupExperiment(c, tol_def, tol, start, stop_def, stop)
                )
            }
            8..=11 => go!(
                "fmi2EnterInitializationMode",
                "",
                fmi2EnterInitializationMode(c)
            ),
            12..=15 => go!(
                "fmi2ExitInitializationMode",
                "",
                fmi2ExitInitializationMode(c)
            ),
            16 => go!("fmi2Terminate", "", fmi2Terminate(c)),
            17 => go!("fmi2Reset", "", fmi2Reset(c)),
            18..=33 => {
                // Mostly the variant's own table, sometimes another variant's.
                let own = if self.rng.chance(0.9) {
                    Some(variant)
                } else {
                    None
                };
                let vrs = self.vrs(own);
                let vr: Vec<u32> = vrs.iter().map(|x| x.0).collect();
                let null_vr = !vr.is_empty() && self.rng.chance(0.03);
                let null_val = !vr.is_empty() && self.rng.chance(0.03);
                let vp = if null_vr { null() } else { vr.as_ptr() };
                match self.rng.below(8) {
                    0..=3 => {
                        let vals: Vec<f64> = vrs
                            .iter()
                            .map(|(_, v)| self.real_value(v.as_ref()))
                            .collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi2SetReal",
                            format!("{vr:?}, {vals:?}, nulls {null_vr}/{null_val}"),
                            fmi2SetReal(c, vp, vr.len(), p)
                        )
                    }
                    4 => {
                        let vals: Vec<i32> = vrs
                            .iter()
                            .map(|_| {
                                let any = self.rng.u64() as i32;
                                *self.rng.pick(&[0, 1, 2, 3, 4, -1, i32::MIN, i32::MAX, any])
                            })
                            .collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi2SetInteger",
                            format!("{vr:?}, {vals:?}"),
                            fmi2SetInteger(c, vp, vr.len(), p)
                        )
                    }
                    5 => {
                        let vals: Vec<i32> = vrs
                            .iter()
                            .map(|_| *self.rng.pick(&[0, 1, 2, -1, i32::MIN]))
                            .collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi2SetBoolean",
                            format!("{vr:?}, {vals:?}"),
                            fmi2SetBoolean(c, vp, vr.len(), p)
                        )
                    }
                    6 => {
                        let strings: Vec<CString> =
                            vrs.iter().map(|_| CString::new("x").unwrap()).collect();
                        let vals: Vec<*const c_char> = strings.iter().map(|s| s.as_ptr()).collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi2SetString",
                            format!("{vr:?}"),
                            fmi2SetString(c, vp, vr.len(), p)
                        )
                    }
                    _ => {
                        let vals = vec![0.0f64; vr.len()];
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi2SetReal",
                            format!("{vr:?}, zeros"),
                            fmi2SetReal(c, vp, vr.len(), p)
                        )
                    }
                }
            }
            34..=41 => {
                let own = if self.rng.chance(0.9) {
                    Some(variant)
                } else {
                    None
                };
                let vrs = self.vrs(own);
                let vr: Vec<u32> = vrs.iter().map(|x| x.0).collect();
                let n = vr.len();
                let null_val = n > 0 && self.rng.chance(0.05);
                match self.rng.below(4) {
                    0 | 1 => {
                        let mut out = vec![0.0f64; n];
                        let p = if null_val {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        go!(
                            "fmi2GetReal",
                            format!("{vr:?}"),
                            fmi2GetReal(c, vr.as_ptr(), n, p)
                        )
                    }
                    2 => {
                        let mut out = vec![0i32; n];
                        let p = if null_val {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        go!(
                            "fmi2GetInteger",
                            format!("{vr:?}"),
                            fmi2GetInteger(c, vr.as_ptr(), n, p)
                        )
                    }
                    _ => {
                        let mut out = vec![0i32; n];
                        let mut strs = vec![null::<c_char>(); n];
                        if self.rng.chance(0.5) {
                            let p = if null_val {
                                null_mut()
                            } else {
                                out.as_mut_ptr()
                            };
                            go!(
                                "fmi2GetBoolean",
                                format!("{vr:?}"),
                                fmi2GetBoolean(c, vr.as_ptr(), n, p)
                            )
                        } else {
                            go!(
                                "fmi2GetString",
                                format!("{vr:?}"),
                                fmi2GetString(c, vr.as_ptr(), n, strs.as_mut_ptr())
                            )
                        }
                    }
                }
            }
            42..=65 => self.do_step(i),
            66..=91 => self.state_call(i, variant, r),
            _ => {
                let k = self.rng.below(12);
                let kind = *self.rng.pick(&[0, 1, 2, 3, -1, 4, 1000]);
                let mut x = 0.0f64;
                let mut n = 0i32;
                let mut sp = null::<c_char>();
                let vr = [1u32, 2];
                let order = [1i32, 1];
                let val = [0.0f64; 2];
                let mut out = [0.0f64; 2];
                match k {
                    0 => go!("fmi2GetStatus", kind, fmi2GetStatus(c, kind, &mut n)),
                    1 | 2 => go!(
                        "fmi2GetRealStatus",
                        kind,
                        fmi2GetRealStatus(c, kind, &mut x)
                    ),
                    3 => go!(
                        "fmi2GetIntegerStatus",
                        kind,
                        fmi2GetIntegerStatus(c, kind, &mut n)
                    ),
                    4 | 5 => go!(
                        "fmi2GetBooleanStatus",
                        kind,
                        fmi2GetBooleanStatus(c, kind, &mut n)
                    ),
                    6 => go!(
                        "fmi2GetStringStatus",
                        kind,
                        fmi2GetStringStatus(c, kind, &mut sp)
                    ),
                    7 => go!(
                        "fmi2GetRealStatus",
                        "NULL value",
                        fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, null_mut())
                    ),
                    8 => go!(
                        "fmi2GetDirectionalDerivative",
                        "",
                        fmi2GetDirectionalDerivative(
                            c,
                            vr.as_ptr(),
                            2,
                            vr.as_ptr(),
                            2,
                            val.as_ptr(),
                            out.as_mut_ptr()
                        )
                    ),
                    9 => go!(
                        "fmi2SetRealInputDerivatives",
                        "",
                        fmi2SetRealInputDerivatives(
                            c,
                            vr.as_ptr(),
                            2,
                            order.as_ptr(),
                            val.as_ptr()
                        )
                    ),
                    10 => go!(
                        "fmi2GetRealOutputDerivatives",
                        "",
                        fmi2GetRealOutputDerivatives(
                            c,
                            vr.as_ptr(),
                            2,
                            order.as_ptr(),
                            out.as_mut_ptr()
                        )
                    ),
                    _ => go!("fmi2CancelStep", "", fmi2CancelStep(c)),
                }
            }
        }
    }

    /// A random FMU-state call (get, set, free, serialize, deserialize) in either ABI.
    fn state_call(&mut self, i: usize, variant: usize, r: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let api = self.api;
        let get = api.name("fmi2GetFMUstate", "fmi3GetFMUState");
        let set = api.name("fmi2SetFMUstate", "fmi3SetFMUState");
        let free = api.name("fmi2FreeFMUstate", "fmi3FreeFMUState");
        macro_rules! go {
            ($name:expr, $desc:expr, $body:expr) => {{
                let (name, d) = ($name, $desc);
                self.note(format!("#{i} {name}({d})"));
                let s = self.guarded(|| unsafe { $body });
                (name, s)
            }};
        }
        match r {
            66..=71 => {
                // GetFMUstate into a new slot, an existing one, or NULL.
                let k = self.rng.below(10);
                if k == 0 {
                    go!(get, "NULL", (api.get_state)(c, null_mut()))
                } else if k < 4 && !self.states.is_empty() {
                    let j = self.rng.below(self.states.len());
                    let slot: *mut State = &mut self.states[j].0;
                    let out = go!(get, format!("reuse state {j}"), (api.get_state)(c, slot));
                    if out.1 == OK {
                        self.states[j].1 = variant;
                    }
                    out
                } else {
                    let mut s: State = null_mut();
                    let out = go!(get, "new", (api.get_state)(c, &mut s));
                    if out.1 == OK {
                        assert!(!s.is_null());
                        self.states.push((s, variant));
                    } else {
                        assert!(s.is_null());
                    }
                    out
                }
            }
            72..=75 => {
                if self.states.is_empty() || self.rng.chance(0.1) {
                    go!(set, "NULL", (api.set_state)(c, null_mut()))
                } else {
                    let j = self.rng.below(self.states.len());
                    let s = self.states[j];
                    go!(
                        set,
                        format!("state {j} of variant {}", s.1),
                        (api.set_state)(c, s.0)
                    )
                }
            }
            76..=77 => {
                if self.states.is_empty() || self.rng.chance(0.2) {
                    let mut s: State = null_mut();
                    if self.rng.chance(0.5) {
                        go!(free, "NULL", (api.free_state)(c, null_mut()))
                    } else {
                        go!(free, "slot holding NULL", (api.free_state)(c, &mut s))
                    }
                } else {
                    let j = self.rng.below(self.states.len());
                    let mut s = self.states.swap_remove(j).0;
                    let out = go!(free, format!("state {j}"), (api.free_state)(c, &mut s));
                    assert!(s.is_null(), "FreeFMUstate left the slot non-NULL");
                    out
                }
            }
            78..=85 => self.serialize(i, variant),
            86..=91 => self.deserialize(i),
            _ => unreachable!("state_call({r})"),
        }
    }

    fn do_step(&mut self, i: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        // Mostly at the FMU's own time (asked through fmi2LastSuccessfulTime, allowed in
        // StepComplete), sometimes anywhere.
        let mut now = f64::NAN;
        let s = self.guarded(|| unsafe { fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, &mut now) });
        if !(0..=4).contains(&s) {
            self.fail(format!("fmi2GetRealStatus returned {s}"));
        }
        if s != OK {
            now = 0.0;
        }
        let (t, h, no_set) = self.step_args(now);
        self.note(format!("#{i} fmi2DoStep({t}, {h}, {no_set}) [now {now}]"));
        let s = self.guarded(|| unsafe { fmi2DoStep(c, t, h, no_set) });
        ("fmi2DoStep", s)
    }

    /// A step's (currentCommunicationPoint, communicationStepSize, noSetFMUStatePrior...):
    /// mostly from `now` with a usual size, sometimes anything.
    fn step_args(&mut self, now: f64) -> (f64, f64, i32) {
        let r = &mut self.rng;
        let t = match r.below(20) {
            0 => f64::NAN,
            1 => now + 1e-3,
            2 => now - 1e-3,
            3 => now + 1e-12,
            4 => r.range(-10.0, 10.0),
            _ => now,
        };
        let h = match r.below(40) {
            0 => 0.0,
            1 => -1e-3,
            2 => f64::NAN,
            3 => f64::INFINITY,
            4 => 1e300,
            5 => 5e-324,
            6 => 1e-300,
            7 => 1e3,
            8 => 1e6,
            9 => r.range(1.0, 20.0),
            10 => 1e-12,
            11..=20 => 5e-3,
            21..=25 => 1e-3,
            _ => (r.range(1e-6f64.ln(), 0.2f64.ln())).exp(),
        };
        (t, h, r.below(2) as i32)
    }

    fn serialize(&mut self, i: usize, variant: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let api = self.api;
        let size_name = api.name("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize");
        let state = if self.states.is_empty() || self.rng.chance(0.05) {
            (null_mut(), variant)
        } else {
            self.states[self.rng.below(self.states.len())]
        };
        let mut size = 0usize;
        if self.rng.chance(0.3) {
            let null_size = self.rng.chance(0.1);
            self.note(format!(
                "#{i} {size_name}(state of {}, null size {null_size})",
                state.1
            ));
            let p: *mut usize = if null_size { null_mut() } else { &mut size };
            let s = self.guarded(|| unsafe { (api.state_size)(c, state.0, p) });
            return (size_name, s);
        }
        let s0 = self.guarded(|| unsafe { (api.state_size)(c, state.0, &mut size) });
        if s0 != OK {
            size = 64;
        }
        let len = match self.rng.below(6) {
            0 => size.saturating_sub(1),
            1 => size + 7,
            2 => 0,
            _ => size,
        };
        let mut buf = vec![0u8; len];
        let null_buf = len > 0 && self.rng.chance(0.05);
        let p = if null_buf {
            null_mut()
        } else {
            buf.as_mut_ptr().cast()
        };
        self.note(format!(
            "#{i} SerializeFMUstate(state of {}, len {len} of {size}, null {null_buf})",
            state.1
        ));
        let s = self.guarded(|| unsafe { (api.serialize)(c, state.0, p, len) });
        if s == OK && len >= size && s0 == OK {
            buf.truncate(size);
            self.blobs.push((buf, state.1));
            if self.blobs.len() > 30 {
                self.blobs.remove(0);
            }
        }
        (
            api.name("fmi2SerializeFMUstate", "fmi3SerializeFMUState"),
            s,
        )
    }

    fn deserialize(&mut self, i: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let api = self.api;
        let name = api.name("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState");
        let (mut blob, from) = if self.blobs.is_empty() || self.rng.chance(0.05) {
            let n = self.rng.below(200);
            ((0..n).map(|_| self.rng.u64() as u8).collect(), 9)
        } else {
            self.blobs[self.rng.below(self.blobs.len())].clone()
        };
        let how = self.rng.below(8);
        match how {
            0 if !blob.is_empty() => {
                let k = self.rng.below(blob.len());
                blob.truncate(k);
            }
            1 if !blob.is_empty() => {
                let k = self.rng.below(blob.len());
                blob[k] ^= 1 << self.rng.below(8);
            }
            2 => blob.push(self.rng.u64() as u8),
            3 if blob.len() > 30 => {
                // Flip a payload byte and recompute nothing: the checksum must catch it.
                let k = 20 + self.rng.below(blob.len() - 30);
                blob[k] = blob[k].wrapping_add(1);
            }
            _ => {}
        }
        let null_bytes = self.rng.chance(0.03);
        let p = if null_bytes {
            null()
        } else {
            blob.as_ptr().cast()
        };
        let into_existing = !self.states.is_empty() && self.rng.chance(0.3);
        self.note(format!(
            "#{i} {name}(blob of {from}, {} bytes, mutation {how}, existing {into_existing})",
            blob.len()
        ));
        if into_existing {
            let j = self.rng.below(self.states.len());
            let slot: *mut State = &mut self.states[j].0;
            let s = self.guarded(|| unsafe { (api.deserialize)(c, p, blob.len(), slot) });
            if s == OK {
                self.states[j].1 = self.insts[i].variant;
            }
            (name, s)
        } else {
            let mut st: State = null_mut();
            let null_slot = self.rng.chance(0.03);
            let slot: *mut State = if null_slot { null_mut() } else { &mut st };
            let s = self.guarded(|| unsafe { (api.deserialize)(c, p, blob.len(), slot) });
            if !st.is_null() {
                self.states.push((st, self.insts[i].variant));
            }
            if s == OK && from != self.insts[i].variant && how >= 4 {
                self.fail(format!(
                    "a blob of variant {from} was accepted by variant {}",
                    self.insts[i].variant
                ));
            }
            (name, s)
        }
    }

    /// Free every state and instance.
    fn clear(&mut self) {
        let tmp = match self.api.abi {
            Abi::Fmi2 => unsafe {
                fmi2Instantiate(
                    c"cleanup".as_ptr(),
                    1,
                    self.guids[0].1.as_ptr(),
                    null(),
                    null(),
                    0,
                    0,
                )
            },
            Abi::Fmi3 => instantiate3_cs(&self.guids[0].1),
        };
        for (mut s, _) in std::mem::take(&mut self.states) {
            assert_eq!(unsafe { (self.api.free_state)(tmp, &mut s) }, OK);
        }
        for inst in std::mem::take(&mut self.insts) {
            unsafe { (self.api.free_instance)(inst.c) };
        }
        unsafe { (self.api.free_instance)(tmp) };
        self.blobs.clear();
    }
}

/// A Co-Simulation instance without logger (the fuzzer's own, to free states at the end).
fn instantiate3_cs(token: &CString) -> Comp {
    unsafe {
        fmi3InstantiateCoSimulation(
            c"cleanup".as_ptr(),
            token.as_ptr(),
            null(),
            0,
            0,
            0,
            0,
            null(),
            0,
            null_mut(),
            None,
            None,
        )
    }
}

/// The FMI 3.0 calls: the same draws and checks as the fmi2 ones above, in fmi3's signatures.
impl World<'_> {
    fn instantiate3(&mut self) {
        let r = &mut self.rng;
        let variant = r.below(self.tables.len());
        let token: Option<CString> = match r.below(10) {
            0 => None,
            1 => Some(CString::new("{00000000-0000-0000-0000-000000000000}").unwrap()),
            2 => Some(CString::new("").unwrap()),
            3 => {
                let mut g = self.guids[variant].1.as_bytes().to_vec();
                let i = r.below(g.len());
                g[i] = b'x';
                Some(CString::new(g).unwrap())
            }
            _ => Some(self.guids[variant].1.clone()),
        };
        let me = r.chance(0.3);
        let name = match r.below(6) {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new("50% %s %n name").unwrap()),
            _ => Some(CString::new(format!("i{}", self.calls)).unwrap()),
        };
        let resources = r
            .chance(0.5)
            .then(|| CString::new("/nonexistent dir/").unwrap());
        let with_logger = r.below(10) >= 2;
        let logging = *r.pick(&[0u8, 1, 2]);
        let event_mode_used = *r.pick(&[0u8, 0, 0, 1, 7]);
        let early_return = r.below(2) as u8;
        let required = [1u32, 2, 3];
        let n_required = *r.pick(&[0usize, 0, 0, 0, 1, 3]);
        let sink = with_logger.then(Box::<Sink>::default);
        let env: *mut c_void = sink
            .as_ref()
            .map_or(null_mut(), |s| (&**s as *const Sink).cast_mut().cast());
        let log = sink.as_ref().map(|_| record_logger3 as Log3);
        let cs = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        let func = if me {
            "fmi3InstantiateModelExchange"
        } else {
            "fmi3InstantiateCoSimulation"
        };
        self.note(format!(
            "{func}(name={name:?}, token={token:?}, logger={with_logger}, logging={logging}, eventModeUsed={event_mode_used}, nRequired={n_required}) [variant {variant}]"
        ));
        let c = self.guarded(|| unsafe {
            if me {
                fmi3InstantiateModelExchange(
                    cs(&name),
                    cs(&token),
                    cs(&resources),
                    0,
                    logging,
                    env,
                    log,
                )
            } else {
                fmi3InstantiateCoSimulation(
                    cs(&name),
                    cs(&token),
                    cs(&resources),
                    0,
                    logging,
                    event_mode_used,
                    early_return,
                    required.as_ptr(),
                    n_required,
                    env,
                    log,
                    None,
                )
            }
        });
        let kind_ok = if me {
            (gimbal_fmu::variants::VARIANTS[variant].model_exchange)()
        } else {
            // No Event Mode and no intermediate variables in Co-Simulation.
            event_mode_used == 0 && n_required == 0
        };
        let good = kind_ok && token.as_ref() == Some(&self.guids[variant].1);
        if c.is_null() {
            if good {
                self.fail(format!("{func} with the real token returned NULL"));
            }
            if let Some(sink) = &sink {
                if !sink.since(0).iter().any(|r| r.status == ERROR) {
                    self.fail(format!("a refused {func} logged no error"));
                }
            }
        } else {
            if !good {
                self.fail(format!("{func} accepted a wrong token or interface option"));
            }
            self.insts.push(Inst {
                c,
                sink,
                variant,
                me,
                now: 0.0,
            });
        }
    }

    /// Every fmi3 instance function with a NULL instance must return fmi3Error.
    fn null_call3(&mut self) {
        let c = null_mut();
        let mut x = [0.0f64; 2];
        let mut b = [0u8; 4];
        let mut s: State = null_mut();
        let mut n = 0usize;
        let k = self.rng.below(14);
        self.note(format!("fmi3 null-instance call {k}"));
        let status = self.guarded(|| unsafe {
            let [b0, b1, b2, b3] = &mut b;
            match k {
                0 => fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0),
                1 => fmi3ExitInitializationMode(c),
                2 => fmi3DoStep(c, 0.0, 1e-3, 1, b0, b1, b2, &mut x[0]),
                3 => fmi3GetFloat64(c, null(), 0, x.as_mut_ptr(), 0),
                4 => fmi3SetInt32(c, null(), 0, null(), 0),
                5 => fmi3GetFMUState(c, &mut s),
                6 => fmi3Reset(c),
                7 => fmi3Terminate(c),
                8 => fmi3EnterEventMode(c),
                9 => fmi3UpdateDiscreteStates(c, b0, b1, b2, b3, &mut b[0], &mut x[0]),
                10 => fmi3SetDebugLogging(c, 1, 0, null()),
                11 => fmi3GetNumberOfContinuousStates(c, &mut n),
                12 => fmi3SerializedFMUStateSize(c, null_mut(), &mut n),
                _ => fmi3SetTime(c, 0.0),
            }
        });
        if status != ERROR {
            self.fail(format!("fmi3 null-instance call {k} returned {status}"));
        }
    }

    /// A random fmi3 call on instance `i`; returns its name and status. The numbers map to
    /// the fmi2 calls of the same kind in [`World::call_on`] (so scripts read alike).
    fn call_on3(&mut self, i: usize, variant: usize, forced: Option<usize>) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let r = forced.unwrap_or_else(|| self.rng.below(100));
        macro_rules! go {
            ($name:literal, $desc:expr, $body:expr) => {{
                let d = $desc;
                self.note(format!("#{i} {}({})", $name, d));
                let s = self.guarded(|| unsafe { $body });
                ($name, s)
            }};
        }
        match r {
            0..=2 => {
                let on = *self.rng.pick(&[0u8, 1, 2]);
                let n = self.rng.below(4);
                let names: Vec<CString> = (0..n)
                    .map(|_| CString::new(*self.rng.pick(&CATEGORIES)).unwrap())
                    .collect();
                let mut ptrs: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
                if n > 0 && self.rng.chance(0.2) {
                    ptrs[0] = null();
                }
                let p = if n > 0 && self.rng.chance(0.1) {
                    null()
                } else {
                    ptrs.as_ptr()
                };
                go!(
                    "fmi3SetDebugLogging",
                    format!("{on}, {names:?}, null={}", p.is_null()),
                    fmi3SetDebugLogging(c, on, n, p)
                )
            }
            3..=11 => {
                let tol_def = *self.rng.pick(&[0u8, 1, 3]);
                let tol =
                    *self
                        .rng
                        .pick(&[1e-6, 1e-4, 0.0, -1.0, f64::NAN, 1e-20, 0.5, f64::INFINITY]);
                let start = if self.rng.chance(0.6) {
                    0.0
                } else {
                    *self
                        .rng
                        .pick(&[1.5, -3.0, 1e6, 1e20, -1e300, f64::NAN, f64::INFINITY, 1e9])
                };
                let stop_def = self.rng.below(2) as u8;
                let stop =
                    *self
                        .rng
                        .pick(&[1.0, 10.0, 0.0, -1.0, f64::NAN, 1e300, start, start + 0.05]);
                let out = go!(
                    "fmi3EnterInitializationMode",
                    format!("{tol_def}, {tol}, {start}, {stop_def}, {stop}"),
                    fmi3EnterInitializationMode(c, tol_def, tol, start, stop_def, stop)
                );
                if out.1 == OK {
                    self.insts[i].now = start;
                }
                out
            }
            12..=15 => go!(
                "fmi3ExitInitializationMode",
                "",
                fmi3ExitInitializationMode(c)
            ),
            16 => go!("fmi3Terminate", "", fmi3Terminate(c)),
            17 => {
                self.insts[i].now = 0.0;
                go!("fmi3Reset", "", fmi3Reset(c))
            }
            18..=33 => {
                let own = self.rng.chance(0.9).then_some(variant);
                let vrs = self.vrs(own);
                let vr: Vec<u32> = vrs.iter().map(|x| x.0).collect();
                let null_vr = !vr.is_empty() && self.rng.chance(0.03);
                let null_val = !vr.is_empty() && self.rng.chance(0.03);
                let vp = if null_vr { null() } else { vr.as_ptr() };
                // nValues: mostly right, sometimes one off (the FMU must refuse it).
                let nv = vr.len() + usize::from(self.rng.chance(0.05));
                match self.rng.below(8) {
                    0..=4 => {
                        let mut vals: Vec<f64> = vrs
                            .iter()
                            .map(|(_, v)| self.real_value(v.as_ref()))
                            .collect();
                        vals.resize(nv, 0.0);
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi3SetFloat64",
                            format!("{vr:?}, {vals:?}, nulls {null_vr}/{null_val}"),
                            fmi3SetFloat64(c, vp, vr.len(), p, nv)
                        )
                    }
                    5 => {
                        let vals: Vec<i32> = (0..nv)
                            .map(|_| {
                                let any = self.rng.u64() as i32;
                                *self.rng.pick(&[0, 1, 2, 3, 4, -1, i32::MIN, i32::MAX, any])
                            })
                            .collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi3SetInt32",
                            format!("{vr:?}, {vals:?}"),
                            fmi3SetInt32(c, vp, vr.len(), p, nv)
                        )
                    }
                    6 => {
                        let vals: Vec<u8> =
                            (0..nv).map(|_| *self.rng.pick(&[0u8, 1, 2, 255])).collect();
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi3SetBoolean",
                            format!("{vr:?}, {vals:?}"),
                            fmi3SetBoolean(c, vp, vr.len(), p, nv)
                        )
                    }
                    _ => {
                        let x = CString::new("x").unwrap();
                        let vals = vec![x.as_ptr(); nv];
                        let p = if null_val { null() } else { vals.as_ptr() };
                        go!(
                            "fmi3SetString",
                            format!("{vr:?}"),
                            fmi3SetString(c, vp, vr.len(), p, nv)
                        )
                    }
                }
            }
            34..=41 => {
                let own = self.rng.chance(0.9).then_some(variant);
                let vrs = self.vrs(own);
                let vr: Vec<u32> = vrs.iter().map(|x| x.0).collect();
                let n = vr.len();
                let nv = n + usize::from(self.rng.chance(0.05));
                let null_val = n > 0 && self.rng.chance(0.05);
                match self.rng.below(5) {
                    0 | 1 => {
                        let mut out = vec![0.0f64; nv];
                        let p = if null_val {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        go!(
                            "fmi3GetFloat64",
                            format!("{vr:?}"),
                            fmi3GetFloat64(c, vr.as_ptr(), n, p, nv)
                        )
                    }
                    2 => {
                        let mut out = vec![0i32; nv];
                        let p = if null_val {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        go!(
                            "fmi3GetInt32",
                            format!("{vr:?}"),
                            fmi3GetInt32(c, vr.as_ptr(), n, p, nv)
                        )
                    }
                    3 => {
                        let mut out = vec![0u8; nv];
                        let p = if null_val {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        go!(
                            "fmi3GetBoolean",
                            format!("{vr:?}"),
                            fmi3GetBoolean(c, vr.as_ptr(), n, p, nv)
                        )
                    }
                    _ => {
                        let mut out = vec![0u64; nv];
                        go!(
                            "fmi3GetUInt64",
                            format!("{vr:?}"),
                            fmi3GetUInt64(c, vr.as_ptr(), n, out.as_mut_ptr(), nv)
                        )
                    }
                }
            }
            42..=65 if !self.insts[i].me || self.rng.chance(0.1) => self.do_step3(i),
            42..=65 | 92..=95 => self.model_exchange_call(i),
            66..=91 => self.state_call(i, variant, r),
            96 => {
                let mut b = [9u8; 5];
                let mut t = f64::NAN;
                let [b0, b1, b2, b3, b4] = &mut b;
                go!(
                    "fmi3UpdateDiscreteStates",
                    "",
                    fmi3UpdateDiscreteStates(c, b0, b1, b2, b3, b4, &mut t)
                )
            }
            97 => go!(
                "fmi3EnterContinuousTimeMode",
                "",
                fmi3EnterContinuousTimeMode(c)
            ),
            98 => self.derivative(i, variant),
            _ => {
                let k = self.rng.below(6);
                match k {
                    0 => go!("fmi3EnterEventMode", "", fmi3EnterEventMode(c)),
                    1 => go!("fmi3EnterStepMode", "", fmi3EnterStepMode(c)),
                    2 => go!(
                        "fmi3EnterConfigurationMode",
                        "",
                        fmi3EnterConfigurationMode(c)
                    ),
                    3 => {
                        let mut b = [9u8; 5];
                        let mut t = f64::NAN;
                        let [b0, b1, b2, b3, b4] = &mut b;
                        go!(
                            "fmi3UpdateDiscreteStates",
                            "",
                            fmi3UpdateDiscreteStates(c, b0, b1, b2, b3, b4, &mut t)
                        )
                    }
                    _ => self.derivative(i, variant),
                }
            }
        }
    }

    /// fmi3GetDirectionalDerivative / fmi3GetAdjointDerivative with random unknowns, knowns,
    /// seeds and array lengths; a finite seed answered with fmi3OK gives a finite result.
    fn derivative(&mut self, i: usize, variant: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        // Mostly well-formed (Real outputs and locals by Real inputs and locals, as the
        // plant's Jacobian has them), sometimes anything.
        let mut pick = |wanted: Causality| -> Vec<u32> {
            if self.rng.chance(0.15) {
                return self.vrs(Some(variant)).iter().map(|x| x.0).collect();
            }
            let rows: Vec<u32> = self.tables[variant]
                .iter()
                .filter(|v| {
                    v.ty == Ty::Real && (v.causality == wanted || v.causality == Causality::Local)
                })
                .map(|v| v.vr)
                .collect();
            let n = *self.rng.pick(&[1usize, 1, 2, 3, 8]);
            if rows.is_empty() {
                return vec![];
            }
            (0..n).map(|_| *self.rng.pick(&rows)).collect()
        };
        let unknowns = pick(Causality::Output);
        let knowns = pick(Causality::Input);
        let adjoint = self.rng.chance(0.5);
        let (n_seed, n_out) = if adjoint {
            (unknowns.len(), knowns.len())
        } else {
            (knowns.len(), unknowns.len())
        };
        let n_seed = n_seed + usize::from(self.rng.chance(0.05));
        let seed: Vec<f64> = (0..n_seed)
            .map(|_| {
                *self
                    .rng
                    .pick(&[1.0, -1.0, 0.5, 0.0, 1e3, f64::NAN, f64::INFINITY])
            })
            .collect();
        let mut out = vec![f64::NAN; n_out];
        let null_out = n_out > 0 && self.rng.chance(0.05);
        let p = if null_out {
            null_mut()
        } else {
            out.as_mut_ptr()
        };
        let name = if adjoint {
            "fmi3GetAdjointDerivative"
        } else {
            "fmi3GetDirectionalDerivative"
        };
        self.note(format!(
            "#{i} {name}({unknowns:?}, {knowns:?}, seed {seed:?}, null out {null_out})"
        ));
        let f = if adjoint {
            fmi3GetAdjointDerivative
        } else {
            fmi3GetDirectionalDerivative
        };
        let s = self.guarded(|| unsafe {
            f(
                c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                seed.len(),
                p,
                n_out,
            )
        });
        if s == OK && seed.iter().all(|x| x.is_finite()) && !out.iter().all(|x| x.is_finite()) {
            self.fail(format!(
                "{name} returned OK with a non-finite result {out:?}"
            ));
        }
        (name, s)
    }

    /// The Model Exchange calls: mode changes, time, states, derivatives, integrator steps.
    fn model_exchange_call(&mut self, i: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        macro_rules! go {
            ($name:literal, $desc:expr, $body:expr) => {{
                let d = $desc;
                self.note(format!("#{i} {}({})", $name, d));
                let s = self.guarded(|| unsafe { $body });
                ($name, s)
            }};
        }
        let states =
            (gimbal_fmu::variants::VARIANTS[self.insts[i].variant].continuous_state_count)();
        let nx = *self.rng.pick(&[
            states,
            states,
            states,
            states,
            0,
            states.saturating_sub(1),
            states + 1,
        ]);
        let mut x = vec![0.0f64; nx];
        match self.rng.below(9) {
            0 => go!(
                "fmi3EnterContinuousTimeMode",
                "",
                fmi3EnterContinuousTimeMode(c)
            ),
            1 => go!("fmi3EnterEventMode", "", fmi3EnterEventMode(c)),
            2 => {
                let now = self.insts[i].now;
                let t = *self
                    .rng
                    .pick(&[now + 1e-3, now + 1e-3, now, now - 1.0, f64::NAN, 1e300]);
                let out = go!("fmi3SetTime", t, fmi3SetTime(c, t));
                if out.1 == OK {
                    self.insts[i].now = t;
                }
                out
            }
            3 => go!(
                "fmi3GetContinuousStates",
                nx,
                fmi3GetContinuousStates(c, x.as_mut_ptr(), nx)
            ),
            4 => {
                let s0 = self.guarded(|| unsafe { fmi3GetContinuousStates(c, x.as_mut_ptr(), nx) });
                for v in x.iter_mut() {
                    if s0 != OK || self.rng.chance(0.1) {
                        // Any value: NaN/Inf and finite states that make a derivative or an
                        // output non-finite are refused (see
                        // regression_a_huge_continuous_state_is_refused_or_keeps_outputs_finite).
                        *v = self.real_value(None);
                    } else {
                        *v += self.rng.range(-1e-3, 1e-3);
                    }
                }
                go!(
                    "fmi3SetContinuousStates",
                    format!("{x:?}"),
                    fmi3SetContinuousStates(c, x.as_ptr(), nx)
                )
            }
            5 | 6 => {
                let out = go!(
                    "fmi3GetContinuousStateDerivatives",
                    nx,
                    fmi3GetContinuousStateDerivatives(c, x.as_mut_ptr(), nx)
                );
                if out.1 == OK && x.iter().any(|v| v.is_nan()) {
                    self.fail(format!(
                        "fmi3GetContinuousStateDerivatives OK with NaN: {x:?}"
                    ));
                }
                out
            }
            7 => {
                let mut n = 99usize;
                let out = go!(
                    "fmi3GetNumberOfContinuousStates",
                    "",
                    fmi3GetNumberOfContinuousStates(c, &mut n)
                );
                if out.1 == OK && n != states {
                    self.fail(format!(
                        "the variant has {states} continuous states, not {n}"
                    ));
                }
                out
            }
            _ => {
                let (mut event, mut term) = (9u8, 9u8);
                go!(
                    "fmi3CompletedIntegratorStep",
                    "",
                    fmi3CompletedIntegratorStep(c, 1, &mut event, &mut term)
                )
            }
        }
    }

    fn do_step3(&mut self, i: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let now = self.insts[i].now;
        let (t, h, no_set) = self.step_args(now);
        let null_out = self.rng.chance(0.03);
        let (mut event, mut term, mut early, mut last) = (9u8, 9u8, 9u8, f64::NAN);
        self.note(format!(
            "#{i} fmi3DoStep({t}, {h}, {no_set}, null outputs {null_out}) [now {now}]"
        ));
        let s = self.guarded(|| unsafe {
            let e: *mut u8 = if null_out { null_mut() } else { &mut event };
            fmi3DoStep(c, t, h, no_set as u8, e, &mut term, &mut early, &mut last)
        });
        if s == OK || s == DISCARD {
            if !last.is_finite() || event != 0 || early != 0 || term != u8::from(s == DISCARD) {
                self.fail(format!(
                    "fmi3DoStep -> {s}: lastSuccessfulTime {last}, eventHandlingNeeded {event}, earlyReturn {early}, terminateSimulation {term}"
                ));
            }
            self.insts[i].now = last;
        }
        if s == DISCARD {
            let has_sink = self.insts[i].sink.is_some();
            let logged = self.insts[i]
                .sink
                .as_ref()
                .is_some_and(|k| k.since(0).iter().any(|r| r.status == DISCARD));
            if has_sink && !logged {
                self.fail("fmi3DoStep returned fmi3Discard without a log line".into());
            }
        }
        ("fmi3DoStep", s)
    }
}

fn now_ms() -> u64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_millis() as u64
}

/// Run seeds from `first` through `api` until `budget` is spent (or `max_seeds` seeds ran).
fn run(
    api: &'static Api,
    first: u64,
    max_seeds: u64,
    calls_per_seed: u64,
    budget: Duration,
) -> (u64, u64, [u64; 5]) {
    let tables = tables();
    let guids = match api.abi {
        Abi::Fmi2 => guids(),
        Abi::Fmi3 => gimbal_fmu::variants::VARIANTS
            .iter()
            .map(|e| {
                let token = CString::new((e.instantiation_token)()).unwrap();
                (e.model_identifier, token)
            })
            .collect(),
    };
    let watch = Arc::new(Watch {
        busy: AtomicBool::new(false),
        started_ms: AtomicU64::new(0),
        what: Mutex::new(String::new()),
        slowest: Mutex::new((0.0, String::new())),
    });
    let limit_ms = env_u64("GIMBAL_FUZZ_CALL_LIMIT", 20 * u64::from(PROFILE_SLOWDOWN)) * 1000;
    {
        let watch = watch.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            if watch.busy.load(Ordering::SeqCst)
                && now_ms() - watch.started_ms.load(Ordering::SeqCst) > limit_ms
            {
                eprintln!(
                    "fuzz: a call ran longer than {} s (hang): {}",
                    limit_ms / 1000,
                    watch.what.lock().unwrap()
                );
                std::process::abort();
            }
        });
    }
    let print = std::env::var("GIMBAL_FUZZ_TRACE").is_ok_and(|v| v == "1");
    let start = Instant::now();
    let (mut calls, mut seeds) = (0u64, 0u64);
    let mut statuses = [0u64; 5];
    let mut by_name: BTreeMap<&'static str, [u64; 5]> = BTreeMap::new();
    let mut seed = first;
    while seeds < max_seeds && (seeds == 0 || start.elapsed() < budget) {
        let mut w = World {
            api,
            rng: Rng::new(seed),
            tables: &tables,
            guids: &guids,
            insts: vec![],
            states: vec![],
            blobs: vec![],
            trace: vec![],
            print,
            calls: 0,
            statuses: [0; 5],
            by_name: BTreeMap::new(),
            watch: watch.clone(),
            seed,
        };
        while w.calls < calls_per_seed {
            w.act();
        }
        w.clear();
        calls += w.calls;
        for (total, n) in statuses.iter_mut().zip(w.statuses) {
            *total += n;
        }
        for (name, counts) in &w.by_name {
            for (total, n) in by_name.entry(*name).or_default().iter_mut().zip(counts) {
                *total += n;
            }
        }
        seeds += 1;
        seed += 1;
        if seeds % 50 == 0 {
            eprintln!(
                "fuzz {:?}: {seeds} seeds, {calls} calls, {:.0} s, statuses {statuses:?}",
                api.abi,
                start.elapsed().as_secs_f64()
            );
        }
    }
    for (name, counts) in &by_name {
        eprintln!(
            "fuzz {:?}: {name:<36} OK/Warning/Discard/Error/Fatal {counts:?}",
            api.abi
        );
    }
    let slowest = watch.slowest.lock().unwrap();
    eprintln!(
        "fuzz {:?}: slowest call {:.3} s: {}",
        api.abi, slowest.0, slowest.1
    );
    (seeds, calls, statuses)
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "single calls take up to a minute unoptimized; tests/run runs it in release (cargo test --release)"
)]
fn random_call_sequences_never_crash_corrupt_or_hang() {
    let budget = Duration::from_secs_f64(
        std::env::var("GIMBAL_FUZZ_SECONDS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(20.0),
    );
    let first = env_u64("GIMBAL_FUZZ_SEED", 1);
    let max_seeds = env_u64("GIMBAL_FUZZ_SEEDS", u64::MAX);
    let per_seed = env_u64("GIMBAL_FUZZ_CALLS", 3000);
    // The budget is shared: half for each ABI, the same seeds through both.
    let only = std::env::var("GIMBAL_FUZZ_ABI").unwrap_or_default();
    for api in [&FMI2, &FMI3] {
        if !only.is_empty() && only != format!("{:?}", api.abi).to_lowercase() {
            continue;
        }
        let t0 = Instant::now();
        let (seeds, calls, statuses) = run(api, first, max_seeds, per_seed, budget / 2);
        eprintln!(
            "fuzz_api {:?}: {seeds} seeds from {first}, {calls} calls in {:.1} s; statuses OK/Warning/Discard/Error/Fatal = {statuses:?}",
            api.abi,
            t0.elapsed().as_secs_f64()
        );
        assert!(calls > 0);
    }
}

/// All Real variables of `f` (panics unless fmi2GetReal says OK).
fn all_reals(f: &Fmu) -> Vec<(&'static str, f64)> {
    let t = &tables()[f.table];
    let reals: Vec<&Var> = t.iter().filter(|v| v.ty == Ty::Real).collect();
    let vrs: Vec<u32> = reals.iter().map(|v| v.vr).collect();
    let (s, x) = f.get_real(&vrs);
    assert_eq!(s, OK);
    reals.iter().map(|v| v.name).zip(x).collect()
}

/// Found by seed 1: `el_T_s = 0` in Initialization Mode made T_fric_el read NaN with fmi2OK
/// (g(0) = T_s/sigma_0 = 0 and LuGre divides by g). T_c and T_s must now be positive.
#[test]
fn regression_zero_friction_torque_is_refused_and_never_nan() {
    let tables = tables();
    for variant in variants_with("el_T_s") {
        let t = &tables[variant];
        let f = Fmu::of(variant, "regression");
        assert_eq!(f.setup(None), OK);
        assert_eq!(f.enter(), OK);
        for name in ["el_T_s", "el_T_c", "az_T_s", "az_T_c"] {
            let n = f.sink.len();
            assert_eq!(f.set_real(&[vr_of(t, name)], &[0.0]), ERROR, "{name} = 0");
            let log = f.sink.since(n);
            assert!(
                log.iter()
                    .any(|r| r.message.contains(name) && r.message.contains("[1e-9, 1000000]")),
                "{log:?}"
            );
        }
        // T_s below T_c (legal until the cross-check at ExitInitializationMode): still finite.
        assert_eq!(f.set_real(&[vr_of(t, "el_T_s")], &[1e-9]), OK);
        for (name, x) in all_reals(&f) {
            assert!(!x.is_nan(), "{name} is NaN");
        }
        assert_eq!(f.exit(), ERROR);
        assert!(f
            .errors()
            .iter()
            .any(|r| r.message.contains("el_T_s") && r.message.contains("el_T_c")));
    }
}

/// Found by seed 2: fmi2DoStep(1000, 1e6) on the controller ran for hours (2e8 samples). A
/// step spanning more than 1e6 controller samples is now refused with fmi2Error at once,
/// the instance unchanged and still able to step.
#[test]
fn regression_a_step_with_too_many_samples_is_refused_at_once() {
    let tables = tables();
    for variant in variants_with("T_sample") {
        let f = Fmu::of(variant, "regression");
        assert_eq!(f.setup(None), OK);
        assert_eq!(
            f.set_real(&[vr_of(&tables[variant], "T_sample")], &[1e-6]),
            OK
        );
        assert_eq!(f.enter(), OK);
        assert_eq!(f.exit(), OK);
        for h in [1e6, 1e300, 1.000_01] {
            let before = f.snapshot();
            let t0 = Instant::now();
            assert_eq!(f.step(0.0, h), ERROR);
            // A watchdog, not a benchmark: refused before any work, in any profile.
            assert!(t0.elapsed() < Duration::from_secs(u64::from(PROFILE_SLOWDOWN)));
            assert_eq!(f.snapshot(), before, "a refused step changed the instance");
        }
        assert!(
            f.errors()
                .iter()
                .any(|r| r.message.contains("controller samples")),
            "{:?}",
            f.errors()
        );
        assert_eq!(f.step(0.0, 1e-3), OK);
    }
}

/// Found by seed 100146 of the long run: with startTime = 1e20 the sample instants
/// 1e20 + k T_sample round together (T_sample = 1000 s is below ulp(1e20) = 16384 s), and the
/// closed loop's per-sample pieces of a doStep made no progress: doStep(1e20, 1e6) never
/// returned. It must return at once.
#[test]
fn regression_a_step_far_from_zero_with_collapsed_sample_times_returns() {
    let tables = tables();
    let f = Fmu::new("GimbalClosedLoop", "regression");
    assert_eq!(
        unsafe { fmi2SetupExperiment(f.c, 0, 0.0, 1e20, 0, 0.0) },
        OK
    );
    assert_eq!(
        f.set_real(&[vr_of(&tables[f.table], "T_sample")], &[1000.0]),
        OK
    );
    assert_eq!(f.enter(), OK);
    assert_eq!(f.exit(), OK);
    let t0 = Instant::now();
    let s = f.step(1e20, 1e6);
    let limit = Duration::from_secs(2 * u64::from(PROFILE_SLOWDOWN));
    assert!(t0.elapsed() < limit, "{:?}", t0.elapsed());
    assert!(s == OK || s == DISCARD, "{s}: {:?}", f.errors());
}

/// Found by seed 2022 of the FMI 3.0 run (fmi3, but the path is the shared instance's
/// SetContinuousStates, fmi2's too): a finite but absurd state such as f64::MIN was accepted
/// with OK, and then the friction torque T_fric_el read NaN (the LuGre terms overflow to
/// inf - inf). Such a state vector is now refused with a message naming the states and the
/// values that are not finite, and the instance keeps its previous states.
#[test]
fn regression_a_huge_continuous_state_is_refused_or_keeps_outputs_finite() {
    let plant = variant("GimbalPlant");
    let token =
        CString::new((gimbal_fmu::variants::VARIANTS[plant].instantiation_token)()).unwrap();
    let sink = Box::<Sink>::default();
    let env: *mut c_void = (&*sink as *const Sink).cast_mut().cast();
    let c = unsafe {
        fmi3InstantiateModelExchange(
            c"regression".as_ptr(),
            token.as_ptr(),
            null(),
            0,
            1,
            env,
            Some(record_logger3),
        )
    };
    assert!(!c.is_null());
    let reals: Vec<u32> = tables()[plant]
        .iter()
        .filter(|v| v.ty == Ty::Real)
        .map(|v| v.vr)
        .collect();
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        // The vector of the finding, then each state alone at f64::MIN with a moving axis.
        let found = [
            -11.895880760828554,
            -0.0009995304461228888,
            -0.00010583977440760178,
            -0.0001228120718833591,
            -0.0001587914761816537,
            0.001078060690713954,
            0.0007549745047130091,
            f64::MIN,
            0.0,
        ];
        let mut cases = vec![found];
        for k in 0..9 {
            let mut x = [1e-3; 9];
            x[k] = f64::MIN;
            cases.push(x);
        }
        let mut before = [0.0; 9];
        assert_eq!(fmi3GetContinuousStates(c, before.as_mut_ptr(), 9), OK);
        assert_eq!(fmi3SetContinuousStates(c, found.as_ptr(), 9), ERROR);
        let mut after = [0.0; 9];
        assert_eq!(fmi3GetContinuousStates(c, after.as_mut_ptr(), 9), OK);
        assert_eq!(before, after, "a refused state vector changes nothing");
        let refusal = sink
            .records
            .lock()
            .unwrap()
            .iter()
            .rfind(|r| r.status == ERROR)
            .map(|r| r.message.clone())
            .expect("the refusal is logged");
        for part in [
            "fmi3SetContinuousStates: the continuous states",
            "x_z_el = -1.797",
            "T_fric_el = NaN",
        ] {
            assert!(refusal.contains(part), "{part:?} in {refusal}");
        }
        for x in cases {
            let s = fmi3SetContinuousStates(c, x.as_ptr(), 9);
            if s == OK {
                let mut out = vec![0.0; reals.len()];
                let g = FMI3.get_reals(c, &reals, &mut out);
                assert!(
                    g != OK || out.iter().all(|v| !v.is_nan()),
                    "states {x:?} accepted, then a Float64 reads NaN: {out:?}"
                );
            } else {
                assert_eq!(s, ERROR);
            }
        }
        fmi3FreeInstance(c);
    }
    drop(sink);
}
