//! The variants this binary serves, and the immutable per-variant data computed once.

use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::sync::{LazyLock, Mutex, PoisonError};

use crate::instance::{Component, Instance, Kind};
use crate::logging::Logger;
use crate::variant::{Variable, Variant};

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
    /// Whether the variant has continuous states, so the FMU declares Model Exchange too.
    pub model_exchange: fn() -> bool,
    pub(crate) instantiate: fn(Logger, Kind) -> Box<dyn Component>,
}

/// The registry entry of variant `V`.
pub const fn entry<V: Variant>() -> VariantEntry {
    VariantEntry {
        model_identifier: V::MODEL_IDENTIFIER,
        guid: guid::<V>,
        model_description: model_description::<V>,
        documentation_html: crate::xml::documentation_html::<V>,
        variable_count: variable_count::<V>,
        variables: summaries::<V>,
        validate: crate::xml::validate::<V>,
        model_exchange: model_exchange::<V>,
        instantiate: instantiate::<V>,
    }
}

fn guid<V: Variant>() -> &'static str {
    &info::<V>().guid
}

fn model_description<V: Variant>() -> String {
    info::<V>().model_description.clone()
}

fn variable_count<V: Variant>() -> usize {
    V::variables().len()
}

/// One variable as tools outside the layer see it.
#[derive(Clone, Debug, PartialEq)]
pub struct VariableSummary {
    pub name: &'static str,
    /// `"parameter"`, `"input"`, `"output"` or `"local"`.
    pub causality: &'static str,
    /// `"fixed"`, `"tunable"`, `"discrete"` or `"continuous"`.
    pub variability: &'static str,
    /// `"Real"`, `"Integer"` or `"Boolean"`.
    pub type_name: &'static str,
    pub unit: Option<&'static str>,
    /// The start value as written in modelDescription.xml, where there is one.
    pub start: Option<String>,
}

fn summaries<V: Variant>() -> Vec<VariableSummary> {
    crate::xml::summaries::<V>()
}

fn model_exchange<V: Variant>() -> bool {
    !V::continuous_states().is_empty()
}

fn instantiate<V: Variant>(log: Logger, kind: Kind) -> Box<dyn Component> {
    Box::new(Instance::<V>::new(log, kind))
}

/// Every variant `fmi2Instantiate` accepts (in unit tests, also the test variants).
pub fn all() -> impl Iterator<Item = &'static VariantEntry> {
    #[cfg(not(test))]
    let extra: &'static [VariantEntry] = &[];
    #[cfg(test)]
    let extra = crate::testing::TEST_VARIANTS;
    crate::variants::VARIANTS.iter().chain(extra)
}

/// The variant whose GUID is `guid`.
pub fn find(guid: &str) -> Option<&'static VariantEntry> {
    all().find(|e| (e.guid)() == guid)
}

/// Immutable data of variant `V`, computed on first use.
pub struct Info<V: 'static> {
    variables: &'static [Variable<V>],
    /// Index into `variables` by value reference (`usize::MAX`: none); value references are
    /// small, dense numbers.
    by_vr: Vec<usize>,
    pub guid: String,
    pub model_description: String,
}

impl<V: Variant> Info<V> {
    fn build() -> Self {
        let variables = V::variables();
        // Value references above the bound are refused by xml::validate (tested for every
        // variant); here they are just not found.
        let indexable = |v: &&Variable<V>| v.value_reference <= crate::xml::MAX_VALUE_REFERENCE;
        let len = variables
            .iter()
            .filter(indexable)
            .map(|v| v.value_reference as usize + 1)
            .max()
            .unwrap_or(0);
        let mut by_vr = vec![usize::MAX; len];
        for (i, v) in variables.iter().enumerate().filter(|(_, v)| indexable(v)) {
            by_vr[v.value_reference as usize] = i;
        }
        let (guid, model_description) = crate::xml::model_description_and_guid::<V>();
        Info {
            variables,
            by_vr,
            guid,
            model_description,
        }
    }

    pub fn find(&self, vr: u32) -> Option<&'static Variable<V>> {
        let &i = self.by_vr.get(usize::try_from(vr).ok()?)?;
        self.variables.get(i)
    }
}

/// The [`Info`] of `V`. Generic statics do not exist in Rust, so one map keyed by type holds
/// every variant's (leaked, immutable) data; instances keep the reference, so the lock is
/// taken only at instantiation and for the GUID.
pub fn info<V: Variant>() -> &'static Info<V> {
    static CACHE: LazyLock<Mutex<HashMap<TypeId, &'static (dyn Any + Send + Sync)>>> =
        LazyLock::new(Default::default);
    let mut cache = CACHE.lock().unwrap_or_else(PoisonError::into_inner);
    let info = *cache
        .entry(TypeId::of::<V>())
        .or_insert_with(|| Box::leak(Box::new(Info::<V>::build())));
    info.downcast_ref().expect("the cache is keyed by TypeId")
}
