//! A warm start for the main pipeline: the caller's routes as the first plan, with the tasks
//! in no route inserted where they lengthen a route least.

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::tour::{at, tour_cost};

/// Tours shorter than this are scanned whole for an insertion; longer ones only next to the
/// task's nearest routed tasks and at their ends.
const FULL_SCAN_MAX: usize = 64;

/// The first plan from `warm` (per agent, task indices): each agent's tour as given, then every
/// task in no route (in task order) inserted into the route where it ends shortest, among the
/// task's candidate depots' routes and the routes of its nearest tasks. Returns the tours (task
/// nodes) and their costs.
pub fn build(
    m: &impl Metric,
    cands: &Candidates,
    warm: &[Vec<usize>],
    k: usize,
    n: usize,
) -> (Vec<Vec<u32>>, Vec<f64>) {
    let mut tours: Vec<Vec<u32>> = (0..k)
        .map(|g| {
            warm.get(g)
                .map(|r| r.iter().map(|&t| (k + t) as u32).collect())
                .unwrap_or_default()
        })
        .collect();
    let mut route_of = vec![u32::MAX; k + n];
    let mut pos = vec![0u32; k + n];
    let index = |tours: &[Vec<u32>], g: usize, route_of: &mut [u32], pos: &mut [u32]| {
        for (i, &t) in tours[g].iter().enumerate() {
            route_of[t as usize] = g as u32;
            pos[t as usize] = i as u32;
        }
    };
    for g in 0..k {
        index(&tours, g, &mut route_of, &mut pos);
    }
    let mut costs: Vec<f64> = (0..k).map(|g| tour_cost(m, g, &tours[g])).collect();
    let mut targets: Vec<usize> = Vec::new();
    for t in k..k + n {
        if route_of[t] != u32::MAX {
            continue;
        }
        targets.clear();
        let near = cands.tasks(t).iter().filter_map(|&u| {
            let r = route_of[u as usize];
            (r != u32::MAX).then_some(r)
        });
        for g in cands.depots(t - k).iter().copied().chain(near) {
            if !targets.contains(&(g as usize)) {
                targets.push(g as usize);
            }
        }
        // (new cost of the route, added length, agent, index)
        let mut best = (f64::INFINITY, f64::INFINITY, 0, 0);
        for &g in &targets {
            let tour = &tours[g];
            let mut consider = |q: usize| {
                let (u, v) = (at(tour, g, q), at(tour, g, q + 1));
                let add = m.dist(u, t) + m.dist(t, v) - m.dist(u, v);
                let after = costs[g] + add;
                if (after, add) < (best.0, best.1) {
                    best = (after, add, g, q);
                }
            };
            if tour.len() <= FULL_SCAN_MAX {
                (0..=tour.len()).for_each(&mut consider);
            } else {
                consider(0);
                consider(tour.len());
                for &u in cands.tasks(t) {
                    if route_of[u as usize] as usize == g {
                        let p = pos[u as usize] as usize;
                        consider(p);
                        consider(p + 1);
                    }
                }
            }
        }
        let (_, _, g, q) = best;
        tours[g].insert(q, t as u32);
        index(&tours, g, &mut route_of, &mut pos);
        costs[g] = tour_cost(m, g, &tours[g]);
    }
    (tours, costs)
}
