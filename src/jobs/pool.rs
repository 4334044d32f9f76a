//! The fixed pool of blocking workers and its bounded queue.

use std::collections::{HashMap, VecDeque};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::observer::JobObserver;
use super::store::Store;
use super::{Job, JobId, JobStatus, JobView, Settings, Work};
use crate::wire::SolutionDto;
use mtsp_solver::Options;
use mtsp_solver::Problem;

/// Why a job was not accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SubmitError {
    #[error("the queue is full")]
    QueueFull,
    #[error("the server is shutting down")]
    ShuttingDown,
}

/// One page of the job list, newest first.
#[derive(Debug)]
pub struct Page {
    pub jobs: Vec<JobView>,
    /// The cursor that gives the next (older) page, if there is one.
    pub next_cursor: Option<u64>,
}

/// The handle on the pool and the store; cheap to clone.
#[derive(Clone)]
pub struct Jobs {
    inner: Arc<Inner>,
}

struct Inner {
    settings: Settings,
    store: Mutex<Store>,
    queue: Mutex<Queue>,
    wake: Condvar,
    running: Mutex<HashMap<JobId, Arc<Job>>>,
    accepting: AtomicBool,
    seq: AtomicU64,
    workers: Mutex<Vec<JoinHandle<()>>>,
}

#[derive(Default)]
struct Queue {
    items: VecDeque<Work>,
    closed: bool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Jobs {
    /// Starts `settings.workers` worker threads.
    pub fn start(settings: Settings) -> Jobs {
        let workers = settings.workers.max(1);
        let inner = Arc::new(Inner {
            settings,
            store: Mutex::new(Store::default()),
            queue: Mutex::new(Queue::default()),
            wake: Condvar::new(),
            running: Mutex::new(HashMap::new()),
            accepting: AtomicBool::new(true),
            seq: AtomicU64::new(1),
            workers: Mutex::new(Vec::new()),
        });
        let handles = (0..workers)
            .map(|i| {
                let inner = inner.clone();
                std::thread::Builder::new()
                    .name(format!("mtsp-worker-{i}"))
                    .spawn(move || worker(&inner))
                    .expect("worker threads start")
            })
            .collect();
        *lock(&inner.workers) = handles;
        Jobs { inner }
    }

    pub fn settings(&self) -> &Settings {
        &self.inner.settings
    }

    /// Queues a job that `get` and `list` show.
    pub fn submit(&self, problem: Problem, options: Options) -> Result<Arc<Job>, SubmitError> {
        self.enqueue(problem, options, true)
    }

    /// Queues a job that is not stored (a synchronous solve): only the returned handle reaches
    /// it.
    pub fn submit_unlisted(
        &self,
        problem: Problem,
        options: Options,
    ) -> Result<Arc<Job>, SubmitError> {
        self.enqueue(problem, options, false)
    }

    fn enqueue(
        &self,
        problem: Problem,
        mut options: Options,
        listed: bool,
    ) -> Result<Arc<Job>, SubmitError> {
        if !self.is_accepting() {
            return Err(SubmitError::ShuttingDown);
        }
        // A caller's time limit is a budget the improvement phase may spend (capped by the
        // server); without one, the job runs the passes only, cut off at the server default.
        match options.time_limit {
            Some(asked) => options.time_limit = Some(self.inner.settings.time_limit(Some(asked))),
            None => {
                let default = self.inner.settings.time_limit(None);
                options.stop_after = Some(options.stop_after.map_or(default, |s| s.min(default)));
            }
        }
        let seq = self.inner.seq.fetch_add(1, Ordering::Relaxed);
        let problem = Arc::new(problem);
        let job = Arc::new(Job::new(JobId::random(), seq, problem.clone()));
        {
            let mut q = lock(&self.inner.queue);
            if q.closed {
                return Err(SubmitError::ShuttingDown);
            }
            if q.items.len() >= self.inner.settings.queue_capacity {
                metrics::counter!("mtsp_jobs_rejected_total").increment(1);
                return Err(SubmitError::QueueFull);
            }
            if listed {
                lock(&self.inner.store).insert(job.clone());
            }
            q.items.push_back(Work {
                job: job.clone(),
                problem,
                options,
            });
            metrics::gauge!("mtsp_queue_depth").set(q.items.len() as f64);
        }
        self.inner.wake.notify_one();
        metrics::counter!("mtsp_jobs_submitted_total").increment(1);
        metrics::histogram!("mtsp_problem_tasks").record(job.tasks as f64);
        metrics::histogram!("mtsp_problem_agents").record(job.agents as f64);
        job.span.in_scope(|| tracing::info!("job queued"));
        Ok(job)
    }

    /// The job, unless it is unknown or expired.
    pub fn get(&self, id: &JobId) -> Option<Arc<Job>> {
        let job = lock(&self.inner.store).get(id).cloned()?;
        (!job.expired(Instant::now(), self.inner.settings.ttl)).then_some(job)
    }

    /// Up to `limit` jobs submitted before `cursor`, newest first.
    pub fn list(&self, cursor: Option<u64>, limit: usize) -> Page {
        self.sweep();
        let (jobs, next_cursor) = lock(&self.inner.store).page(cursor, limit);
        Page {
            jobs: jobs.iter().map(|j| j.view()).collect(),
            next_cursor,
        }
    }

    /// Cancels a job: a queued one leaves the queue and never starts; a running one stops at
    /// the solver's next check. Finished jobs are left as they are.
    pub fn cancel(&self, job: &Job) {
        if job.request_cancel() {
            let mut q = lock(&self.inner.queue);
            q.items.retain(|w| w.job.id != job.id);
            metrics::gauge!("mtsp_queue_depth").set(q.items.len() as f64);
            metrics::counter!("mtsp_jobs_finished_total", "status" => "cancelled").increment(1);
        }
    }

    /// Cancels the job if it is not final and forgets it: `get` and `list` no longer find it,
    /// and its solution goes with it once the last handle (a running solve, an open event
    /// stream) lets go. Returns the job, or `None` if it was unknown or expired.
    pub fn remove(&self, id: &JobId) -> Option<Arc<Job>> {
        let job = self.get(id)?;
        self.cancel(&job);
        lock(&self.inner.store).remove(id);
        Some(job)
    }

    /// Removes the jobs past their time to live; returns how many.
    pub fn sweep(&self) -> usize {
        let n = lock(&self.inner.store).sweep(Instant::now(), self.inner.settings.ttl);
        if n > 0 {
            tracing::debug!(removed = n, "expired jobs removed");
        }
        n
    }

    pub fn queue_depth(&self) -> usize {
        lock(&self.inner.queue).items.len()
    }

    pub fn running(&self) -> usize {
        lock(&self.inner.running).len()
    }

    pub fn is_accepting(&self) -> bool {
        self.inner.accepting.load(Ordering::Relaxed)
    }

    /// Returns true if and only if every worker thread is alive. A solve's panic is caught in
    /// its worker, so a dead worker is a bug; after `shutdown` there are none, and this is false.
    pub fn workers_alive(&self) -> bool {
        let workers = lock(&self.inner.workers);
        !workers.is_empty() && workers.iter().all(|h| !h.is_finished())
    }

    /// Seconds a client refused with `QueueFull` should wait: a rough guess from the queue.
    pub fn retry_after_s(&self) -> u64 {
        let per_worker = self.queue_depth() / self.inner.settings.workers.max(1);
        (1 + per_worker as u64).min(60)
    }

    /// Stops taking jobs and cancels the queued ones.
    fn stop_taking(&self) {
        self.inner.accepting.store(false, Ordering::Relaxed);
        let queued: Vec<Arc<Job>> = lock(&self.inner.queue)
            .items
            .iter()
            .map(|w| w.job.clone())
            .collect();
        for job in queued {
            self.cancel(&job);
        }
    }

    fn cancel_running(&self) {
        let running: Vec<Arc<Job>> = lock(&self.inner.running).values().cloned().collect();
        for job in running {
            self.cancel(&job);
        }
    }

    fn close(&self) {
        lock(&self.inner.queue).closed = true;
        self.inner.wake.notify_all();
    }

    /// Graceful shutdown: stop taking jobs, cancel the queued ones, give the running ones
    /// `grace` to finish, cancel those still running, and wait for the workers to exit.
    pub async fn shutdown(&self, grace: Duration) {
        self.stop_taking();
        let deadline = tokio::time::Instant::now() + grace;
        while self.running() > 0 && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        if self.running() > 0 {
            tracing::info!(
                running = self.running(),
                "grace period over: cancelling running jobs"
            );
            self.cancel_running();
        }
        self.close();
        let handles = std::mem::take(&mut *lock(&self.inner.workers));
        let joined = tokio::task::spawn_blocking(move || {
            for h in handles {
                let _ = h.join();
            }
        });
        let _ = joined.await;
    }

    /// Immediate stop without waiting: every job is cancelled and the workers exit when their
    /// current solve returns.
    pub fn abort(&self) {
        self.stop_taking();
        self.cancel_running();
        self.close();
    }

    /// Every stored job (for tests and diagnostics).
    pub fn all(&self) -> Vec<Arc<Job>> {
        lock(&self.inner.store).all()
    }
}

fn worker(inner: &Inner) {
    loop {
        let work = {
            let mut q = lock(&inner.queue);
            loop {
                if let Some(w) = q.items.pop_front() {
                    metrics::gauge!("mtsp_queue_depth").set(q.items.len() as f64);
                    break w;
                }
                if q.closed {
                    return;
                }
                q = inner.wake.wait(q).unwrap_or_else(|e| e.into_inner());
            }
        };
        run(inner, work);
    }
}

fn run(inner: &Inner, work: Work) {
    let Work {
        job,
        problem,
        options,
    } = work;
    if !job.start() {
        return;
    }
    let running = {
        let mut r = lock(&inner.running);
        r.insert(job.id, job.clone());
        r.len()
    };
    metrics::gauge!("mtsp_jobs_running").set(running as f64);
    let span = job.span.clone();
    let _entered = span.enter();
    tracing::info!(
        time_limit_s = options
            .time_limit
            .or(options.stop_after)
            .map(|t| t.as_secs_f64()),
        algorithm = options.algorithm.as_str(),
        "job started"
    );
    let started = Instant::now();
    let solve = inner.settings.solve;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let mut observer = JobObserver::new(&job);
        let solution = solve(&problem, &options, &mut observer, &job.stop);
        SolutionDto::new(&problem, &solution)
    }))
    .map_err(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the solver panicked".to_string());
        format!("internal solver error: {message}")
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
    let running = {
        let mut r = lock(&inner.running);
        r.remove(&job.id);
        r.len()
    };
    metrics::gauge!("mtsp_jobs_running").set(running as f64);
    metrics::counter!("mtsp_jobs_finished_total", "status" => status.as_str()).increment(1);
    metrics::histogram!("mtsp_solve_duration_seconds").record(elapsed.as_secs_f64());
    debug_assert!(status != JobStatus::Queued);
}
