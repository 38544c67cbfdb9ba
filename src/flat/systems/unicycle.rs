//! The paper's mobile robot (29) with a dynamic extension on v.

crate::flat_system! {
    /// Unicycle ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω, with v an integrator state
    /// (v̇ = a) so that γ = (2, 2). The cloud evaluates (30):
    /// a = cos θ v₁ + sin θ v₂, ω = (cos θ v₂ − sin θ v₁)/v.
    pub struct Unicycle;
    name: "unicycle",
    summary: "mobile robot of the paper, eq. (29)-(30), dynamic extension on v",
    states: [x, y, theta, v],
    extension: [v],
    inputs: [a, omega],
    flat_outputs: [z1: 2, z2: 2],
    flat_inputs: [v1, v2],
    dynamics: [v * theta.cos(), v * theta.sin(), omega, a],
    flat_map: [x, y],
    state_map: [z1[0], z2[0], z2[1].atan2(z1[1]), (z1[1] * z1[1] + z2[1] * z2[1]).sqrt()],
    input_map: {
        let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
        [
            (z1[1] * z1[2] + z2[1] * z2[2]) / speed2.sqrt(),
            (z1[1] * z2[2] - z2[1] * z1[2]) / speed2,
        ]
    },
    features: [
        cos_theta = theta.cos(),
        sin_theta = theta.sin(),
        cos_theta_v = theta.cos() / v,
        sin_theta_v = theta.sin() / v,
    ],
    cloud_input: [
        a = cos_theta * v1 + sin_theta * v2,
        omega = cos_theta_v * v2 - sin_theta_v * v1,
    ],
    // The paper's start (Section IV).
    initial_state: [0.5, 3.5, std::f64::consts::FRAC_PI_6, 1.0],
    // Generous actuator limits: the paper's run peaks at |a| ≈ 12.2 and
    // |ω| = 12.5 in its first samples.
    input_limits: [(-20.0, 20.0), (-20.0, 20.0)],
    // Without a command: coast at the current speed on the current turn (a
    // held deceleration would drive v through 0, where (30) is singular).
    safe_input: [0.0, omega],
    singular: [
        z1[1] * z1[1] + z2[1] * z2[1] < 1e-12 => "speed v = 0: heading θ and ω = (cos θ v₂ − sin θ v₁)/v are undefined",
    ],
}
