//! Messages in FMI 3.0 terms: the instance writes FMI 2.0 names, the importer reads the
//! FMI 3.0 function it called and its counterparts.

use std::cell::Cell;
use std::ffi::{CStr, CString};
use std::ptr;
use std::rc::Rc;

use super::*;
use crate::logging::Logger;

/// FMI 2.0 names in the instance's messages and their FMI 3.0 counterparts (the first
/// match wins, so longer names come first).
const RENAMED: &[(&str, &str)] = &[
    ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
    ("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
    ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
    ("fmi2GetFMUstate", "fmi3GetFMUState"),
    ("fmi2SetFMUstate", "fmi3SetFMUState"),
    ("fmi2LastSuccessfulTime", "lastSuccessfulTime"),
    ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
    ("fmi2GetReal", "fmi3GetFloat64"),
    ("fmi2SetReal", "fmi3SetFloat64"),
    ("fmi2GetInteger", "fmi3GetInt32"),
    ("fmi2SetInteger", "fmi3SetInt32"),
    ("fmi2", "fmi3"),
    ("a Real variable", "a Float64 variable"),
    ("not a Real", "not a Float64"),
    ("a Integer variable", "an Int32 variable"),
    ("not a Integer", "not an Int32"),
    ("state StepComplete", "state StepMode"),
    ("StepComplete,", "StepMode,"),
    ("StepFailed", "StepDiscarded"),
];

/// `message` as an FMI 3.0 importer should read it: a leading `fmi2Xxx:` becomes the function
/// it called (`current`), every other FMI 2.0 name its FMI 3.0 counterpart.
pub fn fmi3_text(current: &str, message: &str) -> String {
    let body = match message.split_once(": ") {
        Some((head, rest)) if head.starts_with("fmi2") && !head.contains(' ') => {
            format!("{current}: {rest}")
        }
        _ => message.to_owned(),
    };
    let mut out = String::with_capacity(body.len());
    let mut rest = body.as_str();
    'scan: while !rest.is_empty() {
        for (from, to) in RENAMED {
            if let Some(after) = rest.strip_prefix(from) {
                out.push_str(to);
                rest = after;
                continue 'scan;
            }
        }
        let mut chars = rest.chars();
        out.extend(chars.next());
        rest = chars.as_str();
    }
    out
}

/// The logger of an FMI 3.0 instance: the importer's callback (or none), messages renamed.
pub(super) fn logger(
    log_message: Option<Fmi3LogMessageCallback>,
    env: Fmi3InstanceEnvironment,
    name: &str,
    logging_on: bool,
    current: &Rc<Cell<&'static str>>,
) -> Logger {
    let Some(callback) = log_message else {
        return Logger::new(None, ptr::null_mut(), name, logging_on);
    };
    let current = Rc::clone(current);
    let deliver = move |status: Fmi2Status, category: &CStr, message: &str| {
        let text = fmi3_text(current.get(), message).replace('\0', "\u{fffd}");
        let text = CString::new(text).expect("interior NULs were replaced");
        // SAFETY: the importer's fmi3LogMessageCallback, called as declared: both strings are
        // NUL-terminated and outlive the call, `env` is passed back as given.
        unsafe { callback(env, status, category.as_ptr(), text.as_ptr()) };
    };
    Logger::with_callback(Box::new(deliver), name, logging_on)
}

#[cfg(test)]
mod tests {
    use super::fmi3_text;

    #[test]
    fn instance_messages_name_the_fmi3_functions() {
        let panic = "fmi2DoStep: internal error (panic: x); only fmi2Reset, fmi2SetFMUstate and fmi2FreeInstance help";
        assert_eq!(
            fmi3_text("fmi3DoStep", panic),
            "fmi3DoStep: internal error (panic: x); only fmi3Reset, fmi3SetFMUState and fmi3FreeInstance help"
        );
        // The leading name is the function called, whichever FMI 2.0 path served it.
        assert_eq!(
            fmi3_text("fmi3GetUInt8", "fmi2GetString: not allowed in state Instantiated (allowed in: InitializationMode, StepComplete, StepFailed)"),
            "fmi3GetUInt8: not allowed in state Instantiated (allowed in: InitializationMode, StepMode, StepDiscarded)"
        );
        assert_eq!(
            fmi3_text(
                "fmi3GetInt32",
                "fmi2GetInteger: value reference 3 is 'x', a Real variable, not a Integer"
            ),
            "fmi3GetInt32: value reference 3 is 'x', a Float64 variable, not an Int32"
        );
        assert_eq!(
            fmi3_text(
                "fmi3SerializeFMUState",
                "x (fmi2SerializedFMUstateSize), fmi2LastSuccessfulTime"
            ),
            "x (fmi3SerializedFMUStateSize), lastSuccessfulTime"
        );
        assert_eq!(fmi3_text("fmi3Reset", "reset: 100% ok"), "reset: 100% ok");
    }
}
