//! Identity tags: instances and states that are NULL, freed, or made by another FMU library or
//! for another model are refused without being read.

use crate::common::*;
use fmi2::ctypes::{fmi2Component, fmi2FMUstate};
use std::ffi::c_void;
use std::ptr;

// ---------------------------------------------------------------------------
// NULL, freed and foreign instances and states.
// ---------------------------------------------------------------------------

#[test]
fn functions_refuse_a_null_instance() {
    unsafe {
        let c = ptr::null_mut();
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Error);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), Error);
        assert_eq!(fmi2Reset(c), Error);
        let mut v = 0.0;
        assert_eq!(fmi2GetReal(c, &VR_X, 1, &mut v), Error);
        fmi2FreeInstance(c); // a no-op
    }
}

/// What an instance of another FMU of this project looks like to this library: the plain-C
/// header (made by that library's copy of the layer, so with its library tag), then Rust data
/// this library must never read.
#[repr(C)]
struct ForeignInstance {
    header: fmi2::identity::Header,
    _rest: [u64; 64],
}

/// A foreign instance logging into `log` under `name`, from library `library`, model `M`.
fn foreign<M: 'static>(log: &Log, name: &str, library: usize) -> (Box<ForeignInstance>, fmi2::logging::Logger) {
    let logger = fmi2::logging::Logger::new(Some(logger()), log as *const Log as *mut c_void, name, false);
    let mut header = fmi2::identity::Header::new::<M>("OtherModel", &logger);
    header.library = library;
    // The rest is poison: reading it as an `Instance<Toy>` would crash or misbehave.
    (Box::new(ForeignInstance { header, _rest: [0xdead_beef_dead_beef; 64] }), logger)
}

#[test]
fn an_instance_of_another_fmu_is_refused_with_a_message_through_its_own_logger() {
    let log = Box::<Log>::default();
    let ours = Fmu::new("ours");
    ours.init();
    // Another library (another address of the layer's tag static), and another model in this
    // very binary: both refused.
    let other_library = fmi2::identity::library() ^ 0x10;
    let cases = [foreign::<Toy>(&log, "plant", other_library), foreign::<u8>(&log, "plant", fmi2::identity::library())];
    for (inst, _logger) in &cases {
        let c = &**inst as *const ForeignInstance as fmi2Component;
        unsafe {
            assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), Error);
            let mut v = 0.0;
            assert_eq!(fmi2GetReal(c, &VR_X, 1, &mut v), Error);
            assert_eq!(v, 0.0, "nothing written");
            assert_eq!(fmi2Reset(c), Error);
            fmi2FreeInstance(c);
        }
        let entries = log.take();
        assert_eq!(entries.len(), 4, "{entries:#?}");
        for (e, function) in entries.iter().zip(["fmi2DoStep", "fmi2GetReal", "fmi2Reset", "fmi2FreeInstance"]) {
            assert_eq!((e.status, e.instance.as_str(), e.category.as_str()), (Error, "plant", "logStatusError"));
            assert_contains(
                &e.message,
                &[function, "instance 'plant' is an instance of OtherModel from another FMU library, not of Toy"],
            );
        }
        // Not freed, not touched.
        assert_eq!(inst.header.magic, fmi2::identity::INSTANCE_MAGIC);
        assert!(inst._rest.iter().all(|&w| w == 0xdead_beef_dead_beef));
    }
    // A freed or never-made one is refused silently.
    let (mut dead, _l) = foreign::<Toy>(&log, "dead", fmi2::identity::library());
    dead.header.magic = 0;
    unsafe { assert_eq!(fmi2DoStep(&mut *dead as *mut ForeignInstance as fmi2Component, 0.0, 0.1, 1), Error) };
    assert!(log.take().is_empty());
    // Our own instance is unaffected.
    assert_eq!(ours.step(0.0, 0.1), OK);
    assert!(ours.log.take().is_empty());
}

#[test]
fn a_state_of_another_fmu_is_refused() {
    let fmu = Fmu::new("states");
    fmu.init();
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    // The same bytes as one of our states, but tagged by another library.
    let b = s as *mut fmi2::snapshot::Boxed<Toy>;
    unsafe {
        let library = (*b).library;
        (*b).library ^= 0x10;
        assert_eq!(fmi2SetFMUstate(fmu.c, s), Error);
        assert_contains(&fmu.one_message(Error), &["fmi2SetFMUstate", "a state of another FMU library"]);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), Error);
        fmu.log.take();
        (*b).library = library;
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
}
