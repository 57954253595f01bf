//! Unit tests of the sheet model and its renderers on an axis-2-like sheet.

use super::*;

/// A sheet with the seed's axis-2 data-sheet values (SPEC §9) and a
/// made-up short trace; numbers only need to be plausible here.
pub(crate) fn sample_input() -> SheetInput {
    let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.05).collect();
    let e: Vec<f64> = t
        .iter()
        .map(|t| 1e-3 * (t * 2.0).sin() * (-t / 4.0).exp())
        .collect();
    let u: Vec<f64> = t.iter().map(|t| 0.5 * (t * 0.7).sin()).collect();
    SheetInput {
        axis_name: "Axis 2 (boom)".into(),
        valve: Component {
            catalog_id: Some("rexroth-4wrte-10-v1-100l".into()),
            name: "Rexroth 4WRTE 10 V1-100L".into(),
            facts: vec![Fact {
                name: "rated flow per edge".into(),
                value: "100".into(),
                unit: "l/min at 5 bar".into(),
                source: "RE 29083".into(),
            }],
            sources: vec!["Bosch Rexroth RE 29083, edition 2017-03".into()],
        },
        cylinder: Component {
            catalog_id: None,
            name: "Test bench axis 2, Ø127/ø71, \"stroke\" 583 mm".into(),
            facts: vec![],
            sources: vec!["Schmidt 2013, Table A.2".into()],
        },
        sensors: SensorScaling::default(),
        single_precision: None,
        model: SheetDrive {
            k_va_hat: 100.0 / 60_000.0 / (5.0e5f64).sqrt(),
            sigma: 0.5,
            area_a_m2: 0.0127,
            area_b_m2: 0.0096,
            supply_pressure_pa: 1.6e7,
            tank_pressure_pa: 0.0,
            flow_table: vec![(0.0, 0.0), (0.5, 0.4), (1.0, 1.0)],
            g_min_fraction: DEFAULT_G_MIN_FRACTION,
            p_s_floor_pa: DEFAULT_P_S_FLOOR_PA,
        },
        tuning: MstaTuning {
            gamma_bar: 4.0,
            delta: 8.0,
            integral_window_m: 2e-4,
            error_unit_m: 1e-3,
            control_period_s: 1e-3,
            adaptation: None,
        },
        metrics: SheetMetrics {
            rms_error_m: 4.2e-4,
            max_error_m: 1.3e-3,
            steady_state_error_m: Some(1e-5),
            limit_cycle: Some(false),
            ..Default::default()
        },
        program: Program {
            description: "preset tc1".into(),
            reference: serde_json::from_value(serde_json::json!({"kind": "preset", "name": "tc1"}))
                .unwrap(),
            duration_s: 11.0,
        },
        benchmark: Some(Benchmark {
            controller: sim_core::control::ControllerConfig::Pi {
                kp: 4.0,
                ki: 4.0,
                kf_pos: 0.45,
                kf_neg: 0.29,
                integral_window_m: 1e-3,
            },
            metrics: SheetMetrics {
                rms_error_m: 1.1e-3,
                max_error_m: 3.5e-3,
                ..Default::default()
            },
        }),
        robustness: Some(Robustness::from_report(&sample_robustness())),
        choices: vec![StepChoice {
            step: 2,
            parameter: "gamma_bar".into(),
            recommended: 6.35,
            exported: 4.0,
            accepted: false,
            reason: "largest γ̄ before the valve command chatters".into(),
            runs: 25,
        }],
        plot: decimate(&t, &e, &u, 100),
        log: vec![LogEntry {
            at: "2026-12-14T09:00:00Z".into(),
            step: "step2".into(),
            text: "γ̄ = 4 <ok>".into(),
        }],
        provenance: Provenance {
            software: software_version(),
            date_utc: "2026-12-14T09:30:00Z".into(),
            session_id: Some("s-1".into()),
            session_name: None,
            model_notes: vec![],
        },
    }
}

/// A robustness report: the M-STA on the nominal plant and one bad corner,
/// the PI limit-cycling on the corner and failing on a Monte Carlo draw.
fn sample_robustness() -> sim_core::tuning::RobustnessReport {
    use sim_core::tuning::*;
    let ok = |rms: f64, max: f64, lc: bool| {
        Outcome::Ok(PointMetrics {
            rms_error_m: rms,
            max_error_m: max,
            steady_state_error_m: 1e-5,
            chattering_index_per_s: 0.1,
            limit_cycle_detected: lc,
            saturation_share: 0.0,
        })
    };
    let case = |name: &str| PlantCase {
        name: name.into(),
        ..PlantCase::nominal()
    };
    let result = |name: &str, outcome: Outcome| CaseResult {
        case: case(name),
        outcome,
        verdict: CaseVerdict::default(),
    };
    let msta: sim_core::control::ControllerConfig = serde_json::from_value(serde_json::json!(
        {"kind": "msta", "gamma_bar": 4.0, "delta": 8.0, "integral_window_m": 2e-4}
    ))
    .unwrap();
    let pi: sim_core::control::ControllerConfig = serde_json::from_value(serde_json::json!(
        {"kind": "pi", "kp": 4.0, "ki": 4.0, "kf_pos": 0.45, "kf_neg": 0.29}
    ))
    .unwrap();
    let summarise = |label: &str, c, corners: Vec<CaseResult>, mc: Vec<CaseResult>| {
        ControllerRobustness::from_cases(label, &c, corners, mc, &VerdictThresholds::default())
    };
    RobustnessReport {
        options: RobustnessOptions::default(),
        controllers: vec![
            summarise(
                "msta",
                msta,
                vec![
                    result("nominal", ok(3e-4, 7e-4, false)),
                    result("fast and soft", ok(9e-4, 2.5e-3, false)),
                ],
                vec![result("mc-1", ok(4e-4, 9e-4, false))],
            ),
            summarise(
                "pi_benchmark",
                pi,
                vec![
                    result("nominal", ok(2e-3, 5e-3, false)),
                    result("fast and soft", ok(3e-3, 8e-3, true)),
                ],
                vec![result(
                    "mc-1",
                    Outcome::Failed {
                        message: "diverged".into(),
                    },
                )],
            ),
        ],
    }
}

#[test]
fn robustness_is_summarised_per_controller() {
    let r = Robustness::from_report(&sample_robustness());
    let m = r.controller("msta").expect("the M-STA is labelled msta");
    assert_eq!(m.cases, 3);
    assert_eq!(m.nominal_max_error_m, Some(7e-4));
    assert_eq!(m.worst_max_error_m, Some(2.5e-3));
    assert_eq!(m.worst_max_case.as_deref(), Some("fast and soft"));
    assert_eq!(m.monte_carlo_max_error_p50_m, Some(9e-4));
    assert!(m.unstable_cases.is_empty());
    assert!(m.not_acceptable.is_empty(), "{:?}", m.not_acceptable);
    let p = r.controller("pi_benchmark").unwrap();
    assert_eq!(p.unstable_cases, ["fast and soft", "mc-1"]);
    assert_eq!(p.not_acceptable, ["fast and soft", "mc-1"]);
    assert_eq!(
        p.monte_carlo_max_error_p90_m, None,
        "no Monte Carlo run completed"
    );
}

/// Issue #15: a case that completes without divergence or limit cycle but
/// saturates 13 % of the time must not read as fine anywhere on the sheet.
#[test]
fn a_saturating_case_is_flagged_on_the_sheet() {
    use sim_core::tuning::*;
    let m = |max: f64, sat: f64| {
        Outcome::Ok(PointMetrics {
            rms_error_m: max / 2.0,
            max_error_m: max,
            steady_state_error_m: 1e-5,
            chattering_index_per_s: 0.2,
            limit_cycle_detected: false,
            saturation_share: sat,
        })
    };
    let case = |name: &str, outcome| CaseResult {
        case: PlantCase {
            name: name.into(),
            ..PlantCase::nominal()
        },
        outcome,
        verdict: CaseVerdict::default(),
    };
    let msta: sim_core::control::ControllerConfig = serde_json::from_value(serde_json::json!(
        {"kind": "msta", "gamma_bar": 6.35, "delta": 4.6}
    ))
    .unwrap();
    let c = ControllerRobustness::from_cases(
        "msta",
        &msta,
        vec![
            case("nominal", m(0.6e-3, 0.0)),
            case("combined: fast and soft", m(1.0e-3, 0.13)),
        ],
        vec![],
        &VerdictThresholds::default(),
    );
    assert!(c.unstable_cases.is_empty());
    let r = Robustness::from_report(&RobustnessReport {
        options: RobustnessOptions::default(),
        controllers: vec![c],
    });
    let line = r.controllers[0].line();
    assert!(line.contains("NOT ACCEPTABLE in 1"), "{line}");
    assert!(line.contains("combined: fast and soft"), "{line}");
    assert!(!line.contains("every case acceptable"), "{line}");
}

#[test]
fn tuning_evidence_appears_in_every_format() {
    let s = Sheet::new(sample_input()).unwrap();
    let json: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    assert_eq!(
        json["robustness"]["controllers"][0]["worst_max_error_m"],
        serde_json::json!(2.5e-3)
    );
    assert_eq!(json["robustness"]["seed"], serde_json::json!(1));
    let csv = s.render(Format::Csv);
    assert!(
        csv.contains("robustness.msta.worst_max_error,0.0025,m"),
        "{csv}"
    );
    assert!(csv.contains("robustness.pi_benchmark.unstable_cases,fast and soft; mc-1,"));
    assert!(csv.contains("robustness.pi_benchmark.not_acceptable,fast and soft; mc-1,"));
    assert!(csv.contains("robustness.thresholds.max_saturation_share,0.05,"));
    let html = s.render(Format::Html);
    assert!(html.contains("Robustness on perturbed plants"));
    assert!(
        html.contains("2.500 (fast and soft)"),
        "worst max error in mm with its case"
    );
    assert!(
        csv.contains("choice.gamma_bar.recommended,6.35,\nchoice.gamma_bar.exported,4,"),
        "{csv}"
    );
    assert!(html.contains("How the values were chosen") && html.contains("overridden"));
    let mut without = sample_input();
    without.robustness = None;
    without.choices.clear();
    let s = Sheet::new(without).unwrap();
    assert!(
        !s.render(Format::Html)
            .contains("Robustness on perturbed plants")
    );
    assert!(!s.render(Format::Csv).contains("robustness."));
    assert!(
        !s.render(Format::Html)
            .contains("How the values were chosen")
    );
}

#[test]
fn derives_the_seed_rules_and_round_trips_json() {
    let sheet = Sheet::new(sample_input()).expect("valid");
    assert!((sheet.derived.lambda - 7.0).abs() < 1e-12, "λ = 3.5·√4");
    assert!((sheet.derived.alpha - 4.4).abs() < 1e-12, "α = 1.1·4");
    assert!((sheet.derived.p_exponent - 8.0 / 9.0).abs() < 1e-15);
    assert!((sheet.derived.mu - 0.0096 / 0.0127).abs() < 1e-15);
    // Ĝ− / Ĝ+ = √μ at P_L = 0 (3.39).
    let ratio = sheet.derived.g_hat_retract_m_s / sheet.derived.g_hat_extend_m_s;
    assert!((ratio - sheet.derived.mu.sqrt()).abs() < 1e-12);
    assert!(sheet.derived.g_hat_min_m_s < sheet.derived.g_hat_retract_m_s);
    let back = Sheet::from_json(&sheet.to_json()).expect("parses");
    assert_eq!(back, sheet);
    assert_eq!(sheet.plot.t_s.len(), 100);
    // The typed benchmark read back is exported (issue #16).
    assert!(to_structured_text(&back).contains("FUNCTION_BLOCK FB_HYDROTUNE_PI\n"));
}

/// A sheet whose benchmark is not a controller (before issue #16 it was
/// kept as JSON and only left out of the export) is refused when read.
#[test]
fn a_benchmark_that_is_not_a_controller_is_refused() {
    let mut v: serde_json::Value =
        serde_json::from_str(&Sheet::new(sample_input()).unwrap().to_json()).unwrap();
    v["benchmark"]["controller"] = serde_json::json!({"kind": "pi", "kp": 4.0});
    let e = Sheet::from_json(&v.to_string()).unwrap_err();
    assert_eq!(e.field, "sheet");
    assert!(e.message.contains("missing field `ki`"), "{}", e.message);
}

#[test]
fn rejects_bad_input_naming_the_field() {
    let mut i = sample_input();
    i.tuning.delta = 1.0;
    assert_eq!(Sheet::new(i).unwrap_err().field, "tuning.delta");
    let mut i = sample_input();
    i.model.flow_table = vec![(0.0, 0.0), (0.6, 0.5), (0.5, 1.0), (1.0, 1.0)];
    assert_eq!(Sheet::new(i).unwrap_err().field, "model.flow_table");
    let mut i = sample_input();
    i.model.area_b_m2 = f64::NAN;
    assert_eq!(Sheet::new(i).unwrap_err().field, "model.area_b_m2");
    let text = Sheet::new(sample_input())
        .unwrap()
        .to_json()
        .replace(SCHEMA, "hydrotune.sheet/0");
    assert_eq!(Sheet::from_json(&text).unwrap_err().field, "schema");
    assert!(Format::parse("pdf").is_err());
}

#[test]
fn csv_has_name_value_unit_rows_and_quotes() {
    let csv = to_csv(&Sheet::new(sample_input()).unwrap());
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("name,value,unit"));
    assert!(csv.contains("\ntuning.gamma_bar,4,1/s^2\n"));
    assert!(csv.contains("\nderived.lambda,7,1/s\n"));
    assert!(csv.contains("\nmodel.flow_table[1].f,0.4,1\n"));
    assert!(csv.contains("\"Test bench axis 2, Ø127/ø71, \"\"stroke\"\" 583 mm\""));
    assert!(csv.contains("\nbenchmark.metrics.max_error_m,0.0035,m\n"));
}

#[test]
fn html_is_escaped_and_has_both_plots() {
    let html = to_html(&Sheet::new(sample_input()).unwrap());
    assert_eq!(html.matches("<svg").count(), 2, "error and command plots");
    assert!(html.contains("Position error e"));
    assert!(html.contains("γ̄ = 4 &#60;ok&#62;") || html.contains("γ̄ = 4 &lt;ok&gt;"));
    assert!(html.contains("RE 29083"));
    assert!(html.contains(SCHEMA));
    assert!(html.contains("PI benchmark"));
}

#[test]
fn structured_text_carries_the_parameters_in_ascii() {
    let sheet = Sheet::new(sample_input()).unwrap();
    let st = to_structured_text(&sheet);
    assert!(st.contains("FUNCTION_BLOCK FB_HYDROTUNE_MSTA\n"));
    assert!(st.contains(&format!(
        "LAMBDA : LREAL := {};",
        st::lit(sheet.derived.lambda)
    )));
    assert!(st.contains(&format!(
        "KVA_HAT : LREAL := {};",
        st::lit(sheet.model.k_va_hat)
    )));
    assert!(st.contains("T_S : LREAL := 0.001;"));
    // The cylinder's "Ø127/ø71" and the user's quotes survive as ASCII.
    assert!(st.contains("Rexroth 4WRTE 10 V1-100L"));
    assert!(st.contains("D127/D71"), "{st}");
    assert!(st.is_ascii());
    let real = to_structured_text_with(
        &sheet,
        ExportOptions {
            precision: Precision::Real,
        },
    );
    assert!(real.is_ascii() && !real.contains("LREAL"));
    assert!(real.contains(&format!(
        "LAMBDA : REAL := {};",
        st::lit_f32(sheet.derived.lambda as f32)
    )));
}

#[test]
fn comment_text_is_ascii_and_cannot_close_the_comment() {
    let s = st::ascii_text("A_A = 127 cm² (* x *) µm ↔ 5 bar\u{7}\u{1F600}", 200);
    assert_eq!(s, "A_A = 127 cm2 ( * x * ) um <-> 5 bar");
    assert_eq!(st::ascii_text(&"x".repeat(300), 80).len(), 83);
}

#[test]
fn literals_round_trip() {
    for v in [
        0.0,
        1.0,
        -2.5,
        1e-5,
        3.0e7,
        0.1 + 0.2,
        7.450580596923828e-9,
        1.5e300,
    ] {
        let s = st::lit(v);
        assert!(s.contains('.'), "{s}");
        assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
    }
}

#[test]
fn a_formula_in_the_axis_name_is_exported_as_text() {
    let mut input = sample_input();
    input.axis_name = "=HYPERLINK(\"http://evil.example\",\"x\")".into();
    let csv = to_csv(&Sheet::new(input).unwrap());
    let row = csv
        .lines()
        .find(|l| l.starts_with("axis_name,"))
        .expect("axis_name row");
    assert_eq!(
        row,
        "axis_name,\"'=HYPERLINK(\"\"http://evil.example\"\",\"\"x\"\")\","
    );
    for name in ["+1", "-1", "@A1"] {
        let mut input = sample_input();
        input.axis_name = name.into();
        let csv = to_csv(&Sheet::new(input).unwrap());
        assert!(
            csv.contains(&format!("\naxis_name,'{name},\n")),
            "{name}: {csv}"
        );
    }
}

/// Issue #12: every human-readable format states what the twin was
/// calibrated on, and says so when it was not.
#[test]
fn every_format_states_the_calibration_or_its_absence() {
    use super::calibration::{CalibrationEstimate, CalibrationTrace};
    let plain = Sheet::new(sample_input()).unwrap();
    assert!(plain.to_json().contains("\"calibration\": null"));
    assert!(to_csv(&plain).contains("calibration,none,"));
    assert!(to_html(&plain).contains(calibration::UNCALIBRATED));
    let trace = |id: i64, name: &str| CalibrationTrace {
        id,
        name: name.into(),
        map: "t=Zeit:ms,x=Ist:mm".into(),
        samples: 2500,
        duration_s: 2.5,
    };
    let cal = Calibration {
        accepted_utc: "2026-12-17T08:00:00Z".into(),
        log_seq: 9,
        identification_seq: 7,
        measurements: vec![trace(1, "Sprünge Achse 3")],
        holdout: vec![trace(2, "Rampe")],
        estimates: vec![CalibrationEstimate {
            param: "k_va_scale".into(),
            nominal: 1.0,
            value: 0.85,
            std: Some(1e-4),
            identifiable: true,
        }],
        null_offset: 0.01,
    };
    let sheet = Sheet::new(sample_input())
        .unwrap()
        .with_calibration(Some(cal.clone()));
    let back = Sheet::from_json(&sheet.to_json()).unwrap();
    assert_eq!(back.calibration, Some(cal));
    let csv = to_csv(&sheet);
    assert!(
        csv.contains("calibration.measurement.1,\"Sprünge Achse 3 (#1, 2500 samples, 2.50 s)\",\"t=Zeit:ms,x=Ist:mm\"\n"),
        "{csv}"
    );
    assert!(
        csv.contains("calibration.estimate.k_va_scale,0.85,"),
        "{csv}"
    );
    assert!(csv.contains("calibration.holdout.1,"), "{csv}");
    let html = to_html(&sheet);
    assert!(
        html.contains(
            "calibrated on\n  Sprünge Achse 3 (#1, 2500 samples, 2.50 s); held out: Rampe"
        ),
        "{html}"
    );
    assert!(
        html.contains(
            "<td>k_va_scale</td><td class=\"num\">1.000</td><td class=\"num\">0.8500</td>"
        ),
        "{html}"
    );
}
