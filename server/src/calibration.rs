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
use serde_json::{Value, json};
use utoipa::ToSchema;

use crate::http::error::ApiError;
use crate::store::{NewLogEntry, SessionRecord, StoreError};

/// Log kinds written here.
pub const IDENTIFICATION: &str = "identification";
pub const CALIBRATION: &str = "calibration";
pub const REVERTED: &str = "calibration_reverted";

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
    #[schema(value_type = Vec<Object>)]
    pub estimates: Vec<Value>,
    /// Null offset to compensate in the drive (not a scenario field).
    pub null_offset: f64,
}

/// Data of an `identification` log entry.
pub fn identification_entry(
    job: &str,
    identification: &Value,
    measurements: &[MeasurementRef],
    holdout: &[MeasurementRef],
    axis_before: &Value,
    axis_after: &Value,
) -> NewLogEntry {
    NewLogEntry::new(
        IDENTIFICATION,
        json!({
            "job": job,
            "converged": identification["converged"],
            "identification": identification,
            "measurements": measurements,
            "holdout": holdout,
            "axis_before": axis_before,
            "axis_after": axis_after,
        }),
    )
}

/// Estimates as the sheet and the calibration view show them.
pub fn estimates_of(data: &Value) -> Vec<Value> {
    let list = data
        .pointer("/identification/estimates")
        .and_then(Value::as_array);
    list.cloned().unwrap_or_default()
}

fn refs(data: &Value, key: &str) -> Vec<MeasurementRef> {
    data.get(key)
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .unwrap_or_default()
}

fn info(seq: Option<i64>, identification: i64, t_ms: i64, id_data: &Value) -> CalibrationInfo {
    CalibrationInfo {
        seq,
        identification,
        t_ms,
        measurements: refs(id_data, "measurements"),
        holdout: refs(id_data, "holdout"),
        estimates: estimates_of(id_data),
        null_offset: id_data
            .pointer("/identification/null_offset")
            .and_then(Value::as_f64)
            .unwrap_or(0.0),
    }
}

/// One stored log row: (seq, t_ms, kind, data).
type Row = (i64, i64, String, Value);

fn rows(tx: &Transaction<'_>, id: &str, kinds: &[&str]) -> Result<Vec<Row>, StoreError> {
    let kinds = serde_json::to_string(kinds)?;
    let mut stmt = tx.prepare(
        "SELECT seq, t_ms, kind, data FROM log WHERE session_id = ?1
         AND kind IN (SELECT value FROM json_each(?2)) ORDER BY seq",
    )?;
    let out = stmt.query_map(params![id, kinds], |r| {
        let data: String = r.get(3)?;
        Ok((r.get(0)?, r.get(1)?, r.get(2)?, data))
    })?;
    out.map(|r| {
        let (seq, t, kind, data) = r?;
        Ok((seq, t, kind, serde_json::from_str(&data)?))
    })
    .collect()
}

fn identification_row(tx: &Transaction<'_>, id: &str, seq: i64) -> Result<Option<Row>, StoreError> {
    Ok(rows(tx, id, &[IDENTIFICATION])?
        .into_iter()
        .find(|r| r.0 == seq))
}

/// The newest calibration not reverted since (whatever the axis is now).
fn newest_unreverted(tx: &Transaction<'_>, id: &str) -> Result<Option<Row>, StoreError> {
    let mut stack: Vec<Row> = Vec::new();
    for row in rows(tx, id, &[CALIBRATION, REVERTED])? {
        if row.2 == CALIBRATION {
            stack.push(row);
        } else {
            let undone = row.3.get("calibration").and_then(Value::as_i64);
            stack.retain(|c| Some(c.0) != undone);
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
    let Some((seq, t_ms, _, data)) = newest_unreverted(tx, &rec.id)? else {
        return Ok(None);
    };
    if data.get("axis_after") != rec.scenario.get("axis") {
        return Ok(None);
    }
    let id_seq = data
        .get("identification")
        .and_then(Value::as_i64)
        .unwrap_or(0);
    let id_data = identification_row(tx, &rec.id, id_seq)?.map(|r| r.3);
    Ok(Some(info(
        Some(seq),
        id_seq,
        t_ms,
        &id_data.unwrap_or(Value::Null),
    )))
}

fn conflict(code: &'static str, message: impl Into<String>) -> ApiError {
    ApiError::conflict(code, message)
}

/// Accept identification `seq`: the session's axis becomes the calibrated
/// one. Returns the calibration and the log entry (inside the caller's
/// transaction).
pub fn accept(
    tx: &Transaction<'_>,
    rec: &mut SessionRecord,
    seq: i64,
) -> Result<(CalibrationInfo, NewLogEntry), ApiError> {
    let (_, t_ms, _, data) = identification_row(tx, &rec.id, seq)?
        .ok_or_else(|| ApiError::not_found("identification").field("identification"))?;
    if data.get("converged") != Some(&Value::Bool(true)) {
        return Err(conflict(
            "not_converged",
            "this identification did not converge; it offers no calibration (the axis is unchanged)",
        )
        .field("identification"));
    }
    let current = rec.scenario.get("axis").cloned().unwrap_or(Value::Null);
    if data.get("axis_before") != Some(&current) {
        return Err(conflict(
            "axis_changed",
            "the axis changed since this identification ran; run it again on the current axis",
        )
        .field("identification"));
    }
    let after = data.get("axis_after").cloned().unwrap_or(Value::Null);
    rec.scenario["axis"] = after.clone();
    let info = info(None, seq, t_ms, &data);
    let entry = NewLogEntry::param_change(
        CALIBRATION,
        json!({
            "identification": seq,
            "measurements": info.measurements,
            "holdout": info.holdout,
            "axis_before": current,
            "axis_after": after,
        }),
    );
    Ok((info, entry))
}

/// Revert the newest unreverted calibration: the axis it replaced returns.
pub fn revert(
    tx: &Transaction<'_>,
    rec: &mut SessionRecord,
) -> Result<(Value, NewLogEntry), ApiError> {
    let (seq, _, _, data) = newest_unreverted(tx, &rec.id)?.ok_or_else(|| {
        conflict(
            "no_calibration",
            "no calibration to revert: the axis is the data sheet's",
        )
    })?;
    if data.get("axis_after") != rec.scenario.get("axis") {
        return Err(conflict(
            "axis_changed",
            "the axis was edited after the calibration; reverting would undo that edit, so change the axis directly",
        ));
    }
    let before = data.get("axis_before").cloned().unwrap_or(Value::Null);
    rec.scenario["axis"] = before.clone();
    let entry = NewLogEntry::param_change(
        REVERTED,
        json!({ "calibration": seq, "axis_restored": before, "axis_removed": data.get("axis_after") }),
    );
    Ok((before, entry))
}
