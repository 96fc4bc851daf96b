//! Telling this library's instances and FMU states apart from anything else.
//!
//! Every FMU of this workspace links its own copy of this crate, so a
//! `static` declared here has a different address in each loaded library:
//! that address ([`library`]) is the library's tag. An instance starts with a
//! `#[repr(C)]` [`Header`] holding a magic number, the tag of the library
//! that made it, a hash of the model type and, as plain C values, the
//! importer's logger callback, its environment and the instance name. An FMU
//! state (the `Boxed` of the `snapshot` module, a layer above) starts with the magic, the library tag
//! and the model hash too.
//!
//! What this can tell apart, and what not:
//! - an instance (or state) of this very library and model: accepted;
//! - an instance of another FMU of this project (another library, or another
//!   model type in the same binary), alive: refused with `fmi2Error`, and the
//!   refusal is logged through the logger callback *that instance* was given
//!   (the only one the call can reach: the header is plain C data, so reading
//!   it is safe across libraries, whereas the rest of a foreign instance is
//!   another library's Rust layout and is never touched);
//! - a freed instance of this project: refused (the magic is cleared on
//!   `fmi2FreeInstance`), as long as its memory has not been reused;
//! - NULL: refused.
//!
//! A pointer to anything else (another vendor's instance, a random or
//! dangling pointer) is read as if it were a header: if its first word is not
//! the magic it is refused without a message, but reading it at all may
//! crash the process. C cannot do better: only instances of this project's
//! FMUs are recognised.

use crate::ctypes::{fmi2CallbackLogger, fmi2ComponentEnvironment};
use crate::logging::Logger;
use crate::state::Api;
use std::any::TypeId;
use std::hash::{Hash, Hasher};
use std::os::raw::c_char;

/// First word of every live instance ("FMI2INS" and the header layout version 2).
pub const INSTANCE_MAGIC: u64 = 0x464d_4932_494e_5302;
/// First word of every live in-memory FMU state ("FMI2STA" and the layout version 2).
pub const STATE_MAGIC: u64 = 0x464d_4932_5354_4102;

/// The static whose address tags this library (one copy per loaded library).
static LIBRARY: u8 = 0;

/// The tag of the library this code is linked into.
pub fn library() -> usize {
    std::ptr::addr_of!(LIBRARY) as usize
}

/// A hash of the model type, telling two models apart inside one binary
/// (the ABI tests export several models into the same executable).
pub fn model_tag<M: 'static>() -> u64 {
    let mut h = Fold(FOLD_START);
    TypeId::of::<M>().hash(&mut h);
    h.finish()
}

/// Start of [`Fold`] (FNV-1a's offset basis).
const FOLD_START: u64 = 0xcbf2_9ce4_8422_2325;

/// The hasher of [`model_tag`]: a type id is already a hash of its type, so folding in what it
/// writes (FNV-1a's step per word, a bijection for the one word it writes) keeps distinct ids
/// distinct, at a fraction of the cost of the standard library's SipHash, which every FMI call
/// paid to check its instance.
struct Fold(u64);

impl Hasher for Fold {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0 ^ x).wrapping_mul(0x0100_0000_01b3);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// The model tag of instances and FMU states of `M` made through `api`: an FMI 3.0 instance of a
/// model has another tag than its FMI 2.0 instances, so that neither API accepts the other's
/// instances or states (the two APIs of one library share its tag).
pub fn api_model_tag<M: 'static>(api: Api) -> u64 {
    /// Tags FMI 3.0 instances of `M`.
    struct Fmi3;
    match api {
        Api::Fmi2 => model_tag::<M>(),
        Api::Fmi3 => model_tag::<(M, Fmi3)>(),
    }
}

/// The plain-C head of every instance: checked before anything else is trusted.
#[repr(C)]
pub struct Header {
    pub magic: u64,
    /// [`library`] of the library that made the instance.
    pub library: usize,
    /// [`model_tag`] of the instance's model.
    pub model: u64,
    /// The model identifier (a `'static` string of the library that made the instance).
    pub model_identifier: *const u8,
    pub model_identifier_len: usize,
    /// The importer's logger for this instance, its environment and the instance name
    /// (a NUL-terminated string owned by the instance).
    pub logger: Option<fmi2CallbackLogger>,
    pub environment: fmi2ComponentEnvironment,
    pub instance_name: *const c_char,
}

impl Header {
    /// The header of a new instance of `M` made by this library, logging through `logger`.
    pub fn new<M: 'static>(model_identifier: &'static str, logger: &Logger) -> Self {
        Self::new_for::<M>(Api::Fmi2, model_identifier, logger)
    }

    /// The header of a new instance of `M` made by this library through `api`.
    pub fn new_for<M: 'static>(api: Api, model_identifier: &'static str, logger: &Logger) -> Self {
        let (callback, environment, instance_name) = logger.raw_parts();
        Header {
            magic: INSTANCE_MAGIC,
            library: library(),
            model: api_model_tag::<M>(api),
            model_identifier: model_identifier.as_ptr(),
            model_identifier_len: model_identifier.len(),
            logger: callback,
            environment,
            instance_name,
        }
    }

    /// Whether this header is that of a live instance of `M` made by this library.
    pub fn is_ours<M: 'static>(&self) -> bool {
        self.is_ours_for::<M>(Api::Fmi2)
    }

    /// Whether this header is that of a live instance of `M` made by this library through `api`.
    pub fn is_ours_for<M: 'static>(&self, api: Api) -> bool {
        self.magic == INSTANCE_MAGIC && self.library == library() && self.model == api_model_tag::<M>(api)
    }

    /// The model identifier the header names (capped, lossy: it may come from another library).
    ///
    /// # Safety
    /// `self` is the header of a live instance of this project (its magic matched).
    pub unsafe fn model_identifier(&self) -> String {
        if self.model_identifier.is_null() {
            return "?".into();
        }
        let bytes = std::slice::from_raw_parts(self.model_identifier, self.model_identifier_len.min(256));
        String::from_utf8_lossy(bytes).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn models_and_their_two_apis_have_distinct_tags() {
        struct A;
        struct B;
        let tags = [
            api_model_tag::<A>(Api::Fmi2),
            api_model_tag::<A>(Api::Fmi3),
            api_model_tag::<B>(Api::Fmi2),
            api_model_tag::<B>(Api::Fmi3),
            model_tag::<u8>(),
        ];
        for (i, a) in tags.iter().enumerate() {
            assert!(tags[i + 1..].iter().all(|b| a != b), "{tags:x?}");
        }
        assert_eq!(model_tag::<A>(), api_model_tag::<A>(Api::Fmi2), "the same type, the same tag");
    }
}
