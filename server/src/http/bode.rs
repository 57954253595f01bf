//! `GET /api/v1/sessions/{id}/bode?points=N` (added by the web helper for the
//! wizard's step 1): Bode data of the linearised drive H1(s) per direction at
//! the critical position (SPEC §3.9) and of the open loop with the
//! automatically designed PI benchmark, from `sim_core::linear::analyze`.

use axum::Json;
use axum::extract::State;
use serde::Deserialize;
use serde_json::{Value, json};
use sim_core::Scenario;
use sim_core::linear::report::{AnalysisRequest, analyze};
use utoipa::IntoParams;

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiPath, ApiQuery};
use super::simulate::{batch, validated_for_batch};
use crate::sessions;
use crate::state::AppState;

/// Number of frequencies.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct BodeQuery {
    /// Points on the log-spaced frequency grid, 10 … 1000 (default 120).
    #[param(minimum = 10, maximum = 1000)]
    pub points: Option<usize>,
}

/// Bode data of H1 and of the PI-benchmark loop at the critical position.
#[utoipa::path(get, path = "/sessions/{id}/bode", tag = "wizard", params(BodeQuery),
    responses((status = 200, description = "{critical_position_m, controller, bode: {h1_positive, h1_negative, loop_positive, loop_negative}}", body = Object),
              (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn bode(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<BodeQuery>,
) -> Result<Json<Value>, ApiError> {
    let points = q.points.unwrap_or(120);
    if !(10..=1000).contains(&points) {
        return Err(
            ApiError::bad_request("invalid_query", "points must be 10 … 1000").field("points"),
        );
    }
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let out = batch(&state, move || bode_of(&scenario, points)).await?;
    Ok(Json(out))
}

/// Two passes: the first designs the benchmark PI, the second evaluates the
/// loop with it (a non-linear session controller has no loop of its own).
fn bode_of(sc: &Scenario, points: usize) -> Result<Value, String> {
    let req = |controller, bode_points| AnalysisRequest {
        plant: &sc.plant,
        controller,
        position_m: sc.sim.initial_position_m,
        control_period_s: sc.sim.control_period_s,
        bode_points,
    };
    let first = analyze(&req(&sc.controller, 0)).map_err(|e| e.to_string())?;
    let pi = first.benchmark_pi.pi_config();
    let report = analyze(&req(&pi, points)).map_err(|e| e.to_string())?;
    Ok(json!({
        "critical_position_m": report.critical_position_m,
        "controller": serde_json::to_value(&pi).map_err(|e| e.to_string())?,
        "bode": serde_json::to_value(&report.bode).map_err(|e| e.to_string())?,
    }))
}
