//! Dispatching kernels (vector on AVX-512 machines) against the scalar
//! oracle, and the oracle against plain u128 arithmetic.

use super::*;
use proptest::prelude::*;

/// Values below `bound`, biased to the edges: 0, 1, bound − 1, bound/2, bound/2 + 1.
fn values(bound: u64, len: usize, seed: u64) -> Vec<u64> {
    let mut s = seed | 1;
    (0..len)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            match s % 8 {
                0 => 0,
                1 => bound - 1,
                2 => bound / 2,
                3 => (bound / 2 + 1).min(bound - 1),
                4 => 1 % bound,
                _ => (s >> 3) % bound,
            }
        })
        .collect()
}

/// Runs `body` once per SIMD class this CPU has (each vector class checked
/// against the oracle; the portable class runs the oracle itself).
fn each_class(mut body: impl FnMut() -> Result<(), TestCaseError>) -> Result<(), TestCaseError> {
    for class in SimdClass::supported() {
        class
            .scope(&mut body)
            .map_err(|e| TestCaseError::fail(e.to_string()))??;
    }
    Ok(())
}

fn mulmod(a: u64, b: u64, p: u64) -> u64 {
    (a as u128 * b as u128 % p as u128) as u64
}

fn modulus() -> impl Strategy<Value = Modulus> {
    prop_oneof![
        2u64..(1 << 62),
        (1u64 << 61)..(1 << 62),
        (1u64 << 39)..(1 << 41),
        (1u64 << 41)..(1 << 45),
        (1u64 << 49)..(1 << 50),
        2u64..(1 << 20),
        Just((1u64 << 62) - 57),
        Just((1u64 << 50) - 27),
        Just((1u64 << 45) - 1),
        (1u64 << 59)..(1 << 60),
        Just((1u64 << 60) - 1),
        Just(1u64 << 59),
    ]
    .prop_map(|p| Modulus::new(p).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn shoup_kernels_match_oracle(m in modulus(), w in any::<u64>(), len in 0usize..70, seed in any::<u64>()) {
        each_class(|| {
            let p = m.value();
            let ws = m.shoup(w);
            let x = values(p, len, seed);
            let y = values(p, len, seed ^ 1);

            let mut got = y.clone();
            mul_shoup_assign(&mut got, &m, ws);
            let expect: Vec<u64> = y.iter().map(|&v| mulmod(v, ws.w, p)).collect();
            prop_assert_eq!(&got, &expect);

            let mut got = x.clone();
            add_mul_shoup_assign(&mut got, &y, &m, ws);
            let expect: Vec<u64> = x.iter().zip(&y).map(|(&a, &b)| m.add(a, mulmod(b, ws.w, p))).collect();
            prop_assert_eq!(&got, &expect);

            let d = values(p, len, seed ^ 2);
            let mut got = x.clone();
            combine_mul_shoup_assign::<false>(&mut got, &d, &m, ws);
            let expect: Vec<u64> = x.iter().zip(&d).map(|(&a, &b)| mulmod(m.sub(a, b), ws.w, p)).collect();
            prop_assert_eq!(&got, &expect);
            let mut got = x.clone();
            combine_mul_shoup_assign::<true>(&mut got, &d, &m, ws);
            let expect: Vec<u64> = x.iter().zip(&d).map(|(&a, &b)| mulmod(m.add(a, b), ws.w, p)).collect();
            prop_assert_eq!(&got, &expect);
            Ok(())
        })?;
    }

    /// The fused rotation finish equals combine, add, then the permutation.
    #[test]
    fn permuted_combine_matches_combine_then_permute(
        m in modulus(),
        w in any::<u64>(),
        log_n in 3u32..8,
        g in any::<u16>(),
        with_c in any::<bool>(),
        seed in any::<u64>(),
    ) {
        each_class(|| {
            let (p, n) = (m.value(), 1usize << log_n);
            let ws = m.shoup(w);
            let sigma = crate::math::automorphism::Automorphism::new(n, (2 * g as usize + 1) % (2 * n));
            let (x, d, c) = (values(p, n, seed), values(p, n, seed ^ 1), values(p, n, seed ^ 2));
            let c = with_c.then_some(&c[..]);
            let mut y = x.clone();
            combine_mul_shoup_assign::<false>(&mut y, &d, &m, ws);
            if let Some(c) = c {
                y.iter_mut().zip(c).for_each(|(v, &ci)| *v = m.add(*v, ci));
            }
            let mut expect = vec![0u64; n];
            permute_blocks(&mut expect, &y, sigma.blocks());
            let mut got = vec![0u64; n];
            combine_mul_shoup_permuted(&mut got, &x, &d, c, &m, ws, sigma.blocks());
            prop_assert_eq!(&got, &expect);
            // The portable kernels on their own (the vector ones take every
            // block on AVX-512 machines).
            let mut got = vec![0u64; n];
            scalar::combine_mul_shoup_permuted(&mut got, &x, &d, c, &m, ws, sigma.blocks(), 0);
            prop_assert_eq!(&got, &expect);
            let mut moved = vec![0u64; n];
            scalar::permute_blocks(&mut moved, &y, sigma.blocks(), 0);
            prop_assert_eq!(&moved, &expect);
            let poly = crate::math::poly::RnsPoly::<crate::math::poly::Ntt>::from_raw(n, y.clone()).unwrap();
            let applied = sigma.apply(&poly);
            prop_assert_eq!(applied.limb(0), &expect[..]);
            Ok(())
        })?;
    }

    #[test]
    fn centered_lift_matches_oracle(q in modulus(), b in modulus(), len in 0usize..70, seed in any::<u64>()) {
        each_class(|| {
            let x = values(q.value(), len, seed);
            let mut got = vec![0u64; len];
            lift_centered(&mut got, &x, q.value(), &b);
            let expect: Vec<u64> = x
                .iter()
                .map(|&v| (q.center(v) as i128).rem_euclid(b.value() as i128) as u64)
                .collect();
            prop_assert_eq!(got, expect);
            Ok(())
        })?;
    }

    #[test]
    fn conversion_kernels_match_oracle(
        qs in prop::collection::vec(modulus(), 1..6),
        b in modulus(),
        n in 1usize..40,
        seed in any::<u64>(),
    ) {
        each_class(|| {
            let k = qs.len();
            let x: Vec<u64> = qs.iter().enumerate().flat_map(|(i, q)| values(q.value(), n, seed ^ i as u64)).collect();
            let inv: Vec<f64> = qs.iter().map(|q| 1.0 / q.value() as f64).collect();
            let scales: Vec<ShoupConst> = qs.iter().zip(values(u64::MAX, k, seed ^ 5)).map(|(q, s)| q.shoup(s)).collect();
            let (mut y, mut v) = (vec![0u64; k * n], vec![0u64; n]);
            scale_and_count(&x, n, &qs, &scales, &inv, &mut y, &mut v);
            let expect_y: Vec<u64> = (0..k * n).map(|j| mulmod(x[j], scales[j / n].w, qs[j / n].value())).collect();
            prop_assert_eq!(&y, &expect_y);
            let (mut y2, mut expect) = (vec![0u64; k * n], vec![0u64; n]);
            scalar::scale_and_count(&x, n, &qs, &scales, &inv, &mut y2, &mut expect, 0);
            prop_assert_eq!(&v, &expect);
            prop_assert!(v.iter().all(|&c| c <= k as u64));

            let w: Vec<ShoupConst> = values(u64::MAX, k, seed ^ 7).into_iter().map(|x| b.shoup(x)).collect();
            let mut vq = [0u64; 16];
            vq.iter_mut().zip(values(b.value(), 16, seed ^ 9)).for_each(|(t, x)| *t = x);
            let mut got = vec![0u64; n];
            dot_sub(&mut got, &y, n, &w, &vq, &v, &b, &qs);
            let expect: Vec<u64> = (0..n)
                .map(|c| {
                    let s = (0..k).fold(0u128, |a, i| a + y[i * n + c] as u128 * w[i].w as u128);
                    let s = (s % b.value() as u128) as u64;
                    b.sub(s, vq[v[c] as usize])
                })
                .collect();
            prop_assert_eq!(got, expect);
            Ok(())
        })?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn dot_products_match_u128(m in modulus(), terms in 0usize..20, len in 0usize..40, seed in any::<u64>()) {
        each_class(|| {
            let p = m.value();
            let a: Vec<Vec<u64>> = (0..terms).map(|j| values(p, len, seed ^ j as u64)).collect();
            let b: Vec<Vec<Vec<u64>>> = (0..2u64)
                .map(|t| (0..terms).map(|j| values(p, len, seed ^ (100 * (t + 1)) ^ j as u64)).collect())
                .collect();
            let ar: Vec<&[u64]> = a.iter().map(|v| v.as_slice()).collect();
            let br: Vec<Vec<&[u64]>> = b.iter().map(|bt| bt.iter().map(|v| v.as_slice()).collect()).collect();
            let (mut o0, mut o1) = (vec![7u64; len], vec![7u64; len]);
            dot_products([&mut o0, &mut o1], &ar, [&br[0], &br[1]], &m);
            for (t, o) in [o0, o1].iter().enumerate() {
                let expect: Vec<u64> = (0..len)
                    .map(|c| (0..terms).fold(0u64, |s, j| m.add(s, mulmod(a[j][c], b[t][j][c], p))))
                    .collect();
                prop_assert_eq!(o, &expect);
            }
            Ok(())
        })?;
    }
}

/// The plain AVX-512 kernels, which the IFMA ones shadow on this machine
/// for some moduli, called directly (CPUs without IFMA run them).
#[cfg(target_arch = "x86_64")]
mod without_ifma {
    use super::super::avx512;
    use super::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn plain_kernels_match_oracle(m in modulus(), q in modulus(), w in any::<u64>(), len in 0usize..40, seed in any::<u64>()) {
            if !avx512_available() {
                return Ok(());
            }
            let (p, ws) = (m.value(), m.shoup(w));
            let x = values(p, len, seed);
            let d = values(p, len, seed ^ 1);
            let check = |got: Vec<u64>, done: usize, expect: Vec<u64>| {
                prop_assert_eq!(&got[..done], &expect[..done]);
                Ok(())
            };

            let mut got = x.clone();
            // SAFETY (all calls below): AVX-512 F/DQ checked above.
            let done = unsafe { avx512::mul_shoup_assign(&mut got, &m, ws) };
            check(got, done, x.iter().map(|&v| mulmod(v, ws.w, p)).collect())?;

            let mut got = x.clone();
            let done = unsafe { avx512::add_mul_shoup_assign(&mut got, &d, &m, ws) };
            check(got, done, x.iter().zip(&d).map(|(&a, &b)| m.add(a, mulmod(b, ws.w, p))).collect())?;

            let mut got = x.clone();
            let done = unsafe { avx512::combine_mul_shoup_assign::<false>(&mut got, &d, &m, ws) };
            check(got, done, x.iter().zip(&d).map(|(&a, &b)| mulmod(m.sub(a, b), ws.w, p)).collect())?;

            let xq = values(q.value(), len, seed ^ 2);
            let mut got = vec![0u64; len];
            let done = unsafe { avx512::lift_centered(&mut got, &xq, q.value(), &m) };
            let expect = xq.iter().map(|&v| (q.center(v) as i128).rem_euclid(p as i128) as u64).collect();
            check(got, done, expect)?;

            let (b0, b1) = (values(p, len, seed ^ 3), values(p, len, seed ^ 4));
            let (mut o0, mut o1) = (vec![0u64; len], vec![0u64; len]);
            let done = unsafe { avx512::dot_products([&mut o0, &mut o1], &[&x, &d], [&[&b0, &b1], &[&b1, &b0]], &m) };
            let e0: Vec<u64> = (0..len).map(|c| m.add(mulmod(x[c], b0[c], p), mulmod(d[c], b1[c], p))).collect();
            let e1: Vec<u64> = (0..len).map(|c| m.add(mulmod(x[c], b1[c], p), mulmod(d[c], b0[c], p))).collect();
            check(o0, done, e0)?;
            check(o1, done, e1)?;
        }
    }
}

/// Inner products of every term count the IFMA kernels unroll, at the
/// largest operands, and long random ones (16 and 17 terms, full-range
/// values): rare carries in the wide accumulations do occur here.
#[test]
fn long_dot_products_match_u128() {
    for p in [
        (1u64 << 62) - 57,
        (1u64 << 61) - 1,
        (1u64 << 50) + 55,
        (1u64 << 50) - 27,
        (1u64 << 45) - 1,
        (1u64 << 41) - 1,
        998_244_353,
    ] {
        let m = Modulus::new(p).unwrap();
        // Every unrolled term count at the largest operands (p − 1 in every
        // lane: the accumulators' worst case), then longer sums in chunks.
        for (terms, edge) in (1..=DOT_PRODUCT_CHUNK)
            .map(|k| (k, true))
            .chain([(16, false), (17, false)])
        {
            let len = 2048;
            let operand = |seed: u64| {
                if edge {
                    vec![p - 1; len]
                } else {
                    values(p, len, seed)
                }
            };
            let a: Vec<Vec<u64>> = (0..terms).map(|j| operand(11 + j as u64)).collect();
            let b: Vec<Vec<u64>> = (0..terms).map(|j| operand(97 + j as u64)).collect();
            let ar: Vec<&[u64]> = a.iter().map(|v| v.as_slice()).collect();
            let br: Vec<&[u64]> = b.iter().map(|v| v.as_slice()).collect();
            let expect: Vec<u64> = (0..len)
                .map(|c| (0..terms).fold(0u64, |s, j| m.add(s, mulmod(a[j][c], b[j][c], p))))
                .collect();
            for class in SimdClass::supported() {
                let mut o = vec![0u64; len];
                class
                    .scope(|| dot_products([&mut o], &ar, [&br], &m))
                    .unwrap();
                assert_eq!(o, expect, "p={p} terms={terms} {class}");
            }
            #[cfg(target_arch = "x86_64")]
            if avx512_available() && terms <= DOT_PRODUCT_CHUNK {
                // The plain AVX-512 kernel (shadowed by IFMA here), directly.
                let mut o = vec![0u64; len];
                // SAFETY: AVX-512 F/DQ checked just above.
                let done = unsafe { avx512::dot_products([&mut o], &ar, [&br], &m) };
                assert_eq!(o[..done], expect[..done], "plain kernel, p={p}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The one-multiply Barrett reduction is exact on every sum it takes
    /// (below 8p²), including the largest, 8(p − 1)², and sums just
    /// below and above multiples of p.
    #[test]
    fn short_barrett_is_exact(m in modulus(), hi in any::<u128>(), near in any::<u64>()) {
        let p = m.value();
        if let Some(r) = scalar::ShortBarrett::new(&m, 8) {
            let top = 8 * (p as u128 - 1) * (p as u128 - 1);
            let q = (near as u128) % (top / p as u128 + 1);
            for s in [top, hi % (top + 1), q * p as u128, (q * p as u128).saturating_sub(1), (q * p as u128 + 1).min(top)] {
                prop_assert_eq!(r.reduce(s), (s % p as u128) as u64, "p = {}, s = {}", p, s);
            }
        } else {
            prop_assert!(p >= 1 << 60 || p.is_power_of_two());
        }
    }
}
