//! No solver step may assume an exact metric: whole solves over hostile inputs (non-metric and
//! asymmetric matrices, zero and huge entries, points at the poles and on the antimeridian) all
//! return a plan the checker accepts, under both algorithms and every kind of budget.

use std::sync::Arc;
use std::time::Duration;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use mtsp_solver::{check, solve, Agent, Algorithm, Distance, Matrix, Options, Problem};
use mtsp_solver::{Silent, StopSignal, Task};

fn agents(depots: &[[f64; 2]]) -> Vec<Agent> {
    depots
        .iter()
        .enumerate()
        .map(|(i, &depot)| Agent {
            id: format!("a{i}"),
            depot,
        })
        .collect()
}

fn tasks(locations: &[[f64; 2]]) -> Vec<Task> {
    locations
        .iter()
        .enumerate()
        .map(|(i, &location)| Task {
            id: format!("t{i}"),
            location,
        })
        .collect()
}

/// A matrix problem with `k` agents; the points only label the nodes.
fn matrix_problem(k: usize, rows: Vec<Vec<f64>>) -> Problem {
    let n = rows.len() - k;
    let matrix = Matrix::from_rows(rows).expect("a valid matrix");
    Problem::new(
        agents(&vec![[0.0, 0.0]; k]),
        tasks(&(0..n).map(|i| [i as f64, 1.0]).collect::<Vec<_>>()),
        Distance::Matrix(Arc::new(matrix)),
    )
    .expect("a valid problem")
}

/// The budgets a caller may give: none, an iteration budget, a time limit, a pass limit.
fn budgets() -> Vec<Options> {
    let base = Options {
        threads: Some(1),
        ..Options::default()
    };
    let mut all = Vec::new();
    for algorithm in [Algorithm::Paper, Algorithm::Fast] {
        let base = Options {
            algorithm,
            ..base.clone()
        };
        all.push(base.clone());
        all.push(Options {
            iterations: Some(50),
            ..base.clone()
        });
        all.push(Options {
            time_limit: Some(Duration::from_millis(3)),
            ..base.clone()
        });
        all.push(Options {
            max_passes: Some(1),
            ..base
        });
    }
    all
}

/// Solves `problem` under `options` and returns what the checker finds wrong.
fn faults(problem: &Problem, options: &Options) -> Vec<String> {
    let solution = solve(problem, options, &mut Silent, &StopSignal::new());
    let mut faults: Vec<String> = check(problem, &solution)
        .iter()
        .map(ToString::to_string)
        .collect();
    if solution.routes.len() != problem.agents().len() {
        faults.push(format!("{} routes", solution.routes.len()));
    }
    faults
}

fn assert_valid_under_every_budget(problem: &Problem) {
    for options in budgets() {
        let f = faults(problem, &options);
        assert!(f.is_empty(), "{options:?}: {f:?}");
    }
}

#[test]
fn one_agent_on_an_asymmetric_non_metric_matrix() {
    let problem = matrix_problem(
        1,
        vec![
            vec![0.0, 1.0, 50.0],
            vec![100.0, 0.0, 1.0],
            vec![1.0, 50.0, 0.0],
        ],
    );
    assert_valid_under_every_budget(&problem);
}

#[test]
fn one_agent_on_a_symmetric_non_metric_matrix() {
    let problem = matrix_problem(
        1,
        vec![
            vec![0.0, 10.0, 1.0],
            vec![10.0, 0.0, 1.0],
            vec![1.0, 1.0, 0.0],
        ],
    );
    assert_valid_under_every_budget(&problem);
}

/// Road-like matrices: Euclidean distances each stretched by its own factor in [1, 1.6], so
/// they are asymmetric and break the triangle inequality here and there.
#[test]
fn road_like_matrices_for_one_to_three_agents() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for round in 0..30 {
        let k = 1 + round % 3;
        let n = rng.random_range(2..15);
        let shared = round % 2 == 0;
        let points: Vec<[f64; 2]> = (0..k + n)
            .map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)])
            .collect();
        let place = |i: usize| {
            if shared && i < k {
                points[0]
            } else {
                points[i]
            }
        };
        let rows: Vec<Vec<f64>> = (0..k + n)
            .map(|a| {
                (0..k + n)
                    .map(|b| {
                        let (p, q) = (place(a), place(b));
                        let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                        d * rng.random_range(1.0..1.6)
                    })
                    .collect()
            })
            .collect();
        let problem = matrix_problem(k, rows);
        for options in budgets() {
            let f = faults(&problem, &options);
            assert!(f.is_empty(), "round {round}, {options:?}: {f:?}");
        }
    }
}

/// Rounding near antipodes breaks the triangle inequality of great-circle distances by an ulp.
#[test]
fn one_agent_at_the_pole_with_tasks_on_both_poles_and_the_antimeridian() {
    let problem = Problem::new(
        agents(&[[179.9999, 90.0]]),
        tasks(&[
            [0.0, -90.0],
            [180.0, 89.99999],
            [-180.0, 90.0],
            [179.9999, 0.0],
            [180.0, 0.0],
        ]),
        Distance::Geographic,
    )
    .expect("a valid problem");
    assert_valid_under_every_budget(&problem);
}

/// Kinds of distance the property test draws.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Matrix,
    Geographic,
    Euclidean,
}

/// A matrix entry: mostly small, sometimes zero, sometimes huge.
fn entry() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.0f64..100.0,
        2 => Just(0.0),
        1 => Just(1e12),
        1 => 1e9f64..1e12,
    ]
}

fn longitude() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -180.0f64..=180.0,
        1 => prop::sample::select(vec![-180.0, 180.0, 179.9999, -179.9999, 0.0]),
    ]
}

fn latitude() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -90.0f64..=90.0,
        1 => prop::sample::select(vec![-90.0, 90.0, 89.99999, -89.99999, 0.0]),
    ]
}

/// A place, drawn for the kind: `[longitude, latitude]` on the sphere, otherwise the plane
/// (where matrix problems only use it as a label).
fn place(kind: Kind) -> BoxedStrategy<[f64; 2]> {
    match kind {
        Kind::Geographic => (longitude(), latitude()).prop_map(|(a, b)| [a, b]).boxed(),
        _ => prop_oneof![
            4 => (-1e3f64..1e3, -1e3f64..1e3).prop_map(|(a, b)| [a, b]),
            1 => prop::sample::select(vec![[0.0, 0.0], [1.0, 1.0], [-1e3, 1e3]]),
        ]
        .boxed(),
    }
}

/// A whole problem: `k` agents, shared or separate depots, 1 to 12 tasks (fewer than the
/// agents at times).
fn problem() -> impl Strategy<Value = Problem> {
    let kind = prop_oneof![
        Just(Kind::Matrix),
        Just(Kind::Geographic),
        Just(Kind::Euclidean)
    ];
    (kind, 1usize..=5, 1usize..=12, any::<bool>()).prop_flat_map(|(kind, k, n, shared)| {
        // Shared depots are one place; separate ones may still coincide by chance.
        let depots = if shared { 1 } else { k };
        let places = depots + n;
        (
            prop::collection::vec(place(kind), places),
            prop::collection::vec(entry(), places * places),
        )
            .prop_map(move |(points, cells)| {
                let place_of = |node: usize| {
                    if node < k {
                        node.min(depots - 1)
                    } else {
                        node - k + depots
                    }
                };
                let depot_points: Vec<[f64; 2]> = (0..k).map(|a| points[place_of(a)]).collect();
                let task_points: Vec<[f64; 2]> = (0..n).map(|t| points[depots + t]).collect();
                let distance = match kind {
                    Kind::Euclidean => Distance::Euclidean,
                    Kind::Geographic => Distance::Geographic,
                    Kind::Matrix => {
                        let rows = (0..k + n)
                            .map(|a| {
                                (0..k + n)
                                    .map(|b| {
                                        let (p, q) = (place_of(a), place_of(b));
                                        if p == q {
                                            0.0
                                        } else {
                                            cells[p * places + q]
                                        }
                                    })
                                    .collect()
                            })
                            .collect();
                        Distance::Matrix(Arc::new(Matrix::from_rows(rows).expect("valid")))
                    }
                };
                Problem::new(agents(&depot_points), tasks(&task_points), distance)
                    .expect("a valid problem")
            })
    })
}

/// The options drawn: either algorithm, no budget or a tiny one of each kind.
fn options() -> impl Strategy<Value = Options> {
    let algorithm = prop_oneof![Just(Algorithm::Paper), Just(Algorithm::Fast)];
    let budget = prop_oneof![
        Just((None, None, None)),
        (1u64..200).prop_map(|i| (Some(i), None, None)),
        (1u64..4).prop_map(|ms| (None, Some(Duration::from_millis(ms)), None)),
        (1u32..3).prop_map(|p| (None, None, Some(p))),
    ];
    (algorithm, budget, 1usize..4, any::<u64>()).prop_map(
        |(algorithm, (iterations, time_limit, max_passes), neighbors, seed)| Options {
            algorithm,
            neighbors,
            seed,
            time_limit,
            max_passes,
            iterations,
            threads: Some(1),
            ..Options::default()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_solve_returns_a_plan_the_checker_accepts(problem in problem(), options in options()) {
        let f = faults(&problem, &options);
        prop_assert!(f.is_empty(), "{:?}", f);
    }
}
