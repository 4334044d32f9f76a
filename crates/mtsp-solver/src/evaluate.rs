//! A given plan measured without solving: what a dispatcher uses to price a manual edit.
//!
//! The routes are measured exactly as the solver's routes are (the same summation order, so an
//! evaluated plan that the solver could have returned has the same costs), and every rule the
//! plan breaks is listed as a `Violation` rather than refused: the caller wants to know what is
//! wrong with an edit, not to have it corrected.

use std::time::Instant;

use crate::fleet::{with_setting, Geometry, OnSetting, Setting};
use crate::metric::obstacles::Paths;
use crate::metric::Table;
use crate::metric::{Distance, Metric};
use crate::model::problem::{Fleet, Problem};
use crate::model::solution::{Evaluation, Route, Solution, Violation, ViolationCode};
use crate::progress::StopReason;

/// Measures `plan` (per agent, task indices in visiting order; missing agents are idle, task
/// indices past the last task are ignored) on `problem`, and lists what it breaks: tasks
/// missing or repeated, limits exceeded, skills missing, allowed agents and pins broken, tasks
/// on unavailable agents. A `route` in the problem's fleet fields is ignored: `plan` is the
/// whole plan.
pub fn evaluate(problem: &Problem, plan: &[Vec<usize>]) -> Evaluation {
    let started = Instant::now();
    let (k, n) = (problem.agents().len(), problem.tasks().len());
    let plan: Vec<Vec<usize>> = (0..k)
        .map(|g| {
            plan.get(g)
                .map(|r| r.iter().copied().filter(|&t| t < n).collect())
                .unwrap_or_default()
        })
        .collect();
    let today = problem.fleet().is_none_or(|f| f.is_plain());
    let routes = match problem.distance() {
        // Without fleet fields an obstacle route is a closed walk costing its length, as the
        // main pipeline measures it.
        Distance::Obstacles(o) if today => {
            crate::metric::obstacles::solve::measure(o, problem, &plan)
        }
        _ => {
            let mut fleet = problem.fleet().cloned().unwrap_or_else(|| Fleet {
                agents: vec![Default::default(); k],
                tasks: vec![Default::default(); n],
            });
            for a in &mut fleet.agents {
                a.route = None;
                a.locked = 0;
            }
            let mut routes = with_setting(
                problem,
                &fleet,
                Measure {
                    plan: &plan,
                    grid: matches!(problem.distance(), Distance::Obstacles(o) if o.resolution().is_some()),
                },
            );
            if today {
                for r in &mut routes {
                    r.detail = None;
                }
            }
            routes
        }
    };
    let violations = violations(problem, &routes);
    let solution = Solution {
        max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
        total_cost: routes.iter().map(|r| r.cost).sum(),
        routes,
        passes: 0,
        moves_accepted: 0,
        elapsed: started.elapsed(),
        stop_reason: StopReason::Converged,
        convergence: Vec::new(),
        lower_bound: None,
        unassigned: Vec::new(),
        warm_start: None,
        changes: None,
    };
    Evaluation {
        solution,
        violations,
    }
}

/// Measures a plan; `grid`: an obstacle problem with a grid resolution, whose routes are
/// measured in grid lengths, as its solve measures them.
struct Measure<'p> {
    plan: &'p [Vec<usize>],
    grid: bool,
}

impl OnSetting for Measure<'_> {
    type Out = Vec<Route>;

    fn run<M: Metric>(self, s: &Setting<M>, geometry: Geometry) -> Vec<Route> {
        let mut routes: Vec<Route> = self
            .plan
            .iter()
            .enumerate()
            .map(|(g, r)| {
                let nodes: Vec<u32> = r.iter().map(|&t| (s.k + t) as u32).collect();
                s.route(g, &nodes)
            })
            .collect();
        s.trace(&mut routes, geometry);
        routes
    }

    /// A plan's legs are few: with exact paths each is found on its own, never a whole table.
    /// Grid lengths come from the table, the same numbers a solve measures with.
    fn tabulate(&mut self, paths: &Paths) -> Option<Table> {
        match self.grid {
            true => paths.table(&|| false, &mut |_| false),
            false => None,
        }
    }
}

/// Every rule `routes` break, read from the problem's own fields (not the search's tables).
fn violations(problem: &Problem, routes: &[Route]) -> Vec<Violation> {
    let n = problem.tasks().len();
    let id = |t: usize| &problem.tasks()[t].id;
    let mut out = Vec::new();
    let mut seen: Vec<Option<usize>> = vec![None; n];
    for r in routes {
        for &t in &r.tasks {
            match seen[t] {
                Some(h) => out.push(Violation {
                    code: ViolationCode::Repeated,
                    task: Some(t),
                    agent: Some(r.agent),
                    detail: format!("task {:?} is also in the route of agents[{h}]", id(t)),
                }),
                None => seen[t] = Some(r.agent),
            }
        }
    }
    for (t, s) in seen.iter().enumerate() {
        if s.is_none() {
            out.push(Violation {
                code: ViolationCode::Missing,
                task: Some(t),
                agent: None,
                detail: format!("task {:?} is in no route", id(t)),
            });
        }
    }
    let Some(fleet) = problem.fleet() else {
        return out;
    };
    for r in routes {
        let g = r.agent;
        let spec = &fleet.agents[g];
        let mut push = |code, task, detail: String| {
            out.push(Violation {
                code,
                task,
                agent: Some(g),
                detail,
            })
        };
        if !spec.available && !r.tasks.is_empty() {
            push(
                ViolationCode::Unavailable,
                None,
                format!("the agent is unavailable but has {} tasks", r.tasks.len()),
            );
        }
        for &t in &r.tasks {
            let task = &fleet.tasks[t];
            if task.agent.is_some_and(|h| h != g) {
                push(
                    ViolationCode::Pinned,
                    Some(t),
                    format!(
                        "task {:?} is pinned to agents[{}]",
                        id(t),
                        task.agent.unwrap_or(g)
                    ),
                );
            }
            if task.agents.as_ref().is_some_and(|l| !l.contains(&g)) {
                push(
                    ViolationCode::NotAllowed,
                    Some(t),
                    format!("the agent is not in the agents of task {:?}", id(t)),
                );
            }
            if let Some(skill) = task.skills.iter().find(|s| !spec.skills.contains(s)) {
                push(
                    ViolationCode::Skills,
                    Some(t),
                    format!("the agent lacks skill {skill:?} of task {:?}", id(t)),
                );
            }
        }
        if let Some(max) = spec.max_tasks.filter(|&m| r.tasks.len() > m) {
            push(
                ViolationCode::MaxTasks,
                None,
                format!("{} tasks, above max_tasks {max}", r.tasks.len()),
            );
        }
        let distance = r.detail.as_ref().map_or(r.cost, |d| d.distance);
        if let Some(max) = spec.max_distance.filter(|&m| distance > m) {
            push(
                ViolationCode::MaxDistance,
                None,
                format!("distance {distance}, above max_distance {max}"),
            );
        }
        if let Some(max) = spec.max_duration.filter(|&m| r.cost > m) {
            push(
                ViolationCode::MaxDuration,
                None,
                format!("duration {}, above max_duration {max}", r.cost),
            );
        }
    }
    out
}
