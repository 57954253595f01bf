//! What single-precision control does to the closed loop (issue #13): the
//! exported PLC blocks in `REAL` are modelled by `control::single`; the twin
//! runs TC1 (axis 2) and TC3 (axis 3) once with sim-core's f64 controller and
//! once with the binary32 model in its place, and the figures of merit are
//! compared. Run with `-- --nocapture` for the table (docs/sheet.md quotes it).

use serde_json::{Value, json};
use sim_core::control::{DriveModel, single};
use sim_core::metrics::Metrics;
use sim_core::{NoCatalog, RunOptions, Scenario, run, run_with_controller};

fn scenario(preset: &str, controller: Option<Value>) -> Scenario {
    let mut doc = sim_core::presets::scenario_document(preset).expect("preset");
    if let Some(c) = controller {
        doc["controller"] = c;
    }
    Scenario::from_value(doc, &NoCatalog).expect("valid")
}

fn both(s: &Scenario) -> (Metrics, Metrics) {
    let opts = RunOptions {
        trace_every: 1,
        max_samples: 0,
    };
    let f64_run = run(s, &opts).expect("f64 runs");
    let ctrl = single::build(
        &s.controller,
        &DriveModel::from_plant(&s.plant),
        s.sim.control_period_s,
    )
    .expect("valid")
    .expect("an exported kind");
    let f32_run = run_with_controller(s, ctrl, &opts).expect("f32 runs");
    (f64_run.metrics, f32_run.metrics)
}

fn rel(a: f64, b: f64) -> f64 {
    (b - a).abs() / a.abs().max(1e-12)
}

#[test]
fn binary32_control_changes_the_tc1_and_tc3_metrics_little() {
    let msta = |g: f64| {
        json!({"kind": "msta", "gamma_bar": g, "delta": 8.0, "integral_window_m": 0.0002,
               "error_unit_m": 0.001, "compensator": "agc"})
    };
    let cases = [
        ("M-STA axis 2 TC1", scenario("axis2_tc1_msta", None)),
        ("M-STA axis 3 TC3", scenario("axis3_tc3", Some(msta(9.0)))),
        ("PI axis 2 TC1", scenario("axis2_tc1", None)),
        ("PI axis 3 TC3", scenario("axis3_tc3", None)),
    ];
    println!(
        "| run | RMS e f64 / f32, mm | max e f64 / f32, mm | steady-state e f64 / f32, um | RMS u f64 / f32 | change of RMS e |"
    );
    for (label, s) in &cases {
        let (a, b) = both(s);
        println!(
            "| {label} | {:.6} / {:.6} | {:.6} / {:.6} | {:.3} / {:.3} | {:.6} / {:.6} | {:+.4} % |",
            a.rms_error_m * 1e3,
            b.rms_error_m * 1e3,
            a.max_error_m * 1e3,
            b.max_error_m * 1e3,
            a.steady_state_error_m * 1e6,
            b.steady_state_error_m * 1e6,
            a.rms_u,
            b.rms_u,
            (b.rms_error_m / a.rms_error_m - 1.0) * 100.0
        );
        assert!(b.rms_error_m.is_finite() && !b.limit_cycle_detected || a.limit_cycle_detected);
        // The claim on the sheet: within 1 % on RMS and max error.
        assert!(rel(a.rms_error_m, b.rms_error_m) < 0.01, "{label}: RMS");
        assert!(rel(a.max_error_m, b.max_error_m) < 0.01, "{label}: max");
        // Not the same run: the binary32 model really rounds.
        assert!(
            a.rms_error_m != b.rms_error_m || a.rms_u != b.rms_u,
            "{label}"
        );
    }
}
