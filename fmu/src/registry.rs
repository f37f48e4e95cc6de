//! A variant as the ABI and `build-fmu` see it, type-erased: [`VariantEntry`]. The list of
//! exported variants is not here: the crate root hands it to the ABI (`export_variants!`).

use crate::component::Component;
use crate::info;
use crate::instance::Instance;
use crate::logging::Logger;
use crate::snapshot::OwnerOf;
use crate::state_table::Kind;
use crate::text::type_name;
use crate::variant::{Causality, Variability, Variant};

/// One variant as the exported functions and `build-fmu` see it. Build it with [`entry`].
pub struct VariantEntry {
    pub model_identifier: &'static str,
    /// `{...}`, derived from the model description.
    pub guid: fn() -> &'static str,
    pub model_description: fn() -> String,
    pub documentation_html: fn() -> String,
    pub variable_count: fn() -> usize,
    /// Name, causality, type and start value of every variable, in table order (what an SSP
    /// needs to declare connectors and a parameter set).
    pub variables: fn() -> Vec<VariableSummary>,
    /// Every problem of the variable table (see [`crate::xml::validate`]).
    pub validate: fn() -> Result<(), Vec<String>>,
    /// Whether the FMU declares Model Exchange too (continuous states or time events).
    pub model_exchange: fn() -> bool,
    /// The number of continuous states (`fmi3GetNumberOfContinuousStates`).
    pub continuous_state_count: fn() -> usize,
    /// The number of event indicators (`fmi3GetNumberOfEventIndicators`).
    pub event_indicator_count: fn() -> usize,
    /// The FMI 3.0 `instantiationToken`, derived from the FMI 3.0 model description.
    pub instantiation_token: fn() -> &'static str,
    pub model_description_fmi3: fn() -> String,
    pub(crate) instantiate: fn(Logger, Kind, OwnerOf) -> Box<dyn Component>,
}

/// The registry entry of variant `V`.
pub const fn entry<V: Variant>() -> VariantEntry {
    VariantEntry {
        model_identifier: V::MODEL_IDENTIFIER,
        guid: guid::<V>,
        model_description: model_description::<V>,
        documentation_html: documentation_html::<V>,
        variable_count: variable_count::<V>,
        variables: summaries::<V>,
        validate: crate::xml::validate::<V>,
        model_exchange: model_exchange::<V>,
        continuous_state_count: continuous_state_count::<V>,
        event_indicator_count: event_indicator_count::<V>,
        instantiation_token: instantiation_token::<V>,
        model_description_fmi3: model_description_fmi3::<V>,
        instantiate: instantiate::<V>,
    }
}

fn guid<V: Variant>() -> &'static str {
    &info::of::<V>().guid
}

fn model_description<V: Variant>() -> String {
    crate::xml::model_description_and_guid::<V>().1
}

fn instantiation_token<V: Variant>() -> &'static str {
    &info::of::<V>().instantiation_token
}

fn model_description_fmi3<V: Variant>() -> String {
    crate::xml3::model_description_and_token::<V>().1
}

fn continuous_state_count<V: Variant>() -> usize {
    V::CONTINUOUS_STATES.len()
}

fn event_indicator_count<V: Variant>() -> usize {
    V::EVENT_INDICATORS.len()
}

fn documentation_html<V: Variant>() -> String {
    crate::xml::documentation_html::<V>(guid::<V>())
}

fn variable_count<V: Variant>() -> usize {
    V::variables().len()
}

/// One variable as tools outside the layer see it.
#[derive(Clone, Debug, PartialEq)]
pub struct VariableSummary {
    pub name: &'static str,
    pub value_reference: u32,
    /// `"parameter"`, `"input"`, `"output"` or `"local"`.
    pub causality: &'static str,
    /// `"fixed"`, `"tunable"`, `"discrete"` or `"continuous"`.
    pub variability: &'static str,
    /// `"Real"`, `"Integer"` or `"Boolean"`.
    pub type_name: &'static str,
    pub unit: Option<&'static str>,
    /// The start value as written in modelDescription.xml, where there is one.
    pub start: Option<String>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// The type-erased view of `V`'s table.
fn summaries<V: Variant>() -> Vec<VariableSummary> {
    let default = V::default();
    V::variables()
        .iter()
        .map(|var| VariableSummary {
            name: var.name,
            value_reference: var.value_reference,
            causality: causality_name(var.causality),
            variability: variability_name(var.variability),
            type_name: type_name(&var.access),
            unit: var.unit,
            start: crate::xml::start_text(var, &default),
            min: var.min,
            max: var.max,
        })
        .collect()
}

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn model_exchange<V: Variant>() -> bool {
    V::MODEL_EXCHANGE
}

fn instantiate<V: Variant>(log: Logger, kind: Kind, owner_of: OwnerOf) -> Box<dyn Component> {
    Box::new(Instance::<V>::new(log, kind, owner_of))
}

/// The model identifier of the variant in `variants` whose GUID is `guid`.
pub fn owner_of(variants: &[VariantEntry], guid: &str) -> Option<&'static str> {
    find(variants, guid).map(|e| e.model_identifier)
}

/// The variant in `variants` whose GUID is `guid`.
pub fn find<'a>(variants: &'a [VariantEntry], guid: &str) -> Option<&'a VariantEntry> {
    variants.iter().find(|e| (e.guid)() == guid)
}
