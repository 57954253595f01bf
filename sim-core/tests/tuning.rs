//! The tuning assist's and the grey-box identification's integration tests,
//! one binary (issue #16: one test binary per theme, not per file).
//! `support` holds the plant fixture this binary shares with
//! `tests/linear.rs`.

mod support;

mod tuning {
    mod assist;
    mod identify;
}
