//! The time-bounded improvement phase: ruin and recreate with simulated annealing, run as
//! independent seeded workers that share the best solution at fixed epochs.
//!
//! Each iteration removes strings of tasks near a seed (`ruin`), reinserts them where they cost
//! least without pushing a route past the target (`recreate`), re-optimises the touched tours,
//! and keeps the result by an annealing rule on a surrogate score. The score is the excess of
//! every route over a target just below the best makespan, plus a small weight on the total:
//! unlike the makespan itself it gives every route above the target a gradient, which is what
//! gets the search off the plateau where only the longest route counts. The incumbent is still
//! judged by the true lexicographic (max, total). Beyond `FAR_SCAN_TASKS` the score also has a
//! load term with a slope below the target (`LOAD_WEIGHT`).

mod recreate;
mod ruin;

use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::construct::giant;
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::plan::objective::{Objective, RouteCosts};
use crate::plan::Plan;
use crate::progress::control::{RunControl, SharedBound};
use crate::progress::{Phase, StopReason, StopSignal};
use crate::search::fast::{keeps_floor, route_floor, FAR_SCAN_TASKS};
use crate::tour::all::{optimize_routes, Depth};
use crate::tour::local::{Seeds, TourOpt};
use crate::tour::memo::ExactMemo;

/// Iterations each worker runs between two looks at the others.
const EPOCH: u64 = 256;

/// Every this many epochs, every worker restarts from the best solution found.
const SYNC_EVERY: u32 = 8;

/// The same beyond `FAR_SCAN_TASKS`. With 1000 routes, 2048 iterations touch each route a
/// few times, and a restart from the best throws away the balancing the walk did since that
/// has not yet lowered the makespan (hundreds of routes sit near it, and all of them must
/// shrink first). On the clustered 1000 × 100,000 problem with 400,000 iterations on one
/// thread: 26.056 syncing every 8 epochs, 25.913 every 16, 25.863 every 64, 25.928 every 256
/// (BENCHMARKS.md, "Fewer syncs at scale").
const SYNC_EVERY_AT_SCALE: u32 = 64;

/// The target sits this fraction below the worker's best makespan.
const TARGET_GAP: f64 = 0.01;

/// The weight of the total length in the score, against the excess over the target.
const TOTAL_WEIGHT: f64 = 0.01;

/// Beyond `FAR_SCAN_TASKS` every route also scores `LOAD_WEIGHT · target · (c / target)^p / p`
/// (p = `LOAD_POWER`), whose slope is `LOAD_WEIGHT` at the target and falls to two fifths of it at
/// 0.9 of the target and to nothing at half. The excess alone is flat below the target, so with
/// 1000 routes a route at 0.95 of the makespan has no reason to hand work to a neighbour at 0.6:
/// work leaves the routes at the makespan only into the routes just below it, and the agents
/// far from the tasks stay short (on the clustered 1000 × 100,000 problem a tenth of the routes
/// end below 0.65 of the makespan). With the term, any step from a heavier route to a lighter
/// one lowers the score, so work drifts down the slope towards them. With 400,000 iterations
/// on one thread, on nine problems and seeds of 50,000 and 100,000 tasks (clustered and
/// uniform), the makespan ends 0.3% to 1.1% lower and the total 0.6% to 1.8% lower
/// (BENCHMARKS.md, "A load term at scale"); weights 0.1 and 0.5 and powers 5, 14 and 20 ended
/// higher.
const LOAD_WEIGHT: f64 = 0.2;
const LOAD_POWER: i32 = 10;

/// Start and end temperatures, as fractions of the starting makespan.
const TEMPERATURE_START: f64 = 0.1;
const TEMPERATURE_END: f64 = 0.0001;

/// With no new best in this many epochs (and half of those run so far), the phase ends.
const STALL_EPOCHS: u32 = 2000;

/// A budget with room for more than this many iterations per task and worker is run as
/// several anneals (legs), each from the phase's start with the whole temperature schedule, and
/// the best plan of any leg kept. On the He & Hao Set I rows the anneal settles into its basin
/// early: lin318 with 5 routes ends no lower after 400,000 iterations than after 100,000 (medians
/// of three and twelve seeds, one thread), while the best of four runs of 100,000 ends 1.5%
/// lower than one of 400,000 (BENCHMARKS.md, "Restarts").
const LEG_ITERATIONS_PER_TASK: u64 = 300;

/// At most this many legs: each must stay long enough to cool.
const MAX_LEGS: u64 = 4;

/// Once the makespan equals the lower bound (it is optimal), only the total can still fall:
/// the phase ends after this many epochs without a new best.
const STALL_EPOCHS_AT_BOUND: u32 = 64;

/// What bounds the phase.
pub struct Budget<'a> {
    pub stop: &'a StopSignal,
    pub deadline: Option<Instant>,
    pub iterations: Option<u64>,
    pub threads: usize,
    pub seed: u64,
    /// A proved bound on the makespan, if the metric gives one (it may rise during the phase).
    pub lower_bound: SharedBound,
    /// Whether every agent is at one depot (`giant::shared_depot`), so re-cutting the chained
    /// routes is a move.
    pub shared_depot: bool,
}

/// One search thread's state: its current plan, its best, and scratch space.
pub(super) struct Worker<'a, M: Metric> {
    m: &'a M,
    cands: &'a Candidates,
    agents: usize,
    plan: Plan,
    opt: TourOpt,
    /// The touched routes short enough to solve exactly are solved through this memo: the same
    /// tours recur (`tour::memo`).
    exact: ExactMemo<'a, M>,
    /// Routes changed in this iteration, with their tours and costs before it.
    saved: Vec<(usize, Vec<u32>, f64)>,
    removed: Vec<u32>,
    /// Nodes next to which tours changed, where re-optimisation starts looking.
    dirty: Vec<u32>,
    targets: Vec<u32>,
    /// Positions recreate prices in one route (`Worker::cheapest`).
    beside: Vec<usize>,
    /// Routes with no task, which candidate lists alone might never offer a task again.
    empty: std::collections::BTreeSet<u32>,
    rng: ChaCha8Rng,
    /// Whether the problem is small enough (`FAR_SCAN_TASKS`) for recreate to scan long
    /// routes with no task near the inserted one in full, and for ruins to start in the
    /// longest route only; at scale, many routes sit near the makespan and ruins start in any
    /// of those near the target (`ruin::SEED_SHARE_AT_SCALE`), most of them walking downhill
    /// from there (`ruin::CHAIN_SHARE`).
    far_scan: bool,
    /// Whether agents sit at separate depots, so that a ruin seeded in a long route may also
    /// free room in the routes of the seed's candidate depots (`ruin::DEPOT_RUIN`); at one
    /// shared depot every agent is a candidate and the lists name arbitrary routes.
    depot_ruin: bool,
    target: f64,
    /// `LOAD_WEIGHT` at scale, else 0 (no load term).
    load_weight: f64,
    score: f64,
    best: (Vec<Vec<u32>>, Vec<f64>),
    best_objective: Objective,
    /// Routes that may differ between `plan` and `best`: a new best copies only these, so
    /// keeping the best costs what the iterations since the last one touched, not O(n).
    stale: Vec<u32>,
    is_stale: Vec<bool>,
    iterations: u64,
    /// Iterations since the last reset that gave this worker a new best: the steps in the line
    /// of descent of its best.
    gains: u64,
}

impl<'a, M: Metric> Worker<'a, M> {
    fn new(
        m: &'a M,
        cands: &'a Candidates,
        agents: usize,
        plan: &Plan,
        seed: u64,
        depot_ruin: bool,
    ) -> Worker<'a, M> {
        let nodes = plan.route_of.len();
        let far_scan = nodes - agents <= FAR_SCAN_TASKS;
        let mut w = Worker {
            m,
            cands,
            agents,
            plan: Plan::new(plan.tours.clone(), plan.loads.costs().to_vec(), nodes),
            opt: TourOpt::new(nodes),
            exact: ExactMemo::new(m),
            saved: Vec::new(),
            removed: Vec::new(),
            dirty: Vec::new(),
            targets: Vec::new(),
            beside: Vec::new(),
            empty: Default::default(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            far_scan,
            depot_ruin,
            target: 0.0,
            load_weight: if far_scan { 0.0 } else { LOAD_WEIGHT },
            score: 0.0,
            best: (plan.tours.clone(), plan.loads.costs().to_vec()),
            best_objective: plan.loads.objective(),
            stale: Vec::new(),
            is_stale: vec![false; agents],
            iterations: 0,
            gains: 0,
        };
        w.empty = empty_routes(&w.plan);
        w.retarget();
        w
    }

    /// Starts again from `tours` (the shared best).
    fn reset(&mut self, tours: &[Vec<u32>], costs: &[f64]) {
        let nodes = self.plan.route_of.len();
        self.plan = Plan::new(tours.to_vec(), costs.to_vec(), nodes);
        self.empty = empty_routes(&self.plan);
        let objective = self.plan.loads.objective();
        if objective.better_than(&self.best_objective) {
            self.best = (tours.to_vec(), costs.to_vec());
            self.best_objective = objective;
            self.stale.clear();
            self.is_stale.fill(false);
        } else {
            // The plan is another worker's now: any route may differ from this worker's best.
            self.stale = (0..self.agents as u32).collect();
            self.is_stale.fill(true);
        }
        self.gains = 0;
        self.retarget();
    }

    /// Records whether route `r` is empty after a change.
    pub(super) fn note_emptiness(&mut self, r: usize) {
        if self.plan.tours[r].is_empty() {
            self.empty.insert(r as u32);
        } else {
            self.empty.remove(&(r as u32));
        }
    }

    /// Starts a new leg from `tours` (the phase's start): the plan and this worker's best both.
    fn restart(&mut self, tours: &[Vec<u32>], costs: &[f64]) {
        self.best = (tours.to_vec(), costs.to_vec());
        self.best_objective = RouteCosts::new(costs.to_vec()).objective();
        self.reset(tours, costs);
    }

    fn retarget(&mut self) {
        self.target = self.best_objective.max * (1.0 - TARGET_GAP);
        self.score = self
            .plan
            .loads
            .costs()
            .iter()
            .map(|&c| self.route_score(c))
            .sum();
    }

    #[inline]
    fn route_score(&self, cost: f64) -> f64 {
        (cost - self.target).max(0.0) + TOTAL_WEIGHT * cost + self.load(cost)
    }

    /// The load term of a route of length `cost` (`LOAD_WEIGHT`).
    #[inline]
    pub(super) fn load(&self, cost: f64) -> f64 {
        load_price(self.load_weight, self.target, cost)
    }

    pub(super) fn saved_index(&self, r: usize) -> Option<usize> {
        self.saved.iter().position(|s| s.0 == r)
    }

    pub(super) fn save(&mut self, r: usize) {
        if self.saved_index(r).is_none() {
            self.saved
                .push((r, self.plan.tours[r].clone(), self.plan.loads.cost(r)));
        }
    }

    fn undo(&mut self) {
        for (r, tour, cost) in self.saved.drain(..).rev() {
            self.plan.tours[r] = tour;
            self.plan.loads.set(r, cost);
        }
    }

    /// One ruin-and-recreate step, kept or undone by the annealing rule at `temperature`.
    fn iterate(&mut self, temperature: f64) {
        self.saved.clear();
        self.dirty.clear();
        let mut rng = self.rng.clone();
        self.ruin(&mut rng);
        self.recreate(&mut rng, self.target);
        for i in 0..self.saved.len() {
            let r = self.saved[i].0;
            let cost = self.exact.optimize(
                &mut self.opt,
                self.cands,
                r,
                &mut self.plan.tours[r],
                Seeds::Only(&self.dirty),
                Some(self.plan.loads.cost(r)),
            );
            self.plan.loads.set(r, cost);
        }
        let delta: f64 = self
            .saved
            .iter()
            .map(|(r, _, old)| self.route_score(self.plan.loads.cost(*r)) - self.route_score(*old))
            .sum();
        let threshold = -temperature * rng.random::<f64>().max(f64::MIN_POSITIVE).ln();
        self.rng = rng;
        self.iterations += 1;
        // At scale a step may not shrink a route below the floor (`route_floor`), as in the
        // passes: emptying a short route costs the score almost nothing, and the agent is then
        // lost to the balance.
        let floor = route_floor(self.far_scan, &self.plan.loads, self.agents);
        let floored = self
            .saved
            .iter()
            .all(|&(r, _, old)| keeps_floor(floor, old, self.plan.loads.cost(r)));
        if delta < threshold && floored {
            for i in 0..self.saved.len() {
                let r = self.saved[i].0;
                self.plan.reindex(r);
                if !self.is_stale[r] {
                    self.is_stale[r] = true;
                    self.stale.push(r as u32);
                }
            }
            self.score += delta;
            let objective = self.plan.loads.objective();
            if objective.better_than(&self.best_objective) {
                for r in self.stale.drain(..) {
                    let r = r as usize;
                    self.is_stale[r] = false;
                    self.best.0[r].clone_from(&self.plan.tours[r]);
                    self.best.1[r] = self.plan.loads.cost(r);
                }
                self.best_objective = objective;
                self.gains += 1;
                self.plan.loads.resum();
                self.retarget();
            }
        } else {
            let routes: Vec<usize> = self.saved.iter().map(|s| s.0).collect();
            self.undo();
            for r in routes {
                self.plan.reindex(r);
                self.note_emptiness(r);
            }
        }
    }
}

/// `weight · target · (cost / target)^LOAD_POWER / LOAD_POWER`: convex and rising, with slope
/// `weight` at the target; 0 when `weight` is.
fn load_price(weight: f64, target: f64, cost: f64) -> f64 {
    if weight == 0.0 || target <= 0.0 {
        return 0.0;
    }
    weight * target * (cost / target).powi(LOAD_POWER) / LOAD_POWER as f64
}

fn empty_routes(plan: &Plan) -> std::collections::BTreeSet<u32> {
    (0..plan.tours.len() as u32)
        .filter(|&r| plan.tours[r as usize].is_empty())
        .collect()
}

/// Runs the improvement phase on `plan`, after `passes` migration passes, and returns the best
/// plan found, why the phase stopped (`None` when it could not run: fewer than two tasks) and
/// the passes so far, the phase's epochs added to `passes`.
pub fn improve<M: Metric>(
    m: &M,
    cands: &Candidates,
    agents: usize,
    plan: Plan,
    passes: u32,
    budget: &Budget,
    watch: &mut RunControl,
) -> (Plan, Option<StopReason>, u32) {
    if plan.route_of.len() - agents < 2 {
        return (plan, None, passes);
    }
    let mut phase = Anneal::new(m, cands, agents, plan, passes, budget, watch.moves);
    let reason = phase.run(watch, None);
    let (plan, passes) = phase.finish();
    (plan, reason, passes)
}

/// Where a run of the phase stands in its temperature schedule: from `from` (the fraction
/// reached before this stretch) to 1, by the time since `start` over `span` or by the
/// iterations since `base` over `cap`, whichever is further.
struct Clock {
    start: Instant,
    span: Option<Duration>,
    from: f64,
    base: u64,
    cap: Option<u64>,
}

impl Clock {
    fn fraction(&self, iterations: u64) -> f64 {
        let done = schedule(self.start, self.span, iterations - self.base, self.cap);
        self.from + (1.0 - self.from) * done
    }
}

/// The improvement phase as state that can stop part of the way through its schedule and go
/// on later (`run` with a pause, then `resume`): two starts can each run the first stretch of
/// one anneal, and the better one continue its own, at the temperature it reached, rather than
/// start a new anneal from `TEMPERATURE_START`.
///
/// Progress counts passes on from `passes`, one per epoch. Moves are counted along the best
/// plan's line of descent: between two syncs the best comes from one worker's chain of new
/// bests (`gains`), which is committed to the count at each sync; the rest of the annealing
/// walk never reaches the returned plan.
pub struct Anneal<'a, M: Metric> {
    m: &'a M,
    cands: &'a Candidates,
    agents: usize,
    nodes: usize,
    stop: &'a StopSignal,
    deadline: Option<Instant>,
    lower_bound: SharedBound,
    shared: bool,
    opt: TourOpt,
    /// The polish's exact solves of short routes (`tour::memo`).
    exact: ExactMemo<'a, M>,
    t0: f64,
    t1: f64,
    clock: Clock,
    workers: Vec<Worker<'a, M>>,
    best: (Vec<Vec<u32>>, Vec<f64>),
    best_objective: Objective,
    /// Each route as the last polish left it (the pipeline polishes the plan it hands over):
    /// at scale a sync polishes only the routes of the best that differ, so its cost follows
    /// the routes the search changed rather than n.
    polished: Vec<Vec<u32>>,
    committed: u64,
    /// The worker whose chain of new bests leads to `best` since the last sync, if any.
    best_from: Option<usize>,
    passes: u32,
    epoch: u32,
    last_better: u32,
    /// The last epoch with a new best of every leg: the phase ends when that stalls, not when
    /// one leg does (a small problem's legs each find the same plan, and should not each
    /// restart the count).
    last_gain: u32,
    last_polished: u32,
    /// The epoch at which re-cutting the best found nothing, while no better plan has come
    /// since: the cut is a function of the best alone, so it is not tried again until one
    /// does (it took a fifth of a 6 s run on rl5915 with 3 routes).
    uncut_since: Option<u32>,
    /// The fraction of the schedule reached when `run` last paused.
    reached: f64,
    /// The plan the phase started from, where every leg starts, and the moves before it.
    start: (Vec<Vec<u32>>, Vec<f64>),
    start_moves: u64,
    /// How many legs the schedule is cut into (`LEG_ITERATIONS_PER_TASK`): known at once for
    /// an iteration budget, measured from the first epochs' pace for a time limit.
    legs: Option<u64>,
    /// The leg running: `best` and the stall count are this leg's.
    leg: u64,
    /// The best plan of the earlier legs.
    kept: Option<Kept>,
    /// `SYNC_EVERY`, or `SYNC_EVERY_AT_SCALE` beyond `FAR_SCAN_TASKS`.
    sync_every: u32,
}

/// The best plan of a finished leg: its tours, their costs, its objective, and the moves along
/// its line of descent.
#[derive(Clone)]
struct Kept {
    tours: Vec<Vec<u32>>,
    costs: Vec<f64>,
    objective: Objective,
    moves: u64,
}

impl<'a, M: Metric> Anneal<'a, M> {
    /// The phase on `plan` (at least two tasks), after `passes` passes and `moves` accepted
    /// moves, its schedule spanning `budget`.
    pub fn new(
        m: &'a M,
        cands: &'a Candidates,
        agents: usize,
        plan: Plan,
        passes: u32,
        budget: &Budget<'a>,
        moves: u64,
    ) -> Anneal<'a, M> {
        let nodes = plan.route_of.len();
        debug_assert!(nodes - agents >= 2);
        let start = Instant::now();
        let threads = budget.threads.max(1);
        let cap = budget.iterations.map(|i| i.div_ceil(threads as u64));
        let legs = match (budget.deadline, cap) {
            (None, Some(cap)) => Some(legs_for(cap, nodes - agents)),
            (None, None) => Some(1),
            (Some(_), _) => None,
        };
        let workers = (0..threads)
            .map(|i| {
                let seed = budget.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i as u64 + 1));
                Worker::new(m, cands, agents, &plan, seed, !budget.shared_depot)
            })
            .collect();
        Anneal {
            m,
            cands,
            agents,
            nodes,
            stop: budget.stop,
            deadline: budget.deadline,
            lower_bound: budget.lower_bound.clone(),
            shared: budget.shared_depot,
            opt: TourOpt::new(nodes),
            exact: ExactMemo::new(m),
            t0: TEMPERATURE_START * plan.loads.max(),
            t1: TEMPERATURE_END * plan.loads.max(),
            clock: Clock {
                start,
                span: budget.deadline.map(|d| d.saturating_duration_since(start)),
                from: 0.0,
                base: 0,
                cap,
            },
            workers,
            best: (plan.tours.clone(), plan.loads.costs().to_vec()),
            best_objective: plan.loads.objective(),
            polished: plan.tours.clone(),
            committed: moves,
            best_from: None,
            passes,
            epoch: 0,
            last_better: 0,
            last_gain: 0,
            last_polished: 0,
            uncut_since: None,
            reached: 0.0,
            start: (plan.tours.clone(), plan.loads.costs().to_vec()),
            start_moves: moves,
            legs,
            leg: 0,
            kept: None,
            sync_every: if nodes - agents <= FAR_SCAN_TASKS {
                SYNC_EVERY
            } else {
                SYNC_EVERY_AT_SCALE
            },
        }
    }

    /// The time the schedule spans, with a deadline.
    pub fn span(&self) -> Option<Duration> {
        self.clock.span
    }

    /// The best plan so far, of every leg: its tours and their costs.
    pub fn best(&self) -> (&[Vec<u32>], &[f64]) {
        match self.earlier() {
            Some(k) => (&k.tours, &k.costs),
            None => (&self.best.0, &self.best.1),
        }
    }

    /// The best plan of the earlier legs, if it beats this leg's.
    fn earlier(&self) -> Option<&Kept> {
        self.kept
            .as_ref()
            .filter(|k| !self.best_objective.better_than(&k.objective))
    }

    /// The iterations each worker has run (the first worker's; they run the same count).
    pub fn iterations(&self) -> u64 {
        self.workers[0].iterations
    }

    /// Progress reported so far: the passes before the phase and its epochs.
    pub fn pass(&self) -> u32 {
        self.passes.saturating_add(self.epoch)
    }

    /// Runs epochs until the phase ends, and returns why; with `pause`, returns `None` instead
    /// once the schedule reaches that fraction, by time (the first epoch past it is cut short)
    /// or by iterations (rounded up to whole epochs, so the pause falls where a run without
    /// one passes through the same state).
    pub fn run(&mut self, watch: &mut RunControl, pause: Option<f64>) -> Option<StopReason> {
        let clock = &self.clock;
        let pause_at = pause.and_then(|f| {
            clock.cap.map(|c| {
                let at = clock.base + (f * c as f64).ceil() as u64;
                at.div_ceil(EPOCH) * EPOCH
            })
        });
        let pause_by = pause.and_then(|f| clock.span.map(|s| clock.start + s.mul_f64(f)));
        let deadline = match (self.deadline, pause_by) {
            (Some(d), Some(p)) => Some(d.min(p)),
            (d, p) => d.or(p),
        };
        loop {
            let done = self.workers[0].iterations;
            let left = self
                .clock
                .cap
                .map(|c| (self.clock.base + c).saturating_sub(done));
            let mut epoch_len = left.map_or(EPOCH, |l| EPOCH.min(l));
            if epoch_len == 0 {
                return Some(StopReason::Iterations);
            }
            if let Some(at) = pause_at {
                epoch_len = epoch_len.min(at.saturating_sub(done));
            }
            if epoch_len == 0 || pause_by.is_some_and(|p| Instant::now() >= p) {
                self.reached = self.clock.fraction(done);
                return None;
            }
            if let Some(reason) = self.epoch(watch, epoch_len, deadline) {
                return Some(reason);
            }
        }
    }

    /// Continues the schedule, after a pause, from the fraction it reached to its end at
    /// `deadline` or after `iterations` more per worker; `elsewhere` counts the passes run
    /// meanwhile, so that progress keeps counting on.
    pub fn resume(&mut self, deadline: Option<Instant>, iterations: Option<u64>, elsewhere: u32) {
        let start = Instant::now();
        self.deadline = deadline;
        self.clock = Clock {
            start,
            span: deadline.map(|d| d.saturating_duration_since(start)),
            from: self.reached,
            base: self.workers[0].iterations,
            cap: iterations,
        };
        self.passes = self.passes.saturating_add(elsewhere);
    }

    /// The best plan and the passes so far.
    pub fn finish(self) -> (Plan, u32) {
        let pass = self.pass();
        let (tours, costs) = self.best();
        (Plan::new(tours.to_vec(), costs.to_vec(), self.nodes), pass)
    }

    /// One epoch of `epoch_len` iterations per worker (fewer if `deadline` comes first), then
    /// the best gathered, reported, and at the sync epochs polished, re-cut and handed to every
    /// worker; returns why the phase ends, if it does.
    fn epoch(
        &mut self,
        watch: &mut RunControl,
        epoch_len: u64,
        deadline: Option<Instant>,
    ) -> Option<StopReason> {
        if let Some(legs) = self.legs {
            let reached = self.clock.fraction(self.workers[0].iterations);
            let leg = ((reached * legs as f64) as u64).min(legs - 1);
            if leg > self.leg {
                self.next_leg(leg);
            }
        }
        let (stop, clock, t0, t1) = (self.stop, &self.clock, self.t0, self.t1);
        let (legs, leg) = (self.legs.unwrap_or(1) as f64, self.leg as f64);
        self.workers.par_iter_mut().for_each(|w| {
            for _ in 0..epoch_len {
                if stop.is_stopped() || deadline.is_some_and(|d| Instant::now() >= d) {
                    break;
                }
                // How far through its leg's schedule: a leg's end holds cold until the next
                // epoch starts the next one.
                let fraction = (clock.fraction(w.iterations) * legs - leg).clamp(0.0, 1.0);
                let temperature = t0 * (t1 / t0).powf(fraction);
                w.iterate(temperature);
            }
        });
        self.epoch += 1;
        let epoch = self.epoch;
        let mut better = false;
        for (i, w) in self.workers.iter().enumerate() {
            if w.best_objective.better_than(&self.best_objective) {
                self.best = w.best.clone();
                self.best_objective = w.best_objective;
                self.best_from = Some(i);
                better = true;
            }
        }
        if better {
            self.improved();
        }
        let leg_moves = self.leg_moves();
        // Reports follow the best of every leg: a later leg's new best that does not beat an
        // earlier leg's is no point of the curve.
        let (tours, costs, objective, moves, new) = match self.earlier() {
            Some(k) => (&k.tours, &k.costs, k.objective, k.moves, false),
            None => (
                &self.best.0,
                &self.best.1,
                self.best_objective,
                leg_moves,
                self.last_better == epoch,
            ),
        };
        watch.moves = moves;
        let best_loads = RouteCosts::new(costs.clone());
        let pass = self.pass();
        // A new best is a point of the curve; otherwise report at the usual pace only, since
        // epochs of a small problem take microseconds.
        let stop = if new {
            watch.milestone_plan(Phase::Improve, pass, &best_loads, tours)
        } else {
            watch.tick(Phase::Improve, pass, &best_loads)
        };
        if let Some(reason) = stop {
            return Some(reason);
        }
        let at_bound = self
            .lower_bound
            .get()
            .is_some_and(|lb| objective.max <= lb * (1.0 + 1e-9));
        if at_bound && epoch - self.last_gain >= STALL_EPOCHS_AT_BOUND {
            return Some(StopReason::LowerBound);
        }
        // A later leg still behind the earlier legs' best has not reached its cold end, where
        // legs find their bests: stalling there would cut off the leg that might win. A leg
        // that has caught up (found the same plan again, as every leg of a small problem
        // does) stalls the phase as one anneal would, and so does any leg once its deadline
        // has passed (the first of two starts relies on that to end halfway; an iteration
        // budget ends the phase by itself).
        let behind = self
            .earlier()
            .is_some_and(|k| k.objective.better_than(&self.best_objective))
            && deadline.is_none_or(|d| Instant::now() < d);
        if !behind && epoch - self.last_gain >= STALL_EPOCHS.max(epoch / 2) {
            return Some(StopReason::Stalled);
        }
        if self.legs.is_none() && epoch == SYNC_EVERY {
            self.legs = Some(self.measured_legs());
        }
        if epoch % self.sync_every == 0 {
            self.committed = leg_moves;
            self.best_from = None;
            self.sync();
        }
        None
    }

    /// Notes a new best of this leg, which is a new best of the phase unless an earlier leg's
    /// is at least as good.
    fn improved(&mut self) {
        self.last_better = self.epoch;
        if self.earlier().is_none() {
            self.last_gain = self.epoch;
        }
    }

    /// The moves along this leg's best's line of descent.
    fn leg_moves(&self) -> u64 {
        self.committed + self.best_from.map_or(0, |i| self.workers[i].gains)
    }

    /// The legs for a time limit, from the pace of the epochs so far: the iterations each
    /// worker is on course to run by the deadline (or its iteration cap, if sooner).
    fn measured_legs(&self) -> u64 {
        let done = self.workers[0].iterations - self.clock.base;
        let elapsed = self.clock.start.elapsed().as_secs_f64().max(1e-9);
        let by_time = self.clock.span.map_or(u64::MAX, |s| {
            (done as f64 / elapsed * s.as_secs_f64()) as u64
        });
        let total = self.clock.cap.map_or(by_time, |c| c.min(by_time));
        legs_for(total, self.nodes - self.agents)
    }

    /// Keeps this leg's best if it beats the earlier legs', and starts leg `leg` from the
    /// phase's start in every worker.
    fn next_leg(&mut self, leg: u64) {
        if self.earlier().is_none() {
            let moves = self.leg_moves();
            let (tours, costs) = std::mem::replace(&mut self.best, self.start.clone());
            self.kept = Some(Kept {
                tours,
                costs,
                objective: self.best_objective,
                moves,
            });
        } else {
            self.best = self.start.clone();
        }
        self.best_objective = RouteCosts::new(self.start.1.clone()).objective();
        self.polished.clone_from(&self.start.0);
        self.committed = self.start_moves;
        self.best_from = None;
        self.leg = leg;
        self.last_better = self.epoch;
        self.last_polished = self.epoch;
        self.uncut_since = None;
        for w in self.workers.iter_mut() {
            w.restart(&self.start.0, &self.start.1);
        }
    }

    /// Polishes the best's changed routes (every route on small problems), re-cuts its chained
    /// routes with one shared depot, and restarts every worker from it.
    fn sync(&mut self) {
        let (m, cands, agents, nodes) = (self.m, self.cands, self.agents, self.nodes);
        let epoch = self.epoch;
        if self.last_better > self.last_polished {
            self.last_polished = epoch;
            // Small problems re-polish every route: cheap there, and a route polished again
            // can still shorten (lin318 with 5 agents lost 0.9% without it).
            let small = nodes - agents <= FAR_SCAN_TASKS;
            let changed: Vec<usize> = (0..agents)
                .filter(|&r| small || self.best.0[r] != self.polished[r])
                .collect();
            let mut tours: Vec<Vec<u32>> =
                changed.iter().map(|&r| self.best.0[r].clone()).collect();
            let mut all = self.best.1.clone();
            // Short routes are solved exactly (what the polish would do to them), through the
            // memo: a sync meets mostly the routes the last one left. The rest in parallel.
            let mut long = Vec::new();
            for (i, &r) in changed.iter().enumerate() {
                match self.exact.solve(r, &mut tours[i]) {
                    Some(cost) => all[r] = cost,
                    None => long.push(i),
                }
            }
            let long_agents: Vec<usize> = long.iter().map(|&i| changed[i]).collect();
            let mut long_tours: Vec<Vec<u32>> = long
                .iter()
                .map(|&i| std::mem::take(&mut tours[i]))
                .collect();
            let costs =
                optimize_routes(m, cands, &mut long_tours, &long_agents, nodes, Depth::Deep);
            for ((&i, tour), c) in long.iter().zip(long_tours).zip(costs) {
                tours[i] = tour;
                all[changed[i]] = c;
            }
            let objective = RouteCosts::new(all.clone()).objective();
            if objective.better_than(&self.best_objective) {
                for (&r, tour) in changed.iter().zip(tours) {
                    self.best.0[r] = tour;
                }
                self.best.1 = all;
                self.best_objective = objective;
                self.improved();
            }
            for &r in &changed {
                self.polished[r].clone_from(&self.best.0[r]);
            }
        }
        let stale = self.uncut_since.is_some_and(|e| self.last_better <= e);
        if self.shared && !stale {
            let better = giant::resplit(m, cands, &mut self.opt, &self.best.0, self.best_objective);
            if let Some(better) = better {
                self.best_objective = RouteCosts::new(better.1.clone()).objective();
                self.best = better;
                self.improved();
                self.uncut_since = None;
            } else {
                self.uncut_since = Some(epoch);
            }
        }
        for w in self.workers.iter_mut() {
            w.reset(&self.best.0, &self.best.1);
        }
    }
}

/// Legs for `iterations` per worker on `tasks` tasks (`LEG_ITERATIONS_PER_TASK`).
fn legs_for(iterations: u64, tasks: usize) -> u64 {
    let per_leg = LEG_ITERATIONS_PER_TASK.saturating_mul(tasks.max(1) as u64);
    (iterations / per_leg).clamp(1, MAX_LEGS)
}

/// How far through the phase a worker is, from 0 to 1, by time or by iterations.
pub(crate) fn schedule(
    start: Instant,
    span: Option<Duration>,
    iterations: u64,
    cap: Option<u64>,
) -> f64 {
    let by_time = span.map_or(0.0, |s| {
        start.elapsed().as_secs_f64() / s.as_secs_f64().max(1e-9)
    });
    let by_count = cap.map_or(0.0, |c| iterations as f64 / c.max(1) as f64);
    by_time.max(by_count).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::construct::partition::nearest_depot_partition;
    use crate::metric::Euclid;
    use crate::progress::Silent;
    use crate::tour::all::optimize_all;
    use crate::tour::tour_cost;

    /// `k` depots and `n` tasks at seeded points on [0, 100]², and the nearest-depot
    /// partition of them polished: the plan the phase starts from.
    fn partitioned(k: usize, n: usize, seed: u64) -> (Euclid, Candidates, Plan) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pts: Vec<[f64; 2]> = (0..k + n)
            .map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)])
            .collect();
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 3, 10);
        let mut tours = nearest_depot_partition(&m, Some(&pts), k, n, &cands);
        let costs = optimize_all(&m, &cands, &mut tours, k + n, Depth::Deep);
        (m, cands, Plan::new(tours, costs, k + n))
    }

    #[test]
    fn the_load_term_prices_a_step_from_a_heavy_route_to_a_light_one_as_a_gain() {
        let (w, t) = (LOAD_WEIGHT, 20.0);
        assert_eq!(load_price(0.0, t, 19.0), 0.0);
        // Its slope at the target is the weight, and much smaller well below it.
        let slope = |c: f64| (load_price(w, t, c + 1e-6) - load_price(w, t, c - 1e-6)) / 2e-6;
        assert!((slope(t) - w).abs() < 1e-6, "{}", slope(t));
        assert!(slope(0.9 * t) < 0.5 * w && slope(0.5 * t) < 0.01 * w);
        // A unit of work from a route at 0.95 of the target to one at 0.6 lowers the sum, even
        // if the light route pays half as much again for it; the excess alone is flat there.
        let sum = |a: f64, b: f64| load_price(w, t, a) + load_price(w, t, b);
        assert!(sum(0.95 * t - 1.0, 0.6 * t + 1.5) < sum(0.95 * t, 0.6 * t));
        // Convex: levelling two routes of one total lowers it.
        assert!(sum(16.0, 16.0) < sum(18.0, 14.0));
    }

    #[test]
    fn only_problems_beyond_the_far_scan_size_have_a_load_term() {
        for (k, n, weight) in [(20, 400, 0.0), (50, FAR_SCAN_TASKS + 1, LOAD_WEIGHT)] {
            let (m, cands, plan) = partitioned(k, n, 3);
            let w = Worker::new(&m, &cands, k, &plan, 1, true);
            assert_eq!(w.load_weight, weight);
            let expected: f64 = plan
                .loads
                .costs()
                .iter()
                .map(|&c| (c - w.target).max(0.0) + TOTAL_WEIGHT * c)
                .sum::<f64>()
                + plan
                    .loads
                    .costs()
                    .iter()
                    .map(|&c| load_price(weight, w.target, c))
                    .sum::<f64>();
            assert!(
                (w.score - expected).abs() < 1e-9 * expected,
                "{} {expected}",
                w.score
            );
        }
    }

    /// A budget of `iterations` on two threads, separate depots, no bound.
    fn iterations(stop: &StopSignal, iterations: u64, seed: u64) -> Budget<'_> {
        Budget {
            stop,
            deadline: None,
            iterations: Some(iterations),
            threads: 2,
            seed,
            lower_bound: SharedBound::new(None),
            shared_depot: false,
        }
    }

    #[test]
    fn a_resumed_schedule_goes_on_from_the_fraction_it_reached() {
        // Paused halfway, then 100 more iterations per worker: no reheating (the fraction
        // starts at one half, not 0) and it still ends at 1.
        let clock = Clock {
            start: Instant::now(),
            span: None,
            from: 0.5,
            base: 300,
            cap: Some(100),
        };
        assert_eq!(clock.fraction(300), 0.5);
        assert_eq!(clock.fraction(350), 0.75);
        assert_eq!(clock.fraction(400), 1.0);
    }

    #[test]
    fn a_phase_paused_by_iterations_stops_at_a_whole_epoch_and_resumes_to_its_budget() {
        let k = 4;
        let (m, cands, plan) = partitioned(k, 120, 5);
        let stop = StopSignal::new();
        let mut silent = Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let budget = iterations(&stop, 10_000, 1);
        let mut phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
        assert_eq!(phase.run(&mut watch, Some(0.1)), None);
        // A tenth of 5,000 per worker, rounded up to whole epochs.
        assert_eq!(phase.iterations(), 512);
        assert!((phase.reached - 0.1024).abs() < 1e-12);
        phase.resume(None, Some(1000), 0);
        assert_eq!(phase.run(&mut watch, None), Some(StopReason::Iterations));
        assert_eq!(phase.iterations(), 1512);
    }

    #[test]
    fn a_budget_with_room_for_several_anneals_is_cut_into_legs() {
        assert_eq!(legs_for(0, 100), 1);
        assert_eq!(legs_for(2 * LEG_ITERATIONS_PER_TASK * 100 - 1, 100), 1);
        assert_eq!(legs_for(2 * LEG_ITERATIONS_PER_TASK * 100, 100), 2);
        assert_eq!(legs_for(u64::MAX, 100), MAX_LEGS);
        assert_eq!(legs_for(u64::MAX, 0), MAX_LEGS);
    }

    /// A whole plan of `tasks` tasks after `agents` depots, with every cost exact.
    fn assert_whole(m: &Euclid, tours: &[Vec<u32>], costs: &[f64], agents: usize, tasks: usize) {
        let mut seen: Vec<u32> = tours.concat();
        seen.sort_unstable();
        assert_eq!(
            seen,
            (agents as u32..(agents + tasks) as u32).collect::<Vec<_>>()
        );
        for (g, tour) in tours.iter().enumerate() {
            assert!((costs[g] - tour_cost(m, g, tour)).abs() < 1e-9, "route {g}");
        }
    }

    #[test]
    fn each_leg_starts_from_the_start_and_the_best_of_every_leg_is_kept() {
        let (k, n) = (3, 40);
        let (m, cands, plan) = partitioned(k, n, 2);
        let start = plan.loads.objective();
        let stop = StopSignal::new();
        let mut silent = Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        // Four legs' worth of iterations per worker, on two workers.
        let per_worker = MAX_LEGS * LEG_ITERATIONS_PER_TASK * n as u64;
        let budget = iterations(&stop, 2 * per_worker, 3);
        let mut phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
        assert_eq!(phase.legs, Some(MAX_LEGS));
        // Just into the second leg: its first epoch restarted every worker from the start.
        assert_eq!(phase.run(&mut watch, Some(0.26)), None);
        assert_eq!(phase.leg, 1);
        let first = phase.kept.clone().expect("leg 0's best");
        let first_objective = first.objective;
        assert_whole(&m, &first.tours, &first.costs, k, n);
        assert!(first_objective.better_than(&start));
        for w in &phase.workers {
            assert!(!w.best_objective.better_than(&phase.best_objective));
        }
        // What the phase reports is the better of the two legs' bests.
        let (tours, costs) = phase.best();
        let reported = RouteCosts::new(costs.to_vec()).objective();
        assert!(!first_objective.better_than(&reported));
        assert!(!phase.best_objective.better_than(&reported));
        assert_whole(&m, tours, costs, k, n);
        // On to the end of the last leg.
        phase.resume(None, Some(per_worker - phase.iterations()), 0);
        assert_eq!(phase.run(&mut watch, None), Some(StopReason::Iterations));
        assert_eq!(phase.leg, MAX_LEGS - 1);
        let (end, _) = phase.finish();
        assert!(!first_objective.better_than(&end.loads.objective()));
        assert_whole(&m, &end.tours, end.loads.costs(), k, n);
    }

    #[test]
    fn legs_that_find_nothing_better_end_stalled_as_one_anneal_would() {
        // Four tasks: the first leg finds the best plan at once, and every later leg finds it
        // again. A stall count restarted with each leg would run the whole budget.
        let (k, n) = (2, 4);
        let (m, cands, plan) = partitioned(k, n, 4);
        let stop = StopSignal::new();
        let mut silent = Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let per_worker = 4 * u64::from(STALL_EPOCHS) * EPOCH;
        let budget = iterations(&stop, 2 * per_worker, 1);
        let mut phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
        assert_eq!(phase.legs, Some(MAX_LEGS));
        assert_eq!(phase.run(&mut watch, None), Some(StopReason::Stalled));
        assert!(phase.leg >= 1, "the stall came before a second leg");
        assert!(phase.iterations() < per_worker);
    }

    /// Gives `phase` an earlier leg's best of objective 0, which no leg can reach: the legs
    /// running are behind it for good.
    fn keep_an_unreachable_best(phase: &mut Anneal<'_, Euclid>) {
        phase.kept = Some(Kept {
            tours: phase.start.0.clone(),
            costs: phase.start.1.clone(),
            objective: Objective {
                max: 0.0,
                total: 0.0,
            },
            moves: 0,
        });
    }

    #[test]
    fn a_leg_behind_an_earlier_legs_best_runs_on_past_the_stall_count() {
        // An earlier leg's best that no leg can reach (objective 0): the legs running are
        // always behind it, so they never stall the phase, which runs its whole budget. Without
        // the rule it stalls after `STALL_EPOCHS`.
        let (k, n) = (2, 4);
        let (m, cands, plan) = partitioned(k, n, 4);
        let stop = StopSignal::new();
        let mut silent = Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let per_worker = (u64::from(STALL_EPOCHS) + 100) * EPOCH;
        let budget = iterations(&stop, 2 * per_worker, 1);
        let mut phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
        keep_an_unreachable_best(&mut phase);
        assert_eq!(phase.run(&mut watch, None), Some(StopReason::Iterations));
        assert_eq!(phase.iterations(), per_worker);
    }

    #[test]
    fn a_leg_behind_still_stalls_once_its_deadline_has_passed() {
        // The first of two starts gets a deadline of its own, halfway, and ends by stalling on
        // the empty epochs after it: a leg behind must not keep it spinning past that. A stop
        // after 20 s turns a spin into a failure rather than a hang.
        let (k, n) = (2, 4);
        let (m, cands, plan) = partitioned(k, n, 4);
        let stop = StopSignal::new();
        let guard = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs(20));
            guard.stop();
        });
        let mut silent = Silent;
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let budget = Budget {
            deadline: Some(Instant::now() + Duration::from_millis(100)),
            iterations: None,
            ..iterations(&stop, 1, 1)
        };
        let mut phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
        keep_an_unreachable_best(&mut phase);
        assert_eq!(phase.run(&mut watch, None), Some(StopReason::Stalled));
    }

    #[test]
    fn workers_restart_from_the_best_less_often_beyond_the_far_scan_size() {
        // Round-robin plans on seeded points: only the size matters here.
        let phase_for = |n: usize| {
            let k = 50;
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)])
                .collect();
            let m = Euclid::new(pts.clone());
            let cands = Candidates::planar(&pts, k, 3, 10);
            let tours: Vec<Vec<u32>> = (0..k)
                .map(|g| (k + g..k + n).step_by(k).map(|t| t as u32).collect())
                .collect();
            let stop = StopSignal::new();
            let budget = iterations(&stop, 1000, 1);
            let plan = Plan::measured(&m, tours, k + n);
            let phase = Anneal::new(&m, &cands, k, plan, 0, &budget, 0);
            phase.sync_every
        };
        assert_eq!(phase_for(FAR_SCAN_TASKS), SYNC_EVERY);
        assert_eq!(phase_for(FAR_SCAN_TASKS + 1), SYNC_EVERY_AT_SCALE);
    }

    #[test]
    fn the_best_plan_kept_route_by_route_is_a_whole_plan_with_exact_costs() {
        // Two workers and enough iterations for many new bests, syncs and polishes: a route
        // changed but not copied into the best would leave a task twice or a cost stale.
        for seed in 0..3 {
            let (k, n) = (8, 300);
            let (m, cands, plan) = partitioned(k, n, seed);
            let start = plan.loads.objective();
            let stop = StopSignal::new();
            let mut silent = Silent;
            let mut watch = RunControl::new(None, None, &mut silent, &stop);
            let budget = iterations(&stop, 6000, seed);
            let (best, _, _) = improve(&m, &cands, k, plan, 0, &budget, &mut watch);
            assert_whole(&m, &best.tours, best.loads.costs(), k, n);
            // The search finds better plans here; a best whose objective moved on while its
            // tours stayed behind would hand back the start.
            assert!(best.loads.objective().better_than(&start), "seed {seed}");
        }
    }
}
