//! The JSON forms of a solution and of the progress reports and plans a running job sends.
//!
//! Ids are echoed as the caller wrote them (see `Id`): an integer stays an integer.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::Id;
use mtsp_solver::Distance;
use mtsp_solver::Problem;
use mtsp_solver::{Progress, StopReason};
use mtsp_solver::{Route, Solution};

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
            phase: p.phase.as_str().to_string(),
            pass: p.pass,
            max_cost: p.max_cost,
            total_cost: p.total_cost,
            moves_accepted: p.moves_accepted,
            elapsed_ms: p.elapsed.as_millis() as u64,
            gap: p.gap,
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct RouteDto {
    pub agent: Id,
    pub tasks: Vec<Id>,
    pub cost: f64,
    /// Obstacle problems only: the walk's waypoints, depot to depot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 2]>>,
}

impl RouteDto {
    /// The route in the problem's ids; its waypoints only with `path` (obstacle solutions).
    fn new(problem: &Problem, r: &Route, path: bool) -> RouteDto {
        RouteDto {
            agent: Id::of_agent(problem, r.agent),
            tasks: r.tasks.iter().map(|&t| Id::of_task(problem, t)).collect(),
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
    /// Task id → agent id (a JSON object's keys are text, so an integer task id is a key
    /// spelled in digits; the agent id is echoed as given).
    pub assignment: BTreeMap<String, Id>,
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
        let tasks = problem.tasks();
        let obstacles = matches!(problem.distance(), Distance::Obstacles(_));
        let mut assignment = BTreeMap::new();
        for r in &s.routes {
            for &t in &r.tasks {
                assignment.insert(tasks[t].id.clone(), Id::of_agent(problem, r.agent));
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
