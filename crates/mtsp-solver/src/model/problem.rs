//! The problem as the search sees it: built once, validated once.
//!
//! Nodes are numbered depots first, then tasks: agent `g` is node `g` and task `i` is node
//! `k + i`. Every later stage indexes by these numbers and never re-validates.

use std::borrow::Cow;
use std::fmt;

use crate::metric::Distance;

/// One agent: a name the caller chose and the depot its route starts and ends at.
///
/// Several agents may share a depot; the single-depot mTSP of the literature is the case where
/// all of them do.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    pub id: String,
    pub depot: [f64; 2],
}

/// One task: a name and the place an agent must visit.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub id: String,
    pub location: [f64; 2],
}

/// Where a route starts or ends when it is not the depot: a point (plane or `[lon, lat]`), or
/// for matrix problems a row of the matrix (extra rows come after the tasks').
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    Point([f64; 2]),
    Row(usize),
}

/// Where a route ends.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum End {
    /// Back at the depot (today's behaviour).
    #[default]
    Depot,
    /// At its last task: nothing is paid after it.
    Open,
    At(Place),
}

/// What makes one agent unlike another: where it starts and ends, how fast it moves, how long
/// its service takes, its limits and its skills. The default is today's agent: depot to depot,
/// speed 1, no service scaling, no limits, no skills.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentSpec {
    pub start: Option<Place>,
    pub end: End,
    /// Distance units per time unit; positive and finite.
    pub speed: f64,
    /// Multiplies every task's service time for this agent; finite and at least 0.
    pub service_factor: f64,
    pub max_tasks: Option<usize>,
    pub max_distance: Option<f64>,
    pub max_duration: Option<f64>,
    pub skills: Vec<String>,
    /// The agent's current plan (task indices in visiting order): the search starts from it.
    /// Tasks in no route are free; a warm start never makes the plan worse than it.
    pub route: Option<Vec<usize>>,
    /// The first `locked` tasks of `route` stay first, in that order, on this agent.
    pub locked: usize,
    /// An unavailable agent takes no task and costs nothing (it is out of the operation).
    pub available: bool,
}

impl AgentSpec {
    /// The locked tasks: the first `locked` of `route` (fewer if the route is shorter, which
    /// validation refuses).
    pub fn locked_prefix(&self) -> &[usize] {
        self.route
            .as_deref()
            .map_or(&[][..], |r| &r[..self.locked.min(r.len())])
    }
}

impl Default for AgentSpec {
    fn default() -> AgentSpec {
        AgentSpec {
            start: None,
            end: End::Depot,
            speed: 1.0,
            service_factor: 1.0,
            max_tasks: None,
            max_distance: None,
            max_duration: None,
            skills: Vec::new(),
            route: None,
            locked: 0,
            available: true,
        }
    }
}

/// What one task asks of its agent: time spent there, skills, and which agents may serve it.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TaskSpec {
    /// Time at the task, finite and at least 0.
    pub service: f64,
    /// The agent must have all of them.
    pub skills: Vec<String>,
    /// The agents (by index) allowed to serve it; `None` is every agent.
    pub agents: Option<Vec<usize>>,
    /// Pinned: the one agent (by index) that must serve it, anywhere in its route.
    pub agent: Option<usize>,
}

/// The heterogeneous-fleet fields of a problem, one spec per agent and per task. A problem
/// without it (`Problem::fleet` is `None`) is solved exactly as before these fields existed.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Fleet {
    pub agents: Vec<AgentSpec>,
    pub tasks: Vec<TaskSpec>,
}

/// A step in the path to a field of the problem's input form.
///
/// A key is usually one of the schema's own names (borrowed, no allocation), but it may be any
/// name a caller sent, such as an unknown field being refused, so it can also own its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segment {
    Key(Cow<'static, str>),
    Index(usize),
}

/// The path to the element an error is about, as in `tasks[17].location`.
///
/// It renders both as that dotted form and as a JSON pointer (`/tasks/17/location`), so the CLI
/// and the HTTP API name the same element the same way.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct FieldPath(pub Vec<Segment>);

impl FieldPath {
    pub fn new() -> FieldPath {
        FieldPath(Vec::new())
    }

    pub fn key(mut self, key: impl Into<Cow<'static, str>>) -> FieldPath {
        self.0.push(Segment::Key(key.into()));
        self
    }

    pub fn index(mut self, index: usize) -> FieldPath {
        self.0.push(Segment::Index(index));
        self
    }

    /// Returns true if `other` is this path or lies inside the element it names.
    pub fn contains(&self, other: &FieldPath) -> bool {
        other.0.starts_with(&self.0)
    }

    /// Returns this path as an RFC 6901 JSON pointer: `""` is the whole document, and `~` and
    /// `/` inside a key (a caller's unknown field may hold them) are escaped as `~0` and `~1`.
    pub fn pointer(&self) -> String {
        let mut out = String::new();
        for seg in &self.0 {
            out.push('/');
            match seg {
                Segment::Key(k) => out.push_str(&k.replace('~', "~0").replace('/', "~1")),
                Segment::Index(i) => out.push_str(&i.to_string()),
            }
        }
        out
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, seg) in self.0.iter().enumerate() {
            match seg {
                Segment::Key(k) if n == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// What is wrong with one element of a problem.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct FieldError {
    pub path: FieldPath,
    pub message: String,
}

impl FieldError {
    pub fn new(path: FieldPath, message: impl Into<String>) -> FieldError {
        FieldError {
            path,
            message: message.into(),
        }
    }
}

/// Every reason a problem was refused, each naming its element.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ProblemError {
    pub errors: Vec<FieldError>,
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let shown: Vec<String> = self.errors.iter().take(5).map(|e| e.to_string()).collect();
        write!(f, "{}", shown.join("; "))?;
        if self.errors.len() > 5 {
            write!(f, "; and {} more", self.errors.len() - 5)?;
        }
        Ok(())
    }
}

/// At most this many field errors are collected: a huge bad body gets a useful answer, not a
/// huge one.
pub const MAX_REPORTED_ERRORS: usize = 100;

/// A validated problem: at least one agent and one task, finite coordinates, unique ids, and a
/// distance definition that fits the node count (with obstacles: every node in free space, and
/// free space connecting them all).
#[derive(Clone, Debug)]
pub struct Problem {
    agents: Vec<Agent>,
    tasks: Vec<Task>,
    distance: Distance,
    /// Per node (depots first), whether the caller wrote that id as an integer. The solver only
    /// compares ids, as text, but a caller who sent `7` expects `7` back, not `"7"`. Empty when
    /// every id is text.
    integer_ids: Vec<bool>,
    fleet: Option<Fleet>,
}

impl Problem {
    /// Validates and builds a problem. Fewer tasks than agents is legal: the extra agents stay
    /// idle with cost 0.
    pub fn new(
        agents: Vec<Agent>,
        tasks: Vec<Task>,
        distance: Distance,
    ) -> Result<Problem, ProblemError> {
        Problem::with_fleet(agents, tasks, distance, None)
    }

    /// `new` for agents at `depots` and tasks at `places`, named by position (`a0…`, `t0…`):
    /// how generated problems and most tests are built.
    pub fn at_points(
        depots: &[[f64; 2]],
        places: &[[f64; 2]],
        distance: Distance,
    ) -> Result<Problem, ProblemError> {
        let agents = depots
            .iter()
            .enumerate()
            .map(|(i, &depot)| Agent {
                id: format!("a{i}"),
                depot,
            })
            .collect();
        let tasks = places
            .iter()
            .enumerate()
            .map(|(i, &location)| Task {
                id: format!("t{i}"),
                location,
            })
            .collect();
        Problem::new(agents, tasks, distance)
    }

    /// `new` with the heterogeneous-fleet fields: their points are checked like depots (finite,
    /// in range, not inside a polygon, connected to the rest by free space), their matrix rows
    /// must exist, speeds must be positive.
    /// With a matrix, rows past the tasks' are allowed only as some agent's start or end.
    pub fn with_fleet(
        agents: Vec<Agent>,
        tasks: Vec<Task>,
        distance: Distance,
        fleet: Option<Fleet>,
    ) -> Result<Problem, ProblemError> {
        let mut errors = Problem::check_members(&agents, &tasks);
        if let Some(f) = &fleet {
            errors.extend(f.check(&agents, &tasks, &distance));
            errors.truncate(MAX_REPORTED_ERRORS);
        }
        let extra_rows = match (&fleet, &distance) {
            (Some(f), Distance::Matrix(m)) if f.uses_rows() => {
                m.size().saturating_sub(agents.len() + tasks.len())
            }
            _ => 0,
        };
        let mut push = |e: FieldError| {
            if errors.len() < MAX_REPORTED_ERRORS {
                errors.push(e);
            }
        };
        if let Err(e) = distance.validate(agents.len() + tasks.len() + extra_rows) {
            e.into_iter().for_each(&mut push);
        }
        if distance == Distance::Geographic {
            let depots = agents.iter().enumerate().map(|(i, a)| {
                (
                    FieldPath::new().key("agents").index(i).key("depot"),
                    a.depot,
                )
            });
            let places = tasks.iter().enumerate().map(|(i, t)| {
                (
                    FieldPath::new().key("tasks").index(i).key("location"),
                    t.location,
                )
            });
            for (path, [lon, lat]) in depots.chain(places) {
                if !(-180.0..=180.0).contains(&lon) {
                    push(FieldError::new(
                        path,
                        format!("longitude {lon} is outside [-180, 180]"),
                    ));
                } else if !(-90.0..=90.0).contains(&lat) {
                    push(FieldError::new(
                        path,
                        format!("latitude {lat} is outside [-90, 90]"),
                    ));
                }
            }
        }
        if let Distance::Obstacles(o) = &distance {
            // The fleet's start and end points after the nodes: free space must connect them
            // all, and the grid must cover them all.
            let extra = fleet.as_ref().map(Fleet::points).unwrap_or_default();
            let points: Vec<[f64; 2]> = agents
                .iter()
                .map(|a| a.depot)
                .chain(tasks.iter().map(|t| t.location))
                .chain(extra.iter().map(|e| e.1))
                .collect();
            if points.iter().flatten().all(|c| c.is_finite()) {
                let (k, nodes) = (agents.len(), agents.len() + tasks.len());
                for (node, message) in o.check_nodes(&points) {
                    let path = match node.checked_sub(nodes) {
                        Some(e) => extra[e].0.clone(),
                        None => node_path(node, k),
                    };
                    push(FieldError::new(path, message));
                }
                if let Some(message) = o.check_grid(&points) {
                    push(FieldError::new(
                        FieldPath::new().key("distance").key("resolution"),
                        message,
                    ));
                }
            }
        }
        if errors.is_empty() {
            Ok(Problem {
                agents,
                tasks,
                distance,
                integer_ids: Vec::new(),
                fleet,
            })
        } else {
            Err(ProblemError { errors })
        }
    }

    /// The checks that need no distance: at least one agent and one task, finite coordinates
    /// and unique ids. `Problem::new` makes them too; a decoder calls this alone to report these
    /// faults while another part of the body (the distance, say) is unusable.
    pub fn check_members(agents: &[Agent], tasks: &[Task]) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let mut push = |e: FieldError| {
            if errors.len() < MAX_REPORTED_ERRORS {
                errors.push(e);
            }
        };
        if agents.is_empty() {
            push(FieldError::new(
                FieldPath::new().key("agents"),
                "at least one agent is required",
            ));
        }
        if tasks.is_empty() {
            push(FieldError::new(
                FieldPath::new().key("tasks"),
                "at least one task is required",
            ));
        }
        let mut seen = std::collections::HashMap::with_capacity(agents.len());
        for (i, a) in agents.iter().enumerate() {
            let path = FieldPath::new().key("agents").index(i);
            if !a.depot.iter().all(|c| c.is_finite()) {
                push(FieldError::new(
                    path.clone().key("depot"),
                    "not a finite number",
                ));
            }
            if let Some(first) = seen.insert(a.id.as_str(), i) {
                push(FieldError::new(
                    path.key("id"),
                    format!("duplicate id {:?} (first at agents[{first}])", a.id),
                ));
            }
        }
        let mut seen = std::collections::HashMap::with_capacity(tasks.len());
        for (i, t) in tasks.iter().enumerate() {
            let path = FieldPath::new().key("tasks").index(i);
            if !t.location.iter().all(|c| c.is_finite()) {
                push(FieldError::new(
                    path.clone().key("location"),
                    "not a finite number",
                ));
            }
            if let Some(first) = seen.insert(t.id.as_str(), i) {
                push(FieldError::new(
                    path.key("id"),
                    format!("duplicate id {:?} (first at tasks[{first}])", t.id),
                ));
            }
        }
        errors
    }

    /// Records which ids the caller wrote as integers, by node number (depots first; numbers
    /// past the last node are ignored), so that they are echoed back as integers.
    pub fn set_integer_ids(&mut self, nodes: impl IntoIterator<Item = usize>) {
        let n = self.nodes();
        for node in nodes.into_iter().filter(|&v| v < n) {
            if self.integer_ids.is_empty() {
                self.integer_ids = vec![false; n];
            }
            self.integer_ids[node] = true;
        }
    }

    /// Returns true if the caller wrote the id of node `node` (depots first) as an integer.
    pub fn id_is_integer(&self, node: usize) -> bool {
        self.integer_ids.get(node).copied().unwrap_or(false)
    }

    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }

    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    pub fn distance(&self) -> &Distance {
        &self.distance
    }

    /// The heterogeneous-fleet fields, if the problem has any.
    pub fn fleet(&self) -> Option<&Fleet> {
        self.fleet.as_ref()
    }

    /// This problem warm-started from `routes` (per agent, task indices): each agent's `route`
    /// replaced, locked counts kept (a plan the solver returned keeps its locked prefixes, so it
    /// is a valid start). What a resumed job and a re-plan use; the same validation applies.
    pub fn warm_started(&self, routes: Vec<Vec<usize>>) -> Result<Problem, ProblemError> {
        let (k, n) = (self.agents.len(), self.tasks.len());
        let mut fleet = self.fleet.clone().unwrap_or_else(|| Fleet {
            agents: vec![AgentSpec::default(); k],
            tasks: vec![TaskSpec::default(); n],
        });
        let mut routes = routes.into_iter();
        for a in &mut fleet.agents {
            a.route = Some(routes.next().unwrap_or_default());
        }
        let mut p = Problem::with_fleet(
            self.agents.clone(),
            self.tasks.clone(),
            self.distance.clone(),
            Some(fleet),
        )?;
        p.integer_ids = self.integer_ids.clone();
        Ok(p)
    }

    /// The number of nodes: depots and tasks.
    pub fn nodes(&self) -> usize {
        self.agents.len() + self.tasks.len()
    }

    /// The node number of task `i`.
    pub fn task_node(&self, i: usize) -> usize {
        self.agents.len() + i
    }

    /// The plane coordinates of every node, depots first.
    pub fn points(&self) -> Vec<[f64; 2]> {
        self.agents
            .iter()
            .map(|a| a.depot)
            .chain(self.tasks.iter().map(|t| t.location))
            .collect()
    }
}

/// The element that places node `node` (depots first, then tasks) when there are `k` agents.
pub fn node_path(node: usize, k: usize) -> FieldPath {
    if node < k {
        FieldPath::new().key("agents").index(node).key("depot")
    } else {
        FieldPath::new()
            .key("tasks")
            .index(node - k)
            .key("location")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(id: &str, x: f64) -> Agent {
        Agent {
            id: id.into(),
            depot: [x, 0.0],
        }
    }

    fn task(id: &str, x: f64) -> Task {
        Task {
            id: id.into(),
            location: [x, 1.0],
        }
    }

    #[test]
    fn a_valid_problem_is_built() {
        let p = Problem::new(
            vec![agent("a", 0.0)],
            vec![task("t", 1.0)],
            Distance::Euclidean,
        )
        .unwrap();
        assert_eq!(p.nodes(), 2);
        assert_eq!(p.task_node(0), 1);
    }

    #[test]
    fn errors_name_the_element_in_both_forms() {
        let err = Problem::new(
            vec![agent("a", 0.0), agent("a", 1.0)],
            vec![task("t", f64::NAN)],
            Distance::Euclidean,
        )
        .unwrap_err();
        let texts: Vec<String> = err.errors.iter().map(|e| e.to_string()).collect();
        assert!(texts.contains(&"agents[1].id: duplicate id \"a\" (first at agents[0])".into()));
        assert!(texts.contains(&"tasks[0].location: not a finite number".into()));
        let pointers: Vec<String> = err.errors.iter().map(|e| e.path.pointer()).collect();
        assert!(pointers.contains(&"/tasks/0/location".to_string()));
    }

    #[test]
    fn geographic_coordinates_must_be_in_range() {
        let err = Problem::new(
            vec![agent("a", 200.0)],
            vec![
                task("t", 10.0),
                Task {
                    id: "u".into(),
                    location: [0.0, 95.0],
                },
            ],
            Distance::Geographic,
        )
        .unwrap_err();
        let pointers: Vec<String> = err.errors.iter().map(|e| e.path.pointer()).collect();
        assert_eq!(pointers, vec!["/agents/0/depot", "/tasks/1/location"]);
        assert!(err.errors[0].message.contains("longitude"));
        assert!(err.errors[1].message.contains("latitude"));
    }

    #[test]
    fn any_key_is_a_path_step_and_pointers_escape_it() {
        let unknown = String::from("a/b~c");
        let path = FieldPath::new().key("tasks").index(3).key(unknown);
        assert_eq!(path.pointer(), "/tasks/3/a~1b~0c");
        assert!(FieldPath::new().key("tasks").contains(&path));
        assert!(!path.contains(&FieldPath::new().key("tasks")));
        assert_eq!(FieldPath::new().pointer(), "");
    }

    #[test]
    fn integer_ids_are_remembered_per_node() {
        let mut p = Problem::new(
            vec![agent("7", 0.0)],
            vec![task("t", 1.0), task("2", 2.0)],
            Distance::Euclidean,
        )
        .unwrap();
        assert!(!p.id_is_integer(0));
        p.set_integer_ids([0, 2, 99]);
        assert_eq!(
            (0..4).map(|n| p.id_is_integer(n)).collect::<Vec<_>>(),
            [true, false, true, false]
        );
    }

    #[test]
    fn member_checks_need_no_distance() {
        let errors = Problem::check_members(&[agent("a", 0.0), agent("a", 1.0)], &[]);
        let pointers: Vec<String> = errors.iter().map(|e| e.path.pointer()).collect();
        assert_eq!(pointers, ["/tasks", "/agents/1/id"]);
    }

    #[test]
    fn a_warm_start_is_validated_like_any_route() {
        let p = Problem::new(
            vec![agent("a", 0.0), agent("b", 5.0)],
            vec![task("t", 1.0), task("u", 2.0)],
            Distance::Euclidean,
        )
        .unwrap();
        let warm = p.warm_started(vec![vec![1], vec![0]]).unwrap();
        assert!(warm.fleet().unwrap().is_plain());
        assert_eq!(warm.fleet().unwrap().warm_routes(), [vec![1], vec![0]]);
        let err = p.warm_started(vec![vec![1], vec![1]]).unwrap_err();
        assert_eq!(err.errors[0].path.pointer(), "/agents/1/route/0");
    }

    #[test]
    fn empty_lists_are_refused() {
        let err = Problem::new(vec![], vec![], Distance::Euclidean).unwrap_err();
        assert_eq!(err.errors.len(), 2);
        assert_eq!(err.errors[0].path.pointer(), "/agents");
    }
}
