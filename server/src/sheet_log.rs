//! What the parameter sheet reads of a session's commissioning log
//! (issue #16: this was in `http/sheet.rs`): the latest `verify` (the PI
//! benchmark and whether the exported parameters are verified), the latest
//! `robustness` check of exactly the exported controller, the latest sweep
//! of each step, and the log section's lines, each kind matched on
//! [`LogEvent`], not read by key name.

use sim_core::control::ControllerConfig;
use sim_core::tuning::{MstaParams, Step};
use web::sheet::{self, Benchmark, Context, LogEntry};

use crate::log::{self, LogEvent, LogKind};
use crate::store::{LogEntry as StoredEntry, LogOrder, SessionRecord, Store, StoreError};

/// What the sheet reads of the log, newest first, each part within the
/// `--max-log-page-bytes` budget (issue #17: it read up to 10 000 entries
/// whatever they weighed).
pub struct SheetLog {
    /// The latest entries the sheet cites: verify, robustness, sweeps.
    evidence: Vec<StoredEntry>,
    /// The latest entries of every kind but `cycle_metrics`, for the log
    /// section; `omitted` if older ones did not fit.
    recent: Vec<StoredEntry>,
    omitted: bool,
}

/// Entries of each part at most (the wizard's log is hundreds long).
const SHEET_LOG_ENTRIES: i64 = 10_000;

impl SheetLog {
    /// Read the cited entries and the recent log of session `id`.
    pub async fn read(store: &Store, id: &str, budget: usize) -> Result<Self, StoreError> {
        let cited = [LogKind::Verify, LogKind::Robustness, LogKind::TuningSweep]
            .map(|k| k.as_str().to_string());
        let evidence = store
            .read_log_page(
                id.to_string(),
                (0, None),
                SHEET_LOG_ENTRIES,
                cited.to_vec(),
                LogOrder::NewestFirst,
                budget,
            )
            .await?;
        let recent = store
            .read_recent_log_except(
                id.to_string(),
                LogKind::CycleMetrics,
                SHEET_LOG_ENTRIES,
                budget,
            )
            .await?;
        Ok(SheetLog {
            evidence: evidence.entries,
            omitted: recent.next.is_some(),
            recent: recent.entries,
        })
    }

    /// Are the session's current parameters (set `param_set`) verified? The
    /// latest verify is of the highest parameter set verified so far.
    pub fn verified(&self, param_set: i64) -> bool {
        latest_verify(&self.evidence).is_some_and(|e| e.param_set == param_set)
    }

    /// Session name, id, the latest PI benchmark, the robustness check of
    /// the current controller, the sweeps behind its values and the log.
    pub fn context(
        &self,
        rec: &SessionRecord,
        current: &ControllerConfig,
        cat: &valve_catalog::Catalog,
    ) -> Context {
        Context {
            axis_name: Some(rec.name.clone()),
            session_id: Some(rec.id.clone()),
            session_name: Some(rec.name.clone()),
            valve: catalog_valve(&rec.scenario, cat),
            benchmark: benchmark_of(&self.evidence),
            robustness: robustness_of(&self.evidence, current),
            choices: choices_of(&self.evidence, current),
            log: log_lines(self),
            ..Context::default()
        }
    }
}

/// The PI benchmark of the latest `verify` (`log` newest first); none if
/// that entry does not read as a verify (an older verify is of older
/// parameters).
fn benchmark_of(log: &[StoredEntry]) -> Option<Benchmark> {
    match &latest_verify(log)?.event {
        LogEvent::Verify(v) => Some(benchmark(v)),
        _ => None,
    }
}

/// The newest row stored as a `verify` (`log` newest first), read or not:
/// its parameter set is the column's, and an unreadable newest verify is
/// not replaced by an older one.
fn latest_verify(log: &[StoredEntry]) -> Option<&StoredEntry> {
    log.iter()
        .find(|e| e.event.kind_name() == LogKind::Verify.as_str())
}

/// The calibration in force as the sheet states it (issue #12).
pub fn calibration(c: crate::calibration::CalibrationInfo) -> sheet::Calibration {
    use sheet::calibration::{CalibrationEstimate, CalibrationTrace};
    let trace = |m: &crate::calibration::MeasurementRef| CalibrationTrace {
        id: m.id,
        name: m.name.clone(),
        map: m.map.clone(),
        samples: m.samples,
        duration_s: m.duration_s,
    };
    let estimate = |e: &sim_core::identify::Estimate| CalibrationEstimate {
        param: e.param.name().into(),
        nominal: e.nominal,
        value: e.value,
        std: e.std,
        identifiable: e.identifiable,
    };
    sheet::Calibration {
        accepted_utc: sheet::input::iso_from_unix(c.t_ms.div_euclid(1000)),
        log_seq: c.seq.unwrap_or(0),
        identification_seq: c.identification,
        measurements: c.measurements.iter().map(trace).collect(),
        holdout: c.holdout.iter().map(trace).collect(),
        estimates: c.estimates.iter().map(estimate).collect(),
        null_offset: c.null_offset,
    }
}

/// The log section, oldest first; a first line says when older entries
/// did not fit the budget (the full log is `GET …/log`, paged).
fn log_lines(log: &SheetLog) -> Vec<LogEntry> {
    let mut lines: Vec<LogEntry> = log.recent.iter().rev().map(log_line).collect();
    if log.omitted {
        let at = lines.first().map(|l| l.at.clone()).unwrap_or_default();
        let text = "earlier entries omitted (over --max-log-page-bytes); the session's GET …/log pages through the whole log";
        lines.insert(
            0,
            LogEntry {
                at,
                step: "log".into(),
                text: text.into(),
            },
        );
    }
    lines
}

/// The catalogue entry of `axis.valve.catalog_id` with its sources, if any.
fn catalog_valve(
    doc: &crate::store::SessionScenario,
    cat: &valve_catalog::Catalog,
) -> Option<sheet::Component> {
    let detail = cat.detail(doc.axis()?.valve.catalog_id.as_deref()?)?;
    Some(sheet::component_from_catalog(
        &detail.valve.entry,
        &detail.sources,
    ))
}

/// The latest `robustness` entry run with exactly `current` (the job logs
/// the normalised controller it checked); `log` is newest first.
fn robustness_of(log: &[StoredEntry], current: &ControllerConfig) -> Option<sheet::Robustness> {
    log.iter().find_map(|e| match &e.event {
        LogEvent::Robustness(r) if r.controller == *current => {
            Some(sheet::Robustness::from_report(&r.report))
        }
        _ => None,
    })
}

/// The latest sweep of each step next to the exported value (`log`
/// newest first).
fn choices_of(log: &[StoredEntry], current: &ControllerConfig) -> Vec<sheet::StepChoice> {
    let Some(params) = MstaParams::from_config(current) else {
        return Vec::new();
    };
    [Step::GammaBar, Step::IntegralWindow, Step::Delta]
        .into_iter()
        .filter_map(|step| {
            let o = log.iter().find_map(|e| match &e.event {
                LogEvent::TuningSweep(s) if s.outcome.sweep.step == step => Some(&s.outcome),
                _ => None,
            })?;
            let runs = o.sweep.points.len();
            Some(sheet::StepChoice::new(
                step,
                &o.recommendation,
                params.get(step),
                runs,
            ))
        })
        .collect()
}

/// The PI side of a `verify` entry.
fn benchmark(v: &log::Verified) -> Benchmark {
    let pi = &v.pi_benchmark;
    Benchmark {
        controller: pi.config.clone(),
        metrics: (&pi.metrics).into(),
    }
}

fn log_line(e: &StoredEntry) -> LogEntry {
    let text = match &e.event {
        LogEvent::Created(log::ControllerSet { controller })
        | LogEvent::Controller(log::ControllerChanged { controller, .. }) => {
            // Compact JSON, as the sheet printed the section before it was typed.
            let json = serde_json::to_value(controller).unwrap_or_default();
            format!("parameter set {}: {json}", e.param_set)
        }
        LogEvent::Wizard(w) => format!("{} → {}", w.from, w.to),
        LogEvent::Evaluation(ev) => metrics_text(&ev.metrics),
        LogEvent::Verify(v) => metrics_text(&v.controller.metrics),
        LogEvent::Robustness(r) => {
            let r = sheet::Robustness::from_report(&r.report);
            let lines: Vec<String> = r.controllers.iter().map(|c| c.line()).collect();
            lines.join(" · ")
        }
        LogEvent::TuningSweep(s) => sweep_text(&s.outcome),
        LogEvent::Scenario(_) => "axis changed".into(),
        LogEvent::Measurement(m) => format!(
            "measurement {} imported: {} samples, {:.2} s",
            m.name, m.samples, m.duration_s
        ),
        LogEvent::Identification(d) => format!(
            "identification on {}: {}",
            names(&d.measurements),
            if d.converged {
                "converged"
            } else {
                "did not converge (nothing changed)"
            }
        ),
        LogEvent::Calibration(c) => format!(
            "axis calibrated from identification {} on {}",
            c.identification,
            names(&c.measurements)
        ),
        LogEvent::CalibrationReverted(r) => format!(
            "calibration {} reverted: the axis before it restored",
            r.calibration
        ),
        other => other
            .data()
            .map_or_else(|e| e.to_string(), |d| d.to_string()),
    };
    LogEntry {
        at: sheet::input::iso_from_unix(e.t_ms.div_euclid(1000)),
        step: e.event.kind_name().to_string(),
        text,
    }
}

/// "name (#id), …" of the traces a measured-data entry used (issue #12).
fn names(list: &[crate::calibration::MeasurementRef]) -> String {
    let names: Vec<String> = list
        .iter()
        .map(|m| format!("{} (#{})", m.name, m.id))
        .collect();
    names.join(", ")
}

/// "sweep of gamma_bar (12 runs): 6.3500 recommended: <reason>".
fn sweep_text(o: &log::SweepOutcome) -> String {
    let rec = &o.recommendation;
    format!(
        "sweep of {} ({} runs): {:.4} recommended: {}",
        rec.parameter,
        o.sweep.points.len(),
        rec.value,
        rec.reason
    )
}

/// RMS and max error of a run's metrics ("–" for one that is not a number).
fn metrics_text(m: &sim_core::metrics::Metrics) -> String {
    let mm = |v: f64| {
        if v.is_finite() {
            format!("{:.3} mm", v * 1e3)
        } else {
            "–".into()
        }
    };
    format!(
        "RMS error {}, max error {}",
        mm(m.rms_error_m),
        mm(m.max_error_m)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};

    fn entry(seq: i64, param_set: i64, kind: &str, data: Value) -> StoredEntry {
        StoredEntry {
            seq,
            t_ms: 0,
            param_set,
            event: LogEvent::from_stored(kind.into(), data),
        }
    }

    fn verify(param_set: i64) -> Value {
        let (pi, design) = log::fixtures::pi_benchmark();
        json!({
            "controller": {"config": log::fixtures::msta(), "metrics": metrics(1e-4, 2e-4)},
            "pi_benchmark": {"config": pi, "design": design, "metrics": metrics(3e-4, 5e-4)},
            "ratio_to_pi": {"rms_error": null, "max_error": null},
            "param_set": param_set
        })
    }

    #[test]
    fn only_a_verify_of_the_current_parameter_set_verifies() {
        let log = SheetLog {
            evidence: vec![
                entry(9, 5, "verify", verify(5)),
                entry(4, 3, "verify", verify(3)),
            ],
            recent: vec![],
            omitted: false,
        };
        assert!(log.verified(5));
        assert!(
            !log.verified(7),
            "parameters changed after the newest verify"
        );
        let none = SheetLog {
            evidence: vec![],
            recent: vec![],
            omitted: false,
        };
        assert!(!none.verified(1));
    }

    /// SPEC §6 metrics of a run with these errors, as the server logged
    /// them before issue #14 (no max_chamber_pressure_pa, relief_energy_j).
    fn metrics(rms_m: f64, max_m: f64) -> Value {
        json!({
            "samples": 100, "duration_s": 1.0, "rms_error_m": rms_m, "max_error_m": max_m,
            "steady_state_error_m": 0.0, "max_overshoot_m": 0.0, "max_settling_time_s": null,
            "rms_u": 0.1, "max_abs_u": 0.2, "saturation_share": 0.0,
            "chattering_index_per_s": 0.0, "limit_cycle_detected": false,
            "limit_cycle_p2p_m": 0.0, "settling_band_m": 1e-4, "moves": [], "dwells": []
        })
    }

    fn verify_with_pi(kp: f64, param_set: i64) -> Value {
        let mut v = verify(param_set);
        v["pi_benchmark"]["config"]["kp"] = json!(kp);
        v["pi_benchmark"]["metrics"] = metrics(2e-4, 4e-4);
        v
    }

    /// A robustness entry of `controller`, told apart by its seed.
    fn robustness(controller: &ControllerConfig, seed: u64) -> Value {
        let report = sim_core::tuning::RobustnessReport {
            options: sim_core::tuning::RobustnessOptions {
                seed,
                ..Default::default()
            },
            controllers: vec![],
        };
        let mut data = serde_json::to_value(report).unwrap();
        data["controller"] = serde_json::to_value(controller).unwrap();
        data
    }

    fn msta(gamma_bar: f64) -> ControllerConfig {
        MstaParams {
            gamma_bar,
            delta: 8.0,
            integral_window_m: 2e-4,
            error_unit_m: 1e-3,
            compensator: Default::default(),
            adaptation: None,
        }
        .to_config()
    }

    #[test]
    fn the_sheet_cites_the_latest_verify_and_the_latest_check_of_the_exported_controller() {
        let (current, other) = (msta(4.0), msta(6.0));
        // Newest first, as `read` returns them.
        let evidence = vec![
            entry(12, 6, "robustness", robustness(&other, 30)),
            entry(11, 5, "verify", verify_with_pi(7.0, 5)),
            entry(10, 5, "robustness", robustness(&current, 20)),
            entry(8, 5, "robustness", robustness(&current, 10)),
            entry(7, 4, "verify", verify_with_pi(3.0, 4)),
        ];
        assert!(
            evidence.iter().all(|e| e.event.kind().is_some()),
            "the fixtures read as their kinds"
        );
        let bench = benchmark_of(&evidence).expect("the newest verify's PI");
        let mut pi: Value = log::fixtures::pi_benchmark().0;
        pi["kp"] = json!(7.0);
        let pi: ControllerConfig = serde_json::from_value(pi).unwrap();
        assert_eq!(bench.controller, pi, "typed, as the log holds it");
        let r = robustness_of(&evidence, &current).expect("a check of the current controller");
        assert_eq!(r.seed, 20, "the newest check of exactly this controller");
        let r = robustness_of(&evidence, &other).expect("a check of the other one");
        assert_eq!(r.seed, 30);
        assert!(
            robustness_of(&evidence, &msta(5.0)).is_none(),
            "never checked"
        );
        // A newest verify whose metrics do not read (the entry is kept as
        // stored) is not replaced by an older one (that is of other parameters).
        let mut unread = verify_with_pi(9.0, 6);
        unread["pi_benchmark"]["metrics"] = json!({});
        let mut newer = vec![entry(13, 6, "verify", unread)];
        assert_eq!(newer[0].event.kind(), None, "kept as stored");
        newer.extend(evidence);
        assert!(benchmark_of(&newer).is_none());
        let log = SheetLog {
            evidence: newer,
            recent: vec![],
            omitted: false,
        };
        assert!(log.verified(6), "its parameter set is the row's");
    }

    #[test]
    fn log_lines_read_each_kind_and_keep_unknown_ones_as_stored() {
        let log = SheetLog {
            evidence: vec![],
            recent: vec![
                entry(4, 3, "note", json!({"text": "hi"})),
                entry(3, 3, "verify", verify(3)),
                entry(2, 1, "wizard", json!({"from": "setup", "to": "step1"})),
            ],
            omitted: true,
        };
        let lines = log_lines(&log);
        let text: Vec<(&str, &str)> = lines
            .iter()
            .map(|l| (l.step.as_str(), l.text.as_str()))
            .collect();
        assert_eq!(text[0].0, "log", "the omitted-entries line comes first");
        assert_eq!(
            &text[1..],
            [
                ("wizard", "setup → step1"),
                ("verify", "RMS error 0.100 mm, max error 0.200 mm"),
                ("note", r#"{"text":"hi"}"#),
            ]
        );
    }
}
