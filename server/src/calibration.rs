//! The calibrated twin as a version of the session's axis (issue #12): an
//! identification is logged (`identification`) with the axis it was run on
//! and the calibrated axis; accepting it replaces the session's `axis`
//! section and logs `calibration`; reverting restores the axis the newest
//! unreverted calibration replaced and logs `calibration_reverted`. Both are
//! parameter changes (the plant changed, so earlier runs and checks no
//! longer describe it) and both refuse when the axis was edited since, so
//! neither can silently undo an engineer's later change.

use rusqlite::{Transaction, params};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::identify::Estimate;
use sim_core::scenario::raw::RawAxis;
use utoipa::ToSchema;

use crate::log::{Calibrated, CalibrationReverted, Identified, LogEvent, LogKind};
use crate::sessions::SessionError;
use crate::store::{SessionRecord, StoreError};

/// A measurement an identification used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MeasurementRef {
    /// Id within the session (`GET …/measurements/{mid}`).
    pub id: i64,
    pub name: String,
    /// Column mapping it was imported with.
    pub map: String,
    pub samples: i64,
    pub duration_s: f64,
}

/// What a logged identification says about the calibration it offers.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CalibrationInfo {
    /// Log seq of the `calibration` entry (absent for an offer not yet accepted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seq: Option<i64>,
    /// Log seq of the `identification` entry it comes from.
    pub identification: i64,
    /// Time of the calibration (or identification), ms since the Unix epoch.
    pub t_ms: i64,
    /// Traces fitted.
    pub measurements: Vec<MeasurementRef>,
    /// Traces only used to judge the fit (empty: the last 30 % of each).
    pub holdout: Vec<MeasurementRef>,
    /// The estimates (unidentifiable ones at their data-sheet values).
    pub estimates: Vec<Estimate>,
    /// Null offset to compensate in the drive (not a scenario field).
    pub null_offset: f64,
}

/// The `identification` log entry.
pub fn identification_entry(
    job: &str,
    identification: &Value,
    measurements: &[MeasurementRef],
    holdout: &[MeasurementRef],
    axis_before: &RawAxis,
    axis_after: &RawAxis,
) -> LogEvent {
    LogEvent::Identification(Box::new(Identified {
        job: job.to_string(),
        converged: identification["converged"] == Value::Bool(true),
        identification: identification.clone(),
        measurements: measurements.to_vec(),
        holdout: holdout.to_vec(),
        axis_before: axis_before.clone(),
        axis_after: axis_after.clone(),
    }))
}

/// The logged identification's estimates as sim-core's type (one that
/// does not read, from a hand-edited row, is left out rather than shown
/// with invented values).
pub fn estimates_of(id: &Identified) -> Vec<Estimate> {
    let list = id.identification.get("estimates").and_then(Value::as_array);
    list.into_iter()
        .flatten()
        .filter_map(|e| serde_json::from_value(e.clone()).ok())
        .collect()
}

fn info(
    seq: Option<i64>,
    identification: i64,
    t_ms: i64,
    id: Option<&Identified>,
) -> CalibrationInfo {
    CalibrationInfo {
        seq,
        identification,
        t_ms,
        measurements: id.map(|d| d.measurements.clone()).unwrap_or_default(),
        holdout: id.map(|d| d.holdout.clone()).unwrap_or_default(),
        estimates: id.map(estimates_of).unwrap_or_default(),
        null_offset: id
            .and_then(|d| d.identification.get("null_offset"))
            .and_then(Value::as_f64)
            .unwrap_or(0.0),
    }
}

/// One stored log entry: (seq, t_ms, event).
type Row = (i64, i64, LogEvent);

fn rows(tx: &Transaction<'_>, id: &str, kinds: &[LogKind]) -> Result<Vec<Row>, StoreError> {
    let names: Vec<&str> = kinds.iter().map(|k| k.as_str()).collect();
    let kinds = serde_json::to_string(&names)?;
    let mut stmt = tx.prepare(
        "SELECT seq, t_ms, kind, data FROM log WHERE session_id = ?1
         AND kind IN (SELECT value FROM json_each(?2)) ORDER BY seq",
    )?;
    let out = stmt.query_map(params![id, kinds], |r| {
        let data: String = r.get(3)?;
        Ok((r.get(0)?, r.get(1)?, r.get(2)?, data))
    })?;
    out.map(|r| {
        let (seq, t, kind, data): (i64, i64, String, String) = r?;
        Ok((
            seq,
            t,
            LogEvent::from_stored(kind, serde_json::from_str(&data)?),
        ))
    })
    .collect()
}

/// The identification logged at `seq` with its time.
fn identification_at(
    tx: &Transaction<'_>,
    id: &str,
    seq: i64,
) -> Result<Option<(i64, Identified)>, StoreError> {
    Ok(rows(tx, id, &[LogKind::Identification])?
        .into_iter()
        .find_map(|(s, t, e)| match e {
            LogEvent::Identification(d) if s == seq => Some((t, *d)),
            _ => None,
        }))
}

/// The newest calibration not reverted since (whatever the axis is now):
/// its seq, time and data.
fn newest_unreverted(
    tx: &Transaction<'_>,
    id: &str,
) -> Result<Option<(i64, i64, Calibrated)>, StoreError> {
    let mut stack = Vec::new();
    for (seq, t, event) in rows(
        tx,
        id,
        &[LogKind::Calibration, LogKind::CalibrationReverted],
    )? {
        match event {
            LogEvent::Calibration(c) => stack.push((seq, t, *c)),
            LogEvent::CalibrationReverted(r) => stack.retain(|c| c.0 != r.calibration),
            _ => {}
        }
    }
    Ok(stack.pop())
}

/// The calibration in force: the newest unreverted one whose calibrated
/// axis is still the session's axis (an edit of the axis ends it).
pub fn in_force(
    tx: &Transaction<'_>,
    rec: &SessionRecord,
) -> Result<Option<CalibrationInfo>, StoreError> {
    let Some((seq, t_ms, c)) = newest_unreverted(tx, &rec.id)? else {
        return Ok(None);
    };
    if !is_axis(rec, &c.axis_after) {
        return Ok(None);
    }
    let id = identification_at(tx, &rec.id, c.identification)?;
    Ok(Some(info(
        Some(seq),
        c.identification,
        t_ms,
        id.as_ref().map(|(_, d)| d),
    )))
}

/// [`in_force`] in its own transaction on the database thread.
pub async fn current(
    store: &crate::store::Store,
    rec: &SessionRecord,
) -> Result<Option<CalibrationInfo>, StoreError> {
    let rec = rec.clone();
    store
        .call(move |conn| {
            let tx = conn.transaction()?;
            in_force(&tx, &rec)
        })
        .await
}

/// Accept identification `seq`: the session's axis becomes the calibrated
/// one. Returns the calibration and the log entry (inside the caller's
/// transaction).
pub fn accept(
    tx: &Transaction<'_>,
    rec: &mut SessionRecord,
    seq: i64,
) -> Result<(CalibrationInfo, LogEvent), SessionError> {
    let (t_ms, data) =
        identification_at(tx, &rec.id, seq)?.ok_or(SessionError::IdentificationNotFound)?;
    if !data.converged {
        return Err(SessionError::NotConverged);
    }
    if !is_axis(rec, &data.axis_before) {
        return Err(SessionError::AxisChangedSinceIdentification);
    }
    let current = set_axis(rec, &data.axis_after)?;
    let info = info(None, seq, t_ms, Some(&data));
    let entry = LogEvent::Calibration(Box::new(Calibrated {
        identification: seq,
        measurements: info.measurements.clone(),
        holdout: info.holdout.clone(),
        axis_before: current,
        axis_after: data.axis_after,
    }));
    Ok((info, entry))
}

/// Is `axis` (a logged section) the session's axis? Compared as typed
/// values, so key order and 1 against 1.0 do not count.
fn is_axis(rec: &SessionRecord, axis: &RawAxis) -> bool {
    rec.scenario.axis() == Some(axis)
}

/// Install `axis` (checked by [`is_axis`] against the other end of the
/// change) and return the axis it replaced.
fn set_axis(rec: &mut SessionRecord, axis: &RawAxis) -> Result<RawAxis, SessionError> {
    let slot = rec
        .scenario
        .axis_mut()
        .ok_or(SessionError::AxisChangedSinceIdentification)?;
    Ok(std::mem::replace(slot, axis.clone()))
}

/// Revert the newest unreverted calibration: the axis it replaced returns.
pub fn revert(
    tx: &Transaction<'_>,
    rec: &mut SessionRecord,
) -> Result<(RawAxis, LogEvent), SessionError> {
    let (seq, _, c) = newest_unreverted(tx, &rec.id)?.ok_or(SessionError::NoCalibration)?;
    if !is_axis(rec, &c.axis_after) {
        return Err(SessionError::AxisEditedSinceCalibration);
    }
    set_axis(rec, &c.axis_before)?;
    let entry = LogEvent::CalibrationReverted(Box::new(CalibrationReverted {
        calibration: seq,
        axis_restored: c.axis_before.clone(),
        axis_removed: c.axis_after,
    }));
    Ok((c.axis_before, entry))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;
    use sim_core::identify::params::Param;
    use sim_core::scenario::raw::RawScenario;

    fn axis() -> RawAxis {
        let doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
        RawScenario::from_value(&doc).unwrap().axis
    }

    #[test]
    fn estimates_read_as_the_type_and_an_unreadable_one_is_left_out() {
        let identification = json!({"converged": true, "estimates": [
            {"param": "k_va_scale", "nominal": 1.0, "value": 0.85, "std": 0.004, "identifiable": true},
            {"param": "delay_s", "nominal": 0.002, "value": 0.002, "std": null,
             "identifiable": false, "reason": "no information"},
            {"param": "warp", "value": 3.0},
        ]});
        let LogEvent::Identification(id) =
            identification_entry("tj1", &identification, &[], &[], &axis(), &axis())
        else {
            panic!("an identification entry");
        };
        let e = estimates_of(&id);
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!(
            (e[0].param, e[0].value, e[0].std),
            (Param::KvaScale, 0.85, Some(0.004))
        );
        assert_eq!(e[1].reason.as_deref(), Some("no information"));
        // Served as logged.
        let back = serde_json::to_value(&e).unwrap();
        assert_eq!(
            back.as_array().unwrap()[..],
            identification["estimates"].as_array().unwrap()[..2]
        );
    }
}
