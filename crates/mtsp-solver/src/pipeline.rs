//! The two pipelines after the distances are known: candidate lists, the first plan, the
//! passes, the improvement phase and the polish, then the solution with costs recomputed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::bound;
use crate::construct::{giant, partition, warm};
use crate::improve;
use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::model::problem::Problem;
use crate::model::solution::{Changes, Costs, Route, Solution};
use crate::options::{Algorithm, Options};
use crate::plan::objective::RouteCosts;
use crate::plan::Plan;
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};
use crate::search;
use crate::search::fast::Fast;
use crate::tour;
use crate::tour::all::{optimize_all, Depth};
use crate::tour::local::TourOpt;

/// How many nearest tasks each task keeps as move partners in `fast`.
const TASK_NEIGHBOURS: usize = 10;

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
    let lower_bound = Some(bound::lower_bound(m, spatial, &cands, k, n, triangle));
    watch.set_lower_bound(lower_bound);
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    // A warm start replaces the construction: the caller's routes, with the tasks in none of
    // them inserted. Every later step only keeps better plans (and the polish only shortens
    // routes), so the result is never worse than that start.
    let warm_plan = problem
        .fleet()
        .filter(|f| f.is_warm())
        .map(|f| f.warm_routes());
    let warm_start = warm_plan.as_ref().map(|w| warm::build(m, &cands, w, k, n));

    let (plan, passes, stopped) = match options.algorithm {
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
                let costs = optimize_all(m, &cands, &mut tours, k + n, Depth::Quick);
                (tours, costs)
            };
            let mut plan = Plan::new(tours, costs, k + n);
            watch.milestone_plan(Phase::Construct, 0, &plan.loads, &plan.tours);
            let mut fast = Fast::new(m, &cands, k, k + n);
            let improving = options.time_limit.is_some() || options.iterations.is_some();
            // With a time limit the passes get a share of it: on large problems they would
            // spend all of it lowering the makespan a route at a time.
            let until = watch.deadline().filter(|_| improving).map(|d| {
                let now = std::time::Instant::now();
                now + d.saturating_duration_since(now).mul_f64(PASSES_SHARE)
            });
            let (mut passes, mut stopped) = fast.run(&mut plan, &mut rng, &mut watch, until);
            if stopped.is_none() && improving {
                // The improvement starts from the polished plan: the polish only shortens
                // routes and the improvement only keeps better plans, so the result, polished
                // again, is never worse than the plain run's. Polishing only at the end is not
                // monotone: another partition may polish less well than the start would have.
                let costs = optimize_all(m, &cands, &mut plan.tours, k + n, Depth::Deep);
                plan = Plan::new(plan.tours, costs, k + n);
                let budget = improve::Budget {
                    stop: watch.stop_signal(),
                    deadline: watch.deadline(),
                    iterations: options.iterations,
                    threads: options.threads.unwrap_or_else(rayon::current_num_threads),
                    seed: options.seed,
                    lower_bound,
                    shared_depot: shared,
                };
                let (better, reason, epochs) =
                    improve::improve(m, &cands, k, plan, passes, &budget, &mut watch);
                plan = better;
                stopped = reason;
                passes = passes.saturating_add(epochs);
            }
            if !matches!(stopped, Some(StopReason::Cancelled)) {
                let costs = optimize_all(m, &cands, &mut plan.tours, k + n, Depth::Deep);
                plan = Plan::new(plan.tours, costs, k + n);
            }
            (plan, passes, stopped)
        }
    };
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
    let mut solution = finish(m, plan, passes, stopped, watch, lower_bound);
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
