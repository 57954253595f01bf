//! Measured traces stored with their session (issue #12): the import's
//! mapping and report as JSON, the SI samples as one little-endian f64 blob
//! (column-major: `t_s` then each present signal in `MeasuredTrace` order),
//! which is 8 bytes a value instead of ~20 as JSON text.

use rusqlite::{OptionalExtension, Transaction, params};
use serde::Serialize;
use serde_json::Value;
use sim_core::measured::{MeasuredTrace, SIGNALS};
use utoipa::ToSchema;

use super::{Store, StoreError, now_ms};

/// A stored measurement as listed (without its samples).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MeasurementInfo {
    /// Id within the session, from 1.
    pub id: i64,
    pub name: String,
    pub created_ms: i64,
    /// The column mapping used (`role=column:unit,…`), remembered for the next import.
    pub map: String,
    pub samples: i64,
    /// The import report (issues row by row, signals, period).
    #[schema(value_type = trace_import::ImportReport)]
    pub report: Value,
}

/// Answer of a successful import (`POST …/measurements`, and the result of
/// an import job).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ImportedView {
    pub measurement: MeasurementInfo,
}

/// Encode a trace's samples (see the module comment).
pub fn encode(trace: &MeasuredTrace) -> (Vec<u8>, Vec<&'static str>) {
    let mut bytes = Vec::with_capacity(trace.len() * 8 * 8);
    let mut present = Vec::new();
    let mut put = |v: &[f64]| bytes.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    put(&trace.t_s);
    for (name, sig) in trace.signals() {
        if let Some(s) = sig {
            put(s);
            present.push(name);
        }
    }
    (bytes, present)
}

/// Decode what [`encode`] wrote; `None` if the blob does not fit.
pub fn decode(bytes: &[u8], samples: usize, present: &[String]) -> Option<MeasuredTrace> {
    if bytes.len() != samples * 8 * (present.len() + 1) {
        return None;
    }
    let mut chunks = bytes.chunks_exact(samples * 8).map(|c| {
        c.chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            .collect::<Vec<f64>>()
    });
    let mut trace = MeasuredTrace {
        t_s: chunks.next()?,
        ..Default::default()
    };
    for name in present {
        let column = chunks.next()?;
        match SIGNALS.iter().position(|s| s == name)? {
            0 => trace.x_m = column,
            1 => trace.x_ref_m = Some(column),
            2 => trace.u = Some(column),
            3 => trace.x_v = Some(column),
            4 => trace.p_a_pa = Some(column),
            5 => trace.p_b_pa = Some(column),
            _ => trace.p_s_pa = Some(column),
        }
    }
    Some(trace)
}

/// Insert a measurement inside the caller's transaction; returns its id.
pub fn insert(
    tx: &Transaction<'_>,
    session_id: &str,
    name: &str,
    map: &str,
    report: &Value,
    trace: &MeasuredTrace,
) -> Result<i64, StoreError> {
    let id: i64 = tx.query_row(
        "SELECT COALESCE(MAX(id), 0) + 1 FROM measurements WHERE session_id = ?1",
        params![session_id],
        |r| r.get(0),
    )?;
    let (blob, present) = encode(trace);
    let meta = serde_json::json!({ "map": map, "report": report, "signals": present });
    tx.execute(
        "INSERT INTO measurements (session_id, id, name, created_ms, samples, meta, data)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![
            session_id,
            id,
            name,
            now_ms(),
            trace.len() as i64,
            meta.to_string(),
            blob
        ],
    )?;
    Ok(id)
}

fn info(
    id: i64,
    name: String,
    created_ms: i64,
    samples: i64,
    meta: &str,
) -> Result<MeasurementInfo, StoreError> {
    let meta: Value = serde_json::from_str(meta)?;
    Ok(MeasurementInfo {
        id,
        name,
        created_ms,
        map: meta["map"].as_str().unwrap_or_default().to_string(),
        samples,
        report: meta["report"].clone(),
    })
}

impl Store {
    /// The session's measurements, oldest first (no samples).
    pub async fn list_measurements(
        &self,
        session_id: String,
    ) -> Result<Vec<MeasurementInfo>, StoreError> {
        self.call(move |conn| {
            let mut stmt = conn.prepare(
                "SELECT id, name, created_ms, samples, meta FROM measurements
                 WHERE session_id = ?1 ORDER BY id",
            )?;
            let rows = stmt.query_map(params![session_id], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get::<_, String>(4)?,
                ))
            })?;
            rows.map(|r| {
                let (id, name, created, samples, meta) = r?;
                info(id, name, created, samples, &meta)
            })
            .collect()
        })
        .await
    }

    /// One measurement with its samples; `Ok(None)` if there is none.
    pub async fn load_measurement(
        &self,
        session_id: String,
        id: i64,
    ) -> Result<Option<(MeasurementInfo, MeasuredTrace)>, StoreError> {
        self.call(move |conn| {
            let row = conn
                .query_row(
                    "SELECT name, created_ms, samples, meta, data FROM measurements
                     WHERE session_id = ?1 AND id = ?2",
                    params![session_id, id],
                    |r| {
                        Ok((
                            r.get::<_, String>(0)?,
                            r.get::<_, i64>(1)?,
                            r.get::<_, i64>(2)?,
                            r.get::<_, String>(3)?,
                            r.get::<_, Vec<u8>>(4)?,
                        ))
                    },
                )
                .optional()?;
            let Some((name, created, samples, meta, blob)) = row else {
                return Ok(None);
            };
            let m = info(id, name, created, samples, &meta)?;
            let present: Vec<String> = serde_json::from_str::<Value>(&meta)?["signals"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default();
            let trace = decode(&blob, samples as usize, &present).ok_or_else(|| {
                StoreError::Json(serde::de::Error::custom(
                    "measurement blob does not match its metadata",
                ))
            })?;
            Ok(Some((m, trace)))
        })
        .await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trips_every_present_signal() {
        let t = MeasuredTrace {
            t_s: vec![0.0, 0.001, 0.002],
            x_m: vec![0.1, 0.2, 0.3],
            u: Some(vec![-1.0, 0.0, 1.0]),
            p_b_pa: Some(vec![1e5, 2e5, 3e5]),
            ..Default::default()
        };
        let (blob, present) = encode(&t);
        assert_eq!(present, ["x_m", "u", "p_b_pa"]);
        let names: Vec<String> = present.iter().map(|s| s.to_string()).collect();
        assert_eq!(decode(&blob, 3, &names), Some(t));
        assert_eq!(decode(&blob[1..], 3, &names), None);
    }
}
