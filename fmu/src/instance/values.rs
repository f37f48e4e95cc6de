//! The values of the variable table: lookup, get and set with their checks, the independent
//! variable, and the output groups computed on demand (`Variant::OUTPUT_GROUPS`) that a get or
//! set brings up to date.

use super::Instance;
use crate::abi::Fmi2Status;
use crate::component::{Component, Values};
use crate::info::Info;
use crate::scalar::{type_mismatch, Access, Scalar, Setter};
use crate::state_table::{Func, State};
use crate::text::{fmt_real, range_text, type_name};
use crate::variant::{Causality, Variability, Variable, Variant};

impl<V: Variant> Instance<V> {
    /// The variable with value reference `vr`, if it has type `want`.
    pub(super) fn lookup(&self, vr: u32, want: &str) -> Result<&'static Variable<V>, String> {
        let var = self.find(vr)?;
        if type_name(&var.access) != want {
            return Err(type_mismatch(vr, var, want));
        }
        Ok(var)
    }

    /// The variable with value reference `vr` and its accessors, if it has type `T` (the
    /// get/set path: no string comparison).
    fn lookup_as<T: Scalar>(
        &self,
        vr: u32,
    ) -> Result<(&'static Variable<V>, Access<V, T>), String> {
        self.access_of::<T>(vr)
            .ok_or_else(|| self.lookup_error::<T>(vr))
    }

    /// `lookup_as` without the message: two indexings and a match.
    #[inline]
    fn access_of<T: Scalar>(&self, vr: u32) -> Option<(&'static Variable<V>, Access<V, T>)> {
        let var = self.info.find(vr)?;
        Some((var, T::access(&var.access)?))
    }

    #[cold]
    fn lookup_error<T: Scalar>(&self, vr: u32) -> String {
        match self.find(vr) {
            Ok(var) => type_mismatch(vr, var, T::TYPE),
            Err(message) => message,
        }
    }

    fn find(&self, vr: u32) -> Result<&'static Variable<V>, String> {
        self.info
            .find(vr)
            .ok_or_else(|| format!("unknown value reference {vr}"))
    }

    /// The outputs up to date for a get of the output groups `groups`: all of them after a
    /// set (only those asked for, while on demand; the others are then behind), else the
    /// groups asked for that are behind.
    fn refresh_for(&mut self, groups: u32) {
        if self.d.outputs_stale {
            let all = Info::<V>::all_groups();
            self.d.model.release_inputs();
            if all != 0 && self.d.model.outputs_on_demand() {
                self.d.model.refresh_output_groups(groups);
                self.behind = all & !groups;
            } else {
                self.d.model.refresh_outputs();
                self.behind = 0;
            }
            self.d.outputs_stale = false;
        } else {
            self.catch_up(groups);
        }
    }

    /// Compute the groups of `groups` that are behind (with those they are computed from
    /// that are behind too), with the values they would have had since they fell behind.
    #[inline]
    fn catch_up(&mut self, groups: u32) {
        let due = groups & self.behind;
        if due != 0 {
            let todo = Info::<V>::with_sources(due) & self.behind;
            self.d.model.refresh_output_groups(todo);
            self.behind &= !todo;
        }
    }

    /// Every output group computed: before anything that could see or change what a group
    /// behind would show, other than a get or set (which know what they touch).
    pub(super) fn settle(&mut self) {
        self.catch_up(self.behind);
    }

    /// After the variant stepped (or discarded): with output groups, all of them behind
    /// while on demand, else computed now; without, the variant computed its outputs.
    pub(super) fn stepped(&mut self) {
        let all = Info::<V>::all_groups();
        if all == 0 {
            return;
        }
        self.d.model.release_inputs();
        if self.d.model.outputs_on_demand() {
            self.behind = all;
        } else {
            self.d.model.refresh_outputs();
            self.behind = 0;
        }
    }

    fn get<T: Scalar>(&mut self, vrs: &[u32], out: &mut [T::C]) -> Fmi2Status {
        if let Err(status) = self.check_state(T::GET) {
            return status;
        }
        let mut groups = 0;
        for &vr in vrs {
            if self.access_of::<T>(vr).is_none() {
                return self.fail(T::GET, &self.lookup_error::<T>(vr));
            }
            groups |= self.info.needs(vr);
        }
        self.refresh_for(groups);
        for (slot, &vr) in out.iter_mut().zip(vrs) {
            let (_, (get, _)) = self.access_of::<T>(vr).expect("checked above");
            *slot = get(&self.d.model).to_c();
        }
        Fmi2Status::OK
    }

    /// Why `value` may not be written to `vr` now, or its variable and setter: on the common
    /// path a lookup and a few compares; anything else goes through [`Self::check_settable`].
    #[inline]
    fn settable<T: Scalar>(
        &self,
        vr: u32,
        value: T,
    ) -> Result<(&'static Variable<V>, Setter<V, T>), String> {
        if let Some((var, (_, Some(set)))) = self.access_of::<T>(vr) {
            let writable = match var.causality {
                Causality::Input => true,
                Causality::Parameter => {
                    !(var.variability == Variability::Fixed && self.running())
                        && self.d.state != State::ContinuousTimeMode
                }
                Causality::Output | Causality::Local => false,
            };
            let in_range = value.number().is_none_or(|x| {
                x.is_finite()
                    && !var.min.is_some_and(|min| x < min)
                    && !var.max.is_some_and(|max| x > max)
            });
            if writable && in_range {
                return Ok((var, set));
            }
        }
        self.check_settable(vr, value)
    }

    /// [`Self::settable`]'s checks one by one, in their order, each with its message: the
    /// path of a refusal.
    #[cold]
    fn check_settable<T: Scalar>(
        &self,
        vr: u32,
        value: T,
    ) -> Result<(&'static Variable<V>, Setter<V, T>), String> {
        let (var, (_, set)) = self.lookup_as::<T>(vr)?;
        let name = var.name;
        let kind = match var.causality {
            Causality::Output => Some("an output"),
            Causality::Local => Some("a local variable"),
            Causality::Parameter | Causality::Input => None,
        };
        if let Some(kind) = kind {
            return Err(format!("'{name}' is {kind} and cannot be set"));
        }
        if var.causality == Causality::Parameter
            && var.variability == Variability::Fixed
            && self.running()
        {
            return Err(format!(
                "'{name}' is a fixed parameter: it can be set only before fmi2ExitInitializationMode"
            ));
        }
        if var.causality == Causality::Parameter && self.d.state == State::ContinuousTimeMode {
            return Err(format!(
                "'{name}' is a tunable parameter: in Model Exchange it changes only in Event Mode"
            ));
        }
        let set = set.ok_or_else(|| format!("'{name}' has no setter"))?;
        if let Some(x) = value.number() {
            if !x.is_finite() {
                return Err(format!("value {x} for '{name}' is not finite"));
            }
            if var.min.is_some_and(|min| x < min) || var.max.is_some_and(|max| x > max) {
                return Err(format!(
                    "value {} for '{name}' is outside {}",
                    fmt_real(x),
                    range_text(var.min, var.max)
                ));
            }
        }
        Ok((var, set))
    }

    /// Validate every element, then apply all; tunable parameters set between steps are
    /// checked by `V::check_tunable` and rolled back together on failure.
    fn set<T: Scalar>(&mut self, vrs: &[u32], values: &[T::C]) -> Fmi2Status {
        if let Err(status) = self.check_state(T::SET) {
            return status;
        }
        let mut tunable_between_steps = false;
        let mut only_inputs = true;
        for (&vr, &value) in vrs.iter().zip(values) {
            match self.settable(vr, T::from_c(value)) {
                Ok((var, _)) => {
                    tunable_between_steps |=
                        var.causality == Causality::Parameter && self.running();
                    only_inputs &= var.causality == Causality::Input;
                }
                Err(message) => return self.fail(T::SET, &message),
            }
        }
        // What the groups that read these variables showed before, kept for the FMU state:
        // the inputs they read, where the variant keeps them, else their values.
        let read = vrs.iter().fold(0, |m, &vr| m | self.info.read_by(vr)) & self.behind;
        let compute = if only_inputs && read != 0 {
            self.d.model.hold_inputs(read)
        } else {
            read
        };
        self.catch_up(compute);
        let backup = tunable_between_steps.then(|| self.d.model.clone());
        for (&vr, &value) in vrs.iter().zip(values) {
            let value = T::from_c(value);
            let set = self.access_of::<T>(vr).and_then(|(_, (_, set))| set);
            set.expect("validated above")(&mut self.d.model, value);
        }
        self.d.outputs_stale = true;
        if let Some(backup) = backup {
            if let Err(message) = self.d.model.check_tunable() {
                self.d.model = backup;
                return self.fail(T::SET, &format!("{message} (nothing was changed)"));
            }
        }
        Fmi2Status::OK
    }
}

impl<V: Variant> Values for Instance<V> {
    fn get_real(&mut self, vr: &[u32], value: &mut [f64]) -> Fmi2Status {
        self.get::<f64>(vr, value)
    }

    fn get_integer(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status {
        self.get::<i32>(vr, value)
    }

    fn get_boolean(&mut self, vr: &[u32], value: &mut [i32]) -> Fmi2Status {
        self.get::<bool>(vr, value)
    }

    fn set_real(&mut self, vr: &[u32], value: &[f64]) -> Fmi2Status {
        self.set::<f64>(vr, value)
    }

    fn set_integer(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status {
        self.set::<i32>(vr, value)
    }

    fn set_boolean(&mut self, vr: &[u32], value: &[i32]) -> Fmi2Status {
        self.set::<bool>(vr, value)
    }

    fn string_access(&mut self, func: Func, vrs: &[u32]) -> Fmi2Status {
        if let Err(status) = self.check_state(func) {
            return status;
        }
        match vrs.first() {
            None => Fmi2Status::OK,
            Some(&vr) => {
                let message = self
                    .lookup(vr, "String")
                    .err()
                    .expect("there are no String variables");
                self.fail(func, &message)
            }
        }
    }

    fn time(&mut self) -> Result<f64, Fmi2Status> {
        self.check_state(Func::GetReal)?;
        Ok(self.d.time)
    }
}
