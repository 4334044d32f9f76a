//! Warm starts of plain problems (no fleet field but `route` and `available`): the main
//! pipeline starts from the caller's plan. Over every distance kind, one agent or several,
//! shared and separate depots, both algorithms: the checker accepts every plan, an agent out
//! keeps nothing, the result is never worse than a complete start, the reported start is that
//! plan measured, and the changes say what moved.

use std::sync::Arc;

use proptest::prelude::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use mtsp_solver::metric::obstacles::Obstacles;
use mtsp_solver::{check, evaluate, solve, Agent, AgentSpec, Algorithm, Distance, Fleet};
use mtsp_solver::{Matrix, Options, Problem, Silent, StopSignal, Task, TaskSpec};

#[derive(Clone, Copy, Debug)]
enum Kind {
    Plane,
    Sphere,
    Metric,
    Hostile,
    Obstacles,
}

/// A random plain problem: `k` agents (one shared depot when `shared`), `n` tasks.
fn problem(seed: u64, k: usize, n: usize, kind: Kind, shared: bool) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let point = |rng: &mut ChaCha8Rng| loop {
        let p = match kind {
            Kind::Sphere => [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
            _ => [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)],
        };
        // Outside the obstacle square [40, 60]².
        if !matches!(kind, Kind::Obstacles)
            || !(38.0..62.0).contains(&p[0])
            || !(38.0..62.0).contains(&p[1])
        {
            break p;
        }
    };
    let depot = point(&mut rng);
    let agents: Vec<Agent> = (0..k)
        .map(|g| Agent {
            id: format!("a{g}"),
            depot: if shared { depot } else { point(&mut rng) },
        })
        .collect();
    let tasks: Vec<Task> = (0..n)
        .map(|i| Task {
            id: format!("t{i}"),
            location: point(&mut rng),
        })
        .collect();
    let all: Vec<[f64; 2]> = agents
        .iter()
        .map(|a| a.depot)
        .chain(tasks.iter().map(|t| t.location))
        .collect();
    let distance = match kind {
        Kind::Plane => Distance::Euclidean,
        Kind::Sphere => Distance::Geographic,
        Kind::Obstacles => {
            let square = vec![[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]];
            Distance::Obstacles(Arc::new(Obstacles::new(vec![square], None).unwrap()))
        }
        Kind::Metric | Kind::Hostile => {
            let rows = (0..all.len())
                .map(|a| {
                    (0..all.len())
                        .map(|b| match kind {
                            _ if a == b => 0.0,
                            Kind::Metric => (all[a][0] - all[b][0]).hypot(all[a][1] - all[b][1]),
                            _ => [0.0, 1.0, 50.0, 300.0][(a * 7 + b * 3 + seed as usize) % 4],
                        })
                        .collect()
                })
                .collect();
            Distance::Matrix(Arc::new(Matrix::from_rows(rows).unwrap()))
        }
    };
    Problem::new(agents, tasks, distance).expect("a valid problem")
}

/// `p` with a random starting plan over most tasks, and some agents out when `dropout`.
fn warm(p: &Problem, seed: u64, dropout: bool) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let (k, n) = (p.agents().len(), p.tasks().len());
    let mut routes = vec![Vec::new(); k];
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    for t in order {
        if rng.random_bool(0.85) {
            routes[rng.random_range(0..k)].push(t);
        }
    }
    let fleet = Fleet {
        agents: routes
            .into_iter()
            .map(|r| AgentSpec {
                route: Some(r),
                available: !(dropout && k > 1 && rng.random_bool(0.3)),
                ..AgentSpec::default()
            })
            .collect(),
        tasks: vec![TaskSpec::default(); n],
    };
    Problem::with_fleet(
        p.agents().to_vec(),
        p.tasks().to_vec(),
        p.distance().clone(),
        Some(fleet),
    )
    .expect("a valid warm start")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn a_warm_plain_plan_passes_the_checker_and_is_never_worse(
        seed in 0u64..1_000_000,
        k in 1usize..5,
        n in 1usize..30,
        kind in prop::sample::select(vec![Kind::Plane, Kind::Sphere, Kind::Metric, Kind::Hostile, Kind::Obstacles]),
        shared in any::<bool>(),
        paper in any::<bool>(),
        dropout in any::<bool>(),
        iterations in any::<bool>(),
    ) {
        let cold = problem(seed, k, n, kind, shared);
        let p = warm(&cold, seed, dropout);
        let fleet = p.fleet().unwrap();
        prop_assume!(!fleet.needs_search());
        let o = Options {
            algorithm: if paper { Algorithm::Paper } else { Algorithm::Fast },
            seed,
            threads: Some(1),
            iterations: iterations.then_some(200),
            ..Options::default()
        };
        let s = solve(&p, &o, &mut Silent, &StopSignal::new());
        let faults = check(&p, &s);
        prop_assert!(faults.is_empty(), "{kind:?} k={k} n={n}: {faults:?}");
        prop_assert!(s.routes.iter().all(|r| r.detail.is_none()), "today's result form");
        for (g, a) in fleet.agents.iter().enumerate() {
            if !a.available {
                prop_assert!(s.routes[g].tasks.is_empty() && s.routes[g].cost == 0.0);
            }
        }
        // The start as reported is the available agents' routes, measured.
        let start: Vec<Vec<usize>> = fleet
            .agents
            .iter()
            .map(|a| if a.available { a.route.clone().unwrap() } else { Vec::new() })
            .collect();
        let given = evaluate(&p, &start);
        let w = s.warm_start.expect("a warm start reports its costs");
        prop_assert!((w.max_cost - given.solution.max_cost).abs() <= 1e-9 * w.max_cost.max(1.0));
        prop_assert!((w.total_cost - given.solution.total_cost).abs() <= 1e-9 * w.total_cost.max(1.0));
        prop_assert_eq!(w.unrouted, given.violations.iter().filter(|v| v.code.as_str() == "missing").count());
        if w.unrouted == 0 {
            prop_assert!(
                s.max_cost <= w.max_cost * (1.0 + 1e-12)
                    && (s.max_cost < w.max_cost || s.total_cost <= w.total_cost * (1.0 + 1e-12)),
                "{kind:?}: start {w:?}, plan {} {}", s.max_cost, s.total_cost
            );
        }
        // Every task served now but in no available route before is inserted or reassigned.
        let c = s.changes.as_ref().expect("a warm start reports its changes");
        let moved = c.inserted.len() + c.reassigned.len();
        let from_out = fleet
            .agents
            .iter()
            .filter(|a| !a.available)
            .map(|a| a.route.as_ref().unwrap().len())
            .sum::<usize>();
        prop_assert!(moved >= w.unrouted - from_out);
        for r in &c.reassigned {
            prop_assert!(start_route_of(fleet, r.task) == Some(r.from));
            prop_assert!(s.routes[r.to].tasks.contains(&r.task));
        }
        let again = solve(&p, &o, &mut Silent, &StopSignal::new());
        prop_assert_eq!(&again.routes, &s.routes);
    }
}

fn start_route_of(fleet: &Fleet, t: usize) -> Option<usize> {
    fleet
        .agents
        .iter()
        .position(|a| a.route.as_ref().is_some_and(|r| r.contains(&t)))
}

#[test]
fn a_solved_plan_warm_started_again_keeps_its_assignment_and_cost_bound() {
    let cold = problem(7, 4, 40, Kind::Plane, false);
    let o = Options {
        threads: Some(1),
        iterations: Some(300),
        ..Options::default()
    };
    let first = solve(&cold, &o, &mut Silent, &StopSignal::new());
    let routes: Vec<Vec<usize>> = first.routes.iter().map(|r| r.tasks.clone()).collect();
    let p = cold.warm_started(routes).unwrap();
    let second = solve(&p, &o, &mut Silent, &StopSignal::new());
    let w = second.warm_start.unwrap();
    assert!((w.max_cost - first.max_cost).abs() < 1e-9 * first.max_cost);
    assert!(second.max_cost <= first.max_cost * (1.0 + 1e-12));
    let c = second.changes.clone().unwrap();
    assert!(c.inserted.is_empty());
    assert!(check(&p, &second).is_empty());
}
