//! A proved lower bound on the makespan (in time) of any fleet plan that serves every task some
//! agent can serve.
//!
//! - Per task t: whichever agent a serves it spends at least `through(a, t) / speed_a +
//!   service_t × factor_a` on its route (`Setting::through` is a lower bound on the distance of
//!   any route of a through t, and the other services are ≥ 0), and only an agent that may
//!   serve t within its limits can be the one. So the makespan is at least the minimum of that
//!   over those agents, for every servable task.
//! - Per agent, where the triangle inequality holds: any route from its start to its end is at
//!   least d(start, end) long, so the makespan is at least d(start, end) / speed.
//! - Locked prefixes: every route of an agent with one pays it whole (its distance and
//!   service), and its free part leaves from the last locked task; the per-agent and per-task
//!   bounds measure from there and add the prefix. In the spanning-forest bound every locked
//!   task is also a root (reached at 0 from the starts): a forest with more roots is never
//!   heavier, so the free parts still weigh at least W, and the prefixes add
//!   Σ_g (prefix distance_g + v_g × prefix service_g) to the work.
//!
//! - The work shared out, when every task is servable: drop each route's last leg (to its end);
//!   what is left of all routes is a spanning tree of the tasks rooted at the merged starts, so
//!   Σ_g D_g ≥ W, the weight of the minimum spanning forest of the tasks rooted at the starts
//!   (each pair at its cheaper direction: no symmetry or triangle inequality needed, as in
//!   `crate::bound`). A makespan T bounds every route: T ≥ D_g / v_g + S_g, so v_g T ≥ D_g +
//!   v_g S_g, and summed over the agents T Σ_g v_g ≥ W + Σ_t min_g (v_g f_g) s_t (the minimum
//!   over the agents that may serve t). Hence T ≥ (W + Σ_t min_g (v_g f_g) s_t) / Σ_g v_g: the
//!   spanning-forest bound with speeds as shares of the work.

use super::Setting;
use crate::bound::prim;
use crate::metric::Metric;

/// The agents' nodes as their starts both ways (the spanning-forest argument drops the legs
/// into the ends), tasks as they are.
struct Starts<'s, 'a, M: Metric>(&'s Setting<'a, M>);

impl<M: Metric> Metric for Starts<'_, '_, M> {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        let (k, e) = (self.0.k, &self.0.ends);
        let locked = |v: usize| v >= k && !self.0.free[v - k];
        if (from < k && locked(to)) || (to < k && locked(from)) {
            return 0.0;
        }
        match (from < k, to < k) {
            (false, true) => e.dist(to, from),
            _ => e.dist(from, to),
        }
    }

    fn symmetric(&self) -> bool {
        false
    }
}

/// The bound, over the tasks some agent can serve alone (`servable`, by task index).
pub(crate) fn lower_bound<M: Metric>(s: &Setting<M>, servable: &[bool]) -> f64 {
    let k = s.k;
    let mut lb = 0.0f64;
    for g in 0..k {
        let rest = if s.triangle { s.ends.idle(g) } else { 0.0 };
        lb = lb.max(s.rules.duration(g, rest, 0.0));
    }
    for (i, _) in servable.iter().enumerate().filter(|(_, &ok)| ok) {
        let t = k + i;
        let best = (0..k)
            .filter(|&g| s.rules.alone(g, t, s.through(g, t)).is_none())
            .map(|g| s.rules.duration(g, s.through(g, t), s.rules.serve(g, t)))
            .fold(f64::INFINITY, f64::min);
        if best.is_finite() {
            lb = lb.max(best);
        }
    }
    if (0..s.n).all(|i| servable[i] || !s.free[i]) {
        let w = prim(&Starts(s), k, s.n);
        let speeds: f64 = (0..k).map(|g| s.rules.speed[g]).sum();
        let r = &s.rules;
        let fixed: f64 = (0..k)
            .map(|g| r.fixed_dist[g] + r.speed[g] * r.fixed_serv[g])
            .sum();
        let service: f64 = (0..s.n)
            .filter(|&i| s.free[i])
            .map(|i| {
                (0..k)
                    .filter(|&g| s.rules.may_serve(g, k + i))
                    .map(|g| s.rules.speed[g] * s.rules.serve(g, k + i))
                    .fold(f64::INFINITY, f64::min)
            })
            .sum();
        if service.is_finite() {
            lb = lb.max((w + service + fixed) / speeds);
        }
    }
    lb
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fleet::{Ends, Rules};
    use crate::metric::{Euclid, Matrix, UserMatrix};
    use crate::model::problem::{AgentSpec, Fleet, TaskSpec};
    use crate::tour::solve_exact;
    use proptest::prelude::*;
    use std::sync::Arc;

    /// The optimal makespan by trying every assignment (each route in its best order, which is
    /// also its shortest, so it meets the limits if any order does); `None` if no assignment
    /// serves every task within the limits.
    fn brute_force<M: Metric>(s: &Setting<M>) -> Option<f64> {
        let k = s.k;
        let free: Vec<usize> = (0..s.n).filter(|&i| s.free[i]).collect();
        let mut best: Option<f64> = None;
        for code in 0..k.pow(free.len() as u32) {
            let mut tours = vec![Vec::new(); k];
            let mut c = code;
            for &i in &free {
                tours[c % k].push((k + i) as u32);
                c /= k;
            }
            let mut makespan = 0.0f64;
            let mut ok = true;
            for (g, tour) in tours.iter_mut().enumerate() {
                if tour.iter().any(|&t| !s.rules.may_serve(g, t as usize)) {
                    ok = false;
                    break;
                }
                let d = if tour.is_empty() {
                    s.ends.idle(g)
                } else {
                    solve_exact(&s.ends, g, tour)
                };
                let serv: f64 = tour.iter().map(|&t| s.rules.serve(g, t as usize)).sum();
                let dur = s.rules.duration(g, d, serv);
                if !s.rules.fits(g, tour.len(), d, dur) {
                    ok = false;
                    break;
                }
                makespan = makespan.max(dur);
            }
            if ok && best.is_none_or(|b| makespan < b) {
                best = Some(makespan);
            }
        }
        best
    }

    /// Per agent: speed, service factor, where it starts and ends (0: depot, 1: an extra
    /// point, 2: open), unused, max_distance, max_tasks.
    type AgentDraw = (f64, f64, u8, f64, Option<f64>, Option<usize>);

    fn fleet_strategy(
        k: usize,
        n: usize,
    ) -> impl Strategy<Value = (Vec<AgentDraw>, Vec<(f64, u8)>)> {
        (
            prop::collection::vec(
                (
                    prop::sample::select(vec![1.0, 1.5, 2.0, 3.0]),
                    prop::sample::select(vec![0.0, 0.5, 1.0, 2.0]),
                    0u8..3,
                    0.0..5.0f64,
                    prop::option::of(20.0..200.0f64),
                    prop::option::of(1usize..4),
                ),
                k,
            ),
            prop::collection::vec((0.0..10.0f64, 0u8..3), n),
        )
    }

    fn build(agents: &[AgentDraw], tasks: &[(f64, u8)], k: usize) -> Fleet {
        Fleet {
            agents: agents
                .iter()
                .map(
                    |&(speed, factor, _, _, max_distance, max_tasks)| AgentSpec {
                        speed,
                        service_factor: factor,
                        max_distance,
                        max_tasks,
                        skills: vec!["a".into()],
                        ..AgentSpec::default()
                    },
                )
                .collect(),
            tasks: tasks
                .iter()
                .enumerate()
                .map(|(i, &(service, allow))| TaskSpec {
                    service,
                    // Some tasks are restricted to one agent.
                    agents: (allow == 0).then(|| vec![i % k]),
                    ..TaskSpec::default()
                })
                .collect(),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(60))]
        #[test]
        fn the_bound_never_exceeds_the_optimum_on_the_plane(
            pts in prop::collection::vec((0.0..50.0f64, 0.0..50.0f64).prop_map(|(x, y)| [x, y]), 2 * 2 + 5),
            k in 1usize..3,
            n in 1usize..6,
            spec in fleet_strategy(2, 5),
        ) {
            // Nodes: k depots, n tasks, then one extra point per agent for starts and ends.
            let mut points: Vec<[f64; 2]> = pts[..k + n].to_vec();
            points.extend_from_slice(&pts[k + n..k + n + k]);
            let base = Euclid::new(points);
            let fleet = build(&spec.0[..k], &spec.1[..n], k);
            let start: Vec<usize> = (0..k).map(|g| if spec.0[g].2 == 1 { k + n + g } else { g }).collect();
            let end: Vec<Option<usize>> = (0..k)
                .map(|g| match spec.0[g].2 { 0 => Some(g), 1 => Some(k + n + g), _ => None })
                .collect();
            let s = Setting::new(Ends::new(&base, k, start, end), Rules::new(&fleet, k, vec![0.0; k]), k, n, true);
            let servable: Vec<bool> = (0..n).map(|i| s.unservable(k + i).is_none()).collect();
            let lb = lower_bound(&s, &servable);
            if servable.iter().all(|&x| x) {
                if let Some(opt) = brute_force(&s) {
                    prop_assert!(lb <= opt * (1.0 + 1e-9), "bound {lb} above the optimum {opt}");
                }
            }
            // An unservable verdict is a proof: no plan serves that task.
            if servable.iter().any(|&x| !x) {
                prop_assert!(brute_force(&s).is_none());
            }
        }

        #[test]
        fn the_bound_never_exceeds_the_optimum_on_non_metric_matrices(
            cells in prop::collection::vec(0.0..30.0f64, 81),
            k in 1usize..3,
            n in 1usize..5,
            spec in fleet_strategy(2, 5),
            open in any::<bool>(),
        ) {
            let size = k + n + k;
            let rows: Vec<Vec<f64>> = (0..size)
                .map(|a| (0..size).map(|b| if a == b { 0.0 } else { cells[a * 9 + b] }).collect())
                .collect();
            let base = UserMatrix::new(Arc::new(Matrix::from_rows(rows).unwrap()));
            let fleet = build(&spec.0[..k], &spec.1[..n], k);
            let start: Vec<usize> = (0..k).map(|g| k + n + g).collect();
            let end: Vec<Option<usize>> = (0..k).map(|g| if open { None } else { Some(g) }).collect();
            let s = Setting::new(Ends::new(&base, k, start, end), Rules::new(&fleet, k, vec![0.0; k]), k, n, false);
            let servable: Vec<bool> = (0..n).map(|i| s.unservable(k + i).is_none()).collect();
            let lb = lower_bound(&s, &servable);
            if servable.iter().all(|&x| x) {
                if let Some(opt) = brute_force(&s) {
                    prop_assert!(lb <= opt * (1.0 + 1e-9), "bound {lb} above the optimum {opt}");
                }
            } else {
                prop_assert!(brute_force(&s).is_none());
            }
        }
    }

    /// The bound and the optimum of a problem, through the same `Setting` the solver builds.
    struct BoundAndOptimum;

    impl crate::fleet::OnSetting for BoundAndOptimum {
        type Out = (f64, Option<f64>, bool);
        fn run<M: Metric>(self, s: &Setting<M>, _: crate::fleet::Geometry) -> Self::Out {
            let servable: Vec<bool> = (0..s.n)
                .map(|i| s.free[i] && s.unservable(s.k + i).is_none())
                .collect();
            let all = (0..s.n).all(|i| servable[i] || !s.free[i]);
            (lower_bound(s, &servable), brute_force(s), all)
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(60))]
        #[test]
        fn the_bound_never_exceeds_the_optimum_with_locked_prefixes(
            pts in prop::collection::vec((0.0..50.0f64, 0.0..50.0f64).prop_map(|(x, y)| [x, y]), 8),
            k in 1usize..3,
            n in 2usize..6,
            locked in prop::collection::vec(0usize..3, 2),
            spec in fleet_strategy(2, 5),
        ) {
            use crate::model::problem::{Agent, Task};
            use crate::Problem;
            let agents: Vec<Agent> = (0..k).map(|g| Agent { id: format!("a{g}"), depot: pts[g] }).collect();
            let tasks: Vec<Task> = (0..n).map(|i| Task { id: format!("t{i}"), location: pts[k + i] }).collect();
            let mut fleet = build(&spec.0[..k], &spec.1[..n], k);
            // Agent g's route: every k-th task from g; its first `locked[g]` stay.
            for (g, (a, &l)) in fleet.agents.iter_mut().zip(&locked).enumerate() {
                let route: Vec<usize> = (g..n).step_by(k).collect();
                a.locked = l.min(route.len());
                a.route = Some(route);
            }
            for (i, t) in fleet.tasks.iter_mut().enumerate() {
                if fleet.agents.iter().any(|a| a.locked_prefix().contains(&i)) {
                    t.agents = None;
                }
            }
            let p = Problem::with_fleet(agents, tasks, crate::Distance::Euclidean, Some(fleet.clone())).unwrap();
            let (lb, opt, all) = crate::fleet::with_setting(&p, &fleet, BoundAndOptimum);
            if let (true, Some(opt)) = (all, opt) {
                prop_assert!(lb <= opt * (1.0 + 1e-9), "bound {lb} above the optimum {opt}");
            }
        }
    }

    #[test]
    fn the_design_example_bound_is_the_far_pole_alone() {
        // FLEETS.md §3: pole-17 done alone by uav-1 at 15 m/s: 2 × 1264.9 / 15 + 90.
        let pts = vec![
            [0.0, 0.0],
            [0.0, 0.0],
            [500.0, 500.0],
            [1200.0, 400.0],
            [1300.0, 800.0],
        ];
        let base = Euclid::new(pts);
        let fleet = Fleet {
            agents: vec![
                AgentSpec {
                    speed: 15.0,
                    ..AgentSpec::default()
                },
                AgentSpec {
                    speed: 10.0,
                    service_factor: 0.5,
                    ..AgentSpec::default()
                },
                AgentSpec {
                    speed: 1.5,
                    ..AgentSpec::default()
                },
            ],
            tasks: vec![
                TaskSpec {
                    service: 90.0,
                    ..TaskSpec::default()
                },
                TaskSpec {
                    service: 45.0,
                    ..TaskSpec::default()
                },
            ],
        };
        let k = 3;
        let ends = Ends::new(&base, k, vec![0, 1, 2], vec![Some(0), Some(1), Some(2)]);
        let s = Setting::new(ends, Rules::new(&fleet, k, vec![0.0; k]), k, 2, true);
        let lb = lower_bound(&s, &[true, true]);
        let d = (1200.0f64).hypot(400.0);
        // uav-2 does pole-17 in 2d/10 + 45, uav-1 in 2d/15 + 90: the smaller is the bound's term.
        let expect = (2.0 * d / 15.0 + 90.0).min(2.0 * d / 10.0 + 45.0);
        let far = (1300.0f64).hypot(800.0);
        let expect = expect.max((2.0 * far / 15.0 + 45.0).min(2.0 * far / 10.0 + 22.5));
        assert!((lb - expect).abs() < 1e-9, "{lb} vs {expect}");
    }
}
