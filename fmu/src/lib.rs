//! FMI 2.0 Co-Simulation (and Model Exchange) export of the gimbal model.
//!
//! One cdylib serves the three FMUs: [`VARIANTS`] lists them, `fmi2Instantiate` picks one by
//! GUID. The crate is two parts: a generic FMI layer that knows no model, and the three
//! variants in [`variants`] (their tables and doc fragments), handed to the layer here by
//! `export_variants!`.
//!
//! The layer's modules depend only downward. In reading order, each with the modules it uses
//! (`fmu/tests/module_graph.rs` checks this list against the code and fails on an edge that
//! points up, sideways or into the variants):
//!
//! ```text
//! abi          []                                         FMI 2.0 C types: status, callbacks
//! abi3         [abi]                                      FMI 3.0 C types (the status is FMI 2.0's)
//! units        []                                         the unit table, SI exponents
//! variant      []                                         what a variant supplies: Variant, Variable
//! snapshot     []                                         serialized FMU state: magic, version, GUID, checksum
//! text         [variant]                                  reals, ranges and types in messages and XML
//! logging      [abi]                                      the importer's logger and the log categories
//! state_table  []                                         FMI states, functions, which is allowed where
//! xml          [logging text units variant]               modelDescription.xml, validation, documentation
//! xml3         [text variant xml]                         the FMI 3.0 modelDescription.xml, from the same table
//! info         [variant xml xml3]                         per-variant data: VR index, XML, GUID, FMI 3.0 XML and token
//! component    [abi logging state_table]                  the object-safe instance interface an ABI calls
//! scalar       [state_table text variant]                 Real, Integer, Boolean: one get/set path
//! instance     [abi component info logging scalar snapshot state_table text variant]   Instance<V>, one file per interface (a folder)
//! registry     [component info instance logging snapshot state_table text variant xml xml3]   VariantEntry, VariableSummary
//! ffi          [abi]                                      pointers, C strings, FMU-state boxes, the panic guard
//! fmi2         [abi component ffi logging registry snapshot state_table]   the exported fmi2* functions (a folder)
//! fmi3         [abi abi3 component ffi logging registry snapshot state_table xml3]   the exported fmi3* functions (a folder)
//! export       [fmi2 fmi3 registry]                       VARIANTS and both ABIs' instantiate functions, from the variant list
//! ```
//!
//! The FMI 3.0 ABI, `fmi3` (with its C types in `abi3`), sits beside `fmi2` over the same
//! `component` and `ffi`; the cargo features `fmi2` (default) and `fmi3` choose which of the
//! two the library exports. The layer could move into a crate of its own as it
//! is: no module of it names `variants` or a test variant.

// The FMI boundary is the only unsafe code of the workspace: every block says why it is sound.
#![warn(clippy::undocumented_unsafe_blocks)]

mod abi;
mod abi3;
mod component;
mod export;
mod ffi;
mod fmi2;
mod fmi3;
mod info;
mod instance;
mod logging;
mod registry;
mod scalar;
mod snapshot;
mod state_table;
#[cfg(test)]
mod testing;
mod text;
pub mod units;
pub mod variant;
pub mod variants;
pub mod xml;
mod xml3;

pub use registry::{entry, VariableSummary, VariantEntry};

export::export_variants! {
    exported: [variants::GimbalPlant, variants::GimbalController, variants::GimbalClosedLoop]
    test_only: [testing::Lag, testing::Foreign]
}
