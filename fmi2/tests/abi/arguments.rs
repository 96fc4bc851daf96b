//! Arguments of fmi2Get*/fmi2Set*: bad value references and pointers, causality and variability
//! rules, parameter ranges and setters that refuse, and the lifetime of strings handed out.

use crate::common::*;
use fmi2::ctypes::{fmi2Status, fmi2String};
use std::ffi::CStr;
use std::os::raw::c_char;
use std::ptr;

// ---------------------------------------------------------------------------
// Arguments of fmi2Get*/fmi2Set*.
// ---------------------------------------------------------------------------

#[test]
fn get_and_set_argument_errors() {
    type Call = fn(&Fmu) -> fmi2Status;
    // (what, call, expected status, expected message parts or none)
    let cases: &[(&str, Call, fmi2Status, &[&str])] = &[
        (
            "unknown vr (get)",
            |f| f.get_real(&[VR_X, 99]).0,
            Error,
            &["fmi2GetReal", "unknown value reference 99", "9 variables"],
        ),
        ("first vr past the end", |f| f.get_real(&[N_VARS]).0, Error, &["unknown value reference 9"]),
        (
            "unknown vr (set)",
            |f| f.set_real(&[VR_U, 1000], &[1.0, 1.0]),
            Error,
            &["fmi2SetReal", "unknown value reference 1000"],
        ),
        (
            "wrong type: Real of an Integer",
            |f| f.get_real(&[VR_MODE]).0,
            Error,
            &["fmi2GetReal", "value reference 3 is 'mode'", "Integer", "not a Real"],
        ),
        (
            "wrong type: Integer of a Real",
            |f| {
                let mut v = 0;
                unsafe { fmi2GetInteger(f.c, &VR_U, 1, &mut v) }
            },
            Error,
            &["fmi2GetInteger", "'u'", "not a Integer"],
        ),
        (
            "wrong type: set Boolean on a String",
            |f| {
                let v = 1;
                unsafe { fmi2SetBoolean(f.c, &VR_LABEL, 1, &v) }
            },
            Error,
            &["fmi2SetBoolean", "'label'", "String", "not a Boolean"],
        ),
        (
            "wrong type: set String on a Real",
            |f| f.set_strings(&[VR_T], &["1"]),
            Error,
            &["fmi2SetString", "'T'", "not a String"],
        ),
        (
            "NULL vr with nvr > 0 (get)",
            |f| {
                let mut v = [0.0; 2];
                unsafe { fmi2GetReal(f.c, ptr::null(), 2, v.as_mut_ptr()) }
            },
            Error,
            &["fmi2GetReal", "'vr' is NULL", "nvr = 2"],
        ),
        (
            "NULL vr with nvr > 0 (set)",
            |f| {
                let v = [0.0];
                unsafe { fmi2SetReal(f.c, ptr::null(), 1, v.as_ptr()) }
            },
            Error,
            &["fmi2SetReal", "'vr' is NULL"],
        ),
        (
            "NULL value array (get)",
            |f| unsafe { fmi2GetReal(f.c, &VR_X, 1, ptr::null_mut()) },
            Error,
            &["fmi2GetReal", "'value' is NULL"],
        ),
        (
            "NULL value array (set)",
            |f| unsafe { fmi2SetInteger(f.c, &VR_MODE, 1, ptr::null()) },
            Error,
            &["fmi2SetInteger", "'value' is NULL"],
        ),
        (
            "NULL string value",
            |f| {
                let p = [ptr::null::<c_char>()];
                unsafe { fmi2SetString(f.c, &VR_LABEL, 1, p.as_ptr()) }
            },
            Error,
            &["fmi2SetString", "NULL"],
        ),
        ("nvr == 0 with NULL (get)", |f| unsafe { fmi2GetReal(f.c, ptr::null(), 0, ptr::null_mut()) }, OK, &[]),
        ("nvr == 0 with NULL (set)", |f| unsafe { fmi2SetReal(f.c, ptr::null(), 0, ptr::null()) }, OK, &[]),
        (
            "nvr == 0 with NULL (get string)",
            |f| unsafe { fmi2GetString(f.c, ptr::null(), 0, ptr::null_mut()) },
            OK,
            &[],
        ),
        (
            "set an output",
            |f| f.set_real(&[VR_X], &[1.0]),
            Error,
            &["fmi2SetReal", "cannot set 'x'", "it is an output"],
        ),
        (
            "set a fixed parameter after init",
            |f| f.set_real(&[VR_T], &[2.0]),
            Error,
            &["fmi2SetReal", "cannot set 'T'", "fixed parameter", "only before fmi2ExitInitializationMode"],
        ),
        (
            "set a fixed Integer parameter after init",
            |f| f.set_integer(&[VR_MODE], &[1]),
            Error,
            &["fmi2SetInteger", "'mode'", "fixed parameter"],
        ),
        (
            "set a fixed String parameter after init",
            |f| f.set_strings(&[VR_LABEL], &["new"]),
            Error,
            &["fmi2SetString", "'label'", "fixed parameter"],
        ),
        ("NaN input", |f| f.set_real(&[VR_U], &[f64::NAN]), Error, &["fmi2SetReal", "'u' = NaN rejected", "finite"]),
        ("+inf input", |f| f.set_real(&[VR_U], &[f64::INFINITY]), Error, &["fmi2SetReal", "'u' = inf rejected"]),
        (
            "-inf tunable parameter",
            |f| f.set_real(&[VR_GAIN], &[f64::NEG_INFINITY]),
            Error,
            &["fmi2SetReal", "'gain' = -inf rejected"],
        ),
        (
            "only the last value bad",
            |f| f.set_real(&[VR_U, VR_GAIN, VR_U], &[7.0, 9.0, f64::NAN]),
            Error,
            &["'u' = NaN"],
        ),
        (
            "good values before an output",
            |f| f.set_real(&[VR_U, VR_GAIN, VR_Y], &[7.0, 9.0, 1.0]),
            Error,
            &["cannot set 'y'"],
        ),
    ];
    for (what, call, status, parts) in cases {
        let fmu = Fmu::new("args");
        fmu.init_with(0.0, &[(VR_U, 0.5)]);
        assert_eq!(fmu.step(0.0, 0.25), OK);
        let before = fmu.get_real(&[VR_U, VR_T, VR_GAIN, VR_X, VR_Y, VR_Z]);
        let label = fmu.string(VR_LABEL);
        let mode = fmu.integer(VR_MODE);
        assert_eq!(call(&fmu), *status, "{what}");
        if *status == OK {
            assert!(fmu.log.take().is_empty(), "{what}");
        } else {
            assert_contains(&fmu.one_message(*status), parts);
        }
        // A rejected call changes nothing.
        assert_eq!(fmu.get_real(&[VR_U, VR_T, VR_GAIN, VR_X, VR_Y, VR_Z]), before, "{what}");
        assert_eq!(fmu.string(VR_LABEL), label, "{what}");
        assert_eq!(fmu.integer(VR_MODE), mode, "{what}");
        // And the instance still steps.
        assert_eq!(fmu.step(0.25, 0.25), OK, "{what}");
    }
}

#[test]
fn tunable_parameters_and_inputs_can_be_set_after_init() {
    let fmu = Fmu::new("tune");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 1.0), OK);
    let x = exact_step(0.0, 1.0, 1.0, 1.0);
    assert_eq!(fmu.outputs(), vec![x, 2.0 * x, x + 1.0]);
    // A new gain shows up in y at once, without a step; a new u shows in z (direct feedthrough).
    assert_eq!(fmu.set_real(&[VR_GAIN, VR_U], &[-3.0, 0.25]), OK);
    assert_eq!(fmu.outputs(), vec![x, -3.0 * x, x + 0.25]);
    assert!(fmu.log.take().is_empty());
}

#[test]
fn parameter_ranges_are_checked_at_set_time() {
    let fmu = Fmu::new("range");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
    }
    let real_cases: &[(f64, &[&str])] = &[
        (0.0, &["fmi2SetReal", "'T' = 0", "outside its allowed range [1e-6, +inf]"]),
        (-1.0, &["'T' = -1", "[1e-6, +inf]"]),
        (9e-7, &["'T' = 9e-7", "[1e-6, +inf]"]),
    ];
    for (v, parts) in real_cases {
        assert_eq!(fmu.set_real(&[VR_T], &[*v]), Error, "T = {v}");
        assert_contains(&fmu.one_message(Error), parts);
    }
    let int_cases: &[(i32, fmi2Status, &[&str])] = &[
        (2, Error, &["fmi2SetInteger", "'mode' = 2", "outside its allowed range [0, 1]"]),
        (-1, Error, &["'mode' = -1", "[0, 1]"]),
        (1, OK, &[]),
        (0, OK, &[]),
    ];
    for (v, status, parts) in int_cases {
        assert_eq!(fmu.set_integer(&[VR_MODE], &[*v]), *status, "mode = {v}");
        if *status == OK {
            assert!(fmu.log.take().is_empty());
        } else {
            assert_contains(&fmu.one_message(Error), parts);
        }
    }
    // The bounds themselves are inside.
    assert_eq!(fmu.set_real(&[VR_T], &[1e-6]), OK);
    unsafe { assert_eq!(fmi2EnterInitializationMode(fmu.c), OK) };
    assert_eq!(fmu.real(VR_T), 1e-6);
    assert_eq!(fmu.integer(VR_MODE), 0);
}

#[test]
fn cross_parameter_check_at_exit_initialization() {
    let fmu = Fmu::new("cross");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        // Within the declared min, so accepted at set time ...
        assert_eq!(fmu.set_real(&[VR_T], &[1e7]), OK);
        // ... but refused by the model as a whole.
        assert_eq!(fmi2ExitInitializationMode(fmu.c), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2ExitInitializationMode", "'T' = 10000000", "[1e-6, 1e6]"]);
        // Still in initialization mode: fix it and go on.
        assert_eq!(fmu.step(0.0, 0.1), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2DoStep", "illegal call sequence", "InitializationMode"]);
        assert_eq!(fmu.set_real(&[VR_T], &[1e6]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 0.1), OK);
    }
}

#[test]
fn string_setter_may_reject_and_nothing_changes() {
    let fmu = Fmu::new("str");
    assert_eq!(fmu.set_strings(&[VR_LABEL], &[""]), Error);
    assert_contains(&fmu.one_message(Error), &["fmi2SetString", "'label' rejected", "must not be empty"]);
    // The first value is applied and then rolled back when the second is refused.
    assert_eq!(fmu.set_strings(&[VR_LABEL, VR_LABEL], &["first", ""]), Error);
    assert_contains(&fmu.one_message(Error), &["'label' rejected"]);
    assert_eq!(fmu.set_strings(&[VR_LABEL], &["Grüße, 100%"]), OK);
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.string(VR_LABEL), "Grüße, 100%");
    assert_eq!(fmu.set_strings(&[VR_LABEL, VR_LABEL], &["second", ""]), Error);
    assert_eq!(fmu.string(VR_LABEL), "Grüße, 100%");
    // Invalid UTF-8 is refused.
    let bad = [0xffu8 as c_char, 0];
    let p = [bad.as_ptr()];
    fmu.log.take();
    assert_eq!(unsafe { fmi2SetString(fmu.c, &VR_LABEL, 1, p.as_ptr()) }, Error);
    assert_contains(&fmu.one_message(Error), &["fmi2SetString", "UTF-8"]);
}

#[test]
fn boolean_and_integer_parameters_take_effect() {
    let fmu = Fmu::new("bool");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert!(!fmu.boolean(VR_HOLD));
        let on = 5; // any non-zero value is fmi2True
        assert_eq!(fmi2SetBoolean(fmu.c, &VR_HOLD, 1, &on), OK);
        assert!(fmu.boolean(VR_HOLD));
        let mut raw = -7;
        assert_eq!(fmi2GetBoolean(fmu.c, &VR_HOLD, 1, &mut raw), OK);
        assert_eq!(raw, 1, "fmi2True is 1");
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
    assert_eq!(fmu.step(0.0, 1.0), OK);
    assert_eq!(fmu.real(VR_X), 0.0, "hold freezes the state");

    let euler = Fmu::new("euler");
    unsafe {
        assert_eq!(fmi2SetupExperiment(euler.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(euler.c), OK);
    }
    assert_eq!(euler.set_integer(&[VR_MODE], &[1]), OK);
    assert_eq!(euler.set_real(&[VR_T, VR_U], &[2.0, 1.0]), OK);
    unsafe { assert_eq!(fmi2ExitInitializationMode(euler.c), OK) };
    assert_eq!(euler.step(0.0, 0.5), OK);
    assert_eq!(euler.real(VR_X), 0.5 * 1.0 / 2.0);
}

// ---------------------------------------------------------------------------
// fmi2GetString.
// ---------------------------------------------------------------------------

#[test]
fn get_string_pointers_stay_valid_until_the_next_call() {
    let fmu = Fmu::new("strings");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_strings(&[VR_LABEL], &["first label"]), OK);
    let vrs = [VR_LABEL, VR_LABEL, VR_LABEL];
    let mut ptrs: [fmi2String; 3] = [ptr::null(); 3];
    unsafe {
        assert_eq!(fmi2GetString(fmu.c, vrs.as_ptr(), 3, ptrs.as_mut_ptr()), OK);
        // Other calls in between (Real, Integer, Set, DoStep) do not invalidate them.
        assert_eq!(fmu.get_real(&[VR_U, VR_X]).0, OK);
        assert_eq!(fmu.integer(VR_MODE), 0);
        assert_eq!(fmu.set_real(&[VR_U], &[1.0]), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(0.0, 0.1), OK);
        // A failing fmi2GetString does not either.
        let mut junk: fmi2String = ptr::null();
        assert_eq!(fmi2GetString(fmu.c, &VR_U, 1, &mut junk), Error);
        fmu.log.take();
        for p in ptrs {
            assert!(!p.is_null());
            assert_eq!(CStr::from_ptr(p).to_str().unwrap(), "first label");
        }
    }
    // A later call returns fresh, equally valid pointers.
    assert_eq!(fmu.string(VR_LABEL), "first label");
}
