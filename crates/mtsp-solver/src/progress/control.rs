//! One place that decides when a solve stops and when it reports: the clock, the stop signal,
//! the pass limit and the observer's answer.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::model::solution::Route;
use crate::plan::objective::RouteCosts;
use crate::progress::{Control, Observer, Phase, Progress, StopReason, StopSignal};

/// How often reports are sent inside a long pass.
const REPORT_EVERY: Duration = Duration::from_millis(100);

/// Most points the convergence curve keeps; past that, every other point is dropped.
const CURVE_MAX: usize = 4096;

/// The proved bound on the makespan as the solve knows it, shared by every clone: set before
/// the search, it may rise while the search runs (a time-limited solve proves its penalized
/// bound beside the search, `pipeline::run`), and the reports, the improvement phase's stop at
/// the bound and the solution read it when they need it. It only rises: each value is proved.
#[derive(Clone)]
pub(crate) struct SharedBound(Arc<AtomicU64>);

impl SharedBound {
    /// A bound of `bound`, or none yet (held as NaN).
    pub(crate) fn new(bound: Option<f64>) -> SharedBound {
        let bits = bound.unwrap_or(f64::NAN).to_bits();
        SharedBound(Arc::new(AtomicU64::new(bits)))
    }

    pub(crate) fn get(&self) -> Option<f64> {
        let v = f64::from_bits(self.0.load(Ordering::Relaxed));
        (!v.is_nan()).then_some(v)
    }

    /// Raises the bound to `proved` if that is higher.
    pub(crate) fn raise(&self, proved: f64) {
        let higher = |bits: u64| {
            let now = f64::from_bits(bits);
            (now.is_nan() || proved > now).then_some(proved.to_bits())
        };
        // An `Err` only says the bound was already at least as high.
        let _ = self
            .0
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, higher);
    }
}

pub struct RunControl<'a> {
    start: Instant,
    deadline: Option<Instant>,
    max_passes: Option<u32>,
    stop: &'a StopSignal,
    observer: &'a mut dyn Observer,
    last_report: Instant,
    curve: Vec<Progress>,
    stopped: Option<StopReason>,
    /// The proved bound on the makespan, once the pipeline has it: every report's gap is
    /// measured against it.
    lower_bound: SharedBound,
    pub moves: u64,
}

impl<'a> RunControl<'a> {
    pub fn new(
        time_limit: Option<Duration>,
        max_passes: Option<u32>,
        observer: &'a mut dyn Observer,
        stop: &'a StopSignal,
    ) -> RunControl<'a> {
        let start = Instant::now();
        RunControl {
            start,
            deadline: time_limit.map(|t| start + t),
            max_passes,
            stop,
            observer,
            last_report: start,
            curve: Vec::new(),
            stopped: None,
            lower_bound: SharedBound::new(None),
            moves: 0,
        }
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    /// Sets the bound every later report measures its gap against.
    pub fn set_lower_bound(&mut self, bound: Option<f64>) {
        self.lower_bound = SharedBound::new(bound);
    }

    /// Measures every later report's gap against `bound` as it stands at the time.
    pub(crate) fn share_lower_bound(&mut self, bound: &SharedBound) {
        self.lower_bound = bound.clone();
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
    pub fn milestone(&mut self, phase: Phase, pass: u32, loads: &RouteCosts) -> Option<StopReason> {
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

    /// A milestone whose plan is at hand: reported, then offered to the observer.
    pub fn milestone_plan(
        &mut self,
        phase: Phase,
        pass: u32,
        loads: &RouteCosts,
        tours: &[Vec<u32>],
    ) -> Option<StopReason> {
        let stopped = self.milestone(phase, pass, loads);
        self.observer.plan(&|| routes(tours, loads.costs()));
        stopped
    }

    /// Reports if the last report is older than `REPORT_EVERY`, then polls.
    pub fn tick(&mut self, phase: Phase, pass: u32, loads: &RouteCosts) -> Option<StopReason> {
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
        // Once the caller has said stop, it hears nothing more (a slow row, on a loaded box,
        // would otherwise report again before the build notices).
        if self.stopped == Some(StopReason::Cancelled) {
            return true;
        }
        if rows == 0 || rows == total || self.last_report.elapsed() >= REPORT_EVERY {
            let p = Progress {
                phase: Phase::Distances,
                pass: rows.min(u32::MAX as usize) as u32,
                max_cost: 0.0,
                total_cost: 0.0,
                moves_accepted: 0,
                elapsed: self.elapsed(),
                gap: None,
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

    fn progress(&self, phase: Phase, pass: u32, loads: &RouteCosts) -> Progress {
        Progress {
            phase,
            pass,
            max_cost: loads.max(),
            total_cost: loads.total(),
            moves_accepted: self.moves,
            elapsed: self.elapsed(),
            gap: gap(loads.max(), self.lower_bound.get()),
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

/// How far `max_cost` may be above the optimum, relative to `lower_bound`: `(max − lb) / lb`,
/// or none without a positive bound. A plan below the bound is one the bound does not cover (a
/// fleet plan that still leaves servable tasks out): no gap then, rather than a negative one.
pub(crate) fn gap(max_cost: f64, lower_bound: Option<f64>) -> Option<f64> {
    lower_bound
        .filter(|&lb| lb > 0.0 && max_cost >= lb * (1.0 - 1e-9))
        .map(|lb| ((max_cost - lb) / lb).max(0.0))
}

/// The routes of `tours` as a `Solution` numbers them: there are as many tours as agents, and
/// nodes count the depots first. Waypoint paths are left out: they are rebuilt for the final
/// solution only.
fn routes(tours: &[Vec<u32>], costs: &[f64]) -> Vec<Route> {
    let k = tours.len();
    tours
        .iter()
        .zip(costs)
        .enumerate()
        .map(|(agent, (tour, &cost))| Route {
            agent,
            tasks: tour.iter().map(|&node| node as usize - k).collect(),
            cost,
            path: Vec::new(),
            detail: None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_is_never_negative() {
        assert_eq!(gap(12.0, Some(10.0)), Some(0.2));
        assert_eq!(
            gap(10.0 - 1e-12, Some(10.0)),
            Some(0.0),
            "rounding below the bound"
        );
        assert_eq!(
            gap(8.0, Some(10.0)),
            None,
            "a plan the bound does not cover"
        );
        assert_eq!(gap(8.0, None), None);
        assert_eq!(gap(8.0, Some(0.0)), None);
    }

    #[test]
    fn a_shared_bound_only_rises_and_every_clone_and_report_sees_it() {
        let none = SharedBound::new(None);
        assert_eq!(none.get(), None);
        none.raise(2.5);
        assert_eq!(none.get(), Some(2.5));
        let bound = SharedBound::new(Some(3.0));
        let seen = bound.clone();
        bound.raise(2.0);
        assert_eq!(seen.get(), Some(3.0));
        std::thread::scope(|s| {
            s.spawn(|| bound.raise(4.25));
        });
        assert_eq!(seen.get(), Some(4.25));
        let (mut silent, stop) = (crate::progress::Silent, StopSignal::new());
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        watch.share_lower_bound(&seen);
        bound.raise(5.0);
        let p = watch.progress(Phase::Improve, 0, &RouteCosts::new(vec![6.0, 1.0]));
        assert!((p.gap.unwrap() - 0.2).abs() < 1e-12, "{:?}", p.gap);
    }

    /// What the observer heard, in order.
    #[derive(Default)]
    struct Log(Vec<String>);

    impl Observer for Log {
        fn report(&mut self, p: &Progress) -> Control {
            self.0.push(format!("report {}", p.phase.as_str()));
            Control::Continue
        }

        fn plan(&mut self, routes: &dyn Fn() -> Vec<Route>) {
            self.0.push(format!("plan {:?}", routes()));
        }
    }

    #[test]
    fn a_plan_follows_its_report_with_task_indices_and_the_route_costs() {
        let mut log = Log::default();
        let stop = StopSignal::new();
        let mut watch = RunControl::new(None, None, &mut log, &stop);
        // Three agents: nodes 0 to 2 are the depots, 3.. the tasks.
        let tours = [vec![5, 3], vec![], vec![4]];
        let loads = RouteCosts::new(vec![5.0, 0.0, 2.0]);
        watch.milestone_plan(Phase::Search, 1, &loads, &tours);
        watch.milestone(Phase::Search, 2, &loads);
        let route = |agent, tasks, cost| Route {
            agent,
            tasks,
            cost,
            path: Vec::new(),
            detail: None,
        };
        let expected = vec![
            route(0, vec![2, 0], 5.0),
            route(1, vec![], 0.0),
            route(2, vec![1], 2.0),
        ];
        assert_eq!(
            log.0,
            [
                "report search".to_string(),
                format!("plan {expected:?}"),
                "report search".to_string(),
            ]
        );
    }
}
