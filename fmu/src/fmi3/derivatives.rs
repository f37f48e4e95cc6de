//! Directional and adjoint derivatives, from the variant's exact partial derivatives.

use super::*;
use crate::ffi::{slice, slice_mut};

/// The arrays of the two derivative functions, checked against their lengths.
struct DerivativeArrays<'a> {
    unknowns: &'a [u32],
    knowns: &'a [u32],
    seed: &'a [f64],
    sensitivity: &'a mut [f64],
}

#[allow(clippy::too_many_arguments)]
fn derivative_call(
    instance: Fmi3Instance,
    name: &'static str,
    adjoint: bool,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
    body: impl FnOnce(&mut dyn Component, DerivativeArrays<'_>) -> Fmi3Status,
) -> Fmi3Status {
    let args = || {
        format!("nUnknowns={n_unknowns}, nKnowns={n_knowns}, nSeed={n_seed}, nSensitivity={n_sensitivity}")
    };
    let func = Func::GetDirectionalDerivative;
    call(instance, name, func, args, |inst| {
        // Directional: the seed is over the knowns; adjoint: over the unknowns.
        let (want_seed, want_sensitivity) = if adjoint {
            (n_unknowns, n_knowns)
        } else {
            (n_knowns, n_unknowns)
        };
        if (n_seed, n_sensitivity) != (want_seed, want_sensitivity) {
            return inst.refuse(&format!(
                "nSeed = {n_seed} and nSensitivity = {n_sensitivity}, but the variables are scalars: {want_seed} and {want_sensitivity} expected"
            ));
        }
        if adjoint && inst.kind == Kind::CoSimulation {
            return inst.refuse(
                "not supported by this FMU (providesAdjointDerivatives=\"false\" for Co-Simulation)",
            );
        }
        // SAFETY: FMI: the arrays hold the numbers of elements given with them.
        let arrays = unsafe {
            (
                slice(unknowns, n_unknowns),
                slice(knowns, n_knowns),
                slice(seed, n_seed),
                slice_mut(sensitivity, n_sensitivity),
            )
        };
        match arrays {
            (Some(unknowns), Some(knowns), Some(seed), Some(sensitivity)) => {
                let arrays = DerivativeArrays {
                    unknowns,
                    knowns,
                    seed,
                    sensitivity,
                };
                body(inst.comp.as_mut(), arrays)
            }
            _ => inst.refuse("an array argument is NULL"),
        }
    })
}

/// `sensitivity = J seed`, J = d unknowns / d knowns: the variant's exact Jacobian.
fn directional(comp: &mut dyn Component, a: DerivativeArrays<'_>) -> Fmi3Status {
    comp.get_directional_derivative(a.unknowns, a.knowns, a.seed, a.sensitivity)
}

/// `sensitivity = J^T seed`, from the same exact Jacobian: column j of J is the directional
/// derivative along known j, so each sensitivity is that column's dot product with the seed.
fn adjoint(comp: &mut dyn Component, a: DerivativeArrays<'_>) -> Fmi3Status {
    let mut column = vec![0.0; a.unknowns.len()];
    for (out, known) in a.sensitivity.iter_mut().zip(a.knowns) {
        let known = std::slice::from_ref(known);
        let status = comp.get_directional_derivative(a.unknowns, known, &[1.0], &mut column);
        if status != Fmi2Status::OK {
            return status;
        }
        *out = column.iter().zip(a.seed).map(|(j, s)| j * s).sum();
    }
    Fmi2Status::OK
}

/// The two derivative functions (same C signature): C name, adjoint or not, the body.
macro_rules! derivative_functions {
    ($($c:ident($adjoint:literal) => $body:ident;)*) => {$(
        #[doc = concat!("`", stringify!($c), "`: see [`", stringify!($body), "`].")]
        #[cfg_attr(feature = "fmi3", no_mangle)]
        #[allow(clippy::too_many_arguments)]
        pub extern "C" fn $c(
            instance: Fmi3Instance,
            unknowns: *const Fmi3ValueReference,
            n_unknowns: usize,
            knowns: *const Fmi3ValueReference,
            n_knowns: usize,
            seed: *const Fmi3Float64,
            n_seed: usize,
            sensitivity: *mut Fmi3Float64,
            n_sensitivity: usize,
        ) -> Fmi3Status {
            derivative_call(
                instance,
                stringify!($c),
                $adjoint,
                unknowns,
                n_unknowns,
                knowns,
                n_knowns,
                seed,
                n_seed,
                sensitivity,
                n_sensitivity,
                $body,
            )
        }
    )*};
}

derivative_functions! {
    fmi3GetDirectionalDerivative(false) => directional;
    fmi3GetAdjointDerivative(true) => adjoint;
}
