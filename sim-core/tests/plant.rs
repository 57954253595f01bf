//! The plant model's integration tests, one binary (issue #16: every file
//! of `tests/` is its own binary, linked against sim-core and its
//! dependencies; one per theme keeps `cargo test` from linking 18). A new
//! plant test goes into a file of `tests/plant/` declared here.

mod plant {
    mod cavitation;
    mod numerics;
    mod physics;
    mod presets;
    mod relief;
}
