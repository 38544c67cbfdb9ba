//! Propagation rules of [`Bound`] (Lemma 1 in decoded units; see
//! `docs/noise.md`). Every rule takes the live operands, checks they share a
//! model, and returns the result's tracked quantities or the fault the real
//! computation would hit.

use std::sync::Arc;

use super::{Bound, Live};
use crate::scalar::{Fault, Scalar};

/// The live operands, or the first fault among them, or a fault if they were
/// tracked under different models.
fn live<'a>(op: &'static str, values: &[&'a Bound]) -> Result<Vec<&'a Live>, Fault> {
    let lives = values
        .iter()
        .map(|v| v.live(op))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(first) = lives.first()
        && lives
            .iter()
            .any(|l| !Arc::ptr_eq(&l.model, &first.model) && l.model != first.model)
    {
        return Err(Fault::new(
            op,
            "operands are tracked under different noise models",
        ));
    }
    Ok(lives)
}

/// Terms (ν, ε, scale) to be summed at one scale: the common (largest)
/// scale and the error charged for adding the others as if they had it
/// (their decoded value shrinks by s/s_max). Beyond the model's tolerance
/// the sum is a fault ("scale mismatch").
fn common_scale(
    op: &'static str,
    tolerance: f64,
    terms: &[(f64, f64, f64)],
) -> Result<(f64, f64), Fault> {
    let s_max = terms.iter().fold(0.0f64, |m, t| m.max(t.2));
    let mut charge = 0.0;
    for &(nu, eps, s) in terms {
        let mismatch = 1.0 - s / s_max;
        if mismatch > tolerance {
            return Err(Fault::new(
                op,
                format!("scale mismatch: {s:e} vs {s_max:e} (relative {mismatch:e})"),
            ));
        }
        charge += (nu + eps) * mismatch;
    }
    Ok((s_max, charge))
}

/// Brings `hi` to `level` at ≈ `scale` as the engine's alignment does: a
/// level drop if the scales already agree, else a multiplication by the
/// integer K = round(scale·q/s) one level above and a rescale, which records
/// the scale s·K/q and adds the rescale rounding noise.
fn bring_to(op: &'static str, hi: &Live, level: usize, scale: f64) -> Result<Live, Fault> {
    let model = &hi.model;
    if (hi.scale - scale).abs() <= model.scale_tolerance() * hi.scale.max(scale) {
        return Ok(Live {
            level,
            ..hi.clone()
        });
    }
    let Some((q, _)) = model.rescale_step(level + 1) else {
        return Err(Fault::new(
            op,
            "scales differ and no level is left to align them",
        ));
    };
    let k = (scale * q / hi.scale).round();
    let converted = hi.scale * k / q;
    Ok(Live {
        error: hi.error + model.rescale_noise_of_degree(hi.degree) / converted,
        level,
        scale: converted,
        ..hi.clone()
    })
}

/// Whether the engine aligns scales a and b by an integer lift (ratio ≥ 2^31).
fn liftable(a: f64, b: f64) -> bool {
    a.max(b) >= 2147483648.0 * a.min(b)
}

/// The operands of a linear operation brought to one level and (within the
/// tolerance) one scale, mirroring `ckks::Evaluator::align`: scales a
/// factor ≥ 2^31 apart meet by an exact integer lift of the smaller (no
/// error in decoded units); otherwise the higher operand is converted down,
/// and at equal levels with different scales `a` is converted one level
/// down and `b` dropped.
fn align(op: &'static str, a: &Live, b: &Live) -> Result<(Live, Live), Fault> {
    let tolerance = a.model.scale_tolerance();
    let same = (a.scale - b.scale).abs() <= tolerance * a.scale.max(b.scale);
    Ok(if a.level == b.level && same {
        (a.clone(), b.clone())
    } else if liftable(a.scale, b.scale) {
        // A product above the value's level first comes down to it, at the
        // square of the value's scale; then the value is lifted.
        let a_big = a.scale > b.scale;
        let (big, small) = if a_big { (a, b) } else { (b, a) };
        let big = if big.level > small.level {
            bring_to(op, big, small.level, small.scale * small.scale.round())?
        } else {
            big.clone()
        };
        let small = Live {
            level: big.level,
            scale: small.scale * (big.scale / small.scale).round(),
            ..small.clone()
        };
        if a_big { (big, small) } else { (small, big) }
    } else if a.scale.max(b.scale) >= 2.0 * a.scale.min(b.scale) {
        // A product against a value, too close to lift: the engine rescales
        // the product first.
        if a.scale > b.scale {
            align(op, &rescaled(op, a, 0.0)?, b)?
        } else {
            align(op, a, &rescaled(op, b, 0.0)?)?
        }
    } else if a.level == b.level {
        let Some(l) = a.level.checked_sub(1) else {
            return Err(Fault::new(
                op,
                "scales differ at level 0 and cannot be aligned",
            ));
        };
        let y = Live {
            level: l,
            ..b.clone()
        };
        (bring_to(op, a, l, b.scale)?, y)
    } else if a.level > b.level {
        (bring_to(op, a, b.level, b.scale)?, b.clone())
    } else {
        (a.clone(), bring_to(op, b, a.level, a.scale)?)
    })
}

/// x ± y: errors and magnitudes add after alignment; level min, depth max.
fn sum_live(op: &'static str, x: &Live, y: &Live, sign: f64) -> Result<Live, Fault> {
    let (x, y) = align(op, x, y)?;
    let (x, y) = (&x, &y);
    let (scale, charge) = common_scale(
        op,
        x.model.scale_tolerance(),
        &[
            (x.magnitude, x.error, x.scale),
            (y.magnitude, y.error, y.scale),
        ],
    )?;
    Live {
        nominal: x.nominal.zip(&y.nominal, |a, b| a + sign * b),
        magnitude: x.magnitude + y.magnitude,
        error: x.error + y.error + charge,
        level: x.level.min(y.level),
        depth: x.depth.max(y.depth),
        scale,
        degree: x.degree.max(y.degree),
        model: Arc::clone(&x.model),
    }
    .checked(op)
}

/// a ± b for tracked values.
fn sum(op: &'static str, a: &Bound, b: &Bound, sign: f64) -> Result<Live, Fault> {
    let operands = live(op, &[a, b])?;
    // `live` returns one entry per operand: exactly two here.
    sum_live(op, operands[0], operands[1], sign)
}

/// The sum of terms, added left to right as the engine adds them.
fn sum_all(op: &'static str, terms: Vec<Live>) -> Result<Live, Fault> {
    let mut terms = terms.into_iter();
    let first = terms
        .next()
        .ok_or_else(|| Fault::new(op, "an empty sum has no value"))?;
    terms.try_fold(first, |acc, t| sum_live(op, &acc, &t, 1.0))
}

/// `x` as a factor of a product, as `ckks::Evaluator::settle` makes it: a
/// degree-2 tensor is relinearized (the key-switch noise at its scale), a
/// value at a product's scale rescaled (rounding at the new scale), one
/// level down.
fn factor(op: &'static str, x: &Live) -> Result<Live, Fault> {
    let model = &x.model;
    if x.degree > 2 {
        // The engine has no key for s³: a degree-3 output is decrypted only.
        return Err(Fault::new(
            op,
            format!(
                "relinearize: unsupported ciphertext degree {} (a product returned \
                 with mul_output cannot be multiplied again)",
                x.degree
            ),
        ));
    }
    if x.degree == 2 && !model.is_product_scale(x.scale) && model.relin_needs_product_scale() {
        return Err(Fault::new(
            op,
            format!(
                "relinearize: the tensor is at scale 2^{:.1}, below a product's scale: \
                 relinearize (or settle) before rescaling",
                x.scale.log2()
            ),
        ));
    }
    let relin = if x.degree == 2 {
        model.relinearize_noise(x.level) / x.scale
    } else {
        0.0
    };
    if !model.is_product_scale(x.scale) {
        return Live {
            error: x.error + relin,
            degree: 1,
            ..x.clone()
        }
        .checked(op);
    }
    rescaled(op, x, relin)
}

/// `x` rescaled by q_ℓ, its degree reset to 1 after `extra` error (a fused
/// relinearization) — or, for a degree-2 `x` with no `extra`, kept.
fn rescaled(op: &'static str, x: &Live, extra: f64) -> Result<Live, Fault> {
    let model = &x.model;
    let Some((q, level)) = model.rescale_step(x.level) else {
        return Err(Fault::new(
            op,
            format!("no level left to rescale (level {})", x.level),
        ));
    };
    let scale = x.scale / q;
    let fused = extra > 0.0 || x.degree == 1;
    let rounding = if fused {
        model.rescale_noise()
    } else {
        model.rescale_noise_of_degree(x.degree)
    };
    Live {
        error: x.error + extra + rounding / scale,
        level,
        scale,
        degree: if fused { 1 } else { x.degree },
        ..x.clone()
    }
    .checked(op)
}

/// Settles a product at once under an eager model (fixed point rescales
/// every product); CKKS keeps it pending.
fn settle(op: &'static str, x: Live) -> Result<Live, Fault> {
    if x.model.lazy_rescale() {
        Ok(x)
    } else {
        factor(op, &x)
    }
}

/// Σ aᵢ·bᵢ, left pending: each factor settled (`factor`), dropped to the
/// lowest level, ε = ν_a ε_b + ν_b ε_a + ε_a ε_b per product (Lemma 1) at
/// scale s_a·s_b, the products summed as additions are.
pub(super) fn dot(op: &'static str, a: &[&Bound], b: &[&Bound]) -> Result<Live, Fault> {
    crate::scalar::check_lengths(op, a.len(), b.len())?;
    let all = live(op, &[a, b].concat())?
        .into_iter()
        .map(|l| factor(op, l))
        .collect::<Result<Vec<Live>, Fault>>()?;
    let level = all.iter().map(|l| l.level).min().unwrap_or(0);
    // Operands above the lowest level are converted to it, at the scale of
    // an operand already there (the engine's `tensor`/`dot_tensor`).
    let target = all
        .iter()
        .find(|l| l.level == level)
        .map_or(all[0].scale, |l| l.scale);
    let all = all
        .iter()
        .map(|l| {
            if l.level == level {
                Ok(l.clone())
            } else {
                bring_to(op, l, level, target)
            }
        })
        .collect::<Result<Vec<Live>, Fault>>()?;
    let (xs, ys) = all.split_at(a.len());
    let products = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| product(op, x, y))
        .collect::<Result<Vec<Live>, Fault>>()?;
    settle(op, sum_all(op, products)?)
}

/// `a` relinearized at its scale: a degree-2 tensor gets the key switch's
/// error and degree 1; level and scale unchanged (no rescale).
pub(super) fn relinearized(op: &'static str, a: &Bound) -> Result<Live, Fault> {
    let x = live(op, &[a])?[0];
    match x.degree {
        1 => Ok(x.clone()),
        2 => Live {
            error: x.error + x.model.relinearize_noise(x.level) / x.scale,
            degree: 1,
            ..x.clone()
        }
        .checked(op),
        d => Err(Fault::new(
            op,
            format!("relinearize: unsupported ciphertext degree {d}"),
        )),
    }
}

/// a·b with neither factor settled, when the engine's `Cipher::mul_output`
/// forms it that way — a lazy (CKKS) model, both at one level, degree
/// ≤ 3, scale below Q_ℓ — with the error of Lemma 1; `None` otherwise (the
/// caller multiplies as usual).
pub(super) fn output_product(
    op: &'static str,
    a: &Bound,
    b: &Bound,
) -> Option<Result<Live, Fault>> {
    let (x, y) = match live(op, &[a, b]) {
        Ok(l) => (l[0], l[1]),
        Err(f) => return Some(Err(f)),
    };
    let scale = x.scale * y.scale;
    let formed = x.model.lazy_rescale()
        && x.level == y.level
        && x.degree + y.degree <= 3
        && scale.log2() < x.model.capacity_log2(x.level) + 1.0;
    formed.then(|| product(op, x, y))
}

/// The tensor of x and y (one level): ε = ν_x ε_y + ν_y ε_x + ε_x ε_y
/// (Lemma 1), scale s_x s_y, degree d_x + d_y, pending.
fn product(op: &'static str, x: &Live, y: &Live) -> Result<Live, Fault> {
    Live {
        nominal: x.nominal.zip(&y.nominal, |a, b| a * b),
        magnitude: x.magnitude * y.magnitude,
        error: x.magnitude * y.error + y.magnitude * x.error + x.error * y.error,
        level: x.level,
        depth: x.depth.max(y.depth) + 1,
        scale: x.scale * y.scale,
        degree: x.degree + y.degree,
        model: Arc::clone(&x.model),
    }
    .checked(op)
}

/// Σ cᵢ·bᵢ with plain constants. All small integers: exact, ε = Σ|cᵢ|εᵢ,
/// nothing settled. Otherwise each factor is settled and cᵢ encoded at its
/// scale s (rounding e_c), the term at s² and pending:
/// ε = |cᵢ|εᵢ + (νᵢ+εᵢ)e_cᵢ; the terms are summed as additions are.
pub(super) fn dot_const(op: &'static str, c: &[f64], b: &[&Bound]) -> Result<Live, Fault> {
    crate::scalar::check_lengths(op, c.len(), b.len())?;
    if let Some(bad) = c.iter().find(|k| !k.is_finite()) {
        return Err(Fault::new(op, format!("constant {bad} is not finite")));
    }
    let ys = live(op, b)?;
    let model = Arc::clone(&ys[0].model);
    let exact = c.iter().all(|&k| model.is_exact_integer(k));
    let terms = c
        .iter()
        .zip(&ys)
        .map(|(&k, y)| {
            let term = |y: &Live, e_c: f64, scale: f64, depth: usize| Live {
                nominal: y.nominal.map(|a| a * k),
                magnitude: k.abs() * y.magnitude,
                error: k.abs() * y.error + (y.magnitude + y.error) * e_c,
                scale,
                depth,
                ..y.clone()
            };
            if exact {
                Ok(term(y, 0.0, y.scale, y.depth))
            } else {
                let y = factor(op, y)?;
                let e_c = model.encode_error(k, y.scale);
                term(&y, e_c, y.scale * y.scale, y.depth + 1).checked(op)
            }
        })
        .collect::<Result<Vec<Live>, Fault>>()?;
    let total = sum_all(op, terms)?;
    if exact { Ok(total) } else { settle(op, total) }
}

impl Bound {
    fn add_value(self, rhs: &Bound) -> Bound {
        Bound::from_live(sum("add", &self, rhs, 1.0))
    }

    fn sub_value(self, rhs: &Bound) -> Bound {
        Bound::from_live(sum("sub", &self, rhs, -1.0))
    }

    fn mul_value(self, rhs: &Bound) -> Bound {
        Bound::from_live(dot("mul", &[&self], &[rhs]))
    }

    fn neg_value(self) -> Bound {
        Bound::from_live(self.live("neg").map(|l| Live {
            nominal: l.nominal.map(|a| -a),
            ..l.clone()
        }))
    }

    /// x ± c: the constant is encoded at the value's scale, ε += e_c.
    fn offset(&self, op: &'static str, c: f64, sign: f64) -> Bound {
        if !c.is_finite() {
            return Bound::from_fault(Fault::new(op, format!("constant {c} is not finite")));
        }
        Bound::from_live(self.live(op).and_then(|l| {
            let e_c = l.model.encode_error(sign * c, l.scale);
            Live {
                nominal: l.nominal.map(|a| if sign > 0.0 { a + c } else { a - c }),
                magnitude: l.magnitude + c.abs(),
                error: l.error + e_c,
                ..l.clone()
            }
            .checked(op)
        }))
    }

    fn add_const(self, c: f64) -> Bound {
        self.offset("add_const", c, 1.0)
    }

    fn sub_const(self, c: f64) -> Bound {
        self.offset("sub_const", c, -1.0)
    }

    fn mul_const(self, c: f64) -> Bound {
        Bound::from_live(dot_const("mul_const", &[c], &[&self]))
    }
}

crate::scalar_ops!(Bound);
