//! A memo of exact solves of short tours, for a search that solves the same tours over again.
//!
//! With a thousand agents over five thousand tasks every route the improvement phase touches is
//! short enough for `solve_exact`, which took 29% of such a run; and most of those tours were
//! solved before: 87% of the 450,000 exact solves in 200,000 iterations on a 1000 × 5000
//! problem were of a sequence already seen (a ruin takes a task out of a route and recreate puts
//! it back where it was; a step the annealing rule undid is drawn again). `solve_exact` is a
//! function of the depot and the sequence (its ties follow the input order), so the memo is
//! keyed by both, not by the set of tasks: what it returns is bit for bit what the solve would
//! have, and plans do not change.
//!
//! Direct-mapped and of fixed size: a sequence whose slot another took is solved again, so
//! memory stays bounded however long the search runs, and a lookup is one hash and one compare.

use super::local::{Seeds, TourOpt};
use super::{solve_exact, EXACT_MAX};
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Slots in the memo (a power of two): 80 bytes each, 5 MiB in all, allocated on first use.
/// A 200,000-iteration run on 1000 × 5000 meets about 60,000 distinct sequences.
const SLOTS: usize = 1 << 16;

/// Shorter tours are solved directly: their dynamic programme is cheaper than a lookup.
const MIN_LEN: usize = 3;

#[derive(Clone, Copy)]
struct Slot {
    depot: u32,
    /// The tour's length, or `u8::MAX` for a slot never filled.
    len: u8,
    input: [u32; EXACT_MAX],
    output: [u32; EXACT_MAX],
    cost: f64,
}

const EMPTY: Slot = Slot {
    depot: 0,
    len: u8::MAX,
    input: [0; EXACT_MAX],
    output: [0; EXACT_MAX],
    cost: 0.0,
};

/// Exact solves of short tours under one metric, remembered. Bound to the metric it was made
/// with, so a remembered solve can never answer for another one.
pub struct ExactMemo<'a, M: Metric> {
    m: &'a M,
    slots: Vec<Slot>,
}

impl<'a, M: Metric> ExactMemo<'a, M> {
    pub fn new(m: &'a M) -> ExactMemo<'a, M> {
        ExactMemo {
            m,
            slots: Vec::new(),
        }
    }

    /// For a tour of at most `EXACT_MAX` tasks: replaces it by what `solve_exact` makes of it
    /// and returns the same cost. `None` (the tour untouched) for a longer one.
    pub fn solve(&mut self, depot: usize, tour: &mut [u32]) -> Option<f64> {
        let n = tour.len();
        if n > EXACT_MAX {
            return None;
        }
        if n < MIN_LEN {
            return Some(solve_exact(self.m, depot, tour));
        }
        if self.slots.is_empty() {
            self.slots = vec![EMPTY; SLOTS];
        }
        let slot = &mut self.slots[slot_of(depot, tour)];
        if usize::from(slot.len) == n && slot.depot as usize == depot && slot.input[..n] == *tour {
            tour.copy_from_slice(&slot.output[..n]);
            return Some(slot.cost);
        }
        slot.input[..n].copy_from_slice(tour);
        let cost = solve_exact(self.m, depot, tour);
        slot.output[..n].copy_from_slice(tour);
        slot.depot = depot as u32;
        slot.len = n as u8;
        slot.cost = cost;
        Some(cost)
    }

    /// `TourOpt::optimize_priced`, with the short tours it would solve exactly answered here.
    pub fn optimize(
        &mut self,
        opt: &mut TourOpt,
        cands: &Candidates,
        depot: usize,
        tour: &mut [u32],
        seeds: Seeds,
        length: Option<f64>,
    ) -> f64 {
        match self.solve(depot, tour) {
            Some(cost) => cost,
            None => opt.optimize_priced(self.m, cands, depot, tour, seeds, length),
        }
    }
}

/// The slot of a depot and sequence: a multiplicative hash (FxHash's step), its top bits.
fn slot_of(depot: usize, tour: &[u32]) -> usize {
    const K: u64 = 0x517c_c1b7_2722_0a95;
    let mut h = (depot as u64).wrapping_mul(K);
    for &t in tour {
        h = (h.rotate_left(5) ^ u64::from(t)).wrapping_mul(K);
    }
    (h >> (64 - SLOTS.trailing_zeros())) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{Matrix, UserMatrix};
    use proptest::prelude::*;
    use std::sync::Arc;

    /// An asymmetric, non-metric matrix over `nodes` nodes from `cells` (cycled).
    fn matrix(nodes: usize, cells: &[f64]) -> UserMatrix {
        let rows = (0..nodes)
            .map(|i| {
                (0..nodes)
                    .map(|j| {
                        if i == j {
                            0.0
                        } else {
                            cells[(i * nodes + j) % cells.len()]
                        }
                    })
                    .collect()
            })
            .collect();
        UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()))
    }

    proptest! {
        /// Whatever the order of calls, and however many sequences collide in a slot, the memo
        /// answers every call with exactly what a fresh exact solve gives.
        #[test]
        fn the_memo_answers_every_call_as_the_exact_solve_does(
            cells in prop::collection::vec(0.0..100.0f64, 30..60),
            calls in prop::collection::vec((0usize..3, prop::collection::vec(3u32..14, 0..10)), 1..80),
        ) {
            let m = matrix(14, &cells);
            let mut memo = ExactMemo::new(&m);
            for (depot, tasks) in calls {
                // Distinct tasks, in the drawn order.
                let mut tour: Vec<u32> = Vec::new();
                for t in tasks {
                    if !tour.contains(&t) {
                        tour.push(t);
                    }
                }
                let mut fresh = tour.clone();
                let expected = (fresh.len() <= EXACT_MAX).then(|| solve_exact(&m, depot, &mut fresh));
                let mut remembered = tour.clone();
                let got = memo.solve(depot, &mut remembered);
                prop_assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits));
                if expected.is_some() {
                    prop_assert_eq!(&remembered, &fresh);
                } else {
                    prop_assert_eq!(&remembered, &tour);
                }
            }
        }
    }

    #[test]
    fn a_repeated_tour_is_answered_from_its_slot_and_another_depot_is_not() {
        let cells: Vec<f64> = (0..97).map(|i| ((i * 37) % 23) as f64 + 1.0).collect();
        let m = matrix(12, &cells);
        let mut memo = ExactMemo::new(&m);
        let mut first = vec![5, 9, 3, 7, 11];
        let cost = memo.solve(0, &mut first).unwrap();
        let slot = slot_of(0, &[5, 9, 3, 7, 11]);
        assert_eq!(memo.slots[slot].input[..5], [5, 9, 3, 7, 11]);
        // A forged entry shows the second call is answered from the slot, not solved again.
        memo.slots[slot].cost = cost + 1.0;
        let mut again = vec![5, 9, 3, 7, 11];
        assert_eq!(memo.solve(0, &mut again), Some(cost + 1.0));
        let mut elsewhere = vec![5, 9, 3, 7, 11];
        let fresh = solve_exact(&m, 1, &mut elsewhere.clone());
        assert_eq!(memo.solve(1, &mut elsewhere), Some(fresh));
    }
}
