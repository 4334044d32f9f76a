//! Wake-ups within this process: a run's flusher ticks its job after every write, so that event
//! streams and cancels on this replica see the change at once instead of at their next poll.

use std::collections::HashMap;
use std::sync::Mutex;

use tokio::sync::watch;

use super::JobId;

#[derive(Default)]
pub(crate) struct Hub {
    jobs: Mutex<HashMap<JobId, watch::Sender<u64>>>,
}

impl Hub {
    /// A receiver that changes whenever the job is ticked.
    pub fn subscribe(&self, id: JobId) -> watch::Receiver<u64> {
        let mut jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        jobs.entry(id)
            .or_insert_with(|| watch::channel(0).0)
            .subscribe()
    }

    /// Wakes every receiver of the job; forgets jobs nobody listens to any more.
    pub fn tick(&self, id: JobId) {
        let mut jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(tx) = jobs.get(&id) {
            tx.send_modify(|v| *v += 1);
        }
        jobs.retain(|_, tx| tx.receiver_count() > 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_reaches_the_job_s_subscribers_only() {
        let hub = Hub::default();
        let (a, b) = (JobId::random(), JobId::random());
        let mut ra = hub.subscribe(a);
        let rb = hub.subscribe(b);
        hub.tick(a);
        assert!(ra.has_changed().unwrap());
        assert!(!rb.has_changed().unwrap());
        ra.borrow_and_update();
        drop(rb);
        hub.tick(b);
        assert_eq!(
            hub.jobs.lock().unwrap().len(),
            1,
            "b has no subscriber left"
        );
    }
}
