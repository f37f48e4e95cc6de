//! The library that build-fmu puts into every FMI 2.0 FMU (`binaries/<platform>/<id>.*`).
//!
//! It adds no code: linking the `fmu` crate with its `fmi2` feature exports the 44 fmi2*
//! functions of the FMI 2.0 C API. The two standards are two packages, so their libraries
//! have different file names and both are kept, fresh, in one target directory: each target's
//! standard library and dependencies are built once for both standards.

extern crate gimbal_fmu;
