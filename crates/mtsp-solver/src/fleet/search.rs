//! The `fast` search for fleet problems: a feasible first plan by cheapest insertion, passes
//! of delta-priced relocations, then (with a budget) ruin and recreate, and a final polish.
//!
//! The objective is lexicographic: first the most tasks served, then the makespan (the longest
//! route duration), then the sum of durations. Every move is priced in O(1) per position from
//! distance deltas turned into durations with the receiving route's speed and the task's
//! service for that agent, and its limits are checked from the same numbers; an accepted move
//! is then re-optimised and re-checked on exact, recomputed values, so what is stored is always
//! an exact, feasible plan.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{bound, improve, Setting};
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::model::solution::{Changes, Costs, Reason, ReasonCode, Route, Solution, Unassigned};
use crate::options::Options;
use crate::plan::objective::{Objective, RouteCosts};
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};

use crate::tour::local::{Seeds, TourOpt};
use crate::tour::{at, tour_cost};

/// How many nearest tasks each task keeps as move partners.
const TASK_NEIGHBOURS: usize = 10;

/// With at most this many agents every agent is a candidate for every task; above it, the
/// nearest starts' agents and those serving the task's nearest tasks.
const ALL_AGENTS_MAX: usize = 32;

/// Tours longer than this price insertions only next to the task's nearest tasks.
const FULL_SCAN_MAX: usize = 48;

/// A failed estimate within this fraction is still re-optimised and re-judged.
const TRIAL_SLACK: f64 = 0.02;

/// Ruin and recreate: the average number of tasks removed, the longest string.
const AVERAGE_REMOVED: usize = 10;
const MAX_STRING: usize = 10;

/// The price of a unit of duration above the target, against a unit of total.
const EXCESS_WEIGHT: f64 = 10.0;

/// The state the search mutates: tours with their exact distance, service time and duration,
/// and the tasks no route serves.
#[derive(Clone)]
pub(super) struct State {
    pub tours: Vec<Vec<u32>>,
    pub dist: Vec<f64>,
    serv: Vec<f64>,
    pub loads: RouteCosts,
    route_of: Vec<u32>,
    pos: Vec<u32>,
    pub pool: Vec<u32>,
    /// While a step is journaled (`begin`), each route it changes as it was before: (agent,
    /// tour, distance, service, duration).
    saved: Vec<(usize, Vec<u32>, f64, f64, f64)>,
    journal: bool,
}

impl State {
    fn reindex(&mut self, r: usize) {
        for (i, &t) in self.tours[r].iter().enumerate() {
            self.route_of[t as usize] = r as u32;
            self.pos[t as usize] = i as u32;
        }
    }

    /// (tasks left out, makespan, total): smaller is better, in that order.
    fn value(&self) -> (usize, Objective) {
        (self.pool.len(), self.loads.objective())
    }

    pub fn value_better_than(&self, other: &State) -> bool {
        better(self.value(), other.value())
    }

    /// Starts journaling the routes a step changes, so that `rollback` can undo it.
    pub fn begin(&mut self) {
        self.saved.clear();
        self.journal = true;
    }

    /// Keeps what the step did.
    pub fn commit(&mut self) {
        self.saved.clear();
        self.journal = false;
    }

    /// Undoes the journaled step: every changed route as it was, and the `pool` from before.
    pub fn rollback(&mut self, pool: Vec<u32>) {
        let saved = std::mem::take(&mut self.saved);
        for (g, ..) in &saved {
            for &t in &self.tours[*g] {
                self.route_of[t as usize] = u32::MAX;
            }
        }
        for (g, tour, d, sv, cost) in saved {
            self.tours[g] = tour;
            self.dist[g] = d;
            self.serv[g] = sv;
            self.loads.set(g, cost);
            self.reindex(g);
        }
        self.pool = pool;
        self.journal = false;
    }

    /// The journaled routes with their durations before the step.
    pub fn saved(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.saved.iter().map(|s| (s.0, s.4))
    }

    /// Journals route `g` if a step is journaled and it is not yet.
    fn save(&mut self, g: usize) {
        if self.journal && !self.saved.iter().any(|s| s.0 == g) {
            let old = (
                g,
                self.tours[g].clone(),
                self.dist[g],
                self.serv[g],
                self.loads.cost(g),
            );
            self.saved.push(old);
        }
    }

    /// Takes route `g`'s tour out to change it (journaled first); `set_route` puts it back.
    pub fn take(&mut self, g: usize) -> Vec<u32> {
        self.save(g);
        std::mem::take(&mut self.tours[g])
    }
}

fn better(a: (usize, Objective), b: (usize, Objective)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1.better_than(&b.1))
}

/// What every search step reads (the setting, candidate lists, which tasks any agent can
/// serve) and its own scratch space: one per thread.
pub(super) struct Search<'s, 'a, M: Metric> {
    pub s: &'s Setting<'a, M>,
    pub cands: &'s Candidates,
    pub opt: TourOpt,
    pub targets: Vec<u32>,
    pub servable: &'s [bool],
}

impl<'s, 'a, M: Metric> Search<'s, 'a, M> {
    /// Distance and service time of tour `tour` of agent `g`, summed in visiting order.
    pub fn measure(&self, g: usize, tour: &[u32]) -> (f64, f64) {
        let d = if tour.is_empty() {
            self.s.ends.idle(g)
        } else {
            tour_cost(&self.s.ends, g, tour)
        };
        (
            d,
            tour.iter()
                .map(|&t| self.s.rules.serve(g, t as usize))
                .sum(),
        )
    }

    /// Re-optimises tour `tour` of agent `g` near `seeds` and returns its exact measures.
    pub fn reoptimise(&mut self, g: usize, tour: &mut [u32], seeds: &[u32]) -> (f64, f64) {
        if !tour.is_empty() {
            self.opt
                .optimize(&self.s.ends, self.cands, g, tour, Seeds::Only(seeds));
        }
        self.measure(g, tour)
    }

    pub fn set_route(&self, st: &mut State, g: usize, tour: Vec<u32>, (d, sv): (f64, f64)) {
        st.save(g);
        st.tours[g] = tour;
        st.dist[g] = d;
        st.serv[g] = sv;
        st.loads.set(g, self.s.rules.duration(g, d, sv));
        st.reindex(g);
    }

    /// The agents task node `t` may move to, other than `skip`.
    fn collect_targets(&mut self, st: &State, t: usize, skip: usize) {
        self.targets.clear();
        let k = self.s.k;
        let rules = &self.s.rules;
        if k <= ALL_AGENTS_MAX {
            self.targets.extend(
                (0..k as u32).filter(|&g| g as usize != skip && rules.may_serve(g as usize, t)),
            );
            return;
        }
        let near = self.cands.tasks(t).iter().filter_map(|&u| {
            let r = st.route_of[u as usize];
            (r != u32::MAX).then_some(r)
        });
        for g in self.cands.depots(t - k).iter().copied().chain(near) {
            if g as usize != skip && rules.may_serve(g as usize, t) && !self.targets.contains(&g) {
                self.targets.push(g);
            }
        }
        if self.targets.is_empty() {
            self.targets.extend(
                (0..k as u32).filter(|&g| g as usize != skip && rules.may_serve(g as usize, t)),
            );
        }
    }

    /// The cheapest place to insert task node `t` into route `g`: (index, added distance).
    fn cheapest(&self, st: &State, g: usize, t: usize) -> (usize, f64) {
        let m = &self.s.ends;
        let tour = &st.tours[g];
        let added = |q: usize| {
            let (u, v) = (at(tour, g, q), at(tour, g, q + 1));
            m.dist(u, t) + m.dist(t, v) - m.dist(u, v)
        };
        let mut best = (0, f64::INFINITY);
        let mut consider = |q: usize| {
            let c = added(q);
            if c < best.1 {
                best = (q, c);
            }
        };
        let mut near = false;
        if tour.len() > FULL_SCAN_MAX {
            for &u in self.cands.tasks(t) {
                if st.route_of[u as usize] as usize == g {
                    let p = st.pos[u as usize] as usize;
                    consider(p);
                    consider(p + 1);
                    near = true;
                }
            }
        }
        if !near {
            (0..=tour.len()).for_each(&mut consider);
        }
        best
    }

    /// The insertion of `t` into `g` if it keeps `g`'s limits: (index, distance, service,
    /// duration) after it.
    fn insertion(&self, st: &State, g: usize, t: usize) -> Option<(usize, f64, f64, f64)> {
        let rules = &self.s.rules;
        let (q, add) = self.cheapest(st, g, t);
        let d = st.dist[g] + add;
        let sv = st.serv[g] + rules.serve(g, t);
        let dur = rules.duration(g, d, sv);
        rules
            .fits(g, st.tours[g].len() + 1, d, dur)
            .then_some((q, d, sv, dur))
    }

    /// Applies an insertion of `t` into `g` at `q`, re-optimised, if the exact result keeps the
    /// limits; returns whether it did.
    fn insert(&mut self, st: &mut State, g: usize, q: usize, t: usize) -> bool {
        let mut tour = st.tours[g].clone();
        tour.insert(q, t as u32);
        let measured = self.reoptimise(g, &mut tour, &[t as u32]);
        let dur = self.s.rules.duration(g, measured.0, measured.1);
        if !self.s.rules.fits(g, tour.len(), measured.0, dur) {
            return false;
        }
        self.set_route(st, g, tour, measured);
        true
    }

    /// Inserts pooled task `t` where it raises (makespan, total) least; returns whether it did.
    fn place(&mut self, st: &mut State, t: usize) -> bool {
        self.collect_targets(st, t, usize::MAX);
        let mut best: Option<(Objective, usize, usize)> = None;
        for i in 0..self.targets.len() {
            let g = self.targets[i] as usize;
            if let Some((q, _, _, dur)) = self.insertion(st, g, t) {
                let obj = st.loads.after(g, dur, g, dur);
                let obj = Objective {
                    max: obj.max,
                    total: st.loads.total() - st.loads.cost(g) + dur,
                };
                if best.is_none_or(|(b, ..)| obj.better_than(&b)) {
                    best = Some((obj, g, q));
                }
            }
        }
        match best {
            Some((_, g, q)) => self.insert(st, g, q, t),
            None => false,
        }
    }

    /// Moves task node `t` to the route that improves the plan most, if one does.
    fn relocate(&mut self, st: &mut State, t: usize) -> bool {
        let rules = &self.s.rules;
        let m = &self.s.ends;
        let r = st.route_of[t] as usize;
        let p = st.pos[t] as usize + 1;
        let tour = &st.tours[r];
        let (prev, next) = (at(tour, r, p - 1), at(tour, r, p + 1));
        let d_r = st.dist[r] + m.dist(prev, next) - m.dist(prev, t) - m.dist(t, next);
        let d_r = if tour.len() == 1 { m.idle(r) } else { d_r };
        let sv_r = st.serv[r] - rules.serve(r, t);
        let cost_r = rules.duration(r, d_r, sv_r);
        if !rules.fits(r, tour.len() - 1, d_r, cost_r) {
            return false;
        }
        self.collect_targets(st, t, r);
        let current = st.loads.objective();
        let mut best: Option<(Objective, usize, usize, f64)> = None;
        for i in 0..self.targets.len() {
            let g = self.targets[i] as usize;
            if let Some((q, _, _, dur)) = self.insertion(st, g, t) {
                let obj = st.loads.after(r, cost_r, g, dur);
                if best.is_none_or(|(b, ..)| obj.better_than(&b)) {
                    best = Some((obj, g, q, dur));
                }
            }
        }
        let Some((estimate, g, q, cost_g)) = best else {
            return false;
        };
        let worth = estimate.better_than(&current)
            || (estimate.max <= current.max * (1.0 + TRIAL_SLACK)
                && estimate.total - current.total < TRIAL_SLACK * (st.loads.cost(r) + cost_g));
        if !worth {
            return false;
        }
        let mut from = st.tours[r].clone();
        from.remove(p - 1);
        let mut to = st.tours[g].clone();
        to.insert(q, t as u32);
        self.apply_pair(
            st,
            current,
            (r, from, &[prev as u32, next as u32]),
            (g, to, &[t as u32]),
        )
    }

    /// Re-optimises the new tours of routes `r` and `g` near their seeds and stores both if the
    /// exact result keeps their limits and improves on `current`; returns whether it did.
    fn apply_pair(
        &mut self,
        st: &mut State,
        current: Objective,
        (r, mut from, seeds_r): (usize, Vec<u32>, &[u32]),
        (g, mut to, seeds_g): (usize, Vec<u32>, &[u32]),
    ) -> bool {
        let mf = self.reoptimise(r, &mut from, seeds_r);
        let mt = self.reoptimise(g, &mut to, seeds_g);
        let rules = &self.s.rules;
        let (cf, ct) = (rules.duration(r, mf.0, mf.1), rules.duration(g, mt.0, mt.1));
        if !rules.fits(r, from.len(), mf.0, cf) || !rules.fits(g, to.len(), mt.0, ct) {
            return false;
        }
        if !st.loads.after(r, cf, g, ct).better_than(&current) {
            return false;
        }
        self.set_route(st, r, from, mf);
        self.set_route(st, g, to, mt);
        true
    }

    /// Exchanges task node `t` with one of its nearest tasks on another route, each taking the
    /// other's place, if that improves the plan. This is the move a route at its limit needs:
    /// it can take no task without giving one.
    fn swap(&mut self, st: &mut State, t: usize) -> bool {
        let rules = &self.s.rules;
        let m = &self.s.ends;
        let r = st.route_of[t] as usize;
        let p = st.pos[t] as usize + 1;
        let (pr, nr) = (at(&st.tours[r], r, p - 1), at(&st.tours[r], r, p + 1));
        let current = st.loads.objective();
        let mut best: Option<(Objective, usize)> = None;
        for &u in self.cands.tasks(t) {
            let u = u as usize;
            let g = st.route_of[u];
            if g == u32::MAX || g as usize == r {
                continue;
            }
            let g = g as usize;
            if !rules.may_serve(g, t) || !rules.may_serve(r, u) {
                continue;
            }
            let q = st.pos[u] as usize + 1;
            let (pg, ng) = (at(&st.tours[g], g, q - 1), at(&st.tours[g], g, q + 1));
            let d_r = st.dist[r] - m.dist(pr, t) - m.dist(t, nr) + m.dist(pr, u) + m.dist(u, nr);
            let d_g = st.dist[g] - m.dist(pg, u) - m.dist(u, ng) + m.dist(pg, t) + m.dist(t, ng);
            let sv_r = st.serv[r] - rules.serve(r, t) + rules.serve(r, u);
            let sv_g = st.serv[g] - rules.serve(g, u) + rules.serve(g, t);
            let (c_r, c_g) = (rules.duration(r, d_r, sv_r), rules.duration(g, d_g, sv_g));
            if !rules.fits(r, st.tours[r].len(), d_r, c_r)
                || !rules.fits(g, st.tours[g].len(), d_g, c_g)
            {
                continue;
            }
            let obj = st.loads.after(r, c_r, g, c_g);
            let worth = obj.better_than(&current)
                || (obj.max <= current.max * (1.0 + TRIAL_SLACK)
                    && obj.total - current.total < TRIAL_SLACK * (c_r + c_g));
            if worth && best.is_none_or(|(b, _)| obj.better_than(&b)) {
                best = Some((obj, u));
            }
        }
        let Some((_, u)) = best else {
            return false;
        };
        let g = st.route_of[u] as usize;
        let q = st.pos[u] as usize;
        let mut from = st.tours[r].clone();
        from[p - 1] = u as u32;
        let mut to = st.tours[g].clone();
        to[q] = t as u32;
        self.apply_pair(st, current, (r, from, &[u as u32]), (g, to, &[t as u32]))
    }

    /// Relocates task node `t`, or failing that swaps it; returns whether the plan changed.
    fn shift(&mut self, st: &mut State, t: usize) -> bool {
        st.route_of[t] != u32::MAX && (self.relocate(st, t) || self.swap(st, t))
    }

    /// Passes of relocations and swaps over the free tasks, at most `passes`, until one changes
    /// nothing: the improvement phase's descent from each shared best.
    pub fn local_search(&mut self, st: &mut State, passes: u32) -> bool {
        let k = self.s.k;
        let mut changed = false;
        for _ in 0..passes {
            let mut moved = false;
            for t in k..k + self.s.n {
                if self.s.is_free(t) && self.shift(st, t) {
                    moved = true;
                }
            }
            changed |= moved;
            if !moved {
                break;
            }
        }
        st.loads.resum();
        changed
    }

    /// Passes of pool insertions and relocations until one changes nothing or time is up.
    fn descend(
        &mut self,
        st: &mut State,
        rng: &mut ChaCha8Rng,
        watch: &mut RunControl,
    ) -> (u32, Option<StopReason>) {
        let k = self.s.k;
        let mut order: Vec<u32> = (k..k + self.s.n)
            .filter(|&t| self.s.is_free(t))
            .map(|t| t as u32)
            .collect();
        let mut pass = 0;
        loop {
            if watch.passes_exhausted(pass) {
                return (pass, watch.stopped());
            }
            order.shuffle(rng);
            let mut moved = 0u64;
            let pool = std::mem::take(&mut st.pool);
            for t in pool {
                if self.servable[t as usize - k] && self.place(st, t as usize) {
                    moved += 1;
                } else {
                    st.pool.push(t);
                }
            }
            for (i, &t) in order.iter().enumerate() {
                if i % 64 == 0 {
                    if let Some(reason) = watch.tick(Phase::Search, pass, &st.loads) {
                        watch.moves += moved;
                        return (pass, Some(reason));
                    }
                }
                if self.shift(st, t as usize) {
                    moved += 1;
                }
            }
            pass += 1;
            watch.moves += moved;
            st.loads.resum();
            if let Some(reason) = watch.milestone_plan(Phase::Search, pass, &st.loads, &st.tours) {
                return (pass, Some(reason));
            }
            if moved == 0 {
                return (pass, None);
            }
        }
    }

    /// Removes strings of tasks near a random seed into `removed`; returns the routes touched.
    pub fn ruin(
        &mut self,
        st: &mut State,
        rng: &mut ChaCha8Rng,
        removed: &mut Vec<u32>,
    ) -> Vec<usize> {
        let k = self.s.k;
        let n = self.s.n;
        let longest = &st.tours[st.loads.argmax()];
        let seed = if rng.random_bool(0.5) && !longest.is_empty() {
            longest[rng.random_range(0..longest.len())]
        } else {
            (k + rng.random_range(0..n)) as u32
        };
        let strings = rng.random_range(1..=(2 * AVERAGE_REMOVED / MAX_STRING).max(2));
        let mut touched = Vec::new();
        let near: Vec<u32> = std::iter::once(seed)
            .chain(self.cands.tasks(seed as usize).iter().copied())
            .collect();
        for u in near {
            if touched.len() == strings {
                break;
            }
            let r = st.route_of[u as usize];
            if r == u32::MAX || touched.contains(&(r as usize)) {
                continue;
            }
            let r = r as usize;
            let len = st.tours[r].len();
            let l = rng.random_range(1..=MAX_STRING.min(len));
            let at_pos = st.pos[u as usize] as usize;
            let lo = at_pos.saturating_sub(l - 1);
            let hi = at_pos.min(len - l);
            let start = rng.random_range(lo..=hi);
            let mut tour = st.take(r);
            for t in tour.drain(start..start + l) {
                st.route_of[t as usize] = u32::MAX;
                removed.push(t);
            }
            let measured = self.measure(r, &tour);
            self.set_route(st, r, tour, measured);
            touched.push(r);
        }
        touched
    }

    /// Reinserts `removed` (and the pool) where each costs least, a route pushed past `target`
    /// paying `EXCESS_WEIGHT` per unit; a task that fits nowhere goes to the pool.
    pub fn recreate(
        &mut self,
        st: &mut State,
        rng: &mut ChaCha8Rng,
        mut removed: Vec<u32>,
        target: f64,
        touched: &mut Vec<usize>,
    ) {
        let k = self.s.k;
        let (retry, keep): (Vec<u32>, Vec<u32>) = std::mem::take(&mut st.pool)
            .into_iter()
            .partition(|&t| self.servable[t as usize - k]);
        st.pool = keep;
        removed.extend(retry);
        match rng.random_range(0..3) {
            0 => removed.shuffle(rng),
            1 => removed.sort_by(|&a, &b| {
                self.far(b as usize)
                    .total_cmp(&self.far(a as usize))
                    .then(a.cmp(&b))
            }),
            _ => removed
                .sort_by_key(|&t| std::cmp::Reverse(self.s.rules.serve(0, t as usize).to_bits())),
        }
        for t in removed {
            let t = t as usize;
            self.collect_targets(st, t, usize::MAX);
            let mut best: Option<(f64, usize, usize)> = None;
            for i in 0..self.targets.len() {
                let g = self.targets[i] as usize;
                if let Some((q, _, _, dur)) = self.insertion(st, g, t) {
                    let old = st.loads.cost(g);
                    let price = EXCESS_WEIGHT * ((dur - target).max(0.0) - (old - target).max(0.0))
                        + (dur - old);
                    if rng.random::<f64>() < 0.01 {
                        continue;
                    }
                    if best.is_none_or(|(b, ..)| price < b) {
                        best = Some((price, g, q));
                    }
                }
            }
            match best {
                Some((_, g, q)) => {
                    let mut tour = st.take(g);
                    tour.insert(q, t as u32);
                    let measured = self.measure(g, &tour);
                    self.set_route(st, g, tour, measured);
                    if !touched.contains(&g) {
                        touched.push(g);
                    }
                }
                None => st.pool.push(t as u32),
            }
        }
    }

    /// Takes the free part of each warm route (after its locked prefix) as the agent's tour,
    /// leaving out the tasks it may no longer serve and, from the end, those that break its
    /// limits; what is left out is placed by the construction like any other free task.
    fn start_from(&mut self, st: &mut State, warm: &[Vec<usize>]) {
        let (k, rules) = (self.s.k, &self.s.rules);
        for (g, route) in warm.iter().enumerate() {
            let mut tour: Vec<u32> = route
                .iter()
                .map(|&t| k + t)
                .filter(|&t| self.s.is_free(t) && self.servable[t - k] && rules.may_serve(g, t))
                .map(|t| t as u32)
                .collect();
            loop {
                let (d, sv) = self.measure(g, &tour);
                if tour.is_empty() || rules.fits(g, tour.len(), d, rules.duration(g, d, sv)) {
                    self.set_route(st, g, tour, (d, sv));
                    break;
                }
                tour.pop();
            }
        }
        st.loads.resum();
    }

    /// How far task node `t` is from its nearest start, for the far-first order.
    fn far(&self, t: usize) -> f64 {
        self.s
            .ends
            .dist(self.cands.depots(t - self.s.k)[0] as usize, t)
    }
}

/// Runs the fleet pipeline (for either algorithm: the service refuses `paper` with fleet
/// fields at `/options/algorithm`, so only a library caller can ask for it here). `points` are
/// the plane coordinates of the base nodes (Euclidean problems), for k-d-tree candidate lists;
/// otherwise rows are scanned. `warm`: the starting plan (per agent, task indices, locked
/// prefixes included), which the result is never worse than when it keeps every rule.
pub(crate) fn run<M: Metric>(
    s: &Setting<M>,
    points: Option<&[[f64; 2]]>,
    options: &Options,
    mut watch: RunControl,
    warm: Option<Vec<Vec<usize>>>,
) -> Solution {
    let (k, n) = (s.k, s.n);
    let cands = match points {
        Some(p) => {
            let mut nodes: Vec<[f64; 2]> = (0..k).map(|g| p[s.ends.start[g]]).collect();
            nodes.extend_from_slice(&p[k..k + n]);
            Candidates::planar(&nodes, k, options.neighbors, TASK_NEIGHBOURS)
        }
        None => Candidates::scan(&s.ends, k, n, options.neighbors, TASK_NEIGHBOURS),
    };
    let servable: Vec<bool> = (0..n)
        .map(|i| s.free[i] && s.unservable(k + i).is_none())
        .collect();
    let lower_bound = bound::lower_bound(s, &servable);
    watch.set_lower_bound(Some(lower_bound));
    let mut search = Search {
        s,
        cands: &cands,
        opt: TourOpt::new(k + n),
        targets: Vec::new(),
        servable: &servable,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);

    // The first plan: every idle route, then each task (farthest from every agent first) where
    // it raises (makespan, total) least.
    let mut st = State {
        tours: vec![Vec::new(); k],
        dist: (0..k).map(|g| s.ends.idle(g)).collect(),
        serv: vec![0.0; k],
        loads: RouteCosts::new(
            (0..k)
                .map(|g| s.rules.duration(g, s.ends.idle(g), 0.0))
                .collect(),
        ),
        route_of: vec![u32::MAX; k + n],
        pos: vec![u32::MAX; k + n],
        pool: Vec::new(),
        saved: Vec::new(),
        journal: false,
    };
    if let Some(warm) = &warm {
        search.start_from(&mut st, warm);
    }
    let mut order: Vec<usize> = (k..k + n)
        .filter(|&t| s.is_free(t) && st.route_of[t] == u32::MAX)
        .collect();
    let nearest: Vec<f64> = (0..n)
        .map(|i| {
            (0..k)
                .map(|g| s.through(g, k + i))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    order.sort_by(|&a, &b| nearest[b - k].total_cmp(&nearest[a - k]).then(a.cmp(&b)));
    for t in order {
        if !(search.servable[t - k] && search.place(&mut st, t)) {
            st.pool.push(t as u32);
        }
    }
    st.loads.resum();
    watch.milestone_plan(Phase::Construct, 0, &st.loads, &st.tours);
    let (mut passes, mut stopped) = search.descend(&mut st, &mut rng, &mut watch);
    if stopped.is_none() && (options.time_limit.is_some() || options.iterations.is_some()) {
        // The improvement starts from the polished plan, as the main pipeline's does.
        improve::polish(&search, &mut st);
        let (best, reason, epochs) =
            improve::improve(&search, st, options, &mut watch, passes, lower_bound);
        st = best;
        stopped = reason;
        passes = passes.saturating_add(epochs);
    }
    if !matches!(stopped, Some(StopReason::Cancelled)) {
        improve::polish(&search, &mut st);
    }
    finish(s, &search, st, passes, stopped, watch, lower_bound, warm)
}

/// Builds the solution: each route's distance, times and schedule summed in visiting order
/// (locked prefix first), the tasks left out with their reasons, and with a warm start its
/// costs and the changes from it.
#[allow(clippy::too_many_arguments)]
fn finish<M: Metric>(
    s: &Setting<M>,
    search: &Search<M>,
    st: State,
    passes: u32,
    stopped: Option<StopReason>,
    mut watch: RunControl,
    lower_bound: f64,
    warm: Option<Vec<Vec<usize>>>,
) -> Solution {
    let k = s.k;
    let rules = &s.rules;
    let routes: Vec<Route> = st
        .tours
        .iter()
        .enumerate()
        .map(|(g, tour)| {
            let full: Vec<u32> = s.prefix[g].iter().chain(tour).copied().collect();
            s.route(g, &full)
        })
        .collect();
    let loads = RouteCosts::new(routes.iter().map(|r| r.cost).collect());
    watch.milestone_plan(Phase::Polish, passes, &loads, &st.tours);
    let mut pool = st.pool.clone();
    pool.sort_unstable();
    let unassigned: Vec<Unassigned> = pool
        .iter()
        .map(|&t| {
            let t = t as usize;
            let reasons = s.unservable(t).unwrap_or_else(|| {
                let g = (0..k)
                    .find(|&g| rules.alone(g, t, s.through(g, t)).is_none())
                    .unwrap_or(0);
                vec![Reason {
                    code: ReasonCode::NoRoom,
                    agent: Some(g),
                    detail: "it fits this agent alone, but no route of this plan had room for it"
                        .into(),
                }]
            });
            Unassigned {
                task: t - k,
                reasons,
            }
        })
        .collect();
    // The bound is over the servable tasks: it holds for this plan only if it serves them all.
    let all_servable_served = pool.iter().all(|&t| !search.servable[t as usize - k]);
    let (warm_start, changes) = match &warm {
        Some(plan) => {
            let given: Vec<Route> = plan
                .iter()
                .enumerate()
                .map(|(g, r)| {
                    // An agent out keeps nothing: its tasks are unrouted in the start.
                    let nodes: Vec<u32> = match s.available[g] {
                        true => r.iter().map(|&t| (k + t) as u32).collect(),
                        false => Vec::new(),
                    };
                    s.route(g, &nodes)
                })
                .collect();
            (
                Some(Costs::of(&given, s.n)),
                Some(Changes::between(plan, &routes, s.n)),
            )
        }
        None => (None, None),
    };
    Solution {
        max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
        total_cost: routes.iter().map(|r| r.cost).sum(),
        routes,
        passes,
        moves_accepted: watch.moves,
        elapsed: watch.elapsed(),
        stop_reason: stopped.unwrap_or(StopReason::Converged),
        lower_bound: all_servable_served.then_some(lower_bound),
        unassigned,
        convergence: watch.into_curve(),
        warm_start,
        changes,
    }
}
