//! The re-planning benchmark behind BENCHMARKS.md "Re-planning": a plan is in operation, then
//! 5% of its tasks are removed (done or cancelled), 5% new ones arrive and 2% of the agents
//! drop out. The new problem is solved cold and warm (from the plan in operation, minus the
//! removed tasks) at 1 s and 10 s, and each result is measured by its makespan and by the share
//! of the kept tasks that it moves to another agent.
//!
//!     cargo run --release --example replan -- uniform --agents 1000 --tasks 5000 --seeds 3
//!     cargo run --release --example replan -- set1 [--instances instances]
//!
//! In-process (the solver called directly): the quantities compared are the plans, and every
//! run of a row is on the same box at the same moment.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Parser, Subcommand};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use mtsp::instances::generate::{generate, Layout};
use mtsp_solver::{check, solve, AgentSpec, Changes, Fleet, Options, Problem, Silent};
use mtsp_solver::{Solution, StopSignal, Task, TaskSpec};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    family: Family,
}

#[derive(Subcommand)]
enum Family {
    /// Seeded uniform problems (`mtsp gen`'s), side 1000.
    Uniform {
        #[arg(long, default_value_t = 1000)]
        agents: usize,
        #[arg(long, default_value_t = 5000)]
        tasks: usize,
        #[arg(long, default_value_t = 3)]
        seeds: u64,
    },
    /// He & Hao Set I, every row of instances/bks_minmax.csv, seed 1.
    Set1 {
        #[arg(long, default_value = "instances")]
        instances: PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    println!("| case | start | cold @ 1 s | cold @ 10 s | warm @ 1 s | warm @ 10 s | moved: cold @ 10 s | moved: warm @ 1 s | moved: warm @ 10 s |");
    println!("|---|---|---|---|---|---|---|---|---|");
    match cli.family {
        Family::Uniform {
            agents,
            tasks,
            seeds,
        } => {
            for seed in 1..=seeds {
                let p = generate(Layout::Uniform, agents, tasks, 1000.0, seed);
                row(&format!("uniform {agents}×{tasks} seed {seed}"), &p, seed);
            }
        }
        Family::Set1 { instances } => {
            let csv = std::fs::read_to_string(instances.join("bks_minmax.csv"))
                .expect("run from the repository's root or pass --instances");
            for line in csv.lines().filter(|l| l.starts_with("hehao_set1,")) {
                let f: Vec<&str> = line.split(',').collect();
                let m: usize = f[3].parse().expect("salesmen");
                let (p, _) = mtsp::cli::load(&instances.join(f[2]), Some(m)).expect("an instance");
                row(&format!("{} m={m}", f[1]), &p, 1);
            }
        }
    }
}

/// Solves `p` for 10 s (the plan in operation), perturbs it, and prints one table row.
fn row(name: &str, p: &Problem, seed: u64) {
    let operating = run(p, 10, seed);
    let (next, start) = perturb(p, &operating, seed);
    let warm = next
        .warm_started(start.clone())
        .expect("the plan in operation fits the new problem");
    let cold1 = run(&next, 1, seed);
    let cold10 = run(&next, 10, seed);
    let warm1 = run(&warm, 1, seed);
    let warm10 = run(&warm, 10, seed);
    let kept: usize = start.iter().map(Vec::len).sum();
    let moved = |s: &Solution| {
        let c = Changes::between(&start, &s.routes, next.tasks().len());
        100.0 * c.reassigned.len() as f64 / kept.max(1) as f64
    };
    let w = warm1.warm_start.expect("a warm start reports its start");
    println!(
        "| {name} | {:.2} (+{} unrouted) | {:.2} | {:.2} | {:.2} | {:.2} | {:.1}% | {:.1}% | {:.1}% |",
        w.max_cost,
        w.unrouted,
        cold1.max_cost,
        cold10.max_cost,
        warm1.max_cost,
        warm10.max_cost,
        moved(&cold10),
        moved(&warm1),
        moved(&warm10),
    );
}

fn run(p: &Problem, seconds: u64, seed: u64) -> Solution {
    let options = Options {
        seed,
        time_limit: Some(Duration::from_secs(seconds)),
        ..Options::default()
    };
    let s = solve(p, &options, &mut Silent, &StopSignal::new());
    let faults = check(p, &s);
    assert!(faults.is_empty(), "an invalid plan: {faults:?}");
    s
}

/// The problem after the changes, and the plan in operation in its task numbering: 5% of the
/// tasks removed, 5% new ones (uniform in the tasks' bounding box) appended, 2% of the agents
/// (rounded; none below 25 agents) out.
fn perturb(p: &Problem, operating: &Solution, seed: u64) -> (Problem, Vec<Vec<usize>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7e91a);
    let (k, n) = (p.agents().len(), p.tasks().len());
    let share = |of: usize, pct: f64| (of as f64 * pct).round() as usize;
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    let mut removed = vec![false; n];
    for &t in order.iter().take(share(n, 0.05)) {
        removed[t] = true;
    }
    let mut index = vec![usize::MAX; n];
    let mut tasks: Vec<Task> = Vec::new();
    for t in (0..n).filter(|&t| !removed[t]) {
        index[t] = tasks.len();
        tasks.push(p.tasks()[t].clone());
    }
    let (lo, hi) = p.tasks().iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), t| {
            (
                [lo[0].min(t.location[0]), lo[1].min(t.location[1])],
                [hi[0].max(t.location[0]), hi[1].max(t.location[1])],
            )
        },
    );
    for i in 0..share(n, 0.05) {
        let location = [
            lo[0] + rng.random::<f64>() * (hi[0] - lo[0]),
            lo[1] + rng.random::<f64>() * (hi[1] - lo[1]),
        ];
        tasks.push(Task {
            id: format!("new{i}"),
            location,
        });
    }
    let mut agents: Vec<usize> = (0..k).collect();
    agents.shuffle(&mut rng);
    let mut specs = vec![AgentSpec::default(); k];
    for &g in agents.iter().take(share(k, 0.02)) {
        specs[g].available = false;
    }
    let m = tasks.len();
    let next = Problem::with_fleet(
        p.agents().to_vec(),
        tasks,
        p.distance().clone(),
        Some(Fleet {
            agents: specs,
            tasks: vec![TaskSpec::default(); m],
        }),
    )
    .expect("a valid problem");
    let start = operating
        .routes
        .iter()
        .map(|r| {
            r.tasks
                .iter()
                .filter(|&&t| !removed[t])
                .map(|&t| index[t])
                .collect()
        })
        .collect();
    (next, start)
}
