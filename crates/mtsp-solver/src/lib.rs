//! The solver: a pure, synchronous, deterministic library for the min-max multi-depot multiple
//! TSP.
//!
//! `solve` takes a validated `Problem`, `Options`, an `Observer` for progress and a
//! `StopSignal`, and returns a `Solution` that `check` can verify. It does no IO and knows
//! nothing of HTTP, async runtimes, JSON or logging: the outer layers own those, and this
//! crate's dependencies (rand, rayon, kiddo, thiserror) make that a rule Cargo enforces.
//!
//! # Layout
//!
//! - `model`: the input (`Problem`, validated once) and the answer (`Solution`).
//! - `metric`: distances (`Distance`, `Metric`), candidate lists (`neighbors`) and shortest
//!   paths among polygons (`obstacles`).
//! - `progress`: the caller protocol (`Observer`, `StopSignal`) and `RunControl`, which decides
//!   when a solve stops and reports.
//! - `tour`: one agent's tour: cost, the paper's 2-opt, Held–Karp, 2-opt + Or-opt (`local`),
//!   3-opt, and every tour of a plan at once (`all`).
//! - `plan`: the state the searches mutate (`Plan`) and the lexicographic objective.
//! - `construct`: the first plan: the paper's partition, or a giant tour cut into trips.
//! - `search`: the migration passes (`paper`, `fast`); `improve`: ruin and recreate.
//! - `bound`: the proved lower bounds on the makespan behind `lower_bound` and `gap`.
//! - `pipeline`: both algorithms end to end; `check`: the independent checker.

#![forbid(unsafe_code)]

mod bound;
mod check;
mod construct;
mod dropout;
mod evaluate;
mod fleet;
mod improve;
pub mod metric;
mod model;
mod options;
mod pipeline;
mod plan;
mod progress;
mod search;
mod tour;

pub use check::{check, Cost, Fault};
pub use evaluate::evaluate;
pub use fleet::{stranded, unservable};
pub use metric::{Distance, Matrix, Metric};
pub use model::problem::{
    Agent, AgentSpec, End, FieldError, FieldPath, Fleet, Place, Problem, ProblemError, Task,
    TaskSpec,
};
pub use model::solution::{
    Changes, Costs, Evaluation, Reason, ReasonCode, Reassigned, Route, RouteDetail, Solution, Stop,
    Unassigned, Violation, ViolationCode,
};
pub use options::{Algorithm, Options, UnassignedPolicy};
pub use progress::{Control, Observer, Phase, Progress, Silent, StopReason, StopSignal};

use metric::{Euclid, Geographic, Table, UserMatrix};
use pipeline::Space;
use progress::control::RunControl;

/// Largest node count for which `paper` precomputes the full distance table (128 MiB);
/// above it distances are computed when needed.
const TABLE_MAX_NODES: usize = 4096;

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
    let watch = RunControl::new(cut_off, options.max_passes, observer, stop);
    // A warm start and agents out alone keep the main pipeline (and today's result form); any
    // other fleet field needs the fleet search, and so does a fleet with no agent left.
    if let Some(f) = problem.fleet() {
        if f.needs_search() {
            return fleet::solve(problem, f, options, watch);
        }
        if f.agents.iter().any(|a| !a.available) {
            return dropout::solve(problem, f, options, watch);
        }
    }
    solve_plain(problem, options, watch)
}

/// `solve` for a problem without fleet fields, or with only warm routes.
fn solve_plain(problem: &Problem, options: &Options, watch: RunControl) -> Solution {
    match problem.distance() {
        Distance::Euclidean => {
            let euclid = Euclid::new(problem.points());
            if tabulate(options, problem) {
                let table = Table::precompute(&euclid, problem.nodes());
                pipeline::run(&table, problem, options, watch, Space::Plane)
            } else {
                pipeline::run(&euclid, problem, options, watch, Space::Plane)
            }
        }
        Distance::Geographic => {
            let geo = Geographic::new(&problem.points());
            let sphere = Space::Sphere(geo.unit_vectors());
            if tabulate(options, problem) {
                let table = Table::precompute(&geo, problem.nodes());
                pipeline::run(&table, problem, options, watch, sphere)
            } else {
                pipeline::run(&geo, problem, options, watch, sphere)
            }
        }
        Distance::Matrix(m) => {
            let metric = UserMatrix::new(m.clone());
            pipeline::run(&metric, problem, options, watch, Space::Abstract)
        }
        Distance::Obstacles(o) => metric::obstacles::solve::solve(o, problem, options, watch),
    }
}

/// Whether to precompute the full table: the paper's choice, while it is small.
fn tabulate(options: &Options, problem: &Problem) -> bool {
    options.algorithm == Algorithm::Paper && problem.nodes() <= TABLE_MAX_NODES
}
