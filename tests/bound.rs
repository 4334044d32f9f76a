//! The certificate on real instances: the lower bound never exceeds a best-known makespan, and
//! the gap every solution and report carries is measured against it.

use std::path::{Path, PathBuf};

use mtsp::instances::generate::{generate, Layout};
use mtsp::instances::{hehao, tsplib};
use mtsp_solver::{solve, Algorithm, Control, Options, Problem, Progress, Silent, StopSignal};

/// The shipped instances (`instances/`): always there, so this test never skips.
fn instances() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("instances")
}

/// The bound a solve reports, with no pass run: construction only; with `budget` (one
/// iteration), the bound also tries Held and Karp's penalties.
fn bound(problem: &Problem, budget: bool) -> f64 {
    let opts = Options {
        algorithm: Algorithm::Fast,
        max_passes: Some(0),
        iterations: budget.then_some(1),
        ..Options::default()
    };
    let s = solve(problem, &opts, &mut Silent, &StopSignal::new());
    assert!(s.max_cost >= s.lower_bound.unwrap() * (1.0 - 1e-12));
    s.lower_bound.expect("every problem has a bound")
}

#[test]
fn the_bound_never_exceeds_a_best_known_makespan() {
    let dir = instances();
    let csv = std::fs::read_to_string(dir.join("bks_minmax.csv")).unwrap();
    let mut checked = 0;
    let mut above_round_trip = 0;
    let mut raised = 0;
    for line in csv.lines().skip(1) {
        let fields: Vec<&str> = line.splitn(6, ',').collect();
        let (file, salesmen, best) = (fields[2], fields[3], fields[4]);
        let salesmen: usize = salesmen.parse().unwrap();
        let best: f64 = best.parse().unwrap();
        let path = dir.join(file);
        let instance = if file.starts_with("tsplib/") {
            tsplib::read(&path)
        } else {
            hehao::read(&path)
        };
        let problem = instance
            .unwrap_or_else(|e| panic!("{file}: {e}"))
            .to_problem(salesmen)
            .unwrap();
        let lb = bound(&problem, false);
        let penalized = bound(&problem, true);
        // The file prints two decimals, so the value itself may be up to 0.005 above.
        for value in [lb, penalized] {
            assert!(
                value <= best + 0.005,
                "{file} m={salesmen}: bound {value} > best known {best}"
            );
        }
        if penalized > lb * (1.0 + 1e-9) {
            raised += 1;
        }
        let pts = problem.points();
        let round_trip = pts[salesmen..]
            .iter()
            .map(|p| 2.0 * (p[0] - pts[0][0]).hypot(p[1] - pts[0][1]))
            .fold(0.0, f64::max);
        if lb > round_trip * (1.0 + 1e-9) {
            above_round_trip += 1;
        }
        checked += 1;
    }
    assert!(checked >= 90, "{checked} rows");
    // The forest bound is the stronger one on the rows with few salesmen.
    assert!(above_round_trip >= 10, "{above_round_trip} rows");
    // Where routes are long the penalties raise it, and are checked.
    assert!(raised >= 30, "the penalties raised {raised} rows");
}

#[test]
fn every_report_and_the_solution_carry_the_gap_to_the_bound() {
    let problem = generate(Layout::Uniform, 5, 300, 100.0, 4);
    let mut reports: Vec<Progress> = Vec::new();
    let mut observer = |p: &Progress| {
        reports.push(*p);
        Control::Continue
    };
    let s = solve(
        &problem,
        &Options::default(),
        &mut observer,
        &StopSignal::new(),
    );
    let lb = s.lower_bound.unwrap();
    assert!(lb > 0.0);
    assert_eq!(s.gap(), Some((s.max_cost - lb) / lb));
    assert!(s.gap().unwrap() >= 0.0);
    assert!(!reports.is_empty());
    for p in reports.iter().chain(&s.convergence) {
        let gap = p.gap.expect("every report after the bound has a gap");
        assert!((gap - (p.max_cost - lb) / lb).abs() < 1e-12, "{p:?}");
    }
}
