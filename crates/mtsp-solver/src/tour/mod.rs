//! One agent's tour: its cost, the paper's 2-opt, and an exact solver for tiny tours.
//!
//! A tour is the list of task nodes in visiting order; the depot is implicit at both ends. In
//! the "extended" indexing used by the moves, position 0 and position `len + 1` are the depot
//! and position `i` in `1..=len` is `tour[i - 1]`.

pub mod all;
pub mod local;
pub mod memo;
pub mod three_opt;
mod work_queue;

use crate::metric::Metric;

/// The length of depot → tour… → depot, summed in visiting order (the order clients use to
/// recompute it).
pub fn tour_cost(m: &impl Metric, depot: usize, tour: &[u32]) -> f64 {
    let mut cost = 0.0;
    let mut prev = depot;
    for &t in tour {
        cost += m.dist(prev, t as usize);
        prev = t as usize;
    }
    if !tour.is_empty() {
        cost += m.dist(prev, depot);
    }
    cost
}

/// The node at extended position `e` of `tour`.
#[inline]
pub(crate) fn at(tour: &[u32], depot: usize, e: usize) -> usize {
    if e == 0 || e > tour.len() {
        depot
    } else {
        tour[e - 1] as usize
    }
}

/// The cost of travelling the nodes at extended positions `from..=to` backwards minus forwards:
/// what reversing that stretch adds on an asymmetric metric (always 0 when the distances among
/// tasks are symmetric and the stretch holds tasks only).
pub(crate) fn reversal_extra(
    m: &impl Metric,
    tour: &[u32],
    depot: usize,
    from: usize,
    to: usize,
) -> f64 {
    let depot_inside = from == 0 || to > tour.len();
    if m.symmetric() || (m.tasks_symmetric() && !depot_inside) {
        return 0.0;
    }
    let mut extra = 0.0;
    for e in from..to {
        let (u, v) = (at(tour, depot, e), at(tour, depot, e + 1));
        extra += m.dist(v, u) - m.dist(u, v);
    }
    extra
}

/// The change in length from the 2-opt move that reverses extended positions `p + 1..=q`, if
/// it shortens the tour by more than `eps`.
#[inline]
pub(crate) fn two_opt_gain(
    m: &impl Metric,
    tour: &[u32],
    depot: usize,
    p: usize,
    q: usize,
    eps: f64,
) -> Option<f64> {
    let (xp, xp1) = (at(tour, depot, p), at(tour, depot, p + 1));
    let (xq, xq1) = (at(tour, depot, q), at(tour, depot, q + 1));
    let mut delta = m.dist(xp, xq) + m.dist(xp1, xq1) - m.dist(xp, xp1) - m.dist(xq, xq1);
    if delta < -eps {
        delta += reversal_extra(m, tour, depot, p + 1, q);
    }
    (delta < -eps).then_some(delta)
}

/// The gain below which a move is rounding noise, for a tour of about `cost`.
#[inline]
pub(crate) fn noise(cost: f64) -> f64 {
    1e-12 * cost.max(f64::MIN_POSITIVE)
}

/// The paper's 2-opt: tries every pair of edges, applies the first that shortens the tour, and
/// repeats until none does. Returns the tour's cost. O(len²) per sweep.
#[cfg(test)]
pub fn two_opt(m: &impl Metric, depot: usize, tour: &mut [u32]) -> f64 {
    two_opt_until(m, depot, tour, &|| false)
}

/// `two_opt` that gives up, leaving a valid (shorter or equal) tour, as soon as `halt` says so;
/// `halt` is asked once per O(len) stretch of work, so long tours still stop promptly.
pub fn two_opt_until(
    m: &impl Metric,
    depot: usize,
    tour: &mut [u32],
    halt: &dyn Fn() -> bool,
) -> f64 {
    let n = tour.len();
    let eps = noise(tour_cost(m, depot, tour));
    let mut improved = true;
    while improved {
        improved = false;
        for p in 0..n.saturating_sub(1) {
            if halt() {
                return tour_cost(m, depot, tour);
            }
            for q in p + 2..=n {
                if two_opt_gain(m, tour, depot, p, q, eps).is_some() {
                    tour[p..q].reverse();
                    improved = true;
                    break;
                }
            }
            if improved {
                break;
            }
        }
    }
    tour_cost(m, depot, tour)
}

/// Tours of at most this many tasks are solved exactly.
pub const EXACT_MAX: usize = 8;

/// Replaces `tour` by an optimal order (Held–Karp dynamic programming) and returns its cost.
/// Meant for tours of at most `EXACT_MAX` tasks; O(2^len · len²).
///
/// The improvement phase calls this on every short route it changes (most routes when a
/// thousand agents share five thousand tasks), so the tables live on the stack and the
/// distances among the tour's nodes are read once into a local matrix: the recursion then
/// makes len² + 2·len metric calls instead of 2^len · len².
pub fn solve_exact(m: &impl Metric, depot: usize, tour: &mut [u32]) -> f64 {
    const CELLS: usize = (1 << EXACT_MAX) * EXACT_MAX;
    let n = tour.len();
    assert!(n <= EXACT_MAX, "exact solve of {n} tasks");
    if n <= 1 {
        return tour_cost(m, depot, tour);
    }
    // between[j * n + k] is task j to task k; out[j] the depot to j, back[j] j to the depot.
    let mut between = [0.0f64; EXACT_MAX * EXACT_MAX];
    let (mut out, mut back) = ([0.0f64; EXACT_MAX], [0.0f64; EXACT_MAX]);
    for j in 0..n {
        let tj = tour[j] as usize;
        out[j] = m.dist(depot, tj);
        back[j] = m.dist(tj, depot);
        for k in 0..n {
            if k != j {
                between[j * n + k] = m.dist(tj, tour[k] as usize);
            }
        }
    }
    let full = 1usize << n;
    let mut best = [f64::INFINITY; CELLS];
    let mut from = [u8::MAX; CELLS];
    for j in 0..n {
        best[(1 << j) * n + j] = out[j];
    }
    for mask in 1..full {
        // The tasks in `mask`, lowest first, then those not in it: the order the comparisons
        // were made in when every pair was tried, so ties resolve as they did.
        let mut ends = mask;
        while ends != 0 {
            let j = ends.trailing_zeros() as usize;
            ends &= ends - 1;
            let here = best[mask * n + j];
            if !here.is_finite() {
                continue;
            }
            let mut rest = !mask & (full - 1);
            while rest != 0 {
                let k = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                let next = mask | (1 << k);
                let c = here + between[j * n + k];
                if c < best[next * n + k] {
                    best[next * n + k] = c;
                    from[next * n + k] = j as u8;
                }
            }
        }
    }
    let last_mask = full - 1;
    let mut end = 0;
    let mut end_cost = f64::INFINITY;
    for j in 0..n {
        let c = best[last_mask * n + j] + back[j];
        if c < end_cost {
            end_cost = c;
            end = j;
        }
    }
    let mut order = [0u32; EXACT_MAX];
    // Filled from the back: the walk goes from the last task to the first.
    let (mut mask, mut j, mut slot) = (last_mask, end, n);
    loop {
        slot -= 1;
        order[slot] = tour[j];
        let prev = from[mask * n + j];
        mask &= !(1 << j);
        if prev == u8::MAX {
            break;
        }
        j = prev as usize;
    }
    let order = &order[..n];
    let current = tour_cost(m, depot, tour);
    let proposed = tour_cost(m, depot, order);
    if proposed < current {
        tour.copy_from_slice(order);
        proposed
    } else {
        current
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::metric::{Euclid, Matrix, UserMatrix};
    use proptest::prelude::*;
    use std::sync::Arc;

    /// The best tour cost by trying every order.
    pub(crate) fn brute_force(m: &impl Metric, depot: usize, tour: &[u32]) -> f64 {
        fn go(
            m: &impl Metric,
            depot: usize,
            rest: &mut Vec<u32>,
            path: &mut Vec<u32>,
            best: &mut f64,
        ) {
            if rest.is_empty() {
                *best = best.min(tour_cost(m, depot, path));
                return;
            }
            for i in 0..rest.len() {
                let t = rest.remove(i);
                path.push(t);
                go(m, depot, rest, path, best);
                path.pop();
                rest.insert(i, t);
            }
        }
        let mut best = f64::INFINITY;
        go(m, depot, &mut tour.to_vec(), &mut Vec::new(), &mut best);
        best
    }

    fn points() -> impl Strategy<Value = Vec<[f64; 2]>> {
        prop::collection::vec(
            (0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]),
            2..10,
        )
    }

    proptest! {
        #[test]
        fn two_opt_never_lengthens_and_leaves_no_improving_pair(pts in points()) {
            let m = Euclid::new(pts.clone());
            let mut tour: Vec<u32> = (1..pts.len() as u32).collect();
            let before = tour_cost(&m, 0, &tour);
            let after = two_opt(&m, 0, &mut tour);
            prop_assert!(after <= before + 1e-9);
            prop_assert!((after - tour_cost(&m, 0, &tour)).abs() < 1e-9);
            let n = tour.len();
            for p in 0..n.saturating_sub(1) {
                for q in p + 2..=n {
                    let mut t = tour.clone();
                    t[p..q].reverse();
                    prop_assert!(tour_cost(&m, 0, &t) >= after - 1e-9);
                }
            }
        }

        #[test]
        fn exact_matches_brute_force(pts in points()) {
            let m = Euclid::new(pts.clone());
            let mut tour: Vec<u32> = (1..pts.len() as u32).collect();
            let best = brute_force(&m, 0, &tour);
            let got = solve_exact(&m, 0, &mut tour);
            prop_assert!((got - best).abs() < 1e-9, "exact {got} brute {best}");
            prop_assert!((got - tour_cost(&m, 0, &tour)).abs() < 1e-9);
        }

        #[test]
        fn exact_matches_brute_force_on_asymmetric_non_metric_matrices(
            cells in prop::collection::vec(0.0..100.0f64, 81),
            size in 2..=9usize,
            depot in 0..9usize,
        ) {
            let depot = depot % size;
            let rows: Vec<Vec<f64>> = (0..size)
                .map(|a| (0..size).map(|b| if a == b { 0.0 } else { cells[a * 9 + b] }).collect())
                .collect();
            let m = UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()));
            let mut tour: Vec<u32> = (0..size as u32).filter(|&t| t as usize != depot).collect();
            let best = brute_force(&m, depot, &tour);
            let got = solve_exact(&m, depot, &mut tour);
            prop_assert!((got - best).abs() < 1e-9, "exact {got} brute {best}");
            prop_assert!((got - tour_cost(&m, depot, &tour)).abs() < 1e-9);
        }
    }

    #[test]
    fn two_opt_finds_the_optimum_of_tiny_tours() {
        for seed in 0..50u32 {
            let pts: Vec<[f64; 2]> = (0..4)
                .map(|i| {
                    [
                        ((seed * 31 + i * 17) % 23) as f64,
                        ((seed * 7 + i * 29) % 19) as f64,
                    ]
                })
                .collect();
            let m = Euclid::new(pts);
            let mut tour = vec![1, 2, 3];
            let got = two_opt(&m, 0, &mut tour);
            assert!((got - brute_force(&m, 0, &[1, 2, 3])).abs() < 1e-9);
        }
    }

    #[test]
    fn two_opt_accounts_for_asymmetric_reversals() {
        // Going "up" the chain 1→2→3 is cheap, going down is dear.
        let mut rows: Vec<Vec<f64>> = (0..4)
            .map(|a| {
                (0..4)
                    .map(|b| match b.cmp(&a) {
                        std::cmp::Ordering::Equal => 0.0,
                        std::cmp::Ordering::Greater => 1.0,
                        std::cmp::Ordering::Less => 10.0,
                    })
                    .collect()
            })
            .collect();
        rows[3][0] = 1.0;
        let m = UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()));
        let mut tour = vec![1, 2, 3];
        let before = tour_cost(&m, 0, &tour);
        let after = two_opt(&m, 0, &mut tour);
        assert_eq!(before, 4.0);
        assert_eq!(after, 4.0);
        assert_eq!(tour, vec![1, 2, 3]);
    }
}
