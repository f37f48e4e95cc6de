//! Shared by the integration tests: the exported FMI functions ([`ffi`]), a logger that records
//! every message per instance, the variable tables, and a small deterministic PRNG.
#![allow(dead_code, non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

mod ffi;
pub use ffi::*;

use gimbal_fmu::variant::{Causality, Variability};
use gimbal_fmu::variants::VARIANTS;

pub const OK: i32 = 0;
pub const WARNING: i32 = 1;
pub const DISCARD: i32 = 2;
pub const ERROR: i32 = 3;
pub const FATAL: i32 = 4;

pub const LAST_SUCCESSFUL_TIME: i32 = 2;
pub const TERMINATED: i32 = 3;

/// One delivered log message.
#[derive(Clone, Debug)]
pub struct Record {
    pub instance: String,
    pub status: i32,
    pub category: String,
    pub message: String,
}

/// What the logger files messages under: the componentEnvironment of one instance.
#[derive(Default)]
pub struct Sink {
    pub records: Mutex<Vec<Record>>,
}

impl Sink {
    pub fn len(&self) -> usize {
        self.records.lock().unwrap().len()
    }
    pub fn since(&self, n: usize) -> Vec<Record> {
        self.records.lock().unwrap()[n..].to_vec()
    }
    pub fn clear(&self) {
        self.records.lock().unwrap().clear()
    }
}

unsafe fn text(p: *const c_char) -> Option<String> {
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// The logger: checks the arguments the library must never get wrong and files the message.
pub unsafe extern "C" fn record_logger(
    env: *mut c_void,
    name: *const c_char,
    status: i32,
    category: *const c_char,
    fmt: *const c_char,
    arg: *const c_char,
) {
    let (name, category, fmt, arg) = unsafe { (text(name), text(category), text(fmt), text(arg)) };
    assert!(
        !env.is_null(),
        "logger called with a NULL componentEnvironment"
    );
    assert_eq!(fmt.as_deref(), Some("%s"), "the format must be \"%s\"");
    let record = Record {
        instance: name.expect("logger called with a NULL instanceName"),
        status,
        category: category.expect("logger called with a NULL category"),
        message: arg.expect("logger called with a NULL message"),
    };
    let sink = unsafe { &*env.cast::<Sink>() };
    sink.records.lock().unwrap().push(record);
}

/// The three variants' GUIDs and model identifiers, in `VARIANTS` order.
pub fn guids() -> Vec<(&'static str, CString)> {
    VARIANTS
        .iter()
        .map(|e| (e.model_identifier, CString::new((e.guid)()).unwrap()))
        .collect()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    Real,
    Integer,
    Boolean,
}

/// One row of a variable table, without the accessors.
#[derive(Clone, Debug)]
pub struct Var {
    pub name: &'static str,
    pub vr: u32,
    pub ty: Ty,
    pub causality: Causality,
    pub variability: Variability,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// The table of `VARIANTS[variant]`, from its type-erased summary.
fn table(variant: usize) -> Vec<Var> {
    (VARIANTS[variant].variables)()
        .into_iter()
        .map(|v| Var {
            name: v.name,
            vr: v.value_reference,
            ty: match v.type_name {
                "Real" => Ty::Real,
                "Integer" => Ty::Integer,
                "Boolean" => Ty::Boolean,
                t => panic!("{}: unknown type {t}", v.name),
            },
            causality: match v.causality {
                "parameter" => Causality::Parameter,
                "input" => Causality::Input,
                "output" => Causality::Output,
                "local" => Causality::Local,
                c => panic!("{}: unknown causality {c}", v.name),
            },
            variability: match v.variability {
                "fixed" => Variability::Fixed,
                "tunable" => Variability::Tunable,
                "discrete" => Variability::Discrete,
                "continuous" => Variability::Continuous,
                c => panic!("{}: unknown variability {c}", v.name),
            },
            min: v.min,
            max: v.max,
        })
        .collect()
}

/// The variable tables in `VARIANTS` order.
pub fn tables() -> Vec<Vec<Var>> {
    (0..VARIANTS.len()).map(table).collect()
}

/// The position in `VARIANTS` of the variant with model identifier `id`.
pub fn variant(id: &str) -> usize {
    VARIANTS
        .iter()
        .position(|e| e.model_identifier == id)
        .unwrap_or_else(|| panic!("no variant {id}"))
}

/// The variants that have a variable called `name`: a capability, e.g. "omega_el_0" (the
/// plant inside) or "T_sample" (the controller inside).
pub fn variants_with(name: &str) -> Vec<usize> {
    (0..VARIANTS.len())
        .filter(|&i| table(i).iter().any(|v| v.name == name))
        .collect()
}

/// Whether `table` has a variable called `name`.
pub fn has(table: &[Var], name: &str) -> bool {
    table.iter().any(|v| v.name == name)
}

/// How much longer the unoptimized (debug) build takes for the same work: watchdogs and
/// work budgets of the tests scale with it, so `cargo test` passes in both profiles.
pub const PROFILE_SLOWDOWN: u32 = if cfg!(debug_assertions) { 40 } else { 1 };

pub fn vr_of(table: &[Var], name: &str) -> u32 {
    table
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

/// xorshift64*: small, fast, and the same sequence on every machine.
#[derive(Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.u64() % n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    pub fn unit(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// A live instance with its own sink; the sink outlives the instance (freed after it).
pub struct Fmu {
    pub c: Comp,
    pub sink: Box<Sink>,
    pub table: usize,
}

impl Fmu {
    /// An instance of the variant with model identifier `id`.
    pub fn new(id: &str, name: &str) -> Fmu {
        Fmu::of(variant(id), name)
    }

    /// A Co-Simulation instance of `VARIANTS[variant]`.
    pub fn of(variant: usize, name: &str) -> Fmu {
        Fmu::of_kind(variant, name, 1)
    }

    /// An instance of `VARIANTS[variant]` of fmi2Type `kind` (0 Model Exchange, 1 Co-Simulation).
    pub fn of_kind(variant: usize, name: &str, kind: i32) -> Fmu {
        let sink = Box::<Sink>::default();
        let guid = CString::new((VARIANTS[variant].guid)()).unwrap();
        let name = CString::new(name).unwrap();
        let callbacks = Callbacks {
            logger: Some(record_logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: (&*sink as *const Sink).cast_mut().cast(),
        };
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                kind,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "instantiate {variant}: {:?}", sink.since(0));
        Fmu {
            c,
            sink,
            table: variant,
        }
    }
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> i32 {
        assert_eq!(vr.len(), v.len());
        unsafe { fmi2SetReal(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_real(&self, vr: &[u32]) -> (i32, Vec<f64>) {
        let mut v = vec![f64::NAN; vr.len()];
        let s = unsafe { fmi2GetReal(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> i32 {
        unsafe { fmi2SetInteger(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn set_boolean(&self, vr: &[u32], v: &[i32]) -> i32 {
        unsafe { fmi2SetBoolean(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn setup(&self, stop: Option<f64>) -> i32 {
        unsafe {
            fmi2SetupExperiment(
                self.c,
                0,
                0.0,
                0.0,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        }
    }
    pub fn enter(&self) -> i32 {
        unsafe { fmi2EnterInitializationMode(self.c) }
    }
    pub fn exit(&self) -> i32 {
        unsafe { fmi2ExitInitializationMode(self.c) }
    }
    pub fn step(&self, t: f64, h: f64) -> i32 {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }
    pub fn last_successful_time(&self) -> (i32, f64) {
        let mut t = f64::NAN;
        let s = unsafe { fmi2GetRealStatus(self.c, LAST_SUCCESSFUL_TIME, &mut t) };
        (s, t)
    }
    /// The serialized FMU state (allowed in every state), for before/after comparisons.
    pub fn snapshot(&self) -> Vec<u8> {
        snapshot(self.c)
    }
    /// Restores a state serialized by [`Fmu::snapshot`].
    pub fn restore(&self, blob: &[u8]) {
        unsafe {
            let mut s: State = std::ptr::null_mut();
            assert_eq!(
                fmi2DeSerializeFMUstate(self.c, blob.as_ptr().cast(), blob.len(), &mut s),
                OK,
                "{:?}",
                self.errors()
            );
            assert_eq!(fmi2SetFMUstate(self.c, s), OK);
            assert_eq!(fmi2FreeFMUstate(self.c, &mut s), OK);
        }
    }
    pub fn errors(&self) -> Vec<Record> {
        self.sink
            .since(0)
            .into_iter()
            .filter(|r| r.status == ERROR || r.status == DISCARD)
            .collect()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// Serialize the instance's current FMU state.
pub fn snapshot(c: Comp) -> Vec<u8> {
    unsafe {
        let mut s: State = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut n), OK);
        let mut buf = vec![0u8; n];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr().cast(), n), OK);
        assert_eq!(fmi2FreeFMUstate(c, &mut s), OK);
        assert!(s.is_null());
        buf
    }
}

/// FNV-1a over the bits of a sequence of reals: a hash that changes with any bit.
pub fn hash_reals(h: &mut u64, xs: &[f64]) {
    for x in xs {
        for b in x.to_bits().to_le_bytes() {
            *h ^= u64::from(b);
            *h = h.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}
pub const FNV_OFFSET: u64 = 0xCBF2_9CE4_8422_2325;
