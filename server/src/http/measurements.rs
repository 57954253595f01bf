//! Measured traces of the real axis (issue #12):
//! `POST /api/v1/sessions/{id}/measurements` imports a CSV/JSON file (the raw
//! bytes are the body, the column mapping is the `map` query parameter in the
//! CLI's `--map` grammar), stores it with the session and logs it;
//! `GET …/measurements` lists them (with the last mapping, so the wizard can
//! offer it again); `GET …/measurements/{mid}` returns the samples.

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::measured::MeasuredTrace;
use trace_import::{ColumnMap, Format, ImportError, ImportOptions};
use utoipa::{IntoParams, ToSchema};

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiBytes, ApiPath, ApiQuery};
use super::simulate::batch;
use crate::jobs::{JobStatus, import};
use crate::sessions;
use crate::state::AppState;
use crate::store::measurements::{ImportedView, MeasurementInfo};

/// Largest accepted upload: a 10⁶-row, eight-column PLC trend is ~60 MB.
pub const MAX_UPLOAD_BYTES: usize = 96 * 1024 * 1024;
/// Longest measurement name.
const MAX_NAME: usize = 200;
/// Default and largest number of points `GET …/measurements/{mid}` returns.
const DEFAULT_POINTS: usize = 5_000;
const MAX_POINTS: usize = 200_000;

/// Query of the import.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ImportQuery {
    /// Column mapping `t=Time:ms,x=Pos:mm,xr=Ref:mm,u=Cmd:%,pa=pA:bar` (or `rate=1000` instead of `t=`).
    pub map: String,
    /// Display name (default `measurement N`).
    pub name: Option<String>,
    /// `csv` or `json` (default: detected).
    #[param(value_type = Option<String>, pattern = "^(csv|json)$")]
    pub format: Option<Format>,
    /// CSV separator: `,` `;` or `tab` (default: detected from the header).
    #[param(pattern = "^(,|;|tab)$")]
    pub delimiter: Option<String>,
    /// Accept decimal commas (default: yes unless the separator is `,`).
    pub decimal_comma: Option<bool>,
}

/// Query of `GET …/measurements/{mid}`.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct SamplesQuery {
    /// At most this many points (every n-th sample; default 5000, max 200000).
    pub max_points: Option<usize>,
}

/// A measurement with (decimated) samples, column-major in SI.
#[derive(Debug, Serialize, ToSchema)]
pub struct MeasurementView {
    pub measurement: MeasurementInfo,
    /// Keep-every-n used.
    pub every: usize,
    /// `{"t_s": […], "x_m": […], …}` for the present signals.
    #[schema(value_type = std::collections::BTreeMap<String, Vec<f64>>)]
    pub columns: Value,
}

/// Import a measured trace into the session.
#[utoipa::path(post, path = "/sessions/{id}/measurements", tag = "measurements",
    params(("id" = String, Path, description = "session id"), ImportQuery),
    request_body(content = String, content_type = "text/csv", description = "the file as written by the PLC / scope / logger (CSV or JSON)"),
    responses((status = 201, body = ImportedView),
              (status = 400, body = ErrorBody, description = "bad mapping or query"),
              (status = 404, body = ErrorBody),
              (status = 413, body = ErrorBody, description = "file too large"),
              (status = 422, body = ErrorBody, description = "file refused: the message names row and column")))]
pub async fn create(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<ImportQuery>,
    ApiBytes(body): ApiBytes,
) -> Result<(StatusCode, Json<ImportedView>), ApiError> {
    sessions::get(&state, &id).await?;
    let options = import_options(&q)?;
    let name = checked_name(q.name.as_deref())?;
    let imported = parse(&state, body, options).await?;
    let info = import::store(&state.store, &id, name, q.map, imported).await?;
    Ok((
        StatusCode::CREATED,
        Json(ImportedView { measurement: info }),
    ))
}

fn import_options(q: &ImportQuery) -> Result<ImportOptions, ApiError> {
    let map = ColumnMap::parse(&q.map)
        .map_err(|e| ApiError::bad_request("invalid_mapping", e.to_string()).field("map"))?;
    let mut options = ImportOptions::new(map);
    options.format = q.format;
    options.decimal_comma = q.decimal_comma;
    options.max_bytes = MAX_UPLOAD_BYTES;
    options.delimiter = match q.delimiter.as_deref() {
        None => None,
        Some(",") => Some(b','),
        Some(";") => Some(b';'),
        Some("tab") | Some("\t") => Some(b'\t'),
        Some(other) => {
            return Err(ApiError::bad_request(
                "invalid_query",
                format!("delimiter must be ',', ';' or 'tab', got '{other}'"),
            )
            .field("delimiter"));
        }
    };
    Ok(options)
}

/// Import in the background with progress (issue #12: big files): the
/// upload is read, then parsed on the blocking pool under a batch slot;
/// `progress` counts the file's bytes parsed. Poll
/// `GET /api/v1/tuning/jobs/{jid}`; the result is `{measurement}` as for
/// the direct import, and a refusal fails the job with the row and column.
#[utoipa::path(post, path = "/sessions/{id}/measurements/jobs", tag = "measurements",
    params(("id" = String, Path, description = "session id"), ImportQuery),
    request_body(content = String, content_type = "text/csv", description = "the file as written by the PLC / scope / logger (CSV or JSON)"),
    responses((status = 202, body = JobStatus, description = "import started; poll GET /api/v1/tuning/jobs/{jid}"),
              (status = 400, body = ErrorBody, description = "bad mapping or query"),
              (status = 404, body = ErrorBody),
              (status = 413, body = ErrorBody, description = "file too large"),
              (status = 429, body = ErrorBody)))]
pub async fn create_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiQuery(q): ApiQuery<ImportQuery>,
    ApiBytes(body): ApiBytes,
) -> Result<(StatusCode, Json<JobStatus>), ApiError> {
    sessions::get(&state, &id).await?;
    let options = import_options(&q)?;
    let name = checked_name(q.name.as_deref())?;
    let upload = import::Upload {
        body,
        options,
        name,
        map: q.map,
    };
    let status = import::start(&state, id, upload)?;
    Ok(super::tuning::accepted(status))
}

fn checked_name(name: Option<&str>) -> Result<String, ApiError> {
    let name = name.unwrap_or_default().to_string();
    if name.len() > MAX_NAME {
        return Err(ApiError::bad_request(
            "invalid_query",
            format!("name is longer than {MAX_NAME} bytes"),
        )
        .field("name"));
    }
    Ok(name)
}

/// Parse on the blocking pool (10⁶ rows take about a second).
async fn parse(
    state: &AppState,
    body: Bytes,
    options: ImportOptions,
) -> Result<trace_import::Imported, ApiError> {
    let result = batch(state, move || {
        Ok::<_, crate::engine::EngineError>(trace_import::import(&body, &options, &mut |_| {}))
    })
    .await?;
    result.map_err(import_error)
}

/// An import refusal as an API error (413 for size, 422 otherwise).
pub fn import_error(e: ImportError) -> ApiError {
    match &e {
        ImportError::TooLarge { .. } | ImportError::TooManyRows { .. } => {
            ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", e.to_string())
        }
        ImportError::Mapping(_) => {
            ApiError::bad_request("invalid_mapping", e.to_string()).field("map")
        }
        ImportError::Format { column, .. } => {
            let err = ApiError::unprocessable("invalid_measurement", e.to_string());
            match column {
                Some(c) => err.field(c.clone()),
                None => err,
            }
        }
        _ => ApiError::unprocessable("invalid_measurement", e.to_string()),
    }
}

/// List the session's measurements (newest mapping last).
#[utoipa::path(get, path = "/sessions/{id}/measurements", tag = "measurements",
    params(("id" = String, Path, description = "session id")),
    responses((status = 200, body = Vec<MeasurementInfo>), (status = 404, body = ErrorBody)))]
pub async fn list(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<Vec<MeasurementInfo>>, ApiError> {
    sessions::get(&state, &id).await?;
    Ok(Json(state.store.list_measurements(id).await?))
}

/// One measurement's samples (decimated to `max_points`).
#[utoipa::path(get, path = "/sessions/{id}/measurements/{mid}", tag = "measurements",
    params(("id" = String, Path, description = "session id"), ("mid" = i64, Path, description = "measurement id"), SamplesQuery),
    responses((status = 200, body = MeasurementView), (status = 404, body = ErrorBody)))]
pub async fn get(
    State(state): State<AppState>,
    ApiPath((id, mid)): ApiPath<(String, i64)>,
    ApiQuery(q): ApiQuery<SamplesQuery>,
) -> Result<Json<MeasurementView>, ApiError> {
    let (info, trace) = load(&state, &id, mid).await?;
    let max = q.max_points.unwrap_or(DEFAULT_POINTS).clamp(2, MAX_POINTS);
    let every = trace.len().div_ceil(max).max(1);
    Ok(Json(MeasurementView {
        measurement: info,
        every,
        columns: columns(&trace, every),
    }))
}

/// A stored measurement or 404.
pub async fn load(
    state: &AppState,
    id: &str,
    mid: i64,
) -> Result<(MeasurementInfo, MeasuredTrace), ApiError> {
    sessions::get(state, id).await?;
    state
        .store
        .load_measurement(id.to_string(), mid)
        .await?
        .ok_or_else(|| ApiError::not_found("measurement"))
}

/// Column-major JSON of the present signals, every `every`-th sample.
pub fn columns(trace: &MeasuredTrace, every: usize) -> Value {
    let pick = |v: &[f64]| Value::from(v.iter().step_by(every).copied().collect::<Vec<f64>>());
    let mut map = serde_json::Map::new();
    map.insert("t_s".into(), pick(&trace.t_s));
    for (name, sig) in trace.signals() {
        if let Some(s) = sig {
            map.insert(name.into(), pick(s));
        }
    }
    Value::Object(map)
}
