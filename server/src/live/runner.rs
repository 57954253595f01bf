//! The live plant loop of one session: a plain `std::thread` (ECOSYSTEM:
//! forever-running CPU work stays off the async executor) that advances the
//! simulation by the simulated time matching the elapsed time × speed, once
//! per frame period, and broadcasts decimated samples. Time comes from a
//! `Clock` so tests can step it.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Duration;

use sim_core::control::ControllerConfig;
use sim_core::metrics::Metrics;
use tokio::sync::{broadcast, watch};

use super::clock::Clock;
use super::messages::{Columns, LiveState, ServerMsg};
use super::reason::{LivePlantError, RunEnd, StopReason};
use super::{Command, LivePlant, StatusSnapshot, Telemetry};

/// Fixed settings of one live run.
#[derive(Debug, Clone)]
pub struct RunnerConfig {
    pub session_id: String,
    pub param_set: i64,
    pub speed: f64,
    pub sample_rate_hz: u32,
    pub frame_rate_hz: u32,
    pub idle_timeout: Duration,
    /// The controller in force (validated).
    pub controller: ControllerConfig,
}

impl RunnerConfig {
    /// Wall (clock) time between two frames.
    pub fn tick(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.frame_rate_hz.max(1) as f64)
    }
}

/// Where the runner reports: telemetry broadcast, latest status, cycle log.
pub struct Outputs {
    pub telemetry: broadcast::Sender<Arc<Telemetry>>,
    pub status: watch::Sender<StatusSnapshot>,
    pub viewers: Arc<AtomicUsize>,
    /// Called with (cycle, param_set, metrics) after each completed cycle.
    pub on_cycle: super::OnCycle,
}

/// The most simulated time one tick may owe; beyond it the runner is behind
/// real time and drops the debt instead of bursting (it reports the factor).
const MAX_DEBT_TICKS: f64 = 5.0;

struct Runner {
    cfg: RunnerConfig,
    out: Outputs,
    plant: Box<dyn LivePlant>,
    clock: Arc<dyn Clock>,
    frame: Columns,
    frame_seq: u64,
    cycle: u64,
    /// Parameter set in force when the current cycle began: a cycle that
    /// ran partly under another set belongs to neither (issue #11).
    cycle_started_with: i64,
    decimate: u64,
    steps: u64,
    debt_s: f64,
    last_viewer: Duration,
    report_at: Duration,
    report_sim_s: f64,
    realtime_factor: f64,
}

/// Run until stopped, idle, or the plant fails. Never panics on plant errors.
pub fn run(
    cfg: RunnerConfig,
    plant: Box<dyn LivePlant>,
    out: Outputs,
    rx: Receiver<Command>,
    clock: Arc<dyn Clock>,
) {
    let dt = plant.control_period_s();
    let decimate = ((1.0 / (cfg.sample_rate_hz.max(1) as f64 * dt)).round() as u64).max(1);
    let start = clock.now();
    let mut r = Runner {
        cycle_started_with: cfg.param_set,
        cfg,
        out,
        plant,
        clock,
        frame: Columns::default(),
        frame_seq: 0,
        cycle: 1,
        decimate,
        steps: 0,
        debt_s: 0.0,
        last_viewer: start,
        report_at: start,
        report_sim_s: 0.0,
        realtime_factor: 0.0,
    };
    let end = r.main_loop(&rx);
    r.publish_status(Some(end));
}

impl Runner {
    fn main_loop(&mut self, rx: &Receiver<Command>) -> RunEnd {
        let tick = self.cfg.tick();
        let mut last = self.clock.now();
        let mut next = last + tick;
        self.publish_status(None);
        loop {
            if let Some(end) = self.handle_commands(rx) {
                return end;
            }
            let now = self.clock.now();
            let owed = (now - last).as_secs_f64() * self.cfg.speed;
            last = now;
            self.debt_s =
                (self.debt_s + owed).min(MAX_DEBT_TICKS * tick.as_secs_f64() * self.cfg.speed);
            if let Err(e) = self.advance() {
                return RunEnd::Failed(e);
            }
            self.flush_frame();
            self.maybe_report(now);
            if self.idle_expired(now) {
                return RunEnd::Stopped(StopReason::IdleTimeout);
            }
            self.clock.sleep_until(next);
            next = (next + tick).max(self.clock.now());
        }
    }

    /// Apply queued commands; `Some(end)` means the run ends.
    fn handle_commands(&mut self, rx: &Receiver<Command>) -> Option<RunEnd> {
        loop {
            match rx.try_recv() {
                Ok(Command::SetController { param_set, .. }) if param_set < self.cfg.param_set => {
                    // A change that the database ordered before the one in force.
                }
                Ok(Command::SetController { param_set, config }) => {
                    if let Err(e) = self.change_controller(param_set, config) {
                        return Some(RunEnd::Failed(e));
                    }
                }
                Ok(Command::SetSpeed(s)) => self.cfg.speed = s,
                Ok(Command::Stop(reason)) => return Some(RunEnd::Stopped(reason)),
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => {
                    return Some(RunEnd::Stopped(StopReason::OwnerGone));
                }
            }
        }
    }

    fn change_controller(
        &mut self,
        param_set: i64,
        config: ControllerConfig,
    ) -> Result<(), LivePlantError> {
        // Samples of the old set go out before the new set applies.
        self.flush_frame();
        self.plant.set_controller(&config)?;
        self.cfg.param_set = param_set;
        self.cfg.controller = config.clone();
        // The watch first: a viewer that saw `controller` finds the new set
        // in the status (a new viewer's `hello`), as for `publish_status`.
        let snap = self.snapshot(None);
        self.out.status.send_replace(snap.clone());
        self.send(&ServerMsg::Controller {
            param_set,
            controller: config,
        });
        let _ = self.out.telemetry.send(Telemetry::status(&snap));
        Ok(())
    }

    /// Step the plant through the owed simulated time.
    fn advance(&mut self) -> Result<(), LivePlantError> {
        let dt = self.plant.control_period_s();
        while self.debt_s >= dt {
            self.debt_s -= dt;
            let sample = self.plant.step()?;
            self.steps += 1;
            if self.steps.is_multiple_of(self.decimate) {
                let rho = self.plant.gain_correction().unwrap_or([1.0, 1.0]);
                self.frame.push(&sample, rho);
            }
            if let Some(metrics) = self.plant.take_cycle_metrics() {
                self.finish_cycle(metrics);
            }
        }
        Ok(())
    }

    fn finish_cycle(&mut self, metrics: Metrics) {
        self.flush_frame();
        let (cycle, param_set) = (self.cycle, self.cfg.param_set);
        let mixed = self.cycle_started_with != param_set;
        // Only cycles run entirely with one set count for it (log, wizard).
        // Logged before viewers hear of it: whoever sees the `cycle`
        // message finds it handed to the log (issue #16, the flaky test).
        if !mixed {
            (self.out.on_cycle)(cycle, param_set, metrics.clone());
        }
        self.send(&ServerMsg::Cycle {
            cycle,
            param_set,
            mixed,
            metrics,
        });
        self.cycle_started_with = param_set;
        self.cycle += 1;
    }

    fn flush_frame(&mut self) {
        if self.frame.is_empty() {
            return;
        }
        self.frame_seq += 1;
        let msg = ServerMsg::Frame {
            seq: self.frame_seq,
            param_set: self.cfg.param_set,
            cycle: self.cycle,
            sent_ms: self.clock.wall_ms(),
            adaptation: self.plant.gain_correction().is_some(),
            samples: std::mem::take(&mut self.frame),
        };
        self.send(&msg);
    }

    fn send(&self, msg: &ServerMsg) {
        // No receiver is fine: nobody is watching right now.
        let _ = self.out.telemetry.send(Telemetry::new(msg));
    }

    fn maybe_report(&mut self, now: Duration) {
        let wall = (now - self.report_at).as_secs_f64();
        if wall < 1.0 {
            return;
        }
        let sim = self.plant.time_s();
        self.realtime_factor = (sim - self.report_sim_s) / wall;
        self.report_sim_s = sim;
        self.report_at = now;
        self.publish_status(None);
    }

    fn idle_expired(&mut self, now: Duration) -> bool {
        if self.out.viewers.load(Ordering::Relaxed) > 0 {
            self.last_viewer = now;
            return false;
        }
        now - self.last_viewer >= self.cfg.idle_timeout
    }

    /// Make the status the latest, then broadcast it: a viewer subscribing
    /// after the broadcast reads the end from the watch (its `hello`).
    fn publish_status(&self, end: Option<RunEnd>) {
        let snap = self.snapshot(end);
        self.out.status.send_replace(snap.clone());
        let _ = self.out.telemetry.send(Telemetry::status(&snap));
    }

    fn snapshot(&self, end: Option<RunEnd>) -> StatusSnapshot {
        StatusSnapshot {
            state: end.as_ref().map_or(LiveState::Running, RunEnd::state),
            sim_time_s: self.plant.time_s(),
            speed: self.cfg.speed,
            realtime_factor: self.realtime_factor,
            viewers: self.out.viewers.load(Ordering::Relaxed),
            param_set: self.cfg.param_set,
            cycles: self.cycle - 1,
            end,
            controller: self.cfg.controller.clone(),
        }
    }
}
