//! What an untrusted cloud may hold, marked in the type system.
//!
//! [`CloudHeld`] is implemented (inside this crate only) for the types
//! whose disclosure reveals nothing about the secret key beyond what the
//! scheme's assumptions allow: parameters, evaluation keys and an evaluator
//! built from them, public keys, ciphertexts. [`SecretKey`](super::SecretKey)
//! and everything holding one (a decryptor, the plant's key set) do not
//! implement it. The cloud's session (`closed_loop::session`) names each of
//! its fields in a compile-time check that requires this trait, so a secret
//! key cannot be added to what the cloud holds without the build failing:
//!
//! ```compile_fail
//! fn on_the_cloud<T: flatcrypt::ckks::CloudHeld>(_: &T) {}
//! fn leak(sk: &flatcrypt::ckks::SecretKey) {
//!     on_the_cloud(sk); // error: SecretKey is not CloudHeld
//! }
//! ```
//!
//! ```
//! fn on_the_cloud<T: flatcrypt::ckks::CloudHeld>(_: &T) {}
//! fn fine(keys: &flatcrypt::ckks::EvaluationKeys, ct: &flatcrypt::ckks::Ciphertext) {
//!     on_the_cloud(keys);
//!     on_the_cloud(ct);
//! }
//! ```

use super::{
    Ciphertext, EvaluationKeys, Evaluator, GaloisKeys, Params, PublicKey, RelinKey,
    SeededCiphertext, Trim,
};

pub(crate) mod sealed {
    /// Only this crate decides what is public material.
    pub trait Sealed {}
}

/// Material an untrusted cloud may hold (see the module documentation).
pub trait CloudHeld: sealed::Sealed {}

macro_rules! cloud_held {
    ($($t:ty),* $(,)?) => {
        $(
            impl sealed::Sealed for $t {}
            impl CloudHeld for $t {}
        )*
    };
}

cloud_held!(
    Params,
    EvaluationKeys,
    Evaluator,
    RelinKey,
    GaloisKeys,
    PublicKey,
    Ciphertext,
    SeededCiphertext,
    Trim,
    u64,
    usize,
    bool,
    f64,
    String,
);

impl<T: CloudHeld> sealed::Sealed for std::sync::Arc<T> {}
impl<T: CloudHeld> CloudHeld for std::sync::Arc<T> {}
impl<T: CloudHeld> sealed::Sealed for Vec<T> {}
impl<T: CloudHeld> CloudHeld for Vec<T> {}
impl<T: CloudHeld> sealed::Sealed for Option<T> {}
impl<T: CloudHeld> CloudHeld for Option<T> {}

/// Compile-time check that a value is [`CloudHeld`] (what the cloud's
/// session calls on each of its fields).
pub fn cloud_held<T: CloudHeld + ?Sized>(_: &T) {}
