//! A solution as a GeoJSON FeatureCollection, for map tools: one LineString per route (depot,
//! tasks, depot, or the route's path around obstacles) and one Point per depot and task, with
//! ids and costs as properties.
//!
//! Geographic problems' `[longitude, latitude]` is GeoJSON's own order; planar problems are
//! written with their plane coordinates, which map tools draw as they are.

use std::collections::HashMap;

use serde_json::{json, Value};

use crate::wire::{Id, SolutionDto};
use mtsp_solver::Problem;

/// Renders `solution` (of `problem`) as a FeatureCollection.
pub fn feature_collection(problem: &Problem, solution: &SolutionDto) -> Value {
    let depots: HashMap<&str, [f64; 2]> = problem
        .agents()
        .iter()
        .map(|a| (a.id.as_str(), a.depot))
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
    for route in solution.routes.iter().filter(|r| !r.tasks.is_empty()) {
        let Some(&depot) = depots.get(route.agent.as_str()) else {
            continue;
        };
        // An obstacle route's path is the way it really goes; otherwise stop to stop.
        let line = match &route.path {
            Some(path) if !path.is_empty() => path.clone(),
            _ => {
                let mut line = vec![depot];
                line.extend(
                    route
                        .tasks
                        .iter()
                        .filter_map(|t| places.get(t.as_str()).copied()),
                );
                line.push(depot);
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
            },
        }));
    }
    for (g, a) in problem.agents().iter().enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": a.depot},
            "properties": {"kind": "depot", "agent": Id::of_agent(problem, g)},
        }));
    }
    for (i, t) in problem.tasks().iter().enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": t.location},
            "properties": {
                "kind": "task",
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
}
