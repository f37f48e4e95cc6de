//! The exported FMI 2.0 and FMI 3.0 functions declared once, as C sees them, for the
//! integration tests (through `common`) and the benches (by `#[path]`). Statuses are plain
//! `i32`, so an out-of-range value is observable; an fmi3Boolean is a `u8`, as this library
//! defines it, so that values other than 0 and 1 can be passed.
#![allow(dead_code, non_snake_case)]

use std::ffi::{c_char, c_void};

// The symbols below are defined in gimbal_fmu's rlib, which every includer links (the
// dev-dependency enables the `fmi3` feature).

pub type Comp = *mut c_void;
pub type State = *mut c_void;

/// `fmi2EventInfo`.
#[repr(C)]
#[derive(Default)]
pub struct EventInfo2 {
    pub new_discrete_states_needed: i32,
    pub terminate_simulation: i32,
    pub nominals_changed: i32,
    pub values_changed: i32,
    pub next_event_time_defined: i32,
    pub next_event_time: f64,
}

/// `fmi3LogMessageCallback`.
pub type Log3 = unsafe extern "C" fn(*mut c_void, i32, *const c_char, *const c_char);

/// `fmi3IntermediateUpdateCallback`.
pub type IntermediateUpdate3 =
    unsafe extern "C" fn(*mut c_void, f64, u8, u8, u8, u8, *mut u8, *mut f64);

/// `fmi2CallbackLogger` as called by this library (always with format "%s" and one string).
/// On x86_64/aarch64 a non-variadic callee receives such a call correctly.
pub type LoggerFn = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    i32,
    *const c_char,
    *const c_char,
    *const c_char,
);

#[repr(C)]
pub struct Callbacks {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, i32)>,
    pub component_environment: *mut c_void,
}

extern "C" {
    pub fn fmi2GetTypesPlatform() -> *const c_char;
    pub fn fmi2GetVersion() -> *const c_char;
    pub fn fmi2SetDebugLogging(c: Comp, on: i32, n: usize, categories: *const *const c_char)
        -> i32;
    pub fn fmi2Instantiate(
        name: *const c_char,
        fmu_type: i32,
        guid: *const c_char,
        resources: *const c_char,
        functions: *const Callbacks,
        visible: i32,
        logging_on: i32,
    ) -> Comp;
    pub fn fmi2FreeInstance(c: Comp);
    pub fn fmi2SetupExperiment(
        c: Comp,
        tol_def: i32,
        tol: f64,
        start: f64,
        stop_def: i32,
        stop: f64,
    ) -> i32;
    pub fn fmi2EnterInitializationMode(c: Comp) -> i32;
    pub fn fmi2ExitInitializationMode(c: Comp) -> i32;
    pub fn fmi2Terminate(c: Comp) -> i32;
    pub fn fmi2Reset(c: Comp) -> i32;
    pub fn fmi2GetReal(c: Comp, vr: *const u32, n: usize, v: *mut f64) -> i32;
    pub fn fmi2GetInteger(c: Comp, vr: *const u32, n: usize, v: *mut i32) -> i32;
    pub fn fmi2GetBoolean(c: Comp, vr: *const u32, n: usize, v: *mut i32) -> i32;
    pub fn fmi2GetString(c: Comp, vr: *const u32, n: usize, v: *mut *const c_char) -> i32;
    pub fn fmi2SetReal(c: Comp, vr: *const u32, n: usize, v: *const f64) -> i32;
    pub fn fmi2SetInteger(c: Comp, vr: *const u32, n: usize, v: *const i32) -> i32;
    pub fn fmi2SetBoolean(c: Comp, vr: *const u32, n: usize, v: *const i32) -> i32;
    pub fn fmi2SetString(c: Comp, vr: *const u32, n: usize, v: *const *const c_char) -> i32;
    pub fn fmi2GetFMUstate(c: Comp, s: *mut State) -> i32;
    pub fn fmi2SetFMUstate(c: Comp, s: State) -> i32;
    pub fn fmi2FreeFMUstate(c: Comp, s: *mut State) -> i32;
    pub fn fmi2SerializedFMUstateSize(c: Comp, s: State, size: *mut usize) -> i32;
    pub fn fmi2SerializeFMUstate(c: Comp, s: State, bytes: *mut c_char, size: usize) -> i32;
    pub fn fmi2DeSerializeFMUstate(
        c: Comp,
        bytes: *const c_char,
        size: usize,
        s: *mut State,
    ) -> i32;
    pub fn fmi2GetDirectionalDerivative(
        c: Comp,
        unknown: *const u32,
        n_unknown: usize,
        known: *const u32,
        n_known: usize,
        dv_known: *const f64,
        dv_unknown: *mut f64,
    ) -> i32;
    pub fn fmi2SetRealInputDerivatives(
        c: Comp,
        vr: *const u32,
        n: usize,
        order: *const i32,
        v: *const f64,
    ) -> i32;
    pub fn fmi2GetRealOutputDerivatives(
        c: Comp,
        vr: *const u32,
        n: usize,
        order: *const i32,
        v: *mut f64,
    ) -> i32;
    pub fn fmi2DoStep(c: Comp, t: f64, h: f64, no_set_prior: i32) -> i32;
    pub fn fmi2CancelStep(c: Comp) -> i32;
    pub fn fmi2GetStatus(c: Comp, kind: i32, v: *mut i32) -> i32;
    pub fn fmi2GetRealStatus(c: Comp, kind: i32, v: *mut f64) -> i32;
    pub fn fmi2GetIntegerStatus(c: Comp, kind: i32, v: *mut i32) -> i32;
    pub fn fmi2GetBooleanStatus(c: Comp, kind: i32, v: *mut i32) -> i32;
    pub fn fmi2GetStringStatus(c: Comp, kind: i32, v: *mut *const c_char) -> i32;
    pub fn fmi2EnterEventMode(c: Comp) -> i32;
    pub fn fmi2NewDiscreteStates(c: Comp, info: *mut EventInfo2) -> i32;
    pub fn fmi2EnterContinuousTimeMode(c: Comp) -> i32;
    pub fn fmi2CompletedIntegratorStep(
        c: Comp,
        no_prior: i32,
        enter: *mut i32,
        term: *mut i32,
    ) -> i32;
    pub fn fmi2SetTime(c: Comp, t: f64) -> i32;
    pub fn fmi2SetContinuousStates(c: Comp, x: *const f64, n: usize) -> i32;
    pub fn fmi2GetContinuousStates(c: Comp, x: *mut f64, n: usize) -> i32;
    pub fn fmi2GetDerivatives(c: Comp, dx: *mut f64, n: usize) -> i32;
    pub fn fmi2GetEventIndicators(c: Comp, z: *mut f64, n: usize) -> i32;
}

extern "C" {
    pub fn fmi3GetVersion() -> *const c_char;
    pub fn fmi3InstantiateCoSimulation(
        name: *const c_char,
        token: *const c_char,
        resources: *const c_char,
        visible: u8,
        logging_on: u8,
        event_mode_used: u8,
        early_return_allowed: u8,
        required: *const u32,
        n_required: usize,
        env: *mut c_void,
        log: Option<Log3>,
        intermediate: Option<IntermediateUpdate3>,
    ) -> Comp;
    pub fn fmi3InstantiateModelExchange(
        name: *const c_char,
        token: *const c_char,
        resources: *const c_char,
        visible: u8,
        logging_on: u8,
        env: *mut c_void,
        log: Option<Log3>,
    ) -> Comp;
    pub fn fmi3FreeInstance(c: Comp);
    pub fn fmi3SetDebugLogging(c: Comp, on: u8, n: usize, categories: *const *const c_char) -> i32;
    pub fn fmi3EnterInitializationMode(
        c: Comp,
        td: u8,
        tol: f64,
        t0: f64,
        sd: u8,
        stop: f64,
    ) -> i32;
    pub fn fmi3ExitInitializationMode(c: Comp) -> i32;
    pub fn fmi3EnterEventMode(c: Comp) -> i32;
    pub fn fmi3EnterStepMode(c: Comp) -> i32;
    pub fn fmi3EnterConfigurationMode(c: Comp) -> i32;
    pub fn fmi3Terminate(c: Comp) -> i32;
    pub fn fmi3Reset(c: Comp) -> i32;
    pub fn fmi3GetFloat64(c: Comp, vr: *const u32, n: usize, v: *mut f64, nv: usize) -> i32;
    pub fn fmi3SetFloat64(c: Comp, vr: *const u32, n: usize, v: *const f64, nv: usize) -> i32;
    pub fn fmi3GetInt32(c: Comp, vr: *const u32, n: usize, v: *mut i32, nv: usize) -> i32;
    pub fn fmi3SetInt32(c: Comp, vr: *const u32, n: usize, v: *const i32, nv: usize) -> i32;
    pub fn fmi3GetBoolean(c: Comp, vr: *const u32, n: usize, v: *mut u8, nv: usize) -> i32;
    pub fn fmi3SetBoolean(c: Comp, vr: *const u32, n: usize, v: *const u8, nv: usize) -> i32;
    pub fn fmi3GetUInt64(c: Comp, vr: *const u32, n: usize, v: *mut u64, nv: usize) -> i32;
    pub fn fmi3SetString(
        c: Comp,
        vr: *const u32,
        n: usize,
        v: *const *const c_char,
        nv: usize,
    ) -> i32;
    pub fn fmi3GetFMUState(c: Comp, s: *mut State) -> i32;
    pub fn fmi3SetFMUState(c: Comp, s: State) -> i32;
    pub fn fmi3FreeFMUState(c: Comp, s: *mut State) -> i32;
    pub fn fmi3SerializedFMUStateSize(c: Comp, s: State, size: *mut usize) -> i32;
    pub fn fmi3SerializeFMUState(c: Comp, s: State, bytes: *mut u8, size: usize) -> i32;
    pub fn fmi3DeserializeFMUState(c: Comp, bytes: *const u8, size: usize, s: *mut State) -> i32;
    pub fn fmi3GetDirectionalDerivative(
        c: Comp,
        unknowns: *const u32,
        n_unknowns: usize,
        knowns: *const u32,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize,
    ) -> i32;
    pub fn fmi3GetAdjointDerivative(
        c: Comp,
        unknowns: *const u32,
        n_unknowns: usize,
        knowns: *const u32,
        n_knowns: usize,
        seed: *const f64,
        n_seed: usize,
        sensitivity: *mut f64,
        n_sensitivity: usize,
    ) -> i32;
    pub fn fmi3UpdateDiscreteStates(
        c: Comp,
        need_update: *mut u8,
        terminate: *mut u8,
        nominals_changed: *mut u8,
        values_changed: *mut u8,
        next_defined: *mut u8,
        next_time: *mut f64,
    ) -> i32;
    pub fn fmi3EnterContinuousTimeMode(c: Comp) -> i32;
    pub fn fmi3CompletedIntegratorStep(
        c: Comp,
        no_set: u8,
        event: *mut u8,
        terminate: *mut u8,
    ) -> i32;
    pub fn fmi3SetTime(c: Comp, t: f64) -> i32;
    pub fn fmi3SetContinuousStates(c: Comp, x: *const f64, n: usize) -> i32;
    pub fn fmi3GetContinuousStates(c: Comp, x: *mut f64, n: usize) -> i32;
    pub fn fmi3GetEventIndicators(c: Comp, z: *mut f64, n: usize) -> i32;
    pub fn fmi3GetContinuousStateDerivatives(c: Comp, dx: *mut f64, n: usize) -> i32;
    pub fn fmi3GetNumberOfContinuousStates(c: Comp, n: *mut usize) -> i32;
    pub fn fmi3DoStep(
        c: Comp,
        t: f64,
        h: f64,
        no_set_prior: u8,
        event: *mut u8,
        terminate: *mut u8,
        early: *mut u8,
        last: *mut f64,
    ) -> i32;
    pub fn fmi3EvaluateDiscreteStates(c: Comp) -> i32;
    pub fn fmi3GetVariableDependencies(
        c: Comp,
        dependent: u32,
        element_indices_of_dependent: *mut usize,
        independents: *mut u32,
        element_indices_of_independents: *mut usize,
        dependency_kinds: *mut i32,
        n: usize,
    ) -> i32;
}
