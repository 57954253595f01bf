//! `GET /api/v1/sessions/{id}/bode?points=N` (added by the web helper for the
//! wizard's step 1): Bode data of the linearised drive H1(s) per direction at
//! the critical position (SPEC §3.9) and of the open loop with the
//! automatically designed PI benchmark, from `sim_core::linear::analyze`.

use axum::Json;
use axum::extract::State;
use serde::{Deserialize, Serialize};
use sim_core::Scenario;
use sim_core::control::ControllerConfig;
use sim_core::linear::report::{AnalysisRequest, BodeReport, analyze};
use utoipa::{IntoParams, ToSchema};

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
    responses((status = 200, body = BodeView),
              (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn bode(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<BodeQuery>,
) -> Result<Json<BodeView>, ApiError> {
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

/// Bode data at the critical position with the controller it was computed for.
#[derive(Debug, Serialize, ToSchema)]
pub struct BodeView {
    pub critical_position_m: f64,
    /// The automatically designed PI benchmark of the loop curves.
    pub controller: ControllerConfig,
    pub bode: Option<BodeReport>,
}

/// Two passes: the first designs the benchmark PI, the second evaluates the
/// loop with it (a non-linear session controller has no loop of its own).
fn bode_of(sc: &Scenario, points: usize) -> Result<BodeView, crate::engine::EngineError> {
    let req = |controller, bode_points| AnalysisRequest {
        plant: &sc.plant,
        controller,
        position_m: sc.sim.initial_position_m,
        control_period_s: sc.sim.control_period_s,
        bode_points,
    };
    let first = analyze(&req(&sc.controller, 0))?;
    let pi = first.benchmark_pi.pi_config();
    let report = analyze(&req(&pi, points))?;
    Ok(BodeView {
        critical_position_m: report.critical_position_m,
        controller: pi,
        bode: report.bode,
    })
}
