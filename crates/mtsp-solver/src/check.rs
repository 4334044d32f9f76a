//! An independent solution checker. It shares no code with the search: it recomputes every
//! distance from the problem's own data, so a bug in the search's bookkeeping cannot hide here.

use crate::metric::Distance;
use crate::model::problem::Problem;
use crate::model::solution::Solution;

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
        let cost = match problem.distance() {
            Distance::Obstacles(o) => {
                let polygons: Vec<&[[f64; 2]]> =
                    o.polygons().iter().map(|p| &p.vertices[..]).collect();
                let faults =
                    path_faults(problem, &polygons, route.agent, &route.tasks, &route.path);
                errors.extend(faults.into_iter().map(|f| format!("route {ri}: {f}")));
                route.path.windows(2).map(|w| segment(w[0], w[1])).sum()
            }
            _ => closed_walk_length(problem, route.agent, &route.tasks),
        };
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
            Distance::Obstacles(_) => unreachable!("obstacle routes are measured by their path"),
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

/// What is wrong with an obstacle route's path: it must start and end at the depot, pass
/// through the tasks in order, and keep out of every polygon's interior.
fn path_faults(
    problem: &Problem,
    polygons: &[&[[f64; 2]]],
    agent: usize,
    tasks: &[usize],
    path: &[[f64; 2]],
) -> Vec<String> {
    if tasks.is_empty() {
        return match path.is_empty() {
            true => Vec::new(),
            false => vec!["an idle agent has a path".into()],
        };
    }
    let depot = problem.agents()[agent].depot;
    let mut faults = Vec::new();
    if path.first() != Some(&depot) || path.last() != Some(&depot) {
        faults.push("the path does not start and end at the depot".into());
    }
    let mut stops = tasks.iter().map(|&t| problem.tasks()[t].location);
    let mut want = stops.next();
    for &w in &path[1..] {
        if Some(w) == want {
            want = stops.next();
        }
    }
    if let Some(missed) = want {
        faults.push(format!(
            "the path misses the stop {missed:?} (or takes it out of order)"
        ));
    }
    for w in path.windows(2) {
        if let Some(j) = polygons.iter().position(|poly| enters(poly, w[0], w[1])) {
            faults.push(format!(
                "the step {:?} → {:?} crosses obstacle {j}",
                w[0], w[1]
            ));
        }
    }
    faults
}

/// Whether the segment `p`–`q` passes through the interior of `poly`: cut it wherever it meets
/// the boundary and look at the middle of every piece. Grazing within 1e-9 of the boundary is
/// forgiven, since a path along an edge is allowed.
fn enters(poly: &[[f64; 2]], p: [f64; 2], q: [f64; 2]) -> bool {
    let d = [q[0] - p[0], q[1] - p[1]];
    let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
    let mut cuts = vec![0.0, 1.0];
    let m = poly.len();
    for i in 0..m {
        let (a, b) = (poly[i], poly[(i + 1) % m]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let ap = [a[0] - p[0], a[1] - p[1]];
        let den = cross(d, e);
        if den != 0.0 {
            let (t, u) = (cross(ap, e) / den, cross(ap, d) / den);
            if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                cuts.push(t);
            }
        } else {
            let dd = d[0] * d[0] + d[1] * d[1];
            if dd > 0.0 {
                for c in [a, b] {
                    let t = ((c[0] - p[0]) * d[0] + (c[1] - p[1]) * d[1]) / dd;
                    if (0.0..=1.0).contains(&t) {
                        cuts.push(t);
                    }
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    let scale = poly
        .iter()
        .flatten()
        .fold(p[0].abs().max(q[0].abs()), |s, c| s.max(c.abs()))
        .max(1.0);
    cuts.windows(2).any(|w| {
        let t = (w[0] + w[1]) / 2.0;
        let x = [p[0] + t * d[0], p[1] + t * d[1]];
        w[1] > w[0] && winding(poly, x) != 0 && boundary_distance(poly, x) > 1e-9 * scale
    })
}

/// The winding number of `poly` around `x`.
fn winding(poly: &[[f64; 2]], x: [f64; 2]) -> i32 {
    let m = poly.len();
    let mut w = 0;
    for i in 0..m {
        let (a, b) = (poly[i], poly[(i + 1) % m]);
        let side = (b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0]);
        if a[1] <= x[1] && b[1] > x[1] && side > 0.0 {
            w += 1;
        } else if a[1] > x[1] && b[1] <= x[1] && side < 0.0 {
            w -= 1;
        }
    }
    w
}

fn boundary_distance(poly: &[[f64; 2]], x: [f64; 2]) -> f64 {
    let m = poly.len();
    (0..m)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % m]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let ee = e[0] * e[0] + e[1] * e[1];
            let t = (((x[0] - a[0]) * e[0] + (x[1] - a[1]) * e[1]) / ee).clamp(0.0, 1.0);
            segment(x, [a[0] + t * e[0], a[1] + t * e[1]])
        })
        .fold(f64::INFINITY, f64::min)
}

fn segment(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= COST_TOLERANCE * a.abs().max(b.abs()).max(1e-300)
}
