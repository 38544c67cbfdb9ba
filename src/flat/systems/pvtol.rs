//! The planar vertical take-off and landing aircraft.

crate::flat_system! {
    /// ẍ = −u₁ sin θ + ε u₂ cos θ, ÿ = u₁ cos θ + ε u₂ sin θ − g, θ̈ = u₂.
    /// Flat outputs z = (x − ε sin θ, y + ε cos θ): z̈ = ξ (−sin θ, cos θ) − (0, g)
    /// with the effective thrust ξ = u₁ − ε θ̇². A 2-state compensator on ξ
    /// (ξ, ξ̇ states, ξ̈ = w the new input) gives γ = (4, 4); the plant applies
    /// u₁ = ξ + ε θ̇². Singular in free fall (ξ = 0: thrust direction undefined).
    pub struct Pvtol {
        /// Coupling ε between roll torque and lateral force.
        eps: f64 = 0.1,
        /// Gravity g (m/s²).
        g: f64 = 9.81,
    }
    name: "pvtol",
    summary: "planar VTOL aircraft, flat outputs (x − ε sin θ, y + ε cos θ), 2-state thrust compensator",
    states: [x, y, theta, xd, yd, thetad, xi, xid],
    extension: [xi, xid],
    inputs: [w, u2],
    flat_outputs: [z1: 4, z2: 4],
    flat_inputs: [v1, v2],
    dynamics: {
        let thrust = xi + thetad * thetad * eps;
        [
            xd,
            yd,
            thetad,
            -(thrust * theta.sin()) + u2 * theta.cos() * eps,
            thrust * theta.cos() + u2 * theta.sin() * eps - g,
            u2,
            xid,
            w,
        ]
    },
    flat_map: [x - theta.sin() * eps, y + theta.cos() * eps],
    state_map: {
        let ax = z1[2];
        let ay = z2[2] + g;
        let xi = (ax * ax + ay * ay).sqrt();
        let s = -ax / xi;
        let c = ay / xi;
        let thetad = -(c * z1[3] + s * z2[3]) / xi;
        [
            z1[0] + s * eps,
            z2[0] - c * eps,
            (-ax).atan2(ay),
            z1[1] + c * thetad * eps,
            z2[1] + s * thetad * eps,
            thetad,
            xi,
            -(s * z1[3]) + c * z2[3],
        ]
    },
    input_map: {
        let ax = z1[2];
        let ay = z2[2] + g;
        let xi = (ax * ax + ay * ay).sqrt();
        let s = -ax / xi;
        let c = ay / xi;
        let thetad = -(c * z1[3] + s * z2[3]) / xi;
        let xid = -(s * z1[3]) + c * z2[3];
        [
            -(s * z1[4]) + c * z2[4] + xi * thetad * thetad,
            (-(c * z1[4]) - s * z2[4] - xid * thetad * 2.0) / xi,
        ]
    },
    features: [
        sin_theta = theta.sin(),
        cos_theta = theta.cos(),
        centripetal = xi * thetad * thetad,
        cos_theta_xi = theta.cos() / xi,
        sin_theta_xi = theta.sin() / xi,
        coriolis = xid * thetad * 2.0 / xi,
    ],
    cloud_input: [
        w = cos_theta * v2 - sin_theta * v1 + centripetal,
        u2 = -(cos_theta_xi * v1) - sin_theta_xi * v2 - coriolis,
    ],
    singular: [
        z1[2] * z1[2] + (z2[2] + g) * (z2[2] + g) < 1e-12 => "free fall: effective thrust ξ = 0, attitude θ undefined",
    ],
}
