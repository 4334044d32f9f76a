//! The job endpoints and the synchronous solve.

use std::time::Duration;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};

use super::error::ApiError;
use super::extract::ProblemJson;
use super::AppState;
use crate::auth::Owner;
use crate::jobs::{JobId, JobStatus, JobView, Submission, SubmitError};
use crate::wire::SolutionDto;

/// Jobs per page when the caller does not say.
pub const DEFAULT_PAGE: usize = 20;
/// The most jobs one page holds.
pub const MAX_PAGE: usize = 100;

/// How long a cancel waits for a running job to stop before it answers.
const CANCEL_WAIT: Duration = Duration::from_secs(2);

/// The longest `Idempotency-Key` accepted.
const MAX_KEY_LEN: usize = 255;

pub(crate) fn submit_error(state: &AppState, e: SubmitError) -> ApiError {
    match e {
        SubmitError::QueueFull => ApiError::QueueFull {
            retry_after_s: state.jobs.retry_after_s(),
        },
        SubmitError::OwnerFull => ApiError::OwnerFull {
            retry_after_s: state.jobs.retry_after_s(),
        },
        SubmitError::KeyReused => ApiError::KeyReused(String::new()),
        SubmitError::ShuttingDown => ApiError::Unavailable("the server is shutting down".into()),
        SubmitError::Store(e) => e.into(),
    }
}

/// The owner's job with this id, or 404 (also for another owner's job: it does not exist for
/// this caller).
pub async fn find(state: &AppState, owner: &Owner, id: &str) -> Result<JobView, ApiError> {
    let not_found = || ApiError::NotFound(format!("no job {id:?}"));
    let id = id.parse::<JobId>().map_err(|_| not_found())?;
    state.jobs.get(owner, id).await?.ok_or_else(not_found)
}

/// The job with this id and its solution: 404 without the job, 409 while it has no solution.
pub async fn find_solution(
    state: &AppState,
    owner: &Owner,
    id: &str,
) -> Result<(JobView, SolutionDto), ApiError> {
    let job = find(state, owner, id).await?;
    match state.jobs.store().solution(job.id).await? {
        Some(json) => {
            let solution = serde_json::from_str(&json)
                .map_err(|e| ApiError::Internal(format!("a stored solution: {e}")))?;
            Ok((job, solution))
        }
        None => Err(ApiError::NoSolution(format!(
            "job {id} is {} and has no solution",
            job.status.as_str()
        ))),
    }
}

/// The job's problem, decoded again from its stored body, off the runtime.
pub async fn problem_of(state: &AppState, job: &JobView) -> Result<mtsp_solver::Problem, ApiError> {
    let body = state
        .jobs
        .store()
        .input(job.id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job {:?}", job.id.to_string())))?;
    let caps = state.limits.caps();
    let (problem, ..) = tokio::task::spawn_blocking(move || super::extract::decode(&body, &caps))
        .await
        .map_err(|e| ApiError::Internal(format!("decoding task: {e}")))??;
    Ok(problem)
}

/// The `Idempotency-Key` header: up to 255 printable ASCII characters, bare or as an RFC 8941
/// string (`"…"`, whose quotes are not part of the key).
pub(super) fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(value) = headers.get("idempotency-key") else {
        return Ok(None);
    };
    let bad = |why: &str| ApiError::BadRequest(format!("the Idempotency-Key header {why}"));
    let text = value
        .to_str()
        .map_err(|_| bad("must be printable ASCII"))?
        .trim();
    if text.len() > MAX_KEY_LEN {
        return Err(bad(&format!("is longer than {MAX_KEY_LEN} characters")));
    }
    if !text.bytes().all(|b| (0x20..0x7f).contains(&b)) {
        return Err(bad("must be printable ASCII"));
    }
    let key = match text.strip_prefix('"').and_then(|t| t.strip_suffix('"')) {
        Some(inner) => inner,
        None => text,
    };
    if key.is_empty() {
        return Err(bad("is empty"));
    }
    Ok(Some(key.to_string()))
}

/// `POST /v1/jobs`: 202 with `Location` and the job, once it is stored; with an
/// `Idempotency-Key` sent before with the same body, 200 with that job.
pub async fn create(
    State(state): State<AppState>,
    owner: Owner,
    headers: HeaderMap,
    ProblemJson(problem, _, body, _): ProblemJson,
) -> Result<Response, ApiError> {
    let key = idempotency_key(&headers)?;
    let submitted = state
        .jobs
        .submit(&owner, &body, &body, &problem, key.as_deref(), None)
        .await;
    drop(problem);
    accepted(&state, key, submitted)
}

/// The answer to a submission (a new job or a re-plan): 202 with a new job, 200 with the job an
/// `Idempotency-Key` replayed, each with its `Location`; a refusal names the key it reused.
pub(super) fn accepted(
    state: &AppState,
    key: Option<String>,
    submitted: Result<Submission, SubmitError>,
) -> Result<Response, ApiError> {
    let submitted = submitted.map_err(|e| match submit_error(state, e) {
        ApiError::KeyReused(_) => ApiError::KeyReused(key.unwrap_or_default()),
        other => other,
    })?;
    let (status, job) = match submitted {
        Submission::Created(job) => (StatusCode::ACCEPTED, job),
        Submission::Replayed(job) => (StatusCode::OK, job),
    };
    let location = format!("/v1/jobs/{}", job.id);
    Ok((status, [(header::LOCATION, location)], Json(job)).into_response())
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

/// `GET /v1/jobs?limit=&cursor=`: the caller's jobs, newest first.
pub async fn list(
    State(state): State<AppState>,
    owner: Owner,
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
    let page = state.jobs.list(&owner, cursor, limit).await?;
    Ok(Json(JobList {
        jobs: page.jobs,
        next_cursor: page.next_cursor.map(|c| c.to_string()),
    }))
}

/// `GET /v1/jobs/{id}`.
pub async fn show(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    Ok(Json(find(&state, &owner, &id).await?))
}

/// `GET /v1/jobs/{id}/solution`: 409 while the job has none.
pub async fn solution(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    query: Result<Query<SolutionQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::BadRequest(e.body_text()))?;
    let (job, s) = find_solution(&state, &owner, &id).await?;
    match q.format.unwrap_or_default() {
        SolutionFormat::Json => Ok(Json(&s).into_response()),
        SolutionFormat::Geojson => {
            let problem = problem_of(&state, &job).await?;
            let body = crate::geojson::feature_collection(&problem, &s);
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
/// it was running. The answer waits briefly for a running solve to stop (on whichever replica
/// runs it): 200 with the job once it is final (also when it already was), 202 with it while
/// it is still stopping.
pub async fn cancel(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = find(&state, &owner, &id).await?;
    if state.jobs.cancel(&owner, job.id).await?.is_none() {
        return Err(ApiError::NotFound(format!("no job {id:?}")));
    }
    let mut changed = state.jobs.subscribe(job.id);
    let deadline = tokio::time::Instant::now() + CANCEL_WAIT;
    let view = loop {
        let view = find(&state, &owner, &id).await?;
        if view.status.is_final() || tokio::time::Instant::now() >= deadline {
            break view;
        }
        let _ = tokio::time::timeout(Duration::from_millis(100), changed.changed()).await;
    };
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
    owner: Owner,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let job = find(&state, &owner, &id).await?;
    if !state.jobs.delete(&owner, job.id).await? {
        return Err(ApiError::NotFound(format!("no job {id:?}")));
    }
    Ok(StatusCode::NO_CONTENT)
}

/// `POST /v1/solve`: solves on the workers and answers with the solution; small problems only.
/// Nothing of it is stored: it lives as long as its request. In evaluate mode it measures the
/// given plan instead, off the runtime but not on the workers: there is no search to queue.
pub async fn solve(
    State(state): State<AppState>,
    ProblemJson(problem, mut options, _, plan): ProblemJson,
) -> Result<Response, ApiError> {
    let cap = state.limits.sync_max_tasks;
    if problem.tasks().len() > cap {
        return Err(ApiError::TooLarge(format!(
            "POST /v1/solve takes at most {cap} tasks; submit larger problems to POST /v1/jobs"
        )));
    }
    if let Some(plan) = plan {
        let evaluated =
            tokio::task::spawn_blocking(move || SolutionDto::evaluated(&problem, &plan))
                .await
                .map_err(|e| ApiError::Internal(format!("evaluating task: {e}")))?;
        return Ok(Json(evaluated).into_response());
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
    let run = state
        .jobs
        .solve_now(problem, options)
        .await
        .map_err(|e| submit_error(&state, e))?;
    let job = run.job().clone();
    job.finished().await;
    drop(run);
    match (job.status(), job.solution()) {
        (JobStatus::Succeeded, Some(s)) => Ok(Json(&*s).into_response()),
        (JobStatus::Cancelled, _) => Err(ApiError::Unavailable(
            "the solve was cancelled: the server is shutting down".into(),
        )),
        _ => Err(ApiError::SolveFailed(
            job.error().unwrap_or_else(|| "the solve failed".into()),
        )),
    }
}
