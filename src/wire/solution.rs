//! The JSON forms of a solution and of the progress reports and plans a running job sends.
//!
//! Ids are echoed as the caller wrote them (see `Id`): an integer stays an integer.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::Id;
use mtsp_solver::Distance;
use mtsp_solver::Problem;
use mtsp_solver::{Changes, Costs, Reassigned, Violation};
use mtsp_solver::{Progress, StopReason};
use mtsp_solver::{Reason, ReasonCode, Route, RouteDetail, Solution, Stop, Unassigned};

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
    /// Fleet problems only: start → tasks → end (nothing after the last task when open).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
    /// Fleet problems only: `distance / speed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_time: Option<f64>,
    /// Fleet problems only: Σ service × service_factor; `cost = travel_time + service_time`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub service_time: Option<f64>,
    /// Fleet problems only: per stop, when the agent arrives and leaves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Vec<StopDto>>,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct StopDto {
    pub task: Id,
    pub arrival: f64,
    pub departure: f64,
}

/// A task the plan leaves out, and why (fleet problems).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct UnassignedDto {
    pub task: Id,
    pub reasons: Vec<ReasonDto>,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ReasonDto {
    /// `max_distance`, `max_duration`, `max_tasks`, `skills`, `not_allowed`, `pinned`,
    /// `unavailable` or `no_room`.
    pub code: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<Id>,
    pub detail: String,
}

const CODES: [ReasonCode; 8] = [
    ReasonCode::Pinned,
    ReasonCode::Unavailable,
    ReasonCode::MaxDistance,
    ReasonCode::MaxDuration,
    ReasonCode::MaxTasks,
    ReasonCode::Skills,
    ReasonCode::NotAllowed,
    ReasonCode::NoRoom,
];

impl RouteDto {
    /// The route in the problem's ids; its waypoints only with `path` (obstacle solutions).
    fn new(problem: &Problem, r: &Route, path: bool) -> RouteDto {
        RouteDto {
            agent: Id::of_agent(problem, r.agent),
            tasks: r.tasks.iter().map(|&t| Id::of_task(problem, t)).collect(),
            cost: r.cost,
            path: path.then(|| r.path.clone()),
            distance: r.detail.as_ref().map(|d| d.distance),
            travel_time: r.detail.as_ref().map(|d| d.travel_time),
            service_time: r.detail.as_ref().map(|d| d.service_time),
            schedule: r.detail.as_ref().map(|d| {
                d.schedule
                    .iter()
                    .map(|s| StopDto {
                        task: Id::of_task(problem, s.task),
                        arrival: s.arrival,
                        departure: s.departure,
                    })
                    .collect()
            }),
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
    /// Fleet problems only: the tasks no route serves, with reasons (empty when all are).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unassigned: Option<Vec<UnassignedDto>>,
    /// Warm starts only (some agent has a `route`): the starting plan's costs, as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<CostsDto>,
    /// Warm starts only: how this plan differs from the starting one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub changes: Option<ChangesDto>,
    /// Evaluate mode only: every rule the given plan breaks (empty when it breaks none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub violations: Option<Vec<ViolationDto>>,
}

/// A starting plan's costs, beside the solution's own.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
pub struct CostsDto {
    pub max_cost: f64,
    pub total_cost: f64,
    /// Tasks in no starting route.
    pub unrouted: usize,
}

/// The churn the plan asks of a running operation, in the problem's ids.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ChangesDto {
    pub reassigned: Vec<ReassignedDto>,
    /// Tasks in no starting route that this plan serves.
    pub inserted: Vec<Id>,
    /// Agents that keep at least two of their tasks but visit them in another order.
    pub reordered: Vec<Id>,
}

/// A task that moved from one agent's route to another's.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ReassignedDto {
    pub task: Id,
    pub from: Id,
    pub to: Id,
}

/// One rule an evaluated plan breaks.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ViolationDto {
    /// `missing`, `repeated`, `max_tasks`, `max_distance`, `max_duration`, `skills`,
    /// `not_allowed`, `pinned` or `unavailable`.
    pub code: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<Id>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<Id>,
    pub detail: String,
}

impl From<Costs> for CostsDto {
    fn from(c: Costs) -> CostsDto {
        CostsDto {
            max_cost: c.max_cost,
            total_cost: c.total_cost,
            unrouted: c.unrouted,
        }
    }
}

impl ChangesDto {
    fn new(problem: &Problem, c: &Changes) -> ChangesDto {
        let agent = |g: usize| Id::of_agent(problem, g);
        ChangesDto {
            reassigned: c
                .reassigned
                .iter()
                .map(|r| ReassignedDto {
                    task: Id::of_task(problem, r.task),
                    from: agent(r.from),
                    to: agent(r.to),
                })
                .collect(),
            inserted: c
                .inserted
                .iter()
                .map(|&t| Id::of_task(problem, t))
                .collect(),
            reordered: c.reordered.iter().map(|&g| agent(g)).collect(),
        }
    }
}

impl ViolationDto {
    fn new(problem: &Problem, v: &Violation) -> ViolationDto {
        ViolationDto {
            code: v.code.as_str().to_string(),
            task: v.task.map(|t| Id::of_task(problem, t)),
            agent: v.agent.map(|g| Id::of_agent(problem, g)),
            detail: v.detail.clone(),
        }
    }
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
            // A warm start alone is solved by the main pipeline, which leaves no task out.
            unassigned: problem.fleet().filter(|f| f.needs_search()).map(|_| {
                s.unassigned
                    .iter()
                    .map(|u| UnassignedDto {
                        task: Id::of_task(problem, u.task),
                        reasons: u
                            .reasons
                            .iter()
                            .map(|r| ReasonDto {
                                code: r.code.as_str().to_string(),
                                agent: r.agent.map(|g| Id::of_agent(problem, g)),
                                detail: r.detail.clone(),
                            })
                            .collect(),
                    })
                    .collect()
            }),
            warm_start: s.warm_start.map(CostsDto::from),
            changes: s.changes.as_ref().map(|c| ChangesDto::new(problem, c)),
            violations: None,
        }
    }

    /// Evaluate mode's answer: `plan` (per agent, task indices) measured on `problem`, in the
    /// solution's form, with every rule it breaks under `violations` (a task in no route is a
    /// `missing` violation there, so `unassigned` is left out).
    pub fn evaluated(problem: &Problem, plan: &[Vec<usize>]) -> SolutionDto {
        let e = mtsp_solver::evaluate(problem, plan);
        SolutionDto {
            unassigned: None,
            violations: Some(
                e.violations
                    .iter()
                    .map(|v| ViolationDto::new(problem, v))
                    .collect(),
            ),
            ..SolutionDto::new(problem, &e.solution)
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
        let agent_of = |a: &Id| {
            agent_ix
                .get(a.as_str())
                .copied()
                .ok_or_else(|| format!("unknown agent {a:?}"))
        };
        let task_of = |t: &Id| {
            task_ix
                .get(t.as_str())
                .copied()
                .ok_or_else(|| format!("unknown task {t:?}"))
        };
        let mut routes = Vec::new();
        for r in &self.routes {
            let agent = agent_of(&r.agent)?;
            let tasks = r.tasks.iter().map(task_of).collect::<Result<Vec<_>, _>>()?;
            let detail = match (r.distance, r.travel_time, r.service_time, &r.schedule) {
                (Some(distance), Some(travel_time), Some(service_time), Some(schedule)) => {
                    Some(RouteDetail {
                        distance,
                        travel_time,
                        service_time,
                        schedule: schedule
                            .iter()
                            .map(|s| {
                                Ok(Stop {
                                    task: task_of(&s.task)?,
                                    arrival: s.arrival,
                                    departure: s.departure,
                                })
                            })
                            .collect::<Result<Vec<_>, String>>()?,
                    })
                }
                _ => None,
            };
            routes.push(Route {
                agent,
                tasks,
                cost: r.cost,
                path: r.path.clone().unwrap_or_default(),
                detail,
            });
        }
        let mut unassigned = Vec::new();
        for u in self.unassigned.iter().flatten() {
            let task = task_of(&u.task)?;
            let mut reasons = Vec::new();
            for r in &u.reasons {
                let code = CODES
                    .into_iter()
                    .find(|c| c.as_str() == r.code)
                    .ok_or_else(|| format!("unknown reason code {:?}", r.code))?;
                let agent = r.agent.as_ref().map(agent_of).transpose()?;
                reasons.push(Reason {
                    code,
                    agent,
                    detail: r.detail.clone(),
                });
            }
            unassigned.push(Unassigned { task, reasons });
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
            unassigned,
            warm_start: self.warm_start.map(|c| Costs {
                max_cost: c.max_cost,
                total_cost: c.total_cost,
                unrouted: c.unrouted,
            }),
            changes: match &self.changes {
                None => None,
                Some(c) => Some(Changes {
                    reassigned: c
                        .reassigned
                        .iter()
                        .map(|r| {
                            Ok(Reassigned {
                                task: task_of(&r.task)?,
                                from: agent_of(&r.from)?,
                                to: agent_of(&r.to)?,
                            })
                        })
                        .collect::<Result<_, String>>()?,
                    inserted: c.inserted.iter().map(task_of).collect::<Result<_, _>>()?,
                    reordered: c.reordered.iter().map(agent_of).collect::<Result<_, _>>()?,
                }),
            },
        })
    }
}
