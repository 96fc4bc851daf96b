//! FMU states: fmi2GetFMUstate/fmi2SetFMUstate/fmi2FreeFMUstate, serialization into a fresh
//! instance, and serialized or in-memory states that are refused.

use crate::common::*;
use fmi2::ctypes::{fmi2FMUstate, fmi2Status};
use fmi2::Model;
use std::os::raw::c_char;
use std::ptr;

// ---------------------------------------------------------------------------
// FMU states.
// ---------------------------------------------------------------------------

#[test]
fn get_and_set_fmu_state_restores_values_and_time() {
    let fmu = Fmu::new("state");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    for k in 0..3 {
        assert_eq!(fmu.step(k as f64 * 0.1, 0.1), OK);
    }
    let at_s = fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1;
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        assert!(!s.is_null());
        assert_eq!(fmu.set_real(&[VR_U, VR_GAIN], &[-1.0, 7.0]), OK);
        assert_eq!(fmu.step(0.3, 0.1), OK);
        assert_eq!(fmu.step(0.4, 0.1), OK);
        let later = fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1;
        assert_ne!(later, at_s);

        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_U, VR_GAIN, VR_X, VR_Y, VR_Z]).1, at_s);
        // Time is restored: 0.5 is no longer the communication point, 0.3 is.
        assert_eq!(fmu.step(0.5, 0.1), Error);
        assert_contains(&fmu.one_message(Error), &["does not match"]);
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert!((t - 0.3).abs() < 1e-12, "{t}");
        assert_eq!(fmu.step(t, 0.1), OK);

        // Getting into an existing state overwrites it in place.
        let mut s2 = s;
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s2), OK);
        assert_eq!(s2, s, "the same state object is reused");
        let now = fmu.get_real(&[VR_X]).1;
        assert_eq!(fmu.step(0.4, 0.1), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_X]).1, now, "the state holds the newer snapshot");

        // Set state also works back into an earlier life-cycle state.
        assert_eq!(fmi2Reset(fmu.c), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmu.get_real(&[VR_X]).1, now);
        assert_eq!(fmu.step(0.4, 0.1), OK);

        // Free: pointer becomes NULL; freeing NULL again is fine.
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
        assert!(s.is_null());
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
    assert!(fmu.log.take().is_empty());
}

#[test]
fn fmu_state_null_pointers_are_refused() {
    let fmu = Fmu::new("nulls");
    fmu.init();
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK);
        let mut buf = vec![0 as c_char; size];
        let bp = buf.as_mut_ptr();
        let sp = s;

        type Call<'a> = Box<dyn Fn() -> fmi2Status + 'a>;
        let cases: &[(&str, Call, &[&str])] = &[
            (
                "get into NULL",
                Box::new(|| fmi2GetFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2GetFMUstate", "pointer is NULL"],
            ),
            (
                "set NULL",
                Box::new(|| fmi2SetFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2SetFMUstate", "FMUstate is NULL"],
            ),
            (
                "free through NULL",
                Box::new(|| fmi2FreeFMUstate(fmu.c, ptr::null_mut())),
                &["fmi2FreeFMUstate", "pointer is NULL"],
            ),
            (
                "size of NULL",
                Box::new(|| fmi2SerializedFMUstateSize(fmu.c, ptr::null_mut(), &mut 0)),
                &["fmi2SerializedFMUstateSize", "FMUstate is NULL"],
            ),
            (
                "size into NULL",
                Box::new(|| fmi2SerializedFMUstateSize(fmu.c, sp, ptr::null_mut())),
                &["fmi2SerializedFMUstateSize", "size pointer is NULL"],
            ),
            (
                "serialize NULL",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, ptr::null_mut(), bp, size)),
                &["fmi2SerializeFMUstate", "FMUstate is NULL"],
            ),
            (
                "serialize into NULL",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, sp, ptr::null_mut(), size)),
                &["fmi2SerializeFMUstate", "serializedState is NULL"],
            ),
            (
                "serialize into a short buffer",
                Box::new(|| fmi2SerializeFMUstate(fmu.c, sp, bp, size - 1)),
                &["fmi2SerializeFMUstate", "too small"],
            ),
            (
                "deserialize NULL bytes",
                Box::new(|| fmi2DeSerializeFMUstate(fmu.c, ptr::null(), size, &mut ptr::null_mut())),
                &["fmi2DeSerializeFMUstate", "serializedState is NULL"],
            ),
            (
                "deserialize into NULL",
                Box::new(|| fmi2DeSerializeFMUstate(fmu.c, bp, size, ptr::null_mut())),
                &["fmi2DeSerializeFMUstate", "FMUstate pointer is NULL"],
            ),
            (
                "set a foreign pointer",
                Box::new(|| {
                    let mut junk = [0u64; 16];
                    fmi2SetFMUstate(fmu.c, junk.as_mut_ptr() as fmi2FMUstate)
                }),
                &["fmi2SetFMUstate", "not a live state"],
            ),
        ];
        for (what, call, parts) in cases {
            assert_eq!(call(), Error, "{what}");
            assert_contains(&fmu.one_message(Error), parts);
        }
        // The state itself is untouched and still usable.
        assert_eq!(fmi2SerializeFMUstate(fmu.c, s, buf.as_mut_ptr(), size), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
}

/// Runs `fmu` for `n` steps of 0.1 from `t0` with a varying input; returns all outputs, step by step.
fn run(fmu: &Fmu, t0: f64, n: usize) -> Vec<Vec<f64>> {
    let mut t = t0;
    let mut out = Vec::new();
    for k in 0..n {
        assert_eq!(fmu.set_real(&[VR_U], &[(k as f64 * 0.7).sin()]), OK);
        assert_eq!(fmu.step(t, 0.1), OK, "{:?}", fmu.log.take());
        t += 0.1;
        out.push(fmu.outputs());
    }
    out
}

fn serialize(fmu: &Fmu, s: fmi2FMUstate) -> Vec<u8> {
    unsafe {
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, s, &mut size), OK);
        let mut buf = vec![0u8; size + 16];
        assert_eq!(fmi2SerializeFMUstate(fmu.c, s, buf.as_mut_ptr() as *mut c_char, buf.len()), OK);
        buf.truncate(size);
        buf
    }
}

#[test]
fn serialized_state_continues_identically_in_a_fresh_instance() {
    let a = Fmu::new("writer");
    a.init_with(0.0, &[(VR_T, 0.7), (VR_GAIN, 1.5)]);
    run(&a, 0.0, 5);
    let t_s = {
        let mut t = 0.0;
        unsafe { assert_eq!(fmi2GetRealStatus(a.c, LAST_SUCCESSFUL_TIME, &mut t), OK) };
        t
    };
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(a.c, &mut s), OK) };
    let bytes = serialize(&a, s);
    assert_eq!(&bytes[..8], b"FMI2RSST");
    let expected = run(&a, t_s, 20);
    drop(a); // the writer is gone; its in-memory state `s` lives on

    // The in-memory state restores into another instance of the same FMU.
    let m = Fmu::new("memory");
    unsafe {
        assert_eq!(fmi2SetFMUstate(m.c, s), OK);
        assert_eq!(run(&m, t_s, 3)[..], expected[..3]);
        assert_eq!(fmi2FreeFMUstate(m.c, &mut s), OK);
        assert!(s.is_null());
    }
    assert!(m.log.take().is_empty());
    drop(m);

    let b = Fmu::new("reader");
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(b.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert!(!s.is_null());
        assert_eq!(fmi2SetFMUstate(b.c, s), OK);
        // The tunable gain and fixed T came along.
        assert_eq!(b.get_real(&[VR_T, VR_GAIN]).1, vec![0.7, 1.5]);
        let actual = run(&b, t_s, 20);
        for (k, (e, a)) in expected.iter().zip(&actual).enumerate() {
            for (x, y) in e.iter().zip(a) {
                assert_eq!(x.to_bits(), y.to_bits(), "step {k}: {e:?} vs {a:?}");
            }
        }
        // The same bytes re-serialize identically.
        let again = serialize(&b, s);
        assert_eq!(again, bytes);
        // Deserializing into an existing state reuses it.
        let old = s;
        assert_eq!(fmi2DeSerializeFMUstate(b.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert_eq!(s, old);
        assert_eq!(fmi2FreeFMUstate(b.c, &mut s), OK);
        assert!(s.is_null());
    }
    assert!(b.log.take().is_empty());

    // The generic functions behind the symbols do the same.
    let c = Fmu::new("generic");
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(
            fmi2::ffi::deserialize_fmu_state::<Toy>(c.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s),
            OK
        );
        assert_eq!(fmi2::ffi::set_fmu_state::<Toy>(c.c, s), OK);
        assert_eq!(fmi2::ffi::do_step::<Toy>(c.c, t_s, 0.1, 1), OK);
        assert_eq!(fmi2::ffi::free_fmu_state::<Toy>(c.c, &mut s), OK);
    }
}

#[test]
fn bad_serialized_bytes_are_refused() {
    let fmu = Fmu::new("bytes");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    let good = serialize(&fmu, s);
    let guid_len = guid().len();
    let payload_at = 16 + guid_len + 8;
    let n = good.len();

    let deserialize = |bytes: &[u8]| -> (fmi2Status, String) {
        let mut out: fmi2FMUstate = ptr::null_mut();
        let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut out) };
        assert!(out.is_null(), "no state on failure");
        (status, fmu.one_message(status))
    };

    // One byte flipped, at offsets in every field.
    let flips: &[(&str, usize, &[&str])] = &[
        ("magic", 0, &["bad magic"]),
        ("magic end", 7, &["bad magic"]),
        ("format version", 8, &["format version"]),
        ("GUID length", 12, &["serialized FMU state"]),
        ("GUID length high byte", 15, &["truncated"]),
        ("GUID", 16, &["belongs to the FMU with GUID"]),
        ("GUID end", 16 + guid_len - 1, &["belongs to the FMU with GUID"]),
        ("payload length", 16 + guid_len, &["serialized FMU state"]),
        ("payload start", payload_at, &["checksum"]),
        ("payload middle", payload_at + (n - 32 - payload_at) / 2, &["checksum"]),
        ("checksum start", n - 32, &["checksum"]),
        ("checksum end", n - 1, &["checksum"]),
    ];
    for (what, at, parts) in flips {
        let mut bad = good.clone();
        bad[*at] ^= 0x5a;
        let (status, message) = deserialize(&bad);
        assert_eq!(status, Error, "{what}");
        assert_contains(&message, &["fmi2DeSerializeFMUstate: "]);
        assert_contains(&message, parts);
    }
    // And every other offset, with every single-bit flip of it: never accepted.
    for at in 0..n {
        for bit in 0..8 {
            let mut bad = good.clone();
            bad[at] ^= 1 << bit;
            assert_eq!(deserialize(&bad).0, Error, "bit {bit} of byte {at}");
        }
    }

    // Truncated at several lengths, and extended.
    for len in [0, 1, 7, 8, 12, 16, 16 + guid_len, payload_at, n - 32, n - 1] {
        let (status, message) = deserialize(&good[..len]);
        assert_eq!(status, Error, "length {len}");
        assert_contains(&message, &["fmi2DeSerializeFMUstate: ", "truncated"]);
    }
    let mut long = good.clone();
    long.push(0);
    let (status, message) = deserialize(&long);
    assert_eq!(status, Error);
    assert_contains(&message, &["1 unexpected trailing bytes"]);

    // Wrong magic.
    let mut bad = good.clone();
    bad[..8].copy_from_slice(b"NOTMAGIC");
    let (status, message) = deserialize(&bad);
    assert_eq!(status, Error);
    assert_contains(&message, &["not a serialized FMU state", "bad magic"]);

    // A well-formed state of another FMU (another GUID, valid checksum).
    let other_guid = "{12345678-0000-0000-0000-000000000000}";
    let snapshot = fmi2::snapshot::Snapshot::<Toy> {
        state: fmi2::state::State::StepComplete,
        time: 0.0,
        start_time: 0.0,
        last_successful_time: 0.0,
        stop_time: None,
        terminated: false,
        outputs_stale: true,
        model: Toy::new(),
        running: Some(ToyRun::default()),
    };
    let foreign = fmi2::snapshot::serialize(other_guid, &snapshot).unwrap();
    let (status, message) = deserialize(&foreign);
    assert_eq!(status, Error);
    assert_contains(&message, &["belongs to the FMU with GUID", other_guid, &guid()]);
    // The same snapshot with our GUID is accepted: only the GUID was wrong.
    let ours = fmi2::snapshot::serialize(&guid(), &snapshot).unwrap();
    let mut out: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(fmu.c, ours.as_ptr() as *const c_char, ours.len(), &mut out), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut out), OK);
    }

    // After all that, the good bytes still work and the instance is fine.
    let (status, _) = {
        let mut out: fmi2FMUstate = ptr::null_mut();
        let st = unsafe { fmi2DeSerializeFMUstate(fmu.c, good.as_ptr() as *const c_char, good.len(), &mut out) };
        unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut out), OK) };
        (st, ())
    };
    assert_eq!(status, OK);
    assert_eq!(fmu.step(0.1, 0.1), OK);
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK) };
    assert!(fmu.log.take().is_empty());
}

/// A snapshot of `fmu` after `edit`, serialized with a valid checksum.
fn crafted(fmu: &Fmu, edit: impl Fn(&mut fmi2::snapshot::Snapshot<Toy>)) -> Vec<u8> {
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut s), OK) };
    let mut snapshot = unsafe { (*(s as *mut fmi2::snapshot::Boxed<Toy>)).snapshot.clone() };
    unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK) };
    edit(&mut snapshot);
    fmi2::snapshot::serialize(&guid(), &snapshot).unwrap()
}

#[test]
fn crafted_states_with_a_valid_checksum_are_validated_before_they_replace_the_live_one() {
    let fmu = Fmu::new("crafted");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    let before = fmu.outputs();
    type Edit = fn(&mut fmi2::snapshot::Snapshot<Toy>);
    let cases: &[(&str, Edit, &[&str])] = &[
        ("NaN state", |s| s.model.x = f64::NAN, &["toy.x = NaN is not finite"]),
        ("infinite output", |s| s.model.y = f64::INFINITY, &["toy.y = inf is not finite"]),
        ("parameter out of range", |s| s.model.t = 0.0, &["'T' = 0 is outside its allowed range [1e-6, +inf]"]),
        ("NaN input", |s| s.model.u = f64::NAN, &["'u' = NaN is not finite"]),
        ("integer out of range", |s| s.model.mode = 7, &["'mode' = 7 is outside its allowed range [0, 1]"]),
        ("invariant", |s| s.model.label = String::new(), &["label \"\" is not one its setter accepts"]),
        ("time", |s| s.time = f64::NAN, &["its time NaN is not finite"]),
        ("stop time", |s| s.stop_time = Some(f64::INFINITY), &["its stopTime inf is not finite"]),
    ];
    for (what, edit, parts) in cases {
        let bytes = crafted(&fmu, edit);
        let mut s: fmi2FMUstate = ptr::null_mut();
        let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s) };
        assert_eq!(status, Error, "{what}");
        assert!(s.is_null(), "{what}: no state on failure");
        let message = fmu.one_message(Error);
        assert_contains(&message, &["fmi2DeSerializeFMUstate: serialized FMU state refused: "]);
        assert_contains(&message, parts);
        // The same candidate as an in-memory state: fmi2SetFMUstate refuses it too.
        let mut good: fmi2FMUstate = ptr::null_mut();
        unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut good), OK) };
        unsafe { edit(&mut (*(good as *mut fmi2::snapshot::Boxed<Toy>)).snapshot) };
        assert_eq!(unsafe { fmi2SetFMUstate(fmu.c, good) }, Error, "{what}");
        let message = fmu.one_message(Error);
        assert_contains(&message, &["fmi2SetFMUstate: FMU state refused: "]);
        assert_contains(&message, parts);
        unsafe { assert_eq!(fmi2FreeFMUstate(fmu.c, &mut good), OK) };
        // The instance kept its state.
        assert_eq!(fmu.outputs(), before, "{what}");
    }
    // The unedited state is accepted, and the run goes on.
    let bytes = crafted(&fmu, |_| {});
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s), OK);
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK);
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
    assert_eq!(fmu.step(0.1, 0.1), OK);
    assert!(fmu.log.take().is_empty());
}

/// Restores `bytes` (a serialized state) into `fmu`, asserting that it is accepted.
fn restore(fmu: &Fmu, bytes: &[u8]) {
    let mut s: fmi2FMUstate = ptr::null_mut();
    unsafe {
        let status = fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s);
        assert_eq!(status, OK, "{:?}", fmu.log.take());
        assert_eq!(fmi2SetFMUstate(fmu.c, s), OK, "{:?}", fmu.log.take());
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut s), OK);
    }
}

/// A crafted state every number of which is finite and in range (so the validation lets it in),
/// but whose outputs overflow: they are refused when read, and a step that makes them is
/// discarded, never completed with fmi2OK.
#[test]
fn a_state_whose_outputs_come_out_non_finite_is_discarded_at_the_step_and_refused_at_the_get() {
    let fmu = Fmu::new("overflow");
    fmu.init_with(0.0, &[(VR_U, 1.0)]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    // y = gain x = 2e308 overflows; held, x stays where it is
    let bytes = crafted(&fmu, |s| {
        (s.model.x, s.model.hold, s.outputs_stale) = (1e308, true, true);
    });
    restore(&fmu, &bytes);
    assert!(fmu.log.take().is_empty(), "a finite state in range passes the validation");
    assert_eq!(fmu.get_real(&[VR_X]), (OK, vec![1e308]));
    assert_eq!(fmu.get_real(&[VR_X, VR_Y]).0, Error);
    assert_contains(&fmu.one_message(Error), &["fmi2GetReal: 'y' = inf is not finite in state StepComplete"]);
    assert_eq!(fmu.step(0.1, 0.1), Discard);
    assert_contains(
        &fmu.one_message(Discard),
        &["fmi2DoStep: step from t = 0.1 by 0.1 s discarded: the output 'y' came out inf, not finite"],
    );
    let mut t = 0.0;
    assert_eq!(unsafe { fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t) }, OK);
    assert_eq!(t, 0.1, "the step did not complete");
    assert_eq!(fmu.get_real(&[VR_X, VR_Z]), (OK, vec![1e308, 1e308 + 1.0]), "held, the state did not move");
    // restored to a good state, the run goes on
    let good = |s: &mut fmi2::snapshot::Snapshot<Toy>| {
        (s.model.x, s.model.y, s.model.hold, s.state) = (0.5, 1.0, false, fmi2::state::State::StepComplete)
    };
    restore(&fmu, &crafted(&fmu, good));
    assert_eq!(fmu.step(0.1, 0.1), OK);
    assert!(fmu.log.take().is_empty());

    // In initialization mode, an output the values set do not define is refused when read.
    let fmu = Fmu::new("overflow in initialization mode");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    restore(&fmu, &crafted(&fmu, |s| (s.model.x, s.outputs_stale) = (1e308, true)));
    assert_eq!(fmu.get_real(&[VR_Z]), (OK, vec![1e308]));
    assert_eq!(fmu.get_real(&[VR_Y]).0, Error);
    assert_contains(
        &fmu.one_message(Error),
        &["fmi2GetReal: 'y' = inf is not finite in state InitializationMode", "checks the values set as a whole"],
    );
}

/// Inputs and parameters in range that drive the state to overflow: the step that makes an
/// output non-finite is discarded, its values are refused when read, and the last successful
/// time is that of the last finite step.
#[test]
fn a_step_that_overflows_is_discarded_and_leaves_the_last_finite_state() {
    let fmu = Fmu::new("euler");
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.set_integer(&[VR_MODE], &[1]), OK); // forward Euler, unstable at h >> T
    assert_eq!(fmu.set_real(&[VR_T, VR_U], &[1e-6, 1e6]), OK);
    unsafe { assert_eq!(fmi2ExitInitializationMode(fmu.c), OK) };
    let (mut t, mut last) = (0.0, fmu.outputs());
    loop {
        let status = fmu.step(t, 1.0);
        if status != OK {
            assert_eq!(status, Discard);
            break;
        }
        t += 1.0;
        last = fmu.outputs();
        assert!(t < 100.0, "no overflow");
    }
    assert_contains(&fmu.one_message(Discard), &["discarded: the output '", "' came out ", "not finite"]);
    assert!(last.iter().all(|x| x.is_finite()));
    let mut t_ok = f64::NAN;
    assert_eq!(unsafe { fmi2GetRealStatus(fmu.c, LAST_SUCCESSFUL_TIME, &mut t_ok) }, OK);
    assert_eq!(t_ok, t, "the last completed step");
    assert_eq!(fmu.get_real(&[VR_Y]).0, Error, "the failed step's non-finite output is refused");
}
