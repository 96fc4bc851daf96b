//! The C types of FMI 3.0, with the layout of the standard headers (`fmi3PlatformTypes.h`,
//! `fmi3FunctionTypes.h`): the leaf of this crate, which imports nothing from it.

#![allow(non_camel_case_types)]

use std::ffi::c_void;
use std::os::raw::c_char;

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
/// C99 `bool`: one byte, read as "not zero" (a byte other than 0 and 1 is not undefined
/// behaviour here, as it would be for a Rust `bool`).
pub type fmi3Boolean = u8;
pub type fmi3Clock = u8;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const u8;
pub type fmi3String = *const c_char;
pub type fmi3Float64 = f64;
/// `fmi3IntervalQualifier` and `fmi3DependencyKind`: C enums.
pub type fmi3Enum = std::os::raw::c_int;

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum fmi3Status {
    OK = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

impl From<fmi2::ctypes::fmi2Status> for fmi3Status {
    /// The same values (FMI 2.0's `fmi2Pending` never comes out of this layer: an error).
    fn from(s: fmi2::ctypes::fmi2Status) -> Self {
        use fmi2::ctypes::fmi2Status as S;
        match s {
            S::OK => fmi3Status::OK,
            S::Warning => fmi3Status::Warning,
            S::Discard => fmi3Status::Discard,
            S::Error | S::Pending => fmi3Status::Error,
            S::Fatal => fmi3Status::Fatal,
        }
    }
}

/// `fmi3LogMessageCallback`.
pub type fmi3LogMessageCallback = fmi2::logging::Fmi3LogMessage;
/// `fmi3IntermediateUpdateCallback` (never called: `providesIntermediateUpdate` is false).
pub type fmi3IntermediateUpdateCallback = unsafe extern "C" fn(
    fmi3InstanceEnvironment,
    f64,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    *mut fmi3Boolean,
    *mut f64,
);
/// `fmi3ClockUpdateCallback`, `fmi3LockPreemptionCallback`, `fmi3UnlockPreemptionCallback`
/// (Scheduled Execution, which this layer does not implement).
pub type fmi3ClockUpdateCallback = unsafe extern "C" fn(fmi3InstanceEnvironment);
pub type fmi3PreemptionCallback = unsafe extern "C" fn();

/// What `fmi3GetFloat64` and friends take besides the instance, for the types no variable of
/// this layer has: kept as raw pointers, never read.
pub type Untyped = *mut c_void;
