//! Modular arithmetic, NTT-friendly primes, NTTs, RNS polynomials and samplers.
