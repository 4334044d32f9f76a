//! The paper's initial partition: each agent first takes its nearest free task, then every
//! other task goes to its nearest depot.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Returns each agent's tasks (as nodes, in ascending order).
///
/// Agents choose in index order, so when two want the same task the lower index gets it. With at
/// least as many tasks as agents every agent gets at least one; with fewer, the agents that come
/// last stay idle.
pub fn nearest_depot_partition(
    metric: &impl Metric,
    points: Option<&[[f64; 2]]>,
    agents: usize,
    tasks: usize,
    cands: &Candidates,
) -> Vec<Vec<u32>> {
    let mut owner: Vec<Option<u32>> = vec![None; tasks];
    let firsts = first_picks(metric, points, agents, tasks);
    for (a, t) in firsts.into_iter().enumerate() {
        if let Some(t) = t {
            owner[t] = Some(a as u32);
        }
    }
    let mut clusters = vec![Vec::new(); agents];
    for (t, o) in owner.into_iter().enumerate() {
        let a = o.unwrap_or_else(|| cands.depots(t)[0]);
        clusters[a as usize].push((agents + t) as u32);
    }
    clusters
}

/// The task each agent takes first: its nearest not yet taken, agents in index order.
fn first_picks(
    metric: &impl Metric,
    points: Option<&[[f64; 2]]>,
    agents: usize,
    tasks: usize,
) -> Vec<Option<usize>> {
    let mut taken = vec![false; tasks];
    let mut picks = Vec::with_capacity(agents);
    let tree: Option<ImmutableKdTree<f64, 2>> =
        points.map(|p| ImmutableKdTree::new_from_slice(&p[agents..]));
    for a in 0..agents {
        if picks.iter().flatten().count() == tasks {
            picks.push(None);
            continue;
        }
        let pick = match (&tree, points) {
            (Some(tree), Some(points)) => {
                // Widen the query until a free task shows up; ties go to the lower index.
                let mut want = 4usize;
                loop {
                    let want_nz = NonZero::new(want.min(tasks)).expect("tasks exist");
                    let mut found: Vec<(f64, usize)> = tree
                        .nearest_n::<SquaredEuclidean>(&points[a], want_nz)
                        .into_iter()
                        .map(|nn| (nn.distance, nn.item as usize))
                        .collect();
                    found.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                    let exhausted = want >= tasks;
                    // Only a prefix strictly closer than the farthest returned is complete.
                    let limit = found.last().map(|f| f.0);
                    let free = found
                        .iter()
                        .find(|&&(d, t)| !taken[t] && (exhausted || Some(d) < limit));
                    if let Some(&(_, t)) = free {
                        break t;
                    }
                    want *= 2;
                }
            }
            _ => (0..tasks)
                .filter(|&t| !taken[t])
                .min_by(|&x, &y| {
                    metric
                        .dist(a, agents + x)
                        .total_cmp(&metric.dist(a, agents + y))
                        .then(x.cmp(&y))
                })
                .expect("a free task exists"),
        };
        taken[pick] = true;
        picks.push(Some(pick));
    }
    picks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;

    fn partition(points: &[[f64; 2]], agents: usize) -> Vec<Vec<u32>> {
        let m = Euclid::new(points.to_vec());
        let n = points.len() - agents;
        let cands = Candidates::planar(points, agents, 1, 0);
        nearest_depot_partition(&m, Some(points), agents, n, &cands)
    }

    #[test]
    fn every_agent_gets_a_task_when_there_are_enough() {
        // Three agents on one spot, tasks all nearest to it.
        let mut pts = vec![[0.0, 0.0]; 3];
        pts.extend([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]]);
        let c = partition(&pts, 3);
        assert!(c.iter().all(|c| !c.is_empty()), "{c:?}");
        assert_eq!(c[0], vec![3, 6]);
        assert_eq!(c[1], vec![4]);
        assert_eq!(c[2], vec![5]);
    }

    #[test]
    fn extra_agents_stay_idle() {
        let pts = vec![[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [9.0, 0.0]];
        let c = partition(&pts, 3);
        assert_eq!(c[0], vec![3]);
        assert!(c[1].is_empty() && c[2].is_empty());
    }

    #[test]
    fn the_remaining_tasks_go_to_their_nearest_depot() {
        let pts = vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [1.0, 0.0],
            [9.0, 0.0],
            [2.0, 0.0],
            [8.0, 0.0],
        ];
        let c = partition(&pts, 2);
        assert_eq!(c[0], vec![2, 4]);
        assert_eq!(c[1], vec![3, 5]);
    }

    #[test]
    fn kd_tree_and_scan_picks_agree() {
        let pts: Vec<[f64; 2]> = (0..60)
            .map(|i| [((i * 13) % 7) as f64, ((i * 5) % 3) as f64])
            .collect();
        let m = Euclid::new(pts.clone());
        let a = first_picks(&m, Some(&pts), 20, 40);
        let b = first_picks(&m, None, 20, 40);
        assert_eq!(a, b);
    }
}
