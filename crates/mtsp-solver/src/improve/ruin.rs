//! Ruin: adjacent string removal in the manner of SISR, seeded half the time (at scale, most of
//! the time) in a route above the target (the longest when it is alone there; at scale, near
//! it), where the slack that lowers the makespan has to come from; at scale most of those ruins
//! take their strings along a chain of ever lighter bordering routes instead.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Worker;
use crate::metric::Metric;

/// Largest string one route gives up, on routes of up to `LONG_ROUTE` tasks.
const MAX_STRING: usize = 10;

/// Average number of tasks removed per ruin, on routes of up to `LONG_ROUTE` tasks.
const AVERAGE_REMOVED: f64 = 10.0;

/// Past this mean route length, strings and ruins grow with the routes, up to `LONG_SCALE`
/// times at twice this length. Where routes hold hundreds of tasks (He & Hao Set II's petals), a
/// string of ten is too short to move the boundary between two neighbouring routes: at 30 s on
/// one thread, twice the strings ended u2152 with 5 routes (430 tasks each) 2.8% lower and
/// rl5915, fnl4461, pcb1173 with 391 to 1183 tasks per route 0.5% to 0.9% lower (means of three
/// seeds), while three times ended no lower than twice, and twice on nrw1379 with 10 routes
/// (138 tasks each) 1.1% higher. With this ramp the Set II mean gap at 60 s went from 2.03% to
/// 1.55% (BENCHMARKS.md, "Longer strings on long routes").
const LONG_ROUTE: f64 = 200.0;
const LONG_SCALE: f64 = 2.0;

/// The chance that a ruin seeded in a long route also takes a string from the route of each of
/// the seed's candidate depots (separate depots only). A task far from every depot (a corner)
/// can leave the longest route only for an agent whose route has room for it, and those
/// agents' tasks are near their own depots, not near the task: a ruin of the task's neighbours
/// alone never frees that room, and the search sat at the corner's makespan for 50,000
/// iterations (1000 × 5000, BENCHMARKS.md "Re-planning").
const DEPOT_RUIN: f64 = 0.5;

/// The chance that a ruin is seeded in a long route (`Worker::pick_long_route`) rather than
/// at a task drawn uniformly.
const LONG_SEED: f64 = 0.5;

/// The same at scale, where the routes near the makespan are hundreds and most of those ruins
/// walk downhill (`CHAIN_SHARE`): each is then a step that carries work out of the top, while
/// a ruin seeded anywhere mostly reshuffles routes far below it. On the clustered 1000 ×
/// 100,000 problem with 400,000 iterations on one thread, seeds 1 to 12, the median makespan
/// went 25.265 → 25.122 with 0.9 (lower on 11 of 12), 25.168 with 0.75, and totals rose about
/// 2%; the uniform one's seeds 1 to 6 ended lower on each; at 60 s the clustered median of five
/// went 24.831 → 24.677 and the uniform one's of three 24.687 → 24.586 (BENCHMARKS.md, "Ruins
/// seeded at the top, mostly").
const LONG_SEED_AT_SCALE: f64 = 0.9;

/// At scale the seed routes are those above this share of the target, not only those above
/// it. The routes at the makespan lie in regions of routes just below it, and a ruin seeded
/// only at the top frees room where every neighbour is as full. On the clustered 1000 ×
/// 100,000 problem with 400,000 iterations on one thread, seeds 1 to 12, the makespan ended
/// lower on 8 (median 25.598 → 25.529) and the total lower on each seed measured, and at 60 s
/// the median of five runs went 25.190 → 24.947; the uniform problem ended 0.4% higher at that
/// budget (median of six) and 0.2% at 60 s, within its runs' spread. 0.985 gained about as
/// much and lost no less at 60 s, 0.92 lost (BENCHMARKS.md, "Ruins seeded near the top").
const SEED_SHARE_AT_SCALE: f64 = 0.97;

/// At scale, this share of the ruins seeded in a long route walk downhill instead
/// (`Worker::chain_ruin`): from the seed's route to the lightest lighter route bordering it,
/// then on from that one, taking from each route the string at its border with the next.
/// Recreate then finds each string a place in the next route, where the string that route gave
/// up left room, so one step carries work across several routes of a level region, which moves
/// of one string at a time do only through intermediate steps that the score has to accept one
/// by one. On the clustered 1000 × 100,000 problem with 400,000 iterations on one thread, seeds
/// 1 to 12, the median makespan went 25.529 → 25.248 (lower on 11 of 12); on the uniform one,
/// seeds 1 to 6, 25.162 → 24.973 (lower on each); at 60 s the clustered median of five went
/// 24.963 → 24.713. Shares 0.3 and 1.0 ended higher than 0.6, and the border string alone (no
/// walk) kept about half of the gain (BENCHMARKS.md, "Chains downhill").
const CHAIN_SHARE: f64 = 0.6;

/// A chain takes strings from at most this many routes (2, 3 and 6 ended within the seeds'
/// spread of 4, 12 higher).
const CHAIN_ROUTES: usize = 4;

/// A chain ends at the first route below this share of the target: it has the room.
const CHAIN_FLOOR: f64 = 0.9;

/// A task borders another route when one of its this many nearest tasks rides that route.
/// Each step of a chain scans its route's tasks, and with all ten listed neighbours that scan
/// was a fifth of the improvement phase on the clustered 1000 × 100,000 problem; with four the
/// border is the part nearest the other route, the plans end no higher at a fixed budget, and
/// a timed run does more iterations (BENCHMARKS.md, "Cheaper chains").
const CHAIN_BORDER_NEIGHBOURS: usize = 4;

/// Each step of a chain looks for borders from at most this many of its route's tasks, spread
/// evenly along the route from a random one: with every task scanned the chains were a fifth of
/// the improvement phase on the clustered 1000 × 100,000 problem (about 100 tasks a route). A
/// border two neighbouring routes share runs along a stretch of each, which a sample this dense
/// still meets. There, at 400,000 iterations on one thread, the plans are one distribution with
/// and without it (seeds 1 to 8, median 25.142 → 25.079 with the pricing change of `recreate`),
/// and the phase runs its iterations about a fifth faster (BENCHMARKS.md, "Sampled borders, and each position priced once").
const CHAIN_BORDER_SAMPLE: usize = 32;

impl<M: Metric> Worker<'_, M> {
    /// At scale, a route above `SEED_SHARE_AT_SCALE` of the target, uniformly, or the longest
    /// when no other is: with many routes near the makespan (1000 agents) the longest alone
    /// changes with every move among them, and each of them has to shrink before the makespan
    /// does. Small problems (where measured on He & Hao pcb1173 with 10 agents, spreading the
    /// seeds lost 1%) start in the longest route.
    fn pick_long_route(&self, rng: &mut ChaCha8Rng) -> usize {
        if self.far_scan {
            return self.plan.loads.argmax();
        }
        let costs = self.plan.loads.costs();
        let bar = SEED_SHARE_AT_SCALE * self.target;
        let above = costs.iter().filter(|&&c| c > bar).count();
        if above <= 1 {
            return self.plan.loads.argmax();
        }
        let nth = rng.random_range(0..above);
        costs
            .iter()
            .enumerate()
            .filter(|&(_, &c)| c > bar)
            .nth(nth)
            .map_or(self.plan.loads.argmax(), |(r, _)| r)
    }

    /// Removes strings of tasks near a seed task into `self.removed`, saving each touched route
    /// first so the iteration can be undone.
    pub(super) fn ruin(&mut self, rng: &mut ChaCha8Rng) {
        let k = self.agents;
        let n = self.plan.route_of.len() - k;
        let mut in_long = false;
        let long_share = if self.far_scan {
            LONG_SEED
        } else {
            LONG_SEED_AT_SCALE
        };
        let seed = if rng.random_bool(long_share) {
            let route = &self.plan.tours[self.pick_long_route(rng)];
            if route.is_empty() {
                (k + rng.random_range(0..n)) as u32
            } else {
                in_long = true;
                route[rng.random_range(0..route.len())]
            }
        } else {
            (k + rng.random_range(0..n)) as u32
        };
        let working = k - self.empty.len();
        let mean_len = (n as f64 / working.max(1) as f64).max(1.0);
        let scale = string_scale(mean_len);
        let l_max = (scale * MAX_STRING as f64).min(mean_len);
        let max_strings = (4.0 * scale * AVERAGE_REMOVED / (1.0 + l_max) - 1.0).max(1.0);
        let strings = rng.random_range(1.0..=max_strings).floor() as usize;
        let from_depots = in_long && self.depot_ruin && rng.random_bool(DEPOT_RUIN);
        if in_long && !self.far_scan && rng.random_bool(CHAIN_SHARE) {
            self.chain_ruin(rng, seed, l_max);
            return;
        }
        let mut neighbours: Vec<u32> = vec![seed];
        if from_depots {
            let home = self.plan.route_of[seed as usize];
            // From each such route, the string around its task nearest the seed.
            let to_seed = |u: u32| self.m.dist(u as usize, seed as usize);
            for &g in self.cands.depots(seed as usize - k) {
                if g == home {
                    continue;
                }
                let tour = &self.plan.tours[g as usize];
                if let Some(near) = tour
                    .iter()
                    .copied()
                    .min_by(|&a, &b| to_seed(a).total_cmp(&to_seed(b)))
                {
                    neighbours.push(near);
                }
            }
        }
        // Every route named takes part: the room has to come from all of them at once.
        let strings = strings.max(neighbours.len());
        neighbours.extend(self.cands.tasks(seed as usize).iter().copied());
        let mut done = 0;
        for u in neighbours {
            if done == strings {
                break;
            }
            let r = self.plan.route_of[u as usize];
            if r == u32::MAX || self.saved_index(r as usize).is_some() {
                continue;
            }
            self.take_string(rng, u, l_max);
            done += 1;
        }
    }

    /// The downhill chain (`CHAIN_SHARE`): from the seed's route, a string at its border with
    /// the lightest lighter route that borders it (`CHAIN_BORDER_NEIGHBOURS`), then
    /// the same from that route, for at most `CHAIN_ROUTES` strings or until a route below
    /// `CHAIN_FLOOR` of the target is reached; that last route gives up nothing.
    fn chain_ruin(&mut self, rng: &mut ChaCha8Rng, seed: u32, l_max: f64) {
        let mut r = self.plan.route_of[seed as usize] as usize;
        let mut chain = vec![r];
        for _ in 0..CHAIN_ROUTES {
            let cost = self.plan.loads.cost(r);
            // (the next route's cost, a border task of `r` drawn uniformly from those next to
            // it, the next route), and how many border tasks were seen for that route.
            let mut next: Option<(f64, u32, usize)> = None;
            let mut borders = 0;
            let tour = &self.plan.tours[r];
            // `CHAIN_BORDER_SAMPLE` tasks spread evenly over the route from a random one (no two
            // more than `len / CHAIN_BORDER_SAMPLE` + 1 apart), or all of them.
            let (offset, count) = if tour.len() > CHAIN_BORDER_SAMPLE {
                (rng.random_range(0..tour.len()), CHAIN_BORDER_SAMPLE)
            } else {
                (0, tour.len())
            };
            let stride = |i: usize| i * tour.len() / count;
            for i in 0..count {
                let t = tour[(offset + stride(i)) % tour.len()];
                let near = self.cands.tasks(t as usize);
                for &u in &near[..near.len().min(CHAIN_BORDER_NEIGHBOURS)] {
                    let g = self.plan.route_of[u as usize];
                    if g == u32::MAX || chain.contains(&(g as usize)) {
                        continue;
                    }
                    let g = g as usize;
                    let c = self.plan.loads.cost(g);
                    match next {
                        Some((_, _, h)) if h == g => {
                            borders += 1;
                            if rng.random_range(0..borders) == 0 {
                                next = Some((c, t, g));
                            }
                        }
                        _ if c < cost && next.is_none_or(|n| c < n.0) => {
                            next = Some((c, t, g));
                            borders = 1;
                        }
                        _ => {}
                    }
                }
            }
            let Some((c, t, g)) = next else { break };
            self.take_string(rng, t, l_max);
            r = g;
            chain.push(r);
            if c < CHAIN_FLOOR * self.target {
                break;
            }
        }
    }

    /// Removes a string of at most `l_max` tasks through task `u` from its route into
    /// `self.removed`, saving the route first.
    fn take_string(&mut self, rng: &mut ChaCha8Rng, u: u32, l_max: f64) {
        let r = self.plan.route_of[u as usize] as usize;
        let len = self.plan.tours[r].len();
        let cap = (l_max as usize).min(len).max(1);
        let l = rng.random_range(1..=cap);
        let at = self.plan.pos[u as usize] as usize;
        // A string of length l that contains position `at`.
        let lo = at.saturating_sub(l - 1);
        let hi = at.min(len - l);
        let start = rng.random_range(lo..=hi);
        self.save(r);
        let tour = &mut self.plan.tours[r];
        let before = if start == 0 {
            r as u32
        } else {
            tour[start - 1]
        };
        let after = if start + l == tour.len() {
            r as u32
        } else {
            tour[start + l]
        };
        // The route's new length by the edges the string took and the one that bridges
        // it, not by summing the rest of the route again.
        let mut cost = self.plan.loads.cost(r) + self.m.dist(before as usize, after as usize);
        let mut prev = before as usize;
        for t in tour.drain(start..start + l) {
            cost -= self.m.dist(prev, t as usize);
            prev = t as usize;
            self.plan.route_of[t as usize] = u32::MAX;
            self.removed.push(t);
        }
        cost -= self.m.dist(prev, after as usize);
        if self.plan.tours[r].is_empty() {
            cost = 0.0;
        }
        self.dirty.extend([before, after]);
        self.plan.loads.set(r, cost);
        self.plan.reindex_from(r, start);
        self.note_emptiness(r);
    }
}

/// How many times `MAX_STRING` and `AVERAGE_REMOVED` a ruin uses where routes hold `mean_len`
/// tasks on average (`LONG_ROUTE`).
fn string_scale(mean_len: f64) -> f64 {
    (mean_len / LONG_ROUTE).clamp(1.0, LONG_SCALE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::neighbors::Candidates;
    use crate::metric::Euclid;
    use crate::plan::Plan;
    use rand::SeedableRng;

    #[test]
    fn at_scale_seeds_come_from_every_route_near_the_target_and_only_from_those() {
        // Four agents on a line, each with its own row of tasks of a different length.
        let k = 4;
        let mut pts: Vec<[f64; 2]> = (0..k).map(|g| [0.0, 10.0 * g as f64]).collect();
        let lengths = [5usize, 9, 3, 8];
        let mut tours = vec![Vec::new(); k];
        for (g, &len) in lengths.iter().enumerate() {
            for i in 0..len {
                tours[g].push(pts.len() as u32);
                pts.push([1.0 + i as f64, 10.0 * g as f64]);
            }
        }
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, 4);
        let plan = Plan::measured(&m, tours, pts.len());
        let mut w = Worker::new(&m, &cands, k, &plan, 7, true);
        // Routes 1 and 3 (costs 18 and 16) are above 12; 0 and 2 are not.
        w.target = 12.0;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // A small problem starts in the longest route only.
        assert!((0..50).all(|_| w.pick_long_route(&mut rng) == 1));
        w.far_scan = false;
        let mut picked = [0; 4];
        for _ in 0..200 {
            picked[w.pick_long_route(&mut rng)] += 1;
        }
        assert_eq!((picked[0], picked[2]), (0, 0), "{picked:?}");
        assert!(picked[1] > 50 && picked[3] > 50, "{picked:?}");
        // Route 0 (cost 10) is below a target of 10.2 but within its seed share.
        w.target = 10.2;
        let mut picked = [0; 4];
        for _ in 0..300 {
            picked[w.pick_long_route(&mut rng)] += 1;
        }
        assert_eq!(picked[2], 0, "{picked:?}");
        assert!(
            picked.iter().take(2).chain(&picked[3..]).all(|&c| c > 50),
            "{picked:?}"
        );
        // Alone near the target (route 3 at 16 is below 0.97 of 17), the longest is the seed.
        w.target = 17.0;
        assert!((0..50).all(|_| w.pick_long_route(&mut rng) == 1));
    }

    #[test]
    fn strings_grow_with_the_routes_past_the_long_route_length() {
        assert_eq!(string_scale(1.0), 1.0);
        assert_eq!(string_scale(LONG_ROUTE), 1.0);
        assert_eq!(string_scale(1.5 * LONG_ROUTE), 1.5);
        assert_eq!(string_scale(10.0 * LONG_ROUTE), LONG_SCALE);
        // Two agents, each with a row of `per_route` tasks: the longest string any one route
        // gives up over many ruins.
        let longest = |per_route: usize| {
            let k = 2;
            let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [0.0, 1000.0]];
            let mut tours = vec![Vec::new(); k];
            for (g, tour) in tours.iter_mut().enumerate() {
                for i in 0..per_route {
                    tour.push(pts.len() as u32);
                    pts.push([1.0 + i as f64, 1000.0 * g as f64]);
                }
            }
            let m = Euclid::new(pts.clone());
            let cands = Candidates::planar(&pts, k, 2, 8);
            let plan = Plan::measured(&m, tours, pts.len());
            let mut longest = 0;
            for seed in 0..200 {
                let mut w = Worker::new(&m, &cands, k, &plan, seed, false);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                w.ruin(&mut rng);
                for g in 0..k {
                    let from_g = w
                        .removed
                        .iter()
                        .filter(|&&t| plan.route_of[t as usize] == g as u32);
                    longest = longest.max(from_g.count());
                }
            }
            longest
        };
        assert_eq!(longest(100), MAX_STRING);
        let long = longest(1000);
        assert!(long > MAX_STRING, "{long}");
        assert!(long <= (LONG_SCALE * MAX_STRING as f64) as usize, "{long}");
    }

    #[test]
    fn a_ruin_in_the_longest_route_frees_room_at_the_seeds_candidate_depots() {
        // Agent 0 serves two corner tasks, agents 1 and 2 two tasks each next to their depots,
        // far from the corner; each task's one neighbour is the other task of its pair, so a
        // ruin of neighbours alone never takes from the corner and another route at once.
        let k = 3;
        let mut pts = vec![[0.0, 0.0], [90.0, 0.0], [0.0, 90.0]];
        pts.extend([[100.0, 100.0], [101.0, 100.0], [90.0, 1.0], [91.0, 1.0]]);
        pts.extend([[1.0, 90.0], [1.0, 91.0]]);
        let tours = vec![vec![3, 4], vec![5, 6], vec![7, 8]];
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 3, 1);
        let plan = Plan::measured(&m, tours, pts.len());
        let touched = |depot_ruin: bool| {
            let mut joined = 0;
            for seed in 0..64 {
                let mut w = Worker::new(&m, &cands, k, &plan, seed, depot_ruin);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                w.ruin(&mut rng);
                let routes: Vec<usize> = w.saved.iter().map(|s| s.0).collect();
                if routes.contains(&0) && routes.len() > 1 {
                    joined += 1;
                }
            }
            joined
        };
        // Seeded in route 0 half the time, a ruin with candidate depots takes their strings
        // too in half of those; one without them never joins the corner to another route.
        assert_eq!(touched(false), 0);
        assert!(touched(true) >= 10, "{}", touched(true));
    }

    #[test]
    fn a_chain_walks_downhill_taking_each_routes_string_at_its_border_with_the_next() {
        // Six routes along a line of tasks one apart, ten tasks each; route g's depot sits
        // above its stretch at a height that falls from route 5 (the heaviest, left of route 0)
        // through route 0 to route 4, so each route is lighter than the one on its left.
        let k = 6;
        let heights = [20.0, 15.0, 10.0, 5.0, 1.0, 30.0];
        let starts = [0.0, 10.0, 20.0, 30.0, 40.0, -10.0];
        let mut pts: Vec<[f64; 2]> = (0..k).map(|g| [starts[g] + 4.5, heights[g]]).collect();
        let mut tours = vec![Vec::new(); k];
        for g in 0..k {
            for i in 0..10 {
                tours[g].push(pts.len() as u32);
                pts.push([starts[g] + i as f64, 0.0]);
            }
        }
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, 2);
        let plan = Plan::measured(&m, tours.clone(), pts.len());
        let costs = plan.loads.costs().to_vec();
        assert!(
            (0..4).all(|g| costs[g] > costs[g + 1]) && costs[5] > costs[0],
            "{costs:?}"
        );
        let chained = |from: usize, target: f64, seed: u64| {
            let mut w = Worker::new(&m, &cands, k, &plan, seed, false);
            w.target = target;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            w.chain_ruin(&mut rng, tours[from][3], 10.0);
            let routes: Vec<usize> = w.saved.iter().map(|s| s.0).collect();
            // Each route's string holds one of its last two tasks: those next to the route on
            // its right, where the chain goes.
            for &g in &routes {
                assert!(
                    tours[g][8..].iter().any(|t| w.removed.contains(t)),
                    "route {g}: {:?}",
                    w.removed
                );
            }
            routes
        };
        for seed in 0..20 {
            // Never into the heavier route 5; `CHAIN_ROUTES` strings, the last route untouched.
            assert_eq!(chained(0, 1.0, seed), vec![0, 1, 2, 3]);
            // Route 2 is below `CHAIN_FLOOR` of this target: the chain ends there.
            let target = (costs[2] / CHAIN_FLOOR + costs[1] / CHAIN_FLOOR) / 2.0;
            assert_eq!(chained(0, target, seed), vec![0, 1]);
            // The lightest route borders only heavier ones: it has nowhere to go downhill.
            assert_eq!(chained(4, 1.0, seed), Vec::<usize>::new());
        }
    }

    #[test]
    fn a_chain_from_long_routes_finds_each_border_from_a_sample_of_its_tasks() {
        // Six blocks of 10 × 10 tasks one apart side by side, each a route toured column by
        // column, so a route's border with the block on its right is its last ten tasks; the
        // depots' heights make each route lighter than the one on its left, as above.
        let k = 6;
        let heights = [20.0, 15.0, 10.0, 5.0, 1.0, 30.0];
        let starts = [0.0, 10.0, 20.0, 30.0, 40.0, -10.0];
        let mut pts: Vec<[f64; 2]> = (0..k)
            .map(|g| [starts[g] + 4.5, 9.0 + heights[g]])
            .collect();
        let mut tours = vec![Vec::new(); k];
        for g in 0..k {
            for x in 0..10 {
                for y in 0..10 {
                    let y = if x % 2 == 0 { y } else { 9 - y };
                    tours[g].push(pts.len() as u32);
                    pts.push([starts[g] + x as f64, y as f64]);
                }
            }
            assert!(tours[g].len() > CHAIN_BORDER_SAMPLE);
        }
        let m = Euclid::new(pts.clone());
        let cands = Candidates::planar(&pts, k, 2, CHAIN_BORDER_NEIGHBOURS);
        let plan = Plan::measured(&m, tours.clone(), pts.len());
        let costs = plan.loads.costs().to_vec();
        assert!(
            (0..4).all(|g| costs[g] > costs[g + 1]) && costs[5] > costs[0],
            "{costs:?}"
        );
        for seed in 0..20 {
            let mut w = Worker::new(&m, &cands, k, &plan, seed, false);
            w.target = 1.0;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            w.chain_ruin(&mut rng, tours[0][35], 10.0);
            let routes: Vec<usize> = w.saved.iter().map(|s| s.0).collect();
            assert_eq!(routes, vec![0, 1, 2, 3], "seed {seed}");
            for &g in &routes {
                assert!(
                    tours[g][90..].iter().any(|t| w.removed.contains(t)),
                    "route {g}: {:?}",
                    w.removed
                );
            }
        }
    }
}
