//! Seeded random problems, so that every benchmark can be rebuilt from a command line.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::solver::distance::Distance;
use crate::solver::problem::{Agent, Problem, Task};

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
    let agents = depots
        .into_iter()
        .enumerate()
        .map(|(i, depot)| Agent {
            id: format!("a{i}"),
            depot,
        })
        .collect();
    let tasks = locations
        .into_iter()
        .enumerate()
        .map(|(i, location)| Task {
            id: format!("t{i}"),
            location,
        })
        .collect();
    Problem::new(agents, tasks, Distance::Euclidean).expect("generated problems are valid")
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
        assert_ne!(
            generate(Layout::Uniform, 5, 10, 1.0, 1).tasks(),
            generate(Layout::Uniform, 5, 10, 1.0, 2).tasks()
        );
    }
}
