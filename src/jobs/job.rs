//! One run in this process: its status, the progress and plan not yet written to the store, its
//! solution, and the channel that announces every change. The store holds the job; this holds
//! what the solve's thread produces until the run's flusher has written it.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use tokio::sync::watch;

use super::{JobId, JobStatus};
use crate::wire::{PlanDto, ProgressDto, SolutionDto};
use mtsp_solver::StopSignal;

/// Progress events held for the flusher; older ones are dropped if it falls this far behind.
const PENDING: usize = 1024;

/// Most points a job's convergence curve keeps; past that every other one is dropped, so the
/// curve still spans the whole run (its start is where it falls fastest) in bounded memory.
const CURVE: usize = 1024;

pub struct Job {
    pub id: JobId,
    pub agents: usize,
    pub tasks: usize,
    pub(crate) stop: StopSignal,
    pub(crate) span: tracing::Span,
    /// Set at shutdown when the run is stopped to go back to the queue rather than to end.
    hand_back: AtomicBool,
    state: Mutex<State>,
    /// Bumped after every change of `state`; never sent while `state` is locked.
    version: watch::Sender<u64>,
}

struct State {
    status: JobStatus,
    error: Option<String>,
    cancel_requested: bool,
    /// Progress events with their ids, the newest last.
    history: VecDeque<(u64, ProgressDto)>,
    /// Every progress report, thinned past `CURVE`: what the convergence picture draws.
    curve: Vec<ProgressDto>,
    last_event: u64,
    /// The latest plan snapshot, as JSON, if this run made one.
    plan: Option<Arc<str>>,
    /// The latest plan's number (plans of every run of the job count on from 1).
    plan_no: u64,
    solution: Option<Arc<SolutionDto>>,
}

/// What the flusher has not written yet.
#[derive(Debug, Default)]
pub struct Pending {
    pub progress: Vec<(u64, ProgressDto)>,
    pub plan: Option<(u64, Arc<str>)>,
}

impl Job {
    /// A run whose event ids follow `last_event` and plan numbers `last_plan` (those of a former
    /// run of the same job, so that a stream's `Last-Event-ID` stays valid across runs).
    pub(crate) fn new(
        id: JobId,
        agents: usize,
        tasks: usize,
        last_event: u64,
        last_plan: u64,
    ) -> Job {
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
            agents,
            tasks,
            stop: StopSignal::new(),
            span,
            hand_back: AtomicBool::new(false),
            state: Mutex::new(State {
                status: JobStatus::Queued,
                error: None,
                cancel_requested: false,
                history: VecDeque::new(),
                curve: Vec::new(),
                last_event,
                plan: None,
                plan_no: last_plan,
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

    /// Why the run failed, if it did.
    pub fn error(&self) -> Option<String> {
        self.state().error.clone()
    }

    /// The solution, once the run has one (finished, or cancelled while running).
    pub fn solution(&self) -> Option<Arc<SolutionDto>> {
        self.state().solution.clone()
    }

    /// A receiver that sees a change after every update of the run.
    pub fn subscribe(&self) -> watch::Receiver<u64> {
        self.version.subscribe()
    }

    /// Waits until the run is final.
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

    /// The progress after event `after` and the plan if its number is past `plans_after`.
    pub(crate) fn pending(&self, after: u64, plans_after: u64) -> Pending {
        let s = self.state();
        Pending {
            progress: s
                .history
                .iter()
                .filter(|(id, _)| *id > after)
                .cloned()
                .collect(),
            plan: s
                .plan
                .clone()
                .filter(|_| s.plan_no > plans_after)
                .map(|p| (s.plan_no, p)),
        }
    }

    /// Asks the run to stop and end `cancelled`: a queued one at once (and returns true), a
    /// running one at the solver's next check.
    pub(crate) fn request_cancel(&self) -> bool {
        let was_queued = {
            let mut s = self.state();
            if s.status.is_final() {
                return false;
            }
            s.cancel_requested = true;
            self.stop.stop();
            if s.status == JobStatus::Queued {
                s.status = JobStatus::Cancelled;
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

    /// Stops the run so that its job goes back to the queue with its best plan (at shutdown).
    pub(crate) fn request_hand_back(&self) {
        self.hand_back.store(true, Ordering::Relaxed);
        self.stop.stop();
    }

    pub(crate) fn is_handed_back(&self) -> bool {
        self.hand_back.load(Ordering::Relaxed)
    }

    /// Marks the run running; returns false if it was cancelled first (then it must not run).
    pub(crate) fn start(&self) -> bool {
        {
            let mut s = self.state();
            if s.status != JobStatus::Queued {
                return false;
            }
            s.status = JobStatus::Running;
        }
        self.bump();
        true
    }

    pub(crate) fn report(&self, p: ProgressDto) {
        {
            let mut s = self.state();
            s.last_event += 1;
            let id = s.last_event;
            if s.history.len() >= PENDING {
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
    /// than on the async runtime: a large plan is megabytes of JSON.
    pub(crate) fn set_plan(&self, plan: &PlanDto) {
        let json: Arc<str> = serde_json::to_string(plan)
            .expect("strings and numbers serialize")
            .into();
        {
            let mut s = self.state();
            s.plan_no += 1;
            s.plan = Some(json);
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
            s.status = status;
            s.solution = solution;
            s.error = error;
            status
        };
        self.span.record("status", status.as_str());
        self.bump();
        status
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
