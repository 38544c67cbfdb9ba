//! Encoding real vectors into plaintexts through the canonical embedding:
//! slot j of a message m holds m(ζ^(5^j))/Δ, ζ = e^(iπ/N), for N/2 real
//! slots (imaginary parts are zero on encoding and dropped on decoding).

use super::ciphertext::{Plaintext, check_fingerprint, check_level, check_scale};
use super::error::CkksError;
use super::params::Params;
use crate::math::poly::{Coeff, Ntt, RnsPoly};

/// Headroom kept below Q_ℓ/2 when encoding: |Δ·x| < Q_ℓ / 2^(1 + HEADROOM_BITS),
/// so that noise and a few additions cannot wrap the modulus.
pub const HEADROOM_BITS: u32 = 4;

/// Encodes and decodes vectors for one parameter set.
#[derive(Clone, Debug)]
pub struct Encoder {
    params: Params,
}

impl Encoder {
    /// An encoder for `params`.
    pub fn new(params: &Params) -> Self {
        Encoder {
            params: params.clone(),
        }
    }

    /// The parameters it encodes for.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The largest |value| encodable at `level` and `scale`: the smaller of
    /// Q_ℓ/2^(1+HEADROOM_BITS)/scale and 2^62/scale (integer coefficients).
    pub fn max_value(&self, level: usize, scale: f64) -> f64 {
        self.max_constant(level, scale).min(2f64.powi(62) / scale)
    }

    /// The largest |value| [`Encoder::encode_constant`] takes: its single
    /// coefficient is reduced exactly at any size, so only Q_ℓ limits it
    /// (a product's scale Δ² is fine).
    pub fn max_constant(&self, level: usize, scale: f64) -> f64 {
        2f64.powf(self.params.log_q_at(level) - 1.0 - HEADROOM_BITS as f64) / scale
    }

    fn check_values(&self, values: &[f64], level: usize, scale: f64) -> Result<(), CkksError> {
        self.check_values_below(values, level, scale, self.max_value(level, scale))
    }

    fn check_values_below(
        &self,
        values: &[f64],
        level: usize,
        scale: f64,
        limit: f64,
    ) -> Result<(), CkksError> {
        check_level(&self.params, level)?;
        check_scale(&self.params, "encode", scale, level)?;
        if values.len() > self.params.slots() {
            return Err(CkksError::TooManyValues {
                given: values.len(),
                slots: self.params.slots(),
            });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(CkksError::NonFinite { index });
        }
        let max_abs = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if max_abs >= limit {
            return Err(CkksError::ValueTooLarge {
                max_abs,
                limit,
                level,
                log2_scale: scale.log2(),
            });
        }
        Ok(())
    }

    /// Encodes up to N/2 values (missing slots are 0) at `level` and `scale`.
    pub fn encode(&self, values: &[f64], level: usize, scale: f64) -> Result<Plaintext, CkksError> {
        let coeffs = self.encode_coefficients(values, level, scale)?;
        let poly = RnsPoly::from_signed(&coeffs, self.params.q_moduli(level))
            .into_ntt(self.params.q_plans(level));
        Ok(Plaintext {
            poly,
            level,
            scale,
            fingerprint: self.params.0.fingerprint,
        })
    }

    /// The signed integer coefficients `encode` reduces into RNS (each
    /// |c| < 2^62): what an encryption can add its error to before a single
    /// NTT ([`super::SymmetricEncryptor::encrypt_values_seeded`]).
    pub(crate) fn encode_coefficients(
        &self,
        values: &[f64],
        level: usize,
        scale: f64,
    ) -> Result<Vec<i64>, CkksError> {
        self.check_values(values, level, scale)?;
        let p = &self.params.0;
        let slots = self.params.slots();
        let (mut re, mut im) = (vec![0.0; slots], vec![0.0; slots]);
        re[..values.len()].copy_from_slice(values);
        p.fft.inverse(&mut re, &mut im);
        // Coefficient k is w_k.re, coefficient k + N/2 is w_k.im; |w_k| ≤
        // max|value| < limit ≤ 2^62/scale, so every cast is in range.
        Ok(re
            .iter()
            .chain(&im)
            .map(|w| (w * scale).round() as i64)
            .collect())
    }

    /// Encodes `value` in every slot: the constant polynomial round(value·scale),
    /// whose NTT is constant too, so no FFT and no NTT are needed.
    pub fn encode_constant(
        &self,
        value: f64,
        level: usize,
        scale: f64,
    ) -> Result<Plaintext, CkksError> {
        self.check_values_below(&[value], level, scale, self.max_constant(level, scale))?;
        Ok(Plaintext {
            poly: constant_poly(&self.params, (value * scale).round(), level),
            level,
            scale,
            fingerprint: self.params.fingerprint(),
        })
    }

    /// The N/2 slot values of a plaintext.
    pub fn decode(&self, pt: &Plaintext) -> Result<Vec<f64>, CkksError> {
        check_fingerprint(&self.params, pt.fingerprint)?;
        let coeff = pt.poly.clone().into_coeff(self.params.q_plans(pt.level));
        Ok(decode_coeffs(&self.params, &coeff, pt.scale, |_| 0.0))
    }
}

/// The polynomial with constant coefficient `integer` (integral f64 of any
/// size, reduced exactly per limb), in NTT form at `level`.
pub(crate) fn constant_poly(params: &Params, integer: f64, level: usize) -> RnsPoly<Ntt> {
    let n = params.n();
    let mut poly = RnsPoly::for_overwrite(n, level + 1);
    for (i, m) in params.q_moduli(level).iter().enumerate() {
        poly.limb_mut(i).fill(m.reduce_f64(integer));
    }
    poly
}

/// Decodes a coefficient-form message: centered CRT reconstruction of each
/// coefficient, plus `extra(k)` (noise flooding; 0 otherwise), divided by
/// the scale, then the special FFT.
pub(crate) fn decode_coeffs(
    params: &Params,
    m: &RnsPoly<Coeff>,
    scale: f64,
    mut extra: impl FnMut(usize) -> f64,
) -> Vec<f64> {
    let p = &params.0;
    let (n, slots, limbs) = (p.n, params.slots(), m.limb_count());
    let mut x = vec![0.0; n];
    p.q_basis
        .reconstruct_centered_into(&m.data[..limbs * n], n, &mut x);
    let mut coeff = |k: usize| (x[k] + extra(k)) / scale;
    // w_k = coeff(k) + i·coeff(k + N/2), built in this order (`extra` may
    // draw randomness).
    let mut re: Vec<f64> = (0..slots).map(&mut coeff).collect();
    let mut im: Vec<f64> = (slots..n).map(&mut coeff).collect();
    p.fft.forward(&mut re, &mut im);
    // A decryption's coefficients and imaginary parts carry its exact
    // error (what flooding hides): cleared before the memory is freed.
    zeroize::Zeroize::zeroize(&mut x);
    zeroize::Zeroize::zeroize(&mut im);
    re
}
