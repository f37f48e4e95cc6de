//! `fmi3DoStep`.

use super::*;
use crate::abi::STATUS_KIND_LAST_SUCCESSFUL_TIME;

/// fmi3DoStep: the same step as fmi2DoStep. The FMU never returns early and raises no event;
/// after fmi3Discard it asks the importer to stop (`terminateSimulation`), since the instance
/// accepts no further step from its last successful time (restore an FMU state to retry).
#[cfg_attr(feature = "fmi3", no_mangle)]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: Fmi3Float64,
    communication_step_size: Fmi3Float64,
    no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut Fmi3Float64,
) -> Fmi3Status {
    let (t, h) = (current_communication_point, communication_step_size);
    let args = || {
        format!("currentCommunicationPoint={t}, communicationStepSize={h}, noSetFMUStatePriorToCurrentPoint={no_set_fmu_state_prior_to_current_point}")
    };
    call(instance, "fmi3DoStep", Func::DoStep, args, |inst| {
        // SAFETY: FMI: each points to one of the importer's variables.
        let outputs = unsafe {
            (
                event_handling_needed.as_mut(),
                terminate_simulation.as_mut(),
                early_return.as_mut(),
                last_successful_time.as_mut(),
            )
        };
        let (Some(event), Some(terminate), Some(early), Some(last)) = outputs else {
            return inst.null(
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime",
            );
        };
        let status = inst.comp.do_step(t, h);
        if matches!(status, Fmi2Status::OK | Fmi2Status::Discard) {
            match inst.comp.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME) {
                Ok(time) => *last = time,
                Err(status) => return status,
            }
            (*event, *early) = (0, 0);
            *terminate = u8::from(status == Fmi2Status::Discard);
        }
        status
    })
}
