//! The lexicographic objective (longest route first, then the sum of routes) and the
//! bookkeeping that makes "the longest of the other routes" an O(1) question.

/// Relative slack below which two costs count as equal: a move must gain more than rounding
/// noise, or two orderings of the same tour could trade places forever.
const TOLERANCE: f64 = 1e-10;

/// The value of a solution: compared first by `max`, then by `total`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Objective {
    pub max: f64,
    pub total: f64,
}

impl Objective {
    /// Returns true if and only if `self` is strictly better than `other`:
    /// `(self.max, self.total) < (other.max, other.total)` lexicographically, each by more than
    /// rounding noise. A max that is higher at all never wins, so an accepted improvement never
    /// raises the max, not even by a rounding error.
    pub fn better_than(&self, other: &Objective) -> bool {
        let slack_max = TOLERANCE * other.max.abs().max(f64::MIN_POSITIVE);
        if self.max < other.max - slack_max {
            return true;
        }
        if self.max > other.max {
            return false;
        }
        let slack_total = TOLERANCE * other.total.abs().max(f64::MIN_POSITIVE);
        self.total < other.total - slack_total
    }
}

/// Route costs with the three largest kept aside, so the longest route outside any two is O(1).
#[derive(Clone, Debug)]
pub struct RouteCosts {
    cost: Vec<f64>,
    top: [(f64, usize); 3],
    total: f64,
    tournament: Tournament,
}

/// No route (a leaf past the last route, or an empty side).
const NONE: u32 = u32::MAX;

/// A tournament over the routes: each inner node holds the longer route of its two children
/// (the lower index on a tie), so the three longest are found in O(log k) instead of by a scan
/// of all k. The improvement phase changes a longest route at almost every step; with a
/// thousand agents the scans were 6% of its time.
#[derive(Clone, Debug)]
struct Tournament {
    leaves: usize,
    /// Node 1 is the root, node `i` has children `2i` and `2i + 1`, route `r` is leaf
    /// `leaves + r`.
    node: Vec<u32>,
}

impl Tournament {
    fn new(cost: &[f64]) -> Tournament {
        let leaves = cost.len().next_power_of_two();
        let mut node = vec![NONE; 2 * leaves];
        for r in 0..cost.len() {
            node[leaves + r] = r as u32;
        }
        for i in (1..leaves).rev() {
            node[i] = winner(cost, node[2 * i], node[2 * i + 1]);
        }
        Tournament { leaves, node }
    }

    /// Replays the matches on route `r`'s way to the root, after its cost changed.
    fn update(&mut self, cost: &[f64], r: usize) {
        let mut i = (self.leaves + r) / 2;
        while i >= 1 {
            self.node[i] = winner(cost, self.node[2 * i], self.node[2 * i + 1]);
            i /= 2;
        }
    }

    /// The longest route other than those in `out`, under node `i` (routes `lo..lo + width`).
    fn best_excluding(&self, cost: &[f64], i: usize, lo: usize, width: usize, out: &[u32]) -> u32 {
        let inside = |&x: &u32| x != NONE && (lo..lo + width).contains(&(x as usize));
        if !out.iter().any(inside) {
            return self.node[i];
        }
        if width == 1 {
            return NONE;
        }
        let half = width / 2;
        let left = self.best_excluding(cost, 2 * i, lo, half, out);
        let right = self.best_excluding(cost, 2 * i + 1, lo + half, half, out);
        winner(cost, left, right)
    }

    /// The three longest routes, longest first, ties to the lower index; `NONE` past the last.
    fn top3(&self, cost: &[f64]) -> [u32; 3] {
        let first = self.node[1];
        let second = self.best_excluding(cost, 1, 0, self.leaves, &[first]);
        let third = self.best_excluding(cost, 1, 0, self.leaves, &[first, second]);
        [first, second, third]
    }
}

/// The longer of two routes, `a` (the lower index) on a tie.
#[inline]
fn winner(cost: &[f64], a: u32, b: u32) -> u32 {
    if a == NONE || (b != NONE && cost[b as usize] > cost[a as usize]) {
        b
    } else {
        a
    }
}

impl RouteCosts {
    pub fn new(cost: Vec<f64>) -> RouteCosts {
        let mut loads = RouteCosts {
            total: cost.iter().sum(),
            tournament: Tournament::new(&cost),
            cost,
            top: [(0.0, usize::MAX); 3],
        };
        loads.refresh_top();
        loads
    }

    pub fn cost(&self, r: usize) -> f64 {
        self.cost[r]
    }

    pub fn costs(&self) -> &[f64] {
        &self.cost
    }

    pub fn max(&self) -> f64 {
        self.top[0].0
    }

    /// The index of a longest route.
    pub fn argmax(&self) -> usize {
        self.top[0].1
    }

    pub fn total(&self) -> f64 {
        self.total
    }

    pub fn objective(&self) -> Objective {
        Objective {
            max: self.max(),
            total: self.total,
        }
    }

    /// The longest cost among routes other than `a` and `b` (0 when there are none).
    #[inline]
    pub fn max_excluding(&self, a: usize, b: usize) -> f64 {
        self.top
            .iter()
            .find(|&&(_, r)| r != a && r != b)
            .map_or(0.0, |&(c, _)| c)
    }

    /// The objective after routes `a` and `b` take the costs `ca` and `cb`.
    #[inline]
    pub fn after(&self, a: usize, ca: f64, b: usize, cb: f64) -> Objective {
        let total = self.total - self.cost[a] - self.cost[b] + ca + cb;
        Objective {
            max: self.max_excluding(a, b).max(ca).max(cb),
            total,
        }
    }

    pub fn set(&mut self, r: usize, c: f64) {
        self.total += c - self.cost[r];
        let was_top = self.top.iter().any(|&(_, t)| t == r);
        self.cost[r] = c;
        self.tournament.update(&self.cost, r);
        if was_top || c > self.top[2].0 {
            self.refresh_top();
        }
    }

    /// Recomputes the sum from scratch, so that many small updates cannot drift it.
    pub fn resum(&mut self) {
        self.total = self.cost.iter().sum();
    }

    /// The three longest routes from the tournament: what a scan keeping the first of equal
    /// costs finds (`tests::scanned_top`).
    fn refresh_top(&mut self) {
        let cost = &self.cost;
        self.top = self.tournament.top3(cost).map(|r| {
            if r == NONE {
                (0.0, usize::MAX)
            } else {
                (cost[r as usize], r as usize)
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The three longest routes by a scan in index order, where a later route displaces a kept
    /// one only when strictly longer: the tournament must agree with it, ties included.
    fn scanned_top(cost: &[f64]) -> [(f64, usize); 3] {
        let mut top = [(f64::NEG_INFINITY, usize::MAX); 3];
        for (r, &c) in cost.iter().enumerate() {
            if c > top[2].0 {
                top[2] = (c, r);
                if top[2].0 > top[1].0 {
                    top.swap(1, 2);
                    if top[1].0 > top[0].0 {
                        top.swap(0, 1);
                    }
                }
            }
        }
        top.map(|t| {
            if t.1 == usize::MAX {
                (0.0, usize::MAX)
            } else {
                t
            }
        })
    }

    proptest! {
        /// After any sequence of updates (costs from a few values, so ties are common), a
        /// refresh finds what a scan of every route finds.
        #[test]
        fn the_tournament_finds_the_scanned_top_three(
            start in prop::collection::vec(0u8..4, 0..40),
            updates in prop::collection::vec((0usize..40, 0u8..4), 0..60),
        ) {
            let cost: Vec<f64> = start.iter().map(|&c| f64::from(c)).collect();
            let mut loads = RouteCosts::new(cost.clone());
            prop_assert_eq!(loads.top, scanned_top(&cost));
            for (r, c) in updates {
                if cost.is_empty() {
                    break;
                }
                let r = r % cost.len();
                loads.set(r, f64::from(c));
                loads.refresh_top();
                prop_assert_eq!(loads.top, scanned_top(loads.costs()));
            }
        }
    }

    fn obj(max: f64, total: f64) -> Objective {
        Objective { max, total }
    }

    #[test]
    fn a_lower_max_wins_even_when_the_total_rises() {
        assert!(obj(9.0, 100.0).better_than(&obj(10.0, 50.0)));
        assert!(!obj(10.0, 50.0).better_than(&obj(9.0, 100.0)));
    }

    #[test]
    fn at_equal_max_the_lower_total_wins() {
        assert!(obj(10.0, 49.0).better_than(&obj(10.0, 50.0)));
        assert!(!obj(10.0, 51.0).better_than(&obj(10.0, 50.0)));
    }

    #[test]
    fn equal_objectives_and_rounding_noise_are_not_improvements() {
        assert!(!obj(10.0, 50.0).better_than(&obj(10.0, 50.0)));
        assert!(!obj(10.0 - 1e-14, 50.0).better_than(&obj(10.0, 50.0)));
        assert!(!obj(10.0 + 1e-14, 40.0).better_than(&obj(10.0, 50.0)));
        assert!(obj(10.0 - 1e-14, 40.0).better_than(&obj(10.0, 50.0)));
        assert!(!obj(10.0, 50.0 - 1e-13).better_than(&obj(10.0, 50.0)));
    }

    #[test]
    fn loads_track_the_longest_other_route() {
        let mut l = RouteCosts::new(vec![3.0, 7.0, 5.0, 1.0]);
        assert_eq!(l.max(), 7.0);
        assert_eq!(l.max_excluding(1, 9), 5.0);
        assert_eq!(l.max_excluding(1, 2), 3.0);
        l.set(3, 8.0);
        assert_eq!(l.argmax(), 3);
        assert_eq!(l.total(), 23.0);
        l.set(3, 0.5);
        assert_eq!(l.max(), 7.0);
        let after = l.after(1, 2.0, 2, 2.0);
        assert_eq!(after.max, 3.0);
        assert_eq!(after.total, 7.5);
    }
}
