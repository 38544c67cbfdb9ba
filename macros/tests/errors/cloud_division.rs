flatcrypt_macros::flat_system! {
    /// A mass on a line whose cloud polynomial divides by a value.
    pub struct Line {
        /// Mass.
        m: f64 = 2.0,
    }
    name: "line",
    states: [p, q],
    inputs: [a],
    flat_outputs: [z: 2],
    flat_inputs: [v],
    dynamics: [q, a / m],
    flat_map: [p],
    state_map: [z[0], z[1]],
    input_map: [z[2] * m],
    features: [],
    cloud_input: [a = v / m + m / v],
}
fn main() {}
