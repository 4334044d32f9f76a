//! One job's record: its status, progress history, solution, and the channel that announces
//! every change.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use time::OffsetDateTime;
use tokio::sync::watch;

use super::{JobId, JobStatus, JobView};
use crate::wire::{PlanDto, ProgressDto, SolutionDto};
use mtsp_solver::Problem;
use mtsp_solver::StopSignal;

/// Progress events kept per job for replay; older ones are dropped.
const HISTORY: usize = 1024;

/// Most points a job's convergence curve keeps; past that every other one is dropped, so the
/// curve still spans the whole run (its start is where it falls fastest) in bounded memory.
const CURVE: usize = 1024;

pub struct Job {
    pub id: JobId,
    pub created_at: OffsetDateTime,
    pub agents: usize,
    pub tasks: usize,
    /// The problem, kept with the job for renderings of its solution (GeoJSON).
    pub problem: Arc<Problem>,
    /// The submission order, for listing newest first.
    pub(crate) seq: u64,
    pub(crate) stop: StopSignal,
    pub(crate) span: tracing::Span,
    state: Mutex<State>,
    /// Bumped after every change of `state`; never sent while `state` is locked.
    version: watch::Sender<u64>,
}

struct State {
    status: JobStatus,
    started_at: Option<OffsetDateTime>,
    finished_at: Option<OffsetDateTime>,
    finished: Option<Instant>,
    error: Option<String>,
    cancel_requested: bool,
    /// Progress events with their ids (1, 2, ...), the newest last.
    history: VecDeque<(u64, ProgressDto)>,
    /// Every progress report, thinned past `CURVE`: what the convergence picture draws.
    curve: Vec<ProgressDto>,
    last_event: u64,
    /// The latest plan snapshot, as JSON, numbered from 1. One is kept, outside `history`, so
    /// that plans never push progress out of the replay and a slow stream skips stale ones.
    plan: Option<(u64, Arc<str>)>,
    solution: Option<Arc<SolutionDto>>,
}

/// What an event stream has not sent yet.
#[derive(Debug, Default)]
pub struct JobEvents {
    pub progress: Vec<(u64, ProgressDto)>,
    /// The latest plan snapshot with its number, which tells a stream whether it sent it.
    pub plan: Option<(u64, Arc<str>)>,
    /// Set once the job is final: the id of the `done` event and the final resource.
    pub done: Option<(u64, JobView)>,
}

impl Job {
    pub(crate) fn new(id: JobId, seq: u64, problem: Arc<Problem>) -> Job {
        let (agents, tasks) = (problem.agents().len(), problem.tasks().len());
        let span = tracing::info_span!(
            "job",
            %id,
            agents,
            tasks,
            status = tracing::field::Empty,
            duration_ms = tracing::field::Empty,
        );
        Job {
            id,
            created_at: OffsetDateTime::now_utc(),
            agents,
            tasks,
            problem,
            seq,
            stop: StopSignal::new(),
            span,
            state: Mutex::new(State {
                status: JobStatus::Queued,
                started_at: None,
                finished_at: None,
                finished: None,
                error: None,
                cancel_requested: false,
                history: VecDeque::new(),
                curve: Vec::new(),
                last_event: 0,
                plan: None,
                solution: None,
            }),
            version: watch::channel(0).0,
        }
    }

    fn state(&self) -> MutexGuard<'_, State> {
        // A panic while the lock is held cannot leave the state half-written in a way that
        // matters here, so a poisoned lock is used as it is.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn bump(&self) {
        self.version.send_modify(|v| *v += 1);
    }

    pub fn status(&self) -> JobStatus {
        self.state().status
    }

    pub fn view(&self) -> JobView {
        let s = self.state();
        self.view_of(&s)
    }

    fn view_of(&self, s: &State) -> JobView {
        JobView {
            id: self.id,
            status: s.status,
            created_at: self.created_at,
            started_at: s.started_at,
            finished_at: s.finished_at,
            agents: self.agents,
            tasks: self.tasks,
            progress: s.history.back().map(|(_, p)| p.clone()),
            error: s.error.clone(),
        }
    }

    /// The solution, once the job has one (finished, or cancelled while running).
    pub fn solution(&self) -> Option<Arc<SolutionDto>> {
        self.state().solution.clone()
    }

    /// A receiver that sees a change after every update of the job.
    pub fn subscribe(&self) -> watch::Receiver<u64> {
        self.version.subscribe()
    }

    /// Waits until the job is final.
    pub async fn finished(&self) {
        let mut rx = self.subscribe();
        loop {
            rx.borrow_and_update();
            if self.status().is_final() {
                return;
            }
            if rx.changed().await.is_err() {
                return;
            }
        }
    }

    /// The events after `last` (an event id a client saw), or, with no `last`, the latest
    /// progress only; the latest plan; and `done` if the job is final.
    pub fn events_after(&self, last: Option<u64>) -> JobEvents {
        let s = self.state();
        let progress = match last {
            Some(last) => s
                .history
                .iter()
                .filter(|(id, _)| *id > last)
                .cloned()
                .collect(),
            None => s.history.back().cloned().into_iter().collect(),
        };
        let done = s
            .status
            .is_final()
            .then(|| (s.last_event + 1, self.view_of(&s)));
        JobEvents {
            progress,
            plan: s.plan.clone(),
            done,
        }
    }

    /// Returns true if and only if the job finished at least `ttl` before `now`.
    pub fn expired(&self, now: Instant, ttl: Duration) -> bool {
        self.state()
            .finished
            .is_some_and(|f| now.saturating_duration_since(f) >= ttl)
    }

    /// Asks the job to stop. A queued job becomes `cancelled` at once (and returns true); a
    /// running one stops at the solver's next check and becomes `cancelled` then.
    pub(crate) fn request_cancel(&self) -> bool {
        let was_queued = {
            let mut s = self.state();
            if s.status.is_final() {
                return false;
            }
            s.cancel_requested = true;
            self.stop.stop();
            if s.status == JobStatus::Queued {
                Self::finish_locked(&mut s, JobStatus::Cancelled, None, None);
                true
            } else {
                false
            }
        };
        if was_queued {
            self.span.record("status", "cancelled");
            self.bump();
        }
        was_queued
    }

    /// Marks the job running; returns false if it was cancelled first (then it must not run).
    pub(crate) fn start(&self) -> bool {
        {
            let mut s = self.state();
            if s.status != JobStatus::Queued {
                return false;
            }
            s.status = JobStatus::Running;
            s.started_at = Some(OffsetDateTime::now_utc());
        }
        self.bump();
        true
    }

    pub(crate) fn report(&self, p: ProgressDto) {
        {
            let mut s = self.state();
            s.last_event += 1;
            let id = s.last_event;
            if s.history.len() >= HISTORY {
                s.history.pop_front();
            }
            if s.curve.len() >= CURVE {
                let mut i = 0;
                s.curve.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
            }
            s.curve.push(p.clone());
            s.history.push_back((id, p));
        }
        self.bump();
    }

    /// Replaces the latest plan. It is serialized here, on the solve's thread, once, rather
    /// than by every stream on the async runtime: a large plan is megabytes of JSON.
    pub(crate) fn set_plan(&self, plan: &PlanDto) {
        let json: Arc<str> = serde_json::to_string(plan)
            .expect("strings and numbers serialize")
            .into();
        {
            let mut s = self.state();
            let number = s.plan.as_ref().map_or(1, |(n, _)| n + 1);
            s.plan = Some((number, json));
        }
        self.bump();
    }

    /// The progress reports so far, oldest first: all of them up to 1024; beyond, every other
    /// one is dropped each time the curve fills.
    pub fn curve(&self) -> Vec<ProgressDto> {
        self.state().curve.clone()
    }

    /// Ends a run: with a solution (`succeeded`, or `cancelled` if a stop was asked for) or an
    /// error (`failed`). Returns the final status.
    pub(crate) fn finish(&self, outcome: Result<SolutionDto, String>) -> JobStatus {
        let status = {
            let mut s = self.state();
            let status = match (&outcome, s.cancel_requested) {
                (Err(_), _) => JobStatus::Failed,
                (Ok(_), true) => JobStatus::Cancelled,
                (Ok(_), false) => JobStatus::Succeeded,
            };
            let (solution, error) = match outcome {
                Ok(sol) => (Some(Arc::new(sol)), None),
                Err(e) => (None, Some(e)),
            };
            Self::finish_locked(&mut s, status, solution, error);
            status
        };
        self.span.record("status", status.as_str());
        self.bump();
        status
    }

    fn finish_locked(
        s: &mut State,
        status: JobStatus,
        solution: Option<Arc<SolutionDto>>,
        error: Option<String>,
    ) {
        s.status = status;
        s.finished_at = Some(OffsetDateTime::now_utc());
        s.finished = Some(Instant::now());
        s.solution = solution;
        s.error = error;
    }
}

impl std::fmt::Debug for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Job")
            .field("id", &self.id)
            .field("status", &self.status())
            .finish_non_exhaustive()
    }
}
