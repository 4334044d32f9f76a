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
}

impl RouteCosts {
    pub fn new(cost: Vec<f64>) -> RouteCosts {
        let mut loads = RouteCosts {
            total: cost.iter().sum(),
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
        if was_top || c > self.top[2].0 {
            self.refresh_top();
        }
    }

    /// Recomputes the sum from scratch, so that many small updates cannot drift it.
    pub fn resum(&mut self) {
        self.total = self.cost.iter().sum();
    }

    fn refresh_top(&mut self) {
        let mut top = [(f64::NEG_INFINITY, usize::MAX); 3];
        for (r, &c) in self.cost.iter().enumerate() {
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
        for t in top.iter_mut() {
            if t.1 == usize::MAX {
                *t = (0.0, usize::MAX);
            }
        }
        self.top = top;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
