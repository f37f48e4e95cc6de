//! The immutable data of one variant, computed once: its table indexed by value reference,
//! its GUID and FMI 3.0 instantiation token.

use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::sync::{LazyLock, Mutex, PoisonError};

use crate::variant::{Accessor, Causality, Variable, Variant};

/// A Real variable's name and getter.
pub type RealGetter<V> = (&'static str, fn(&V) -> f64);

/// Immutable data of variant `V`, computed on first use.
pub struct Info<V: 'static> {
    variables: &'static [Variable<V>],
    /// Index into `variables` by value reference (`usize::MAX`: none); value references are
    /// small, dense numbers.
    by_vr: Vec<usize>,
    /// The Real outputs' names and getters, checked after fmi2SetContinuousStates.
    real_outputs: Vec<RealGetter<V>>,
    /// The GUID, a hash of modelDescription.xml. The XML itself is not kept: statics are not
    /// freed when an importer unloads the library, so every byte here is lost per load
    /// (tests/test_memory.py); `crate::xml` writes it again on demand.
    pub guid: String,
    /// The FMI 3.0 `instantiationToken`, a hash of the FMI 3.0 modelDescription.xml
    /// (`crate::xml3`), which is not kept either.
    pub instantiation_token: String,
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
        let real_outputs = variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .filter_map(|v| match v.access {
                Accessor::Real { get, .. } => Some((v.name, get)),
                _ => None,
            })
            .collect();
        let (guid, _) = crate::xml::model_description_and_guid::<V>();
        let (instantiation_token, _) = crate::xml3::model_description_and_token::<V>();
        Info {
            variables,
            by_vr,
            real_outputs,
            guid,
            instantiation_token,
        }
    }

    /// Every Real output: its name and getter.
    pub fn outputs(&self) -> impl Iterator<Item = RealGetter<V>> + '_ {
        self.real_outputs.iter().copied()
    }

    pub fn find(&self, vr: u32) -> Option<&'static Variable<V>> {
        let &i = self.by_vr.get(usize::try_from(vr).ok()?)?;
        self.variables.get(i)
    }
}

/// The [`Info`] of `V`. Generic statics do not exist in Rust, so one map keyed by type holds
/// every variant's (leaked, immutable) data; instances keep the reference, so the lock is
/// taken only at instantiation and for the GUID.
pub fn of<V: Variant>() -> &'static Info<V> {
    static CACHE: LazyLock<Mutex<HashMap<TypeId, &'static (dyn Any + Send + Sync)>>> =
        LazyLock::new(Default::default);
    let mut cache = CACHE.lock().unwrap_or_else(PoisonError::into_inner);
    let info = *cache
        .entry(TypeId::of::<V>())
        .or_insert_with(|| Box::leak(Box::new(Info::<V>::build())));
    info.downcast_ref().expect("the cache is keyed by TypeId")
}
