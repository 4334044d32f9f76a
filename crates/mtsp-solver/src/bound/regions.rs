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
//! tree inside them, at levels of `2 … 4k` clusters, the largest of each level. A single task
//! is the round-trip bound.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::boruvka::UnionFind;
use super::weight;
use crate::metric::Metric;

/// The finest level cuts the tasks' tree into this many clusters per agent.
const FINEST_PER_AGENT: usize = 4;

/// At each level, at most this many of the largest clusters are tried.
const PER_LEVEL: usize = 64;

/// The best region bound over the clusters tried, from the tasks' minimum spanning tree `tree`
/// (lightest first, tasks numbered from 0) and the nodes' coordinates `p` (depots first).
pub(super) fn bound(m: &impl Metric, p: &[[f64; 3]], k: usize, tree: &[(u32, u32, f64)]) -> f64 {
    let n = p.len() - k;
    let mut levels = Vec::new();
    let mut clusters = (FINEST_PER_AGENT * k).min(n.saturating_sub(1));
    while clusters >= 2 {
        levels.push(clusters);
        clusters /= 2;
    }
    let mut sets = UnionFind::new(n);
    let mut joined = 0;
    let mut best = 0.0f64;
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
            .reduce(|| 0.0, f64::max);
        best = best.max(level);
    }
    best
}

/// The bound from one region: its tasks `r` and its tree's edge weights `inner`, lightest first.
fn region(m: &impl Metric, p: &[[f64; 3]], k: usize, r: &[u32], inner: &[f64]) -> f64 {
    let points: Vec<[f64; 3]> = r.iter().map(|&t| p[k + t as usize]).collect();
    let near: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points);
    let mut reach: Vec<f64> = (0..k)
        .map(|g| {
            let i = near.nearest_one::<SquaredEuclidean>(&p[g]).item as usize;
            weight(m, g, k + r[i] as usize)
        })
        .collect();
    reach.sort_by(f64::total_cmp);
    // `lightest[e]`: the weight of the region's e lightest tree edges.
    let mut lightest = Vec::with_capacity(inner.len() + 1);
    lightest.push(0.0);
    for &w in inner {
        lightest.push(lightest[lightest.len() - 1] + w);
    }
    let (mut best, mut crossing) = (f64::INFINITY, 0.0);
    for j in 1..=k.min(r.len()) {
        crossing += reach[j - 1];
        let paths = lightest[r.len() - j];
        let share = (2.0 * crossing + paths) / j as f64;
        best = best.min((2.0 * reach[j - 1]).max(share));
    }
    best
}
