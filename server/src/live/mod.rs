//! Live simulations: one actor per session behind a cloneable handle
//! (STYLE 4): commands in over a channel, telemetry out over a `broadcast`
//! (bounded: a slow viewer loses the oldest messages and is told so), the
//! latest status in a `watch`, and a drop guard in the registry that ends
//! the run when its entry goes away.

pub mod clock;
pub mod messages;
pub mod reason;
mod runner;

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};

use sim_core::Sample;
use sim_core::control::ControllerConfig;
use sim_core::metrics::Metrics;
use tokio::sync::{broadcast, watch};

pub use clock::{Clock, ManualClock, SystemClock};
pub use messages::{LiveState, ServerMsg};
pub use reason::{LivePlantError, RunEnd, StopReason};
pub use runner::{Outputs, RunnerConfig};

/// What the live loop needs from a simulation (implemented for sim-core's
/// `Simulation` in `engine`; tests use a toy plant).
pub trait LivePlant: Send + 'static {
    /// Control period, s.
    fn control_period_s(&self) -> f64;
    /// Simulated time, s.
    fn time_s(&self) -> f64;
    /// Advance one control period.
    fn step(&mut self) -> Result<Sample, LivePlantError>;
    /// New controller from the next control sample on.
    fn set_controller(&mut self, config: &ControllerConfig) -> Result<(), LivePlantError>;
    /// Metrics of the reference-program cycle that the last step completed.
    fn take_cycle_metrics(&mut self) -> Option<Metrics>;
    /// The adaptive AGC's ρ̂ (extending, retracting), `None` while no
    /// adaptation is in force (issue #15).
    fn gain_correction(&self) -> Option<[f64; 2]> {
        None
    }
}

/// Commands to a running live simulation.
pub enum Command {
    SetController {
        param_set: i64,
        config: ControllerConfig,
    },
    SetSpeed(f64),
    Stop(StopReason),
}

/// The latest status of a live simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct StatusSnapshot {
    pub state: LiveState,
    pub sim_time_s: f64,
    pub speed: f64,
    pub realtime_factor: f64,
    pub viewers: usize,
    pub param_set: i64,
    pub cycles: u64,
    /// How the run ended (`None` while it starts or runs).
    pub end: Option<RunEnd>,
    /// The controller in force (for a new viewer's `hello`).
    pub controller: ControllerConfig,
}

impl StatusSnapshot {
    pub fn to_msg(&self) -> ServerMsg {
        ServerMsg::Status {
            state: self.state,
            sim_time_s: self.sim_time_s,
            speed: self.speed,
            realtime_factor: self.realtime_factor,
            viewers: self.viewers,
            param_set: self.param_set,
            cycles: self.cycles,
            reason: self.end.as_ref().map(RunEnd::code),
            message: self.message(),
        }
    }

    /// Why the run ended, as text.
    pub fn message(&self) -> Option<String> {
        self.end.as_ref().map(RunEnd::message)
    }

    fn is_live(&self) -> bool {
        matches!(self.state, LiveState::Starting | LiveState::Running)
    }
}

/// One broadcast message: its wire text (serialised once, not per viewer)
/// and, on a run's final status, how the run ended.
#[derive(Debug)]
pub struct Telemetry {
    pub text: Arc<str>,
    pub end: Option<RunEnd>,
}

impl Telemetry {
    pub fn new(msg: &ServerMsg) -> Arc<Self> {
        Arc::new(Self {
            text: Arc::from(msg.to_text()),
            end: None,
        })
    }

    /// A status message; final if `snap` says how the run ended.
    pub fn status(snap: &StatusSnapshot) -> Arc<Self> {
        Arc::new(Self {
            text: Arc::from(snap.to_msg().to_text()),
            end: snap.end.clone(),
        })
    }
}

/// Cloneable handle to one live simulation.
#[derive(Clone)]
pub struct LiveHandle {
    cmd: mpsc::Sender<Command>,
    telemetry: broadcast::Sender<Arc<Telemetry>>,
    status: watch::Receiver<StatusSnapshot>,
    viewers: Arc<AtomicUsize>,
    info: Arc<HandleInfo>,
}

/// Fixed facts of a live run.
struct HandleInfo {
    session_id: String,
    sample_rate_hz: u32,
    frame_rate_hz: u32,
}

/// Counts a viewer while alive. Only the registry hands them out (under its
/// lock), so a run it sees without viewers has none on the way either.
pub struct ViewerGuard(Arc<AtomicUsize>);

impl Drop for ViewerGuard {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A viewer attached to a live run: the handle and its place in the count.
pub struct Attached {
    pub handle: LiveHandle,
    pub guard: ViewerGuard,
}

impl LiveHandle {
    pub fn subscribe(&self) -> broadcast::Receiver<Arc<Telemetry>> {
        self.telemetry.subscribe()
    }

    /// Viewers attached now.
    pub fn viewers(&self) -> usize {
        self.viewers.load(Ordering::Relaxed)
    }

    fn viewer(&self) -> ViewerGuard {
        self.viewers.fetch_add(1, Ordering::Relaxed);
        ViewerGuard(self.viewers.clone())
    }

    pub fn status(&self) -> StatusSnapshot {
        self.status.borrow().clone()
    }

    pub fn status_watch(&self) -> watch::Receiver<StatusSnapshot> {
        self.status.clone()
    }

    pub fn is_live(&self) -> bool {
        self.status.borrow().is_live()
    }

    pub fn session_id(&self) -> &str {
        &self.info.session_id
    }

    pub fn sample_rate_hz(&self) -> u32 {
        self.info.sample_rate_hz
    }

    pub fn frame_rate_hz(&self) -> u32 {
        self.info.frame_rate_hz
    }

    /// The controller in force.
    pub fn controller(&self) -> ControllerConfig {
        self.status.borrow().controller.clone()
    }

    /// Send a command; false if the simulation has ended.
    pub fn send(&self, c: Command) -> bool {
        self.cmd.send(c).is_ok()
    }
}

/// Builds the plant on the live thread (construction can be costly).
pub type PlantFactory = Box<dyn FnOnce() -> Result<Box<dyn LivePlant>, LivePlantError> + Send>;

/// Called with (cycle, param_set, metrics) after each completed cycle.
pub type OnCycle = Box<dyn FnMut(u64, i64, Metrics) + Send>;

/// Why a viewer could not be attached.
#[derive(Debug, PartialEq, Eq)]
pub enum StartError {
    /// `max_live` simulations are running and every one has a viewer.
    Full(usize),
    /// The session's run already has this many viewers (`--max-viewers`).
    TooManyViewers(usize),
    /// The server is shutting down: no new runs.
    ShuttingDown,
    Spawn,
}

/// Drop guard (STYLE 4, mini-redis `DbDropGuard`): the registry's entry for a
/// run owns it; dropping the entry (removal, or the registry itself) ends it.
struct StopOnDrop(mpsc::Sender<Command>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        // After an explicit `Stop` this one is never read: the runner has ended.
        let _ = self.0.send(Command::Stop(StopReason::OwnerGone));
    }
}

/// A registered run.
struct Entry {
    handle: LiveHandle,
    _stop_on_drop: StopOnDrop,
}

#[derive(Default)]
struct Runs {
    by_session: HashMap<String, Entry>,
    /// Set by `stop_all` (shutdown): no new run starts after it.
    closed: bool,
}

/// All live simulations of the server.
pub struct LiveRegistry {
    // A std mutex: held only for map look-ups, never across `.await` (STYLE 5).
    runs: Mutex<Runs>,
    max_live: usize,
    buffer: usize,
    clock: Arc<dyn Clock>,
}

impl LiveRegistry {
    pub fn new(max_live: usize, buffer: usize) -> Self {
        Self {
            runs: Mutex::default(),
            max_live,
            buffer: buffer.max(1),
            clock: Arc::new(SystemClock::default()),
        }
    }

    /// Use `clock` for the runs started from now on (tests step it).
    pub fn with_clock(mut self, clock: Arc<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Runs> {
        // A panic while holding this lock leaves the map consistent (plain inserts).
        self.runs.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The running simulation of a session, if any.
    pub fn get(&self, id: &str) -> Option<LiveHandle> {
        let runs = self.lock();
        let entry = runs.by_session.get(id)?;
        entry.handle.is_live().then(|| entry.handle.clone())
    }

    /// Attach a viewer to the running simulation of `id`; `None` if there
    /// is none (then `attach` starts one).
    pub fn attach_running(
        &self,
        id: &str,
        max_viewers: usize,
    ) -> Option<Result<Attached, StartError>> {
        let runs = self.lock();
        if runs.closed {
            return Some(Err(StartError::ShuttingDown));
        }
        let entry = runs.by_session.get(id).filter(|e| e.handle.is_live())?;
        Some(attach_to(&entry.handle, max_viewers))
    }

    /// Attach a viewer to the running simulation of `id`, started with
    /// `make()` if idle. When `max_live` runs exist, one without viewers
    /// gives up its slot: a slot is free as soon as its last viewer leaves.
    pub fn attach(
        &self,
        id: &str,
        max_viewers: usize,
        make: impl FnOnce() -> (RunnerConfig, PlantFactory, OnCycle),
    ) -> Result<Attached, StartError> {
        let mut runs = self.lock();
        if runs.closed {
            return Err(StartError::ShuttingDown);
        }
        runs.by_session.retain(|_, e| e.handle.is_live());
        if let Some(e) = runs.by_session.get(id) {
            return attach_to(&e.handle, max_viewers);
        }
        if runs.by_session.len() >= self.max_live && !reclaim_a_slot(&mut runs) {
            return Err(StartError::Full(self.max_live));
        }
        let (cfg, factory, on_cycle) = make();
        let entry = self.spawn(cfg, factory, on_cycle)?;
        let attached = attach_to(&entry.handle, max_viewers)?;
        runs.by_session.insert(id.to_string(), entry);
        Ok(attached)
    }

    fn spawn(
        &self,
        cfg: RunnerConfig,
        factory: PlantFactory,
        on_cycle: OnCycle,
    ) -> Result<Entry, StartError> {
        let (cmd, rx) = mpsc::channel();
        let (telemetry, _) = broadcast::channel(self.buffer);
        let (status_tx, status) = watch::channel(starting(&cfg));
        let viewers = Arc::new(AtomicUsize::new(0));
        let info = Arc::new(HandleInfo {
            session_id: cfg.session_id.clone(),
            sample_rate_hz: cfg.sample_rate_hz,
            frame_rate_hz: cfg.frame_rate_hz,
        });
        let out = Outputs {
            telemetry: telemetry.clone(),
            status: status_tx,
            viewers: viewers.clone(),
            on_cycle,
        };
        let clock = self.clock.clone();
        std::thread::Builder::new()
            .name(format!("live-{}", cfg.session_id))
            .spawn(move || match factory() {
                Ok(plant) => runner::run(cfg, plant, out, rx, clock),
                Err(e) => fail(&out, &cfg, e),
            })
            .map_err(|_| StartError::Spawn)?;
        Ok(Entry {
            _stop_on_drop: StopOnDrop(cmd.clone()),
            handle: LiveHandle {
                cmd,
                telemetry,
                status,
                viewers,
                info,
            },
        })
    }

    /// Stop one session's simulation (no-op if idle).
    pub fn stop(&self, id: &str, reason: StopReason) {
        if let Some(e) = self.lock().by_session.remove(id) {
            e.handle.send(Command::Stop(reason));
        }
    }

    /// Stop everything and start nothing new (shutdown).
    pub fn stop_all(&self, reason: StopReason) {
        let mut runs = self.lock();
        runs.closed = true;
        for (_, e) in runs.by_session.drain() {
            e.handle.send(Command::Stop(reason));
        }
    }

    /// Number of running live simulations.
    pub fn running(&self) -> usize {
        let runs = self.lock();
        runs.by_session
            .values()
            .filter(|e| e.handle.is_live())
            .count()
    }
}

fn attach_to(handle: &LiveHandle, max_viewers: usize) -> Result<Attached, StartError> {
    if handle.viewers() >= max_viewers {
        return Err(StartError::TooManyViewers(max_viewers));
    }
    Ok(Attached {
        guard: handle.viewer(),
        handle: handle.clone(),
    })
}

/// Stop one run without viewers to make room; false if every run has one.
fn reclaim_a_slot(runs: &mut Runs) -> bool {
    let idle = runs
        .by_session
        .iter()
        .find(|(_, e)| e.handle.viewers() == 0)
        .map(|(id, _)| id.clone());
    let Some(entry) = idle.and_then(|id| runs.by_session.remove(&id)) else {
        return false;
    };
    entry.handle.send(Command::Stop(StopReason::SlotReclaimed));
    true
}

fn starting(cfg: &RunnerConfig) -> StatusSnapshot {
    StatusSnapshot {
        state: LiveState::Starting,
        sim_time_s: 0.0,
        speed: cfg.speed,
        realtime_factor: 0.0,
        viewers: 0,
        param_set: cfg.param_set,
        cycles: 0,
        end: None,
        controller: cfg.controller.clone(),
    }
}

fn fail(out: &Outputs, cfg: &RunnerConfig, error: LivePlantError) {
    let snap = StatusSnapshot {
        state: LiveState::Failed,
        end: Some(RunEnd::Failed(error)),
        ..starting(cfg)
    };
    // The watch first: a viewer that subscribes after the broadcast finds
    // the end in the status it reads next.
    out.status.send_replace(snap.clone());
    let _ = out.telemetry.send(Telemetry::status(&snap));
}

#[cfg(test)]
mod tests;
