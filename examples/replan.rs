//! The re-planning benchmark behind BENCHMARKS.md "Re-planning": a plan is in operation, then
//! 5% of its tasks are removed (done or cancelled), 5% new ones arrive and 2% of the agents
//! drop out. The new problem is solved cold and warm (from the plan in operation, minus the
//! removed tasks) at 1 s and 10 s, and each result is measured by its makespan and by the share
//! of the kept tasks that it moves to another agent; for the cold solve at 10 s also after its
//! routes are renumbered to match the operation (`renumbered`).
//!
//!     cargo run --release --example replan -- uniform --agents 1000 --tasks 5000 --seeds 3
//!     cargo run --release --example replan -- set1 [--instances instances]
//!
//! In-process (the solver called directly): the quantities compared are the plans, and every
//! run of a row is on the same box at the same moment.
//!
//! With `--iterations N` every solve is deterministic instead: one thread, the plan in
//! operation from `--operating` iterations, the new problem solved with N and 10 N iterations
//! in place of 1 s and 10 s, so rows can be compared across binaries and boxes.
//! `--only lin318_5,rat783_3` picks Set I rows by file name, `--seeds 3` solves each for seeds
//! 1 to 3 (the perturbation follows the seed; the plan in operation is seed 1's), and
//! `--changes add` or `remove` applies only that half of the perturbation (the agents stay).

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
    /// Fixed budgets: N and 10 N iterations on one thread instead of 1 s and 10 s.
    #[arg(long, global = true)]
    iterations: Option<u64>,
    /// With `--iterations`: the iterations of the solve that makes the plan in operation.
    #[arg(long, global = true, default_value_t = 200_000)]
    operating: u64,
    /// Which changes the new problem has.
    #[arg(long, global = true, value_enum, default_value_t = Changed::Both)]
    changes: Changed,
}

/// The perturbation: tasks removed and added and agents out, or one half of it.
#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum Changed {
    Both,
    /// 5% new tasks only.
    Add,
    /// 5% of the tasks removed only.
    Remove,
}

/// How each solve of a row is bounded, and which changes the new problem has.
#[derive(Clone, Copy)]
struct Budgets {
    iterations: Option<u64>,
    operating: u64,
    changes: Changed,
}

impl Budgets {
    /// A solve of the new problem: 1 s or 10 s on every thread, or N or 10 N iterations on one.
    fn options(&self, tenfold: bool, seed: u64) -> Options {
        let times = if tenfold { 10 } else { 1 };
        match self.iterations {
            Some(n) => fixed(n * times, seed),
            None => Options {
                seed,
                time_limit: Some(Duration::from_secs(times)),
                ..Options::default()
            },
        }
    }

    /// The solve that makes the plan in operation: 10 s, or `--operating` iterations, seed 1.
    fn operation(&self, seed: u64) -> Options {
        match self.iterations {
            Some(_) => fixed(self.operating, 1),
            None => self.options(true, seed),
        }
    }
}

/// `iterations` on one thread: the same plan on any box.
fn fixed(iterations: u64, seed: u64) -> Options {
    Options {
        seed,
        iterations: Some(iterations),
        threads: Some(1),
        ..Options::default()
    }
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
    /// He & Hao Set I, every row of instances/bks_minmax.csv (or those `--only` names), seeds 1 to
    /// `--seeds`.
    Set1 {
        #[arg(long, default_value = "instances")]
        instances: PathBuf,
        /// Only the rows whose instance file name contains one of these (comma-separated).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        #[arg(long, default_value_t = 1)]
        seeds: u64,
    },
}

fn main() {
    let cli = Cli::parse();
    let budgets = Budgets {
        iterations: cli.iterations,
        operating: cli.operating,
        changes: cli.changes,
    };
    let (short, long) = match cli.iterations {
        Some(n) => (format!("{n} it."), format!("{} it.", 10 * n)),
        None => ("1 s".to_string(), "10 s".to_string()),
    };
    println!("| case | start | cold @ {short} | cold @ {long} | warm @ {short} | warm @ {long} | moved: cold @ {long} | moved: cold @ {long}, renumbered | moved: warm @ {short} | moved: warm @ {long} |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    match cli.family {
        Family::Uniform {
            agents,
            tasks,
            seeds,
        } => {
            for seed in 1..=seeds {
                let p = generate(Layout::Uniform, agents, tasks, 1000.0, seed);
                let name = format!("uniform {agents}×{tasks} seed {seed}");
                row(&name, &p, seed, budgets);
            }
        }
        Family::Set1 {
            instances,
            only,
            seeds,
        } => {
            let csv = std::fs::read_to_string(instances.join("bks_minmax.csv"))
                .expect("run from the repository's root or pass --instances");
            for line in csv.lines().filter(|l| l.starts_with("hehao_set1,")) {
                let f: Vec<&str> = line.split(',').collect();
                if !only.is_empty() && !only.iter().any(|o| f[2].contains(o.as_str())) {
                    continue;
                }
                let m: usize = f[3].parse().expect("salesmen");
                let (p, _) = mtsp::cli::load(&instances.join(f[2]), Some(m)).expect("an instance");
                for seed in 1..=seeds {
                    let name = match seeds {
                        1 => format!("{} m={m}", f[1]),
                        _ => format!("{} m={m} seed {seed}", f[1]),
                    };
                    row(&name, &p, seed, budgets);
                }
            }
        }
    }
}

/// Solves `p` for 10 s (the plan in operation; with `--iterations`, for `--operating`
/// iterations), perturbs it, and prints one table row.
fn row(name: &str, p: &Problem, seed: u64, budgets: Budgets) {
    let operating = run(p, &budgets.operation(seed));
    let (next, start) = perturb(p, &operating, seed, budgets.changes);
    let warm = next
        .warm_started(start.clone())
        .expect("the plan in operation fits the new problem");
    let cold1 = run(&next, &budgets.options(false, seed));
    let cold10 = run(&next, &budgets.options(true, seed));
    let warm1 = run(&warm, &budgets.options(false, seed));
    let warm10 = run(&warm, &budgets.options(true, seed));
    let kept: usize = start.iter().map(Vec::len).sum();
    let moved = |s: &Solution| {
        let c = Changes::between(&start, &s.routes, next.tasks().len());
        100.0 * c.reassigned.len() as f64 / kept.max(1) as f64
    };
    let w = warm1.warm_start.expect("a warm start reports its start");
    println!(
        "| {name} | {:.2} (+{} unrouted) | {:.2} | {:.2} | {:.2} | {:.2} | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
        w.max_cost,
        w.unrouted,
        cold1.max_cost,
        cold10.max_cost,
        warm1.max_cost,
        warm10.max_cost,
        moved(&cold10),
        100.0 * renumbered(&next, &start, &cold10) as f64 / kept.max(1) as f64,
        moved(&warm1),
        moved(&warm10),
    );
}

/// The kept tasks that `s` puts on another agent than `start` does once its routes are
/// renumbered to match `start` as well as they can among agents at one depot (greedily, the
/// largest overlap first, as the solver's own warm start does). A cold solve does not know the
/// operation, so at a shared depot its agent numbers are arbitrary and its raw share of moved
/// tasks counts renumbering as churn; this count does not.
fn renumbered(p: &Problem, start: &[Vec<usize>], s: &Solution) -> usize {
    let k = start.len();
    let mut before = vec![usize::MAX; p.tasks().len()];
    for (g, r) in start.iter().enumerate() {
        for &t in r {
            before[t] = g;
        }
    }
    let mut overlap = vec![vec![0usize; k]; k];
    for r in &s.routes {
        for &t in r.tasks.iter().filter(|&&t| before[t] != usize::MAX) {
            overlap[r.agent][before[t]] += 1;
        }
    }
    let depot = |g: usize| p.agents()[g].depot;
    let mut pairs: Vec<(usize, usize, usize)> = (0..k)
        .flat_map(|r| (0..k).map(move |a| (r, a)))
        .filter(|&(r, a)| depot(r) == depot(a))
        .map(|(r, a)| (overlap[r][a], r, a))
        .collect();
    pairs.sort_unstable_by(|x, y| y.0.cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    let (mut route_done, mut agent_done) = (vec![false; k], vec![false; k]);
    let mut kept = 0;
    for (c, r, a) in pairs {
        if !route_done[r] && !agent_done[a] {
            route_done[r] = true;
            agent_done[a] = true;
            kept += c;
        }
    }
    start.iter().map(Vec::len).sum::<usize>() - kept
}

fn run(p: &Problem, options: &Options) -> Solution {
    let s = solve(p, options, &mut Silent, &StopSignal::new());
    let faults = check(p, &s);
    assert!(faults.is_empty(), "an invalid plan: {faults:?}");
    s
}

/// The problem after the changes, and the plan in operation in its task numbering: 5% of the
/// tasks removed, 5% new ones (uniform in the tasks' bounding box) appended, 2% of the agents
/// (rounded; none below 25 agents) out; with `Changed::Add` or `Remove`, only that.
fn perturb(
    p: &Problem,
    operating: &Solution,
    seed: u64,
    changes: Changed,
) -> (Problem, Vec<Vec<usize>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7e91a);
    let (k, n) = (p.agents().len(), p.tasks().len());
    // The share `pct` of `of`, rounded, when `applied`.
    let share = |applied: bool, of: usize, pct: f64| {
        if applied {
            (of as f64 * pct).round() as usize
        } else {
            0
        }
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    let mut removed = vec![false; n];
    for &t in order.iter().take(share(changes != Changed::Add, n, 0.05)) {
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
    for i in 0..share(changes != Changed::Remove, n, 0.05) {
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
    for &g in agents.iter().take(share(changes == Changed::Both, k, 0.02)) {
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
