//! Measurement imports (issue #12; out of `http/measurements.rs` in issue
//! #16, so jobs do not call into the HTTP layer): [`store`] keeps a parsed
//! trace with its session and logs it in one transaction (the direct import
//! and the import job both end there), [`start`] parses a big file through
//! [`super::spawn`] with the bytes parsed as progress.

use axum::body::Bytes;
use sim_core::tuning::Progress;
use trace_import::{ImportOptions, Imported};

use super::{JobError, JobKind, JobResult, JobStatus, SpawnError};
use crate::log::{self, LogEvent};
use crate::sessions::SessionError;
use crate::state::AppState;
use crate::store::Store;
use crate::store::measurements::{self, ImportedView, MeasurementInfo};

/// What to import and under which name: the file, how to read it, and the
/// mapping (`--map` grammar) remembered with the measurement.
pub struct Upload {
    pub body: Bytes,
    pub options: ImportOptions,
    /// Display name; empty: `measurement N`.
    pub name: String,
    pub map: String,
}

/// Parse `upload` on the blocking pool as a job of session `session_id`;
/// the measurement is stored (and logged) before the job reports `done`.
pub fn start(
    state: &AppState,
    session_id: String,
    upload: Upload,
) -> Result<JobStatus, SpawnError> {
    let Upload {
        body,
        options,
        name,
        map,
    } = upload;
    let work = move |progress: &Progress| {
        progress.add_total(body.len());
        let mut seen = 0;
        let imported = trace_import::import(&body, &options, &mut |p| {
            progress.advance(p.bytes_read.saturating_sub(seen));
            seen = seen.max(p.bytes_read);
        })
        .map_err(|e| JobError::Import(e.to_string()))?;
        progress.advance(body.len().saturating_sub(seen));
        Ok(imported)
    };
    let db = state.store.clone();
    let sid = session_id.clone();
    let after = move |_job: String, imported: Imported| async move {
        let info = store(&db, &sid, name, map, imported)
            .await
            .map_err(|e| match e {
                SessionError::NotFound => JobError::SessionDeleted,
                other => JobError::NotLogged(other.to_string()),
            })?;
        Ok(JobResult::Import(Box::new(ImportedView {
            measurement: info,
        })))
    };
    super::spawn(state, JobKind::Import, Some(session_id), work, after)
}

/// Store the trace and log it in one transaction.
pub async fn store(
    db: &Store,
    id: &str,
    name: String,
    map: String,
    imported: Imported,
) -> Result<MeasurementInfo, SessionError> {
    let report = serde_json::to_value(&imported.report).map_err(crate::store::StoreError::from)?;
    let trace = imported.trace;
    let out = db
        .modify(
            id.to_string(),
            Box::new(move |tx, rec| {
                let next: i64 = tx.query_row(
                    "SELECT COALESCE(MAX(id), 0) + 1 FROM measurements WHERE session_id = ?1",
                    [&rec.id],
                    |r| r.get(0),
                )?;
                let name = if name.trim().is_empty() {
                    format!("measurement {next}")
                } else {
                    name
                };
                let mid = measurements::insert(tx, &rec.id, &name, &map, &report, &trace)?;
                let entry = LogEvent::Measurement(log::MeasurementImported {
                    measurement: mid,
                    name: name.clone(),
                    samples: trace.len(),
                    duration_s: trace.duration_s(),
                    map: map.clone(),
                    issues: report["counts"].clone(),
                });
                let info = MeasurementInfo {
                    id: mid,
                    name,
                    created_ms: crate::store::now_ms(),
                    map,
                    samples: trace.len() as i64,
                    report,
                };
                Ok::<_, crate::store::StoreError>((info, vec![entry]))
            }),
        )
        .await?;
    match out {
        None => Err(SessionError::NotFound),
        Some(Err(e)) => Err(SessionError::Store(e)),
        Some(Ok((_, info))) => Ok(info),
    }
}
