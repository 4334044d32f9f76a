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

/// The change in length when the string `tour[p..p + len]` is replaced by `other`.
pub fn replace_delta(
    m: &impl Metric,
    depot: usize,
    tour: &[u32],
    p: usize,
    len: usize,
    other: &[u32],
) -> f64 {
    let out = &tour[p..p + len];
    let prev = if p == 0 { depot } else { tour[p - 1] as usize };
    let next = if p + len == tour.len() {
        depot
    } else {
        tour[p + len] as usize
    };
    let (of, ol) = (other[0] as usize, other[other.len() - 1] as usize);
    let (sf, sl) = (out[0] as usize, out[len - 1] as usize);
    m.dist(prev, of) + inner(m, other) + m.dist(ol, next)
        - m.dist(prev, sf)
        - inner(m, out)
        - m.dist(sl, next)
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
            for a in 1..=CROSS_MAX.min(tr.len() - p) {
                for b in 1..=CROSS_MAX.min(tg.len() - q) {
                    let (sr, sg) = (&tr[p..p + a], &tg[q..q + b]);
                    let cr = plan.loads.cost(r) + replace_delta(m, r, tr, p, a, sg);
                    let cg = plan.loads.cost(g) + replace_delta(m, g, tg, q, b, sr);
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
        let c_from = self.opt.optimize_priced(
            m,
            self.cands,
            r,
            &mut self.trial_from,
            Seeds::Only(&seeds),
            Some(cost_r),
        );
        let c_to = self.opt.optimize_priced(
            m,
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
            let dr = replace_delta(&m, 0, &r, p, a, &g[q..q + b]);
            let dg = replace_delta(&m, 1, &g, q, b, &r[p..p + a]);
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
