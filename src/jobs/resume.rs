//! A run that starts from a former run's plan: a job claimed again after a crash or a shutdown
//! resumes from its checkpoint rather than from nothing.

use std::collections::HashMap;

use serde::Deserialize;

use crate::wire::Id;
use mtsp_solver::Problem;

/// What a stored plan or solution says about its routes (both have this shape).
#[derive(Deserialize)]
struct Stored {
    routes: Vec<StoredRoute>,
}

#[derive(Deserialize)]
struct StoredRoute {
    agent: Id,
    tasks: Vec<Id>,
}

/// The routes of a stored plan as task indices of `problem`, one list per agent (empty for an
/// agent the plan does not name). Errs on a plan that names an agent or a task the problem
/// does not have.
pub(crate) fn routes_of(problem: &Problem, plan_json: &str) -> Result<Vec<Vec<usize>>, String> {
    let stored: Stored = serde_json::from_str(plan_json)
        .map_err(|e| format!("the checkpoint is not a plan: {e}"))?;
    let agent_ix: HashMap<&str, usize> = problem
        .agents()
        .iter()
        .enumerate()
        .map(|(g, a)| (a.id.as_str(), g))
        .collect();
    let task_ix: HashMap<&str, usize> = problem
        .tasks()
        .iter()
        .enumerate()
        .map(|(i, t)| (t.id.as_str(), i))
        .collect();
    let mut routes = vec![Vec::new(); problem.agents().len()];
    for r in &stored.routes {
        let g = *agent_ix.get(r.agent.as_str()).ok_or_else(|| {
            format!(
                "the checkpoint names an unknown agent {:?}",
                r.agent.as_str()
            )
        })?;
        routes[g] =
            r.tasks
                .iter()
                .map(|t| {
                    task_ix.get(t.as_str()).copied().ok_or_else(|| {
                        format!("the checkpoint names an unknown task {:?}", t.as_str())
                    })
                })
                .collect::<Result<_, _>>()?;
    }
    Ok(routes)
}

/// `problem` warm-started from the checkpoint `plan_json`, or `problem` itself (with the
/// reason logged) when the checkpoint does not fit it: a cold run is slower, never wrong.
pub(crate) fn resumed(problem: Problem, plan_json: &str) -> Problem {
    let warm = routes_of(&problem, plan_json).and_then(|routes| {
        problem
            .warm_started(routes)
            .map_err(|e| format!("the checkpoint does not fit the problem: {e}"))
    });
    match warm {
        Ok(warm) => {
            tracing::info!("the run resumes from its checkpoint");
            warm
        }
        Err(why) => {
            tracing::warn!(reason = %why, "the run starts over: its checkpoint is unusable");
            problem
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mtsp_solver::{Agent, Distance, Task};

    fn problem() -> Problem {
        let agent = |id: &str, x: f64| Agent {
            id: id.into(),
            depot: [x, 0.0],
        };
        let agents = vec![agent("a", 0.0), agent("b", 10.0)];
        let tasks = (0..4)
            .map(|i| Task {
                id: format!("t{i}"),
                location: [i as f64 * 3.0, 1.0],
            })
            .collect();
        Problem::new(agents, tasks, Distance::Euclidean).unwrap()
    }

    #[test]
    fn a_checkpoint_becomes_the_warm_start_by_ids() {
        let plan = r#"{"max_cost": 9, "total_cost": 12, "routes": [
            {"agent": "b", "tasks": ["t3", "t2"], "cost": 5},
            {"agent": "a", "tasks": ["t0", "t1"], "cost": 7}]}"#;
        let warm = resumed(problem(), plan);
        let fleet = warm.fleet().expect("warm-started");
        assert!(fleet.is_plain());
        assert_eq!(fleet.warm_routes(), [vec![0, 1], vec![3, 2]]);
    }

    #[test]
    fn an_obsolete_checkpoint_falls_back_to_the_cold_problem() {
        for plan in [
            r#"{"routes": [{"agent": "z", "tasks": []}]}"#,
            r#"{"routes": [{"agent": "a", "tasks": ["t9"]}]}"#,
            r#"{"routes": [{"agent": "a", "tasks": ["t1"]}, {"agent": "b", "tasks": ["t1"]}]}"#,
            "not json",
        ] {
            assert!(resumed(problem(), plan).fleet().is_none(), "{plan}");
        }
    }
}
