//! A solution as a GeoJSON FeatureCollection, for map tools: one LineString per route (start,
//! tasks, end, or the route's path around obstacles; an open route stops at its last task, an
//! idle agent whose start and end differ still flies between them) and one Point per depot,
//! separate start or end, and task (`kind: "unassigned"` for a task the plan leaves out), with
//! ids and costs as properties.
//!
//! Geographic problems' `[longitude, latitude]` is GeoJSON's own order; planar problems are
//! written with their plane coordinates, which map tools draw as they are.

use std::collections::HashMap;

use serde_json::{json, Value};

use crate::wire::{route_ends, Id, SolutionDto};
use mtsp_solver::Problem;

/// Renders `solution` (of `problem`) as a FeatureCollection.
pub fn feature_collection(problem: &Problem, solution: &SolutionDto) -> Value {
    let agents: HashMap<&str, usize> = problem
        .agents()
        .iter()
        .enumerate()
        .map(|(g, a)| (a.id.as_str(), g))
        .collect();
    let places: HashMap<&str, [f64; 2]> = problem
        .tasks()
        .iter()
        .map(|t| (t.id.as_str(), t.location))
        .collect();
    let longest = solution
        .routes
        .iter()
        .map(|r| r.cost)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut features = Vec::new();
    for route in &solution.routes {
        let Some(&g) = agents.get(route.agent.as_str()) else {
            continue;
        };
        let (start, end) = route_ends(problem, g);
        if route.tasks.is_empty() && end.is_none_or(|e| e == start) {
            continue;
        }
        // An obstacle route's path is the way it really goes; otherwise stop to stop.
        let line = match &route.path {
            Some(path) if !path.is_empty() => path.clone(),
            _ => {
                let mut line = vec![start];
                line.extend(
                    route
                        .tasks
                        .iter()
                        .filter_map(|t| places.get(t.as_str()).copied()),
                );
                line.extend(end);
                line
            }
        };
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": line},
            "properties": {
                "kind": "route",
                "agent": route.agent,
                "cost": route.cost,
                "tasks": route.tasks.len(),
                "longest": route.cost == longest,
                "open": end.is_none(),
            },
        }));
    }
    for (g, a) in problem.agents().iter().enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": a.depot},
            "properties": {"kind": "depot", "agent": Id::of_agent(problem, g)},
        }));
        let (start, end) = route_ends(problem, g);
        for (kind, at) in [("start", Some(start)), ("end", end)] {
            if let Some(at) = at.filter(|&p| p != a.depot) {
                features.push(json!({
                    "type": "Feature",
                    "geometry": {"type": "Point", "coordinates": at},
                    "properties": {"kind": kind, "agent": Id::of_agent(problem, g)},
                }));
            }
        }
    }
    let left_out: std::collections::HashSet<&str> = solution
        .unassigned
        .iter()
        .flatten()
        .map(|u| u.task.as_str())
        .collect();
    for (i, t) in problem.tasks().iter().enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": t.location},
            "properties": {
                "kind": if left_out.contains(t.id.as_str()) { "unassigned" } else { "task" },
                "task": Id::of_task(problem, i),
                "agent": solution.assignment.get(&t.id),
            },
        }));
    }
    json!({
        "type": "FeatureCollection",
        "features": features,
        "properties": {
            "max_cost": solution.max_cost,
            "total_cost": solution.total_cost,
            "stop_reason": solution.stop_reason,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instances::generate::{generate, Layout};
    use mtsp_solver::StopSignal;
    use mtsp_solver::{solve, Options, Silent};

    #[test]
    fn one_line_per_busy_route_and_one_point_per_depot_and_task() {
        let problem = generate(Layout::Uniform, 4, 30, 100.0, 1);
        let s = solve(
            &problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        );
        let dto = SolutionDto::new(&problem, &s);
        let fc = feature_collection(&problem, &dto);
        let features = fc["features"].as_array().unwrap();
        let kind = |k: &str| {
            features
                .iter()
                .filter(|f| f["properties"]["kind"] == k)
                .count()
        };
        let busy = s.routes.iter().filter(|r| !r.tasks.is_empty()).count();
        assert_eq!(kind("route"), busy);
        assert_eq!(kind("depot"), 4);
        assert_eq!(kind("task"), 30);
        for f in features
            .iter()
            .filter(|f| f["properties"]["kind"] == "route")
        {
            let line = f["geometry"]["coordinates"].as_array().unwrap();
            assert_eq!(line.first(), line.last(), "a route closes at its depot");
            assert_eq!(
                line.len(),
                f["properties"]["tasks"].as_u64().unwrap() as usize + 2
            );
        }
        assert!(features.iter().any(|f| f["properties"]["longest"] == true));
    }

    #[test]
    fn fleet_routes_run_from_start_to_end_open_ones_stop_and_left_out_tasks_show() {
        let body = br#"{"agents": [
            {"id": "a", "depot": [0, 0], "start": [0, 5], "end": [5, 0], "max_tasks": 1},
            {"id": "b", "depot": [10, 0], "end": "open", "max_tasks": 1}],
          "tasks": [{"id": "x", "location": [1, 1]}, {"id": "y", "location": [9, 1]}, {"id": "z", "location": [5, 5]}],
          "options": {"unassigned": "allow"}}"#;
        let d = crate::wire::decode(body, &Default::default()).unwrap();
        let s = solve(&d.problem, &d.options, &mut Silent, &StopSignal::new());
        let dto = SolutionDto::new(&d.problem, &s);
        let fc = feature_collection(&d.problem, &dto);
        let features = fc["features"].as_array().unwrap();
        let of = |k: &str| -> Vec<&Value> {
            features
                .iter()
                .filter(|f| f["properties"]["kind"] == k)
                .collect()
        };
        assert_eq!(of("unassigned").len(), 1);
        assert_eq!(of("task").len(), 2);
        assert_eq!(of("start").len(), 1);
        assert_eq!(of("end").len(), 1);
        for r in of("route") {
            let line = r["geometry"]["coordinates"].as_array().unwrap();
            let tasks = r["properties"]["tasks"].as_u64().unwrap() as usize;
            if r["properties"]["agent"] == "a" {
                assert_eq!(line.first().unwrap(), &json!([0.0, 5.0]));
                assert_eq!(line.last().unwrap(), &json!([5.0, 0.0]));
                assert_eq!(line.len(), tasks + 2);
            } else {
                assert_eq!(r["properties"]["open"], true);
                assert_eq!(line.len(), tasks + 1, "an open route ends at its last task");
            }
        }
    }
}
