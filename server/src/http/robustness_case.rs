//! `POST /api/v1/sessions/{id}/robustness/case` (issue #15): one case of a
//! robustness check re-run with its trace, for the verify step's plots of
//! the worst (or any) plant on demand. The case is drawn from the same
//! options and seed as the check ([`sim_core::tuning::case_at`]), so the
//! re-run is the check's own run: the same seeded perturbation and noise,
//! the same learning passes, the same figures. The trace is the judged pass
//! only, decimated to at most `points` rows.

use axum::Json;
use axum::extract::State;
use serde::{Deserialize, Serialize};
use sim_core::control::ControllerConfig;
use sim_core::tuning::{PlantCase, PointMetrics, RobustnessOptions, ScenarioEval, case_at};
use utoipa::ToSchema;

use super::error::{ApiError, ErrorBody};
use super::extract::{ApiJson, ApiPath};
use super::simulate::{batch, validated_for_batch};
use crate::sessions;
use crate::state::AppState;

/// Trace rows when the request does not say.
const DEFAULT_POINTS: usize = 2000;

/// Which case to re-run.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CaseRequest {
    /// Index into the check's cases: its corners first (nominal is 0), then
    /// its Monte Carlo cases (`corners.len() + i` is `monte carlo #i`).
    pub case: usize,
    /// The check's options (ranges, seed, samples, learning passes), as in
    /// its report; default: the check's defaults.
    #[serde(default)]
    pub options: RobustnessOptions,
    /// The controller to run, as in the report (e.g. the PI benchmark);
    /// default: the session's.
    #[serde(default)]
    pub controller: Option<ControllerConfig>,
    /// Most trace rows (2 … --max-trace-points, default 2000).
    #[serde(default)]
    pub points: Option<usize>,
}

/// One case's re-run.
#[derive(Debug, Serialize, ToSchema)]
pub struct CaseTrace {
    /// The index asked for.
    pub index: usize,
    /// The perturbed plant's multipliers and noise seed.
    pub case: PlantCase,
    pub controller: ControllerConfig,
    /// The judged figures, equal to the check's for this case and controller
    /// as long as the session's axis is unchanged.
    pub metrics: PointMetrics,
    /// Learning passes run before the judged pass.
    pub learning_passes: u32,
    /// Start of the judged pass (the trace's first row), s.
    pub judged_from_s: f64,
    /// Control samples between two trace rows.
    pub decimate: usize,
    /// Trace of the judged pass, column-major (the columns of `POST
    /// /simulate`'s trace, SPEC §7).
    pub trace: crate::engine::TraceColumns,
    /// True if rows past `points` were dropped.
    pub trace_truncated: bool,
}

/// Re-run one robustness case of a session with its trace.
#[utoipa::path(post, path = "/sessions/{id}/robustness/case", tag = "tuning",
    request_body = CaseRequest,
    responses((status = 200, body = CaseTrace),
              (status = 404, body = ErrorBody, description = "no such session"),
              (status = 422, body = ErrorBody, description = "case past the last one, invalid options, controller or points, or the run failed"),
              (status = 429, body = ErrorBody, description = "all batch-run slots are busy (--max-batch)"),
              (status = 503, body = ErrorBody, description = "the server is shutting down")))]
pub async fn case_trace(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    ApiJson(req): ApiJson<CaseRequest>,
) -> Result<Json<CaseTrace>, ApiError> {
    let rec = sessions::get(&state, &id).await?;
    let scenario = validated_for_batch(&state, &rec.scenario, "scenario")?;
    let o = req.options;
    o.validate("options")
        .map_err(|e| ApiError::scenario(e, ""))?;
    let case = case_at(&o.ranges, o.seed, o.samples, req.case).ok_or_else(|| {
        ApiError::unprocessable(
            "invalid_request",
            format!(
                "case {} is past the last case of these options ({} corners and {} Monte Carlo cases)",
                req.case,
                sim_core::tuning::corner_cases(&o.ranges, o.seed).len(),
                o.samples
            ),
        )
        .field("case")
    })?;
    let controller = req
        .controller
        .unwrap_or_else(|| scenario.controller.clone());
    controller
        .validate("controller")
        .map_err(|e| ApiError::scenario(e, ""))?;
    let points = points(&state, req.points)?;
    let plant = case.apply(&scenario.plant, &o.ranges);
    let ev = ScenarioEval::new(&scenario).with_learning_passes(o.learning_passes);
    let c = controller.clone();
    let run = batch(&state, move || {
        ev.traced(&plant, &c, points)
            .map_err(crate::engine::EngineError::from)
    })
    .await?;
    Ok(Json(CaseTrace {
        index: req.case,
        case,
        controller,
        metrics: run.metrics,
        learning_passes: o.learning_passes,
        judged_from_s: run.judged_from_s,
        decimate: run.decimate,
        trace: crate::engine::trace_columns(&run.trace),
        trace_truncated: run.trace_truncated,
    }))
}

fn points(state: &AppState, asked: Option<usize>) -> Result<usize, ApiError> {
    let max = state.config.limits.max_trace_points.max(2);
    match asked {
        None => Ok(DEFAULT_POINTS.min(max)),
        Some(n) if (2..=max).contains(&n) => Ok(n),
        Some(n) => Err(ApiError::unprocessable(
            "invalid_request",
            format!("points must be 2 … {max} (--max-trace-points; got {n})"),
        )
        .field("points")),
    }
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use serde_json::{Value, json};

    use super::super::tests::{call, new_session, post, state};

    async fn finished_job(s: &crate::state::AppState, id: &str, body: Value) -> Value {
        let uri = format!("/api/v1/sessions/{id}/tuning/jobs");
        let (st, job) = call(s, post(&uri, &body)).await;
        assert_eq!(st, StatusCode::ACCEPTED, "{job}");
        let uri = format!("/api/v1/tuning/jobs/{}", job["id"].as_str().unwrap());
        for _ in 0..2400 {
            let (_, status) = call(s, Request::get(&uri).body(Body::empty()).unwrap()).await;
            match status["state"].as_str() {
                Some("done") => return status["result"].clone(),
                Some("running" | "queued") => {
                    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
                }
                _ => panic!("{status}"),
            }
        }
        panic!("the robustness job did not finish");
    }

    /// The worst case of a real check, re-run on its own: the same figures
    /// (same seeded plant, noise and learning pass), a bounded trace of the
    /// judged pass that holds the error; bad indices and sizes name the field.
    #[tokio::test]
    async fn the_worst_case_re_runs_with_the_checks_figures_and_a_bounded_trace() {
        let s = state();
        let id = new_session(&s).await;
        let options = json!({"samples": 2, "seed": 7, "learning_passes": 1});
        let report = finished_job(&s, &id, json!({"job": "robustness", "options": options})).await;
        let c = &report["controllers"][0];
        let worst = c["worst_max_error"]["case"].as_str().unwrap();
        let cases: Vec<&Value> = c["corners"]
            .as_array()
            .unwrap()
            .iter()
            .chain(c["monte_carlo"].as_array().unwrap())
            .collect();
        let index = cases
            .iter()
            .position(|k| k["case"]["name"] == worst)
            .unwrap();
        let uri = format!("/api/v1/sessions/{id}/robustness/case");
        let body = json!({"case": index, "options": report["options"],
                          "controller": c["controller"], "points": 300});
        let (st, v) = call(&s, post(&uri, &body)).await;
        assert_eq!(st, StatusCode::OK, "{v}");
        assert_eq!(v["case"], cases[index]["case"]);
        let outcome = &cases[index]["outcome"];
        for k in [
            "max_error_m",
            "rms_error_m",
            "saturation_share",
            "chattering_index_per_s",
        ] {
            assert_eq!(
                v["metrics"][k], outcome[k],
                "{k}: re-run {v} vs check {outcome}"
            );
        }
        let e = v["trace"]["e_m"].as_array().unwrap();
        assert!(e.len() <= 300 && e.len() > 200, "{} rows", e.len());
        assert_eq!(v["trace"]["u"].as_array().unwrap().len(), e.len());
        let max_e = e
            .iter()
            .map(|x| x.as_f64().unwrap().abs())
            .fold(0.0, f64::max);
        let max = outcome["max_error_m"].as_f64().unwrap();
        assert!(max_e <= max && max_e > 0.5 * max, "{max_e} vs {max}");
        // The first row is the judged pass's first kept sample.
        let t0 = v["trace"]["t_s"][0].as_f64().unwrap();
        let from = v["judged_from_s"].as_f64().unwrap();
        let step = v["decimate"].as_f64().unwrap() * 1e-3;
        assert!(
            from > 0.0 && t0 >= from - 1e-9 && t0 < from + step,
            "{t0} vs {from}"
        );

        let past = json!({"case": cases.len(), "options": report["options"]});
        let (st, err) = call(&s, post(&uri, &past)).await;
        assert_eq!(
            (st, err["field"].as_str()),
            (StatusCode::UNPROCESSABLE_ENTITY, Some("case")),
            "{err}"
        );
        let tiny = json!({"case": 0, "points": 1});
        let (st, err) = call(&s, post(&uri, &tiny)).await;
        assert_eq!(
            (st, err["field"].as_str()),
            (StatusCode::UNPROCESSABLE_ENTITY, Some("points")),
            "{err}"
        );
        let bad = json!({"case": 0, "options": {"samples": 100000}});
        let (st, err) = call(&s, post(&uri, &bad)).await;
        assert_eq!(
            (st, err["field"].as_str()),
            (StatusCode::UNPROCESSABLE_ENTITY, Some("options.samples")),
            "{err}"
        );
        let (st, _) = call(&s, post("/api/v1/sessions/nope/robustness/case", &tiny)).await;
        assert_eq!(st, StatusCode::NOT_FOUND);
    }
}
