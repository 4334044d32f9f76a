//! The greedy-edge tour: the start from which 2-opt and Or-opt end closest to optimal.
//!
//! Local search keeps most of the structure it starts from. Chained routes or a nearest-neighbour
//! walk leave long jumps between clusters that moves over nearest-task lists never reach; the
//! greedy matching (shortest candidate edges first, no node of degree three, no early cycle)
//! leaves only short fragments to join, and 2-opt and Or-opt from it end within a few per cent of
//! the optimum where other starts end 10–20 % above it (Johnson & McGeoch's experiments).

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Union–find over node indices, with path halving.
struct Sets {
    parent: Vec<u32>,
}

impl Sets {
    fn find(&mut self, mut a: usize) -> usize {
        while self.parent[a] as usize != a {
            let grand = self.parent[self.parent[a] as usize];
            self.parent[a] = grand;
            a = grand as usize;
        }
        a
    }
}

/// A tour from `depot` through every node of `tasks` (task nodes, each listed once), built by
/// greedy matching over the candidate lists; fragments are joined nearest end first.
pub fn greedy_tour(m: &impl Metric, cands: &Candidates, depot: usize, tasks: &[u32]) -> Vec<u32> {
    if tasks.len() < 3 {
        return tasks.to_vec();
    }
    // Local indices: 0 is the depot, 1.. the tasks in the given order.
    let mut local = std::collections::HashMap::with_capacity(tasks.len());
    for (i, &t) in tasks.iter().enumerate() {
        local.insert(t, i + 1);
    }
    let node = |i: usize| if i == 0 { depot } else { tasks[i - 1] as usize };
    let size = tasks.len() + 1;
    let mut edges: Vec<(f64, u32, u32)> = Vec::new();
    for (i, &t) in tasks.iter().enumerate() {
        for &u in cands.tasks(t as usize) {
            if let Some(&j) = local.get(&u) {
                let (a, b) = ((i + 1).min(j), (i + 1).max(j));
                edges.push((m.dist(t as usize, u as usize), a as u32, b as u32));
            }
        }
    }
    edges.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    edges.dedup_by(|a, b| a.1 == b.1 && a.2 == b.2);

    let mut links = vec![[u32::MAX; 2]; size];
    let mut degree = vec![0u8; size];
    let mut sets = Sets {
        parent: (0..size as u32).collect(),
    };
    let link = |links: &mut Vec<[u32; 2]>, degree: &mut Vec<u8>, a: usize, b: usize| {
        links[a][degree[a] as usize] = b as u32;
        links[b][degree[b] as usize] = a as u32;
        degree[a] += 1;
        degree[b] += 1;
    };
    for &(_, a, b) in &edges {
        let (a, b) = (a as usize, b as usize);
        if degree[a] < 2 && degree[b] < 2 {
            let (ra, rb) = (sets.find(a), sets.find(b));
            if ra != rb {
                sets.parent[ra] = rb as u32;
                link(&mut links, &mut degree, a, b);
            }
        }
    }

    // Join the fragments (single nodes, the depot among them, count as fragments): from the
    // free end of the growing path, to the nearest free end of another fragment.
    let mut ends: Vec<usize> = (0..size).filter(|&i| degree[i] < 2).collect();
    let mut used = vec![false; size];
    let walk_end = |links: &Vec<[u32; 2]>, degree: &Vec<u8>, start: usize| {
        // The other end of the fragment that has `start` as an end.
        let (mut prev, mut cur) = (usize::MAX, start);
        loop {
            let next = (0..degree[cur] as usize)
                .map(|s| links[cur][s] as usize)
                .find(|&v| v != prev);
            match next {
                Some(v) => {
                    prev = cur;
                    cur = v;
                }
                None => return cur,
            }
        }
    };
    let mut tail = walk_end(&links, &degree, 0);
    used[sets.find(0)] = true;
    loop {
        let mut best: Option<(f64, usize)> = None;
        ends.retain(|&e| !used[sets.find(e)]);
        for &e in &ends {
            let d = m.dist(node(tail), node(e));
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, e));
            }
        }
        let Some((_, e)) = best else { break };
        let far = walk_end(&links, &degree, e);
        let root = sets.find(e);
        used[root] = true;
        link(&mut links, &mut degree, tail, e);
        tail = far;
    }

    // Read the path off from the depot; it may leave the depot by either edge.
    let mut order = Vec::with_capacity(tasks.len());
    let (mut prev, mut cur) = (0usize, links[0][0] as usize);
    loop {
        order.push(node(cur) as u32);
        let next = (0..degree[cur] as usize)
            .map(|s| links[cur][s] as usize)
            .find(|&v| v != prev);
        match next {
            Some(v) if v != 0 => {
                prev = cur;
                cur = v;
            }
            _ => break,
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclid;
    use crate::tour::tour_cost;

    fn scattered(n: usize) -> Vec<[f64; 2]> {
        let mut points = vec![[50.0, 50.0]];
        let mut x = 7u64;
        for _ in 0..n {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let a = (x >> 33) as f64 / (1u64 << 31) as f64;
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let b = (x >> 33) as f64 / (1u64 << 31) as f64;
            // Four clusters, where a walk between them is what matters.
            let c = [(10.0, 10.0), (90.0, 15.0), (20.0, 85.0), (80.0, 80.0)][(x >> 7) as usize % 4];
            points.push([c.0 + 8.0 * a, c.1 + 8.0 * b]);
        }
        points
    }

    #[test]
    fn the_tour_visits_every_task_once() {
        for n in [3, 4, 10, 200] {
            let points = scattered(n);
            let cands = Candidates::planar(&points, 1, 1, 8);
            let m = Euclid::new(points);
            let tasks: Vec<u32> = (1..=n as u32).collect();
            let mut tour = greedy_tour(&m, &cands, 0, &tasks);
            assert_eq!(tour.len(), n);
            tour.sort_unstable();
            assert_eq!(tour, tasks);
        }
    }

    #[test]
    fn a_subset_tour_stays_in_the_subset() {
        let points = scattered(100);
        let cands = Candidates::planar(&points, 1, 1, 8);
        let m = Euclid::new(points);
        let tasks: Vec<u32> = (1..=100).filter(|t| t % 3 == 0).collect();
        let mut tour = greedy_tour(&m, &cands, 0, &tasks);
        tour.sort_unstable();
        assert_eq!(tour, tasks);
    }

    #[test]
    fn greedy_beats_the_index_order_by_far() {
        let points = scattered(400);
        let cands = Candidates::planar(&points, 1, 1, 8);
        let m = Euclid::new(points);
        let tasks: Vec<u32> = (1..=400).collect();
        let greedy = tour_cost(&m, 0, &greedy_tour(&m, &cands, 0, &tasks));
        let index = tour_cost(&m, 0, &tasks);
        assert!(greedy < 0.25 * index, "{greedy} vs {index}");
    }
}
