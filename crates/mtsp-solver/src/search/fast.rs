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
//!
//! Above `FAR_SCAN_TASKS`, converged passes go on with `Fast::diffuse`: a few passes under a
//! pairwise rule (`Rule::Pair`) that lets load flow from a route near the makespan to a short
//! neighbour, then the plain passes again.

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

/// The pairwise passes of diffusion (`Fast::diffuse`).
const DIFFUSE_PASSES: u32 = 3;

/// A pairwise migration may raise the total by at most this many times what it takes off the
/// longer of its two routes. Passes only, 1000 × 100,000 uniform, one round: slope 3 and 30
/// both ended at 26.956, 10 at 26.768 (BENCHMARKS.md, "Diffusion").
const DIFFUSE_SLOPE: f64 = 10.0;

/// How a migration is judged.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Rule {
    /// The plan's (max, total) must fall: the paper's strict lexicographic rule.
    Plan,
    /// The longer of the two routes it touches must shrink (so the makespan never rises), the
    /// total rising by at most `DIFFUSE_SLOPE` times that. With a thousand routes within 2% of
    /// the makespan, lowering it needs every one of them to shrink at once, and a route just
    /// below it has no reason under `Plan` to pass work to a short neighbour: load stays where
    /// the first plan put it. Pairwise, it flows down the slope between neighbours.
    Pair,
}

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
    rule: Rule,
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
            rule: Rule::Plan,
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
        self.passes_from(plan, rng, watch, until, 0)
    }

    /// `run`, its passes numbered from `first` (for reports and `max_passes`); returns the
    /// number of the last pass completed.
    fn passes_from(
        &mut self,
        plan: &mut Plan,
        rng: &mut ChaCha8Rng,
        watch: &mut RunControl,
        until: Option<Instant>,
        first: u32,
    ) -> (u32, Option<StopReason>) {
        self.fresh.fill(false);
        let tasks = plan.route_of.len() - self.agents;
        let mut order: Vec<u32> = (self.agents..self.agents + tasks)
            .map(|t| t as u32)
            .collect();
        let mut pass = first;
        loop {
            if watch.passes_exhausted(pass) {
                return (pass, watch.stopped());
            }
            if self.rule == Rule::Pair && pass == first + DIFFUSE_PASSES {
                return (pass, None);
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
                let moves = match self.rule {
                    Rule::Plan => self.migrate(plan, t as usize) || self.exchange(plan, t as usize),
                    Rule::Pair => self.migrate(plan, t as usize),
                };
                if moves {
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

    /// At scale (beyond `FAR_SCAN_TASKS`), after `done` passes that converged:
    /// `DIFFUSE_PASSES` pairwise passes (`Rule::Pair`) then plain passes to convergence, kept
    /// only when the plan ends lower by the lexicographic rule (otherwise the plan before them
    /// is put back). Returns the passes run in all, and why the watch stopped them, if it did.
    /// Smaller problems are left as they are. The makespan never rises on the way, the total
    /// may for a few passes. One round: a second took clustered 1000 × 100,000 from 23.6 s to
    /// 30.3 s for 0.7% more (BENCHMARKS.md, "Diffusion").
    pub fn diffuse(
        &mut self,
        plan: &mut Plan,
        rng: &mut ChaCha8Rng,
        watch: &mut RunControl,
        until: Option<Instant>,
        done: u32,
    ) -> (u32, Option<StopReason>) {
        if self.far_scan || until.is_some_and(|u| Instant::now() >= u) {
            return (done, None);
        }
        let before = (plan.tours.clone(), plan.loads.costs().to_vec());
        let objective = plan.loads.objective();
        self.rule = Rule::Pair;
        let (spread, stopped) = self.passes_from(plan, rng, watch, until, done);
        self.rule = Rule::Plan;
        let (passes, stopped) = match stopped {
            None => self.passes_from(plan, rng, watch, until, spread),
            reason => (spread, reason),
        };
        if !plan.loads.objective().better_than(&objective) {
            *plan = Plan::new(before.0, before.1, plan.route_of.len());
        }
        (passes, stopped)
    }

    /// Moves task node `t` to the candidate agent that improves the plan most, if any does
    /// (by `self.rule`).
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
        let (g, q, cost_g) = match self.rule {
            Rule::Plan => {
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
                        && estimate.total - current.total
                            < TRIAL_SLACK * (plan.loads.cost(r) + cost_g));
                if !worth_trying {
                    return false;
                }
                (g, q, cost_g)
            }
            Rule::Pair => {
                let mut best: Option<(f64, usize, usize, f64)> = None;
                for k in 0..self.targets.len() {
                    let g = self.targets[k] as usize;
                    let (q, ins) = self.cheapest_insertion(plan, g, t);
                    let cost_g = plan.loads.cost(g) + ins;
                    if let Some(gain) = pair_gain(&plan.loads, r, cost_r, g, cost_g) {
                        if best.is_none_or(|(b, ..)| gain > b) {
                            best = Some((gain, g, q, cost_g));
                        }
                    }
                }
                let Some((_, g, q, cost_g)) = best else {
                    return false;
                };
                (g, q, cost_g)
            }
        };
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
        let accepted = match self.rule {
            Rule::Plan => plan.loads.after(r, c_from, g, c_to).better_than(&current),
            Rule::Pair => pair_gain(&plan.loads, r, c_from, g, c_to).is_some(),
        };
        if accepted && keeps_floor(floor, plan.loads.cost(r), c_from) {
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

/// What moving a task from route `r` to route `g` (their costs becoming `cost_r` and
/// `cost_g`) takes off the longer of the two, if `Rule::Pair` accepts it: the longer shrinks
/// and the total rises by at most `DIFFUSE_SLOPE` times that.
fn pair_gain(loads: &RouteCosts, r: usize, cost_r: f64, g: usize, cost_g: f64) -> Option<f64> {
    let (old_r, old_g) = (loads.cost(r), loads.cost(g));
    let longer = old_r.max(old_g);
    let gain = longer - cost_r.max(cost_g);
    let added = cost_r + cost_g - old_r - old_g;
    (gain > 1e-9 * longer && added <= DIFFUSE_SLOPE * gain).then_some(gain)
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
        let mut cut = round_robin(&m, k, nodes);
        let tours = cut.tours.clone();
        let stop = crate::progress::StopSignal::new();
        let mut silent = crate::progress::Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let mut fast = Fast::new(&m, &cands, k, nodes);
        let (passes, reason) = fast.run(&mut cut, &mut rng, &mut watch, Some(Instant::now()));
        assert_eq!((passes, reason), (0, None));
        assert_eq!(cut.tours, tours);
        let mut full = round_robin(&m, k, nodes);
        let (passes, reason) = fast.run(&mut full, &mut rng, &mut watch, None);
        assert!(passes >= 1 && reason.is_none());
        assert!(full.loads.objective().better_than(&cut.loads.objective()));
    }

    #[test]
    fn the_pairwise_rule_takes_what_shrinks_the_longer_of_two_routes_within_the_slope() {
        let loads = RouteCosts::new(vec![30.0, 20.0, 5.0]);
        // Route 1 to route 2: the longer (20) becomes 18, the total rises 4 (≤ 10 × 2).
        assert_eq!(pair_gain(&loads, 1, 16.0, 2, 18.0), Some(2.0));
        // The total rises 2.9, more than 10 times the 0.1 taken off; 0.9 is within it.
        assert_eq!(pair_gain(&loads, 1, 19.9, 2, 8.0), None);
        assert!(pair_gain(&loads, 1, 19.9, 2, 6.0).is_some());
        // The receiving route ends longer than the longer one was.
        assert_eq!(pair_gain(&loads, 1, 16.0, 2, 21.0), None);
        // A task leaving the short route for the long one never shrinks the longer.
        assert_eq!(pair_gain(&loads, 2, 4.0, 1, 20.5), None);
    }

    /// Agent 0's column is the makespan (about 60) far to the right; agent 1 serves a row out of
    /// its depot at the origin and task `t` at its end; agent 2, whose depot is nearer `t`,
    /// serves one task. Moving `t` to agent 2 shortens agent 1 (24 to 20) and lengthens agent 2
    /// (2 to 18): the total rises 12 and the makespan stays.
    /// Returns the metric, the candidates, `t`, the tours and their costs.
    fn a_slope() -> (Euclid, Candidates, usize, Vec<Vec<u32>>, Vec<f64>) {
        let mut pts: Vec<[f64; 2]> = vec![[200.0, 0.0], [0.0, 0.0], [20.0, 0.0]];
        let column: Vec<u32> = (1..=30)
            .map(|i| {
                pts.push([200.0, i as f64]);
                (pts.len() - 1) as u32
            })
            .collect();
        let mut row: Vec<u32> = (1..=10)
            .map(|i| {
                pts.push([i as f64, 0.0]);
                (pts.len() - 1) as u32
            })
            .collect();
        let t = pts.len();
        pts.push([12.0, 0.0]);
        row.push(t as u32);
        pts.push([21.0, 0.0]);
        let tours = vec![column, row, vec![(pts.len() - 1) as u32]];
        let cands = Candidates::planar(&pts, 3, 2, 6);
        let m = Euclid::new(pts);
        let costs = tours
            .iter()
            .enumerate()
            .map(|(g, x)| tour_cost(&m, g, x))
            .collect();
        (m, cands, t, tours, costs)
    }

    #[test]
    fn the_pairwise_rule_moves_work_down_a_slope_the_plan_rule_refuses() {
        let (m, cands, t, tours, costs) = a_slope();
        let nodes = t + 2;
        let mut fast = Fast::new(&m, &cands, 3, nodes);
        fast.far_scan = false;
        let mut plan = Plan::new(tours.clone(), costs.clone(), nodes);
        assert!(!fast.migrate(&mut plan, t));
        assert_eq!(plan.tours, tours);
        fast.rule = Rule::Pair;
        assert!(fast.migrate(&mut plan, t));
        assert_eq!(plan.route_of[t], 2);
        assert!((plan.loads.cost(1) - 20.0).abs() < 1e-9);
        assert!((plan.loads.cost(2) - 18.0).abs() < 1e-9);
        assert_eq!(plan.loads.max(), costs[0]);
        assert!(plan.loads.total() > costs.iter().sum::<f64>() + 11.0);
    }

    #[test]
    fn diffusion_that_ends_no_lower_puts_the_plan_back() {
        // On `a_slope` nothing can shorten agent 0's column, so the round ends at the same
        // makespan with a higher total and the plan before it comes back. Below
        // `FAR_SCAN_TASKS` diffusion does nothing at all.
        let (m, cands, t, tours, costs) = a_slope();
        let nodes = t + 2;
        let stop = crate::progress::StopSignal::new();
        let mut silent = crate::progress::Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        let mut fast = Fast::new(&m, &cands, 3, nodes);
        let mut plan = Plan::new(tours, costs, nodes);
        fast.run(&mut plan, &mut rng, &mut watch, None);
        let settled = plan.tours.clone();
        let small = fast.diffuse(&mut plan, &mut rng, &mut watch, None, 5);
        assert_eq!(small, (5, None));
        fast.far_scan = false;
        let (passes, reason) = fast.diffuse(&mut plan, &mut rng, &mut watch, None, 5);
        // Numbered on from the passes before: at least one pairwise pass and one plain one.
        assert!(passes >= 5 + 2 && reason.is_none(), "{passes}");
        assert_eq!(plan.tours, settled);
        assert_eq!(fast.rule, Rule::Plan);
    }

    /// Task `t` on agent `t % k`, in index order.
    fn round_robin(m: &Euclid, k: usize, nodes: usize) -> Plan {
        let tours: Vec<Vec<u32>> = (0..k)
            .map(|g| {
                (k..nodes)
                    .filter(|t| t % k == g)
                    .map(|t| t as u32)
                    .collect()
            })
            .collect();
        Plan::measured(m, tours, nodes)
    }

    proptest! {
        #[test]
        fn diffusion_never_raises_the_plan_and_keeps_every_task_once(
            pts in prop::collection::vec((0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]), 12..80),
            k in 2usize..6,
            seed in 0u64..1000,
        ) {
            let nodes = pts.len();
            let m = Euclid::new(pts.clone());
            let cands = Candidates::planar(&pts, k, 2, 6);
            // Far from converged, so the passes have work to do.
            let mut plan = round_robin(&m, k, nodes);
            let stop = crate::progress::StopSignal::new();
            let mut silent = crate::progress::Silent;
            let mut watch = RunControl::new(None, None, &mut silent, &stop);
            let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
            let mut fast = Fast::new(&m, &cands, k, nodes);
            fast.far_scan = false;
            let (done, _) = fast.run(&mut plan, &mut rng, &mut watch, None);
            let before = plan.loads.objective();
            fast.diffuse(&mut plan, &mut rng, &mut watch, None, done);
            let after = plan.loads.objective();
            prop_assert!(after.better_than(&before) || after == before, "{after:?} vs {before:?}");
            let mut seen: Vec<u32> = plan.tours.concat();
            seen.sort_unstable();
            prop_assert_eq!(seen, (k as u32..nodes as u32).collect::<Vec<_>>());
            for (g, tour) in plan.tours.iter().enumerate() {
                prop_assert!((tour_cost(&m, g, tour) - plan.loads.cost(g)).abs() < 1e-9);
                prop_assert!(tour.iter().all(|&t| plan.route_of[t as usize] as usize == g));
            }
        }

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
            let plan = round_robin(&m, k, nodes);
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
