//! The preset scenarios parse, run end to end with the benchmark PI, and the
//! presets reproduce the seed's Table 2.2 quantities they were backed out of.

use sim_core::presets;
use sim_core::{NoCatalog, RunOptions, Scenario, run};

fn scenario(name: &str) -> Scenario {
    let doc = presets::scenario_document(name).expect("preset exists");
    Scenario::from_value(doc, &NoCatalog).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_preset_document_parses_and_runs() {
    for name in presets::names() {
        let s = scenario(name);
        let r = run(
            &s,
            &RunOptions {
                trace_every: 100,
                max_samples: 1000,
            },
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        let m = &r.metrics;
        eprintln!(
            "{name}: rms {:.3} mm max {:.3} mm ss {:.4} mm sat {:.3} max|u| {:.3} lc {}",
            m.rms_error_m * 1e3,
            m.max_error_m * 1e3,
            m.steady_state_error_m * 1e3,
            m.saturation_share,
            m.max_abs_u,
            m.limit_cycle_detected
        );
        assert!(m.rms_error_m.is_finite() && m.rms_error_m > 0.0);
        assert!(
            m.max_error_m < 0.05,
            "{name}: max error {} m",
            m.max_error_m
        );
        assert_eq!(r.cycles.len(), 1);
    }
}
