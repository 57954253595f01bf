//! Request tests of twin-against-machine, identification jobs, calibration
//! accept/revert and the background import (issue #12), on a 2.5 s
//! synthetic "measured" trace of axis 3 whose real K_vA is 15 % below the
//! data sheet (written as a PLC would: ms, mm, %, bar, decimal commas).

use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::{Value, json};
use sim_core::identify::excite::{
    SensorModel, short_step_program, synthetic_measurement, twin_run,
};
use sim_core::identify::params::{Param, plant_with};

use super::measurements_tests::{call, new_session, state};
use crate::state::AppState;

const MAP: &str = "t%3DZeit%3Ams%2Cx%3DIst%3Amm%2Cu%3DVentil%3A%25%2Cpa%3DpA%3Abar%2Cpb%3DpB%3Abar";

/// ±30 % command steps with holds on axis 3 with K_vA × 0.85, as a
/// semicolon CSV with decimal commas.
fn plc_csv() -> String {
    let doc = sim_core::presets::scenario_document("axis3_tc3").unwrap();
    let sc = sim_core::Scenario::from_value(doc, valve_catalog::Catalog::builtin()).unwrap();
    let truth = plant_with(&sc.plant, &[(Param::KvaScale, 0.85)]);
    let program = short_step_program(&sc.plant);
    let samples = twin_run(&program, &sc, &truth).unwrap();
    let sensors = SensorModel {
        position_resolution_m: 1e-6,
        position_noise_m: 2e-6,
        pressure_noise_pa: 0.2e5,
        seed: 5,
    };
    let m = synthetic_measurement(&samples, &sensors, false);
    let mut out = String::from("Zeit;Ist;Ventil;pA;pB\n");
    let (u, pa, pb) = (m.u.unwrap(), m.p_a_pa.unwrap(), m.p_b_pa.unwrap());
    for i in 0..m.t_s.len() {
        let line = format!(
            "{:.0};{:.4};{:.3};{:.3};{:.3}\n",
            m.t_s[i] * 1e3,
            m.x_m[i] * 1e3,
            u[i] * 100.0,
            pa[i] * 1e-5,
            pb[i] * 1e-5
        );
        out.push_str(&line.replace('.', ","));
    }
    out
}

fn get(uri: String) -> Request<Body> {
    Request::get(uri).body(Body::empty()).unwrap()
}

fn send(method: &str, uri: String, body: Value) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

async fn import(s: &AppState, id: &str) -> i64 {
    let req = Request::post(format!(
        "/api/v1/sessions/{id}/measurements?map={MAP}&name=steps"
    ))
    .header("content-type", "text/csv")
    .body(Body::from(plc_csv()))
    .unwrap();
    let (st, v) = call(s, req).await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    v["measurement"]["id"].as_i64().unwrap()
}

/// Poll a job until it leaves `running` (at most a minute).
async fn finished(s: &AppState, job: &str) -> Value {
    for _ in 0..1200 {
        let (st, v) = call(s, get(format!("/api/v1/tuning/jobs/{job}"))).await;
        assert_eq!(st, StatusCode::OK, "{v}");
        if v["state"] != "running" {
            return v;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("job {job} did not finish");
}

fn fit_of(compare: &Value, signal: &str) -> f64 {
    compare["comparison"]["fit"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["signal"] == signal)
        .unwrap()["nrmse"]
        .as_f64()
        .unwrap()
}

#[tokio::test]
async fn compare_overlays_twin_and_machine_with_the_residual() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let mid = import(&s, &id).await;
    let uri = format!("/api/v1/sessions/{id}/measurements/{mid}/compare?max_points=500");
    let (st, v) = call(&s, get(uri)).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    assert_eq!(v["comparison"]["mode"], "open_loop");
    let n = v["t_s"].as_array().unwrap().len();
    assert!((250..=500).contains(&n), "{n} overlay points");
    let x = &v["signals"][0];
    assert_eq!(x["signal"], "x_m");
    for k in [0, n / 2, n - 1] {
        let (m, t, r) = (
            x["measured"][k].as_f64().unwrap(),
            x["twin"][k].as_f64().unwrap(),
            x["residual"][k].as_f64().unwrap(),
        );
        assert!(
            (m - t - r).abs() < 1e-12,
            "residual = measured − twin at {k}"
        );
    }
    // The data-sheet twin is 15 % off in K_vA: it drifts from the machine.
    assert!(fit_of(&v, "x_m") > 0.05, "{}", v["comparison"]["fit"]);
    assert_eq!(v["calibration"], Value::Null);
    let (st, _) = call(
        &s,
        get(format!("/api/v1/sessions/{id}/measurements/9/compare")),
    )
    .await;
    assert_eq!(st, StatusCode::NOT_FOUND);
}

async fn identify(s: &AppState, id: &str, body: Value) -> Value {
    let (st, v) = call(
        s,
        send(
            "POST",
            format!("/api/v1/sessions/{id}/identifications"),
            body,
        ),
    )
    .await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    assert_eq!(v["job"], "identify");
    finished(s, v["id"].as_str().unwrap()).await
}

async fn session(s: &AppState, id: &str) -> Value {
    call(s, get(format!("/api/v1/sessions/{id}"))).await.1
}

async fn log_kinds(s: &AppState, id: &str, kinds: &str) -> Vec<Value> {
    let (_, v) = call(s, get(format!("/api/v1/sessions/{id}/log?kind={kinds}"))).await;
    v.as_array().cloned().unwrap_or_default()
}

#[tokio::test]
async fn an_identification_is_logged_accepted_as_an_axis_version_and_reverted() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let mid = import(&s, &id).await;
    let original = session(&s, &id).await["scenario"]["axis"].clone();
    let job = identify(
        &s,
        &id,
        json!({"measurements": [mid], "params": ["k_va_scale"]}),
    )
    .await;
    assert_eq!(job["state"], "done", "{job}");
    let r = &job["result"];
    assert_eq!(r["identification"]["converged"], true, "{r}");
    let k = r["identification"]["estimates"][0]["value"]
        .as_f64()
        .unwrap();
    assert!((k - 0.85).abs() < 0.01, "K_vA scale {k} for a true 0.85");
    assert_eq!(r["measurements"][0]["name"], "steps");
    let seq = r["log_seq"].as_i64().unwrap();
    let logged = &log_kinds(&s, &id, "identification").await[0];
    assert_eq!(logged["seq"], seq);
    // Tagged with the parameter set it ran on (it was 0 for every one).
    let at = session(&s, &id).await["param_set"].clone();
    assert!(at.as_i64().is_some_and(|p| p > 0), "{at}");
    assert_eq!(logged["param_set"], at);
    // Identifying changes nothing yet.
    assert_eq!(session(&s, &id).await["scenario"]["axis"], original);

    let accept = json!({"identification": seq});
    let uri = format!("/api/v1/sessions/{id}/calibration");
    let (st, v) = call(&s, send("POST", uri.clone(), accept.clone())).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    let calibrated = v["session"]["scenario"]["axis"].clone();
    assert_eq!(calibrated, r["calibrated_axis"]);
    assert_ne!(calibrated, original);
    assert_eq!(v["calibration"]["measurements"][0]["id"], mid);
    let (_, state_now) = call(&s, get(uri.clone())).await;
    assert_eq!(state_now["calibration"]["identification"], seq);
    // The twin compared now is the calibrated one: it fits the machine.
    let cmp = format!("/api/v1/sessions/{id}/measurements/{mid}/compare");
    let (_, after) = call(&s, get(cmp)).await;
    assert!(
        fit_of(&after, "x_m") < 0.02,
        "{}",
        after["comparison"]["fit"]
    );
    assert_eq!(after["calibration"]["identification"], seq);

    let (st, v) = call(&s, send("DELETE", uri.clone(), json!(null))).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    assert_eq!(v["session"]["scenario"]["axis"], original);
    assert_eq!(v["calibration"], Value::Null);
    let entries = log_kinds(&s, &id, "calibration,calibration_reverted").await;
    let kinds: Vec<&str> = entries
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["calibration", "calibration_reverted"]);
    assert_eq!(entries[1]["data"]["calibration"], entries[0]["seq"]);
    let (st, v) = call(&s, send("DELETE", uri.clone(), json!(null))).await;
    assert_eq!(
        (st, v["code"].as_str()),
        (StatusCode::CONFLICT, Some("no_calibration"))
    );
    // Accepting again works (the axis is the one it was identified on) …
    let (st, _) = call(&s, send("POST", uri.clone(), accept.clone())).await;
    assert_eq!(st, StatusCode::OK);
    // … but after an edit of the axis a revert would undo the edit: refused.
    let mut doc = session(&s, &id).await["scenario"].clone();
    doc["axis"]["friction"]["coulomb_n"] = json!(1900.0);
    let (st, _) = call(
        &s,
        send(
            "PATCH",
            format!("/api/v1/sessions/{id}"),
            json!({"scenario": doc}),
        ),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    let (st, v) = call(&s, send("DELETE", uri.clone(), json!(null))).await;
    assert_eq!(
        (st, v["code"].as_str()),
        (StatusCode::CONFLICT, Some("axis_changed"))
    );
    let (st, v) = call(&s, send("POST", uri, accept)).await;
    assert_eq!(
        (st, v["code"].as_str()),
        (StatusCode::CONFLICT, Some("axis_changed"))
    );
}

#[tokio::test]
async fn an_identification_that_did_not_converge_cannot_be_accepted() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let before = session(&s, &id).await;
    let axis: sim_core::scenario::raw::RawAxis =
        serde_json::from_value(before["scenario"]["axis"].clone()).unwrap();
    // As the job logs a fit that did not converge: the axis unchanged.
    let entry = crate::calibration::identification_entry(
        "tj0",
        &json!({"converged": false, "estimates": []}),
        &[],
        &[],
        &axis,
        &axis,
    );
    let param_set = before["param_set"].as_i64().unwrap();
    assert!(
        s.store
            .append_log(id.clone(), param_set, vec![entry])
            .await
            .unwrap()
    );
    let seq = log_kinds(&s, &id, "identification").await[0]["seq"].clone();
    let uri = format!("/api/v1/sessions/{id}/calibration");
    let (st, v) = call(
        &s,
        send("POST", uri.clone(), json!({"identification": seq})),
    )
    .await;
    assert_eq!(
        (st, v["code"].as_str(), v["field"].as_str()),
        (
            StatusCode::CONFLICT,
            Some("not_converged"),
            Some("identification")
        ),
        "{v}"
    );
    let after = session(&s, &id).await;
    assert_eq!(after["revision"], before["revision"], "nothing changed");
    assert_eq!(after["scenario"], before["scenario"]);
    assert!(log_kinds(&s, &id, "calibration").await.is_empty());
    let (_, now) = call(&s, get(uri)).await;
    assert_eq!(now["calibration"], Value::Null);
}

#[tokio::test]
async fn identification_requests_are_bounded_and_named() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let uri = format!("/api/v1/sessions/{id}/identifications");
    for (body, field) in [
        (json!({"measurements": []}), "measurements"),
        (json!({"measurements": [1, 2, 3, 4, 5]}), "measurements"),
        (json!({"measurements": [1], "params": []}), "params"),
        (
            json!({"measurements": [1], "params": ["warp"]}),
            "params[0]",
        ),
    ] {
        let (st, v) = call(&s, send("POST", uri.clone(), body.clone())).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {v}");
        assert_eq!(v["field"], field, "{body}: {v}");
    }
    let (st, _) = call(&s, send("POST", uri, json!({"measurements": [7]}))).await;
    assert_eq!(st, StatusCode::NOT_FOUND, "no measurement 7");
    let accept = json!({"identification": 99});
    let uri = format!("/api/v1/sessions/{id}/calibration");
    let (st, _) = call(&s, send("POST", uri, accept)).await;
    assert_eq!(st, StatusCode::NOT_FOUND, "no identification 99");
}

#[tokio::test]
async fn a_background_import_reports_byte_progress_and_its_refusals() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let body = plc_csv();
    let req = |text: String| {
        Request::post(format!("/api/v1/sessions/{id}/measurements/jobs?map={MAP}"))
            .header("content-type", "text/csv")
            .body(Body::from(text))
            .unwrap()
    };
    let (st, v) = call(&s, req(body.clone())).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    let done = finished(&s, v["id"].as_str().unwrap()).await;
    assert_eq!(done["state"], "done", "{done}");
    assert_eq!(done["progress"]["done"], body.len());
    assert_eq!(done["progress"]["total"], body.len());
    assert_eq!(done["result"]["measurement"]["samples"], 2500);
    let bad = body.replacen("0;", "x;", 1);
    let (_, v) = call(&s, req(bad)).await;
    let failed = finished(&s, v["id"].as_str().unwrap()).await;
    assert_eq!(failed["state"], "failed");
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("row 2, column 'Zeit'"),
        "{failed}"
    );
    let (_, list) = call(&s, get(format!("/api/v1/sessions/{id}/measurements"))).await;
    assert_eq!(
        list.as_array().unwrap().len(),
        1,
        "the refused file stored nothing"
    );
}

async fn sheet(s: &AppState, id: &str, format: &str) -> String {
    let resp = tower::ServiceExt::oneshot(
        super::app(s.clone()),
        get(format!("/api/v1/sessions/{id}/sheet?format={format}")),
    )
    .await
    .unwrap();
    assert_eq!(resp.status(), StatusCode::OK);
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    String::from_utf8(bytes.to_vec()).unwrap()
}

async fn evaluate_max_error(s: &AppState, id: &str) -> f64 {
    let (st, v) = call(
        s,
        send(
            "POST",
            format!("/api/v1/sessions/{id}/evaluate"),
            json!(null),
        ),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{v}");
    v["metrics"]["max_error_m"].as_f64().unwrap()
}

#[tokio::test]
async fn after_accepting_runs_use_the_calibrated_twin_and_the_sheet_cites_the_measurements() {
    let s = state();
    let id = new_session(&s, "axis3_tc3").await;
    let mid = import(&s, &id).await;
    let job = identify(
        &s,
        &id,
        json!({"measurements": [mid], "params": ["k_va_scale"]}),
    )
    .await;
    let seq = job["result"]["log_seq"].as_i64().unwrap();
    // A controller change between identification and acceptance is fine:
    // the calibration is a version of the axis, not of the controller.
    let msta = json!({"kind": "msta", "gamma_bar": 3.0, "delta": 8.0, "integral_window_m": 0.0002});
    let (st, v) = call(
        &s,
        send(
            "PATCH",
            format!("/api/v1/sessions/{id}"),
            json!({"controller": msta}),
        ),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{v}");
    let before = evaluate_max_error(&s, &id).await;
    let sheet_before: Value = serde_json::from_str(&sheet(&s, &id, "json").await).unwrap();
    assert_eq!(sheet_before["calibration"], Value::Null);
    let uri = format!("/api/v1/sessions/{id}/calibration");
    let (st, v) = call(
        &s,
        send("POST", uri.clone(), json!({"identification": seq})),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{v}");
    assert_eq!(v["session"]["controller"]["kind"], "msta");
    // The run on the calibrated twin is the run of the calibrated scenario.
    let after = evaluate_max_error(&s, &id).await;
    assert_ne!(
        after, before,
        "the evaluation still ran on the data-sheet twin"
    );
    let doc = v["session"]["scenario"].clone();
    let (_, direct) = call(&s, send("POST", "/api/v1/simulate?trace=false".into(), doc)).await;
    assert_eq!(direct["metrics"]["max_error_m"].as_f64(), Some(after));

    let json_sheet: Value = serde_json::from_str(&sheet(&s, &id, "json").await).unwrap();
    let c = &json_sheet["calibration"];
    assert_eq!(c["measurements"][0]["name"], "steps", "{c}");
    assert_eq!(c["identification_seq"], seq);
    assert_eq!(c["estimates"][0]["param"], "k_va_scale");
    let csv = sheet(&s, &id, "csv").await;
    assert!(
        csv.contains("calibration.measurement.1,\"steps (#1, 2500 samples, 2.50 s)\""),
        "{csv}"
    );
    let html = sheet(&s, &id, "html").await;
    assert!(
        html.contains("calibrated on\n  steps (#1, 2500 samples, 2.50 s)"),
        "{html}"
    );
    assert!(
        html.contains("axis calibrated from identification"),
        "the log line"
    );
    // Reverted: the sheet no longer claims a calibration.
    let (st, _) = call(&s, send("DELETE", uri, json!(null))).await;
    assert_eq!(st, StatusCode::OK);
    let json_sheet: Value = serde_json::from_str(&sheet(&s, &id, "json").await).unwrap();
    assert_eq!(json_sheet["calibration"], Value::Null);
    assert_eq!(evaluate_max_error(&s, &id).await, before);
}
