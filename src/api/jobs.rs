//! The job endpoints and the synchronous solve.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};

use super::error::ApiError;
use super::extract::ProblemJson;
use super::AppState;
use crate::jobs::{Job, JobId, JobStatus, JobView, SubmitError};
use crate::wire::SolutionDto;

/// Jobs per page when the caller does not say.
pub const DEFAULT_PAGE: usize = 20;
/// The most jobs one page holds.
pub const MAX_PAGE: usize = 100;

/// How long a cancel waits for a running job to stop before it answers.
const CANCEL_WAIT: Duration = Duration::from_secs(2);

impl From<SubmitError> for ApiError {
    fn from(e: SubmitError) -> ApiError {
        match e {
            SubmitError::QueueFull => ApiError::QueueFull { retry_after_s: 1 },
            SubmitError::ShuttingDown => {
                ApiError::Unavailable("the server is shutting down".into())
            }
        }
    }
}

fn submit_error(state: &AppState, e: SubmitError) -> ApiError {
    match e {
        SubmitError::QueueFull => ApiError::QueueFull {
            retry_after_s: state.jobs.retry_after_s(),
        },
        other => other.into(),
    }
}

/// The job with this id, or 404.
pub fn find(state: &AppState, id: &str) -> Result<Arc<Job>, ApiError> {
    id.parse::<JobId>()
        .ok()
        .and_then(|id| state.jobs.get(&id))
        .ok_or_else(|| ApiError::NotFound(format!("no job {id:?}")))
}

/// The job with this id and its solution: 404 without the job, 409 while it has no solution.
pub fn find_solution(state: &AppState, id: &str) -> Result<(Arc<Job>, Arc<SolutionDto>), ApiError> {
    let job = find(state, id)?;
    match job.solution() {
        Some(s) => Ok((job, s)),
        None => Err(ApiError::NoSolution(format!(
            "job {id} is {} and has no solution",
            job.status().as_str()
        ))),
    }
}

/// `POST /v1/jobs`: 202 with `Location` and the job.
pub async fn create(
    State(state): State<AppState>,
    ProblemJson(problem, options): ProblemJson,
) -> Result<Response, ApiError> {
    let job = state
        .jobs
        .submit(problem, options)
        .map_err(|e| submit_error(&state, e))?;
    let location = format!("/v1/jobs/{}", job.id);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(job.view()),
    )
        .into_response())
}

/// The list's query. An empty `cursor` (`?cursor=`, as a client that fills in every parameter
/// sends it for the first page) counts as absent; `limit` is a number when given.
#[derive(Debug, Deserialize)]
pub struct ListQuery {
    pub limit: Option<usize>,
    pub cursor: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
pub struct JobList {
    pub jobs: Vec<JobView>,
    /// Pass as `cursor` for the next (older) page; null on the last page.
    pub next_cursor: Option<String>,
}

/// `GET /v1/jobs?limit=&cursor=`: newest first.
pub async fn list(
    State(state): State<AppState>,
    query: Result<Query<ListQuery>, QueryRejection>,
) -> Result<Json<JobList>, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let limit = q.limit.unwrap_or(DEFAULT_PAGE);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(ApiError::BadRequest(format!(
            "limit must be between 1 and {MAX_PAGE}"
        )));
    }
    let cursor = match q.cursor.as_deref().filter(|c| !c.is_empty()) {
        None => None,
        Some(c) => Some(
            c.parse::<u64>()
                .map_err(|_| ApiError::BadRequest(format!("invalid cursor {c:?}")))?,
        ),
    };
    let page = state.jobs.list(cursor, limit);
    Ok(Json(JobList {
        jobs: page.jobs,
        next_cursor: page.next_cursor.map(|c| c.to_string()),
    }))
}

/// `GET /v1/jobs/{id}`.
pub async fn show(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    Ok(Json(find(&state, &id)?.view()))
}

/// `GET /v1/jobs/{id}/solution`: 409 while the job has none.
pub async fn solution(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<SolutionQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let (job, s) = find_solution(&state, &id)?;
    match q.format.unwrap_or_default() {
        SolutionFormat::Json => Ok(Json(&*s).into_response()),
        SolutionFormat::Geojson => {
            let body = crate::geojson::feature_collection(&job.problem, &s);
            Ok((
                [(header::CONTENT_TYPE, "application/geo+json")],
                body.to_string(),
            )
                .into_response())
        }
    }
}

/// `GET /v1/jobs/{id}/solution?format=json|geojson`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolutionQuery {
    pub format: Option<SolutionFormat>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolutionFormat {
    #[default]
    Json,
    Geojson,
}

/// `POST /v1/jobs/{id}/cancel`: stops the job and keeps it, with its best solution so far if
/// it was running. The answer waits briefly for a running solve to stop: 200 with the job once
/// it is final (also when it already was), 202 with it while it is still stopping.
pub async fn cancel(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = find(&state, &id)?;
    state.jobs.cancel(&job);
    let _ = tokio::time::timeout(CANCEL_WAIT, job.finished()).await;
    let view = job.view();
    let status = if view.status.is_final() {
        StatusCode::OK
    } else {
        StatusCode::ACCEPTED
    };
    Ok((status, Json(view)).into_response())
}

/// `DELETE /v1/jobs/{id}`: cancels the job if it is not final and removes it and its solution;
/// 204, and every endpoint of it answers 404 from then on.
pub async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let job = find(&state, &id)?;
    state.jobs.remove(&job.id);
    Ok(StatusCode::NO_CONTENT)
}

/// Cancels an unlisted job if its request goes away before it finishes.
struct CancelOnDrop {
    jobs: crate::jobs::Jobs,
    job: Arc<Job>,
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if !self.job.status().is_final() {
            self.jobs.cancel(&self.job);
        }
    }
}

/// `POST /v1/solve`: solves on the pool and answers with the solution; small problems only.
pub async fn solve(
    State(state): State<AppState>,
    ProblemJson(problem, mut options): ProblemJson,
) -> Result<Response, ApiError> {
    let cap = state.limits.sync_max_tasks;
    if problem.tasks().len() > cap {
        return Err(ApiError::TooLarge(format!(
            "POST /v1/solve takes at most {cap} tasks; submit larger problems to POST /v1/jobs"
        )));
    }
    // As for jobs: a caller's limit is a budget to spend, the server's only a cut-off.
    let limit = state
        .jobs
        .settings()
        .time_limit(options.time_limit)
        .min(state.limits.sync_time_limit);
    if options.time_limit.is_some() {
        options.time_limit = Some(limit);
    } else {
        options.stop_after = Some(limit);
    }
    let job = state
        .jobs
        .submit_unlisted(problem, options)
        .map_err(|e| submit_error(&state, e))?;
    let guard = CancelOnDrop {
        jobs: state.jobs.clone(),
        job: job.clone(),
    };
    job.finished().await;
    drop(guard);
    match (job.status(), job.solution()) {
        (JobStatus::Succeeded, Some(s)) => Ok(Json(&*s).into_response()),
        (JobStatus::Cancelled, _) => Err(ApiError::Unavailable(
            "the solve was cancelled: the server is shutting down".into(),
        )),
        _ => Err(ApiError::SolveFailed(
            job.view()
                .error
                .unwrap_or_else(|| "the solve failed".into()),
        )),
    }
}
