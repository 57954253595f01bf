//! REST handlers of `/api/v1/sessions…`: CRUD, wizard moves, step guidance,
//! commissioning log, batch evaluation and verification.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::control::ControllerConfig;
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiJson, ApiPath, ApiQuery};
use crate::sessions::{self, ChangeSource, SessionPatch};
use crate::state::AppState;
use crate::store::{LogEntry, LogOrder, SessionRecord, SessionScenario};
use crate::wizard::{Need, WizardStep};

/// Body of `POST /api/v1/sessions`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSession {
    pub name: String,
    /// SPEC §7 scenario document (JSON Schema at `/api/v1/schema/scenario.json`).
    #[schema(value_type = sim_core::scenario::raw::RawScenario)]
    pub scenario: Value,
    /// Live speed-up (default 1 = real time).
    pub speed: Option<f64>,
}

/// The live simulation of a session.
#[derive(Debug, Serialize, ToSchema)]
pub struct LiveView {
    /// `idle`, `starting`, `running`, `stopped` or `failed`.
    pub state: String,
    pub viewers: usize,
    pub sim_time_s: f64,
    pub cycles: u64,
    pub realtime_factor: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// A session as the API shows it.
#[derive(Debug, Serialize, ToSchema)]
pub struct SessionView {
    pub id: String,
    pub name: String,
    #[schema(value_type = sim_core::scenario::raw::RawScenario)]
    pub scenario: SessionScenario,
    /// The scenario's controller section (convenience copy).
    // Null only for a stored scenario that no longer reads as a document.
    #[schema(value_type = sim_core::control::ControllerConfig)]
    pub controller: Option<ControllerConfig>,
    /// Id of the controller parameter set in force.
    pub param_set: i64,
    pub wizard_step: String,
    pub speed: f64,
    pub revision: i64,
    pub created_ms: i64,
    pub updated_ms: i64,
    pub live: LiveView,
}

/// A session in a listing.
#[derive(Debug, Serialize, ToSchema)]
pub struct SessionSummary {
    pub id: String,
    pub name: String,
    pub wizard_step: String,
    pub param_set: i64,
    pub revision: i64,
    pub created_ms: i64,
    pub updated_ms: i64,
    pub live: LiveView,
}

fn live_view(state: &AppState, id: &str) -> LiveView {
    match state.live.get(id) {
        Some(h) => {
            let s = h.status();
            let name = serde_json::to_value(s.state).ok();
            LiveView {
                state: name
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                viewers: s.viewers,
                sim_time_s: s.sim_time_s,
                cycles: s.cycles,
                realtime_factor: s.realtime_factor,
                message: s.message(),
            }
        }
        None => LiveView {
            state: "idle".into(),
            viewers: 0,
            sim_time_s: 0.0,
            cycles: 0,
            realtime_factor: 0.0,
            message: None,
        },
    }
}

pub fn view(state: &AppState, r: SessionRecord) -> SessionView {
    SessionView {
        live: live_view(state, &r.id),
        controller: r.scenario.controller().cloned(),
        id: r.id,
        name: r.name,
        scenario: r.scenario,
        param_set: r.param_set,
        wizard_step: r.wizard_step,
        speed: r.speed,
        revision: r.revision,
        created_ms: r.created_ms,
        updated_ms: r.updated_ms,
    }
}

/// Create a session.
#[utoipa::path(post, path = "/sessions", tag = "sessions", request_body = CreateSession,
    responses((status = 201, body = SessionView), (status = 409, body = ErrorBody, description = "session limit"),
              (status = 422, body = ErrorBody, description = "invalid scenario (field names the JSON path)")))]
pub async fn create(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CreateSession>,
) -> Result<impl IntoResponse, ApiError> {
    let rec = sessions::create(&state, &body.name, body.scenario, body.speed).await?;
    Ok((StatusCode::CREATED, Json(view(&state, rec))))
}

/// Paging of the session list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ListQuery {
    /// At most this many sessions (default 500, max 1000), oldest first.
    pub limit: Option<i64>,
    /// Skip this many (default 0).
    pub offset: Option<i64>,
}

/// List sessions (summaries only: the stored scenarios are not read).
#[utoipa::path(get, path = "/sessions", tag = "sessions", params(ListQuery),
    responses((status = 200, body = Vec<SessionSummary>)))]
pub async fn list(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<ListQuery>,
) -> Result<Json<Vec<SessionSummary>>, ApiError> {
    let limit = q.limit.unwrap_or(500).clamp(1, 1000);
    let offset = q.offset.unwrap_or(0).max(0);
    let all = state.store.list_sessions(limit, offset).await?;
    let out = all
        .into_iter()
        .map(|r| SessionSummary {
            live: live_view(&state, &r.id),
            id: r.id,
            name: r.name,
            wizard_step: r.wizard_step,
            param_set: r.param_set,
            revision: r.revision,
            created_ms: r.created_ms,
            updated_ms: r.updated_ms,
        })
        .collect();
    Ok(Json(out))
}

/// One session.
#[utoipa::path(get, path = "/sessions/{id}", tag = "sessions",
    responses((status = 200, body = SessionView), (status = 404, body = ErrorBody)))]
pub async fn get(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<SessionView>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    Ok(Json(view(&state, rec)))
}

/// Change name, scenario, controller, speed or wizard step.
#[utoipa::path(patch, path = "/sessions/{id}", tag = "sessions", request_body = SessionPatch,
    responses((status = 200, body = SessionView), (status = 404, body = ErrorBody),
              (status = 409, body = ErrorBody, description = "revision mismatch or wizard step incomplete"),
              (status = 422, body = ErrorBody)))]
pub async fn patch(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiJson(p): ApiJson<SessionPatch>,
) -> Result<Json<SessionView>, ApiError> {
    let rec = sessions::patch(&state, &id, p, ChangeSource::Rest).await?;
    Ok(Json(view(&state, rec)))
}

/// Delete a session (and its log).
#[utoipa::path(delete, path = "/sessions/{id}", tag = "sessions",
    responses((status = 204), (status = 404, body = ErrorBody)))]
pub async fn delete(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<StatusCode, ApiError> {
    sessions::delete(&state, &id).await?;
    Ok(StatusCode::NO_CONTENT)
}

/// Advance the wizard one step (409 names what is missing).
#[utoipa::path(post, path = "/sessions/{id}/wizard/next", tag = "wizard",
    responses((status = 200, body = SessionView), (status = 409, body = ErrorBody)))]
pub async fn wizard_next(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<SessionView>, ApiError> {
    let rec = sessions::wizard_move(&state, &id, true).await?;
    Ok(Json(view(&state, rec)))
}

/// Go back one wizard step.
#[utoipa::path(post, path = "/sessions/{id}/wizard/back", tag = "wizard",
    responses((status = 200, body = SessionView), (status = 409, body = ErrorBody)))]
pub async fn wizard_back(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<SessionView>, ApiError> {
    let rec = sessions::wizard_move(&state, &id, false).await?;
    Ok(Json(view(&state, rec)))
}

/// The current step: guidance, what it still needs, derived numbers.
#[derive(Debug, Serialize, ToSchema)]
pub struct StepView {
    pub step: String,
    pub index: usize,
    pub steps: Vec<&'static str>,
    pub title: &'static str,
    pub guidance: &'static str,
    /// Requirements for `wizard/next`.
    pub needs: Vec<Need>,
    // As in `SessionView`.
    #[schema(value_type = sim_core::control::ControllerConfig)]
    pub controller: Option<ControllerConfig>,
    /// Derived numbers (μ, σ, K̂_vA, Ĝ range, linear model, PI design, warnings).
    pub derived: crate::engine::Derived,
}

/// Guidance and derived numbers of the session's current step.
#[utoipa::path(get, path = "/sessions/{id}/step", tag = "wizard",
    responses((status = 200, body = StepView), (status = 404, body = ErrorBody)))]
pub async fn step(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<StepView>, ApiError> {
    let resolver = state.resolver.clone();
    let (rec, needs) = state
        .store
        .call(move |conn| {
            let tx = conn.transaction()?;
            let Some(rec) = crate::store::sessions::load(&tx, &id)? else {
                return Ok(None);
            };
            Ok(Some((
                rec.clone(),
                sessions::needs(&tx, &rec, resolver.as_ref()),
            )))
        })
        .await?
        .ok_or_else(|| ApiError::not_found("session"))?;
    let needs = needs?;
    let derived = derived(&state, &rec.scenario).await?;
    let here = sessions::step_of(&rec);
    let (title, guidance) = here.guidance();
    Ok(Json(StepView {
        index: here.index(),
        steps: WizardStep::slugs(),
        controller: rec.scenario.controller().cloned(),
        step: rec.wizard_step,
        title,
        guidance,
        needs,
        derived,
    }))
}

/// Paging and filtering of the commissioning log.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct LogQuery {
    /// Only entries with `seq` greater than this (the next page of an
    /// oldest-first read: the `X-Hydrotune-Next-After` header).
    pub after: Option<i64>,
    /// Only entries with `seq` less than this (the next page of a
    /// newest-first read: the `X-Hydrotune-Next-Before` header).
    pub before: Option<i64>,
    /// At most this many entries (default 1000, max 10000); a page also
    /// ends before its entries' JSON passes --max-log-page-bytes.
    pub limit: Option<i64>,
    /// Only entries of these kinds (comma-separated, e.g. `controller,evaluation`).
    pub kind: Option<String>,
    /// `true`: the newest `limit` entries, newest first (default false:
    /// oldest first).
    pub newest_first: Option<bool>,
}

/// The append-only commissioning log, one page at a time: when more
/// entries follow, the response carries `X-Hydrotune-Next-After` (oldest
/// first) or `X-Hydrotune-Next-Before` (newest first) with the cursor.
#[utoipa::path(get, path = "/sessions/{id}/log", tag = "sessions", params(LogQuery),
    responses((status = 200, body = Vec<LogEntry>,
               headers(("x-hydrotune-next-after" = i64, description = "more entries: pass as `after`"),
                       ("x-hydrotune-next-before" = i64, description = "more entries (newest_first): pass as `before`"))),
              (status = 404, body = ErrorBody)))]
pub async fn log(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<LogQuery>,
) -> Result<Response, ApiError> {
    sessions::get(&state, &id).await?;
    let limit = q.limit.unwrap_or(1000).clamp(1, 10_000);
    let newest_first = q.newest_first.unwrap_or(false);
    let order = if newest_first {
        LogOrder::NewestFirst
    } else {
        LogOrder::OldestFirst
    };
    let kinds: Vec<String> = q
        .kind
        .as_deref()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .filter(|k| !k.is_empty())
        .take(32)
        .map(str::to_string)
        .collect();
    let page = state
        .store
        .read_log_page(
            id,
            (q.after.unwrap_or(0), q.before),
            limit,
            kinds,
            order,
            state.config.limits.max_log_page_bytes,
        )
        .await?;
    let mut resp = Json(page.entries).into_response();
    if let Some(next) = page.next {
        let name = if newest_first {
            "x-hydrotune-next-before"
        } else {
            "x-hydrotune-next-after"
        };
        resp.headers_mut().insert(name, next.into());
    }
    Ok(resp)
}

/// Cached [`crate::engine::derived`], computed under the batch semaphore
/// (it is CPU-bound; waiting here is better than a 429 for a page view).
async fn derived(
    state: &AppState,
    doc: &SessionScenario,
) -> Result<crate::engine::Derived, ApiError> {
    const MAX_CACHED: usize = 64;
    let key = serde_json::to_string(doc).map_err(ApiError::internal)?;
    // Std mutex: plain map access, never held across an await (STYLE 5).
    let lock = || {
        state
            .derived_cache
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    };
    if let Some(v) = lock().get(&key) {
        return Ok(v.clone());
    }
    let permit = state
        .batch
        .clone()
        .acquire_owned()
        .await
        .map_err(ApiError::internal)?;
    let (st, d) = (state.clone(), doc.clone());
    let value = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        crate::engine::derived(&d, st.resolver.as_ref(), &st.user_catalog.catalog())
    })
    .await
    .map_err(ApiError::internal)?;
    let mut cache = lock();
    if cache.len() >= MAX_CACHED {
        cache.clear();
    }
    cache.insert(key, value.clone());
    Ok(value)
}

#[cfg(test)]
mod tests {
    //! Issue #16: a session holds its scenario and controller as typed
    //! values; the wire form is what was sent (plus the controller's
    //! defaults), and rows an older version wrote still read.
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use serde_json::{Value, json};

    use super::super::tests::{call, post, state};
    use crate::state::AppState;

    fn get(uri: &str) -> Request<Body> {
        Request::get(uri).body(Body::empty()).unwrap()
    }

    fn patch(uri: &str, body: &Value) -> Request<Body> {
        Request::patch(uri)
            .header("content-type", "application/json")
            .body(Body::from(body.to_string()))
            .unwrap()
    }

    /// Every leaf of `sent` is in `echo` at the same path, numbers equal
    /// as numbers (1 and 1.0 are one value); `echo` may hold more.
    fn holds(echo: &Value, sent: &Value, path: &str) -> Result<(), String> {
        match (sent, echo) {
            (Value::Object(s), Value::Object(e)) => s.iter().try_for_each(|(k, v)| {
                let at = format!("{path}.{k}");
                match (v, e.get(k)) {
                    (Value::Null, None) => Ok(()),
                    (_, None) => Err(format!("{at} lost")),
                    (v, Some(got)) => holds(got, v, &at),
                }
            }),
            (Value::Array(s), Value::Array(e)) if s.len() == e.len() => s
                .iter()
                .zip(e)
                .enumerate()
                .try_for_each(|(i, (v, got))| holds(got, v, &format!("{path}[{i}]"))),
            (Value::Number(s), Value::Number(e)) if s.as_f64() == e.as_f64() => Ok(()),
            (s, e) if s == e => Ok(()),
            (s, e) => Err(format!("{path}: sent {s}, echoed {e}")),
        }
    }

    /// A catalogue valve, a given start and no `events` or `sim` sections.
    fn sent_document() -> Value {
        let mut doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
        doc["axis"]["valve"] = json!({"catalog_id": "rexroth-4wrte-10-v1-100l"});
        doc["controller"] = json!({"kind": "msta", "gamma_bar": 4, "delta": 8});
        let obj = doc.as_object_mut().unwrap();
        obj.remove("events");
        obj.remove("sim");
        doc
    }

    async fn create(s: &AppState, doc: &Value) -> (String, Value) {
        let body = json!({"name": "typed", "scenario": doc});
        let (st, v) = call(s, post("/api/v1/sessions", &body)).await;
        assert_eq!(st, StatusCode::CREATED, "{v}");
        (v["id"].as_str().unwrap().to_string(), v)
    }

    #[tokio::test]
    async fn the_stored_scenario_echoes_what_was_sent_with_the_controllers_defaults() {
        let s = state();
        let doc = sent_document();
        let (id, created) = create(&s, &doc).await;
        let (st, got) = call(&s, get(&format!("/api/v1/sessions/{id}"))).await;
        assert_eq!(st, StatusCode::OK);
        assert_eq!(got["scenario"], created["scenario"]);
        holds(&got["scenario"], &doc, "scenario").unwrap();
        assert_eq!(
            got["scenario"]["axis"]["valve"],
            json!({"catalog_id": "rexroth-4wrte-10-v1-100l"}),
            "the catalogue reference is kept, not resolved"
        );
        let controller = json!({"kind": "msta", "gamma_bar": 4.0, "delta": 8.0,
            "integral_window_m": 0.0, "error_unit_m": 0.001, "compensator": "agc"});
        assert_eq!(got["controller"], controller);
        assert_eq!(got["scenario"]["controller"], controller);
        // What was sent again is no change (1 and 1.0, absent and default
        // sections are the same document).
        let uri = format!("/api/v1/sessions/{id}");
        let (st, again) = call(&s, patch(&uri, &json!({"scenario": doc}))).await;
        assert_eq!(st, StatusCode::OK, "{again}");
        assert_eq!(again["revision"], got["revision"]);
        let (_, log) = call(&s, get(&format!("{uri}/log"))).await;
        assert_eq!(log[0]["kind"], "created");
        assert_eq!(log[0]["data"]["controller"], controller);
    }

    #[tokio::test]
    async fn a_controller_is_read_into_its_type_and_errors_name_the_field() {
        let s = state();
        let (id, _) = create(&s, &sent_document()).await;
        let uri = format!("/api/v1/sessions/{id}");
        let c = json!({"kind": "sta", "c_bar": 2});
        let (st, v) = call(&s, patch(&uri, &json!({"controller": c}))).await;
        assert_eq!(st, StatusCode::OK, "{v}");
        let typed = json!({"kind": "sta", "c_bar": 2.0, "compensator": "agc"});
        assert_eq!(v["controller"], typed);
        let (_, log) = call(&s, get(&format!("{uri}/log?kind=controller"))).await;
        assert_eq!(log[0]["data"]["controller"], v["controller"]);
        for (bad, field, words) in [
            (
                json!({"kind": "sta", "c_bar": 2, "zz": 1}),
                "controller",
                "unknown field `zz`",
            ),
            (
                json!({"kind": "sta", "c_bar": -2}),
                "controller.c_bar",
                "must be",
            ),
            (
                json!({"kind": "nope"}),
                "controller.kind",
                "unknown variant `nope`",
            ),
            (json!(7), "controller", "invalid type"),
        ] {
            let (st, e) = call(&s, patch(&uri, &json!({"controller": bad}))).await;
            assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {e}");
            assert_eq!(
                (e["code"].as_str(), e["field"].as_str()),
                (Some("invalid_scenario"), Some(field)),
                "{e}"
            );
            assert!(e["message"].as_str().unwrap().contains(words), "{e}");
        }
        let (_, after) = call(&s, get(&uri)).await;
        assert_eq!(
            after["revision"], v["revision"],
            "a refused change changes nothing"
        );
    }

    async fn set_stored(s: &AppState, id: &str, text: &str) {
        let (id, text) = (id.to_string(), text.to_string());
        s.store
            .call(move |conn| {
                conn.execute(
                    "UPDATE sessions SET scenario = ?1 WHERE id = ?2",
                    rusqlite::params![text, id],
                )?;
                Ok(())
            })
            .await
            .unwrap();
    }

    /// A row an earlier version wrote (keys sorted, integers as integers)
    /// reads as the document it is.
    #[tokio::test]
    async fn an_old_row_reads_as_its_document() {
        let s = state();
        let (id, v) = create(&s, &sent_document()).await;
        let mut old = sent_document();
        old["controller"] = json!({"delta": 8, "gamma_bar": 4, "kind": "msta"});
        set_stored(&s, &id, &old.to_string()).await;
        let uri = format!("/api/v1/sessions/{id}");
        let (st, got) = call(&s, get(&uri)).await;
        assert_eq!(st, StatusCode::OK);
        assert_eq!(got["scenario"], v["scenario"]);
        let (st, step) = call(&s, get(&format!("{uri}/step"))).await;
        assert_eq!(st, StatusCode::OK, "{step}");
        assert!(step["derived"]["mu"].is_number(), "{step}");
    }

    /// A row that no longer reads as a document (a field since removed) is
    /// shown as stored, its validation names the field, and a new scenario
    /// or controller can still be set.
    #[tokio::test]
    async fn an_old_row_that_no_longer_reads_is_shown_and_can_be_replaced() {
        let s = state();
        let (id, _) = create(&s, &sent_document()).await;
        let mut old = sent_document();
        old["axis"]["retired_knob"] = json!(1);
        old["controller"] = json!({"kind": "msta", "gamma_bar": "4"});
        set_stored(&s, &id, &old.to_string()).await;
        let uri = format!("/api/v1/sessions/{id}");
        let (st, got) = call(&s, get(&uri)).await;
        assert_eq!(st, StatusCode::OK, "{got}");
        assert_eq!((&got["scenario"], &got["controller"]), (&old, &Value::Null));
        let (st, step) = call(&s, get(&format!("{uri}/step"))).await;
        assert_eq!(st, StatusCode::OK, "{step}");
        assert_eq!(
            step["derived"]["error"]["field"], "axis.retired_knob",
            "{step}"
        );
        let (st, e) = call(&s, post(&format!("{uri}/evaluate"), &json!({}))).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
        // Setting the controller does not mend the axis …
        let c = json!({"kind": "sta", "c_bar": 2});
        let (st, e) = call(&s, patch(&uri, &json!({"controller": c}))).await;
        assert_eq!(
            (st, e["field"].as_str()),
            (StatusCode::UNPROCESSABLE_ENTITY, Some("axis.retired_knob")),
            "{e}"
        );
        // … a new scenario does.
        let (st, v) = call(&s, patch(&uri, &json!({"scenario": sent_document()}))).await;
        assert_eq!(st, StatusCode::OK, "{v}");
        assert_eq!(v["controller"]["gamma_bar"], 4.0);
        // An old row whose only fault is its controller is mended by a controller.
        let mut old = sent_document();
        old["controller"] = json!({"kind": "msta", "gamma_bar": "4"});
        set_stored(&s, &id, &old.to_string()).await;
        let (st, v) = call(&s, patch(&uri, &json!({"controller": c}))).await;
        assert_eq!(st, StatusCode::OK, "{v}");
        assert_eq!(v["controller"]["c_bar"], 2.0);
        assert_eq!(
            v["scenario"]["axis"]["valve"]["catalog_id"],
            "rexroth-4wrte-10-v1-100l"
        );
    }
}
