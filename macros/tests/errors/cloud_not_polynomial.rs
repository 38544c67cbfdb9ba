flatcrypt_macros::flat_system! {
    /// A mass on a line whose cloud polynomial takes a square root.
    pub struct Line;
    name: "line",
    states: [p, q],
    inputs: [a],
    flat_outputs: [z: 2],
    flat_inputs: [v],
    dynamics: [q, a],
    flat_map: [p],
    state_map: [z[0], z[1]],
    input_map: [z[2]],
    features: [],
    cloud_input: [a = (v * v).sqrt()],
}
fn main() {}
