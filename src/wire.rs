//! The JSON forms of a problem and a solution, shared by the HTTP API and the CLI.
//!
//! These types mirror `openapi.yaml`. Decoding goes through `serde_path_to_error`, so a value of
//! the wrong type is reported at its path, and then through `Problem::new`, so every semantic
//! error names its element too.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use mtsp_solver::metric::obstacles::{table_bytes, Obstacles, DEFAULT_MAX_TABLE_BYTES};
use mtsp_solver::Distance;
use mtsp_solver::{Agent, Algorithm, Matrix, Options, Task};
use mtsp_solver::{FieldError, FieldPath, Problem, ProblemError};
use mtsp_solver::{Phase, Progress, StopReason};
use mtsp_solver::{Route, Solution};

/// The most candidate depots a task may have; more only slows the search.
pub const MAX_NEIGHBORS: usize = 1000;

/// The largest improvement budget in iterations: hours of work, far past any stall.
pub const MAX_ITERATIONS: u64 = 1_000_000_000;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemDto {
    pub agents: Vec<AgentDto>,
    pub tasks: Vec<TaskDto>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub options: Option<OptionsDto>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<DistanceDto>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AgentDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    pub depot: [f64; 2],
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    pub location: [f64; 2],
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OptionsDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<AlgorithmDto>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neighbors: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_limit_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_passes: Option<u32>,
    /// An iteration budget for the improvement phase (deterministic, unlike a time limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AlgorithmDto {
    Paper,
    Fast,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistanceDto {
    // Struct variants, so that `deny_unknown_fields` also holds for them.
    Euclidean {},
    Geographic {},
    Matrix {
        matrix: Vec<Vec<f64>>,
    },
    Obstacles {
        polygons: Vec<Vec<[f64; 2]>>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        resolution: Option<f64>,
    },
}

/// Why a body is not a problem: either it is not JSON at all, or it is JSON that does not
/// describe a valid problem (with every offending field named).
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("malformed JSON: {0}")]
    Syntax(String),
    #[error("{0}")]
    Invalid(ProblemError),
}

impl ProblemDto {
    /// Parses a problem body, naming the field at fault when a value has the wrong type.
    pub fn from_json(bytes: &[u8]) -> Result<ProblemDto, DecodeError> {
        let mut de = serde_json::Deserializer::from_slice(bytes);
        let parsed: Result<ProblemDto, _> = serde_path_to_error::deserialize(&mut de);
        match parsed {
            Ok(dto) => {
                de.end().map_err(|e| DecodeError::Syntax(e.to_string()))?;
                Ok(dto)
            }
            Err(e) => {
                let inner = e.inner();
                if inner.is_syntax() || inner.is_eof() || inner.is_io() {
                    return Err(DecodeError::Syntax(inner.to_string()));
                }
                let pointer = path_pointer(e.path());
                Err(DecodeError::Invalid(ProblemError {
                    errors: vec![FieldError::new(pointer, strip_position(&inner.to_string()))],
                }))
            }
        }
    }

    /// Validates the problem and its options together, reporting every error found, with the
    /// default cap on an obstacle problem's distance table.
    pub fn into_problem(self) -> Result<(Problem, Options), ProblemError> {
        self.into_problem_capped(DEFAULT_MAX_TABLE_BYTES)
    }

    /// As `into_problem`, refusing obstacle problems whose distance table would exceed
    /// `max_table_bytes` before any geometry is built.
    pub fn into_problem_capped(
        self,
        max_table_bytes: u64,
    ) -> Result<(Problem, Options), ProblemError> {
        let mut errors = Vec::new();
        let nodes = self.agents.len() + self.tasks.len();
        if matches!(self.distance, Some(DistanceDto::Obstacles { .. }))
            && table_bytes(nodes) > max_table_bytes
        {
            return Err(ProblemError {
                errors: vec![FieldError::new(
                    FieldPath::new().key("distance"),
                    format!(
                        "{nodes} nodes need a {} MiB distance table; at most {} MiB is allowed",
                        table_bytes(nodes) >> 20,
                        max_table_bytes >> 20
                    ),
                )],
            });
        }
        let options = match self.options.unwrap_or_default().into_options() {
            Ok(o) => o,
            Err(mut e) => {
                errors.append(&mut e);
                Options::default()
            }
        };
        let distance = match self.distance.unwrap_or(DistanceDto::Euclidean {}) {
            DistanceDto::Euclidean {} => Some(Distance::Euclidean),
            DistanceDto::Geographic {} => Some(Distance::Geographic),
            DistanceDto::Matrix { matrix } => match Matrix::from_rows(matrix) {
                Ok(m) => Some(Distance::Matrix(Arc::new(m))),
                Err(mut e) => {
                    errors.append(&mut e);
                    None
                }
            },
            DistanceDto::Obstacles {
                polygons,
                resolution,
            } => match Obstacles::new(polygons, resolution) {
                Ok(o) => Some(Distance::Obstacles(Arc::new(o))),
                Err(mut e) => {
                    errors.append(&mut e);
                    None
                }
            },
        };
        let agents = self
            .agents
            .into_iter()
            .enumerate()
            .map(|(i, a)| Agent {
                id: a.id.unwrap_or_else(|| i.to_string()),
                depot: a.depot,
            })
            .collect();
        let tasks = self
            .tasks
            .into_iter()
            .enumerate()
            .map(|(i, t)| Task {
                id: t.id.unwrap_or_else(|| i.to_string()),
                location: t.location,
            })
            .collect();
        match Problem::new(
            agents,
            tasks,
            distance.clone().unwrap_or(Distance::Euclidean),
        ) {
            Ok(p) if errors.is_empty() && distance.is_some() => Ok((p, options)),
            Ok(_) => Err(ProblemError { errors }),
            Err(mut e) => {
                if distance.is_none() {
                    e.errors
                        .retain(|f| !f.path.pointer().starts_with("/distance"));
                }
                errors.extend(e.errors);
                Err(ProblemError { errors })
            }
        }
    }

    /// The wire form of a problem, with every id spelled out.
    pub fn from_problem(problem: &Problem, options: Option<OptionsDto>) -> ProblemDto {
        ProblemDto {
            agents: problem
                .agents()
                .iter()
                .map(|a| AgentDto {
                    id: Some(a.id.clone()),
                    depot: a.depot,
                })
                .collect(),
            tasks: problem
                .tasks()
                .iter()
                .map(|t| TaskDto {
                    id: Some(t.id.clone()),
                    location: t.location,
                })
                .collect(),
            options,
            distance: match problem.distance() {
                Distance::Euclidean => None,
                Distance::Geographic => Some(DistanceDto::Geographic {}),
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

impl OptionsDto {
    pub fn into_options(self) -> Result<Options, Vec<FieldError>> {
        let mut o = Options::default();
        let mut errors = Vec::new();
        let at = |k| FieldPath::new().key("options").key(k);
        if let Some(a) = self.algorithm {
            o.algorithm = match a {
                AlgorithmDto::Paper => Algorithm::Paper,
                AlgorithmDto::Fast => Algorithm::Fast,
            };
        }
        if let Some(m) = self.neighbors {
            if m == 0 || m > MAX_NEIGHBORS as u64 {
                errors.push(FieldError::new(
                    at("neighbors"),
                    format!("must be between 1 and {MAX_NEIGHBORS}"),
                ));
            } else {
                o.neighbors = m as usize;
            }
        }
        if let Some(s) = self.seed {
            o.seed = s;
        }
        if let Some(t) = self.time_limit_s {
            if !(t.is_finite() && t > 0.0 && t <= 1e9) {
                errors.push(FieldError::new(
                    at("time_limit_s"),
                    "must be a positive number of seconds",
                ));
            } else {
                o.time_limit = Some(Duration::from_secs_f64(t));
            }
        }
        if let Some(p) = self.max_passes {
            o.max_passes = Some(p);
        }
        if let Some(i) = self.iterations {
            if i == 0 || i > MAX_ITERATIONS {
                errors.push(FieldError::new(
                    at("iterations"),
                    format!("must be between 1 and {MAX_ITERATIONS}"),
                ));
            } else {
                o.iterations = Some(i);
            }
        }
        if errors.is_empty() {
            Ok(o)
        } else {
            Err(errors)
        }
    }
}

fn path_pointer(path: &serde_path_to_error::Path) -> FieldPath {
    use serde_path_to_error::Segment as S;
    let mut out = FieldPath::new();
    for seg in path.iter() {
        out = match seg {
            S::Seq { index } => out.index(*index),
            S::Map { key } => out.key(intern(key)),
            S::Enum { variant } => out.key(intern(variant)),
            S::Unknown => out,
        };
    }
    out
}

/// Field names for paths come from our own schema, so the set is small; unknown names (from
/// `deny_unknown_fields`) are reported by the error message, not the path.
fn intern(key: &str) -> &'static str {
    const KNOWN: &[&str] = &[
        "agents",
        "tasks",
        "options",
        "distance",
        "id",
        "depot",
        "location",
        "algorithm",
        "neighbors",
        "seed",
        "time_limit_s",
        "max_passes",
        "type",
        "matrix",
        "polygons",
        "resolution",
    ];
    KNOWN.iter().find(|k| **k == key).copied().unwrap_or("?")
}

/// serde_json appends " at line L column C"; the pointer already says where.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ProgressDto {
    pub phase: String,
    pub pass: u32,
    pub max_cost: f64,
    pub total_cost: f64,
    pub moves_accepted: u64,
    pub elapsed_ms: u64,
    /// (max_cost − lower_bound) / lower_bound; absent while there are no costs yet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
}

impl From<&Progress> for ProgressDto {
    fn from(p: &Progress) -> ProgressDto {
        ProgressDto {
            phase: phase_name(p.phase).to_string(),
            pass: p.pass,
            max_cost: p.max_cost,
            total_cost: p.total_cost,
            moves_accepted: p.moves_accepted,
            elapsed_ms: p.elapsed.as_millis() as u64,
            gap: p.gap,
        }
    }
}

fn phase_name(p: Phase) -> &'static str {
    p.as_str()
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct RouteDto {
    pub agent: String,
    pub tasks: Vec<String>,
    pub cost: f64,
    /// Obstacle problems only: the walk's waypoints, depot to depot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 2]>>,
}

impl RouteDto {
    /// The route in the problem's ids; its waypoints only with `path` (obstacle solutions).
    fn new(problem: &Problem, r: &Route, path: bool) -> RouteDto {
        let tasks = problem.tasks();
        RouteDto {
            agent: problem.agents()[r.agent].id.clone(),
            tasks: r.tasks.iter().map(|&t| tasks[t].id.clone()).collect(),
            cost: r.cost,
            path: path.then(|| r.path.clone()),
        }
    }
}

/// A running job's latest plan, as its `plan` events carry it: the solution's routes and costs
/// in the same form, so a client draws it the way it draws the solution.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct PlanDto {
    pub max_cost: f64,
    pub total_cost: f64,
    pub routes: Vec<RouteDto>,
}

impl PlanDto {
    pub fn new(problem: &Problem, routes: &[Route]) -> PlanDto {
        PlanDto {
            max_cost: routes.iter().map(|r| r.cost).fold(0.0, f64::max),
            total_cost: routes.iter().map(|r| r.cost).sum(),
            routes: routes
                .iter()
                .map(|r| RouteDto::new(problem, r, false))
                .collect(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct SolutionDto {
    pub max_cost: f64,
    pub total_cost: f64,
    pub routes: Vec<RouteDto>,
    /// Task id → agent id.
    pub assignment: BTreeMap<String, String>,
    pub passes: u32,
    pub moves_accepted: u64,
    pub elapsed_ms: u64,
    pub stop_reason: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<f64>,
    /// (max_cost − lower_bound) / lower_bound; absent without a positive bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    pub convergence: Vec<ProgressDto>,
}

impl SolutionDto {
    pub fn new(problem: &Problem, s: &Solution) -> SolutionDto {
        let agents = problem.agents();
        let tasks = problem.tasks();
        let obstacles = matches!(problem.distance(), Distance::Obstacles(_));
        let mut assignment = BTreeMap::new();
        for r in &s.routes {
            for &t in &r.tasks {
                assignment.insert(tasks[t].id.clone(), agents[r.agent].id.clone());
            }
        }
        SolutionDto {
            max_cost: s.max_cost,
            total_cost: s.total_cost,
            routes: s
                .routes
                .iter()
                .map(|r| RouteDto::new(problem, r, obstacles))
                .collect(),
            assignment,
            passes: s.passes,
            moves_accepted: s.moves_accepted,
            elapsed_ms: s.elapsed.as_millis() as u64,
            stop_reason: s.stop_reason.as_str().to_string(),
            lower_bound: s.lower_bound,
            gap: s.gap(),
            convergence: s.convergence.iter().map(ProgressDto::from).collect(),
        }
    }

    /// Maps the ids back to indices, so the checker can verify a solution read from JSON.
    pub fn to_solution(&self, problem: &Problem) -> Result<Solution, String> {
        let agent_ix: std::collections::HashMap<&str, usize> = problem
            .agents()
            .iter()
            .enumerate()
            .map(|(i, a)| (a.id.as_str(), i))
            .collect();
        let task_ix: std::collections::HashMap<&str, usize> = problem
            .tasks()
            .iter()
            .enumerate()
            .map(|(i, t)| (t.id.as_str(), i))
            .collect();
        let mut routes = Vec::new();
        for r in &self.routes {
            let agent = *agent_ix
                .get(r.agent.as_str())
                .ok_or_else(|| format!("unknown agent {:?}", r.agent))?;
            let tasks = r
                .tasks
                .iter()
                .map(|t| {
                    task_ix
                        .get(t.as_str())
                        .copied()
                        .ok_or_else(|| format!("unknown task {t:?}"))
                })
                .collect::<Result<Vec<_>, _>>()?;
            routes.push(Route {
                agent,
                tasks,
                cost: r.cost,
                path: r.path.clone().unwrap_or_default(),
            });
        }
        Ok(Solution {
            routes,
            max_cost: self.max_cost,
            total_cost: self.total_cost,
            passes: self.passes,
            moves_accepted: self.moves_accepted,
            elapsed: Duration::from_millis(self.elapsed_ms),
            stop_reason: StopReason::Converged,
            convergence: Vec::new(),
            lower_bound: self.lower_bound,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(s: &str) -> Result<(Problem, Options), DecodeError> {
        ProblemDto::from_json(s.as_bytes())?
            .into_problem()
            .map_err(DecodeError::Invalid)
    }

    fn pointers(e: DecodeError) -> Vec<String> {
        match e {
            DecodeError::Invalid(p) => p.errors.iter().map(|f| f.path.pointer()).collect(),
            DecodeError::Syntax(s) => panic!("syntax error {s}"),
        }
    }

    #[test]
    fn the_documented_example_decodes() {
        let (p, o) = decode(
            r#"{"agents": [{"id": "uav-1", "depot": [0.1, 0.2]}], "tasks": [{"id": "t-1", "location": [0.5, 0.5]}],
               "options": {"algorithm": "fast", "neighbors": 5, "seed": 1, "time_limit_s": 30}}"#,
        )
        .unwrap();
        assert_eq!(p.agents()[0].id, "uav-1");
        assert_eq!(o.time_limit, Some(Duration::from_secs(30)));
    }

    #[test]
    fn ids_default_to_the_index() {
        let (p, _) = decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"location": [2, 2]}]}"#).unwrap();
        assert_eq!(p.tasks()[1].id, "1");
    }

    #[test]
    fn type_errors_carry_their_pointer() {
        let e = decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"location": [2]}]}"#).unwrap_err();
        assert_eq!(pointers(e), vec!["/tasks/1/location"]);
        let e = decode(r#"{"agents": [{"depot": "x"}], "tasks": []}"#).unwrap_err();
        assert_eq!(pointers(e), vec!["/agents/0/depot"]);
    }

    #[test]
    fn semantic_errors_are_all_reported() {
        let e = decode(r#"{"agents": [{"id": "a", "depot": [0, 0]}, {"id": "a", "depot": [0, 0]}], "tasks": [{"location": [1, 1]}],
                          "options": {"neighbors": 0, "time_limit_s": -1}}"#).unwrap_err();
        let p = pointers(e);
        assert!(p.contains(&"/agents/1/id".to_string()), "{p:?}");
        assert!(p.contains(&"/options/neighbors".to_string()), "{p:?}");
        assert!(p.contains(&"/options/time_limit_s".to_string()), "{p:?}");
    }

    #[test]
    fn matrix_size_is_checked_against_the_nodes() {
        let e = decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "matrix", "matrix": [[0]]}}"#).unwrap_err();
        assert_eq!(pointers(e), vec!["/distance/matrix"]);
    }

    #[test]
    fn unknown_fields_are_refused_everywhere() {
        let e = decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "euclidean", "x": 1}}"#).unwrap_err();
        assert!(matches!(e, DecodeError::Invalid(_)));
        let e = decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"iterations": 0}}"#).unwrap_err();
        assert_eq!(pointers(e), vec!["/options/iterations"]);
        decode(r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "euclidean"}}"#).unwrap();
    }

    #[test]
    fn geographic_problems_decode_and_out_of_range_points_are_named() {
        let (p, _) = decode(r#"{"agents": [{"depot": [2.35, 48.85]}], "tasks": [{"location": [-0.12, 51.5]}], "distance": {"type": "geographic"}}"#).unwrap();
        assert_eq!(*p.distance(), Distance::Geographic);
        let e = decode(r#"{"agents": [{"depot": [2.35, 48.85]}], "tasks": [{"location": [1, 1]}, {"location": [181, 0]}], "distance": {"type": "geographic"}}"#).unwrap_err();
        assert_eq!(pointers(e), vec!["/tasks/1/location"]);
    }

    #[test]
    fn malformed_json_is_a_syntax_error() {
        assert!(matches!(
            decode("{\"agents\": ["),
            Err(DecodeError::Syntax(_))
        ));
        assert!(matches!(
            decode(r#"{"agents": [], "tasks": []} x"#),
            Err(DecodeError::Syntax(_))
        ));
    }
}
