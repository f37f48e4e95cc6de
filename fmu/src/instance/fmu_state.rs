//! The FMU state: a clone of `Dynamic<V>` taken and restored, and its serialized form (magic,
//! version, GUID, checksum: [`crate::snapshot`]).

use std::any::Any;

use super::{Dynamic, Instance};
use crate::abi::Fmi2Status;
use crate::component::{Component, FmuState};
use crate::snapshot;
use crate::state_table::Func;
use crate::variant::Variant;

impl<V: Variant> FmuState for Instance<V> {
    fn get_state(&mut self) -> Result<Box<dyn Any>, Fmi2Status> {
        self.check_state(Func::GetFMUstate)?;
        self.settle();
        self.event(|| format!("FMU state taken at t = {}", self.d.time));
        Ok(Box::new(self.d.clone()))
    }

    fn set_state(&mut self, state: &dyn Any) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::SetFMUstate) {
            return status;
        }
        let Some(state) = state.downcast_ref::<Dynamic<V>>() else {
            return self.fail(
                Func::SetFMUstate,
                &format!(
                    "the FMU state was not taken from a {} instance",
                    V::MODEL_IDENTIFIER
                ),
            );
        };
        if state.kind != self.d.kind {
            return self.fail(
                Func::SetFMUstate,
                &format!(
                    "the FMU state was taken from a {:?} instance; this one is {:?}",
                    state.kind, self.d.kind
                ),
            );
        }
        self.d = state.clone();
        self.behind = 0;
        self.event(|| {
            format!(
                "FMU state restored: t = {}, state {:?}",
                self.d.time, self.d.state
            )
        });
        Fmi2Status::OK
    }

    fn free_state(&mut self) -> Fmi2Status {
        if let Err(status) = self.check_state(Func::FreeFMUstate) {
            return status;
        }
        Fmi2Status::OK
    }

    fn serialize_state(&mut self, func: Func, state: &dyn Any) -> Result<Vec<u8>, Fmi2Status> {
        self.check_state(func)?;
        let state = state.downcast_ref::<Dynamic<V>>().ok_or_else(|| {
            self.fail(
                func,
                &format!(
                    "the FMU state was not taken from a {} instance",
                    V::MODEL_IDENTIFIER
                ),
            )
        })?;
        snapshot::encode(&self.info.guid, state).map_err(|message| self.fail(func, &message))
    }

    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<Box<dyn Any>, Fmi2Status> {
        let func = Func::DeSerializeFMUstate;
        self.check_state(func)?;
        let state: Dynamic<V> = snapshot::decode(&self.info.guid, bytes, self.owner_of)
            .map_err(|message| self.fail(func, &message))?;
        Ok(Box::new(state))
    }
}
