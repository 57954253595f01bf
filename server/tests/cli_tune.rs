//! `hydrotune tune`: headless four-step commissioning prints the parameter
//! sheet (schema `hydrotune.sheet/1`) with the recommendations in its log;
//! invalid options exit 2 with one line naming the option.

mod support;
use support::{bin, example};

/// `hydrotune tune --quiet ARGS examples/axis2_tc1_pi.json`, which must
/// succeed; the JSON sheet it prints.
fn tune_axis2(args: &[&str]) -> serde_json::Value {
    let out = bin()
        .args(["tune", "--quiet"])
        .args(args)
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("sheet JSON")
}

#[test]
fn tune_prints_the_sheet_with_the_recommended_parameters() {
    let report = std::env::temp_dir().join(format!("hydrotune-tune-{}.json", std::process::id()));
    let sheet = tune_axis2(&["--no-robustness", "--report", report.to_str().unwrap()]);
    assert_eq!(sheet["schema"], "hydrotune.sheet/1");
    assert_eq!(sheet["controller_kind"], "msta");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    // The sheet carries exactly the commissioned parameters.
    for k in ["gamma_bar", "delta", "integral_window_m"] {
        assert_eq!(sheet["tuning"][k], rep["final_params"][k], "{k}");
    }
    let g = sheet["tuning"]["gamma_bar"].as_f64().unwrap();
    assert!((0.25..=64.0).contains(&g));
    let steps: Vec<&str> = sheet["log"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["step"].as_str())
        .collect();
    for s in ["1", "2", "3", "4"] {
        assert!(steps.contains(&s), "log lacks step {s}: {steps:?}");
    }
    // The M-STA beats the seed's benchmark PI on its own program.
    let m = sheet["metrics"]["max_error_m"].as_f64().unwrap();
    let pi = sheet["benchmark"]["metrics"]["max_error_m"]
        .as_f64()
        .unwrap();
    assert!(m < pi, "msta {m} vs pi {pi}");
    // How each value was chosen, structured: all recommended, none overridden.
    let choices = sheet["choices"].as_array().expect("choices");
    let params: Vec<&str> = choices
        .iter()
        .map(|c| c["parameter"].as_str().unwrap())
        .collect();
    assert_eq!(params, ["gamma_bar", "integral_window_m", "delta"]);
    for c in choices {
        assert_eq!(c["accepted"], true, "{c}");
        assert_eq!(
            c["exported"],
            sheet["tuning"][c["parameter"].as_str().unwrap()]
        );
    }
    assert!(sheet["robustness"].is_null(), "--no-robustness");
    assert_the_sheet_is_what_was_simulated(&sheet);
    let _ = std::fs::remove_file(report);
}

/// What the sheet exports (the tuned M-STA on the scenario's program) is
/// what was simulated: the same scenario with the sheet's parameters
/// installed reproduces the sheet's metrics exactly.
fn assert_the_sheet_is_what_was_simulated(sheet: &serde_json::Value) {
    let text = std::fs::read_to_string(example("axis2_tc1_pi.json")).unwrap();
    let mut s = sim_core::Scenario::from_json(&text, valve_catalog::Catalog::builtin()).unwrap();
    let t = &sheet["tuning"];
    s.controller = serde_json::from_value(serde_json::json!({
        "kind": "msta", "gamma_bar": t["gamma_bar"], "delta": t["delta"],
        "integral_window_m": t["integral_window_m"], "error_unit_m": t["error_unit_m"],
        "compensator": "agc"
    }))
    .unwrap();
    assert_eq!(t["control_period_s"], s.sim.control_period_s);
    assert_eq!(sheet["program"]["duration_s"], s.sim.duration_s);
    let r = sim_core::run(&s, &sim_core::RunOptions::default()).unwrap();
    assert_eq!(sheet["metrics"]["rms_error_m"], r.metrics.rms_error_m);
    assert_eq!(sheet["metrics"]["max_error_m"], r.metrics.max_error_m);
}

#[test]
fn tune_puts_the_robustness_check_and_overrides_on_the_sheet() {
    let sheet = tune_axis2(&[
        "--samples",
        "2",
        "--gamma-bar",
        "3",
        "--max-saturation-share",
        "0.2",
    ]);
    let step2 = &sheet["choices"][0];
    assert_eq!(
        (step2["exported"].as_f64(), &step2["accepted"]),
        (Some(3.0), &serde_json::json!(false))
    );
    let rob = &sheet["robustness"];
    assert_eq!(rob["samples"], 2);
    let labels: Vec<&str> = rob["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["msta", "pi_benchmark"]);
    let msta = &rob["controllers"][0];
    assert_eq!(
        msta["controller"]["gamma_bar"], 3.0,
        "the check is of the exported M-STA"
    );
    assert!(
        msta["worst_max_error_m"].as_f64().unwrap()
            >= msta["nominal_max_error_m"].as_f64().unwrap()
    );
    // Issue #15: the verdict's thresholds and its findings are on the sheet.
    assert_eq!(rob["thresholds"]["max_saturation_share"], 0.2);
    assert!(msta["not_acceptable"].is_array(), "{msta}");
}

#[test]
fn invalid_verdict_thresholds_exit_2_naming_the_field() {
    let out = bin()
        .args(["tune", "--max-saturation-share", "2", "--quiet"])
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("robustness.thresholds.max_saturation_share"),
        "{err}"
    );
}

#[test]
fn invalid_tune_options_exit_2_naming_the_option() {
    let out = bin()
        .args(["tune", "--delta", "0.5", "--quiet"])
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("overrides.delta"), "{err}");
    assert_eq!(err.trim().lines().count(), 1);
}

#[test]
fn robust_sweeps_and_the_safety_factor_reach_the_commissioning() {
    let report = std::env::temp_dir().join(format!("hydrotune-robust-{}.json", std::process::id()));
    tune_axis2(&[
        "--no-robustness",
        "--robust-sweeps",
        "--safety-factor",
        "1",
        "--report",
        report.to_str().unwrap(),
    ]);
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    assert_eq!(rep["options"]["sweep_plants"], "corners");
    assert_eq!(rep["options"]["criteria"]["safety_factor"], 1.0);
    let _ = std::fs::remove_file(report);

    let out = bin()
        .args(["tune", "--quiet", "--safety-factor", "2"])
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("safety_factor"), "{err}");
}

#[test]
fn tune_prints_plc_code_in_real_as_plcopen_xml() {
    let out = bin()
        .args(["tune", "--quiet", "--no-robustness", "--format", "plcopen"])
        .args(["--precision", "real"])
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let xml = String::from_utf8(out.stdout).expect("UTF-8");
    assert!(xml.starts_with("<?xml") && xml.is_ascii());
    // M-STA, scaling and the scenario's PI as the benchmark, all in REAL.
    for fb in ["FB_HYDROTUNE_MSTA", "FB_HYDROTUNE_SCALE", "FB_HYDROTUNE_PI"] {
        assert!(
            xml.contains(&format!("<pou name=\"{fb}\" pouType=\"functionBlock\">")),
            "{fb}"
        );
    }
    assert!(xml.contains("<REAL/>") && !xml.contains("<LREAL/>"));
    let bad = bin()
        .args(["tune", "--quiet", "--precision", "double"])
        .arg(example("axis2_tc1_pi.json"))
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--precision"));
}
