//! `POST /api/v1/scenario/check`: the axis setup's as-you-type check
//! (issue #11). Validates a scenario document without running it and
//! answers with the program as the simulation will run it (each move's
//! duration, the start and the run's duration) and the axis limits
//! (capacity per direction, pressure ratings, the blocking warning).

use axum::Json;
use axum::extract::State;
use serde::Serialize;
use serde_json::Value;
use sim_core::Scenario;
use sim_core::scenario::raw::RawScenario;
use utoipa::ToSchema;

use super::error::ErrorBody;
use super::extract::ApiJson;
use crate::axis_check::{self, AxisLimits};
use crate::state::AppState;

/// Result of a check; `error` and `limits` exclude each other.
#[derive(Debug, Serialize, ToSchema)]
pub struct CheckResult {
    pub valid: bool,
    /// The first validation error: JSON path and message.
    pub error: Option<sim_core::ScenarioError>,
    /// The program as simulated: start_m, duration_s, segments with durations.
    pub program: Option<CheckedProgram>,
    pub limits: Option<AxisLimits>,
}

/// The program as the simulation will run it.
#[derive(Debug, Serialize, ToSchema)]
pub struct CheckedProgram {
    pub start_m: f64,
    pub repeat: u32,
    /// Duration of one pass, s.
    pub pass_s: f64,
    /// Duration of the run, s.
    pub duration_s: f64,
    pub initial_position_m: f64,
    /// The segments with their durations (a `max_velocity_m_s` move resolved).
    pub segments: Vec<sim_core::reference::Segment>,
    pub stroke_m: f64,
}

/// Check a scenario document (validation, program, limits) without running it.
#[utoipa::path(post, path = "/scenario/check", tag = "simulate",
    request_body(content = serde_json::Value, description = "any JSON value: the answer says whether it is a valid scenario (schema: RawScenario, `/api/v1/schema/scenario.json`; docs/scenario.md)"),
    responses((status = 200, body = CheckResult), (status = 400, body = ErrorBody)))]
pub async fn check(
    State(state): State<AppState>,
    ApiJson(doc): ApiJson<Value>,
) -> Json<CheckResult> {
    // Any JSON is a question here; once it reads as a document, only the
    // typed form is looked at.
    let checked = RawScenario::from_value(&doc)
        .and_then(|raw| Scenario::from_raw(&raw, state.resolver.as_ref()).map(|sc| (raw, sc)));
    let (raw, sc) = match checked {
        Ok(pair) => pair,
        Err(e) => {
            return Json(CheckResult {
                valid: false,
                error: Some(e),
                program: None,
                limits: None,
            });
        }
    };
    let program = CheckedProgram {
        start_m: sc.reference.start_m,
        repeat: sc.reference.repeat,
        pass_s: sc.reference.pass_s(),
        duration_s: sc.sim.duration_s,
        initial_position_m: sc.sim.initial_position_m,
        segments: sc.reference.segments.clone(),
        stroke_m: sc.plant.cylinder.stroke_m,
    };
    Json(CheckResult {
        valid: true,
        error: None,
        program: Some(program),
        limits: Some(axis_check::check(&raw, &sc, &state.user_catalog.catalog())),
    })
}

/// A preset program in the listing.
#[derive(Debug, Serialize, ToSchema)]
pub struct ProgramSummary {
    pub name: &'static str,
    pub href: String,
}

/// Names of the preset motion programs (starting points for an own program).
#[utoipa::path(get, path = "/programs", tag = "presets", responses((status = 200, body = Vec<ProgramSummary>)))]
pub async fn programs() -> Json<Vec<ProgramSummary>> {
    Json(
        sim_core::reference::PRESETS
            .iter()
            .map(|n| ProgramSummary {
                name: n,
                href: format!("/api/v1/programs/{n}"),
            })
            .collect(),
    )
}

/// A preset program as an editable `reference` section of kind `segments`.
#[utoipa::path(get, path = "/programs/{name}", tag = "presets",
    responses((status = 200, body = sim_core::scenario::raw::RawReference), (status = 404, body = ErrorBody)))]
pub async fn program(
    axum::extract::Path(name): axum::extract::Path<String>,
) -> Result<Json<sim_core::scenario::raw::RawReference>, super::error::ApiError> {
    let p = sim_core::reference::ReferenceProgram::preset(&name)
        .ok_or_else(|| super::error::ApiError::not_found("program"))?;
    Ok(Json(sim_core::scenario::raw_segments_reference(&p)))
}
