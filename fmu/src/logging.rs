//! Per-instance logging through the importer's `fmi2CallbackLogger`.
//!
//! The instance name and the callback are copied at instantiation; `componentEnvironment` is
//! only ever passed back to the logger. Messages are formatted only when they are delivered.

use std::ffi::{c_void, CStr, CString};

use crate::abi::{Fmi2Status, LoggerFn};

/// The log categories declared in `LogCategories`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    StatusError,
    StatusDiscard,
    StatusWarning,
    Events,
    Calls,
}

impl Category {
    pub const ALL: [Category; 5] = [
        Category::StatusError,
        Category::StatusDiscard,
        Category::StatusWarning,
        Category::Events,
        Category::Calls,
    ];

    pub fn name(self) -> &'static CStr {
        match self {
            Category::StatusError => c"logStatusError",
            Category::StatusDiscard => c"logStatusDiscard",
            Category::StatusWarning => c"logStatusWarning",
            Category::Events => c"logEvents",
            Category::Calls => c"logCalls",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::StatusError => {
                "Why a call returned fmi2Error (illegal call, bad argument, failed step); always delivered"
            }
            Category::StatusDiscard => "Why a step returned fmi2Discard; always delivered",
            Category::StatusWarning => "Messages with status fmi2Warning",
            Category::Events => "Lifecycle events: instantiation, initialization, termination, reset, FMU state",
            Category::Calls => "Every FMI function call with its arguments (debug, verbose)",
        }
    }

    /// Errors and discards reach the importer whatever `fmi2SetDebugLogging` said.
    fn always_delivered(self) -> bool {
        matches!(self, Category::StatusError | Category::StatusDiscard)
    }

    fn index(self) -> usize {
        self as usize
    }

    fn status(self) -> Fmi2Status {
        match self {
            Category::StatusError => Fmi2Status::Error,
            Category::StatusDiscard => Fmi2Status::Discard,
            Category::StatusWarning => Fmi2Status::Warning,
            Category::Events | Category::Calls => Fmi2Status::OK,
        }
    }
}

/// What the test sink records: (status, category, message).
#[cfg(test)]
pub type Records = std::rc::Rc<std::cell::RefCell<Vec<(Fmi2Status, String, String)>>>;

/// Another ABI's delivery of (status, category, message).
pub type Deliver = Box<dyn Fn(Fmi2Status, &CStr, &str)>;

/// Where delivered messages go.
enum Sink {
    /// No logger given: messages are dropped.
    None,
    /// The importer's logger and its opaque environment pointer.
    C { logger: LoggerFn, env: *mut c_void },
    /// Another ABI's logger (FMI 3): called with status, category and the message.
    Callback(Deliver),
    /// Tests: a non-variadic seam that records (status, category, message).
    #[cfg(test)]
    Capture(Records),
}

/// One instance's logger: sink, instance name and the enabled categories.
pub struct Logger {
    sink: Sink,
    instance_name: CString,
    enabled: [bool; Category::ALL.len()],
}

/// Replace interior NULs so the text survives as a C string.
fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{fffd}")).expect("interior NULs were replaced")
}

impl Logger {
    /// A logger for the importer's callback (`None`: drop every message).
    pub fn new(
        logger: Option<LoggerFn>,
        env: *mut c_void,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let sink = match logger {
            Some(logger) => Sink::C { logger, env },
            None => Sink::None,
        };
        Logger {
            sink,
            instance_name: c_string(instance_name),
            enabled: [logging_on; Category::ALL.len()],
        }
    }

    /// A logger that hands every delivered message to `deliver` (another ABI's callback).
    pub fn with_callback(deliver: Deliver, instance_name: &str, logging_on: bool) -> Self {
        let mut logger = Logger::new(None, std::ptr::null_mut(), instance_name, logging_on);
        logger.sink = Sink::Callback(deliver);
        logger
    }

    #[cfg(test)]
    pub fn capture(instance_name: &str, logging_on: bool) -> (Self, Records) {
        let records = std::rc::Rc::default();
        let mut logger = Logger::new(None, std::ptr::null_mut(), instance_name, logging_on);
        logger.sink = Sink::Capture(std::rc::Rc::clone(&records));
        (logger, records)
    }

    pub fn is_enabled(&self, category: Category) -> bool {
        !matches!(self.sink, Sink::None)
            && (category.always_delivered() || self.enabled[category.index()])
    }

    /// `fmi2SetDebugLogging`: no names switches every category; otherwise each named one.
    /// An unknown name changes nothing and is quoted verbatim in the error.
    pub fn set_debug_logging(&mut self, on: bool, names: &[&CStr]) -> Result<(), String> {
        let mut enabled = self.enabled;
        if names.is_empty() {
            enabled = [on; Category::ALL.len()];
        }
        for name in names {
            let category = Category::ALL
                .iter()
                .find(|c| c.name() == *name)
                .ok_or_else(|| {
                    let known: Vec<_> = Category::ALL
                        .iter()
                        .map(|c| c.name().to_string_lossy())
                        .collect();
                    format!(
                        "unknown log category '{}' (known: {})",
                        name.to_string_lossy(),
                        known.join(", ")
                    )
                })?;
            enabled[category.index()] = on;
        }
        self.enabled = enabled;
        Ok(())
    }

    /// Deliver `message()` in `category` if that category is enabled.
    pub fn log(&self, category: Category, message: impl FnOnce() -> String) {
        if self.is_enabled(category) {
            self.deliver(category.status(), category.name(), &message());
        }
    }

    pub fn error(&self, message: &str) {
        self.log(Category::StatusError, || message.to_owned());
    }

    fn deliver(&self, status: Fmi2Status, category: &CStr, message: &str) {
        match &self.sink {
            Sink::None => {}
            Sink::C { logger, env } => {
                let message = c_string(message);
                // SAFETY: the importer's logger, called as fmi2CallbackLogger is declared: every
                // string is a valid NUL-terminated C string that outlives the call, the message
                // goes through "%s" so '%' in it is not interpreted, `env` is passed back as given.
                unsafe {
                    logger(
                        *env,
                        self.instance_name.as_ptr(),
                        status,
                        category.as_ptr(),
                        c"%s".as_ptr(),
                        message.as_ptr(),
                    )
                };
            }
            Sink::Callback(deliver) => deliver(status, category, message),
            #[cfg(test)]
            Sink::Capture(records) => records.borrow_mut().push((
                status,
                category.to_string_lossy().into_owned(),
                c_string(message).into_string().unwrap(),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_and_nul_survive_and_errors_are_always_delivered() {
        let (logger, records) = Logger::capture("inst", false);
        logger.log(Category::Events, || "hidden".into());
        logger.error("value 100% for 'x%d%s' bad\0tail");
        let records = records.borrow();
        assert_eq!(records.len(), 1);
        assert_eq!(
            records[0],
            (
                Fmi2Status::Error,
                "logStatusError".into(),
                "value 100% for 'x%d%s' bad\u{fffd}tail".into()
            )
        );
    }

    #[test]
    fn set_debug_logging_all_named_and_unknown() {
        let (mut logger, _) = Logger::capture("inst", false);
        assert!(!logger.is_enabled(Category::Calls));
        logger.set_debug_logging(true, &[]).unwrap();
        assert!(logger.is_enabled(Category::Calls) && logger.is_enabled(Category::Events));
        logger.set_debug_logging(false, &[c"logCalls"]).unwrap();
        assert!(!logger.is_enabled(Category::Calls) && logger.is_enabled(Category::Events));
        let err = logger
            .set_debug_logging(false, &[c"logEvents", c"foo%d"])
            .unwrap_err();
        assert!(err.contains("unknown log category 'foo%d'"), "{err}");
        assert!(
            logger.is_enabled(Category::Events),
            "nothing changes on an unknown name"
        );
    }

    #[test]
    fn null_logger_drops_everything() {
        let logger = Logger::new(None, std::ptr::null_mut(), "x", true);
        assert!(!logger.is_enabled(Category::StatusError));
        logger.error("dropped");
    }
}
