//! Request tests through `app(state).oneshot(…)` (STYLE 8) and the viewer
//! logic driven over channels instead of a socket (STYLE 7).

use std::sync::Arc;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use futures_util::{sink, stream};
use serde_json::{Value, json};
use tower::ServiceExt;

use super::{Incoming, app, serve_viewer};
use crate::config::ServerConfig;
use crate::state::AppState;
use crate::store::Store;

fn state() -> AppState {
    let config = ServerConfig::new(std::env::temp_dir());
    let (tx, rx) = tokio::sync::watch::channel(false);
    // The server keeps the sender until shutdown; a dropped sender means "shut down".
    std::mem::forget(tx);
    AppState::new(config, Store::open_in_memory().unwrap(), rx)
}

async fn call(state: &AppState, req: Request<Body>) -> (StatusCode, Value) {
    let resp = app(state.clone()).oneshot(req).await.unwrap();
    let status = resp.status();
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

fn post(uri: &str, body: &Value) -> Request<Body> {
    Request::post(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

async fn new_session(state: &AppState) -> String {
    let scenario = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    let (st, v) = call(
        state,
        post(
            "/api/v1/sessions",
            &json!({"name": "a", "scenario": scenario}),
        ),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    v["id"].as_str().unwrap().to_string()
}

#[tokio::test]
async fn create_get_and_validation_errors_through_the_router() {
    let s = state();
    let id = new_session(&s).await;
    let (st, v) = call(
        &s,
        Request::get(format!("/api/v1/sessions/{id}"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(
        (st, v["wizard_step"].as_str()),
        (StatusCode::OK, Some("setup"))
    );
    let mut bad = sim_core::presets::scenario_document("axis2_tc1").unwrap();
    bad["axis"]["valve"]["sigma"] = json!(-3.0);
    let (st, e) = call(
        &s,
        post("/api/v1/sessions", &json!({"name": "b", "scenario": bad})),
    )
    .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(e["field"], "scenario.axis.valve.sigma", "{e}");
    let (st, e) = call(
        &s,
        Request::get("/api/v1/sessions/x/sheet")
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(st, StatusCode::NOT_FOUND, "unknown session: {e}");
}

#[tokio::test]
async fn a_viewer_over_channels_gets_hello_frames_and_applies_commands() {
    let s = state();
    let id = new_session(&s).await;
    let handle = crate::sessions::ensure_live(&s, &id).await.unwrap();
    let (out_tx, mut out_rx) = tokio::sync::mpsc::channel::<Arc<str>>(1024);
    let (in_tx, in_rx) = tokio::sync::mpsc::channel::<Incoming>(8);
    let sink = Box::pin(sink::unfold(out_tx, |tx, m: Arc<str>| async move {
        tx.send(m).await.map(|_| tx)
    }));
    let incoming = Box::pin(stream::unfold(in_rx, |mut rx| async move {
        rx.recv().await.map(|m| (m, rx))
    }));
    let viewer = tokio::spawn(serve_viewer(s.clone(), id.clone(), handle, sink, incoming));
    let mut next_of = async |ty: &str| loop {
        let v: Value = serde_json::from_str(&out_rx.recv().await.unwrap()).unwrap();
        if v["type"] == ty {
            return v;
        }
    };
    let hello = next_of("hello").await;
    assert_eq!(hello["columns"].as_array().unwrap().len(), 9);
    next_of("frame").await;
    let cmd = json!({"type": "set_controller", "controller": {"kind": "open_loop", "command": [[0.0, 0.1]]}});
    in_tx.send(Incoming::Text(cmd.to_string())).await.unwrap();
    let c = next_of("controller").await;
    assert!(c["param_set"].as_i64().unwrap() > hello["param_set"].as_i64().unwrap());
    in_tx.send(Incoming::Text("not json".into())).await.unwrap();
    assert_eq!(next_of("error").await["code"], "malformed_json");
    in_tx.send(Incoming::Closed).await.unwrap();
    viewer.await.unwrap();
    s.live.stop_all("test over");
}

/// A router as `serve` builds it for 127.0.0.1:8737.
fn bound_state() -> AppState {
    let mut config = ServerConfig::new(std::env::temp_dir());
    config.bound = Some("127.0.0.1:8737".parse().unwrap());
    let (tx, rx) = tokio::sync::watch::channel(false);
    std::mem::forget(tx);
    AppState::new(config, Store::open_in_memory().unwrap(), rx)
}

fn with_host(method: &str, uri: &str, host: &str, body: Option<&Value>) -> Request<Body> {
    let origin = format!("http://{host}");
    let b = Request::builder()
        .method(method)
        .uri(uri)
        .header("host", host)
        .header("origin", origin);
    match body {
        Some(v) => b
            .header("content-type", "application/json")
            .body(Body::from(v.to_string())),
        None => b.body(Body::empty()),
    }
    .unwrap()
}

fn ws_handshake(uri: &str, host: &str) -> Request<Body> {
    Request::get(uri)
        .header("host", host)
        .header("origin", format!("http://{host}"))
        .header("connection", "upgrade")
        .header("upgrade", "websocket")
        .header("sec-websocket-version", "13")
        .header("sec-websocket-key", "dGhlIHNhbXBsZSBub25jZQ==")
        .body(Body::empty())
        .unwrap()
}

#[tokio::test]
async fn a_rebound_host_is_refused_before_anything_runs() {
    let s = bound_state();
    let id = new_session(&s).await;
    let evil = "evil.example:8737";
    let scenario = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    let create = json!({"name": "x", "scenario": scenario});
    let requests = [
        with_host("GET", "/api/v1/sessions", evil, None),
        with_host("POST", "/api/v1/sessions", evil, Some(&create)),
        with_host("DELETE", &format!("/api/v1/sessions/{id}"), evil, None),
        ws_handshake(&format!("/api/v1/sessions/{id}/stream"), evil),
        with_host("GET", "/", evil, None),
    ];
    for req in requests {
        let what = format!("{} {}", req.method(), req.uri());
        let (st, e) = call(&s, req).await;
        assert_eq!(st, StatusCode::MISDIRECTED_REQUEST, "{what}: {e}");
        assert_eq!(e["code"], "unknown_host", "{what}: {e}");
        assert!(e["message"].as_str().unwrap().contains("--allow-host"));
    }
    // The session survived the DELETE and no live run was started.
    assert_eq!(s.live.running(), 0);
    let own = "127.0.0.1:8737";
    let (st, list) = call(&s, with_host("GET", "/api/v1/sessions", own, None)).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(list.to_string().matches(&id).count(), 1, "{list}");
    for own in ["localhost:8737", "[::1]:8737"] {
        let (st, _) = call(
            &s,
            with_host("POST", "/api/v1/sessions", own, Some(&create)),
        )
        .await;
        assert_eq!(st, StatusCode::CREATED, "{own}");
    }
    let (st, _) = call(
        &s,
        ws_handshake(&format!("/api/v1/sessions/{id}/stream"), own),
    )
    .await;
    assert_ne!(st, StatusCode::MISDIRECTED_REQUEST);
    s.live.stop_all("test over");
}

#[tokio::test]
async fn allow_host_adds_a_name_and_origin_is_checked_against_allowed_hosts() {
    let s = bound_state();
    let mut config = (*s.config).clone();
    config.allowed_hosts = vec!["axis.lan".into()];
    let s = AppState {
        config: std::sync::Arc::new(config),
        ..s
    };
    let (st, _) = call(
        &s,
        with_host("GET", "/api/v1/sessions", "axis.lan:8737", None),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    // An allowed Host with a foreign Origin: refused by the Origin check.
    let req = Request::post("/api/v1/sessions")
        .header("host", "127.0.0.1:8737")
        .header("origin", "http://evil.example:8737")
        .header("content-type", "application/json")
        .body(Body::from("{}"))
        .unwrap();
    let (st, e) = call(&s, req).await;
    assert_eq!(
        (st, e["code"].as_str()),
        (StatusCode::FORBIDDEN, Some("forbidden_origin"))
    );
}

/// A state whose shutdown the test controls, with the cost ceiling off.
fn uncapped_state() -> (AppState, tokio::sync::watch::Sender<bool>) {
    let mut config = ServerConfig::new(std::env::temp_dir());
    config.limits.max_sim_steps = usize::MAX;
    config.limits.max_batch = Some(2);
    let (tx, rx) = tokio::sync::watch::channel(false);
    (
        AppState::new(config, Store::open_in_memory().unwrap(), rx),
        tx,
    )
}

/// A valid scenario costing 6·10⁷ control periods (minutes of CPU).
fn expensive_scenario() -> Value {
    let mut doc = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    doc["sim"]["control_period_s"] = json!(1e-5);
    doc["sim"]["duration_s"] = json!(600.0);
    doc
}

/// Wait (yielding, bounded) until `cond` holds.
async fn eventually(what: &str, cond: impl Fn() -> bool) {
    let patience = std::time::Duration::from_secs(10);
    tokio::time::timeout(patience, async {
        while !cond() {
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
    })
    .await
    .unwrap_or_else(|_| panic!("{what}: not within {patience:?}"));
}

#[tokio::test]
async fn the_cost_model_refuses_runs_beyond_max_sim_steps_naming_the_field() {
    let s = state();
    let (st, e) = call(&s, post("/api/v1/simulate", &expensive_scenario())).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
    assert_eq!(e["code"], "limit_exceeded");
    assert_eq!(e["field"], "sim.control_period_s", "{e}");
    let mut long = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    long["sim"]["duration_s"] = json!(599.0);
    long["sim"]["control_period_s"] = json!(2e-4);
    let (st, e) = call(&s, post("/api/v1/simulate?trace=false", &long)).await;
    assert_eq!(
        (st, e["field"].as_str()),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("sim.control_period_s")
        )
    );
    let id = new_session(&s).await;
    let patch = json!({"scenario": expensive_scenario()});
    let req = Request::patch(format!("/api/v1/sessions/{id}"))
        .header("content-type", "application/json")
        .body(Body::from(patch.to_string()))
        .unwrap();
    let (st, _) = call(&s, req).await;
    if st == StatusCode::OK {
        let (st, e) = call(
            &s,
            post(&format!("/api/v1/sessions/{id}/evaluate"), &json!({})),
        )
        .await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
        assert_eq!(e["field"], "scenario.sim.control_period_s", "{e}");
    }
}

#[tokio::test]
async fn an_abandoned_batch_run_stops_and_frees_its_slot() {
    let (s, _tx) = uncapped_state();
    let free = s.batch.available_permits();
    let router = app(s.clone());
    let req = post("/api/v1/simulate?trace=false", &expensive_scenario());
    let request = tokio::spawn(router.oneshot(req));
    eventually("the run started", || s.batch.available_permits() < free).await;
    // The client goes away: hyper drops the handler's future, as abort does.
    request.abort();
    eventually("the abandoned run ended", || {
        s.batch.available_permits() == free
    })
    .await;
}

#[tokio::test]
async fn shutdown_cancels_a_running_batch_run() {
    let (s, tx) = uncapped_state();
    let free = s.batch.available_permits();
    let router = app(s.clone());
    let req = post("/api/v1/simulate?trace=false", &expensive_scenario());
    let request = tokio::spawn(router.oneshot(req));
    eventually("the run started", || s.batch.available_permits() < free).await;
    tx.send(true).unwrap();
    let resp = request.await.unwrap().unwrap();
    assert_eq!(resp.status(), StatusCode::SERVICE_UNAVAILABLE);
    eventually("the cancelled run ended", || {
        s.batch.available_permits() == free
    })
    .await;
}

#[tokio::test]
async fn the_session_list_is_paged() {
    let s = state();
    let ids = [
        new_session(&s).await,
        new_session(&s).await,
        new_session(&s).await,
    ];
    let get = |uri: &str| Request::get(uri).body(Body::empty()).unwrap();
    let (st, page) = call(&s, get("/api/v1/sessions?limit=2")).await;
    assert_eq!(st, StatusCode::OK);
    let (_, rest) = call(&s, get("/api/v1/sessions?limit=2&offset=2")).await;
    let listed: Vec<&str> = page
        .as_array()
        .unwrap()
        .iter()
        .chain(rest.as_array().unwrap())
        .map(|v| v["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed.len(), 3);
    for id in &ids {
        assert!(listed.contains(&id.as_str()));
    }
}

#[tokio::test]
async fn the_log_is_paged_by_a_byte_budget_with_a_cursor_header() {
    let mut config = ServerConfig::new(std::env::temp_dir());
    config.limits.max_log_page_bytes = 60;
    let (tx, rx) = tokio::sync::watch::channel(false);
    std::mem::forget(tx);
    let s = AppState::new(config, Store::open_in_memory().unwrap(), rx);
    let id = new_session(&s).await;
    for i in 0..5 {
        let req = Request::patch(format!("/api/v1/sessions/{id}"))
            .header("content-type", "application/json")
            .body(Body::from(json!({"name": format!("name {i}")}).to_string()))
            .unwrap();
        assert_eq!(call(&s, req).await.0, StatusCode::OK);
    }
    let (mut after, mut seqs, mut pages) = (0i64, vec![], 0);
    loop {
        let req = Request::get(format!("/api/v1/sessions/{id}/log?after={after}"))
            .body(Body::empty())
            .unwrap();
        let resp = app(s.clone()).oneshot(req).await.unwrap();
        let next = resp
            .headers()
            .get("x-hydrotune-next-after")
            .map(|v| v.to_str().unwrap().parse::<i64>().unwrap());
        let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
            .await
            .unwrap();
        let page: Vec<Value> = serde_json::from_slice(&bytes).unwrap();
        seqs.extend(page.iter().map(|e| e["seq"].as_i64().unwrap()));
        pages += 1;
        match next {
            Some(n) => after = n,
            None => break,
        }
    }
    assert!(pages > 1, "six entries do not fit in 60 bytes");
    assert_eq!(seqs, (1..=seqs.len() as i64).collect::<Vec<_>>());
    assert_eq!(seqs.len(), 6, "created + 5 renames");
    let (_, renames) = call(
        &s,
        Request::get(format!(
            "/api/v1/sessions/{id}/log?kind=rename,created&limit=2&newest_first=true"
        ))
        .body(Body::empty())
        .unwrap(),
    )
    .await;
    let kinds: Vec<&str> = renames
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        ["rename"],
        "newest first, cut by the byte budget: {renames}"
    );
}

fn get(uri: &str) -> Request<Body> {
    Request::get(uri).body(Body::empty()).unwrap()
}

/// Issue #17 item 10: query, path, content-type, trailing-data and 405
/// rejections were plain text or empty before; now all are `{code, message,
/// field}` with `field` naming what the client sent.
#[tokio::test]
async fn every_rejection_is_the_json_error_shape() {
    let s = state();
    let id = new_session(&s).await;
    let (st, e) = call(
        &s,
        get(&format!("/api/v1/sessions/{id}/log?newest_first=null")),
    )
    .await;
    assert_eq!(
        (st, &e["code"], &e["field"]),
        (
            StatusCode::BAD_REQUEST,
            &json!("invalid_query"),
            &json!("newest_first")
        ),
        "{e}"
    );
    let (st, e) = call(&s, get("/api/v1/sessions/%FF/step")).await;
    assert_eq!(
        (st, &e["code"], &e["field"]),
        (
            StatusCode::BAD_REQUEST,
            &json!("invalid_path"),
            &json!("id")
        ),
        "{e}"
    );
    let no_type = Request::post("/api/v1/simulate")
        .body(Body::from("{}"))
        .unwrap();
    let (st, e) = call(&s, no_type).await;
    assert_eq!(
        (st, &e["code"]),
        (
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            &json!("unsupported_media_type")
        ),
        "{e}"
    );
    let put = Request::put("/api/v1/sessions")
        .body(Body::empty())
        .unwrap();
    let resp = app(s.clone()).oneshot(put).await.unwrap();
    assert_eq!(resp.status(), StatusCode::METHOD_NOT_ALLOWED);
    assert!(resp.headers().contains_key("allow"));
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    let e: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(e["code"], "method_not_allowed", "{e}");
    let (st, e) = call(&s, get(&format!("/api/v1/sessions/{id}/stream"))).await;
    assert!(
        st.is_client_error() && e["code"] == "websocket_handshake",
        "{st} {e}"
    );
}

/// Issue #17 item 11: a body is one JSON document; data after it was accepted.
#[tokio::test]
async fn trailing_data_after_a_json_body_is_refused() {
    let s = state();
    let id = new_session(&s).await;
    let req = Request::patch(format!("/api/v1/sessions/{id}"))
        .header("content-type", "application/json")
        .body(Body::from(r#"{"name": "b"} {"name": "c"}"#))
        .unwrap();
    let (st, e) = call(&s, req).await;
    assert_eq!(
        (st, &e["code"]),
        (StatusCode::BAD_REQUEST, &json!("malformed_json")),
        "{e}"
    );
    let (_, v) = call(&s, get(&format!("/api/v1/sessions/{id}"))).await;
    assert_eq!(v["name"], "a", "the refused patch changed nothing");
}

/// Issue #16: the document lists what the extractors answer, and the
/// scenario is a schema generated from sim-core's types, not `object`.
#[tokio::test]
async fn openapi_documents_rejections_and_the_typed_scenario() {
    let s = state();
    let (st, doc) = call(&s, get("/api/v1/openapi.json")).await;
    assert_eq!(st, StatusCode::OK);
    let ops = doc["paths"].as_object().unwrap();
    for (path, item) in ops {
        for (method, op) in item.as_object().unwrap() {
            let codes = op["responses"].as_object().unwrap();
            if op.get("requestBody").is_some() {
                for c in ["400", "413", "415", "422"] {
                    assert!(codes.contains_key(c), "{method} {path} lacks {c}");
                }
            }
            if path.contains('{') {
                assert!(codes.contains_key("404"), "{method} {path} lacks 404");
                let params = op["parameters"].as_array().unwrap();
                assert!(params.iter().any(|p| p["in"] == "path"), "{method} {path}");
            }
        }
    }
    let create = &doc["components"]["schemas"]["CreateSession"]["properties"]["scenario"];
    assert_eq!(
        create["$ref"], "#/components/schemas/RawScenario",
        "{create}"
    );
    let raw = &doc["components"]["schemas"]["RawScenario"];
    assert_eq!(raw["additionalProperties"], false);
    let req = ["schema", "axis", "controller", "reference"];
    assert!(
        req.iter()
            .all(|f| raw["required"].as_array().unwrap().contains(&json!(f))),
        "{raw}"
    );
    let simulate = doc["paths"]["/api/v1/simulate"]["post"]["parameters"]
        .as_array()
        .unwrap();
    let decimate = simulate.iter().find(|p| p["name"] == "decimate").unwrap();
    assert_eq!(
        decimate["schema"]["maximum"],
        json!(i64::MAX),
        "a usize that parses"
    );
    let bode_query = &doc["paths"]["/api/v1/sessions/{id}/bode"]["get"]["parameters"];
    assert!(
        bode_query
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["name"] == "points" && p["in"] == "query")
    );
}

/// The standalone JSON Schema is the document's `RawScenario` with its
/// references moved to `$defs`.
#[tokio::test]
async fn the_scenario_json_schema_is_served_from_the_same_types() {
    let s = state();
    let resp = app(s.clone())
        .oneshot(get("/api/v1/schema/scenario.json"))
        .await
        .unwrap();
    assert_eq!(resp.status(), StatusCode::OK);
    assert_eq!(resp.headers()["content-type"], "application/schema+json");
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    let schema: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(schema["$ref"], "#/$defs/RawScenario");
    let (_, doc) = call(&s, get("/api/v1/openapi.json")).await;
    let from_doc = doc["components"]["schemas"]["RawScenario"].to_string();
    let standalone = schema["$defs"]["RawScenario"].to_string();
    assert_eq!(
        standalone,
        from_doc.replace("#/components/schemas/", "#/$defs/")
    );
    assert!(
        !schema.to_string().contains("#/components/"),
        "every reference resolves inside"
    );
}
