//! The paper's search engineered to scale: the same passes of single-task migrations under the
//! same strict lexicographic rule, with three changes.
//!
//! - A candidate move is priced in O(1) for the removal and O(K) for the cheapest insertion
//!   instead of two full 2-opt runs; the estimate is an upper bound on the cost after
//!   re-optimisation, so an estimated improvement is a real one.
//! - Only the best candidate per task, and only when it improves or comes within
//!   `TRIAL_SLACK` of improving, gets the exact re-optimisation (exact for tiny tours, else
//!   2-opt and Or-opt near the change).
//! - The candidate agents are the M nearest depots plus the agents serving the task's nearest
//!   tasks, so that agents sharing a depot still see each other's work.

use std::time::Instant;

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::{close_pass, PassEnd};
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::plan::objective::{Objective, RouteCosts};
use crate::plan::Plan;
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};
use crate::tour::local::{Seeds, TourOpt};
use crate::tour::memo::ExactMemo;

/// A failed estimate within this fraction of the touched routes' length is still re-optimised
/// and re-judged, since re-optimisation can only shorten it.
const TRIAL_SLACK: f64 = 0.02;

/// Tours longer than this price insertions only next to the task's nearest tasks.
const FULL_SCAN_MAX: usize = 48;

/// Up to this many tasks, a long route none of whose tasks is near the one being inserted is
/// still scanned in full (with one depot for every agent, that is how a task reaches another
/// petal); beyond it the scans, O(route) per task and candidate, would dominate every pass, so
/// such a route is entered next to its depot only.
pub(crate) const FAR_SCAN_TASKS: usize = 20_000;

/// How many of a task's nearest tasks lend their agent as a candidate.
const ROUTE_NEIGHBOURS: usize = 6;

/// At scale (`FAR_SCAN_TASKS`), no move leaves a route shorter than this share of the mean
/// route, unless it was already that short and does not shrink: a short route far from the
/// others saves total by giving its tasks, one by one, to neighbours below the makespan until
/// it is empty, and an idle agent is capacity lost where the makespan needs it. On the 1000 ×
/// 100,000 clustered problem 60 agents ended idle without it; measured at 0, 0.1, 0.15, 0.2,
/// 0.3 and 0.5 (BENCHMARKS.md, "Idle agents").
pub(crate) const FLOOR_SHARE: f64 = 0.2;

/// Below this length a route may not shrink: `FLOOR_SHARE` of the mean of `loads`, and zero
/// when the problem is `small` (up to `FAR_SCAN_TASKS`), so smaller problems take exactly the
/// old path. The passes and the improvement phase both ask here.
pub(crate) fn route_floor(small: bool, loads: &RouteCosts, agents: usize) -> f64 {
    if small {
        0.0
    } else {
        FLOOR_SHARE * loads.total() / agents as f64
    }
}

/// Whether a route going from `old` to `new` keeps the `floor`: it stays above it, or it was
/// below and does not shrink.
pub(crate) fn keeps_floor(floor: f64, old: f64, new: f64) -> bool {
    new >= floor || new >= old
}

pub struct Fast<'a, M: Metric> {
    pub m: &'a M,
    pub cands: &'a Candidates,
    pub agents: usize,
    pub opt: TourOpt,
    /// Trial tours short enough to solve exactly are solved through this memo: a pass that
    /// accepts little prices the same trials as the pass before (`tour::memo`).
    pub(super) exact: ExactMemo<'a, M>,
    pub(super) trial_from: Vec<u32>,
    pub(super) trial_to: Vec<u32>,
    targets: Vec<u32>,
    /// Each route's path-length `prefixes` for `exchange`, valid while `fresh` says so: a
    /// pass prices every task against up to `PARTNERS` routes, so recomputing them per task
    /// costs O(route) each time while a route changes only when a move lands on it.
    pub(super) prefix: Vec<Vec<f64>>,
    pub(super) fresh: Vec<bool>,
    /// Whether routes without a task near the inserted one are scanned in full
    /// (`FAR_SCAN_TASKS`), and whether routes may shrink below `FLOOR_SHARE` of the mean.
    far_scan: bool,
}

impl<'a, M: Metric> Fast<'a, M> {
    pub fn new(m: &'a M, cands: &'a Candidates, agents: usize, nodes: usize) -> Fast<'a, M> {
        Fast {
            m,
            cands,
            agents,
            opt: TourOpt::new(nodes),
            exact: ExactMemo::new(m),
            trial_from: Vec::new(),
            trial_to: Vec::new(),
            targets: Vec::new(),
            prefix: vec![Vec::new(); agents],
            fresh: vec![false; agents],
            far_scan: nodes - agents <= FAR_SCAN_TASKS,
        }
    }

    /// The passes' `route_floor` for `plan`.
    pub(super) fn floor(&self, plan: &Plan) -> f64 {
        route_floor(self.far_scan, &plan.loads, self.agents)
    }

    /// Replaces tours `a` and `b` of `plan` by the trial tours, whose prefixes are then stale.
    pub(super) fn commit(&mut self, plan: &mut Plan, a: usize, cost_a: f64, b: usize, cost_b: f64) {
        plan.replace(
            a,
            &mut self.trial_from,
            cost_a,
            b,
            &mut self.trial_to,
            cost_b,
        );
        self.fresh[a] = false;
        self.fresh[b] = false;
    }

    /// Runs passes until one accepts nothing, `until` passes or the watch stops it; returns the
    /// passes completed, and why the watch stopped them if it did (`until` is not a stop: the
    /// improvement phase that follows makes better use of the rest of the budget).
    pub fn run(
        &mut self,
        plan: &mut Plan,
        rng: &mut ChaCha8Rng,
        watch: &mut RunControl,
        until: Option<Instant>,
    ) -> (u32, Option<StopReason>) {
        self.fresh.fill(false);
        let tasks = plan.route_of.len() - self.agents;
        let mut order: Vec<u32> = (self.agents..self.agents + tasks)
            .map(|t| t as u32)
            .collect();
        let mut pass = 0;
        loop {
            if watch.passes_exhausted(pass) {
                return (pass, watch.stopped());
            }
            order.shuffle(rng);
            let mut moved = 0u64;
            for (i, &t) in order.iter().enumerate() {
                if i % 64 == 0 {
                    if let Some(reason) = watch.tick(Phase::Search, pass, &plan.loads) {
                        watch.moves += moved;
                        return (pass, Some(reason));
                    }
                    if until.is_some_and(|u| Instant::now() >= u) {
                        watch.moves += moved;
                        plan.loads.resum();
                        return (pass, None);
                    }
                }
                if self.migrate(plan, t as usize) || self.exchange(plan, t as usize) {
                    moved += 1;
                }
            }
            pass += 1;
            match close_pass(watch, plan, pass, moved) {
                PassEnd::Continue => {}
                PassEnd::Converged => return (pass, None),
                PassEnd::Stopped(reason) => return (pass, Some(reason)),
            }
        }
    }

    /// Moves task node `t` to the candidate agent that improves the plan most, if any does.
    pub fn migrate(&mut self, plan: &mut Plan, t: usize) -> bool {
        let m = self.m;
        let r = plan.route_of[t] as usize;
        let p = plan.pos[t] as usize;
        let tour = &plan.tours[r];
        let prev = if p == 0 { r } else { tour[p - 1] as usize };
        let next = if p + 1 == tour.len() {
            r
        } else {
            tour[p + 1] as usize
        };
        let cost_r = if tour.len() == 1 {
            0.0
        } else {
            plan.loads.cost(r) + m.dist(prev, next) - m.dist(prev, t) - m.dist(t, next)
        };
        let floor = self.floor(plan);
        if !keeps_floor(floor, plan.loads.cost(r), cost_r) {
            return false;
        }
        self.collect_targets(plan, t, r);
        let current = plan.loads.objective();
        let mut best: Option<(Objective, usize, usize, f64)> = None;
        for k in 0..self.targets.len() {
            let g = self.targets[k] as usize;
            let (q, ins) = self.cheapest_insertion(plan, g, t);
            let cost_g = plan.loads.cost(g) + ins;
            let obj = plan.loads.after(r, cost_r, g, cost_g);
            if best.is_none_or(|(b, ..)| obj.better_than(&b)) {
                best = Some((obj, g, q, cost_g));
            }
        }
        let Some((estimate, g, q, cost_g)) = best else {
            return false;
        };
        let worth_trying = estimate.better_than(&current)
            || (estimate.max <= current.max * (1.0 + TRIAL_SLACK)
                && estimate.total - current.total < TRIAL_SLACK * (plan.loads.cost(r) + cost_g));
        if !worth_trying {
            return false;
        }
        self.trial_from.clear();
        self.trial_from.extend_from_slice(&plan.tours[r]);
        self.trial_from.remove(p);
        self.trial_to.clear();
        self.trial_to.extend_from_slice(&plan.tours[g]);
        self.trial_to.insert(q, t as u32);
        let seeds_from = [prev as u32, next as u32];
        let c_from = self.exact.optimize(
            &mut self.opt,
            self.cands,
            r,
            &mut self.trial_from,
            Seeds::Only(&seeds_from),
            Some(cost_r),
        );
        let c_to = self.exact.optimize(
            &mut self.opt,
            self.cands,
            g,
            &mut self.trial_to,
            Seeds::Only(&[t as u32]),
            Some(cost_g),
        );
        if plan.loads.after(r, c_from, g, c_to).better_than(&current)
            && keeps_floor(floor, plan.loads.cost(r), c_from)
        {
            self.commit(plan, r, c_from, g, c_to);
            true
        } else {
            false
        }
    }

    /// The agents `t` may move to: the nearest depots', then those serving its nearest tasks.
    fn collect_targets(&mut self, plan: &Plan, t: usize, r: usize) {
        self.targets.clear();
        let near_routes = self
            .cands
            .tasks(t)
            .iter()
            .take(ROUTE_NEIGHBOURS)
            .map(|&u| plan.route_of[u as usize]);
        for g in self
            .cands
            .depots(t - self.agents)
            .iter()
            .copied()
            .chain(near_routes)
        {
            if g as usize != r && !self.targets.contains(&g) {
                self.targets.push(g);
            }
        }
    }

    /// The cheapest place to insert `t` into tour `g`: (index to insert at, added cost).
    pub fn cheapest_insertion(&self, plan: &Plan, g: usize, t: usize) -> (usize, f64) {
        let m = self.m;
        let tour = &plan.tours[g];
        let node = |i: usize| -> usize {
            if i == 0 || i > tour.len() {
                g
            } else {
                tour[i - 1] as usize
            }
        };
        let added = |q: usize| {
            let (u, v) = (node(q), node(q + 1));
            m.dist(u, t) + m.dist(t, v) - m.dist(u, v)
        };
        let mut best = (0, f64::INFINITY);
        let mut consider = |q: usize| {
            let c = added(q);
            if c < best.1 || (c == best.1 && q < best.0) {
                best = (q, c);
            }
        };
        if tour.len() <= FULL_SCAN_MAX {
            (0..=tour.len()).for_each(&mut consider);
        } else {
            let mut any = false;
            for &u in self.cands.tasks(t) {
                if plan.route_of[u as usize] as usize == g {
                    let e = plan.pos[u as usize] as usize + 1;
                    consider(e - 1);
                    consider(e);
                    any = true;
                }
            }
            if !any && self.far_scan {
                (0..=tour.len()).for_each(&mut consider);
            } else if !any {
                // None of `t`'s nearest tasks is on this long route (it is a nearby depot's):
                // `t` joins it next to the depot only, since a scan of the whole route would
                // cost O(route) per task and pass for a place far from `t` anyway.
                consider(0);
                consider(tour.len());
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;
    use crate::tour::tour_cost;
    use proptest::prelude::*;

    #[test]
    fn at_scale_a_long_route_without_a_near_task_is_entered_next_to_its_depot() {
        // Agent 1's route: a column of tasks 4 to the right of task `t`, with its depot far to
        // the right; `t`'s own route is a tight row next to it, so none of `t`'s nearest tasks
        // is on agent 1's route. Its cheapest place there is mid-column.
        let k = 2;
        let len = FULL_SCAN_MAX + 13;
        let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [150.0, 0.0]];
        let t = pts.len();
        pts.push([48.0, 3.0]);
        for i in 0..10 {
            pts.push([48.0 + 0.1 * i as f64, 3.5]);
        }
        let column: Vec<u32> = (0..len)
            .map(|i| {
                pts.push([52.0, i as f64 - 30.0]);
                (pts.len() - 1) as u32
            })
            .collect();
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, 10);
        assert!(cands.tasks(t).iter().all(|u| !column.contains(u)));
        let own: Vec<u32> = (t as u32..t as u32 + 11).collect();
        let tours = vec![own, column];
        let costs = tours
            .iter()
            .enumerate()
            .map(|(g, x)| tour_cost(&m, g, x))
            .collect();
        let plan = Plan::new(tours, costs, pts.len());
        let mut fast = Fast::new(&m, &cands, k, pts.len());
        // A small problem scans the far route in full, a large one prices only the depot's
        // two edges.
        let (q, _) = fast.cheapest_insertion(&plan, 1, t);
        assert!(q > 0 && q < len, "{q}");
        fast.far_scan = false;
        let (q, added) = fast.cheapest_insertion(&plan, 1, t);
        assert!(q == 0 || q == len, "{q}");
        let mut into = plan.tours[1].clone();
        into.insert(q, t as u32);
        assert!((tour_cost(&m, 1, &into) - plan.loads.cost(1) - added).abs() < 1e-9);
    }

    #[test]
    fn at_scale_a_short_route_is_not_emptied_to_save_total() {
        // Agent 1 serves one task just off agent 0's row; agent 2's long column is the
        // makespan. Giving the task to agent 0 saves total and keeps the makespan: taken on
        // a small problem, refused at scale, where agent 1 would end below the floor.
        let k = 3;
        let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [3.0, 3.0], [100.0, 0.0]];
        let row: Vec<u32> = (1..=5)
            .map(|i| {
                pts.push([i as f64, 0.0]);
                (pts.len() - 1) as u32
            })
            .collect();
        let t = pts.len();
        pts.push([3.5, 0.5]);
        let column: Vec<u32> = (1..=30)
            .map(|i| {
                pts.push([100.0, i as f64]);
                (pts.len() - 1) as u32
            })
            .collect();
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, 6);
        let tours = vec![row, vec![t as u32], column];
        let costs: Vec<f64> = tours
            .iter()
            .enumerate()
            .map(|(g, x)| tour_cost(&m, g, x))
            .collect();
        let mut fast = Fast::new(&m, &cands, k, pts.len());
        fast.far_scan = false;
        let mut plan = Plan::new(tours.clone(), costs.clone(), pts.len());
        assert!(!fast.migrate(&mut plan, t));
        assert_eq!(plan.tours, tours);
        fast.far_scan = true;
        assert!(fast.migrate(&mut plan, t));
        assert!(plan.tours[1].is_empty() && plan.route_of[t] == 0);
        assert!(plan.loads.total() < costs.iter().sum::<f64>());
    }

    #[test]
    fn passes_handed_a_past_cut_off_stop_unconverged_with_no_stop_reason() {
        let pts: Vec<[f64; 2]> = (0..60)
            .map(|i| [(i as f64 * 37.7) % 101.0, (i as f64 * 53.3) % 97.0])
            .collect();
        let (k, nodes) = (3, pts.len());
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, 6);
        let tours: Vec<Vec<u32>> = (0..k)
            .map(|g| {
                (k..nodes)
                    .filter(|t| t % k == g)
                    .map(|t| t as u32)
                    .collect()
            })
            .collect();
        let costs: Vec<f64> = tours
            .iter()
            .enumerate()
            .map(|(g, x)| tour_cost(&m, g, x))
            .collect();
        let stop = crate::progress::StopSignal::new();
        let mut silent = crate::progress::Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let mut cut = Plan::new(tours.clone(), costs.clone(), nodes);
        let mut fast = Fast::new(&m, &cands, k, nodes);
        let (passes, reason) = fast.run(&mut cut, &mut rng, &mut watch, Some(Instant::now()));
        assert_eq!((passes, reason), (0, None));
        assert_eq!(cut.tours, tours);
        let mut full = Plan::new(tours, costs, nodes);
        let (passes, reason) = fast.run(&mut full, &mut rng, &mut watch, None);
        assert!(passes >= 1 && reason.is_none());
        assert!(full.loads.objective().better_than(&cut.loads.objective()));
    }

    proptest! {
        #[test]
        fn the_relocate_price_equals_the_recomputed_cost_difference(
            pts in prop::collection::vec((0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]), 8..90),
            pick in 0usize..1000,
        ) {
            // Two agents; tasks alternate between them in index order.
            let k = 2;
            let nodes = pts.len();
            let m = Euclid::new(pts.clone());
            let cands = Candidates::planar(&pts, k, 2, 6);
            let tours: Vec<Vec<u32>> = (0..k)
                .map(|g| (k..nodes).filter(|t| t % k == g).map(|t| t as u32).collect())
                .collect();
            let costs = tours.iter().enumerate().map(|(g, t)| tour_cost(&m, g, t)).collect();
            let plan = Plan::new(tours, costs, nodes);
            let fast = Fast::new(&m, &cands, k, nodes);
            let t = k + pick % (nodes - k);
            let r = plan.route_of[t] as usize;
            let g = 1 - r;
            let (q, added) = fast.cheapest_insertion(&plan, g, t);
            let mut into = plan.tours[g].clone();
            into.insert(q, t as u32);
            let recomputed = tour_cost(&m, g, &into) - plan.loads.cost(g);
            prop_assert!((recomputed - added).abs() < 1e-9, "{recomputed} vs {added}");
            // No position is cheaper than the one chosen, for short tours scanned in full.
            if plan.tours[g].len() <= FULL_SCAN_MAX {
                for q2 in 0..=plan.tours[g].len() {
                    let mut other = plan.tours[g].clone();
                    other.insert(q2, t as u32);
                    prop_assert!(tour_cost(&m, g, &other) >= tour_cost(&m, g, &into) - 1e-9);
                }
            }
        }
    }
}
