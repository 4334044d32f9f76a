//! An independent solution checker. It shares no code with the search: it recomputes every
//! distance from the problem's own data, so a bug in the search's bookkeeping cannot hide here.

use super::distance::Distance;
use super::problem::Problem;
use super::solution::Solution;

/// Relative tolerance on reported costs; clients recompute them to this precision.
const COST_TOLERANCE: f64 = 1e-9;

/// Returns every way `solution` fails to be a valid plan for `problem` with correctly reported
/// costs; an empty list means it is valid.
pub fn check(problem: &Problem, solution: &Solution) -> Vec<String> {
    let mut errors = Vec::new();
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let mut served = vec![0u32; n];
    let mut agent_seen = vec![false; k];
    let mut max = 0.0f64;
    let mut total = 0.0;
    for (ri, route) in solution.routes.iter().enumerate() {
        if route.agent >= k {
            errors.push(format!("route {ri}: agent {} does not exist", route.agent));
            continue;
        }
        if std::mem::replace(&mut agent_seen[route.agent], true) {
            errors.push(format!("route {ri}: agent {} has two routes", route.agent));
        }
        let mut ok = true;
        for &t in &route.tasks {
            if t >= n {
                errors.push(format!("route {ri}: task {t} does not exist"));
                ok = false;
            } else {
                served[t] += 1;
            }
        }
        if !ok {
            continue;
        }
        let cost = closed_walk_length(problem, route.agent, &route.tasks);
        if !close(cost, route.cost) {
            errors.push(format!(
                "route {ri}: reported cost {} but the route is {cost} long",
                route.cost
            ));
        }
        max = max.max(cost);
        total += cost;
    }
    for (t, &times) in served.iter().enumerate() {
        if times != 1 {
            errors.push(format!("task {t} is served {times} times"));
        }
    }
    if !close(max, solution.max_cost) {
        errors.push(format!(
            "max_cost is {} but the longest route is {max}",
            solution.max_cost
        ));
    }
    if !close(total, solution.total_cost) {
        errors.push(format!(
            "total_cost is {} but the routes add up to {total}",
            solution.total_cost
        ));
    }
    errors
}

/// The length of the walk from `agent`'s depot through `tasks` and back to the depot.
fn closed_walk_length(problem: &Problem, agent: usize, tasks: &[usize]) -> f64 {
    if tasks.is_empty() {
        return 0.0;
    }
    let k = problem.agents().len();
    let p = |i: usize| {
        if i < k {
            problem.agents()[i].depot
        } else {
            problem.tasks()[i - k].location
        }
    };
    let hop = |a: usize, b: usize| -> f64 {
        match problem.distance() {
            Distance::Matrix(m) => m.get(a, b),
            Distance::Euclidean => {
                let (pa, pb) = (p(a), p(b));
                (pa[0] - pb[0]).hypot(pa[1] - pb[1])
            }
            Distance::Geographic => great_circle(p(a), p(b)),
        }
    };
    let mut length = 0.0;
    let mut at = agent;
    for &t in tasks {
        length += hop(at, k + t);
        at = k + t;
    }
    length + hop(at, agent)
}

/// The haversine distance in metres between `[longitude, latitude]` points in degrees, on the
/// IUGG mean-radius sphere, written out here rather than shared with the search.
fn great_circle(a: [f64; 2], b: [f64; 2]) -> f64 {
    const R: f64 = 6_371_008.8;
    let (la1, la2) = (a[1].to_radians(), b[1].to_radians());
    let dlat = la2 - la1;
    let dlon = (b[0] - a[0]).to_radians();
    let h = (dlat / 2.0).sin().powi(2) + la1.cos() * la2.cos() * (dlon / 2.0).sin().powi(2);
    2.0 * R * h.min(1.0).sqrt().asin()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= COST_TOLERANCE * a.abs().max(b.abs()).max(1e-300)
}
