//! Kinematic car (rear-axle reference point) with a v integrator.

crate::flat_system! {
    /// ẋ = v cos θ, ẏ = v sin θ, θ̇ = v tan δ / L, v̇ = a. Φ is the unicycle's;
    /// the cloud computes a and the curvature κ = ω/v = tan δ / L (polynomial
    /// in v with features cos θ/v², sin θ/v²), the plant applies δ = atan(L κ).
    pub struct KinematicCar {
        /// Wheelbase L (m).
        wheelbase: f64 = 0.5,
    }
    name: "kinematic-car",
    summary: "kinematic car, rear axle (x, y), wheelbase L, v integrator, steering δ = atan(L ω / v)",
    states: [x, y, theta, v],
    extension: [v],
    inputs: [a, delta],
    flat_outputs: [z1: 2, z2: 2],
    flat_inputs: [v1, v2],
    dynamics: [v * theta.cos(), v * theta.sin(), v * delta.tan() / wheelbase, a],
    flat_map: [x, y],
    state_map: [z1[0], z2[0], z2[1].atan2(z1[1]), (z1[1] * z1[1] + z2[1] * z2[1]).sqrt()],
    input_map: {
        let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
        let omega = (z1[1] * z2[2] - z2[1] * z1[2]) / speed2;
        [
            (z1[1] * z1[2] + z2[1] * z2[2]) / speed2.sqrt(),
            (omega * wheelbase / speed2.sqrt()).atan(),
        ]
    },
    features: [
        cos_theta = theta.cos(),
        sin_theta = theta.sin(),
        cos_theta_v2 = theta.cos() / (v * v),
        sin_theta_v2 = theta.sin() / (v * v),
    ],
    cloud_input: [
        a = cos_theta * v1 + sin_theta * v2,
        curvature = cos_theta_v2 * v2 - sin_theta_v2 * v1,
    ],
    plant_input: [a, (curvature * wheelbase).atan()],
    // The unicycle's start of the paper (Section IV).
    initial_state: [0.5, 3.5, std::f64::consts::FRAC_PI_6, 1.0],
    // Without a command: coast at the current speed and steering.
    safe_input: [0.0, delta],
    singular: [
        z1[1] * z1[1] + z2[1] * z2[1] < 1e-12 => "speed v = 0: heading and steering angle are undefined",
    ],
}
