//! The linear analysis' integration tests (SPEC §3.9), one binary (issue
//! #16: one test binary per theme, not per file). `support` holds the plant
//! fixture this binary shares with `tests/tuning.rs`.

mod support;

mod linear {
    mod analysis;
    mod presets;
}
