//! Obstacle problems through the real server: their 422s, and a job whose routes carry paths.

use serde_json::{json, Value};

use crate::helpers::*;

/// A wall between the depots, a shed, and a ring of four overlapping bars around (25, 25).
fn yard(tasks: Value, resolution: Option<f64>) -> Value {
    let mut distance = json!({
        "type": "obstacles",
        "polygons": [
            [[4, -2], [6, -2], [6, 6], [4, 6]],
            [[1, 3], [3, 3], [2, 5]],
            [[20, 20], [30, 20], [30, 22], [20, 22]],
            [[28, 20], [30, 20], [30, 30], [28, 30]],
            [[20, 28], [30, 28], [30, 30], [20, 30]],
            [[20, 20], [22, 20], [22, 30], [20, 30]]
        ]
    });
    if let Some(r) = resolution {
        distance["resolution"] = json!(r);
    }
    json!({
        "agents": [{"id": "r1", "depot": [0, 0]}, {"id": "r2", "depot": [10, 0]}],
        "tasks": tasks,
        "options": {"iterations": 200, "seed": 3},
        "distance": distance,
    })
}

fn places(points: &[[f64; 2]]) -> Value {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| json!({"id": format!("t{i}"), "location": p}))
        .collect()
}

async fn pointers(app: &TestApp, body: &Value) -> Vec<String> {
    let res = app.post_json("/v1/jobs", body).await;
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap().to_string())
        .collect()
}

#[tokio::test]
async fn enclosed_and_buried_tasks_are_422s_naming_them() {
    let app = spawn_app().await;
    let enclosed = yard(places(&[[0.0, 8.0], [25.0, 25.0]]), None);
    assert_eq!(pointers(&app, &enclosed).await, ["/tasks/1/location"]);
    let buried = yard(places(&[[5.0, 0.0], [0.0, 8.0]]), Some(0.5));
    assert_eq!(pointers(&app, &buried).await, ["/tasks/0/location"]);
    let mut flat = yard(places(&[[0.0, 8.0]]), Some(-1.0));
    flat["distance"]["polygons"][1] = json!([[1, 3], [3, 3]]);
    assert_eq!(
        pointers(&app, &flat).await,
        ["/distance/polygons/1", "/distance/resolution"]
    );
    assert!(app.job_count().await == 0);
}

#[tokio::test]
async fn the_table_cap_is_a_422_naming_the_distance() {
    let app = spawn_with(|c| c.max_table_bytes = 8 * 4 * 4).await;
    let body = yard(places(&[[0.0, 8.0], [10.0, 8.0], [5.0, 9.0]]), None);
    assert_eq!(pointers(&app, &body).await, ["/distance"]);
    let res = app
        .post_json("/v1/jobs", &yard(places(&[[0.0, 8.0], [10.0, 8.0]]), None))
        .await;
    assert_eq!(res.status(), 202, "4 nodes fit in 128 bytes");
    // A separate start is a node of the table too.
    let mut started = yard(places(&[[0.0, 8.0], [10.0, 8.0]]), None);
    started["agents"][0]["start"] = json!([0.0, 9.0]);
    assert_eq!(pointers(&app, &started).await, ["/distance"]);
}

#[tokio::test]
async fn an_obstacle_job_returns_routes_with_paths_that_geojson_follows() {
    let app = spawn_app().await;
    let tasks: Vec<[f64; 2]> = vec![
        [0.0, 8.0],
        [10.0, 8.0],
        [5.0, 9.0],
        [2.0, 2.0],
        [8.0, 3.0],
        [12.0, 5.0],
        [3.0, 7.0],
        [4.0, 3.0],
    ];
    for resolution in [None, Some(0.5)] {
        let body = yard(places(&tasks), resolution);
        let id = app.submit(&body).await;
        let view = app.wait_final(&id).await;
        assert_eq!(view.status.as_str(), "succeeded");
        let events = app.events(&id, Some(0)).await;
        assert_eq!(events.progress[0].1.phase, "distances");
        let solution = app.solution(&id).await;
        let problem = mtsp::wire::decode(&serde_json::to_vec(&body).unwrap(), &Default::default())
            .unwrap()
            .problem;
        assert_valid(&problem, &solution);
        for r in &solution.routes {
            let path = r.path.as_ref().expect("obstacle routes carry a path");
            assert_eq!(path.is_empty(), r.tasks.is_empty());
        }
        let wall_task = solution
            .routes
            .iter()
            .find(|r| r.tasks.len() > 1)
            .expect("a busy route");
        assert!(wall_task.path.as_ref().unwrap().len() >= wall_task.tasks.len() + 2);

        // The picture shows the obstacles, and each route along its path, not straight legs.
        let res = app.get(&format!("/v1/jobs/{id}/solution.svg")).await;
        assert_eq!(res.status(), 200);
        let text = res.text().await.unwrap();
        let doc = roxmltree::Document::parse(&text).expect("the plan is XML");
        let obstacles = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("polygons"))
            .flat_map(|g| g.children().filter(|c| c.has_tag_name("path")))
            .count();
        assert_eq!(obstacles, 6);
        for node in doc.descendants().filter(|n| {
            n.attribute("class")
                .is_some_and(|c| c.split(' ').any(|c| c == "route"))
        }) {
            let agent = node.attribute("data-agent").unwrap();
            let route = solution.routes.iter().find(|r| r.agent == agent).unwrap();
            // "M x,y L x,y x,y … z": one point per waypoint, the closing depot left to "z".
            let d = node.attribute("d").unwrap();
            let numbers = d
                .split(|c: char| c == ' ' || c == ',' || c.is_ascii_alphabetic())
                .filter(|t| !t.is_empty())
                .count();
            assert_eq!(numbers, 2 * (route.path.as_ref().unwrap().len() - 1), "{d}");
        }

        let fc: Value = app
            .get(&format!("/v1/jobs/{id}/solution?format=geojson"))
            .await
            .json()
            .await
            .unwrap();
        let lines: Vec<&Value> = fc["features"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["properties"]["kind"] == "route")
            .collect();
        for line in lines {
            let agent = line["properties"]["agent"].as_str().unwrap();
            let route = solution.routes.iter().find(|r| r.agent == agent).unwrap();
            assert_eq!(
                line["geometry"]["coordinates"],
                json!(route.path.as_ref().unwrap())
            );
        }
    }
}

#[tokio::test]
async fn euclidean_solutions_have_no_path_field() {
    let app = spawn_app().await;
    let res = app
        .post_json("/v1/solve", &body(&problem(2, 10, 1), json!({})))
        .await;
    assert_eq!(res.status(), 200);
    let s: Value = res.json().await.unwrap();
    assert!(s["routes"][0].get("path").is_none());
}

#[tokio::test]
async fn fleet_fields_on_an_obstacle_job_start_and_end_where_they_say() {
    let app = spawn_app().await;
    let mut buried = yard(places(&[[0.0, 8.0], [10.0, 8.0]]), None);
    buried["agents"][0]["start"] = json!([5, 0]);
    buried["agents"][1]["end"] = json!([25, 25]);
    assert_eq!(
        pointers(&app, &buried).await,
        ["/agents/0/start", "/agents/1/end"]
    );
    let mut body = yard(
        places(&[[0.0, 8.0], [10.0, 8.0], [5.0, 9.0], [8.0, 3.0]]),
        None,
    );
    body["agents"][0]["start"] = json!([2, -3]);
    body["agents"][0]["end"] = json!("open");
    body["agents"][1]["end"] = json!([12, 9]);
    body["agents"][1]["speed"] = json!(2);
    body["tasks"][2]["service"] = json!(1.5);
    let id = app.submit(&body).await;
    let view = app.wait_final(&id).await;
    assert_eq!(view.status.as_str(), "succeeded");
    let solution = app.solution(&id).await;
    let problem = mtsp::wire::decode(&serde_json::to_vec(&body).unwrap(), &Default::default())
        .unwrap()
        .problem;
    assert_valid(&problem, &solution);
    let path = |g: usize| {
        solution.routes[g]
            .path
            .clone()
            .expect("obstacle routes carry a path")
    };
    assert_eq!(path(0).first(), Some(&[2.0, -3.0]));
    assert_eq!(path(1).last(), Some(&[12.0, 9.0]));
}
