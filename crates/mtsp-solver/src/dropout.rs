//! Agents out of the operation (`available: false`) on an otherwise plain problem: the plan is
//! today's problem over the agents still available, solved by the main pipeline (parallel,
//! and the strongest search), then mapped back with an empty, free route for each agent out.
//!
//! This is what a re-plan after a drone drops out is, so it must not cost the quality of the
//! fleet search, which the other fleet fields need.

use std::sync::Arc;

use crate::metric::{Distance, Matrix};
use crate::model::problem::{AgentSpec, Fleet, Problem, TaskSpec};
use crate::model::solution::{Changes, Route, Solution};
use crate::options::Options;
use crate::progress::control::RunControl;

/// Solves `problem`, whose fleet holds only warm routes and availability with at least one
/// agent available, over its available agents.
pub(crate) fn solve(
    problem: &Problem,
    fleet: &Fleet,
    options: &Options,
    watch: RunControl,
) -> Solution {
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let keep: Vec<usize> = (0..k).filter(|&g| fleet.agents[g].available).collect();
    let agents = keep.iter().map(|&g| problem.agents()[g].clone()).collect();
    let distance = match problem.distance() {
        Distance::Matrix(m) => {
            let nodes: Vec<usize> = keep.iter().copied().chain(k..k + n).collect();
            let rows = nodes
                .iter()
                .map(|&a| nodes.iter().map(|&b| m.get(a, b)).collect())
                .collect();
            Distance::Matrix(Arc::new(
                Matrix::from_rows(rows).expect("a sub-matrix of a valid matrix is valid"),
            ))
        }
        d => d.clone(),
    };
    let given = fleet.warm_routes();
    let warm = fleet.is_warm().then(|| Fleet {
        agents: keep
            .iter()
            .map(|&g| AgentSpec {
                route: Some(given[g].clone()),
                ..AgentSpec::default()
            })
            .collect(),
        tasks: vec![TaskSpec::default(); n],
    });
    let sub = Problem::with_fleet(agents, problem.tasks().to_vec(), distance, warm)
        .expect("a sub-problem of a valid problem is valid");
    let mut solution = crate::solve_plain(&sub, options, watch);
    let mut routes: Vec<Route> = (0..k).map(Route::idle).collect();
    for mut r in std::mem::take(&mut solution.routes) {
        r.agent = keep[r.agent];
        let g = r.agent;
        routes[g] = r;
    }
    solution.routes = routes;
    if let Some(c) = &mut solution.changes {
        // Against the whole starting plan: the tasks of the agents out are reassigned.
        *c = Changes::between(&given, &solution.routes, n);
    }
    // `warm_start` needs no change: the agents out were not in the sub-problem, so their tasks
    // already count as unrouted, and they add no cost.
    solution
}
