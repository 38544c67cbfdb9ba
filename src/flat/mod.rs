//! Flat systems: the `FlatSystem` trait, reference trajectories and the built-in systems.
