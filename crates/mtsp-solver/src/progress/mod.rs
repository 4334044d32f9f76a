//! How a running solve talks to its caller: progress reports out, a stop request in.

pub mod control;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::model::solution::Route;

/// Which stage of the solve a report comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Building the distance table (obstacle problems), before any solution exists.
    Distances,
    /// The initial partition and its first routes.
    Construct,
    /// The passes of single-task migrations (the paper's loop).
    Search,
    /// The time-bounded improvement after the passes converged.
    Improve,
    /// The final route re-optimisation.
    Polish,
}

impl Phase {
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Distances => "distances",
            Phase::Construct => "construct",
            Phase::Search => "search",
            Phase::Improve => "improve",
            Phase::Polish => "polish",
        }
    }
}

/// One point of the convergence curve: the state of the current solution at a moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub phase: Phase,
    /// Completed passes: the migration passes, then, in `Improve`, those plus the improvement
    /// epochs completed, so the count only grows and its last value is the solution's
    /// `passes`. In `Distances`, table rows built, with both costs 0.
    pub pass: u32,
    pub max_cost: f64,
    pub total_cost: f64,
    /// Moves accepted into the plan reported so far, as `Solution::moves_accepted` counts them.
    pub moves_accepted: u64,
    pub elapsed: Duration,
    /// `(max_cost − lower_bound) / lower_bound` against the solve's proved bound: how far the
    /// makespan may be above the optimum at most. None before there are costs, and without a
    /// positive bound.
    pub gap: Option<f64>,
}

/// Whether the solver should go on after a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// Receives progress reports: after each pass and at least every 100 ms inside long passes.
///
/// Returning `Control::Stop` ends the solve at the next safe point, with the best solution so far.
pub trait Observer {
    fn report(&mut self, progress: &Progress) -> Control;

    /// Offered right after the reports that have a plan at hand (after construction, after each
    /// pass, at each new best of the improvement phase, and last the final plan): that plan's
    /// routes, numbered like a `Solution`'s. They are built only if `routes` is called, since a
    /// large plan takes time to copy and most observers only want the costs.
    fn plan(&mut self, _routes: &dyn Fn() -> Vec<Route>) {}
}

/// An observer that only listens.
pub struct Silent;

impl Observer for Silent {
    fn report(&mut self, _: &Progress) -> Control {
        Control::Continue
    }
}

impl<F: FnMut(&Progress) -> Control> Observer for F {
    fn report(&mut self, progress: &Progress) -> Control {
        self(progress)
    }
}

/// A stop request that another thread can raise while the solve runs.
///
/// The solver polls it often enough to stop within 100 ms and return a valid best-so-far.
#[derive(Clone, Debug, Default)]
pub struct StopSignal(Arc<AtomicBool>);

impl StopSignal {
    pub fn new() -> StopSignal {
        StopSignal::default()
    }

    pub fn stop(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    pub fn is_stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Why the solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// A full pass accepted no move (and the improvement phase, if any, ran its course).
    Converged,
    /// The improvement phase went its allowed rounds without a better solution.
    Stalled,
    /// The makespan reached the proved lower bound, so it is optimal, and the total then stopped
    /// falling.
    LowerBound,
    TimeLimit,
    PassLimit,
    /// The improvement phase ran the whole iteration budget (`Options::iterations`).
    Iterations,
    /// A stop request, from the `StopSignal` or the observer.
    Cancelled,
}

impl StopReason {
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::Stalled => "stalled",
            StopReason::LowerBound => "lower_bound",
            StopReason::TimeLimit => "time_limit",
            StopReason::PassLimit => "pass_limit",
            StopReason::Iterations => "iterations",
            StopReason::Cancelled => "cancelled",
        }
    }
}
