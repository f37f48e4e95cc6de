//! The three FMU variants (owned by the lead; filled in once the model crate is ready).
pub const VARIANTS: &[crate::VariantEntry] = &[];
