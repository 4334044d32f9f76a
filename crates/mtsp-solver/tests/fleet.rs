//! Whole solves of random heterogeneous fleets: every new field (starts, ends, open routes,
//! speeds, service times and factors, limits, skills, allowed agents) over every distance kind
//! (plane, sphere, metric and non-metric asymmetric matrices, shortest paths among polygons by
//! both methods), one agent or several, both algorithms: the checker accepts every plan, nothing
//! panics, and the run is deterministic.

use std::sync::Arc;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use mtsp_solver::metric::obstacles::Obstacles;
use mtsp_solver::{check, evaluate, solve, stranded, unservable, Agent, AgentSpec, Algorithm};
use mtsp_solver::{Distance, End, Fault};
use mtsp_solver::{Fleet, Matrix, Options, Place, Problem, ReasonCode, Silent, StopSignal};
use mtsp_solver::{Task, TaskSpec, UnassignedPolicy};

#[derive(Clone, Copy, Debug)]
enum Kind {
    Plane,
    Sphere,
    Metric,
    Hostile,
    /// Shortest paths around `POLYGONS`, exact (even seeds) or on a grid (odd seeds).
    Obstacles,
}

/// The obstacles of `Kind::Obstacles`: a rectangle and a triangle, apart, so free space is
/// connected.
const POLYGONS: [&[[f64; 2]]; 2] = [
    &[[20.0, 20.0], [40.0, 20.0], [40.0, 70.0], [20.0, 70.0]],
    &[[55.0, 10.0], [90.0, 30.0], [65.0, 55.0]],
];

/// Whether `p` lies inside or on one of `POLYGONS` (their edges and vertices too): random
/// points are drawn again until they are outside, so every node is in free space.
fn blocked(p: [f64; 2]) -> bool {
    POLYGONS.iter().any(|poly| {
        let m = poly.len();
        let mut inside = false;
        for i in 0..m {
            let (a, b) = (poly[i], poly[(i + 1) % m]);
            if (a[1] > p[1]) != (b[1] > p[1])
                && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            {
                inside = !inside;
            }
        }
        // A margin keeps points off the boundary, where "inside" is a matter of rounding.
        let near = (0..m).any(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % m]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]))
                .clamp(0.0, 1.0);
            (p[0] - a[0] - t * e[0]).hypot(p[1] - a[1] - t * e[1]) < 1e-6
        });
        inside || near
    })
}

/// A random fleet problem from `seed`: `k` agents, `n` tasks, distances of `kind`.
/// With `replan`, also the re-planning fields: a random starting plan over some of the tasks,
/// locked prefixes the agents may serve, pins and unavailable agents.
fn problem(seed: u64, k: usize, n: usize, kind: Kind, replan: bool) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let point = |rng: &mut ChaCha8Rng| match kind {
        Kind::Sphere => [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
        Kind::Obstacles => loop {
            let p = [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)];
            if !blocked(p) {
                break p;
            }
        },
        _ => [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)],
    };
    let agents: Vec<Agent> = (0..k)
        .map(|g| Agent {
            id: format!("a{g}"),
            depot: point(&mut rng),
        })
        .collect();
    let tasks: Vec<Task> = (0..n)
        .map(|i| Task {
            id: format!("t{i}"),
            location: point(&mut rng),
        })
        .collect();
    let matrix = matches!(kind, Kind::Metric | Kind::Hostile);
    let mut extra: Vec<[f64; 2]> = Vec::new();
    let place = |rng: &mut ChaCha8Rng, extra: &mut Vec<[f64; 2]>| {
        let p = point(rng);
        extra.push(p);
        if matrix {
            Place::Row(k + n + extra.len() - 1)
        } else {
            Place::Point(p)
        }
    };
    let skills = ["camera", "thermal", "gripper"];
    let scale = if matches!(kind, Kind::Sphere) {
        1.0e5
    } else {
        1.0
    };
    let specs: Vec<AgentSpec> = (0..k)
        .map(|_| AgentSpec {
            start: rng.random_bool(0.4).then(|| place(&mut rng, &mut extra)),
            end: match rng.random_range(0..4) {
                0 => End::Open,
                1 => End::At(place(&mut rng, &mut extra)),
                _ => End::Depot,
            },
            speed: [1.0, 1.5, 2.0, 3.0][rng.random_range(0..4)],
            service_factor: [1.0, 0.5, 2.0][rng.random_range(0..3)],
            max_tasks: rng.random_bool(0.3).then(|| rng.random_range(0..6)),
            max_distance: rng
                .random_bool(0.3)
                .then(|| rng.random_range(50.0..400.0) * scale),
            max_duration: rng
                .random_bool(0.3)
                .then(|| rng.random_range(50.0..400.0) * scale),
            skills: skills
                .iter()
                .filter(|_| rng.random_bool(0.6))
                .map(|s| s.to_string())
                .collect(),
            ..AgentSpec::default()
        })
        .collect();
    let task_specs: Vec<TaskSpec> = (0..n)
        .map(|_| TaskSpec {
            service: if rng.random_bool(0.5) {
                rng.random_range(0.0..10.0)
            } else {
                0.0
            },
            skills: skills
                .iter()
                .filter(|_| rng.random_bool(0.15))
                .map(|s| s.to_string())
                .collect(),
            agents: rng
                .random_bool(0.15)
                .then(|| (0..k).filter(|_| rng.random_bool(0.5)).collect()),
            agent: None,
        })
        .collect();
    let distance = match kind {
        Kind::Plane => Distance::Euclidean,
        Kind::Sphere => Distance::Geographic,
        Kind::Obstacles => obstacles((seed % 2 == 1).then_some(2.5)),
        Kind::Metric | Kind::Hostile => {
            let all: Vec<[f64; 2]> = agents
                .iter()
                .map(|a| a.depot)
                .chain(tasks.iter().map(|t| t.location))
                .chain(extra.iter().copied())
                .collect();
            let rows = all
                .iter()
                .enumerate()
                .map(|(a, p)| {
                    all.iter()
                        .enumerate()
                        .map(|(b, q)| match kind {
                            _ if a == b => 0.0,
                            Kind::Metric => (p[0] - q[0]).hypot(p[1] - q[1]),
                            // Asymmetric, non-metric, sometimes zero.
                            _ => [0.0, 1.0, 50.0, 300.0][(a * 7 + b * 3 + seed as usize) % 4],
                        })
                        .collect()
                })
                .collect();
            Distance::Matrix(Arc::new(Matrix::from_rows(rows).unwrap()))
        }
    };
    let mut fleet = Fleet {
        agents: specs,
        tasks: task_specs,
    };
    if replan {
        add_replanning(&mut fleet, &mut rng);
    }
    Problem::with_fleet(agents, tasks, distance, Some(fleet)).expect("a valid fleet problem")
}

fn obstacles(resolution: Option<f64>) -> Distance {
    let polygons = POLYGONS.iter().map(|p| p.to_vec()).collect();
    Distance::Obstacles(Arc::new(Obstacles::new(polygons, resolution).unwrap()))
}

/// Random re-planning fields that validation accepts: routes over a random subset of the
/// tasks, some agents unavailable, locked prefixes of eligible tasks on available agents, and
/// pins to available agents of tasks not locked elsewhere.
fn add_replanning(fleet: &mut Fleet, rng: &mut ChaCha8Rng) {
    let (k, n) = (fleet.agents.len(), fleet.tasks.len());
    let mut routes = vec![Vec::new(); k];
    for t in 0..n {
        if rng.random_bool(0.8) {
            routes[rng.random_range(0..k)].push(t);
        }
    }
    for (g, route) in routes.into_iter().enumerate() {
        let a = &mut fleet.agents[g];
        a.available = k == 1 || rng.random_bool(0.8);
        let eligible = |t: usize, a: &AgentSpec| {
            let spec = &fleet.tasks[t];
            spec.agents.as_ref().is_none_or(|l| l.contains(&g))
                && spec.skills.iter().all(|s| a.skills.contains(s))
        };
        let limit = if a.available {
            rng.random_range(0..3)
        } else {
            0
        };
        a.locked = route
            .iter()
            .take(limit)
            .take_while(|&&t| eligible(t, a))
            .count();
        if rng.random_bool(0.9) {
            a.route = Some(route);
        } else {
            a.locked = 0;
        }
    }
    let locked_on: Vec<Option<usize>> = (0..n)
        .map(|t| (0..k).find(|&g| fleet.agents[g].locked_prefix().contains(&t)))
        .collect();
    for (spec, on) in fleet.tasks.iter_mut().zip(locked_on) {
        if rng.random_bool(0.15) {
            let g = on.unwrap_or_else(|| rng.random_range(0..k));
            if fleet.agents[g].available {
                spec.agent = Some(g);
            }
        }
    }
}

fn options(algorithm: Algorithm, budget: u8, seed: u64) -> Options {
    Options {
        algorithm,
        seed,
        threads: Some(1),
        iterations: (budget == 1).then_some(300),
        max_passes: (budget == 2).then_some(1),
        unassigned: UnassignedPolicy::Allow,
        ..Options::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn every_plan_of_a_random_fleet_passes_the_checker(
        seed in 0u64..1_000_000,
        k in 1usize..5,
        n in 1usize..30,
        kind in prop::sample::select(vec![
            Kind::Plane, Kind::Sphere, Kind::Metric, Kind::Hostile, Kind::Obstacles,
        ]),
        paper in any::<bool>(),
        budget in 0u8..3,
        replan in any::<bool>(),
    ) {
        let p = problem(seed, k, n, kind, replan);
        // An agent whose start → end leg alone breaks its limits makes the problem infeasible:
        // the service refuses it, so there is no plan to check.
        prop_assume!(stranded(&p).is_empty());
        let algorithm = if paper { Algorithm::Paper } else { Algorithm::Fast };
        let o = options(algorithm, budget, seed);
        let s = solve(&p, &o, &mut Silent, &StopSignal::new());
        let faults = check(&p, &s);
        prop_assert!(faults.is_empty(), "{kind:?} k={k} n={n}: {faults:?}");
        prop_assert_eq!(s.routes.len(), k);
        if matches!(kind, Kind::Obstacles) {
            // Every agent that moves has waypoints; one that stays has none.
            for r in &s.routes {
                let moves = r.detail.as_ref().is_some_and(|d| d.distance > 0.0);
                prop_assert_eq!(moves, !r.path.is_empty(), "{:?}", r);
            }
        }
        // Every task left out says why; a task provably unservable is never `no_room`.
        let refused = unservable(&p);
        for u in &s.unassigned {
            prop_assert!(!u.reasons.is_empty());
            let at = format!("/tasks/{}", u.task);
            let provable = refused.iter().any(|f| {
                let p = f.path.pointer();
                p == at || p.starts_with(&format!("{at}/"))
            });
            if provable {
                prop_assert!(u.reasons.iter().all(|r| r.code != ReasonCode::NoRoom));
            }
        }
        // Every provably unservable task is left out.
        prop_assert!(s.unassigned.len() >= refused.len());
        let again = solve(&p, &o, &mut Silent, &StopSignal::new());
        prop_assert_eq!(&again.routes, &s.routes);
        prop_assert_eq!(&again.unassigned, &s.unassigned);
        // From a warm start that keeps every rule and serves every task, the plan is never
        // worse, and the reported start is that plan measured.
        if let Some(f) = p.fleet().filter(|f| f.is_warm()) {
            // The start as reported: the available agents' routes (an agent out keeps none).
            let start: Vec<Vec<usize>> = f
                .agents
                .iter()
                .map(|a| match a.available {
                    true => a.route.clone().unwrap_or_default(),
                    false => Vec::new(),
                })
                .collect();
            let given = evaluate(&p, &start);
            let warm = s.warm_start.expect("a warm start reports its costs");
            prop_assert!((warm.max_cost - given.solution.max_cost).abs() <= 1e-9 * warm.max_cost.max(1.0));
            if given.violations.is_empty() {
                prop_assert!(s.unassigned.is_empty());
                prop_assert!(
                    s.max_cost <= warm.max_cost * (1.0 + 1e-12)
                        && (s.max_cost < warm.max_cost || s.total_cost <= warm.total_cost * (1.0 + 1e-12)),
                    "warm {warm:?} → {} {}", s.max_cost, s.total_cost
                );
            }
            prop_assert!(s.changes.is_some());
        }
    }
}

#[test]
fn the_design_example_splits_the_poles_by_speed_and_service_factor() {
    // FLEETS.md §3: uav-1 takes pole-18, the slower uav-2 pole-17 (its factor halves the 90 s).
    let agents = vec![
        Agent {
            id: "uav-1".into(),
            depot: [0.0, 0.0],
        },
        Agent {
            id: "uav-2".into(),
            depot: [0.0, 0.0],
        },
        Agent {
            id: "ugv-1".into(),
            depot: [500.0, 500.0],
        },
    ];
    let tasks = vec![
        Task {
            id: "pole-17".into(),
            location: [1200.0, 400.0],
        },
        Task {
            id: "pole-18".into(),
            location: [1300.0, 800.0],
        },
    ];
    let fleet = Fleet {
        agents: vec![
            AgentSpec {
                speed: 15.0,
                ..AgentSpec::default()
            },
            AgentSpec {
                speed: 10.0,
                service_factor: 0.5,
                ..AgentSpec::default()
            },
            AgentSpec {
                speed: 1.5,
                ..AgentSpec::default()
            },
        ],
        tasks: vec![
            TaskSpec {
                service: 90.0,
                ..TaskSpec::default()
            },
            TaskSpec {
                service: 45.0,
                ..TaskSpec::default()
            },
        ],
    };
    let p = Problem::with_fleet(agents, tasks, Distance::Euclidean, Some(fleet)).unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert!(check(&p, &s).is_empty(), "{:?}", check(&p, &s));
    assert_eq!(s.routes[0].tasks, vec![1]);
    assert_eq!(s.routes[1].tasks, vec![0]);
    assert!(s.routes[2].tasks.is_empty());
    let d17 = 2.0 * 1200.0f64.hypot(400.0);
    let d18 = 2.0 * 1300.0f64.hypot(800.0);
    assert!((s.routes[0].cost - (d18 / 15.0 + 45.0)).abs() < 1e-9);
    assert!((s.routes[1].cost - (d17 / 10.0 + 45.0)).abs() < 1e-9);
    assert!((s.max_cost - s.routes[1].cost).abs() < 1e-12);
    let detail = s.routes[1].detail.as_ref().unwrap();
    assert!((detail.schedule[0].arrival - d17 / 20.0).abs() < 1e-9);
    assert!((detail.schedule[0].departure - detail.schedule[0].arrival - 45.0).abs() < 1e-9);
    assert!(s.lower_bound.unwrap() <= s.max_cost);
}

#[test]
fn an_idle_agent_with_separate_ends_still_flies_home_and_an_open_one_costs_nothing() {
    let agents = vec![
        Agent {
            id: "a".into(),
            depot: [0.0, 0.0],
        },
        Agent {
            id: "b".into(),
            depot: [100.0, 0.0],
        },
        Agent {
            id: "c".into(),
            depot: [200.0, 0.0],
        },
    ];
    let tasks = vec![Task {
        id: "t".into(),
        location: [1.0, 0.0],
    }];
    let fleet = Fleet {
        agents: vec![
            AgentSpec::default(),
            AgentSpec {
                start: Some(Place::Point([100.0, 30.0])),
                speed: 2.0,
                ..AgentSpec::default()
            },
            AgentSpec {
                start: Some(Place::Point([200.0, 30.0])),
                end: End::Open,
                ..AgentSpec::default()
            },
        ],
        tasks: vec![TaskSpec::default()],
    };
    let p = Problem::with_fleet(agents, tasks, Distance::Euclidean, Some(fleet)).unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert!(check(&p, &s).is_empty());
    assert_eq!(s.routes[0].tasks, vec![0]);
    assert!(
        (s.routes[1].cost - 15.0).abs() < 1e-12,
        "{}",
        s.routes[1].cost
    );
    assert_eq!(s.routes[2].cost, 0.0);
    // The bound knows b must land: 30 / 2.
    assert!(s.lower_bound.unwrap() >= 15.0 - 1e-12);
}

#[test]
fn limits_leave_out_what_cannot_fit_with_the_provable_reason() {
    let agents = vec![Agent {
        id: "a".into(),
        depot: [0.0, 0.0],
    }];
    let tasks = vec![
        Task {
            id: "near".into(),
            location: [1.0, 0.0],
        },
        Task {
            id: "far".into(),
            location: [100.0, 0.0],
        },
        Task {
            id: "near2".into(),
            location: [0.0, 1.0],
        },
    ];
    let fleet = Fleet {
        agents: vec![AgentSpec {
            max_distance: Some(10.0),
            max_tasks: Some(1),
            ..AgentSpec::default()
        }],
        tasks: vec![TaskSpec::default(); 3],
    };
    let p = Problem::with_fleet(agents, tasks, Distance::Euclidean, Some(fleet)).unwrap();
    let refused = unservable(&p);
    assert_eq!(refused.len(), 1);
    assert_eq!(refused[0].path.pointer(), "/tasks/1");
    let o = Options {
        unassigned: UnassignedPolicy::Allow,
        ..Options::default()
    };
    let s = solve(&p, &o, &mut Silent, &StopSignal::new());
    assert!(check(&p, &s).is_empty());
    assert_eq!(s.routes[0].tasks.len(), 1);
    let left: Vec<(usize, ReasonCode)> = s
        .unassigned
        .iter()
        .map(|u| (u.task, u.reasons[0].code))
        .collect();
    assert!(left.contains(&(1, ReasonCode::MaxDistance)), "{left:?}");
    assert_eq!(left.len(), 2);
    assert!(left.iter().any(|&(_, c)| c == ReasonCode::NoRoom));
    // Not every servable task is served, so no bound is claimed for this plan.
    assert_eq!(s.lower_bound, None);
}

#[test]
fn the_checker_catches_broken_limits_skills_schedules_and_splits() {
    let agents = agents_at(&[("a", [0.0, 0.0]), ("b", [10.0, 0.0])]);
    let tasks = tasks_at(&[("x", [1.0, 0.0]), ("y", [9.0, 0.0])]);
    let fleet = Fleet {
        agents: vec![
            AgentSpec {
                max_tasks: Some(1),
                skills: vec!["grip".into()],
                ..AgentSpec::default()
            },
            AgentSpec {
                speed: 2.0,
                ..AgentSpec::default()
            },
        ],
        tasks: vec![
            TaskSpec {
                skills: vec!["grip".into()],
                service: 3.0,
                ..TaskSpec::default()
            },
            TaskSpec::default(),
        ],
    };
    let p = Problem::with_fleet(agents, tasks, Distance::Euclidean, Some(fleet)).unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert!(check(&p, &s).is_empty(), "{:?}", check(&p, &s));
    assert_eq!(s.routes[0].tasks, vec![0]);
    // Both tasks on agent a: max_tasks broken (the costs are what the checker recomputes).
    let mut bad = s.clone();
    bad.routes[0].tasks = vec![0, 1];
    bad.routes[1].tasks = vec![];
    let faults = check(&p, &bad);
    assert!(
        faults.iter().any(|f| matches!(
            f,
            mtsp_solver::Fault::Limit {
                limit: "max_tasks",
                ..
            }
        )),
        "{faults:?}"
    );
    // Task x on agent b, which lacks the skill.
    let mut bad = s.clone();
    bad.routes.swap(0, 1);
    bad.routes[0].agent = 0;
    bad.routes[1].agent = 1;
    bad.routes[0].tasks = vec![1];
    bad.routes[1].tasks = vec![0];
    let faults = check(&p, &bad);
    assert!(
        faults
            .iter()
            .any(|f| matches!(f, mtsp_solver::Fault::NotEligible { route: 1, task: 0 })),
        "{faults:?}"
    );
    // A wrong arrival time and a wrong split.
    let mut bad = s.clone();
    bad.routes[0].detail.as_mut().unwrap().schedule[0].arrival += 0.5;
    bad.routes[1].detail.as_mut().unwrap().travel_time += 0.5;
    let faults = check(&p, &bad);
    assert!(
        faults
            .iter()
            .any(|f| matches!(f, mtsp_solver::Fault::Schedule { route: 0, stop: 0 })),
        "{faults:?}"
    );
    assert!(
        faults.iter().any(|f| matches!(
            f,
            mtsp_solver::Fault::Detail {
                route: 1,
                field: "travel_time",
                ..
            }
        )),
        "{faults:?}"
    );
    // A task neither served nor listed.
    let mut bad = s.clone();
    bad.routes[1].tasks.clear();
    let faults = check(&p, &bad);
    assert!(
        faults
            .iter()
            .any(|f| matches!(f, mtsp_solver::Fault::Served { task: 1, times: 0 })),
        "{faults:?}"
    );
}

/// One agent at the origin with a task behind the rectangle of `POLYGONS`, and `spec`.
fn behind_the_wall(spec: AgentSpec) -> Result<Problem, Vec<String>> {
    let agents = vec![Agent {
        id: "a".into(),
        depot: [10.0, 45.0],
    }];
    let tasks = vec![Task {
        id: "t".into(),
        location: [50.0, 45.0],
    }];
    let fleet = Fleet {
        agents: vec![spec],
        tasks: vec![TaskSpec::default()],
    };
    Problem::with_fleet(agents, tasks, obstacles(None), Some(fleet))
        .map_err(|e| e.errors.iter().map(|f| f.to_string()).collect())
}

#[test]
fn starts_and_ends_inside_a_polygon_are_refused_like_depots() {
    let wall = Place::Point([30.0, 30.0]);
    let start = behind_the_wall(AgentSpec {
        start: Some(wall),
        ..AgentSpec::default()
    });
    let inside = "inside the obstacle /distance/polygons/0";
    assert_eq!(start.unwrap_err(), [format!("agents[0].start: {inside}")]);
    let end = behind_the_wall(AgentSpec {
        end: End::At(wall),
        speed: 2.0,
        ..AgentSpec::default()
    });
    assert_eq!(end.unwrap_err(), [format!("agents[0].end: {inside}")]);
    // Outside, every fleet field is taken.
    let fine = behind_the_wall(AgentSpec {
        start: Some(Place::Point([10.0, 10.0])),
        end: End::Open,
        speed: 2.0,
        max_distance: Some(500.0),
        ..AgentSpec::default()
    });
    assert!(fine.is_ok(), "{fine:?}");
}

#[test]
fn a_fleet_obstacle_route_flies_around_the_wall_and_the_checker_catches_a_shortcut() {
    let start = [10.0, 10.0];
    let p = behind_the_wall(AgentSpec {
        start: Some(Place::Point(start)),
        end: End::At(Place::Point([60.0, 80.0])),
        speed: 2.0,
        ..AgentSpec::default()
    })
    .unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert_eq!(check(&p, &s), Vec::<Fault>::new());
    let route = &s.routes[0];
    assert_eq!(route.path.first(), Some(&start));
    assert_eq!(route.path.last(), Some(&[60.0, 80.0]));
    assert!(route.path.contains(&[50.0, 45.0]));
    let walked: f64 = route
        .path
        .windows(2)
        .map(|w| (w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]))
        .sum();
    let detail = route.detail.as_ref().unwrap();
    assert!((detail.distance - walked).abs() < 1e-9, "{route:?}");
    assert!((route.cost - walked / 2.0).abs() < 1e-9);
    // Straight through the rectangle, costs recomputed to match: only the crossing is wrong.
    let mut bad = s.clone();
    let line = [start, [50.0, 45.0], [60.0, 80.0]];
    let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let (first, second) = (d(line[0], line[1]), d(line[1], line[2]));
    let r = &mut bad.routes[0];
    r.path = line.to_vec();
    let detail = r.detail.as_mut().unwrap();
    detail.distance = first + second;
    detail.travel_time = detail.distance / 2.0;
    detail.schedule[0].arrival = first / 2.0;
    detail.schedule[0].departure = first / 2.0;
    r.cost = detail.travel_time;
    bad.max_cost = r.cost;
    bad.total_cost = r.cost;
    let faults = check(&p, &bad);
    assert!(
        matches!(
            faults[..],
            [Fault::Crosses {
                route: 0,
                obstacle: 0,
                ..
            }]
        ),
        "{faults:?}"
    );
    // The path must end at the agent's end, not its depot.
    let mut bad = s.clone();
    bad.routes[0].path.push([10.0, 45.0]);
    assert!(check(&p, &bad).contains(&Fault::PathEnds { route: 0 }));
}

#[test]
fn open_and_idle_fleet_obstacle_routes_have_the_paths_they_fly() {
    // Agent 0 serves the task and ends there (open); agent 1 is idle but must land elsewhere;
    // agent 2 is idle at home; agent 3 is unavailable.
    let agents: Vec<Agent> = [[10.0, 45.0], [10.0, 80.0], [5.0, 5.0], [95.0, 95.0]]
        .into_iter()
        .enumerate()
        .map(|(g, depot)| Agent {
            id: format!("a{g}"),
            depot,
        })
        .collect();
    let tasks = vec![Task {
        id: "t".into(),
        location: [50.0, 45.0],
    }];
    let fleet = Fleet {
        agents: vec![
            AgentSpec {
                end: End::Open,
                ..AgentSpec::default()
            },
            AgentSpec {
                end: End::At(Place::Point([30.0, 10.0])),
                ..AgentSpec::default()
            },
            AgentSpec::default(),
            AgentSpec {
                available: false,
                ..AgentSpec::default()
            },
        ],
        tasks: vec![TaskSpec {
            agent: Some(0),
            ..TaskSpec::default()
        }],
    };
    let p = Problem::with_fleet(agents, tasks, obstacles(Some(1.0)), Some(fleet)).unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert_eq!(check(&p, &s), Vec::<Fault>::new());
    assert_eq!(s.routes[0].path.first(), Some(&[10.0, 45.0]));
    assert_eq!(s.routes[0].path.last(), Some(&[50.0, 45.0]));
    assert_eq!(s.routes[1].path.first(), Some(&[10.0, 80.0]));
    assert_eq!(s.routes[1].path.last(), Some(&[30.0, 10.0]));
    assert!(s.routes[1].path.len() > 2, "around the rectangle");
    assert!(s.routes[2].path.is_empty() && s.routes[3].path.is_empty());
    // An open route with a way home, or an idle one without its landing, is wrong.
    let mut bad = s.clone();
    bad.routes[0].path.push([10.0, 45.0]);
    assert!(check(&p, &bad).contains(&Fault::PathEnds { route: 0 }));
    let mut bad = s.clone();
    bad.routes[1].path.clear();
    assert!(check(&p, &bad).contains(&Fault::PathEnds { route: 1 }));
    // Evaluating the solver's plan measures it the same way.
    let plan: Vec<Vec<usize>> = s.routes.iter().map(|r| r.tasks.clone()).collect();
    let e = evaluate(&p, &plan);
    assert!(e.violations.is_empty(), "{:?}", e.violations);
    assert_eq!(check(&p, &e.solution), Vec::<Fault>::new());
}

#[test]
fn a_stop_during_a_fleet_obstacle_table_still_returns_a_valid_plan() {
    for seed in [7, 8] {
        let p = problem(seed, 3, 20, Kind::Obstacles, true);
        let mut phases = Vec::new();
        let mut observer = |pr: &mtsp_solver::Progress| {
            phases.push(pr.phase);
            mtsp_solver::Control::Stop
        };
        let s = solve(&p, &Options::default(), &mut observer, &StopSignal::new());
        assert_eq!(s.stop_reason, mtsp_solver::StopReason::Cancelled);
        assert!(phases.iter().all(|&f| f == mtsp_solver::Phase::Distances));
        assert_eq!(check(&p, &s), Vec::<Fault>::new());
        // Only the locked tasks are served; every other task is left out.
        let fleet = p.fleet().unwrap();
        for (r, a) in s.routes.iter().zip(&fleet.agents) {
            assert_eq!(r.tasks, a.locked_prefix());
        }
        let locked: usize = fleet.agents.iter().map(|a| a.locked_prefix().len()).sum();
        assert_eq!(s.unassigned.len(), 20 - locked);
    }
}

#[test]
fn a_start_or_end_walled_off_from_the_rest_is_refused() {
    // A ring of four overlapping bars around (5, 5).
    let bar = |x0: f64, y0: f64, x1: f64, y1: f64| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    let ring = vec![
        bar(2.0, 2.0, 8.0, 3.0),
        bar(7.0, 2.0, 8.0, 8.0),
        bar(2.0, 7.0, 8.0, 8.0),
        bar(2.0, 2.0, 3.0, 8.0),
    ];
    let o = Distance::Obstacles(Arc::new(Obstacles::new(ring, None).unwrap()));
    let agents = vec![Agent {
        id: "a".into(),
        depot: [0.0, 0.0],
    }];
    let tasks = vec![Task {
        id: "t".into(),
        location: [10.0, 10.0],
    }];
    let fleet = Fleet {
        agents: vec![AgentSpec {
            end: End::At(Place::Point([5.0, 5.0])),
            ..AgentSpec::default()
        }],
        tasks: vec![TaskSpec::default()],
    };
    let err = Problem::with_fleet(agents, tasks, o, Some(fleet)).unwrap_err();
    let found: Vec<String> = err.errors.iter().map(|f| f.to_string()).collect();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].starts_with("agents[0].end: unreachable"),
        "{found:?}"
    );
}

#[test]
fn a_far_start_counts_in_the_grid_size() {
    // Without the start, the grid over the map is small; with it, it would be enormous.
    let agents = vec![Agent {
        id: "a".into(),
        depot: [10.0, 45.0],
    }];
    let tasks = vec![Task {
        id: "t".into(),
        location: [50.0, 45.0],
    }];
    let fleet = Fleet {
        agents: vec![AgentSpec {
            start: Some(Place::Point([1.0e6, 1.0e6])),
            ..AgentSpec::default()
        }],
        tasks: vec![TaskSpec::default()],
    };
    let err = Problem::with_fleet(agents, tasks, obstacles(Some(1.0)), Some(fleet)).unwrap_err();
    let found: Vec<String> = err.errors.iter().map(|f| f.to_string()).collect();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].starts_with("distance.resolution: the grid would have"),
        "{found:?}"
    );
}

#[test]
fn routes_at_their_task_limit_trade_tasks_by_a_swap() {
    // Each agent may serve one task and starts with the one beside the other's depot: no
    // relocation fits a limit, only an exchange helps.
    let agents = agents_at(&[("a", [0.0, 0.0]), ("b", [10.0, 0.0])]);
    let tasks = tasks_at(&[("near-b", [9.0, 0.0]), ("near-a", [1.0, 0.0])]);
    let spec = |route: usize| AgentSpec {
        max_tasks: Some(1),
        route: Some(vec![route]),
        ..AgentSpec::default()
    };
    let fleet = Fleet {
        agents: vec![spec(0), spec(1)],
        tasks: vec![TaskSpec::default(); 2],
    };
    let p = Problem::with_fleet(agents, tasks, Distance::Euclidean, Some(fleet)).unwrap();
    let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
    assert!(check(&p, &s).is_empty());
    assert_eq!(s.routes[0].tasks, vec![1]);
    assert_eq!(s.routes[1].tasks, vec![0]);
    assert!((s.max_cost - 2.0).abs() < 1e-9);
    assert_eq!(s.warm_start.map(|w| w.max_cost), Some(18.0));
}

/// Agents with these ids at these depots.
fn agents_at(places: &[(&str, [f64; 2])]) -> Vec<Agent> {
    places
        .iter()
        .map(|&(id, depot)| Agent {
            id: id.into(),
            depot,
        })
        .collect()
}

/// Tasks with these ids at these locations.
fn tasks_at(places: &[(&str, [f64; 2])]) -> Vec<Task> {
    places
        .iter()
        .map(|&(id, location)| Task {
            id: id.into(),
            location,
        })
        .collect()
}
