//! `mtsp bench`: reruns the benchmark tables of BENCHMARKS.md.
//!
//! Every case runs in a child `mtsp solve` process, so that each one's wall time and peak memory
//! are its own; the tables are printed as Markdown.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::{Args, ValueEnum};

use crate::instances::generate::{generate, generate_obstacles, Layout};
use crate::wire::{OptionsDto, ProblemDto};
use mtsp_solver::Distance;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[arg(value_enum)]
    pub suite: Suite,
    /// Seeds per case (1..=N); tables quote the median.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Time limits in seconds for the instance suites (and `improve`), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,10")]
    pub time_limit: Vec<f64>,
    /// The benchmark instances: the repository ships them in `instances/` (run from its root).
    #[arg(long, default_value = "instances")]
    pub instances: PathBuf,
    /// Instance suites: skip rows with more tasks than this.
    #[arg(long)]
    pub max_tasks: Option<usize>,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Suite {
    /// The paper's Table 1 protocol: both algorithms, no time limit.
    Paper,
    /// Beyond the paper: 1000 × 100,000 and 10 × 5,000.
    Scale,
    /// The improvement phase on the paper's sizes, against `paper`.
    Improve,
    /// The mTSPLib rows of bks_minmax.csv.
    Mtsplib,
    /// He & Hao Set I.
    Set1,
    /// He & Hao Set II.
    Set2,
    /// Obstacle distance tables: 100 × 500 among 20 polygons, exact against two grids.
    Obstacles,
    /// Multi-depot: TSPLIB point sets, every node a task, with k depots at seeded random points
    /// (`mtsp gen --from FILE --depots K --seed 1` writes each problem).
    Mdepot,
}

struct Run {
    max: f64,
    total: f64,
    passes: u64,
    seconds: f64,
    peak_mib: f64,
}

pub fn bench_command(args: BenchArgs) -> Result<(), String> {
    let dir = std::env::temp_dir().join(format!("mtsp-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let result = match args.suite {
        Suite::Paper => paper_suite(&args, &dir),
        Suite::Scale => scale_suite(&dir),
        Suite::Improve => improve_suite(&args, &dir),
        Suite::Mtsplib => instance_suite(&args, "mtsplib"),
        Suite::Set1 => instance_suite(&args, "hehao_set1"),
        Suite::Set2 => instance_suite(&args, "hehao_set2"),
        Suite::Obstacles => obstacles_suite(&args, &dir),
        Suite::Mdepot => mdepot_suite(&args, &dir),
    };
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// The paper's Table 1 times, in seconds (single-threaded Python on an Apple M4).
const PAPER_TIMES: [(usize, usize, f64, f64); 4] = [
    (5, 20, 0.028, 28.379),
    (10, 50, 0.481, 22.523),
    (100, 500, 19.962, 6.536),
    (1000, 5000, 1237.215, 2.767),
];

/// The side of the square: the paper's costs (e.g. 2.767 at 1000 × 5000) fit [0, 20]².
const PAPER_SIZE: f64 = 20.0;

fn paper_suite(args: &BenchArgs, dir: &Path) -> Result<(), String> {
    println!("| agents × tasks | algorithm | max_cost (median) | max_cost (mean) | total_cost | passes | time (s) | peak MiB | paper's time (s) | paper's max |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (k, n, paper_time, paper_max) in PAPER_TIMES {
        for algorithm in ["paper", "fast"] {
            let runs: Vec<Run> = (1..=args.seeds)
                .map(|seed| {
                    let file = write_generated(dir, Layout::Uniform, k, n, PAPER_SIZE, seed, None)?;
                    run_child(&file, None, algorithm, seed, None)
                })
                .collect::<Result<_, _>>()?;
            println!(
                "| {k} × {n} | {algorithm} | {:.3} | {:.3} | {:.3} | {} | {:.3} | {:.0} | {paper_time} | {paper_max} |",
                median(runs.iter().map(|r| r.max)),
                runs.iter().map(|r| r.max).sum::<f64>() / runs.len() as f64,
                median(runs.iter().map(|r| r.total)),
                median(runs.iter().map(|r| r.passes as f64)),
                median(runs.iter().map(|r| r.seconds)),
                median(runs.iter().map(|r| r.peak_mib)),
            );
        }
    }
    Ok(())
}

fn scale_suite(dir: &Path) -> Result<(), String> {
    println!(
        "| agents × tasks | algorithm | max_cost | total_cost | passes | time (s) | peak MiB |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (k, n, algorithm) in [
        (1000, 100_000, "fast"),
        (10, 5000, "fast"),
        (10, 5000, "paper"),
    ] {
        let file = write_generated(dir, Layout::Uniform, k, n, PAPER_SIZE, 1, None)?;
        // `paper` on long routes is the case that explodes: bound it.
        let limit = (algorithm == "paper").then_some(120.0);
        let r = run_child(&file, None, algorithm, 1, limit)?;
        println!(
            "| {k} × {n} | {algorithm} | {:.3} | {:.3} | {} | {:.2} | {:.0} |",
            r.max, r.total, r.passes, r.seconds, r.peak_mib
        );
    }
    Ok(())
}

fn improve_suite(args: &BenchArgs, dir: &Path) -> Result<(), String> {
    println!("| agents × tasks | paper max | fast max (no limit) | time limit (s) | fast max | vs paper | fast total | time (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    for (k, n, ..) in PAPER_TIMES {
        for &limit in &args.time_limit {
            let mut rows = Vec::new();
            for seed in 1..=args.seeds {
                let file = write_generated(dir, Layout::Uniform, k, n, PAPER_SIZE, seed, None)?;
                let base = run_child(&file, None, "paper", seed, None)?;
                let plain = run_child(&file, None, "fast", seed, None)?;
                let better = run_child(&file, None, "fast", seed, Some(limit))?;
                rows.push((base, plain, better));
            }
            let paper = median(rows.iter().map(|r| r.0.max));
            let fast = median(rows.iter().map(|r| r.2.max));
            println!(
                "| {k} × {n} | {paper:.3} | {:.3} | {limit} | {fast:.3} | {:+.1}% | {:.3} | {:.2} |",
                median(rows.iter().map(|r| r.1.max)),
                100.0 * (fast / paper - 1.0),
                median(rows.iter().map(|r| r.2.total)),
                median(rows.iter().map(|r| r.2.seconds)),
            );
        }
    }
    Ok(())
}

fn instance_suite(args: &BenchArgs, set: &str) -> Result<(), String> {
    let csv = args.instances.join("bks_minmax.csv");
    // A missing table is an error, not an empty one: an empty table reads as a run that worked.
    let text = std::fs::read_to_string(&csv).map_err(|e| {
        format!(
            "cannot read {} ({e}): run from the repository's root or pass --instances DIR",
            csv.display()
        )
    })?;
    let limits: Vec<String> = args.time_limit.iter().map(|t| format!("{t} s")).collect();
    print!("| instance | m | best known |");
    for l in &limits {
        print!(" max @ {l} | gap @ {l} |");
    }
    println!();
    println!("|---|---|---|{}", "---|---|".repeat(limits.len()));
    let mut gaps: Vec<Vec<f64>> = vec![Vec::new(); limits.len()];
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.splitn(6, ',').collect();
        if f.len() < 5 || f[0] != set {
            continue;
        }
        let (name, file, m, bks) = (f[1], args.instances.join(f[2]), f[3], f[4]);
        let m: usize = m.parse().map_err(|_| format!("bad salesmen in {line}"))?;
        let bks: f64 = bks
            .parse()
            .map_err(|_| format!("bad best known in {line}"))?;
        if let Some(max) = args.max_tasks {
            let inst = crate::cli::load(&file, Some(m)).map_err(|e| e.to_string())?;
            if inst.0.tasks().len() > max {
                continue;
            }
        }
        print!("| {name} | {m} | {bks} |");
        for (i, &limit) in args.time_limit.iter().enumerate() {
            let runs: Vec<Run> = (1..=args.seeds)
                .map(|seed| run_child(&file, Some(m), "fast", seed, Some(limit)))
                .collect::<Result<_, _>>()?;
            let max = median(runs.iter().map(|r| r.max));
            let gap = 100.0 * (max / bks - 1.0);
            gaps[i].push(gap);
            print!(" {max:.2} | {gap:.2}% |");
        }
        println!();
    }
    print!("| mean | | |");
    for g in &gaps {
        print!(" | {:.2}% |", g.iter().sum::<f64>() / g.len().max(1) as f64);
    }
    println!();
    Ok(())
}

/// The multi-depot family: TSPLIB files (in `instances/tsplib`) and depot counts.
const MDEPOT_FILES: [&str; 4] = ["eil76", "kroA200", "lin318", "rat783"];
const MDEPOT_DEPOTS: [usize; 3] = [3, 5, 10];
/// The seed that places the depots: fixed, so that the family is one set of problems whatever
/// `--seeds` says about the solver.
const MDEPOT_SEED: u64 = 1;

fn mdepot_suite(args: &BenchArgs, dir: &Path) -> Result<(), String> {
    let limits: Vec<String> = args.time_limit.iter().map(|t| format!("{t} s")).collect();
    print!("| instance | tasks | depots |");
    for l in &limits {
        print!(" max @ {l} | total @ {l} |");
    }
    println!();
    println!("|---|---|---|{}", "---|---|".repeat(limits.len()));
    for name in MDEPOT_FILES {
        let file = args.instances.join("tsplib").join(format!("{name}.tsp"));
        for depots in MDEPOT_DEPOTS {
            let problem = crate::cli::from_file(&file, None, Some(depots), MDEPOT_SEED)
                .map_err(|e| format!("{}: {e}", file.display()))?;
            let n = problem.tasks().len();
            if args.max_tasks.is_some_and(|max| n > max) {
                continue;
            }
            let path = dir.join(format!("{name}-d{depots}.json"));
            let json = serde_json::to_string(&ProblemDto::from_problem(&problem, None))
                .map_err(|e| e.to_string())?;
            std::fs::write(&path, json).map_err(|e| e.to_string())?;
            print!("| {name} | {n} | {depots} |");
            for &limit in &args.time_limit {
                let runs: Vec<Run> = (1..=args.seeds)
                    .map(|seed| run_child(&path, None, "fast", seed, Some(limit)))
                    .collect::<Result<_, _>>()?;
                print!(
                    " {:.2} | {:.2} |",
                    median(runs.iter().map(|r| r.max)),
                    median(runs.iter().map(|r| r.total))
                );
            }
            println!();
        }
    }
    Ok(())
}

/// The side of the obstacle benchmark's square, and its two grid spacings.
const OBSTACLE_SIZE: f64 = 1000.0;
const OBSTACLE_GRIDS: [f64; 2] = [10.0, 5.0];

/// Times the table build in this process (the build is what differs between the methods),
/// compares every grid length with the exact one, then solves each problem in a child.
fn obstacles_suite(args: &BenchArgs, dir: &Path) -> Result<(), String> {
    use mtsp_solver::metric::obstacles::Paths;
    use mtsp_solver::Metric;
    let (k, n, polygons) = (100, 500, 20);
    println!("| method | table build (s, median) | mean excess over exact | max excess over exact | solve max_cost | solve time (s) | peak MiB |");
    println!("|---|---|---|---|---|---|---|");
    let methods: Vec<Option<f64>> = std::iter::once(None)
        .chain(OBSTACLE_GRIDS.iter().map(|&r| Some(r)))
        .collect();
    let mut exact: Vec<Vec<f64>> = Vec::new();
    for resolution in methods {
        let (mut builds, mut excess, mut worst, mut solves) = (Vec::new(), 0.0, 0.0f64, Vec::new());
        let mut pairs = 0usize;
        for seed in 1..=args.seeds {
            let problem = generate_obstacles(k, n, polygons, OBSTACLE_SIZE, resolution, seed);
            let Distance::Obstacles(o) = problem.distance() else {
                unreachable!("an obstacle problem")
            };
            eprintln!("bench: obstacles {resolution:?} seed {seed}: table");
            let started = std::time::Instant::now();
            let paths = Paths::new(o, problem.points());
            let table = paths
                .table(&|| false, &mut |_| false)
                .ok_or("the build was not stopped")?;
            builds.push(started.elapsed().as_secs_f64());
            let nodes = problem.nodes();
            let row: Vec<f64> = (0..nodes)
                .flat_map(|a| (a + 1..nodes).map(move |b| (a, b)))
                .map(|(a, b)| table.dist(a, b))
                .collect();
            match resolution {
                None => exact.push(row),
                Some(_) => {
                    for (g, e) in row.iter().zip(&exact[seed as usize - 1]) {
                        let x = g / e - 1.0;
                        excess += x;
                        worst = worst.max(x);
                        pairs += 1;
                    }
                }
            }
            let tag = resolution.map_or("exact".to_string(), |r| format!("r{r}"));
            let file = dir.join(format!("obstacles-{tag}-{seed}.json"));
            let json = serde_json::to_string(&ProblemDto::from_problem(&problem, None))
                .map_err(|e| e.to_string())?;
            std::fs::write(&file, json).map_err(|e| e.to_string())?;
            solves.push(run_child(&file, None, "fast", seed, None)?);
        }
        let name = resolution.map_or("visibility graph (exact)".to_string(), |r| {
            format!("grid, r = {r} (any-angle)")
        });
        let (mean, max) = match resolution {
            None => ("—".to_string(), "—".to_string()),
            Some(_) => (
                format!("{:.2}%", 100.0 * excess / pairs as f64),
                format!("{:.2}%", 100.0 * worst),
            ),
        };
        println!(
            "| {name} | {:.3} | {mean} | {max} | {:.1} | {:.2} | {:.0} |",
            median(builds.into_iter()),
            median(solves.iter().map(|r| r.max)),
            median(solves.iter().map(|r| r.seconds)),
            median(solves.iter().map(|r| r.peak_mib)),
        );
    }
    Ok(())
}

fn write_generated(
    dir: &Path,
    layout: Layout,
    k: usize,
    n: usize,
    size: f64,
    seed: u64,
    options: Option<OptionsDto>,
) -> Result<PathBuf, String> {
    let path = dir.join(format!("{k}x{n}-{seed}.json"));
    if !path.exists() {
        let problem = generate(layout, k, n, size, seed);
        let json = serde_json::to_string(&ProblemDto::from_problem(&problem, options))
            .map_err(|e| e.to_string())?;
        std::fs::write(&path, json).map_err(|e| e.to_string())?;
    }
    Ok(path)
}

fn run_child(
    file: &Path,
    agents: Option<usize>,
    algorithm: &str,
    seed: u64,
    limit: Option<f64>,
) -> Result<Run, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = Command::new(exe);
    cmd.arg("solve").arg(file).args([
        "--algorithm",
        algorithm,
        "--seed",
        &seed.to_string(),
        "--quiet",
        "--peak-memory",
    ]);
    if let Some(k) = agents {
        cmd.args(["--agents", &k.to_string()]);
    }
    if let Some(t) = limit {
        cmd.args(["--time-limit", &t.to_string()]);
    }
    eprintln!(
        "bench: {} {algorithm} seed {seed} limit {limit:?}",
        file.display()
    );
    let started = std::time::Instant::now();
    let out = cmd.output().map_err(|e| e.to_string())?;
    let seconds = started.elapsed().as_secs_f64();
    if !out.status.success() {
        return Err(format!(
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())?;
    let peak_kib: f64 = String::from_utf8_lossy(&out.stderr)
        .lines()
        .find_map(|l| {
            l.strip_prefix("peak_rss_kib ")
                .and_then(|v| v.trim().parse().ok())
        })
        .unwrap_or(f64::NAN);
    Ok(Run {
        max: v["max_cost"].as_f64().unwrap_or(f64::NAN),
        total: v["total_cost"].as_f64().unwrap_or(f64::NAN),
        passes: v["passes"].as_u64().unwrap_or(0),
        seconds: v["elapsed_ms"].as_f64().map_or(seconds, |ms| ms / 1000.0),
        peak_mib: peak_kib / 1024.0,
    })
}

fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        bench: BenchArgs,
    }

    #[test]
    fn the_default_instances_are_the_ones_the_repository_ships() {
        // Inside the checkout, not beside it: a clone has nothing beside it.
        let args = Cli::parse_from(["mtsp", "mtsplib"]).bench;
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .canonicalize()
            .unwrap();
        let dir = root.join(&args.instances).canonicalize().unwrap();
        assert!(dir.starts_with(&root), "{}", dir.display());
        assert!(dir.join("bks_minmax.csv").is_file(), "{}", dir.display());
    }

    #[test]
    fn a_missing_table_is_an_error_not_an_empty_table() {
        let mut args = Cli::parse_from(["mtsp", "set1"]).bench;
        args.instances = std::env::temp_dir().join("mtsp-bench-no-such-folder");
        let err = bench_command(args).unwrap_err();
        assert!(err.contains("bks_minmax.csv"), "{err}");
    }
}
