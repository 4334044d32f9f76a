//! An independent solution checker. It shares no code with the search: it recomputes every
//! distance from the problem's own data, so a bug in the search's bookkeeping cannot hide here.

use std::fmt;

use crate::metric::obstacles::Obstacles;
use crate::metric::Distance;
use crate::model::problem::{End, Fleet, Place, Problem};
use crate::model::solution::{Route, Solution};

/// Relative tolerance on reported costs; clients recompute them to this precision.
const COST_TOLERANCE: f64 = 1e-9;

/// A reported cost, named as the solution names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    /// The cost of the route at this index of `routes`.
    Route(usize),
    Max,
    Total,
}

impl fmt::Display for Cost {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cost::Route(r) => write!(f, "route {r}: cost"),
            Cost::Max => f.write_str("max_cost"),
            Cost::Total => f.write_str("total_cost"),
        }
    }
}

/// One way a solution fails to be a valid plan with correctly reported costs. Routes are
/// numbered by their index in `routes`, tasks and agents by their index in the problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    NoSuchAgent {
        route: usize,
        agent: usize,
    },
    AgentTwice {
        route: usize,
        agent: usize,
    },
    NoSuchTask {
        route: usize,
        task: usize,
    },
    /// A task served other than exactly once.
    Served {
        task: usize,
        times: u32,
    },
    /// A reported cost that is infinite or NaN: no finite walk has it, so it is never right,
    /// even when the recomputed length overflows too.
    NonFinite {
        cost: Cost,
        value: f64,
    },
    /// A reported cost that differs from the recomputed one by more than the tolerance.
    Mismatch {
        cost: Cost,
        reported: f64,
        actual: f64,
    },
    /// Fleet problems: a route breaks one of its agent's limits (`max_tasks`, `max_distance`,
    /// `max_duration`) or a part of its cost split is missing or wrong (`distance`,
    /// `travel_time`, `service_time`, `detail`).
    Limit {
        route: usize,
        limit: &'static str,
        value: f64,
        max: f64,
    },
    Detail {
        route: usize,
        field: &'static str,
        reported: f64,
        actual: f64,
    },
    /// Fleet problems: the agent lacks a skill the task needs, or is not in its agents list.
    NotEligible {
        route: usize,
        task: usize,
    },
    /// Re-planning: the route does not begin with its agent's locked tasks, in their order.
    Locked {
        route: usize,
        position: usize,
    },
    /// Re-planning: a task pinned to another agent.
    Pinned {
        route: usize,
        task: usize,
    },
    /// Re-planning: an unavailable agent with tasks.
    Unavailable {
        route: usize,
    },
    /// Fleet problems: a schedule entry that does not match the route's visits and times.
    Schedule {
        route: usize,
        stop: usize,
    },
    /// A task listed as unassigned that is not in the problem, or unassigned in a problem
    /// without fleet fields.
    NoSuchUnassigned {
        task: usize,
    },
    /// Obstacle problems: an idle agent with waypoints.
    IdlePath {
        route: usize,
    },
    /// Obstacle problems: the waypoints do not start at the agent's start (its depot unless
    /// set) or do not end at its end (its depot unless set, the last stop on an open end).
    PathEnds {
        route: usize,
    },
    /// Obstacle problems: the waypoints skip a stop or take it out of order.
    MissedStop {
        route: usize,
        stop: [f64; 2],
    },
    /// Obstacle problems: a step of the waypoints passes through an obstacle's interior.
    Crosses {
        route: usize,
        from: [f64; 2],
        to: [f64; 2],
        obstacle: usize,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::NoSuchAgent { route, agent } => {
                write!(f, "route {route}: agent {agent} does not exist")
            }
            Fault::AgentTwice { route, agent } => {
                write!(f, "route {route}: agent {agent} has two routes")
            }
            Fault::NoSuchTask { route, task } => {
                write!(f, "route {route}: task {task} does not exist")
            }
            Fault::Served { task, times } => write!(f, "task {task} is served {times} times"),
            Fault::NonFinite { cost, value } => write!(f, "{cost} is {value}, not a finite number"),
            Fault::Mismatch {
                cost: Cost::Route(r),
                reported,
                actual,
            } => write!(
                f,
                "route {r}: reported cost {reported} but the route is {actual} long"
            ),
            Fault::Mismatch {
                cost: Cost::Max,
                reported,
                actual,
            } => write!(
                f,
                "max_cost is {reported} but the longest route is {actual}"
            ),
            Fault::Mismatch {
                cost: Cost::Total,
                reported,
                actual,
            } => write!(
                f,
                "total_cost is {reported} but the routes add up to {actual}"
            ),
            Fault::Limit {
                route,
                limit,
                value,
                max,
            } => write!(
                f,
                "route {route}: {limit} is {value}, above the agent's {max}"
            ),
            Fault::Detail {
                route,
                field,
                reported,
                actual,
            } => write!(
                f,
                "route {route}: {field} is {reported} but should be {actual}"
            ),
            Fault::NotEligible { route, task } => {
                write!(f, "route {route}: the agent may not serve task {task}")
            }
            Fault::Schedule { route, stop } => {
                write!(f, "route {route}: schedule entry {stop} is wrong")
            }
            Fault::Locked { route, position } => write!(
                f,
                "route {route}: position {position} is not the agent's locked task"
            ),
            Fault::Pinned { route, task } => {
                write!(f, "route {route}: task {task} is pinned to another agent")
            }
            Fault::Unavailable { route } => {
                write!(f, "route {route}: the agent is unavailable but has tasks")
            }
            Fault::NoSuchUnassigned { task } => {
                write!(f, "unassigned task {task} cannot be listed")
            }
            Fault::IdlePath { route } => write!(f, "route {route}: an idle agent has a path"),
            Fault::PathEnds { route } => write!(
                f,
                "route {route}: the path does not start at the agent's start and end at its end"
            ),
            Fault::MissedStop { route, stop } => write!(
                f,
                "route {route}: the path misses the stop {stop:?} (or takes it out of order)"
            ),
            Fault::Crosses {
                route,
                from,
                to,
                obstacle,
            } => write!(
                f,
                "route {route}: the step {from:?} → {to:?} crosses obstacle {obstacle}"
            ),
        }
    }
}

/// Returns every way `solution` fails to be a valid plan for `problem` with correctly reported
/// costs; an empty list means it is valid.
pub fn check(problem: &Problem, solution: &Solution) -> Vec<Fault> {
    let mut faults = Vec::new();
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let mut served = vec![0u32; n];
    let mut agent_seen = vec![false; k];
    let mut max = 0.0f64;
    let mut total = 0.0;
    for (ri, route) in solution.routes.iter().enumerate() {
        if route.agent >= k {
            faults.push(Fault::NoSuchAgent {
                route: ri,
                agent: route.agent,
            });
            continue;
        }
        if std::mem::replace(&mut agent_seen[route.agent], true) {
            faults.push(Fault::AgentTwice {
                route: ri,
                agent: route.agent,
            });
        }
        let mut ok = true;
        for &t in &route.tasks {
            if t >= n {
                faults.push(Fault::NoSuchTask { route: ri, task: t });
                ok = false;
            } else {
                served[t] += 1;
            }
        }
        if !ok {
            continue;
        }
        // A warm start and agents out alone are solved as today's problem and measured as one.
        let search = problem.fleet().filter(|f| f.needs_search());
        let out = problem
            .fleet()
            .is_some_and(|f| !f.agents[route.agent].available);
        if search.is_none() && out && !route.tasks.is_empty() {
            faults.push(Fault::Unavailable { route: ri });
        }
        let cost = match (problem.distance(), search) {
            (_, Some(fleet)) => {
                let (cost, found) = fleet_faults(problem, fleet, ri, route);
                faults.extend(found);
                cost
            }
            (Distance::Obstacles(o), None) => {
                let depot = problem.agents()[route.agent].depot;
                let stops: Vec<[f64; 2]> = route
                    .tasks
                    .iter()
                    .map(|&t| problem.tasks()[t].location)
                    .collect();
                let (found, _) = path_faults(o, ri, depot, Some(depot), &stops, &route.path);
                faults.extend(found);
                length(&route.path)
            }
            (_, None) => closed_walk_length(problem, route.agent, &route.tasks),
        };
        faults.extend(cost_fault(Cost::Route(ri), route.cost, cost));
        max = max.max(cost);
        total += cost;
    }
    for u in &solution.unassigned {
        if u.task >= n || problem.fleet().is_none_or(|f| !f.needs_search()) {
            faults.push(Fault::NoSuchUnassigned { task: u.task });
        } else {
            served[u.task] += 1;
        }
    }
    for (t, &times) in served.iter().enumerate() {
        if times != 1 {
            faults.push(Fault::Served { task: t, times });
        }
    }
    faults.extend(cost_fault(Cost::Max, solution.max_cost, max));
    faults.extend(cost_fault(Cost::Total, solution.total_cost, total));
    faults
}

/// What is wrong with a reported cost against the recomputed one, if anything.
fn cost_fault(cost: Cost, reported: f64, actual: f64) -> Option<Fault> {
    if !reported.is_finite() {
        Some(Fault::NonFinite {
            cost,
            value: reported,
        })
    } else if !close(reported, actual) {
        Some(Fault::Mismatch {
            cost,
            reported,
            actual,
        })
    } else {
        None
    }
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

/// A place a fleet route passes: a point, or a matrix row.
#[derive(Clone, Copy, PartialEq)]
enum Spot {
    Point([f64; 2]),
    Row(usize),
}

/// A fleet route's duration recomputed from the problem alone, with every fault of its limits,
/// eligibility, cost split and schedule.
fn fleet_faults(problem: &Problem, fleet: &Fleet, ri: usize, route: &Route) -> (f64, Vec<Fault>) {
    let mut faults = Vec::new();
    let k = problem.agents().len();
    let g = route.agent;
    let spec = &fleet.agents[g];
    let matrix = match problem.distance() {
        Distance::Matrix(m) => Some(m),
        _ => None,
    };
    let node = |i: usize| match matrix {
        Some(_) => Spot::Row(i),
        None if i < k => Spot::Point(problem.agents()[i].depot),
        None => Spot::Point(problem.tasks()[i - k].location),
    };
    let place = |p: Place| match p {
        Place::Point(q) => Spot::Point(q),
        Place::Row(r) => Spot::Row(r),
    };
    let hop = |a: Spot, b: Spot| -> f64 {
        match (a, b, matrix) {
            (Spot::Row(x), Spot::Row(y), Some(m)) => m.get(x, y),
            (Spot::Point(p), Spot::Point(q), None) => match problem.distance() {
                Distance::Geographic => great_circle(p, q),
                _ => (p[0] - q[0]).hypot(p[1] - q[1]),
            },
            _ => f64::NAN,
        }
    };
    let start = spec.start.map_or(node(g), place);
    let end = match spec.end {
        End::Depot => Some(node(g)),
        End::Open => None,
        End::At(p) => Some(place(p)),
    };
    // Each leg's distance: start → first task, …, last task → end (0 when there is none).
    let legs: Vec<f64> = match problem.distance() {
        // The path's own lengths between the stops: what the agent flies.
        Distance::Obstacles(o) => {
            let point = |s: Spot| match s {
                Spot::Point(p) => p,
                Spot::Row(_) => [f64::NAN; 2],
            };
            let stops: Vec<[f64; 2]> = route.tasks.iter().map(|&t| point(node(k + t))).collect();
            // An unavailable agent goes nowhere.
            let end = end.filter(|_| spec.available).map(point);
            let (found, reach) = path_faults(o, ri, point(start), end, &stops, &route.path);
            faults.extend(found);
            let mut at = 0.0;
            let mut legs: Vec<f64> = reach
                .iter()
                .map(|&r| {
                    let leg = r - at;
                    at = r;
                    leg
                })
                .collect();
            legs.push(length(&route.path) - at);
            legs
        }
        _ => {
            let mut legs = Vec::with_capacity(route.tasks.len() + 1);
            let mut at = start;
            for &t in &route.tasks {
                let here = node(k + t);
                legs.push(hop(at, here));
                at = here;
            }
            legs.push(match end {
                Some(e) if !route.tasks.is_empty() => hop(at, e),
                // An unavailable agent is out of the operation: its empty route costs nothing.
                Some(e) if e != start && spec.available => hop(start, e),
                _ => 0.0,
            });
            legs
        }
    };
    let mut distance = 0.0;
    let mut time = 0.0;
    let mut service = 0.0;
    let schedule = route
        .detail
        .as_ref()
        .map(|d| &d.schedule[..])
        .unwrap_or(&[]);
    if route.detail.is_some() && schedule.len() != route.tasks.len() {
        faults.push(Fault::Schedule {
            route: ri,
            stop: schedule.len().min(route.tasks.len()),
        });
    }
    if !spec.available && !route.tasks.is_empty() {
        faults.push(Fault::Unavailable { route: ri });
    }
    let locked = spec.route.as_deref().unwrap_or(&[]);
    for (p, t) in locked.iter().take(spec.locked).enumerate() {
        if route.tasks.get(p) != Some(t) {
            faults.push(Fault::Locked {
                route: ri,
                position: p,
            });
        }
    }
    for (i, &t) in route.tasks.iter().enumerate() {
        let task = &fleet.tasks[t];
        if task.agent.is_some_and(|h| h != g) {
            faults.push(Fault::Pinned { route: ri, task: t });
        }
        if task.agents.as_ref().is_some_and(|l| !l.contains(&g))
            || !task.skills.iter().all(|s| spec.skills.contains(s))
        {
            faults.push(Fault::NotEligible { route: ri, task: t });
        }
        let leg = legs[i];
        distance += leg;
        time += leg / spec.speed;
        let arrival = time;
        let serve = task.service * spec.service_factor;
        service += serve;
        time += serve;
        if let Some(stop) = schedule.get(i) {
            if stop.task != t || !close(stop.arrival, arrival) || !close(stop.departure, time) {
                faults.push(Fault::Schedule { route: ri, stop: i });
            }
        }
    }
    distance += legs[route.tasks.len()];
    let travel = distance / spec.speed;
    let cost = travel + service;
    match &route.detail {
        None => faults.push(Fault::Detail {
            route: ri,
            field: "detail",
            reported: f64::NAN,
            actual: cost,
        }),
        Some(d) => {
            for (field, reported, actual) in [
                ("distance", d.distance, distance),
                ("travel_time", d.travel_time, travel),
                ("service_time", d.service_time, service),
            ] {
                if !close(reported, actual) {
                    faults.push(Fault::Detail {
                        route: ri,
                        field,
                        reported,
                        actual,
                    });
                }
            }
        }
    }
    let over = |value: f64, max: f64| value > max + COST_TOLERANCE * max.abs().max(1.0);
    if let Some(max) = spec.max_tasks {
        if route.tasks.len() > max {
            faults.push(Fault::Limit {
                route: ri,
                limit: "max_tasks",
                value: route.tasks.len() as f64,
                max: max as f64,
            });
        }
    }
    for (limit, value, max) in [
        ("max_distance", distance, spec.max_distance),
        ("max_duration", cost, spec.max_duration),
    ] {
        if let Some(max) = max {
            if over(value, max) {
                faults.push(Fault::Limit {
                    route: ri,
                    limit,
                    value,
                    max,
                });
            }
        }
    }
    (cost, faults)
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

/// What is wrong with an obstacle route's path: it must begin at `start`, pass through the
/// `stops` in order, finish at `end` (at the last stop when `None`), and keep out of every
/// polygon's interior; a route with no stop whose end is its start, or that has no end, has no
/// path at all. Also the path's length up to each stop (NaN for a stop it misses).
fn path_faults(
    o: &Obstacles,
    route: usize,
    start: [f64; 2],
    end: Option<[f64; 2]>,
    stops: &[[f64; 2]],
    path: &[[f64; 2]],
) -> (Vec<Fault>, Vec<f64>) {
    let mut reach = vec![f64::NAN; stops.len()];
    if stops.is_empty() && end.is_none_or(|e| e == start) {
        return match path.is_empty() {
            true => (Vec::new(), reach),
            false => (vec![Fault::IdlePath { route }], reach),
        };
    }
    let mut faults = Vec::new();
    let finish = end.or(stops.last().copied());
    if path.first() != Some(&start) || path.last() != finish.as_ref() {
        faults.push(Fault::PathEnds { route });
    }
    let mut next = 0;
    let mut walked = 0.0;
    for w in path.windows(2) {
        walked += segment(w[0], w[1]);
        if stops.get(next) == Some(&w[1]) {
            reach[next] = walked;
            next += 1;
        }
    }
    if let Some(&stop) = stops.get(next) {
        faults.push(Fault::MissedStop { route, stop });
    }
    let polygons: Vec<&[[f64; 2]]> = o.polygons().iter().map(|p| &p.vertices[..]).collect();
    for w in path.windows(2) {
        if let Some(j) = polygons.iter().position(|poly| enters(poly, w[0], w[1])) {
            faults.push(Fault::Crosses {
                route,
                from: w[0],
                to: w[1],
                obstacle: j,
            });
        }
    }
    (faults, reach)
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

/// The length of a path of waypoints.
fn length(path: &[[f64; 2]]) -> f64 {
    path.windows(2).map(|w| segment(w[0], w[1])).sum()
}

/// Whether two lengths agree to the tolerance; never for a non-finite one, since the relative
/// tolerance of an infinity is infinite and would accept anything.
fn close(a: f64, b: f64) -> bool {
    a.is_finite()
        && b.is_finite()
        && (a - b).abs() <= COST_TOLERANCE * a.abs().max(b.abs()).max(1e-300)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::problem::{Agent, Task};
    use crate::{solve, Options, Silent, StopSignal};

    /// One agent at the origin and tasks at the corners of a square of half-side `c`.
    fn square(c: f64) -> Problem {
        let tasks = [[c, c], [-c, c], [c, -c], [-c, -c]]
            .into_iter()
            .enumerate()
            .map(|(i, location)| Task {
                id: format!("t{i}"),
                location,
            })
            .collect();
        let agent = Agent {
            id: "a".into(),
            depot: [0.0, 0.0],
        };
        Problem::new(vec![agent], tasks, Distance::Euclidean).unwrap()
    }

    fn solved(problem: &Problem) -> Solution {
        solve(
            problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        )
    }

    #[test]
    fn a_solution_with_correct_costs_passes() {
        let p = square(1.0);
        assert_eq!(check(&p, &solved(&p)), Vec::new());
    }

    #[test]
    fn a_reported_infinite_or_nan_cost_is_a_fault() {
        let p = square(1.0);
        let good = solved(&p);
        let mut bad = good.clone();
        bad.routes[0].cost = f64::INFINITY;
        bad.max_cost = f64::INFINITY;
        bad.total_cost = f64::NAN;
        let faults = check(&p, &bad);
        assert!(faults.contains(&Fault::NonFinite {
            cost: Cost::Route(0),
            value: f64::INFINITY
        }));
        assert!(faults.contains(&Fault::NonFinite {
            cost: Cost::Max,
            value: f64::INFINITY
        }));
        assert!(faults
            .iter()
            .any(|f| matches!(f, Fault::NonFinite { cost: Cost::Total, value } if value.is_nan())));
        assert_eq!(faults.len(), 3, "{faults:?}");
        assert_eq!(
            faults[1].to_string(),
            "max_cost is inf, not a finite number"
        );
    }

    /// Coordinates near 1e300 overflow the solver's squared distances, but not the checker's
    /// `hypot`: an infinite reported cost against a finite length once passed, since the
    /// relative tolerance of an infinity is infinite.
    #[test]
    fn a_huge_coordinate_plan_with_infinite_costs_fails() {
        let p = square(1e300);
        let s = solved(&p);
        let faults = check(&p, &s);
        assert!(
            s.max_cost.is_finite()
                || faults.iter().any(|f| matches!(
                    f,
                    Fault::NonFinite {
                        cost: Cost::Max,
                        ..
                    }
                )),
            "{} passed: {faults:?}",
            s.max_cost
        );
        let mut bad = s.clone();
        bad.routes[0].cost = f64::INFINITY;
        assert!(check(&p, &bad).iter().any(|f| matches!(
            f,
            Fault::NonFinite {
                cost: Cost::Route(0),
                ..
            }
        )));
    }

    #[test]
    fn lengths_that_are_not_finite_are_never_close() {
        assert!(close(1.0, 1.0 + 1e-12));
        assert!(!close(f64::INFINITY, 1e301));
        assert!(!close(f64::INFINITY, f64::INFINITY));
        assert!(!close(f64::NAN, f64::NAN));
    }
}
