//! `hydrotune analyze` (SPEC §7.1): the linear model at the scenario's
//! initial position (both directions), the critical position, the loop
//! margins of a linear controller and a suggested benchmark PI, as JSON on
//! stdout. The analysis itself is `sim_core::linear::analyze`.

use std::path::Path;

use sim_core::Scenario;
use sim_core::linear::{AnalysisReport, AnalysisRequest, LinearError, analyze};

use super::CliError;

pub fn run(path: &Path, bode_points: usize) -> Result<(), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Invalid(format!("{}: {e}", path.display())))?;
    let report = analyze_text(&text, bode_points)?;
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| CliError::Failed(format!("cannot encode the report: {e}")))?;
    super::print_stdout(&(json + "\n"))
}

/// Parse, validate and analyse a scenario document.
pub fn analyze_text(text: &str, bode_points: usize) -> Result<AnalysisReport, CliError> {
    let scenario = Scenario::from_json(text, &*super::catalog()?)
        .map_err(|e| CliError::Invalid(e.to_string()))?;
    let req = AnalysisRequest {
        plant: &scenario.plant,
        controller: &scenario.controller,
        position_m: scenario.sim.initial_position_m,
        control_period_s: scenario.sim.control_period_s,
        bode_points,
    };
    analyze(&req).map_err(|e| match e {
        LinearError::Invalid(e) => CliError::Invalid(e.to_string()),
        other => CliError::Failed(other.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};
    use sim_core::presets;

    fn doc(name: &str) -> Value {
        presets::scenario_document(name).expect("preset")
    }

    /// The SPEC §7.1 keys are all there, with numbers, for the PI preset.
    #[test]
    fn report_has_the_contract_keys() {
        let r = analyze_text(&doc("axis2_tc1").to_string(), 0).expect("analysis");
        let v = serde_json::to_value(&r).expect("json");
        let ops = v["operating_points"].as_array().expect("array");
        assert_eq!(ops.len(), 2);
        for (op, dir) in ops.iter().zip(["positive", "negative"]) {
            assert_eq!(op["direction"], dir);
            assert_eq!(op["x_m"], json!(0.1));
            for k in ["omega_n_rad_s", "zeta", "k_s_m_s"] {
                assert!(op[k].as_f64().is_some_and(|x| x > 0.0), "{k}");
            }
        }
        assert!(
            v["critical_position_m"]
                .as_f64()
                .is_some_and(|x| (0.0..=0.583).contains(&x))
        );
        for k in [
            "gain_margin_db",
            "phase_margin_deg",
            "gain_crossover_rad_s",
            "phase_crossover_rad_s",
        ] {
            assert!(v["loop"][k].as_f64().is_some(), "loop.{k}");
        }
        assert!(v.get("bode").is_none());
    }

    /// Non-linear controllers have no loop; Bode data comes on request.
    /// A catalogue valve resolves (regression: `analyze` used to reject every
    /// `catalog_id` while `simulate` accepted it).
    #[test]
    fn catalogue_valve_resolves() {
        let inline = analyze_text(&doc("axis2_tc1").to_string(), 0).expect("inline");
        let mut d = doc("axis2_tc1");
        d["axis"]["valve"] = json!({ "catalog_id": "rexroth-4wrte-10-v1-100l" });
        let r = analyze_text(&d.to_string(), 0).expect("catalogue valve");
        let ks = |r: &sim_core::linear::AnalysisReport| {
            serde_json::to_value(r).expect("json")["operating_points"][0]["k_s_m_s"]
                .as_f64()
                .expect("k_s")
        };
        // The catalogue carries the same bench valve as the preset.
        assert!(
            (ks(&r) - ks(&inline)).abs() < 1e-9,
            "{} vs {}",
            ks(&r),
            ks(&inline)
        );
    }

    #[test]
    fn msta_has_no_loop_and_bode_on_request() {
        let r = analyze_text(&doc("axis2_tc1_msta").to_string(), 50).expect("analysis");
        assert!(r.loop_.is_none());
        let b = r.bode.expect("bode");
        assert_eq!(b.h1_positive.len(), 50);
        assert!(b.loop_positive.is_none());
    }

    /// Bad input is exit 2 with the field named; an impossible operating
    /// point (the supply cannot hold the load) is a run-time failure, exit 1.
    #[test]
    fn errors_map_to_exit_codes() {
        let mut d = doc("axis2_tc1");
        d["controller"]["kp"] = json!(-1.0);
        match analyze_text(&d.to_string(), 0) {
            Err(CliError::Invalid(m)) => assert!(m.contains("controller.kp"), "{m}"),
            other => panic!("expected invalid input, got {other:?}"),
        }
        assert!(matches!(analyze_text("{", 0), Err(CliError::Invalid(_))));
        let mut d = doc("axis3_tc3");
        d["axis"]["load"]["gravity_force_n"] = json!(0.0045 * 200e5);
        match analyze_text(&d.to_string(), 0) {
            Err(CliError::Failed(m)) => assert!(m.contains("operating point"), "{m}"),
            other => panic!("expected a run-time failure, got {other:?}"),
        }
    }
}
