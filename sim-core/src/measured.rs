//! A measured trace of a real axis (issue #12), already in SI units and
//! normalised commands (SPEC §2): the common currency of the importer
//! (`trace-import` crate), the twin-against-machine comparison and the
//! grey-box identification. Pure data plus checks and resampling.

use serde::{Deserialize, Serialize};

use crate::error::ScenarioError;

/// The signals a trace may carry. `x_m` and `t_s` are always present.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeasuredTrace {
    /// Sample times, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// Measured piston position x_P, m.
    pub x_m: Vec<f64>,
    /// Position reference x_R, m (closed-loop recordings).
    pub x_ref_m: Option<Vec<f64>>,
    /// Valve command u_v, normalised −1 … +1.
    pub u: Option<Vec<f64>>,
    /// Spool position x_v, normalised.
    pub x_v: Option<Vec<f64>>,
    /// Chamber and supply pressures, Pa gauge.
    pub p_a_pa: Option<Vec<f64>>,
    pub p_b_pa: Option<Vec<f64>>,
    pub p_s_pa: Option<Vec<f64>>,
}

/// Names of the signals in [`MeasuredTrace::signals`] order.
pub const SIGNALS: [&str; 7] = ["x_m", "x_ref_m", "u", "x_v", "p_a_pa", "p_b_pa", "p_s_pa"];

impl MeasuredTrace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Every signal with its name (`None` where the trace lacks it).
    pub fn signals(&self) -> [(&'static str, Option<&[f64]>); 7] {
        [
            (SIGNALS[0], Some(&self.x_m[..])),
            (SIGNALS[1], self.x_ref_m.as_deref()),
            (SIGNALS[2], self.u.as_deref()),
            (SIGNALS[3], self.x_v.as_deref()),
            (SIGNALS[4], self.p_a_pa.as_deref()),
            (SIGNALS[5], self.p_b_pa.as_deref()),
            (SIGNALS[6], self.p_s_pa.as_deref()),
        ]
    }

    /// Median sample period, s (robust against a few gaps).
    pub fn median_period_s(&self) -> f64 {
        let mut d: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        if d.is_empty() {
            return 0.0;
        }
        let mid = d.len() / 2;
        *d.select_nth_unstable_by(mid, f64::total_cmp).1
    }

    /// Duration from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Check the invariants the comparison and identification rely on:
    /// at least 2 samples, equal lengths, finite values, strictly
    /// increasing time. `field` prefixes the messages.
    pub fn validate(&self, field: &str) -> Result<(), ScenarioError> {
        if self.len() < 2 {
            return Err(ScenarioError::new(
                format!("{field}.t_s"),
                format!("needs at least 2 samples, got {}", self.len()),
            ));
        }
        for (name, sig) in self.signals() {
            let Some(sig) = sig else { continue };
            if sig.len() != self.len() {
                return Err(ScenarioError::new(
                    format!("{field}.{name}"),
                    format!(
                        "has {} samples, the time base has {}",
                        sig.len(),
                        self.len()
                    ),
                ));
            }
            if let Some(i) = sig.iter().position(|v| !v.is_finite()) {
                return Err(ScenarioError::new(
                    format!("{field}.{name}[{i}]"),
                    "must be a finite number",
                ));
            }
        }
        if let Some(i) = self.t_s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(ScenarioError::new(
                format!("{field}.t_s[{}]", i + 1),
                "time must increase strictly",
            ));
        }
        Ok(())
    }

    /// The trace on a uniform grid `t_0 + k·period_s` up to its last
    /// sample, linearly interpolated (gaps are bridged: the importer
    /// reports them). Time starts at 0 in the result.
    pub fn resample(&self, period_s: f64) -> MeasuredTrace {
        let t0 = self.t_s.first().copied().unwrap_or(0.0);
        let n = (self.duration_s() / period_s + 1e-9).floor() as usize + 1;
        let grid: Vec<f64> = (0..n).map(|k| t0 + k as f64 * period_s).collect();
        let at = |sig: &[f64]| interpolate(&self.t_s, sig, &grid);
        let opt = |sig: &Option<Vec<f64>>| sig.as_deref().map(at);
        MeasuredTrace {
            t_s: grid.iter().map(|t| t - t0).collect(),
            x_m: at(&self.x_m),
            x_ref_m: opt(&self.x_ref_m),
            u: opt(&self.u),
            x_v: opt(&self.x_v),
            p_a_pa: opt(&self.p_a_pa),
            p_b_pa: opt(&self.p_b_pa),
            p_s_pa: opt(&self.p_s_pa),
        }
    }

    /// Samples `[from, to)` as a new trace with time shifted to start at 0.
    pub fn slice(&self, from: usize, to: usize) -> MeasuredTrace {
        let to = to.min(self.len());
        let from = from.min(to);
        let t0 = self.t_s.get(from).copied().unwrap_or(0.0);
        let cut = |v: &[f64]| v[from..to].to_vec();
        let opt = |v: &Option<Vec<f64>>| v.as_deref().map(cut);
        MeasuredTrace {
            t_s: self.t_s[from..to].iter().map(|t| t - t0).collect(),
            x_m: cut(&self.x_m),
            x_ref_m: opt(&self.x_ref_m),
            u: opt(&self.u),
            x_v: opt(&self.x_v),
            p_a_pa: opt(&self.p_a_pa),
            p_b_pa: opt(&self.p_b_pa),
            p_s_pa: opt(&self.p_s_pa),
        }
    }
}

/// Linear interpolation of (t, y) at sorted `grid` points (held at the ends).
fn interpolate(t: &[f64], y: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut j = 0;
    grid.iter()
        .map(|&g| {
            while j + 1 < t.len() && t[j + 1] <= g {
                j += 1;
            }
            if j + 1 >= t.len() || g <= t[j] {
                return y[j];
            }
            let w = (g - t[j]) / (t[j + 1] - t[j]);
            y[j] + w * (y[j + 1] - y[j])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(t: &[f64], x: &[f64]) -> MeasuredTrace {
        MeasuredTrace {
            t_s: t.to_vec(),
            x_m: x.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn resample_interpolates_across_a_gap_and_starts_at_zero() {
        let tr = trace(&[1.0, 1.001, 1.004], &[0.0, 1.0, 4.0]);
        let r = tr.resample(0.001);
        assert_eq!(r.len(), 5);
        assert!((r.t_s[4] - 0.004).abs() < 1e-12);
        assert!((r.x_m[2] - 2.0).abs() < 1e-9, "{:?}", r.x_m);
    }

    #[test]
    fn validate_names_the_offending_sample() {
        let tr = trace(&[0.0, 0.001, 0.001], &[0.0, 1.0, 2.0]);
        assert_eq!(tr.validate("m").unwrap_err().field, "m.t_s[2]");
        let mut tr = trace(&[0.0, 0.001], &[0.0, f64::NAN]);
        assert_eq!(tr.validate("m").unwrap_err().field, "m.x_m[1]");
        tr.x_m[1] = 0.0;
        tr.u = Some(vec![0.0]);
        assert_eq!(tr.validate("m").unwrap_err().field, "m.u");
    }

    #[test]
    fn median_period_ignores_a_single_gap() {
        let tr = trace(&[0.0, 0.001, 0.002, 0.5, 0.501], &[0.0; 5]);
        assert!((tr.median_period_s() - 0.001).abs() < 1e-12);
    }
}
