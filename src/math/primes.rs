//! Primality and NTT-friendly prime generation.

/// Deterministic Miller–Rabin for all u64 (the first 12 prime bases suffice
/// below 3.3·10^24).
pub fn is_prime(n: u64) -> bool {
    const BASES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    if n < 2 {
        return false;
    }
    for &b in &BASES {
        if n.is_multiple_of(b) {
            return n == b;
        }
    }
    let mulm = |a: u64, b: u64| ((a as u128 * b as u128) % n as u128) as u64;
    let powm = |mut a: u64, mut e: u64| {
        let mut r = 1u64;
        while e > 0 {
            if e & 1 == 1 {
                r = mulm(r, a);
            }
            a = mulm(a, a);
            e >>= 1;
        }
        r
    };
    let s = (n - 1).trailing_zeros();
    let d = (n - 1) >> s;
    'outer: for &a in &BASES {
        let mut x = powm(a, d);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..s {
            x = mulm(x, x);
            if x == n - 1 {
                continue 'outer;
            }
        }
        return false;
    }
    true
}

/// Whether p is a prime with p ≡ 1 mod 2n, i.e. supports a negacyclic NTT of
/// size n.
pub fn is_ntt_friendly(p: u64, n: usize) -> bool {
    let two_n = 2 * n as u64;
    p % two_n == 1 && is_prime(p)
}

/// `count` distinct primes p ≡ 1 (mod 2n), as close to 2^bits as possible
/// (searching outward, alternately above and below), none of them in
/// `exclude`. Close to 2^bits matters because CKKS rescaling by q divides the
/// scale by q: primes near the scale keep it stable. `None` if the search
/// leaves the range (bits must be in 2·log2(2n)..=61).
pub fn ntt_primes(bits: u32, n: usize, count: usize, exclude: &[u64]) -> Option<Vec<u64>> {
    let two_n = 2 * n as u64;
    if !(2..=61).contains(&bits) || two_n >= (1u64 << bits) / 4 {
        return None;
    }
    let center = 1u64 << bits; // divisible by 2n, so center + 1 ≡ 1 mod 2n
    let mut found = Vec::with_capacity(count);
    let mut k = 0u64;
    while found.len() < count {
        let up = center + 1 + k * two_n;
        let down = (center + 1).checked_sub(k * two_n);
        let candidates = [Some(up), if k > 0 { down } else { None }];
        for c in candidates.into_iter().flatten() {
            if found.len() < count && is_prime(c) && !exclude.contains(&c) && !found.contains(&c) {
                found.push(c);
            }
        }
        k += 1;
        // Stop once the search drifts by more than a factor 2^(1/2) from 2^bits.
        if k * two_n > center / 3 {
            return None;
        }
    }
    Some(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn miller_rabin_agrees_with_trial_division() {
        let trial = |n: u64| {
            n >= 2
                && (2..)
                    .take_while(|d| d * d <= n)
                    .all(|d| !n.is_multiple_of(d))
        };
        for n in 0..20_000u64 {
            assert_eq!(is_prime(n), trial(n), "{n}");
        }
        assert!(is_prime((1u64 << 61) - 1));
        assert!(!is_prime(3_215_031_751)); // strong pseudoprime to 2,3,5,7
        assert!(!is_prime(18446744073709551615));
    }

    #[test]
    fn primes_are_friendly_distinct_and_close() {
        let n = 1 << 14;
        let ps = ntt_primes(40, n, 5, &[]).unwrap();
        for &p in &ps {
            assert!(is_ntt_friendly(p, n));
            assert!((p as f64 / 2f64.powi(40) - 1.0).abs() < 1e-3);
        }
        let more = ntt_primes(40, n, 2, &ps).unwrap();
        assert!(more.iter().all(|p| !ps.contains(p)));
        assert!(ntt_primes(10, n, 1, &[]).is_none());
    }
}
