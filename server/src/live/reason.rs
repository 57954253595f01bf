//! Why a live run ends and what can go wrong inside a live plant, as types
//! (issue #16: no free text matched with `starts_with`, no `Result<_, String>`).

use sim_core::{ScenarioError, SimError};

use super::messages::LiveState;

/// Why a live run was stopped on purpose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// No viewer for `--idle-timeout-s`.
    IdleTimeout,
    /// Another session needed the slot (`--max-live`) and this run had no viewer.
    SlotReclaimed,
    /// The server is shutting down.
    ShuttingDown,
    /// The session was deleted.
    SessionDeleted,
    /// The scenario changed: viewers follow to a fresh run.
    ScenarioChanged,
    /// An identification was accepted as the axis (issue #12): viewers
    /// follow to a run of the calibrated twin.
    AxisCalibrated,
    /// The calibration was reverted: viewers follow to a fresh run.
    CalibrationReverted,
    /// The registry that owned the run went away (its drop guard fired).
    OwnerGone,
}

impl StopReason {
    /// Stable code sent to viewers as `status.reason`.
    pub fn code(self) -> &'static str {
        match self {
            Self::IdleTimeout => "idle_timeout",
            Self::SlotReclaimed => "slot_reclaimed",
            Self::ShuttingDown => "shutdown",
            Self::SessionDeleted => "session_deleted",
            Self::ScenarioChanged => "scenario_changed",
            Self::AxisCalibrated => "axis_calibrated",
            Self::CalibrationReverted => "calibration_reverted",
            Self::OwnerGone => "owner_gone",
        }
    }

    /// Human-readable text sent as `status.message`.
    pub fn message(self) -> &'static str {
        match self {
            Self::IdleTimeout => "idle timeout: no viewer",
            Self::SlotReclaimed => "stopped without viewers: another session needed the slot",
            Self::ShuttingDown => "server shutting down",
            Self::SessionDeleted => "session deleted",
            Self::ScenarioChanged => "restart: scenario changed",
            Self::AxisCalibrated => "restart: axis calibrated",
            Self::CalibrationReverted => "restart: calibration reverted",
            Self::OwnerGone => "stopped: the server no longer tracks this run",
        }
    }

    /// Do viewers follow to a fresh run of the changed session?
    pub fn restarts(self) -> bool {
        matches!(
            self,
            Self::ScenarioChanged | Self::AxisCalibrated | Self::CalibrationReverted
        )
    }

    /// Does the viewer's socket close with the run (no restart possible)?
    pub fn ends_the_stream(self) -> bool {
        matches!(
            self,
            Self::ShuttingDown | Self::SessionDeleted | Self::OwnerGone
        )
    }
}

/// What went wrong inside a live plant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LivePlantError {
    /// The simulation could not be built from the (validated) scenario.
    #[error("the plant could not be built: {0}")]
    Build(SimError),
    /// A control step failed (diverged, too stiff).
    #[error(transparent)]
    Step(#[from] SimError),
    /// The new controller was refused by the running simulation.
    #[error("controller change rejected: {0}")]
    Controller(#[from] ScenarioError),
}

impl LivePlantError {
    fn code(&self) -> &'static str {
        match self {
            Self::Build(_) => "build_failed",
            Self::Step(_) => "simulation_failed",
            Self::Controller(_) => "controller_rejected",
        }
    }
}

/// How a live run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    Stopped(StopReason),
    Failed(LivePlantError),
}

impl RunEnd {
    pub fn state(&self) -> LiveState {
        match self {
            Self::Stopped(_) => LiveState::Stopped,
            Self::Failed(_) => LiveState::Failed,
        }
    }

    /// `status.reason` on the wire.
    pub fn code(&self) -> &'static str {
        match self {
            Self::Stopped(r) => r.code(),
            Self::Failed(e) => e.code(),
        }
    }

    /// `status.message` on the wire.
    pub fn message(&self) -> String {
        match self {
            Self::Stopped(r) => r.message().to_string(),
            Self::Failed(e) => e.to_string(),
        }
    }

    /// The stop reason, if the run was stopped rather than failed.
    pub fn stop_reason(&self) -> Option<StopReason> {
        match self {
            Self::Stopped(r) => Some(*r),
            Self::Failed(_) => None,
        }
    }
}
