//! Cutting one giant tour into consecutive trips from a shared depot, minimising the longest.
//!
//! When every agent starts from the same place, a plan is a giant tour cut into pieces, and the
//! best cut of a given order is found exactly: for a bound T, taking each trip as long as it stays
//! within T uses the fewest trips (extending a trip never shortens it, by the triangle
//! inequality), so bisection on T finds the least feasible makespan. This rebalances a whole plan
//! at once — the move that shifting one task at a time cannot make when routes serve far-apart
//! clusters.
//!
//! Nothing here relies on the triangle inequality for validity, only for optimality: a caller's
//! road matrix, or great-circle distances rounded near antipodes, may break it, and then a trip
//! can be shorter than its own prefix, so filling trips greedily up to the whole tour's length
//! may need more trips than there are. Every cut `cuts` returns still has each trip within its
//! bound, so bisection stays a sound search; the whole order as one trip is the fallback that
//! always fits, and the answer is never longer than it.

use crate::construct::line::{bisect, Line};
use crate::metric::Metric;

/// At most this many starting points of the cyclic order are tried.
const ROTATIONS: usize = 16;

/// A giant order of task nodes, seen from `depot`.
struct Giant<'a, M: Metric> {
    line: Line<'a, M>,
    depot: usize,
}

impl<'a, M: Metric> Giant<'a, M> {
    fn new(m: &'a M, depot: usize, order: &'a [u32]) -> Giant<'a, M> {
        Giant {
            line: Line::new(m, order),
            depot,
        }
    }

    /// The length of the trip serving `order[i..=j]`.
    fn trip(&self, i: usize, j: usize) -> f64 {
        self.line.trip(self.depot, i, j)
    }

    /// The starts of the trips that fill each trip up to `bound`, if at most `trips` suffice.
    fn cuts(&self, bound: f64, trips: usize) -> Option<Vec<usize>> {
        let n = self.line.order.len();
        let mut starts = Vec::with_capacity(trips);
        let mut i = 0;
        while i < n {
            if starts.len() == trips || self.trip(i, i) > bound {
                return None;
            }
            starts.push(i);
            let mut j = i;
            while j + 1 < n && self.trip(i, j + 1) <= bound {
                j += 1;
            }
            i = j + 1;
        }
        Some(starts)
    }

    /// The cut with the least makespan (exactly so in a metric), and that makespan as the cut's
    /// trips price it.
    fn best_cuts(&self, trips: usize) -> (Vec<usize>, f64) {
        let n = self.line.order.len();
        let whole = self.trip(0, n - 1);
        let lo = (0..n).map(|i| self.trip(i, i)).fold(0.0, f64::max);
        let mut hi = whole;
        // In a metric this cut exists; otherwise the whole order as one trip is the cut at `hi`.
        let mut best = self.cuts(hi, trips).unwrap_or_else(|| vec![0]);
        if let Some(c) = self.cuts(lo, trips) {
            best = c;
            hi = lo;
        }
        let best = bisect(lo, hi, best, |bound| self.cuts(bound, trips));
        let span = self.makespan(&best);
        // Only without the triangle inequality can a bounded cut (found at a bound `lo` above
        // `whole`) be longer than the single trip.
        if whole < span {
            return (vec![0], whole);
        }
        (best, span)
    }

    fn makespan(&self, starts: &[usize]) -> f64 {
        let n = self.line.order.len();
        (0..starts.len())
            .map(|s| {
                let end = starts.get(s + 1).map_or(n, |&e| e) - 1;
                self.trip(starts[s], end)
            })
            .fold(0.0, f64::max)
    }
}

/// Cuts the cyclic `order` of task nodes into at most `trips` trips from `depot` with the least
/// makespan, trying several starting points of the cycle; the trips come back in order, as tours.
pub fn split(m: &impl Metric, depot: usize, order: &[u32], trips: usize) -> Vec<Vec<u32>> {
    let n = order.len();
    if n == 0 || trips == 0 {
        return Vec::new();
    }
    let rotations = ROTATIONS.min(n);
    let mut best: Option<(f64, Vec<u32>, Vec<usize>)> = None;
    let mut rotated = Vec::with_capacity(n);
    for r in 0..rotations {
        let shift = r * n / rotations;
        rotated.clear();
        rotated.extend_from_slice(&order[shift..]);
        rotated.extend_from_slice(&order[..shift]);
        let giant = Giant::new(m, depot, &rotated);
        let (cuts, span) = giant.best_cuts(trips);
        if best.as_ref().is_none_or(|b| span < b.0) {
            best = Some((span, rotated.clone(), cuts));
        }
    }
    let (_, order, starts) = best.expect("at least one rotation");
    (0..starts.len())
        .map(|s| order[starts[s]..starts.get(s + 1).map_or(n, |&e| e)].to_vec())
        .collect()
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::metric::{Euclid, Matrix, UserMatrix};
    use crate::tour::tour_cost;

    /// Every way to cut `order` (not rotated) into at most `trips` pieces, by brute force.
    fn brute_force(m: &Euclid, order: &[u32], trips: usize) -> f64 {
        let n = order.len();
        let mut best = f64::INFINITY;
        // Each bit says whether a trip starts before that position (position 0 always does).
        for mask in 0u32..(1 << (n - 1)) {
            if mask.count_ones() as usize + 1 > trips {
                continue;
            }
            let mut start = 0;
            let mut span: f64 = 0.0;
            for i in 1..=n {
                if i == n || mask & (1 << (i - 1)) != 0 {
                    span = span.max(tour_cost(m, 0, &order[start..i]));
                    start = i;
                }
            }
            best = best.min(span);
        }
        best
    }

    fn circle(n: usize) -> (Euclid, Vec<u32>) {
        let mut points = vec![[0.0, 0.0]];
        for i in 0..n {
            let a = i as f64 * 2.0 * std::f64::consts::PI / n as f64;
            let r = 1.0 + (i * 7 % 5) as f64;
            points.push([r * a.cos(), r * a.sin()]);
        }
        (Euclid::new(points), (1..=n as u32).collect())
    }

    #[test]
    fn the_cut_of_a_fixed_order_is_optimal() {
        let (m, order) = circle(11);
        for trips in 1..=5 {
            let giant = Giant::new(&m, 0, &order);
            let (_, span) = giant.best_cuts(trips);
            let exact = brute_force(&m, &order, trips);
            assert!(
                (span - exact).abs() <= 1e-9 * exact,
                "{trips}: {span} vs {exact}"
            );
        }
    }

    #[test]
    fn split_serves_every_task_once_within_the_trip_count() {
        let (m, order) = circle(40);
        for trips in [1, 3, 7, 40, 60] {
            let tours = split(&m, 0, &order, trips);
            assert!(tours.len() <= trips && !tours.is_empty());
            let mut seen: Vec<u32> = tours.concat();
            seen.sort_unstable();
            assert_eq!(seen, order);
        }
    }

    #[test]
    fn a_non_metric_order_is_cut_validly_and_never_above_one_trip() {
        // From task 1 the way home is long, so the tour's prefix 0 → 1 → 0 outruns the whole
        // tour 0 → 1 → 2 → 0.
        let rows = vec![
            vec![0.0, 1.0, 50.0],
            vec![100.0, 0.0, 1.0],
            vec![1.0, 50.0, 0.0],
        ];
        let m = UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()));
        for trips in 1..=3 {
            let giant = Giant::new(&m, 0, &[1, 2]);
            let (starts, span) = giant.best_cuts(trips);
            assert!(starts.len() <= trips && starts[0] == 0, "{starts:?}");
            assert!(span <= giant.trip(0, 1), "{trips}: {span}");
            assert_eq!(span, giant.makespan(&starts));
            let tours = split(&m, 0, &[1, 2], trips);
            assert!(tours.len() <= trips);
            assert_eq!(tours.concat().len(), 2);
        }
    }

    #[test]
    fn more_trips_never_lengthen_the_makespan() {
        let (m, order) = circle(30);
        let span = |t: usize| {
            split(&m, 0, &order, t)
                .iter()
                .map(|tour| tour_cost(&m, 0, tour))
                .fold(0.0, f64::max)
        };
        let spans: Vec<f64> = (1..8).map(span).collect();
        for w in spans.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-12), "{spans:?}");
        }
    }
}
