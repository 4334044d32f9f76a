//! The region bound, where the triangle inequality holds: a cluster of tasks far from most
//! depots must be served by agents that cross to it and back.
//!
//! Take any set R of tasks and an agent g that serves some of them. Along g's route, the walk
//! from the depot to the first task of R is at least `c_g = min_{t∈R} d(g, t)` long, and so is
//! the walk back from the last; between two consecutive tasks of R the walk is at least their
//! distance. So the route costs at least `2 c_g` plus a path through its tasks of R, and the
//! paths of the `j` agents serving R are a spanning forest of R with `j` trees: at least `P_j(R)`,
//! R's minimum spanning tree without its `j − 1` heaviest edges. Each of those agents also has
//! `2 c_g ≤ T`, so
//!
//! ```text
//! T ≥ min over j ≤ |R| of max(2 c_(j), (2 (c_(1) + … + c_(j)) + P_j(R)) / j)
//! ```
//!
//! with `c_(1) ≤ c_(2) ≤ …` the agents' distances to R in order. Any R gives a valid bound; the
//! ones tried are the single-linkage clusters of the tasks (the components of their minimum
//! spanning tree once its heaviest edges are cut), whose own trees are the parts of the tasks'
//! tree inside them, at levels of `2 … 4k` clusters, the largest of each level; and balls of
//! tasks around sampled tasks (`balls`), each with a tree of its own. A single task is the
//! round-trip bound.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::boruvka::{self, UnionFind};
use super::weight;
use crate::metric::Metric;

/// The finest level cuts the tasks' tree into this many clusters per agent.
const FINEST_PER_AGENT: usize = 4;

/// At each level, at most this many of the largest clusters are tried.
const PER_LEVEL: usize = 64;

/// The best region bound over the clusters tried, from the tasks' minimum spanning tree `tree`
/// (lightest first, tasks numbered from 0) and the nodes' coordinates `p` (depots first), with
/// the tasks of the cluster that gives it.
pub(super) fn bound(
    m: &impl Metric,
    p: &[[f64; 3]],
    k: usize,
    tree: &[(u32, u32, f64)],
) -> (f64, Vec<u32>) {
    let n = p.len() - k;
    let mut levels = Vec::new();
    let mut clusters = (FINEST_PER_AGENT * k).min(n.saturating_sub(1));
    while clusters >= 2 {
        levels.push(clusters);
        clusters /= 2;
    }
    let mut sets = UnionFind::new(n);
    let mut joined = 0;
    let mut best = (0.0f64, Vec::new());
    for clusters in levels {
        // The lightest n − clusters edges join the tasks into `clusters` components.
        while joined < n - clusters {
            let (u, v, _) = tree[joined];
            sets.union(u, v);
            joined += 1;
        }
        let root: Vec<u32> = (0..n as u32).map(|t| sets.find(t)).collect();
        let mut size = vec![0u32; n];
        for &r in &root {
            size[r as usize] += 1;
        }
        let mut largest: Vec<u32> = (0..n as u32)
            .filter(|&r| root[r as usize] == r && size[r as usize] >= 2)
            .collect();
        largest.sort_by_key(|&r| (std::cmp::Reverse(size[r as usize]), r));
        largest.truncate(PER_LEVEL);
        // Each tried cluster's place in `largest`, by its root.
        let mut index = vec![None; n];
        for (i, &r) in largest.iter().enumerate() {
            index[r as usize] = Some(i);
        }
        let slot = |r: u32| index[r as usize];
        let mut members = vec![Vec::new(); largest.len()];
        for (t, &r) in root.iter().enumerate() {
            if let Some(i) = slot(r) {
                members[i].push(t as u32);
            }
        }
        let mut inner = vec![Vec::new(); largest.len()];
        for &(u, _, w) in &tree[..joined] {
            if let Some(i) = slot(root[u as usize]) {
                inner[i].push(w);
            }
        }
        let level = members
            .par_iter()
            .zip(&inner)
            .map(|(r, w)| region(m, p, k, r, w))
            .enumerate()
            .reduce(|| (0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        if level.1 > best.0 {
            best = (level.1, std::mem::take(&mut members[level.0]));
        }
    }
    best
}

/// Ball centres tried: tasks at an even stride through the task list (so mostly where tasks are
/// dense, which is where a ball's bound is strong).
const BALL_CENTRES: usize = 256;

/// Beyond this many tasks the centres thin out in proportion, so that the estimates' work (each
/// O(ball)) stays what it is at this size, under a second, up to the million tasks a problem may
/// hold.
const BALL_CENTRES_FULL_UP_TO: usize = 100_000;

/// The fewest centres tried.
const BALL_CENTRES_MIN: usize = 16;

/// The balls' radii, as fractions of the tasks' extent (the longest side of their bounding box).
const BALL_RADII: [f64; 4] = [0.1, 0.15, 0.25, 0.35];

/// How many of the balls with the highest estimates get their own exact tree.
const BALLS_EXACT: usize = 6;

/// Balls of more tasks than this are not tried: each exact tree is a Borůvka run over the
/// ball's tasks, and at a million tasks the largest balls made the bound several seconds
/// slower; the best ball of the clustered 1000 × 100,000 problem holds about 21,000.
const BALL_MAX_TASKS: usize = 100_000;

/// The best region bound over balls of tasks (those within a radius of a centre). Single-linkage
/// clusters are where the tasks' density breaks; the bound is also strong on a dense part of the
/// map with few depots around it, which a cluster level may cut in pieces or merge with sparse
/// surroundings (on the clustered 1000 × 100,000 problem the best ball is 2.6% above the best
/// cluster). Any set of tasks gives a valid bound, but each needs its own minimum spanning tree:
/// every ball is first estimated from the tasks' tree `tree` (its edges inside the ball, which
/// may miss links that leave it, and the agents' distances to the ball's sphere, not to its
/// tasks), and only the highest estimates get their exact tree and distances. Returns those
/// balls' exact bounds with their tasks, highest first.
pub(super) fn balls(
    m: &impl Metric,
    p: &[[f64; 3]],
    k: usize,
    tree: &[(u32, u32, f64)],
) -> Vec<(f64, Vec<u32>)> {
    let tasks = &p[k..];
    let n = tasks.len();
    if n < 2 {
        return Vec::new();
    }
    let extent = (0..3)
        .map(|axis| {
            let (lo, hi) = tasks
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
                    (lo.min(t[axis]), hi.max(t[axis]))
                });
            hi - lo
        })
        .fold(0.0, f64::max);
    if extent <= 0.0 {
        return Vec::new();
    }
    // The tree's edges by their lower end, so a ball collects its inner edges in O(ball).
    let mut first = vec![0usize; n + 1];
    for e in tree {
        first[e.0.min(e.1) as usize + 1] += 1;
    }
    for t in 0..n {
        first[t + 1] += first[t];
    }
    let mut fill = first.clone();
    let mut by_lower = vec![(0u32, 0.0); tree.len()];
    for e in tree {
        let lower = e.0.min(e.1) as usize;
        by_lower[fill[lower]] = (e.0.max(e.1), e.2);
        fill[lower] += 1;
    }
    let index: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(tasks);
    let candidates: Vec<([f64; 3], f64)> = (0..n)
        .step_by(n.div_ceil(centres_for(n)))
        .flat_map(|c| BALL_RADII.map(|f| (tasks[c], f * extent)))
        .collect();
    let members = |&(centre, radius): &([f64; 3], f64)| -> Vec<u32> {
        index
            .within_unsorted::<SquaredEuclidean>(&centre, radius * radius)
            .iter()
            .map(|x| x.item as u32)
            .collect()
    };
    let mut estimates: Vec<(f64, usize)> = candidates
        .par_iter()
        .enumerate()
        .map_init(
            || vec![false; n],
            |inside, (i, ball)| {
                let r = members(ball);
                if r.len() < 2 || r.len() > BALL_MAX_TASKS {
                    return (0.0, i);
                }
                for &t in &r {
                    inside[t as usize] = true;
                }
                let mut kept: Vec<f64> = r
                    .iter()
                    .flat_map(|&t| &by_lower[first[t as usize]..first[t as usize + 1]])
                    .filter(|e| inside[e.0 as usize])
                    .map(|e| e.1)
                    .collect();
                for &t in &r {
                    inside[t as usize] = false;
                }
                kept.sort_by(f64::total_cmp);
                // The edges that leave the ball are missing: count them as free, the lightest.
                let mut inner = vec![0.0; r.len() - 1 - kept.len()];
                inner.extend(kept);
                let (centre, radius) = *ball;
                let mut reach: Vec<f64> = p[..k]
                    .iter()
                    .map(|d| (dist(d, &centre) - radius).max(0.0))
                    .collect();
                reach.sort_by(f64::total_cmp);
                (crossing_bound(&reach, r.len(), &inner), i)
            },
        )
        .collect();
    estimates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    estimates.truncate(BALLS_EXACT);
    let mut exact: Vec<(f64, Vec<u32>)> = estimates
        .par_iter()
        .filter_map(|&(_, i)| {
            let r = members(&candidates[i]);
            if r.len() < 2 || r.len() > BALL_MAX_TASKS {
                return None;
            }
            let points: Vec<[f64; 3]> = r.iter().map(|&t| tasks[t as usize]).collect();
            let mut inner: Vec<f64> = boruvka::forest(&points, 0)
                .iter()
                .map(|&(u, v)| weight(m, k + r[u as usize] as usize, k + r[v as usize] as usize))
                .collect();
            inner.sort_by(f64::total_cmp);
            Some((region(m, p, k, &r, &inner), r))
        })
        .collect();
    exact.sort_by(|a, b| b.0.total_cmp(&a.0));
    exact
}

/// How many ball centres a problem of `n` tasks tries.
fn centres_for(n: usize) -> usize {
    let thinned = BALL_CENTRES * BALL_CENTRES_FULL_UP_TO / n.max(1);
    thinned.clamp(BALL_CENTRES_MIN, BALL_CENTRES)
}

/// The straight-line distance between two points of the nodes' coordinates.
fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The bound from one region: its tasks `r` and its tree's edge weights `inner`, lightest first.
pub(super) fn region(m: &impl Metric, p: &[[f64; 3]], k: usize, r: &[u32], inner: &[f64]) -> f64 {
    let points: Vec<[f64; 3]> = r.iter().map(|&t| p[k + t as usize]).collect();
    let near: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points);
    let mut reach: Vec<f64> = (0..k)
        .map(|g| {
            let i = near.nearest_one::<SquaredEuclidean>(&p[g]).item as usize;
            weight(m, g, k + r[i] as usize)
        })
        .collect();
    reach.sort_by(f64::total_cmp);
    crossing_bound(&reach, r.len(), inner)
}

/// The region formula of the module's doc for a region of `size` tasks, from the agents'
/// distances to it (`reach`, ascending) and its tree's `size − 1` edge weights (`inner`,
/// lightest first).
fn crossing_bound(reach: &[f64], size: usize, inner: &[f64]) -> f64 {
    // `lightest[e]`: the weight of the region's e lightest tree edges.
    let mut lightest = Vec::with_capacity(inner.len() + 1);
    lightest.push(0.0);
    for &w in inner {
        lightest.push(lightest[lightest.len() - 1] + w);
    }
    crossing(reach, reach, size, &lightest, 0.0).0
}

/// `min over j of max(2 reach_(j), (2 (legs_(1) + … + legs_(j)) + lightest[size − j] + offset) / j)`
/// and the j that attains it: the region formula with each serving agent's two legs into the
/// region priced `legs` (ascending) and the paths through it `lightest[e]` (the weight of its
/// tree's e lightest edges) plus `offset`; with penalties (`held_karp::region`) the legs and the
/// tree are penalized and `offset` takes the penalties back.
pub(super) fn crossing(
    reach: &[f64],
    legs: &[f64],
    size: usize,
    lightest: &[f64],
    offset: f64,
) -> (f64, usize) {
    let (mut best, mut crossing) = ((f64::INFINITY, 0), 0.0);
    for j in 1..=reach.len().min(size) {
        crossing += legs[j - 1];
        let paths = lightest[size - j];
        let share = (2.0 * crossing + paths + offset) / j as f64;
        let value = (2.0 * reach[j - 1]).max(share);
        if value < best.0 {
            best = (value, j);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_centres_thin_out_beyond_the_full_size_and_never_below_the_minimum() {
        assert_eq!(centres_for(5), BALL_CENTRES);
        assert_eq!(centres_for(BALL_CENTRES_FULL_UP_TO), BALL_CENTRES);
        assert_eq!(centres_for(1_000_000), BALL_CENTRES / 10);
        assert_eq!(centres_for(usize::MAX / BALL_CENTRES), BALL_CENTRES_MIN);
    }
}
