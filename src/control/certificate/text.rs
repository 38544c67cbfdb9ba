//! Plain-text rendering of a [`Certificate`] and the list of assumptions
//! it rests on (shown by `flatcrypt certify` and stored in the JSON).

use std::fmt::Write;

use super::{Certificate, CertificateInput, Disturbance, SampledNoise};

/// The assumptions behind the numbers, tailored to what was given.
pub(super) fn assumptions(input: &CertificateInput) -> Vec<String> {
    let mut a = vec![
        "error coordinates e = (z - z_ref, z - z_hat): A_e = [[A-BK, BK], [0, A-LC]] as in the paper".to_string(),
        "the disturbance bound holds for all time (signals stay bounded, no Psi singularity is met)".to_string(),
        "continuous radius uses Khalil's Lemma 9.2 constant 2(lP+)^1.5 delta/(lambda sqrt(lP-)); the paper's (28) omits the factor 2".to_string(),
        "bounds are on the Brunovsky error; for the nonlinear state multiply by a Lipschitz constant of the flatness map on the region visited".to_string(),
    ];
    match &input.disturbance {
        Disturbance::Direct { .. } => a.push("delta given directly as a bound on ||g_e(t)||_2".to_string()),
        Disturbance::Paper(_) => a.push(
            "delta from the paper's (22)-(25) read literally, combined as sqrt(delta1^2 + delta2^2)".to_string(),
        ),
    }
    if let Some(s) = &input.sampled {
        a.push("sampled model: v held over each sample and the chains evolve exactly (ZOH), the plant realizing v exactly (radius_sampled)".to_string());
        match &s.mismatch {
            Some(m) => a.push(format!(
                "the loop that runs (radius_loop): the plant step's departure from the model (input map applied with estimated states, ZOH on u, nonlinear plant), linearized along the reference over {} samples and folded in by small gain; first order in the deviation, for samples within that horizon",
                m.state.len()
            )),
            None => a.push("no loop mismatch given: an input map applied with estimated states (the unicycle's (30) with the estimated heading) feeds the estimation error back through the input; that term is NOT bounded, so the radius covers the flat-input model only".to_string()),
        }
        a.push("sampled cloud: one explicit RK step per sample on the observer with y(t_k) and v_k held; v_k computed from z_hat_k".to_string());
        if s.a_d.is_some() {
            a.push("A_d supplied by the caller (probed from the cloud code); noise gains still from the built model".to_string());
        }
        if let SampledNoise::Channels { .. } = s.noise {
            a.push(
                "per-sample l2 bounds on the errors of v, of the stored z_hat and of y".to_string(),
            );
        }
        if s.reference.is_none() {
            a.push("no reference bound given: the integrator's model mismatch driven by z_ref, v_ref is NOT included (sampled radius covers encrypted minus clear loop only)".to_string());
        }
    }
    a
}

/// Multi-line summary: the numbers first, then the matrices, then the assumptions.
pub(super) fn render(c: &Certificate) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail; the results are ignored deliberately.
    let _ = writeln!(
        s,
        "Practical-stability certificate (Theorem 2), chains {:?}",
        c.orders
    );
    let _ = writeln!(s, "  eigenvalues of A_e:");
    for (re, im) in &c.eigenvalues {
        let _ = writeln!(s, "    {re:+.6} {im:+.6}i");
    }
    let _ = writeln!(
        s,
        "  P (A_e^T P + P A_e = -I): lambda_min = {:.6e}, lambda_max = {:.6e}, residual = {:.1e}",
        c.lambda_min, c.lambda_max, c.lyapunov_residual
    );
    if let Some(b) = &c.delta_breakdown {
        let _ = writeln!(
            s,
            "  (22)-(25): n={} m={} p={} alpha1={:.4} beta1={:.4} alpha2={:.4} beta2={:.4} delta1={:.3e} delta2={:.3e}",
            b.n, b.m, b.p, b.alpha1, b.beta1, b.alpha2, b.beta2, b.delta1, b.delta2
        );
    }
    let k = &c.continuous;
    let _ = writeln!(s, "  delta = {:.6e}", c.delta);
    let _ = writeln!(s, "  continuous, lambda = {}:", k.lambda);
    let _ = writeln!(s, "    radius (Khalil)            {:.6e}", k.radius);
    let _ = writeln!(
        s,
        "    radius (paper (28) literal) {:.6e}",
        k.radius_paper_literal
    );
    let _ = writeln!(s, "    radius infimum (lambda->1) {:.6e}", k.radius_infimum);
    let _ = writeln!(
        s,
        "    radius (convolution)       {:.6e}",
        c.radius_continuous_convolution
    );
    let _ = writeln!(
        s,
        "    envelope {:.4} exp(-{:.6} t) ||e(0)||, inside after t = {:.4} s",
        k.overshoot, k.rate, k.time_to_enter
    );
    if let Some(d) = &c.sampled {
        let _ = writeln!(
            s,
            "  sampled, T = {} s, {:?}{}:",
            d.period,
            d.integrator,
            if d.a_d_given { " (A_d given)" } else { "" }
        );
        let _ = writeln!(s, "    spectral radius of A_d     {:.9}", d.spectral_radius);
        let _ = writeln!(
            s,
            "    P_d: lambda_min = {:.6e}, lambda_max = {:.6e}, residual = {:.1e}",
            d.p_lambda_min, d.p_lambda_max, d.dlyap_residual
        );
        let _ = writeln!(
            s,
            "    per-sample bound: noise {:.6e} + reference {:.6e}",
            d.delta_noise, d.delta_reference
        );
        let _ = writeln!(
            s,
            "    radius (Lyapunov)          {:.6e}",
            d.lyapunov.radius
        );
        let _ = writeln!(
            s,
            "    radius (series, noise)     {:.6e}",
            d.radius_noise.radius
        );
        let _ = writeln!(
            s,
            "    radius (series, reference) {:.6e}",
            d.radius_reference
        );
        let _ = writeln!(
            s,
            "    radius (series, total)     {:.6e}  (flat-input model)",
            d.radius
        );
        if let Some(m) = &d.loop_mismatch {
            let _ = writeln!(
                s,
                "    loop that runs ({} samples): max|D_k| = {:.4e}, loop gain {:.4}, noise into mismatch {:.4e}, mismatch into e {:.4}",
                m.samples, m.mismatch_norm, m.loop_gain, m.noise_to_mismatch, m.mismatch_to_error
            );
            let _ = writeln!(
                s,
                "    radius (loop that runs)    {:.6e} = {:.6e} + {:.6e} (input noise) + {:.6e} (fed-back mismatch)",
                m.radius, m.radius_model, m.radius_input_noise, m.radius_feedback
            );
        }
        match (d.samples_to_enter, d.time_to_enter) {
            (Some(n), Some(t)) => {
                let _ = writeln!(
                    s,
                    "    within (1+{}) x radius after {n} samples ({t:.4} s)",
                    d.margin
                );
            }
            _ => {
                let _ = writeln!(
                    s,
                    "    radius is zero: the ball is approached, never entered"
                );
            }
        }
    }
    if let (Some(l), Some(r), Some(rs)) = (
        c.flatness_lipschitz,
        c.radius_state,
        c.radius_loop.or(c.radius_sampled),
    ) {
        let _ = writeln!(
            s,
            "  state radius r = max|dPhi| x radius = {l:.4} x {rs:.6e} = {r:.6e}"
        );
    }
    let _ = writeln!(s, "  assumptions:");
    for a in &c.assumptions {
        let _ = writeln!(s, "    - {a}");
    }
    s
}
