//! Seeded random problems, so that every benchmark can be rebuilt from a command line.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use std::sync::Arc;

use mtsp_solver::metric::obstacles::geometry::containing;
use mtsp_solver::metric::obstacles::Obstacles;
use mtsp_solver::Distance;
use mtsp_solver::{Agent, AgentSpec, End, Fleet, Place, Problem, Task, TaskSpec};

/// How tasks and depots are spread over the square.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Depots and tasks uniform in the square (the paper's setting).
    Uniform,
    /// Tasks in Gaussian clusters, depots uniform.
    Clustered,
    /// Tasks uniform, every agent at the centre (the single-depot mTSP).
    SingleDepot,
}

/// A problem with `agents` agents and `tasks` tasks in `[0, size]²`; the same arguments always
/// give the same problem. Ids are `a0…` and `t0…`.
pub fn generate(layout: Layout, agents: usize, tasks: usize, size: f64, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let uniform = |rng: &mut ChaCha8Rng| [rng.random::<f64>() * size, rng.random::<f64>() * size];
    let depots: Vec<[f64; 2]> = match layout {
        Layout::SingleDepot => vec![[size / 2.0, size / 2.0]; agents],
        _ => (0..agents).map(|_| uniform(&mut rng)).collect(),
    };
    let locations: Vec<[f64; 2]> = match layout {
        Layout::Clustered => {
            let centres: Vec<[f64; 2]> = (0..(tasks / 50).clamp(1, 64))
                .map(|_| uniform(&mut rng))
                .collect();
            let sigma = size / 25.0;
            (0..tasks)
                .map(|_| {
                    let c = centres[rng.random_range(0..centres.len())];
                    let (gx, gy) = gaussian_pair(&mut rng);
                    [
                        (c[0] + sigma * gx).clamp(0.0, size),
                        (c[1] + sigma * gy).clamp(0.0, size),
                    ]
                })
                .collect()
        }
        _ => (0..tasks).map(|_| uniform(&mut rng)).collect(),
    };
    Problem::at_points(&depots, &locations, Distance::Euclidean)
        .expect("generated problems are valid")
}

/// The multi-depot family of BENCHMARKS.md: every point of `points` (a TSPLIB or He & Hao
/// file's nodes, node 1 included) a task, and `depots` agents, each at its own depot drawn
/// uniformly from the points' bounding box. Random depots rather than node 1 because the
/// literature's multi-depot sets are not public in a form we can check; drawing them from a seed
/// keeps the family rebuildable from a command line. Ids are `d0…` for agents and the node
/// numbers (`1…`) for tasks. The same arguments always give the same problem.
pub fn with_random_depots(points: &[[f64; 2]], depots: usize, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let agents = (0..depots)
        .map(|i| Agent {
            id: format!("d{i}"),
            depot: [
                lo[0] + rng.random::<f64>() * (hi[0] - lo[0]),
                lo[1] + rng.random::<f64>() * (hi[1] - lo[1]),
            ],
        })
        .collect();
    let tasks = points
        .iter()
        .enumerate()
        .map(|(i, &location)| Task {
            id: (i + 1).to_string(),
            location,
        })
        .collect();
    Problem::new(agents, tasks, Distance::Euclidean).expect("points read from a file are valid")
}

/// The speeds a mixed fleet draws from.
pub const MIXED_SPEEDS: [f64; 4] = [1.0, 1.5, 2.0, 3.0];

/// `problem` (a plane problem in `[0, size]²`) with a heterogeneous fleet, the benchmark family
/// of BENCHMARKS.md: speeds drawn from `MIXED_SPEEDS`; a service time per task, uniform in
/// `[0, size / 50]` (up to a fiftieth of crossing the square at speed 1); about a third of the
/// agents ending at a point of their own (a charger) and a quarter with open routes; every
/// agent of speed 2 or more limited to `1.5 × size` of distance, which binds: left alone the
/// search would give the fast agents the longest distances. The others have no limit, so every
/// task stays servable. No skills or service factors, which the PyVRP comparison cannot model.
/// The same arguments always give the same problem.
pub fn mixed_fleet(problem: Problem, size: f64, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_f1ee_7000_0000);
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let agents: Vec<AgentSpec> = (0..k)
        .map(|_| {
            let speed = MIXED_SPEEDS[rng.random_range(0..MIXED_SPEEDS.len())];
            let end = match rng.random_range(0..12) {
                0..=3 => End::At(Place::Point([
                    rng.random::<f64>() * size,
                    rng.random::<f64>() * size,
                ])),
                4..=6 => End::Open,
                _ => End::Depot,
            };
            AgentSpec {
                end,
                speed,
                max_distance: (speed >= 2.0).then_some(1.5 * size),
                ..AgentSpec::default()
            }
        })
        .collect();
    let tasks = (0..n)
        .map(|_| TaskSpec {
            service: (rng.random::<f64>() * size / 50.0 * 1000.0).round() / 1000.0,
            ..TaskSpec::default()
        })
        .collect();
    Problem::with_fleet(
        problem.agents().to_vec(),
        problem.tasks().to_vec(),
        problem.distance().clone(),
        Some(Fleet { agents, tasks }),
    )
    .expect("generated fleets are valid")
}

/// A problem among `polygons` random convex obstacles in `[0, size]²`: polygons of 5 to 10
/// vertices whose enclosing circles keep apart (so free space is connected), depots and tasks
/// uniform in the free space. The same arguments always give the same problem.
pub fn generate_obstacles(
    agents: usize,
    tasks: usize,
    polygons: usize,
    size: f64,
    resolution: Option<f64>,
    seed: u64,
) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut circles: Vec<([f64; 2], f64)> = Vec::new();
    let mut shapes = Vec::new();
    while shapes.len() < polygons {
        let c = [
            size * (0.1 + 0.8 * rng.random::<f64>()),
            size * (0.1 + 0.8 * rng.random::<f64>()),
        ];
        let r = size * (0.03 + 0.05 * rng.random::<f64>());
        if circles
            .iter()
            .any(|&(d, q)| (c[0] - d[0]).hypot(c[1] - d[1]) < r + q + size * 0.01)
        {
            continue;
        }
        circles.push((c, r));
        let mut angles: Vec<f64> = (0..rng.random_range(5..=10))
            .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
            .collect();
        angles.sort_by(f64::total_cmp);
        angles.dedup();
        shapes.push(
            angles
                .iter()
                .map(|a| [c[0] + r * a.cos(), c[1] + r * a.sin()])
                .collect::<Vec<_>>(),
        );
    }
    let obstacles = Obstacles::new(shapes, resolution).expect("generated polygons are valid");
    let free = |rng: &mut ChaCha8Rng| loop {
        let p = [rng.random::<f64>() * size, rng.random::<f64>() * size];
        if containing(obstacles.polygons(), p).is_none() {
            return p;
        }
    };
    let depots: Vec<[f64; 2]> = (0..agents).map(|_| free(&mut rng)).collect();
    let places: Vec<[f64; 2]> = (0..tasks).map(|_| free(&mut rng)).collect();
    Problem::at_points(&depots, &places, Distance::Obstacles(Arc::new(obstacles)))
        .expect("generated problems are valid")
}

/// Two independent standard normal values (Box–Muller).
fn gaussian_pair(rng: &mut ChaCha8Rng) -> (f64, f64) {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    let r = (-2.0 * u.ln()).sqrt();
    let a = std::f64::consts::TAU * v;
    (r * a.cos(), r * a.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_problem() {
        for layout in [Layout::Uniform, Layout::Clustered, Layout::SingleDepot] {
            let a = generate(layout, 5, 100, 100.0, 7);
            let b = generate(layout, 5, 100, 100.0, 7);
            assert_eq!(a.tasks(), b.tasks());
            assert_eq!(a.agents(), b.agents());
            assert!(a
                .tasks()
                .iter()
                .all(|t| t.location.iter().all(|&c| (0.0..=100.0).contains(&c))));
        }
        let a = generate_obstacles(3, 30, 5, 100.0, None, 4);
        assert_eq!(
            a.tasks(),
            generate_obstacles(3, 30, 5, 100.0, None, 4).tasks()
        );
        assert_ne!(
            generate(Layout::Uniform, 5, 10, 1.0, 1).tasks(),
            generate(Layout::Uniform, 5, 10, 1.0, 2).tasks()
        );
    }

    #[test]
    fn random_depots_are_seeded_in_the_bounding_box_and_every_point_is_a_task() {
        let points = [[1.0, 5.0], [4.0, 2.0], [3.0, 9.0], [2.0, 3.0]];
        let a = with_random_depots(&points, 6, 11);
        assert_eq!(a.agents(), with_random_depots(&points, 6, 11).agents());
        assert_ne!(a.agents(), with_random_depots(&points, 6, 12).agents());
        assert_eq!(a.agents().len(), 6);
        let located: Vec<[f64; 2]> = a.tasks().iter().map(|t| t.location).collect();
        assert_eq!(located, points);
        assert_eq!(a.tasks()[0].id, "1");
        for d in a.agents() {
            assert!((1.0..=4.0).contains(&d.depot[0]), "{:?}", d.depot);
            assert!((2.0..=9.0).contains(&d.depot[1]), "{:?}", d.depot);
        }
        // Distinct points, not one shared depot.
        assert!(a.agents().windows(2).all(|w| w[0].depot != w[1].depot));
    }

    #[test]
    fn mixed_fleets_are_seeded_servable_and_mixed() {
        let a = mixed_fleet(generate(Layout::Uniform, 12, 200, 100.0, 3), 100.0, 3);
        let b = mixed_fleet(generate(Layout::Uniform, 12, 200, 100.0, 3), 100.0, 3);
        assert_eq!(a.fleet(), b.fleet());
        let f = a.fleet().unwrap();
        assert!(f.agents.iter().any(|s| s.end == End::Open));
        assert!(f.agents.iter().any(|s| matches!(s.end, End::At(_))));
        assert!(f.agents.iter().any(|s| s.max_distance.is_some()));
        assert!(f.agents.iter().any(|s| s.speed != f.agents[0].speed));
        assert!(mtsp_solver::unservable(&a).is_empty());
        assert!(mtsp_solver::stranded(&a).is_empty());
    }
}
