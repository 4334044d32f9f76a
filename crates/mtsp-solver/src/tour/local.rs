//! The `fast` route optimiser: exact for tiny tours, else 2-opt and Or-opt moves drawn from the
//! nearest-task lists, with a work queue so that re-optimising after a small change only looks
//! near the change.

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::tour::work_queue::WorkQueue;
use crate::tour::{at, noise, reversal_extra, solve_exact, tour_cost, two_opt_gain, EXACT_MAX};

/// Tours up to this length try every other tour node as a move partner, not only the listed
/// nearest tasks: complete neighbourhoods while they are cheap.
const ALL_PARTNERS_MAX: usize = 40;

/// The longest segment Or-opt moves.
const OR_OPT_MAX: usize = 3;

/// Scratch space for optimising tours, sized once per solve and reused for every tour.
pub struct TourOpt {
    /// The extended position of each node in the tour being optimised.
    pos: Vec<u32>,
    work: WorkQueue,
    partners: Vec<u32>,
}

/// Which nodes to start looking from.
pub enum Seeds<'a> {
    All,
    Only(&'a [u32]),
}

impl TourOpt {
    pub fn new(nodes: usize) -> TourOpt {
        TourOpt {
            pos: vec![0; nodes],
            work: WorkQueue::new(nodes),
            partners: Vec::new(),
        }
    }

    /// Improves `tour` until no listed move shortens it and returns its exact cost.
    ///
    /// Tours of at most `EXACT_MAX` tasks are solved to optimality instead.
    pub fn optimize(
        &mut self,
        m: &impl Metric,
        cands: &Candidates,
        depot: usize,
        tour: &mut [u32],
        seeds: Seeds,
    ) -> f64 {
        self.optimize_priced(m, cands, depot, tour, seeds, None)
    }

    /// `optimize` on every non-empty tour of `tours` (agent `g` drives `tours[g]`), one after
    /// another, and their exact costs: the last step of a fresh cut, whose trips are optimised
    /// on the caller's thread (a cut inside the improvement phase runs on a worker's).
    pub fn optimize_each(
        &mut self,
        m: &impl Metric,
        cands: &Candidates,
        tours: &mut [Vec<u32>],
    ) -> Vec<f64> {
        tours
            .iter_mut()
            .enumerate()
            .map(|(g, tour)| {
                if tour.is_empty() {
                    0.0
                } else {
                    self.optimize(m, cands, g, tour, Seeds::All);
                    tour_cost(m, g, tour)
                }
            })
            .collect()
    }

    /// `optimize` for a tour whose length the caller already knows, at least roughly (a
    /// priced move's estimate): it only scales the rounding noise a move must beat, and a
    /// search trying a move per task saves an O(route) sum per trial.
    pub fn optimize_priced(
        &mut self,
        m: &impl Metric,
        cands: &Candidates,
        depot: usize,
        tour: &mut [u32],
        seeds: Seeds,
        length: Option<f64>,
    ) -> f64 {
        if tour.len() <= EXACT_MAX {
            return solve_exact(m, depot, tour);
        }
        self.work.begin(tour);
        for (i, &t) in tour.iter().enumerate() {
            self.pos[t as usize] = i as u32 + 1;
        }
        match seeds {
            Seeds::All => {
                for &t in tour.iter() {
                    self.work.push(t as usize);
                }
            }
            Seeds::Only(nodes) => {
                for &t in nodes {
                    self.work.push(t as usize);
                }
            }
        }
        let eps = noise(length.unwrap_or_else(|| tour_cost(m, depot, tour)));
        while let Some(a) = self.work.pop() {
            self.collect_partners(cands, tour, a);
            let touched = self
                .try_two_opt(m, depot, tour, a, eps)
                .or_else(|| self.try_or_opt(m, depot, tour, a, eps));
            if let Some(nodes) = touched {
                for u in nodes {
                    self.work.push(u);
                }
                self.work.push(a);
            }
        }
        tour_cost(m, depot, tour)
    }

    fn collect_partners(&mut self, cands: &Candidates, tour: &[u32], a: usize) {
        self.partners.clear();
        if tour.len() <= ALL_PARTNERS_MAX {
            self.partners
                .extend(tour.iter().copied().filter(|&u| u as usize != a));
        } else {
            let work = &self.work;
            self.partners.extend(
                cands
                    .tasks(a)
                    .iter()
                    .copied()
                    .filter(|&u| work.is_member(u as usize)),
            );
        }
    }

    /// Tries 2-opt moves that create an edge between `a` and a partner; applies the first that
    /// gains and returns the nodes whose surroundings changed.
    fn try_two_opt(
        &mut self,
        m: &impl Metric,
        depot: usize,
        tour: &mut [u32],
        a: usize,
        eps: f64,
    ) -> Option<[usize; 4]> {
        let n = tour.len();
        let i = self.pos[a] as usize;
        for k in 0..self.partners.len() {
            let j = self.pos[self.partners[k] as usize] as usize;
            let (lo, hi) = (i.min(j), i.max(j));
            // New edge (a, c) as (x_p, x_q) or as (x_{p+1}, x_{q+1}).
            for (p, q) in [(lo, hi), (lo - 1, hi - 1)] {
                if q < p + 2 || q > n {
                    continue;
                }
                if two_opt_gain(m, tour, depot, p, q, eps).is_some() {
                    let (xp, xp1) = (at(tour, depot, p), at(tour, depot, p + 1));
                    let (xq, xq1) = (at(tour, depot, q), at(tour, depot, q + 1));
                    tour[p..q].reverse();
                    for e in p + 1..=q {
                        self.pos[tour[e - 1] as usize] = e as u32;
                    }
                    return Some([xp, xp1, xq, xq1]);
                }
            }
        }
        None
    }

    /// Tries moving a segment of up to `OR_OPT_MAX` tasks that starts or ends at `a` next to a
    /// partner, in either orientation; applies the first that gains.
    fn try_or_opt(
        &mut self,
        m: &impl Metric,
        depot: usize,
        tour: &mut [u32],
        a: usize,
        eps: f64,
    ) -> Option<[usize; 4]> {
        let n = tour.len();
        let i = self.pos[a] as usize;
        for len in 1..=OR_OPT_MAX.min(n - 1) {
            let ending_at_a = (len > 1 && i >= len).then(|| i + 1 - len);
            for s in std::iter::once(i).chain(ending_at_a) {
                let e = s + len - 1;
                if e > n {
                    continue;
                }
                let (before, first) = (at(tour, depot, s - 1), at(tour, depot, s));
                let (last, after) = (at(tour, depot, e), at(tour, depot, e + 1));
                let removal = m.dist(before, first) + m.dist(last, after) - m.dist(before, after);
                if removal <= eps {
                    continue;
                }
                let inner_rev = reversal_extra(m, tour, depot, s, e);
                for k in 0..self.partners.len() {
                    let c = self.pos[self.partners[k] as usize] as usize;
                    for p in [c, c - 1] {
                        if p + 1 >= s && p <= e {
                            continue;
                        }
                        let (u, v) = (at(tour, depot, p), at(tour, depot, p + 1));
                        let base = m.dist(u, v);
                        let forward = m.dist(u, first) + m.dist(last, v) - base;
                        let reversed = m.dist(u, last) + m.dist(first, v) - base + inner_rev;
                        let (ins, reverse) = if reversed < forward {
                            (reversed, true)
                        } else {
                            (forward, false)
                        };
                        if ins - removal < -eps {
                            self.move_segment(tour, s, e, p, reverse);
                            return Some([before, after, u, v]);
                        }
                    }
                }
            }
        }
        None
    }

    /// Moves extended positions `s..=e` to sit between positions `p` and `p + 1`.
    fn move_segment(&mut self, tour: &mut [u32], s: usize, e: usize, p: usize, reverse: bool) {
        let len = e - s + 1;
        let (from, to, start) = if p > e {
            tour[s - 1..p].rotate_left(len);
            (s, p, p - len + 1)
        } else {
            tour[p..e].rotate_right(len);
            (p + 1, e, p + 1)
        };
        if reverse {
            tour[start - 1..start - 1 + len].reverse();
        }
        for x in from..=to {
            self.pos[tour[x - 1] as usize] = x as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{skewed, Euclid};
    use crate::tour::tests::brute_force;
    use crate::tour::two_opt;
    use proptest::prelude::*;

    fn optimise(points: &[[f64; 2]], k: usize) -> (Vec<u32>, f64, f64) {
        let m = Euclid::new(points.to_vec());
        let cands = Candidates::planar(points, 1, 1, k);
        let mut tour: Vec<u32> = (1..points.len() as u32).collect();
        let before = tour_cost(&m, 0, &tour);
        let mut opt = TourOpt::new(points.len());
        let after = opt.optimize(&m, &cands, 0, &mut tour, Seeds::All);
        (tour, before, after)
    }

    proptest! {
        #[test]
        fn optimise_never_lengthens_and_keeps_every_task(
            pts in prop::collection::vec((0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]), 2..120),
        ) {
            let (tour, before, after) = optimise(&pts, 8);
            prop_assert!(after <= before + 1e-9);
            let mut sorted = tour.clone();
            sorted.sort();
            prop_assert_eq!(sorted, (1..pts.len() as u32).collect::<Vec<_>>());
            let m = Euclid::new(pts.clone());
            prop_assert!((after - tour_cost(&m, 0, &tour)).abs() < 1e-9 * after.max(1.0));
        }

        #[test]
        fn optimise_is_exact_on_small_tours(
            pts in prop::collection::vec((0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]), 2..10),
        ) {
            let (tour, _, after) = optimise(&pts, 8);
            let m = Euclid::new(pts.clone());
            prop_assert!((after - brute_force(&m, 0, &tour)).abs() < 1e-9);
        }
    }

    #[test]
    fn optimise_leaves_no_improving_two_opt_pair_on_mid_sized_tours() {
        let pts: Vec<[f64; 2]> = (0..35)
            .map(|i| {
                let f = i as f64;
                [(f * 37.7) % 101.0, (f * 53.3) % 97.0]
            })
            .collect();
        let (tour, _, after) = optimise(&pts, 8);
        let m = Euclid::new(pts);
        let mut again = tour.clone();
        let polished = two_opt(&m, 0, &mut again);
        assert!(
            (polished - after).abs() < 1e-9,
            "2-opt still found {after} -> {polished}"
        );
    }

    #[test]
    fn optimise_handles_asymmetric_matrices() {
        let n = 14;
        let m = skewed(n, 7, 3, 11);
        let cands = Candidates::scan(&m, 1, n - 1, 1, 5);
        let mut tour: Vec<u32> = (1..n as u32).collect();
        let before = tour_cost(&m, 0, &tour);
        let mut opt = TourOpt::new(n);
        let after = opt.optimize(&m, &cands, 0, &mut tour, Seeds::All);
        assert!(after <= before);
        assert!((after - tour_cost(&m, 0, &tour)).abs() < 1e-9);
    }
}
