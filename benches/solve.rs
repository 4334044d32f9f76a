//! `cargo bench --bench solve`: the paper's protocol timed in-process, both algorithms.
//!
//! The full tables (peak memory, instance suites, the improvement phase) come from
//! `mtsp bench SUITE`, which runs every case in its own process; this harness is the quick
//! in-process check of solve times. Under `cargo test --all-targets` it solves the smallest case
//! once and checks the solution, quietly.

use std::time::Instant;

use mtsp::instances::generate::{generate, Layout};
use mtsp_solver::check;
use mtsp_solver::StopSignal;
use mtsp_solver::{solve, Algorithm, Options, Silent};

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        let problem = generate(Layout::Uniform, 5, 20, 20.0, 1);
        let s = solve(
            &problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        );
        assert!(check(&problem, &s).is_empty(), "{:?}", check(&problem, &s));
        return;
    }
    let sizes = [(5, 20), (10, 50), (100, 500), (1000, 5000)];
    println!("| agents × tasks | algorithm | median max_cost | median time (s) |");
    println!("|---|---|---|---|");
    for (k, n) in sizes {
        for algorithm in [Algorithm::Paper, Algorithm::Fast] {
            let mut runs: Vec<(f64, f64)> = (1..=3)
                .map(|seed| {
                    let problem = generate(Layout::Uniform, k, n, 20.0, seed);
                    let options = Options {
                        algorithm,
                        seed,
                        ..Options::default()
                    };
                    let started = Instant::now();
                    let s = solve(&problem, &options, &mut Silent, &StopSignal::new());
                    (s.max_cost, started.elapsed().as_secs_f64())
                })
                .collect();
            let max = median(runs.iter().map(|r| r.0).collect());
            runs.sort_by(|a, b| a.1.total_cmp(&b.1));
            println!(
                "| {k} × {n} | {} | {max:.3} | {:.3} |",
                algorithm.as_str(),
                runs[1].1
            );
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
