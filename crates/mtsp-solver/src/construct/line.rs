//! A linear order of task nodes with its path-length prefix sums, which price any consecutive
//! trip of it in O(1): what both exact cuts (`split` from one depot, `depots` among separate
//! ones) bisect over.

use crate::metric::Metric;

/// Bisection steps at most; it stops once the bound is pinned to 1e-9 of itself, below any
/// gain worth a move.
const BISECTION_STEPS: usize = 60;

pub(super) struct Line<'a, M: Metric> {
    m: &'a M,
    pub(super) order: &'a [u32],
    /// `prefix[i]` is the length of `order[0] → … → order[i]`.
    prefix: Vec<f64>,
}

impl<'a, M: Metric> Line<'a, M> {
    pub(super) fn new(m: &'a M, order: &'a [u32]) -> Line<'a, M> {
        let mut prefix = Vec::with_capacity(order.len());
        let mut sum = 0.0;
        for (i, &t) in order.iter().enumerate() {
            if i > 0 {
                sum += m.dist(order[i - 1] as usize, t as usize);
            }
            prefix.push(sum);
        }
        Line { m, order, prefix }
    }

    /// The length of the trip from and back to `depot` serving `order[i..=j]`.
    pub(super) fn trip(&self, depot: usize, i: usize, j: usize) -> f64 {
        self.m.dist(depot, self.order[i] as usize)
            + (self.prefix[j] - self.prefix[i])
            + self.m.dist(self.order[j] as usize, depot)
    }
}

/// The cut at the least bound in `lo..=hi` that `cuts` accepts, to 1e-9 of it, given `best`,
/// the cut accepted at `hi`: feasibility is monotone in the bound (a larger one never needs
/// more trips), so bisection finds it.
pub(super) fn bisect<C>(
    mut lo: f64,
    mut hi: f64,
    mut best: C,
    mut cuts: impl FnMut(f64) -> Option<C>,
) -> C {
    for _ in 0..BISECTION_STEPS {
        if hi - lo <= 1e-9 * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match cuts(mid) {
            Some(c) => {
                best = c;
                hi = mid;
            }
            None => lo = mid,
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;
    use crate::tour::tour_cost;

    #[test]
    fn a_trip_costs_what_its_tour_costs() {
        let points = vec![
            [0.0, 0.0],
            [9.0, 1.0],
            [1.0, 2.0],
            [4.0, 7.0],
            [8.0, 3.0],
            [2.0, 9.0],
        ];
        let m = Euclid::new(points);
        let order = [2, 3, 4, 5];
        let line = Line::new(&m, &order);
        for depot in 0..2 {
            for i in 0..4 {
                for j in i..4 {
                    let exact = tour_cost(&m, depot, &order[i..=j]);
                    assert!(
                        (line.trip(depot, i, j) - exact).abs() < 1e-12,
                        "{depot} {i} {j}"
                    );
                }
            }
        }
    }
}
