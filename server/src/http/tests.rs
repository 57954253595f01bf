//! Request tests through `app(state).oneshot(…)` (STYLE 8) and the viewer
//! logic driven over channels instead of a socket (STYLE 7).

use std::sync::Arc;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use futures_util::{sink, stream};
use serde_json::{Value, json};
use tower::ServiceExt;

use super::{Incoming, Outgoing, app, serve_viewer};
use crate::config::ServerConfig;
use crate::state::AppState;
use crate::store::Store;

pub(super) fn state() -> AppState {
    let config = ServerConfig::new(std::env::temp_dir());
    let (tx, rx) = tokio::sync::watch::channel(false);
    // The server keeps the sender until shutdown; a dropped sender means "shut down".
    std::mem::forget(tx);
    AppState::new(config, Store::open_in_memory().unwrap(), rx)
}

pub(super) async fn call(state: &AppState, req: Request<Body>) -> (StatusCode, Value) {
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

pub(super) fn post(uri: &str, body: &Value) -> Request<Body> {
    Request::post(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

pub(super) async fn new_session(state: &AppState) -> String {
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

fn patch(uri: &str, body: &Value) -> Request<Body> {
    Request::patch(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap()
}

/// Issue #17 item 11: `PATCH {}` (and setting what is already set) keeps
/// the revision and adds no log entry; a real change still bumps it.
#[tokio::test]
async fn a_patch_that_changes_nothing_keeps_the_revision_and_the_log() {
    let s = state();
    let id = new_session(&s).await;
    let uri = format!("/api/v1/sessions/{id}");
    let log = format!("/api/v1/sessions/{id}/log");
    let (_, before) = call(&s, Request::get(&uri).body(Body::empty()).unwrap()).await;
    let (_, log_before) = call(&s, Request::get(&log).body(Body::empty()).unwrap()).await;
    let speed = before["speed"].clone();
    let scenario = before["scenario"].clone();
    for body in [
        json!({}),
        json!({"name": "a"}),
        json!({"speed": speed}),
        json!({"scenario": scenario}),
    ] {
        let (st, after) = call(&s, patch(&uri, &body)).await;
        assert_eq!(st, StatusCode::OK, "{body}: {after}");
        assert_eq!(after["revision"], before["revision"], "{body}");
    }
    let (_, log_after) = call(&s, Request::get(&log).body(Body::empty()).unwrap()).await;
    assert_eq!(log_after, log_before);
    let (_, renamed) = call(&s, patch(&uri, &json!({"name": "b"}))).await;
    assert_eq!(
        renamed["revision"].as_i64(),
        before["revision"].as_i64().map(|r| r + 1)
    );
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
    let live = crate::sessions::ensure_live(&s, &id).await.unwrap();
    let (sink, mut out_rx, in_tx, incoming) = channel_socket();
    let viewer = tokio::spawn(serve_viewer(s.clone(), id.clone(), live, sink, incoming));
    let mut next_of = async |ty: &str| loop {
        let v = text_of(&out_rx.recv().await.unwrap());
        if v["type"] == ty {
            return v;
        }
    };
    let hello = next_of("hello").await;
    assert_eq!(hello["columns"].as_array().unwrap().len(), 9);
    // The validated controller in force, its defaults filled in (#16).
    let scenario = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    let typed: sim_core::control::ControllerConfig =
        serde_json::from_value(scenario["controller"].clone()).unwrap();
    assert_eq!(hello["controller"], serde_json::to_value(&typed).unwrap());
    assert!(hello["controller"]["error_unit_m"].is_number(), "{hello}");
    next_of("frame").await;
    // A controller that is not one is answered with the field (or, where
    // serde's buffering of the tagged section loses the path, the section
    // and a message naming the field); the run goes on.
    for (bad, field, says) in [
        (
            json!({"kind": "msta", "gamma_bar": -1.0, "delta": 8.0}),
            "controller.gamma_bar",
            "got -1",
        ),
        (
            json!({"kind": "warp"}),
            "controller.kind",
            "unknown variant `warp`",
        ),
        (
            json!({"kind": "msta", "gamma_barr": 4.0, "delta": 8.0}),
            "controller",
            "`gamma_barr`",
        ),
        (
            json!({"kind": "msta", "delta": 8.0}),
            "controller",
            "missing field `gamma_bar`",
        ),
        (
            json!({"kind": "msta", "gamma_bar": "4", "delta": 8.0}),
            "controller",
            "expected f64",
        ),
        (json!(null), "controller", "invalid type: null"),
    ] {
        let cmd = json!({"type": "set_controller", "controller": bad});
        in_tx.send(Incoming::Text(cmd.to_string())).unwrap();
        let e = next_of("error").await;
        assert_eq!(
            (e["code"].as_str(), e["field"].as_str()),
            (Some("invalid_scenario"), Some(field)),
            "{e}"
        );
        assert!(e["message"].as_str().unwrap().contains(says), "{e}");
    }
    next_of("frame").await;
    let cmd = json!({"type": "set_controller", "controller": {"kind": "open_loop", "command": [[0.0, 0.1]]}});
    in_tx.send(Incoming::Text(cmd.to_string())).unwrap();
    let c = next_of("controller").await;
    assert!(c["param_set"].as_i64().unwrap() > hello["param_set"].as_i64().unwrap());
    in_tx.send(Incoming::Text("not json".into())).unwrap();
    assert_eq!(next_of("error").await["code"], "malformed_json");
    in_tx.send(Incoming::Closed).unwrap();
    viewer.await.unwrap();
    s.live.stop_all(crate::live::StopReason::ShuttingDown);
}

/// One viewer over channels, as the shutdown test drives it.
struct ChannelViewer {
    task: tokio::task::JoinHandle<()>,
    out: tokio::sync::mpsc::UnboundedReceiver<Outgoing>,
    input: tokio::sync::mpsc::UnboundedSender<Incoming>,
}

async fn channel_viewer(s: &AppState, id: &str) -> ChannelViewer {
    let live = crate::sessions::ensure_live(s, id).await.unwrap();
    let (sink, out, input, incoming) = channel_socket();
    let task = tokio::spawn(serve_viewer(
        s.clone(),
        id.to_string(),
        live,
        sink,
        incoming,
    ));
    ChannelViewer { task, out, input }
}

impl ChannelViewer {
    async fn next_of(&mut self, ty: &str) -> Value {
        loop {
            let v = text_of(&self.out.recv().await.expect("viewer open"));
            if v["type"] == ty {
                return v;
            }
        }
    }

    /// Everything up to and including the close frame; answers it like a
    /// browser does and waits for the viewer to end.
    async fn until_closed(mut self) -> (Vec<Value>, (u16, &'static str)) {
        let mut texts = Vec::new();
        loop {
            match self.out.recv().await.expect("a close frame before the end") {
                Outgoing::Text(t) => texts.push(serde_json::from_str(&t).unwrap()),
                Outgoing::Close(code, reason) => {
                    self.input.send(Incoming::Closed).unwrap();
                    self.task.await.unwrap();
                    assert!(
                        self.out.recv().await.is_none(),
                        "nothing after the close frame"
                    );
                    return (texts, (code, reason));
                }
            }
        }
    }
}

/// Issue #17 item 9: at shutdown every viewer gets what its run said up to
/// the end, the final `status` (stopped, reason `shutdown`) as its last
/// message, then a close frame 1001 "going away" — 60 viewers of 4 running
/// sessions, plus one whose run had stopped before (it is told why the
/// stream closes now). Time is a `ManualClock`: the order is forced, not
/// waited for. (Before: a viewer that saw the shutdown flag after its run
/// had ended left without forwarding the final status, and the close frame
/// had no code.)
#[tokio::test]
async fn shutdown_sends_every_viewer_the_final_status_then_close_1001() {
    let clock = Arc::new(crate::live::ManualClock::default());
    let (s, shutdown) = uncapped_state();
    let s = s.with_live_clock(clock.clone());
    let mut ids = Vec::new();
    for _ in 0..5 {
        ids.push(new_session(&s).await);
    }
    let mut viewers = Vec::new();
    for i in 0..60 {
        viewers.push(channel_viewer(&s, &ids[i % 4]).await);
    }
    let mut lone = channel_viewer(&s, &ids[4]).await;
    for v in viewers.iter_mut().chain(std::iter::once(&mut lone)) {
        v.next_of("hello").await;
        // Every runner has started (and waits for the clock) once it said so.
        while v.next_of("status").await["state"] != "running" {}
    }
    // A frame for everyone first, so the final status has something to follow.
    let frame_period = std::time::Duration::from_millis(100);
    clock.advance(frame_period);
    for v in &mut viewers {
        v.next_of("frame").await;
    }
    s.live.stop(&ids[4], crate::live::StopReason::IdleTimeout);
    clock.advance(frame_period);
    // The lone viewer may see "running" twice (its hello's snapshot and the
    // runner's broadcast, when it subscribed between the two): the status
    // that matters is the first one of the stopped run.
    let stopped = loop {
        let st = lone.next_of("status").await;
        if st["state"] != "running" {
            break st;
        }
    };
    assert_eq!(stopped["reason"], "idle_timeout", "{stopped}");
    // As `serve_with_listener` does it: stop every run, then raise the flag.
    s.live.stop_all(crate::live::StopReason::ShuttingDown);
    shutdown.send(true).unwrap();
    clock.advance(frame_period);
    viewers.push(lone);
    for (n, v) in viewers.into_iter().enumerate() {
        let (texts, close) = v.until_closed().await;
        let last = texts.last().unwrap_or(&Value::Null);
        assert_eq!(
            (
                last["type"].as_str(),
                last["state"].as_str(),
                last["reason"].as_str()
            ),
            (Some("status"), Some("stopped"), Some("shutdown")),
            "viewer {n}: {texts:?}"
        );
        assert_eq!(last["message"], "server shutting down");
        let finals = texts.iter().filter(|t| t["reason"] == "shutdown").count();
        assert_eq!(finals, 1, "viewer {n}: one final status: {texts:?}");
        assert_eq!(close, (1001, "server shutting down"), "viewer {n}");
    }
}

/// A viewer's socket as channels: what the server sends comes out of the
/// receiver, what the test sends goes into the sender.
type ChannelSocket = (
    std::pin::Pin<Box<dyn futures_util::Sink<Outgoing, Error = ()> + Send>>,
    tokio::sync::mpsc::UnboundedReceiver<Outgoing>,
    tokio::sync::mpsc::UnboundedSender<Incoming>,
    std::pin::Pin<Box<dyn futures_util::Stream<Item = Incoming> + Send>>,
);

fn channel_socket() -> ChannelSocket {
    let (out_tx, out_rx) = tokio::sync::mpsc::unbounded_channel::<Outgoing>();
    let (in_tx, in_rx) = tokio::sync::mpsc::unbounded_channel::<Incoming>();
    let sink = sink::unfold(out_tx, |tx, m: Outgoing| async move {
        tx.send(m).map(|_| tx).map_err(|_| ())
    });
    let incoming = stream::unfold(
        in_rx,
        |mut rx| async move { rx.recv().await.map(|m| (m, rx)) },
    );
    (Box::pin(sink), out_rx, in_tx, Box::pin(incoming))
}

fn text_of(o: &Outgoing) -> Value {
    match o {
        Outgoing::Text(t) => serde_json::from_str(t).unwrap(),
        Outgoing::Close(code, reason) => panic!("closed early: {code} {reason}"),
    }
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
    s.live.stop_all(crate::live::StopReason::ShuttingDown);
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

/// Issue #16: once shutdown began, a request that still arrives starts
/// nothing and is told when to come back (it was served as usual).
#[tokio::test]
async fn during_shutdown_requests_are_answered_503_with_retry_after() {
    let (s, tx) = uncapped_state();
    let id = new_session(&s).await;
    tx.send(true).unwrap();
    let job = json!({"job": "robustness"});
    for req in [
        get("/healthz"),
        get(&format!("/api/v1/sessions/{id}")),
        post(&format!("/api/v1/sessions/{id}/tuning/jobs"), &job),
        post("/api/v1/simulate?trace=false", &expensive_scenario()),
    ] {
        let what = format!("{} {}", req.method(), req.uri());
        let resp = app(s.clone()).oneshot(req).await.unwrap();
        assert_eq!(resp.status(), StatusCode::SERVICE_UNAVAILABLE, "{what}");
        let retry = resp.headers().get(axum::http::header::RETRY_AFTER);
        assert_eq!(retry.and_then(|v| v.to_str().ok()), Some("1"), "{what}");
        let body = axum::body::to_bytes(resp.into_body(), usize::MAX)
            .await
            .unwrap();
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["code"], "unavailable", "{what}: {v}");
    }
    assert_eq!(s.jobs.len(), 0, "no job started");
}

/// A cancelled tuning job of long runs frees its slot and reports
/// `cancelled` (end to end; that the run in flight stops is tested in
/// sim-core's `run_cancel.rs`, since no request can see a run in flight).
#[tokio::test]
async fn a_cancelled_tuning_job_frees_its_slot_and_says_cancelled() {
    let (s, _shutdown) = uncapped_state();
    let free = s.batch.available_permits();
    let body = json!({"job": "robustness", "scenario": expensive_scenario()});
    let (st, job) = call(&s, post("/api/v1/tuning/jobs", &body)).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{job}");
    let uri = format!("/api/v1/tuning/jobs/{}", job["id"].as_str().unwrap());
    eventually("the job holds its slot", || {
        s.batch.available_permits() < free
    })
    .await;
    let (st, _) = call(&s, Request::delete(&uri).body(Body::empty()).unwrap()).await;
    assert_eq!(st, StatusCode::OK);
    eventually("the cancelled job freed its slot", || {
        s.batch.available_permits() == free
    })
    .await;
    let (_, status) = call(&s, Request::get(&uri).body(Body::empty()).unwrap()).await;
    assert_eq!(status["state"], "cancelled", "{status}");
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

/// Issue #17: the sheet read up to 10 000 log entries whatever they
/// weighed; now its log section keeps to `--max-log-page-bytes` (newest
/// first) and says that older entries were left out.
#[tokio::test]
async fn the_sheet_reads_the_log_within_the_byte_budget() {
    let mut config = ServerConfig::new(std::env::temp_dir());
    config.limits.max_log_page_bytes = 20_000;
    config.limits.max_sim_steps = usize::MAX;
    let (tx, rx) = tokio::sync::watch::channel(false);
    std::mem::forget(tx);
    let s = AppState::new(config, Store::open_in_memory().unwrap(), rx);
    let doc = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
    let (st, v) = call(
        &s,
        post("/api/v1/sessions", &json!({"name": "a", "scenario": doc})),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    let id = v["id"].as_str().unwrap().to_string();
    let pad = "x".repeat(10_000);
    for i in 0..40 {
        // A kind this server does not write (another version's) reads back as stored.
        let e = crate::log::LogEvent::from_stored("note".into(), json!({ "i": i, "pad": pad }));
        assert!(s.store.append_log(id.clone(), 1, vec![e]).await.unwrap());
    }
    let (st, sheet) = call(
        &s,
        Request::get(format!("/api/v1/sessions/{id}/sheet?format=json"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{sheet}");
    let log = sheet["log"].as_array().expect("a log section");
    // 20 000 bytes hold one 10 kB entry (plus the first, which always fits).
    assert!(log.len() <= 3, "{} log lines", log.len());
    assert_eq!(log[0]["step"], "log", "{:?}", log[0]);
    assert!(log[0]["text"].as_str().unwrap().contains("omitted"));
    assert!(
        log.last().unwrap()["text"]
            .as_str()
            .unwrap()
            .contains("\"i\":39")
    );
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
    // A text body that is not UTF-8 (schemathesis found the plain-text answer).
    let not_utf8 = Request::post("/api/v1/catalog/user-valves")
        .header("content-type", "application/json")
        .body(Body::from(vec![b'n', 0xff, b'l']))
        .unwrap();
    let (st, e) = call(&s, not_utf8).await;
    assert_eq!(
        (st, &e["code"]),
        (StatusCode::BAD_REQUEST, &json!("bad_body")),
        "{e}"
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
            assert!(
                codes["503"]["headers"]["Retry-After"].is_object(),
                "{method} {path}: 503 with Retry-After"
            );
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
        json!(u64::MAX),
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

/// Issue #16: a log entry's data is described per kind (the tagged
/// `LogEvent`), not as a bare object.
#[tokio::test]
async fn openapi_describes_each_log_kind() {
    let s = state();
    let (_, doc) = call(&s, get("/api/v1/openapi.json")).await;
    let schemas = &doc["components"]["schemas"];
    let entry = schemas["LogEntry"].to_string();
    assert!(entry.contains("#/components/schemas/LogEvent"), "{entry}");
    let kinds: Vec<&str> = schemas["LogEvent"]["oneOf"]
        .as_array()
        .expect("LogEvent is a oneOf")
        .iter()
        .map(|v| v["properties"]["kind"]["enum"][0].as_str().unwrap())
        .collect();
    let all: Vec<&str> = crate::log::LogKind::ALL.map(|k| k.as_str()).to_vec();
    assert_eq!(kinds, all);
}

/// Issue #16: every request and response body has a schema from its type.
/// The bodies left without one are listed here with the reason: the check
/// takes any JSON value (its answer says whether it is a scenario), the
/// JSON Schema document is a JSON Schema, and the sheet is the rendered
/// export of the `web` crate (docs/sheet.md).
#[tokio::test]
async fn openapi_has_a_schema_for_every_body() {
    const ANY_JSON: [&str; 3] = [
        "/paths/~1api~1v1~1scenario~1check/post/requestBody/content/application~1json/schema",
        "/paths/~1api~1v1~1schema~1scenario.json/get/responses/200/content/application~1schema+json/schema",
        "/paths/~1api~1v1~1sessions~1{id}~1sheet/get/responses/200/content/application~1json/schema",
    ];
    fn untyped(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                let object = m.get("type") == Some(&json!("object"));
                let shaped = [
                    "properties",
                    "additionalProperties",
                    "oneOf",
                    "allOf",
                    "$ref",
                ]
                .iter()
                .any(|k| m.contains_key(*k));
                if (m.is_empty() && at.ends_with("/schema")) || (object && !shaped) {
                    out.push(at.clone());
                }
                for (k, x) in m {
                    let k = k.replace('~', "~0").replace('/', "~1");
                    untyped(x, format!("{at}/{k}"), out);
                }
            }
            Value::Array(xs) => {
                for (i, x) in xs.iter().enumerate() {
                    untyped(x, format!("{at}/{i}"), out);
                }
            }
            _ => {}
        }
    }
    let s = state();
    let (_, doc) = call(&s, get("/api/v1/openapi.json")).await;
    let mut found = Vec::new();
    untyped(&doc, String::new(), &mut found);
    assert_eq!(found, ANY_JSON, "bodies without a schema");
    // The tuning jobs as sent: `job` names the variant, the global form
    // holds the scenario, a session offers no `commission` and no `base`.
    let schemas = &doc["components"]["schemas"];
    let jobs = |name: &str| -> Vec<Value> { schemas[name]["oneOf"].as_array().unwrap().clone() };
    let names = |vs: &[Value]| -> Vec<String> {
        vs.iter()
            .map(|v| {
                v["properties"]["job"]["enum"][0]
                    .as_str()
                    .unwrap()
                    .to_string()
            })
            .collect()
    };
    let global = jobs("TuningJobRequest");
    assert_eq!(names(&global), ["sweep", "commission", "robustness"]);
    for v in &global {
        let required = v["required"].as_array().unwrap();
        assert!(
            required.contains(&json!("job")) && required.contains(&json!("scenario")),
            "{v}"
        );
        assert_eq!(v["additionalProperties"], false, "{v}");
    }
    let session = jobs("SessionTuningJobRequest");
    assert_eq!(names(&session), ["sweep", "robustness"]);
    assert!(session[0]["properties"].get("base").is_none());
    assert!(session[0]["properties"].get("scenario").is_none());
    let body =
        "/paths/~1api~1v1~1tuning~1jobs/post/requestBody/content/application~1json/schema/$ref";
    assert_eq!(
        doc.pointer(body),
        Some(&json!("#/components/schemas/TuningJobRequest"))
    );
}
