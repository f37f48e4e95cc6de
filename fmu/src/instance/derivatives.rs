//! The partial derivatives: the variant's exact Jacobian, Model Exchange only (FMI 3.0's
//! adjoint derivative is built from it in `crate::fmi3`).

use super::Instance;
use crate::abi::Fmi2Status;
use crate::component::{Component, Derivatives};
use crate::state_table::{Func, Kind, State};
use crate::variant::{Causality, Variability, Variant};

impl<V: Variant> Derivatives for Instance<V> {
    fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Fmi2Status {
        let func = Func::GetDirectionalDerivative;
        if self.d.kind == Kind::CoSimulation {
            return self.unsupported(
                func,
                "providesDirectionalDerivative=\"false\" for Co-Simulation",
            );
        }
        if let Err(status) = self.check_state(func) {
            return status;
        }
        self.settle();
        if self.d.state == State::EventMode {
            let sampled = unknowns.iter().find_map(|&vr| {
                V::variables().iter().find(|v| {
                    v.value_reference == vr
                        && v.causality == Causality::Output
                        && v.variability == Variability::Discrete
                })
            });
            if let Some(v) = sampled {
                return self.fail(
                    func,
                    &format!("'{}' is a sampled output: its partial derivatives at a sample (Event Mode) are not provided; call in Continuous-Time Mode, where it is held (its row is zero)", v.name),
                );
            }
        }
        match self
            .d
            .model
            .directional_derivative(unknowns, knowns, dv_known, dv_unknown)
        {
            Ok(()) => Fmi2Status::OK,
            Err(message) => self.fail(func, &message),
        }
    }
}
