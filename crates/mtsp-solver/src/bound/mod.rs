//! Lower bounds on the makespan, so every plan comes with a certificate of how far from optimal
//! it can be at most.
//!
//! # The spanning-forest bound (every distance kind)
//!
//! Take any plan with `k` agents. Route `g` is the closed walk `depot_g → t₁ → … → t_m → depot_g`.
//! Drop its last leg: what is left is a path from the depot through the route's tasks, and it
//! costs no more than the route, since costs are ≥ 0. Merge every depot into one super-node `S`.
//! The dropped-leg paths of all routes then have `n` edges (one into each task, from its
//! predecessor) over the `n + 1` nodes `tasks ∪ {S}`, and following predecessors from any task
//! leads back to `S`: together they are a spanning tree of `tasks ∪ {S}`. Give each edge `{u, v}`
//! the symmetrised weight `w(u, v) = min(d(u, v), d(v, u))` (for an edge from a depot, the
//! smallest such weight over all depots). A directed leg `u → v` costs `d(u, v) ≥ w(u, v)`, so
//!
//! ```text
//! total(plan) ≥ Σ over the tree of w ≥ MST(tasks ∪ {S}, w) =: MSF
//! max(plan)   ≥ total(plan) / k ≥ MSF / k.
//! ```
//!
//! Nothing here needs symmetry or the triangle inequality, so the bound holds for caller
//! matrices and grid-obstacle tables too. `MSF` is the minimum spanning forest of the tasks
//! rooted at the depots, hence the name.
//!
//! # The round-trip bound (triangle inequality only)
//!
//! The task farthest from its nearest depot must be reached and left by some route; with the
//! triangle inequality that route costs at least `2 ×` that distance. The bound is the larger of
//! the two where both hold.
//!
//! # Computation
//!
//! On the plane and the sphere the forest comes from Borůvka rounds over a k-d tree (`boruvka`):
//! O(n log n) in practice and exact, with no claim about which graph contains the tree. Tables
//! (caller matrices, obstacle paths) use Prim's O(N²) on the table itself, whose size is capped.

mod boruvka;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Where the nodes live, which decides how the forest is found.
pub(crate) enum Points<'a> {
    /// Coordinates whose straight-line order is the metric's order: the plane at z = 0, or unit
    /// vectors on the sphere (the chord grows with the great-circle distance). All nodes, depots
    /// first.
    Spatial(&'a [[f64; 3]]),
    /// Only the metric: Prim's algorithm on the table.
    Table,
}

/// The best proved bound on the makespan of any plan: MSF / k, and with `triangle` (the metric
/// obeys the triangle inequality) the round-trip bound too.
pub(crate) fn lower_bound(
    m: &impl Metric,
    points: Points,
    cands: &Candidates,
    k: usize,
    n: usize,
    triangle: bool,
) -> f64 {
    let msf = match points {
        Points::Spatial(p) => boruvka::forest(p, k)
            .iter()
            .map(|&(u, v)| weight(m, u as usize, v as usize))
            .sum(),
        Points::Table => prim(m, k, n),
    };
    let round_trip = if triangle {
        (0..n)
            .map(|t| 2.0 * m.dist(cands.depots(t)[0] as usize, k + t))
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    (msf / k as f64).max(round_trip)
}

/// The symmetrised weight of edge `{u, v}`.
#[inline]
fn weight(m: &impl Metric, u: usize, v: usize) -> f64 {
    m.dist(u, v).min(m.dist(v, u))
}

/// The weight of the minimum spanning tree of the tasks and one node merging all `k` depots,
/// by Prim's algorithm on the metric: O(n · (n + k)).
pub(crate) fn prim(m: &impl Metric, k: usize, n: usize) -> f64 {
    let mut key: Vec<f64> = (0..n)
        .map(|t| {
            (0..k)
                .map(|a| weight(m, a, k + t))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut done = vec![false; n];
    let mut total = 0.0;
    for _ in 0..n {
        let (t, w) = key.iter().enumerate().filter(|&(t, _)| !done[t]).fold(
            (usize::MAX, f64::INFINITY),
            |best, (t, &w)| {
                if w < best.1 || best.0 == usize::MAX {
                    (t, w)
                } else {
                    best
                }
            },
        );
        done[t] = true;
        total += w;
        for u in 0..n {
            if !done[u] {
                key[u] = key[u].min(weight(m, k + t, k + u));
            }
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{skewed, Euclid, Geographic};
    use crate::tour::solve_exact;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn plane(points: &[[f64; 2]]) -> Vec<[f64; 3]> {
        points.iter().map(|p| [p[0], p[1], 0.0]).collect()
    }

    fn forest_weight(m: &impl Metric, points: &[[f64; 3]], k: usize) -> f64 {
        boruvka::forest(points, k)
            .iter()
            .map(|&(u, v)| weight(m, u as usize, v as usize))
            .sum()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn the_planar_forest_weighs_what_prim_finds() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..60 {
            let k = rng.random_range(1..5);
            let n = rng.random_range(1..80);
            // Some cases on a coarse lattice, so equal distances and shared points abound.
            let coarse = case % 3 == 0;
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|_| {
                    if coarse {
                        [rng.random_range(0..5) as f64, rng.random_range(0..5) as f64]
                    } else {
                        [rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0)]
                    }
                })
                .collect();
            let m = Euclid::new(pts.clone());
            let b = forest_weight(&m, &plane(&pts), k);
            let p = prim(&m, k, n);
            assert!(close(b, p), "case {case}: Borůvka {b}, Prim {p}");
            assert_eq!(boruvka::forest(&plane(&pts), k).len(), n);
        }
    }

    #[test]
    fn the_spherical_forest_weighs_what_prim_finds_across_poles_and_the_antimeridian() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for case in 0..40 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(1..60);
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|i| match (case + i) % 4 {
                    // Near the antimeridian, on both sides.
                    0 => [
                        if rng.random_bool(0.5) { 179.9 } else { -179.9 },
                        rng.random_range(-5.0..5.0),
                    ],
                    // Near either pole, at any longitude.
                    1 => [
                        rng.random_range(-180.0..180.0),
                        if rng.random_bool(0.5) { 89.9 } else { -89.9 },
                    ],
                    _ => [
                        rng.random_range(-180.0..180.0),
                        rng.random_range(-90.0..90.0),
                    ],
                })
                .collect();
            let g = Geographic::new(&pts);
            let b = forest_weight(&g, &g.unit_vectors(), k);
            let p = prim(&g, k, n);
            assert!(close(b, p), "case {case}: Borůvka {b}, Prim {p}");
        }
    }

    #[test]
    fn prim_on_an_asymmetric_matrix_uses_the_cheaper_direction() {
        // One depot, two tasks: 0→1 costs 5 but 1→0 costs 1; 1↔2 cost 2 and 7; 0↔2 cost 9.
        let rows = vec![
            vec![0.0, 5.0, 9.0],
            vec![1.0, 0.0, 2.0],
            vec![9.0, 7.0, 0.0],
        ];
        let m = crate::metric::UserMatrix::new(std::sync::Arc::new(
            crate::metric::Matrix::from_rows(rows).unwrap(),
        ));
        assert_eq!(prim(&m, 1, 2), 3.0);
    }

    /// The optimal makespan, over every assignment of tasks to agents and the exact tour of each.
    fn brute_force_makespan(m: &impl Metric, k: usize, n: usize) -> f64 {
        let mut best = f64::INFINITY;
        for code in 0..k.pow(n as u32) {
            let mut tours = vec![Vec::new(); k];
            let mut c = code;
            for t in 0..n {
                tours[c % k].push((k + t) as u32);
                c /= k;
            }
            let max = tours
                .iter_mut()
                .enumerate()
                .map(|(g, tour)| solve_exact(m, g, tour))
                .fold(0.0, f64::max);
            best = best.min(max);
        }
        best
    }

    fn bound_on(
        m: &impl Metric,
        spatial: Option<&[[f64; 3]]>,
        k: usize,
        n: usize,
        tri: bool,
    ) -> f64 {
        let cands = match spatial {
            Some(p) => Candidates::spatial(p, k, 1, 0),
            None => Candidates::scan(m, k, n, 1, 0),
        };
        let points = spatial.map_or(Points::Table, Points::Spatial);
        lower_bound(m, points, &cands, k, n, tri)
    }

    #[test]
    fn the_bound_never_exceeds_the_optimum_of_tiny_problems() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut tight = 0;
        for case in 0..120 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(1..7);
            let (lb, opt) = match case % 3 {
                0 => {
                    let pts: Vec<[f64; 2]> = (0..k + n)
                        .map(|_| [rng.random_range(0.0..10.0), rng.random_range(0.0..10.0)])
                        .collect();
                    let m = Euclid::new(pts.clone());
                    (
                        bound_on(&m, Some(&plane(&pts)), k, n, true),
                        brute_force_makespan(&m, k, n),
                    )
                }
                1 => {
                    let pts: Vec<[f64; 2]> = (0..k + n)
                        .map(|_| {
                            [
                                rng.random_range(-180.0..180.0),
                                rng.random_range(-90.0..90.0),
                            ]
                        })
                        .collect();
                    let g = Geographic::new(&pts);
                    (
                        bound_on(&g, Some(&g.unit_vectors()), k, n, true),
                        brute_force_makespan(&g, k, n),
                    )
                }
                _ => {
                    let (x, y, z) = (rng.random_range(1..9), rng.random_range(1..9), 13);
                    let m = skewed(k + n, x, y, z);
                    (
                        bound_on(&m, None, k, n, false),
                        brute_force_makespan(&m, k, n),
                    )
                }
            };
            assert!(lb > 0.0, "case {case}: a positive bound");
            assert!(
                lb <= opt * (1.0 + 1e-12),
                "case {case}: bound {lb} > optimum {opt}"
            );
            if lb >= 0.999 * opt {
                tight += 1;
            }
        }
        // The bound is tight on some problems (a single task per route, say), so the check
        // above would catch an over-estimate there.
        assert!(tight > 0);
    }

    #[test]
    fn msf_over_k_beats_the_round_trip_bound_when_routes_are_long() {
        // One depot at the centre of a circle of 400 tasks: the round trip bound is 2, while
        // the forest is one spoke (1) and nearly the whole circumference.
        let mut pts = vec![[0.0, 0.0]];
        pts.extend((0..400).map(|i| {
            let a = i as f64 / 400.0 * std::f64::consts::TAU;
            [a.cos(), a.sin()]
        }));
        let m = Euclid::new(pts.clone());
        let lb = bound_on(&m, Some(&plane(&pts)), 1, 400, true);
        // The forest: the depot to the circle (1), then nearly the whole circumference.
        assert!(lb > 6.0, "{lb}");
        assert!(lb < 1.0 + std::f64::consts::TAU);
    }
}
