//! Inter-route exchanges for the `fast` passes, tried when relocating a task gains nothing:
//! cross-exchange (swapping a string of 1–3 tasks of one route with a string of 1–3 tasks of
//! another; 1 and 1 is the plain swap), and 2-opt* (exchanging the tails of two routes, each tail
//! then returning to its new agent's depot). All are priced exactly in O(string) or from prefix
//! lengths; all draw partners from the task's nearest tasks.

use super::fast::Fast;
use crate::metric::Metric;
use crate::plan::objective::Objective;
use crate::plan::Plan;
use crate::tour::local::Seeds;

/// How many of a task's nearest tasks (in other routes) are tried as exchange partners.
const PARTNERS: usize = 6;

/// The longest string a cross-exchange moves.
const CROSS_MAX: usize = 3;

/// Path lengths from the depot: `pre[i]` is the length of depot → `tour[0]` … `tour[i - 1]`.
pub fn prefixes(m: &impl Metric, depot: usize, tour: &[u32], pre: &mut Vec<f64>) {
    pre.clear();
    pre.push(0.0);
    let mut at = depot;
    let mut acc = 0.0;
    for &t in tour {
        acc += m.dist(at, t as usize);
        pre.push(acc);
        at = t as usize;
    }
}

/// A tour with its `prefixes`.
#[derive(Clone, Copy)]
pub struct Prefixed<'a> {
    pub tour: &'a [u32],
    pub pre: &'a [f64],
}

/// The length of `head[..a]` followed by `tail[b..]`, as a closed route from `depot`, given
/// the prefix lengths of `head` (from `depot`) and of `tail` (from its own depot).
pub fn spliced_cost(
    m: &impl Metric,
    depot: usize,
    head: Prefixed,
    a: usize,
    tail: Prefixed,
    b: usize,
) -> f64 {
    let (head, head_pre) = (head.tour, head.pre);
    let (tail, tail_pre) = (tail.tour, tail.pre);
    let tail_len = tail.len() - b;
    if a == 0 && tail_len == 0 {
        return 0.0;
    }
    let head_end = if a == 0 { depot } else { head[a - 1] as usize };
    if tail_len == 0 {
        return head_pre[a] + m.dist(head_end, depot);
    }
    let inner = tail_pre[tail.len()] - tail_pre[b + 1];
    let (start, end) = (tail[b] as usize, tail[tail.len() - 1] as usize);
    head_pre[a] + m.dist(head_end, start) + inner + m.dist(end, depot)
}

/// The length of the path through `s` in order.
fn inner(m: &impl Metric, s: &[u32]) -> f64 {
    s.windows(2)
        .map(|w| m.dist(w[0] as usize, w[1] as usize))
        .sum()
}

/// The strings of 1 to `CROSS_MAX` tasks that start at position `p` of a tour, with the parts
/// of a cross-exchange's price that depend on one string alone. A task's exchanges with one
/// partner pair each of its strings with each of the partner's, so these are computed once
/// per string rather than once per pair: a third of the metric calls, in the passes that were
/// a quarter of a 1000 × 5000 run.
struct Strings {
    /// The node before the strings and their first task.
    prev: usize,
    first: usize,
    /// How many strings (the longest is `count` tasks).
    count: usize,
    /// For the string of `a + 1` tasks: its last task, the node after it, the length of the
    /// path through it, and the length of the edge leaving it.
    last: [usize; CROSS_MAX],
    next: [usize; CROSS_MAX],
    inner: [f64; CROSS_MAX],
    leave: [f64; CROSS_MAX],
    /// The edge from `prev` to `first`.
    enter: f64,
}

impl Strings {
    fn at(m: &impl Metric, depot: usize, tour: &[u32], p: usize) -> Strings {
        let prev = if p == 0 { depot } else { tour[p - 1] as usize };
        let first = tour[p] as usize;
        let mut strings = Strings {
            prev,
            first,
            count: CROSS_MAX.min(tour.len() - p),
            last: [0; CROSS_MAX],
            next: [0; CROSS_MAX],
            inner: [0.0; CROSS_MAX],
            leave: [0.0; CROSS_MAX],
            enter: m.dist(prev, first),
        };
        for a in 0..strings.count {
            let end = p + a + 1;
            let last = tour[end - 1] as usize;
            let next = if end == tour.len() {
                depot
            } else {
                tour[end] as usize
            };
            strings.last[a] = last;
            strings.next[a] = next;
            strings.inner[a] = inner(m, &tour[p..end]);
            strings.leave[a] = m.dist(last, next);
        }
        strings
    }

    /// The change in this tour's length when its string of `a` tasks is replaced by `other`'s
    /// string of `b` tasks; `enter` is the edge from this string's `prev` to `other.first`.
    #[inline]
    fn replaced_by(&self, m: &impl Metric, a: usize, other: &Strings, b: usize, enter: f64) -> f64 {
        let (a, b) = (a - 1, b - 1);
        enter + other.inner[b] + m.dist(other.last[b], self.next[a])
            - self.enter
            - self.inner[a]
            - self.leave[a]
    }
}

enum Exchange {
    /// `r[p..p + a]` and `g[q..q + b]` trade places.
    Cross {
        p: usize,
        a: usize,
        q: usize,
        b: usize,
    },
    /// `r' = r[..a] + g[b..]`, `g' = g[..b] + r[a..]`.
    Tails { a: usize, b: usize },
}

impl<M: Metric> Fast<'_, M> {
    /// Makes `self.prefix[r]` the prefixes of route `r` as it stands.
    fn refresh_prefix(&mut self, plan: &Plan, r: usize) {
        if !self.fresh[r] {
            prefixes(self.m, r, &plan.tours[r], &mut self.prefix[r]);
            self.fresh[r] = true;
        }
    }

    /// Tries a swap or a 2-opt* between task node `t` and its nearest tasks in other routes;
    /// applies the best that improves the plan.
    pub fn exchange(&mut self, plan: &mut Plan, t: usize) -> bool {
        let m = self.m;
        let r = plan.route_of[t] as usize;
        let p = plan.pos[t] as usize;
        let current = plan.loads.objective();
        let mut best: Option<(Objective, usize, Exchange, f64, f64)> = None;
        self.refresh_prefix(plan, r);
        let strings = Strings::at(m, r, &plan.tours[r], p);
        let mut tried = 0;
        for &u in self.cands.tasks(t) {
            let u = u as usize;
            let g = plan.route_of[u] as usize;
            if g == r {
                continue;
            }
            tried += 1;
            if tried > PARTNERS {
                break;
            }
            let q = plan.pos[u] as usize;
            let (tr, tg) = (&plan.tours[r], &plan.tours[g]);
            self.refresh_prefix(plan, g);
            let (pre_r, pre_g) = (&self.prefix[r], &self.prefix[g]);
            let mut consider = |cr: f64, cg: f64, ex: Exchange| {
                let obj = plan.loads.after(r, cr, g, cg);
                if obj.better_than(&current) && best.as_ref().is_none_or(|b| obj.better_than(&b.0))
                {
                    best = Some((obj, g, ex, cr, cg));
                }
            };
            let ours = &strings;
            let theirs = Strings::at(m, g, tg, q);
            let enter_r = m.dist(ours.prev, theirs.first);
            let enter_g = m.dist(theirs.prev, ours.first);
            for a in 1..=ours.count {
                for b in 1..=theirs.count {
                    let cr = plan.loads.cost(r) + ours.replaced_by(m, a, &theirs, b, enter_r);
                    let cg = plan.loads.cost(g) + theirs.replaced_by(m, b, ours, a, enter_g);
                    consider(cr, cg, Exchange::Cross { p, a, q, b });
                }
            }
            // New edge t → u, and new edge u → t.
            for (a, b) in [(p + 1, q), (p, q + 1)] {
                let (pr, pg) = (
                    Prefixed {
                        tour: tr,
                        pre: pre_r,
                    },
                    Prefixed {
                        tour: tg,
                        pre: pre_g,
                    },
                );
                let cr = spliced_cost(m, r, pr, a, pg, b);
                let cg = spliced_cost(m, g, pg, b, pr, a);
                consider(cr, cg, Exchange::Tails { a, b });
            }
        }
        let Some((_, g, ex, cost_r, cost_g)) = best else {
            return false;
        };
        self.trial_from.clear();
        self.trial_to.clear();
        let (tr, tg) = (&plan.tours[r], &plan.tours[g]);
        match ex {
            Exchange::Cross { p, a, q, b } => {
                self.trial_from.extend_from_slice(&tr[..p]);
                self.trial_from.extend_from_slice(&tg[q..q + b]);
                self.trial_from.extend_from_slice(&tr[p + a..]);
                self.trial_to.extend_from_slice(&tg[..q]);
                self.trial_to.extend_from_slice(&tr[p..p + a]);
                self.trial_to.extend_from_slice(&tg[q + b..]);
            }
            Exchange::Tails { a, b } => {
                self.trial_from.extend_from_slice(&tr[..a]);
                self.trial_from.extend_from_slice(&tg[b..]);
                self.trial_to.extend_from_slice(&tg[..b]);
                self.trial_to.extend_from_slice(&tr[a..]);
            }
        }
        let seeds = [t as u32];
        let c_from = self.exact.optimize(
            &mut self.opt,
            self.cands,
            r,
            &mut self.trial_from,
            Seeds::Only(&seeds),
            Some(cost_r),
        );
        let c_to = self.exact.optimize(
            &mut self.opt,
            self.cands,
            g,
            &mut self.trial_to,
            Seeds::Only(&seeds),
            Some(cost_g),
        );
        let floor = self.floor(plan);
        if plan.loads.after(r, c_from, g, c_to).better_than(&current)
            && super::fast::keeps_floor(floor, plan.loads.cost(r), c_from)
            && super::fast::keeps_floor(floor, plan.loads.cost(g), c_to)
        {
            self.commit(plan, r, c_from, g, c_to);
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{skewed, Euclid};
    use crate::tour::tour_cost;
    use proptest::prelude::*;

    fn setup(pts: &[[f64; 2]], cut: usize) -> (Euclid, Vec<u32>, Vec<u32>) {
        let n = pts.len();
        let cut = 3 + cut % (n - 3);
        (
            Euclid::new(pts.to_vec()),
            (2..cut as u32).collect(),
            (cut as u32..n as u32).collect(),
        )
    }

    fn points() -> impl Strategy<Value = Vec<[f64; 2]>> {
        prop::collection::vec(
            (0.0..100.0f64, 0.0..100.0f64).prop_map(|(x, y)| [x, y]),
            4..40,
        )
    }

    proptest! {
        #[test]
        fn the_two_opt_star_price_equals_the_recomputed_cost(pts in points(), cut in 0usize..100, a in 0usize..100, b in 0usize..100) {
            let (m, r, g) = setup(&pts, cut);
            let (a, b) = (a % (r.len() + 1), b % (g.len() + 1));
            let (mut pr, mut pg) = (Vec::new(), Vec::new());
            prefixes(&m, 0, &r, &mut pr);
            prefixes(&m, 1, &g, &mut pg);
            let (xr, xg) = (Prefixed { tour: &r, pre: &pr }, Prefixed { tour: &g, pre: &pg });
            let priced = spliced_cost(&m, 0, xr, a, xg, b);
            let joined: Vec<u32> = r[..a].iter().chain(&g[b..]).copied().collect();
            prop_assert!((priced - tour_cost(&m, 0, &joined)).abs() < 1e-9);
            let priced = spliced_cost(&m, 1, xg, b, xr, a);
            let joined: Vec<u32> = g[..b].iter().chain(&r[a..]).copied().collect();
            prop_assert!((priced - tour_cost(&m, 1, &joined)).abs() < 1e-9);
        }

        #[test]
        fn the_cross_exchange_price_equals_the_recomputed_cost(
            pts in points(), cut in 0usize..100, p in 0usize..100, q in 0usize..100, a in 1usize..4, b in 1usize..4,
        ) {
            let (m, r, g) = setup(&pts, cut);
            let (p, q) = (p % r.len(), q % g.len());
            let (a, b) = (a.min(r.len() - p), b.min(g.len() - q));
            let r2: Vec<u32> = r[..p].iter().chain(&g[q..q + b]).chain(&r[p + a..]).copied().collect();
            let g2: Vec<u32> = g[..q].iter().chain(&r[p..p + a]).chain(&g[q + b..]).copied().collect();
            let (sr, sg) = (Strings::at(&m, 0, &r, p), Strings::at(&m, 1, &g, q));
            let dr = sr.replaced_by(&m, a, &sg, b, m.dist(sr.prev, sg.first));
            let dg = sg.replaced_by(&m, b, &sr, a, m.dist(sg.prev, sr.first));
            prop_assert!((tour_cost(&m, 0, &r2) - tour_cost(&m, 0, &r) - dr).abs() < 1e-9);
            prop_assert!((tour_cost(&m, 1, &g2) - tour_cost(&m, 1, &g) - dg).abs() < 1e-9);
        }
    }

    #[test]
    fn prices_hold_on_asymmetric_matrices() {
        let n = 12;
        let m = skewed(n, 5, 11, 13);
        let r: Vec<u32> = (2..7).collect();
        let g: Vec<u32> = (7..12).collect();
        let (mut pr, mut pg) = (Vec::new(), Vec::new());
        prefixes(&m, 0, &r, &mut pr);
        prefixes(&m, 1, &g, &mut pg);
        for a in 0..=r.len() {
            for b in 0..=g.len() {
                let joined: Vec<u32> = r[..a].iter().chain(&g[b..]).copied().collect();
                let (xr, xg) = (
                    Prefixed { tour: &r, pre: &pr },
                    Prefixed { tour: &g, pre: &pg },
                );
                let priced = spliced_cost(&m, 0, xr, a, xg, b);
                assert!((priced - tour_cost(&m, 0, &joined)).abs() < 1e-9);
            }
        }
    }
}
