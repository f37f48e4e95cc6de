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
//! units        []                                         the unit table, SI exponents
//! variant      []                                         what a variant supplies: Variant, Variable
//! snapshot     []                                         serialized FMU state: magic, version, GUID, checksum
//! text         [variant]                                  reals, ranges and types in messages and XML
//! logging      [abi]                                      the importer's logger and the log categories
//! state_table  []                                         FMI states, functions, which is allowed where
//! xml          [logging text units variant]               modelDescription.xml, validation, documentation
//! info         [variant xml]                              per-variant data: VR index, XML, GUID
//! component    [abi logging state_table]                  the object-safe instance interface an ABI calls
//! instance     [abi component info logging snapshot state_table text variant]   Instance<V>
//! registry     [component info instance logging snapshot state_table variant xml]   VariantEntry
//! fmi2         [abi component logging registry snapshot state_table]   the exported fmi2* functions
//! ```
//!
//! An fmi3 ABI would be a module beside `fmi2` (with its C types beside `abi`) over the same
//! `component`, and the layer could move into a crate of its own as it is: no module of it
//! names `variants` or a test variant.

mod abi;
mod component;
mod fmi2;
mod info;
mod instance;
mod logging;
mod registry;
mod snapshot;
mod state_table;
#[cfg(test)]
mod testing;
mod text;
pub mod units;
pub mod variant;
pub mod variants;
pub mod xml;

pub use registry::{entry, VariableSummary, VariantEntry};

fmi2::export_variants! {
    exported: [variants::GimbalPlant, variants::GimbalController, variants::GimbalClosedLoop]
    test_only: [testing::Lag, testing::Foreign]
}
