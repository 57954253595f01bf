//! `hydrotune identify` and `hydrotune compare` on a PLC-like CSV (ms, mm,
//! bar, %, semicolons, decimal commas) written from axis 3's twin with a
//! K_vA 15 % below the data sheet.

use std::path::PathBuf;

use sim_core::control::DriveModel;
use sim_core::identify::excite::{SensorModel, standard_program, synthetic_measurement};
use sim_core::identify::params::{Param, plant_with};
use sim_core::identify::replay::{ReplayInputs, ReplayMode, replay};
use sim_core::measured::MeasuredTrace;
use sim_core::{NoCatalog, Scenario, presets};

#[allow(dead_code)] // `example` is not needed here
mod support;
use support::bin;

fn plc_csv() -> PathBuf {
    let sc =
        Scenario::from_value(presets::scenario_document("axis3_tc3").unwrap(), &NoCatalog).unwrap();
    let truth = plant_with(&sc.plant, &[(Param::KvaScale, 0.85)]);
    let program = standard_program(&sc.plant);
    let table = program.step_table(0.001);
    let command = MeasuredTrace {
        t_s: table.iter().map(|c| c.0).collect(),
        x_m: vec![program.start_m; table.len()],
        u: Some(table.iter().map(|c| c.1).collect()),
        ..Default::default()
    };
    let drive = DriveModel::from_plant(&sc.plant);
    let samples = replay(
        &sc,
        &truth,
        &drive,
        &command,
        ReplayMode::OpenLoop,
        ReplayInputs::default(),
    )
    .unwrap();
    let sensors = SensorModel {
        position_resolution_m: 1e-6,
        position_noise_m: 2e-6,
        pressure_noise_pa: 0.2e5,
        seed: 3,
    };
    let m = synthetic_measurement(&samples, &sensors, false);
    let mut csv = String::from("Zeit [ms];Ist [mm];Ventil [%];pA [bar];pB [bar]\n");
    let (u, pa, pb) = (m.u.unwrap(), m.p_a_pa.unwrap(), m.p_b_pa.unwrap());
    for k in 0..m.t_s.len() {
        let line = format!(
            "{:.0};{:.4};{:.3};{:.3};{:.3}\n",
            m.t_s[k] * 1e3,
            m.x_m[k] * 1e3,
            u[k] * 100.0,
            pa[k] / 1e5,
            pb[k] / 1e5
        );
        csv.push_str(&line.replace('.', ","));
    }
    let dir = std::env::temp_dir().join(format!("hydrotune-cli-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plc.csv");
    std::fs::write(&path, csv).unwrap();
    path
}

/// The preset scenario the data were made with, as a file.
fn scenario_file() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hydrotune-cli-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("axis3_tc3.json");
    std::fs::write(
        &path,
        presets::scenario_document("axis3_tc3").unwrap().to_string(),
    )
    .unwrap();
    path
}

const MAP: &str = "t=Zeit [ms]:ms,x=Ist [mm]:mm,u=Ventil [%]:%,pa=pA [bar]:bar,pb=pB [bar]:bar";

#[test]
fn identify_prints_estimates_and_a_calibrated_scenario() {
    let csv = plc_csv();
    let out = bin()
        .args(["identify"])
        .arg(scenario_file())
        .arg(&csv)
        .args(["--map", MAP, "--params", "k_va_scale,k_vb_scale,coulomb_n"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let est = &v["identification"]["estimates"][0];
    assert_eq!(est["param"], "k_va_scale");
    let k = est["value"].as_f64().unwrap();
    assert!((k - 0.85).abs() < 0.02, "{est}");
    let cal = Scenario::from_value(v["calibrated_scenario"].clone(), &NoCatalog).unwrap();
    let orig =
        Scenario::from_value(presets::scenario_document("axis3_tc3").unwrap(), &NoCatalog).unwrap();
    assert!((cal.plant.valve.k_va / orig.plant.valve.k_va - k).abs() < 1e-9);
    assert_eq!(v["calibrated_on"]["map"], MAP);
}

#[test]
fn compare_and_bad_params_on_the_command_line() {
    let csv = plc_csv();
    let out = bin()
        .args(["compare"])
        .arg(scenario_file())
        .arg(&csv)
        .args(["--map", MAP])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mode"], "open_loop");
    assert!(
        v["fit"][0]["nrmse"].as_f64().unwrap() > 0.05,
        "the data-sheet twin should not fit a 15 % K_vA error: {v}"
    );
    let out = bin()
        .args(["identify"])
        .arg(scenario_file())
        .arg(&csv)
        .args(["--map", MAP, "--params", "kva"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown parameter 'kva'"));
}
