//! Jobs: solves run on a fixed pool of blocking worker threads, their state kept in memory.
//!
//! `Jobs` is the handle the API holds: `submit` queues a validated problem (or refuses with
//! `SubmitError::QueueFull`), `get`/`list` read the store, `cancel` stops a job, `shutdown`
//! drains the pool. Each job publishes its progress through a `tokio::sync::watch` channel
//! (a version number) and keeps a bounded history, so an event stream can replay from any
//! event id still held, beside the latest snapshot of the plan. This module knows the solver and tokio, never axum.

mod job;
mod observer;
mod pool;
mod store;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

use crate::wire::ProgressDto;
use mtsp_solver::Options;
use mtsp_solver::Problem;
use mtsp_solver::Solution;
use mtsp_solver::{Observer, StopSignal};

pub use job::{Job, JobEvents};
pub use pool::{Jobs, Page, SubmitError};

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
    /// The latest progress report, once the solve has sent one.
    pub progress: Option<ProgressDto>,
    /// Why the job failed, if it did.
    pub error: Option<String>,
}

/// The solve function the workers call: the real solver, or a stand-in in tests.
pub type SolveFn = fn(&Problem, &Options, &mut dyn Observer, &StopSignal) -> Solution;

/// How the pool runs.
#[derive(Clone, Debug)]
pub struct Settings {
    pub workers: usize,
    pub queue_capacity: usize,
    /// How long a finished job is kept.
    pub ttl: Duration,
    /// The time limit of a job whose options set none.
    pub default_time_limit: Duration,
    /// The cap on every job's time limit.
    pub max_time_limit: Duration,
    pub solve: SolveFn,
}

impl Settings {
    /// The time limit a job runs with: its own (or the default), capped by the maximum.
    pub fn time_limit(&self, requested: Option<Duration>) -> Duration {
        requested
            .unwrap_or(self.default_time_limit)
            .min(self.max_time_limit)
    }
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            workers: 1,
            queue_capacity: 64,
            ttl: Duration::from_secs(3600),
            default_time_limit: Duration::from_secs(30),
            max_time_limit: Duration::from_secs(600),
            solve: mtsp_solver::solve,
        }
    }
}

/// A job handed to the pool: the record and its input.
pub(crate) struct Work {
    pub job: Arc<Job>,
    pub problem: Arc<Problem>,
    pub options: Options,
}

#[cfg(test)]
mod tests;
