//! The job's side of a solve: every report goes to the record, and the plan is snapshot at a
//! pace that keeps the snapshots a small part of the run.

use std::time::{Duration, Instant};

use super::Job;
use crate::wire::{PlanDto, ProgressDto};
use mtsp_solver::{Control, Observer, Phase, Progress};
use mtsp_solver::{Problem, Route};

/// The shortest time between two plan snapshots: a map redrawn twice a second looks live.
const PLAN_EVERY: Duration = Duration::from_millis(500);

/// After a snapshot, the next waits at least this many times what it cost, so that even a plan
/// of a million tasks (tens of milliseconds to copy and serialize) takes at most a twentieth of
/// the run, whatever the machine.
const PLAN_COST_FACTOR: u32 = 20;

pub(crate) struct JobObserver<'a> {
    job: &'a Job,
    problem: &'a Problem,
    /// The phase of the latest report, which the next plan belongs to.
    phase: Option<Phase>,
    pace: Pace,
}

impl<'a> JobObserver<'a> {
    pub fn new(job: &'a Job, problem: &'a Problem) -> JobObserver<'a> {
        JobObserver {
            job,
            problem,
            phase: None,
            pace: Pace::new(Instant::now()),
        }
    }
}

impl Observer for JobObserver<'_> {
    fn report(&mut self, p: &Progress) -> Control {
        self.phase = Some(p.phase);
        self.job.report(ProgressDto::from(p));
        Control::Continue
    }

    fn plan(&mut self, routes: &dyn Fn() -> Vec<Route>) {
        // The polish report is the last, and its plan the solution's: a stream that connects
        // late must end on that one, whatever the pace.
        let last = self.phase == Some(Phase::Polish);
        let start = Instant::now();
        if !last && !self.pace.due(start) {
            return;
        }
        self.job.set_plan(&PlanDto::new(self.problem, &routes()));
        self.pace.took(start, Instant::now());
    }
}

/// When the next snapshot may be built.
struct Pace {
    next: Instant,
}

impl Pace {
    /// The first snapshot is due at once: the map shows routes as soon as there are some.
    fn new(now: Instant) -> Pace {
        Pace { next: now }
    }

    fn due(&self, now: Instant) -> bool {
        now >= self.next
    }

    /// Records a snapshot built from `start` to `end`.
    fn took(&mut self, start: Instant, end: Instant) {
        let cost = end.saturating_duration_since(start);
        self.next = end + PLAN_EVERY.max(cost * PLAN_COST_FACTOR);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshots_wait_half_a_second_or_twenty_times_their_cost() {
        let t0 = Instant::now();
        let ms = |m| t0 + Duration::from_millis(m);
        let mut pace = Pace::new(t0);
        assert!(pace.due(t0), "the first at once");
        pace.took(t0, ms(2));
        assert!(!pace.due(ms(400)));
        assert!(pace.due(ms(502)));
        // A plan that took 100 ms to build: the next one 2 s later.
        pace.took(ms(600), ms(700));
        assert!(!pace.due(ms(2600)));
        assert!(pace.due(ms(2700)));
    }
}
