//! Ruin: adjacent string removal in the manner of SISR, seeded half the time in the longest
//! route, where the slack that lowers the makespan has to come from.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Worker;
use crate::metric::Metric;

/// Largest string one route gives up.
const MAX_STRING: usize = 10;

/// Average number of tasks removed per ruin.
const AVERAGE_REMOVED: f64 = 10.0;

impl<M: Metric> Worker<'_, M> {
    /// Removes strings of tasks near a seed task into `self.removed`, saving each touched route
    /// first so the iteration can be undone.
    pub(super) fn ruin(&mut self, rng: &mut ChaCha8Rng) {
        let k = self.agents;
        let n = self.plan.route_of.len() - k;
        let seed = if rng.random_bool(0.5) {
            let longest = &self.plan.tours[self.plan.loads.argmax()];
            if longest.is_empty() {
                (k + rng.random_range(0..n)) as u32
            } else {
                longest[rng.random_range(0..longest.len())]
            }
        } else {
            (k + rng.random_range(0..n)) as u32
        };
        let mean_len = (n as f64
            / self
                .plan
                .tours
                .iter()
                .filter(|t| !t.is_empty())
                .count()
                .max(1) as f64)
            .max(1.0);
        let l_max = (MAX_STRING as f64).min(mean_len);
        let max_strings = (4.0 * AVERAGE_REMOVED / (1.0 + l_max) - 1.0).max(1.0);
        let strings = rng.random_range(1.0..=max_strings).floor() as usize;
        let neighbours: Vec<u32> = std::iter::once(seed)
            .chain(self.cands.tasks(seed as usize).iter().copied())
            .collect();
        let mut done = 0;
        for u in neighbours {
            if done == strings {
                break;
            }
            let r = self.plan.route_of[u as usize];
            if r == u32::MAX || self.saved_index(r as usize).is_some() {
                continue;
            }
            let r = r as usize;
            let len = self.plan.tours[r].len();
            let cap = (l_max as usize).min(len).max(1);
            let l = rng.random_range(1..=cap);
            let at = self.plan.pos[u as usize] as usize;
            // A string of length l that contains position `at`.
            let lo = at.saturating_sub(l - 1);
            let hi = at.min(len - l);
            let start = rng.random_range(lo..=hi);
            self.save(r);
            let tour = &mut self.plan.tours[r];
            let before = if start == 0 {
                r as u32
            } else {
                tour[start - 1]
            };
            let after = if start + l == tour.len() {
                r as u32
            } else {
                tour[start + l]
            };
            for t in tour.drain(start..start + l) {
                self.plan.route_of[t as usize] = u32::MAX;
                self.removed.push(t);
            }
            self.dirty.extend([before, after]);
            let cost = crate::tour::tour_cost(self.m, r, &self.plan.tours[r]);
            self.plan.loads.set(r, cost);
            self.plan.reindex(r);
            self.note_emptiness(r);
            done += 1;
        }
    }
}
