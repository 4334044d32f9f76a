//! Recreate: greedy insertion with blinks, priced so that the makespan is not refilled: a
//! route pushed past the target pays `EXCESS_WEIGHT` per unit of excess.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Worker;
use crate::metric::Metric;

/// The chance of skipping a position (SISR's blinks), for diversity.
const BLINK: f64 = 0.01;

/// The price of one unit of route length above the target, against one unit of total.
const EXCESS_WEIGHT: f64 = 10.0;

/// Tours longer than this are priced only next to the task's nearest tasks.
const FULL_SCAN_MAX: usize = 48;

/// How many empty routes an insertion looks at (the nearest depot among them wins).
const EMPTY_LOOKED_AT: usize = 16;

impl<M: Metric> Worker<'_, M> {
    /// Inserts every task of `self.removed` back, in a random, far-first or near-first order.
    pub(super) fn recreate(&mut self, rng: &mut ChaCha8Rng, target: f64) {
        let mut removed = std::mem::take(&mut self.removed);
        let m = self.m;
        let k = self.agents;
        let key = |t: u32| m.dist(self.cands.depots(t as usize - k)[0] as usize, t as usize);
        match rng.random_range(0..10) {
            0..=3 => removed.shuffle(rng),
            4..=7 => removed.sort_by(|&a, &b| key(b).total_cmp(&key(a)).then(a.cmp(&b))),
            _ => removed.sort_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b))),
        }
        for &t in &removed {
            self.insert(rng, t as usize, target);
        }
        removed.clear();
        self.removed = removed;
    }

    fn insert(&mut self, rng: &mut ChaCha8Rng, t: usize, target: f64) {
        self.targets.clear();
        let k = self.agents;
        for &g in self.cands.depots(t - k) {
            if !self.targets.contains(&g) {
                self.targets.push(g);
            }
        }
        for &u in self.cands.tasks(t) {
            let g = self.plan.route_of[u as usize];
            if g != u32::MAX && !self.targets.contains(&g) {
                self.targets.push(g);
            }
        }
        // An idle agent is always a candidate, or a route emptied by a ruin (say, one of many
        // agents sharing a depot) might never be offered a task again.
        let idle = self
            .empty
            .iter()
            .take(EMPTY_LOOKED_AT)
            .copied()
            .min_by(|&a, &b| {
                self.m
                    .dist(a as usize, t)
                    .total_cmp(&self.m.dist(b as usize, t))
            });
        if let Some(g) = idle {
            if !self.targets.contains(&g) {
                self.targets.push(g);
            }
        }
        let mut best: Option<(f64, usize, usize, f64)> = None;
        for i in 0..self.targets.len() {
            let g = self.targets[i] as usize;
            if let Some((q, delta)) = self.cheapest(rng, g, t) {
                let length = self.plan.loads.cost(g) + delta;
                let score = delta + EXCESS_WEIGHT * (length - target).max(0.0);
                if best.is_none_or(|b| score < b.0) {
                    best = Some((score, g, q, length));
                }
            }
        }
        let (_, g, q, length) = best.unwrap_or_else(|| {
            // Every position blinked: fall back to the nearest depot's agent, at the end.
            let g = self.cands.depots(t - k)[0] as usize;
            let q = self.plan.tours[g].len();
            let c = self.plan.loads.cost(g) + self.insertion_delta(g, q, t);
            (0.0, g, q, c)
        });
        self.save(g);
        self.plan.tours[g].insert(q, t as u32);
        self.plan.loads.set(g, length);
        self.plan.reindex(g);
        self.note_emptiness(g);
        self.dirty.push(t as u32);
    }

    fn insertion_delta(&self, g: usize, q: usize, t: usize) -> f64 {
        let tour = &self.plan.tours[g];
        let u = if q == 0 { g } else { tour[q - 1] as usize };
        let v = if q == tour.len() { g } else { tour[q] as usize };
        self.m.dist(u, t) + self.m.dist(t, v) - self.m.dist(u, v)
    }

    /// The cheapest non-blinked position for `t` in tour `g`.
    fn cheapest(&self, rng: &mut ChaCha8Rng, g: usize, t: usize) -> Option<(usize, f64)> {
        let len = self.plan.tours[g].len();
        let mut best: Option<(usize, f64)> = None;
        // Positions left before the next blink: drawing the gap once (it is geometric) costs
        // one random number per blink instead of one per position.
        let mut gap = blink_gap(rng);
        let mut consider = |q: usize, rng: &mut ChaCha8Rng| {
            if gap == 0 {
                gap = blink_gap(rng);
                return;
            }
            gap -= 1;
            let d = self.insertion_delta(g, q, t);
            if best.is_none_or(|b| d < b.1) {
                best = Some((q, d));
            }
        };
        let mut near = false;
        if len > FULL_SCAN_MAX {
            for &u in self.cands.tasks(t) {
                if self.plan.route_of[u as usize] as usize == g {
                    let p = self.plan.pos[u as usize] as usize;
                    consider(p, rng);
                    consider(p + 1, rng);
                    near = true;
                }
            }
        }
        if !near && len > FULL_SCAN_MAX && !self.far_scan {
            // A long route none of whose tasks is near `t` (a nearby depot's), at scale: only
            // next to the depot, as the passes do, rather than O(route) prices per insertion.
            consider(0, rng);
            consider(len, rng);
        } else if !near {
            for q in 0..=len {
                consider(q, rng);
            }
        }
        best
    }
}

/// How many positions are considered before the next one blinks: geometric with parameter
/// `BLINK`, so each position blinks with that chance, independently.
fn blink_gap(rng: &mut ChaCha8Rng) -> u32 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    (u.ln() / (1.0 - BLINK).ln()).floor().min(u32::MAX as f64) as u32
}
