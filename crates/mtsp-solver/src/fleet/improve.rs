//! The fleet search's improvement phase: ruin and recreate with annealing, run as independent
//! seeded workers (one per thread) that share the best plan at fixed epochs, as the main
//! pipeline's phase does (`crate::improve`).
//!
//! A worker changes a few routes per iteration and journals them (`State::save`), so undoing a
//! rejected step and pricing an accepted one cost what the touched routes cost, not the plan.
//! At every sync the best plan is polished whole (2-opt, Or-opt and 3-opt per route: shorter is
//! never worse and never breaks a limit) and every worker starts again from it. Syncs come at
//! fixed iteration counts, so with `iterations` the result depends only on the seed, the input
//! and the number of threads.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::search::{Search, State};
use crate::improve::schedule;
use crate::options::Options;
use crate::plan::objective::Objective;
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};
use crate::tour::all::{optimize_all, Depth};
use crate::tour::local::TourOpt;

/// Iterations each worker runs between two looks at the others.
const EPOCH: u64 = 256;

/// Every this many epochs, every worker restarts from the best plan found.
const SYNC_EVERY: u32 = 8;

/// The target sits this fraction below the best makespan.
const TARGET_GAP: f64 = 0.01;

/// The weight of a route's duration in the score, against its excess over the target.
const TOTAL_WEIGHT: f64 = 0.01;

/// Annealing temperatures as fractions of the first makespan.
const TEMPERATURE_START: f64 = 0.05;
const TEMPERATURE_END: f64 = 0.0001;

/// With no new best in this many epochs (and half of those run so far), the phase ends.
const STALL_EPOCHS: u32 = 1600;

/// The most passes of relocations and swaps run on a new shared best at a sync.
const LOCAL_PASSES: u32 = 4;

/// One search thread: its own scratch space, current plan, best plan and random stream.
struct Worker<'s, 'a, M: crate::metric::Metric> {
    search: Search<'s, 'a, M>,
    st: State,
    best: State,
    rng: ChaCha8Rng,
    target: f64,
    iterations: u64,
    /// New bests since the last reset: the steps in the line of descent of this worker's best.
    gains: u64,
}

impl<M: crate::metric::Metric> Worker<'_, '_, M> {
    fn reset(&mut self, best: &State) {
        self.st = best.clone();
        if best.value_better_than(&self.best) {
            self.best = best.clone();
        }
        self.gains = 0;
        self.target = self.best.loads.max() * (1.0 - TARGET_GAP);
    }

    fn score(&self, cost: f64) -> f64 {
        (cost - self.target).max(0.0) + TOTAL_WEIGHT * cost
    }

    /// One ruin-and-recreate step, kept or undone by the annealing rule at `temperature`.
    fn iterate(&mut self, temperature: f64) {
        let pool = self.st.pool.clone();
        self.st.begin();
        let mut removed = Vec::new();
        let mut touched = self.search.ruin(&mut self.st, &mut self.rng, &mut removed);
        self.search.recreate(
            &mut self.st,
            &mut self.rng,
            removed,
            self.target,
            &mut touched,
        );
        for &g in &touched {
            let mut tour = self.st.take(g);
            let seeds = tour.clone();
            let measured = self.search.reoptimise(g, &mut tour, &seeds);
            self.search.set_route(&mut self.st, g, tour, measured);
        }
        self.iterations += 1;
        let delta: f64 = self
            .st
            .saved()
            .map(|(g, old)| self.score(self.st.loads.cost(g)) - self.score(old))
            .sum();
        let threshold = -temperature * self.rng.random::<f64>().max(f64::MIN_POSITIVE).ln();
        let (now, before) = (self.st.pool.len(), pool.len());
        let accepted = now <= before && (now < before || delta < threshold);
        if !accepted {
            self.st.rollback(pool);
            return;
        }
        self.st.commit();
        if self.st.value_better_than(&self.best) {
            self.st.loads.resum();
            self.best = self.st.clone();
            self.gains += 1;
            self.target = self.best.loads.max() * (1.0 - TARGET_GAP);
        }
    }
}

/// Improves `st` until the budget ends; returns the best plan, why the phase stopped and the
/// epochs it ran. `at_bound` says when a plan is provably optimal in its makespan.
pub(super) fn improve<M: crate::metric::Metric>(
    search: &Search<M>,
    st: State,
    options: &Options,
    watch: &mut RunControl,
    pass0: u32,
    lower_bound: f64,
) -> (State, Option<StopReason>, u32) {
    let (k, n) = (search.s.k, search.s.n);
    let at_bound = |x: &State| x.pool.is_empty() && x.loads.max() <= lower_bound * (1.0 + 1e-9);
    if n < 2 {
        return (st, None, 0);
    }
    if at_bound(&st) {
        return (st, Some(StopReason::LowerBound), 0);
    }
    let start = Instant::now();
    let span = watch.deadline().map(|d| d.saturating_duration_since(start));
    let scale = st.loads.max().max(f64::MIN_POSITIVE);
    let (t0, t1) = (TEMPERATURE_START * scale, TEMPERATURE_END * scale);
    let threads = options
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let per_worker_cap = options.iterations.map(|i| i.div_ceil(threads as u64));
    let mut workers: Vec<Worker<M>> = (0..threads)
        .map(|i| Worker {
            search: Search {
                s: search.s,
                cands: search.cands,
                servable: search.servable,
                opt: TourOpt::new(k + n),
                targets: Vec::new(),
            },
            st: st.clone(),
            best: st.clone(),
            rng: ChaCha8Rng::seed_from_u64(
                options.seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i as u64 + 1),
            ),
            target: st.loads.max() * (1.0 - TARGET_GAP),
            iterations: 0,
            gains: 0,
        })
        .collect();
    let mut sync_search = Search {
        s: search.s,
        cands: search.cands,
        servable: search.servable,
        opt: TourOpt::new(k + n),
        targets: Vec::new(),
    };
    let mut best = st;
    let mut committed = watch.moves;
    let mut best_from: Option<usize> = None;
    let (mut epoch, mut last_better, mut last_polished) = (0u32, 0u32, 0u32);
    let reason = loop {
        let done = workers[0].iterations;
        let epoch_len = per_worker_cap.map_or(EPOCH, |cap| EPOCH.min(cap.saturating_sub(done)));
        if epoch_len == 0 {
            break Some(StopReason::Iterations);
        }
        let (stop, deadline) = (watch.stop_signal(), watch.deadline());
        workers.par_iter_mut().for_each(|w| {
            for _ in 0..epoch_len {
                if stop.is_stopped() || deadline.is_some_and(|d| Instant::now() >= d) {
                    break;
                }
                let fraction = schedule(start, span, w.iterations, per_worker_cap);
                w.iterate(t0 * (t1 / t0).powf(fraction));
            }
        });
        epoch += 1;
        for (i, w) in workers.iter().enumerate() {
            if w.best.value_better_than(&best) {
                best = w.best.clone();
                last_better = epoch;
                best_from = Some(i);
            }
        }
        watch.moves = committed + best_from.map_or(0, |i| workers[i].gains);
        let pass = pass0.saturating_add(epoch);
        let stopped = if last_better == epoch {
            watch.milestone_plan(Phase::Improve, pass, &best.loads, &best.tours)
        } else {
            watch.tick(Phase::Improve, pass, &best.loads)
        };
        if let Some(reason) = stopped {
            break Some(reason);
        }
        if at_bound(&best) {
            break Some(StopReason::LowerBound);
        }
        if epoch - last_better >= STALL_EPOCHS.max(epoch / 2) {
            break Some(StopReason::Stalled);
        }
        if epoch % SYNC_EVERY == 0 {
            committed = watch.moves;
            best_from = None;
            if last_better > last_polished {
                last_polished = epoch;
                let improved = sync_search.local_search(&mut best, LOCAL_PASSES);
                if polish(search, &mut best) || improved {
                    last_better = epoch;
                    if at_bound(&best) {
                        break Some(StopReason::LowerBound);
                    }
                }
            }
            for w in workers.iter_mut() {
                w.reset(&best);
            }
        }
    };
    watch.moves = committed + best_from.map_or(0, |i| workers[i].gains);
    (best, reason, epoch)
}

/// Re-optimises every route of `st` deeply, keeping each new order that is shorter; returns
/// whether the plan got better.
pub(super) fn polish<M: crate::metric::Metric>(search: &Search<M>, st: &mut State) -> bool {
    let (k, n) = (search.s.k, search.s.n);
    let before: Objective = st.loads.objective();
    let mut tours = st.tours.clone();
    optimize_all(&search.s.ends, search.cands, &mut tours, k + n, Depth::Deep);
    for (g, tour) in tours.into_iter().enumerate() {
        let (d, sv) = search.measure(g, &tour);
        // Shorter is never worse, but keep the stored route if rounding says otherwise.
        if d < st.dist[g] {
            search.set_route(st, g, tour, (d, sv));
        }
    }
    st.loads.resum();
    st.loads.objective().better_than(&before)
}
