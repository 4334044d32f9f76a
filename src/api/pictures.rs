//! `GET /v1/jobs/{id}/solution.svg` and `/convergence.svg`: the pictures of `crate::draw`, for
//! people who would rather look than read JSON.

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::jobs::{find, find_solution, problem_of};
use super::AppState;
use crate::auth::Owner;
use crate::draw;

pub const SVG: &str = "image/svg+xml";

/// The plan, once the job has a solution (409 before, like `/solution`).
pub async fn solution_svg(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let (job, solution) = find_solution(&state, &owner, &id).await?;
    let problem = problem_of(&state, &job).await?;
    Ok(svg(draw::plan::svg(&problem, &solution)))
}

/// The curve so far: it answers at any status, so it can be watched while the job runs.
pub async fn convergence_svg(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let job = find(&state, &owner, &id).await?;
    let curve = state.jobs.store().curve(job.id).await?;
    let heading = format!("job {} · {}", job.id, job.status.as_str());
    Ok(svg(draw::convergence::svg(&curve, &heading)))
}

fn svg(body: String) -> Response {
    ([(header::CONTENT_TYPE, SVG)], body).into_response()
}
