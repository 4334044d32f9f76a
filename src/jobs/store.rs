//! The jobs by id, with their submission order for listing newest first.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::{Job, JobId};

#[derive(Default)]
pub(crate) struct Store {
    by_id: HashMap<JobId, Arc<Job>>,
    by_seq: BTreeMap<u64, JobId>,
}

impl Store {
    pub fn insert(&mut self, job: Arc<Job>) {
        self.by_seq.insert(job.seq, job.id);
        self.by_id.insert(job.id, job);
    }

    pub fn get(&self, id: &JobId) -> Option<&Arc<Job>> {
        self.by_id.get(id)
    }

    pub fn remove(&mut self, id: &JobId) {
        if let Some(job) = self.by_id.remove(id) {
            self.by_seq.remove(&job.seq);
        }
    }

    /// Up to `limit` jobs older than `before` (a sequence number), newest first, and the
    /// cursor of the next page if there is one.
    pub fn page(&self, before: Option<u64>, limit: usize) -> (Vec<Arc<Job>>, Option<u64>) {
        let upper = before.unwrap_or(u64::MAX);
        let mut it = self.by_seq.range(..upper).rev();
        let jobs: Vec<Arc<Job>> = it
            .by_ref()
            .take(limit)
            .filter_map(|(_, id)| self.by_id.get(id).cloned())
            .collect();
        let next = if it.next().is_some() {
            jobs.last().map(|j| j.seq)
        } else {
            None
        };
        (jobs, next)
    }

    /// Removes the jobs that finished at least `ttl` ago; returns how many.
    pub fn sweep(&mut self, now: Instant, ttl: Duration) -> usize {
        let old: Vec<JobId> = self
            .by_id
            .values()
            .filter(|j| j.expired(now, ttl))
            .map(|j| j.id)
            .collect();
        for id in &old {
            self.remove(id);
        }
        old.len()
    }

    pub fn all(&self) -> Vec<Arc<Job>> {
        self.by_id.values().cloned().collect()
    }
}
