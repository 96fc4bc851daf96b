//! Panics inside FMI calls are reported through the instance's logger, not
//! printed on the host's stderr.
//!
//! Every C entry point (the `ffi` module) runs under `catch_unwind`, and the
//! message of a caught panic is logged through the importer's logger. Rust's
//! default panic hook would also print it on the process's stderr, which
//! belongs to the importer. So, once per library, [`install`] sets a panic
//! hook that, while this thread is inside an FMI call of this library
//! ([`InCall`]), only stores the message and its location in a thread-local
//! for the catching site to [`take`]; any other panic (outside FMI calls, or
//! of another library) goes to the hook that was installed before, as if
//! this one were not there.
//!
//! A panic hook is global to the process and holds code of this library, so
//! the library must never be unloaded once the hook is in place: on Unix,
//! [`install`] first pins the library in memory (`dlopen` with
//! `RTLD_NODELETE`) and installs the hook only if that worked. Elsewhere
//! (Windows) the hook is not installed, and a caught panic is still logged,
//! but also printed by the default hook.

use std::cell::{Cell, RefCell};
use std::panic;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

thread_local! {
    /// Depth of FMI calls of this library on this thread.
    static DEPTH: Cell<u32> = const { Cell::new(0) };
    /// The message of the last panic inside an FMI call, until taken.
    static MESSAGE: RefCell<Option<String>> = const { RefCell::new(None) };
}

static INSTALL: Once = Once::new();
static INSTALLED: AtomicBool = AtomicBool::new(false);

/// Marks this thread as inside an FMI call of this library while it lives.
pub struct InCall(());

impl InCall {
    pub fn enter() -> Self {
        DEPTH.with(|d| d.set(d.get() + 1));
        InCall(())
    }
}

impl Drop for InCall {
    fn drop(&mut self) {
        DEPTH.with(|d| d.set(d.get().saturating_sub(1)));
    }
}

/// Whether this thread is inside an FMI call of this library.
pub fn in_call() -> bool {
    DEPTH.try_with(|d| d.get() > 0).unwrap_or(false)
}

/// The message of the panic just caught on this thread, with its location,
/// if the hook stored one.
pub fn take() -> Option<String> {
    MESSAGE.try_with(|m| m.borrow_mut().take()).ok().flatten()
}

/// The text of a panic payload.
pub fn payload_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

/// Installs the hook (once per library; see the module documentation).
pub fn install() {
    INSTALL.call_once(|| {
        if !pin_library() {
            return;
        }
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if in_call() {
                let text = payload_text(info.payload());
                let message = match info.location() {
                    Some(l) => format!("{text}, at {}:{}", l.file(), l.line()),
                    None => text,
                };
                let _ = MESSAGE.try_with(|m| *m.borrow_mut() = Some(message));
            } else {
                previous(info);
            }
        }));
        INSTALLED.store(true, Ordering::SeqCst);
    });
}

/// Whether the hook is in place (it is not where the library cannot be pinned).
pub fn installed() -> bool {
    INSTALLED.load(Ordering::SeqCst)
}

/// Keeps the library holding this code loaded for the life of the process.
#[cfg(unix)]
fn pin_library() -> bool {
    // SAFETY: dladdr and dlopen with RTLD_NOLOAD only look up an object that is
    // already loaded (the one holding this function) and take a reference to it.
    unsafe {
        let mut info: libc::Dl_info = std::mem::zeroed();
        if libc::dladdr(pin_library as *const libc::c_void, &mut info) == 0 || info.dli_fname.is_null() {
            return false;
        }
        let handle = libc::dlopen(info.dli_fname, libc::RTLD_NOW | libc::RTLD_NOLOAD | libc::RTLD_NODELETE);
        if !handle.is_null() {
            return true;
        }
        in_main_program(&info)
    }
}

/// Whether `ours` (found by `dladdr`) is the main program, which is never unloaded (this layer
/// linked into an executable, as in its tests).
#[cfg(target_os = "linux")]
unsafe fn in_main_program(ours: &libc::Dl_info) -> bool {
    let entry = libc::getauxval(libc::AT_ENTRY) as *const libc::c_void;
    let mut main: libc::Dl_info = std::mem::zeroed();
    !entry.is_null() && libc::dladdr(entry, &mut main) != 0 && main.dli_fbase == ours.dli_fbase
}

#[cfg(all(unix, not(target_os = "linux")))]
unsafe fn in_main_program(_ours: &libc::Dl_info) -> bool {
    false
}

#[cfg(not(unix))]
fn pin_library() -> bool {
    false
}
