//! Sequential 3-opt over neighbour lists (Lin–Kernighan's move, cut at depth three): the
//! stronger route optimiser for long routes, where 2-opt and Or-opt stall 5–10 % above optimal.
//!
//! A move removes an edge (t1, t2), adds (t2, t3) to one of t2's nearest tasks, removes an edge
//! at t3, and either closes back to t1 (a 2-opt move) or goes one step deeper. Each step must
//! keep the running gain positive, which is what keeps the search to a few hundred candidates per
//! node. Which reconnections give one path again is not worked out case by case: the removed
//! edges cut the route into at most four segments, and a walk along the added edges says whether
//! it visits them all, in which order and direction — the same walk then rebuilds the route.
//!
//! Segments may be reversed, so this needs a symmetric metric.

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::tour::work_queue::WorkQueue;
use crate::tour::{noise, tour_cost};

/// Scratch space, sized once per solve.
pub struct ThreeOpt {
    /// The route with the depot at both ends.
    ext: Vec<u32>,
    /// The route as it was before a move: `apply` swaps it with `ext`, then rebuilds `ext` from
    /// its pieces. Kept to save an allocation per move; not a successor array.
    next: Vec<u32>,
    /// Each task's index in `ext`.
    pos: Vec<u32>,
    work: WorkQueue,
}

/// A found move: the removed edges by their lower index in `ext`, the added ones as index pairs.
struct Move {
    removed: [usize; 3],
    added: [(usize, usize); 3],
    depth: usize,
}

impl ThreeOpt {
    pub fn new(nodes: usize) -> ThreeOpt {
        ThreeOpt {
            ext: Vec::new(),
            next: Vec::new(),
            pos: vec![0; nodes],
            work: WorkQueue::new(nodes),
        }
    }

    /// Improves `tour` (from and back to `depot`) until no listed move shortens it; returns its
    /// exact cost. The metric must be symmetric.
    pub fn optimize(
        &mut self,
        m: &impl Metric,
        cands: &Candidates,
        depot: usize,
        tour: &mut [u32],
    ) -> f64 {
        debug_assert!(m.symmetric());
        if tour.len() < 4 {
            return tour_cost(m, depot, tour);
        }
        self.work.begin(tour);
        self.ext.clear();
        self.ext.push(depot as u32);
        self.ext.extend_from_slice(tour);
        self.ext.push(depot as u32);
        for (i, &t) in tour.iter().enumerate() {
            self.pos[t as usize] = i as u32 + 1;
            self.work.push(t as usize);
        }
        let eps = noise(tour_cost(m, depot, tour));
        while let Some(t1) = self.work.pop() {
            if let Some(mv) = self.find(m, cands, t1, eps) {
                self.apply(&mv);
                for &e in &mv.removed[..mv.depth] {
                    for node in [self.ext_node_at_old(e), self.ext_node_at_old(e + 1)] {
                        self.work.push(node);
                    }
                }
                self.work.push(t1);
            }
        }
        tour.copy_from_slice(&self.ext[1..self.ext.len() - 1]);
        tour_cost(m, depot, tour)
    }

    /// Nodes next to a changed edge are re-queued; after `apply` their old indices are stale,
    /// so the nodes are read from the saved copy.
    fn ext_node_at_old(&self, e: usize) -> usize {
        self.next[e] as usize
    }

    /// The index of task `node` in `ext`, or `None` for nodes outside this route.
    fn index(&self, node: usize) -> Option<usize> {
        self.work.is_member(node).then(|| self.pos[node] as usize)
    }

    /// The first improving move that starts by removing an edge at `t1`.
    fn find(&self, m: &impl Metric, cands: &Candidates, t1: usize, eps: f64) -> Option<Move> {
        let last = self.ext.len() - 1;
        let i = self.pos[t1] as usize;
        let d = |a: usize, b: usize| m.dist(self.ext[a] as usize, self.ext[b] as usize);
        for p2 in [i + 1, i - 1] {
            let e1 = i.min(p2);
            let g0 = d(i, p2);
            let t2 = self.ext[p2] as usize;
            if p2 == 0 || p2 == last {
                continue;
            }
            for &t3 in cands.tasks(t2) {
                let Some(p3) = self.index(t3 as usize) else {
                    continue;
                };
                let g1 = g0 - d(p2, p3);
                if g1 <= eps {
                    break;
                }
                for p4 in [p3 + 1, p3 - 1] {
                    let e2 = p3.min(p4);
                    if e2 == e1 {
                        continue;
                    }
                    let g2 = g1 + d(p3, p4);
                    let removed = [e1, e2, usize::MAX];
                    if g2 - d(p4, i) > eps {
                        let added = [(p2, p3), (p4, i), (0, 0)];
                        if self.reconnects(&removed[..2], &added[..2]) {
                            return Some(Move {
                                removed,
                                added,
                                depth: 2,
                            });
                        }
                    }
                    if p4 == 0 || p4 == last {
                        continue;
                    }
                    let t4 = self.ext[p4] as usize;
                    for &t5 in cands.tasks(t4) {
                        let Some(p5) = self.index(t5 as usize) else {
                            continue;
                        };
                        let g3 = g2 - d(p4, p5);
                        if g3 <= eps {
                            break;
                        }
                        for p6 in [p5 + 1, p5 - 1] {
                            let e3 = p5.min(p6);
                            if e3 == e1 || e3 == e2 {
                                continue;
                            }
                            if g3 + d(p5, p6) - d(p6, i) > eps {
                                let removed = [e1, e2, e3];
                                let added = [(p2, p3), (p4, p5), (p6, i)];
                                if self.reconnects(&removed, &added) {
                                    return Some(Move {
                                        removed,
                                        added,
                                        depth: 3,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        None
    }

    /// Whether removing `removed` and adding `added` leaves one path from index 0 to the last.
    fn reconnects(&self, removed: &[usize], added: &[(usize, usize)]) -> bool {
        walk(self.ext.len(), removed, added).is_some()
    }

    fn apply(&mut self, mv: &Move) {
        let order = walk(
            self.ext.len(),
            &mv.removed[..mv.depth],
            &mv.added[..mv.depth],
        )
        .expect("checked by find");
        std::mem::swap(&mut self.ext, &mut self.next);
        self.ext.clear();
        for (lo, hi, forward) in order {
            if forward {
                self.ext.extend_from_slice(&self.next[lo..=hi]);
            } else {
                self.ext.extend(self.next[lo..=hi].iter().rev());
            }
        }
        for (e, &t) in self.ext.iter().enumerate().skip(1) {
            self.pos[t as usize] = e as u32;
        }
    }
}

/// The segments (first index, last index, forward?) in their new order, if removing the edges
/// `removed` (lower indices) from a path of `len` indices and adding `added` (index pairs) gives
/// one path from index 0 to index `len - 1`.
fn walk(
    len: usize,
    removed: &[usize],
    added: &[(usize, usize)],
) -> Option<Vec<(usize, usize, bool)>> {
    let mut cuts: Vec<usize> = removed.to_vec();
    cuts.sort_unstable();
    if cuts.windows(2).any(|w| w[0] == w[1]) {
        return None;
    }
    let segments: Vec<(usize, usize)> = (0..=cuts.len())
        .map(|s| {
            let lo = if s == 0 { 0 } else { cuts[s - 1] + 1 };
            let hi = if s == cuts.len() { len - 1 } else { cuts[s] };
            (lo, hi)
        })
        .collect();
    let segment_of = |x: usize| segments.iter().position(|&(lo, hi)| lo <= x && x <= hi);
    let mut used_edge = [false; 3];
    let mut visited = vec![false; segments.len()];
    let mut order = vec![(segments[0].0, segments[0].1, true)];
    visited[0] = true;
    let mut at = segments[0].1;
    while order.len() < segments.len() {
        let (k, &(a, b)) = added
            .iter()
            .enumerate()
            .find(|&(k, &(a, b))| !used_edge[k] && (a == at || b == at))?;
        used_edge[k] = true;
        let enter = if a == at { b } else { a };
        let s = segment_of(enter)?;
        if visited[s] {
            return None;
        }
        visited[s] = true;
        let (lo, hi) = segments[s];
        if enter == lo {
            order.push((lo, hi, true));
            at = hi;
        } else if enter == hi {
            order.push((lo, hi, false));
            at = lo;
        } else {
            return None;
        }
    }
    // The walk must end on the final depot, having used every added edge.
    (at == len - 1 && used_edge[..added.len()].iter().all(|&u| u)).then_some(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;
    use crate::tour::local::{Seeds, TourOpt};
    use proptest::prelude::*;

    fn instance(seed: u64, n: usize) -> (Euclid, Candidates, Vec<u32>) {
        let mut x = seed.wrapping_add(1);
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let points: Vec<[f64; 2]> = (0..=n).map(|_| [100.0 * next(), 100.0 * next()]).collect();
        let cands = Candidates::planar(&points, 1, 1, 8);
        (Euclid::new(points), cands, (1..=n as u32).collect())
    }

    #[test]
    fn the_walk_accepts_a_2_opt_and_refuses_a_split() {
        // Path 0..=5; removing (1,2) and (3,4), adding (1,3) and (2,4) reverses 2..=3.
        let order = walk(6, &[1, 3], &[(1, 3), (2, 4)]).expect("a 2-opt move");
        assert_eq!(order, vec![(0, 1, true), (2, 3, false), (4, 5, true)]);
        // Adding (1,4) and (2,3) closes 2..=3 into a cycle.
        assert!(walk(6, &[1, 3], &[(1, 4), (2, 3)]).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn three_opt_never_lengthens_and_keeps_every_task(seed in 0u64..1000, n in 4usize..120) {
            let (m, cands, mut tour) = instance(seed, n);
            let before = tour_cost(&m, 0, &tour);
            let cost = ThreeOpt::new(n + 1).optimize(&m, &cands, 0, &mut tour);
            prop_assert!(cost <= before + 1e-9);
            prop_assert!((cost - tour_cost(&m, 0, &tour)).abs() <= 1e-9 * cost.max(1.0));
            let mut sorted = tour.clone();
            sorted.sort_unstable();
            prop_assert_eq!(sorted, (1..=n as u32).collect::<Vec<_>>());
        }
    }

    #[test]
    fn three_opt_improves_on_two_opt_and_or_opt() {
        let mut gains = 0.0;
        for seed in 0..6 {
            let (m, cands, mut tour) = instance(seed, 400);
            let after_two = TourOpt::new(401).optimize(&m, &cands, 0, &mut tour, Seeds::All);
            let after_three = ThreeOpt::new(401).optimize(&m, &cands, 0, &mut tour);
            assert!(after_three <= after_two + 1e-9);
            gains += 1.0 - after_three / after_two;
        }
        assert!(gains / 6.0 > 0.002, "mean gain {}", gains / 6.0);
    }
}
