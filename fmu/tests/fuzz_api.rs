//! A seeded random-sequence fuzzer over the exported C API (runs on stable, no dependency).
//!
//! Random sequences of every fmi2 function with random arguments: NULL pointers, unknown value
//! references, wrong types, NaN/Inf/huge values, zero/negative/huge steps, out-of-order calls,
//! FMU states and serialized blobs cut, flipped or from another variant, the three real GUIDs
//! and wrong ones. Properties checked after every call:
//! - the process does not crash or abort, and no call runs longer than the watchdog limit;
//! - every call returns a valid fmi2Status (0..=4), and no panic reached the boundary;
//! - a call that returned fmi2Error logged an error (instances with a logger), and left the
//!   instance as it was (serialized FMU state equal before and after), except the two calls
//!   documented to move to state Error (ExitInitializationMode's cross-checks, a failed step);
//! - after a call that returned fmi2OK, no Real variable reads NaN;
//! - after fmi2Discard, fmi2LastSuccessfulTime and fmi2Terminated are answered.
//!
//! Environment: GIMBAL_FUZZ_SECONDS (total budget, default 20), GIMBAL_FUZZ_SEED (first seed,
//! default 1), GIMBAL_FUZZ_SEEDS (only that many seeds), GIMBAL_FUZZ_CALLS (calls per seed,
//! default 3000), GIMBAL_FUZZ_TRACE=1 (print every call before making it: to replay a crash),
//! GIMBAL_FUZZ_CALL_LIMIT (watchdog seconds per call, default 20, times PROFILE_SLOWDOWN in the
//! debug profile).

mod common;

use common::*;
use std::ffi::{c_char, CString};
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
}

struct World<'a> {
    rng: Rng,
    tables: &'a [Vec<Var>],
    guids: &'a [(&'static str, CString)],
    insts: Vec<Inst>,
    /// FMU states with the variant of the instance that made them.
    states: Vec<(State, usize)>,
    blobs: Vec<(Vec<u8>, usize)>,
    trace: Vec<String>,
    print: bool,
    calls: u64,
    statuses: [u64; 5],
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
        // fmi2ModelExchange (0) is accepted by the variants that declare it (the plant).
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
            self.insts.push(Inst { c, sink, variant });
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
            return self.instantiate();
        }
        if roll < 6 {
            return self.free_instance();
        }
        if roll < 7 {
            let p = self.guarded(|| unsafe { (fmi2GetTypesPlatform(), fmi2GetVersion()) });
            assert!(!p.0.is_null() && !p.1.is_null());
            return;
        }
        let Some(i) = self.target() else {
            return self.null_call();
        };
        // A quarter of the time, a well-ordered burst (reset, setup, init, set, exit, steps) so
        // the deep states are reached as often as the illegal orders.
        let script: &[usize] = if self.rng.chance(0.25) {
            &[
                17, 3, 8, 18, 18, 12, 42, 42, 42, 42, 42, 42, 18, 42, 42, 66, 42,
            ]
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
        let before = snapshot(c);
        let logged = self.insts[i].sink.as_ref().map(|s| s.len());
        let (name, status) = self.call_on(i, variant, forced);
        if !(0..=4).contains(&status) {
            self.fail(format!("{name} returned {status}, not an fmi2Status"));
        }
        self.statuses[status as usize] += 1;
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
            let state_change_documented =
                matches!(name, "fmi2ExitInitializationMode" | "fmi2DoStep")
                    && (!has_sink || new.iter().any(|r| r.message.contains("now in state Error")));
            if !state_change_documented && snapshot(c) != before {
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
        let s =
            self.guarded(|| unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) });
        if s == OK {
            if let Some(k) = out.iter().position(|x| x.is_nan()) {
                let var = &self.tables[self.insts[i].variant]
                    .iter()
                    .find(|v| v.vr == vrs[k])
                    .unwrap()
                    .name;
                self.fail(format!("after {after} returned fmi2OK, '{var}' reads NaN"));
            }
        }
    }

    fn free_instance(&mut self) {
        if self.insts.is_empty() || self.rng.chance(0.1) {
            self.note("fmi2FreeInstance(NULL)".into());
            self.guarded(|| unsafe { fmi2FreeInstance(null_mut()) });
            return;
        }
        let k = self.rng.below(self.insts.len());
        let inst = self.insts.swap_remove(k);
        self.note(format!("fmi2FreeInstance(#{k})"));
        self.guarded(|| unsafe { fmi2FreeInstance(inst.c) });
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
            66..=71 => {
                // fmi2GetFMUstate into a new slot, an existing one, or NULL.
                let k = self.rng.below(10);
                if k == 0 {
                    go!("fmi2GetFMUstate", "NULL", fmi2GetFMUstate(c, null_mut()))
                } else if k < 4 && !self.states.is_empty() {
                    let j = self.rng.below(self.states.len());
                    let slot: *mut State = &mut self.states[j].0;
                    let out = go!(
                        "fmi2GetFMUstate",
                        format!("reuse state {j}"),
                        fmi2GetFMUstate(c, slot)
                    );
                    if out.1 == OK {
                        self.states[j].1 = variant;
                    }
                    out
                } else {
                    let mut s: State = null_mut();
                    let out = go!("fmi2GetFMUstate", "new", fmi2GetFMUstate(c, &mut s));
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
                    go!("fmi2SetFMUstate", "NULL", fmi2SetFMUstate(c, null_mut()))
                } else {
                    let j = self.rng.below(self.states.len());
                    let s = self.states[j];
                    go!(
                        "fmi2SetFMUstate",
                        format!("state {j} of variant {}", s.1),
                        fmi2SetFMUstate(c, s.0)
                    )
                }
            }
            76..=77 => {
                if self.states.is_empty() || self.rng.chance(0.2) {
                    let mut s: State = null_mut();
                    if self.rng.chance(0.5) {
                        go!("fmi2FreeFMUstate", "NULL", fmi2FreeFMUstate(c, null_mut()))
                    } else {
                        go!(
                            "fmi2FreeFMUstate",
                            "slot holding NULL",
                            fmi2FreeFMUstate(c, &mut s)
                        )
                    }
                } else {
                    let j = self.rng.below(self.states.len());
                    let mut s = self.states.swap_remove(j).0;
                    let out = go!(
                        "fmi2FreeFMUstate",
                        format!("state {j}"),
                        fmi2FreeFMUstate(c, &mut s)
                    );
                    assert!(s.is_null(), "fmi2FreeFMUstate left the slot non-NULL");
                    out
                }
            }
            78..=85 => self.serialize(i, variant),
            86..=91 => self.deserialize(i),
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
        let no_set = r.below(2) as i32;
        self.note(format!("#{i} fmi2DoStep({t}, {h}, {no_set}) [now {now}]"));
        let s = self.guarded(|| unsafe { fmi2DoStep(c, t, h, no_set) });
        ("fmi2DoStep", s)
    }

    fn serialize(&mut self, i: usize, variant: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
        let state = if self.states.is_empty() || self.rng.chance(0.05) {
            (null_mut(), variant)
        } else {
            self.states[self.rng.below(self.states.len())]
        };
        let mut size = 0usize;
        if self.rng.chance(0.3) {
            let null_size = self.rng.chance(0.1);
            self.note(format!(
                "#{i} fmi2SerializedFMUstateSize(state of {}, null size {null_size})",
                state.1
            ));
            let p: *mut usize = if null_size { null_mut() } else { &mut size };
            let s = self.guarded(|| unsafe { fmi2SerializedFMUstateSize(c, state.0, p) });
            return ("fmi2SerializedFMUstateSize", s);
        }
        let s0 = self.guarded(|| unsafe { fmi2SerializedFMUstateSize(c, state.0, &mut size) });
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
            "#{i} fmi2SerializeFMUstate(state of {}, len {len} of {size}, null {null_buf})",
            state.1
        ));
        let s = self.guarded(|| unsafe { fmi2SerializeFMUstate(c, state.0, p, len) });
        if s == OK && len >= size && s0 == OK {
            buf.truncate(size);
            self.blobs.push((buf, state.1));
            if self.blobs.len() > 30 {
                self.blobs.remove(0);
            }
        }
        ("fmi2SerializeFMUstate", s)
    }

    fn deserialize(&mut self, i: usize) -> (&'static str, i32) {
        let c = self.insts[i].c;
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
        self.note(format!("#{i} fmi2DeSerializeFMUstate(blob of {from}, {} bytes, mutation {how}, existing {into_existing})", blob.len()));
        if into_existing {
            let j = self.rng.below(self.states.len());
            let slot: *mut State = &mut self.states[j].0;
            let s = self.guarded(|| unsafe { fmi2DeSerializeFMUstate(c, p, blob.len(), slot) });
            if s == OK {
                self.states[j].1 = self.insts[i].variant;
            }
            ("fmi2DeSerializeFMUstate", s)
        } else {
            let mut st: State = null_mut();
            let null_slot = self.rng.chance(0.03);
            let slot: *mut State = if null_slot { null_mut() } else { &mut st };
            let s = self.guarded(|| unsafe { fmi2DeSerializeFMUstate(c, p, blob.len(), slot) });
            if !st.is_null() {
                self.states.push((st, self.insts[i].variant));
            }
            if s == OK && from != self.insts[i].variant && how >= 4 {
                self.fail(format!(
                    "a blob of variant {from} was accepted by variant {}",
                    self.insts[i].variant
                ));
            }
            ("fmi2DeSerializeFMUstate", s)
        }
    }

    /// Free every state and instance.
    fn clear(&mut self) {
        let tmp = Fmu::of(0, "cleanup");
        for (mut s, _) in std::mem::take(&mut self.states) {
            assert_eq!(unsafe { fmi2FreeFMUstate(tmp.c, &mut s) }, OK);
        }
        for inst in std::mem::take(&mut self.insts) {
            unsafe { fmi2FreeInstance(inst.c) };
        }
        self.blobs.clear();
    }
}

fn now_ms() -> u64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_millis() as u64
}

/// Run seeds from `first` until `budget` is spent (or `max_seeds` seeds ran).
fn run(first: u64, max_seeds: u64, calls_per_seed: u64, budget: Duration) -> (u64, u64, [u64; 5]) {
    let tables = tables();
    let guids = guids();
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
    let mut seed = first;
    while seeds < max_seeds && (seeds == 0 || start.elapsed() < budget) {
        let mut w = World {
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
        seeds += 1;
        seed += 1;
        if seeds % 50 == 0 {
            eprintln!(
                "fuzz: {seeds} seeds, {calls} calls, {:.0} s, statuses {statuses:?}",
                start.elapsed().as_secs_f64()
            );
        }
    }
    let slowest = watch.slowest.lock().unwrap();
    eprintln!("fuzz: slowest call {:.3} s: {}", slowest.0, slowest.1);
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
    let t0 = Instant::now();
    let (seeds, calls, statuses) = run(first, max_seeds, per_seed, budget);
    eprintln!(
        "fuzz_api: {seeds} seeds from {first}, {calls} calls in {:.1} s; statuses OK/Warning/Discard/Error/Fatal = {statuses:?}",
        t0.elapsed().as_secs_f64()
    );
    assert!(calls > 0);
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
