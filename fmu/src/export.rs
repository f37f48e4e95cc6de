//! The exported variant list and the functions that instantiate one, for both ABIs at once:
//! `export_variants!` is called from the crate root with the variants, so that the layer
//! itself names none. It declares `VARIANTS` (what `build-fmu` packages), the list the
//! instantiate functions accept (in unit tests with the test variants), and `fmi2Instantiate`,
//! `fmi3InstantiateCoSimulation` and `fmi3InstantiateModelExchange` (exported under the cargo
//! features `fmi2` / `fmi3`), each forwarding the importer's arguments to its ABI's
//! `instantiate`.

/// Exports the instantiate functions of both ABIs for a list of variants (see the module).
/// `exported` is the public `VARIANTS` list; `test_only` variants are instantiable in the
/// crate's unit tests as well.
macro_rules! export_variants {
    (exported: [$($v:ty),* $(,)?] test_only: [$($t:ty),* $(,)?]) => {
        /// Every variant this library exports, found by its FMI 2.0 GUID or FMI 3.0 token.
        pub const VARIANTS: &[$crate::registry::VariantEntry] = &[$($crate::registry::entry::<$v>()),*];

        /// What the instantiate functions accept.
        #[cfg(not(test))]
        const INSTANTIABLE: &[$crate::registry::VariantEntry] = VARIANTS;
        /// What the instantiate functions accept: in unit tests the test variants too.
        #[cfg(test)]
        const INSTANTIABLE: &[$crate::registry::VariantEntry] =
            &[$($crate::registry::entry::<$v>(),)* $($crate::registry::entry::<$t>(),)*];

        fn owner_of(guid: &str) -> Option<&'static str> {
            $crate::registry::owner_of(INSTANTIABLE, guid)
        }

        /// `fmi2Instantiate` over [`VARIANTS`]. Like every exported function it takes what
        /// FMI 2.0 allows an importer to pass and checks each pointer before use.
        #[cfg_attr(feature = "fmi2", no_mangle)]
        #[allow(non_snake_case, clippy::not_unsafe_ptr_arg_deref)]
        pub extern "C" fn fmi2Instantiate(
            instance_name: $crate::fmi2::Fmi2String,
            fmu_type: $crate::fmi2::Fmi2Type,
            fmu_guid: $crate::fmi2::Fmi2String,
            fmu_resource_location: $crate::fmi2::Fmi2String,
            functions: *const $crate::fmi2::Fmi2CallbackFunctions,
            visible: $crate::fmi2::Fmi2Boolean,
            logging_on: $crate::fmi2::Fmi2Boolean,
        ) -> $crate::fmi2::Fmi2Component {
            // SAFETY: the importer's arguments, as fmi2Instantiate received them.
            unsafe { $crate::fmi2::instantiate(
                INSTANTIABLE,
                owner_of,
                instance_name,
                fmu_type,
                fmu_guid,
                fmu_resource_location,
                functions,
                visible,
                logging_on,
            ) }
        }

        /// `fmi3InstantiateCoSimulation` over the exported variants.
        #[cfg_attr(feature = "fmi3", no_mangle)]
        #[allow(
            non_snake_case,
            clippy::not_unsafe_ptr_arg_deref,
            clippy::too_many_arguments
        )]
        pub extern "C" fn fmi3InstantiateCoSimulation(
            instance_name: $crate::fmi3::Fmi3String,
            instantiation_token: $crate::fmi3::Fmi3String,
            resource_path: $crate::fmi3::Fmi3String,
            visible: $crate::fmi3::Fmi3Boolean,
            logging_on: $crate::fmi3::Fmi3Boolean,
            event_mode_used: $crate::fmi3::Fmi3Boolean,
            early_return_allowed: $crate::fmi3::Fmi3Boolean,
            required_intermediate_variables: *const $crate::fmi3::Fmi3ValueReference,
            n_required_intermediate_variables: usize,
            instance_environment: $crate::fmi3::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi3::Fmi3LogMessageCallback>,
            _intermediate_update: $crate::fmi3::Fmi3IntermediateUpdateCallback,
        ) -> $crate::fmi3::Fmi3Instance {
            let _ = (
                visible,
                early_return_allowed,
                required_intermediate_variables,
            );
            let request = $crate::fmi3::Request {
                function: "fmi3InstantiateCoSimulation",
                kind: $crate::fmi3::RequestedKind::CoSimulation {
                    event_mode_used: event_mode_used != 0,
                    n_required_intermediate_variables,
                },
                instance_name,
                instantiation_token,
                resource_path,
                logging_on: logging_on != 0,
                instance_environment,
                log_message,
            };
            // SAFETY: the importer's arguments, as fmi3InstantiateCoSimulation received them.
            unsafe { $crate::fmi3::instantiate(INSTANTIABLE, owner_of, request) }
        }

        /// `fmi3InstantiateModelExchange` over the exported variants.
        #[cfg_attr(feature = "fmi3", no_mangle)]
        #[allow(non_snake_case, clippy::not_unsafe_ptr_arg_deref)]
        pub extern "C" fn fmi3InstantiateModelExchange(
            instance_name: $crate::fmi3::Fmi3String,
            instantiation_token: $crate::fmi3::Fmi3String,
            resource_path: $crate::fmi3::Fmi3String,
            visible: $crate::fmi3::Fmi3Boolean,
            logging_on: $crate::fmi3::Fmi3Boolean,
            instance_environment: $crate::fmi3::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi3::Fmi3LogMessageCallback>,
        ) -> $crate::fmi3::Fmi3Instance {
            let _ = visible;
            let request = $crate::fmi3::Request {
                function: "fmi3InstantiateModelExchange",
                kind: $crate::fmi3::RequestedKind::ModelExchange,
                instance_name,
                instantiation_token,
                resource_path,
                logging_on: logging_on != 0,
                instance_environment,
                log_message,
            };
            // SAFETY: the importer's arguments, as fmi3InstantiateModelExchange received them.
            unsafe { $crate::fmi3::instantiate(INSTANTIABLE, owner_of, request) }
        }
    };
}
pub(crate) use export_variants;
