//! `Jobs`, the handle the API holds: submissions and reads go to the store, synchronous solves
//! straight to the workers, and shutdown hands unfinished runs back to the queue.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use sha2::{Digest, Sha256};
use tokio::sync::{watch, Notify, Semaphore};
use tokio::task::JoinHandle;

use super::hub::Hub;
use super::pool::{Input, Pool, Work};
use super::store::{NewJob, Store, StoreError, Submitted};
use super::{runner, Job, JobId, JobView, Settings};
use crate::auth::Owner;
use mtsp_solver::{Options, Problem};

#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    #[error("the queue is full")]
    QueueFull,
    #[error("this API key has as many active jobs as it may have")]
    OwnerFull,
    #[error("the idempotency key was used with another body")]
    KeyReused,
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// An accepted submission.
#[derive(Debug)]
pub enum Submission {
    Created(JobView),
    /// The same idempotency key and body as an earlier submission: that job.
    Replayed(JobView),
}

/// One page of the job list, newest first.
#[derive(Debug)]
pub struct Page {
    pub jobs: Vec<JobView>,
    /// The cursor that gives the next (older) page, if there is one.
    pub next_cursor: Option<u64>,
}

/// The handle on the store and the workers; cheap to clone.
#[derive(Clone)]
pub struct Jobs {
    pub(crate) inner: Arc<Inner>,
}

pub(crate) struct Inner {
    pub settings: Arc<Settings>,
    pub store: Store,
    pub pool: Arc<Pool>,
    pub hub: Hub,
    /// The store's jobs running here, by id.
    pub running: Mutex<HashMap<JobId, Arc<Job>>>,
    /// The synchronous solves in flight.
    pub sync_runs: Mutex<HashMap<JobId, Arc<Job>>>,
    pub accepting: AtomicBool,
    /// One permit per worker: the store's jobs claimed here at once.
    pub slots: Arc<Semaphore>,
    /// Wakes the dispatcher: a submission, or a run that ended and freed room.
    pub wake: Notify,
    /// The expected bytes of the store's jobs running here.
    pub mem_in_use: AtomicU64,
    /// Set once shutdown has ended every run: event streams end.
    pub closing: watch::Sender<bool>,
    pub tasks: Mutex<Vec<JoinHandle<()>>>,
}

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Jobs {
    /// Starts the workers, the dispatcher and the housekeeping on `store`. On SQLite the one
    /// process that could have run a job is this one, so every job still `running` was lost
    /// with the previous process and goes back to the queue first.
    pub async fn start(settings: Settings, store: Store) -> Result<Jobs, StoreError> {
        if store.engine() == super::store::Engine::Sqlite {
            let requeued = store.reclaim().await?;
            if !requeued.is_empty() {
                tracing::warn!(
                    jobs = requeued.len(),
                    "jobs that were running when the last process stopped went back to the queue"
                );
            }
        }
        let settings = Arc::new(settings);
        let workers = settings.workers.max(1);
        let inner = Arc::new(Inner {
            pool: Pool::start(settings.clone()),
            settings,
            store,
            hub: Hub::default(),
            running: Mutex::new(HashMap::new()),
            sync_runs: Mutex::new(HashMap::new()),
            accepting: AtomicBool::new(true),
            slots: Arc::new(Semaphore::new(workers)),
            wake: Notify::new(),
            mem_in_use: AtomicU64::new(0),
            closing: watch::channel(false).0,
            tasks: Mutex::new(Vec::new()),
        });
        let dispatcher = tokio::spawn(runner::dispatch(inner.clone()));
        let housekeeping = tokio::spawn(runner::housekeeping(inner.clone()));
        *lock(&inner.tasks) = vec![dispatcher, housekeeping];
        Ok(Jobs { inner })
    }

    pub fn settings(&self) -> &Settings {
        &self.inner.settings
    }

    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    /// Writes a validated job to the store (before the caller answers 202) and wakes the
    /// dispatcher. `body` is the request as received (or, for a re-plan of `parent`, the
    /// patched problem); `problem` its decoded form, which sizes the job for the memory budget.
    /// `request` is what an `Idempotency-Key` replay must repeat: the body, or for a re-plan
    /// its parent and patch (the patched problem also depends on the parent's plan, which may
    /// have moved on between a request and its retry).
    #[allow(clippy::too_many_arguments)]
    pub async fn submit(
        &self,
        owner: &Owner,
        body: &[u8],
        request: &[u8],
        problem: &Problem,
        idempotency_key: Option<&str>,
        parent: Option<JobId>,
    ) -> Result<Submission, SubmitError> {
        if !self.is_accepting() {
            return Err(SubmitError::ShuttingDown);
        }
        let s = &self.inner.settings;
        let submitted = self
            .inner
            .store
            .submit(NewJob {
                id: JobId::random(),
                owner,
                body,
                agents: problem.agents().len(),
                tasks: problem.tasks().len(),
                mem_bytes: super::expected_bytes(problem, body.len()),
                idempotency_key,
                request_sha256: hex::encode(Sha256::digest(request)),
                queue_capacity: s.queue_capacity,
                owner_max_active: s.owner_max_active,
                ttl: s.ttl,
                parent,
            })
            .await?;
        match submitted {
            Submitted::Created(view) => {
                self.inner.wake.notify_one();
                metrics::counter!("mtsp_jobs_submitted_total").increment(1);
                metrics::histogram!("mtsp_problem_tasks").record(view.tasks as f64);
                metrics::histogram!("mtsp_problem_agents").record(view.agents as f64);
                tracing::info!(id = %view.id, agents = view.agents, tasks = view.tasks, "job queued");
                Ok(Submission::Created(view))
            }
            Submitted::Replayed(view) => Ok(Submission::Replayed(view)),
            Submitted::KeyReused => Err(SubmitError::KeyReused),
            Submitted::QueueFull => {
                metrics::counter!("mtsp_jobs_rejected_total").increment(1);
                Err(SubmitError::QueueFull)
            }
            Submitted::OwnerFull => {
                metrics::counter!("mtsp_jobs_rejected_total").increment(1);
                Err(SubmitError::OwnerFull)
            }
        }
    }

    /// The owner's job, unless it is unknown or expired.
    pub async fn get(&self, owner: &Owner, id: JobId) -> Result<Option<JobView>, StoreError> {
        self.inner
            .store
            .get(owner, id, self.inner.settings.ttl)
            .await
    }

    /// Up to `limit` of the owner's jobs submitted before `cursor`, newest first.
    pub async fn list(
        &self,
        owner: &Owner,
        cursor: Option<u64>,
        limit: usize,
    ) -> Result<Page, StoreError> {
        let before = cursor.map(|c| c.min(i64::MAX as u64) as i64);
        let (jobs, next) = self
            .inner
            .store
            .list(owner, before, limit, self.inner.settings.ttl)
            .await?;
        Ok(Page {
            jobs,
            next_cursor: next.map(|c| c.max(0) as u64),
        })
    }

    /// Cancels the owner's job: a queued one never starts; a running one stops at its next
    /// flush (at once when it runs here). Returns `None` if the job is not the owner's.
    pub async fn cancel(&self, owner: &Owner, id: JobId) -> Result<Option<()>, StoreError> {
        if self.inner.store.cancel(owner, id).await?.is_none() {
            return Ok(None);
        }
        let local = lock(&self.inner.running).get(&id).cloned();
        if let Some(job) = local {
            if job.request_cancel() {
                self.inner.pool.remove(&job);
            }
        }
        self.inner.hub.tick(id);
        Ok(Some(()))
    }

    /// Deletes the owner's job and everything of it; a run of it stops (fenced off).
    pub async fn delete(&self, owner: &Owner, id: JobId) -> Result<bool, StoreError> {
        let deleted = self.inner.store.delete(owner, id).await?;
        if deleted {
            let local = lock(&self.inner.running).get(&id).cloned();
            if let Some(job) = local {
                job.stop.stop();
            }
            self.inner.hub.tick(id);
        }
        Ok(deleted)
    }

    /// A receiver that changes when a run here writes the job (other replicas' writes are seen
    /// by polling).
    pub fn subscribe(&self, id: JobId) -> watch::Receiver<u64> {
        self.inner.hub.subscribe(id)
    }

    /// A receiver that turns true once shutdown has ended every run.
    pub fn closing(&self) -> watch::Receiver<bool> {
        self.inner.closing.subscribe()
    }

    /// Starts a synchronous solve, outside the store. The guard cancels it if dropped before
    /// it ends (the request went away). It shares the workers and the queue's capacity with the
    /// store's jobs: refused while the store's queue is full.
    pub async fn solve_now(
        &self,
        problem: Problem,
        options: Options,
    ) -> Result<SyncRun, SubmitError> {
        if !self.is_accepting() {
            return Err(SubmitError::ShuttingDown);
        }
        let (queued, _) = self.inner.store.counts().await?;
        if queued >= self.inner.settings.queue_capacity as u64 {
            metrics::counter!("mtsp_jobs_rejected_total").increment(1);
            return Err(SubmitError::QueueFull);
        }
        let options = self.inner.settings.resolve(options);
        let (k, n) = (problem.agents().len(), problem.tasks().len());
        let job = Arc::new(Job::new(JobId::random(), k, n, 0, 0));
        let work = Work {
            job: job.clone(),
            input: Input::Ready {
                problem: Arc::new(problem),
                options,
            },
        };
        // Synchronous solves share the workers with the store's jobs; they may wait for one,
        // up to the queue's capacity.
        if !self
            .inner
            .pool
            .push(work, self.inner.settings.queue_capacity)
        {
            metrics::counter!("mtsp_jobs_rejected_total").increment(1);
            return Err(SubmitError::QueueFull);
        }
        lock(&self.inner.sync_runs).insert(job.id, job.clone());
        Ok(SyncRun {
            jobs: self.clone(),
            job,
        })
    }

    pub fn is_accepting(&self) -> bool {
        self.inner.accepting.load(Ordering::Relaxed)
    }

    /// Returns true if and only if every worker thread is alive.
    pub fn workers_alive(&self) -> bool {
        self.inner.pool.alive()
    }

    /// Runs of the store's jobs in this process.
    pub fn running_here(&self) -> usize {
        lock(&self.inner.running).len()
    }

    /// Seconds a client refused with `QueueFull` should wait: a rough guess from the queue.
    pub fn retry_after_s(&self) -> u64 {
        let per_worker = self.inner.settings.queue_capacity / self.inner.settings.workers.max(1);
        (1 + per_worker as u64).min(60)
    }

    /// Graceful shutdown: stop taking jobs; give the runs here `grace` to finish; then stop the
    /// rest. With a store that outlives the process their jobs go back to the queue with their
    /// best plan (a rolling update loses none); with an in-memory store they, and the queued
    /// jobs, are cancelled. Returns once every run here has been written and the workers exit.
    pub async fn shutdown(&self, grace: Duration) {
        let inner = &self.inner;
        inner.accepting.store(false, Ordering::Relaxed);
        inner.wake.notify_one();
        let busy = || !lock(&inner.running).is_empty() || !lock(&inner.sync_runs).is_empty();
        let deadline = tokio::time::Instant::now() + grace;
        while busy() && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let durable = inner.store.is_durable();
        let running: Vec<Arc<Job>> = lock(&inner.running).values().cloned().collect();
        if !running.is_empty() {
            tracing::info!(
                running = running.len(),
                handed_back = durable,
                "grace period over: stopping the running jobs"
            );
        }
        for job in running {
            if durable {
                job.request_hand_back();
            } else if job.request_cancel() {
                inner.pool.remove(&job);
            }
        }
        for job in lock(&inner.sync_runs).values() {
            if job.request_cancel() {
                inner.pool.remove(job);
            }
        }
        if !durable {
            if let Err(e) = inner.store.cancel_queued().await {
                tracing::warn!(error = %e, "cancelling the queued jobs");
            }
        }
        // The runs write their last state; a database that does not answer gets one lease.
        let deadline = tokio::time::Instant::now() + inner.store.lease().max(grace);
        while busy() && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        inner.closing.send_replace(true);
        for t in lock(&inner.tasks).drain(..) {
            t.abort();
        }
        let handles = inner.pool.close();
        let _ = tokio::task::spawn_blocking(move || {
            for h in handles {
                let _ = h.join();
            }
        })
        .await;
    }
}

impl Jobs {
    /// Immediate stop without waiting (tests, and a server that could not start): nothing is
    /// claimed any more, every run here is cancelled, and the workers exit when their current
    /// solve returns.
    pub fn abort(&self) {
        let inner = &self.inner;
        inner.accepting.store(false, Ordering::Relaxed);
        for t in lock(&inner.tasks).drain(..) {
            t.abort();
        }
        let runs: Vec<Arc<Job>> = lock(&inner.running)
            .values()
            .chain(lock(&inner.sync_runs).values())
            .cloned()
            .collect();
        for job in runs {
            job.request_cancel();
        }
        inner.closing.send_replace(true);
        drop(inner.pool.close());
    }
}

/// A synchronous solve in flight: cancelled if dropped before it ends.
pub struct SyncRun {
    jobs: Jobs,
    job: Arc<Job>,
}

impl SyncRun {
    pub fn job(&self) -> &Arc<Job> {
        &self.job
    }
}

impl Drop for SyncRun {
    fn drop(&mut self) {
        if !self.job.status().is_final() && self.job.request_cancel() {
            self.jobs.inner.pool.remove(&self.job);
        }
        lock(&self.jobs.inner.sync_runs).remove(&self.job.id);
    }
}
