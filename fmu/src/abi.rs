//! The FMI 2.0 C types (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`): the leaf of the layer.
//! Nothing here knows an instance, a variant or a function; the exported functions
//! (`crate::fmi2`) and the logger use these types. A second ABI (fmi3) gets a module of its
//! own beside this one.

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: a `Box<Box<dyn Component>>` from [`fmi2Instantiate`].
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's, never dereferenced.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a `Box<Box<dyn Any>>` holding an instance's dynamic state.
pub type Fmi2FMUstate = *mut c_void;
pub type Fmi2ValueReference = c_uint;
pub type Fmi2Real = f64;
pub type Fmi2Integer = c_int;
pub type Fmi2Boolean = c_int;
pub type Fmi2String = *const c_char;
pub type Fmi2Byte = c_char;
/// `fmi2Type` (received as an int: an out-of-range enum from C must not be UB).
pub type Fmi2Type = c_int;
/// `fmi2StatusKind` (received as an int).
pub type Fmi2StatusKind = c_int;

pub const FMI2_MODEL_EXCHANGE: Fmi2Type = 0;
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;
pub const STATUS_KIND_DO_STEP: Fmi2StatusKind = 0;
pub const STATUS_KIND_PENDING: Fmi2StatusKind = 1;
pub const STATUS_KIND_LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
pub const STATUS_KIND_TERMINATED: Fmi2StatusKind = 3;

/// `fmi2Status` (all of it: `Pending` is never returned, fmi2DoStep is synchronous).
#[allow(dead_code)]
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi2Status {
    OK = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// `fmi2CallbackLogger`: printf-like, hence variadic.
pub type LoggerFn = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    pub component_environment: Fmi2ComponentEnvironment,
}
