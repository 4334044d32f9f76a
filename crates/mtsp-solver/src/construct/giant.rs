//! Plans for agents that share one depot, as giant tours cut into trips.
//!
//! With one depot a plan is a giant tour cut into pieces, so a good single tour split exactly
//! (`split`) is a good start: far better than the nearest-depot partition, which with one depot
//! hands every task to one agent. Later, the routes of a plan chained nearest end to nearest
//! start form a giant order in which neighbouring routes sit side by side; splitting it again can
//! move a cut anywhere, handing the tail of one route to the next. Cutting at the old boundaries
//! is one of the splits weighed, so the makespan found is never above the plan's.

use crate::construct::greedy_edge::greedy_tour;
use crate::construct::split::split;
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::plan::objective::Objective;
use crate::tour::local::{Seeds, TourOpt};
use crate::tour::three_opt::ThreeOpt;

/// Whether every agent starts from the same place, which is when a split is a plan.
///
/// The same place means the same distances: a trip priced from depot 0 must cost the same for
/// whichever agent drives it. Where the metric is computed from the coordinates (`points`:
/// the plane, the sphere, paths among obstacles), depots at one point have that exactly, and
/// comparing points keeps this O(k) on problems with many agents. A caller's matrix (`points`
/// `None`) must show it: every agent's row and column equal depot 0's. A zero distance to
/// depot 0 is not enough there, since the triangle inequality need not hold (two depots 0
/// apart may still see the tasks differently).
pub fn shared_depot(
    m: &impl Metric,
    points: Option<&[[f64; 2]]>,
    agents: usize,
    nodes: usize,
) -> bool {
    match points {
        Some(points) => points[1..agents].iter().all(|p| *p == points[0]),
        None => (1..agents).all(|a| {
            (0..nodes).all(|x| m.dist(a, x) == m.dist(0, x) && m.dist(x, a) == m.dist(x, 0))
        }),
    }
}

/// The tours laid end to end: from each route's end, the nearest unused route start, in either
/// direction.
fn chain(m: &impl Metric, tours: &[Vec<u32>]) -> Vec<u32> {
    let mut left: Vec<&Vec<u32>> = tours.iter().filter(|t| !t.is_empty()).collect();
    let mut order = Vec::with_capacity(tours.iter().map(Vec::len).sum());
    while !left.is_empty() {
        let (pick, reversed) = match order.last() {
            None => (0, false),
            Some(&end) => {
                let mut best = (f64::INFINITY, 0, false);
                for (i, t) in left.iter().enumerate() {
                    let head = m.dist(end as usize, t[0] as usize);
                    let tail = m.dist(end as usize, t[t.len() - 1] as usize);
                    if head < best.0 {
                        best = (head, i, false);
                    }
                    if tail < best.0 {
                        best = (tail, i, true);
                    }
                }
                (best.1, best.2)
            }
        };
        let tour = left.swap_remove(pick);
        if reversed {
            order.extend(tour.iter().rev());
        } else {
            order.extend_from_slice(tour);
        }
    }
    order
}

/// Rounds of re-cutting a fresh plan: each lets sectors trade their boundary tasks again.
const SETTLE_ROUNDS: usize = 8;

/// A plan for `agents` agents at depot 0's place serving tasks `agents..nodes`.
///
/// Two orders are cut: the greedy-edge tour of all tasks, optimised as one tour (best when
/// routes are long, few and wind through the whole field), and, in the plane, the tasks by angle
/// around the depot (petals, best when many routes each serve a sector). Each cut is settled by
/// re-cutting its chained routes; the better plan wins.
pub fn build(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    points: Option<&[[f64; 2]]>,
    agents: usize,
    nodes: usize,
) -> (Vec<Vec<u32>>, Vec<f64>) {
    let tasks: Vec<u32> = (agents as u32..nodes as u32).collect();
    let order = giant_order(m, cands, opt, &tasks, nodes);
    let first = cut(m, cands, opt, &order, agents);
    let mut best = settle(m, cands, opt, first);
    if let Some(points) = points {
        let first = cut(m, cands, opt, &by_angle(points, tasks), agents);
        let petals = settle(m, cands, opt, first);
        if objective(&petals.1).better_than(&objective(&best.1)) {
            best = petals;
        }
    }
    best
}

/// `tasks` by their angle around depot 0 (at `points[0]`).
fn by_angle(points: &[[f64; 2]], mut tasks: Vec<u32>) -> Vec<u32> {
    let depot = points[0];
    let angle = |t: u32| {
        let p = points[t as usize];
        (p[1] - depot[1]).atan2(p[0] - depot[0])
    };
    tasks.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)).then(a.cmp(&b)));
    tasks
}

/// The petals with every trip re-toured (`retour`), settled: each agent a sector, out along
/// one side and back along the other. The start the plain one races when an improvement phase
/// follows (`pipeline::race`): the phase keeps a start's shape, and from the giant cut, whose
/// pieces reach their far sections by bare legs from the depot, it does not reach this one
/// (He & Hao Set II at 60,000 iterations, BENCHMARKS.md: rl5915 m=10 3.5% lower from here).
pub fn petals(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    points: &[[f64; 2]],
    agents: usize,
    nodes: usize,
) -> (Vec<Vec<u32>>, Vec<f64>) {
    let tasks: Vec<u32> = (agents as u32..nodes as u32).collect();
    let mut first = cut(m, cands, opt, &by_angle(points, tasks), agents);
    retour(m, cands, opt, &mut first, nodes);
    settle(m, cands, opt, first)
}

/// Replaces each trip's tour by a fresh greedy-edge tour of its tasks (2-opt, Or-opt, 3-opt)
/// where that is shorter. A sector cut from the angle order visits its tasks back and forth
/// across the sector, and local search from there keeps much of that zigzag: on He & Hao
/// rl5915 with 10 agents the settled petals' makespan fell from 95,781 to 80,725 with this.
fn retour(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    plan: &mut (Vec<Vec<u32>>, Vec<f64>),
    nodes: usize,
) {
    let mut three = m.symmetric().then(|| ThreeOpt::new(nodes));
    for (g, (trip, cost)) in plan.0.iter_mut().zip(plan.1.iter_mut()).enumerate() {
        if trip.len() < 3 {
            continue;
        }
        let mut fresh = greedy_tour(m, cands, g, trip);
        let mut c = opt.optimize(m, cands, g, &mut fresh, Seeds::All);
        if let Some(three) = three.as_mut() {
            c = three.optimize(m, cands, g, &mut fresh);
        }
        if c < *cost {
            *trip = fresh;
            *cost = c;
        }
    }
}

/// One tour through every task of `tasks` (from depot 0): the greedy-edge tour, then 2-opt and
/// Or-opt, then 3-opt where the metric is symmetric.
pub fn giant_order(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    tasks: &[u32],
    nodes: usize,
) -> Vec<u32> {
    let mut order = greedy_tour(m, cands, 0, tasks);
    opt.optimize(m, cands, 0, &mut order, Seeds::All);
    if m.symmetric() {
        ThreeOpt::new(nodes).optimize(m, cands, 0, &mut order);
    }
    order
}

/// The value of a plan whose routes cost `costs`.
pub fn objective(costs: &[f64]) -> Objective {
    Objective {
        max: costs.iter().copied().fold(0.0, f64::max),
        total: costs.iter().sum(),
    }
}

/// Re-cuts a plan's chained routes while that improves it, for a few rounds.
fn settle(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    mut plan: (Vec<Vec<u32>>, Vec<f64>),
) -> (Vec<Vec<u32>>, Vec<f64>) {
    for _ in 0..SETTLE_ROUNDS {
        match resplit(m, cands, opt, &plan.0, objective(&plan.1)) {
            Some(better) => plan = better,
            None => break,
        }
    }
    plan
}

/// Re-cuts `tours` (every agent at depot 0's place) and re-optimises the new trips; returns the
/// new tours and costs when they beat `current`.
pub fn resplit(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    tours: &[Vec<u32>],
    current: Objective,
) -> Option<(Vec<Vec<u32>>, Vec<f64>)> {
    let order = chain(m, tours);
    if order.is_empty() {
        return None;
    }
    let (trips, costs) = cut(m, cands, opt, &order, tours.len());
    let objective = Objective {
        max: costs.iter().copied().fold(0.0, f64::max),
        total: costs.iter().sum(),
    };
    objective.better_than(&current).then_some((trips, costs))
}

/// Splits `order` into trips for `agents` agents and optimises each trip.
fn cut(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    order: &[u32],
    agents: usize,
) -> (Vec<Vec<u32>>, Vec<f64>) {
    let mut trips = split(m, 0, order, agents);
    trips.resize(agents, Vec::new());
    let costs = opt.optimize_each(m, cands, &mut trips);
    (trips, costs)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::metric::{Euclid, Matrix, UserMatrix};
    use crate::tour::tour_cost;

    #[test]
    fn resplit_balances_a_lopsided_plan() {
        // One depot (three agents on it), twelve tasks on a ring; agent 0 serves all of them.
        let mut points = vec![[0.0, 0.0]; 3];
        points.extend((0..12).map(|i| {
            let a = i as f64 * std::f64::consts::PI / 6.0;
            [10.0 * a.cos(), 10.0 * a.sin()]
        }));
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, 3, 3, 5);
        let tours = vec![(3..15).collect::<Vec<u32>>(), vec![], vec![]];
        let cost = tour_cost(&m, 0, &tours[0]);
        let current = Objective {
            max: cost,
            total: cost,
        };
        let mut opt = TourOpt::new(15);
        let (new, costs) = resplit(&m, &cands, &mut opt, &tours, current).expect("better");
        let mut all: Vec<u32> = new.concat();
        all.sort_unstable();
        assert_eq!(all, (3..15).collect::<Vec<u32>>());
        assert!(new.iter().all(|t| !t.is_empty()));
        let max = costs.iter().copied().fold(0.0, f64::max);
        assert!(max < 0.5 * cost, "{max} vs {cost}");
        for (g, t) in new.iter().enumerate() {
            assert!((tour_cost(&m, g, t) - costs[g]).abs() < 1e-9);
        }
    }

    #[test]
    fn retour_replaces_a_zigzag_trip_by_a_shorter_tour_of_the_same_tasks() {
        // Two agents at the origin; each trip visits its sector's tasks alternately near and
        // far, as a trip cut from the angle order does.
        let mut points = vec![[0.0, 0.0]; 2];
        let mut plan = (vec![Vec::new(), Vec::new()], vec![0.0, 0.0]);
        for (g, side) in [1.0, -1.0].into_iter().enumerate() {
            for i in 0..60 {
                let r = if i % 2 == 0 {
                    1.0 + i as f64
                } else {
                    61.0 - i as f64
                };
                plan.0[g].push(points.len() as u32);
                points.push([side * r, 0.1 * (i % 3) as f64]);
            }
        }
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, 2, 2, 8);
        let mut opt = TourOpt::new(points.len());
        plan.1 = (0..2).map(|g| tour_cost(&m, g, &plan.0[g])).collect();
        let before = plan.clone();
        retour(&m, &cands, &mut opt, &mut plan, points.len());
        for g in 0..2 {
            let (mut old, mut new) = (before.0[g].clone(), plan.0[g].clone());
            old.sort_unstable();
            new.sort_unstable();
            assert_eq!(old, new);
            assert!((tour_cost(&m, g, &plan.0[g]) - plan.1[g]).abs() < 1e-9);
            assert!(
                plan.1[g] < 0.5 * before.1[g],
                "{} vs {}",
                plan.1[g],
                before.1[g]
            );
        }
    }

    #[test]
    fn separate_depots_are_not_shared() {
        let m = Euclid::new(vec![[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [5.0, 5.0]]);
        let points = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [5.0, 5.0]];
        for p in [Some(&points[..]), None] {
            assert!(shared_depot(&m, p, 2, 4));
            assert!(!shared_depot(&m, p, 3, 4));
        }
    }

    #[test]
    fn depots_zero_apart_that_see_the_tasks_differently_are_not_shared() {
        // Two agents 0 apart in a caller's matrix; the second is far from the one task.
        let rows = vec![
            vec![0.0, 0.0, 1.0],
            vec![0.0, 0.0, 9.0],
            vec![1.0, 9.0, 0.0],
        ];
        let m = UserMatrix::new(Arc::new(Matrix::from_rows(rows.clone()).unwrap()));
        assert!(!shared_depot(&m, None, 2, 3));
        let mut same = rows;
        same[1] = same[0].clone();
        same[2][1] = same[2][0];
        let m = UserMatrix::new(Arc::new(Matrix::from_rows(same).unwrap()));
        assert!(shared_depot(&m, None, 2, 3));
    }
}
