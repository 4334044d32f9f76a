//! What a solve returns.

use std::time::Duration;

use crate::progress::{Progress, StopReason};

/// One agent's route: the tasks (as task indices) in visiting order, depot implicit at both ends.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    pub agent: usize,
    pub tasks: Vec<usize>,
    /// The exact length of depot → tasks… → depot, summed in visiting order.
    pub cost: f64,
    /// Obstacle problems only: the waypoints of the whole walk, from the depot through every
    /// task in order back to the depot, so a robot can follow it; its length is `cost`.
    /// Empty for other metrics and for idle agents.
    pub path: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// One route per agent, in agent order; idle agents have an empty route of cost 0.
    pub routes: Vec<Route>,
    pub max_cost: f64,
    /// The sum of the route costs, added in agent order.
    pub total_cost: f64,
    /// Completed search passes: the migration passes (what `Options::max_passes` limits), plus,
    /// when the improvement phase ran, its epochs (a fixed number of iterations in each worker,
    /// between two looks at the other workers). The last progress report shows the same count.
    pub passes: u32,
    /// Moves that changed the returned plan's line of descent: the task migrations the passes
    /// kept, plus the improvement phase's ruin-and-recreate steps that gave a search thread a
    /// new best which then became the plan. Annealing steps later undone or superseded, and
    /// tour re-optimisations (2-opt, Or-opt, 3-opt, re-cuts), are not counted; 0 means the
    /// first plan was returned as built, up to re-optimised tours.
    pub moves_accepted: u64,
    pub elapsed: Duration,
    pub stop_reason: StopReason,
    /// The progress after each pass and phase.
    pub convergence: Vec<Progress>,
    /// A proved lower bound on `max_cost` (2 × the farthest task from its nearest depot), where
    /// the metric makes it one (Euclidean, geographic and exact obstacle distances).
    pub lower_bound: Option<f64>,
}
