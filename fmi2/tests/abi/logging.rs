//! Logging through the importer's callback: call traces and log categories, escaping, capped
//! messages for huge arguments, and panics inside FMI calls reported as log messages.

use crate::common::*;
use fmi2::ctypes::fmi2String;
use std::os::raw::c_char;
use std::ptr;

// ---------------------------------------------------------------------------
// Log categories and messages.
// ---------------------------------------------------------------------------

#[test]
fn logging_on_traces_calls_and_categories_can_be_switched() {
    let fmu = Fmu::with_logging("traced", true);
    fmu.init();
    let entries = fmu.log.take();
    assert!(
        entries.iter().all(|e| e.category == "logCalls" && e.status == OK && e.instance == "traced"),
        "{entries:#?}"
    );
    for f in ["fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"] {
        assert!(entries.iter().any(|e| e.message.contains(f)), "{f} not traced: {entries:#?}");
    }
    unsafe {
        // Errors off: an illegal call is silent; calls still traced.
        let cats = [cstr("logStatusError")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 0, 1, ptrs.as_ptr()), OK);
        let cats = [cstr("logCalls")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 0, 1, ptrs.as_ptr()), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), Error);
        assert!(fmu.log.take().is_empty());
        // All on again (n = 0 means every category).
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 0, ptr::null()), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), Error);
        let entries = fmu.log.take();
        assert!(
            entries.iter().any(|e| e.status == Error && e.message.contains("illegal call sequence")),
            "{entries:#?}"
        );
    }
}

#[test]
fn set_debug_logging_rejects_unknown_categories() {
    let fmu = Fmu::new("dbg");
    unsafe {
        let cats = [cstr("logCalls"), cstr("logNope")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 2, ptrs.as_ptr()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "unknown log category 'logNope'", "logAll"]);
        // Nothing changed: logCalls is still off, so a call is not traced.
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert!(fmu.log.take().is_empty());
        // NULL category array with n > 0, NULL category name.
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 1, ptr::null()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "NULL"]);
        let ptrs = [ptr::null::<c_char>()];
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 1, ptrs.as_ptr()), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetDebugLogging", "category name is NULL"]);
        // Known ones are fine.
        let cats = [cstr("logStatusDiscard"), cstr("logAll")];
        let ptrs: Vec<fmi2String> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(fmi2SetDebugLogging(fmu.c, 1, 2, ptrs.as_ptr()), OK);
    }
}

#[test]
fn percent_in_a_message_is_escaped() {
    let fmu = Fmu::new("percent");
    fmu.init();
    assert_eq!(fmu.set_real(&[VR_U], &[2e6]), OK);
    assert_eq!(fmu.step(0.0, 0.1), Discard);
    let entries = fmu.log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    assert_eq!(entries[0].category, "logStatusDiscard");
    let m = &entries[0].message;
    assert_contains(m, &["exceeds 100%% of its limit"]);
    // Every '%' is doubled: none stands alone.
    assert!(!m.replace("%%", "").contains('%'), "{m}");
}

#[test]
fn huge_arguments_give_capped_messages() {
    let token = "!".repeat(10_000_000);
    let fmu = Fmu::new("huge");
    assert_eq!(fmu.set_strings(&[VR_LABEL], &[&token]), Error);
    let message = fmu.one_message(Error);
    assert!(message.len() <= fmi2::logging::MAX_MESSAGE, "{} bytes", message.len());
    assert_contains(&message, &["fmi2SetString: 'label' rejected: label !!!", "... (10000000 bytes) must not contain"]);
    // A huge unknown log category, and many huge ones.
    let names = [cstr(&token), cstr(&"a ".repeat(5_000_000))];
    for name in &names {
        let p = [name.as_ptr()];
        assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, 1, 1, p.as_ptr()) }, Error);
        let message = fmu.one_message(Error);
        assert!(message.len() <= fmi2::logging::MAX_MESSAGE, "{} bytes", message.len());
        assert_contains(&message, &["fmi2SetDebugLogging: unknown log category", "bytes"]);
    }
    // A huge instance name is passed cut, in the trace and as the instanceName of every message.
    let named = Fmu::with_logging(&"n".repeat(10_000_000), true);
    assert_eq!(named.set_real(&[VR_X], &[1.0]), Error);
    let entries = named.log.take();
    assert!(!entries.is_empty());
    for e in &entries {
        assert!(e.instance.len() < 2 * fmi2::logging::MAX_TOKEN && e.instance.ends_with("... (10000000 bytes)"));
        assert!(e.message.len() <= fmi2::logging::MAX_MESSAGE);
    }
    // Numbers are short.
    named.init();
    assert_eq!(named.step(0.0, 1e300), Error);
    let entries = named.log.take();
    let refused = entries.iter().find(|e| e.status == Error).expect("an error message");
    assert_contains(&refused.message, &["step from t = 0 by 1e300 s refused"]);
}

/// Set in the environment of the child process of
/// [`a_panic_inside_an_fmi_call_is_logged_and_nothing_reaches_stderr`].
const PANIC_CHILD: &str = "FMI2_ABI_PANIC_CHILD";

/// The child's part: panics inside FMI calls (logged through the callback), then one outside.
#[test]
fn panic_child() {
    if std::env::var_os(PANIC_CHILD).is_none() {
        return;
    }
    let fmu = Fmu::new("child");
    assert!(fmi2::panics::installed(), "the hook is installed by fmi2Instantiate");
    fmu.init_with(0.0, &[(VR_U, PANIC_INPUT)]);
    for k in 0..3 {
        assert_eq!(fmu.step(0.0, 0.5), Error);
        let m = fmu.one_message(Error);
        assert_contains(&m, &["fmi2DoStep: internal error (toy panics on purpose at t = 0, at ", "common.rs:"]);
        println!("logged {k}: {m}");
        unsafe { assert_eq!(fmi2Reset(fmu.c), OK) };
        fmu.init_with(0.0, &[(VR_U, PANIC_INPUT)]);
    }
    // A panic outside FMI calls goes to the previous hook (the default one prints it).
    let outside = std::panic::catch_unwind(|| panic!("a panic outside any FMI call"));
    assert!(outside.is_err());
    println!("child done");
}

#[test]
fn a_panic_inside_an_fmi_call_is_logged_and_nothing_reaches_stderr() {
    if !cfg!(unix) {
        return; // the hook is installed only where the library can be pinned
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "logging::panic_child", "--nocapture", "--test-threads=1"])
        .env(PANIC_CHILD, "1")
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(stdout.contains("logged 2: fmi2DoStep: internal error") && stdout.contains("child done"), "{stdout}");
    assert!(!stderr.contains("toy panics on purpose"), "stderr:\n{stderr}");
    assert!(stderr.contains("a panic outside any FMI call"), "the previous hook still runs outside: {stderr}");
}
