//! One place that decides when a solve stops and when it reports: the clock, the stop signal,
//! the pass limit and the observer's answer.

use std::time::{Duration, Instant};

use super::objective::Loads;
use super::progress::{Control, Observer, Phase, Progress, StopReason, StopSignal};

/// How often reports are sent inside a long pass.
const REPORT_EVERY: Duration = Duration::from_millis(100);

/// Most points the convergence curve keeps; past that, every other point is dropped.
const CURVE_MAX: usize = 4096;

pub struct Watch<'a> {
    start: Instant,
    deadline: Option<Instant>,
    max_passes: Option<u32>,
    stop: &'a StopSignal,
    observer: &'a mut dyn Observer,
    last_report: Instant,
    curve: Vec<Progress>,
    stopped: Option<StopReason>,
    pub moves: u64,
}

impl<'a> Watch<'a> {
    pub fn new(
        time_limit: Option<Duration>,
        max_passes: Option<u32>,
        observer: &'a mut dyn Observer,
        stop: &'a StopSignal,
    ) -> Watch<'a> {
        let start = Instant::now();
        Watch {
            start,
            deadline: time_limit.map(|t| start + t),
            max_passes,
            stop,
            observer,
            last_report: start,
            curve: Vec::new(),
            stopped: None,
            moves: 0,
        }
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    pub fn stop_signal(&self) -> &'a StopSignal {
        self.stop
    }

    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    /// Whether a stop request or the deadline has come, without recording it: for loops deep
    /// inside one move that must give up promptly.
    pub fn halter(&self) -> impl Fn() -> bool + Sync + 'a {
        let (stop, deadline) = (self.stop, self.deadline);
        move || stop.is_stopped() || deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Why the solve must stop now, if it must: a stop request or the deadline.
    pub fn poll(&mut self) -> Option<StopReason> {
        if self.stopped.is_none() {
            if self.stop.is_stopped() {
                self.stopped = Some(StopReason::Cancelled);
            } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
                self.stopped = Some(StopReason::TimeLimit);
            }
        }
        self.stopped
    }

    /// Whether `passes` completed passes reach the pass limit.
    pub fn passes_exhausted(&mut self, passes: u32) -> bool {
        if self.max_passes.is_some_and(|m| passes >= m) {
            self.stopped.get_or_insert(StopReason::PassLimit);
            return true;
        }
        false
    }

    /// Reports a point of the curve (the end of a pass or a phase) and records it.
    pub fn milestone(&mut self, phase: Phase, pass: u32, loads: &Loads) -> Option<StopReason> {
        let p = self.progress(phase, pass, loads);
        if self.curve.len() >= CURVE_MAX {
            let mut i = 0;
            self.curve.retain(|_| {
                i += 1;
                i % 2 == 1
            });
        }
        self.curve.push(p);
        self.send(p)
    }

    /// Reports if the last report is older than `REPORT_EVERY`, then polls.
    pub fn tick(&mut self, phase: Phase, pass: u32, loads: &Loads) -> Option<StopReason> {
        if self.last_report.elapsed() >= REPORT_EVERY {
            let p = self.progress(phase, pass, loads);
            self.send(p);
        }
        self.poll()
    }

    /// Reports the table build (`rows` done) at most every `REPORT_EVERY`, and always at its
    /// ends; returns true if a stop was requested. The deadline does not apply: before the
    /// table there is no solution to return.
    pub fn building(&mut self, rows: usize, total: usize) -> bool {
        if rows == 0 || rows == total || self.last_report.elapsed() >= REPORT_EVERY {
            let p = Progress {
                phase: Phase::Distances,
                pass: rows.min(u32::MAX as usize) as u32,
                max_cost: 0.0,
                total_cost: 0.0,
                moves_accepted: 0,
                elapsed: self.elapsed(),
            };
            self.last_report = Instant::now();
            if self.observer.report(&p) == Control::Stop {
                self.stopped.get_or_insert(StopReason::Cancelled);
            }
        }
        if self.stop.is_stopped() {
            self.stopped.get_or_insert(StopReason::Cancelled);
        }
        self.stopped == Some(StopReason::Cancelled)
    }

    fn progress(&self, phase: Phase, pass: u32, loads: &Loads) -> Progress {
        Progress {
            phase,
            pass,
            max_cost: loads.max(),
            total_cost: loads.total(),
            moves_accepted: self.moves,
            elapsed: self.elapsed(),
        }
    }

    fn send(&mut self, p: Progress) -> Option<StopReason> {
        self.last_report = Instant::now();
        if self.observer.report(&p) == Control::Stop {
            self.stopped.get_or_insert(StopReason::Cancelled);
        }
        self.poll()
    }

    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    pub fn into_curve(self) -> Vec<Progress> {
        self.curve
    }
}
