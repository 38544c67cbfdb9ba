//! A system that is not built in, through the whole pipeline: a unicycle
//! driven by force and torque, its force extended by an integrator so that
//! both flat outputs have order 3. `closed_loop::simulate` plans, runs
//! (clear, quantized, encrypted), certifies and writes `out/custom_system/`.
//! Run: `cargo run --release --example custom_system` (a few seconds).

use flatcrypt::closed_loop::{LoopConfig, SimulateOptions, simulate};

flatcrypt::flat_system! {
    /// ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω, v̇ = F, ω̇ = τ, Ḟ = j; along (x''', y''')
    /// j = cos θ v₁ + sin θ v₂ + v ω² and τ = (cos θ v₂ − sin θ v₁ − 2 F ω)/v.
    pub struct TorqueUnicycle;
    name: "torque-unicycle",
    states: [x, y, theta, v, omega, f],
    // Held by the plant (odometry, IMU, its own integrator): the features
    // must not use estimated derivatives that start at 0 (θ̂ = atan2(0, 0)
    // is noise when encrypted). v first: Ψ divides by it.
    extension: [v, theta, omega, f],
    inputs: [j, tau],
    flat_outputs: [z1: 3, z2: 3],
    flat_inputs: [v1, v2],
    dynamics: [v * theta.cos(), v * theta.sin(), omega, f, tau, j],
    flat_map: [x, y],
    state_map: {
        let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
        let speed = speed2.sqrt();
        [z1[0], z2[0], z2[1].atan2(z1[1]), speed,
         (z1[1] * z2[2] - z2[1] * z1[2]) / speed2, (z1[1] * z1[2] + z2[1] * z2[2]) / speed]
    },
    input_map: {
        let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
        let speed = speed2.sqrt();
        let (c, s) = (z1[1] / speed, z2[1] / speed);
        let omega = (z1[1] * z2[2] - z2[1] * z1[2]) / speed2;
        let force = (z1[1] * z1[2] + z2[1] * z2[2]) / speed;
        [c * z1[3] + s * z2[3] + speed * omega * omega,
         (c * z2[3] - s * z1[3] - force * omega * 2.0) / speed]
    },
    features: [
        cos_theta = theta.cos(), sin_theta = theta.sin(), v_omega2 = v * omega * omega,
        cos_theta_v = theta.cos() / v, sin_theta_v = theta.sin() / v,
        two_f_omega_v = f * omega * 2.0 / v,
    ],
    cloud_input: [
        j = cos_theta * v1 + sin_theta * v2 + v_omega2,
        tau = cos_theta_v * v2 - sin_theta_v * v1 - two_f_omega_v,
    ],
    singular: [z1[1] * z1[1] + z2[1] * z2[1] < 1e-12 => "speed v = 0: heading, τ undefined"],
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The paper's circle for 5 s, starting on it at speed 1 but 0.5 m off.
    let x0 = vec![1.5, 0.0, std::f64::consts::FRAC_PI_2, 1.0, 1.0, 0.0];
    let mut opts = SimulateOptions::new("out/custom_system");
    opts.plan.config = LoopConfig {
        horizon: 5.0,
        initial_state: Some(x0),
        ..LoopConfig::default()
    };
    opts.seed = Some([5; 32]); // reproducible keys: INSECURE, for examples and tests only
    let sim = simulate(&TorqueUnicycle::default(), &opts)?;
    for (mode, e) in &sim.report.final_tracking_error {
        println!("tracking error at 5 s ({mode}): {e:.2e}");
    }
    // The measured encrypted − clear deviation against the certified radius.
    let check = sim
        .report
        .deviation_check
        .as_ref()
        .ok_or("no encrypted run")?;
    println!(
        "max ‖x_enc − x_clear‖ {:.2e} ≤ radius {:.2e}",
        check.measured, check.predicted
    );
    match check.bound_violated {
        Some(t) => Err(format!("left the certified radius at t = {t} s").into()),
        None => Ok(()),
    }
}
