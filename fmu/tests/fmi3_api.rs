//! The FMI 3.0 C API as an importer sees it (the symbols are exported with the `fmi3` feature,
//! which the dev-dependency turns on): lifecycle of every variant, the FMI 3.0 run equal to the
//! FMI 2.0 one bit for bit, and illegal calls refused with fmi3Error and a message that names
//! the FMI 3.0 function (never an fmi2 one), NULL instances and NULL arguments included.
#![allow(non_snake_case)]

mod common;

use common::*;
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use gimbal_fmu::variants::VARIANTS;

type Inst = Comp;

/// Messages per instance environment (an index into this list).
static LOGS: Mutex<Vec<Vec<(i32, String, String)>>> = Mutex::new(Vec::new());

unsafe extern "C" fn log3(
    env: *mut c_void,
    status: i32,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    let mut logs = LOGS.lock().unwrap();
    let i = env as usize;
    logs[i].push((status, text(category), text(message)));
}

fn new_env() -> *mut c_void {
    let mut logs = LOGS.lock().unwrap();
    logs.push(Vec::new());
    (logs.len() - 1) as *mut c_void
}

fn messages(env: *mut c_void) -> Vec<(i32, String, String)> {
    LOGS.lock().unwrap()[env as usize].clone()
}

fn token(id: &str) -> CString {
    let entry = VARIANTS.iter().find(|e| e.model_identifier == id).unwrap();
    CString::new((entry.instantiation_token)()).unwrap()
}

fn cs(id: &str, env: *mut c_void) -> Inst {
    let token = token(id);
    unsafe {
        fmi3InstantiateCoSimulation(
            c"inst".as_ptr(),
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

fn do_step(c: Inst, t: f64, h: f64) -> (i32, bool, bool, bool, f64) {
    let (mut e, mut term, mut early, mut last) = (1, 1, 1, -1.0);
    let st = unsafe { fmi3DoStep(c, t, h, 1, &mut e, &mut term, &mut early, &mut last) };
    (st, e != 0, term != 0, early != 0, last)
}

fn vr(id: &str, name: &str) -> u32 {
    vr_of(&tables()[variant(id)], name)
}

#[test]
fn version_and_null_instances() {
    assert_eq!(unsafe { CStr::from_ptr(fmi3GetVersion()) }, c"3.0");
    let mut x = 0.0;
    unsafe {
        assert_eq!(fmi3ExitInitializationMode(null_mut()), ERROR);
        assert_eq!(fmi3GetFloat64(null_mut(), &0, 1, &mut x, 1), ERROR);
        assert_eq!(do_step(null_mut(), 0.0, 1.0).0, ERROR);
        fmi3FreeInstance(null_mut());
    }
}

#[test]
fn every_variant_runs_the_fmi3_lifecycle_like_fmi2() {
    for entry in VARIANTS {
        let id = entry.model_identifier;
        let env = new_env();
        let c = cs(id, env);
        assert!(!c.is_null(), "{id}: {:?}", messages(env));
        let outputs: Vec<u32> = tables()[variant(id)]
            .iter()
            .filter(|v| v.causality == gimbal_fmu::variant::Causality::Output && v.ty == Ty::Real)
            .map(|v| v.vr)
            .collect();
        let f2 = Fmu::new(id, "two");
        assert_eq!(f2.setup(Some(1.0)), OK);
        assert_eq!((f2.enter(), f2.exit()), (OK, OK));
        unsafe {
            assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), OK);
            assert_eq!(fmi3ExitInitializationMode(c), OK);
        }
        let mut state = null_mut();
        for k in 0..40 {
            let (t, h) = (k as f64 * 5e-3, 5e-3);
            if k == 20 {
                assert_eq!(unsafe { fmi3GetFMUState(c, &mut state) }, OK);
            }
            assert_eq!(f2.step(t, h), OK);
            assert_eq!(do_step(c, t, h), (OK, false, false, false, t + h), "{id}");
            let (st, want) = f2.get_real(&outputs);
            let mut got = vec![0.0; outputs.len()];
            let st3 = unsafe {
                fmi3GetFloat64(
                    c,
                    outputs.as_ptr(),
                    outputs.len(),
                    got.as_mut_ptr(),
                    got.len(),
                )
            };
            assert_eq!((st, st3), (OK, OK));
            assert_eq!(
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{id} at step {k}"
            );
        }
        unsafe {
            assert_eq!(fmi3SetFMUState(c, state), OK);
            assert_eq!(do_step(c, 0.1, 5e-3).0, OK, "{id}: resumed at t = 0.1");
            assert_eq!(fmi3FreeFMUState(c, &mut state), OK);
            assert!(state.is_null());
            assert_eq!(fmi3Terminate(c), OK);
            assert_eq!(fmi3Reset(c), OK);
            assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
            fmi3FreeInstance(c);
        }
        assert!(
            messages(env).iter().all(|(st, _, _)| *st == OK),
            "{id}: {:?}",
            messages(env)
        );
    }
}

/// Each illegal call returns fmi3Error, changes nothing, and logs one error naming the FMI 3.0
/// function it was.
#[test]
fn illegal_calls_are_refused_in_fmi3_terms() {
    let id = "GimbalClosedLoop";
    let env = new_env();
    let c = cs(id, env);
    let omega = vr(id, "omega_el");
    let ff = vr(id, "ff_mode");
    // Out-arguments the refused calls must not write; raw pointers so the closures are Fn.
    let (mut x, mut b, mut u, mut i) = ([0.0; 2], [0u8; 6], [0u64; 1], [0i32; 1]);
    let (mut n, mut t) = (0usize, 0.0);
    let (x, b, u, i) = (
        x.as_mut_ptr(),
        b.as_mut_ptr(),
        u.as_mut_ptr(),
        i.as_mut_ptr(),
    );
    let (n, t): (*mut usize, *mut f64) = (&mut n, &mut t);
    let s = c"x".as_ptr();
    let flag = |k: usize| unsafe { b.add(k) };
    type Case<'a> = (&'a str, Box<dyn Fn() -> i32 + 'a>);
    let before_init: Vec<Case> = vec![
        (
            "fmi3DoStep: not allowed in state Instantiated",
            Box::new(|| do_step(c, 0.0, 1e-3).0),
        ),
        (
            "fmi3GetFloat64: not allowed",
            Box::new(|| unsafe { fmi3GetFloat64(c, &omega, 1, x, 1) }),
        ),
        (
            "fmi3ExitInitializationMode: not allowed",
            Box::new(|| unsafe { fmi3ExitInitializationMode(c) }),
        ),
        (
            "fmi3EnterInitializationMode: startTime NaN",
            Box::new(|| unsafe { fmi3EnterInitializationMode(c, 0, 0.0, f64::NAN, 0, 0.0) }),
        ),
        (
            "fmi3EnterInitializationMode: tolerance -1",
            Box::new(|| unsafe { fmi3EnterInitializationMode(c, 1, -1.0, 0.0, 0, 0.0) }),
        ),
        (
            "fmi3SetFloat64: value NaN",
            Box::new(|| unsafe { fmi3SetFloat64(c, &vr(id, "el_K_p"), 1, &f64::NAN, 1) }),
        ),
        (
            "fmi3SetFloat64: 'omega_el' is an output",
            Box::new(|| unsafe { fmi3SetFloat64(c, &omega, 1, &1.0, 1) }),
        ),
        (
            "fmi3SetFloat64: valueReferences or values is NULL",
            Box::new(|| unsafe { fmi3SetFloat64(c, &omega, 1, null(), 1) }),
        ),
    ];
    let running: Vec<Case> = vec![
        ("fmi3GetFloat64: nValues = 2", Box::new(|| unsafe { fmi3GetFloat64(c, &omega, 1, x, 2) })),
        ("fmi3GetInt32: value reference", Box::new(|| unsafe { fmi3GetInt32(c, &omega, 1, i, 1) })),
        ("fmi3GetBoolean: value reference", Box::new(|| unsafe { fmi3GetBoolean(c, &ff, 1, b, 1) })),
        ("fmi3GetUInt64: this FMU has no UInt64 variables", Box::new(|| unsafe { fmi3GetUInt64(c, &ff, 1, u, 1) })),
        ("fmi3SetString: this FMU has no String variables", Box::new(|| unsafe { fmi3SetString(c, &ff, 1, &s, 1) })),
        ("fmi3GetFloat64: unknown value reference 9999", Box::new(|| unsafe { fmi3GetFloat64(c, &9999, 1, x, 1) })),
        ("fmi3SetFloat64: value reference 0 is the independent variable 'time', it is set only by", Box::new(|| unsafe { fmi3SetFloat64(c, &0, 1, &1.0, 1) })),
        ("fmi3GetInt32: value reference 0 is the independent variable 'time', a Float64 variable", Box::new(|| unsafe { fmi3GetInt32(c, &0, 1, i, 1) })),
        ("fmi3EnterEventMode: this FMU's Co-Simulation interface has no Event Mode", Box::new(|| unsafe { fmi3EnterEventMode(c) })),
        ("fmi3UpdateDiscreteStates: this FMU's Co-Simulation interface has no Event Mode", Box::new(|| unsafe { fmi3UpdateDiscreteStates(c, flag(0), flag(1), flag(2), flag(3), flag(4), t) })),
        ("fmi3EnterContinuousTimeMode: a Model Exchange function", Box::new(|| unsafe { fmi3EnterContinuousTimeMode(c) })),
        ("fmi3GetNumberOfContinuousStates: a Model Exchange function", Box::new(|| unsafe { fmi3GetNumberOfContinuousStates(c, n) })),
        ("fmi3SetTime: a Model Exchange function", Box::new(|| unsafe { fmi3SetTime(c, 1.0) })),
        ("fmi3GetVariableDependencies: not supported", Box::new(|| unsafe { fmi3GetVariableDependencies(c, omega, null_mut(), null_mut(), null_mut(), null_mut(), 0) })),
        ("fmi3SetFloat64: 'omega_el_0' is a fixed parameter: it can be set only before fmi3ExitInitializationMode", Box::new(|| unsafe { fmi3SetFloat64(c, &vr(id, "omega_el_0"), 1, &0.1, 1) })),
        ("fmi3DoStep: communicationStepSize -1", Box::new(|| do_step(c, 0.0, -1.0).0)),
        ("fmi3DoStep: currentCommunicationPoint 1", Box::new(|| do_step(c, 1.0, 1e-3).0)),
        ("fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL", Box::new(|| unsafe { fmi3DoStep(c, 0.0, 1e-3, 1, null_mut(), null_mut(), null_mut(), null_mut()) })),
        ("fmi3GetFMUState: FMUState is NULL", Box::new(|| unsafe { fmi3GetFMUState(c, null_mut()) })),
        ("fmi3EnterInitializationMode: not allowed in state StepMode", Box::new(|| unsafe { fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0) })),
    ];
    let check = |cases: &[Case]| {
        for (want, call) in cases {
            let before = messages(env).len();
            let snapshot = snapshot3(c);
            assert_eq!(call(), ERROR, "{want}");
            assert_eq!(snapshot3(c), snapshot, "{want}: the instance changed");
            let new: Vec<_> = messages(env).split_off(before);
            assert!(
                new.iter().any(|(st, cat, m)| *st == ERROR
                    && cat == "logStatusError"
                    && m.starts_with(want)),
                "{want}: got {new:?}"
            );
            assert!(new.iter().all(|(_, _, m)| !m.contains("fmi2")), "{new:?}");
        }
    };
    check(&before_init);
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
    }
    check(&running);
    assert_eq!(do_step(c, 0.0, 1e-3).0, OK);
    unsafe { fmi3FreeInstance(c) };
}

/// The instance's dynamic state as the FMU serializes it (through FMI 3.0's own functions).
fn snapshot3(c: Inst) -> Vec<u8> {
    let mut state = null_mut();
    let mut size = 0;
    unsafe {
        assert_eq!(fmi3GetFMUState(c, &mut state), OK);
        assert_eq!(fmi3SerializedFMUStateSize(c, state, &mut size), OK);
        let mut bytes = vec![0; size];
        assert_eq!(
            fmi3SerializeFMUState(c, state, bytes.as_mut_ptr(), size),
            OK
        );
        assert_eq!(fmi3FreeFMUState(c, &mut state), OK);
        bytes
    }
}

#[test]
fn instantiation_refuses_wrong_tokens_interfaces_and_event_mode() {
    let env = new_env();
    let guid = CString::new((VARIANTS[0].guid)()).unwrap();
    let bad = |token: &CStr, event: bool| unsafe {
        fmi3InstantiateCoSimulation(
            c"x".as_ptr(),
            token.as_ptr(),
            null(),
            0,
            0,
            u8::from(event),
            0,
            null(),
            0,
            env,
            Some(log3),
            None,
        )
    };
    assert!(bad(c"{nope}", false).is_null());
    assert!(bad(&guid, false).is_null());
    assert!(bad(&token("GimbalPlant"), true).is_null());
    let me = |id: &str| unsafe {
        fmi3InstantiateModelExchange(
            c"x".as_ptr(),
            token(id).as_ptr(),
            null(),
            0,
            0,
            env,
            Some(log3),
        )
    };
    let log: Vec<String> = messages(env).into_iter().map(|(_, _, m)| m).collect();
    assert!(
        log[0].contains("unknown instantiationToken '{nope}'"),
        "{log:?}"
    );
    assert!(log[1].contains("is the FMI 2.0 GUID of"), "{log:?}");
    assert!(log[2].contains("hasEventMode"), "{log:?}");
    // Every FMU offers Model Exchange; the controller has no continuous states, only time
    // events.
    let c = me("GimbalController");
    assert!(!c.is_null());
    let mut n = 1;
    unsafe {
        assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut n), OK);
        assert_eq!(n, 0);
        fmi3FreeInstance(c);
    }
    // Model Exchange of the plant: Event Mode after initialization, then continuous time.
    let c = me("GimbalPlant");
    assert!(!c.is_null());
    let (mut a, mut b, mut d, mut e, mut f, mut t) = (1, 1, 1, 1, 1, 1.0);
    let mut n = 0;
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        assert_eq!(
            fmi3UpdateDiscreteStates(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut t),
            OK
        );
        assert_eq!((a, b, d, e, f), (0, 0, 0, 0, 0), "no time events");
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut n), OK);
        assert_eq!(n, 9);
        let mut dx = vec![0.0; n];
        assert_eq!(fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), n), OK);
        assert!(dx.iter().all(|x| x.is_finite()));
        assert_eq!(
            do_step(c, 0.0, 1e-3).0,
            ERROR,
            "no fmi3DoStep in Model Exchange"
        );
        fmi3FreeInstance(c);
    }
}

#[test]
fn no_variable_table_uses_the_value_reference_of_time() {
    for (entry, table) in VARIANTS.iter().zip(tables()) {
        assert!(
            table.iter().all(|v| v.vr != 0),
            "{}: value reference 0 is FMI 3.0's independent variable 'time' (xml3::TIME_VALUE_REFERENCE)",
            entry.model_identifier
        );
        let xml = (entry.model_description_fmi3)();
        let time = "<Float64 name=\"time\" valueReference=\"0\" description=\"Simulation time\" causality=\"independent\" variability=\"continuous\"/>";
        assert!(xml.contains(time), "{}: {xml}", entry.model_identifier);
        assert_eq!(xml.matches("valueReference=\"0\"").count(), 1);
    }
}

/// `time` (value reference 0) read alone and among other variables, with `x` read beside it.
fn read_time(c: Inst, other: u32) -> (f64, f64) {
    let (mut alone, mut both) = (f64::NAN, [f64::NAN; 3]);
    unsafe {
        assert_eq!(fmi3GetFloat64(c, &0, 1, &mut alone, 1), OK);
        assert_eq!(
            fmi3GetFloat64(c, [other, 0, other].as_ptr(), 3, both.as_mut_ptr(), 3),
            OK
        );
    }
    assert_eq!(both[1], alone, "time read alone and among other variables");
    assert_eq!(both[0], both[2]);
    (alone, both[0])
}

/// FMI 3.0 forbids setting the independent variable, not reading it: fmi3GetFloat64 of value
/// reference 0 is the start time in Initialization Mode, the end of the last successful step
/// under Co-Simulation and the last fmi3SetTime under Model Exchange.
#[test]
fn the_independent_variable_reads_the_instance_time() {
    let env = new_env();
    let c = cs("GimbalClosedLoop", env);
    let omega = vr("GimbalClosedLoop", "omega_el");
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.25, 0, 0.0), OK);
        assert_eq!(read_time(c, omega).0, 0.25);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        assert_eq!(read_time(c, omega).0, 0.25);
        let (status, .., last) = do_step(c, 0.25, 0.125);
        assert_eq!((status, last), (OK, 0.375));
        assert_eq!(read_time(c, omega).0, 0.375);
        assert_eq!(
            fmi3SetFloat64(c, &0, 1, &1.0, 1),
            ERROR,
            "time is never set"
        );
        assert_eq!(read_time(c, omega).0, 0.375);
        fmi3FreeInstance(c);
    }
    let token = token("GimbalPlant");
    let c = unsafe {
        fmi3InstantiateModelExchange(
            c"me".as_ptr(),
            token.as_ptr(),
            null(),
            0,
            0,
            env,
            Some(log3),
        )
    };
    let psi = vr("GimbalPlant", "psi");
    let mut flags = [0u8; 5];
    let mut next = 0.0;
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, -1.5, 0, 0.0), OK);
        assert_eq!(read_time(c, psi).0, -1.5);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        let [a, b, d, e, f] = &mut flags;
        assert_eq!(fmi3UpdateDiscreteStates(c, a, b, d, e, f, &mut next), OK);
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        for t in [-1.25, 0.5, 2.0] {
            assert_eq!(fmi3SetTime(c, t), OK);
            assert_eq!(read_time(c, psi).0, t);
        }
        fmi3FreeInstance(c);
    }
    let refused: Vec<String> = messages(env)
        .into_iter()
        .filter(|(status, ..)| *status == ERROR)
        .map(|(.., m)| m)
        .collect();
    assert_eq!(refused.len(), 1, "{refused:?}");
    assert!(
        refused[0]
            .starts_with("fmi3SetFloat64: value reference 0 is the independent variable 'time'"),
        "{refused:?}"
    );
}
