//! The sheet's statement of what the twin was calibrated on (issue #12):
//! the measurements an accepted identification fitted and held out, its
//! estimates and the null offset to compensate in the drive. `None` on a
//! sheet means the twin rests on data sheets only, and every format says so.

use serde::{Deserialize, Serialize};

use super::html::sig;

/// A measured trace the twin was calibrated on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationTrace {
    /// Measurement id within the session.
    pub id: i64,
    pub name: String,
    /// Column mapping it was imported with.
    pub map: String,
    pub samples: i64,
    pub duration_s: f64,
}

/// One identified parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationEstimate {
    /// `k_va_scale`, `coulomb_n`, … (docs/measurements.md).
    pub param: String,
    /// Data-sheet value (1 for scales).
    pub nominal: f64,
    /// Value the calibrated twin uses (the data-sheet value if not identifiable).
    pub value: f64,
    /// 1σ, physical units (None: not identified).
    #[serde(default)]
    pub std: Option<f64>,
    pub identifiable: bool,
}

/// The calibration in force when the sheet was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// ISO 8601 UTC time of the acceptance.
    pub accepted_utc: String,
    /// Commissioning-log seq of the `calibration` and `identification` entries.
    pub log_seq: i64,
    pub identification_seq: i64,
    /// Traces fitted.
    pub measurements: Vec<CalibrationTrace>,
    /// Traces that only judged the fit (empty: the last 30 % of each).
    #[serde(default)]
    pub holdout: Vec<CalibrationTrace>,
    pub estimates: Vec<CalibrationEstimate>,
    /// Null offset (normalised command) to compensate in the drive.
    #[serde(default)]
    pub null_offset: f64,
}

/// Sentence for a sheet whose twin is not calibrated.
pub const UNCALIBRATED: &str =
    "not calibrated on measurements: the twin rests on data sheets and seed estimates";

impl CalibrationTrace {
    /// "steps (#1, 2500 samples, 2.50 s)".
    pub fn line(&self) -> String {
        format!(
            "{} (#{}, {} samples, {:.2} s)",
            self.name, self.id, self.samples, self.duration_s
        )
    }
}

impl Calibration {
    /// "steps (#1, …); held out: …" — the measurements in one line.
    pub fn traces_line(&self) -> String {
        let fitted: Vec<String> = self.measurements.iter().map(|m| m.line()).collect();
        let held: Vec<String> = self.holdout.iter().map(|m| m.line()).collect();
        let mut out = fitted.join("; ");
        if !held.is_empty() {
            out.push_str(&format!("; held out: {}", held.join("; ")));
        }
        out
    }

    /// Rows `[parameter, data sheet, calibrated, 1σ, note]` for the printable sheet.
    pub fn estimate_rows(&self) -> Vec<[String; 5]> {
        self.estimates
            .iter()
            .map(|e| {
                [
                    e.param.clone(),
                    sig(e.nominal),
                    sig(e.value),
                    e.std.map_or("–".into(), sig),
                    if e.identifiable {
                        String::new()
                    } else {
                        "not identifiable: data-sheet value kept".into()
                    },
                ]
            })
            .collect()
    }
}
