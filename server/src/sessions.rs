//! Session operations shared by the REST handlers and the WebSocket: create,
//! change (name, scenario, controller, speed, wizard step) with validation
//! and a log entry per change in one transaction, then the live side effects.

use std::time::Duration;

use rusqlite::Transaction;
use serde::Deserialize;
use serde_json::Value;
use sim_core::control::ControllerConfig;
use sim_core::scenario::raw::RawScenario;
use sim_core::{Scenario, ScenarioError};
use thiserror::Error;
use utoipa::ToSchema;

use crate::engine;
use crate::live::{Attached, Command, OnCycle, PlantFactory, RunnerConfig, StartError, StopReason};
use crate::log::{self, LogEvent, LogKind};
use crate::state::AppState;
use crate::store::sessions::{ModifyFn, count_log};
use crate::store::{SessionRecord, SessionScenario, StoreError, now_ms};
use crate::wizard::{self, Facts, Need, WizardStep};

/// Body of `PATCH /api/v1/sessions/{id}`; every field optional.
// The scenario and the controller arrive as JSON (any JSON: the answer to
// one that is not a document is a scenario error naming the field, as for
// `POST …/sessions`) and are read into their types inside the change.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionPatch {
    pub name: Option<String>,
    /// A whole new scenario document (SPEC §7; JSON Schema at
    /// `/api/v1/schema/scenario.json`); restarts a running live simulation.
    #[schema(value_type = Option<sim_core::scenario::raw::RawScenario>)]
    pub scenario: Option<Value>,
    /// New controller section (SPEC §7 table); takes effect on the next control sample.
    #[schema(value_type = Option<sim_core::control::ControllerConfig>)]
    pub controller: Option<Value>,
    /// Live speed-up, 0 < speed ≤ --max-speed.
    pub speed: Option<f64>,
    /// Move the wizard (same checks as /wizard/next and /wizard/back).
    pub wizard_step: Option<String>,
    /// Refuse with 409 unless the session is at this revision (optimistic locking).
    pub revision: Option<i64>,
}

pub use crate::log::ChangeSource;

/// Why a session operation was refused or failed. The HTTP layer maps each
/// to a status and the JSON error body in one place (`http::error`).
#[derive(Debug, Error)]
pub enum SessionError {
    #[error("session not found")]
    NotFound,
    #[error("name must have 1–200 characters")]
    InvalidName,
    #[error("speed must be in (0, {max}]")]
    InvalidSpeed { max: f64 },
    /// The scenario (at JSON path `field`) is not an object.
    #[error("scenario must be a JSON object")]
    NotAnObject { field: String },
    /// The scenario failed sim-core's validation; `prefix` is the JSON path
    /// of the document inside the request.
    #[error("{error}")]
    InvalidScenario {
        error: sim_core::ScenarioError,
        prefix: String,
    },
    #[error("the server holds at most {max} sessions (--max-sessions); delete one")]
    TooManySessions { max: usize },
    #[error("session is at revision {current}, not {asked}")]
    RevisionMismatch { current: i64, asked: i64 },
    #[error("unknown step; steps are {}", WizardStep::slugs().join(", "))]
    UnknownStep,
    #[error("cannot jump from {from} to {to}: advance one step at a time")]
    StepSkipped { from: String, to: String },
    /// Leaving `step` needs `what` (about JSON path `field`).
    #[error("{step} needs: {what}")]
    StepIncomplete {
        step: String,
        what: String,
        field: String,
    },
    #[error("no step {} {here}", if *.forward { "after" } else { "before" })]
    NoSuchStep { forward: bool, here: String },
    /// No live simulation could be attached.
    #[error("{}", live_message(.0))]
    Live(StartError),
    /// Calibration (issue #12): the identification `seq` is not logged.
    #[error("identification not found")]
    IdentificationNotFound,
    #[error(
        "this identification did not converge; it offers no calibration (the axis is unchanged)"
    )]
    NotConverged,
    #[error("the axis changed since this identification ran; run it again on the current axis")]
    AxisChangedSinceIdentification,
    #[error(
        "the axis was edited after the calibration; reverting would undo that edit, so change the axis directly"
    )]
    AxisEditedSinceCalibration,
    #[error("no calibration to revert: the axis is the data sheet's")]
    NoCalibration,
    #[error(transparent)]
    Store(#[from] StoreError),
}

fn live_message(e: &StartError) -> String {
    match e {
        StartError::Full(n) => format!(
            "{n} live simulations are running, each with a viewer (--max-live); \
             a slot frees as soon as the last viewer of one leaves"
        ),
        StartError::TooManyViewers(n) => {
            format!("this session already has {n} viewers (--max-viewers)")
        }
        StartError::ShuttingDown => "the server is shutting down".into(),
        StartError::Spawn => "could not start a live simulation thread".into(),
    }
}

fn check_name(name: &str) -> Result<String, SessionError> {
    let n = name.trim();
    if n.is_empty() || n.chars().count() > 200 {
        return Err(SessionError::InvalidName);
    }
    Ok(n.to_string())
}

fn check_speed(state: &AppState, speed: f64) -> Result<f64, SessionError> {
    let max = state.config.limits.max_speed;
    if speed.is_finite() && speed > 0.0 && speed <= max {
        Ok(speed)
    } else {
        Err(SessionError::InvalidSpeed { max })
    }
}

/// Read the scenario document found at JSON path `prefix` of a request.
fn parse_scenario(doc: &Value, prefix: &str) -> Result<RawScenario, SessionError> {
    if !doc.is_object() {
        return Err(SessionError::NotAnObject {
            field: prefix.into(),
        });
    }
    RawScenario::from_value(doc).map_err(|error| SessionError::InvalidScenario {
        error,
        prefix: prefix.into(),
    })
}

/// Read a controller section sent alone (PATCH, the WebSocket): its errors
/// name `controller…` as when it is read inside a document.
fn parse_controller(section: &Value) -> Result<ControllerConfig, SessionError> {
    serde_path_to_error::deserialize(section).map_err(|e| {
        let path = e.path().to_string();
        let field = match path.as_str() {
            "." => "controller".to_string(),
            p => format!("controller.{p}"),
        };
        SessionError::InvalidScenario {
            error: ScenarioError::new(field, e.inner().to_string()),
            prefix: String::new(),
        }
    })
}

/// Validate a session's (or a request's) scenario held at JSON path `prefix`.
pub fn validate(
    state: &AppState,
    doc: &(impl engine::Document + ?Sized),
    prefix: &str,
) -> Result<Scenario, SessionError> {
    engine::validate(doc, state.resolver.as_ref()).map_err(|error| SessionError::InvalidScenario {
        error,
        prefix: prefix.into(),
    })
}

/// Refuse unless the session is at `revision` (optimistic locking).
pub fn check_revision(rec: &SessionRecord, revision: Option<i64>) -> Result<(), SessionError> {
    match revision {
        Some(asked) if asked != rec.revision => Err(SessionError::RevisionMismatch {
            current: rec.revision,
            asked,
        }),
        _ => Ok(()),
    }
}

fn new_id() -> String {
    format!("{:016x}", rand::random::<u64>())
}

/// Create a session from a validated scenario.
pub async fn create(
    state: &AppState,
    name: &str,
    scenario: Value,
    speed: Option<f64>,
) -> Result<SessionRecord, SessionError> {
    let name = check_name(name)?;
    let speed = speed
        .map(|s| check_speed(state, s))
        .transpose()?
        .unwrap_or(1.0);
    let scenario = parse_scenario(&scenario, "scenario")?;
    validate(state, &scenario, "scenario")?;
    let now = now_ms();
    let controller = scenario.controller.clone();
    let rec = SessionRecord {
        id: new_id(),
        name,
        scenario: SessionScenario::Document(Box::new(scenario)),
        param_set: 0,
        wizard_step: WizardStep::Setup.slug().into(),
        speed,
        created_ms: now,
        updated_ms: now,
        revision: 1,
    };
    let first = LogEvent::Created(log::ControllerSet { controller });
    let max = state.config.limits.max_sessions;
    state
        .store
        .create_session(rec, first, max)
        .await?
        .ok_or(SessionError::TooManySessions { max })
}

pub async fn get(state: &AppState, id: &str) -> Result<SessionRecord, SessionError> {
    state
        .store
        .get_session(id.to_string())
        .await?
        .ok_or(SessionError::NotFound)
}

/// Effects to apply after a change is committed.
#[derive(Default)]
struct After {
    new_controller: Option<Scenario>,
    restart: bool,
    speed: Option<f64>,
}

/// Apply a patch atomically; then tell the live simulation.
pub async fn patch(
    state: &AppState,
    id: &str,
    p: SessionPatch,
    source: ChangeSource,
) -> Result<SessionRecord, SessionError> {
    let name = p.name.as_deref().map(check_name).transpose()?;
    let speed = p.speed.map(|s| check_speed(state, s)).transpose()?;
    let st = state.clone();
    let f: ModifyFn<After, SessionError> = Box::new(move |tx, rec| {
        check_revision(rec, p.revision)?;
        let mut log = Vec::new();
        let mut after = After::default();
        // The document already set (equal as typed values: key order and
        // 1 against 1.0 do not count) is no change: no new parameter set,
        // no restart, no entry.
        let doc = p
            .scenario
            .as_ref()
            .map(|d| parse_scenario(d, "scenario"))
            .transpose()?;
        if let Some(doc) = &doc {
            validate(&st, doc, "scenario")?;
        }
        if let Some(doc) = doc.filter(|d| rec.scenario.raw().ok().as_deref() != Some(d)) {
            rec.scenario = SessionScenario::Document(Box::new(doc.clone()));
            log.push(LogEvent::Scenario(Box::new(log::ScenarioChanged {
                scenario: doc,
                source,
            })));
            after.restart = true;
        }
        if let Some(c) = &p.controller {
            let c = parse_controller(c)?;
            let sc = change_controller(&st, rec, &c, source, &mut log)?;
            after.new_controller = Some(sc);
        }
        // Setting what is already set changes nothing and logs nothing.
        if let Some(n) = name.filter(|n| *n != rec.name) {
            log.push(LogEvent::Rename(log::Renamed {
                from: std::mem::replace(&mut rec.name, n.clone()),
                to: n,
            }));
        }
        if let Some(s) = speed.filter(|s| *s != rec.speed) {
            log.push(LogEvent::Speed(log::SpeedChanged { speed: s }));
            rec.speed = s;
            after.speed = Some(s);
        }
        if let Some(step) = p.wizard_step
            && let Some(sc) = move_wizard(&st, tx, rec, &step, &mut log)?
        {
            after.new_controller = Some(sc);
        }
        Ok((after, log))
    });
    let (rec, after) = modified(state.store.modify(id.to_string(), f).await?)?;
    apply_after(state, &rec, after);
    Ok(rec)
}

/// The outcome of [`crate::store::Store::modify`]: `None` is no such session.
pub fn modified<T>(
    r: Option<Result<(SessionRecord, T), SessionError>>,
) -> Result<(SessionRecord, T), SessionError> {
    r.ok_or(SessionError::NotFound)?
}

/// Replace the controller inside the transaction; the caller logs and applies.
fn change_controller(
    state: &AppState,
    rec: &mut SessionRecord,
    controller: &ControllerConfig,
    source: ChangeSource,
    log: &mut Vec<LogEvent>,
) -> Result<Scenario, SessionError> {
    let doc = rec.scenario.with_controller(controller);
    let sc = validate(state, &doc, "")?;
    log.push(LogEvent::Controller(log::ControllerChanged {
        controller: controller.clone(),
        source,
    }));
    rec.scenario = doc;
    Ok(sc)
}

fn apply_after(state: &AppState, rec: &SessionRecord, after: After) {
    if after.restart {
        state.live.stop(&rec.id, StopReason::ScenarioChanged);
        return;
    }
    let Some(h) = state.live.get(&rec.id) else {
        return;
    };
    if let Some(sc) = after.new_controller {
        h.send(Command::SetController {
            param_set: rec.param_set,
            config: sc.controller,
        });
    }
    if let Some(s) = after.speed {
        h.send(Command::SetSpeed(s));
    }
}

/// Set only the controller (the WebSocket's `set_controller`; the section
/// as sent, read inside the change like a PATCH's).
pub async fn set_controller(
    state: &AppState,
    id: &str,
    controller: Value,
    source: ChangeSource,
) -> Result<SessionRecord, SessionError> {
    let p = SessionPatch {
        controller: Some(controller),
        ..Default::default()
    };
    patch(state, id, p, source).await
}

fn facts_counts(tx: &Transaction<'_>, rec: &SessionRecord) -> Result<(i64, i64), StoreError> {
    let runs = count_log(tx, &rec.id, LogKind::CycleMetrics, rec.param_set)?
        + count_log(tx, &rec.id, LogKind::Evaluation, rec.param_set)?;
    let verifies = count_log(tx, &rec.id, LogKind::Verify, rec.param_set)?;
    Ok((runs, verifies))
}

/// What the current step still needs (for GET …/step).
pub fn needs(
    tx: &Transaction<'_>,
    rec: &SessionRecord,
    resolver: &dyn sim_core::ValveResolver,
) -> Result<Vec<Need>, StoreError> {
    let (runs, verifies) = facts_counts(tx, rec)?;
    let step = step_of(rec);
    let program_blocker = match step {
        WizardStep::Step1 => crate::axis_check::blocker_of(&rec.scenario, resolver),
        _ => None,
    };
    let facts = Facts {
        controller: rec.scenario.controller(),
        runs_with_current_params: runs,
        verifies_with_current_params: verifies,
        program_blocker,
    };
    Ok(wizard::needs_to_leave(step, &facts))
}

/// Move to `target` (one step forward with checks, or any step back).
fn move_wizard(
    state: &AppState,
    tx: &Transaction<'_>,
    rec: &mut SessionRecord,
    target: &str,
    log: &mut Vec<LogEvent>,
) -> Result<Option<Scenario>, SessionError> {
    let to = WizardStep::parse(target).ok_or(SessionError::UnknownStep)?;
    let from = step_of(rec);
    if to.index() > from.index() + 1 {
        return Err(SessionError::StepSkipped {
            from: rec.wizard_step.clone(),
            to: target.into(),
        });
    }
    if Some(to) == from.next() {
        if from == WizardStep::Setup {
            validate(state, &rec.scenario, "scenario")?;
        }
        if let Some(n) = needs(tx, rec, state.resolver.as_ref())?
            .into_iter()
            .find(|n| !n.ok)
        {
            return Err(SessionError::StepIncomplete {
                step: rec.wizard_step.clone(),
                what: n.what,
                field: n.field,
            });
        }
    }
    log.push(LogEvent::Wizard(log::WizardMoved {
        from: rec.wizard_step.clone(),
        to: target.to_string(),
    }));
    rec.wizard_step = to.slug().to_string();
    let current = rec.scenario.controller();
    if let Some(c) = wizard::arrival_controller(to, from, current).filter(|c| Some(c) != current) {
        return change_controller(state, rec, &c, ChangeSource::Wizard, log).map(Some);
    }
    Ok(None)
}

/// The session's step. The store holds only slugs this server wrote; one it
/// cannot read (a hand-edited database) counts as the first step, as before.
pub fn step_of(rec: &SessionRecord) -> WizardStep {
    WizardStep::parse(&rec.wizard_step).unwrap_or(WizardStep::Setup)
}

/// `next` or `back` from the current step.
pub async fn wizard_move(
    state: &AppState,
    id: &str,
    forward: bool,
) -> Result<SessionRecord, SessionError> {
    let rec = get(state, id).await?;
    let here = step_of(&rec);
    let target = match if forward { here.next() } else { here.prev() } {
        Some(t) => t.slug(),
        None => {
            return Err(SessionError::NoSuchStep {
                forward,
                here: rec.wizard_step,
            });
        }
    };
    let p = SessionPatch {
        wizard_step: Some(target.into()),
        revision: Some(rec.revision),
        ..Default::default()
    };
    patch(state, id, p, ChangeSource::Wizard).await
}

/// Attach a viewer to the session's live simulation, started if idle
/// (SPEC §7.1 stream).
pub async fn ensure_live(state: &AppState, id: &str) -> Result<Attached, SessionError> {
    let limits = &state.config.limits;
    if let Some(running) = state.live.attach_running(id, limits.max_viewers) {
        return running.map_err(SessionError::Live);
    }
    let rec = get(state, id).await?;
    let scenario = validate(state, &rec.scenario, "scenario")?;
    let cfg = RunnerConfig {
        session_id: rec.id.clone(),
        param_set: rec.param_set,
        speed: rec.speed,
        sample_rate_hz: limits.sample_rate_hz,
        frame_rate_hz: limits.frame_rate_hz,
        idle_timeout: Duration::from_secs(limits.idle_timeout_s),
        controller: scenario.controller.clone(),
    };
    let store = state.store.clone();
    let sid = rec.id.clone();
    let make = move || {
        let factory: PlantFactory = Box::new(move || {
            engine::SimPlant::new(&scenario).map(|p| Box::new(p) as Box<dyn crate::live::LivePlant>)
        });
        let on_cycle: OnCycle = Box::new(move |cycle: u64, param_set: i64, metrics| {
            let e = LogEvent::CycleMetrics(log::CycleMetrics { cycle, metrics });
            store.submit_log(sid.clone(), param_set, vec![e]);
        });
        (cfg, factory, on_cycle)
    };
    state
        .live
        .attach(id, limits.max_viewers, make)
        .map_err(SessionError::Live)
}

/// Delete a session and stop its live simulation.
pub async fn delete(state: &AppState, id: &str) -> Result<(), SessionError> {
    state.live.stop(id, StopReason::SessionDeleted);
    state.jobs.cancel_session(id);
    if state.store.delete_session(id.to_string()).await? {
        Ok(())
    } else {
        Err(SessionError::NotFound)
    }
}
