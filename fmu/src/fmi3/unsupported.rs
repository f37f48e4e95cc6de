//! The functions for what this FMU does not offer: refused with the reason, in every state.

use super::*;

/// The functions for what this FMU does not have: refused with the reason, in every state.
macro_rules! refused {
    ($($c:ident($($arg:ident: $t:ty),*) => $why:literal;)*) => {$(
        #[cfg_attr(feature = "fmi3", no_mangle)]
        pub extern "C" fn $c(instance: Fmi3Instance, $($arg: $t),*) -> Fmi3Status {
            let _ = ($($arg,)*);
            call(instance, stringify!($c), Func::CancelStep, String::new, |inst| {
                inst.refuse(concat!("not supported by this FMU (", $why, ")"))
            })
        }
    )*};
}

refused! {
    fmi3GetNumberOfVariableDependencies(_vr: Fmi3ValueReference, _n: *mut usize)
        => "providesPerElementDependencies=\"false\": the dependencies are in modelDescription.xml's ModelStructure";
    fmi3GetVariableDependencies(
        _dependent: Fmi3ValueReference,
        _element_indices_of_dependent: *mut usize,
        _independents: *mut Fmi3ValueReference,
        _element_indices_of_independents: *mut usize,
        _dependency_kinds: *mut i32,
        _n: usize
    ) => "providesPerElementDependencies=\"false\": the dependencies are in modelDescription.xml's ModelStructure";
    fmi3EnterConfigurationMode() => "there are no structural parameters, hence no Configuration Mode";
    fmi3ExitConfigurationMode() => "there are no structural parameters, hence no Configuration Mode";
    fmi3GetIntervalDecimal(_vr: *const Fmi3ValueReference, _n: usize, _intervals: *mut f64, _qualifiers: *mut i32)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetIntervalFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *mut u64, _resolutions: *mut u64, _qualifiers: *mut i32)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetShiftDecimal(_vr: *const Fmi3ValueReference, _n: usize, _shifts: *mut f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3GetShiftFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *mut u64, _resolutions: *mut u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetIntervalDecimal(_vr: *const Fmi3ValueReference, _n: usize, _intervals: *const f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetIntervalFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *const u64, _resolutions: *const u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetShiftDecimal(_vr: *const Fmi3ValueReference, _n: usize, _shifts: *const f64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3SetShiftFraction(_vr: *const Fmi3ValueReference, _n: usize, _counters: *const u64, _resolutions: *const u64)
        => "there are no clocks: the controller samples inside fmi3DoStep";
    fmi3EnterStepMode() => "hasEventMode=\"false\": a Co-Simulation instance is in Step Mode from fmi3ExitInitializationMode on";
    fmi3GetOutputDerivatives(_vr: *const Fmi3ValueReference, _n: usize, _orders: *const i32, _values: *mut f64, _n_values: usize)
        => "maxOutputDerivativeOrder=\"0\"";
    fmi3ActivateModelPartition(_clock: Fmi3ValueReference, _activation_time: f64)
        => "there is no Scheduled Execution interface";
}
