//! Jobs: a durable store (`store`) every endpoint reads, a dispatcher that claims queued jobs
//! for this process's worker threads (`runner`), and the threads themselves (`pool`).
//!
//! `Jobs` is the handle the API holds. `submit` writes a validated job to the store before its
//! 202; any replica's dispatcher claims it when a worker and the memory budget allow, decodes
//! it on the worker's thread, and a flusher task writes its progress, plan and outcome back,
//! fenced by its lease. Synchronous solves (`POST /v1/solve`) skip the store: nothing about them
//! outlives their request. This module knows the solver, sqlx and tokio, never axum.

mod hub;
mod job;
mod observer;
mod pool;
mod resume;
mod runner;
mod service;
pub mod store;

use std::fmt;
use std::str::FromStr;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

use crate::wire::ProgressDto;
use mtsp_solver::Options;
use mtsp_solver::Problem;
use mtsp_solver::Solution;
use mtsp_solver::{Observer, StopSignal};

pub use job::Job;
pub(crate) use resume::routes_of as plan_routes;
pub use service::{Jobs, Page, Submission, SubmitError};
pub use store::{Store, StoreError};

/// A job's id: a random (v4) UUID.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct JobId(uuid::Uuid);

impl JobId {
    pub fn random() -> JobId {
        JobId(uuid::Uuid::new_v4())
    }
}

impl fmt::Display for JobId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.hyphenated().fmt(f)
    }
}

impl FromStr for JobId {
    type Err = uuid::Error;

    fn from_str(s: &str) -> Result<JobId, uuid::Error> {
        uuid::Uuid::parse_str(s).map(JobId)
    }
}

/// Where a job is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    /// Returns true if and only if the job will not change any more.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }
}

/// The job resource, as `GET /v1/jobs/{id}` shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobView {
    pub id: JobId,
    pub status: JobStatus,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
    #[serde(with = "time::serde::rfc3339::option")]
    pub started_at: Option<OffsetDateTime>,
    #[serde(with = "time::serde::rfc3339::option")]
    pub finished_at: Option<OffsetDateTime>,
    /// How many agents the problem has.
    pub agents: usize,
    /// How many tasks the problem has.
    pub tasks: usize,
    /// How many runs of the job have started: more than one after a crash or a shutdown sent
    /// it back to the queue (each later run starts from the best plan the former left).
    pub attempts: u32,
    /// The latest progress report, once the solve has sent one.
    pub progress: Option<ProgressDto>,
    /// Why the job failed, if it did.
    pub error: Option<String>,
    /// The job this one re-plans (`POST /v1/jobs/{id}/replan`); absent for other jobs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<JobId>,
}

/// The solve function the workers call: the real solver, or a stand-in in tests.
pub type SolveFn = fn(&Problem, &Options, &mut dyn Observer, &StopSignal) -> Solution;

/// How the jobs run.
#[derive(Clone, Debug)]
pub struct Settings {
    pub workers: usize,
    /// Queued jobs (across every replica) beyond which submissions get 429.
    pub queue_capacity: usize,
    /// How long a finished job is kept.
    pub ttl: Duration,
    /// The time limit of a job whose options set none.
    pub default_time_limit: Duration,
    /// The cap on every job's time limit.
    pub max_time_limit: Duration,
    /// The caps a stored body is decoded under when it runs.
    pub caps: crate::wire::Caps,
    /// The bytes the solves running here may hold together: a job that would pass it waits in
    /// the store (unless nothing runs, so that any accepted job can run).
    pub memory_budget: u64,
    /// Queued and running jobs one owner may have (0: no cap).
    pub owner_max_active: usize,
    /// How often an idle dispatcher and an event stream look at the store for changes made by
    /// other replicas.
    pub poll: Duration,
    pub solve: SolveFn,
}

impl Settings {
    /// The time limit a job runs with: its own (or the default), capped by the maximum.
    pub fn time_limit(&self, requested: Option<Duration>) -> Duration {
        requested
            .unwrap_or(self.default_time_limit)
            .min(self.max_time_limit)
    }

    /// The options a job runs with. A caller's time limit is a budget the improvement phase
    /// may spend (capped by the server); without one, the job runs the passes only, cut off at
    /// the server default.
    pub fn resolve(&self, mut options: Options) -> Options {
        match options.time_limit {
            Some(asked) => options.time_limit = Some(self.time_limit(Some(asked))),
            None => {
                let default = self.time_limit(None);
                options.stop_after = Some(options.stop_after.map_or(default, |s| s.min(default)));
            }
        }
        options
    }
}

/// The default memory budget of the running solves: 640 MiB inside the shipped Deployment's
/// 1 GiB limit. Measured (BENCHMARKS.md, "Durable jobs"), what the budget does not cover, the
/// idle process and the submissions being decoded and stored beside a running solve, took
/// about 300 MiB at 500,000-task bodies: 640 + 300 stays under 1024.
pub const DEFAULT_MEMORY_BUDGET: u64 = 640 * 1024 * 1024;

/// What a solve of `problem` from a body of `body_len` bytes is expected to hold at its peak:
/// the body while it is decoded, the problem and the solver's working set per task and agent,
/// and a distance table when the problem has one. The per-item figures are measured
/// (BENCHMARKS.md, "Durable jobs"): a lone solve's peak RSS above the idle server, less its
/// body, came to 677, 558 and 640 bytes per task at 50,000, 200,000 and 500,000 tasks (100
/// agents); PER_TASK is the largest with about 18% to spare. 2,000 agents instead of 100 at
/// 50,000 tasks added about 1.8 kB per agent (as much as the noise between two runs), which
/// PER_AGENT covers.
pub fn expected_bytes(problem: &Problem, body_len: usize) -> u64 {
    const PER_TASK: u64 = 800;
    const PER_AGENT: u64 = 4096;
    let (k, n) = (problem.agents().len() as u64, problem.tasks().len() as u64);
    let nodes = problem.nodes() as u64;
    let table = match problem.distance() {
        mtsp_solver::Distance::Euclidean | mtsp_solver::Distance::Geographic => 0,
        // A matrix, or the table an obstacle problem builds.
        _ => nodes.saturating_mul(nodes).saturating_mul(8),
    };
    (body_len as u64)
        .saturating_add(n.saturating_mul(PER_TASK))
        .saturating_add(k.saturating_mul(PER_AGENT))
        .saturating_add(table)
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            workers: 1,
            queue_capacity: 64,
            ttl: Duration::from_secs(3600),
            default_time_limit: Duration::from_secs(30),
            max_time_limit: Duration::from_secs(600),
            caps: crate::wire::Caps::default(),
            memory_budget: DEFAULT_MEMORY_BUDGET,
            owner_max_active: 0,
            poll: Duration::from_millis(250),
            solve: mtsp_solver::solve,
        }
    }
}

#[cfg(test)]
mod tests;
