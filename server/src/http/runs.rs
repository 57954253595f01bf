//! Batch runs attached to a session: `evaluate` (one pass of the program
//! with the current parameters) and `verify` (M-STA against the automatically
//! designed PI benchmark on the same program). Results go to the log.

use axum::Json;
use axum::extract::State;
use serde::Serialize;
use utoipa::ToSchema;

use super::error::{ApiError, ErrorBody};
use super::extract::ApiPath;
use super::simulate::{batch, validated_for_batch};
use crate::engine;
use crate::log::{self, LogEvent};
use crate::sessions;
use crate::state::AppState;

/// Result of an evaluation, as logged.
#[derive(Debug, Serialize, ToSchema)]
pub struct Evaluation {
    /// The parameter set that produced the metrics.
    pub param_set: i64,
    /// The controller that ran: the session's, validated (every field,
    /// defaults filled in).
    pub controller: sim_core::control::ControllerConfig,
    pub metrics: sim_core::metrics::Metrics,
}

/// Run the program once with the current parameters; logs an `evaluation`.
#[utoipa::path(post, path = "/sessions/{id}/evaluate", tag = "wizard",
    responses((status = 200, body = Evaluation), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn evaluate(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<Evaluation>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let controller = scenario.controller.clone();
    let run = batch(&state, move || engine::run_batch(&scenario, 1, 0)).await?;
    let entry = LogEvent::Evaluation(log::Evaluated {
        controller: controller.clone(),
        metrics: run.metrics.clone(),
    });
    if !state
        .store
        .append_log(rec.id, rec.param_set, vec![entry])
        .await?
    {
        return Err(ApiError::not_found("session"));
    }
    Ok(Json(Evaluation {
        param_set: rec.param_set,
        controller,
        metrics: run.metrics,
    }))
}

/// Run the M-STA (the session's controller) and the automatically designed
/// PI benchmark on the same program; logs a `verify` entry.
#[utoipa::path(post, path = "/sessions/{id}/verify", tag = "wizard",
    responses((status = 200, body = engine::VerifyResponse),
              (status = 404, body = ErrorBody), (status = 422, body = ErrorBody),
              (status = 429, body = ErrorBody)))]
pub async fn verify(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<engine::VerifyResponse>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let mut verification = batch(&state, move || engine::verify(&scenario)).await?;
    verification.summary.param_set = Some(rec.param_set);
    let result = verification.to_response();
    // The log keeps the comparison, not the traces (they are for the page).
    let entry = LogEvent::Verify(Box::new(verification.summary));
    if !state
        .store
        .append_log(rec.id, rec.param_set, vec![entry])
        .await?
    {
        return Err(ApiError::not_found("session"));
    }
    Ok(Json(result))
}
