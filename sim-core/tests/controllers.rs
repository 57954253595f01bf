//! The controllers' and estimators' integration tests, one binary (issue
//! #16: one test binary per theme, not per file). A new controller test goes
//! into a file of `tests/controllers/` declared here; `support` is the ideal
//! integrating drive the closed-form property tests run on.

mod controllers {
    mod adaptation;
    mod contract;
    mod estimators;
    mod properties;
    mod seed_findings;
    mod single_precision;
    mod support;
}
