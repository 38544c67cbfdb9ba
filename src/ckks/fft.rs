//! The special FFT of CKKS: evaluation of a degree-N/2 complex polynomial at
//! the primitive 2N-th roots ζ^(5^j), j < N/2 (the orbit of the rotation
//! group), in O(N log N) — the canonical embedding restricted to one
//! representative of each conjugate pair.
//!
//! Speed comes from memory layout, not intrinsics: values are separate real
//! and imaginary slices, every stage reads its twiddles from a contiguous
//! table, and stages are fused in pairs (radix 4) to halve the passes over
//! memory, so each butterfly loop is a plain streaming loop that
//! auto-vectorizes. After the bit-reversal permutation a stage of
//! half-length h pairs elements h apart, too close for vectors when h is
//! small; those first stages instead run before the permutation, where the
//! same butterflies pair long contiguous runs size/2h apart.

use crate::math::ntt::bitrev;

/// Stages with half-length below this run before the bit reversal (their
/// runs are long there), the others after it.
const SPLIT: usize = 16;

/// Stages that stay inside blocks of this many elements (16 KiB of real
/// and imaginary parts) run block by block, so their passes hit L1.
const BLOCK: usize = 1024;

type C = (f64, f64);

/// Where the table of stage h starts: after those of the smaller stages,
/// each followed by a cache line of padding, so that tables read together
/// do not start a multiple of 4 KiB apart (the same L1 set).
fn offset(h: usize) -> usize {
    h - 1 + 8 * h.trailing_zeros() as usize
}

/// The passes over stages lo ≤ h < hi (powers of two), in order: a stage
/// pair (h, 2h) in one radix-4 pass where both fit, else stage h alone.
fn passes(lo: usize, hi: usize) -> Vec<(usize, bool)> {
    let mut out = Vec::new();
    let mut h = lo;
    while h < hi {
        let r4 = 2 * h < hi;
        out.push((h, r4));
        h *= if r4 { 4 } else { 2 };
    }
    out
}

/// Precomputed twiddles for N (slots n = N/2).
#[derive(Clone, Debug)]
pub(crate) struct SpecialFft {
    slots: usize,
    /// ζ_{8h}^(5^j mod 8h) for j < h from entry `offset(h)`, for every stage
    /// half-length h < slots: the order in which a stage consumes them. They
    /// depend on h only, so one table serves every transform size.
    tw_re: Vec<f64>,
    tw_im: Vec<f64>,
}

impl SpecialFft {
    /// The tables for ring degree `n` (a power of two).
    pub fn new(n: usize) -> Self {
        let slots = n / 2;
        let m = 2 * n;
        let (mut tw_re, mut tw_im) = (Vec::with_capacity(slots), Vec::with_capacity(slots));
        let mut h = 1;
        while h < slots {
            tw_re.resize(offset(h), 0.0);
            tw_im.resize(offset(h), 0.0);
            let lenq = 8 * h;
            let mut g = 1usize;
            for _ in 0..h {
                // The angle as 2πk/2N, k = (5^j mod 8h)·2N/8h: the same
                // rounding as the powers of ζ of the plain embedding.
                let a = 2.0 * std::f64::consts::PI * (g * (m / lenq)) as f64 / m as f64;
                tw_re.push(a.cos());
                tw_im.push(a.sin());
                g = (g * 5) & (lenq - 1);
            }
            h *= 2;
        }
        SpecialFft {
            slots,
            tw_re,
            tw_im,
        }
    }

    /// The first `len` twiddles of the stage with half-length h.
    fn table(&self, h: usize, len: usize) -> (&[f64], &[f64]) {
        let at = offset(h);
        (&self.tw_re[at..][..len], &self.tw_im[at..][..len])
    }

    /// Twiddle j of the stage with half-length h.
    #[inline(always)]
    fn tw(&self, h: usize, j: usize) -> C {
        (self.tw_re[offset(h) + j], self.tw_im[offset(h) + j])
    }

    /// Coefficients w (n complex, as real and imaginary parts) → slots
    /// z_j = Σ_k w_k ζ^(k·5^j) (decoding), in place. Transforms the first
    /// `size = len.min(slots)` entries (a power of two), which equals the
    /// full transform for N = 2·size.
    pub fn forward(&self, re: &mut [f64], im: &mut [f64]) {
        let size = re.len().min(im.len()).min(self.slots);
        debug_assert!(size.is_power_of_two());
        let (re, im) = (&mut re[..size], &mut im[..size]);
        let (split, block) = (size.min(SPLIT), size.min(BLOCK));
        for (h, r4) in passes(1, split) {
            self.spread_stage(re, im, h, r4, Pass::Dit);
        }
        bit_reverse(re, im);
        for (re, im) in re.chunks_exact_mut(block).zip(im.chunks_exact_mut(block)) {
            for (h, r4) in passes(split, block) {
                self.local_stage(re, im, h, r4, Pass::Dit);
            }
        }
        for (h, r4) in passes(block, size) {
            self.local_stage(re, im, h, r4, Pass::Dit);
        }
    }

    /// Slots → coefficients (encoding), in place: the exact inverse of
    /// `forward` for the same length, its passes in reverse order; the
    /// 1/size is folded into the last one.
    pub fn inverse(&self, re: &mut [f64], im: &mut [f64]) {
        let size = re.len().min(im.len()).min(self.slots);
        debug_assert!(size.is_power_of_two());
        let (re, im) = (&mut re[..size], &mut im[..size]);
        let (split, block) = (size.min(SPLIT), size.min(BLOCK));
        for (h, r4) in passes(block, size).into_iter().rev() {
            self.local_stage(re, im, h, r4, Pass::Dif(1.0));
        }
        for (re, im) in re.chunks_exact_mut(block).zip(im.chunks_exact_mut(block)) {
            for (h, r4) in passes(split, block).into_iter().rev() {
                self.local_stage(re, im, h, r4, Pass::Dif(1.0));
            }
        }
        bit_reverse(re, im);
        for (h, r4) in passes(1, split).into_iter().rev() {
            let s = if h == 1 { 1.0 / size as f64 } else { 1.0 };
            self.spread_stage(re, im, h, r4, Pass::Dif(s));
        }
    }

    /// Stage h (and 2h if `r4`) after the bit reversal: in each block of 4h
    /// (2h), runs x0..x3 (x0, x1) of length h, and butterfly j takes entry j
    /// of each stage table, in order. Stage 2h's second twiddle is its first
    /// times −i (5^h ≡ 1 + 12h mod 16h for h ≥ 2), which saves a table read.
    fn local_stage(&self, re: &mut [f64], im: &mut [f64], h: usize, r4: bool, pass: Pass) {
        debug_assert!(h >= 2);
        let (t1r, t1i) = self.table(h, h);
        if r4 {
            let (t2r, t2i) = self.table(2 * h, h);
            let w = |j: usize| [(t1r[j], t1i[j]), (t2r[j], t2i[j]), (t2i[j], -t2r[j])];
            for (re, im) in re.chunks_exact_mut(4 * h).zip(im.chunks_exact_mut(4 * h)) {
                let ([x0r, x1r, x2r, x3r], [x0i, x1i, x2i, x3i]) = (quarters(re), quarters(im));
                radix4(x0r, x0i, x1r, x1i, x2r, x2i, x3r, x3i, w, pass);
            }
        } else {
            for (re, im) in re.chunks_exact_mut(2 * h).zip(im.chunks_exact_mut(2 * h)) {
                let ((x0r, x1r), (x0i, x1i)) = (re.split_at_mut(h), im.split_at_mut(h));
                radix2(x0r, x0i, x1r, x1i, |j| (t1r[j], t1i[j]), pass);
            }
        }
    }

    /// The same stages before the bit reversal: block t of length size/h
    /// pairs elements size/2h apart, with the constant twiddles of entry
    /// bitrev(t) (entries bitrev(2t), bitrev(2t + 1) for stage 2h).
    fn spread_stage(&self, re: &mut [f64], im: &mut [f64], h: usize, r4: bool, pass: Pass) {
        let len = re.len() / h;
        let bits = h.trailing_zeros();
        let blocks = re.chunks_exact_mut(len).zip(im.chunks_exact_mut(len));
        for (t, (re, im)) in blocks.enumerate() {
            let w1 = self.tw(h, bitrev(t, bits));
            if r4 {
                let u = |k| self.tw(2 * h, bitrev(k, bits + 1));
                let w = [w1, u(2 * t), u(2 * t + 1)];
                // Stage h pairs quarters 0, 2 and 1, 3 here.
                let ([x0r, x2r, x1r, x3r], [x0i, x2i, x1i, x3i]) = (quarters(re), quarters(im));
                radix4(x0r, x0i, x1r, x1i, x2r, x2i, x3r, x3i, |_| w, pass);
            } else {
                let ((x0r, x1r), (x0i, x1i)) = (re.split_at_mut(len / 2), im.split_at_mut(len / 2));
                radix2(x0r, x0i, x1r, x1i, |_| w1, pass);
            }
        }
    }
}

/// Which butterflies a stage runs: decimation in time (forward), or in
/// frequency (inverse) with its outputs scaled by s.
#[derive(Clone, Copy)]
enum Pass {
    Dit,
    Dif(f64),
}

fn quarters(v: &mut [f64]) -> [&mut [f64]; 4] {
    let q = v.len() / 4;
    let (a, rest) = v.split_at_mut(q);
    let (b, rest) = rest.split_at_mut(q);
    let (c, d) = rest.split_at_mut(q);
    [a, b, c, d]
}

/// x·y, with fused multiply-adds.
#[inline(always)]
fn mul(x: C, y: C) -> C {
    (x.0.mul_add(y.0, -x.1 * y.1), x.0.mul_add(y.1, x.1 * y.0))
}

#[inline(always)]
fn add(x: C, y: C) -> C {
    (x.0 + y.0, x.1 + y.1)
}

#[inline(always)]
fn sub(x: C, y: C) -> C {
    (x.0 - y.0, x.1 - y.1)
}

/// DIT (a, b) ← (a + w·b, a − w·b), or DIF (a, b) ← (s·(a + b), s·w̄·(a − b)),
/// for every j. Runs are separate arguments so the compiler knows they do
/// not overlap and vectorizes without run-time alias checks.
#[inline(always)]
fn radix2(
    ar: &mut [f64],
    ai: &mut [f64],
    br: &mut [f64],
    bi: &mut [f64],
    w: impl Fn(usize) -> C,
    pass: Pass,
) {
    let n = ar.len();
    let (ai, br, bi) = (&mut ai[..n], &mut br[..n], &mut bi[..n]);
    for j in 0..n {
        let (a, b, w) = ((ar[j], ai[j]), (br[j], bi[j]), w(j));
        let (a, b) = match pass {
            Pass::Dit => (add(a, mul(b, w)), sub(a, mul(b, w))),
            Pass::Dif(s) => (
                mul(add(a, b), (s, 0.0)),
                mul(sub(a, b), (w.0 * s, -w.1 * s)),
            ),
        };
        (ar[j], ai[j], br[j], bi[j]) = (a.0, a.1, b.0, b.1);
    }
}

/// Two radix-2 stages in one pass: the first pairs (x0, x1) and (x2, x3)
/// with w[0], the second (x0, x2) with w[1] and (x1, x3) with w[2] (DIT);
/// DIF undoes them in reverse order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn radix4(
    x0r: &mut [f64],
    x0i: &mut [f64],
    x1r: &mut [f64],
    x1i: &mut [f64],
    x2r: &mut [f64],
    x2i: &mut [f64],
    x3r: &mut [f64],
    x3i: &mut [f64],
    w: impl Fn(usize) -> [C; 3],
    pass: Pass,
) {
    let n = x0r.len();
    let (x0i, x1r, x1i) = (&mut x0i[..n], &mut x1r[..n], &mut x1i[..n]);
    let (x2r, x2i, x3r, x3i) = (&mut x2r[..n], &mut x2i[..n], &mut x3r[..n], &mut x3i[..n]);
    for j in 0..n {
        let [w1, w2, w3] = w(j);
        let (x0, x1, x2, x3) = (
            (x0r[j], x0i[j]),
            (x1r[j], x1i[j]),
            (x2r[j], x2i[j]),
            (x3r[j], x3i[j]),
        );
        let (y0, y1, y2, y3) = match pass {
            Pass::Dit => {
                let (v1, v3) = (mul(x1, w1), mul(x3, w1));
                let (z0, z1, z2, z3) = (add(x0, v1), sub(x0, v1), add(x2, v3), sub(x2, v3));
                let (v2, v3) = (mul(z2, w2), mul(z3, w3));
                (add(z0, v2), add(z1, v3), sub(z0, v2), sub(z1, v3))
            }
            Pass::Dif(s) => {
                let conj = |w: C| (w.0, -w.1);
                let (z0, z2) = (add(x0, x2), mul(sub(x0, x2), conj(w2)));
                let (z1, z3) = (add(x1, x3), mul(sub(x1, x3), conj(w3)));
                let (ws, s) = ((w1.0 * s, -w1.1 * s), (s, 0.0));
                (
                    mul(add(z0, z1), s),
                    mul(sub(z0, z1), ws),
                    mul(add(z2, z3), s),
                    mul(sub(z2, z3), ws),
                )
            }
        };
        (x0r[j], x0i[j], x1r[j], x1i[j]) = (y0.0, y0.1, y1.0, y1.1);
        (x2r[j], x2i[j], x3r[j], x3i[j]) = (y2.0, y2.1, y3.0, y3.1);
    }
}

/// The bit-reversal permutation of both slices (length a power of two), in
/// place and in tiles: with i = (a, b, c), a and c of 3 bits, tile b (all
/// a, c) and tile rev b swap, transposed, as i goes to (rev c, rev b, rev a).
/// A tile is 8 whole cache lines, where a plain loop touches a new line per
/// element (and branches on `i < rev i` unpredictably).
fn bit_reverse(re: &mut [f64], im: &mut [f64]) {
    const REV3: [usize; 8] = [0, 4, 2, 6, 1, 5, 3, 7];
    let bits = re.len().trailing_zeros();
    for v in [re, im] {
        if bits < 6 {
            let src = v.to_vec();
            v.iter_mut()
                .enumerate()
                .for_each(|(i, d)| *d = src[bitrev(i, bits)]);
            continue;
        }
        let (mid, hi) = (bits - 6, bits - 3);
        for b in 0..1 << mid {
            let rb = bitrev(b, mid);
            if b > rb {
                continue;
            }
            // Rows a of tile b, then of tile rev b.
            let mut t = [[0.0; 8]; 16];
            for a in 0..8 {
                t[a].copy_from_slice(&v[(a << hi) | (b << 3)..][..8]);
                t[8 + a].copy_from_slice(&v[(a << hi) | (rb << 3)..][..8]);
            }
            for (c, rc) in REV3.iter().enumerate() {
                for (to, from) in [(rb, 0), (b, 8)] {
                    let row = &mut v[(rc << hi) | (to << 3)..][..8];
                    for (d, ra) in row.iter_mut().zip(REV3) {
                        *d = t[from + ra][c];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
