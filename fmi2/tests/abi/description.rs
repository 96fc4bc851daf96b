//! The ABI's identity and self-description: version and platform strings, the model description
//! the binary writes and the GUID it accepts, and a model whose declaration breaks the rules.

use crate::common::*;
use fmi2::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};
use std::ffi::CStr;
use std::os::raw::c_char;
use std::ptr;

// ---------------------------------------------------------------------------
// Version, platform, model description.
// ---------------------------------------------------------------------------

#[test]
fn version_and_types_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
        // The generic functions behind the symbols agree.
        assert_eq!(CStr::from_ptr(fmi2::ffi::version()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2::ffi::types_platform()).to_str().unwrap(), "default");
    }
}

#[test]
fn model_description_is_valid_and_its_guid_is_accepted() {
    let md = fmi2::description::model_description::<Toy>();
    let problems = fmi2::model_description::rules::check(&md);
    assert!(problems.is_empty(), "{problems:#?}");
    let xml = fmi2::model_description::to_xml(&md);
    let start = xml.find("guid=\"").expect("guid attribute") + 6;
    let end = start + xml[start..].find('"').unwrap();
    let xml_guid = &xml[start..end];
    assert_eq!(xml_guid, guid());
    for name in ["\"u\"", "\"T\"", "\"gain\"", "\"mode\"", "\"hold\"", "\"label\"", "\"x\"", "\"y\"", "\"z\""] {
        assert!(xml.contains(name), "{name} missing from the description");
    }

    // The GUID written into the XML is the one the binary accepts.
    let log = Log::default();
    let cb = callbacks(&log, true);
    let (n, g) = (cstr("md"), cstr(xml_guid));
    let c = unsafe { fmi2Instantiate(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, 0) };
    assert!(!c.is_null(), "{:?}", log.take());
    unsafe { fmi2FreeInstance(c) };
    assert!(log.take().is_empty());

    // The binary's own copy of the description (snprintf-style).
    unsafe {
        let len = fmi2rsModelDescription(ptr::null_mut(), 0);
        assert_eq!(len, xml.len());
        let mut buf = vec![0 as c_char; len + 1];
        assert_eq!(fmi2rsModelDescription(buf.as_mut_ptr(), buf.len()), len);
        assert_eq!(CStr::from_ptr(buf.as_ptr()).to_str().unwrap(), xml);
        let mut small = vec![1 as c_char; 11];
        assert_eq!(fmi2rsModelDescription(small.as_mut_ptr(), small.len()), len);
        assert_eq!(CStr::from_ptr(small.as_ptr()).to_str().unwrap(), &xml[..10]);
    }
}

/// A model whose declaration breaks the rules: an output depending on a variable that does not
/// exist.
#[derive(Clone, Serialize, Deserialize, Debug, PartialEq)]
struct Broken {
    x: f64,
}

impl Model for Broken {
    fn info() -> ModelInfo {
        ModelInfo { model_name: "Broken", model_identifier: "Broken", ..Toy::info() }
    }

    fn variables() -> Vec<Variable<Self>> {
        vec![Variable::<Broken>::output("x", "Depends on nothing declared", None, |m| m.x).depends_on(&["nope"])]
    }

    fn new() -> Self {
        Broken { x: 0.0 }
    }

    type Running = ();

    fn start(&mut self, _ctx: &fmi2::Context) -> Result<(), fmi2::ModelError> {
        Ok(())
    }

    fn do_step(&mut self, _running: &mut (), _ctx: &fmi2::Context, _step: f64) -> Result<(), fmi2::ModelError> {
        Ok(())
    }
}

#[test]
fn a_description_that_breaks_the_rules_is_refused_at_instantiation_with_the_reason_logged() {
    let written = fmi2::description::written::<Broken>();
    let why = written.as_ref().as_ref().expect_err("the description is invalid");
    assert_contains(why, &["cannot be built", "nope"]);
    let log = Box::<Log>::default();
    let cb = callbacks(&log, true);
    let (n, g) = (cstr("broken"), cstr("{00000000-0000-0000-0000-000000000000}"));
    let c = unsafe { fmi2::ffi::instantiate::<Broken>(n.as_ptr(), 1, g.as_ptr(), ptr::null(), &*cb, 0, 0) };
    assert!(c.is_null());
    let entries = log.take();
    assert_eq!(entries.len(), 1, "{entries:#?}");
    assert_contains(&entries[0].message, &["fmi2Instantiate", "cannot be built", "nope"]);
    // The valid model's description is written once and shared: the same string every time.
    let (a, b) = (fmi2::description::written::<Toy>(), fmi2::description::written::<Toy>());
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    assert_eq!(a.as_ref().as_ref().unwrap().guid, guid());
}
