//! Background jobs (issue #7; out of the HTTP layer in issue #16): a
//! bounded table of jobs with their progress and outcome, owned by the
//! server state, and the one way a job runs ([`spawn`]): it holds a batch
//! slot, its CPU work runs under `spawn_blocking` (a tuning job's grid
//! points in parallel on the rayon pool), a cancelled job's result is
//! dropped, and a job attached to a session writes its result to the
//! session's log *before* it reports `done`, so a client that saw `done`
//! finds the evidence in the log and a restart loses nothing that was
//! reported finished. What the jobs compute: [`tuning`] (sweeps,
//! commissioning, robustness), [`identify`] and [`import`] (issue #12).

pub mod identify;
pub mod import;
pub mod tuning;

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use serde::Serialize;
use sim_core::tuning::{Progress, ProgressSnapshot};
use sim_core::{ScenarioError, SimError};
use thiserror::Error;
use utoipa::ToSchema;

use crate::state::AppState;

/// Why a job did not start (the client may retry: slots and table entries
/// free as jobs finish).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SpawnError {
    #[error("all batch-run slots are busy (--max-batch); retry shortly")]
    SlotsBusy,
    #[error("the job table is full of running jobs (--max-jobs); retry shortly")]
    TableFull,
    /// The server is shutting down: a job started now would outlive it.
    #[error("the server is shutting down")]
    ShuttingDown,
}

/// Why a job ended without a result: a cancelled job's state is
/// `cancelled`, any other's `failed` with this as its `error` (the text is
/// what the job reported before it had a type).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum JobError {
    /// Cancelled before or while its work ran (DELETE, the session deleted,
    /// shutdown).
    #[error("cancelled")]
    Cancelled,
    /// An option found out of range while the job ran (a grid, a value).
    #[error(transparent)]
    Invalid(ScenarioError),
    /// A simulation failed (an identification's runs).
    #[error(transparent)]
    Simulation(SimError),
    /// A run of a tuning evaluation failed (sim-core's tuning reports a
    /// failed run of its grid as text).
    #[error("{0}")]
    Run(String),
    /// The measurement was refused, or could not be stored.
    #[error("{0}")]
    Import(String),
    #[error("the session was deleted while the job ran")]
    SessionDeleted,
    #[error("the result could not be logged: {0}")]
    NotLogged(String),
    #[error("the logged identification was not found")]
    LoggedResultMissing,
    #[error("the {0} job panicked")]
    Panicked(JobKind),
}

impl From<SimError> for JobError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Cancelled { .. } => Self::Cancelled,
            other => Self::Simulation(other),
        }
    }
}

impl From<sim_core::tuning::SweepError> for JobError {
    fn from(e: sim_core::tuning::SweepError) -> Self {
        use sim_core::tuning::SweepError as E;
        match e {
            E::Invalid(e) => Self::Invalid(e),
            E::Cancelled(_) => Self::Cancelled,
        }
    }
}

impl From<ScenarioError> for JobError {
    fn from(e: ScenarioError) -> Self {
        Self::Invalid(e)
    }
}

/// Take a batch slot, register a `kind` job and run `work` on the blocking
/// pool; `after` (given the job id and the work's value) runs before the
/// job reports `done`, so what it records is there once a client sees
/// `done`. A job cancelled while `work` ran ends `cancelled` whatever `work`
/// returned (the runs in flight stop early, so their figures are no result)
/// and `after` does not run.
pub fn spawn<T, W, A, F>(
    state: &AppState,
    kind: JobKind,
    session_id: Option<String>,
    work: W,
    after: A,
) -> Result<JobStatus, SpawnError>
where
    T: Send + 'static,
    W: FnOnce(&Progress) -> Result<T, JobError> + Send + 'static,
    A: FnOnce(String, T) -> F + Send + 'static,
    F: Future<Output = Result<JobResult, JobError>> + Send,
{
    let permit = state
        .batch
        .clone()
        .try_acquire_owned()
        .map_err(|_| SpawnError::SlotsBusy)?;
    let job = Job::new(kind, session_id);
    let id = state.jobs.register(job.clone())?;
    let status = job.status(&id);
    tokio::spawn(async move {
        // The slot is held until the outcome is recorded: a client that sees
        // it free finds the job finished.
        let _permit = permit;
        let worker = job.clone();
        let ran = tokio::task::spawn_blocking(move || {
            let out = work(&worker.progress);
            if worker.progress.is_cancelled() {
                return Err(JobError::Cancelled);
            }
            out
        })
        .await;
        let out = match ran {
            Ok(Ok(v)) => after(id, v).await,
            Ok(Err(e)) => Err(e),
            Err(_) => Err(JobError::Panicked(kind)),
        };
        job.finish(out);
    });
    Ok(status)
}

/// What a job computes (`job` of its status).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    /// One step's parameter swept (`jobs::tuning`).
    Sweep,
    /// Steps 2–4, verification and robustness (as `hydrotune tune`).
    Commission,
    /// The controller (and the PI benchmark) on perturbed plants.
    Robustness,
    /// The twin fitted to measurements (`jobs::identify`).
    Identify,
    /// A measured trace parsed and stored (`jobs::import`).
    Import,
}

impl JobKind {
    /// The name on the wire (`job` of the status).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Sweep => "sweep",
            Self::Commission => "commission",
            Self::Robustness => "robustness",
            Self::Identify => "identify",
            Self::Import => "import",
        }
    }
}

impl std::fmt::Display for JobKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where a job is (`state` of its status).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Running,
    /// Finished with a `result`.
    Done,
    /// Cancelled (DELETE, the session deleted, shutdown): no result.
    Cancelled,
    /// Ended with an `error`.
    Failed,
}

/// A job's state for `GET /api/v1/tuning/jobs/{id}`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobStatus {
    pub id: String,
    pub job: JobKind,
    /// The session the job belongs to (its result is logged there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub session_id: Option<String>,
    pub state: JobState,
    /// `{done, total, fraction, cancelled}` in simulation runs.
    pub progress: ProgressSnapshot,
    /// The result (when `done`): a sweep with its recommendation, a
    /// commissioning report, a robustness report, an identification or an
    /// imported measurement.
    pub result: Option<JobResult>,
    /// Why it failed (when `failed`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A finished job's `result` by its `job`, typed until it is serialised
/// in the job's status (untagged: the `job` beside it says which).
#[derive(Debug, Clone, Serialize, ToSchema)]
#[serde(untagged)]
pub enum JobResult {
    Sweep(Box<crate::log::SweepOutcome>),
    Commission(Box<CommissionResult>),
    Robustness(Box<sim_core::tuning::RobustnessReport>),
    Identify(Box<identify::IdentificationResult>),
    Import(Box<crate::store::measurements::ImportedView>),
}

/// A commissioning job's result.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CommissionResult {
    pub report: sim_core::tuning::CommissioningReport,
    /// Where the PI benchmark came from (`scenario` or `linear_design`);
    /// null without a benchmark.
    pub benchmark_source: Option<String>,
}

/// One job: what it is, how far it got and, once finished, its outcome.
pub struct Job {
    kind: JobKind,
    session_id: Option<String>,
    pub progress: Progress,
    outcome: Mutex<Option<Result<JobResult, JobError>>>,
}

impl Job {
    pub fn new(kind: JobKind, session_id: Option<String>) -> Arc<Self> {
        Arc::new(Self {
            kind,
            session_id,
            progress: Progress::new(),
            outcome: Mutex::new(None),
        })
    }

    fn outcome(&self) -> MutexGuard<'_, Option<Result<JobResult, JobError>>> {
        // A panic while holding this lock cannot leave a half-written value.
        self.outcome.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Record the outcome; the job is finished from now on.
    pub fn finish(&self, out: Result<JobResult, JobError>) {
        *self.outcome() = Some(out);
    }

    pub fn is_finished(&self) -> bool {
        self.outcome().is_some()
    }

    /// The job's state as reported over HTTP.
    pub fn status(&self, id: &str) -> JobStatus {
        let snap = self.progress.snapshot();
        let (state, result, error) = match self.outcome().clone() {
            None => (JobState::Running, None, None),
            Some(Ok(v)) => (JobState::Done, Some(v), None),
            Some(Err(JobError::Cancelled)) => (JobState::Cancelled, None, None),
            Some(Err(_)) if snap.cancelled => (JobState::Cancelled, None, None),
            Some(Err(e)) => (JobState::Failed, None, Some(e.to_string())),
        };
        JobStatus {
            id: id.into(),
            job: self.kind,
            session_id: self.session_id.clone(),
            state,
            progress: snap,
            result,
            error,
        }
    }
}

/// The job table. At most `capacity` jobs are kept: registering a job when
/// full forgets the oldest finished one; if none has finished the new job is
/// refused (running jobs are also bounded by the batch slots).
pub struct JobRegistry {
    capacity: usize,
    next: AtomicU64,
    /// Set by [`JobRegistry::cancel_all`] (shutdown), under the table lock:
    /// no job registers after the cancel that would have stopped it.
    closed: AtomicBool,
    /// id → (registration number, job). A std mutex is right: it is held
    /// only for look-ups and inserts, never across an `.await`.
    table: Mutex<HashMap<String, (u64, Arc<Job>)>>,
}

impl JobRegistry {
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            next: AtomicU64::new(1),
            closed: AtomicBool::new(false),
            table: Mutex::new(HashMap::new()),
        }
    }

    fn table(&self) -> MutexGuard<'_, HashMap<String, (u64, Arc<Job>)>> {
        self.table.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Add a job; its id, unless the table is full of running jobs or the
    /// server is shutting down.
    pub fn register(&self, job: Arc<Job>) -> Result<String, SpawnError> {
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        // Not guessable from the counter alone (ids appear in URLs).
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let id = format!("tj{n}x{nanos:08x}");
        let mut t = self.table();
        if self.closed.load(Ordering::Relaxed) {
            return Err(SpawnError::ShuttingDown);
        }
        if t.len() >= self.capacity {
            let oldest_finished = t
                .iter()
                .filter(|(_, (_, j))| j.is_finished())
                .min_by_key(|(_, (seq, _))| *seq)
                .map(|(k, _)| k.clone())
                .ok_or(SpawnError::TableFull)?;
            t.remove(&oldest_finished);
        }
        t.insert(id.clone(), (n, job));
        Ok(id)
    }

    pub fn find(&self, id: &str) -> Option<Arc<Job>> {
        self.table().get(id).map(|(_, j)| j.clone())
    }

    pub fn remove(&self, id: &str) {
        self.table().remove(id);
    }

    /// Cancel every running job of a session (it is being deleted).
    pub fn cancel_session(&self, session_id: &str) {
        self.cancel_where(|j| j.session_id.as_deref() == Some(session_id));
    }

    /// Cancel every running job and refuse new ones (the server shuts
    /// down: no new run starts and tuning runs in flight stop, so shutdown
    /// does not wait for a long check).
    pub fn cancel_all(&self) {
        let table = self.table();
        self.closed.store(true, Ordering::Relaxed);
        Self::cancel_in(&table, |_| true);
    }

    fn cancel_where(&self, pick: impl Fn(&Job) -> bool) {
        Self::cancel_in(&self.table(), pick);
    }

    fn cancel_in(table: &HashMap<String, (u64, Arc<Job>)>, pick: impl Fn(&Job) -> bool) {
        for (_, job) in table.values() {
            if pick(job) && !job.is_finished() {
                job.progress.cancel();
            }
        }
    }

    pub fn len(&self) -> usize {
        self.table().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    /// A finished robustness check of nothing.
    fn result() -> JobResult {
        JobResult::Robustness(Box::new(sim_core::tuning::RobustnessReport {
            options: Default::default(),
            controllers: vec![],
        }))
    }

    #[test]
    fn a_full_table_forgets_the_oldest_finished_job() {
        let reg = JobRegistry::new(2);
        let a = Job::new(JobKind::Sweep, None);
        let b = Job::new(JobKind::Sweep, None);
        let ida = reg.register(a.clone()).unwrap();
        let idb = reg.register(b.clone()).unwrap();
        // Both running: no room.
        assert_eq!(
            reg.register(Job::new(JobKind::Sweep, None)),
            Err(SpawnError::TableFull)
        );
        b.finish(Ok(result()));
        a.finish(Ok(result()));
        let idc = reg.register(Job::new(JobKind::Sweep, None)).unwrap();
        assert!(reg.find(&ida).is_none(), "a was registered first");
        assert!(reg.find(&idb).is_some());
        assert!(reg.find(&idc).is_some());
        assert_eq!(reg.len(), 2);
    }

    #[test]
    fn status_follows_the_outcome() {
        let job = Job::new(JobKind::Robustness, Some("s1".into()));
        assert_eq!(job.status("j").state, JobState::Running);
        job.progress.cancel();
        job.finish(Err(JobError::Run("a run stopped early".into())));
        assert_eq!(
            job.status("j").state,
            JobState::Cancelled,
            "cancelled, whatever it returned"
        );
        let failed = Job::new(JobKind::Sweep, None);
        let diverged = SimError::Diverged {
            t_s: 2.0,
            what: "x_P".into(),
        };
        failed.finish(Err(diverged.clone().into()));
        let s = failed.status("k");
        assert_eq!(
            (s.state, s.error),
            (JobState::Failed, Some(diverged.to_string()))
        );
        let done = Job::new(JobKind::Robustness, None);
        done.finish(Ok(result()));
        let v = serde_json::to_value(done.status("d")).unwrap();
        // The wire names the enums keep (the strings before issue #16).
        assert_eq!(
            (&v["state"], &v["job"]),
            (&json!("done"), &json!("robustness"))
        );
        assert_eq!(v["result"]["controllers"], json!([]));
        assert!(v.get("error").is_none());
    }

    #[test]
    fn deleting_a_session_cancels_only_its_running_jobs() {
        let reg = JobRegistry::new(8);
        let mine = Job::new(JobKind::Sweep, Some("s1".into()));
        let other = Job::new(JobKind::Sweep, Some("s2".into()));
        reg.register(mine.clone()).unwrap();
        reg.register(other.clone()).unwrap();
        reg.cancel_session("s1");
        assert!(mine.progress.is_cancelled());
        assert!(!other.progress.is_cancelled());
    }

    #[test]
    fn after_shutdown_cancelled_every_job_none_registers() {
        let reg = JobRegistry::new(8);
        let running = Job::new(JobKind::Sweep, None);
        reg.register(running.clone()).unwrap();
        reg.cancel_all();
        assert!(running.progress.is_cancelled());
        assert_eq!(
            reg.register(Job::new(JobKind::Sweep, None)),
            Err(SpawnError::ShuttingDown)
        );
    }
}
