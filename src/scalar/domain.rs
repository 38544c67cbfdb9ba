//! `Domain`: turns f64 lanes into values of one scalar type and back.
//!
//! A domain is the plant's side of the boundary: the encrypted domain holds
//! the secret key, so only the plant can decode. CKKS slots are lanes, so one
//! value can carry a fleet (lane = robot); the clear and fixed-point domains
//! carry one lane per value.

use super::{Bound, Cipher, Fault, Fixed, NoiseModel, Scalar};
use crate::ckks::{
    Ciphertext, CkksError, Decryptor, Encoder, Evaluator, KeyGenerator, Params, SecretKey,
    SeededCiphertext, SymmetricEncryptor,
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
        domain: &'static str,
        expected: usize,
        got: usize,
    },
    /// NaN or infinity among the lanes.
    #[error("lane {index} is not finite ({value})")]
    NotFinite { index: usize, value: f64 },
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

/// The plant's CKKS domain: it owns the secret key, encrypts symmetrically
/// (the uplink ciphertexts can travel seeded, at half size) and decrypts.
/// The values it produces are bound to the cloud's [`Evaluator`], which
/// holds evaluation keys only.
pub struct Encrypted {
    params: Params,
    encoder: Encoder,
    encryptor: SymmetricEncryptor,
    decryptor: Decryptor,
    cloud: Arc<Evaluator>,
    lanes: usize,
    traffic: Traffic,
    /// Bound on log2 |value| of everything the cloud returns, if known.
    downlink_bits: Option<f64>,
}

impl Encrypted {
    /// Fresh keys from OS entropy; `lanes` slots carry data (the rest are
    /// zero, or a broadcast copy when `lanes == 1`), and the cloud gets a
    /// relinearization key and Galois keys for `rotations`.
    pub fn generate(params: &Params, lanes: usize, rotations: &[i64]) -> Result<Self, DomainError> {
        Self::with_keygen(params, KeyGenerator::new(params)?, lanes, rotations, None)
    }

    /// Deterministic keys and noise: FOR TESTS AND REPRODUCIBLE RUNS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        seed: [u8; 32],
        lanes: usize,
        rotations: &[i64],
    ) -> Result<Self, DomainError> {
        let keygen = KeyGenerator::from_seed_insecure(params, seed);
        Self::with_keygen(params, keygen, lanes, rotations, Some(seed))
    }

    fn with_keygen(
        params: &Params,
        mut keygen: KeyGenerator,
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
        Ok(Encrypted {
            params: params.clone(),
            encoder: Encoder::new(params),
            encryptor,
            decryptor,
            cloud,
            lanes,
            traffic: Traffic::default(),
            downlink_bits: None,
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

    /// The cloud's evaluation context (public keys only).
    pub fn cloud(&self) -> &Arc<Evaluator> {
        &self.cloud
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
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
        let seeded = match lanes {
            [v] => {
                let pt = self.encoder.encode_constant(*v, level, scale)?;
                self.encryptor.encrypt_seeded(&pt)?
            }
            _ => self
                .encryptor
                .encrypt_values_seeded(&self.encoder, lanes, level, scale)?,
        };
        let bytes = seeded.to_bytes(&self.params);
        self.traffic.up += bytes.len();
        Ok(bytes)
    }

    /// The lanes of a ciphertext received in wire form (validated first).
    /// Counted as downlink traffic.
    pub fn open(&mut self, bytes: &[u8]) -> Result<Vec<f64>, DomainError> {
        self.traffic.down += bytes.len();
        let ct = Ciphertext::from_bytes(&self.params, bytes).map_err(CkksError::from)?;
        let mut slots = self.decryptor.decrypt_decode(&ct)?;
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
        Ok(Cipher::new(self.cloud.clone(), ct))
    }

    fn decode(&mut self, value: &Cipher) -> Result<Vec<f64>, DomainError> {
        let ct = value.ciphertext()?;
        let ct = match self.downlink_bits {
            Some(bits) => self.cloud.drop_to_fit(ct, bits)?,
            None => std::borrow::Cow::Borrowed(ct),
        };
        self.open(&ct.to_bytes(&self.params))
    }

    fn lanes(&self) -> usize {
        self.lanes
    }

    fn traffic(&self) -> Traffic {
        self.traffic
    }
}
