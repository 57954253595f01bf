//! `POST /api/v1/simulate`: stateless batch run of a scenario (SPEC §7.1),
//! metrics plus trace as JSON or CSV. CPU-bound work runs under
//! `spawn_blocking`, at most `--max-batch` at a time (429 beyond).

use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::metrics::Metrics;
use sim_core::{Sample, Scenario};
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiJson, ApiQuery};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cancel::{self, CancelOnDrop};
use crate::engine;
use crate::state::AppState;

/// Options of a batch run.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SimulateQuery {
    /// `json` (default) or `csv` (the trace as CSV; metrics in the `X-Hydrotune-Metrics` header).
    #[param(pattern = "^(json|csv)$")]
    pub format: Option<String>,
    /// Include the trace (default true).
    pub trace: Option<bool>,
    /// Keep every n-th control sample (default: as needed to stay within --max-trace-points).
    pub decimate: Option<usize>,
}

/// Result of `POST /api/v1/simulate` as JSON.
#[derive(Debug, Serialize, ToSchema)]
pub struct SimulateResult {
    /// SPEC §6 metrics of the run.
    pub metrics: Metrics,
    /// Trace, column-major (`Sample::COLUMNS`: SPEC §7 names plus v_m_s,
    /// v_ref_m_s, gain_true_m_s); absent with `trace=false`.
    pub trace: Option<crate::engine::TraceColumns>,
    /// Control samples between two trace rows.
    pub decimate: usize,
    /// Metrics per pass of the reference program.
    pub cycles: Vec<Metrics>,
    /// True if --max-trace-points cut the trace short.
    pub trace_truncated: bool,
}

/// Simulate a scenario once.
#[utoipa::path(post, path = "/simulate", tag = "simulate", params(SimulateQuery),
    request_body(content = sim_core::scenario::raw::RawScenario, description = "SPEC §7 scenario document (JSON Schema at /api/v1/schema/scenario.json)"),
    responses((status = 200, description = "metrics and trace; with format=csv or Accept: text/csv the trace as CSV",
               content((SimulateResult = "application/json"), (String = "text/csv"))),
              (status = 400, body = ErrorBody, description = "format is neither json nor csv"),
              (status = 413, body = ErrorBody),
              (status = 422, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn simulate(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<SimulateQuery>,
    headers: HeaderMap,
    ApiJson(doc): ApiJson<Value>,
) -> Result<Response, ApiError> {
    let csv = wants_csv(q.format.as_deref(), &headers)?;
    let scenario = validated_for_batch(&state, &doc, "")?;
    let decimate = trace_decimation(&state, &scenario, q.decimate);
    let keep = if q.trace == Some(false) && !csv {
        0
    } else {
        state.config.limits.max_trace_points
    };
    let run = batch(&state, move || engine::run_batch(&scenario, decimate, keep)).await?;
    if csv {
        return Ok(csv_response(&run.metrics, &run.trace));
    }
    let body = SimulateResult {
        metrics: run.metrics,
        cycles: run.cycles,
        trace: (keep > 0).then(|| crate::engine::trace_columns(&run.trace)),
        decimate,
        trace_truncated: run.trace_truncated,
    };
    Ok(Json(body).into_response())
}

fn wants_csv(format: Option<&str>, headers: &HeaderMap) -> Result<bool, ApiError> {
    match format {
        Some("csv") => Ok(true),
        Some("json") => Ok(false),
        Some(other) => Err(ApiError::bad_request(
            "invalid_format",
            format!("format must be json or csv, not {other}"),
        )
        .field("format")),
        None => Ok(headers
            .get(header::ACCEPT)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|a| a.contains("text/csv"))),
    }
}

/// Validate a scenario and enforce the batch cost model (--max-sim-duration-s,
/// --max-sim-steps: `engine::validate_for_batch`).
pub fn validated_for_batch(
    state: &AppState,
    doc: &(impl engine::Document + ?Sized),
    prefix: &str,
) -> Result<Scenario, ApiError> {
    let limits = &state.config.limits;
    let limits = engine::BatchLimits {
        max_duration_s: limits.max_sim_duration_s,
        max_steps: limits.max_sim_steps,
    };
    Ok(engine::validate_for_batch(
        doc,
        state.resolver.as_ref(),
        limits,
        prefix,
    )?)
}

fn trace_decimation(state: &AppState, sc: &Scenario, asked: Option<usize>) -> usize {
    let steps = sc.sim.steps();
    let max = state.config.limits.max_trace_points.max(1);
    let needed = steps.div_ceil(max);
    asked.unwrap_or(1).max(needed).max(1)
}

/// Run CPU-bound work on the blocking pool under the batch semaphore; its
/// error is answered as `http/error.rs` maps it.
pub async fn batch<T, E, F>(state: &AppState, f: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    E: Send + 'static,
    ApiError: From<E>,
    F: FnOnce() -> Result<T, E> + Send + 'static,
{
    let permit = state.batch.clone().try_acquire_owned().map_err(|_| {
        ApiError::too_busy("all batch-run slots are busy (--max-batch); retry shortly")
    })?;
    // Dropping this future (the client went away) or a shutdown sets the
    // flag; the run checks it cooperatively and frees its slot promptly.
    let flag = Arc::new(AtomicBool::new(false));
    let _cancel_on_drop = CancelOnDrop(flag.clone());
    let worker_flag = flag.clone();
    let work = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        cancel::scoped(worker_flag, f)
    });
    let mut shutdown = state.shutdown.clone();
    let out = tokio::select! {
        out = work => out.map_err(ApiError::internal)?,
        _ = shutdown.wait_for(|s| *s) => {
            flag.store(true, Ordering::Relaxed);
            return Err(ApiError::unavailable(super::error::CANCELLED_BY_SHUTDOWN));
        }
    };
    Ok(out?)
}

/// The trace as the CLI's `--trace x.csv` writes it (`trace_out`: the
/// same bytes as the per-value `format!` + `join` this used before, without
/// an allocation per value, issue #14).
fn csv_response(metrics: &impl Serialize, trace: &[Sample]) -> Response {
    let mut out = Vec::with_capacity(trace.len() * 160);
    // Writing into a Vec cannot fail.
    let _ = crate::trace_out::write_csv(&mut out, trace);
    let mut resp = (
        StatusCode::OK,
        [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
        out,
    )
        .into_response();
    let header = serde_json::to_string(metrics).unwrap_or_default();
    if let Ok(v) = axum::http::HeaderValue::from_str(&header) {
        resp.headers_mut().insert("x-hydrotune-metrics", v);
    }
    resp
}

#[cfg(test)]
mod csv_tests {
    use super::*;

    /// The formatting `csv_response` used before issue #14, the oracle.
    fn old_csv(trace: &[Sample]) -> String {
        let mut out = Sample::COLUMNS.join(",");
        out.push('\n');
        for s in trace {
            let line: Vec<String> = s.values().iter().map(|v| format!("{v}")).collect();
            out.push_str(&line.join(","));
            out.push('\n');
        }
        out
    }

    /// Byte for byte the old body on real runs (TC3 PI, TC1 M-STA: every
    /// sample, pressures, spool, gains, the cavitation floor's negatives).
    #[tokio::test]
    async fn csv_body_is_byte_identical_to_the_old_formatting() {
        for name in ["axis3_tc3", "axis2_tc1_msta"] {
            let doc = sim_core::presets::scenario_document(name).expect("preset");
            let sc = Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid");
            let opts = sim_core::RunOptions {
                trace_every: 1,
                max_samples: usize::MAX,
            };
            let trace = sim_core::run(&sc, &opts).expect("run").trace;
            let resp = csv_response(&Value::Null, &trace);
            let body = axum::body::to_bytes(resp.into_body(), usize::MAX)
                .await
                .expect("body");
            assert!(body.len() > 1_000_000, "{name}: {} bytes", body.len());
            assert!(body == old_csv(&trace).as_bytes(), "{name}: CSV differs");
        }
    }
}
