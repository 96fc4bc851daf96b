//! Logging through the importer's callback.

use crate::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use std::ffi::CString;

/// The log categories every FMU of this layer declares, with their meaning.
pub const CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "Messages of calls that return fmi2Warning"),
    ("logStatusDiscard", "Messages of calls that return fmi2Discard"),
    ("logStatusError", "Messages of calls that return fmi2Error"),
    ("logStatusFatal", "Messages of calls that return fmi2Fatal"),
    ("logCalls", "Every FMI call with its arguments (debug)"),
    ("logAll", "All of the above"),
];

const CALLS: usize = 4;

/// Which categories are on, and how to reach the importer.
#[derive(Clone)]
pub struct Logger {
    callback: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: [bool; 5],
}

impl Logger {
    /// Status messages are on from the start, call tracing only with `logging_on`.
    pub fn new(
        callback: Option<fmi2CallbackLogger>,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let mut enabled = [true; 5];
        enabled[CALLS] = logging_on;
        Logger { callback, environment, instance_name: to_c_string(instance_name), enabled }
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    /// `fmi2SetDebugLogging`: `categories` empty means all of them. Unknown
    /// names are rejected, naming the first one, and nothing changes.
    pub fn set_categories(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; 5];
            return Ok(());
        }
        let mut enabled = self.enabled;
        for name in categories {
            match CATEGORIES.iter().position(|(c, _)| c == name) {
                Some(5) => enabled = [on; 5],
                Some(i) => enabled[i] = on,
                None => {
                    let known: Vec<&str> = CATEGORIES.iter().map(|(c, _)| *c).collect();
                    return Err(format!("unknown log category '{name}' (known: {})", known.join(", ")));
                }
            }
        }
        self.enabled = enabled;
        Ok(())
    }

    /// Whether call tracing is on (so callers can skip formatting).
    pub fn traces_calls(&self) -> bool {
        self.callback.is_some() && self.enabled[CALLS]
    }

    /// Logs a message of a call that returns `status`, in the matching category.
    pub fn status(&self, status: fmi2Status, message: &str) {
        let (index, category) = match status {
            fmi2Status::Warning => (0, "logStatusWarning"),
            fmi2Status::Discard => (1, "logStatusDiscard"),
            fmi2Status::Error => (2, "logStatusError"),
            fmi2Status::Fatal => (3, "logStatusFatal"),
            _ => (CALLS, "logCalls"),
        };
        if self.enabled[index] {
            self.emit(status, category, message);
        }
    }

    /// Logs a call trace (category logCalls) if tracing is on.
    pub fn call(&self, message: &str) {
        if self.traces_calls() {
            self.emit(fmi2Status::OK, "logCalls", message);
        }
    }

    fn emit(&self, status: fmi2Status, category: &str, message: &str) {
        let Some(callback) = self.callback else { return };
        // Importers format the message with printf: a bare % would be read
        // as a conversion and fetch arguments that were never passed.
        let message = to_c_string(&message.replace('%', "%%"));
        let category = to_c_string(category);
        // SAFETY: the importer gave us this callback for exactly this use;
        // every string is a valid NUL-terminated C string that outlives the call.
        unsafe {
            callback(self.environment, self.instance_name.as_ptr(), status, category.as_ptr(), message.as_ptr());
        }
    }
}

/// A C string of `s`, with interior NUL bytes replaced so nothing is lost silently.
pub fn to_c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).expect("NUL bytes were replaced")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_switch_on_and_off_and_unknown_ones_are_rejected() {
        let mut log = Logger::new(None, std::ptr::null_mut(), "x", false);
        assert!(!log.enabled[CALLS]);
        log.set_categories(true, &["logCalls".into()]).unwrap();
        assert!(log.enabled[CALLS]);
        let err = log.set_categories(false, &["logStatusError".into(), "logNope".into()]).unwrap_err();
        assert!(err.contains("logNope"));
        assert!(log.enabled[2], "a rejected call changes nothing");
        log.set_categories(false, &[]).unwrap();
        assert_eq!(log.enabled, [false; 5]);
        log.set_categories(true, &["logAll".into()]).unwrap();
        assert_eq!(log.enabled, [true; 5]);
    }

    #[test]
    fn c_strings_survive_interior_nul() {
        assert_eq!(to_c_string("a\0b").to_str().unwrap(), "a\u{FFFD}b");
    }
}
