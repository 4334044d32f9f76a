//! The JSON form of a problem, as `mtsp gen`, the benchmarks and the tests write it, and the
//! `Id` that agents and tasks are named by. Reading that form is `super::decode`'s job.

use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use mtsp_solver::{Distance, End, Place, Problem, UnassignedPolicy};

/// The name of an agent or a task, as the caller wrote it: text (`"uav-1"`) or an integer
/// (`7`, as VROOM users send). The solver compares ids as text, so `7` and `"7"` are the same
/// id (two elements so named collide); what is remembered is the form, so that each id is
/// echoed back exactly as it was given.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id {
    text: String,
    integer: bool,
}

impl Id {
    /// A text id.
    pub fn text(text: impl Into<String>) -> Id {
        Id {
            text: text.into(),
            integer: false,
        }
    }

    /// An integer id (any JSON integer that fits 64 bits, signed or not).
    pub fn integer(n: impl Into<i128>) -> Id {
        Id {
            text: n.into().to_string(),
            integer: true,
        }
    }

    /// The id as the solver knows it: its text, or an integer's decimal digits.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Returns true if the caller wrote this id as an integer.
    pub fn is_integer(&self) -> bool {
        self.integer
    }

    /// Agent `g`'s id in `problem`, in the form it was given.
    pub fn of_agent(problem: &Problem, g: usize) -> Id {
        Id {
            text: problem.agents()[g].id.clone(),
            integer: problem.id_is_integer(g),
        }
    }

    /// Task `i`'s id in `problem`, in the form it was given.
    pub fn of_task(problem: &Problem, i: usize) -> Id {
        Id {
            text: problem.tasks()[i].id.clone(),
            integer: problem.id_is_integer(problem.agents().len() + i),
        }
    }
}

impl fmt::Display for Id {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl PartialEq<str> for Id {
    fn eq(&self, other: &str) -> bool {
        self.text == other
    }
}

impl PartialEq<&str> for Id {
    fn eq(&self, other: &&str) -> bool {
        self.text == *other
    }
}

impl Serialize for Id {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.integer {
            // The text of an integer id is always an integer's digits; the fallbacks are for
            // form's sake.
            if let Ok(n) = self.text.parse::<i64>() {
                return s.serialize_i64(n);
            }
            if let Ok(n) = self.text.parse::<u64>() {
                return s.serialize_u64(n);
            }
        }
        s.serialize_str(&self.text)
    }
}

/// Reads an id back from a solution (clients and tests do): a string or an integer. A request's
/// ids are read by `super::decode`, which also names what is wrong.
impl<'de> Deserialize<'de> for Id {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Id, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Id;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an integer or a string")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Id, E> {
                Ok(Id::text(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Id, E> {
                Ok(Id::integer(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Id, E> {
                Ok(Id::integer(v))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ProblemDto {
    pub agents: Vec<AgentDto>,
    pub tasks: Vec<TaskDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub options: Option<OptionsDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<DistanceDto>,
}

/// An agent; every field after `depot` is a fleet field (optional; absent is today's agent).
#[derive(Clone, Debug, Default, Serialize)]
pub struct AgentDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<Id>,
    pub depot: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<[f64; 2]>,
    /// Matrix problems: the row of the start (rows after the tasks' are extra points).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_index: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<EndDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_index: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub service_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tasks: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_distance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_duration: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skills: Option<Vec<String>>,
    /// The agent's current plan, as task ids in visiting order: a solve starts from it, an
    /// evaluation measures it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route: Option<Vec<Id>>,
    /// The first `locked` tasks of `route` stay first, in that order, on this agent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub locked: Option<u64>,
    /// `false`: the agent takes no task (default true).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub available: Option<bool>,
}

/// Where a route ends: a point, or `"open"` (at its last task) or `"depot"` (the default).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum EndDto {
    Point([f64; 2]),
    Word(EndWord),
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndWord {
    Open,
    Depot,
}

/// A task; `service`, `skills`, `agents` and `agent` are fleet fields.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TaskDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<Id>,
    pub location: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub service: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skills: Option<Vec<String>>,
    /// The ids of the agents allowed to serve it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agents: Option<Vec<Id>>,
    /// Pinned: the id of the one agent that must serve it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agent: Option<Id>,
}

impl AgentDto {
    /// Returns true if any fleet field is given.
    pub fn has_fleet_fields(&self) -> bool {
        self.route.is_some() || self.locked.is_some() || self.describes_fleet()
    }

    /// Returns true if a fleet field other than `route` and `locked` (the agent's current
    /// plan) is given: one that says what the agent is or may do.
    pub fn describes_fleet(&self) -> bool {
        self.available.is_some()
            || self.start.is_some()
            || self.start_index.is_some()
            || self.end.is_some()
            || self.end_index.is_some()
            || self.speed.is_some()
            || self.service_factor.is_some()
            || self.max_tasks.is_some()
            || self.max_distance.is_some()
            || self.max_duration.is_some()
            || self.skills.is_some()
    }
}

impl TaskDto {
    /// Returns true if any fleet field is given.
    pub fn has_fleet_fields(&self) -> bool {
        self.service.is_some()
            || self.skills.is_some()
            || self.agents.is_some()
            || self.agent.is_some()
    }
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct OptionsDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<AlgorithmDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neighbors: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_limit_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_passes: Option<u64>,
    /// An iteration budget for the improvement phase (deterministic, unlike a time limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
    /// Fleet problems: whether a plan may leave tasks out (`"allow"`) or not (`"forbid"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unassigned: Option<UnassignedPolicyDto>,
    /// `solve` (the default) or `evaluate`: measure `agents[].route` as the whole plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<ModeDto>,
}

/// What a request asks for: a plan (`solve`), or the costs and violations of the plan its
/// `agents[].route` give (`evaluate`, which solves nothing).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ModeDto {
    #[default]
    Solve,
    Evaluate,
}

#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum UnassignedPolicyDto {
    Forbid,
    Allow,
}

impl From<UnassignedPolicyDto> for UnassignedPolicy {
    fn from(p: UnassignedPolicyDto) -> UnassignedPolicy {
        match p {
            UnassignedPolicyDto::Forbid => UnassignedPolicy::Forbid,
            UnassignedPolicyDto::Allow => UnassignedPolicy::Allow,
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AlgorithmDto {
    Paper,
    Fast,
}

#[derive(Clone, Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum DistanceDto {
    Euclidean,
    Geographic,
    Matrix {
        matrix: Vec<Vec<f64>>,
    },
    Obstacles {
        polygons: Vec<Vec<[f64; 2]>>,
        #[serde(skip_serializing_if = "Option::is_none")]
        resolution: Option<f64>,
    },
}

/// Where agent `g`'s route starts and ends, as points for drawing: its start (default the
/// depot) and its end (`None` when open). A matrix row stands for the point of the node it is
/// (a depot or task row), or for the depot when it is an extra row, which has no coordinates.
pub fn route_ends(problem: &Problem, g: usize) -> ([f64; 2], Option<[f64; 2]>) {
    let depot = problem.agents()[g].depot;
    let Some(spec) = problem.fleet().map(|f| &f.agents[g]) else {
        return (depot, Some(depot));
    };
    let k = problem.agents().len();
    let point = |p: Place| match p {
        Place::Point(q) => q,
        Place::Row(r) if r < k => problem.agents()[r].depot,
        Place::Row(r) if r < problem.nodes() => problem.tasks()[r - k].location,
        Place::Row(_) => depot,
    };
    let start = spec.start.map_or(depot, point);
    let end = match spec.end {
        End::Depot => Some(depot),
        End::Open => None,
        End::At(p) => Some(point(p)),
    };
    (start, end)
}

impl ProblemDto {
    /// The wire form of a problem, with every id spelled out in the form it was given.
    pub fn from_problem(problem: &Problem, options: Option<OptionsDto>) -> ProblemDto {
        let fleet = problem.fleet();
        ProblemDto {
            agents: (0..problem.agents().len())
                .map(|g| {
                    let mut a = AgentDto {
                        id: Some(Id::of_agent(problem, g)),
                        depot: problem.agents()[g].depot,
                        ..AgentDto::default()
                    };
                    if let Some(spec) = fleet.map(|f| &f.agents[g]) {
                        match spec.start {
                            Some(Place::Point(p)) => a.start = Some(p),
                            Some(Place::Row(r)) => a.start_index = Some(r as u64),
                            None => {}
                        }
                        match spec.end {
                            End::Depot => {}
                            End::Open => a.end = Some(EndDto::Word(EndWord::Open)),
                            End::At(Place::Point(p)) => a.end = Some(EndDto::Point(p)),
                            End::At(Place::Row(r)) => a.end_index = Some(r as u64),
                        }
                        a.speed = (spec.speed != 1.0).then_some(spec.speed);
                        a.service_factor =
                            (spec.service_factor != 1.0).then_some(spec.service_factor);
                        a.max_tasks = spec.max_tasks.map(|m| m as u64);
                        a.max_distance = spec.max_distance;
                        a.max_duration = spec.max_duration;
                        a.skills = (!spec.skills.is_empty()).then(|| spec.skills.clone());
                        a.route = spec
                            .route
                            .as_ref()
                            .map(|r| r.iter().map(|&t| Id::of_task(problem, t)).collect());
                        a.locked = (spec.locked > 0).then_some(spec.locked as u64);
                        a.available = (!spec.available).then_some(false);
                    }
                    a
                })
                .collect(),
            tasks: (0..problem.tasks().len())
                .map(|i| {
                    let mut t = TaskDto {
                        id: Some(Id::of_task(problem, i)),
                        location: problem.tasks()[i].location,
                        ..TaskDto::default()
                    };
                    if let Some(spec) = fleet.map(|f| &f.tasks[i]) {
                        t.service = (spec.service != 0.0).then_some(spec.service);
                        t.skills = (!spec.skills.is_empty()).then(|| spec.skills.clone());
                        t.agents = spec
                            .agents
                            .as_ref()
                            .map(|l| l.iter().map(|&g| Id::of_agent(problem, g)).collect());
                        t.agent = spec.agent.map(|g| Id::of_agent(problem, g));
                    }
                    t
                })
                .collect(),
            options,
            distance: match problem.distance() {
                Distance::Euclidean => None,
                Distance::Geographic => Some(DistanceDto::Geographic),
                Distance::Matrix(m) => Some(DistanceDto::Matrix {
                    matrix: (0..m.size())
                        .map(|a| (0..m.size()).map(|b| m.get(a, b)).collect())
                        .collect(),
                }),
                Distance::Obstacles(o) => Some(DistanceDto::Obstacles {
                    polygons: o.polygons().iter().map(|p| p.vertices.clone()).collect(),
                    resolution: o.resolution(),
                }),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_serialise_in_the_form_they_were_given() {
        let ids = vec![
            Id::integer(7),
            Id::text("7"),
            Id::integer(-3),
            Id::integer(u64::MAX),
        ];
        let json = serde_json::to_string(&ids).unwrap();
        assert_eq!(json, format!(r#"[7,"7",-3,{}]"#, u64::MAX));
        let back: Vec<Id> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ids);
        assert_eq!(Id::integer(7).as_str(), Id::text("7").as_str());
    }
}
