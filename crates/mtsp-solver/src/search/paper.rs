//! Algorithm 1 of the paper, kept faithful so it can be reproduced and used as the baseline.
//!
//! A candidate move of task `t` to agent `g` is evaluated by re-running 2-opt on both clusters it
//! touches: the old cluster without `t` (in its current order) and `g`'s cluster with `t`
//! appended (the paper does not say where a newcomer enters the order; appending and letting
//! 2-opt place it is the plain reading). The move is kept if and only if it improves
//! (max, total) strictly.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::{close_pass, PassEnd};
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::plan::Plan;
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};
use crate::tour::two_opt_until;

/// Runs passes until one accepts nothing or the watch stops it; returns the passes completed.
pub fn run(
    m: &impl Metric,
    cands: &Candidates,
    plan: &mut Plan,
    agents: usize,
    rng: &mut ChaCha8Rng,
    watch: &mut RunControl,
) -> (u32, Option<StopReason>) {
    let tasks = plan.route_of.len() - agents;
    let mut order: Vec<u32> = (agents..agents + tasks).map(|t| t as u32).collect();
    let mut without = Vec::new();
    let mut with = Vec::new();
    let halt = watch.halter();
    let mut pass = 0;
    loop {
        if watch.passes_exhausted(pass) {
            return (pass, watch.stopped());
        }
        order.shuffle(rng);
        let mut moved = 0u64;
        for &t in order.iter() {
            for &g in cands.depots(t as usize - agents) {
                // Each candidate costs two full 2-opt runs: look at the clock before every one.
                if let Some(reason) = watch.tick(Phase::Search, pass, &plan.loads) {
                    watch.moves += moved;
                    return (pass, Some(reason));
                }
                let (g, cur) = (g as usize, plan.route_of[t as usize] as usize);
                if g == cur {
                    continue;
                }
                without.clear();
                without.extend(plan.tours[cur].iter().copied().filter(|&u| u != t));
                let cost_cur = two_opt_until(m, cur, &mut without, &halt);
                with.clear();
                with.extend_from_slice(&plan.tours[g]);
                with.push(t);
                let cost_g = two_opt_until(m, g, &mut with, &halt);
                let proposed = plan.loads.after(cur, cost_cur, g, cost_g);
                if proposed.better_than(&plan.loads.objective()) {
                    plan.replace(cur, &mut without, cost_cur, g, &mut with, cost_g);
                    moved += 1;
                }
            }
        }
        pass += 1;
        match close_pass(watch, plan, pass, moved) {
            PassEnd::Continue => {}
            PassEnd::Converged => return (pass, None),
            PassEnd::Stopped(reason) => return (pass, Some(reason)),
        }
    }
}
