//! The library that build-fmu puts into every FMI 3.0 FMU (`binaries/<platform>/<id>.*`).
//!
//! It adds no code: linking the `fmu` crate with its `fmi3` feature exports the 75 fmi3*
//! functions of the FMI 3.0 C API. The two standards are two packages, so their libraries
//! have different file names and both are kept, fresh, in one target directory: each target's
//! standard library and dependencies are built once for both standards.

extern crate gimbal_fmu;
