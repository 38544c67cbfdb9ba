//! Propagation rules of [`Bound`] (Lemma 1 in decoded units; see
//! `docs/noise.md`). Every rule takes the live operands, checks they share a
//! model, and returns the result's tracked quantities or the fault the real
//! computation would hit.

use std::sync::Arc;

use super::{Bound, Live};
use crate::scalar::Fault;
use crate::scalar::fixed::forward_scalar_ops;

/// The live operands, or the first fault among them, or a fault if they were
/// tracked under different models.
fn live<'a>(op: &'static str, values: &[&'a Bound]) -> Result<Vec<&'a Live>, Fault> {
    let lives = values
        .iter()
        .map(|v| v.0.as_ref().map_err(Clone::clone))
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
        error: hi.error + model.rescale_noise() / converted,
        level,
        depth: hi.depth.max(model.top_level().saturating_sub(level)),
        scale: converted,
        ..hi.clone()
    })
}

/// The operands of a linear operation brought to one level and (within the
/// tolerance) one scale, mirroring `ckks::Evaluator::align`: the higher
/// operand is converted down; at equal levels with different scales `a` is
/// converted one level down and `b` dropped.
fn align(op: &'static str, a: &Live, b: &Live) -> Result<(Live, Live), Fault> {
    let tolerance = a.model.scale_tolerance();
    let same = (a.scale - b.scale).abs() <= tolerance * a.scale.max(b.scale);
    Ok(if a.level == b.level && same {
        (a.clone(), b.clone())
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

/// a ± b: errors and magnitudes add after alignment; level min, depth max.
fn sum(op: &'static str, a: &Bound, b: &Bound, sign: f64) -> Result<Live, Fault> {
    let operands = live(op, &[a, b])?;
    // `live` returns one entry per operand: exactly two here.
    let (x, y) = align(op, operands[0], operands[1])?;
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
        model: Arc::clone(&x.model),
    }
    .checked(op)
}

/// Σ aᵢ·bᵢ with one relinearization and one rescale (a single product is
/// `mul`): ε = Σ(ν_a ε_b + ν_b ε_a + ε_a ε_b) + relin(ℓ)/(s_a s_b) + B_scale/s_out,
/// at ℓ = the lowest operand level, which must have a prime to rescale by.
pub(super) fn dot(op: &'static str, a: &[&Bound], b: &[&Bound]) -> Result<Live, Fault> {
    crate::scalar::check_lengths(op, a.len(), b.len())?;
    let all = live(op, &[a, b].concat())?;
    let level = all.iter().map(|l| l.level).min().unwrap_or(0);
    // Operands above the lowest level are converted to it, at the scale of
    // an operand already there (the engine's `tensor`/`dot`).
    let target = all
        .iter()
        .find(|l| l.level == level)
        .map_or(all[0].scale, |l| l.scale);
    let all = all
        .iter()
        .map(|l| {
            if l.level == level {
                Ok((*l).clone())
            } else {
                bring_to(op, l, level, target)
            }
        })
        .collect::<Result<Vec<Live>, Fault>>()?;
    let (xs, ys) = all.split_at(a.len());
    let model = Arc::clone(&xs[0].model);
    let Some((q, level_out)) = model.rescale_step(level) else {
        return Err(Fault::new(
            op,
            format!("no level left to rescale (level {level})"),
        ));
    };
    let terms: Vec<_> = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| {
            let nu = x.magnitude * y.magnitude;
            let eps = x.magnitude * y.error + y.magnitude * x.error + x.error * y.error;
            (nu, eps, x.scale * y.scale)
        })
        .collect();
    let (product_scale, charge) = common_scale(op, model.scale_tolerance(), &terms)?;
    let scale = product_scale / q;
    let product = |x: &Live, y: &Live| x.nominal.zip(&y.nominal, |a, b| a * b);
    let nominal = xs[1..]
        .iter()
        .zip(&ys[1..])
        .fold(product(&xs[0], &ys[0]), |acc, (x, y)| {
            acc.zip(&product(x, y), |a, b| a + b)
        });
    Live {
        nominal,
        magnitude: terms.iter().map(|t| t.0).sum(),
        error: terms.iter().map(|t| t.1).sum::<f64>()
            + charge
            + model.relinearize_noise(level) / product_scale
            + model.rescale_noise() / scale,
        level: level_out,
        depth: xs.iter().chain(ys).map(|l| l.depth).max().unwrap_or(0) + 1,
        scale,
        model,
    }
    .checked(op)
}

/// Σ cᵢ·bᵢ with plain constants. All small integers: exact, ε = Σ|cᵢ|εᵢ, no
/// level. Otherwise each cᵢ is encoded at the operands' scale s (rounding
/// e_c ≤ 1/(2s)), multiplied, summed and rescaled once: the scale becomes
/// s²/q_ℓ and ε = Σ(|cᵢ|εᵢ + (νᵢ+εᵢ)e_cᵢ) + B_scale/(s²/q_ℓ).
pub(super) fn dot_const(op: &'static str, c: &[f64], b: &[&Bound]) -> Result<Live, Fault> {
    crate::scalar::check_lengths(op, c.len(), b.len())?;
    if let Some(bad) = c.iter().find(|k| !k.is_finite()) {
        return Err(Fault::new(op, format!("constant {bad} is not finite")));
    }
    let ys = live(op, b)?;
    let model = Arc::clone(&ys[0].model);
    // Operands at different levels or scales: the engine multiplies each
    // and adds with alignment; mirror that.
    let tolerance = model.scale_tolerance();
    let uniform = ys.iter().all(|y| {
        y.level == ys[0].level
            && (y.scale - ys[0].scale).abs() <= tolerance * y.scale.max(ys[0].scale)
    });
    if !uniform && c.len() > 1 {
        let mut acc = Bound(dot_const(op, &c[..1], &b[..1]));
        for (k, y) in c[1..].iter().zip(&b[1..]) {
            acc = Bound(sum(op, &acc, &Bound(dot_const(op, &[*k], &[*y])), 1.0));
        }
        return acc.0;
    }
    let level = ys.iter().map(|l| l.level).min().unwrap_or(0);
    let depth = ys.iter().map(|l| l.depth).max().unwrap_or(0);
    let exact = c.iter().all(|&k| model.is_exact_integer(k));
    let step = if exact {
        None
    } else {
        let Some(step) = model.rescale_step(level) else {
            return Err(Fault::new(
                op,
                format!("no level left to rescale (level {level})"),
            ));
        };
        Some(step)
    };
    let terms: Vec<_> = c
        .iter()
        .zip(&ys)
        .map(|(&k, y)| {
            let e_c = step.map_or(0.0, |_| model.encode_error(k, y.scale));
            let nu = k.abs() * y.magnitude;
            (
                nu,
                k.abs() * y.error + (y.magnitude + y.error) * e_c,
                y.scale,
            )
        })
        .collect();
    let (scale, charge) = common_scale(op, model.scale_tolerance(), &terms)?;
    let nominal = ys[1..]
        .iter()
        .zip(&c[1..])
        .fold(ys[0].nominal.map(|a| a * c[0]), |acc, (y, &k)| {
            acc.zip(&y.nominal, |a, b| a + b * k)
        });
    // Each constant is encoded at the operands' scale s, so the rescaled
    // result is at s²/q_ℓ, like a product of two values at s.
    let scale = step.map_or(scale, |(q, _)| scale * scale / q);
    let rescale_error = if exact {
        0.0
    } else {
        model.rescale_noise() / scale
    };
    Live {
        nominal,
        magnitude: terms.iter().map(|t| t.0).sum(),
        error: terms.iter().map(|t| t.1).sum::<f64>() + charge + rescale_error,
        level: step.map_or(level, |(_, l)| l),
        depth: depth + usize::from(!exact),
        scale,
        model,
    }
    .checked(op)
}

impl Bound {
    fn add_ref(&self, rhs: &Bound) -> Bound {
        Bound(sum("add", self, rhs, 1.0))
    }

    fn sub_ref(&self, rhs: &Bound) -> Bound {
        Bound(sum("sub", self, rhs, -1.0))
    }

    fn mul_ref(&self, rhs: &Bound) -> Bound {
        Bound(dot("mul", &[self], &[rhs]))
    }

    fn neg_ref(&self) -> Bound {
        Bound(self.0.clone().map(|l| Live {
            nominal: l.nominal.map(|a| -a),
            ..l
        }))
    }

    /// x ± c: the constant is encoded at the value's scale, ε += e_c.
    fn offset(&self, op: &'static str, c: f64, sign: f64) -> Bound {
        if !c.is_finite() {
            return Bound(Err(Fault::new(op, format!("constant {c} is not finite"))));
        }
        Bound(self.0.clone().and_then(|l| {
            let e_c = l.model.encode_error(sign * c, l.scale);
            Live {
                nominal: l.nominal.map(|a| if sign > 0.0 { a + c } else { a - c }),
                magnitude: l.magnitude + c.abs(),
                error: l.error + e_c,
                ..l
            }
            .checked(op)
        }))
    }

    fn add_const(&self, c: f64) -> Bound {
        self.offset("add_const", c, 1.0)
    }

    fn sub_const(&self, c: f64) -> Bound {
        self.offset("sub_const", c, -1.0)
    }

    fn mul_const(&self, c: f64) -> Bound {
        Bound(dot_const("mul_const", &[c], &[self]))
    }
}

forward_scalar_ops!(Bound);
