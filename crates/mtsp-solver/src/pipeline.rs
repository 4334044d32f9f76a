//! The two pipelines after the distances are known: candidate lists, the first plan, the
//! passes, the improvement phase and the polish, then the solution with costs recomputed.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rayon::ThreadPoolBuilder;

use crate::bound;
use crate::construct::balance::{self, Balancer, WIDE_DEPOTS};
use crate::construct::{depots, giant, partition, warm};
use crate::improve;
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::model::problem::Problem;
use crate::model::solution::{Changes, Costs, Route, Solution};
use crate::options::{Algorithm, Options};
use crate::plan::objective::RouteCosts;
use crate::plan::Plan;
use crate::progress::control::{RunControl, SharedBound};
use crate::progress::{Phase, Silent, StopReason};
use crate::search;
use crate::search::fast::{Fast, FAR_SCAN_TASKS};
use crate::tour;
use crate::tour::all::{optimize_all, Depth};
use crate::tour::local::TourOpt;

/// How many nearest tasks each task keeps as move partners in `fast`.
const TASK_NEIGHBOURS: usize = 10;

/// The fewest tasks per agent for which `fast` runs a second start on separate depots. A
/// nearest-depot cell is then large enough for its imbalance to outlast the passes, which is
/// what the giant cut fixes (the multi-depot family of BENCHMARKS.md, 20 to 260 tasks per
/// agent); with routes of 5 tasks (the paper's uniform problems) the partition is already
/// balanced by the passes, and halving the budget cost 1–3% at 100 × 500 and 1000 × 5000.
const TWO_STARTS_MIN_TASKS_PER_AGENT: usize = 20;

/// The most tasks for which `fast` runs a second start (on separate depots, or the petals'
/// race with one shared depot). Beyond it the passes alone take seconds (40 s at 100,000
/// tasks), and a second run would take the time the improvement of the first needs.
const TWO_STARTS_MAX_TASKS: usize = 10_000;

/// The fewest tasks per agent for which the certificate tries the penalties (`penalize`).
const PENALTIES_MIN_TASKS_PER_AGENT: usize = 10;

/// What the penalties cost a task on the one thread they have beside a time-limited search
/// (`beside`), and the share of the limit they may take there: at 100,000 tasks they took 5 s
/// (uniform) to 12 s (clustered, where the regions get penalties too) of a 60 s run's thread, so
/// a limit of 48 s or more gets them. A quarter of the limit on one thread of two is an eighth
/// of the search's processor time, the price of the stronger certificate.
const PENALTIES_SECONDS_PER_TASK: f64 = 120e-6;
const PENALTIES_SHARE: f64 = 0.25;

/// The share of a time limit the `fast` passes may use before the improvement phase takes
/// over (small problems converge long before it).
const PASSES_SHARE: f64 = 0.1;

/// What the nodes' coordinates say about the metric.
pub(crate) enum Space {
    /// The plane: k-d trees on the coordinates, and the round-trip lower bound holds.
    Plane,
    /// The sphere, as unit vectors: k-d trees on those, and the lower bound holds.
    Sphere(Vec<[f64; 3]>),
    /// A table of shortest-path lengths: row scans, and the bound holds.
    Paths,
    /// A caller's matrix (or grid lengths): row scans, and only the spanning-forest bound (the
    /// triangle inequality need not hold).
    Abstract,
}

/// Runs the chosen algorithm on metric `m`, whose properties `space` describes.
pub(crate) fn run(
    m: &impl Metric,
    problem: &Problem,
    options: &Options,
    mut watch: RunControl,
    space: Space,
) -> Solution {
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let points = problem.points();
    let task_neighbours = match options.algorithm {
        Algorithm::Paper => 0,
        Algorithm::Fast => TASK_NEIGHBOURS,
    };
    let cands = match &space {
        Space::Plane => Candidates::planar(&points, k, options.neighbors, task_neighbours),
        Space::Sphere(units) => Candidates::spatial(units, k, options.neighbors, task_neighbours),
        Space::Paths | Space::Abstract => {
            Candidates::scan(m, k, n, options.neighbors, task_neighbours)
        }
    };
    let planar = matches!(space, Space::Plane);
    // Whether the metric is computed from the nodes' coordinates (not a caller's table).
    let coordinates = !matches!(space, Space::Abstract);
    let partition =
        || partition::nearest_depot_partition(m, planar.then_some(&points[..]), k, n, &cands);
    // Before construction, so every progress report can carry the gap.
    let plane: Vec<[f64; 3]>;
    let spatial = match &space {
        Space::Plane => {
            plane = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
            bound::Points::Spatial(&plane)
        }
        Space::Sphere(units) => bound::Points::Spatial(units),
        Space::Paths | Space::Abstract => bound::Points::Table,
    };
    let triangle = !matches!(space, Space::Abstract);
    let certificate = bound::certificate(m, spatial, &cands, k, n, triangle);
    let lower_bound = SharedBound::new(Some(certificate.value));
    watch.share_lower_bound(&lower_bound);
    let per_chord = match &space {
        Space::Plane => Some(1.0),
        // Great-circle length is at least the chord's on the unit sphere, times the radius.
        Space::Sphere(_) => Some(crate::metric::EARTH_RADIUS_M),
        Space::Paths | Space::Abstract => None,
    };
    let (stop, deadline) = (watch.stop_signal(), watch.deadline());
    let halt = move || stop.is_stopped() || deadline.is_some_and(|d| Instant::now() >= d);
    let (regions, rising, halt) = (&certificate.regions, &lower_bound, &halt);
    let prove = match (penalize(options, k, n), per_chord, spatial) {
        (true, Some(per_chord), bound::Points::Spatial(p)) => Some(move || {
            if let Some(v) = bound::penalized(m, p, per_chord, k, n, regions, halt) {
                rising.raise(v);
            }
        }),
        _ => None,
    };
    // The penalties take seconds at 100,000 tasks (clustered 1000 × 100,000: 5 to 8 s on two
    // cores, all before the first plan). A time-limited solve proves them beside the search
    // (`beside`), so that neither the first plan nor the search waits: the reports' gaps fall
    // when the bound comes, and the proof gives up at the deadline (the solution then keeps
    // the certificate's bound). With an iteration budget they come first: the improvement
    // phase stops at the bound, and such a run must repeat.
    let prove = match (prove, options.time_limit) {
        (Some(prove), None) => {
            prove();
            None
        }
        (prove, _) => prove,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    // A warm start replaces the construction: the caller's routes, with the tasks in none of
    // them inserted. Every later step only keeps better plans (and the polish only shortens
    // routes), so the result is never worse than that start.
    let warm_plan = problem
        .fleet()
        .filter(|f| f.is_warm())
        .map(|f| f.warm_routes());
    let warm_start = warm_plan.as_ref().map(|w| warm::build(m, &cands, w, k, n));

    let (plan, passes, stopped) = beside(prove, || match options.algorithm {
        Algorithm::Paper => {
            let mut tours = match &warm_start {
                Some((tours, _)) => tours.clone(),
                None => partition(),
            };
            let halt = watch.halter();
            let costs: Vec<f64> = tours
                .par_iter_mut()
                .enumerate()
                .map(|(g, tour)| tour::two_opt_until(m, g, tour, &halt))
                .collect();
            let mut plan = Plan::new(tours, costs, k + n);
            watch.milestone_plan(Phase::Construct, 0, &plan.loads, &plan.tours);
            let (passes, stopped) =
                search::paper::run(m, &cands, &mut plan, k, &mut rng, &mut watch);
            if stopped.is_none() {
                let halt = watch.halter();
                for g in 0..k {
                    let c = tour::two_opt_until(m, g, &mut plan.tours[g], &halt);
                    plan.loads.set(g, c);
                }
            }
            (plan, passes, stopped)
        }
        Algorithm::Fast => {
            // One shared depot makes the partition useless (every task is nearest to every
            // depot, so the first agent gets them all); a split giant tour is the start then.
            let shared = giant::shared_depot(m, coordinates.then_some(&points[..]), k, k + n);
            // Separate depots give two starts, and which one ends lower is not told by how
            // they begin (on the multi-depot family each wins some rows by 1-5%, and the
            // improvement settles within seconds into whichever basin it starts in), so with a
            // budget both run, each with half of it, and the better plan is kept. Without one
            // the run is the quick answer (1000 × 5000 within a second), which a second
            // descent would double: the partition alone then, as before.
            let budgeted = options.time_limit.is_some() || options.iterations.is_some();
            let two_starts = budgeted
                && warm_start.is_none()
                && !shared
                && (TWO_STARTS_MIN_TASKS_PER_AGENT * k..=TWO_STARTS_MAX_TASKS).contains(&n);
            // With one shared depot in the plane the petals race the plain start (`race`).
            let raced = budgeted
                && warm_start.is_none()
                && shared
                && planar
                && k >= 2
                && (2..=TWO_STARTS_MAX_TASKS).contains(&n);
            let (tours, costs) = if let Some((tours, costs)) = warm_start {
                (tours, costs)
            } else if shared {
                giant::build(
                    m,
                    &cands,
                    &mut TourOpt::new(k + n),
                    planar.then_some(&points[..]),
                    k,
                    k + n,
                )
            } else {
                let mut tours = partition();
                // Large cells of unequal size outlast the passes (`balance`); the wider
                // candidate lists are built for this step only.
                let wide = (n > FAR_SCAN_TASKS)
                    .then(|| match &space {
                        Space::Plane => Some(Candidates::planar(&points, k, WIDE_DEPOTS, 0)),
                        Space::Sphere(units) => Some(Candidates::spatial(units, k, WIDE_DEPOTS, 0)),
                        Space::Paths | Space::Abstract => None,
                    })
                    .flatten();
                if let Some(wide) = wide {
                    let mut balancer = Balancer::new(m, &cands, &wide, k, &tours);
                    // With a budget only: the levelled start ends the passes alone no lower
                    // (clustered 1000 × 100,000: 27.418 against 27.441) in half as long again
                    // (27.6 s against 18.6 s), and pays off in the improvement phase.
                    if planar && budgeted {
                        balancer = balancer.with_grids(&points[..k]).with_trees();
                    }
                    balancer.run(balance::ROUNDS);
                    tours = balancer.cells();
                }
                let costs = optimize_all(m, &cands, &mut tours, k + n, Depth::Quick);
                (tours, costs)
            };
            let plan = Plan::new(tours, costs, k + n);
            watch.milestone_plan(Phase::Construct, 0, &plan.loads, &plan.tours);
            let threads = options.threads.unwrap_or_else(rayon::current_num_threads);
            let stop = watch.stop_signal();
            let budget = |deadline, iterations| {
                budgeted.then_some(improve::Budget {
                    stop,
                    deadline,
                    iterations,
                    threads,
                    seed: options.seed,
                    lower_bound: lower_bound.clone(),
                    shared_depot: shared,
                })
            };
            let deadline = watch.deadline();
            let (first, second) = match (two_starts, options.iterations) {
                (true, Some(i)) => (Some(i.div_ceil(2)), Some(i - i.div_ceil(2))),
                (_, i) => (i, None),
            };
            // The first run ends its improvement halfway to the deadline (its workers stop
            // there, and the phase ends, stalled, a few thousand empty epochs later: a few ms).
            let halfway = deadline.filter(|_| two_starts).map(|d| {
                let now = Instant::now();
                now + d.saturating_duration_since(now) / 2
            });
            let first_budget = budget(halfway.or(deadline), first);
            let (mut plan, mut passes, mut stopped) = match first_budget {
                Some(b) if raced => {
                    let max_passes = options.max_passes;
                    race(
                        m, &cands, &points, k, plan, &mut rng, &mut watch, max_passes, b,
                    )
                }
                b => descend(m, &cands, k, plan, &mut rng, &mut watch, b),
            };
            let at_bound = lower_bound
                .get()
                .is_some_and(|lb| plan.loads.max() <= lb * (1.0 + 1e-9));
            let cut_short = matches!(
                stopped,
                Some(StopReason::Cancelled | StopReason::TimeLimit | StopReason::PassLimit)
            );
            if two_starts && !at_bound && !cut_short {
                // The second start runs unseen (its reports would show the makespan rising
                // again); only its plan, if better, is reported.
                let mut silent = Silent;
                let left = deadline.map(|d| d.saturating_duration_since(Instant::now()));
                let mut quiet = RunControl::new(left, options.max_passes, &mut silent, stop);
                quiet.share_lower_bound(&lower_bound);
                let (tours, costs) = depots::build(m, &cands, &mut TourOpt::new(k + n), k, k + n);
                let start = Plan::new(tours, costs, k + n);
                let second_budget = budget(quiet.deadline(), second);
                let (other, more, reason) =
                    descend(m, &cands, k, start, &mut rng, &mut quiet, second_budget);
                watch.moves += quiet.moves;
                passes = passes.saturating_add(more);
                stopped = reason;
                if other.loads.objective().better_than(&plan.loads.objective()) {
                    plan = other;
                    watch.milestone_plan(Phase::Improve, passes, &plan.loads, &plan.tours);
                }
            }
            if !matches!(stopped, Some(StopReason::Cancelled)) {
                let costs = optimize_all(m, &cands, &mut plan.tours, k + n, Depth::Deep);
                plan = Plan::new(plan.tours, costs, k + n);
            }
            (plan, passes, stopped)
        }
    });
    let mut plan = plan;
    if let (Some(given), false) = (&warm_plan, matches!(stopped, Some(StopReason::Cancelled))) {
        // Keep each task with the agent the operation gave it unless moving it lowered the
        // makespan: the search also moves tasks to shave the total, which a running operation
        // pays for in churn.
        if !matches!(space, Space::Abstract) {
            // Coordinates say which agents are interchangeable (one depot point, one metric).
            warm::relabel(&points[..k], &mut plan.tours, given, n);
        }
        warm::settle(m, &cands, &mut plan.tours, given, k, n);
        // Polishing only shortens routes, so the makespan still does not rise.
        let costs = optimize_all(m, &cands, &mut plan.tours, k + n, Depth::Quick);
        plan = Plan::new(plan.tours, costs, k + n);
    }
    let mut solution = finish(m, plan, passes, stopped, watch, lower_bound.get());
    if let Some(given) = warm_plan {
        let routes: Vec<Route> = given
            .iter()
            .enumerate()
            .map(|(g, r)| {
                let tour: Vec<u32> = r.iter().map(|&t| (k + t) as u32).collect();
                Route {
                    agent: g,
                    tasks: r.clone(),
                    cost: tour::tour_cost(m, g, &tour),
                    path: Vec::new(),
                    detail: None,
                }
            })
            .collect();
        solution.warm_start = Some(Costs::of(&routes, n));

        solution.changes = Some(Changes::between(&given, &solution.routes, n));
    }
    solution
}

/// Runs `search`, with `prove` on a thread of its own beside it if given, and returns once both
/// have ended: `prove` must end by itself by the time the search does (it halts at the
/// deadline). Its own rayon pool of one thread keeps its work out of the global pool's queue,
/// where it would hold up each epoch of the improvement phase's workers.
fn beside<R>(prove: Option<impl FnOnce() + Send>, search: impl FnOnce() -> R) -> R {
    std::thread::scope(|scope| {
        let proof = prove.map(|prove| {
            scope.spawn(
                move || match ThreadPoolBuilder::new().num_threads(1).build() {
                    Ok(pool) => pool.install(prove),
                    Err(_) => prove(),
                },
            )
        });
        let found = search();
        if let Some(proof) = proof {
            // A panic there has already been reported; the bound then stays as it was.
            let _ = proof.join();
        }
        found
    })
}

/// Whether the certificate also tries Held and Karp's penalties (`bound::penalized`): where
/// routes hold `PENALTIES_MIN_TASKS_PER_AGENT` tasks or more (shorter routes are bound by their
/// round trips, which the penalties do not raise), with a budget, and with a time limit only
/// if their cost (`PENALTIES_SECONDS_PER_TASK`) stays within `PENALTIES_SHARE` of it.
fn penalize(options: &Options, k: usize, n: usize) -> bool {
    if n < PENALTIES_MIN_TASKS_PER_AGENT * k {
        return false;
    }
    match (options.time_limit, options.iterations) {
        (Some(limit), _) => {
            n as f64 * PENALTIES_SECONDS_PER_TASK <= PENALTIES_SHARE * limit.as_secs_f64()
        }
        (None, Some(_)) => true,
        (None, None) => false,
    }
}

/// The passes of `fast` from `plan`, then, with a `budget`, the polish and the improvement
/// phase; returns the plan, the passes (epochs included) and why it stopped.
fn descend(
    m: &impl Metric,
    cands: &Candidates,
    k: usize,
    plan: Plan,
    rng: &mut ChaCha8Rng,
    watch: &mut RunControl,
    budget: Option<improve::Budget>,
) -> (Plan, u32, Option<StopReason>) {
    let until = budget
        .as_ref()
        .and_then(|b| b.deadline)
        .map(|d| passes_until(Instant::now(), d));
    let (plan, passes, stopped) = run_passes(m, cands, k, plan, rng, watch, until);
    match (stopped, budget) {
        (None, Some(budget)) => {
            let plan = polished(m, cands, plan);
            let (plan, reason, passes) =
                improve::improve(m, cands, k, plan, passes, &budget, watch);
            (plan, passes, reason)
        }
        _ => (plan, passes, stopped),
    }
}

/// With a time limit the passes get a share of it (from `now` to `deadline`): on large
/// problems they would spend all of it lowering the makespan a route at a time.
fn passes_until(now: Instant, deadline: Instant) -> Instant {
    now + deadline
        .saturating_duration_since(now)
        .mul_f64(PASSES_SHARE)
}

/// The passes of `fast` from `plan`, until `until` if given; at scale, when they converged
/// before `until`, followed by diffusion (`Fast::diffuse`).
fn run_passes(
    m: &impl Metric,
    cands: &Candidates,
    k: usize,
    mut plan: Plan,
    rng: &mut ChaCha8Rng,
    watch: &mut RunControl,
    until: Option<Instant>,
) -> (Plan, u32, Option<StopReason>) {
    let mut fast = Fast::new(m, cands, k, plan.route_of.len());
    let (mut passes, mut stopped) = fast.run(&mut plan, rng, watch, until);
    if stopped.is_none() {
        (passes, stopped) = fast.diffuse(&mut plan, rng, watch, until, passes);
    }
    (plan, passes, stopped)
}

/// `plan` polished for the improvement phase. The improvement starts from the polished plan:
/// the polish only shortens routes and the improvement only keeps better plans, so the result,
/// polished again, is never worse than the plain run's. Polishing only at the end is not
/// monotone: another partition may polish less well than the start would have.
fn polished(m: &impl Metric, cands: &Candidates, mut plan: Plan) -> Plan {
    let nodes = plan.route_of.len();
    let costs = optimize_all(m, cands, &mut plan.tours, nodes, Depth::Deep);
    Plan::new(plan.tours, costs, nodes)
}

/// The share of the improvement phase's schedule each leg of the race runs before the better
/// one goes on (`race`). Small, since the legs' time is taken from the winner's anneal: a
/// quarter each lost more at a time limit than the better basin gained (BENCHMARKS.md, "Set II:
/// the plain start and the petals raced").
const LEG_SHARE: f64 = 0.1;

/// With one shared depot in the plane and a budget: the plain start (`plan`, exactly the run
/// without the race) and the petals with every trip re-toured (`giant::petals`) each descend,
/// through the first `LEG_SHARE` of one anneal, and the better goes on with its own anneal from
/// there, at the temperature it reached, for the rest of the budget. The petals end lower on
/// the rows with many routes (their shape is the one the improvement phase cannot reach from
/// the giant cut), and the plain start on the clustered rows with few routes, where sectors cut
/// clusters apart; which one wins shows early. The plain leg is the plain run's prefix (same
/// passes, rng and polish, the same schedule), and the result only keeps better plans, so it
/// is never worse than the plain run's start.
#[allow(clippy::too_many_arguments)]
fn race(
    m: &impl Metric,
    cands: &Candidates,
    points: &[[f64; 2]],
    k: usize,
    plan: Plan,
    rng: &mut ChaCha8Rng,
    watch: &mut RunControl,
    max_passes: Option<u32>,
    budget: improve::Budget,
) -> (Plan, u32, Option<StopReason>) {
    let nodes = plan.route_of.len();
    let begun = Instant::now();
    let until = budget.deadline.map(|d| passes_until(begun, d));
    let (plan, passes, stopped) = run_passes(m, cands, k, plan, rng, watch, until);
    if stopped.is_some() {
        return (plan, passes, stopped);
    }
    let mut plain = improve::Anneal::new(
        m,
        cands,
        k,
        polished(m, cands, plan),
        passes,
        &budget,
        watch.moves,
    );
    if let Some(reason) = plain.run(watch, Some(LEG_SHARE)) {
        let (plan, passes) = plain.finish();
        return (plan, passes, Some(reason));
    }
    // The second leg runs unseen (its reports would show the makespan rising again); only its
    // plan, if it wins, is reported.
    let stop = budget.stop;
    let mut silent = Silent;
    let left = budget
        .deadline
        .map(|d| d.saturating_duration_since(Instant::now()));
    let mut quiet = RunControl::new(left, max_passes, &mut silent, stop);
    quiet.share_lower_bound(&budget.lower_bound);
    let (tours, costs) = giant::petals(m, cands, &mut TourOpt::new(nodes), points, k, nodes);
    let start = Plan::new(tours, costs, nodes);
    // The same allowance for the passes as the plain leg had.
    let until = until.map(|u| Instant::now() + u.saturating_duration_since(begun));
    let (start, more, stopped) = run_passes(m, cands, k, start, rng, &mut quiet, until);
    // The loser's passes and iterations, which the winner's count and budget go on after.
    let (mut winner, elsewhere, spent) = if stopped.is_some() {
        (plain, more, 0)
    } else {
        // The same schedule as the plain leg's: its span from now, so this leg's stretch of
        // it is as long, and its temperature curve the same.
        let leg = improve::Budget {
            deadline: plain.span().map(|s| Instant::now() + s),
            ..budget
        };
        let start = polished(m, cands, start);
        let mut petals = improve::Anneal::new(m, cands, k, start, more, &leg, quiet.moves);
        let ended = petals.run(&mut quiet, Some(LEG_SHARE));
        let (theirs, ours) = (petals.best().1, plain.best().1);
        if !giant::objective(theirs).better_than(&giant::objective(ours)) {
            let (pass, spent) = (petals.pass(), petals.iterations());
            (plain, pass, spent)
        } else {
            let (tours, costs) = petals.best();
            let pass = plain.pass().saturating_add(petals.pass());
            watch.milestone_plan(
                Phase::Improve,
                pass,
                &RouteCosts::new(costs.to_vec()),
                tours,
            );
            watch.moves = quiet.moves;
            if let Some(reason) = ended {
                let (plan, passes) = petals.finish();
                return (plan, passes.saturating_add(plain.pass()), Some(reason));
            }
            let (pass, spent) = (plain.pass(), plain.iterations());
            (petals, pass, spent)
        }
    };
    let iterations = budget.iterations.map(|i| {
        let cap = i.div_ceil(budget.threads.max(1) as u64);
        cap.saturating_sub(winner.iterations())
            .saturating_sub(spent)
    });
    winner.resume(budget.deadline, iterations, elsewhere);
    let reason = winner.run(watch, None);
    let (plan, passes) = winner.finish();
    (plan, passes, reason)
}

/// Builds the solution with every cost recomputed from the final tours, in visiting order.
fn finish(
    m: &impl Metric,
    plan: Plan,
    passes: u32,
    stopped: Option<StopReason>,
    mut watch: RunControl,
    lower_bound: Option<f64>,
) -> Solution {
    let k = plan.tours.len();
    let routes: Vec<Route> = plan
        .tours
        .iter()
        .enumerate()
        .map(|(g, tour)| Route {
            agent: g,
            tasks: tour.iter().map(|&t| t as usize - k).collect(),
            cost: tour::tour_cost(m, g, tour),
            path: Vec::new(),
            detail: None,
        })
        .collect();
    let loads = RouteCosts::new(routes.iter().map(|r| r.cost).collect());
    watch.milestone_plan(Phase::Polish, passes, &loads, &plan.tours);
    let stop_reason = stopped.unwrap_or(StopReason::Converged);
    Solution {
        max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
        total_cost: routes.iter().map(|r| r.cost).sum(),
        routes,
        passes,
        moves_accepted: watch.moves,
        elapsed: watch.elapsed(),
        stop_reason,
        lower_bound,
        unassigned: Vec::new(),
        convergence: watch.into_curve(),
        warm_start: None,
        changes: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;
    use crate::progress::StopSignal;
    use crate::Distance;

    /// Depots that split the field unevenly: two near one corner, one in the middle, so the
    /// middle depot's Voronoi cell holds most tasks.
    fn lopsided() -> Problem {
        let depots = [[5.0, 5.0], [12.0, 4.0], [55.0, 60.0]];
        let places: Vec<[f64; 2]> = (0..300)
            .map(|i| [(i * 37 % 101) as f64, (i * 61 % 103) as f64])
            .collect();
        Problem::at_points(&depots, &places, Distance::Euclidean).unwrap()
    }

    /// The makespan `fast` reached with `options` (an iteration budget) from the partition
    /// alone: the start, the passes, the polish, the improvement with the whole budget and the
    /// last polish, exactly as before the second start existed.
    fn partition_only(problem: &Problem, options: &Options) -> f64 {
        let (k, n) = (problem.agents().len(), problem.tasks().len());
        let points = problem.points();
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, options.neighbors, TASK_NEIGHBOURS);
        let mut tours = partition::nearest_depot_partition(&m, Some(&points), k, n, &cands);
        let costs = optimize_all(&m, &cands, &mut tours, k + n, Depth::Quick);
        let plan = Plan::new(tours, costs, k + n);
        let (mut silent, stop) = (Silent, StopSignal::new());
        let mut watch = RunControl::new(None, None, &mut silent, &stop);
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        let plane: Vec<[f64; 3]> = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let spatial = bound::Points::Spatial(&plane);
        let budget = improve::Budget {
            stop: &stop,
            deadline: None,
            iterations: options.iterations,
            threads: options.threads.unwrap(),
            seed: options.seed,
            lower_bound: SharedBound::new(Some(
                bound::certificate(&m, spatial, &cands, k, n, true).value,
            )),
            shared_depot: false,
        };
        let (mut plan, ..) = descend(&m, &cands, k, plan, &mut rng, &mut watch, Some(budget));
        optimize_all(&m, &cands, &mut plan.tours, k + n, Depth::Deep)
            .into_iter()
            .fold(0.0, f64::max)
    }

    #[test]
    fn separate_depots_end_below_the_partition_alone_when_the_giant_cut_is_better() {
        let problem = lopsided();
        let options = Options {
            iterations: Some(2000),
            threads: Some(2),
            ..Options::default()
        };
        let before = partition_only(&problem, &options);
        let s = crate::solve(&problem, &options, &mut Silent, &StopSignal::new());
        assert!(crate::check(&problem, &s).is_empty());
        assert!(s.max_cost < 0.99 * before, "{} vs {before}", s.max_cost);
    }

    #[test]
    fn the_race_is_deterministic_and_no_worse_than_the_plain_run() {
        // One shared depot in the plane: the petals race the plain start.
        let places: Vec<[f64; 2]> = (0..240)
            .map(|i| [(i * 37 % 101) as f64, (i * 61 % 103) as f64])
            .collect();
        let problem = Problem::at_points(&[[50.0, 50.0]; 6], &places, Distance::Euclidean).unwrap();
        let plain = crate::solve(
            &problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        );
        let options = Options {
            iterations: Some(4000),
            threads: Some(2),
            ..Options::default()
        };
        let a = crate::solve(&problem, &options, &mut Silent, &StopSignal::new());
        let b = crate::solve(&problem, &options, &mut Silent, &StopSignal::new());
        assert!(crate::check(&problem, &a).is_empty());
        let tours = |s: &Solution| s.routes.iter().map(|r| r.tasks.clone()).collect::<Vec<_>>();
        assert_eq!(tours(&a), tours(&b));
        assert_eq!(a.max_cost, b.max_cost);
        assert!(a.max_cost <= plain.max_cost * (1.0 + 1e-9));
    }

    #[test]
    fn two_starts_are_deterministic_with_an_iteration_budget() {
        let problem = lopsided();
        let options = Options {
            iterations: Some(3000),
            threads: Some(2),
            ..Options::default()
        };
        let a = crate::solve(&problem, &options, &mut Silent, &StopSignal::new());
        let b = crate::solve(&problem, &options, &mut Silent, &StopSignal::new());
        assert!(crate::check(&problem, &a).is_empty());
        assert_eq!(a.max_cost, b.max_cost);
        assert_eq!(a.total_cost, b.total_cost);
        let tours = |s: &Solution| s.routes.iter().map(|r| r.tasks.clone()).collect::<Vec<_>>();
        assert_eq!(tours(&a), tours(&b));
        assert_eq!(a.stop_reason, StopReason::Iterations);
    }

    #[test]
    fn a_time_limited_solve_proves_the_penalized_bound_beside_its_search() {
        // 100 tasks an agent: the certificate tries the penalties (`penalize`), first with an
        // iteration budget and beside the search with a time limit, to the same value.
        let problem = lopsided();
        let first = Options {
            iterations: Some(500),
            ..Options::default()
        };
        let (k, n) = (problem.agents().len(), problem.tasks().len());
        assert!(penalize(&first, k, n));
        let points = problem.points();
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, first.neighbors, TASK_NEIGHBOURS);
        let plane: Vec<[f64; 3]> = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let spatial = bound::Points::Spatial(&plane);
        let certificate = bound::certificate(&m, spatial, &cands, k, n, true);
        let penalized =
            bound::penalized(&m, &plane, 1.0, k, n, &certificate.regions, &|| false).unwrap();
        assert!(
            penalized > certificate.value,
            "{penalized} vs {}",
            certificate.value
        );
        let a = crate::solve(&problem, &first, &mut Silent, &StopSignal::new());
        assert_eq!(a.lower_bound, Some(penalized));
        let beside = Options {
            time_limit: Some(std::time::Duration::from_millis(1500)),
            ..Options::default()
        };
        assert!(penalize(&beside, k, n));
        let b = crate::solve(&problem, &beside, &mut Silent, &StopSignal::new());
        assert!(crate::check(&problem, &b).is_empty());
        assert_eq!(b.lower_bound, Some(penalized));
        // The last report is measured against it too.
        let last = b.convergence.last().unwrap();
        let gap = (b.max_cost - penalized) / penalized;
        assert!(
            (last.gap.unwrap() - gap).abs() < 1e-9,
            "{:?} vs {gap}",
            last.gap
        );
    }
}
