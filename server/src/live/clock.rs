//! The live runner's time source (issue #16: tests advance time instead of
//! sleeping). The runner is a plain thread, so tokio's paused time does not
//! reach it; it asks a `Clock` for the time and to wait instead.

use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// Monotonic time plus a blocking wait, for the live runner's thread.
pub trait Clock: Send + Sync {
    /// Time since the clock's origin.
    fn now(&self) -> Duration;
    /// Block the calling thread until `now() >= at`.
    fn sleep_until(&self, at: Duration);
    /// Wall time, ms since the Unix epoch: stamps frames for latency only.
    fn wall_ms(&self) -> f64;
}

/// The real clock (`Instant` + `thread::sleep`).
pub struct SystemClock {
    origin: Instant,
}

impl Default for SystemClock {
    fn default() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }

    fn sleep_until(&self, at: Duration) {
        std::thread::sleep(at.saturating_sub(self.now()));
    }

    fn wall_ms(&self) -> f64 {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64() * 1e3)
            .unwrap_or(0.0)
    }
}

/// A clock that moves only when told to (tests): `advance` wakes the
/// threads waiting in `sleep_until`.
#[derive(Default)]
pub struct ManualClock {
    // A std mutex: the runner thread blocks on it through the condvar;
    // no async code holds it (STYLE 5).
    state: Mutex<ManualState>,
    moved: Condvar,
}

#[derive(Default)]
struct ManualState {
    now: Duration,
    /// The deadline of every thread inside `sleep_until`.
    sleeping: Vec<Duration>,
}

impl ManualState {
    /// A thread waits for a time that has not come: it has done all the
    /// work of the present and will not look at the clock until moved.
    fn someone_asleep(&self) -> bool {
        self.sleeping.iter().any(|&at| at > self.now)
    }
}

impl ManualClock {
    /// Move time forward by `d` and wake every sleeper.
    pub fn advance(&self, d: Duration) {
        self.lock().now += d;
        self.moved.notify_all();
    }

    /// Move time forward by `d` only if a thread is asleep waiting for a
    /// later time, i.e. it has finished with the present (issue #16: a test
    /// that moved time while the runner was still publishing got a frame of
    /// two periods). Returns whether time moved.
    pub fn advance_if_asleep(&self, d: Duration) -> bool {
        let mut state = self.lock();
        if !state.someone_asleep() {
            return false;
        }
        state.now += d;
        drop(state);
        self.moved.notify_all();
        true
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, ManualState> {
        // Two durations cannot be left half-written by a panic.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        self.lock().now
    }

    fn sleep_until(&self, at: Duration) {
        let mut state = self.lock();
        state.sleeping.push(at);
        while state.now < at {
            state = self.moved.wait(state).unwrap_or_else(|p| p.into_inner());
        }
        if let Some(i) = state.sleeping.iter().position(|&s| s == at) {
            state.sleeping.swap_remove(i);
        }
    }

    fn wall_ms(&self) -> f64 {
        self.now().as_secs_f64() * 1e3
    }
}
