//! A point mass in the plane: the Brunovsky form itself.

crate::flat_system! {
    /// p̈ₓ = aₓ, p̈ᵧ = aᵧ: flat outputs are the positions, Φ = (z, ż), Ψ = z̈;
    /// no features, the cloud returns v itself. No singularity.
    pub struct DoubleIntegrator;
    name: "double-integrator",
    summary: "point mass in the plane, one double integrator per axis",
    states: [px, vx, py, vy],
    inputs: [ax, ay],
    flat_outputs: [z1: 2, z2: 2],
    flat_inputs: [v1, v2],
    dynamics: [vx, ax, vy, ay],
    flat_map: [px, py],
    state_map: [z1[0], z1[1], z2[0], z2[1]],
    input_map: [z1[2], z2[2]],
    features: [],
    cloud_input: [ax = v1, ay = v2],
}
