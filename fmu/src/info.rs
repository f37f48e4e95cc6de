//! The immutable data of one variant, computed once: its table indexed by value reference,
//! its GUID and FMI 3.0 instantiation token.

use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::sync::{LazyLock, Mutex, PoisonError};

use crate::variant::{Accessor, Causality, Variable, Variant};

/// A Real variable's name and getter.
pub type RealGetter<V> = (&'static str, fn(&V) -> f64);

/// The output groups a variable needs and those that read it.
#[derive(Clone, Copy, Default)]
struct Groups {
    needs: u32,
    read_by: u32,
}

/// Immutable data of variant `V`, computed on first use.
pub struct Info<V: 'static> {
    variables: &'static [Variable<V>],
    /// Index into `variables` by value reference (`usize::MAX`: none); value references are
    /// small, dense numbers.
    by_vr: Vec<usize>,
    /// By value reference (as `by_vr`): the output groups its value needs computed, with
    /// those they are computed from, and the groups that read it (`Variant::OUTPUT_GROUPS`).
    groups_by_vr: Vec<Groups>,
    /// The Real outputs' names and getters, checked after fmi2SetContinuousStates.
    real_outputs: Vec<RealGetter<V>>,
    /// The getters of `Variant::EVENT_INDICATORS`, in order (`crate::xml::validate` checks
    /// that each names a continuous Real variable).
    event_indicators: Vec<fn(&V) -> f64>,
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
        assert!(V::OUTPUT_GROUPS.len() <= 32, "at most 32 output groups");
        let all = Self::all_groups();
        let mut groups_by_vr = vec![Groups::default(); len];
        for v in variables.iter().filter(indexable) {
            groups_by_vr[v.value_reference as usize] = match v.causality {
                Causality::Output => Groups {
                    needs: Self::with_sources(V::output_group(v.name) & all),
                    read_by: 0,
                },
                Causality::Input | Causality::Parameter => Groups {
                    needs: 0,
                    read_by: V::groups_reading(v.name) & all,
                },
                Causality::Local => Groups::default(),
            };
        }
        let real_outputs = variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .filter_map(|v| match v.access {
                Accessor::Real { get, .. } => Some((v.name, get)),
                _ => None,
            })
            .collect();
        let event_indicators = V::EVENT_INDICATORS
            .iter()
            .filter_map(|name| {
                variables
                    .iter()
                    .find(|v| v.name == *name)
                    .and_then(|v| match v.access {
                        Accessor::Real { get, .. } => Some(get),
                        _ => None,
                    })
            })
            .collect();
        let (guid, _) = crate::xml::model_description_and_guid::<V>();
        let (instantiation_token, _) = crate::xml3::model_description_and_token::<V>();
        Info {
            variables,
            by_vr,
            groups_by_vr,
            real_outputs,
            event_indicators,
            guid,
            instantiation_token,
        }
    }

    /// Every Real output: its name and getter.
    pub fn outputs(&self) -> impl Iterator<Item = RealGetter<V>> + '_ {
        self.real_outputs.iter().copied()
    }

    /// The event indicators' getters, in `Variant::EVENT_INDICATORS` order.
    pub fn event_indicators(&self) -> &[fn(&V) -> f64] {
        &self.event_indicators
    }

    /// Every output group of `V` (0: none, the outputs are computed whole).
    pub fn all_groups() -> u32 {
        match V::OUTPUT_GROUPS.len() {
            0 => 0,
            n => u32::MAX >> (32 - n),
        }
    }

    /// `groups` with every group they are computed from.
    pub fn with_sources(groups: u32) -> u32 {
        V::OUTPUT_GROUPS
            .iter()
            .enumerate()
            .filter(|&(g, _)| groups & (1 << g) != 0)
            .fold(groups, |m, (_, &sources)| m | sources)
    }

    /// The output groups the value of `vr` needs computed, their sources included (0 for
    /// an unknown one).
    #[inline]
    pub fn needs(&self, vr: u32) -> u32 {
        self.groups(vr).needs
    }

    /// The output groups whose computation reads `vr`.
    #[inline]
    pub fn read_by(&self, vr: u32) -> u32 {
        self.groups(vr).read_by
    }

    /// The groups of `vr` (none for an unknown one).
    #[inline]
    fn groups(&self, vr: u32) -> Groups {
        usize::try_from(vr)
            .ok()
            .and_then(|i| self.groups_by_vr.get(i))
            .copied()
            .unwrap_or_default()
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
