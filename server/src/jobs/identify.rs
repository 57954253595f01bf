//! The identification job (issue #12; out of `http/identification.rs` in
//! issue #16): the session's twin fitted to stored measurements on the
//! blocking pool, through [`super::spawn`] like the tuning jobs (same
//! table, batch slots, progress and cancellation). The result is logged as
//! an `identification` entry before the job reports `done`; its log seq is
//! what `POST …/calibration` accepts.

use serde::Serialize;
use sim_core::Scenario;
use sim_core::identify::{Identification, IdentifyOptions, document, identify_with_progress};
use sim_core::measured::MeasuredTrace;
use sim_core::scenario::raw::RawAxis;
use sim_core::tuning::Progress;
use utoipa::ToSchema;

use super::{JobError, JobKind, JobResult, JobStatus, SpawnError};
use crate::calibration::{self, MeasurementRef};
use crate::log::{LogEvent, LogKind};
use crate::state::AppState;
use crate::store::{LogOrder, SessionRecord, Store};

/// The result of a finished identification job (`result` of its status).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct IdentificationResult {
    /// Estimates with 1σ and identifiability, fits before/after, termination.
    pub identification: Identification,
    /// Log seq of the `identification` entry: pass it to `POST …/calibration`.
    pub log_seq: i64,
    pub measurements: Vec<MeasurementRef>,
    pub holdout: Vec<MeasurementRef>,
    /// The calibrated `axis` section (the current one if the fit did not converge).
    pub calibrated_axis: RawAxis,
}

/// The traces an identification fits and those it only judges the fit by.
pub struct Traces {
    pub fit: Vec<MeasuredTrace>,
    pub fit_refs: Vec<MeasurementRef>,
    pub held: Vec<MeasuredTrace>,
    pub held_refs: Vec<MeasurementRef>,
}

/// Start identifying session `rec`'s twin (its validated scenario is
/// `scenario`) from `traces`.
pub fn start(
    state: &AppState,
    rec: &SessionRecord,
    scenario: Scenario,
    traces: Traces,
    options: IdentifyOptions,
) -> Result<JobStatus, SpawnError> {
    let Traces {
        fit,
        fit_refs,
        held,
        held_refs,
    } = traces;
    // The user's axis (a catalogue valve stays one); a stored scenario
    // that validated is a document, the validated plant's axis otherwise.
    let before = rec
        .scenario
        .axis()
        .cloned()
        .unwrap_or_else(|| scenario.to_raw().axis);
    let work = move |progress: &Progress| {
        let id = identify_with_progress(&scenario, &fit, &held, &options, progress)?;
        let after = if id.converged {
            document::calibrated_axis(&before, &id)
        } else {
            before.clone()
        };
        Ok(Fitted {
            identification: id,
            axis_before: before,
            axis_after: after,
        })
    };
    let store = state.store.clone();
    // Tagged like a tuning job's result: with the parameter set it ran on.
    let at = (rec.id.clone(), rec.param_set);
    let after = move |job_id: String, out: Fitted| {
        log_identification(store, at, job_id, out, fit_refs, held_refs)
    };
    super::spawn(state, JobKind::Identify, Some(rec.id.clone()), work, after)
}

/// What the identification job computed.
struct Fitted {
    identification: Identification,
    axis_before: RawAxis,
    axis_after: RawAxis,
}

/// Log the identification (before the job reports `done`) and answer with
/// its log seq, so the result can be accepted even after the job is gone.
async fn log_identification(
    store: Store,
    (session_id, param_set): (String, i64),
    job_id: String,
    out: Fitted,
    fit: Vec<MeasurementRef>,
    held: Vec<MeasurementRef>,
) -> Result<JobResult, JobError> {
    let identification = serde_json::to_value(&out.identification)
        .map_err(|e| JobError::NotLogged(e.to_string()))?;
    let entry = calibration::identification_entry(
        &job_id,
        &identification,
        &fit,
        &held,
        &out.axis_before,
        &out.axis_after,
    );
    match store
        .append_log(session_id.clone(), param_set, vec![entry])
        .await
    {
        Ok(true) => {}
        Ok(false) => return Err(JobError::SessionDeleted),
        Err(e) => return Err(JobError::NotLogged(e.to_string())),
    }
    let recent = store
        .read_log(
            session_id,
            0,
            16,
            Some(LogKind::Identification),
            LogOrder::NewestFirst,
        )
        .await
        .map_err(|e| JobError::NotLogged(e.to_string()))?;
    let seq = recent
        .iter()
        .find(|e| matches!(&e.event, LogEvent::Identification(d) if d.job == job_id))
        .map(|e| e.seq)
        .ok_or(JobError::LoggedResultMissing)?;
    let result = IdentificationResult {
        identification: out.identification,
        log_seq: seq,
        measurements: fit,
        holdout: held,
        calibrated_axis: out.axis_after,
    };
    Ok(JobResult::Identify(Box::new(result)))
}
