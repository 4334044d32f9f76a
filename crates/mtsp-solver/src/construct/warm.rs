//! A warm start for the main pipeline: the caller's routes as the first plan, with the tasks
//! in no route inserted where they lengthen a route least.

use std::collections::HashMap;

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
            let (add, q) = cheapest(m, cands, &tours[g], g, t, |u| {
                (route_of[u as usize] as usize == g).then(|| pos[u as usize] as usize)
            });
            if (costs[g] + add, add) < (best.0, best.1) {
                best = (costs[g] + add, add, g, q);
            }
        }
        let (_, _, g, q) = best;
        tours[g].insert(q, t as u32);
        index(&tours, g, &mut route_of, &mut pos);
        costs[g] = tour_cost(m, g, &tours[g]);
    }
    (tours, costs)
}

/// The cheapest place to insert task node `t` into agent `g`'s `tour`: (added length, index).
/// A short tour is scanned whole; a long one at its ends and next to `t`'s nearest tasks that
/// it holds (`place` gives such a task's index in it).
fn cheapest(
    m: &impl Metric,
    cands: &Candidates,
    tour: &[u32],
    g: usize,
    t: usize,
    place: impl Fn(u32) -> Option<usize>,
) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    let mut consider = |q: usize| {
        let (u, v) = (at(tour, g, q), at(tour, g, q + 1));
        let add = m.dist(u, t) + m.dist(t, v) - m.dist(u, v);
        if add < best.0 {
            best = (add, q);
        }
    };
    if tour.len() <= FULL_SCAN_MAX {
        (0..=tour.len()).for_each(&mut consider);
    } else {
        consider(0);
        consider(tour.len());
        for &u in cands.tasks(t) {
            if let Some(p) = place(u) {
                consider(p);
                consider(p + 1);
            }
        }
    }
    best
}

/// Moves each task that left its starting agent back to it (at its cheapest place there) when
/// neither route then exceeds the plan's makespan, and the plan's total stays within that of
/// a complete `start` if the plan's makespan does not beat the start's (so the result stays no
/// worse than the start by the lexicographic rule). Each tour is measured exactly after every
/// move.
pub fn settle(
    m: &impl Metric,
    cands: &Candidates,
    tours: &mut [Vec<u32>],
    start: &[Vec<usize>],
    k: usize,
    n: usize,
) {
    let mut costs: Vec<f64> = (0..k).map(|g| tour_cost(m, g, &tours[g])).collect();
    let given: Vec<f64> = (0..k)
        .map(|g| {
            let tour: Vec<u32> = start.get(g).map_or(Vec::new(), |r| {
                r.iter()
                    .filter(|&&t| t < n)
                    .map(|&t| (k + t) as u32)
                    .collect()
            });
            tour_cost(m, g, &tour)
        })
        .collect();
    let start_max = given.iter().copied().fold(0.0, f64::max);
    let start_total: f64 = given.iter().sum();
    let mut before = vec![usize::MAX; k + n];
    for (g, r) in start.iter().enumerate().take(k) {
        for &t in r.iter().filter(|&&t| t < n) {
            before[k + t] = g;
        }
    }
    // A start that leaves tasks out is worse than any complete plan, whatever its costs.
    let complete = before[k..].iter().all(|&g| g != usize::MAX);
    let max = costs.iter().copied().fold(0.0, f64::max);
    let mut route_of = vec![usize::MAX; k + n];
    for (g, tour) in tours.iter().enumerate() {
        for &t in tour {
            route_of[t as usize] = g;
        }
    }
    for t in k..k + n {
        let (a, r) = (before[t], route_of[t]);
        if a == usize::MAX || r == usize::MAX || a == r {
            continue;
        }
        let mut from = tours[r].clone();
        from.retain(|&u| u as usize != t);
        let from_cost = tour_cost(m, r, &from);
        let tour = &tours[a];
        let best = cheapest(m, cands, tour, a, t, |u| {
            (route_of[u as usize] == a)
                .then(|| tour.iter().position(|&x| x == u))
                .flatten()
        });
        let mut to = tour.clone();
        to.insert(best.1, t as u32);
        let to_cost = tour_cost(m, a, &to);
        let total: f64 = costs.iter().sum::<f64>() - costs[a] - costs[r] + to_cost + from_cost;
        let fits = to_cost <= max && from_cost <= max;
        let keeps_start = !complete || max < start_max || total <= start_total;
        if fits && keeps_start {
            tours[a] = to;
            tours[r] = from;
            costs[a] = to_cost;
            costs[r] = from_cost;
            route_of[t] = a;
        }
    }
}

/// Gives each route of a warm-started plan to the agent, among those at the same depot, whose
/// starting route shares most tasks with it. Agents at one depot of a plain problem are
/// interchangeable, so this changes no cost, but the search (a giant-tour re-cut, a route
/// exchange) may have swapped whole routes between them, and a dispatcher would read each swap
/// as every task of both routes changing hands. Greedy on the overlap counts, ties by index.
pub fn relabel(depots: &[[f64; 2]], tours: &mut [Vec<u32>], start: &[Vec<usize>], n: usize) {
    let k = tours.len();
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
            for &t in &tours[r] {
                let a = before[t as usize - k];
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
    let mut taken: Vec<Vec<u32>> = tours.iter_mut().map(std::mem::take).collect();
    for (r, tour) in taken.iter_mut().enumerate() {
        tours[owner[r]] = std::mem::take(tour);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swapped_routes_of_one_depot_go_back_to_their_agents_and_others_stay() {
        // Agents 0 and 1 share a depot, agent 2 is elsewhere; task t is node 3 + t.
        let depots = [[0.0, 0.0], [0.0, 0.0], [5.0, 5.0]];
        let start = vec![vec![0, 1], vec![2, 3], vec![4]];
        let mut tours = vec![vec![6, 5], vec![3, 4, 8], vec![7]];
        relabel(&depots, &mut tours, &start, 6);
        assert_eq!(tours, [vec![3, 4, 8], vec![6, 5], vec![7]]);
        // Another depot's agent is never swapped in, even with more overlap.
        let mut tours = vec![vec![7], vec![], vec![3, 4, 5, 6]];
        relabel(&depots, &mut tours, &start, 6);
        assert_eq!(tours, [vec![7], vec![], vec![3, 4, 5, 6]]);
    }

    #[test]
    fn a_task_moved_only_for_the_total_goes_back_but_one_that_would_raise_the_makespan_stays() {
        use crate::metric::Euclid;
        // Depots at x = 0 and x = 10; tasks 0 (node 2) at x = 4 and 1 (node 3) at x = 6.
        let points = vec![[0.0, 0.0], [10.0, 0.0], [4.0, 0.0], [6.0, 0.0]];
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, 2, 2, 1);
        // The plan has both on agent 1 (cost 12); the start had task 0 on agent 0, which gives
        // agent 0 a cost of 8, under the makespan: it goes back.
        let mut tours = vec![vec![], vec![3, 2]];
        settle(&m, &cands, &mut tours, &[vec![0], vec![1]], 2, 2);
        assert_eq!(tours, [vec![2], vec![3]]);
        // Far away, going back would raise the makespan: it stays.
        let points = vec![[0.0, 0.0], [10.0, 0.0], [9.0, 0.0], [9.5, 0.0]];
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, 2, 2, 1);
        let mut tours = vec![vec![], vec![3, 2]];
        settle(&m, &cands, &mut tours, &[vec![0], vec![1]], 2, 2);
        assert_eq!(tours, [vec![], vec![3, 2]]);
    }
}
