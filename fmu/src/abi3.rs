//! The FMI 3.0 C types (`fmi3PlatformTypes.h`, `fmi3FunctionTypes.h`): a leaf beside
//! [`crate::abi`]. Values that C declares as `bool` or as an enum are received as integers, so
//! an out-of-range value from an importer is a refused argument, never undefined behaviour.

use std::ffi::{c_char, c_void};

/// `fmi3Instance`: a `Box<Instance3>` from `fmi3InstantiateCoSimulation` or
/// `fmi3InstantiateModelExchange`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the importer's, only passed back to its logger.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`: the same `Box<Box<dyn Any>>` as an `fmi2FMUstate`.
pub type Fmi3FMUState = *mut c_void;
pub type Fmi3ValueReference = u32;
pub type Fmi3Float64 = f64;
pub type Fmi3Int32 = i32;
/// `fmi3Boolean` is C `bool` (one byte); read as `u8`, anything but 0 is true.
pub type Fmi3Boolean = u8;
pub type Fmi3String = *const c_char;
pub type Fmi3Byte = u8;
/// `fmi3Status`: the same numbers as `fmi2Status` (OK 0 ... Fatal 4), which the instance returns.
pub type Fmi3Status = crate::abi::Fmi2Status;

/// `fmi3LogMessageCallback`: not variadic, the message is already formatted.
pub type Fmi3LogMessageCallback =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);

/// `fmi3IntermediateUpdateCallback`: accepted, never called (the FMU does not return early
/// and has no intermediate variables).
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        Fmi3InstanceEnvironment,
        Fmi3Float64,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut Fmi3Float64,
    ),
>;

/// `fmi3ClockUpdateCallback` (Scheduled Execution, which this FMU does not offer).
pub type Fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(Fmi3InstanceEnvironment)>;
/// `fmi3LockPreemptionCallback` / `fmi3UnlockPreemptionCallback`.
pub type Fmi3PreemptionCallback = Option<unsafe extern "C" fn()>;
