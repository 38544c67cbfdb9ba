//! Noise models: the constants [`Bound`](super::Bound) needs to predict the
//! error of a circuit before anything is computed, for CKKS (Lemma 1 with the
//! concrete constants of the CKKS paper, hybrid key switching) and for fixed
//! point (round-to-nearest quantization). One mechanism serves both: fixed
//! point is an endless modulus chain whose every "prime" is the quantum 2^f,
//! with no key switching and a rescale rounding of half a quantum.
//!
//! All noises here are in *scaled* units (canonical-embedding ∞-norm of the
//! error polynomial); `Bound` divides by the scale to get decoded units. The
//! derivation is in `docs/noise.md`.

/// Integer constants up to this magnitude are multiplied into a value
/// exactly, without encoding or rescaling (no level, no rounding): CKKS
/// multiplies the ciphertext coefficients by the integer, fixed point the raw
/// word. Shared by [`Fixed`](super::Fixed) and the default models so both take
/// the same path.
pub const EXACT_INTEGER_LIMIT: f64 = crate::ckks::EXACT_INTEGER_LIMIT;

/// Largest relative scale mismatch tolerated when adding two CKKS values at
/// different scales (the mismatch is charged to the error bound; beyond this
/// the add is a fault).
pub const DEFAULT_SCALE_TOLERANCE: f64 = crate::ckks::SCALE_TOLERANCE;

/// Standard deviations a high-probability constant sits out
/// ([`Tightness::HighProbability`]).
pub const HIGH_PROBABILITY_SIGMAS: f64 = 6.0;

/// The standard deviation of each error coefficient (decoded units) that a
/// high-probability slot bound `bound` stands for in a ring of degree `n`:
/// bound / (6·√N), since the model's slot variance is N times the
/// coefficient variance. This is the noise estimate a flooded decryption is
/// sized by (`ckks::Flooding`), the analogue of OpenFHE's measured
/// `noiseEstimate`.
pub fn coefficient_std(bound: f64, n: usize) -> f64 {
    bound / (HIGH_PROBABILITY_SIGMAS * (n as f64).sqrt())
}

/// Whether the constants bound every error (default) or only with high
/// probability (tighter, a 6σ bound on a variance model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tightness {
    /// The CKKS paper's bounds, worst case over the encoding rounding: what
    /// `Bound` promises actual errors never exceed.
    #[default]
    WorstCase,
    /// Six standard deviations of an independent-coefficient variance model
    /// (Costache et al. style): typical errors, not a guarantee.
    HighProbability,
}

/// How fresh values are encrypted (it decides the fresh noise).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FreshEncryption {
    /// (u·pk₀ + e₀ + m, u·pk₁ + e₁): noise u·e + e₀ + e₁·s.
    #[default]
    PublicKey,
    /// (−a·s + e + m, a): noise e only.
    SecretKey,
}

/// Plain, unchecked numbers describing a CKKS instance for noise prediction.
/// [`NoiseModel::ckks`] checks them.
#[derive(Debug, Clone, PartialEq)]
pub struct CkksNoiseParams {
    /// Ring degree N (power of two).
    pub ring_degree: usize,
    /// Standard deviation σ of the error distribution (3.2 by the standard).
    pub sigma: f64,
    /// Hamming weight h of the secret; `None` for a uniform ternary secret,
    /// bounded by its worst case h = N (the mean is 2N/3).
    pub hamming_weight: Option<usize>,
    /// The ciphertext primes q₀, …, q_L, as reals (q₀ first; rescaling at
    /// level ℓ divides by q_ℓ).
    pub moduli: Vec<f64>,
    /// The special primes whose product is P (hybrid key switching).
    pub special_moduli: Vec<f64>,
    /// Primes per digit of the relinearization key, from q₀ up (they sum
    /// to L + 1; e.g. `[1, 2]` for digits {q₀}, {q₁, q₂}): the only key
    /// switch `Bound` charges. `ckks::Params::relin_digit_primes` gives the
    /// engine's.
    pub relin_digits: Vec<usize>,
    /// Scale Δ of fresh encodings.
    pub scale: f64,
    /// Worst case or high probability constants.
    pub tightness: Tightness,
    /// Public- or secret-key fresh encryption.
    pub encryption: FreshEncryption,
}

/// Why a noise model could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoiseModelError {
    /// N must be a power of two ≥ 2.
    #[error("ring degree {0} is not a power of two ≥ 2")]
    RingDegree(usize),
    /// A real parameter is out of its range.
    #[error("{name} = {value} is out of range ({expected})")]
    OutOfRange {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The digits do not partition the chain (an empty digit, or sizes not
    /// summing to L + 1).
    #[error("relinearization digits {digits:?} do not partition {primes} primes")]
    Digits {
        /// Primes per digit, as given.
        digits: Vec<usize>,
        /// Number of ciphertext primes L+1.
        primes: usize,
    },
    /// Fixed point supports 0..=62 fractional bits in an i64 word.
    #[error("{0} fractional bits do not fit an i64 word (at most 62)")]
    FracBits(u32),
}

/// The moduli rescaling divides by.
#[derive(Debug, Clone, PartialEq)]
enum Chain {
    /// CKKS: q₀..q_L; a value at level ℓ lives modulo q₀⋯q_ℓ.
    Primes(Vec<f64>),
    /// Fixed point: every rescale divides by the quantum 2^f, forever; values
    /// live in an i64 word.
    Endless { quantum: f64 },
}

/// Hybrid key-switching constants of the relinearization key (absent for
/// fixed point).
#[derive(Debug, Clone, PartialEq)]
struct KeySwitch {
    /// Noise per unit of digit modulus Q_j and per prime of the digit
    /// (scaled units): 16σN worst case (a digit of α_j primes costs
    /// 16σN·α_j·Q_j).
    per_prime_modulus: f64,
    /// P, the product of the special primes.
    special: f64,
    /// The digits' limb ranges at the top level (a lower level truncates them).
    digits: Vec<std::ops::Range<usize>>,
}

/// Per-operation noise constants of one scheme instance; see the module
/// docs. Shared (behind an `Arc`) by every [`Bound`](super::Bound) of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseModel {
    chain: Chain,
    fresh_scale: f64,
    fresh_noise: f64,
    rescale_noise: f64,
    /// The same for a degree-2 ciphertext (aligning a pending tensor).
    rescale_noise_quadratic: f64,
    key_switch: Option<KeySwitch>,
    exact_integer_limit: f64,
    scale_tolerance: f64,
    /// Bound on the noise a decryption adds to each slot (flooding),
    /// decoded units; 0 for an exact decryption.
    decryption_noise: f64,
}

/// The level a fixed-point [`Bound`](super::Bound) reports: levels never run out.
pub const UNLIMITED_LEVEL: usize = usize::MAX;

fn check_real(name: &'static str, value: f64, min: f64) -> Result<f64, NoiseModelError> {
    if value.is_finite() && value > min {
        Ok(value)
    } else {
        Err(NoiseModelError::OutOfRange {
            name,
            value,
            expected: "finite and large enough",
        })
    }
}

impl NoiseModel {
    /// The CKKS model of `p` (see `docs/noise.md` for every constant).
    pub fn ckks(p: &CkksNoiseParams) -> Result<NoiseModel, NoiseModelError> {
        let n_int = p.ring_degree;
        if n_int < 2 || !n_int.is_power_of_two() {
            return Err(NoiseModelError::RingDegree(n_int));
        }
        let n = n_int as f64;
        let sigma = check_real("sigma", p.sigma, 0.0)?;
        let scale = check_real("scale", p.scale, 1.0)?;
        for &q in p.moduli.iter().chain(&p.special_moduli) {
            check_real("modulus", q, 1.0)?;
        }
        let primes = p.moduli.len();
        let covered = p
            .relin_digits
            .iter()
            .try_fold(0usize, |a, &d| a.checked_add(d));
        if primes == 0
            || p.special_moduli.is_empty()
            || p.relin_digits.contains(&0)
            || covered != Some(primes)
        {
            return Err(NoiseModelError::Digits {
                digits: p.relin_digits.clone(),
                primes,
            });
        }
        let digits: Vec<std::ops::Range<usize>> = p
            .relin_digits
            .iter()
            .scan(0, |at, &d| {
                *at += d;
                Some(*at - d..*at)
            })
            .collect();
        let h = match p.hamming_weight {
            Some(h) if h == 0 || h > n_int => {
                return Err(NoiseModelError::OutOfRange {
                    name: "hamming_weight",
                    value: h as f64,
                    expected: "1..=N",
                });
            }
            Some(h) => h as f64,
            None => n,
        };
        let (fresh, rescale, rescale_quadratic, per_prime) = match p.tightness {
            Tightness::WorstCase => {
                let encrypt = match p.encryption {
                    FreshEncryption::PublicKey => {
                        8.0 * 2f64.sqrt() * sigma * n
                            + 6.0 * sigma * n.sqrt()
                            + 16.0 * sigma * (h * n).sqrt()
                    }
                    FreshEncryption::SecretKey => 6.0 * sigma * n.sqrt(),
                };
                // Encoding rounds N coefficients by at most 1/2 each.
                let encode = n / 2.0;
                let rescale = (n / 3.0).sqrt() * (3.0 + 8.0 * h.sqrt());
                // B_ks = 8σN/√3 for a digit uniform in ±Q/2 (variance Q²/12);
                // a ModUp'd digit of α primes is bounded by αQ (variance
                // ≤ α²Q²), 2√3α times the standard deviation: 16σNα per unit of Q.
                let quadratic = rescale + (n / 3.0).sqrt() * 8.0 * h;
                (encrypt + encode, rescale, quadratic, 16.0 * sigma * n)
            }
            Tightness::HighProbability => {
                let s2 = sigma * sigma;
                let coeff_var = match p.encryption {
                    FreshEncryption::PublicKey => s2 * (2.0 * n / 3.0 + 1.0 + h),
                    FreshEncryption::SecretKey => s2,
                } + 1.0 / 12.0;
                let k = HIGH_PROBABILITY_SIGMAS;
                let fresh = k * (n * coeff_var).sqrt();
                let rescale = k * (n * (1.0 + h) / 12.0).sqrt();
                let quadratic = k * (n * (1.0 + h + h * h) / 12.0).sqrt();
                // Slot variance N²σ²E[D²], E[D²] ≤ (αQ)²/3 per digit.
                let per_prime = k * n * sigma / 3f64.sqrt();
                (fresh, rescale, quadratic, per_prime)
            }
        };
        Ok(NoiseModel {
            chain: Chain::Primes(p.moduli.clone()),
            fresh_scale: scale,
            fresh_noise: fresh,
            rescale_noise: rescale,
            rescale_noise_quadratic: rescale_quadratic,
            key_switch: Some(KeySwitch {
                per_prime_modulus: per_prime,
                special: p.special_moduli.iter().product(),
                digits,
            }),
            exact_integer_limit: EXACT_INTEGER_LIMIT,
            scale_tolerance: DEFAULT_SCALE_TOLERANCE,
            decryption_noise: 0.0,
        })
    }

    /// Round-to-nearest fixed point with `frac_bits` fractional bits in an
    /// i64 word: every quantization and every product rounding costs at most
    /// half a quantum 2^-(f+1); depth is unlimited.
    pub fn fixed_point(frac_bits: u32) -> Result<NoiseModel, NoiseModelError> {
        if frac_bits > 62 {
            return Err(NoiseModelError::FracBits(frac_bits));
        }
        let quantum = (frac_bits as f64).exp2();
        Ok(NoiseModel {
            chain: Chain::Endless { quantum },
            fresh_scale: quantum,
            fresh_noise: 0.5,
            rescale_noise: 0.5,
            rescale_noise_quadratic: 0.5,
            key_switch: None,
            exact_integer_limit: EXACT_INTEGER_LIMIT,
            scale_tolerance: 0.0,
            decryption_noise: 0.0,
        })
    }

    /// The same model with another relative scale-mismatch tolerance for
    /// additions (align it with the engine's policy).
    pub fn with_scale_tolerance(mut self, tolerance: f64) -> NoiseModel {
        self.scale_tolerance = tolerance.max(0.0);
        self
    }

    /// The same model with decryptions adding noise bounded by `noise` per
    /// slot (decoded units): the flooding of the plant's decryption policy
    /// (`Decryption::added_error`), so that [`Bound::decrypted_error`](super::Bound::decrypted_error)
    /// bounds what the plant reads.
    pub fn with_decryption_noise(mut self, noise: f64) -> NoiseModel {
        self.decryption_noise = if noise.is_nan() {
            f64::INFINITY
        } else {
            noise.max(0.0)
        };
        self
    }

    /// Bound on the noise a decryption adds to each slot, decoded units.
    pub fn decryption_noise(&self) -> f64 {
        self.decryption_noise
    }

    /// The level fresh values start at (L; [`UNLIMITED_LEVEL`] for fixed point).
    pub fn top_level(&self) -> usize {
        match &self.chain {
            Chain::Primes(q) => q.len() - 1,
            Chain::Endless { .. } => UNLIMITED_LEVEL,
        }
    }

    /// The scale of fresh encodings (Δ, or 2^f).
    pub fn fresh_scale(&self) -> f64 {
        self.fresh_scale
    }

    /// Fresh encode+encrypt noise, decoded units.
    pub fn fresh_error(&self) -> f64 {
        self.fresh_noise / self.fresh_scale
    }

    /// Rescale rounding noise B_scale, scaled units (at the output scale).
    pub fn rescale_noise(&self) -> f64 {
        self.rescale_noise
    }

    /// Rescale rounding noise of a ciphertext of `degree` in s: B_scale, or
    /// for degree 2 B_scale plus the rounding of c2 times s² (where ‖s‖
    /// counts √h, ‖s²‖ counts h).
    pub fn rescale_noise_of_degree(&self, degree: usize) -> f64 {
        if degree < 2 {
            return self.rescale_noise;
        }
        self.rescale_noise_quadratic
    }

    /// Whether `scale` is a product's (≥ Δ^1.5), as
    /// `ckks::Evaluator::is_product_scale` decides.
    pub fn is_product_scale(&self, scale: f64) -> bool {
        scale >= self.fresh_scale.powf(1.5)
    }

    /// Whether products stay pending until multiplied again (CKKS, as
    /// `Cipher` does) rather than rescaled at once (fixed point).
    pub fn lazy_rescale(&self) -> bool {
        matches!(self.chain, Chain::Primes(_))
    }

    /// The modulus a rescale at `level` divides by and the level after it;
    /// `None` when no level is left.
    pub fn rescale_step(&self, level: usize) -> Option<(f64, usize)> {
        match &self.chain {
            Chain::Primes(q) if level >= 1 => q.get(level).map(|&q| (q, level - 1)),
            Chain::Primes(_) => None,
            Chain::Endless { quantum } => Some((*quantum, level)),
        }
    }

    /// Whether the relinearization key has a digit above P (by more than
    /// one bit, as the engine's `Params::relin_digits_exceed_special`): then
    /// a tensor below a product's scale cannot be relinearized (the engine
    /// refuses it, and so does `Bound`).
    pub fn relin_needs_product_scale(&self) -> bool {
        let (Some(ks), Chain::Primes(q)) = (&self.key_switch, &self.chain) else {
            return false;
        };
        ks.digits
            .iter()
            .any(|d| q[d.clone()].iter().product::<f64>() > 2.0 * ks.special)
    }

    /// Relinearization noise at `level` (hybrid key switch over the
    /// relinearization digits, truncated to q₀..q_ℓ, + ModDown rounding),
    /// scaled units at the product's scale: Σⱼ 16σNαⱼ·Qⱼ/P + B_scale.
    pub fn relinearize_noise(&self, level: usize) -> f64 {
        let (Some(ks), Chain::Primes(q)) = (&self.key_switch, &self.chain) else {
            return 0.0;
        };
        let end = level.min(q.len() - 1) + 1;
        let digit_sum: f64 = ks
            .digits
            .iter()
            .filter(|d| d.start < end)
            .map(|d| {
                let digit = &q[d.start..d.end.min(end)];
                digit.len() as f64 * digit.iter().product::<f64>()
            })
            .sum();
        ks.per_prime_modulus * digit_sum / ks.special + self.rescale_noise
    }

    /// Rounding error (decoded units) of encoding constant `c` at `scale`:
    /// none when c·scale is exactly an integer, else half a unit plus the
    /// f64 rounding of c·scale (which dominates at a product's scale Δ²).
    pub fn encode_error(&self, c: f64, scale: f64) -> f64 {
        let product = c * scale;
        let exact = c.mul_add(scale, -product) == 0.0 && product.fract() == 0.0;
        if exact {
            0.0
        } else {
            0.5 / scale + c.abs() * f64::EPSILON
        }
    }

    /// Whether `c` is multiplied in exactly (small integer, no rescale).
    pub fn is_exact_integer(&self, c: f64) -> bool {
        c.fract() == 0.0 && c.abs() <= self.exact_integer_limit
    }

    /// Largest tolerated relative scale mismatch in additions.
    pub fn scale_tolerance(&self) -> f64 {
        self.scale_tolerance
    }

    /// log₂ of the largest |value·scale| representable at `level` without
    /// wrapping (Q_ℓ/2 for CKKS, 2^63 for an i64 word).
    pub fn capacity_log2(&self, level: usize) -> f64 {
        match &self.chain {
            Chain::Primes(q) => {
                let top = level.min(q.len() - 1);
                q[..=top].iter().map(|q| q.log2()).sum::<f64>() - 1.0
            }
            Chain::Endless { .. } => 63.0,
        }
    }
}

impl NoiseModel {
    /// The worst-case model of an engine parameter set, for values encrypted
    /// as `encryption` says (the plant encrypts symmetrically).
    pub fn from_params(
        params: &crate::ckks::Params,
        encryption: FreshEncryption,
    ) -> Result<NoiseModel, NoiseModelError> {
        NoiseModel::from_params_with(params, encryption, Tightness::WorstCase)
    }

    /// The model of an engine parameter set with the constants of `tightness`.
    pub fn from_params_with(
        params: &crate::ckks::Params,
        encryption: FreshEncryption,
        tightness: Tightness,
    ) -> Result<NoiseModel, NoiseModelError> {
        NoiseModel::ckks(&CkksNoiseParams {
            ring_degree: params.n(),
            sigma: crate::math::sampler::SIGMA,
            hamming_weight: None,
            moduli: params.q().iter().map(|&q| q as f64).collect(),
            special_moduli: params.special_primes().iter().map(|&p| p as f64).collect(),
            relin_digits: params.relin_digit_primes(),
            scale: params.default_scale(),
            tightness,
            encryption,
        })
    }
}
