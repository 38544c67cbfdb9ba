//! `Domain`: turns f64 lanes into values of one scalar type and back.
//!
//! A domain is the plant's side of the boundary: the encrypted domain holds
//! the secret key, so only the plant can decode. CKKS slots are lanes, so one
//! value can carry a fleet (lane = robot); the clear and fixed-point domains
//! carry one lane per value.

use super::noise::{HIGH_PROBABILITY_SIGMAS, coefficient_std};
use super::{Bound, Cipher, Fault, Fixed, NoiseModel, Scalar};
use crate::ckks::wire::Expect;
use crate::ckks::{
    Ciphertext, CkksError, Decryptor, Encoder, Evaluator, Flooding, KeyGenerator, Params, Received,
    SecretKey, SeededCiphertext, SymmetricEncryptor, Trim, TrimmedReply,
};
use std::sync::Arc;

/// Why lanes could not be turned into a value, or a value into lanes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DomainError {
    /// The value carries the fault of an earlier operation.
    #[error(transparent)]
    Fault(#[from] Fault),
    /// The CKKS layer refused (value too large, NaN, wrong parameters, ...).
    #[error(transparent)]
    Ckks(#[from] CkksError),
    /// A lane count this domain cannot carry.
    #[error("{domain} domain carries {expected} lane(s), got {got}")]
    Lanes {
        /// Which domain refused ("clear", "quantized", "encrypted", or "reply"
        /// for a decoded reply too short for the plant).
        domain: &'static str,
        /// Lanes it needs: the exact count per value; for a new encrypted
        /// domain the slot count (an upper bound); for a reply the minimum.
        expected: usize,
        /// Lanes supplied.
        got: usize,
    },
    /// NaN or infinity among the lanes.
    #[error("lane {index} is not finite ({value})")]
    NotFinite {
        /// Position of the first non-finite lane, from 0.
        index: usize,
        /// Its value (NaN or ±infinity).
        value: f64,
    },
    /// Flooded decryption with no declared reply to size the flooding by
    /// (`Encrypted::expect_replies`).
    #[error(
        "flooded decryption needs the replies' noise estimates (Encrypted::expect_replies, \
         from a high-probability dry run); none were declared"
    )]
    NoNoiseEstimate,
    /// The key served its budget of flooded decryptions: re-key first.
    #[error("the secret key served {decryptions} of {budget} flooded decryptions: re-key first")]
    BudgetSpent {
        /// Flooded decryptions done under the current key.
        decryptions: u64,
        /// Flooded decryptions one key may serve (`Flooding::budget`).
        budget: u64,
    },
    /// A value computed under keys that were replaced since.
    #[error("the value was computed under replaced keys (re-encrypt it after a re-key)")]
    StaleKeys,
}

/// Encodes lanes into values of `Self::Value` and decodes them back.
pub trait Domain {
    /// The scalar type the cloud computes with.
    type Value: Scalar;

    /// One value carrying `lanes`.
    fn encode(&mut self, lanes: &[f64]) -> Result<Self::Value, DomainError>;

    /// The lanes of a value, or the fault it carries.
    fn decode(&mut self, value: &Self::Value) -> Result<Vec<f64>, DomainError>;

    /// Bytes that crossed the plant/cloud boundary so far (encoded values
    /// up, decoded values down).
    fn traffic(&self) -> Traffic;

    /// Lanes one value carries (CKKS slots in use; 1 for plain scalars).
    fn lanes(&self) -> usize {
        1
    }

    /// Called before a sample whose replies need `upcoming` decryptions:
    /// replaces the keys when their budget would not cover them, and says
    /// whether it did (what was encoded under the old keys — the gains —
    /// must then be encoded again). Domains without keys never do.
    fn renew_keys(&mut self, upcoming: u64) -> Result<bool, DomainError> {
        let _ = upcoming;
        Ok(false)
    }
}

/// Cumulative bytes on the wire, as the plant's transport would count them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Traffic {
    /// Plant → cloud.
    pub up: usize,
    /// Cloud → plant.
    pub down: usize,
}

pub(crate) fn check_finite(lanes: &[f64]) -> Result<(), DomainError> {
    match lanes.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DomainError::NotFinite {
            index,
            value: lanes[index],
        }),
        None => Ok(()),
    }
}

pub(crate) fn single_lane(domain: &'static str, lanes: &[f64]) -> Result<f64, DomainError> {
    check_finite(lanes)?;
    match lanes {
        [v] => Ok(*v),
        _ => Err(DomainError::Lanes {
            domain,
            expected: 1,
            got: lanes.len(),
        }),
    }
}

/// The clear reference: a lane is an `f64` (8 bytes on the wire).
#[derive(Debug, Clone, Copy, Default)]
pub struct Clear {
    traffic: Traffic,
}

impl Domain for Clear {
    type Value = f64;

    fn encode(&mut self, lanes: &[f64]) -> Result<f64, DomainError> {
        self.traffic.up += 8;
        single_lane("clear", lanes)
    }

    fn decode(&mut self, value: &f64) -> Result<Vec<f64>, DomainError> {
        self.traffic.down += 8;
        match value.fault() {
            Some(f) => Err(f.into()),
            None => Ok(vec![*value]),
        }
    }

    fn traffic(&self) -> Traffic {
        self.traffic
    }
}

/// Quantized fixed point with `frac_bits` fractional bits: what an
/// integer-based encrypted controller would compute.
#[derive(Debug, Clone, Copy)]
pub struct Quantized {
    frac_bits: u32,
    traffic: Traffic,
}

impl Quantized {
    /// Values with `frac_bits` fractional bits (8-byte words on the wire).
    pub fn new(frac_bits: u32) -> Self {
        Quantized {
            frac_bits,
            traffic: Traffic::default(),
        }
    }
}

impl Domain for Quantized {
    type Value = Fixed;

    fn traffic(&self) -> Traffic {
        self.traffic
    }

    fn encode(&mut self, lanes: &[f64]) -> Result<Fixed, DomainError> {
        self.traffic.up += 8;
        let v = Fixed::from_f64(single_lane("quantized", lanes)?, self.frac_bits);
        match v.fault() {
            Some(f) => Err(f.into()),
            None => Ok(v),
        }
    }

    fn decode(&mut self, value: &Fixed) -> Result<Vec<f64>, DomainError> {
        self.traffic.down += 8;
        Ok(vec![value.to_f64()?])
    }
}

/// The dry run: fresh values are noise bounds under a model, so a circuit's
/// error and depth are known before anything is encrypted. Decoding gives
/// the nominal (clear) value; the bound is read from the value itself.
#[derive(Debug, Clone)]
pub struct Predicted {
    model: Arc<NoiseModel>,
    lanes: usize,
}

impl Predicted {
    /// Fresh bounds under `model`, one lane per value.
    pub fn new(model: NoiseModel) -> Self {
        Predicted::with_lanes(model, 1)
    }

    /// Fresh bounds under `model` for values of `lanes` lanes (the dry run
    /// of an encrypted domain that packs that many).
    pub fn with_lanes(model: NoiseModel, lanes: usize) -> Self {
        Predicted {
            model: Arc::new(model),
            lanes: lanes.max(1),
        }
    }

    /// The model every value of this domain is tracked under.
    pub fn model(&self) -> &Arc<NoiseModel> {
        &self.model
    }
}

impl Domain for Predicted {
    type Value = Bound;

    fn encode(&mut self, lanes: &[f64]) -> Result<Bound, DomainError> {
        check_finite(lanes)?;
        let b = Bound::fresh(&self.model, lanes);
        match b.fault() {
            Some(f) => Err(f.into()),
            None => Ok(b),
        }
    }

    fn decode(&mut self, value: &Bound) -> Result<Vec<f64>, DomainError> {
        Ok(value.nominals()?)
    }

    fn lanes(&self) -> usize {
        self.lanes
    }

    /// A dry run sends nothing.
    fn traffic(&self) -> Traffic {
        Traffic::default()
    }
}

/// How the plant decrypts what the cloud returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decryption {
    /// Noise-flooded (the default): safe to reveal, e.g. by acting on it —
    /// every value the cloud returns in this loop is, directly (the
    /// command) or through the next command (the estimate ẑ).
    Flooded(Flooding),
    /// Exact: INSECURE as soon as the result is observable (IND-CPA-D,
    /// docs/security.md); reproduces the paper's unflooded numbers.
    UnfloodedInsecure,
}

impl Default for Decryption {
    fn default() -> Self {
        Decryption::Flooded(Flooding::default())
    }
}

impl Decryption {
    /// Whether decryptions are flooded.
    pub fn is_flooded(&self) -> bool {
        matches!(self, Decryption::Flooded(_))
    }

    /// Bound on the noise this policy adds to each slot (decoded units, six
    /// standard deviations) of a value whose high-probability error bound
    /// is `bound`, in a ring of degree `n`: what the noise model charges a
    /// decryption ([`NoiseModel::with_decryption_noise`]).
    pub fn added_error(&self, n: usize, bound: f64) -> f64 {
        match self {
            Decryption::Flooded(f) => {
                HIGH_PROBABILITY_SIGMAS * f.slot_std(n, coefficient_std(bound, n))
            }
            Decryption::UnfloodedInsecure => 0.0,
        }
    }
}

/// One kind of reply the plant expects from the cloud, as its dry run
/// predicted it: the header fields that change what the ciphertext means
/// and the high-probability error bound its flooding is sized by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reply {
    /// The level the cloud computed it at (before any level drop for the
    /// downlink, which the plant applies to the expectation itself).
    pub level: usize,
    /// Its exact scale.
    pub scale: f64,
    /// Its degree in s.
    pub degree: usize,
    /// High-probability bound on its error (`Tightness::HighProbability`),
    /// decoded units.
    pub bound: f64,
}

/// The replies a dry run saw, one per header (level, scale, degree), each
/// with the largest high-probability error bound of the values under it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Replies(Vec<Reply>);

impl Replies {
    /// Records a value the cloud returns (a fault records nothing).
    pub fn observe(&mut self, b: &Bound) {
        let (Ok(level), Ok(scale), Ok(degree), Ok(bound)) =
            (b.level(), b.scale(), b.degree(), b.error())
        else {
            return;
        };
        let same = |r: &&mut Reply| {
            r.level == level && r.degree == degree && crate::ckks::same_scale(r.scale, scale)
        };
        match self.0.iter_mut().find(same) {
            Some(r) => r.bound = r.bound.max(bound),
            None => self.0.push(Reply {
                level,
                scale,
                degree,
                bound,
            }),
        }
    }

    /// Every reply's bound raised by `extra` (error the downlink adds after
    /// the cloud computed it, e.g. its trimming), so that the flooding
    /// covers it too.
    pub fn add_error(&mut self, extra: f64) {
        self.0.iter_mut().for_each(|r| r.bound += extra);
    }

    /// The replies seen.
    pub fn as_slice(&self) -> &[Reply] {
        &self.0
    }

    /// The largest error bound of any reply (0 when none was seen).
    pub fn max_bound(&self) -> f64 {
        self.0.iter().fold(0.0, |m, r| m.max(r.bound))
    }
}

/// What `report.json` says about decryption.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecryptionReport {
    /// Whether decryptions were flooded (false: INSECURE, see docs/security.md).
    pub flooded: bool,
    /// Statistical security of the flooding, bits (0 when unflooded).
    pub stat_bits: u32,
    /// Decryptions a key serves before it is replaced (0 when unflooded).
    pub budget: u64,
    /// Decryptions performed, over every key.
    pub decryptions: u64,
    /// Times the secret key was replaced.
    pub rekeys: u64,
}

/// One secret key and everything made from it: the plant's encryptor and
/// decryptor and the cloud's evaluation context. It is `Send`, so the next
/// session's keys can be generated off the loop's thread and installed
/// with [`Encrypted::install_keys`] when the budget is spent.
pub struct SessionKeys {
    encryptor: SymmetricEncryptor,
    decryptor: Decryptor,
    cloud: Arc<Evaluator>,
}

impl SessionKeys {
    /// Fresh keys from OS entropy, with Galois keys for `rotations`.
    pub fn generate(params: &Params, rotations: &[i64]) -> Result<Self, DomainError> {
        Self::with_keygen(params, KeyGenerator::new(params)?, rotations, None)
    }

    /// Deterministic keys and noise: FOR TESTS AND REPRODUCIBLE RUNS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        seed: [u8; 32],
        rotations: &[i64],
    ) -> Result<Self, DomainError> {
        let keygen = KeyGenerator::from_seed_insecure(params, seed);
        Self::with_keygen(params, keygen, rotations, Some(seed))
    }

    fn with_keygen(
        params: &Params,
        mut keygen: KeyGenerator,
        rotations: &[i64],
        seed: Option<[u8; 32]>,
    ) -> Result<Self, DomainError> {
        let sk: Arc<SecretKey> = Arc::new(keygen.secret_key());
        let relin = keygen.relin_key(&sk)?;
        let galois = keygen.galois_keys(&sk, rotations, false)?;
        let cloud = Arc::new(Evaluator::new(params, Some(relin), galois)?);
        let (encryptor, decryptor) = match seed {
            Some(mut s) => {
                s[0] ^= 0x5a; // distinct streams for encryption and flooding
                let enc = SymmetricEncryptor::from_seed_insecure(params, sk.clone(), s)?;
                s[1] ^= 0xa5;
                (enc, Decryptor::from_seed_insecure(params, sk, s)?)
            }
            None => (
                SymmetricEncryptor::new(params, sk.clone())?,
                Decryptor::new(params, sk)?,
            ),
        };
        Ok(SessionKeys {
            encryptor,
            decryptor,
            cloud,
        })
    }

    /// The cloud's evaluation context of these keys (public keys only).
    pub fn cloud(&self) -> &Arc<Evaluator> {
        &self.cloud
    }
}

/// A reply in its wire form: trimmed by `trim` (at most what its level
/// allows) when it is relinearized and a trim is set, else whole. What a
/// cloud sends and what the in-process exchange counts.
pub fn reply_bytes(
    params: &Params,
    ct: &Ciphertext,
    trim: Option<Trim>,
) -> Result<Vec<u8>, DomainError> {
    match trim {
        Some(t) if ct.degree() == 1 => {
            Ok(ct.to_trimmed_bytes(params, clamped(params, ct.level(), t))?)
        }
        _ => Ok(ct.to_bytes(params)),
    }
}

/// `trim`, at most what `level` allows.
fn clamped(params: &Params, level: usize, trim: Trim) -> Trim {
    let max = Trim::max_bits(params, level);
    Trim {
        c0_bits: trim.c0_bits.min(max),
        c1_bits: trim.c1_bits.min(max),
    }
}

/// A value the cloud returns in its wire form: dropped by `ev` to the
/// lowest level that holds values of `downlink_bits` bits (if set), then
/// [`reply_bytes`]. A relinearization [`Cipher`] left pending is done
/// straight into the trimmed form ([`Evaluator::relinearize_trimmed`], the
/// same bytes) when the value keeps its level.
pub fn cipher_reply_bytes(
    ev: &Evaluator,
    params: &Params,
    value: &Cipher,
    downlink_bits: Option<f64>,
    trim: Option<Trim>,
) -> Result<Vec<u8>, DomainError> {
    if let (Some((ctx, t)), Some(trim)) = (value.pending_relinearization(), trim)
        && downlink_bits.is_none_or(|b| ev.fitting_level(t.level(), t.scale(), b) == t.level())
    {
        return Ok(ctx.relinearize_trimmed(t, clamped(params, t.level(), trim))?);
    }
    let ct = value.ciphertext()?;
    let ct = match downlink_bits {
        Some(bits) => ev.drop_to_fit(ct, bits)?,
        None => std::borrow::Cow::Borrowed(ct),
    };
    reply_bytes(params, &ct, trim)
}

/// The plant's CKKS domain: it owns the secret key, encrypts symmetrically
/// (the uplink ciphertexts can travel seeded, at half size) and decrypts —
/// flooded by default ([`Decryption`]), each reply checked against the
/// header the dry run predicts for it ([`Encrypted::expect_replies`]), and
/// counted against the key's budget ([`Encrypted::rekey`]). The values it
/// produces are bound to the cloud's [`Evaluator`], which holds evaluation
/// keys only.
pub struct Encrypted {
    params: Params,
    encoder: Encoder,
    keys: SessionKeys,
    lanes: usize,
    traffic: Traffic,
    /// Bound on log2 |value| of everything the cloud returns, if known.
    downlink_bits: Option<f64>,
    /// The low bits replies travel without (relinearized replies), if any.
    reply_trim: Option<Trim>,
    decryption: Decryption,
    /// The headers replies may have, with their noise estimates.
    replies: Vec<Reply>,
    rotations: Vec<i64>,
    seed: Option<[u8; 32]>,
    /// Decryptions under the current key, and in all.
    decryptions: u64,
    total_decryptions: u64,
    rekeys: u64,
    /// The next keys, being generated off the loop's thread.
    next_keys: Option<std::thread::JoinHandle<Result<SessionKeys, DomainError>>>,
}

impl Encrypted {
    /// Fresh keys from OS entropy; `lanes` slots carry data (the rest are
    /// zero, or a broadcast copy when `lanes == 1`), and the cloud gets a
    /// relinearization key and Galois keys for `rotations`. Decryptions are
    /// flooded; declare the replies with [`Encrypted::expect_replies`].
    pub fn generate(params: &Params, lanes: usize, rotations: &[i64]) -> Result<Self, DomainError> {
        let keys = SessionKeys::generate(params, rotations)?;
        Self::with_keys(params, keys, lanes, rotations, None)
    }

    /// Deterministic keys and noise: FOR TESTS AND REPRODUCIBLE RUNS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        seed: [u8; 32],
        lanes: usize,
        rotations: &[i64],
    ) -> Result<Self, DomainError> {
        let keys = SessionKeys::from_seed_insecure(params, seed, rotations)?;
        Self::with_keys(params, keys, lanes, rotations, Some(seed))
    }

    fn with_keys(
        params: &Params,
        keys: SessionKeys,
        lanes: usize,
        rotations: &[i64],
        seed: Option<[u8; 32]>,
    ) -> Result<Self, DomainError> {
        if lanes == 0 || lanes > params.slots() {
            return Err(DomainError::Lanes {
                domain: "encrypted",
                expected: params.slots(),
                got: lanes,
            });
        }
        Ok(Encrypted {
            params: params.clone(),
            encoder: Encoder::new(params),
            keys,
            lanes,
            traffic: Traffic::default(),
            downlink_bits: None,
            reply_trim: None,
            decryption: Decryption::default(),
            replies: Vec::new(),
            rotations: rotations.to_vec(),
            seed,
            decryptions: 0,
            total_decryptions: 0,
            rekeys: 0,
            next_keys: None,
        })
    }

    /// Lets the cloud drop what it returns to the lowest level that holds
    /// values below `magnitude` (plus the encoder's headroom): fewer limbs
    /// on the downlink and in decryption. `magnitude` must bound every
    /// returned value, as a `Bound` dry run of the same loop does.
    pub fn compact_downlink(&mut self, magnitude: f64) {
        if magnitude.is_finite() && magnitude > 0.0 {
            self.downlink_bits =
                Some(magnitude.log2().max(0.0) + crate::ckks::HEADROOM_BITS as f64);
        }
    }

    /// Lets relinearized replies travel in the trimmed wire form, `trim`'s
    /// low bits of every coefficient dropped (the prediction charges the
    /// error it adds, see `Trim::added_error`); a reply that trims more is
    /// refused.
    pub fn trim_replies(&mut self, trim: Option<Trim>) {
        self.reply_trim = trim;
    }

    /// The trim replies travel with, if any.
    pub fn reply_trim(&self) -> Option<Trim> {
        self.reply_trim
    }

    /// Sets how replies are decrypted (flooded by default).
    pub fn set_decryption(&mut self, decryption: Decryption) {
        self.decryption = decryption;
    }

    /// The decryption policy.
    pub fn decryption(&self) -> Decryption {
        self.decryption
    }

    /// Declares the replies the cloud may send (from a high-probability dry
    /// run of the same loop, [`Replies::observe`]): a reply whose header is
    /// none of them is refused, and a flooded decryption is sized by the
    /// bound of the one it matches. Without any, flooded decryption refuses
    /// ([`DomainError::NoNoiseEstimate`]).
    pub fn expect_replies(&mut self, replies: &Replies) {
        self.replies = replies.as_slice().to_vec();
    }

    /// The header a reply arrives with: its level after the downlink drop
    /// ([`Evaluator::drop_to_fit`]'s rule), its scale and degree.
    fn arrival(&self, r: &Reply) -> Expect {
        let level = match self.downlink_bits {
            Some(bits) => {
                let need = r.scale.log2() + bits + 1.0;
                (0..=r.level)
                    .find(|&l| self.params.log_q_at(l) >= need)
                    .unwrap_or(r.level)
            }
            None => r.level,
        };
        Expect {
            level,
            scale: r.scale,
            degree: r.degree,
        }
    }

    /// Replaces the secret key with a fresh one (from OS entropy, or the
    /// next deterministic seed for a seeded domain): new evaluation keys for
    /// the cloud ([`Encrypted::cloud`]), the decryption count back to 0.
    /// Values computed under the old keys are refused afterwards
    /// ([`DomainError::StaleKeys`]): re-encrypt what the cloud holds.
    pub fn rekey(&mut self) -> Result<(), DomainError> {
        let keys = match self.seed {
            Some(mut s) => {
                for (b, x) in s[2..10].iter_mut().zip((self.rekeys + 1).to_le_bytes()) {
                    *b ^= x;
                }
                SessionKeys::from_seed_insecure(&self.params, s, &self.rotations)?
            }
            None => SessionKeys::generate(&self.params, &self.rotations)?,
        };
        self.install_keys(keys)
    }

    /// Installs keys prepared off the loop's thread ([`SessionKeys`]): the
    /// re-key of [`Encrypted::rekey`] without its key-generation time.
    pub fn install_keys(&mut self, keys: SessionKeys) -> Result<(), DomainError> {
        let found = keys.cloud.params().fingerprint();
        if found != self.params.fingerprint() {
            return Err(CkksError::ParamsMismatch {
                expected: self.params.fingerprint(),
                found,
            }
            .into());
        }
        self.keys = keys;
        self.decryptions = 0;
        self.rekeys += 1;
        Ok(())
    }

    /// Flooded decryptions left under the current key (`None` unflooded).
    pub fn decryptions_left(&self) -> Option<u64> {
        match self.decryption {
            Decryption::Flooded(f) => Some(f.budget.saturating_sub(self.decryptions)),
            Decryption::UnfloodedInsecure => None,
        }
    }

    /// What the report says about decryption so far.
    pub fn decryption_report(&self) -> DecryptionReport {
        let (stat_bits, budget) = match self.decryption {
            Decryption::Flooded(f) => (f.stat_bits, f.budget),
            Decryption::UnfloodedInsecure => (0, 0),
        };
        DecryptionReport {
            flooded: self.decryption.is_flooded(),
            stat_bits,
            budget,
            decryptions: self.total_decryptions,
            rekeys: self.rekeys,
        }
    }

    /// The cloud's evaluation context (public keys only).
    pub fn cloud(&self) -> &Arc<Evaluator> {
        &self.keys.cloud
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Decrypts a reply that arrived as `bytes` (a wire-format
    /// ciphertext, e.g. from a transport): its header checked against the
    /// declared replies ([`Encrypted::expect_replies`]; a rescaled,
    /// re-leveled or re-degreed reply is refused), flooded by the policy,
    /// counted against the key's budget. Returns every slot.
    pub fn decode_reply(&mut self, bytes: &[u8]) -> Result<Vec<f64>, DomainError> {
        let expected: Vec<Expect> = self.replies.iter().map(|r| self.arrival(r)).collect();
        if let Some(max) = self.reply_trim {
            let (reply, _, i) =
                TrimmedReply::from_trimmed_bytes_expecting(&self.params, bytes, &expected, max)
                    .map_err(CkksError::from)?;
            return self.decrypt_reply((&reply).into(), Some(self.replies[i]));
        }
        let (ct, reply) = if expected.is_empty() {
            (
                Ciphertext::from_bytes(&self.params, bytes).map_err(CkksError::from)?,
                None,
            )
        } else {
            let (ct, i) = Ciphertext::from_bytes_expecting(&self.params, bytes, &expected)
                .map_err(CkksError::from)?;
            (ct, Some(self.replies[i]))
        };
        self.decrypt_reply((&ct).into(), reply)
    }

    /// One reply decrypted under the decryption policy (flooded by the
    /// noise its expectation predicts), counted against the key's budget.
    fn decrypt_reply(
        &mut self,
        ct: Received<'_>,
        reply: Option<Reply>,
    ) -> Result<Vec<f64>, DomainError> {
        let slots = match self.decryption {
            Decryption::UnfloodedInsecure => self.keys.decryptor.decrypt_decode(ct)?,
            Decryption::Flooded(f) => {
                let reply = reply.ok_or(DomainError::NoNoiseEstimate)?;
                if self.decryptions >= f.budget {
                    return Err(DomainError::BudgetSpent {
                        decryptions: self.decryptions,
                        budget: f.budget,
                    });
                }
                let noise = coefficient_std(reply.bound, self.params.n());
                self.keys.decryptor.decrypt_flooded(ct, noise, &f)?
            }
        };
        self.decryptions += 1;
        self.total_decryptions += 1;
        Ok(slots)
    }

    /// The cloud's level bound for what it returns, if
    /// [`Encrypted::compact_downlink`] set one (log2 of the largest |value|
    /// plus the encoder's headroom).
    pub fn downlink_bits(&self) -> Option<f64> {
        self.downlink_bits
    }

    /// One value's lanes encrypted at the top level, in the wire form of a
    /// seeded ciphertext (c0 and the seed of c1): what a plant sends a
    /// remote cloud. Counted as uplink traffic.
    pub fn seal(&mut self, lanes: &[f64]) -> Result<Vec<u8>, DomainError> {
        check_finite(lanes)?;
        if lanes.len() != self.lanes {
            return Err(DomainError::Lanes {
                domain: "encrypted",
                expected: self.lanes,
                got: lanes.len(),
            });
        }
        let (level, scale) = (self.params.max_level(), self.params.default_scale());
        // One lane is broadcast to every slot: a constant polynomial, no FFT;
        // otherwise message and error share one NTT.
        let encryptor = &mut self.keys.encryptor;
        let seeded = match lanes {
            [v] => {
                let pt = self.encoder.encode_constant(*v, level, scale)?;
                encryptor.encrypt_seeded(&pt)?
            }
            _ => encryptor.encrypt_values_seeded(&self.encoder, lanes, level, scale)?,
        };
        let bytes = seeded.to_bytes(&self.params);
        self.traffic.up += bytes.len();
        Ok(bytes)
    }

    /// The lanes of a reply received in wire form: checked, flooded and
    /// counted as [`Encrypted::decode_reply`] does, and counted as downlink
    /// traffic.
    pub fn open(&mut self, bytes: &[u8]) -> Result<Vec<f64>, DomainError> {
        self.traffic.down += bytes.len();
        let mut slots = self.decode_reply(bytes)?;
        slots.truncate(self.lanes);
        Ok(slots)
    }
}

impl Domain for Encrypted {
    type Value = Cipher;

    fn encode(&mut self, lanes: &[f64]) -> Result<Cipher, DomainError> {
        // The uplink travels seeded (c0 and the seed of c1: half a
        // ciphertext), through the wire format, and the cloud expands it.
        let bytes = self.seal(lanes)?;
        let ct = SeededCiphertext::from_bytes(&self.params, &bytes)
            .map_err(CkksError::from)?
            .expand(&self.params)?;
        Ok(Cipher::new(self.keys.cloud.clone(), ct))
    }

    fn decode(&mut self, value: &Cipher) -> Result<Vec<f64>, DomainError> {
        if !value
            .context()
            .is_some_and(|c| Arc::ptr_eq(c, &self.keys.cloud))
        {
            value.ciphertext()?; // a fault or a constant says so first
            return Err(DomainError::StaleKeys);
        }
        let bytes = cipher_reply_bytes(
            &self.keys.cloud,
            &self.params,
            value,
            self.downlink_bits,
            self.reply_trim,
        )?;
        self.open(&bytes)
    }

    fn lanes(&self) -> usize {
        self.lanes
    }

    fn traffic(&self) -> Traffic {
        self.traffic
    }

    /// Once half the key's budget is spent, the next keys are generated on
    /// a thread of their own (keys from OS entropy; a seeded domain derives
    /// them deterministically when needed), so that the re-key itself only
    /// installs them and no sample waits for a key generation.
    fn renew_keys(&mut self, upcoming: u64) -> Result<bool, DomainError> {
        let (Some(left), Decryption::Flooded(f)) = (self.decryptions_left(), self.decryption)
        else {
            return Ok(false);
        };
        if self.next_keys.is_none() && self.seed.is_none() && left <= f.budget / 2 {
            let (params, rotations) = (self.params.clone(), self.rotations.clone());
            self.next_keys = Some(std::thread::spawn(move || {
                SessionKeys::generate(&params, &rotations)
            }));
        }
        if left >= upcoming {
            return Ok(false);
        }
        match self.next_keys.take().map(|h| h.join()) {
            Some(Ok(keys)) => self.install_keys(keys?)?,
            // Not prepared (seeded), or the preparing thread died: now.
            _ => self.rekey()?,
        }
        Ok(true)
    }
}
