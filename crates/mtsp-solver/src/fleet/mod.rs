//! Heterogeneous fleets: separate starts and ends, open routes, speeds, service times, limits,
//! skills and allowed agents, and the tasks a plan may leave out.
//!
//! A problem without fleet fields never comes here, so its results are exactly what they were
//! before this module existed. Here, two ideas keep the rest of the solver reusable:
//!
//! - `Ends` is a `Metric` in which agent `g`'s node means its start when left and its end when
//!   entered (an open end costs nothing to enter), and the node to itself is the idle agent's
//!   start → end leg. Every tour routine (2-opt, Or-opt, Held–Karp) then measures a route's
//!   distance from start to end unchanged.
//! - `Rules` turns a distance into a duration per agent (`distance / speed + Σ service ×
//!   service_factor`) and answers the limit and eligibility questions in O(1). Since a route's
//!   order changes only its distance, the tour routines' shortest order is also its shortest
//!   duration, and shortening a route never breaks a limit.

pub(crate) mod bound;
mod improve;
mod search;

use std::sync::Arc;

use crate::metric::obstacles::Paths;
use crate::metric::{Euclid, Geographic, Metric, Table, UserMatrix};
use crate::model::problem::{End, FieldError, FieldPath, Fleet, Place, Problem};
use crate::model::solution::{Reason, ReasonCode, Route, RouteDetail, Solution, Stop, Unassigned};
use crate::options::Options;
use crate::progress::control::RunControl;
use crate::Distance;

/// A metric over the solver's nodes (depots, then tasks) whose agent nodes stand for each
/// agent's start (as a source) and end (as a destination), over a base metric that also holds
/// the extra start and end points after the tasks.
pub(crate) struct Ends<'a, M: Metric> {
    base: &'a M,
    k: usize,
    /// The base node each agent's free part starts at: its start, or its last locked task.
    start: Vec<usize>,
    /// The base node each agent ends at; `None` for an open end.
    end: Vec<Option<usize>>,
    idle: Vec<f64>,
    symmetric: bool,
}

impl<'a, M: Metric> Ends<'a, M> {
    pub fn new(base: &'a M, k: usize, start: Vec<usize>, end: Vec<Option<usize>>) -> Self {
        let idle = (0..k)
            .map(|g| match end[g] {
                None => 0.0,
                Some(e) if e == start[g] => 0.0,
                Some(e) => base.dist(start[g], e),
            })
            .collect();
        let symmetric = base.symmetric() && (0..k).all(|g| start[g] == g && end[g] == Some(g));
        Ends {
            base,
            k,
            start,
            end,
            idle,
            symmetric,
        }
    }

    /// What agent `g` travels with no task: start → end (0 with an open end or one place).
    pub fn idle(&self, g: usize) -> f64 {
        self.idle[g]
    }

    pub fn is_open(&self, g: usize) -> bool {
        self.end[g].is_none()
    }
}

impl<M: Metric> Metric for Ends<'_, M> {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        let k = self.k;
        if from < k && from == to {
            return self.idle[from];
        }
        let a = if from < k { self.start[from] } else { from };
        let b = if to < k {
            match self.end[to] {
                Some(e) => e,
                None => return 0.0,
            }
        } else {
            to
        };
        self.base.dist(a, b)
    }

    /// Only when every route starts and ends at its depot: an agent node is then the same place
    /// both ways, and reversing a stretch of tasks costs nothing on a symmetric base.
    fn symmetric(&self) -> bool {
        self.symmetric
    }

    /// Task nodes are base nodes, so among them this is as symmetric as the base.
    fn tasks_symmetric(&self) -> bool {
        self.base.symmetric()
    }
}

/// Per agent and per task, what turns distances into durations and what limits a route.
pub(crate) struct Rules {
    k: usize,
    speed: Vec<f64>,
    factor: Vec<f64>,
    service: Vec<f64>,
    max_tasks: Vec<usize>,
    max_distance: Vec<f64>,
    max_duration: Vec<f64>,
    /// Row-major n × k: whether agent g may serve task t by skills and allowed lists; empty
    /// when every agent may serve every task.
    allowed: Vec<bool>,
    /// Row-major n × k: why agent g may not serve task t, if it may not.
    refusal: Vec<Option<ReasonCode>>,
    /// Per agent, its locked prefix: how many tasks, their distance from the start to the last
    /// of them, and their service time. Every route measure of the search is of the free part
    /// after the prefix; `duration` and `fits` add the prefix back.
    fixed_tasks: Vec<usize>,
    fixed_dist: Vec<f64>,
    fixed_serv: Vec<f64>,
}

impl Rules {
    /// The rules of `fleet` for `k` agents whose locked prefixes are `fixed_dist` long.
    pub fn new(fleet: &Fleet, k: usize, fixed_dist: Vec<f64>) -> Rules {
        let n = fleet.tasks.len();
        let restricted = fleet
            .tasks
            .iter()
            .any(|t| !t.skills.is_empty() || t.agents.is_some() || t.agent.is_some())
            || fleet.agents.iter().any(|a| !a.available);
        let mut refusal = Vec::new();
        if restricted {
            refusal = vec![None; n * k];
            for (t, spec) in fleet.tasks.iter().enumerate() {
                for (g, a) in fleet.agents.iter().enumerate() {
                    let code = if !a.available {
                        Some(ReasonCode::Unavailable)
                    } else if spec.agent.is_some_and(|h| h != g) {
                        Some(ReasonCode::Pinned)
                    } else if spec.agents.as_ref().is_some_and(|l| !l.contains(&g)) {
                        Some(ReasonCode::NotAllowed)
                    } else if !spec.skills.iter().all(|s| a.skills.contains(s)) {
                        Some(ReasonCode::Skills)
                    } else {
                        None
                    };
                    refusal[t * k + g] = code;
                }
            }
        }
        let fixed_serv = fleet
            .agents
            .iter()
            .map(|a| {
                a.locked_prefix()
                    .iter()
                    .map(|&t| fleet.tasks[t].service * a.service_factor)
                    .sum()
            })
            .collect();
        Rules {
            fixed_tasks: fleet
                .agents
                .iter()
                .map(|a| a.locked_prefix().len())
                .collect(),
            fixed_dist,
            fixed_serv,
            k,
            speed: fleet.agents.iter().map(|a| a.speed).collect(),
            factor: fleet.agents.iter().map(|a| a.service_factor).collect(),
            service: fleet.tasks.iter().map(|t| t.service).collect(),
            max_tasks: fleet
                .agents
                .iter()
                .map(|a| a.max_tasks.unwrap_or(usize::MAX))
                .collect(),
            max_distance: fleet
                .agents
                .iter()
                .map(|a| a.max_distance.unwrap_or(f64::INFINITY))
                .collect(),
            max_duration: fleet
                .agents
                .iter()
                .map(|a| a.max_duration.unwrap_or(f64::INFINITY))
                .collect(),
            allowed: refusal.iter().map(|r| r.is_none()).collect(),
            refusal,
        }
    }

    /// Returns true if agent `g` may serve task node `t` by skills and allowed lists.
    #[inline]
    pub fn may_serve(&self, g: usize, t: usize) -> bool {
        self.allowed.is_empty() || self.allowed[(t - self.k) * self.k + g]
    }

    /// The service time of task node `t` for agent `g`.
    #[inline]
    pub fn serve(&self, g: usize, t: usize) -> f64 {
        self.service[t - self.k] * self.factor[g]
    }

    /// The time agent `g` takes to travel `distance`.
    #[inline]
    pub fn travel(&self, g: usize, distance: f64) -> f64 {
        distance / self.speed[g]
    }

    /// The duration of a route of agent `g` whose free part has this distance and service
    /// time (its locked prefix added).
    #[inline]
    pub fn duration(&self, g: usize, distance: f64, service: f64) -> f64 {
        (distance + self.fixed_dist[g]) / self.speed[g] + service + self.fixed_serv[g]
    }

    /// Returns true if a route of agent `g` whose free part has `tasks` tasks, this distance
    /// and this duration (`duration`'s) keeps every limit.
    #[inline]
    pub fn fits(&self, g: usize, tasks: usize, distance: f64, duration: f64) -> bool {
        tasks + self.fixed_tasks[g] <= self.max_tasks[g]
            && distance + self.fixed_dist[g] <= self.max_distance[g]
            && duration <= self.max_duration[g]
    }

    /// Why agent `g` cannot serve task node `t` even alone, given a lower bound `distance` on
    /// the length of any route of `g` through `t`; `None` if it might.
    pub fn alone(&self, g: usize, t: usize, distance: f64) -> Option<Reason> {
        let i = t - self.k;
        if let Some(code) = self.refusal.get(i * self.k + g).copied().flatten() {
            let detail = match code {
                ReasonCode::NotAllowed => "not in the task's agents".to_string(),
                ReasonCode::Pinned => "the task is pinned to another agent".to_string(),
                ReasonCode::Unavailable => "the agent is unavailable".to_string(),
                _ => "lacks a skill the task needs".to_string(),
            };
            return Some(Reason {
                code,
                agent: Some(g),
                detail,
            });
        }
        let duration = self.duration(g, distance, self.serve(g, t));
        let distance = distance + self.fixed_dist[g];
        let (code, detail) = if self.max_tasks[g] <= self.fixed_tasks[g] {
            (
                ReasonCode::MaxTasks,
                format!("max_tasks is {}", self.max_tasks[g]),
            )
        } else if distance > self.max_distance[g] {
            (
                ReasonCode::MaxDistance,
                format!("alone: {distance} > {}", self.max_distance[g]),
            )
        } else if duration > self.max_duration[g] {
            (
                ReasonCode::MaxDuration,
                format!("alone: {duration} > {}", self.max_duration[g]),
            )
        } else {
            return None;
        };
        Some(Reason {
            code,
            agent: Some(g),
            detail,
        })
    }
}

/// What the fleet search works on: the base metric wrapped in `Ends`, the rules, and for each
/// task and agent a lower bound on the distance of any route of that agent through that task.
pub(crate) struct Setting<'a, M: Metric> {
    pub ends: Ends<'a, M>,
    pub rules: Rules,
    pub k: usize,
    pub n: usize,
    /// Whether the base metric obeys the triangle inequality.
    pub triangle: bool,
    /// Per task (node − k), the least distance into it from any task; per task the least out.
    min_in: Vec<f64>,
    min_out: Vec<f64>,
    /// Per agent, its locked prefix (task nodes), which the search never touches; per task
    /// (node − k), whether it is free (in no locked prefix).
    pub prefix: Vec<Vec<u32>>,
    pub free: Vec<bool>,
    /// Per agent, the base node its route really starts at (before any locked prefix).
    pub origin: Vec<usize>,
    /// Per agent, whether it takes part (`available`).
    pub available: Vec<bool>,
}

impl<'a, M: Metric> Setting<'a, M> {
    /// A setting without locked prefixes.
    #[cfg(test)]
    pub fn new(ends: Ends<'a, M>, rules: Rules, k: usize, n: usize, triangle: bool) -> Self {
        Setting::locked(ends, rules, k, n, triangle, Locks::none(k, n))
    }

    /// `new` with locked prefixes (`ends` then starts each agent's free part at the last of
    /// its locked tasks).
    pub fn locked(
        ends: Ends<'a, M>,
        rules: Rules,
        k: usize,
        n: usize,
        triangle: bool,
        locks: Locks,
    ) -> Self {
        let (mut min_in, mut min_out) = (Vec::new(), Vec::new());
        if !triangle {
            min_in = vec![f64::INFINITY; n];
            min_out = vec![f64::INFINITY; n];
            for (a, out) in min_out.iter_mut().enumerate() {
                for (b, into) in min_in.iter_mut().enumerate() {
                    if a != b {
                        let d = ends.dist(k + a, k + b);
                        *out = out.min(d);
                        *into = into.min(d);
                    }
                }
            }
        }
        Setting {
            ends,
            rules,
            k,
            n,
            triangle,
            min_in,
            min_out,
            prefix: locks.prefix,
            free: locks.free,
            origin: locks.origin,
            available: locks.available,
        }
    }

    /// The base metric's distance between base nodes `a` and `b` (the locked prefixes' legs).
    pub fn base_dist(&self, a: usize, b: usize) -> f64 {
        self.ends.base.dist(a, b)
    }

    /// A lower bound on the distance of any route of agent `g` that serves task node `t`:
    /// start → t → end where the triangle inequality holds, else the cheapest way into `t`
    /// plus the cheapest way out (the route enters it once and leaves it once).
    pub fn through(&self, g: usize, t: usize) -> f64 {
        let e = &self.ends;
        if self.triangle {
            return e.dist(g, t) + e.dist(t, g);
        }
        let i = t - self.k;
        let into = e.dist(g, t).min(self.min_in[i]);
        let out = if e.is_open(g) {
            0.0
        } else {
            e.dist(t, g).min(self.min_out[i])
        };
        into + out
    }

    /// Agent `g`'s route through task nodes `tasks` (its whole route, locked prefix first):
    /// distance from its real start to its end summed in visiting order, times, and schedule.
    /// An unavailable agent's empty route costs nothing.
    pub fn route(&self, g: usize, tasks: &[u32]) -> Route {
        let (k, rules) = (self.k, &self.rules);
        let mut time = 0.0;
        let mut distance = 0.0;
        let mut service_time = 0.0;
        let mut schedule = Vec::with_capacity(tasks.len());
        let mut prev = None;
        for &t in tasks {
            let t = t as usize;
            let leg = match prev {
                None => self.base_dist(self.origin[g], t),
                Some(p) => self.ends.dist(p, t),
            };
            distance += leg;
            time += rules.travel(g, leg);
            let arrival = time;
            let serve = rules.serve(g, t);
            service_time += serve;
            time += serve;
            schedule.push(Stop {
                task: t - k,
                arrival,
                departure: time,
            });
            prev = Some(t);
        }
        distance += match prev {
            None if self.prefix[g].is_empty() => self.ends.idle(g),
            // An empty route of an agent with locked tasks: only an evaluated plan has one.
            None => match self.ends.end[g] {
                Some(e) if e != self.origin[g] => self.base_dist(self.origin[g], e),
                _ => 0.0,
            },
            Some(p) => self.ends.dist(p, g),
        };
        let travel_time = rules.travel(g, distance);
        Route {
            agent: g,
            tasks: tasks.iter().map(|&t| t as usize - k).collect(),
            cost: travel_time + service_time,
            path: Vec::new(),
            detail: Some(RouteDetail {
                distance,
                travel_time,
                service_time,
                schedule,
            }),
        }
    }

    /// The base nodes agent `g`'s route through task nodes `tasks` (its whole route) passes:
    /// its start, the tasks, then its end unless open; with no task, start → end if the idle
    /// leg has a length, else none (an unavailable agent, an open end, one place).
    fn walk(&self, g: usize, tasks: &[u32]) -> Vec<usize> {
        let end = self.ends.end[g];
        if tasks.is_empty() {
            return match end {
                Some(e) if self.ends.idle(g) > 0.0 => vec![self.origin[g], e],
                _ => Vec::new(),
            };
        }
        let mut w = vec![self.origin[g]];
        w.extend(tasks.iter().map(|&t| t as usize));
        w.extend(end);
        w
    }

    /// On an obstacle problem, gives each of `routes` the waypoints of its walk among the
    /// obstacles, found by the searches behind the distances it was measured with.
    pub fn trace(&self, routes: &mut [Route], geometry: Geometry) {
        let Some(paths) = geometry.paths() else {
            return;
        };
        let walks: Vec<Vec<usize>> = routes
            .iter()
            .map(|r| {
                let tasks: Vec<u32> = r.tasks.iter().map(|&t| (self.k + t) as u32).collect();
                self.walk(r.agent, &tasks)
            })
            .collect();
        for (route, path) in routes.iter_mut().zip(paths.walks(&walks)) {
            route.path = path;
        }
    }

    /// Whether task node `t` is free (the search may place it).
    #[inline]
    pub fn is_free(&self, t: usize) -> bool {
        self.free[t - self.k]
    }

    /// Why no agent can serve task node `t`, one reason per agent, or `None` if one might.
    pub fn unservable(&self, t: usize) -> Option<Vec<Reason>> {
        let mut reasons = Vec::new();
        for g in 0..self.k {
            match self.rules.alone(g, t, self.through(g, t)) {
                Some(r) => reasons.push(r),
                None => return None,
            }
        }
        Some(reasons)
    }
}

/// The locked prefixes of a fleet problem, in the search's node numbers.
pub(crate) struct Locks {
    pub prefix: Vec<Vec<u32>>,
    pub free: Vec<bool>,
    pub origin: Vec<usize>,
    pub available: Vec<bool>,
}

impl Locks {
    fn none(k: usize, n: usize) -> Locks {
        Locks {
            prefix: vec![Vec::new(); k],
            free: vec![true; n],
            origin: (0..k).collect(),
            available: vec![true; k],
        }
    }
}

/// The base node numbering of a fleet problem: depots, tasks, then the extra start and end
/// points (points problems), with each agent's free start node (its start, or its last locked
/// task) and end node (`None` when open), and the locked prefixes. An unavailable agent stays
/// at its depot: its route is empty and costs nothing.
type Layout = (Vec<[f64; 2]>, Vec<usize>, Vec<Option<usize>>, Locks);

fn layout(problem: &Problem, fleet: &Fleet) -> Layout {
    let k = problem.agents().len();
    let mut points = problem.points();
    let node = |p: Place, points: &mut Vec<[f64; 2]>| match p {
        Place::Row(r) => r,
        Place::Point(q) => {
            points.push(q);
            points.len() - 1
        }
    };
    let mut start = Vec::new();
    let mut end = Vec::new();
    let mut locks = Locks::none(k, problem.tasks().len());
    for (g, a) in fleet.agents.iter().enumerate() {
        if !a.available {
            locks.available[g] = false;
            start.push(g);
            end.push(Some(g));
            continue;
        }
        let origin = a.start.map_or(g, |p| node(p, &mut points));
        locks.origin[g] = origin;
        let prefix = a.locked_prefix();
        for &t in prefix {
            locks.free[t] = false;
        }
        locks.prefix[g] = prefix.iter().map(|&t| (k + t) as u32).collect();
        start.push(prefix.last().map_or(origin, |&t| k + t));
        end.push(match a.end {
            End::Depot => Some(g),
            End::Open => None,
            End::At(p) => Some(node(p, &mut points)),
        });
    }
    (points, start, end, locks)
}

/// What a job on a `Setting` may use besides its distances.
#[derive(Clone, Copy)]
pub(crate) enum Geometry<'g> {
    /// Euclidean problems: the plane coordinates of the base nodes.
    Plane(&'g [[f64; 2]]),
    /// Obstacle problems: the shortest paths behind the table, for the routes' waypoints.
    Paths(&'g Paths<'g>),
    /// An obstacle problem whose table build was stopped: each distance of the setting is a
    /// search of its own, fine for measuring a few legs, far too slow to search with.
    Unbuilt(&'g Paths<'g>),
    /// Geographic and matrix problems.
    Abstract,
}

impl<'g> Geometry<'g> {
    /// The shortest paths among the obstacles, on an obstacle problem.
    fn paths(self) -> Option<&'g Paths<'g>> {
        match self {
            Geometry::Paths(p) | Geometry::Unbuilt(p) => Some(p),
            _ => None,
        }
    }
}

/// What runs on a fleet problem's `Setting`, whatever its base metric.
pub(crate) trait OnSetting {
    type Out;
    fn run<M: Metric>(self, s: &Setting<M>, geometry: Geometry) -> Self::Out;

    /// An obstacle problem's shortest-path table over `paths`' nodes, or `None` if the job
    /// stopped its build. Without a stop signal to honour, the build runs to the end.
    fn tabulate(&mut self, paths: &Paths) -> Option<Table> {
        paths.table(&|| false, &mut |_| false)
    }
}

/// Builds the `Setting` of `problem` with `fleet` and runs `job` on it. On an obstacle problem
/// the base metric is the shortest-path table `job.tabulate` builds (exact paths obey the
/// triangle inequality, grid lengths need not), or, if the job stopped the build, the exact
/// paths found leg by leg (`Geometry::Unbuilt`).
pub(crate) fn with_setting<J: OnSetting>(problem: &Problem, fleet: &Fleet, mut job: J) -> J::Out {
    let k = problem.agents().len();
    let n = problem.tasks().len();
    let (points, start, end, locks) = layout(problem, fleet);
    fn go<M: Metric, J: OnSetting>(
        base: &M,
        fleet: &Fleet,
        (k, n): (usize, usize),
        (start, end, locks): (Vec<usize>, Vec<Option<usize>>, Locks),
        triangle: bool,
        geometry: Geometry,
        job: J,
    ) -> J::Out {
        let fixed: Vec<f64> = (0..k)
            .map(|g| {
                let mut at = locks.origin[g];
                let mut d = 0.0;
                for &t in &locks.prefix[g] {
                    d += base.dist(at, t as usize);
                    at = t as usize;
                }
                d
            })
            .collect();
        let ends = Ends::new(base, k, start, end);
        let rules = Rules::new(fleet, k, fixed);
        let s = Setting::locked(ends, rules, k, n, triangle, locks);
        job.run(&s, geometry)
    }
    let parts = (start, end, locks);
    match problem.distance() {
        Distance::Euclidean => {
            let base = Euclid::new(points.clone());
            go(
                &base,
                fleet,
                (k, n),
                parts,
                true,
                Geometry::Plane(&points),
                job,
            )
        }
        Distance::Geographic => {
            let base = Geographic::new(&points);
            go(&base, fleet, (k, n), parts, true, Geometry::Abstract, job)
        }
        Distance::Matrix(m) => {
            let base = UserMatrix::new(Arc::clone(m));
            go(&base, fleet, (k, n), parts, false, Geometry::Abstract, job)
        }
        Distance::Obstacles(o) => {
            let paths = Paths::new(o, points);
            match job.tabulate(&paths) {
                Some(table) => {
                    let exact = o.resolution().is_none();
                    go(
                        &table,
                        fleet,
                        (k, n),
                        parts,
                        exact,
                        Geometry::Paths(&paths),
                        job,
                    )
                }
                // The exact method: fast for a few legs, unlike a grid.
                None => {
                    let paths = paths.exact();
                    go(
                        &paths,
                        fleet,
                        (k, n),
                        parts,
                        true,
                        Geometry::Unbuilt(&paths),
                        job,
                    )
                }
            }
        }
    }
}

/// The tasks of `problem` that no agent can serve even alone, each as a fault at its pointer
/// naming the first reason: what `options.unassigned: "forbid"` refuses before solving. Empty
/// for a problem without fleet fields. On an obstacle problem the distances are straight lines
/// (lower bounds of the real ways), except on a grid with distance limits, whose table this
/// builds.
pub fn unservable(problem: &Problem) -> Vec<FieldError> {
    infeasible(problem).1
}

/// The agents of `problem` whose start → end leg alone breaks their `max_distance` or
/// `max_duration`: no plan keeps their limits, so such a problem is refused whatever the
/// `unassigned` policy.
pub fn stranded(problem: &Problem) -> Vec<FieldError> {
    infeasible(problem).0
}

fn infeasible(problem: &Problem) -> (Vec<FieldError>, Vec<FieldError>) {
    let Some(fleet) = problem.fleet() else {
        return Default::default();
    };
    let limits = fleet
        .agents
        .iter()
        .any(|a| a.max_distance.is_some() || a.max_duration.is_some());
    match problem.distance() {
        // An exact way around obstacles is never shorter than the straight line, so task
        // verdicts on straight lines are proofs the search's own (on exact paths) include, and
        // checking a request builds no shortest-path table. The agents' verdicts need only a
        // few legs each (the locked prefix, the way to the end), found on their own. Grid
        // lengths break the triangle inequality, so the search proves less with them: with
        // distance limits a grid problem is checked on its own table, for the verdicts to
        // agree; without limits no verdict needs a distance.
        Distance::Obstacles(o) if o.resolution().is_none() || !limits => {
            let straight = Problem::with_fleet(
                problem.agents().to_vec(),
                problem.tasks().to_vec(),
                Distance::Euclidean,
                Some(fleet.clone()),
            );
            let Ok(straight) = straight else {
                return Default::default();
            };
            let tasks = with_setting(&straight, fleet, Faults { table: true }).1;
            let agents = with_setting(problem, fleet, Faults { table: false }).0;
            (agents, tasks)
        }
        _ => with_setting(problem, fleet, Faults { table: true }),
    }
}

/// The faults `stranded` and `unservable` report.
struct Faults {
    /// Whether an obstacle problem's whole table may be built (else legs are found one by
    /// one, and only the agents' verdicts are asked for: the tasks' need n × k legs).
    table: bool,
}

impl OnSetting for Faults {
    type Out = (Vec<FieldError>, Vec<FieldError>);

    fn tabulate(&mut self, paths: &Paths) -> Option<Table> {
        match self.table {
            true => paths.table(&|| false, &mut |_| false),
            false => None,
        }
    }

    fn run<M: Metric>(self, setting: &Setting<M>, _: Geometry) -> Self::Out {
        let (k, n) = (setting.k, setting.n);
        let rules = &setting.rules;
        let mut agents = Vec::new();
        for g in 0..k {
            let d = setting.ends.idle(g) + rules.fixed_dist[g];
            let t = rules.duration(g, setting.ends.idle(g), 0.0);
            let path = FieldPath::new().key("agents").index(g);
            let what = if setting.prefix[g].is_empty() {
                "its start → end leg alone"
            } else {
                "its locked tasks and the way to its end alone"
            };
            if d > rules.max_distance[g] {
                agents.push(FieldError::new(
                    path.key("max_distance"),
                    format!("{what} is {d} long, above it"),
                ));
            } else if t > rules.max_duration[g] {
                agents.push(FieldError::new(
                    path.key("max_duration"),
                    format!("{what} takes {t}, above it"),
                ));
            } else if rules.fixed_tasks[g] > rules.max_tasks[g] {
                agents.push(FieldError::new(
                    path.key("max_tasks"),
                    format!("it has {} locked tasks, above it", rules.fixed_tasks[g]),
                ));
            }
        }
        let mut out = Vec::new();
        let asked = if self.table { n } else { 0 };
        for i in (0..asked).filter(|&i| setting.free[i]) {
            if let Some(reasons) = setting.unservable(k + i) {
                let first = &reasons[0];
                let path = FieldPath::new().key("tasks").index(i);
                let path = match first.code {
                    ReasonCode::Skills => path.key("skills"),
                    ReasonCode::NotAllowed => path.key("agents"),
                    ReasonCode::Pinned => path.key("agent"),
                    _ => path,
                };
                let agent = first
                    .agent
                    .map_or(String::new(), |g| format!(" agent {g}:"));
                out.push(FieldError::new(
                    path,
                    format!(
                        "no agent can serve this task even alone ({}:{agent} {})",
                        first.code.as_str(),
                        first.detail
                    ),
                ));
                if out.len() >= crate::model::problem::MAX_REPORTED_ERRORS {
                    break;
                }
            }
        }
        (agents, out)
    }
}

/// Solves a fleet problem (`lib::solve`'s arm when `Problem::fleet` is set and holds more
/// than a warm start).
pub(crate) fn solve(
    problem: &Problem,
    fleet: &Fleet,
    options: &Options,
    watch: RunControl,
) -> Solution {
    struct Solve<'o, 'w> {
        options: &'o Options,
        watch: RunControl<'w>,
        warm: Option<Vec<Vec<usize>>>,
    }
    impl OnSetting for Solve<'_, '_> {
        type Out = Solution;
        fn run<M: Metric>(self, s: &Setting<M>, geometry: Geometry) -> Solution {
            let mut solution = match geometry {
                Geometry::Unbuilt(_) => unbuilt(s, self.watch),
                Geometry::Plane(points) => {
                    search::run(s, Some(points), self.options, self.watch, self.warm)
                }
                _ => search::run(s, None, self.options, self.watch, self.warm),
            };
            let tracing = std::time::Instant::now();
            s.trace(&mut solution.routes, geometry);
            solution.elapsed += tracing.elapsed();
            solution
        }

        /// The table build is the solve's first phase: it reports progress and stops on
        /// request, as a plain obstacle solve's does.
        fn tabulate(&mut self, paths: &Paths) -> Option<Table> {
            let nodes = paths.nodes();
            let watch = &mut self.watch;
            watch.building(0, nodes);
            let stop = watch.stop_signal();
            paths.table(&|| stop.is_stopped(), &mut |rows| {
                watch.building(rows, nodes)
            })
        }
    }
    let warm = fleet.is_warm().then(|| fleet.warm_routes());
    let job = Solve {
        options,
        watch,
        warm,
    };
    with_setting(problem, fleet, job)
}

/// The answer to a stop during an obstacle problem's table build: a valid plan, not a good
/// one. Every agent keeps only its locked tasks (its start → end leg otherwise) and every other
/// task is left out: with limits, skills and pins, no single route is sure to take them all.
fn unbuilt<M: Metric>(s: &Setting<M>, watch: RunControl) -> Solution {
    let routes: Vec<Route> = (0..s.k).map(|g| s.route(g, &s.prefix[g])).collect();
    let unassigned = (0..s.n)
        .filter(|&i| s.free[i])
        .map(|task| Unassigned {
            task,
            reasons: vec![Reason {
                code: ReasonCode::NoRoom,
                agent: None,
                detail: "the solve was stopped while the distances were being built".into(),
            }],
        })
        .collect();
    Solution::cancelled(routes, unassigned, watch.elapsed(), watch.into_curve())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_nodes_mean_the_start_when_left_and_the_end_when_entered() {
        // Agent 0: depot (0,0), start (10,0) = node 3, end (0,10) = node 4. Agent 1 open.
        let pts = vec![[0.0, 0.0], [5.0, 5.0], [3.0, 4.0], [10.0, 0.0], [0.0, 10.0]];
        let base = Euclid::new(pts);
        let e = Ends::new(&base, 2, vec![3, 1], vec![Some(4), None]);
        assert_eq!(e.dist(0, 2), base.dist(3, 2));
        assert_eq!(e.dist(2, 0), base.dist(2, 4));
        assert_eq!(e.dist(2, 1), 0.0);
        assert_eq!(e.dist(1, 2), base.dist(1, 2));
        assert_eq!(e.idle(0), base.dist(3, 4));
        assert_eq!(e.dist(0, 0), e.idle(0));
        assert_eq!(e.idle(1), 0.0);
        assert!(!e.symmetric());
        let same = Ends::new(&base, 2, vec![0, 1], vec![Some(0), Some(1)]);
        assert!(same.symmetric());
        assert_eq!(same.idle(0), 0.0);
    }

    #[test]
    fn reversing_tasks_between_a_start_and_a_different_end_costs_only_its_boundary() {
        use crate::tour::{at, reversal_extra};
        // One agent at (0,0) ending at (9,9) (node 5); tasks are nodes 1..=4.
        let pts = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 3.0],
            [5.0, 1.0],
            [7.0, 6.0],
            [9.0, 9.0],
        ];
        let base = Euclid::new(pts);
        let e = Ends::new(&base, 1, vec![0], vec![Some(5)]);
        assert!(!e.symmetric() && e.tasks_symmetric());
        let tour = [1u32, 2, 3, 4];
        // What travelling extended positions from..=to backwards adds, edge by edge.
        let slow = |from: usize, to: usize| -> f64 {
            (from..to)
                .map(|p| {
                    let (u, v) = (at(&tour, 0, p), at(&tour, 0, p + 1));
                    e.dist(v, u) - e.dist(u, v)
                })
                .sum()
        };
        assert_eq!(reversal_extra(&e, &tour, 0, 1, 4), 0.0);
        assert_eq!(slow(1, 4), 0.0);
        // With the agent node inside, the start and the end trade places: not free.
        for (from, to) in [(0, 2), (3, 5), (0, 5)] {
            let extra = reversal_extra(&e, &tour, 0, from, to);
            assert!(extra.abs() > 1e-9);
            assert!((extra - slow(from, to)).abs() < 1e-12);
        }
    }
}
