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
//! # The dropped legs, and who can work at all
//!
//! MSF / k charges nothing for the legs home and lets every agent share the work, which is weak
//! when depots lie far from the tasks (clustered tasks, depots spread out): an agent 10 from the
//! nearest task cannot take a share of a makespan below 20, and any agent that does work pays
//! its way home. So, with `out_g = min_t d(g, t)` and `back_g = min_t d(t, g)` (again no
//! symmetry or triangle inequality needed):
//!
//! - a non-empty route of agent g costs at least `trip_g = out_g + back_g`, its first and last
//!   legs; so if the optimal makespan is T, only agents with `trip_g ≤ T` (the set `A(T)`) work;
//! - the dropped leg of route g costs at least `back_g`, and the paths of the agents that work
//!   (a set U ⊆ A(T)) form a spanning tree of the tasks with U's depots merged, which weighs at
//!   least `MSF(A(T))`, the forest rooted at A(T)'s depots only (more roots never weigh more);
//! - so `T ≥ total / |U| ≥ (MSF(A(T)) + Σ_{g∈U} back_g) / |U|`, and since U is unknown,
//!   `T ≥ F(T) = min over j of (MSF(A(T)) + the j smallest back_g in A(T)) / j`.
//!
//! F does not grow with T (A(T) only grows, and so does the next section's term), so the bound
//! is the least T with `T ≥ F(T)`: with the agents sorted by trip, the set is a prefix, and a
//! binary search over the prefixes finds where the trips overtake F. When every agent's trip is
//! within F(all agents) (depots among the tasks, the usual case) that is one forest, F(all) ≥
//! MSF / k, and no other rooted forest is computed.
//!
//! # The inner paths, with every first and last leg paid
//!
//! The forest charges the legs out of the depots only as far as it must reach the tasks once,
//! through whichever depot is nearest: when `j` agents start from depots spread around a cluster
//! of tasks, it pays one way in, not `j`. Drop instead both the first and the last leg of every
//! working route: what is left of route g is a path through its tasks (no edge at all for a
//! single task), and those `j` paths are a spanning forest of the tasks alone with exactly `j`
//! trees. The lightest such forest is the minimum spanning tree of the tasks without its `j − 1`
//! heaviest edges (Kruskal stops `j − 1` edges early), written `P_j`. The dropped legs cost at
//! least `trip_g` per route, so
//!
//! ```text
//! T ≥ total / j ≥ (Σ_{g∈U} trip_g + P_j) / j,
//! ```
//!
//! again with only `w ≤ d`. For each j both inequalities must hold at once, so F(T) above takes,
//! for each j, the larger of the two (the sums over U bounded by the j smallest terms in A(T)),
//! and then the least over j ≤ min(|A(T)|, n), since at most n routes can be non-empty.
//!
//! # The round-trip bound (triangle inequality only)
//!
//! The task farthest from its nearest depot must be reached and left by some route; with the
//! triangle inequality that route costs at least `2 ×` that distance. On the plane and the
//! sphere the same argument applied to clusters of tasks rather than one (`regions`) charges
//! every agent that serves a cluster its crossing both ways. The bound is the largest of those
//! that hold.
//!
//! # Computation
//!
//! On the plane and the sphere the forest comes from Borůvka rounds over a k-d tree (`boruvka`):
//! O(n log n) in practice and exact, with no claim about which graph contains the tree. Tables
//! (caller matrices, obstacle paths) use Prim's O(N²) on the table itself, whose size is capped.
//! The tasks' own tree is found the same way, beside the agents' ends; the regions reuse it, with
//! one k-d tree per cluster tried and a nearest-task query per agent; the balls are ranked by an
//! estimate from the same tree, and the best few get their own Borůvka run.

mod boruvka;
mod held_karp;
mod regions;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Where the nodes live, which decides how the forest is found.
#[derive(Clone, Copy)]
pub(crate) enum Points<'a> {
    /// Coordinates whose straight-line order is the metric's order: the plane at z = 0, or unit
    /// vectors on the sphere (the chord grows with the great-circle distance). All nodes, depots
    /// first.
    Spatial(&'a [[f64; 3]]),
    /// Only the metric: Prim's algorithm on the table.
    Table,
}

/// How many of the regions whose bounds come highest `penalized` tries again with penalties.
const REGIONS_PENALIZED: usize = 3;

/// Regions whose bound without penalties is below this share of the best bound are not tried
/// with them: penalties raise the best regions of clustered maps by 4% to 9% and the forest about
/// as much (BENCHMARKS.md), so such a region would not catch up (uniform 1000 × 100,000: the
/// best balls at 0.886 of the forest, their penalties 0.8 s for nothing).
const REGIONS_PENALIZED_MIN_SHARE: f64 = 0.9;

/// Regions holding more than this share of the tasks are not tried with penalties: they cost
/// about what the forest's do and add little to them (uniform 1000 × 100,000: the largest
/// cluster's penalized bound was 0.35% above the forest's, for 2.1 s more).
const REGIONS_PENALIZED_MAX_SHARE: f64 = 0.5;

/// The best proved bound on the makespan of any plan, and where it may be raised further.
pub(crate) struct Certificate {
    pub(crate) value: f64,
    /// The tasks of the regions (`regions`) whose bounds came highest, highest first: where
    /// `penalized` tries penalties.
    pub(crate) regions: Vec<Vec<u32>>,
}

/// The best proved bound on the makespan of any plan: the spanning-forest bound over the agents
/// that can work, and with `triangle` (the metric obeys the triangle inequality) the round-trip
/// bound and, from coordinates, the region bound too; with the regions that gave the highest
/// region bounds.
pub(crate) fn certificate(
    m: &impl Metric,
    points: Points,
    cands: &Candidates,
    k: usize,
    n: usize,
    triangle: bool,
) -> Certificate {
    if n == 0 {
        return Certificate {
            value: 0.0,
            regions: Vec::new(),
        };
    }
    let round_trip = if triangle {
        (0..n)
            .map(|t| 2.0 * m.dist(cands.depots(t)[0] as usize, k + t))
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    let (ends, paths) = rayon::join(
        || Ends::new(m, &points, k, n),
        || Paths::new(m, &points, k, n),
    );
    let regions = match points {
        Points::Spatial(p) if triangle => {
            let (clusters, balls) = rayon::join(
                || regions::bound(m, p, k, &paths.tree),
                || regions::balls(m, p, k, &paths.tree),
            );
            let mut all = balls;
            all.push(clusters);
            all.sort_by(|a, b| b.0.total_cmp(&a.0));
            all
        }
        _ => Vec::new(),
    };
    let region = regions.first().map_or(0.0, |r| r.0);
    let value = forest_bound(m, &points, &ends, &paths, k, n)
        .max(region)
        .max(round_trip);
    let largest = (REGIONS_PENALIZED_MAX_SHARE * n as f64) as usize;
    Certificate {
        value,
        regions: regions
            .into_iter()
            .filter(|r| r.0 >= REGIONS_PENALIZED_MIN_SHARE * value && r.1.len() <= largest)
            .map(|r| r.1)
            .take(REGIONS_PENALIZED)
            .collect(),
    }
}

/// The spanning-forest bound and the region bound of each of `regions` with Held and Karp's
/// penalties (`held_karp`), for symmetric metrics on `points` (depots first) where no two nodes
/// are nearer than `per_chord` times their straight-line distance: the highest of those that
/// finished before `halt` said to stop, if any did.
pub(crate) fn penalized(
    m: &impl Metric,
    points: &[[f64; 3]],
    per_chord: f64,
    k: usize,
    n: usize,
    regions: &[Vec<u32>],
    halt: &(impl Fn() -> bool + Sync),
) -> Option<f64> {
    let (forest, region) = rayon::join(
        || held_karp::bound(m, points, per_chord, k, n, halt),
        || {
            regions
                .par_iter()
                .filter_map(|r| held_karp::region(m, points, per_chord, k, r, halt))
                .reduce_with(f64::max)
        },
    );
    forest.into_iter().chain(region).reduce(f64::max)
}

/// The spanning-forest bound with the agents' ends (see the module's doc): the least T that the
/// agents able to work within T can reach.
fn forest_bound(
    m: &impl Metric,
    points: &Points,
    ends: &Ends,
    paths: &Paths,
    k: usize,
    n: usize,
) -> f64 {
    // The agents by their cheapest round trip: those able to work within T are a prefix.
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| ends.trip(a).total_cmp(&ends.trip(b)).then(a.cmp(&b)));
    let trip = |i: usize| ends.trip(order[i]);
    // F_i: the bound on the makespan if exactly the agents `order[..=i]` may work.
    let share = |i: usize| {
        let usable = &order[..=i];
        let forest = match points {
            Points::Spatial(p) => spatial_forest(m, p, usable, k),
            Points::Table => prim_over(m, usable, k, n).iter().sum(),
        };
        let mut backs: Vec<f64> = usable.iter().map(|&g| ends.back[g]).collect();
        backs.sort_by(f64::total_cmp);
        let (mut rooted, mut trips) = (forest, 0.0);
        let mut best = f64::INFINITY;
        // `usable` is sorted by trip, so its first j agents have the j smallest trips.
        for (j, (b, &g)) in backs.iter().zip(usable).take(n).enumerate() {
            rooted += b;
            trips += ends.trip(g);
            let working = (j + 1) as f64;
            best = best.min((rooted / working).max((trips + paths.forest(j + 1)) / working));
        }
        best
    };
    let last = k - 1;
    let everyone = share(last);
    if trip(last) <= everyone {
        return everyone;
    }
    // The least i whose trip reaches F_i: the trips grow with i and F_i does not. Every agent
    // whose trip is at most F(all) ≤ F_i falls short of it, so the search starts past them.
    let mut lo = order.partition_point(|&g| ends.trip(g) <= everyone);
    let mut hi = last;
    while lo < hi {
        let mid = (lo + hi) / 2;
        if trip(mid) >= share(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    if lo == 0 {
        trip(0)
    } else {
        trip(lo).min(share(lo - 1))
    }
}

/// Each agent's cheapest ways out of and back into its depot: `out[g]` = min over tasks of
/// d(g, t), `back[g]` = min over tasks of d(t, g).
struct Ends {
    out: Vec<f64>,
    back: Vec<f64>,
}

impl Ends {
    fn new(m: &impl Metric, points: &Points, k: usize, n: usize) -> Ends {
        let (out, back) = match points {
            // Straight-line order is the metric's order and the metric is symmetric: the
            // nearest task by the k-d tree is the nearest both ways.
            Points::Spatial(p) => {
                let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&p[k..]);
                let near: Vec<f64> = (0..k)
                    .into_par_iter()
                    .map(|g| {
                        let t = tree.nearest_one::<SquaredEuclidean>(&p[g]).item as usize;
                        m.dist(g, k + t).min(m.dist(k + t, g))
                    })
                    .collect();
                (near.clone(), near)
            }
            Points::Table => (0..k)
                .map(|g| {
                    let min =
                        |f: &dyn Fn(usize) -> f64| (0..n).map(f).fold(f64::INFINITY, f64::min);
                    (min(&|t| m.dist(g, k + t)), min(&|t| m.dist(k + t, g)))
                })
                .unzip(),
        };
        Ends { out, back }
    }

    /// The least any non-empty route of agent `g` costs: out to some task, back from some task.
    fn trip(&self, g: usize) -> f64 {
        self.out[g] + self.back[g]
    }
}

/// The minimum spanning tree of the tasks alone, by its edges from the lightest: what is left of
/// it after cutting the heaviest edges is the lightest forest with that many trees.
struct Paths {
    /// `lightest[r]`: the weight of the tree's `r` lightest edges.
    lightest: Vec<f64>,
    /// From coordinates, the tree's edges themselves, lightest first, as (task, task, weight)
    /// with tasks numbered from 0; empty on tables.
    tree: Vec<(u32, u32, f64)>,
}

impl Paths {
    fn new(m: &impl Metric, points: &Points, k: usize, n: usize) -> Paths {
        let (mut weights, mut tree) = match points {
            Points::Spatial(p) => {
                let tree: Vec<(u32, u32, f64)> = boruvka::forest(&p[k..], 0)
                    .iter()
                    .map(|&(u, v)| (u, v, weight(m, k + u as usize, k + v as usize)))
                    .collect();
                (tree.iter().map(|e| e.2).collect(), tree)
            }
            Points::Table => (prim_over(m, &[], k, n), Vec::new()),
        };
        weights.sort_by(f64::total_cmp);
        tree.sort_by(|a, b| a.2.total_cmp(&b.2));
        let mut lightest = Vec::with_capacity(weights.len() + 1);
        lightest.push(0.0);
        for w in weights {
            lightest.push(lightest[lightest.len() - 1] + w);
        }
        Paths { lightest, tree }
    }

    /// `P_j`: the weight of the lightest spanning forest of the tasks with `j ≥ 1` trees.
    fn forest(&self, j: usize) -> f64 {
        let edges = self.lightest.len() - 1;
        self.lightest[edges - (j - 1).min(edges)]
    }
}

/// The forest's weight over the tasks and the depots of `usable` merged, from coordinates.
fn spatial_forest(m: &impl Metric, p: &[[f64; 3]], usable: &[usize], k: usize) -> f64 {
    let node = |i: usize| {
        if i < usable.len() {
            usable[i]
        } else {
            k + i - usable.len()
        }
    };
    let nodes: Vec<[f64; 3]> = usable
        .iter()
        .map(|&g| p[g])
        .chain(p[k..].iter().copied())
        .collect();
    boruvka::forest(&nodes, usable.len())
        .iter()
        .map(|&(u, v)| weight(m, node(u as usize), node(v as usize)))
        .sum()
}

/// The symmetrised weight of edge `{u, v}`.
#[inline]
fn weight(m: &impl Metric, u: usize, v: usize) -> f64 {
    m.dist(u, v).min(m.dist(v, u))
}

/// The weight of the minimum spanning tree of the tasks and one node merging all `k` depots,
/// by Prim's algorithm on the metric: O(n · (n + k)).
pub(crate) fn prim(m: &impl Metric, k: usize, n: usize) -> f64 {
    prim_over(m, &(0..k).collect::<Vec<_>>(), k, n).iter().sum()
}

/// The edges' weights of the same tree with only the depots of `usable` merged into the root:
/// `n` edges, or with no depot at all the `n − 1` of the tasks' own tree.
fn prim_over(m: &impl Metric, usable: &[usize], k: usize, n: usize) -> Vec<f64> {
    let mut key: Vec<f64> = (0..n)
        .map(|t| {
            usable
                .iter()
                .map(|&a| weight(m, a, k + t))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut done = vec![false; n];
    let mut edges = Vec::with_capacity(n);
    for step in 0..n {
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
        // With no depot to root it, the tree starts at the first task, which no edge reaches.
        if step > 0 || !usable.is_empty() {
            edges.push(w);
        }
        for u in 0..n {
            if !done[u] {
                key[u] = key[u].min(weight(m, k + t, k + u));
            }
        }
    }
    edges
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{skewed, Euclid, Geographic};
    use crate::tour::solve_exact;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub(super) fn plane(points: &[[f64; 2]]) -> Vec<[f64; 3]> {
        points.iter().map(|p| [p[0], p[1], 0.0]).collect()
    }

    fn forest_weight(m: &impl Metric, points: &[[f64; 3]], k: usize) -> f64 {
        boruvka::forest(points, k)
            .iter()
            .map(|&(u, v)| weight(m, u as usize, v as usize))
            .sum()
    }

    /// 100 depots over a 100 × 100 square and 8000 tasks around 16 random centres with a
    /// spread of 4, as `mtsp gen --layout clustered` draws them (seed 1): depots first.
    pub(super) fn clustered_map(k: usize, n: usize) -> Vec<[f64; 2]> {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut square = || [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)];
        let mut pts: Vec<[f64; 2]> = (0..k).map(|_| square()).collect();
        let centres: Vec<[f64; 2]> = (0..16).map(|_| square()).collect();
        for _ in 0..n {
            let c = centres[rng.random_range(0..centres.len())];
            let (a, r) = (
                rng.random_range(0.0..std::f64::consts::TAU),
                4.0 * (-2.0 * rng.random_range(f64::MIN_POSITIVE..1.0).ln()).sqrt(),
            );
            pts.push([
                (c[0] + r * a.cos()).clamp(0.0, 100.0),
                (c[1] + r * a.sin()).clamp(0.0, 100.0),
            ]);
        }
        pts
    }

    /// The highest of the balls' bounds (0 with none).
    pub(super) fn best(balls: Vec<(f64, Vec<u32>)>) -> f64 {
        balls.first().map_or(0.0, |b| b.0)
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
    pub(super) fn brute_force_makespan(m: &impl Metric, k: usize, n: usize) -> f64 {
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

    pub(super) fn bound_on(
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
        certificate(m, points, &cands, k, n, tri).value
    }

    /// The makespan of a plan in the plane: every task to its nearest depot, each route
    /// polished.
    pub(super) fn nearest_depot_makespan(
        m: &impl Metric,
        pts: &[[f64; 2]],
        k: usize,
        n: usize,
    ) -> f64 {
        let cands = Candidates::planar(pts, k, 3, 8);
        let mut tours =
            crate::construct::partition::nearest_depot_partition(m, Some(pts), k, n, &cands);
        let costs = crate::tour::all::optimize_all(
            m,
            &cands,
            &mut tours,
            k + n,
            crate::tour::all::Depth::Deep,
        );
        costs.iter().copied().fold(0.0, f64::max)
    }

    /// Twice the distance from the task farthest from its nearest depot: the round-trip bound.
    fn farthest_round_trip(m: &impl Metric, k: usize, n: usize) -> f64 {
        (k..k + n)
            .map(|t| 2.0 * (0..k).map(|g| m.dist(g, t)).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_bound_never_exceeds_the_optimum_of_tiny_problems() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut tight = 0;
        for case in 0..160 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(1..7);
            let (lb, opt) = match case % 4 {
                0 | 3 => {
                    // Every fourth case has its depots spread far around tasks in one corner,
                    // so that some agents cannot work within the optimum.
                    let far = case % 4 == 3;
                    let pts: Vec<[f64; 2]> = (0..k + n)
                        .map(|i| {
                            let side = if far && i < k { 40.0 } else { 10.0 };
                            [rng.random_range(0.0..side), rng.random_range(0.0..side)]
                        })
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
    fn the_region_bound_never_exceeds_the_optimum_and_beats_the_round_trip_on_far_clusters() {
        // Depots spread over a 40 × 40 square, tasks in one or two tight clusters: where the
        // region bound is above the round trip it is the one being checked.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut above = 0;
        for case in 0..300 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(2..7);
            let centres = [
                [rng.random_range(0.0..40.0), rng.random_range(0.0..40.0)],
                [rng.random_range(0.0..40.0), rng.random_range(0.0..40.0)],
            ];
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|i| {
                    if i < k {
                        [rng.random_range(0.0..40.0), rng.random_range(0.0..40.0)]
                    } else {
                        let c = centres[i % (1 + case % 2)];
                        [
                            c[0] + rng.random_range(-1.5..1.5),
                            c[1] + rng.random_range(-1.5..1.5),
                        ]
                    }
                })
                .collect();
            let m = Euclid::new(pts.clone());
            let spatial = plane(&pts);
            let tree = Paths::new(&m, &Points::Spatial(&spatial), k, n).tree;
            let region = regions::bound(&m, &spatial, k, &tree).0;
            let opt = brute_force_makespan(&m, k, n);
            assert!(
                region <= opt * (1.0 + 1e-12),
                "case {case}: region bound {region} > optimum {opt}"
            );
            if region > farthest_round_trip(&m, k, n) * (1.0 + 1e-9) {
                above += 1;
            }
        }
        assert!(
            above > 30,
            "the region bound beat the round trip {above} times"
        );
    }

    #[test]
    fn the_ball_bound_never_exceeds_the_optimum_of_tiny_problems_on_the_plane_and_sphere() {
        // Depots spread wide, tasks in one or two tight clusters: where a ball's bound is above
        // the round trip it is the one being checked.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut above = 0;
        for case in 0..300 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(2..7);
            let sphere = case % 3 == 2;
            let (side, spread) = if sphere { (60.0, 4.0) } else { (40.0, 1.5) };
            let centres = [
                [rng.random_range(0.0..side), rng.random_range(0.0..side)],
                [rng.random_range(0.0..side), rng.random_range(0.0..side)],
            ];
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|i| {
                    if i < k {
                        [rng.random_range(0.0..side), rng.random_range(0.0..side)]
                    } else {
                        let c = centres[i % (1 + case % 2)];
                        [
                            c[0] + rng.random_range(-spread..spread),
                            c[1] + rng.random_range(-spread..spread),
                        ]
                    }
                })
                .collect();
            let (ball, opt, round_trip) = if sphere {
                let g = Geographic::new(&pts);
                let spatial = g.unit_vectors();
                let tree = Paths::new(&g, &Points::Spatial(&spatial), k, n).tree;
                (
                    best(regions::balls(&g, &spatial, k, &tree)),
                    brute_force_makespan(&g, k, n),
                    farthest_round_trip(&g, k, n),
                )
            } else {
                let m = Euclid::new(pts.clone());
                let spatial = plane(&pts);
                let tree = Paths::new(&m, &Points::Spatial(&spatial), k, n).tree;
                (
                    best(regions::balls(&m, &spatial, k, &tree)),
                    brute_force_makespan(&m, k, n),
                    farthest_round_trip(&m, k, n),
                )
            };
            assert!(
                ball <= opt * (1.0 + 1e-12),
                "case {case}: ball bound {ball} > optimum {opt}"
            );
            if ball > round_trip * (1.0 + 1e-9) {
                above += 1;
            }
        }
        assert!(
            above > 30,
            "the ball bound beat the round trip {above} times"
        );
    }

    #[test]
    fn a_ball_over_a_dense_part_of_the_map_beats_every_cluster_and_stays_below_a_plan() {
        // The clusters overlap, so no cut of the tasks' tree isolates a dense part with few
        // depots around it.
        let (k, n) = (100, 8000);
        let pts = clustered_map(k, n);
        let m = Euclid::new(pts.clone());
        let spatial = plane(&pts);
        let tree = Paths::new(&m, &Points::Spatial(&spatial), k, n).tree;
        let ball = best(regions::balls(&m, &spatial, k, &tree));
        let clusters = regions::bound(&m, &spatial, k, &tree).0;
        let lb = bound_on(&m, Some(&spatial), k, n, true);
        assert!(ball > 1.02 * clusters, "ball {ball}, clusters {clusters}");
        assert!(
            close(lb, lb.max(ball)),
            "the bound {lb} takes the ball's {ball}"
        );
        let plan = nearest_depot_makespan(&m, &pts, k, n);
        assert!(lb <= plan, "bound {lb}, a plan {plan}");
    }

    #[test]
    fn agents_too_far_to_work_take_no_share_and_every_route_pays_its_way_home() {
        // Agent 0 sits among 200 tasks on a unit circle around (0, 0); agents 1 and 2 are 50
        // away. Their round trips (≥ 98) exceed what agent 0 alone needs (about 2π + 2), so the
        // optimum is agent 0 serving everything, and the bound must charge it all the forest
        // and its way home, where MSF / 3 shares it by three.
        let mut pts = vec![[0.0, 0.0], [50.0, 0.0], [0.0, -50.0]];
        pts.extend((0..200).map(|i| {
            let a = i as f64 / 200.0 * std::f64::consts::TAU;
            [a.cos(), a.sin()]
        }));
        let (k, n) = (3, 200);
        let m = Euclid::new(pts.clone());
        let spatial = plane(&pts);
        let msf = forest_weight(&m, &spatial, k);
        let lb = bound_on(&m, Some(&spatial), k, n, true);
        assert!(lb >= msf + 1.0 - 1e-9, "bound {lb}, forest {msf}");
        // One tour around the circle, with the spokes out and back, is a plan: the bound is
        // below it.
        let ring: f64 = (0..n).map(|i| m.dist(k + i, k + (i + 1) % n)).sum::<f64>()
            - m.dist(k + n - 1, k)
            + 2.0;
        assert!(lb <= ring, "bound {lb}, a plan {ring}");
        // The table path (Prim, and the ends by scanning) finds the same bound.
        let lb_table = bound_on(&m, None, k, n, true);
        assert!(close(lb, lb_table), "{lb} against {lb_table}");
    }

    #[test]
    fn every_working_agent_pays_its_way_in_as_well_as_its_way_home() {
        // Four depots at the corners of a 100 × 100 square, 400 tasks on a circle of radius 10
        // at its centre: the forest reaches the circle once, but every agent that works must
        // cross the 60 to it and back, so the bound must exceed the round trip by what the
        // circle adds to each agent's share.
        let mut pts = vec![[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [100.0, 100.0]];
        let (k, n) = (4, 400);
        pts.extend((0..n).map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            [50.0 + 10.0 * a.cos(), 50.0 + 10.0 * a.sin()]
        }));
        let m = Euclid::new(pts.clone());
        let spatial = plane(&pts);
        let lb = bound_on(&m, Some(&spatial), k, n, true);
        let round_trip = 2.0 * (50.0 * 2f64.sqrt() - 10.0);
        assert!(
            lb >= 1.12 * round_trip,
            "bound {lb}, round trip {round_trip}"
        );
        // A plan: each corner serves its quarter of the circle, around the arc.
        let plan = (0..k)
            .map(|g| {
                let arc: Vec<usize> = (0..n)
                    .map(|t| k + t)
                    .filter(|&v| (0..k).all(|h| m.dist(g, v) <= m.dist(h, v)))
                    .collect();
                // The arc may wrap past task 0: start after its widest gap.
                let cut = (0..arc.len())
                    .max_by_key(|&i| (arc[(i + 1) % arc.len()] + n - arc[i]) % n)
                    .map_or(0, |i| (i + 1) % arc.len());
                let route: Vec<usize> = arc[cut..].iter().chain(&arc[..cut]).copied().collect();
                m.dist(g, route[0])
                    + route.windows(2).map(|w| m.dist(w[0], w[1])).sum::<f64>()
                    + m.dist(route[route.len() - 1], g)
            })
            .fold(0.0, f64::max);
        assert!(lb <= plan, "bound {lb}, a plan {plan}");
        let lb_table = bound_on(&m, None, k, n, true);
        assert!(close(lb, lb_table), "{lb} against {lb_table}");
    }

    #[test]
    fn a_far_dense_cluster_is_shared_only_by_the_agents_that_cross_to_it() {
        // Four depots at the corners of a 10 × 10 square, four tasks beside each, and a grid of
        // 20 × 20 tasks 0.2 apart around (100, 100). Every agent has tasks at hand, so no tree
        // of all the tasks sees the crossing, and the round trip pays the grid's far corner
        // but not its 80 of inner length; whoever serves the grid crosses about 125 each way,
        // and a fourth agent's crossing costs more than its share of the grid saves.
        let depots = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]];
        let (k, side) = (4, 20);
        let mut pts: Vec<[f64; 2]> = depots.to_vec();
        for d in depots {
            for (dx, dy) in [(0.1, 0.1), (-0.1, 0.1), (-0.1, -0.1), (0.1, -0.1)] {
                pts.push([d[0] + dx, d[1] + dy]);
            }
        }
        let locals = pts.len() - k;
        let at = |row: usize, col: usize| k + locals + row * side + col;
        for row in 0..side {
            for col in 0..side {
                pts.push([98.1 + 0.2 * col as f64, 98.1 + 0.2 * row as f64]);
            }
        }
        let n = pts.len() - k;
        let m = Euclid::new(pts.clone());
        let lb = bound_on(&m, Some(&plane(&pts)), k, n, true);
        let round_trip = farthest_round_trip(&m, k, n);
        assert!(
            lb >= 1.05 * round_trip,
            "bound {lb}, round trip {round_trip}"
        );
        // A plan: agent 0 tours every local task; agents 1 to 3 each sweep a block of the
        // grid's rows, row by row, in the best assignment of the blocks.
        let cost = |g: usize, route: &[usize]| {
            m.dist(g, route[0])
                + route.windows(2).map(|w| m.dist(w[0], w[1])).sum::<f64>()
                + m.dist(route[route.len() - 1], g)
        };
        let tour: Vec<usize> = [0, 1, 3, 2]
            .iter()
            .flat_map(|&d| (0..4).map(move |i| k + 4 * d + i))
            .collect();
        let block = |b: usize| -> Vec<usize> {
            (b * side / 3..(b + 1) * side / 3)
                .flat_map(|row| {
                    (0..side).map(move |c| at(row, if row % 2 == 0 { c } else { side - 1 - c }))
                })
                .collect()
        };
        let plan = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ]
        .iter()
        .map(|order| {
            (0..3)
                .map(|b| cost(1 + order[b], &block(b)))
                .fold(cost(0, &tour), f64::max)
        })
        .fold(f64::INFINITY, f64::min);
        assert!(lb <= plan, "bound {lb}, a plan {plan}");
    }

    #[test]
    fn the_forest_bound_beats_the_round_trip_bound_when_routes_are_long() {
        // One depot at the centre of a circle of 400 tasks: the round trip bound is 2, while
        // the forest is one spoke (1) and nearly the whole circumference, and the way home is
        // another spoke: the bound is nearly the optimal tour.
        let mut pts = vec![[0.0, 0.0]];
        pts.extend((0..400).map(|i| {
            let a = i as f64 / 400.0 * std::f64::consts::TAU;
            [a.cos(), a.sin()]
        }));
        let m = Euclid::new(pts.clone());
        let lb = bound_on(&m, Some(&plane(&pts)), 1, 400, true);
        let chords: f64 = (1..400).map(|i| m.dist(i, i + 1)).sum();
        let plan = 1.0 + chords + 1.0;
        // That plan is optimal and the bound meets it, up to rounding.
        assert!(lb > 0.999 * plan, "bound {lb}, a plan {plan}");
        assert!(lb <= plan * (1.0 + 1e-12), "bound {lb}, a plan {plan}");
    }
}
