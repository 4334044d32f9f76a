//! Health, readiness, the served contract and the metrics.

use std::time::Duration;

use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;
use serde_json::{json, Value};

use super::error::ApiError;
use super::AppState;
use crate::jobs::JobStatus;
use mtsp_solver::Distance;
use mtsp_solver::Options;
use mtsp_solver::{Agent, Problem, Task};

/// The contract, served as it is in the repository.
pub const OPENAPI_YAML: &str = include_str!("../../openapi.yaml");

/// How long readiness waits for its probe solve.
const PROBE_WAIT: Duration = Duration::from_secs(5);

/// `GET /healthz`: the process is up.
pub async fn healthz() -> Json<Value> {
    Json(json!({"status": "ok"}))
}

/// `GET /readyz`: the pool takes work and a tiny solve succeeds.
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let jobs = &state.jobs;
    if !jobs.is_accepting() {
        return Err(ApiError::Unavailable("the server is shutting down".into()));
    }
    if !jobs.has_room() {
        return Err(ApiError::Unavailable("the job queue is full".into()));
    }
    let problem = Problem::new(
        vec![Agent {
            id: "probe".into(),
            depot: [0.0, 0.0],
        }],
        vec![Task {
            id: "probe".into(),
            location: [1.0, 1.0],
        }],
        Distance::Euclidean,
    )
    .map_err(|e| ApiError::Internal(format!("probe problem: {e}")))?;
    let options = Options {
        stop_after: Some(Duration::from_secs(1)),
        ..Options::default()
    };
    let job = jobs
        .submit_unlisted(problem, options)
        .map_err(|e| ApiError::Unavailable(format!("the pool refused the probe: {e}")))?;
    if tokio::time::timeout(PROBE_WAIT, job.finished())
        .await
        .is_err()
    {
        jobs.cancel(&job);
        return Err(ApiError::Unavailable(
            "no worker took the probe solve in time".into(),
        ));
    }
    match job.status() {
        JobStatus::Succeeded => Ok(Json(json!({"status": "ready"}))),
        s => Err(ApiError::Unavailable(format!(
            "the probe solve ended {}",
            s.as_str()
        ))),
    }
}

/// `GET /openapi.yaml`.
pub async fn openapi() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "application/yaml")], OPENAPI_YAML)
}

/// `GET /metrics`: Prometheus text format.
pub async fn metrics() -> impl IntoResponse {
    let handle = crate::telemetry::metrics();
    handle.run_upkeep();
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        handle.render(),
    )
}
