//! Tuning jobs (issue #7; out of `http/tuning.rs` in issue #16): sweeps of
//! one tuning step, the whole four-step commissioning and the robustness
//! check, run through [`super::spawn`] with progress and cancel. A session
//! job runs on the session's axis and current parameters (the wizard's
//! steps 2–4 and verify) and its result is logged (`tuning_sweep`,
//! `robustness`) before the job reports `done`.

use serde::Deserialize;
use sim_core::Scenario;
use sim_core::control::ControllerConfig;
use sim_core::tuning::{
    CommissionOptions, Criteria, GridSpec, MstaParams, PointMetrics, Progress, RobustnessOptions,
    ScenarioEval, Step, SweepPlants, Targets, benchmark_for, commission_scenario, delta_grid,
    gamma_bar_grid, judged_sweep, robustness_check, window_grid, worst_over,
};
use thiserror::Error;
use utoipa::ToSchema;

use super::{CommissionResult, JobError, JobKind, JobResult, JobStatus, SpawnError};
use crate::log::{self, LogEvent, SweepOutcome};
use crate::state::AppState;
use crate::store::SessionRecord;

/// Why a tuning job was refused before it started.
#[derive(Debug, Error)]
pub enum TuningError {
    /// An option (or a swept value) is out of range; `field` is its path
    /// in the request.
    #[error("{0}")]
    Invalid(sim_core::ScenarioError),
    /// A session sweep varies the M-STA's parameters.
    #[error(
        "a sweep varies the M-STA's parameters; set controller.kind to \"msta\" first (step 2)"
    )]
    NotMsta,
    /// The valve cannot follow the session's program (issue #11): no
    /// parameters are good.
    #[error("{} {}", .0.message, .0.way_out)]
    ProgramUnfollowable(crate::axis_check::Blocker),
    #[error(
        "a session sweep holds the session's current parameters fixed; change them with PATCH, or use POST /api/v1/tuning/jobs"
    )]
    BaseOnSession,
    #[error(
        "a session runs the steps one by one; commission a scenario with POST /api/v1/tuning/jobs"
    )]
    CommissionOnSession,
    #[error(transparent)]
    Spawn(#[from] SpawnError),
}

/// Start `req` on `scenario` (not logged anywhere).
pub fn start(
    state: &AppState,
    req: JobRequest,
    scenario: Scenario,
) -> Result<JobStatus, TuningError> {
    run(state, req, scenario, None)
}

/// Start a sweep or a robustness check on session `rec` (whose validated
/// scenario is `scenario`): a sweep holds the session's current M-STA
/// fixed; the result is logged under the parameter set it was run with.
pub fn start_for_session(
    state: &AppState,
    mut req: JobRequest,
    rec: &SessionRecord,
    scenario: Scenario,
) -> Result<JobStatus, TuningError> {
    let current = scenario.controller.clone();
    match &mut req {
        JobRequest::Sweep(SweepJob { step, base, .. }) => {
            // A program the valve cannot follow has no good parameters (issue #11).
            if let Some(b) = crate::axis_check::blocker_of(&rec.scenario, state.resolver.as_ref()) {
                return Err(TuningError::ProgramUnfollowable(b));
            }
            if base.is_some() {
                return Err(TuningError::BaseOnSession);
            }
            *base = Some(session_base(&scenario.controller, *step)?);
        }
        JobRequest::Commission { .. } => return Err(TuningError::CommissionOnSession),
        JobRequest::Robustness { .. } => {}
    }
    let log = SessionLog {
        session_id: rec.id.clone(),
        param_set: rec.param_set,
        controller: current,
    };
    run(state, req, scenario, Some(log))
}

/// What to run: `{"job": "<variant>", …fields}` on the wire (the HTTP
/// layer's `parse_request` says why it is parsed externally tagged). On
/// `POST /tuning/jobs` the body also holds the `scenario`; on a session the
/// scenario is the session's, its controller the sweep's `base`, and
/// `commission` is not offered (it would replace the engineer's steps).
#[derive(Debug, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum JobRequest {
    /// Sweep one step's parameter ([`SweepJob`]).
    Sweep(SweepJob),
    /// Steps 2–4, verification and robustness (as `hydrotune tune`).
    Commission {
        #[serde(default)]
        options: CommissionOptions,
    },
    /// The scenario's controller (and the PI benchmark) on perturbed plants.
    Robustness {
        #[serde(default)]
        options: RobustnessOptions,
        /// Also check the PI benchmark (default true).
        #[serde(default = "yes")]
        benchmark: bool,
    },
}

fn yes() -> bool {
    true
}

impl JobRequest {
    pub fn kind(&self) -> JobKind {
        match self {
            Self::Sweep(_) => JobKind::Sweep,
            Self::Commission { .. } => JobKind::Commission,
            Self::Robustness { .. } => JobKind::Robustness,
        }
    }
}

/// The held-fixed parameters of a session sweep: the current M-STA, with
/// step 2's δ = 100 and δ_isw = 0.
fn session_base(c: &ControllerConfig, step: Step) -> Result<MstaParams, TuningError> {
    let base = MstaParams::from_config(c).ok_or(TuningError::NotMsta)?;
    Ok(match step {
        Step::GammaBar => {
            MstaParams::step2_start(base.gamma_bar, base.error_unit_m, base.compensator)
        }
        _ => base,
    })
}

/// Where a session job logs its result: the session, the parameter set and
/// controller it was started with.
struct SessionLog {
    session_id: String,
    param_set: i64,
    controller: ControllerConfig,
}

impl SessionLog {
    /// The log entry for a finished job's result (sessions run only sweeps
    /// and robustness checks: commission is refused before it starts).
    fn entry(&self, outcome: &JobResult) -> Option<LogEvent> {
        let controller = self.controller.clone();
        match outcome {
            JobResult::Sweep(o) => Some(LogEvent::TuningSweep(Box::new(log::TuningSweep {
                outcome: (**o).clone(),
                controller,
            }))),
            JobResult::Robustness(r) => {
                Some(LogEvent::Robustness(Box::new(log::RobustnessChecked {
                    report: (**r).clone(),
                    controller,
                })))
            }
            JobResult::Commission(_) | JobResult::Identify(_) | JobResult::Import(_) => None,
        }
    }
}

/// Check the options, then run the job; a session job's result is logged
/// before the job is `done`.
fn run(
    state: &AppState,
    req: JobRequest,
    scenario: Scenario,
    log: Option<SessionLog>,
) -> Result<JobStatus, TuningError> {
    precheck(&req).map_err(TuningError::Invalid)?;
    let kind = req.kind();
    let session_id = log.as_ref().map(|l| l.session_id.clone());
    let work = move |progress: &Progress| execute(req, &scenario, progress);
    let store = state.store.clone();
    let after = move |_job: String, outcome: JobResult| async move {
        if let Some(log) = &log
            && let Some(entry) = log.entry(&outcome)
        {
            match store
                .append_log(log.session_id.clone(), log.param_set, vec![entry])
                .await
            {
                Ok(true) => {}
                Ok(false) => return Err(JobError::SessionDeleted),
                Err(e) => return Err(JobError::NotLogged(e.to_string())),
            }
        }
        Ok(outcome)
    };
    Ok(super::spawn(state, kind, session_id, work, after)?)
}

/// Option errors are reported before the job starts (422 naming the field).
fn precheck(req: &JobRequest) -> Result<(), sim_core::ScenarioError> {
    match req {
        JobRequest::Sweep(SweepJob {
            criteria,
            values,
            step,
            base,
            ..
        }) => criteria
            .validate("criteria")
            .and_then(|()| check_base(base.as_ref()))
            .and_then(|()| check_values(*step, values.as_deref())),
        JobRequest::Commission { options, .. } => options.validate(),
        JobRequest::Robustness { options, .. } => options.validate("options"),
    }
}

/// Most grid points one sweep may ask for (each is a run of the program).
pub const MAX_SWEEP_VALUES: usize = 64;

fn check_base(base: Option<&MstaParams>) -> Result<(), sim_core::ScenarioError> {
    match base {
        Some(b) => b.to_config().validate("base"),
        None => Ok(()),
    }
}

/// Each value must be admissible for its parameter (named `values[i]`).
fn check_values(step: Step, values: Option<&[f64]>) -> Result<(), sim_core::ScenarioError> {
    let Some(values) = values else {
        return Ok(());
    };
    if values.is_empty() || values.len() > MAX_SWEEP_VALUES {
        return Err(sim_core::ScenarioError::new(
            "values",
            format!(
                "must hold 1 … {MAX_SWEEP_VALUES} values (got {})",
                values.len()
            ),
        ));
    }
    let base = MstaParams::step2_start(1.0, 1e-3, Default::default());
    for (i, v) in values.iter().enumerate() {
        base.with(step, *v)
            .to_config()
            .validate("controller")
            .map_err(|e| sim_core::ScenarioError::new(format!("values[{i}]"), e.message))?;
    }
    Ok(())
}

fn execute(
    req: JobRequest,
    scenario: &Scenario,
    progress: &Progress,
) -> Result<JobResult, JobError> {
    match req {
        JobRequest::Sweep(job) => {
            run_sweep(scenario, job, progress).map(|o| JobResult::Sweep(Box::new(o)))
        }
        JobRequest::Commission { options, .. } => {
            let bench = benchmark_for(scenario);
            let r = commission_scenario(
                scenario,
                bench.as_ref().map(|b| &b.controller),
                &options,
                progress,
            )?;
            Ok(JobResult::Commission(Box::new(CommissionResult {
                report: r,
                benchmark_source: bench.map(|b| b.source),
            })))
        }
        JobRequest::Robustness {
            options, benchmark, ..
        } => {
            let ev = ScenarioEval::new(scenario)
                .with_learning_passes(options.learning_passes)
                .cancelled_by(progress);
            let mut list = vec![(
                scenario.controller.kind().to_string(),
                scenario.controller.clone(),
            )];
            if benchmark
                && let Some(b) = benchmark_for(scenario)
                && b.controller != scenario.controller
            {
                list.push(("pi_benchmark".to_string(), b.controller));
            }
            let eval = |p: &sim_core::PlantParams, c: &ControllerConfig| ev.run(p, c);
            let r = robustness_check(&scenario.plant, &list, &options, &eval, progress)?;
            Ok(JobResult::Robustness(Box::new(r)))
        }
    }
}

/// A sweep request; `values` default to the step's grid (step 3: scaled
/// from the steady-state error measured at `base` with δ_isw = 0).
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepJob {
    pub step: Step,
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// Held-fixed parameters; default: the scenario's msta controller,
    /// else γ̄ = 1, δ = 100, δ_isw = 0.
    #[serde(default)]
    pub base: Option<MstaParams>,
    #[serde(default)]
    pub targets: Targets,
    #[serde(default)]
    pub criteria: Criteria,
    /// `auto` (default: the corner plants judge when the nominal pick
    /// degrades past `criteria.corner_degradation_factor` on them),
    /// `nominal`, or `corners`: each point by its worst of the nominal plant
    /// and the two combined corners.
    #[serde(default)]
    pub plants: SweepPlants,
}

fn run_sweep(
    scenario: &Scenario,
    job: SweepJob,
    progress: &Progress,
) -> Result<SweepOutcome, JobError> {
    let ev = ScenarioEval::new(scenario).cancelled_by(progress);
    let plants = job.plants.plants(&scenario.plant);
    let on_plants = |p: &sim_core::PlantParams, c: &ControllerConfig| ev.run(p, c);
    let eval = |c: &ControllerConfig| worst_over(&plants, c, &on_plants);
    let base = job
        .base
        .or_else(|| MstaParams::from_config(&scenario.controller))
        .unwrap_or(MstaParams::step2_start(1.0, 1e-3, Default::default()));
    let values = match job.values {
        Some(v) => v,
        None => default_values(job.step, &base, scenario, &eval, progress)?,
    };
    progress.add_total(values.len());
    let j = judged_sweep(
        job.step,
        &base,
        &values,
        &scenario.plant,
        job.plants,
        &job.targets,
        &job.criteria,
        &on_plants,
        progress,
    )?;
    Ok(SweepOutcome {
        sweep: j.sweep,
        recommendation: j.recommendation,
        targets: job.targets,
        criteria: job.criteria,
        plants: job.plants,
        judged_on: j.judged_on,
        corner_check: j.corner_check,
        nominal_pass: j.nominal_pass,
    })
}

fn default_values(
    step: Step,
    base: &MstaParams,
    scenario: &Scenario,
    eval: &dyn Fn(&ControllerConfig) -> Result<PointMetrics, String>,
    progress: &Progress,
) -> Result<Vec<f64>, JobError> {
    match step {
        Step::GammaBar => Ok(gamma_bar_grid(&GridSpec::GAMMA_BAR)?),
        Step::Delta => Ok(delta_grid(&GridSpec::DELTA)?),
        Step::IntegralWindow => {
            progress.add_total(1);
            let m =
                eval(&base.with(Step::IntegralWindow, 0.0).to_config()).map_err(JobError::Run)?;
            progress.tick();
            let floor = scenario.plant.sensors.position_resolution_m;
            Ok(window_grid(m.steady_state_error_m, floor))
        }
    }
}

/// A sweep of `values` of γ̄ on `scenario` (the log's fixtures).
#[cfg(test)]
pub(crate) fn sweep_for_tests(scenario: &Scenario, values: &[f64]) -> SweepOutcome {
    match execute(sweep(Step::GammaBar, values), scenario, &Progress::new()) {
        Ok(JobResult::Sweep(o)) => *o,
        _ => panic!("a sweep"),
    }
}

/// A sweep request of `values` of `step`, all else default.
#[cfg(test)]
fn sweep(step: Step, values: &[f64]) -> JobRequest {
    JobRequest::Sweep(SweepJob {
        step,
        values: Some(values.to_vec()),
        base: None,
        targets: Targets::default(),
        criteria: Criteria::default(),
        plants: SweepPlants::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::{Job, JobState};

    fn scenario() -> Scenario {
        let doc = sim_core::presets::scenario_document("axis2_tc1").expect("preset");
        Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid")
    }

    #[test]
    fn a_sweep_job_returns_points_and_a_recommendation() {
        let progress = Progress::new();
        let v = execute(
            sweep(Step::GammaBar, &[1.0, 2.0, 4.0]),
            &scenario(),
            &progress,
        )
        .map(|o| serde_json::to_value(o).unwrap())
        .expect("runs");
        assert_eq!(v["sweep"]["points"].as_array().unwrap().len(), 3);
        assert!(
            v["recommendation"]["reason"]
                .as_str()
                .unwrap()
                .contains("γ̄")
        );
        assert_eq!(progress.snapshot().fraction, 1.0);
    }

    #[test]
    fn a_cancelled_sweep_stops_with_an_error() {
        let job = Job::new(JobKind::Sweep, None);
        job.progress.cancel();
        let req = sweep(Step::Delta, &[100.0, 8.0]);
        let out = execute(req, &scenario(), &job.progress);
        assert_eq!(out.as_ref().err(), Some(&JobError::Cancelled));
        job.finish(out);
        assert_eq!(job.status("j").state, JobState::Cancelled);
    }

    #[test]
    fn sweep_values_are_bounded_and_named() {
        let field = |values: &[f64]| precheck(&sweep(Step::GammaBar, values)).map_err(|e| e.field);
        assert_eq!(field(&[]), Err("values".into()));
        let many: Vec<f64> = (1..=MAX_SWEEP_VALUES + 1).map(|i| i as f64).collect();
        assert_eq!(field(&many), Err("values".into()));
        assert_eq!(field(&[1.0, -2.0]), Err("values[1]".into()));
        assert_eq!(field(&[1.0, 2.0]), Ok(()));
    }

    #[test]
    fn a_session_sweep_of_step_2_holds_delta_100_and_no_integral() {
        let c = MstaParams {
            gamma_bar: 3.0,
            delta: 8.0,
            integral_window_m: 2e-4,
            error_unit_m: 1e-3,
            compensator: Default::default(),
            adaptation: None,
        }
        .to_config();
        let b = session_base(&c, Step::GammaBar).unwrap();
        assert_eq!(
            (b.gamma_bar, b.delta, b.integral_window_m),
            (3.0, 100.0, 0.0)
        );
        let b = session_base(&c, Step::Delta).unwrap();
        assert_eq!((b.delta, b.integral_window_m), (8.0, 2e-4));
        let pi = ControllerConfig::Pi {
            kp: 4.0,
            ki: 4.0,
            kf_pos: 0.45,
            kf_neg: 0.29,
            integral_window_m: 1e-3,
        };
        assert!(matches!(
            session_base(&pi, Step::Delta),
            Err(TuningError::NotMsta)
        ));
    }
}
