//! The rules the heterogeneous-fleet fields must satisfy, checked once when a problem is built.

use super::problem::{
    Agent, AgentSpec, End, FieldError, FieldPath, Fleet, Place, Task, TaskSpec, MAX_REPORTED_ERRORS,
};
use crate::metric::Distance;

impl Fleet {
    /// Returns true if some agent starts or ends at a matrix row rather than a point.
    pub fn uses_rows(&self) -> bool {
        self.agents.iter().any(|a| {
            matches!(a.start, Some(Place::Row(_))) || matches!(a.end, End::At(Place::Row(_)))
        })
    }

    /// Returns true if the only fields set are agents' `route` and `available`: a warm start
    /// of a problem that is otherwise today's, over the agents still available, which the main
    /// pipeline solves (the fleet search is not needed, and the results keep today's form).
    pub fn is_plain(&self) -> bool {
        self.agents.iter().all(|a| {
            a.locked == 0
                && AgentSpec {
                    route: None,
                    available: true,
                    ..a.clone()
                } == AgentSpec::default()
        }) && self.tasks.iter().all(|t| *t == TaskSpec::default())
    }

    /// Returns true if the fleet search must solve this problem: some field beyond warm routes
    /// and agents out is set, or no agent is left (the search then leaves every task out).
    pub fn needs_search(&self) -> bool {
        !self.is_plain() || self.agents.iter().all(|a| !a.available)
    }

    /// Returns true if some agent has a `route`: the search starts from those routes.
    pub fn is_warm(&self) -> bool {
        self.agents.iter().any(|a| a.route.is_some())
    }

    /// The starting plan: every agent's route (empty where it has none), as task indices.
    pub fn warm_routes(&self) -> Vec<Vec<usize>> {
        self.agents
            .iter()
            .map(|a| a.route.clone().unwrap_or_default())
            .collect()
    }

    /// Returns true if some agent starts or ends away from its depot (an open end counts).
    pub fn moves_ends(&self) -> bool {
        self.agents
            .iter()
            .any(|a| a.start.is_some() || a.end != End::Depot)
    }

    /// The starts and ends given as points, each with its pointer (`/agents/i/start`,
    /// `/agents/i/end`): with obstacles they must lie in free space like the depots.
    pub(crate) fn points(&self) -> Vec<(FieldPath, [f64; 2])> {
        let mut out = Vec::new();
        for (i, a) in self.agents.iter().enumerate() {
            let at = |key: &'static str| FieldPath::new().key("agents").index(i).key(key);
            if let Some(Place::Point(p)) = a.start {
                out.push((at("start"), p));
            }
            if let End::At(Place::Point(p)) = a.end {
                out.push((at("end"), p));
            }
        }
        out
    }

    /// Every fault of these fields against the problem's members and distance (with
    /// obstacles, where the points lie is `Problem::with_fleet`'s check, with the depots').
    pub(crate) fn check(
        &self,
        agents: &[Agent],
        tasks: &[Task],
        distance: &Distance,
    ) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let mut push = |path: FieldPath, message: String| {
            if errors.len() < MAX_REPORTED_ERRORS {
                errors.push(FieldError::new(path, message));
            }
        };
        if self.agents.len() != agents.len() || self.tasks.len() != tasks.len() {
            push(
                FieldPath::new(),
                "the fleet fields do not match the agents and tasks".into(),
            );
            return errors;
        }
        let rows = match distance {
            Distance::Matrix(m) => Some(m.size()),
            _ => None,
        };
        let min_rows = agents.len() + tasks.len();
        for (i, a) in self.agents.iter().enumerate() {
            let at = |key: &'static str| FieldPath::new().key("agents").index(i).key(key);
            let places = [
                (a.start, "start", "start_index"),
                (
                    match a.end {
                        End::At(p) => Some(p),
                        _ => None,
                    },
                    "end",
                    "end_index",
                ),
            ];
            for (place, point_key, row_key) in places {
                match (place, distance, rows) {
                    (None, ..) => {}
                    (Some(Place::Point(_)), _, Some(_)) => push(
                        at(point_key),
                        format!("a matrix problem names this point by its row: use {row_key}"),
                    ),
                    (Some(Place::Row(_)), _, None) => push(
                        at(row_key),
                        format!("only a matrix problem has rows: use {point_key}"),
                    ),
                    (Some(Place::Row(r)), _, Some(size)) if r >= size.max(min_rows) => push(
                        at(row_key),
                        format!("row {r} does not exist: the matrix has {size} rows"),
                    ),
                    (Some(Place::Row(_)), ..) => {}
                    (Some(Place::Point(p)), d, None) => {
                        if !p.iter().all(|c| c.is_finite()) {
                            push(at(point_key), "not a finite number".into());
                        } else if *d == Distance::Geographic {
                            let [lon, lat] = p;
                            if !(-180.0..=180.0).contains(&lon) {
                                push(
                                    at(point_key),
                                    format!("longitude {lon} is outside [-180, 180]"),
                                );
                            } else if !(-90.0..=90.0).contains(&lat) {
                                push(
                                    at(point_key),
                                    format!("latitude {lat} is outside [-90, 90]"),
                                );
                            }
                        }
                    }
                }
            }
            if !(a.speed.is_finite() && a.speed > 0.0) {
                push(
                    at("speed"),
                    format!("must be a positive number, not {}", a.speed),
                );
            }
            if !(a.service_factor.is_finite() && a.service_factor >= 0.0) {
                push(
                    at("service_factor"),
                    format!("must be at least 0, not {}", a.service_factor),
                );
            }
            for (v, key) in [
                (a.max_distance, "max_distance"),
                (a.max_duration, "max_duration"),
            ] {
                if let Some(v) = v {
                    if !(v.is_finite() && v >= 0.0) {
                        push(at(key), format!("must be at least 0, not {v}"));
                    }
                }
            }
        }
        let k = agents.len();
        self.check_plan(agents, tasks, &mut push);
        for (i, t) in self.tasks.iter().enumerate() {
            let at = |key: &'static str| FieldPath::new().key("tasks").index(i).key(key);
            if !(t.service.is_finite() && t.service >= 0.0) {
                push(
                    at("service"),
                    format!("must be at least 0, not {}", t.service),
                );
            }
            if let Some(list) = &t.agents {
                for (j, &g) in list.iter().enumerate() {
                    if g >= k {
                        push(at("agents").index(j), format!("agent {g} does not exist"));
                    }
                }
            }
        }
        errors
    }

    /// The faults of the re-planning fields: routes (unknown or repeated tasks, a task in two
    /// routes), `locked` (longer than the route, on an unavailable agent, a locked task the
    /// agent may not serve or that is pinned elsewhere) and pins (to a missing or unavailable
    /// agent).
    fn check_plan(
        &self,
        agents: &[Agent],
        tasks: &[Task],
        push: &mut impl FnMut(FieldPath, String),
    ) {
        let n = tasks.len();
        let k = agents.len();
        let mut placed: Vec<Option<(usize, usize)>> = vec![None; n];
        for (g, a) in self.agents.iter().enumerate() {
            let agent = || FieldPath::new().key("agents").index(g);
            let route = a.route.as_deref().unwrap_or(&[]);
            for (p, &t) in route.iter().enumerate() {
                let at = || agent().key("route").index(p);
                if t >= n {
                    push(at(), format!("task {t} does not exist"));
                    continue;
                }
                match placed[t] {
                    Some((h, q)) if h == g => push(
                        at(),
                        format!("task {:?} is already at route[{q}]", tasks[t].id),
                    ),
                    Some((h, _)) => push(
                        at(),
                        format!(
                            "task {:?} is already in the route of agents[{h}]",
                            tasks[t].id
                        ),
                    ),
                    None => placed[t] = Some((g, p)),
                }
                if p >= a.locked {
                    continue;
                }
                let spec = &self.tasks[t];
                if spec.agents.as_ref().is_some_and(|l| !l.contains(&g))
                    || !spec.skills.iter().all(|s| a.skills.contains(s))
                {
                    push(
                        at(),
                        format!(
                            "task {:?} is locked on this agent, which may not serve it (skills                              or the task's agents)",
                            tasks[t].id
                        ),
                    );
                }
                if spec.agent.is_some_and(|h| h != g) {
                    push(
                        FieldPath::new().key("tasks").index(t).key("agent"),
                        format!("the task is locked on agents[{g}]"),
                    );
                }
            }
            if a.locked > route.len() {
                push(
                    agent().key("locked"),
                    format!(
                        "{} is longer than the route ({} tasks)",
                        a.locked,
                        route.len()
                    ),
                );
            } else if a.locked > 0 && !a.available {
                push(
                    agent().key("locked"),
                    "an unavailable agent serves no task, so it cannot keep locked ones".into(),
                );
            }
        }
        for (t, spec) in self.tasks.iter().enumerate() {
            let Some(g) = spec.agent else { continue };
            let at = || FieldPath::new().key("tasks").index(t).key("agent");
            if g >= k {
                push(at(), format!("agent {g} does not exist"));
            } else if !self.agents[g].available {
                push(at(), format!("agent {:?} is unavailable", agents[g].id));
            }
        }
    }
}
