//! What a solve returns.

use std::time::Duration;

use crate::progress::{Progress, StopReason};

/// One agent's route: the tasks (as task indices) in visiting order, depot implicit at both ends.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    pub agent: usize,
    pub tasks: Vec<usize>,
    /// The exact length of depot → tasks… → depot, summed in visiting order; for a fleet
    /// problem the route's duration, `detail.travel_time + detail.service_time`.
    pub cost: f64,
    /// Obstacle problems only: the waypoints of the whole walk, from the depot through every
    /// task in order back to the depot, so a robot can follow it; its length is `cost`. With
    /// fleet fields, from the agent's start through every task to its end (nothing after the
    /// last task on an open end; an idle agent whose end is elsewhere flies start → end), and
    /// its length is `detail.distance`. Empty for other metrics, for an agent that stays put
    /// and for an unavailable one.
    pub path: Vec<[f64; 2]>,
    /// Fleet problems only (`Problem::fleet`): how the cost, a duration, splits, and when each
    /// stop is reached. `None` for other problems, whose cost is the length.
    pub detail: Option<RouteDetail>,
}

impl Route {
    /// The route of an agent that serves nothing and goes nowhere: where a plan is assembled
    /// agent by agent, every agent starts from one.
    pub fn idle(agent: usize) -> Route {
        Route {
            agent,
            tasks: Vec::new(),
            cost: 0.0,
            path: Vec::new(),
            detail: None,
        }
    }
}

/// A fleet route's cost split: `cost = travel_time + service_time`, with
/// `travel_time = distance / speed`.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteDetail {
    /// Start → tasks… → end (nothing after the last task on an open end).
    pub distance: f64,
    pub travel_time: f64,
    pub service_time: f64,
    /// Per task, in visiting order: when the agent arrives and when it leaves.
    pub schedule: Vec<Stop>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub task: usize,
    pub arrival: f64,
    pub departure: f64,
}

/// Why a task may be left out of a plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReasonCode {
    MaxDistance,
    MaxDuration,
    MaxTasks,
    Skills,
    NotAllowed,
    /// The task is pinned to another agent.
    Pinned,
    /// The agent is unavailable.
    Unavailable,
    /// Some agent could serve it alone, but the plan kept no room for it.
    NoRoom,
}

impl ReasonCode {
    pub fn as_str(self) -> &'static str {
        match self {
            ReasonCode::MaxDistance => "max_distance",
            ReasonCode::MaxDuration => "max_duration",
            ReasonCode::MaxTasks => "max_tasks",
            ReasonCode::Skills => "skills",
            ReasonCode::NotAllowed => "not_allowed",
            ReasonCode::Pinned => "pinned",
            ReasonCode::Unavailable => "unavailable",
            ReasonCode::NoRoom => "no_room",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Reason {
    pub code: ReasonCode,
    /// The agent the reason is about, if it is about one.
    pub agent: Option<usize>,
    pub detail: String,
}

/// A task the plan does not serve, with why.
#[derive(Clone, Debug, PartialEq)]
pub struct Unassigned {
    pub task: usize,
    pub reasons: Vec<Reason>,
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
    /// A proved lower bound on the makespan of any plan: the larger of the minimum spanning
    /// forest of the tasks rooted at the depots over k (every metric) and, where the triangle
    /// inequality holds (Euclidean, geographic, exact obstacle paths), 2 × the distance from the
    /// farthest task to its nearest depot. See the `bound` module for the proofs. For a fleet
    /// problem a bound in time (`fleet::bound`), absent when a servable task is left out.
    pub lower_bound: Option<f64>,
    /// Fleet problems only: the tasks no route serves (by task index), with reasons.
    pub unassigned: Vec<Unassigned>,
    /// Warm starts only (some agent has a `route`): the starting plan's costs, measured as
    /// given; the plan returned is never worse by the lexicographic rule (tasks served first).
    pub warm_start: Option<Costs>,
    /// Warm starts only: how the returned plan differs from the starting one.
    pub changes: Option<Changes>,
}

/// A plan's two costs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Costs {
    pub max_cost: f64,
    pub total_cost: f64,
    /// Tasks in no route of that plan.
    pub unrouted: usize,
}

/// The churn a new plan asks of a running operation, against its starting plan.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Changes {
    /// Tasks that were in one agent's route and now are in another's (by index, in task order).
    pub reassigned: Vec<Reassigned>,
    /// Tasks that were in no starting route and now are served.
    pub inserted: Vec<usize>,
    /// Agents that keep at least two of their tasks but visit them in another order.
    pub reordered: Vec<usize>,
}

impl Costs {
    /// The costs of `routes`, over `n` tasks.
    pub fn of(routes: &[Route], n: usize) -> Costs {
        let mut routed = vec![false; n];
        for &t in routes.iter().flat_map(|r| &r.tasks).filter(|&&t| t < n) {
            routed[t] = true;
        }
        Costs {
            max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
            total_cost: routes.iter().map(|r| r.cost).sum(),
            unrouted: routed.iter().filter(|&&r| !r).count(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reassigned {
    pub task: usize,
    pub from: usize,
    pub to: usize,
}

impl Changes {
    /// The changes from `start` (per agent, task indices) to `routes`, for `n` tasks.
    pub fn between(start: &[Vec<usize>], routes: &[Route], n: usize) -> Changes {
        const NONE: usize = usize::MAX;
        let mut before = vec![NONE; n];
        for (g, tour) in start.iter().enumerate() {
            for &t in tour.iter().filter(|&&t| t < n) {
                before[t] = g;
            }
        }
        let mut changes = Changes::default();
        let mut after = vec![NONE; n];
        for r in routes {
            for &t in r.tasks.iter().filter(|&&t| t < n) {
                after[t] = r.agent;
            }
        }
        for t in 0..n {
            match (before[t], after[t]) {
                (NONE, NONE) => {}
                (NONE, _) => changes.inserted.push(t),
                (_, NONE) => {}
                (a, b) if a != b => changes.reassigned.push(Reassigned {
                    task: t,
                    from: a,
                    to: b,
                }),
                _ => {}
            }
        }
        for r in routes {
            let kept: Vec<usize> = r
                .tasks
                .iter()
                .copied()
                .filter(|&t| t < n && before[t] == r.agent)
                .collect();
            let was: Vec<usize> = start
                .get(r.agent)
                .map(|s| {
                    s.iter()
                        .copied()
                        .filter(|&t| t < n && after[t] == r.agent)
                        .collect()
                })
                .unwrap_or_default();
            if kept.len() >= 2 && kept != was {
                changes.reordered.push(r.agent);
            }
        }
        changes.reordered.sort_unstable();
        changes
    }
}

/// Why an evaluated plan is not a valid one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViolationCode {
    /// A task in no route.
    Missing,
    /// A task in more than one place.
    Repeated,
    MaxTasks,
    MaxDistance,
    MaxDuration,
    /// The agent lacks a skill the task needs.
    Skills,
    /// The agent is not in the task's `agents`.
    NotAllowed,
    /// The task is pinned (`agent`) to another agent.
    Pinned,
    /// An unavailable agent has tasks.
    Unavailable,
}

impl ViolationCode {
    pub fn as_str(self) -> &'static str {
        match self {
            ViolationCode::Missing => "missing",
            ViolationCode::Repeated => "repeated",
            ViolationCode::MaxTasks => "max_tasks",
            ViolationCode::MaxDistance => "max_distance",
            ViolationCode::MaxDuration => "max_duration",
            ViolationCode::Skills => "skills",
            ViolationCode::NotAllowed => "not_allowed",
            ViolationCode::Pinned => "pinned",
            ViolationCode::Unavailable => "unavailable",
        }
    }
}

/// One rule an evaluated plan breaks.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    pub code: ViolationCode,
    pub task: Option<usize>,
    pub agent: Option<usize>,
    pub detail: String,
}

/// A given plan measured without solving: its costs and schedule as a `Solution` (routes as
/// given, in agent order), and every rule it breaks.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub solution: Solution,
    pub violations: Vec<Violation>,
}

impl Solution {
    /// The plan returned when a solve is cancelled before its search starts (a stop during an
    /// obstacle table's build): valid, no passes, no bound.
    pub(crate) fn cancelled(
        routes: Vec<Route>,
        unassigned: Vec<Unassigned>,
        elapsed: Duration,
        convergence: Vec<Progress>,
    ) -> Solution {
        Solution {
            max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
            total_cost: routes.iter().map(|r| r.cost).sum(),
            routes,
            passes: 0,
            moves_accepted: 0,
            elapsed,
            stop_reason: StopReason::Cancelled,
            lower_bound: None,
            unassigned,
            convergence,
            warm_start: None,
            changes: None,
        }
    }

    /// `(max_cost − lower_bound) / lower_bound`: a certificate that no plan's makespan is lower
    /// than `max_cost / (1 + gap)`. None without a positive bound.
    pub fn gap(&self) -> Option<f64> {
        crate::progress::control::gap(self.max_cost, self.lower_bound)
    }
}
