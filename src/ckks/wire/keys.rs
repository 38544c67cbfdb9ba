//! Wire bodies of the public keys: the public key (b, a), key-switching
//! keys as their digit polynomials, Galois keys by element (permutations
//! are recomputed on reading, never trusted), and the evaluation-key
//! bundle a plant ships to the cloud once.

use super::codec::{Reader, Writer, poly_fits, poly_len};
use super::error::{ObjectKind, WireError};
use super::object::{WireObject, wire_methods};
use crate::ckks::keys::rotation_element;
use crate::ckks::levels::Partition;
use crate::ckks::{
    CkksError, Evaluator, GaloisKey, GaloisKeys, KeySwitchKey, Params, PublicKey, RelinKey,
};
use crate::math::automorphism::Automorphism;
use crate::math::modular::Modulus;

/// q_0..q_L then p_0..p_{K−1}: the limbs every key is stored over.
fn full_chain(params: &Params) -> &[Modulus] {
    &params.0.moduli
}

impl WireObject for PublicKey {
    const KIND: ObjectKind = ObjectKind::PublicKey;
    fn fits(&self, params: &Params) -> bool {
        let m = full_chain(params);
        self.fingerprint == params.fingerprint()
            && poly_fits(&self.b, m, params.n())
            && poly_fits(&self.a, m, params.n())
    }
    fn fingerprint_for(&self, _: &Params) -> u64 {
        self.fingerprint
    }
    fn body_len(&self, params: &Params) -> usize {
        2 * poly_len(full_chain(params), params.n())
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        w.poly(&self.b, full_chain(params));
        w.poly(&self.a, full_chain(params));
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        let (m, n) = (full_chain(params), params.n());
        Ok(PublicKey {
            b: r.poly("public key b", m, n)?,
            a: r.poly("public key a", m, n)?,
            fingerprint: params.fingerprint(),
        })
    }
}

/// Key-switching key body: digit count (u8), then (b_j, a_j) per digit.
/// The digits follow the partition of the key's type (relinearization or
/// Galois), which the parameters fix; the count must match it.
mod ksk {
    use super::*;

    pub fn fits(k: &KeySwitchKey, params: &Params, partition: Partition) -> bool {
        let m = full_chain(params);
        k.fingerprint == params.fingerprint()
            && k.partition == partition
            && k.digits.len() == params.digit_count(partition)
            && k.digits
                .iter()
                .flatten()
                .all(|p| poly_fits(p, m, params.n()))
    }

    pub fn len(params: &Params, partition: Partition) -> usize {
        1 + params.digit_count(partition) * 2 * poly_len(full_chain(params), params.n())
    }

    pub fn write(k: &KeySwitchKey, params: &Params, w: &mut Writer) {
        w.u8(k.digits.len() as u8); // = digit count ≤ L + 1 ≤ 64 (checked in fits)
        for p in k.digits.iter().flatten() {
            w.poly(p, full_chain(params));
        }
    }

    pub fn read(
        params: &Params,
        r: &mut Reader<'_>,
        partition: Partition,
    ) -> Result<KeySwitchKey, WireError> {
        let offset = r.pos();
        let found = r.u8("digit count")? as usize;
        let expected = params.digit_count(partition);
        if found != expected {
            return Err(WireError::DigitCountMismatch {
                offset,
                expected,
                found,
            });
        }
        let (m, n) = (full_chain(params), params.n());
        let digits = (0..found)
            .map(|_| Ok([r.poly("key digit b", m, n)?, r.poly("key digit a", m, n)?]))
            .collect::<Result<Vec<_>, WireError>>()?;
        Ok(KeySwitchKey {
            digits,
            partition,
            fingerprint: params.fingerprint(),
        })
    }
}

impl WireObject for RelinKey {
    const KIND: ObjectKind = ObjectKind::RelinKey;
    fn fits(&self, params: &Params) -> bool {
        ksk::fits(&self.0, params, Partition::Relin)
    }
    fn fingerprint_for(&self, _: &Params) -> u64 {
        self.0.fingerprint
    }
    fn body_len(&self, params: &Params) -> usize {
        ksk::len(params, Partition::Relin)
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        ksk::write(&self.0, params, w)
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        ksk::read(params, r, Partition::Relin).map(RelinKey)
    }
}

/// Galois keys body: count (u16), then per key its element (u32) and its
/// key-switching key; rotations by increasing step, conjugation last.
mod galois {
    use super::*;

    /// The keys in canonical order, each with the element it must carry.
    fn canonical<'a>(g: &'a GaloisKeys, params: &Params) -> Vec<(usize, &'a GaloisKey)> {
        let rot = g
            .rotations
            .iter()
            .map(|(&step, k)| (rotation_element(params, step), k));
        let conj = g.conjugation.iter().map(|k| (2 * params.n() - 1, k));
        rot.chain(conj).collect()
    }

    pub fn fits(g: &GaloisKeys, params: &Params) -> bool {
        g.rotations.keys().all(|&s| 0 < s && s < params.slots())
            && canonical(g, params).iter().all(|&(e, k)| {
                k.automorphism.element() == e
                    && k.automorphism.n() == params.n()
                    && ksk::fits(&k.key, params, Partition::Fine)
            })
    }

    pub fn len(g: &GaloisKeys, params: &Params) -> usize {
        let count = g.rotations.len() + g.conjugation.is_some() as usize;
        2 + count * (4 + ksk::len(params, Partition::Fine))
    }

    pub fn write(g: &GaloisKeys, params: &Params, w: &mut Writer) {
        let keys = canonical(g, params);
        w.u16(keys.len() as u16); // ≤ N/2 ≤ 2^15 distinct automorphisms (fits)
        for (e, k) in keys {
            w.u32(e as u32); // < 2N ≤ 2^17
            ksk::write(&k.usual(), params, w);
        }
    }

    /// Some(step) for a rotation element 5^step mod 2N, None for conjugation.
    fn classify(params: &Params, offset: usize, element: u32) -> Result<Option<usize>, WireError> {
        let two_n = 2 * params.n();
        let g = element as usize;
        if g.is_multiple_of(2) || g >= two_n {
            return Err(WireError::InvalidGaloisElement {
                offset,
                element,
                two_n,
            });
        }
        if g == two_n - 1 {
            return Ok(None);
        }
        let mut x = 1;
        for step in 1..params.slots() {
            x = x * 5 % two_n;
            if x == g {
                return Ok(Some(step));
            }
        }
        Err(WireError::UnsupportedGaloisElement { offset, element })
    }

    pub fn read(params: &Params, r: &mut Reader<'_>) -> Result<GaloisKeys, WireError> {
        let offset = r.pos();
        let count = r.u16("Galois key count")? as usize;
        if count > params.slots() {
            return Err(WireError::TooManyGaloisKeys {
                offset,
                count,
                max: params.slots(),
            });
        }
        let mut keys = GaloisKeys::default();
        for _ in 0..count {
            let offset = r.pos();
            let element = r.u32("Galois element")?;
            let step = classify(params, offset, element)?;
            let last = keys.rotations.keys().next_back().copied().unwrap_or(0);
            if keys.conjugation.is_some() || step.is_some_and(|s| s <= last) {
                return Err(WireError::NonCanonicalGaloisOrder { offset, element });
            }
            let usual = ksk::read(params, r, Partition::Fine)?;
            let key = GaloisKey::new(Automorphism::new(params.n(), element as usize), &usual);
            match step {
                Some(s) => {
                    keys.rotations.insert(s, key);
                }
                None => keys.conjugation = Some(key),
            }
        }
        Ok(keys)
    }
}

impl WireObject for GaloisKeys {
    const KIND: ObjectKind = ObjectKind::GaloisKeys;
    fn fits(&self, params: &Params) -> bool {
        galois::fits(self, params)
    }
    fn fingerprint_for(&self, params: &Params) -> u64 {
        params.fingerprint()
    }
    fn body_len(&self, params: &Params) -> usize {
        galois::len(self, params)
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        galois::write(self, params, w)
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        galois::read(params, r)
    }
}

/// Everything the cloud needs to evaluate, shipped by the plant once: the
/// relinearization key (if the circuit multiplies) and the Galois keys.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvaluationKeys {
    /// Relinearization key; `None` for circuits without ciphertext products.
    pub relin: Option<RelinKey>,
    /// Rotation and conjugation keys.
    pub galois: GaloisKeys,
}

impl EvaluationKeys {
    /// The cloud's evaluator holding these keys.
    pub fn into_evaluator(self, params: &Params) -> Result<Evaluator, CkksError> {
        Evaluator::new(params, self.relin, self.galois)
    }
}

impl WireObject for EvaluationKeys {
    const KIND: ObjectKind = ObjectKind::EvaluationKeys;
    fn fits(&self, params: &Params) -> bool {
        self.relin
            .as_ref()
            .is_none_or(|k| ksk::fits(&k.0, params, Partition::Relin))
            && galois::fits(&self.galois, params)
    }
    fn fingerprint_for(&self, params: &Params) -> u64 {
        params.fingerprint()
    }
    fn body_len(&self, params: &Params) -> usize {
        let relin = ksk::len(params, Partition::Relin);
        1 + self.relin.as_ref().map_or(0, |_| relin) + galois::len(&self.galois, params)
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        w.u8(self.relin.is_some() as u8);
        if let Some(k) = &self.relin {
            ksk::write(&k.0, params, w);
        }
        galois::write(&self.galois, params, w);
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        let relin = match r.flag("relinearization key present", 1, "0 or 1")? {
            1 => Some(RelinKey(ksk::read(params, r, Partition::Relin)?)),
            _ => None,
        };
        Ok(EvaluationKeys {
            relin,
            galois: galois::read(params, r)?,
        })
    }
}

wire_methods!(PublicKey, RelinKey, GaloisKeys, EvaluationKeys);
