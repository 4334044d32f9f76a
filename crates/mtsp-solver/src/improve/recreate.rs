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

/// The load term's weight in an insertion's price, against its weight in the score (at scale
/// only: `Worker::load` is 0 below `FAR_SCAN_TASKS`). The acceptance alone cannot make a light
/// route take a task that recreate never puts there; at 5 a task goes to a route at the target
/// rather than to one at half of it only if its detour there is under half of the other's.
/// Factors 10 and 20 ended higher (BENCHMARKS.md, "A load term at scale").
const LOAD_IN_RECREATE: f64 = 5.0;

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
                let score = delta
                    + EXCESS_WEIGHT * (length - target).max(0.0)
                    + LOAD_IN_RECREATE * (self.load(length) - self.load(self.plan.loads.cost(g)));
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
        self.plan.reindex_from(g, q);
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
    fn cheapest(&mut self, rng: &mut ChaCha8Rng, g: usize, t: usize) -> Option<(usize, f64)> {
        let len = self.plan.tours[g].len();
        // Positions left before the next blink: drawing the gap once (it is geometric) costs
        // one random number per blink instead of one per position.
        let mut gap = blink_gap(rng);
        // Beside each of the task's nearest tasks on a long route. At scale each position is
        // priced once: those neighbours mostly ride the route next to one another, so the
        // listed order names many positions twice, and recreate was a third of the
        // improvement phase (BENCHMARKS.md, "Sampled borders, and each position priced
        // once"). Smaller problems keep the listed order, and their plans.
        let mut beside = std::mem::take(&mut self.beside);
        beside.clear();
        if len > FULL_SCAN_MAX {
            for &u in self.cands.tasks(t) {
                if self.plan.route_of[u as usize] as usize == g {
                    let p = self.plan.pos[u as usize] as usize;
                    beside.extend([p, p + 1]);
                }
            }
            if !self.far_scan {
                beside.sort_unstable();
                beside.dedup();
            }
        }
        let this = &*self;
        let mut price = |q: usize| {
            if gap == 0 {
                gap = blink_gap(rng);
                return None;
            }
            gap -= 1;
            Some(this.insertion_delta(g, q, t))
        };
        let found = if len <= FULL_SCAN_MAX {
            lowest(0..=len, &mut price)
        } else if !beside.is_empty() {
            lowest(beside.iter().copied(), &mut price)
        } else if self.far_scan {
            strided(len, &mut price)
        } else {
            // At scale: only next to the depot, as the passes do, rather than O(route) prices
            // per insertion.
            lowest([0, len], &mut price)
        };
        self.beside = beside;
        found
    }
}

/// The lowest priced of `positions` (the first on ties); `price` is `None` for a blinked one.
fn lowest(
    positions: impl IntoIterator<Item = usize>,
    price: &mut impl FnMut(usize) -> Option<f64>,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for q in positions {
        if let Some(d) = price(q) {
            if best.is_none_or(|b| d < b.1) {
                best = Some((q, d));
            }
        }
    }
    best
}

/// The cheapest position in a long route none of whose tasks is near the inserted one: every
/// `stride`-th of its `len + 1` positions (stride √len), then every one around the best of
/// those. A tour runs through neighbouring places, so its prices change little between
/// neighbouring positions and the cheapest is seldom missed; and such a route seldom wins
/// (0.4% of the insertions on rl5915 with 3 routes). Pricing all of it took four fifths of the
/// improvement phase's time there; pricing √len of it runs three times the epochs in 10 s.
fn strided(len: usize, price: &mut impl FnMut(usize) -> Option<f64>) -> Option<(usize, f64)> {
    let stride = ((len as f64).sqrt() as usize).max(1);
    let sampled = lowest((0..=len).step_by(stride).chain([len]), price)?;
    let around = sampled.0.saturating_sub(stride - 1)..=(sampled.0 + stride - 1).min(len);
    match lowest(around, price) {
        Some(refined) if refined.1 < sampled.1 => Some(refined),
        _ => Some(sampled),
    }
}

/// How many positions are considered before the next one blinks: geometric with parameter
/// `BLINK`, so each position blinks with that chance, independently.
fn blink_gap(rng: &mut ChaCha8Rng) -> u32 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    (u.ln() / (1.0 - BLINK).ln()).floor().min(u32::MAX as f64) as u32
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    /// The price of inserting `p` at each position of a tour from `depot` through `stops`.
    fn prices(depot: [f64; 2], stops: &[[f64; 2]], p: [f64; 2]) -> Vec<f64> {
        let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let at = |q: usize| {
            if q == 0 || q > stops.len() {
                depot
            } else {
                stops[q - 1]
            }
        };
        (0..=stops.len())
            .map(|q| d(at(q), p) + d(p, at(q + 1)) - d(at(q), at(q + 1)))
            .collect()
    }

    #[test]
    fn the_strided_scan_finds_the_cheapest_position_beside_a_tour_around_a_circle() {
        // A tour around most of a circle from a depot at its centre, and tasks outside it in
        // every direction: the strided scan must find what pricing every position finds.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for len in [49, 64, 200, 2000] {
            let stops: Vec<[f64; 2]> = (0..len)
                .map(|i| {
                    let a = 5.5 * i as f64 / len as f64;
                    [100.0 * a.cos(), 100.0 * a.sin()]
                })
                .collect();
            for _ in 0..50 {
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let r = rng.random_range(105.0..400.0);
                let all = prices([0.0, 0.0], &stops, [r * a.cos(), r * a.sin()]);
                let full = lowest(0..=len, &mut |q| Some(all[q])).unwrap();
                let found = strided(len, &mut |q| Some(all[q])).unwrap();
                assert_eq!(found.1, full.1, "len {len}, angle {a}, radius {r}");
            }
        }
    }

    #[test]
    fn a_strided_scan_with_every_position_blinked_finds_none_and_with_some_still_one() {
        assert_eq!(strided(100, &mut |_| None), None);
        let found = strided(100, &mut |q| (q % 3 == 0).then_some(q as f64));
        assert_eq!(found, Some((0, 0.0)));
    }
}
