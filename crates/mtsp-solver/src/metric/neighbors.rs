//! Candidate lists: for each task, its nearest depots and its nearest other tasks.
//!
//! Every move the search tries is drawn from these lists, which is what keeps a pass
//! O(n · M) instead of O(n · k). Plane problems query k-d trees; matrix problems partially sort
//! each row. Ties are broken by node number so the lists, and so the search, are deterministic.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::metric::Metric;

/// Nearest-depot and nearest-task lists, flattened: O(n · (M + K)) memory.
pub struct Candidates {
    depots_per_task: usize,
    tasks_per_task: usize,
    depots: Vec<u32>,
    tasks: Vec<u32>,
    agents: usize,
}

impl Candidates {
    /// The `m` agents whose depots are nearest to task `t` (a task index, not a node), nearest
    /// first.
    pub fn depots(&self, t: usize) -> &[u32] {
        &self.depots[t * self.depots_per_task..(t + 1) * self.depots_per_task]
    }

    /// The nodes of the `k` tasks nearest to task node `node`, nearest first.
    pub fn tasks(&self, node: usize) -> &[u32] {
        let t = node - self.agents;
        &self.tasks[t * self.tasks_per_task..(t + 1) * self.tasks_per_task]
    }

    /// Builds the lists from plane coordinates. `points` are all nodes, depots first.
    pub fn planar(
        points: &[[f64; 2]],
        agents: usize,
        depots_per_task: usize,
        tasks_per_task: usize,
    ) -> Candidates {
        let spatial: Vec<[f64; 3]> = points.iter().map(|p| [p[0], p[1], 0.0]).collect();
        Candidates::spatial(&spatial, agents, depots_per_task, tasks_per_task)
    }

    /// Builds the lists from points in space whose straight-line order is the metric's order:
    /// the plane (z = 0), or unit vectors on the sphere, where the chord grows with the
    /// great-circle distance.
    pub fn spatial(points: &[[f64; 3]], agents: usize, m: usize, k: usize) -> Candidates {
        let n = points.len() - agents;
        let m = m.clamp(1, agents);
        let k = k.min(n.saturating_sub(1));
        // Agents sharing a depot are one point of the tree, so ties go to the lower index.
        let mut spots: Vec<([f64; 3], Vec<u32>)> = Vec::new();
        let mut spot_of = std::collections::HashMap::new();
        for (a, p) in points[..agents].iter().enumerate() {
            let key = (p[0].to_bits(), p[1].to_bits(), p[2].to_bits());
            let i = *spot_of.entry(key).or_insert_with(|| {
                spots.push((*p, Vec::new()));
                spots.len() - 1
            });
            spots[i].1.push(a as u32);
        }
        let spot_points: Vec<[f64; 3]> = spots.iter().map(|s| s.0).collect();
        let depot_tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&spot_points);
        let task_tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points[agents..]);
        let depots: Vec<u32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|t| {
                let q = points[agents + t];
                let found = depot_tree.nearest_n::<SquaredEuclidean>(&q, nz(m.min(spots.len())));
                let mut list: Vec<u32> = sorted_items(found, m, None)
                    .into_iter()
                    .flat_map(|s| spots[s].1.iter().copied())
                    .collect();
                list.truncate(m);
                list
            })
            .collect();
        let tasks: Vec<u32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|t| {
                let q = points[agents + t];
                sorted_items(
                    task_tree.nearest_n::<SquaredEuclidean>(&q, nz(k + 1)),
                    k,
                    Some(t),
                )
                .into_iter()
                .map(|u| (agents + u) as u32)
            })
            .collect();
        Candidates {
            depots_per_task: m,
            tasks_per_task: k,
            depots,
            tasks,
            agents,
        }
    }

    /// Builds the lists from any metric by scanning rows: O(n · (k + n)), for user matrices.
    pub fn scan(metric: &impl Metric, agents: usize, n: usize, m: usize, k: usize) -> Candidates {
        let m = m.clamp(1, agents);
        let k = k.min(n.saturating_sub(1));
        let depots: Vec<u32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|t| {
                let node = agents + t;
                smallest((0..agents).map(|a| (metric.dist(a, node), a)), m)
                    .into_iter()
                    .map(|a| a as u32)
            })
            .collect();
        let tasks: Vec<u32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|t| {
                let node = agents + t;
                let others = (agents..agents + n)
                    .filter(|&u| u != node)
                    .map(|u| (metric.dist(node, u), u));
                smallest(others, k).into_iter().map(|u| u as u32)
            })
            .collect();
        Candidates {
            depots_per_task: m,
            tasks_per_task: k,
            depots,
            tasks,
            agents,
        }
    }
}

fn nz(n: usize) -> NonZero<usize> {
    NonZero::new(n.max(1)).expect("at least one")
}

/// Orders k-d tree results by (distance, index), drops `skip`, keeps `keep`.
fn sorted_items(
    found: Vec<kiddo::NearestNeighbour<f64, u64>>,
    keep: usize,
    skip: Option<usize>,
) -> Vec<usize> {
    let mut items: Vec<(f64, usize)> = found
        .into_iter()
        .map(|nn| (nn.distance, nn.item as usize))
        .filter(|&(_, i)| Some(i) != skip)
        .collect();
    items.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    items.truncate(keep);
    items.into_iter().map(|(_, i)| i).collect()
}

/// The `keep` smallest (value, index) pairs, ordered by value then index.
fn smallest(items: impl Iterator<Item = (f64, usize)>, keep: usize) -> Vec<usize> {
    let mut all: Vec<(f64, usize)> = items.collect();
    let cmp = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    if keep < all.len() {
        all.select_nth_unstable_by(keep, cmp);
        all.truncate(keep);
    }
    all.sort_by(cmp);
    all.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::{Euclid, Metric};

    #[test]
    fn planar_and_scan_lists_agree() {
        let points: Vec<[f64; 2]> = (0..40)
            .map(|i| {
                let f = i as f64;
                [(f * 7.3) % 11.0, (f * 3.1) % 13.0]
            })
            .collect();
        let agents = 5;
        let a = Candidates::planar(&points, agents, 3, 6);
        let metric = Euclid::new(points.clone());
        let b = Candidates::scan(&metric, agents, 35, 3, 6);
        for t in 0..35 {
            assert_eq!(a.depots(t), b.depots(t), "depots of task {t}");
            let node = agents + t;
            // Distances must agree even where equal distances allow another order.
            let da: Vec<f64> = a
                .tasks(node)
                .iter()
                .map(|&u| metric.dist(node, u as usize))
                .collect();
            let db: Vec<f64> = b
                .tasks(node)
                .iter()
                .map(|&u| metric.dist(node, u as usize))
                .collect();
            assert_eq!(da, db, "tasks of task {t}");
            assert!(!a.tasks(node).contains(&(node as u32)));
        }
    }

    #[test]
    fn many_agents_on_one_depot_are_handled() {
        let mut points = vec![[0.0, 0.0]; 50];
        points.extend((0..10).map(|i| [i as f64, 1.0]));
        let c = Candidates::planar(&points, 50, 5, 3);
        assert_eq!(c.depots(0).len(), 5);
        assert_eq!(c.depots(0), &[0, 1, 2, 3, 4]);
    }
}
