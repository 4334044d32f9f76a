//! An obstacle problem end to end: the shortest-path table (its own progress phase), the
//! pipeline on it, then the waypoints of the final routes' legs.

use super::{Obstacles, Paths};
use crate::metric::euclidean;
use crate::model::problem::Problem;
use crate::model::solution::{Route, Solution};
use crate::options::Options;
use crate::pipeline::{self, Space};
use crate::progress::control::RunControl;

/// Solves an obstacle problem: `solve`'s arm for `Distance::Obstacles`.
pub fn solve(o: &Obstacles, problem: &Problem, options: &Options, watch: RunControl) -> Solution {
    let mut watch = watch;
    let nodes = problem.nodes();
    watch.building(0, nodes);
    let paths = Paths::new(o, problem.points());
    let stop = watch.stop_signal();
    let table = paths.table(&|| stop.is_stopped(), &mut |rows| {
        watch.building(rows, nodes)
    });
    let Some(table) = table else {
        return unbuilt(problem, paths.exact(), watch);
    };
    // Exact shortest paths obey the triangle inequality; grid lengths need not.
    let space = match o.resolution() {
        None => Space::Paths,
        Some(_) => Space::Abstract,
    };
    let mut solution = pipeline::run(&table, problem, options, watch, space);
    let reconstructing = std::time::Instant::now();
    let k = problem.agents().len();
    let walks: Vec<Vec<usize>> = solution
        .routes
        .iter()
        .map(|r| walk(r.agent, &r.tasks, k))
        .collect();
    for (route, path) in solution.routes.iter_mut().zip(paths.walks(&walks)) {
        route.path = path;
    }
    solution.elapsed += reconstructing.elapsed();
    solution
}

/// The routes of `plan` (per agent, task indices) with their waypoints, each costing the
/// length of its walk: what `evaluate` returns for an obstacle problem.
pub(crate) fn measure(o: &Obstacles, problem: &Problem, plan: &[Vec<usize>]) -> Vec<Route> {
    let k = problem.agents().len();
    let walks: Vec<Vec<usize>> = plan
        .iter()
        .enumerate()
        .map(|(g, r)| walk(g, r, k))
        .collect();
    let paths = Paths::new(o, problem.points()).walks(&walks);
    plan.iter()
        .zip(paths)
        .enumerate()
        .map(|(g, (r, path))| Route {
            agent: g,
            tasks: r.clone(),
            cost: path.windows(2).map(|s| euclidean(s[0], s[1])).sum(),
            path,
            detail: None,
        })
        .collect()
}

/// The node numbers of a route's closed walk; empty for an idle agent.
fn walk(agent: usize, tasks: &[usize], k: usize) -> Vec<usize> {
    if tasks.is_empty() {
        return Vec::new();
    }
    let mut w = vec![agent];
    w.extend(tasks.iter().map(|t| k + t));
    w.push(agent);
    w
}

/// The answer to a stop during the table build: a valid plan, not a good one (every task on
/// the first agent, in input order), its legs found by the exact method (fast, unlike a grid).
fn unbuilt(problem: &Problem, paths: Paths, watch: RunControl) -> Solution {
    let (k, n) = (problem.agents().len(), problem.tasks().len());
    let mut routes: Vec<Route> = (0..k).map(Route::idle).collect();
    let tasks: Vec<usize> = (0..n).collect();
    let w = walk(0, &tasks, k);
    routes[0].path = paths.walks(&[w]).remove(0);
    let cost = routes[0]
        .path
        .windows(2)
        .map(|s| euclidean(s[0], s[1]))
        .sum();
    routes[0].tasks = tasks;
    routes[0].cost = cost;
    Solution::cancelled(routes, Vec::new(), watch.elapsed(), watch.into_curve())
}
