//! The store's side of a run, on the async runtime: the dispatcher claims queued jobs while a
//! worker and the memory budget allow; each claimed run gets a flusher task that writes its
//! progress and plan every `FLUSH` (renewing its lease), stops the solve when a cancel is asked
//! or the run lost its job, and writes the outcome. No store call ever runs on a worker thread:
//! a slow database delays writes, never a solve.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::OwnedSemaphorePermit;

use super::pool::{Input, Work};
use super::service::{lock, Inner};
use super::store::{Batch, Claimed, End, Engine, Fault, Lease, Ranked};
use super::{Job, JobStatus};

/// The shortest time between two writes of a run: at most four transactions a second per
/// running job, whatever its solver reports.
const FLUSH: Duration = Duration::from_millis(250);

/// Claims jobs until shutdown.
pub(crate) async fn dispatch(inner: Arc<Inner>) {
    loop {
        let Ok(permit) = inner.slots.clone().acquire_owned().await else {
            return;
        };
        if !inner.accepting.load(Ordering::Relaxed) {
            return;
        }
        // With nothing running here any job may run, however large: one that could never fit
        // would otherwise wait for ever.
        let fit = (!lock(&inner.running).is_empty()).then(|| {
            inner
                .settings
                .memory_budget
                .saturating_sub(inner.mem_in_use.load(Ordering::Relaxed))
        });
        match inner.store.claim(fit).await {
            Ok(Some(claimed)) => {
                start(&inner, claimed, permit);
                continue;
            }
            Ok(None) => {}
            Err(e) => tracing::warn!(error = %e, "claiming a job"),
        }
        drop(permit);
        tokio::select! {
            _ = inner.wake.notified() => {}
            _ = tokio::time::sleep(inner.settings.poll) => {}
        }
    }
}

fn start(inner: &Arc<Inner>, c: Claimed, permit: OwnedSemaphorePermit) {
    let id = c.lease.id;
    let job = Arc::new(Job::new(
        id,
        c.agents,
        c.tasks,
        c.last_seq.max(0) as u64,
        c.plan_no.max(0) as u64,
    ));
    let mem = c.mem_bytes.max(0) as u64;
    inner.mem_in_use.fetch_add(mem, Ordering::Relaxed);
    let running = {
        let mut r = lock(&inner.running);
        r.insert(id, job.clone());
        r.len()
    };
    metrics::gauge!("mtsp_jobs_running").set(running as f64);
    job.span.in_scope(|| {
        tracing::info!(
            attempt = c.lease.attempt,
            replica = inner.store.replica(),
            "job claimed"
        )
    });
    // A shutdown that began while this claim was reading the job did not see this run (the
    // job was `running` in the store before the run was in `running` here): it never starts.
    let pushed = inner.accepting.load(Ordering::SeqCst)
        && inner.pool.push(
            Work {
                job: job.clone(),
                input: Input::Body {
                    body: c.body,
                    checkpoint: c.checkpoint,
                },
            },
            usize::MAX,
        );
    if !pushed {
        if inner.store.is_durable() {
            // The run ends at once and its job goes back.
            job.request_hand_back();
            job.finish(Err("the server is shutting down".into()));
        } else {
            // As shutdown does with the runs it sees on a store that dies with the process.
            job.request_cancel();
        }
    }
    let inner = inner.clone();
    tokio::spawn(async move {
        follow(&inner, &job, c.lease, c.last_seq, c.plan_no).await;
        // The worker has let go of the problem: its memory is free again.
        job.finished().await;
        inner.mem_in_use.fetch_sub(mem, Ordering::Relaxed);
        let running = {
            let mut r = lock(&inner.running);
            r.remove(&id);
            r.len()
        };
        metrics::gauge!("mtsp_jobs_running").set(running as f64);
        drop(permit);
        inner.hub.tick(id);
        inner.wake.notify_one();
    });
}

/// Writes the run's progress until it ends, then its outcome.
async fn follow(inner: &Inner, job: &Job, lease: Lease, last_seq: i64, plan_no: i64) {
    let store = &inner.store;
    // Without a write for two thirds of a lease, another replica may soon take the job: stop
    // first (self-fencing), so that two runs of it rarely overlap.
    let fence_after = store.lease() * 2 / 3;
    let (mut flushed, mut plans) = (last_seq.max(0) as u64, plan_no.max(0) as u64);
    let mut last_ok = Instant::now();
    loop {
        let was_final = job.status().is_final();
        let pending = job.pending(flushed, plans);
        let batch = Batch {
            events: pending
                .progress
                .iter()
                .map(|(id, p)| {
                    let json = serde_json::to_string(p).unwrap_or_else(|_| "{}".into());
                    (*id as i64, json)
                })
                .collect(),
            plan: pending
                .plan
                .as_ref()
                .map(|(n, p)| (*n as i64, p.to_string())),
        };
        match store.flush(&lease, &batch).await {
            Ok(cancel) => {
                last_ok = Instant::now();
                if let Some((id, _)) = pending.progress.last() {
                    flushed = *id;
                }
                if let Some((n, _)) = pending.plan {
                    plans = n;
                }
                inner.hub.tick(job.id);
                if cancel && job.request_cancel() {
                    inner.pool.remove(job);
                }
            }
            Err(Fault::Fenced) => {
                job.span.in_scope(|| {
                    tracing::warn!("the run lost its job (deleted, or its lease lapsed): stopped")
                });
                job.stop.stop();
                return;
            }
            Err(Fault::Db(e)) => {
                tracing::warn!(id = %job.id, error = %e, "writing a run's progress");
                if last_ok.elapsed() >= fence_after {
                    tracing::error!(id = %job.id, "no write for most of a lease: the run stops");
                    job.stop.stop();
                    return;
                }
            }
        }
        if was_final {
            break;
        }
        let _ = tokio::time::timeout(FLUSH, job.finished()).await;
    }
    end(inner, job, lease, last_ok, fence_after).await;
}

/// Writes how the run ended, retrying a failing database until the lease would lapse.
async fn end(inner: &Inner, job: &Job, lease: Lease, last_ok: Instant, fence_after: Duration) {
    let store = &inner.store;
    let solution = job.solution().map(|s| Ranked {
        max_cost: s.max_cost,
        total_cost: s.total_cost,
        json: serde_json::to_string(&*s).unwrap_or_else(|_| "{}".into()),
    });
    let hand_back = job.is_handed_back() && store.is_durable();
    let mut wait = Duration::from_millis(50);
    loop {
        let written = if hand_back {
            store.hand_back(&lease, solution.as_ref()).await
        } else {
            let end = End {
                status: job.status(),
                error: job.error(),
                solution: solution.clone(),
                curve: serde_json::to_string(&job.curve()).unwrap_or_else(|_| "[]".into()),
            };
            store.finish(&lease, &end).await
        };
        match written {
            Ok(status) => {
                let label = if hand_back && status == JobStatus::Queued {
                    "handed_back"
                } else {
                    status.as_str()
                };
                metrics::counter!("mtsp_jobs_finished_total", "status" => label).increment(1);
                return;
            }
            Err(Fault::Fenced) => return,
            Err(Fault::Db(e)) => {
                tracing::warn!(id = %job.id, error = %e, "writing a run's outcome");
                if last_ok.elapsed() >= fence_after {
                    return;
                }
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(1));
            }
        }
    }
}

/// Every replica, periodically: takes back the jobs of replicas whose lease lapsed (they died)
/// and deletes the jobs past their time to live. Each row is touched by one replica.
pub(crate) async fn housekeeping(inner: Arc<Inner>) {
    let ttl = inner.settings.ttl;
    let every = (inner.store.lease() / 2)
        .min(ttl / 4)
        .clamp(Duration::from_millis(100), Duration::from_secs(30));
    let mut tick = tokio::time::interval(every);
    loop {
        tick.tick().await;
        if inner.store.engine() == Engine::Postgres {
            match inner.store.reclaim().await {
                Ok(taken) if !taken.is_empty() => {
                    for (id, status) in &taken {
                        tracing::warn!(%id, status = status.as_str(), "a lapsed job was taken back");
                    }
                    inner.wake.notify_one();
                }
                Ok(_) => {}
                Err(e) => tracing::warn!(error = %e, "taking back lapsed jobs"),
            }
        }
        match inner.store.sweep(ttl).await {
            Ok(n) if n > 0 => tracing::debug!(removed = n, "expired jobs removed"),
            Ok(_) => {}
            Err(e) => tracing::warn!(error = %e, "removing expired jobs"),
        }
        if let Ok((queued, _)) = inner.store.counts().await {
            metrics::gauge!("mtsp_queue_depth").set(queued as f64);
        }
    }
}
