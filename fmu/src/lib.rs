//! FMI 2.0 Co-Simulation export of the gimbal model.
//!
//! One cdylib serves the three FMUs: [`variants::VARIANTS`] lists them, `fmi2Instantiate`
//! picks one by GUID. The exported `fmi2*` functions (in the private `fmi2` module) forward
//! to one generic `Instance` (private module `instance`) per [`Variant`](variant::Variant); the XML, the GUID and
//! documentation/index.html come from each variant's variable table ([`xml`]).

mod fmi2;
mod instance;
mod logging;
mod registry;
mod state;
#[cfg(test)]
mod testing;
pub mod units;
pub mod variant;
pub mod variants;
pub mod xml;

pub use registry::{entry, VariableSummary, VariantEntry};
