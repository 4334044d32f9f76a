//! The solution's counters and stop reason mean what their names say, and the progress reports
//! agree with the solution they lead to.

use std::time::Duration;

use mtsp_solver::{solve, Agent, Algorithm, Distance, Options, Phase, Problem, Progress};
use mtsp_solver::{Control, Solution, StopReason, StopSignal, Task};

/// `agents` agents at the origin, tasks on a jittered ring.
fn ring(agents: usize, tasks: usize) -> Problem {
    let agents = (0..agents)
        .map(|i| Agent {
            id: format!("a{i}"),
            depot: [0.0, 0.0],
        })
        .collect();
    let tasks = (0..tasks)
        .map(|i| {
            let a = i as f64 * 2.0 * std::f64::consts::PI / tasks as f64;
            let r = 10.0 + (i * 7 % 5) as f64;
            Task {
                id: format!("t{i}"),
                location: [r * a.cos(), r * a.sin()],
            }
        })
        .collect();
    Problem::new(agents, tasks, Distance::Euclidean).unwrap()
}

/// `agents` agents at scattered depots and `tasks` scattered tasks (a fixed pseudo-random
/// field), where the improvement phase finds new bests.
fn scatter(agents: usize, tasks: usize) -> Problem {
    let mut x = 12345u64;
    let mut next = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 100.0
    };
    let agents = (0..agents)
        .map(|i| Agent {
            id: format!("a{i}"),
            depot: [next(), next()],
        })
        .collect();
    let tasks = (0..tasks)
        .map(|i| Task {
            id: format!("t{i}"),
            location: [next(), next()],
        })
        .collect();
    Problem::new(agents, tasks, Distance::Euclidean).unwrap()
}

/// Solves and returns the solution with every progress report.
fn solve_logged(problem: &Problem, options: &Options) -> (Solution, Vec<Progress>) {
    let mut log = Vec::new();
    let mut observer = |p: &Progress| {
        log.push(*p);
        Control::Continue
    };
    let s = solve(problem, options, &mut observer, &StopSignal::new());
    (s, log)
}

#[test]
fn an_exhausted_iteration_budget_is_its_own_stop_reason() {
    let problem = ring(3, 40);
    let options = Options {
        iterations: Some(300),
        threads: Some(1),
        ..Options::default()
    };
    let s = solve(
        &problem,
        &options,
        &mut mtsp_solver::Silent,
        &StopSignal::new(),
    );
    assert_eq!(s.stop_reason.as_str(), "iterations");
    // Without a budget the passes simply converge.
    let plain = solve(
        &problem,
        &Options::default(),
        &mut mtsp_solver::Silent,
        &StopSignal::new(),
    );
    assert_eq!(plain.stop_reason, StopReason::Converged);
}

#[test]
fn passes_count_what_the_progress_counted() {
    let problem = scatter(6, 150);
    for options in [
        Options::default(),
        Options {
            algorithm: Algorithm::Paper,
            ..Options::default()
        },
        Options {
            iterations: Some(20_000),
            threads: Some(1),
            ..Options::default()
        },
        Options {
            time_limit: Some(Duration::from_millis(30)),
            threads: Some(1),
            ..Options::default()
        },
    ] {
        let (s, log) = solve_logged(&problem, &options);
        if options.iterations.is_some() {
            assert!(log.iter().any(|p| p.phase == Phase::Improve), "{log:?}");
        }
        let last = log.last().expect("reports");
        assert_eq!(last.phase, Phase::Polish);
        let most = log.iter().map(|p| p.pass).max().unwrap();
        assert_eq!(s.passes, most, "{options:?}: {log:?}");
        assert_eq!(last.pass, s.passes, "{options:?}");
        // Counts never go back.
        for w in log.windows(2) {
            assert!(w[1].pass >= w[0].pass, "{options:?}: {w:?}");
            assert!(
                w[1].moves_accepted >= w[0].moves_accepted,
                "{options:?}: {w:?}"
            );
        }
        assert_eq!(last.moves_accepted, s.moves_accepted, "{options:?}");
    }
}

#[test]
fn moves_accepted_counts_only_moves_that_reached_the_plan() {
    // One agent, tasks on a line out and back: the first plan is already optimal, so nothing the
    // improvement phase tries can be kept.
    let agents = vec![Agent {
        id: "a".into(),
        depot: [0.0, 0.0],
    }];
    let tasks = (1..=6)
        .map(|i| Task {
            id: format!("t{i}"),
            location: [i as f64, 0.0],
        })
        .collect();
    let problem = Problem::new(agents, tasks, Distance::Euclidean).unwrap();
    let plain = solve(
        &problem,
        &Options::default(),
        &mut mtsp_solver::Silent,
        &StopSignal::new(),
    );
    let options = Options {
        iterations: Some(5000),
        threads: Some(2),
        ..Options::default()
    };
    let (s, log) = solve_logged(&problem, &options);
    assert_eq!(s.max_cost, plain.max_cost);
    assert_eq!(s.moves_accepted, plain.moves_accepted, "{log:?}");
    // On a problem where the phase does improve, some of its moves count, never more than it
    // ran.
    let spread = scatter(5, 80);
    let passes_only = solve(
        &spread,
        &Options::default(),
        &mut mtsp_solver::Silent,
        &StopSignal::new(),
    );
    let improved = solve(
        &spread,
        &Options {
            iterations: Some(5_000),
            threads: Some(1),
            ..Options::default()
        },
        &mut mtsp_solver::Silent,
        &StopSignal::new(),
    );
    assert!(improved.max_cost < passes_only.max_cost);
    assert!(improved.moves_accepted > passes_only.moves_accepted);
    assert!(improved.moves_accepted <= passes_only.moves_accepted + 5_000);
}
