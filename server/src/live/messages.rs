//! The WebSocket message schema of `/api/v1/sessions/{id}/stream` (documented
//! in docs/api.md). Server messages are serialised once per broadcast, not
//! once per viewer.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::control::ControllerConfig;

/// Trace columns of a frame, in this order (SPEC §7 names).
pub const COLUMNS: [&str; 9] = [
    "t_s", "x_ref_m", "x_m", "e_m", "u", "x_v", "p_a_pa", "p_b_pa", "p_s_pa",
];

/// Decimated samples, column-major (what uPlot takes directly).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Columns {
    pub t_s: Vec<f64>,
    pub x_ref_m: Vec<f64>,
    pub x_m: Vec<f64>,
    pub e_m: Vec<f64>,
    pub u: Vec<f64>,
    pub x_v: Vec<f64>,
    pub p_a_pa: Vec<f64>,
    pub p_b_pa: Vec<f64>,
    pub p_s_pa: Vec<f64>,
    /// The adaptive AGC's gain correction ρ̂ = K_vA/K̂_vA extending and
    /// retracting (issue #15; 1 while no adaptation is in force). Not in
    /// [`COLUMNS`]: added after them, so older clients read frames unchanged.
    pub rho_extend: Vec<f64>,
    pub rho_retract: Vec<f64>,
}

impl Columns {
    /// One sample and the gain correction in force after it.
    pub fn push(&mut self, s: &sim_core::Sample, rho: [f64; 2]) {
        self.t_s.push(s.t_s);
        self.x_ref_m.push(s.x_ref_m);
        self.x_m.push(s.x_m);
        self.e_m.push(s.e_m);
        self.u.push(s.u);
        self.x_v.push(s.x_v);
        self.p_a_pa.push(s.p_a_pa);
        self.p_b_pa.push(s.p_b_pa);
        self.p_s_pa.push(s.p_s_pa);
        self.rho_extend.push(rho[0]);
        self.rho_retract.push(rho[1]);
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

/// What the server sends to viewers.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMsg {
    /// First message on every connection.
    Hello {
        session_id: String,
        param_set: i64,
        /// The validated controller in force (SPEC §7 table, every field).
        controller: ControllerConfig,
        columns: [&'static str; 9],
        sample_rate_hz: u32,
        frame_rate_hz: u32,
        speed: f64,
    },
    /// A batch of decimated samples, all produced by parameter set `param_set`.
    Frame {
        seq: u64,
        param_set: i64,
        /// Cycle of the reference program these samples belong to (from 1).
        cycle: u64,
        /// Server wall clock when the frame was sent, ms since the Unix epoch.
        sent_ms: f64,
        /// True if the controller in force learns ρ̂ online (issue #15).
        adaptation: bool,
        samples: Columns,
    },
    /// Metrics of one completed cycle of the reference program.
    Cycle {
        cycle: u64,
        param_set: i64,
        /// True if the parameters changed during this cycle: its metrics
        /// describe no single set and are not logged (issue #11).
        mixed: bool,
        metrics: sim_core::metrics::Metrics,
    },
    /// A new controller parameter set is in force from the next control sample.
    Controller {
        param_set: i64,
        controller: ControllerConfig,
    },
    /// State of the live simulation (on change and about once per second).
    Status {
        state: LiveState,
        sim_time_s: f64,
        speed: f64,
        /// Simulated seconds per wall second over the last report interval.
        realtime_factor: f64,
        viewers: usize,
        param_set: i64,
        cycles: u64,
        /// Why the run ended, as a stable code (`shutdown`, `idle_timeout`,
        /// `slot_reclaimed`, `session_deleted`, `scenario_changed`, `axis_calibrated`, `calibration_reverted`,
        /// `owner_gone`; or `simulation_failed`, `controller_rejected`,
        /// `build_failed` with `state: failed`).
        #[serde(skip_serializing_if = "Option::is_none")]
        reason: Option<&'static str>,
        #[serde(skip_serializing_if = "Option::is_none")]
        message: Option<String>,
    },
    /// This viewer fell behind and `missed` messages were dropped for it.
    Gap { missed: u64 },
    /// A client message was rejected (same shape as REST errors).
    Error {
        code: &'static str,
        message: String,
        #[serde(skip_serializing_if = "Option::is_none")]
        field: Option<String>,
    },
}

/// Lifecycle of a live simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LiveState {
    Starting,
    Running,
    /// Stopped on purpose; `reason` says why.
    Stopped,
    /// The simulation failed (e.g. diverged); `message` says why.
    Failed,
}

/// What a viewer may send.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMsg {
    /// New controller parameters (same rules as `PATCH {"controller": …}`).
    /// JSON here, read into the type by the session change like a PATCH's,
    /// so a bad field is answered with its path (`controller.delta`), which
    /// serde's untagged buffering of this internally tagged message loses.
    SetController { controller: Value },
    /// New speed-up of the live simulation.
    SetSpeed { speed: f64 },
    /// Start the live simulation again after it stopped or failed.
    Restart,
}

impl ServerMsg {
    /// Serialise for the wire. Serialisation of these types cannot fail
    /// (no maps with non-string keys); non-finite numbers become `null`.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self)
            .unwrap_or_else(|_| String::from("{\"type\":\"gap\",\"missed\":0}"))
    }
}
