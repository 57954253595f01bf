//! Twin against machine, identification and calibration over REST
//! (issue #12), mirroring `hydrotune compare` and `hydrotune identify` on a
//! session's axis and its stored measurements:
//!
//! - `GET  /sessions/{id}/measurements/{mid}/compare`: the session's twin
//!   replayed against the trace; metrics, fits and the overlay
//!   (measured, twin, residual per signal), decimated.
//! - `POST /sessions/{id}/identifications`: a background job
//!   (`crate::jobs::identify`; poll and cancel at `/tuning/jobs/{jid}`)
//!   whose result is logged as an `identification` entry before the job
//!   reports `done`.
//! - `GET/POST/DELETE /sessions/{id}/calibration`: the calibration in
//!   force; accept a logged identification as a new version of the axis;
//!   revert to the axis before it (`crate::calibration`).

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use sim_core::Sample;
use sim_core::identify::IdentifyOptions;
use sim_core::identify::params::Param;
use sim_core::identify::replay::{self, Comparison};
use sim_core::measured::MeasuredTrace;
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiJson, ApiPath, ApiQuery};
use super::measurements::load;
use super::sessions::{SessionView, view};
use super::simulate::{batch, validated_for_batch};
use crate::calibration::{self, CalibrationInfo, MeasurementRef};
use crate::jobs::JobStatus;
use crate::jobs::identify::{self, Traces};
use crate::sessions::{self, SessionError};
use crate::state::AppState;
use crate::store::SessionRecord;
use crate::store::measurements::MeasurementInfo;

/// Default and largest number of overlay points.
const DEFAULT_POINTS: usize = 5_000;
const MAX_POINTS: usize = 200_000;
/// Most traces one identification fits (and, separately, holds out).
pub const MAX_TRACES: usize = 4;
/// Most samples (all traces together) one identification replays: each of
/// its ~160 twin runs replays them all, so this bounds its CPU time
/// (~1.3 µs a sample: about 40 s of CPU for ten parameters at the limit).
pub const MAX_IDENTIFY_SAMPLES: usize = 200_000;

/// Query of the comparison.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CompareQuery {
    /// At most this many overlay points (every n-th sample; default 5000, max 200000).
    pub max_points: Option<usize>,
}

/// One signal of the overlay: measured, twin and residual (measured − twin), SI.
#[derive(Debug, Serialize, ToSchema)]
pub struct OverlaySignal {
    /// `x_m`, `p_a_pa`, `p_b_pa`, `p_s_pa`, `x_v` or (closed loop) `u`.
    pub signal: String,
    pub measured: Vec<f64>,
    pub twin: Vec<f64>,
    pub residual: Vec<f64>,
}

/// Twin against machine for one stored measurement.
#[derive(Debug, Serialize, ToSchema)]
pub struct CompareView {
    pub measurement: MeasurementInfo,
    /// Mode, period, SPEC §6 metrics of both traces (closed loop) and the fit per signal.
    pub comparison: Comparison,
    /// Keep-every-n of the uniform (resampled) trace used for the overlay.
    pub every: usize,
    /// Time of the overlay points, s.
    pub t_s: Vec<f64>,
    /// Measured reference (closed loop), m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_ref_m: Option<Vec<f64>>,
    /// Measured valve command (normalised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub u: Option<Vec<f64>>,
    pub signals: Vec<OverlaySignal>,
    /// The session's calibration in force (null: data-sheet twin).
    pub calibration: Option<CalibrationInfo>,
}

/// The session's twin replayed against a stored measurement.
#[utoipa::path(get, path = "/sessions/{id}/measurements/{mid}/compare", tag = "measurements",
    params(("id" = String, Path, description = "session id"), ("mid" = i64, Path, description = "measurement id"), CompareQuery),
    responses((status = 200, body = CompareView), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody, description = "the session's scenario is invalid, the trace too long (--max-sim-steps), or the replay diverged"),
              (status = 429, body = ErrorBody)))]
pub async fn compare(
    State(state): State<AppState>,
    ApiPath((id, mid)): ApiPath<(String, i64)>,
    ApiQuery(q): ApiQuery<CompareQuery>,
) -> Result<Json<CompareView>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let (info, trace) = load(&state, &id, mid).await?;
    check_samples(
        trace.len(),
        state.config.limits.max_sim_steps,
        "measurement",
    )?;
    let cmp = batch(&state, move || {
        replay::compare(&scenario, &trace).map_err(crate::engine::EngineError::from)
    })
    .await?;
    let max = q.max_points.unwrap_or(DEFAULT_POINTS).clamp(2, MAX_POINTS);
    let calibration = calibration_in_force(&state, &rec).await?;
    Ok(Json(overlay(info, cmp, max, calibration)))
}

fn check_samples(n: usize, max: usize, field: &str) -> Result<(), ApiError> {
    if n <= max {
        return Ok(());
    }
    Err(ApiError::unprocessable(
        "limit_exceeded",
        format!("{n} samples to replay; the server replays at most {max} (--max-sim-steps / identification limit)"),
    )
    .field(field))
}

fn overlay(
    measurement: MeasurementInfo,
    cmp: Comparison,
    max: usize,
    calibration: Option<CalibrationInfo>,
) -> CompareView {
    let m = &cmp.measured;
    let every = m.len().div_ceil(max).max(1);
    let pick = |v: &[f64]| v.iter().step_by(every).copied().collect::<Vec<f64>>();
    let twin_of = |f: fn(&Sample) -> f64| cmp.twin.iter().map(f).collect::<Vec<f64>>();
    let mut signals = Vec::new();
    let mut add = |name: &str, measured: Option<&Vec<f64>>, twin: Vec<f64>| {
        let Some(measured) = measured else { return };
        let residual: Vec<f64> = measured.iter().zip(&twin).map(|(a, b)| a - b).collect();
        signals.push(OverlaySignal {
            signal: name.into(),
            measured: pick(measured),
            twin: pick(&twin),
            residual: pick(&residual),
        });
    };
    add("x_m", Some(&m.x_m), twin_of(|s| s.x_m));
    add("p_a_pa", m.p_a_pa.as_ref(), twin_of(|s| s.p_a_pa));
    add("p_b_pa", m.p_b_pa.as_ref(), twin_of(|s| s.p_b_pa));
    add("p_s_pa", m.p_s_pa.as_ref(), twin_of(|s| s.p_s_pa));
    add("x_v", m.x_v.as_ref(), twin_of(|s| s.x_v));
    if cmp.mode == replay::ReplayMode::ClosedLoop {
        add("u", m.u.as_ref(), twin_of(|s| s.u));
    }
    CompareView {
        measurement,
        every,
        t_s: pick(&m.t_s),
        x_ref_m: m.x_ref_m.as_deref().map(pick),
        u: m.u.as_deref().map(pick),
        signals,
        calibration,
        comparison: cmp,
    }
}

async fn calibration_in_force(
    state: &AppState,
    rec: &SessionRecord,
) -> Result<Option<CalibrationInfo>, ApiError> {
    Ok(calibration::current(&state.store, rec).await?)
}

/// Body of `POST /sessions/{id}/identifications`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct IdentifyRequest {
    /// Measurement ids to fit (1–4).
    #[schema(min_items = 1, max_items = 4)]
    pub measurements: Vec<i64>,
    /// Measurement ids used only to judge the fit (0–4; default none: the
    /// last 30 % of each fitted trace is held out).
    #[serde(default)]
    #[schema(max_items = 4)]
    pub holdout: Vec<i64>,
    /// Parameters to identify (default all ten).
    #[serde(default)]
    #[schema(min_items = 1)]
    pub params: Option<Vec<Param>>,
}

/// Start an identification of the session's twin from stored measurements.
#[utoipa::path(post, path = "/sessions/{id}/identifications", tag = "measurements",
    params(("id" = String, Path, description = "session id")),
    request_body = IdentifyRequest,
    responses((status = 202, body = JobStatus, description = "started; poll GET /api/v1/tuning/jobs/{jid} (result: IdentificationResult), cancel with DELETE"),
              (status = 404, body = ErrorBody, description = "no such session or measurement"),
              (status = 422, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn identify(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiJson(req): ApiJson<IdentifyRequest>,
) -> Result<(StatusCode, Json<JobStatus>), ApiError> {
    check_request(&req)?;
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let (fit, fit_refs) = load_all(&state, &id, &req.measurements).await?;
    let (held, held_refs) = load_all(&state, &id, &req.holdout).await?;
    let total: usize = fit.iter().chain(&held).map(MeasuredTrace::len).sum();
    let limit = MAX_IDENTIFY_SAMPLES.min(state.config.limits.max_sim_steps);
    check_samples(total, limit, "measurements")?;
    let options = IdentifyOptions::for_params(
        req.params
            .unwrap_or_else(|| sim_core::identify::params::ALL.to_vec()),
    );
    let traces = Traces {
        fit,
        fit_refs,
        held,
        held_refs,
    };
    let status = identify::start(&state, &rec, scenario, traces, options)?;
    Ok(super::tuning::accepted(status))
}

fn check_request(req: &IdentifyRequest) -> Result<(), ApiError> {
    let bad = |m: String, f: &str| ApiError::unprocessable("invalid_request", m).field(f);
    if req.measurements.is_empty() || req.measurements.len() > MAX_TRACES {
        return Err(bad(
            format!("must list 1 … {MAX_TRACES} measurement ids"),
            "measurements",
        ));
    }
    if req.holdout.len() > MAX_TRACES {
        return Err(bad(
            format!("at most {MAX_TRACES} measurement ids"),
            "holdout",
        ));
    }
    if req.params.as_ref().is_some_and(Vec::is_empty) {
        return Err(bad(
            "name at least one parameter (or leave it out: all)".into(),
            "params",
        ));
    }
    Ok(())
}

async fn load_all(
    state: &AppState,
    id: &str,
    mids: &[i64],
) -> Result<(Vec<MeasuredTrace>, Vec<MeasurementRef>), ApiError> {
    let (mut traces, mut refs) = (Vec::new(), Vec::new());
    for &mid in mids {
        let (info, trace) = load(state, id, mid).await?;
        refs.push(MeasurementRef {
            id: info.id,
            name: info.name,
            map: info.map,
            samples: info.samples,
            duration_s: trace.duration_s(),
        });
        traces.push(trace);
    }
    Ok((traces, refs))
}

/// The calibration in force (null: the axis is not calibrated).
#[derive(Debug, Serialize, ToSchema)]
pub struct CalibrationState {
    pub calibration: Option<CalibrationInfo>,
}

/// The session's calibration in force.
#[utoipa::path(get, path = "/sessions/{id}/calibration", tag = "measurements",
    params(("id" = String, Path, description = "session id")),
    responses((status = 200, body = CalibrationState), (status = 404, body = ErrorBody)))]
pub async fn calibration_get(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<CalibrationState>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    let calibration = calibration_in_force(&state, &rec).await?;
    Ok(Json(CalibrationState { calibration }))
}

/// Body of `POST /sessions/{id}/calibration`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AcceptRequest {
    /// Log seq of the `identification` entry (`log_seq` of the job's result).
    pub identification: i64,
    /// Refuse with 409 unless the session is at this revision.
    pub revision: Option<i64>,
}

/// A session after its axis changed version.
#[derive(Debug, Serialize, ToSchema)]
pub struct CalibratedView {
    pub session: SessionView,
    /// The calibration now in force (null after a revert).
    pub calibration: Option<CalibrationInfo>,
}

/// Accept a logged identification: the calibrated twin becomes the
/// session's axis (logged `calibration`; the live simulation restarts).
#[utoipa::path(post, path = "/sessions/{id}/calibration", tag = "measurements",
    params(("id" = String, Path, description = "session id")),
    request_body = AcceptRequest,
    responses((status = 200, body = CalibratedView), (status = 404, body = ErrorBody, description = "no such session or identification"),
              (status = 409, body = ErrorBody, description = "not converged, the axis changed since, or revision mismatch")))]
pub async fn calibration_accept(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiJson(req): ApiJson<AcceptRequest>,
) -> Result<Json<CalibratedView>, ApiError> {
    let st = state.clone();
    let f: crate::store::sessions::ModifyFn<CalibrationInfo, SessionError> =
        Box::new(move |tx, rec| {
            sessions::check_revision(rec, req.revision)?;
            let (mut info, entry) = calibration::accept(tx, rec, req.identification)?;
            sessions::validate(&st, &rec.scenario, "scenario")?;
            info.t_ms = crate::store::now_ms();
            Ok((info, vec![entry]))
        });
    let (rec, mut info) = sessions::modified(state.store.modify(id, f).await?)?;
    info.seq = Some(rec.param_set);
    state
        .live
        .stop(&rec.id, crate::live::StopReason::AxisCalibrated);
    Ok(Json(CalibratedView {
        session: view(&state, rec),
        calibration: Some(info),
    }))
}

/// Query of the revert.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct RevertQuery {
    /// Refuse with 409 unless the session is at this revision.
    pub revision: Option<i64>,
}

/// Revert the newest calibration: the axis before it returns (logged
/// `calibration_reverted`; the live simulation restarts).
#[utoipa::path(delete, path = "/sessions/{id}/calibration", tag = "measurements",
    params(("id" = String, Path, description = "session id"), RevertQuery),
    responses((status = 200, body = CalibratedView), (status = 404, body = ErrorBody),
              (status = 409, body = ErrorBody, description = "nothing to revert, the axis was edited since, or revision mismatch")))]
pub async fn calibration_revert(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<RevertQuery>,
) -> Result<Json<CalibratedView>, ApiError> {
    let f: crate::store::sessions::ModifyFn<(), SessionError> = Box::new(move |tx, rec| {
        sessions::check_revision(rec, q.revision)?;
        let (_, entry) = calibration::revert(tx, rec)?;
        Ok(((), vec![entry]))
    });
    let (rec, _) = sessions::modified(state.store.modify(id, f).await?)?;
    state
        .live
        .stop(&rec.id, crate::live::StopReason::CalibrationReverted);
    // An older calibration may be in force again.
    let calibration = calibration_in_force(&state, &rec).await?;
    Ok(Json(CalibratedView {
        session: view(&state, rec),
        calibration,
    }))
}
