//! A first plan for agents at different depots: one giant tour of all tasks cut into
//! consecutive pieces, each served by one agent, the agents in the order their depots sit along
//! the tour.
//!
//! Why this design. The nearest-depot partition gives each agent its depot's Voronoi cell; with
//! depots at random points the cells differ several-fold in size, so the first makespan is the
//! largest cell's tour, and single-task moves must carry its surplus across the cells between.
//! A giant tour cut into consecutive pieces balances every route at once, as `split` does for
//! one depot. With several depots a piece must also go to a depot near it: each agent is placed
//! on the tour where its depot inserts most cheaply, and the pieces go to the agents in that
//! order (a piece may be empty, so a depot far from every task can stay idle). For a fixed order
//! of agents the best cut is exact: for a bound T, letting each agent in turn take the longest
//! run of the remaining tasks whose trip from its depot stays within T covers the longest
//! prefix of the tour (a trip that loses tasks at either end is no longer, by the triangle
//! inequality), so bisection on T finds the least makespan of that order. The other design
//! weighed, per-depot clusters each cut among that depot's agents, keeps the partition's
//! imbalance between depots, which is all there is to fix when every depot has one agent.
//!
//! As in `split`, the triangle inequality is needed for optimality only: every cut returned
//! keeps each trip within the bound it was found at, and the whole tour as one trip is the
//! fallback that always fits.

use crate::construct::giant::giant_order;
use crate::construct::line::{bisect, Line};
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::tour::local::TourOpt;

/// At most this many starting points of the cyclic tour are tried.
const ROTATIONS: usize = 16;

/// A plan for `agents` agents (depot nodes `0..agents`) serving tasks `agents..nodes`: the
/// giant tour of all tasks cut among the agents in the order their depots sit along it, each
/// trip then optimised. Returns the tours and their exact costs.
pub fn build(
    m: &impl Metric,
    cands: &Candidates,
    opt: &mut TourOpt,
    agents: usize,
    nodes: usize,
) -> (Vec<Vec<u32>>, Vec<f64>) {
    let tasks: Vec<u32> = (agents as u32..nodes as u32).collect();
    let order = giant_order(m, cands, opt, &tasks, nodes);
    let mut tours = cut(m, cands, &order, agents);
    let costs = opt.optimize_each(m, cands, &mut tours);
    (tours, costs)
}

/// Each agent's place on the cyclic `order`: the index `i` of the edge `order[i] →
/// order[i + 1]` (cyclically) into which its depot inserts most cheaply.
///
/// An agent among a task's nearest depots (`cands`) is tried only on the two edges at that
/// task, which keeps this O(n · M); an agent no task lists is tried on every edge.
fn places(m: &impl Metric, cands: &Candidates, order: &[u32], agents: usize) -> Vec<usize> {
    let n = order.len();
    let mut best = vec![(f64::INFINITY, usize::MAX); agents];
    let detour = |a: usize, i: usize| {
        let (x, y) = (order[i] as usize, order[(i + 1) % n] as usize);
        m.dist(x, a) + m.dist(a, y) - m.dist(x, y)
    };
    let offer = |best: &mut Vec<(f64, usize)>, a: usize, i: usize| {
        let c = detour(a, i);
        if c < best[a].0 || (c == best[a].0 && i < best[a].1) {
            best[a] = (c, i);
        }
    };
    for (i, &t) in order.iter().enumerate() {
        for &a in cands.depots(t as usize - agents) {
            offer(&mut best, a as usize, (i + n - 1) % n);
            offer(&mut best, a as usize, i);
        }
    }
    for a in 0..agents {
        if best[a].1 == usize::MAX {
            for i in 0..n {
                offer(&mut best, a, i);
            }
        }
    }
    best.into_iter().map(|(_, i)| i).collect()
}

/// The exact cut of a giant order among agents at separate depots, in a given agent sequence.
impl<M: Metric> Line<'_, M> {
    /// Where each agent of `seq`'s piece ends (exclusive), each taking in turn the longest run
    /// of the remaining tasks within `bound`, if that serves every task.
    fn cuts(&self, seq: &[usize], bound: f64) -> Option<Vec<usize>> {
        let n = self.order.len();
        let mut ends = Vec::with_capacity(seq.len());
        let mut i = 0;
        for &a in seq {
            if i < n && self.trip(a, i, i) <= bound {
                let mut j = i;
                while j + 1 < n && self.trip(a, i, j + 1) <= bound {
                    j += 1;
                }
                i = j + 1;
            }
            ends.push(i);
        }
        (i == n).then_some(ends)
    }

    /// The longest trip of the pieces ending at `ends`, agent `seq[s]` serving the `s`-th.
    fn makespan(&self, seq: &[usize], ends: &[usize]) -> f64 {
        let mut start = 0;
        let mut span: f64 = 0.0;
        for (&a, &end) in seq.iter().zip(ends) {
            if end > start {
                span = span.max(self.trip(a, start, end - 1));
            }
            start = end;
        }
        span
    }

    /// The cut with the least makespan for the agents in `seq`'s order (exactly so in a metric),
    /// and that makespan.
    fn best_cuts(&self, seq: &[usize]) -> (Vec<usize>, f64) {
        let n = self.order.len();
        // The first agent alone: in a metric every later bound is at most this.
        let mut alone = vec![n; seq.len()];
        let whole = self.trip(seq[0], 0, n - 1);
        let best = self.cuts(seq, whole).unwrap_or_else(|| alone.clone());
        let best = bisect(0.0, whole, best, |bound| self.cuts(seq, bound));
        let span = self.makespan(seq, &best);
        // Only without the triangle inequality can a bounded cut be longer than one trip.
        if whole < span {
            alone.fill(n);
            return (alone, whole);
        }
        (best, span)
    }
}

/// A rotation of the giant tour cut among the agents: its makespan, the rotated order, the
/// agents in their order along it and where each one's piece ends.
struct Cut {
    span: f64,
    order: Vec<u32>,
    seq: Vec<usize>,
    ends: Vec<usize>,
}

/// Cuts the cyclic `order` among the agents, each agent's piece next to its place on it, with
/// the least makespan over a few starting points of the cycle. Returns every agent's tour.
fn cut(m: &impl Metric, cands: &Candidates, order: &[u32], agents: usize) -> Vec<Vec<u32>> {
    let n = order.len();
    let mut tours = vec![Vec::new(); agents];
    if n == 0 {
        return tours;
    }
    let place = places(m, cands, order, agents);
    let mut best: Option<Cut> = None;
    let mut rotated = Vec::with_capacity(n);
    for r in 0..ROTATIONS.min(n) {
        let shift = r * n / ROTATIONS.min(n);
        rotated.clear();
        rotated.extend_from_slice(&order[shift..]);
        rotated.extend_from_slice(&order[..shift]);
        let mut seq: Vec<usize> = (0..agents).collect();
        seq.sort_by_key(|&a| ((place[a] + n - shift) % n, a));
        let line = Line::new(m, &rotated);
        let (ends, span) = line.best_cuts(&seq);
        if best.as_ref().is_none_or(|b| span < b.span) {
            best = Some(Cut {
                span,
                order: rotated.clone(),
                seq,
                ends,
            });
        }
    }
    let best = best.expect("at least one rotation");
    let mut start = 0;
    for (&a, &end) in best.seq.iter().zip(&best.ends) {
        tours[a] = best.order[start..end].to_vec();
        start = end;
    }
    tours
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::metric::{Euclid, Matrix, UserMatrix};
    use crate::tour::tour_cost;

    /// The least makespan over every way to cut `order` (not rotated) into consecutive, possibly
    /// empty pieces for the agents of `seq` in that order, by brute force.
    fn brute_force(m: &impl Metric, order: &[u32], seq: &[usize]) -> f64 {
        let mut best = f64::INFINITY;
        // The pieces' ends: a non-decreasing sequence ending at n.
        fn walk(
            m: &impl Metric,
            order: &[u32],
            seq: &[usize],
            start: usize,
            span: f64,
            best: &mut f64,
        ) {
            let n = order.len();
            let Some((&a, rest)) = seq.split_first() else {
                if start == n {
                    *best = best.min(span);
                }
                return;
            };
            let ends: Vec<usize> = if rest.is_empty() {
                vec![n]
            } else {
                (start..=n).collect()
            };
            for end in ends {
                let trip = if end > start {
                    tour_cost(m, a, &order[start..end])
                } else {
                    0.0
                };
                walk(m, order, rest, end, span.max(trip), best);
            }
        }
        walk(m, order, seq, 0, 0.0, &mut best);
        best
    }

    /// Three depots and `n` tasks scattered (deterministically) over a 10 × 10 square.
    fn scattered(n: usize) -> (Vec<[f64; 2]>, Euclid) {
        let mut points = vec![[1.0, 1.0], [9.0, 2.0], [5.0, 9.0]];
        points.extend((0..n).map(|i| {
            let x = (i * 37 % 101) as f64 / 10.1;
            let y = (i * 53 % 97) as f64 / 9.7;
            [x, y]
        }));
        (points.clone(), Euclid::new(points))
    }

    #[test]
    fn the_cut_of_a_fixed_order_and_agent_sequence_is_optimal() {
        let (_, m) = scattered(9);
        let order: Vec<u32> = (3..12).collect();
        let line = Line::new(&m, &order);
        for seq in [
            vec![0, 1, 2],
            vec![2, 0, 1],
            vec![1, 2, 0],
            vec![1],
            vec![2, 1],
        ] {
            let (ends, span) = line.best_cuts(&seq);
            assert_eq!(ends.len(), seq.len());
            assert_eq!(*ends.last().unwrap(), order.len());
            assert!((span - line.makespan(&seq, &ends)).abs() <= 1e-12 * span);
            let exact = brute_force(&m, &order, &seq);
            assert!(
                (span - exact).abs() <= 1e-9 * exact,
                "{seq:?}: {span} vs {exact}"
            );
        }
    }

    #[test]
    fn a_far_depot_may_stay_idle() {
        // Agent 1's depot is far from the tasks: the best cut gives it nothing.
        let mut points = vec![[0.0, 0.0], [1000.0, 0.0]];
        points.extend((1..=6).map(|i| [i as f64, 0.5]));
        let m = Euclid::new(points);
        let order: Vec<u32> = (2..8).collect();
        let line = Line::new(&m, &order);
        let (ends, span) = line.best_cuts(&[0, 1]);
        assert_eq!(ends, vec![6, 6]);
        assert!((span - tour_cost(&m, 0, &order)).abs() < 1e-9);
    }

    #[test]
    fn build_serves_every_task_once_and_prices_tours_exactly() {
        let (points, m) = scattered(60);
        let cands = Candidates::planar(&points, 3, 2, 8);
        let mut opt = TourOpt::new(points.len());
        let (tours, costs) = build(&m, &cands, &mut opt, 3, points.len());
        let mut all: Vec<u32> = tours.concat();
        all.sort_unstable();
        assert_eq!(all, (3..63).collect::<Vec<u32>>());
        for (g, t) in tours.iter().enumerate() {
            assert!((tour_cost(&m, g, t) - costs[g]).abs() < 1e-9);
        }
        // Balanced: no route carries the whole field.
        let whole = tours
            .iter()
            .enumerate()
            .map(|(g, _)| tour_cost(&m, g, &all))
            .fold(f64::INFINITY, f64::min);
        let max = costs.iter().copied().fold(0.0, f64::max);
        assert!(max < 0.75 * whole, "{max} vs {whole}");
    }

    #[test]
    fn places_from_candidates_match_a_full_scan() {
        let (points, m) = scattered(40);
        let order: Vec<u32> = (3..43).collect();
        // Every depot listed for every task: the candidate edges are then all edges.
        let all = Candidates::planar(&points, 3, 3, 5);
        let scan: Vec<usize> = (0..3)
            .map(|a| {
                (0..40)
                    .min_by(|&i, &j| {
                        let d = |i: usize| {
                            let (x, y) = (order[i] as usize, order[(i + 1) % 40] as usize);
                            m.dist(x, a) + m.dist(a, y) - m.dist(x, y)
                        };
                        d(i).total_cmp(&d(j)).then(i.cmp(&j))
                    })
                    .unwrap()
            })
            .collect();
        assert_eq!(places(&m, &all, &order, 3), scan);
        // One depot per task: the others fall back to the scan and still find their edge.
        let few = Candidates::planar(&points, 3, 1, 5);
        let p = places(&m, &few, &order, 3);
        for a in 0..3 {
            let d = |i: usize| {
                let (x, y) = (order[i] as usize, order[(i + 1) % 40] as usize);
                m.dist(x, a) + m.dist(a, y) - m.dist(x, y)
            };
            assert!(d(p[a]) <= d(scan[a]) + 1e-12, "{a}");
        }
    }

    #[test]
    fn a_non_metric_order_is_cut_validly_and_never_above_one_trip() {
        // From task 2 the way home to depot 0 is long; depot 1 is far from everything.
        let rows = vec![
            vec![0.0, 90.0, 1.0, 50.0],
            vec![90.0, 0.0, 80.0, 80.0],
            vec![100.0, 80.0, 0.0, 1.0],
            vec![1.0, 80.0, 50.0, 0.0],
        ];
        let m = UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()));
        let order = [2, 3];
        let line = Line::new(&m, &order);
        for seq in [vec![0, 1], vec![1, 0], vec![0]] {
            let (ends, span) = line.best_cuts(&seq);
            assert_eq!(*ends.last().unwrap(), 2, "{seq:?}");
            assert!(span <= line.trip(seq[0], 0, 1), "{seq:?}: {span}");
            assert_eq!(span, line.makespan(&seq, &ends));
        }
    }
}
