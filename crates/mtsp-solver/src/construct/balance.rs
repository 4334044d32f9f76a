//! Rebalancing the nearest-depot partition before any tour is built, for problems of more than
//! `FAR_SCAN_TASKS` tasks with separate depots on the plane or the sphere.
//!
//! Why. With depots spread evenly and tasks in dense clusters (BENCHMARKS.md, 1000 × 100,000
//! clustered), a depot's Voronoi cell holds anything from no task to several hundred, and the
//! passes cannot carry that surplus out: a single-task move is accepted only when it lowers the
//! makespan or, failing that, the total, so work leaves only the longest route, and only into a
//! neighbour that stays below it. Around a dense cluster every neighbour is as long, and the
//! routes a few depots away stay short or empty (about one agent in nine idle after the passes
//! and 60 s of improvement there). The giant tour cut (`depots`) balances along one dimension
//! only, so at that density it leaves as many agents idle.
//!
//! How. Each task goes to the candidate depot (its nearest few) minimising distance plus that
//! agent's weight, an additively weighted Voronoi diagram whose cells stay compact. Between
//! rounds each agent's weight moves by its route's estimated excess over the mean, so overloaded
//! agents shed their border tasks to their neighbours, round after round, and work diffuses out
//! of the clusters. A route is estimated without building it: the nearest-neighbour forest of
//! its tasks rooted at its depot (each task priced by the nearest of its candidate neighbours in
//! the same cell, or the depot if nearer) plus the nearest task's way back, O(n · K) per round.
//! The step
//! shrinks over the rounds, and the assignment with the least estimated makespan is kept.
//!
//! In the plane with a budget (`with_grids`, `with_trees`) the weights also move a block of
//! agents at a time, and a route is estimated by the minimum spanning tree of its cell instead:
//! the forest leaves a cell's separate groups of tasks unconnected (each task's nearest
//! neighbour is in its own group), so a cell that straddles a gap looks as cheap as a compact
//! one (at 1000 × 100,000 clustered, levelled forests left the built tours anywhere from a
//! tenth percentile of 23 to a longest of 52). The trees cost about 2.5 s over the rounds there
//! on two cores, which the improvement phase repays (BENCHMARKS.md, "Trees in the balancer");
//! without a budget the passes alone end higher from the trees' start (28.495 against
//! 27.441), so that path keeps the forests.

use rayon::prelude::*;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;

/// Rounds of reassignment: at 1000 × 100,000 about 1.5 s in all, against the passes' tens.
pub const ROUNDS: usize = 120;

/// How many nearest depots a task may be handed to. The passes' five keep the cells compact
/// but leave the surplus of a cluster among the depots nearest it: at 1000 × 100,000 clustered
/// the first plan's estimated makespan fell to 29 with 16 against 33 with 5 (the passes then
/// ended at 28.3 against 33.5).
pub const WIDE_DEPOTS: usize = 16;

/// The first round's weight step, as a share of a route's estimated excess over the mean.
const STEP: f64 = 0.1;

/// The first round's step when routes are estimated by their trees (`with_trees`). A tree
/// weighs more than the forest it contains (at 1000 × 100,000 clustered the mean estimate
/// ends at 23 against 16.8), so the same share of a larger excess moves the weights further;
/// there `STEP` itself left the plan after 400,000 iterations at 26.012 and half of it at 25.598.
const TREE_STEP: f64 = 0.05;

/// Grids of 2 × 2 up to 2^`GRID_LEVELS` a side over the depots (`Balancer::with_grids`).
const GRID_LEVELS: u32 = 4;

/// Each grid cell's mean excess moves its agents' weights by this many times the round's step.
/// At 1000 × 100,000 clustered it left the estimates' column means at 16.1–16.9 (1.0: 15.5–16.8;
/// none: 14.8–16.9) and the plan after 400,000 iterations 0.35% to 1.1% lower on the clustered
/// and uniform problems (BENCHMARKS.md, "A coarse correction").
const GRID_STEP: f64 = 3.0;

/// A weighted nearest-depot assignment of every task, and what its rounds need.
pub struct Balancer<'a> {
    cands: &'a Candidates,
    wide: &'a Candidates,
    agents: usize,
    /// Each task's agent.
    owner: Vec<u32>,
    /// Each task's distance from its agent's depot.
    home: Vec<f64>,
    weight: Vec<f64>,
    /// `depot_dist[t][i]`: from task `t`'s `i`-th depot of `wide` to it.
    depot_dist: Vec<Vec<f64>>,
    /// `task_dist[t][i]`: from task `t` to its `i`-th neighbour of `cands`.
    task_dist: Vec<Vec<f64>>,
    /// Per grid (`with_grids`): its number of cells and each agent's cell.
    grids: Vec<(usize, Vec<u32>)>,
    /// Whether a route is estimated by its cell's spanning tree (`with_trees`).
    trees: bool,
    /// Per task (`with_trees`), its candidate edges `(other task, length)`, an edge both ends
    /// list kept at its lower end only.
    tree_edges: Vec<Vec<(u32, f64)>>,
}

impl<'a> Balancer<'a> {
    /// Starts from `cells` (each agent's task nodes); a task may move to any depot `wide` lists
    /// for it, and is priced against the neighbours `cands` lists.
    pub fn new<M: Metric>(
        m: &M,
        cands: &'a Candidates,
        wide: &'a Candidates,
        agents: usize,
        cells: &[Vec<u32>],
    ) -> Balancer<'a> {
        let n: usize = cells.iter().map(Vec::len).sum();
        let mut owner = vec![0u32; n];
        for (g, cell) in cells.iter().enumerate() {
            for &t in cell {
                owner[t as usize - agents] = g as u32;
            }
        }
        let depot_dist = (0..n)
            .into_par_iter()
            .map(|t| {
                wide.depots(t)
                    .iter()
                    .map(|&g| m.dist(g as usize, agents + t))
                    .collect()
            })
            .collect();
        let task_dist = (0..n)
            .into_par_iter()
            .map(|t| {
                cands
                    .tasks(agents + t)
                    .iter()
                    .map(|&u| m.dist(agents + t, u as usize))
                    .collect()
            })
            .collect();
        let home = owner
            .par_iter()
            .enumerate()
            .map(|(t, &g)| m.dist(g as usize, agents + t))
            .collect();
        Balancer {
            cands,
            wide,
            agents,
            owner,
            home,
            weight: vec![0.0; agents],
            depot_dist,
            task_dist,
            grids: Vec::new(),
            trees: false,
            tree_edges: Vec::new(),
        }
    }

    /// Estimates each route by the minimum spanning tree of its depot and tasks (over the
    /// candidate edges within the cell and every task's edge to the depot, so it always
    /// spans) plus the nearest task's way back, rather than by the nearest-neighbour forest,
    /// which the tree contains (each task's edge towards the depot in the tree is at least its
    /// cheapest edge): why is in the module's doc.
    pub fn with_trees(mut self) -> Self {
        let (cands, agents) = (self.cands, self.agents);
        self.tree_edges = (0..self.owner.len())
            .into_par_iter()
            .map(|t| {
                let lists = |u: usize| cands.tasks(agents + u).contains(&((agents + t) as u32));
                cands
                    .tasks(agents + t)
                    .iter()
                    .zip(&self.task_dist[t])
                    .map(|(&u, &d)| (u as usize - agents, d))
                    .filter(|&(u, _)| u > t || !lists(u))
                    .map(|(u, d)| (u as u32, d))
                    .collect()
            })
            .collect();
        self.trees = true;
        self
    }

    /// Also moves weights a block at a time: in every round each agent's weight moves by the
    /// mean excess of the agents in its cell of each grid over the `depots` (plane coordinates,
    /// one per agent), as well as by its own. Why: one agent's weight moves work about one cell
    /// a round, and at 1000 depots the plane is 30 cells wide, so over the rounds the estimates
    /// levelled between neighbours but not across the map (at 1000 × 100,000 clustered, column
    /// means rising from 14.8 in the west to 16.9 in the east); a block's common weight moves work
    /// across its border, at every scale in the same rounds.
    pub fn with_grids(mut self, depots: &[[f64; 2]]) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in depots {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        for level in 1..=GRID_LEVELS {
            let side = 1usize << level;
            let cell = |p: &[f64; 2], c: usize| {
                let width = (hi[c] - lo[c]) / side as f64;
                if width > 0.0 {
                    (((p[c] - lo[c]) / width) as usize).min(side - 1)
                } else {
                    0
                }
            };
            let of = depots
                .iter()
                .map(|p| (cell(p, 0) + side * cell(p, 1)) as u32)
                .collect();
            self.grids.push((side * side, of));
        }
        self
    }

    /// Runs `rounds` rounds of reassignment and keeps the best assignment seen.
    pub fn run(&mut self, rounds: usize) {
        let mut est = self.estimate();
        let mut best = (max(&est), self.owner.clone(), self.home.clone());
        for round in 0..rounds {
            let busy: Vec<f64> = est.iter().copied().filter(|&e| e > 0.0).collect();
            let mean = busy.iter().sum::<f64>() / busy.len().max(1) as f64;
            let first = if self.trees { TREE_STEP } else { STEP };
            let step = first * (1.0 - round as f64 / rounds as f64);
            for (w, &e) in self.weight.iter_mut().zip(&est) {
                *w += step * (e - mean);
            }
            for (cells, of) in &self.grids {
                let mut excess = vec![(0.0, 0u32); *cells];
                for (&c, &e) in of.iter().zip(&est) {
                    excess[c as usize].0 += e - mean;
                    excess[c as usize].1 += 1;
                }
                for (w, &c) in self.weight.iter_mut().zip(of) {
                    let (sum, count) = excess[c as usize];
                    *w += GRID_STEP * step * sum / count as f64;
                }
            }
            let weight = &self.weight;
            let wide = self.wide;
            let depot_dist = &self.depot_dist;
            (self.owner, self.home) = (0..self.owner.len())
                .into_par_iter()
                .map(|t| {
                    let mut pick = (f64::INFINITY, 0u32, 0.0);
                    for (&g, &d) in wide.depots(t).iter().zip(&depot_dist[t]) {
                        let c = d + weight[g as usize];
                        if c < pick.0 {
                            pick = (c, g, d);
                        }
                    }
                    (pick.1, pick.2)
                })
                .unzip();
            est = self.estimate();
            if max(&est) < best.0 {
                best = (max(&est), self.owner.clone(), self.home.clone());
            }
        }
        (self.owner, self.home) = (best.1, best.2);
    }

    /// Each agent's task nodes, in ascending order.
    pub fn cells(&self) -> Vec<Vec<u32>> {
        let mut out = vec![Vec::new(); self.agents];
        for (t, &g) in self.owner.iter().enumerate() {
            out[g as usize].push((self.agents + t) as u32);
        }
        out
    }

    /// Each agent's estimated route length: the nearest-neighbour forest of its tasks rooted at
    /// its depot plus the way back from its nearest task.
    fn estimate(&self) -> Vec<f64> {
        if self.trees {
            return self.tree_estimate();
        }
        let (cands, agents, owner) = (self.cands, self.agents, &self.owner);
        let edge: Vec<(f64, f64)> = (0..owner.len())
            .into_par_iter()
            .map(|t| {
                let g = owner[t] as usize;
                let home = self.home[t];
                let near = cands
                    .tasks(agents + t)
                    .iter()
                    .zip(&self.task_dist[t])
                    .filter(|(&u, _)| owner[u as usize - agents] as usize == g)
                    .map(|(_, &d)| d)
                    .fold(f64::INFINITY, f64::min);
                (home.min(near), home)
            })
            .collect();
        let mut load = vec![0.0; agents];
        let mut back = vec![f64::INFINITY; agents];
        for (t, &(e, home)) in edge.iter().enumerate() {
            let g = owner[t] as usize;
            load[g] += e;
            back[g] = f64::min(back[g], home);
        }
        for g in 0..agents {
            if back[g].is_finite() {
                load[g] += back[g];
            }
        }
        load
    }

    /// Each agent's minimum spanning tree of its depot and tasks plus the way back from its
    /// nearest task (`with_trees`), by Kruskal over the cell's edges, cells in parallel.
    fn tree_estimate(&self) -> Vec<f64> {
        let (agents, owner) = (self.agents, &self.owner);
        let mut cells = vec![Vec::new(); agents];
        let mut pos = vec![0u32; owner.len()];
        for (t, &g) in owner.iter().enumerate() {
            pos[t] = cells[g as usize].len() as u32;
            cells[g as usize].push(t as u32);
        }
        cells
            .par_iter()
            .enumerate()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(edges, parent): &mut (Vec<(f64, u32, u32)>, Vec<u32>), (g, cell)| {
                    if cell.is_empty() {
                        return 0.0;
                    }
                    edges.clear();
                    let root = cell.len() as u32;
                    let mut back = f64::INFINITY;
                    for (i, &t) in cell.iter().enumerate() {
                        let t = t as usize;
                        let home = self.home[t];
                        back = back.min(home);
                        edges.push((home, i as u32, root));
                        for &(u, d) in &self.tree_edges[t] {
                            if owner[u as usize] as usize == g {
                                edges.push((d, i as u32, pos[u as usize]));
                            }
                        }
                    }
                    edges.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
                    parent.clear();
                    parent.extend(0..=root);
                    let (mut sum, mut joined) = (0.0, 0usize);
                    for &(d, a, b) in edges.iter() {
                        let (ra, rb) = (find(parent, a), find(parent, b));
                        if ra != rb {
                            parent[ra as usize] = rb;
                            sum += d;
                            joined += 1;
                            if joined == cell.len() {
                                break;
                            }
                        }
                    }
                    sum + back
                },
            )
            .collect()
    }
}

/// The root of `x`'s set, halving the path on the way.
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// The largest of `v` (0 if empty).
fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::construct::partition::nearest_depot_partition;
    use crate::metric::Euclid;
    use crate::tour::all::{optimize_all, Depth};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Depots uniform on a 100-side square, tasks in two tight clusters: most depots' cells
    /// are empty and a few hold everything.
    fn clustered(agents: usize, tasks: usize) -> Vec<[f64; 2]> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut points: Vec<[f64; 2]> = (0..agents)
            .map(|_| [rng.random::<f64>() * 100.0, rng.random::<f64>() * 100.0])
            .collect();
        let centres = [[30.0, 40.0], [70.0, 65.0]];
        points.extend((0..tasks).map(|i| {
            let c = centres[i % 2];
            [
                c[0] + 8.0 * (rng.random::<f64>() - 0.5),
                c[1] + 8.0 * (rng.random::<f64>() - 0.5),
            ]
        }));
        points
    }

    #[test]
    fn balancing_lowers_the_makespan_of_lopsided_cells_and_keeps_every_task_once() {
        let (k, n) = (40, 2000);
        let points = clustered(k, n);
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, 5, 10);
        let wide = Candidates::planar(&points, k, WIDE_DEPOTS, 0);
        let mut cells = nearest_depot_partition(&m, Some(&points), k, n, &cands);
        let mut balancer = Balancer::new(&m, &cands, &wide, k, &cells);
        balancer.run(ROUNDS);
        let mut balanced = balancer.cells();
        let mut seen: Vec<u32> = balanced.iter().flatten().copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (k as u32..(k + n) as u32).collect::<Vec<_>>());
        let span = |tours: &mut Vec<Vec<u32>>| {
            optimize_all(&m, &cands, tours, k + n, Depth::Quick)
                .into_iter()
                .fold(0.0, f64::max)
        };
        let (before, after) = (span(&mut cells), span(&mut balanced));
        assert!(after < 0.7 * before, "{after} vs {before}");
    }

    #[test]
    fn grids_level_the_estimates_across_the_plane_where_the_agents_alone_do_not() {
        // 400 depots uniform on a 100-side square and tasks whose density grows tenfold from
        // west to east: after the rounds, the eastern half's mean estimate stands further above
        // the western half's without grids than with them.
        let (k, n) = (400, 20_000);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut points: Vec<[f64; 2]> = (0..k)
            .map(|_| [rng.random::<f64>() * 100.0, rng.random::<f64>() * 100.0])
            .collect();
        points.extend((0..n).map(|_| {
            // Density proportional to 1 + 9x/100: x by inverting its distribution.
            let u: f64 = rng.random();
            let x = 100.0 * ((1.0 + 99.0 * u).sqrt() - 1.0) / 9.0;
            [x, rng.random::<f64>() * 100.0]
        }));
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, 5, 10);
        let wide = Candidates::planar(&points, k, WIDE_DEPOTS, 0);
        let cells = nearest_depot_partition(&m, Some(&points), k, n, &cands);
        let east_over_west = |grids: bool| {
            let mut balancer = Balancer::new(&m, &cands, &wide, k, &cells);
            if grids {
                balancer = balancer.with_grids(&points[..k]);
            }
            balancer.run(ROUNDS);
            let est = balancer.estimate();
            let half = |east: bool| {
                let side: Vec<f64> = (0..k)
                    .filter(|&g| (points[g][0] >= 50.0) == east)
                    .map(|g| est[g])
                    .collect();
                side.iter().sum::<f64>() / side.len() as f64
            };
            half(true) - half(false)
        };
        let (alone, gridded) = (east_over_west(false), east_over_west(true));
        assert!(alone > 0.0, "{alone}");
        assert!(gridded.abs() < 0.5 * alone, "{gridded} against {alone}");
    }

    #[test]
    fn a_tree_prices_the_way_between_groups_of_a_cell_that_the_forest_leaves_out() {
        // One agent at the origin with two tight groups of tasks, 10 east and 10 north: the
        // tour crosses to both (about 34), each task's nearest neighbour is in its own group.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut points = vec![[0.0, 0.0]];
        for centre in [[10.0, 0.0], [0.0, 10.0]] {
            points.extend((0..20).map(|_| {
                [
                    centre[0] + 0.5 * rng.random::<f64>(),
                    centre[1] + 0.5 * rng.random::<f64>(),
                ]
            }));
        }
        let (k, n) = (1, 40);
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, 1, 10);
        let wide = Candidates::planar(&points, k, 1, 0);
        let mut cells = vec![(1..=n as u32).collect::<Vec<u32>>()];
        let tour = optimize_all(&m, &cands, &mut cells, k + n, Depth::Quick)[0];
        let forest = Balancer::new(&m, &cands, &wide, k, &cells).estimate()[0];
        let tree = Balancer::new(&m, &cands, &wide, k, &cells)
            .with_trees()
            .estimate()[0];
        assert!(tour > 30.0, "{tour}");
        assert!(forest < 0.5 * tour, "{forest} against {tour}");
        assert!(tree > 0.8 * tour && tree <= tour, "{tree} against {tour}");
    }

    #[test]
    fn balancing_is_deterministic_and_its_estimates_are_those_of_the_cells_it_hands_over() {
        let (k, n) = (20, 600);
        let points = clustered(k, n);
        let m = Euclid::new(points.clone());
        let cands = Candidates::planar(&points, k, 5, 10);
        let wide = Candidates::planar(&points, k, WIDE_DEPOTS, 0);
        let cells = nearest_depot_partition(&m, Some(&points), k, n, &cands);
        let run = |trees: bool| {
            let mut balancer = Balancer::new(&m, &cands, &wide, k, &cells);
            if trees {
                balancer = balancer.with_grids(&points[..k]).with_trees();
            }
            balancer.run(ROUNDS);
            balancer.cells()
        };
        assert_eq!(run(false), run(false));
        assert_eq!(run(true), run(true));
        // The rounds keep the best assignment seen, not the last: what they keep of each task
        // (its agent, its way home) must agree, or a later estimate prices another plan.
        for trees in [false, true] {
            let build = |cells: &[Vec<u32>]| {
                let balancer = Balancer::new(&m, &cands, &wide, k, cells);
                if trees {
                    balancer.with_trees()
                } else {
                    balancer
                }
            };
            let mut balancer = build(&cells);
            balancer.run(ROUNDS);
            let handed = balancer.cells();
            assert_ne!(handed, cells);
            assert_eq!(
                balancer.estimate(),
                build(&handed).estimate(),
                "trees: {trees}"
            );
        }
    }
}
