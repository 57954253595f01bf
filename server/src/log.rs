//! The commissioning log's entries as one tagged type (issue #16): each kind
//! with its data, `{"kind": "<kind>", "data": {…}}` on the wire and the
//! same `kind` and `data` columns in the SQLite store as before the type
//! existed. Producers build a [`LogEvent`]; readers match on it instead of
//! comparing kind strings and reading data by key name.
//!
//! Every entry holds sim-core's types: a scenario and an axis in their
//! serde form (what the user sent, keys in schema order), a controller as
//! the validated one (every field, defaults filled in), metrics, the PI
//! design.
//!
//! A stored row this server cannot read as its kind (written by another
//! version, or edited by hand) is kept as [`LogEvent::Unrecognised`]: served
//! as stored and ignored by every reader, never a panic or an error.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::control::ControllerConfig;
use sim_core::linear::PiDesign;
use sim_core::metrics::Metrics;
use sim_core::scenario::raw::{RawAxis, RawScenario};
use sim_core::tuning::{
    CornerCheck, Criteria, NominalPass, Recommendation, RobustnessReport, SweepPlants, SweepResult,
    Targets,
};
use utoipa::ToSchema;

/// Who asked for a change (recorded in the log).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ChangeSource {
    Rest,
    Stream,
    Wizard,
}

/// One log entry's kind and data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", content = "data", rename_all = "snake_case")]
pub enum LogEvent {
    /// The session was created with its first parameter set.
    Created(ControllerSet),
    /// A new controller section (a new parameter set).
    Controller(ControllerChanged),
    /// A whole new scenario (a new parameter set: the plant may differ).
    Scenario(Box<ScenarioChanged>),
    Rename(Renamed),
    Speed(SpeedChanged),
    /// The wizard moved between steps.
    Wizard(WizardMoved),
    /// One pass of the live program (kept for the newest `--max-cycle-rows`).
    CycleMetrics(CycleMetrics),
    /// One batch pass of the program (`POST …/evaluate`).
    Evaluation(Evaluated),
    /// The M-STA against the PI benchmark (`POST …/verify`), without traces.
    Verify(Box<Verified>),
    /// A session sweep's result (`POST …/tuning/jobs`, job `sweep`).
    TuningSweep(Box<TuningSweep>),
    /// A session robustness check's result.
    Robustness(Box<RobustnessChecked>),
    /// A measurement imported (issue #12).
    Measurement(MeasurementImported),
    /// An identification's result, offered as a calibration.
    Identification(Box<Identified>),
    /// An identification accepted: the axis replaced (a new parameter set).
    Calibration(Box<Calibrated>),
    /// The newest calibration undone (a new parameter set).
    CalibrationReverted(Box<CalibrationReverted>),
    /// A row this server cannot read as its kind: served as stored.
    #[serde(untagged, skip_deserializing)]
    Unrecognised(StoredEvent),
}

/// A stored row's kind and data as they are (see [`LogEvent::Unrecognised`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredEvent {
    pub kind: String,
    pub data: Value,
}

/// The controller in force after the change (every field, defaults filled in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ControllerSet {
    pub controller: ControllerConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ControllerChanged {
    pub controller: ControllerConfig,
    pub source: ChangeSource,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ScenarioChanged {
    /// The new SPEC §7 document as sent.
    pub scenario: RawScenario,
    pub source: ChangeSource,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Renamed {
    pub from: String,
    pub to: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpeedChanged {
    pub speed: f64,
}

/// Step slugs (`setup`, `step1`, …).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WizardMoved {
    pub from: String,
    pub to: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CycleMetrics {
    /// Pass number of the live run, from 1.
    pub cycle: u64,
    pub metrics: Metrics,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Evaluated {
    /// The controller that ran (normalised, all fields).
    pub controller: ControllerConfig,
    pub metrics: Metrics,
}

/// `{controller, pi_benchmark, ratio_to_pi, param_set}` of `POST …/verify`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Verified {
    pub controller: VerifiedRun,
    pub pi_benchmark: BenchmarkRun,
    pub ratio_to_pi: RatioToPi,
    /// The parameter set verified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub param_set: Option<i64>,
}

/// The session's controller (normalised, all fields) and its metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VerifiedRun {
    pub config: ControllerConfig,
    pub metrics: Metrics,
}

/// The automatically designed PI benchmark, its design and metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BenchmarkRun {
    pub config: ControllerConfig,
    /// The PI design (gains and the figures they came from).
    pub design: PiDesign,
    pub metrics: Metrics,
}

/// The M-STA's errors over the PI's (null when the PI's is zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RatioToPi {
    pub rms_error: Option<f64>,
    pub max_error: Option<f64>,
}

impl RatioToPi {
    /// `ours` over the PI benchmark's `pi`, each error where the PI's is > 0.
    pub fn of(ours: &Metrics, pi: &Metrics) -> Self {
        let ratio = |a: f64, b: f64| (b > 0.0).then(|| a / b);
        Self {
            rms_error: ratio(ours.rms_error_m, pi.rms_error_m),
            max_error: ratio(ours.max_error_m, pi.max_error_m),
        }
    }
}

/// A finished sweep: the job's result and the controller it started from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TuningSweep {
    #[serde(flatten)]
    pub outcome: SweepOutcome,
    /// The session's controller when the sweep started (normalised).
    pub controller: ControllerConfig,
}

/// The result of a sweep job (its `result`, and the log's `tuning_sweep`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepOutcome {
    pub sweep: SweepResult,
    pub recommendation: Recommendation,
    pub targets: Targets,
    pub criteria: Criteria,
    /// `auto`, `nominal` or `corners`: as asked.
    pub plants: SweepPlants,
    /// `nominal` or `corners`: the plants that judged.
    pub judged_on: SweepPlants,
    #[serde(default)]
    pub corner_check: Option<CornerCheck>,
    #[serde(default)]
    pub nominal_pass: Option<Box<NominalPass>>,
}

/// A finished robustness check and the controller it checked (normalised).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RobustnessChecked {
    #[serde(flatten)]
    pub report: RobustnessReport,
    pub controller: ControllerConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MeasurementImported {
    /// Id within the session.
    pub measurement: i64,
    pub name: String,
    pub samples: usize,
    pub duration_s: f64,
    /// Column mapping it was imported with.
    pub map: String,
    /// Counts of the import report's issues by kind.
    #[schema(value_type = trace_import::IssueCounts)]
    pub issues: Value,
}

/// An identification's result with the axis it ran on and the calibrated one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Identified {
    /// The job that ran it.
    pub job: String,
    pub converged: bool,
    #[schema(value_type = sim_core::identify::Identification)]
    pub identification: Value,
    pub measurements: Vec<crate::calibration::MeasurementRef>,
    pub holdout: Vec<crate::calibration::MeasurementRef>,
    pub axis_before: RawAxis,
    pub axis_after: RawAxis,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Calibrated {
    /// Log seq of the identification accepted.
    pub identification: i64,
    pub measurements: Vec<crate::calibration::MeasurementRef>,
    pub holdout: Vec<crate::calibration::MeasurementRef>,
    pub axis_before: RawAxis,
    pub axis_after: RawAxis,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CalibrationReverted {
    /// Log seq of the calibration undone.
    pub calibration: i64,
    pub axis_restored: RawAxis,
    pub axis_removed: RawAxis,
}

/// A log kind without its data (filters and counts in SQL).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogKind {
    Created,
    Controller,
    Scenario,
    Rename,
    Speed,
    Wizard,
    CycleMetrics,
    Evaluation,
    Verify,
    TuningSweep,
    Robustness,
    Measurement,
    Identification,
    Calibration,
    CalibrationReverted,
}

impl LogKind {
    /// Every kind, in the order of [`LogEvent`]'s variants.
    pub const ALL: [LogKind; 15] = [
        Self::Created,
        Self::Controller,
        Self::Scenario,
        Self::Rename,
        Self::Speed,
        Self::Wizard,
        Self::CycleMetrics,
        Self::Evaluation,
        Self::Verify,
        Self::TuningSweep,
        Self::Robustness,
        Self::Measurement,
        Self::Identification,
        Self::Calibration,
        Self::CalibrationReverted,
    ];

    /// The stored and wire name (`kind`); the same as [`LogEvent`]'s tag,
    /// which a test checks for every kind.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Created => "created",
            Self::Controller => "controller",
            Self::Scenario => "scenario",
            Self::Rename => "rename",
            Self::Speed => "speed",
            Self::Wizard => "wizard",
            Self::CycleMetrics => "cycle_metrics",
            Self::Evaluation => "evaluation",
            Self::Verify => "verify",
            Self::TuningSweep => "tuning_sweep",
            Self::Robustness => "robustness",
            Self::Measurement => "measurement",
            Self::Identification => "identification",
            Self::Calibration => "calibration",
            Self::CalibrationReverted => "calibration_reverted",
        }
    }

    /// An entry of this kind installs a new controller parameter set: the
    /// controller or the plant changed, so earlier runs no longer describe it.
    pub fn starts_param_set(self) -> bool {
        matches!(
            self,
            Self::Created
                | Self::Controller
                | Self::Scenario
                | Self::Calibration
                | Self::CalibrationReverted
        )
    }
}

impl LogEvent {
    /// The kind, or `None` for a row this server does not read.
    pub fn kind(&self) -> Option<LogKind> {
        Some(match self {
            Self::Created(_) => LogKind::Created,
            Self::Controller(_) => LogKind::Controller,
            Self::Scenario(_) => LogKind::Scenario,
            Self::Rename(_) => LogKind::Rename,
            Self::Speed(_) => LogKind::Speed,
            Self::Wizard(_) => LogKind::Wizard,
            Self::CycleMetrics(_) => LogKind::CycleMetrics,
            Self::Evaluation(_) => LogKind::Evaluation,
            Self::Verify(_) => LogKind::Verify,
            Self::TuningSweep(_) => LogKind::TuningSweep,
            Self::Robustness(_) => LogKind::Robustness,
            Self::Measurement(_) => LogKind::Measurement,
            Self::Identification(_) => LogKind::Identification,
            Self::Calibration(_) => LogKind::Calibration,
            Self::CalibrationReverted(_) => LogKind::CalibrationReverted,
            Self::Unrecognised(_) => return None,
        })
    }

    /// The `kind` column.
    pub fn kind_name(&self) -> &str {
        match (self.kind(), self) {
            (Some(k), _) => k.as_str(),
            (None, Self::Unrecognised(s)) => &s.kind,
            (None, _) => "",
        }
    }

    /// Does this entry install a new parameter set?
    pub fn starts_param_set(&self) -> bool {
        self.kind().is_some_and(LogKind::starts_param_set)
    }

    /// The `data` column (an object for every kind this server writes).
    pub fn data(&self) -> Result<Value, serde_json::Error> {
        match self {
            Self::Unrecognised(s) => Ok(s.data.clone()),
            known => Ok(serde_json::to_value(known)?
                .get_mut("data")
                .map(Value::take)
                .unwrap_or(Value::Null)),
        }
    }

    /// A stored row; a kind or data this server cannot read is kept as
    /// [`LogEvent::Unrecognised`] (never an error: the log stays readable).
    pub fn from_stored(kind: String, data: Value) -> Self {
        let tagged = serde_json::json!({ "kind": kind, "data": data });
        serde_json::from_value(tagged).unwrap_or(Self::Unrecognised(StoredEvent { kind, data }))
    }
}

/// Metrics as this server logged them, for tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use serde_json::Value;
    use sim_core::control::ControllerConfig;
    use sim_core::metrics::Metrics;

    /// A run's metrics as the server stored them before issue #14 added
    /// `max_chamber_pressure_pa` and `relief_energy_j`: `to_value(&Metrics)`
    /// written out, keys sorted (serde_json's map), no NaN (sim-core's
    /// metrics are finite for a run that finished).
    pub const METRICS_BEFORE_ISSUE_14: &str = r#"{"chattering_index_per_s":12.5,"duration_s":11.0,"dwells":[{"error_p2p_m":1e-5,"limit_cycle":false,"oscillation_hz":0.0,"position_m":0.5,"steady_state_error_m":2e-6,"t_end_s":3.0,"t_start_s":2.0}],"limit_cycle_detected":false,"limit_cycle_p2p_m":0.0,"max_abs_u":0.8,"max_error_m":0.0005,"max_overshoot_m":1e-5,"max_settling_time_s":null,"moves":[{"from_m":0.1,"max_error_m":0.0005,"overshoot_m":1e-5,"settling_time_s":0.05,"t_end_s":2.0,"t_start_s":1.0,"to_m":0.5}],"rms_error_m":0.0001,"rms_u":0.3,"samples":11000,"saturation_share":0.0,"settling_band_m":0.0005,"steady_state_error_m":2e-6}"#;

    /// [`METRICS_BEFORE_ISSUE_14`] as the type.
    pub fn metrics() -> Metrics {
        serde_json::from_str(METRICS_BEFORE_ISSUE_14).expect("logged metrics read")
    }

    /// An M-STA as a run logs it: `to_value` of the validated section.
    pub fn msta() -> Value {
        let c = ControllerConfig::examples()
            .into_iter()
            .find(|c| c.kind() == "msta")
            .expect("the registry has the M-STA");
        serde_json::to_value(c).expect("a controller serialises")
    }

    /// A verify's PI benchmark (config, design) on the axis-2 preset, as
    /// `to_value` of sim-core's types wrote them.
    pub fn pi_benchmark() -> (Value, Value) {
        let doc = sim_core::presets::scenario_document("axis2_tc1").expect("preset");
        let sc = sim_core::Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid");
        let pi = sim_core::linear::benchmark_pi(&sc.plant).expect("a PI design");
        (
            serde_json::to_value(pi.pi_config()).expect("serialises"),
            serde_json::to_value(pi).expect("serialises"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{msta, pi_benchmark};
    use super::*;
    use serde_json::json;

    /// One row of each kind in the shape the server wrote before the type
    /// existed (taken from the `json!` literals it replaced and from
    /// responses of a running server).
    fn fixtures() -> Vec<(&'static str, Value)> {
        // The controller as every entry logs it: validated, every field.
        let controller = msta();
        let (pi_config, pi_design) = pi_benchmark();
        let (a1, a2) = axes();
        let metrics = serde_json::to_value(fixtures::metrics()).unwrap();
        let mref =
            json!({"id": 1, "name": "m", "map": "default", "samples": 100, "duration_s": 1.0});
        let robust = robustness_report();
        let mut robust_data = robust.clone();
        robust_data["controller"] = controller.clone();
        let mut sweep = sweep_outcome();
        sweep["controller"] = controller.clone();
        vec![
            ("created", json!({ "controller": controller })),
            (
                "controller",
                json!({ "controller": controller, "source": "rest" }),
            ),
            (
                "scenario",
                json!({ "scenario": scenario_document(), "source": "stream" }),
            ),
            ("rename", json!({ "from": "a", "to": "b" })),
            ("speed", json!({ "speed": 2.0 })),
            ("wizard", json!({ "from": "setup", "to": "step1" })),
            ("cycle_metrics", json!({ "cycle": 3, "metrics": metrics })),
            (
                "evaluation",
                json!({ "controller": controller, "metrics": metrics }),
            ),
            (
                "verify",
                json!({
                    "controller": {"config": controller, "metrics": metrics},
                    "pi_benchmark": {"config": pi_config, "design": pi_design, "metrics": metrics},
                    "ratio_to_pi": {"rms_error": 0.5, "max_error": null},
                    "param_set": 4
                }),
            ),
            ("tuning_sweep", sweep),
            ("robustness", robust_data),
            (
                "measurement",
                json!({ "measurement": 1, "name": "m", "samples": 100,
                "duration_s": 1.0, "map": "default", "issues": {"gap": 0} }),
            ),
            (
                "identification",
                json!({ "job": "tj1x0", "converged": true,
                "identification": {"converged": true, "estimates": []},
                "measurements": [mref], "holdout": [], "axis_before": a1, "axis_after": a2 }),
            ),
            (
                "calibration",
                json!({ "identification": 7, "measurements": [mref], "holdout": [],
                "axis_before": a1, "axis_after": a2 }),
            ),
            (
                "calibration_reverted",
                json!({ "calibration": 8, "axis_restored": a1, "axis_removed": a2 }),
            ),
        ]
    }

    /// Two axes as the log holds them (serde form), before and after a
    /// calibration of the Coulomb friction.
    fn axes() -> (Value, Value) {
        let doc = scenario_document();
        let mut after = doc["axis"].clone();
        after["friction"]["coulomb_n"] = json!(612.5);
        (doc["axis"].clone(), after)
    }

    /// A scenario as the log holds it: the document in its serde form.
    fn scenario_document() -> Value {
        let doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
        serde_json::to_value(RawScenario::from_value(&doc).unwrap()).unwrap()
    }

    fn robustness_report() -> Value {
        let doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
        let sc = sim_core::Scenario::from_value(doc, &sim_core::NoCatalog).unwrap();
        let options = sim_core::tuning::RobustnessOptions {
            samples: 2,
            ..Default::default()
        };
        let list = vec![("msta".to_string(), sc.controller.clone())];
        let ev = sim_core::tuning::ScenarioEval::new(&sc);
        let eval =
            |p: &sim_core::PlantParams, c: &sim_core::control::ControllerConfig| ev.run(p, c);
        let r = sim_core::tuning::robustness_check(
            &sc.plant,
            &list,
            &options,
            &eval,
            &sim_core::tuning::Progress::new(),
        )
        .unwrap();
        serde_json::to_value(r).unwrap()
    }

    fn sweep_outcome() -> Value {
        let doc = sim_core::presets::scenario_document("axis2_tc1").unwrap();
        let sc = sim_core::Scenario::from_value(doc, &sim_core::NoCatalog).unwrap();
        let out = crate::jobs::tuning::sweep_for_tests(&sc, &[2.0, 4.0]);
        serde_json::to_value(out).unwrap()
    }

    #[test]
    fn every_kind_reads_its_old_shape_and_writes_it_back_unchanged() {
        let rows = fixtures();
        assert_eq!(rows.len(), LogKind::ALL.len(), "a fixture per kind");
        for ((kind, data), expected) in rows.into_iter().zip(LogKind::ALL) {
            let e = LogEvent::from_stored(kind.into(), data.clone());
            assert_eq!(e.kind(), Some(expected), "{kind} reads as its kind");
            assert_eq!(e.kind_name(), kind);
            assert_eq!(
                e.data().unwrap(),
                data,
                "{kind}: the stored data round-trips"
            );
            let wire = serde_json::to_value(&e).unwrap();
            assert_eq!(
                wire,
                json!({ "kind": kind, "data": data }),
                "{kind} on the wire"
            );
        }
    }

    #[test]
    fn unknown_kinds_and_unreadable_data_are_kept_as_stored() {
        for (kind, data) in [
            ("note", json!({"i": 1})),
            ("speed", json!({"speed": "fast"})),
            ("wizard", json!(null)),
            ("", json!([1, 2])),
        ] {
            let e = LogEvent::from_stored(kind.into(), data.clone());
            assert_eq!(e.kind(), None, "{kind}");
            assert_eq!(e.kind_name(), kind);
            assert!(!e.starts_param_set());
            assert_eq!(e.data().unwrap(), data);
            let wire = serde_json::to_value(&e).unwrap();
            assert_eq!(wire, json!({ "kind": kind, "data": data }));
        }
    }

    #[test]
    fn a_verify_logged_before_param_set_was_added_still_reads() {
        let m = serde_json::to_value(fixtures::metrics()).unwrap();
        let (pi, design) = pi_benchmark();
        let old = json!({
            "controller": {"config": msta(), "metrics": m},
            "pi_benchmark": {"config": pi, "design": design, "metrics": m},
            "ratio_to_pi": {"rms_error": null, "max_error": null}
        });
        let e = LogEvent::from_stored("verify".into(), old.clone());
        assert!(matches!(&e, LogEvent::Verify(v) if v.param_set.is_none()));
        assert_eq!(e.data().unwrap(), old);
    }

    /// Metrics logged before issue #14 (no max_chamber_pressure_pa, no
    /// relief_energy_j) read as sim-core's type in each kind that holds
    /// them, the two later figures 0; metrics that are not the type (a hand
    /// edit) leave the entry as stored, never an error.
    #[test]
    fn metrics_logged_before_issue_14_read_as_the_type() {
        let old: Value = serde_json::from_str(fixtures::METRICS_BEFORE_ISSUE_14).unwrap();
        let c = msta();
        let (pi, design) = pi_benchmark();
        let rows = [
            ("cycle_metrics", json!({"cycle": 2, "metrics": old})),
            ("evaluation", json!({"controller": c, "metrics": old})),
            (
                "verify",
                json!({"controller": {"config": c, "metrics": old},
                       "pi_benchmark": {"config": pi, "design": design, "metrics": old},
                       "ratio_to_pi": {"rms_error": 1.0, "max_error": 1.0}}),
            ),
        ];
        for (kind, data) in rows {
            let m = match LogEvent::from_stored(kind.into(), data) {
                LogEvent::CycleMetrics(c) => c.metrics,
                LogEvent::Evaluation(e) => e.metrics,
                LogEvent::Verify(v) => {
                    assert_eq!(v.pi_benchmark.metrics, v.controller.metrics);
                    v.controller.metrics
                }
                other => panic!("{kind} read as {other:?}"),
            };
            assert_eq!(
                (m.samples, m.rms_error_m, m.max_error_m),
                (11000, 1e-4, 5e-4)
            );
            assert_eq!(m.max_settling_time_s, None);
            assert_eq!(m.moves[0].settling_time_s, Some(0.05));
            assert_eq!(m.dwells[0].steady_state_error_m, 2e-6);
            assert_eq!((m.max_chamber_pressure_pa, m.relief_energy_j), (0.0, 0.0));
        }
        let edited = json!({"cycle": 2, "metrics": {"rms_error_m": "small"}});
        let e = LogEvent::from_stored("cycle_metrics".into(), edited.clone());
        assert_eq!((e.kind(), e.data().unwrap()), (None, edited));
    }

    /// Before the session's controller was typed, `created` and `controller`
    /// logged the section as the user sent it: it reads as sim-core's type
    /// with the defaults filled in (one that is not the type stays as stored).
    #[test]
    fn a_parameter_set_logged_as_sent_reads_as_the_type() {
        let sent = json!({"kind": "msta", "gamma_bar": 4, "delta": 8.0});
        for (kind, data) in [
            ("created", json!({"controller": sent})),
            (
                "controller",
                json!({"controller": sent, "source": "wizard"}),
            ),
        ] {
            let e = LogEvent::from_stored(kind.into(), data);
            let (LogEvent::Created(ControllerSet { controller })
            | LogEvent::Controller(ControllerChanged { controller, .. })) = &e
            else {
                panic!("read as {e:?}")
            };
            assert_eq!(controller.kind(), "msta");
            let data = e.data().unwrap();
            assert_eq!(data["controller"]["gamma_bar"], json!(4.0), "{kind}");
            assert_eq!(data["controller"]["error_unit_m"], json!(0.001), "{kind}");
            let bad = json!({"controller": {"kind": "pid", "kp": 1}, "source": "rest"});
            let e = LogEvent::from_stored(kind.into(), bad.clone());
            assert_eq!((e.kind(), e.data().unwrap()), (None, bad), "{kind}");
        }
    }

    /// Before the controller was typed, an `evaluation` logged the session's
    /// controller section as the user sent it (defaults left out, integers
    /// as integers): it reads as sim-core's type with the defaults filled
    /// in, and is served so (the run's controller, every field).
    #[test]
    fn an_evaluation_logged_with_the_section_as_sent_reads_as_the_type() {
        let m = serde_json::to_value(fixtures::metrics()).unwrap();
        let sent = json!({"kind": "msta", "gamma_bar": 4, "delta": 8.0});
        let e = LogEvent::from_stored(
            "evaluation".into(),
            json!({"controller": sent, "metrics": m}),
        );
        let LogEvent::Evaluation(ev) = &e else {
            panic!("read as {e:?}")
        };
        assert_eq!(
            ev.controller,
            ControllerConfig::Msta {
                gamma_bar: 4.0,
                delta: 8.0,
                integral_window_m: 0.0,
                error_unit_m: 0.001,
                compensator: sim_core::control::Compensator::Agc,
                adaptation: None,
            }
        );
        let data = e.data().unwrap();
        assert_eq!(data["controller"]["gamma_bar"], json!(4.0));
        assert_eq!(data["controller"]["error_unit_m"], json!(0.001));
        assert_eq!(data["metrics"], m);
    }

    /// A controller or PI design that is not sim-core's type (a kind this
    /// server does not have, a hand edit, a design missing its figures)
    /// leaves the entry as stored: served unchanged, ignored by readers.
    #[test]
    fn a_controller_or_design_that_is_not_the_type_leaves_the_entry_as_stored() {
        let m = serde_json::to_value(fixtures::metrics()).unwrap();
        let (pi, design) = pi_benchmark();
        let verify = |config: Value, pi: Value, design: Value| {
            json!({
                "controller": {"config": config, "metrics": m},
                "pi_benchmark": {"config": pi, "design": design, "metrics": m},
                "ratio_to_pi": {"rms_error": 0.5, "max_error": null}
            })
        };
        let mut no_margins = design.clone();
        no_margins.as_object_mut().unwrap().remove("margins");
        let rows = [
            (
                "evaluation",
                json!({"controller": {"kind": "pid", "kp": 1.0}, "metrics": m}),
            ),
            (
                "evaluation",
                json!({"controller": {"kind": "msta"}, "metrics": m}),
            ),
            (
                "verify",
                verify(json!({"kind": "msta"}), pi.clone(), design.clone()),
            ),
            (
                "verify",
                verify(msta(), json!({"kind": "pi", "kp": 4.0}), design),
            ),
            ("verify", verify(msta(), pi.clone(), json!({}))),
            ("verify", verify(msta(), pi, no_margins)),
            (
                "robustness",
                json!({"controller": {"kind": "msta", "gamma_bar": "4"}}),
            ),
            (
                "scenario",
                json!({ "scenario": {"schema": "hydrotune/scenario/1"}, "source": "stream" }),
            ),
            (
                "calibration_reverted",
                json!({ "calibration": 8, "axis_restored": {"a": 1}, "axis_removed": {"a": 2} }),
            ),
        ];
        for (kind, data) in rows {
            let e = LogEvent::from_stored(kind.into(), data.clone());
            assert_eq!(e.kind(), None, "{kind}: {data}");
            assert_eq!(e.kind_name(), kind);
            assert_eq!(e.data().unwrap(), data);
            assert_eq!(
                serde_json::to_value(&e).unwrap(),
                json!({ "kind": kind, "data": data })
            );
        }
    }

    #[test]
    fn parameter_changes_are_the_kinds_that_change_controller_or_plant() {
        let starts: Vec<&str> = LogKind::ALL
            .into_iter()
            .filter(|k| k.starts_param_set())
            .map(LogKind::as_str)
            .collect();
        assert_eq!(
            starts,
            [
                "created",
                "controller",
                "scenario",
                "calibration",
                "calibration_reverted"
            ]
        );
    }
}
