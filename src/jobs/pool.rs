//! The worker threads: plain std threads (a solve runs for seconds to minutes, which tokio's
//! blocking pool is not meant for), fed by an in-memory queue that holds only the runs already
//! claimed here (at most one per worker) and the synchronous solves.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Instant;

use super::observer::JobObserver;
use super::resume;
use super::{Job, Settings};
use crate::wire::{self, DecodeError, SolutionDto};
use mtsp_solver::{Options, Problem};

/// What a run starts from.
pub(crate) enum Input {
    /// A problem decoded by the request (a synchronous solve).
    Ready {
        problem: Arc<Problem>,
        options: Options,
    },
    /// A stored body, decoded on the worker's thread, never on the runtime, with the best plan
    /// a former run of the job left, which the run starts from.
    Body {
        body: Vec<u8>,
        checkpoint: Option<String>,
    },
}

pub(crate) struct Work {
    pub job: Arc<Job>,
    pub input: Input,
}

pub(crate) struct Pool {
    queue: Mutex<Queue>,
    wake: Condvar,
    workers: Mutex<Vec<JoinHandle<()>>>,
    busy: AtomicUsize,
}

#[derive(Default)]
struct Queue {
    items: VecDeque<Work>,
    closed: bool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Pool {
    /// Starts `settings.workers` threads.
    pub fn start(settings: Arc<Settings>) -> Arc<Pool> {
        let pool = Arc::new(Pool {
            queue: Mutex::new(Queue::default()),
            wake: Condvar::new(),
            workers: Mutex::new(Vec::new()),
            busy: AtomicUsize::new(0),
        });
        let handles = (0..settings.workers.max(1))
            .map(|i| {
                let (pool, settings) = (pool.clone(), settings.clone());
                std::thread::Builder::new()
                    .name(format!("mtsp-worker-{i}"))
                    .spawn(move || worker(&pool, &settings))
                    .expect("worker threads start")
            })
            .collect();
        *lock(&pool.workers) = handles;
        pool
    }

    /// Queues a run, unless the queue already holds `cap` of them or is closed.
    pub fn push(&self, work: Work, cap: usize) -> bool {
        {
            let mut q = lock(&self.queue);
            if q.closed || q.items.len() >= cap {
                return false;
            }
            q.items.push_back(work);
        }
        self.wake.notify_one();
        true
    }

    /// Drops a queued run (it was cancelled before a worker took it).
    pub fn remove(&self, job: &Job) {
        lock(&self.queue).items.retain(|w| w.job.id != job.id);
    }

    /// Returns true if and only if every worker thread is alive. A solve's panic is caught in
    /// its worker, so a dead worker is a bug; after `close` there are none, and this is false.
    pub fn alive(&self) -> bool {
        let workers = lock(&self.workers);
        !workers.is_empty() && workers.iter().all(|h| !h.is_finished())
    }

    /// Lets the workers exit once the queue is empty; returns their handles to join.
    pub fn close(&self) -> Vec<JoinHandle<()>> {
        lock(&self.queue).closed = true;
        self.wake.notify_all();
        std::mem::take(&mut *lock(&self.workers))
    }
}

fn worker(pool: &Pool, settings: &Settings) {
    loop {
        let work = {
            let mut q = lock(&pool.queue);
            loop {
                if let Some(w) = q.items.pop_front() {
                    pool.busy.fetch_add(1, Ordering::Relaxed);
                    break w;
                }
                if q.closed {
                    return;
                }
                q = pool.wake.wait(q).unwrap_or_else(|e| e.into_inner());
            }
        };
        run(settings, work);
        pool.busy.fetch_sub(1, Ordering::Relaxed);
    }
}

fn run(settings: &Settings, work: Work) {
    let Work { job, input } = work;
    if !job.start() {
        return;
    }
    let span = job.span.clone();
    let _entered = span.enter();
    let started = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let (problem, options) = match input {
            Input::Ready { problem, options } => (problem, options),
            Input::Body { body, checkpoint } => match wire::decode(&body, &settings.caps) {
                // Evaluate mode: the job measures the plan its body gives; nothing to solve.
                Ok(wire::Decoded {
                    problem,
                    plan: Some(plan),
                    ..
                }) => return Ok(SolutionDto::evaluated(&problem, &plan)),
                Ok(d) => {
                    let problem = match checkpoint {
                        Some(plan) => resume::resumed(d.problem, &plan),
                        None => d.problem,
                    };
                    (Arc::new(problem), settings.resolve(d.options))
                }
                // The body was valid when it was accepted; a server with smaller caps may
                // refuse it now.
                Err(DecodeError::Syntax(e)) => return Err(format!("the stored problem: {e}")),
                Err(DecodeError::Invalid(e)) => {
                    return Err(format!("the stored problem is not valid here: {e}"))
                }
            },
        };
        tracing::info!(
            time_limit_s = options
                .time_limit
                .or(options.stop_after)
                .map(|t| t.as_secs_f64()),
            algorithm = options.algorithm.as_str(),
            "job started"
        );
        let mut observer = JobObserver::new(&job, &problem);
        let solution = (settings.solve)(&problem, &options, &mut observer, &job.stop);
        Ok(SolutionDto::new(&problem, &solution))
    }))
    .unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the solver panicked".to_string());
        Err(format!("internal solver error: {message}"))
    });
    if let Err(e) = &outcome {
        tracing::error!(error = %e, "job failed");
    }
    let stop_reason = outcome.as_ref().ok().map(|s| s.stop_reason.clone());
    let status = job.finish(outcome);
    let elapsed = started.elapsed();
    job.span.record("duration_ms", elapsed.as_millis() as u64);
    tracing::info!(
        status = status.as_str(),
        stop_reason = stop_reason.as_deref(),
        duration_ms = elapsed.as_millis() as u64,
        "job finished"
    );
    metrics::histogram!("mtsp_solve_duration_seconds").record(elapsed.as_secs_f64());
}
