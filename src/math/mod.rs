//! Modular arithmetic, NTT-friendly primes, NTTs, RNS polynomials and samplers:
//! the ring layer under [`crate::ckks`], with no knowledge of CKKS itself.

#![warn(missing_docs)]

pub mod automorphism;
pub mod chacha;
pub mod modular;
pub mod ntt;
pub mod par;
pub mod poly;
pub mod primes;
pub mod rns;
pub mod sampler;
pub(crate) mod scratch;
pub(crate) mod simd;
pub use simd::class as simd_class;
pub(crate) mod words;
