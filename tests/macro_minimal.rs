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

flatcrypt::flat_system! {
    /// A double integrator that brakes when no command arrives.
    pub struct Braking;
    name: "braking",
    states: [p, q],
    inputs: [u],
    flat_outputs: [z: 2],
    flat_inputs: [v],
    dynamics: [q, u],
    flat_map: [p],
    state_map: [z[0], z[1]],
    input_map: [z[2]],
    features: [],
    cloud_input: [u = v],
    safe_input: [0.0],
}

#[test]
fn a_declared_safe_input_replaces_the_held_one() {
    use flatcrypt::flat::FlatSystem;
    assert_eq!(Braking::default().safe_input(&[3.0]), vec![0.0]);
    // The default holds the last input.
    assert_eq!(Line::default().safe_input(&[3.0]), vec![3.0]);
}
