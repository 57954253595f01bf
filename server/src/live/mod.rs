//! Live simulations: one actor per session behind a cloneable handle
//! (STYLE 4): commands in over a channel, telemetry out over a `broadcast`
//! (bounded: a slow viewer loses the oldest messages and is told so), the
//! latest status in a `watch`.

pub mod messages;
mod runner;

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};

use serde_json::Value;
use sim_core::Sample;
use sim_core::control::ControllerConfig;
use tokio::sync::{broadcast, watch};

pub use messages::{LiveState, ServerMsg};
pub use runner::{Outputs, RunnerConfig, wall_ms};

/// What the live loop needs from a simulation (implemented for sim-core's
/// `Simulation` in `engine`; tests use a toy plant).
pub trait LivePlant: Send + 'static {
    /// Control period, s.
    fn control_period_s(&self) -> f64;
    /// Simulated time, s.
    fn time_s(&self) -> f64;
    /// Advance one control period.
    fn step(&mut self) -> Result<Sample, String>;
    /// New controller from the next control sample on.
    fn set_controller(&mut self, config: &ControllerConfig) -> Result<(), String>;
    /// Metrics of the reference-program cycle that the last step completed.
    fn take_cycle_metrics(&mut self) -> Option<Value>;
}

/// Commands to a running live simulation.
pub enum Command {
    SetController {
        param_set: i64,
        config: ControllerConfig,
        /// The controller as JSON, echoed to viewers.
        json: Value,
    },
    SetSpeed(f64),
    Stop(String),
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
    pub message: Option<String>,
    /// The controller section in force (for a new viewer's `hello`).
    pub controller: Value,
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
            message: self.message.clone(),
        }
    }

    fn is_live(&self) -> bool {
        matches!(self.state, LiveState::Starting | LiveState::Running)
    }
}

/// Cloneable handle to one live simulation.
#[derive(Clone)]
pub struct LiveHandle {
    cmd: mpsc::Sender<Command>,
    telemetry: broadcast::Sender<Arc<str>>,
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

/// Counts a viewer while alive.
pub struct ViewerGuard(Arc<AtomicUsize>);

impl Drop for ViewerGuard {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

impl LiveHandle {
    pub fn subscribe(&self) -> broadcast::Receiver<Arc<str>> {
        self.telemetry.subscribe()
    }

    /// Viewers attached now.
    pub fn viewers(&self) -> usize {
        self.viewers.load(Ordering::Relaxed)
    }

    pub fn viewer(&self) -> ViewerGuard {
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

    pub fn controller_json(&self) -> Value {
        self.status.borrow().controller.clone()
    }

    /// Send a command; false if the simulation has ended.
    pub fn send(&self, c: Command) -> bool {
        self.cmd.send(c).is_ok()
    }
}

/// Builds the plant on the live thread (construction can be costly).
pub type PlantFactory = Box<dyn FnOnce() -> Result<Box<dyn LivePlant>, String> + Send>;

/// Why a live simulation could not start.
#[derive(Debug, PartialEq, Eq)]
pub enum StartError {
    /// `max_live` simulations are already running.
    Full(usize),
    Spawn,
}

/// All live simulations of the server.
pub struct LiveRegistry {
    // A std mutex: held only for map look-ups, never across `.await` (STYLE 5).
    map: Mutex<HashMap<String, LiveHandle>>,
    max_live: usize,
    buffer: usize,
}

impl LiveRegistry {
    pub fn new(max_live: usize, buffer: usize) -> Self {
        Self {
            map: Mutex::new(HashMap::new()),
            max_live,
            buffer: buffer.max(1),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, LiveHandle>> {
        // A panic while holding this lock leaves the map consistent (plain inserts).
        self.map.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The running simulation of a session, if any.
    pub fn get(&self, id: &str) -> Option<LiveHandle> {
        self.lock().get(id).filter(|h| h.is_live()).cloned()
    }

    /// The running simulation of `id`, started with `make()` if idle.
    pub fn ensure(
        &self,
        id: &str,
        make: impl FnOnce() -> (
            RunnerConfig,
            PlantFactory,
            Box<dyn FnMut(u64, i64, Value) + Send>,
        ),
    ) -> Result<LiveHandle, StartError> {
        let mut map = self.lock();
        map.retain(|_, h| h.is_live());
        if let Some(h) = map.get(id) {
            return Ok(h.clone());
        }
        if map.len() >= self.max_live {
            return Err(StartError::Full(self.max_live));
        }
        let (cfg, factory, on_cycle) = make();
        let handle = self.spawn(cfg, factory, on_cycle)?;
        map.insert(id.to_string(), handle.clone());
        Ok(handle)
    }

    fn spawn(
        &self,
        cfg: RunnerConfig,
        factory: PlantFactory,
        on_cycle: Box<dyn FnMut(u64, i64, Value) + Send>,
    ) -> Result<LiveHandle, StartError> {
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
        std::thread::Builder::new()
            .name(format!("live-{}", cfg.session_id))
            .spawn(move || match factory() {
                Ok(plant) => runner::run(cfg, plant, out, rx),
                Err(e) => fail(&out, &cfg, e),
            })
            .map_err(|_| StartError::Spawn)?;
        Ok(LiveHandle {
            cmd,
            telemetry,
            status,
            viewers,
            info,
        })
    }

    /// Stop one session's simulation (no-op if idle).
    pub fn stop(&self, id: &str, reason: &str) {
        if let Some(h) = self.lock().remove(id) {
            h.send(Command::Stop(reason.to_string()));
        }
    }

    /// Stop everything (shutdown).
    pub fn stop_all(&self, reason: &str) {
        for (_, h) in self.lock().drain() {
            h.send(Command::Stop(reason.to_string()));
        }
    }

    /// Number of running live simulations.
    pub fn running(&self) -> usize {
        self.lock().values().filter(|h| h.is_live()).count()
    }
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
        message: None,
        controller: cfg.controller.clone(),
    }
}

fn fail(out: &Outputs, cfg: &RunnerConfig, message: String) {
    let snap = StatusSnapshot {
        state: LiveState::Failed,
        message: Some(message),
        ..starting(cfg)
    };
    let _ = out.telemetry.send(Arc::from(snap.to_msg().to_text()));
    out.status.send_replace(snap);
}

#[cfg(test)]
mod tests;
