//! Held and Karp's node penalties on the spanning-forest bound and on the region bound: the
//! same tree arguments, made to charge for what a route is and a tree is not (`region` for the
//! regions').
//!
//! The forest bound (the parent module) leaves a spanning tree when each route drops its last
//! leg, and a minimum spanning tree is free to give a task one edge or five, while in a plan
//! every task has exactly two. So give each task a penalty `π_t` and weigh each edge `{u, v}`
//! as `d(u, v) + π_u + π_v` (the merged depot node `S` has no penalty). Every task meets two
//! edges of the plan, so the plan's penalized length is its length plus `2 Σ π`. Split the
//! plan as before into the tree of its dropped-leg paths and its `j` last legs (one per working
//! route): the tree weighs at least the penalized minimum spanning tree `MST_π` over the tasks
//! and `S` (an edge from `S` to a task weighing its nearest depot's distance), and route g's
//! last leg, from some task t home, at least `h_g = min_t (d(t, g) + π_t)`. So, for any `π`,
//!
//! ```text
//! total(plan) ≥ MST_π − 2 Σ π + Σ over the working agents of h_g
//! max(plan)   ≥ min over j of (MST_π − 2 Σ π + the j smallest h_g) / j.
//! ```
//!
//! With `π = 0` this is the forest bound with its legs home. Penalties that push the tree's
//! degrees towards two raise it: a subgradient step moves each `π_t` by the task's degree in
//! the tree (plus one for each agent whose way home it is) minus two. Held and Karp's one-tree
//! bound for the travelling salesman is the same construction; on random points it closes most
//! of the distance between the tree (0.63 √(nA)) and the tour (0.71 √(nA)), and on the uniform
//! 1000 × 100,000 problem it raises this bound by a tenth (BENCHMARKS.md).
//!
//! The steps only choose `π`, so they may be approximate: their trees come from Kruskal on the
//! tasks' nearest neighbours and the edges to `S` (the ways home are exact). The bound is then
//! evaluated once, exactly: the penalized tree by Borůvka over a k-d tree
//! (`boruvka::Penalized`, whose boxes bound every edge into them by the straight-line gap and
//! the least penalty inside), and each `h_g` by a penalized nearest-task query. Only symmetric
//! metrics with coordinates (the plane, the sphere), since the tree's edges are undirected.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::boruvka::{self, Penalized, UnionFind};
use super::regions;
use crate::metric::Metric;

/// Subgradient steps.
const STEPS: usize = 50;

/// Each task's nearest tasks, whose edges the steps' trees are drawn from.
const NEIGHBOURS: usize = 10;

/// The first step, as a multiple of the mean edge of the unpenalized tree; each later step is
/// `DECAY` times the one before. Larger steps move the penalties further than the nearest
/// neighbours' trees can follow: the exact tree then finds long edges between tasks whose
/// penalties fell, and the bound drops below the forest's (clustered 1000 × 100,000: a first
/// step of 2.0 proved 11.8, 0.2 proved 18.9, against 17.3 with no penalties).
const FIRST_STEP: f64 = 0.3;
const DECAY: f64 = 0.92;

/// The bound on the makespan from the penalties (the module's doc), for `k` agents and `n`
/// tasks at `points` (depots first; the metric's order is straight-line order), where no two
/// nodes are nearer by `m` than `per_chord` times their straight-line distance; none if `halt`
/// says so between two steps.
pub(super) fn bound(
    m: &impl Metric,
    points: &[[f64; 3]],
    per_chord: f64,
    k: usize,
    n: usize,
    halt: &(impl Fn() -> bool + Sync),
) -> Option<f64> {
    if n < 2 || k == 0 {
        return Some(0.0);
    }
    let graph = Graph::new(m, points, k, n);
    let root = graph.root.as_deref();
    let mut look = Penalized::new(&points[k..], root, per_chord);
    let pen = graph.penalties(m, points, &mut look, halt)?;
    Some(penalized_forest(m, points, k, n, &mut look, &pen))
}

/// The forest formula of the module's doc for the penalties `pen` (one per task), exactly, with
/// `look` over the tasks and their edges to the root: it holds whatever the penalties are.
fn penalized_forest(
    m: &impl Metric,
    points: &[[f64; 3]],
    k: usize,
    n: usize,
    look: &mut Penalized,
    pen: &[f64],
) -> f64 {
    look.set(pen);
    let tree: f64 = look
        .tree_edges(&|a, b| m.dist(k + a as usize, k + b as usize))
        .iter()
        .sum();
    let homes: Vec<f64> = (0..k)
        .into_par_iter()
        .map(|g| look.nearest(&points[g], &|j| m.dist(g, k + j as usize)).0)
        .collect();
    let base = tree - 2.0 * pen.iter().sum::<f64>();
    makespan(base, homes, n).0
}

/// The region bound (`regions`, the module's doc there) of the tasks `members` with penalties:
/// for any `π` on them, an agent serving some of the region's tasks walks in to one and out
/// from one, at least `h_g = min_t (d(g, t) + π_t)` each way once the penalties of the tasks
/// at the paths' ends are added, and the paths through the region, penalized, weigh at least
/// the penalized forest of `j` trees, less `2 Σ π`. So, with `c_g` the plain distance to the
/// region and `P_{j,π}` the penalized tree without its `j − 1` heaviest edges,
///
/// ```text
/// max(plan) ≥ min over j of max(2 c_(j), (2 (h_(1) + … + h_(j)) + P_{j,π} − 2 Σ π) / j).
/// ```
///
/// The steps choose `π` on the region's own sparse graph (its nearest neighbours and its
/// tree, so that it is connected), towards degree two counting the legs in; the bound is then
/// evaluated exactly as the forest's is. Dense regions with few depots around them are where
/// the region bound binds, and there, as for the forest, a tree gives some tasks one edge and
/// others five (the clustered 1000 × 100,000 problem's best region: 9% higher, BENCHMARKS.md).
/// None if `halt` says so between two steps.
pub(super) fn region(
    m: &impl Metric,
    points: &[[f64; 3]],
    per_chord: f64,
    k: usize,
    members: &[u32],
    halt: &(impl Fn() -> bool + Sync),
) -> Option<f64> {
    let size = members.len();
    if size < 2 || k == 0 {
        return Some(0.0);
    }
    let region = Region::new(m, points, k, members);
    let mut edges = near_edges(&region.sub, &|a, b| region.dist(a, b));
    edges.extend(
        boruvka::forest(&region.sub, 0)
            .into_iter()
            .map(|(a, b)| (a.min(b), a.max(b), region.dist(a, b))),
    );
    edges.par_sort_unstable_by(|x, y| (x.0, x.1).cmp(&(y.0, y.1)));
    edges.dedup_by_key(|e| (e.0, e.1));
    let graph = Graph {
        edges,
        root: None,
        k,
        n: size,
    };
    let mut look = Penalized::new(&region.sub, None, per_chord);
    let reach = ascending(region.ways(&look));
    let mut best = (f64::NEG_INFINITY, vec![0.0; size]);
    let mut pen = vec![0.0; size];
    let mut step = 0.0;
    for s in 0..STEPS {
        if halt() {
            return None;
        }
        let tree = graph.kruskal(&pen);
        look.set(&pen);
        let homes = region.ways(&look);
        let mut by_leg: Vec<usize> = (0..k).collect();
        by_leg.sort_by(|&a, &b| homes[a].0.total_cmp(&homes[b].0).then(a.cmp(&b)));
        let legs: Vec<f64> = by_leg.iter().map(|&g| homes[g].0).collect();
        let lightest = prefix_sums(tree.iter().map(|e| e.0));
        let offset = -2.0 * pen.iter().sum::<f64>();
        let (estimate, working) = regions::crossing(&reach, &legs, size, &lightest, offset);
        if estimate > best.0 {
            best = (estimate, pen.clone());
        }
        if s == 0 {
            step = FIRST_STEP * lightest[size - 1] / size as f64;
        }
        // The paths are the forest's first `size − working` edges; each working agent's two
        // legs meet its nearest task.
        let mut degree = degrees(&tree[..(size - working).min(tree.len())], size);
        for &g in &by_leg[..working] {
            degree[homes[g].1 as usize] += 2;
        }
        let mut moved = false;
        for (p, &d) in pen.iter_mut().zip(&degree) {
            if d != 2 {
                *p += step * (d as f64 - 2.0);
                moved = true;
            }
        }
        if !moved {
            break;
        }
        step *= DECAY;
    }
    Some(penalized_region(&region, per_chord, &best.1))
}

/// A region's tasks as points of their own (numbered from 0 in `members`' order), for its
/// penalized trees and the agents' ways in.
struct Region<'a, M> {
    m: &'a M,
    /// All nodes, depots first.
    points: &'a [[f64; 3]],
    k: usize,
    members: &'a [u32],
    sub: Vec<[f64; 3]>,
}

impl<'a, M: Metric> Region<'a, M> {
    fn new(m: &'a M, points: &'a [[f64; 3]], k: usize, members: &'a [u32]) -> Region<'a, M> {
        let sub = members.iter().map(|&t| points[k + t as usize]).collect();
        Region {
            m,
            points,
            k,
            members,
            sub,
        }
    }

    /// The metric's node of the region's task `i`.
    fn node(&self, i: u32) -> usize {
        self.k + self.members[i as usize] as usize
    }

    fn dist(&self, a: u32, b: u32) -> f64 {
        self.m.dist(self.node(a), self.node(b))
    }

    /// Each agent's least `d(g, t) + π_t` over the region's tasks (`look`'s penalties), and the
    /// task that attains it.
    fn ways(&self, look: &Penalized) -> Vec<(f64, u32)> {
        (0..self.k)
            .into_par_iter()
            .map(|g| look.nearest(&self.points[g], &|j| self.m.dist(g, self.node(j))))
            .collect()
    }
}

/// The values of `ways`, ascending.
fn ascending(ways: Vec<(f64, u32)>) -> Vec<f64> {
    let mut w: Vec<f64> = ways.into_iter().map(|w| w.0).collect();
    w.sort_by(f64::total_cmp);
    w
}

/// The region formula of `region`'s doc for `region` and the penalties `pen` (one per task of
/// it), exactly: it holds whatever the penalties are.
fn penalized_region<M: Metric>(region: &Region<M>, per_chord: f64, pen: &[f64]) -> f64 {
    let mut look = Penalized::new(&region.sub, None, per_chord);
    let reach = ascending(region.ways(&look));
    look.set(pen);
    let mut inner = look.tree_edges(&|a, b| region.dist(a, b));
    inner.sort_by(f64::total_cmp);
    let legs = ascending(region.ways(&look));
    let offset = -2.0 * pen.iter().sum::<f64>();
    regions::crossing(&reach, &legs, region.sub.len(), &prefix_sums(inner), offset).0
}

/// `[0, w_1, w_1 + w_2, …]`.
fn prefix_sums(weights: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut sums = vec![0.0];
    for w in weights {
        sums.push(sums[sums.len() - 1] + w);
    }
    sums
}

/// `min over j ≤ n of (base + the j smallest homes) / j`, and the j that attains it.
fn makespan(base: f64, mut homes: Vec<f64>, n: usize) -> (f64, usize) {
    homes.sort_by(f64::total_cmp);
    let mut sum = base;
    let mut best = (f64::INFINITY, 0);
    for (j, h) in homes.iter().take(n).enumerate() {
        sum += h;
        let share = sum / (j + 1) as f64;
        if share < best.0 {
            best = (share, j + 1);
        }
    }
    best
}

/// The edges from each of `tasks` to its `NEIGHBOURS` nearest (by straight line), lower end
/// first, each once, with its length `dist`.
fn near_edges(
    tasks: &[[f64; 3]],
    dist: &(impl Fn(u32, u32) -> f64 + Sync),
) -> Vec<(u32, u32, f64)> {
    let n = tasks.len();
    let task_tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(tasks);
    let near = NonZero::new(NEIGHBOURS.min(n - 1) + 1).expect("at least one");
    let mut pairs: Vec<(u32, u32)> = (0..n)
        .into_par_iter()
        .flat_map_iter(|t| {
            task_tree
                .nearest_n::<SquaredEuclidean>(&tasks[t], near)
                .into_iter()
                .map(|nb| nb.item as u32)
                .filter(move |&u| u as usize != t)
                .map(move |u| (u.min(t as u32), u.max(t as u32)))
        })
        .collect();
    pairs.par_sort_unstable();
    pairs.dedup();
    pairs
        .into_par_iter()
        .map(|(a, b)| (a, b, dist(a, b)))
        .collect()
}

/// The sparse graph the steps run on: task–task edges to near neighbours and, for the forest
/// bound, each task's edge to its nearest depot.
struct Graph {
    /// (task, task, length) with the lower task first; tasks numbered from 0.
    edges: Vec<(u32, u32, f64)>,
    /// Each task's distance to its nearest depot: its edge to the merged depot node. None for a
    /// region's tree, which has no root.
    root: Option<Vec<f64>>,
    k: usize,
    n: usize,
}

impl Graph {
    fn new(m: &impl Metric, points: &[[f64; 3]], k: usize, n: usize) -> Graph {
        let tasks = &points[k..];
        let depot_tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points[..k]);
        let edges = near_edges(tasks, &|a, b| m.dist(k + a as usize, k + b as usize));
        let root = (0..n)
            .into_par_iter()
            .map(|t| {
                let g = depot_tree.nearest_one::<SquaredEuclidean>(&tasks[t]).item as usize;
                m.dist(g, k + t)
            })
            .collect();
        Graph {
            edges,
            root: Some(root),
            k,
            n,
        }
    }

    /// The penalties of the best of the subgradient steps, by the sparse estimate; `look`
    /// finds each agent's exact penalized way home. None if `halt` says so between two steps.
    fn penalties(
        &self,
        m: &impl Metric,
        points: &[[f64; 3]],
        look: &mut Penalized,
        halt: &impl Fn() -> bool,
    ) -> Option<Vec<f64>> {
        let (k, n) = (self.k, self.n);
        let mut pen = vec![0.0; n];
        let mut best = (f64::NEG_INFINITY, pen.clone());
        let mut step = 0.0;
        for s in 0..STEPS {
            if halt() {
                return None;
            }
            let edges = self.kruskal(&pen);
            let tree: f64 = edges.iter().map(|e| e.0).sum();
            let mut degree = degrees(&edges, n);
            look.set(&pen);
            let (homes, nearest): (Vec<f64>, Vec<u32>) = (0..k)
                .into_par_iter()
                .map(|g| look.nearest(&points[g], &|j| m.dist(g, k + j as usize)))
                .unzip();
            let base = tree - 2.0 * pen.iter().sum::<f64>();
            let (estimate, working) = makespan(base, homes.clone(), n);
            if estimate > best.0 {
                best = (estimate, pen.clone());
            }
            if s == 0 {
                step = FIRST_STEP * tree / n as f64;
            }
            // The agents whose ways home the estimate counts.
            let mut by_home: Vec<usize> = (0..k).collect();
            by_home.sort_by(|&a, &b| homes[a].total_cmp(&homes[b]).then(a.cmp(&b)));
            for &g in &by_home[..working] {
                degree[nearest[g] as usize] += 1;
            }
            let mut moved = false;
            for (p, &d) in pen.iter_mut().zip(&degree) {
                if d != 2 {
                    *p += step * (d as f64 - 2.0);
                    moved = true;
                }
            }
            if !moved {
                break;
            }
            step *= DECAY;
        }
        Some(best.1)
    }

    /// The penalized minimum spanning forest of the sparse graph (with the root, node `n`, if
    /// there is one): its edges (weight, ends) in Kruskal's order, lightest first.
    fn kruskal(&self, pen: &[f64]) -> Vec<(f64, u32, u32)> {
        let n = self.n;
        let m = self.edges.len();
        let roots = self.root.as_ref().map_or(0, Vec::len);
        let mut order: Vec<(f64, u32)> = (0..(m + roots) as u32)
            .into_par_iter()
            .map(|e| {
                let i = e as usize;
                let w = match &self.root {
                    Some(root) if i >= m => root[i - m] + pen[i - m],
                    _ => {
                        let (a, b, d) = self.edges[i];
                        d + (pen[a as usize] + pen[b as usize])
                    }
                };
                (w, e)
            })
            .collect();
        order.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let nodes = n + usize::from(roots > 0);
        let mut sets = UnionFind::new(nodes);
        let mut tree = Vec::with_capacity(nodes - 1);
        for &(w, e) in &order {
            let i = e as usize;
            let (a, b) = if i < m {
                (self.edges[i].0, self.edges[i].1)
            } else {
                ((i - m) as u32, n as u32)
            };
            if sets.union(a, b) {
                tree.push((w, a, b));
                if tree.len() == nodes - 1 {
                    break;
                }
            }
        }
        tree
    }
}

/// Each task's degree in `edges` (node `n`, the root, not counted).
fn degrees(edges: &[(f64, u32, u32)], n: usize) -> Vec<u32> {
    let mut degree = vec![0u32; n];
    for &(_, a, b) in edges {
        for x in [a, b] {
            if (x as usize) < n {
                degree[x as usize] += 1;
            }
        }
    }
    degree
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bound::tests::{
        bound_on, brute_force_makespan, clustered_map, nearest_depot_makespan, plane,
    };
    use crate::metric::neighbors::Candidates;
    use crate::metric::{Euclid, Geographic, EARTH_RADIUS_M};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Kruskal on the complete graph of `n` points and, if there is one, the root (node `n`).
    fn complete_tree(dist: impl Fn(usize, usize) -> f64, pen: &[f64], root: Option<&[f64]>) -> f64 {
        let n = pen.len();
        let mut edges: Vec<(f64, usize, usize)> = Vec::new();
        for a in 0..n {
            if let Some(root) = root {
                edges.push((root[a] + pen[a], a, n));
            }
            for b in a + 1..n {
                edges.push((dist(a, b) + pen[a] + pen[b], a, b));
            }
        }
        edges.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut sets = UnionFind::new(n + 1);
        edges
            .iter()
            .filter(|e| sets.union(e.1 as u32, e.2 as u32))
            .map(|e| e.0)
            .sum()
    }

    /// The region bound of `members` without penalties, from their exact tree.
    fn plain_region(m: &impl Metric, p: &[[f64; 3]], k: usize, members: &[u32]) -> f64 {
        let sub: Vec<[f64; 3]> = members.iter().map(|&t| p[k + t as usize]).collect();
        let node = |i: u32| k + members[i as usize] as usize;
        let mut inner: Vec<f64> = boruvka::forest(&sub, 0)
            .iter()
            .map(|&(a, b)| m.dist(node(a), node(b)))
            .collect();
        inner.sort_by(f64::total_cmp);
        regions::region(m, p, k, members, &inner)
    }

    /// Asserts that the bounds with the chosen and with random penalties are at most `opt`.
    fn at_most_optimum(opt: f64, chosen: f64, random: f64, what: impl Fn() -> String) {
        for (penalties, bound) in [("chosen", chosen), ("random", random)] {
            assert!(
                bound <= opt * (1.0 + 1e-12),
                "{} with {penalties} penalties {bound} > optimum {opt}",
                what()
            );
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn penalized_trees_and_ways_home_are_exact_on_the_plane_and_the_sphere() {
        // Penalties as large as the gaps between points, of both signs: the k-d boxes' floors
        // must still never skip a lighter edge.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..40 {
            let n = rng.random_range(2..120);
            let sphere = case % 2 == 1;
            let side = if sphere { 30.0 } else { 10.0 };
            let pts: Vec<[f64; 2]> = (0..n + 1)
                .map(|_| [rng.random_range(0.0..side), rng.random_range(0.0..side)])
                .collect();
            type Dist = Box<dyn Fn(usize, usize) -> f64 + Sync>;
            let (spatial, per_chord, dist): (Vec<[f64; 3]>, f64, Dist) = if sphere {
                let g = Geographic::new(&pts);
                (
                    g.unit_vectors(),
                    EARTH_RADIUS_M,
                    Box::new(move |a, b| g.dist(a, b)),
                )
            } else {
                let m = Euclid::new(pts.clone());
                (plane(&pts), 1.0, Box::new(move |a, b| m.dist(a, b)))
            };
            // Node 0 is a depot; the tasks are nodes 1..=n.
            let scale = dist(1, 2).max(1e-9);
            let pen: Vec<f64> = (0..n).map(|_| rng.random_range(-scale..scale)).collect();
            let root: Vec<f64> = (0..n).map(|t| dist(0, t + 1)).collect();
            // With the root (the forest's tree) and without (a region's).
            for root in [Some(&root[..]), None] {
                let mut look = Penalized::new(&spatial[1..], root, per_chord);
                look.set(&pen);
                let edges = look.tree_edges(&|a, b| dist(a as usize + 1, b as usize + 1));
                assert_eq!(edges.len(), n - usize::from(root.is_none()));
                let tree: f64 = edges.iter().sum();
                let want = complete_tree(|a, b| dist(a + 1, b + 1), &pen, root);
                assert!(
                    close(tree, want),
                    "case {case}: tree {tree}, Kruskal {want}"
                );
            }
            let mut look = Penalized::new(&spatial[1..], Some(&root), per_chord);
            look.set(&pen);
            let (home, _) = look.nearest(&spatial[0], &|j| dist(0, j as usize + 1));
            let want = (0..n)
                .map(|t| dist(0, t + 1) + pen[t])
                .fold(f64::INFINITY, f64::min);
            assert!(close(home, want), "case {case}: home {home}, scan {want}");
        }
    }

    #[test]
    fn the_penalized_bound_never_exceeds_the_optimum_of_tiny_problems() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let mut above = 0;
        for case in 0..200 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(2..8);
            let sphere = case % 3 == 2;
            let side = if sphere { 40.0 } else { 10.0 };
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|_| [rng.random_range(0.0..side), rng.random_range(0.0..side)])
                .collect();
            // Any penalties give a bound: some of both signs, as large as the gaps.
            let unit: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            fn random(
                m: &impl Metric,
                spatial: &[[f64; 3]],
                per_chord: f64,
                (k, n): (usize, usize),
                unit: &[f64],
            ) -> f64 {
                let root = Graph::new(m, spatial, k, n).root.expect("a root");
                let mut look = Penalized::new(&spatial[k..], Some(&root), per_chord);
                let pen: Vec<f64> = unit.iter().map(|u| u * m.dist(k, k + 1)).collect();
                penalized_forest(m, spatial, k, n, &mut look, &pen)
            }
            let (penalized, random, opt, forest) = if sphere {
                let g = Geographic::new(&pts);
                let spatial = g.unit_vectors();
                (
                    bound(&g, &spatial, EARTH_RADIUS_M, k, n, &|| false).unwrap(),
                    random(&g, &spatial, EARTH_RADIUS_M, (k, n), &unit),
                    brute_force_makespan(&g, k, n),
                    bound_on(&g, Some(&spatial), k, n, true),
                )
            } else {
                let m = Euclid::new(pts.clone());
                let spatial = plane(&pts);
                (
                    bound(&m, &spatial, 1.0, k, n, &|| false).unwrap(),
                    random(&m, &spatial, 1.0, (k, n), &unit),
                    brute_force_makespan(&m, k, n),
                    bound_on(&m, Some(&spatial), k, n, true),
                )
            };
            at_most_optimum(opt, penalized, random, || {
                format!("case {case}: forest bound")
            });
            if penalized > forest * (1.0 + 1e-9) {
                above += 1;
            }
        }
        // Where it beats every other bound it is the one being checked.
        assert!(
            above > 20,
            "the penalties beat the other bounds {above} times"
        );
    }

    #[test]
    fn penalties_raise_the_forest_bound_where_routes_are_long_and_stay_below_a_plan() {
        // 4 agents and 2000 tasks uniform in a 100 × 100 square: 500 tasks a route, where the
        // forest bound is the strong one.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (k, n) = (4, 2000);
        let pts: Vec<[f64; 2]> = (0..k + n)
            .map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)])
            .collect();
        let m = Euclid::new(pts.clone());
        let spatial = plane(&pts);
        let penalized = bound(&m, &spatial, 1.0, k, n, &|| false).unwrap();
        let forest = bound_on(&m, Some(&spatial), k, n, true);
        assert!(
            penalized > 1.05 * forest,
            "penalized {penalized}, forest {forest}"
        );
        let plan = nearest_depot_makespan(&m, &pts, k, n);
        assert!(penalized <= plan, "bound {penalized}, a plan {plan}");
        // Told to halt, the steps prove nothing rather than a bound from fewer steps than asked.
        assert_eq!(bound(&m, &spatial, 1.0, k, n, &|| true), None);
        let all: Vec<u32> = (0..n as u32).collect();
        assert_eq!(region(&m, &spatial, 1.0, k, &all, &|| true), None);
        assert!(region(&m, &spatial, 1.0, k, &all, &|| false).is_some());
    }

    #[test]
    fn the_penalized_region_bound_never_exceeds_the_optimum_of_tiny_problems() {
        // Depots spread wide and tasks in one or two tight clusters, as for the ball bound;
        // the region is every task, or a random part of them.
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut above = 0;
        for case in 0..300 {
            let k = rng.random_range(1..4);
            let n = rng.random_range(2..8);
            let sphere = case % 3 == 2;
            let (side, spread) = if sphere { (60.0, 4.0) } else { (40.0, 2.0) };
            let centres = [
                [rng.random_range(0.0..side), rng.random_range(0.0..side)],
                [rng.random_range(0.0..side), rng.random_range(0.0..side)],
            ];
            let pts: Vec<[f64; 2]> = (0..k + n)
                .map(|i| {
                    let c = centres[i % (1 + case % 2)];
                    if i < k {
                        [rng.random_range(0.0..side), rng.random_range(0.0..side)]
                    } else {
                        [
                            c[0] + rng.random_range(-spread..spread),
                            c[1] + rng.random_range(-spread..spread),
                        ]
                    }
                })
                .collect();
            let mut members: Vec<u32> = (0..n as u32).filter(|_| rng.random_bool(0.7)).collect();
            if members.len() < 2 || case % 4 == 0 {
                members = (0..n as u32).collect();
            }
            // Any penalties give a bound: some of both signs, as large as the gaps.
            let unit: Vec<f64> = members
                .iter()
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let (penalized, plain, random, opt) = if sphere {
                let g = Geographic::new(&pts);
                let spatial = g.unit_vectors();
                let pen: Vec<f64> = unit.iter().map(|u| u * g.dist(k, k + 1)).collect();
                (
                    region(&g, &spatial, EARTH_RADIUS_M, k, &members, &|| false).unwrap(),
                    plain_region(&g, &spatial, k, &members),
                    penalized_region(
                        &Region::new(&g, &spatial, k, &members),
                        EARTH_RADIUS_M,
                        &pen,
                    ),
                    brute_force_makespan(&g, k, n),
                )
            } else {
                let m = Euclid::new(pts.clone());
                let spatial = plane(&pts);
                let pen: Vec<f64> = unit.iter().map(|u| u * m.dist(k, k + 1)).collect();
                (
                    region(&m, &spatial, 1.0, k, &members, &|| false).unwrap(),
                    plain_region(&m, &spatial, k, &members),
                    penalized_region(&Region::new(&m, &spatial, k, &members), 1.0, &pen),
                    brute_force_makespan(&m, k, n),
                )
            };
            at_most_optimum(opt, penalized, random, || {
                format!("case {case}: region bound")
            });
            if penalized > plain * (1.0 + 1e-9) {
                above += 1;
            }
        }
        assert!(
            above > 20,
            "the penalties raised the region bound {above} times"
        );
    }

    #[test]
    fn penalties_raise_the_best_ball_of_a_clustered_map_and_stay_below_a_plan() {
        let (k, n) = (100, 8000);
        let pts = clustered_map(k, n);
        let m = Euclid::new(pts.clone());
        let spatial = plane(&pts);
        let cands = Candidates::spatial(&spatial, k, 1, 0);
        let certificate = super::super::certificate(
            &m,
            super::super::Points::Spatial(&spatial),
            &cands,
            k,
            n,
            true,
        );
        let ball = &certificate.regions[0];
        let plain = plain_region(&m, &spatial, k, ball);
        assert!(plain <= certificate.value * (1.0 + 1e-12));
        // Above every bound without penalties (here the forest's, 1% above the ball's).
        let penalized = region(&m, &spatial, 1.0, k, ball, &|| false).unwrap();
        assert!(
            penalized > 1.05 * certificate.value,
            "penalized {penalized}, plain {plain}, the bounds without penalties {}",
            certificate.value
        );
        let plan = nearest_depot_makespan(&m, &pts, k, n);
        assert!(penalized <= plan, "bound {penalized}, a plan {plan}");
    }
}
