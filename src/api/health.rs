//! Health, readiness, the served contract and the metrics.

use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;
use serde_json::{json, Value};

use super::error::ApiError;
use super::AppState;

/// The contract, served as it is in the repository.
pub const OPENAPI_YAML: &str = include_str!("../../openapi.yaml");

/// `GET /healthz`: the process is up.
pub async fn healthz() -> Json<Value> {
    Json(json!({"status": "ok"}))
}

/// `GET /readyz`: the process can take requests: it is not shutting down and its worker
/// threads are alive. It reads two flags and never queues work, so it answers at once however
/// busy the pool is; a full queue is no reason to be unready (submissions get 429 for that,
/// and an unready pod would only shift its load onto the others).
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let jobs = &state.jobs;
    if !jobs.is_accepting() {
        return Err(ApiError::Unavailable("the server is shutting down".into()));
    }
    if !jobs.workers_alive() {
        return Err(ApiError::Unavailable("a worker thread has stopped".into()));
    }
    Ok(Json(json!({"status": "ready"})))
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
