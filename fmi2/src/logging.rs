//! Logging through the importer's callback.
//!
//! Every message is capped before it leaves ([`capped`]): a token (a run of
//! non-blank characters) longer than [`MAX_TOKEN`] bytes is cut to its first
//! [`MAX_TOKEN`] bytes followed by `... (N bytes)`, and a message longer than
//! [`MAX_MESSAGE`] bytes is cut there, so that a huge argument (an instance
//! name, a String value) is never echoed in full. Numbers are written by
//! [`Num`]: the shortest form that reads back to the same value, in
//! exponent notation when very large or very small (`1e300`, not 301 digits).

use crate::ctypes::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use std::borrow::Cow;
use std::ffi::{c_void, CString};
use std::fmt;
use std::os::raw::{c_char, c_int};

/// The FMI 3.0 logger (`fmi3LogMessageCallback` of `fmi3FunctionTypes.h`): the importer's
/// environment, the status, the category and the message, which is plain text (no printf
/// formatting, no instance name).
pub type Fmi3LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// The importer's callback, by the API the instance was made through.
#[derive(Clone, Copy)]
enum Sink {
    Fmi2(fmi2CallbackLogger),
    Fmi3(Fmi3LogMessage),
}

/// Longest message passed to the importer, bytes (the cut included).
pub const MAX_MESSAGE: usize = 4096;
/// Longest token of a message (and longest instance name) passed in full, bytes.
pub const MAX_TOKEN: usize = 200;

/// The log categories every FMU of this layer declares, with their meaning. A model's own
/// categories (`Model::log_categories`, a layer above) come between `logCalls` and `logAll`.
pub const CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "Messages of calls that return fmi2Warning"),
    ("logStatusDiscard", "Messages of calls that return fmi2Discard"),
    ("logStatusError", "Messages of calls that return fmi2Error"),
    ("logStatusFatal", "Messages of calls that return fmi2Fatal"),
    ("logCalls", "Every FMI call with its arguments (debug)"),
    ("logAll", "All of the above"),
];

const CALLS: usize = 4;
/// The layer's own switchable categories: every one of [`CATEGORIES`] but `logAll`.
const OWN: usize = 5;
/// Name of the category that switches all others.
pub const ALL: &str = "logAll";

/// Which categories are on, and how to reach the importer.
#[derive(Clone)]
pub struct Logger {
    callback: Option<Sink>,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    /// The model's own categories (after the layer's in `enabled`).
    model_categories: &'static [(&'static str, &'static str)],
    /// One flag per category: the layer's [`OWN`] first, then the model's.
    enabled: Vec<bool>,
}

impl Logger {
    /// Status messages are on from the start, call tracing only with `logging_on`.
    pub fn new(
        callback: Option<fmi2CallbackLogger>,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Self::with_sink(callback.map(Sink::Fmi2), environment, instance_name, logging_on)
    }

    /// A logger of an FMI 3.0 instance, which reaches the importer through its
    /// `fmi3LogMessageCallback` (`environment` is its `instanceEnvironment`); otherwise as
    /// [`Logger::new`].
    pub fn new_fmi3(
        callback: Option<Fmi3LogMessage>,
        environment: *mut c_void,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        Self::with_sink(callback.map(Sink::Fmi3), environment, instance_name, logging_on)
    }

    fn with_sink(callback: Option<Sink>, environment: *mut c_void, instance_name: &str, logging_on: bool) -> Self {
        let mut enabled = vec![true; OWN];
        enabled[CALLS] = logging_on;
        Logger {
            callback,
            environment,
            instance_name: to_c_string(&cut_token(instance_name)),
            model_categories: &[],
            enabled,
        }
    }

    /// This logger with the model's own `categories` added, on when `logging_on` (as `logCalls`).
    pub fn with_model_categories(
        mut self,
        categories: &'static [(&'static str, &'static str)],
        logging_on: bool,
    ) -> Self {
        self.model_categories = categories;
        self.enabled.truncate(OWN);
        self.enabled.extend(categories.iter().map(|_| logging_on));
        self
    }

    /// Back to the categories of a fresh instance: the status categories on, call tracing and the
    /// model's categories as `logging_on` says.
    pub fn restore_defaults(&mut self, logging_on: bool) {
        for (i, on) in self.enabled.iter_mut().enumerate() {
            *on = i < OWN && i != CALLS || logging_on;
        }
    }

    /// Position of category `name` in `enabled`, if it is one of the layer's or the model's.
    fn index(&self, name: &str) -> Option<usize> {
        CATEGORIES[..OWN].iter().chain(self.model_categories).position(|(c, _)| *c == name)
    }

    /// The callback, its environment and the instance name as C values (for
    /// the `Header` of the `identity` module above; the name lives as long as this logger). The
    /// callback is an FMI 2.0 one: a logger of an FMI 3.0 instance gives `None` (the header's
    /// logger reports calls of FMI 2.0 functions on instances of another library).
    pub fn raw_parts(&self) -> (Option<fmi2CallbackLogger>, fmi2ComponentEnvironment, *const c_char) {
        let callback = match self.callback {
            Some(Sink::Fmi2(f)) => Some(f),
            _ => None,
        };
        (callback, self.environment, self.instance_name.as_ptr())
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    /// `fmi2SetDebugLogging`: `categories` empty means all of them. Unknown
    /// names are rejected, naming the first one, and nothing changes.
    pub fn set_categories(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled.iter_mut().for_each(|e| *e = on);
            return Ok(());
        }
        let mut enabled = self.enabled.clone();
        for name in categories {
            if name == ALL {
                enabled.iter_mut().for_each(|e| *e = on);
                continue;
            }
            match self.index(name) {
                Some(i) => enabled[i] = on,
                None => {
                    let known: Vec<&str> =
                        CATEGORIES[..OWN].iter().chain(self.model_categories).map(|(c, _)| *c).chain([ALL]).collect();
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

    /// Whether the model's category `name` is on (false for a name the model does not declare).
    pub fn model_category_on(&self, name: &str) -> bool {
        self.callback.is_some()
            && self.model_categories.iter().position(|(c, _)| *c == name).is_some_and(|i| self.enabled[OWN + i])
    }

    /// Logs a model's message (status `fmi2OK`) in its category `name`, if that is on.
    pub fn model_message(&self, name: &str, message: &str) {
        if self.model_category_on(name) {
            self.emit(fmi2Status::OK, name, message);
        }
    }

    /// Logs a call trace (category logCalls) if tracing is on.
    pub fn call(&self, message: &str) {
        if self.traces_calls() {
            self.emit(fmi2Status::OK, "logCalls", message);
        }
    }

    fn emit(&self, status: fmi2Status, category: &str, message: &str) {
        match self.callback {
            // SAFETY: the importer gave us this callback and environment for this
            // instance; the name is a valid C string owned by `self`.
            Some(Sink::Fmi2(f)) => unsafe {
                emit_raw(Some(f), self.environment, self.instance_name.as_ptr(), status, category, message)
            },
            Some(Sink::Fmi3(f)) => {
                // FMI 3.0 passes the message as it is (no printf), so no `%` is escaped.
                let message = to_c_string(&capped(message));
                let category = to_c_string(category);
                // SAFETY: the importer gave this callback and environment for this instance; both
                // strings are valid C strings that live across the call. fmi3Status has the
                // values of fmi2Status (OK to Fatal).
                unsafe { f(self.environment, status as c_int, category.as_ptr(), message.as_ptr()) }
            }
            None => {}
        }
    }
}

/// Passes `message` (capped, `%` escaped) to `callback`, if there is one.
///
/// # Safety
/// `callback` and `environment` are what the importer gave for the instance
/// named `instance_name`, a valid NUL-terminated string.
pub unsafe fn emit_raw(
    callback: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: *const c_char,
    status: fmi2Status,
    category: &str,
    message: &str,
) {
    let Some(callback) = callback else { return };
    // Importers format the message with printf: a bare % would be read
    // as a conversion and fetch arguments that were never passed.
    let message = to_c_string(&capped(message).replace('%', "%%"));
    let category = to_c_string(category);
    callback(environment, instance_name, status, category.as_ptr(), message.as_ptr());
}

/// The largest index `<= at` that is a char boundary of `s`.
fn boundary(s: &str, at: usize) -> usize {
    let mut at = at.min(s.len());
    while !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// `token` itself, or its first [`MAX_TOKEN`] bytes and `... (N bytes)`.
pub fn cut_token(token: &str) -> Cow<'_, str> {
    if token.len() <= MAX_TOKEN {
        Cow::Borrowed(token)
    } else {
        Cow::Owned(format!("{}... ({} bytes)", &token[..boundary(token, MAX_TOKEN)], token.len()))
    }
}

/// `message` with every token longer than [`MAX_TOKEN`] bytes cut, and the
/// whole cut to at most [`MAX_MESSAGE`] bytes.
pub fn capped(message: &str) -> Cow<'_, str> {
    let long_token = || message.split(char::is_whitespace).any(|t| t.len() > MAX_TOKEN);
    if message.len() <= MAX_MESSAGE && !long_token() {
        return Cow::Borrowed(message);
    }
    let mut out = String::with_capacity(MAX_MESSAGE);
    let mut rest = message;
    while !rest.is_empty() && out.len() <= MAX_MESSAGE {
        let blank = rest.find(|c: char| !c.is_whitespace()).unwrap_or(rest.len());
        let blank = boundary(rest, blank.min(MAX_MESSAGE));
        out.push_str(&rest[..blank]);
        rest = &rest[blank..];
        let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
        out.push_str(&cut_token(&rest[..end]));
        rest = &rest[end..];
    }
    if out.len() > MAX_MESSAGE || !rest.is_empty() {
        let tail = format!("... (message of {} bytes cut)", message.len());
        out.truncate(boundary(&out, MAX_MESSAGE - tail.len()));
        out.push_str(&tail);
    }
    Cow::Owned(out)
}

/// A number in a message: the shortest text that reads back to the same
/// value, with an exponent outside `1e-5 <= |x| < 1e16` (a `%g`-like short
/// form that loses nothing): `0.001`, `200000`, `1e300`, `1e-310`, `NaN`, `inf`.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if !x.is_finite() || x == 0.0 || (1e-5..1e16).contains(&a) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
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
    fn numbers_are_short() {
        let cases = [
            (1e300, "1e300"),
            (1e-310, "1e-310"),
            (0.001, "0.001"),
            (-0.5, "-0.5"),
            (200000.0, "200000"),
            (1e6, "1000000"),
            (1.5e20, "1.5e20"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
            (0.0, "0"),
        ];
        for (x, want) in cases {
            assert_eq!(Num(x).to_string(), want);
        }
    }

    #[test]
    fn long_tokens_and_messages_are_cut() {
        assert!(matches!(capped("short message"), Cow::Borrowed(_)));
        let token = "x".repeat(10_000_000);
        let long = format!("'name' = {token} rejected");
        let m = capped(&long);
        assert!(m.len() <= MAX_MESSAGE, "{}", m.len());
        assert!(m.starts_with("'name' = xxx") && m.ends_with("... (10000000 bytes) rejected"), "{m}");
        let words = "ab ".repeat(5_000_000);
        let m = capped(&words);
        assert!(m.len() <= MAX_MESSAGE && m.ends_with("... (message of 15000000 bytes cut)"), "{}", m.len());
        let wide = "\u{e9}".repeat(300); // two bytes each: the cut falls on a char boundary
        assert!(cut_token(&wide).ends_with("... (600 bytes)"));
        let name = Logger::new(None, std::ptr::null_mut(), &"n".repeat(1000), false);
        assert!(name.instance_name().len() < 2 * MAX_TOKEN);
    }

    #[test]
    fn c_strings_survive_interior_nul() {
        assert_eq!(to_c_string("a\0b").to_str().unwrap(), "a\u{FFFD}b");
    }
}
