//! The one API error type (STYLE 9): a status code and a JSON body
//! `{"code", "message", "field"}`; internal causes are logged, never sent.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

/// JSON body of every error response.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    /// Stable machine-readable code, e.g. `invalid_scenario`, `not_found`.
    pub code: &'static str,
    /// Human-readable explanation (what is wrong and what is allowed).
    pub message: String,
    /// JSON path of the offending field (e.g. `scenario.axis.valve.sigma`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

/// An error answered to an API client.
#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub body: ErrorBody,
    /// Extra response headers (e.g. `Retry-After`).
    pub retry_after_s: Option<u64>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            body: ErrorBody {
                code,
                message: message.into(),
                field: None,
            },
            retry_after_s: None,
        }
    }

    /// Attach the JSON path of the offending field.
    pub fn field(mut self, field: impl Into<String>) -> Self {
        let f = field.into();
        self.body.field = if f.is_empty() { None } else { Some(f) };
        self
    }

    pub fn bad_request(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    pub fn not_found(what: &str) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("{what} not found"),
        )
    }

    pub fn conflict(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, code, message)
    }

    pub fn unprocessable(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, code, message)
    }

    /// A concurrency limit is full; the client may retry later.
    pub fn too_busy(message: impl Into<String>) -> Self {
        let mut e = Self::new(StatusCode::TOO_MANY_REQUESTS, "too_busy", message);
        e.retry_after_s = Some(1);
        e
    }

    /// A limit that frees when a viewer leaves: no `Retry-After`, since no
    /// time would be true.
    pub fn too_busy_until_a_viewer_leaves(message: impl Into<String>) -> Self {
        Self::new(StatusCode::TOO_MANY_REQUESTS, "too_busy", message)
    }

    pub fn unavailable(message: impl Into<String>) -> Self {
        let mut e = Self::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", message);
        e.retry_after_s = Some(1);
        e
    }

    pub fn forbidden(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, code, message)
    }

    /// An internal failure: logged here with its cause, answered as a bare 500.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        tracing::error!("internal error: {cause}");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "internal server error (logged)",
        )
    }

    /// A scenario (or controller) that failed validation in sim-core.
    pub fn scenario(e: sim_core::ScenarioError, prefix: &str) -> Self {
        let field = join_path(prefix, &e.field);
        Self::unprocessable("invalid_scenario", e.to_string()).field(field)
    }
}

pub use crate::engine::join_path;

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut resp = (self.status, Json(self.body)).into_response();
        if let Some(s) = self.retry_after_s {
            resp.headers_mut()
                .insert(axum::http::header::RETRY_AFTER, s.into());
        }
        resp
    }
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        match e {
            crate::store::StoreError::Closed => Self::unavailable("database is shutting down"),
            other => Self::internal(other),
        }
    }
}

/// The one place session-layer refusals become HTTP answers: a status, a
/// stable code and the field at fault; the message is the error's own.
impl From<crate::sessions::SessionError> for ApiError {
    fn from(e: crate::sessions::SessionError) -> Self {
        use crate::live::StartError;
        use crate::sessions::SessionError as E;
        let message = e.to_string();
        match e {
            E::NotFound => Self::not_found("session"),
            E::InvalidName => Self::unprocessable("invalid_name", message).field("name"),
            E::InvalidSpeed { .. } => Self::unprocessable("invalid_speed", message).field("speed"),
            E::NotAnObject { field } => {
                Self::unprocessable("invalid_scenario", message).field(field)
            }
            E::InvalidScenario { error, prefix } => Self::scenario(error, &prefix),
            E::TooManySessions { .. } => Self::conflict("too_many_sessions", message),
            E::RevisionMismatch { .. } => {
                Self::conflict("revision_mismatch", message).field("revision")
            }
            E::UnknownStep => Self::unprocessable("invalid_step", message).field("wizard_step"),
            E::StepSkipped { .. } => Self::conflict("step_skipped", message).field("wizard_step"),
            E::StepIncomplete { field, .. } => {
                Self::conflict("step_incomplete", message).field(field)
            }
            E::NoSuchStep { .. } => Self::conflict("no_such_step", message),
            // No Retry-After: a slot frees when a viewer leaves, which no
            // server can predict (issue #17 item 9).
            E::Live(StartError::Full(_) | StartError::TooManyViewers(_)) => {
                Self::too_busy_until_a_viewer_leaves(message)
            }
            E::Live(StartError::ShuttingDown | StartError::Spawn) => Self::unavailable(message),
            E::IdentificationNotFound => Self::not_found("identification").field("identification"),
            E::NotConverged => Self::conflict("not_converged", message).field("identification"),
            E::AxisChangedSinceIdentification => {
                Self::conflict("axis_changed", message).field("identification")
            }
            E::AxisEditedSinceCalibration => Self::conflict("axis_changed", message),
            E::NoCalibration => Self::conflict("no_calibration", message),
            E::Store(e) => e.into(),
        }
    }
}

/// The one place batch-run and analysis failures become HTTP answers
/// (`crate::engine::EngineError`).
impl From<crate::engine::EngineError> for ApiError {
    fn from(e: crate::engine::EngineError) -> Self {
        use crate::engine::EngineError as E;
        match e {
            E::InvalidScenario { error, prefix } => Self::scenario(error, &prefix),
            E::TooLong { field, message } => {
                Self::unprocessable("limit_exceeded", message).field(field)
            }
            E::Simulation(_) | E::Analysis(_) => {
                Self::unprocessable("simulation_failed", e.to_string())
            }
            // The client went away (nobody reads this) or the server shuts down.
            E::Cancelled => Self::unavailable(CANCELLED_BY_SHUTDOWN),
        }
    }
}

/// The answer to a request whose run the shutdown stopped.
pub const CANCELLED_BY_SHUTDOWN: &str = "the server is shutting down; the run was cancelled";

/// A sheet that could not be made: its run failed, or the sheet refused
/// the export (answered as the run's failures were before issue #16).
impl From<crate::sheet::RenderError> for ApiError {
    fn from(e: crate::sheet::RenderError) -> Self {
        match e {
            crate::sheet::RenderError::Run(e) => e.into(),
            crate::sheet::RenderError::Sheet(e) => {
                Self::unprocessable("simulation_failed", e.to_string())
            }
        }
    }
}

/// A job that could not start: the client may retry shortly.
impl From<crate::jobs::SpawnError> for ApiError {
    fn from(e: crate::jobs::SpawnError) -> Self {
        use crate::jobs::SpawnError as E;
        match e {
            E::SlotsBusy | E::TableFull => Self::too_busy(e.to_string()),
            E::ShuttingDown => Self::unavailable(e.to_string()),
        }
    }
}

/// A session without a sheet to export yet.
impl From<crate::sheet::SheetError> for ApiError {
    fn from(e: crate::sheet::SheetError) -> Self {
        match e {
            crate::sheet::SheetError::NotMstaAgc => {
                Self::conflict("step_incomplete", e.to_string()).field("controller.kind")
            }
        }
    }
}

/// Tuning-job refusals (`crate::jobs::tuning`).
impl From<crate::jobs::tuning::TuningError> for ApiError {
    fn from(e: crate::jobs::tuning::TuningError) -> Self {
        use crate::jobs::tuning::TuningError as E;
        let message = e.to_string();
        match e {
            E::Invalid(error) => Self::scenario(error, ""),
            E::NotMsta => Self::conflict("step_incomplete", message).field("controller.kind"),
            E::ProgramUnfollowable(_) => {
                Self::conflict("program_unfollowable", message).field("reference")
            }
            E::BaseOnSession => Self::unprocessable("invalid_request", message).field("base"),
            E::CommissionOnSession => Self::unprocessable("invalid_request", message).field("job"),
            E::Spawn(e) => e.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::StartError;
    use crate::sessions::SessionError as E;

    /// Each error answers with its status, code and field, and a message.
    fn answers<E: std::fmt::Debug>(cases: Vec<(E, u16, &str, Option<&str>)>)
    where
        ApiError: From<E>,
    {
        for (e, status, code, field) in cases {
            let shown = format!("{e:?}");
            let a = ApiError::from(e);
            assert_eq!(a.status.as_u16(), status, "{shown}");
            assert_eq!(a.body.code, code, "{shown}");
            assert_eq!(a.body.field.as_deref(), field, "{shown}");
            assert!(!a.body.message.is_empty(), "{shown}");
        }
    }

    /// The statuses, codes and fields the session operations answered
    /// before they had their own error type (tests/tests/e2e/*.rs and
    /// docs/api.md rely on them).
    #[test]
    fn session_errors_keep_their_status_code_and_field() {
        let cases: Vec<(E, u16, &str, Option<&str>)> = vec![
            (E::NotFound, 404, "not_found", None),
            (E::InvalidName, 422, "invalid_name", Some("name")),
            (
                E::InvalidSpeed { max: 100.0 },
                422,
                "invalid_speed",
                Some("speed"),
            ),
            (
                E::NotAnObject {
                    field: "scenario".into(),
                },
                422,
                "invalid_scenario",
                Some("scenario"),
            ),
            (
                E::InvalidScenario {
                    error: sim_core::ScenarioError::new("axis.mass_kg", "must be > 0"),
                    prefix: "scenario".into(),
                },
                422,
                "invalid_scenario",
                Some("scenario.axis.mass_kg"),
            ),
            (
                E::TooManySessions { max: 2 },
                409,
                "too_many_sessions",
                None,
            ),
            (
                E::RevisionMismatch {
                    current: 2,
                    asked: 1,
                },
                409,
                "revision_mismatch",
                Some("revision"),
            ),
            (E::UnknownStep, 422, "invalid_step", Some("wizard_step")),
            (
                E::StepSkipped {
                    from: "setup".into(),
                    to: "step3".into(),
                },
                409,
                "step_skipped",
                Some("wizard_step"),
            ),
            (
                E::StepIncomplete {
                    step: "step2".into(),
                    what: "a run".into(),
                    field: "controller".into(),
                },
                409,
                "step_incomplete",
                Some("controller"),
            ),
            (
                E::NoSuchStep {
                    forward: true,
                    here: "export".into(),
                },
                409,
                "no_such_step",
                None,
            ),
            (E::Live(StartError::Full(2)), 429, "too_busy", None),
            (
                E::Live(StartError::TooManyViewers(8)),
                429,
                "too_busy",
                None,
            ),
            (E::Live(StartError::ShuttingDown), 503, "unavailable", None),
            (
                E::IdentificationNotFound,
                404,
                "not_found",
                Some("identification"),
            ),
            (
                E::NotConverged,
                409,
                "not_converged",
                Some("identification"),
            ),
            (
                E::AxisChangedSinceIdentification,
                409,
                "axis_changed",
                Some("identification"),
            ),
            (E::AxisEditedSinceCalibration, 409, "axis_changed", None),
            (E::NoCalibration, 409, "no_calibration", None),
        ];
        answers(cases);
    }

    /// Batch-run failures answer as `batch` answered their strings before
    /// they had a type (422 `simulation_failed`; the limits' 422
    /// `limit_exceeded` naming the field), except a cancelled run: 503
    /// with Retry-After (the shutdown stopped it), not 422.
    #[test]
    fn engine_errors_keep_their_status_code_and_field() {
        use crate::engine::EngineError as E;
        let sim = sim_core::SimError::Diverged {
            t_s: 1.5,
            what: "x_P".into(),
        };
        let cases: Vec<(E, u16, &str, Option<&str>)> = vec![
            (
                E::InvalidScenario {
                    error: sim_core::ScenarioError::new("sim.duration_s", "must be > 0"),
                    prefix: "scenario".into(),
                },
                422,
                "invalid_scenario",
                Some("scenario.sim.duration_s"),
            ),
            (
                E::TooLong {
                    field: "sim.duration_s".into(),
                    message: "too long".into(),
                },
                422,
                "limit_exceeded",
                Some("sim.duration_s"),
            ),
            (sim.clone().into(), 422, "simulation_failed", None),
            (
                E::Analysis(sim_core::linear::LinearError::Infeasible("load".into())),
                422,
                "simulation_failed",
                None,
            ),
            (
                sim_core::SimError::Cancelled { t_s: 0.1 }.into(),
                503,
                "unavailable",
                None,
            ),
        ];
        answers(cases);
        // The simulation's own message, as before.
        let a = ApiError::from(E::from(sim.clone()));
        assert_eq!(a.body.message, sim.to_string());
        let a = ApiError::from(E::Cancelled);
        assert_eq!(a.retry_after_s, Some(1));
    }

    #[test]
    fn a_full_live_table_has_no_retry_after() {
        let a = ApiError::from(E::Live(StartError::Full(2)));
        assert_eq!(a.retry_after_s, None);
        assert!(a.body.message.contains("--max-live"), "{}", a.body.message);
        let m = ApiError::from(E::NoSuchStep {
            forward: false,
            here: "setup".into(),
        });
        assert_eq!(m.body.message, "no step before setup");
    }
}
