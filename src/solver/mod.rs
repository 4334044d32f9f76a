//! The solver: a pure, synchronous, deterministic library.
//!
//! `solve` takes a validated `Problem`, `Options`, an `Observer` for progress and a
//! `StopSignal`, and returns a `Solution` that `check::check` can verify. It does no IO and
//! knows nothing of HTTP, async runtimes, JSON or logging: the outer layers own those.
//!
//! The stages: candidate lists (`neighbors`), the paper's partition (`construct`), routing
//! inside each cluster (`route`, `tour_opt`), the migration passes (`search`), a final polish.

pub mod check;
pub mod construct;
pub mod distance;
mod giant;
mod greedy_edge;
pub mod improve;
pub mod neighbors;
pub mod objective;
pub mod obstacles;
mod polish;
pub mod problem;
pub mod progress;
pub mod route;
pub mod search;
pub mod solution;
mod split;
mod three_opt;
pub mod tour_opt;
mod watch;
mod work_queue;

use std::time::Duration;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use distance::{Distance, Euclid, Geographic, Metric, Table, UserMatrix};
use neighbors::Candidates;
use obstacles::Paths;
use polish::{polish_all, Depth};
use problem::Problem;
use progress::{Observer, Phase, StopReason, StopSignal};
use search::fast::Fast;
use search::Plan;
use solution::{Route, Solution};
use tour_opt::TourOpt;
use watch::Watch;

pub use distance::Matrix;
pub use problem::{Agent, FieldError, FieldPath, ProblemError, Task};
pub use progress::{Control, Progress, Silent};

/// Which search to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Algorithm 1 of the paper, as written: the baseline.
    Paper,
    /// The same search engineered to scale (the default).
    #[default]
    Fast,
}

impl Algorithm {
    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Paper => "paper",
            Algorithm::Fast => "fast",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub algorithm: Algorithm,
    /// M: how many nearest depots each task may migrate to.
    pub neighbors: usize,
    pub seed: u64,
    /// With `fast`, the improvement phase runs until this limit (or a stall); without a limit
    /// or an iteration budget it does not run.
    pub time_limit: Option<Duration>,
    /// A cut-off imposed by the host (a server's cap) rather than a budget granted by the
    /// caller: the search stops there, but the improvement phase does not start because of it.
    pub stop_after: Option<Duration>,
    pub max_passes: Option<u32>,
    /// An iteration budget for the improvement phase: with it and no time limit, the result is
    /// deterministic for a given seed and thread count.
    pub iterations: Option<u64>,
    /// Improvement workers; default: the cores rayon sees.
    pub threads: Option<usize>,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            algorithm: Algorithm::Fast,
            neighbors: 5,
            seed: 1,
            time_limit: None,
            stop_after: None,
            max_passes: None,
            iterations: None,
            threads: None,
        }
    }
}

/// Largest node count for which `paper` precomputes the full distance table (128 MiB);
/// above it distances are computed when needed.
const TABLE_MAX_NODES: usize = 4096;

/// How many nearest tasks each task keeps as move partners in `fast`.
const TASK_NEIGHBOURS: usize = 10;

/// Solves `problem`. Deterministic for a given problem and options, unless the time limit or a
/// stop request cuts the search short; the returned solution is valid in every case.
pub fn solve(
    problem: &Problem,
    options: &Options,
    observer: &mut dyn Observer,
    stop: &StopSignal,
) -> Solution {
    let cut_off = match (options.time_limit, options.stop_after) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let watch = Watch::new(cut_off, options.max_passes, observer, stop);
    match problem.distance() {
        Distance::Euclidean => {
            let euclid = Euclid::new(problem.points());
            if tabulate(options, problem) {
                let table = Table::precompute(&euclid, problem.nodes());
                run(&table, problem, options, watch, Space::Plane)
            } else {
                run(&euclid, problem, options, watch, Space::Plane)
            }
        }
        Distance::Geographic => {
            let geo = Geographic::new(&problem.points());
            let sphere = Space::Sphere(geo.unit_vectors());
            if tabulate(options, problem) {
                let table = Table::precompute(&geo, problem.nodes());
                run(&table, problem, options, watch, sphere)
            } else {
                run(&geo, problem, options, watch, sphere)
            }
        }
        Distance::Matrix(m) => {
            let metric = UserMatrix::new(m.clone());
            run(&metric, problem, options, watch, Space::Abstract)
        }
        Distance::Obstacles(o) => {
            let mut watch = watch;
            let nodes = problem.nodes();
            watch.building(0, nodes);
            let paths = Paths::new(o, problem.points());
            let stop = watch.stop_signal();
            let table = paths.table(&|| stop.is_stopped(), &mut |rows| {
                watch.building(rows, nodes)
            });
            let Some(table) = table else {
                return unbuilt(problem, paths.exact(), watch);
            };
            // Exact shortest paths obey the triangle inequality; grid lengths need not.
            let space = match o.resolution() {
                None => Space::Paths,
                Some(_) => Space::Abstract,
            };
            let mut solution = run(&table, problem, options, watch, space);
            let reconstructing = std::time::Instant::now();
            let k = problem.agents().len();
            let walks: Vec<Vec<usize>> = solution
                .routes
                .iter()
                .map(|r| walk(r.agent, &r.tasks, k))
                .collect();
            for (route, path) in solution.routes.iter_mut().zip(paths.walks(&walks)) {
                route.path = path;
            }
            solution.elapsed += reconstructing.elapsed();
            solution
        }
    }
}

/// The node numbers of a route's closed walk; empty for an idle agent.
fn walk(agent: usize, tasks: &[usize], k: usize) -> Vec<usize> {
    if tasks.is_empty() {
        return Vec::new();
    }
    let mut w = vec![agent];
    w.extend(tasks.iter().map(|t| k + t));
    w.push(agent);
    w
}

/// The answer to a stop during the table build: a valid plan, not a good one (every task on
/// the first agent, in input order), its legs found by the exact method (fast, unlike a grid).
fn unbuilt(problem: &Problem, paths: Paths, watch: Watch) -> Solution {
    let (k, n) = (problem.agents().len(), problem.tasks().len());
    let mut routes: Vec<Route> = (0..k)
        .map(|g| Route {
            agent: g,
            tasks: Vec::new(),
            cost: 0.0,
            path: Vec::new(),
        })
        .collect();
    let tasks: Vec<usize> = (0..n).collect();
    let w = walk(0, &tasks, k);
    routes[0].path = paths.walks(&[w]).remove(0);
    let cost = routes[0]
        .path
        .windows(2)
        .map(|s| distance::euclidean(s[0], s[1]))
        .sum();
    routes[0].tasks = tasks;
    routes[0].cost = cost;
    Solution {
        max_cost: cost,
        total_cost: cost,
        routes,
        passes: 0,
        moves_accepted: 0,
        elapsed: watch.elapsed(),
        stop_reason: StopReason::Cancelled,
        lower_bound: None,
        convergence: watch.into_curve(),
    }
}

/// Whether to precompute the full table: the paper's choice, while it is small.
fn tabulate(options: &Options, problem: &Problem) -> bool {
    options.algorithm == Algorithm::Paper && problem.nodes() <= TABLE_MAX_NODES
}

/// What the nodes' coordinates say about the metric.
enum Space {
    /// The plane: k-d trees on the coordinates, and the round-trip lower bound holds.
    Plane,
    /// The sphere, as unit vectors: k-d trees on those, and the lower bound holds.
    Sphere(Vec<[f64; 3]>),
    /// A table of shortest-path lengths: row scans, and the bound holds.
    Paths,
    /// A caller's matrix (or grid lengths): row scans, and no bound (the triangle inequality
    /// need not hold).
    Abstract,
}

fn run(
    m: &impl Metric,
    problem: &Problem,
    options: &Options,
    mut watch: Watch,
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
    let partition =
        || construct::nearest_depot_partition(m, planar.then_some(&points[..]), k, n, &cands);
    let lower_bound = (!matches!(space, Space::Abstract)).then(|| {
        (0..n)
            .map(|t| 2.0 * m.dist(cands.depots(t)[0] as usize, k + t))
            .fold(0.0, f64::max)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);

    let (plan, passes, stopped) = match options.algorithm {
        Algorithm::Paper => {
            let mut tours = partition();
            let halt = watch.halter();
            let costs: Vec<f64> = tours
                .par_iter_mut()
                .enumerate()
                .map(|(g, tour)| route::two_opt_until(m, g, tour, &halt))
                .collect();
            let mut plan = Plan::new(tours, costs, k + n);
            watch.milestone_plan(Phase::Construct, 0, &plan.loads, &plan.tours);
            let (passes, stopped) =
                search::paper::run(m, &cands, &mut plan, k, &mut rng, &mut watch);
            if stopped.is_none() {
                let halt = watch.halter();
                for g in 0..k {
                    let c = route::two_opt_until(m, g, &mut plan.tours[g], &halt);
                    plan.loads.set(g, c);
                }
            }
            (plan, passes, stopped)
        }
        Algorithm::Fast => {
            // One shared depot makes the partition useless (every task is nearest to every
            // depot, so the first agent gets them all); a split giant tour is the start then.
            let (tours, costs) = if giant::shared_depot(m, k) {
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
                let costs = polish_all(m, &cands, &mut tours, k + n, Depth::Quick);
                (tours, costs)
            };
            let mut plan = Plan::new(tours, costs, k + n);
            watch.milestone_plan(Phase::Construct, 0, &plan.loads, &plan.tours);
            let mut fast = Fast::new(m, &cands, k, k + n);
            let (passes, mut stopped) = fast.run(&mut plan, &mut rng, &mut watch);
            if stopped.is_none() && (options.time_limit.is_some() || options.iterations.is_some()) {
                let budget = improve::Budget {
                    stop: watch.stop_signal(),
                    deadline: watch.deadline(),
                    iterations: options.iterations,
                    threads: options.threads.unwrap_or_else(rayon::current_num_threads),
                    seed: options.seed,
                    lower_bound,
                };
                let (better, reason) = improve::improve(m, &cands, k, plan, &budget, &mut watch);
                plan = better;
                stopped = reason;
            }
            if !matches!(stopped, Some(StopReason::Cancelled)) {
                let costs = polish_all(m, &cands, &mut plan.tours, k + n, Depth::Deep);
                plan = Plan::new(plan.tours, costs, k + n);
            }
            (plan, passes, stopped)
        }
    };
    finish(m, plan, passes, stopped, watch, lower_bound)
}

/// Builds the solution with every cost recomputed from the final tours, in visiting order.
fn finish(
    m: &impl Metric,
    plan: Plan,
    passes: u32,
    stopped: Option<StopReason>,
    mut watch: Watch,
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
            cost: route::tour_cost(m, g, tour),
            path: Vec::new(),
        })
        .collect();
    let loads = objective::Loads::new(routes.iter().map(|r| r.cost).collect());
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
        convergence: watch.into_curve(),
    }
}
