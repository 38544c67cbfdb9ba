//! The special FFT against the direct O(n²) sum, and inverse ∘ forward.

use super::*;
use proptest::prelude::*;

fn close(re: &[f64], im: &[f64], want_re: &[f64], want_im: &[f64], tol: f64) -> bool {
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
    near(re, want_re) && near(im, want_im)
}

/// z_j = Σ_k w_k ζ^(k·5^j), ζ = e^(2πi/4·size): the O(size²) definition.
fn direct(w_re: &[f64], w_im: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (size, m) = (w_re.len(), 4 * w_re.len());
    let mut g = 1usize;
    let (mut z_re, mut z_im) = (vec![0.0; size], vec![0.0; size]);
    for j in 0..size {
        for k in 0..size {
            let a = 2.0 * std::f64::consts::PI * ((k * g) % m) as f64 / m as f64;
            let (c, s) = (a.cos(), a.sin());
            z_re[j] += w_re[k] * c - w_im[k] * s;
            z_im[j] += w_re[k] * s + w_im[k] * c;
        }
        g = g * 5 % m;
    }
    (z_re, z_im)
}

#[test]
fn forward_is_evaluation_at_the_rotation_orbit_and_inverse_inverts() {
    // Sizes on both sides of SPLIT and BLOCK; a short input must give
    // the full transform for N = 2·size from the same table.
    for log_n in 1..=12 {
        let fft = SpecialFft::new(1 << log_n);
        for size in [1 << (log_n - 1), 8.min(1 << (log_n - 1))] {
            let w_re: Vec<f64> = (0..size).map(|k| (k as f64).sin()).collect();
            let w_im: Vec<f64> = (0..size).map(|k| (k as f64 * 0.3).cos()).collect();
            let (mut re, mut im) = (w_re.clone(), w_im.clone());
            fft.forward(&mut re, &mut im);
            let (z_re, z_im) = direct(&w_re, &w_im);
            let tol = 1e-13 * size as f64;
            assert!(close(&re, &im, &z_re, &z_im, tol), "{log_n} {size}");
            fft.inverse(&mut re, &mut im);
            assert!(close(&re, &im, &w_re, &w_im, 1e-13), "{log_n} {size}");
        }
    }
}

proptest! {
    #[test]
    fn inverse_then_forward_is_the_identity(
        log_size in 0u32..12,
        values in proptest::collection::vec(-1e3f64..1e3, 2 * 2048),
    ) {
        let size = 1usize << log_size;
        let fft = SpecialFft::new(2 * 2048);
        let (w_re, w_im) = (&values[..size], &values[2048..2048 + size]);
        let (mut re, mut im) = (w_re.to_vec(), w_im.to_vec());
        fft.inverse(&mut re, &mut im);
        fft.forward(&mut re, &mut im);
        prop_assert!(close(&re, &im, w_re, w_im, 1e-9));
    }
}
