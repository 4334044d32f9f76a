//! A warm start for the main pipeline: the caller's routes as the first plan, with the tasks
//! in no route inserted where they lengthen a route least.

use std::collections::HashMap;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::model::solution::Route;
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

/// Gives each route of a warm-started plan to the agent, among those at the same depot, whose
/// starting route shares most tasks with it. Agents at one depot of a plain problem are
/// interchangeable, so this changes no cost, but the search (a giant-tour re-cut, a route
/// exchange) may have swapped whole routes between them, and a dispatcher would read each swap
/// as every task of both routes changing hands. Greedy on the overlap counts, ties by index.
pub fn relabel(depots: &[[f64; 2]], routes: &mut [Route], start: &[Vec<usize>], n: usize) {
    let k = routes.len();
    let mut before = vec![usize::MAX; n];
    for (g, r) in start.iter().enumerate() {
        for &t in r.iter().filter(|&&t| t < n) {
            before[t] = g;
        }
    }
    let mut groups: HashMap<[u64; 2], Vec<usize>> = HashMap::new();
    for (g, d) in depots.iter().enumerate().take(k) {
        groups
            .entry([d[0].to_bits(), d[1].to_bits()])
            .or_default()
            .push(g);
    }
    let mut owner: Vec<usize> = (0..k).collect();
    for members in groups.values().filter(|m| m.len() > 1) {
        let mut overlap: HashMap<(usize, usize), usize> = HashMap::new();
        for &r in members {
            for &t in &routes[r].tasks {
                let a = before[t];
                if a != usize::MAX && depots[a] == depots[r] {
                    *overlap.entry((r, a)).or_default() += 1;
                }
            }
        }
        let mut pairs: Vec<((usize, usize), usize)> = overlap.into_iter().collect();
        pairs.sort_unstable_by(|x, y| y.1.cmp(&x.1).then(x.0.cmp(&y.0)));
        let mut route_done = vec![false; k];
        let mut agent_done = vec![false; k];
        for ((r, a), _) in pairs {
            if !route_done[r] && !agent_done[a] {
                owner[r] = a;
                route_done[r] = true;
                agent_done[a] = true;
            }
        }
        let mut free = members.iter().copied().filter(|&a| !agent_done[a]);
        for &r in members.iter().filter(|&&r| !route_done[r]) {
            owner[r] = free.next().expect("as many agents as routes in a group");
        }
    }
    let mut taken: Vec<Option<Route>> = routes
        .iter_mut()
        .map(|r| {
            Some(std::mem::replace(
                r,
                Route {
                    agent: 0,
                    tasks: Vec::new(),
                    cost: 0.0,
                    path: Vec::new(),
                    detail: None,
                },
            ))
        })
        .collect();
    for r in 0..k {
        let mut route = taken[r].take().expect("each route once");
        route.agent = owner[r];
        routes[owner[r]] = route;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn route(agent: usize, tasks: Vec<usize>, cost: f64) -> Route {
        Route {
            agent,
            tasks,
            cost,
            path: Vec::new(),
            detail: None,
        }
    }

    #[test]
    fn swapped_routes_of_one_depot_go_back_to_their_agents_and_others_stay() {
        // Agents 0 and 1 share a depot, agent 2 is elsewhere.
        let depots = [[0.0, 0.0], [0.0, 0.0], [5.0, 5.0]];
        let start = vec![vec![0, 1], vec![2, 3], vec![4]];
        let mut routes = vec![
            route(0, vec![3, 2], 7.0),
            route(1, vec![0, 1, 5], 9.0),
            route(2, vec![4], 1.0),
        ];
        relabel(&depots, &mut routes, &start, 6);
        assert_eq!(routes[0].tasks, [0, 1, 5]);
        assert_eq!(routes[0].cost, 9.0);
        assert_eq!(routes[1].tasks, [3, 2]);
        assert_eq!(routes[2].tasks, [4]);
        assert!(routes.iter().enumerate().all(|(g, r)| r.agent == g));
        // Another depot's agent is never swapped in, even with more overlap.
        let mut routes = vec![
            route(0, vec![4], 1.0),
            route(1, vec![], 0.0),
            route(2, vec![0, 1, 2, 3], 9.0),
        ];
        relabel(&depots, &mut routes, &start, 6);
        assert_eq!(routes[2].tasks, [0, 1, 2, 3]);
    }
}
