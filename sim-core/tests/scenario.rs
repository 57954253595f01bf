//! The scenario format's and the batch run's integration tests, one binary
//! (issue #16: one test binary per theme, not per file). A new scenario test
//! goes into a file of `tests/scenario/` declared here.

mod scenario {
    mod examples;
    mod run_cancel;
    mod validation;
}
