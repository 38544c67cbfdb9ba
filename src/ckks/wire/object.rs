//! One mechanism for every wire type: a type describes its body, and the
//! generic [`encode`] / [`decode`] add the header, the exact-length check
//! and the public `to_bytes` / `from_bytes` / `serialized_len` methods.

use super::codec::{HEADER_LEN, Reader, Writer};
use super::error::{ObjectKind, WireError};
use crate::ckks::Params;

/// A type with a wire body (everything after the 16-byte header).
pub(crate) trait WireObject: Sized {
    const KIND: ObjectKind;
    /// Whether `self` belongs to `params` and has the shape they imply, so
    /// that its body can be written (engine-made objects always do).
    fn fits(&self, params: &Params) -> bool;
    /// The fingerprint written in the header.
    fn fingerprint_for(&self, params: &Params) -> u64;
    /// Body length in bytes (only called when `fits`).
    fn body_len(&self, params: &Params) -> usize;
    /// Writes the body (only called when `fits`).
    fn write_body(&self, params: &Params, w: &mut Writer);
    /// Reads and validates the body.
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError>;
}

/// Header + body; an object that does not fit `params` is written as its
/// header alone, which every decoder rejects (truncated, or fingerprint
/// mismatch), so a mix-up can never decode into a wrong object.
pub(crate) fn encode<T: WireObject>(x: &T, params: &Params) -> Vec<u8> {
    let mut w = Writer::new(T::KIND, x.fingerprint_for(params), encoded_len(x, params));
    if x.fits(params) {
        x.write_body(params, &mut w);
    }
    w.finish()
}

/// The length [`encode`] produces, without encoding.
pub(crate) fn encoded_len<T: WireObject>(x: &T, params: &Params) -> usize {
    HEADER_LEN
        + if x.fits(params) {
            x.body_len(params)
        } else {
            0
        }
}

/// Validates header, body and exact length.
pub(crate) fn decode<T: WireObject>(params: &Params, bytes: &[u8]) -> Result<T, WireError> {
    let mut r = Reader::open(params, bytes, T::KIND)?;
    let x = T::read_body(params, &mut r)?;
    r.finish()?;
    Ok(x)
}

/// The public wire methods of each type, all delegating to the generic ones.
macro_rules! wire_methods {
    ($($t:ty),* $(,)?) => {$(
        impl $t {
            /// The versioned binary form (see docs/wire-format.md), for
            /// sending to a peer that holds the same `params`.
            pub fn to_bytes(&self, params: &$crate::ckks::Params) -> Vec<u8> {
                $crate::ckks::wire::object::encode(self, params)
            }
            /// Reads bytes from [`Self::to_bytes`], validating every field
            /// (never panics on any input).
            pub fn from_bytes(
                params: &$crate::ckks::Params,
                bytes: &[u8],
            ) -> Result<Self, $crate::ckks::wire::WireError> {
                $crate::ckks::wire::object::decode(params, bytes)
            }
            /// Length of [`Self::to_bytes`] without encoding (bandwidth reports).
            pub fn serialized_len(&self, params: &$crate::ckks::Params) -> usize {
                $crate::ckks::wire::object::encoded_len(self, params)
            }
        }
    )*};
}
pub(crate) use wire_methods;
