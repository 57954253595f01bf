//! The tuning evidence on the parameter sheet (issue #7): how each step's
//! value was chosen (the tuning assist's recommendation, its reason, and
//! whether the engineer kept it), and how the exported parameters and the
//! PI benchmark did on perturbed plants (supply pressure, mass, bulk
//! modulus and air, friction, K_vA error, sensor noise) as corners and a
//! seeded Monte Carlo — worst cases, distributions and any instability,
//! summarised from sim-core's `RobustnessReport`.

use serde::{Deserialize, Serialize};
use sim_core::tuning::{
    ControllerRobustness, PerturbationRanges, Recommendation, RobustnessReport, Step,
    VerdictThresholds,
};

/// How one tuning step's exported value relates to the sweep's recommendation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepChoice {
    /// The guide's step number (2: γ̄, 3: δ_isw, 4: δ).
    pub step: u8,
    /// Controller field: `gamma_bar`, `integral_window_m` or `delta`.
    pub parameter: String,
    /// The sweep's recommendation (SI units, as the field).
    pub recommended: f64,
    /// The value on this sheet.
    pub exported: f64,
    /// The exported value is the recommendation (relative difference ≤ 1e-9).
    pub accepted: bool,
    /// The recommendation's reason in plain words.
    pub reason: String,
    /// Grid points the sweep ran.
    pub runs: usize,
}

impl StepChoice {
    pub fn new(step: Step, rec: &Recommendation, exported: f64, runs: usize) -> Self {
        let scale = rec.value.abs().max(exported.abs()).max(1e-12);
        Self {
            step: step.number(),
            parameter: step.field().to_string(),
            recommended: rec.value,
            exported,
            accepted: (rec.value - exported).abs() <= 1e-9 * scale,
            reason: rec.reason.clone(),
            runs,
        }
    }
}

/// The robustness check behind the sheet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// The perturbation ranges (relative, e.g. 0.1 = ±10 %; noise as RMS).
    pub ranges: PerturbationRanges,
    /// Monte Carlo samples per controller.
    pub samples: usize,
    /// Seed of the draws and the sensor noise (the check is reproducible).
    pub seed: u64,
    /// When a completed case is not acceptable (issue #15).
    #[serde(default)]
    pub thresholds: VerdictThresholds,
    /// One summary per controller: the exported M-STA first.
    pub controllers: Vec<ControllerSummary>,
}

/// One controller's results over all perturbed plants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// `msta` (the exported parameters) or `pi_benchmark`.
    pub label: String,
    /// The controller (a scenario `controller` object on the wire).
    pub controller: sim_core::control::ControllerConfig,
    /// Plants run (corners, nominal included, plus Monte Carlo samples).
    pub cases: usize,
    /// RMS and max error on the nominal plant, m.
    pub nominal_rms_error_m: Option<f64>,
    pub nominal_max_error_m: Option<f64>,
    /// The worst RMS error over all completed cases, m, and its case.
    pub worst_rms_error_m: Option<f64>,
    pub worst_rms_case: Option<String>,
    /// The worst max error over all completed cases, m, and its case.
    pub worst_max_error_m: Option<f64>,
    pub worst_max_case: Option<String>,
    /// Median and 90th percentile of the Monte Carlo max errors, m.
    pub monte_carlo_max_error_p50_m: Option<f64>,
    pub monte_carlo_max_error_p90_m: Option<f64>,
    /// Median and 90th percentile of the Monte Carlo RMS errors, m.
    pub monte_carlo_rms_error_p50_m: Option<f64>,
    pub monte_carlo_rms_error_p90_m: Option<f64>,
    /// Cases that diverged or showed a limit cycle at a dwell.
    pub unstable_cases: Vec<String>,
    /// Cases beyond a threshold of `thresholds` (unstable ones included).
    #[serde(default)]
    pub not_acceptable: Vec<String>,
    /// Share of the Monte Carlo cases that are acceptable.
    #[serde(default)]
    pub monte_carlo_acceptable_share: Option<f64>,
}

impl Robustness {
    /// Summarise a report. The exported controller's label becomes `msta`
    /// whatever the job called it.
    pub fn from_report(r: &RobustnessReport) -> Self {
        Self {
            ranges: r.options.ranges,
            samples: r.options.samples,
            seed: r.options.seed,
            thresholds: r.options.thresholds,
            controllers: r.controllers.iter().map(ControllerSummary::of).collect(),
        }
    }

    /// The summary of one controller by label.
    pub fn controller(&self, label: &str) -> Option<&ControllerSummary> {
        self.controllers.iter().find(|c| c.label == label)
    }
}

impl ControllerSummary {
    fn of(c: &ControllerRobustness) -> Self {
        let nominal = c
            .corners
            .iter()
            .find(|k| k.case.name == "nominal")
            .and_then(|k| k.outcome.metrics());
        let label = match c.label.as_str() {
            "pi_benchmark" => "pi_benchmark".to_string(),
            _ if c.controller.kind() == "msta" => "msta".to_string(),
            other => other.to_string(),
        };
        Self {
            label,
            controller: c.controller.clone(),
            cases: c.corners.len() + c.monte_carlo.len(),
            nominal_rms_error_m: nominal.map(|m| m.rms_error_m),
            nominal_max_error_m: nominal.map(|m| m.max_error_m),
            worst_rms_error_m: c.worst_rms_error.as_ref().map(|w| w.value_m),
            worst_rms_case: c.worst_rms_error.as_ref().map(|w| w.case.clone()),
            worst_max_error_m: c.worst_max_error.as_ref().map(|w| w.value_m),
            worst_max_case: c.worst_max_error.as_ref().map(|w| w.case.clone()),
            monte_carlo_max_error_p50_m: c.max_error_m.map(|d| d.p50),
            monte_carlo_max_error_p90_m: c.max_error_m.map(|d| d.p90),
            monte_carlo_rms_error_p50_m: c.rms_error_m.map(|d| d.p50),
            monte_carlo_rms_error_p90_m: c.rms_error_m.map(|d| d.p90),
            unstable_cases: c.unstable_cases.clone(),
            not_acceptable: c.not_acceptable.clone(),
            monte_carlo_acceptable_share: c.monte_carlo_acceptable_share,
        }
    }

    /// One plain-text line for the commissioning log.
    pub fn line(&self) -> String {
        let mm = |m: f64| format!("{:.3} mm", m * 1e3);
        let mut s = format!("{}: {} perturbed plants", self.label, self.cases);
        if let (Some(v), Some(case)) = (self.worst_max_error_m, &self.worst_max_case) {
            s.push_str(&format!("; worst max error {} ({case})", mm(v)));
        }
        if let (Some(v), Some(case)) = (self.worst_rms_error_m, &self.worst_rms_case) {
            s.push_str(&format!("; worst RMS error {} ({case})", mm(v)));
        }
        if let (Some(p50), Some(p90)) = (
            self.monte_carlo_max_error_p50_m,
            self.monte_carlo_max_error_p90_m,
        ) {
            s.push_str(&format!(
                "; Monte Carlo max error median {} / p90 {}",
                mm(p50),
                mm(p90)
            ));
        }
        if !self.unstable_cases.is_empty() {
            s.push_str(&format!(
                "; unstable or limit-cycling in {}: {}",
                self.unstable_cases.len(),
                self.unstable_cases.join(", ")
            ));
        }
        if self.not_acceptable.is_empty() {
            s.push_str("; every case acceptable (no divergence, limit cycle, or saturation, chattering or error beyond the thresholds)");
        } else {
            s.push_str(&format!(
                "; NOT ACCEPTABLE in {} (saturation, chattering, error or stability beyond the thresholds): {}",
                self.not_acceptable.len(),
                self.not_acceptable.join(", ")
            ));
        }
        s
    }

    /// Display name for tables.
    pub fn title(&self) -> &str {
        match self.label.as_str() {
            "msta" => "M-STA + AGC",
            "pi_benchmark" => "PI benchmark",
            other => other,
        }
    }
}
