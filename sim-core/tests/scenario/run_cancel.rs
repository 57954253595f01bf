//! Cooperative cancellation of a batch run (issue #17): the run loop asks
//! the caller's check every `CANCEL_CHECK_EVERY` steps and stops with
//! `SimError::Cancelled`; a check that never fires changes nothing.

use std::cell::Cell;

use sim_core::control::DriveModel;
use sim_core::sim::CANCEL_CHECK_EVERY;
use sim_core::{NoCatalog, RunOptions, Scenario, SimError, presets, run, run_with_cancel};

fn scenario() -> Scenario {
    let doc = presets::scenario_document("axis2_tc1_msta").expect("preset");
    Scenario::from_value(doc, &NoCatalog).expect("valid preset")
}

#[test]
fn a_cancelled_run_stops_at_the_next_check() {
    let sc = scenario();
    assert!(
        sc.sim.steps() > 4 * CANCEL_CHECK_EVERY,
        "the preset is long enough"
    );
    let asked = Cell::new(0usize);
    let cancel_on_third = || {
        asked.set(asked.get() + 1);
        asked.get() >= 3
    };
    let drive = DriveModel::from_plant(&sc.plant);
    let err = run_with_cancel(&sc, drive, &RunOptions::default(), &cancel_on_third)
        .expect_err("cancelled");
    let SimError::Cancelled { t_s } = err else {
        panic!("expected Cancelled, got {err:?}");
    };
    assert_eq!(asked.get(), 3);
    let expected_t = (2 * CANCEL_CHECK_EVERY) as f64 * sc.sim.control_period_s;
    assert!(
        (t_s - expected_t).abs() < 1e-9,
        "stopped at {t_s} s, not {expected_t} s"
    );
}

#[test]
fn a_check_that_never_fires_gives_the_plain_run() {
    let sc = scenario();
    let drive = DriveModel::from_plant(&sc.plant);
    let opts = RunOptions::default();
    let asked = Cell::new(0usize);
    let never = || {
        asked.set(asked.get() + 1);
        false
    };
    let a = run_with_cancel(&sc, drive, &opts, &never).expect("runs");
    let b = run(&sc, &opts).expect("runs");
    assert_eq!(a.trace, b.trace);
    assert_eq!(asked.get(), sc.sim.steps().div_ceil(CANCEL_CHECK_EVERY));
}

/// Issue #17: a tuning job's cancel reaches the run in flight, not only the
/// runs not yet started: a `ScenarioEval` made `cancelled_by` a cancelled
/// progress stops its run of 6·10⁷ control periods at the first check.
#[test]
fn a_cancelled_job_stops_the_scenario_eval_run_in_flight() {
    let mut doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
    doc["sim"]["control_period_s"] = serde_json::json!(1e-5);
    doc["sim"]["duration_s"] = serde_json::json!(600.0);
    let sc = sim_core::Scenario::from_value(doc, &sim_core::NoCatalog).unwrap();
    let progress = sim_core::tuning::Progress::new();
    progress.cancel();
    let ev = sim_core::tuning::ScenarioEval::new(&sc).cancelled_by(&progress);
    let r = ev.run_nominal(&sc.controller);
    assert!(
        matches!(r, Err(sim_core::SimError::Cancelled { .. })),
        "{r:?}"
    );
}
