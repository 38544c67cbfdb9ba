//! The smallest system `flat_system!` accepts compiles and passes its own
//! flatness self-check (the malformed cases are trybuild tests in macros/).

flatcrypt::flat_system! {
    /// A mass on a line.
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
    cloud_input: [a = v],
}

#[test]
fn a_minimal_system_is_flat() {
    let check = Line::default().self_check(16, 7).expect("self-check runs");
    assert!(check.worst() <= 1e-12, "{check:?}");
}
