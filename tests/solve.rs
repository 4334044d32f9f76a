//! Solver behaviour on whole problems: validity, determinism, stopping, the lexicographic rule,
//! the improvement phase, the readers, and the solver's independence from the service stack.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;

use mtsp::instances::generate::{generate, Layout};
use mtsp::instances::{hehao, tsplib};
use mtsp_solver::check;
use mtsp_solver::Distance;
use mtsp_solver::Problem;
use mtsp_solver::{solve, Agent, Algorithm, Matrix, Options, Silent, Task};
use mtsp_solver::{Control, Observer, Progress, StopReason, StopSignal};
use mtsp_solver::{Route, Solution};

fn options(algorithm: Algorithm, seed: u64) -> Options {
    Options {
        algorithm,
        seed,
        ..Options::default()
    }
}

fn run(problem: &Problem, options: &Options) -> mtsp_solver::Solution {
    solve(problem, options, &mut Silent, &StopSignal::new())
}

fn small_problem() -> impl Strategy<Value = (usize, usize, u64, u8)> {
    (1usize..8, 1usize..40, 0u64..1000, 0u8..3)
}

fn layout(code: u8) -> Layout {
    [Layout::Uniform, Layout::Clustered, Layout::SingleDepot][code as usize]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn solutions_are_valid_and_the_checker_agrees_with_the_costs((k, n, seed, l) in small_problem()) {
        let problem = generate(layout(l), k, n, 100.0, seed);
        for algorithm in [Algorithm::Paper, Algorithm::Fast] {
            let s = run(&problem, &options(algorithm, seed));
            let errors = check(&problem, &s);
            prop_assert!(errors.is_empty(), "{:?}: {:?}", algorithm, errors);
            prop_assert_eq!(s.routes.len(), k);
            prop_assert_eq!(s.stop_reason, StopReason::Converged);
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_solution((k, n, seed, l) in small_problem()) {
        let problem = generate(layout(l), k, n, 100.0, seed);
        for algorithm in [Algorithm::Paper, Algorithm::Fast] {
            let a = run(&problem, &options(algorithm, seed));
            let b = run(&problem, &options(algorithm, seed));
            prop_assert_eq!(&a.routes, &b.routes);
        }
        let budget = Options { iterations: Some(2000), threads: Some(2), ..options(Algorithm::Fast, seed) };
        let a = run(&problem, &budget);
        let b = run(&problem, &budget);
        prop_assert_eq!(&a.routes, &b.routes);
    }

    #[test]
    fn the_improvement_phase_never_returns_worse_than_its_start((k, n, seed, l) in small_problem()) {
        let problem = generate(layout(l), k, n, 100.0, seed);
        let plain = run(&problem, &options(Algorithm::Fast, seed));
        let improved = run(&problem, &Options { iterations: Some(3000), ..options(Algorithm::Fast, seed) });
        prop_assert!(check(&problem, &improved).is_empty());
        prop_assert!(improved.max_cost <= plain.max_cost * (1.0 + 1e-9),
            "improved {} plain {}", improved.max_cost, plain.max_cost);
    }
}

/// Found by the property test above on a machine with several cores: with more than one
/// improvement worker, the improved plan polished worse than the plain plan did.
#[test]
fn the_improvement_phase_is_no_worse_than_its_start_with_several_workers() {
    let problem = generate(Layout::Clustered, 3, 24, 100.0, 937);
    let plain = run(&problem, &options(Algorithm::Fast, 937));
    for threads in [1, 2, 4] {
        let improved = run(
            &problem,
            &Options {
                iterations: Some(3000),
                threads: Some(threads),
                ..options(Algorithm::Fast, 937)
            },
        );
        assert!(check(&problem, &improved).is_empty());
        assert!(
            improved.max_cost <= plain.max_cost * (1.0 + 1e-9),
            "{threads} threads: improved {} plain {}",
            improved.max_cost,
            plain.max_cost
        );
    }
}

#[test]
fn asymmetric_matrix_problems_solve_validly() {
    let k = 3;
    let n = 25;
    let nodes = k + n;
    let rows: Vec<Vec<f64>> = (0..nodes)
        .map(|a| {
            (0..nodes)
                .map(|b| {
                    if a == b {
                        0.0
                    } else {
                        1.0 + ((a * 31 + b * 17) % 23) as f64
                    }
                })
                .collect()
        })
        .collect();
    let agents = (0..k)
        .map(|i| Agent {
            id: format!("a{i}"),
            depot: [0.0, 0.0],
        })
        .collect();
    let tasks = (0..n)
        .map(|i| Task {
            id: format!("t{i}"),
            location: [i as f64, (i * 7 % 5) as f64],
        })
        .collect();
    let matrix = Distance::Matrix(std::sync::Arc::new(Matrix::from_rows(rows).unwrap()));
    let problem = Problem::new(agents, tasks, matrix).unwrap();
    for algorithm in [Algorithm::Paper, Algorithm::Fast] {
        let s = run(
            &problem,
            &Options {
                iterations: Some(500),
                ..options(algorithm, 3)
            },
        );
        assert!(check(&problem, &s).is_empty(), "{:?}", check(&problem, &s));
    }
}

#[test]
fn geographic_problems_solve_and_the_checker_recomputes_their_metres() {
    // Depots and tasks around the antimeridian (Fiji, Samoa, Tonga): longitudes near ±180.
    let mut agents = Vec::new();
    for (i, lon) in [178.4, -171.8, -175.2].iter().enumerate() {
        agents.push(Agent {
            id: format!("a{i}"),
            depot: [*lon, -15.0 - i as f64],
        });
    }
    let tasks: Vec<Task> = (0..120)
        .map(|i| {
            let f = i as f64;
            let lon = 176.0 + (f * 7.3) % 14.0; // 176 .. 190, wrapped below
            let lon = if lon > 180.0 { lon - 360.0 } else { lon };
            Task {
                id: format!("t{i}"),
                location: [lon, -12.0 - (f * 3.7) % 10.0],
            }
        })
        .collect();
    let problem = Problem::new(agents, tasks, Distance::Geographic).unwrap();
    for algorithm in [Algorithm::Paper, Algorithm::Fast] {
        let s = run(
            &problem,
            &Options {
                iterations: Some(2000),
                ..options(algorithm, 2)
            },
        );
        assert!(check(&problem, &s).is_empty(), "{:?}", check(&problem, &s));
        // Metres: a few thousand kilometres at most over this patch of ocean.
        assert!(
            s.max_cost > 100_000.0 && s.max_cost < 20_000_000.0,
            "{}",
            s.max_cost
        );
        let lb = s
            .lower_bound
            .expect("great circles obey the triangle inequality");
        assert!(s.max_cost >= lb * (1.0 - 1e-12));
    }
}

#[test]
fn fewer_tasks_than_agents_leaves_the_rest_idle() {
    let problem = generate(Layout::Uniform, 10, 3, 100.0, 5);
    let s = run(&problem, &options(Algorithm::Fast, 1));
    assert!(check(&problem, &s).is_empty());
    assert!(s.routes.iter().filter(|r| r.tasks.is_empty()).count() >= 7);
    assert!(s
        .routes
        .iter()
        .filter(|r| r.tasks.is_empty())
        .all(|r| r.cost == 0.0));
}

#[test]
fn a_makespan_at_the_lower_bound_ends_the_improvement_phase_early() {
    // mTSPLib eil51 with 7 salesmen: its optimum is the lower bound, which the search reaches
    // within a second or two; a 60 s budget must not be spent once the total stops falling.
    let dir = instances();
    let problem = tsplib::read(&dir.join("tsplib/eil51.tsp"))
        .expect("eil51 reads")
        .to_problem(7)
        .expect("a valid problem");
    let opts = Options {
        time_limit: Some(Duration::from_secs(60)),
        ..options(Algorithm::Fast, 1)
    };
    let s = run(&problem, &opts);
    assert!(check(&problem, &s).is_empty());
    let lb = s.lower_bound.expect("Euclidean problems have a bound");
    assert_eq!(s.stop_reason, StopReason::LowerBound);
    assert!(s.max_cost <= lb * (1.0 + 1e-9), "{} vs {lb}", s.max_cost);
    assert!(s.elapsed < Duration::from_secs(30), "{:?}", s.elapsed);
}

/// How soon a stop must end a solve: the cut-off (100 ms) plus building the solution, with
/// room for a machine busy with other work (a CI box running builds beside the tests took
/// 2.2 s here). Unstopped, each of these solves runs for a minute or more (its time limit, or
/// the paper's first 2-opt over 6000 tasks, measured above 120 s), so a stop that is ignored
/// still fails.
const PROMPT: Duration = Duration::from_secs(5);

#[test]
fn a_stop_requested_mid_run_returns_a_valid_best_so_far_quickly() {
    let problem = generate(Layout::Uniform, 200, 20_000, 100.0, 1);
    for algorithm in [Algorithm::Paper, Algorithm::Fast] {
        let stop = StopSignal::new();
        let trigger = stop.clone();
        let mut requested: Option<Instant> = None;
        let mut observer = |p: &Progress| {
            let searching = p.phase == mtsp_solver::Phase::Search;
            if searching && p.elapsed > Duration::from_millis(300) && requested.is_none() {
                requested = Some(Instant::now());
                trigger.stop();
            }
            Control::Continue
        };
        let opts = Options {
            time_limit: Some(Duration::from_secs(120)),
            ..options(algorithm, 1)
        };
        let s = solve(&problem, &opts, &mut observer, &stop);
        let waited = requested
            .expect("the solve reported from inside a pass")
            .elapsed();
        assert_eq!(s.stop_reason, StopReason::Cancelled, "{algorithm:?}");
        assert!(check(&problem, &s).is_empty());
        assert!(waited < PROMPT, "{algorithm:?} took {waited:?}");
    }
}

#[test]
fn a_stop_while_paper_routes_long_clusters_is_prompt() {
    // 10 agents × 6000 tasks: each first 2-opt runs for many seconds if nothing stops it.
    let problem = generate(Layout::Uniform, 10, 6000, 100.0, 3);
    let stop = StopSignal::new();
    let trigger = stop.clone();
    let requested = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        trigger.stop();
        Instant::now()
    });
    let s = solve(&problem, &options(Algorithm::Paper, 1), &mut Silent, &stop);
    let waited = requested.join().unwrap().elapsed();
    assert_eq!(s.stop_reason, StopReason::Cancelled);
    assert!(check(&problem, &s).is_empty());
    assert!(waited < PROMPT, "took {waited:?}");
}

#[test]
fn a_stop_during_the_improvement_phase_ends_it_promptly_with_a_valid_solution() {
    let problem = generate(Layout::Uniform, 20, 400, 100.0, 2);
    let stop = StopSignal::new();
    let trigger = stop.clone();
    let mut requested: Option<Instant> = None;
    let mut observer = |p: &Progress| {
        if p.phase == mtsp_solver::Phase::Improve && p.pass >= 3 && requested.is_none() {
            requested = Some(Instant::now());
            trigger.stop();
        }
        Control::Continue
    };
    let opts = Options {
        time_limit: Some(Duration::from_secs(60)),
        ..options(Algorithm::Fast, 1)
    };
    let s = solve(&problem, &opts, &mut observer, &stop);
    let waited = requested.expect("the improvement phase reported").elapsed();
    assert_eq!(s.stop_reason, StopReason::Cancelled);
    assert!(check(&problem, &s).is_empty());
    assert!(waited < PROMPT, "took {waited:?}");
}

#[test]
fn progress_is_reported_and_the_best_max_never_rises_in_the_improvement_phase() {
    let problem = generate(Layout::Clustered, 8, 300, 100.0, 4);
    let mut seen: Vec<Progress> = Vec::new();
    let mut observer = |p: &Progress| {
        seen.push(*p);
        Control::Continue
    };
    let opts = Options {
        iterations: Some(20_000),
        ..options(Algorithm::Fast, 1)
    };
    let s = solve(&problem, &opts, &mut observer, &StopSignal::new());
    let improve: Vec<f64> = seen
        .iter()
        .filter(|p| p.phase == mtsp_solver::Phase::Improve)
        .map(|p| p.max_cost)
        .collect();
    assert!(!improve.is_empty());
    assert!(improve.windows(2).all(|w| w[1] <= w[0]), "{improve:?}");
    assert!(s.max_cost <= improve[0] + 1e-9);
    assert!(!s.convergence.is_empty());
}

/// Takes every plan offered, and counts the reports.
#[derive(Default)]
struct Plans {
    reports: usize,
    plans: Vec<Vec<Route>>,
}

impl Observer for Plans {
    fn report(&mut self, _: &Progress) -> Control {
        self.reports += 1;
        Control::Continue
    }

    fn plan(&mut self, routes: &dyn Fn() -> Vec<Route>) {
        self.plans.push(routes());
    }
}

#[test]
fn every_plan_offered_is_a_valid_partition_and_the_last_is_the_solution() {
    for (layout, algorithm) in [
        (Layout::Clustered, Algorithm::Fast),
        (Layout::SingleDepot, Algorithm::Fast),
        (Layout::Uniform, Algorithm::Paper),
    ] {
        let problem = generate(layout, 6, 150, 100.0, 2);
        let mut observer = Plans::default();
        let opts = Options {
            iterations: Some(5_000),
            ..options(algorithm, 1)
        };
        let s = solve(&problem, &opts, &mut observer, &StopSignal::new());
        // Construction, at least one pass, the end; and a report before each plan.
        assert!(observer.plans.len() >= 3, "{algorithm:?}");
        assert!(observer.reports >= observer.plans.len());
        for routes in &observer.plans {
            let plan = Solution {
                max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
                total_cost: routes.iter().map(|r| r.cost).sum(),
                routes: routes.clone(),
                ..s.clone()
            };
            let errors = check(&problem, &plan);
            assert!(errors.is_empty(), "{layout:?} {algorithm:?}: {errors:?}");
        }
        assert_eq!(observer.plans.last(), Some(&s.routes), "{algorithm:?}");
    }
}

/// The benchmark instances the repository ships (instances/README.md): always there, so the
/// tests that read them always run.
fn instances() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("instances")
}

#[test]
fn the_readers_parse_every_shipped_instance() {
    let dir = instances();
    let mut read = 0;
    for entry in std::fs::read_dir(dir.join("tsplib")).unwrap() {
        let path = entry.unwrap().path();
        let inst = tsplib::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(inst.points.len() >= 50, "{}", path.display());
        if inst.points.len() <= 1000 {
            inst.to_problem(3).unwrap();
        }
        read += 1;
    }
    for entry in std::fs::read_dir(dir.join("mils_hehao/instances")).unwrap() {
        let path = entry.unwrap().path();
        let inst = hehao::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(inst.salesmen.unwrap() >= 2);
        read += 1;
    }
    for entry in std::fs::read_dir(dir.join("mils_hehao/certificates")).unwrap() {
        let path = entry.unwrap().path();
        hehao::read_certificate(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        read += 1;
    }
    assert!(read > 100);
}

#[test]
fn every_row_of_the_best_known_table_names_a_shipped_file_that_reads() {
    // `mtsp bench mtsplib|set1|set2` runs these rows; a missing or unreadable file would stop a
    // table halfway.
    let dir = instances();
    let csv = std::fs::read_to_string(dir.join("bks_minmax.csv")).unwrap();
    let mut rows = 0;
    for line in csv.lines().skip(1) {
        let fields: Vec<&str> = line.splitn(6, ',').collect();
        let path = dir.join(fields[2]);
        let salesmen: usize = fields[3].parse().unwrap();
        let inst = match path.extension().and_then(|e| e.to_str()) {
            Some("tsp") => tsplib::read(&path),
            _ => hehao::read(&path),
        }
        .unwrap_or_else(|e| panic!("{line}: {e}"));
        assert!(inst.salesmen.is_none_or(|m| m == salesmen), "{line}");
        assert!(fields[4].parse::<f64>().unwrap() > 0.0, "{line}");
        rows += 1;
    }
    assert!(rows > 80, "{rows} rows");
}

#[test]
fn the_documented_commands_use_files_the_repository_ships() {
    // README and BENCHMARKS used to point at a folder beside the checkout, which a clone lacks.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut named = 0;
    for doc in ["README.md", "BENCHMARKS.md", "instances/README.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        assert!(
            !text.contains("shared/instances"),
            "{doc} points outside the repository"
        );
        for path in text.split(|c: char| c.is_whitespace() || "`()[],".contains(c)) {
            let data = [".tsp", ".txt", ".csv"].iter().any(|e| path.ends_with(e));
            if path.starts_with("instances/") && data {
                assert!(
                    root.join(path).is_file(),
                    "{doc}: {path} is not in the repository"
                );
                named += 1;
            }
        }
    }
    assert!(named >= 2, "{named} instance paths in the docs");
}

#[test]
fn a_mils_certificate_recomputes_to_the_value_it_prints() {
    let dir = instances();
    for name in ["mtsp100_3_0", "kroa200_5_18", "lin318_10_1"] {
        let cert =
            hehao::read_certificate(&dir.join(format!("mils_hehao/certificates/{name}.txt")))
                .unwrap();
        let base = name.rsplit_once('_').unwrap().0;
        let inst = hehao::read(&dir.join(format!("mils_hehao/instances/{base}.txt"))).unwrap();
        let problem = inst.to_problem(cert.routes.len()).unwrap();
        // Node index i (1-based id i + 1) is task i - 1.
        let routes = cert
            .routes
            .iter()
            .enumerate()
            .map(|(a, r)| {
                let tasks: Vec<usize> = r.iter().map(|&i| i - 1).collect();
                mtsp_solver::Route {
                    path: Vec::new(),
                    detail: None,
                    agent: a,
                    tasks,
                    cost: 0.0,
                }
            })
            .collect::<Vec<_>>();
        let pts = problem.points();
        let k = problem.agents().len();
        let mut max = 0.0f64;
        let mut filled = Vec::new();
        for r in routes {
            let mut cost = 0.0;
            let mut at = pts[r.agent];
            for &t in &r.tasks {
                let p = pts[k + t];
                cost += (at[0] - p[0]).hypot(at[1] - p[1]);
                at = p;
            }
            cost += (at[0] - pts[r.agent][0]).hypot(at[1] - pts[r.agent][1]);
            max = max.max(cost);
            filled.push(mtsp_solver::Route { cost, ..r });
        }
        assert!(
            (max - cert.objective).abs() < 0.01,
            "{name}: {max} vs {}",
            cert.objective
        );
        let total = filled.iter().map(|r| r.cost).sum();
        let s = mtsp_solver::Solution {
            routes: filled,
            max_cost: max,
            total_cost: total,
            passes: 0,
            moves_accepted: 0,
            elapsed: Duration::ZERO,
            stop_reason: StopReason::Converged,
            convergence: vec![],
            lower_bound: None,
            unassigned: Vec::new(),
            warm_start: None,
            changes: None,
        };
        assert!(
            check(&problem, &s).is_empty(),
            "{name}: {:?}",
            check(&problem, &s)
        );
    }
}

#[test]
fn exact_obstacle_lengths_never_exceed_the_grid_on_random_polygons() {
    use mtsp::instances::generate::generate_obstacles;
    use mtsp_solver::metric::obstacles::Paths;
    use mtsp_solver::Metric;
    for seed in 1..=3 {
        let exact = generate_obstacles(5, 40, 12, 100.0, None, seed);
        let grid = generate_obstacles(5, 40, 12, 100.0, Some(1.0), seed);
        let (Distance::Obstacles(e), Distance::Obstacles(g)) = (exact.distance(), grid.distance())
        else {
            unreachable!()
        };
        let te = Paths::new(e, exact.points())
            .table(&|| false, &mut |_| false)
            .unwrap();
        let tg = Paths::new(g, grid.points())
            .table(&|| false, &mut |_| false)
            .unwrap();
        for a in 0..exact.nodes() {
            for b in a + 1..exact.nodes() {
                let (de, dg) = (te.dist(a, b), tg.dist(a, b));
                assert!(
                    dg >= de * (1.0 - 1e-12),
                    "seed {seed}, {a}–{b}: {dg} < {de}"
                );
                // Grid paths bend at lattice points, not at the corners: a couple of cells off.
                assert!(dg <= de + 2.0, "seed {seed}, {a}–{b}: {dg} ≫ {de}");
            }
        }
        let s = solve(
            &exact,
            &options(Algorithm::Fast, seed),
            &mut Silent,
            &StopSignal::new(),
        );
        assert_eq!(check(&exact, &s), Vec::new());
    }
}
