//! The pictures and the page through the real server: SVG that parses, counts that match the
//! solution and the event stream, and the same 404/409 as `/solution`.

use serde_json::{json, Value};

use crate::helpers::*;

async fn svg(app: &TestApp, path: &str) -> String {
    let res = app.get(path).await;
    assert_eq!(res.status(), 200, "{path}");
    assert_eq!(res.headers()["content-type"], "image/svg+xml");
    res.text().await.unwrap()
}

fn has_class(n: &roxmltree::Node, class: &str) -> bool {
    n.attribute("class")
        .is_some_and(|c| c.split(' ').any(|c| c == class))
}

fn count(doc: &roxmltree::Document, class: &str) -> usize {
    doc.descendants().filter(|n| has_class(n, class)).count()
}

/// The points of each convergence panel, by series.
fn panel_points(doc: &roxmltree::Document) -> Vec<(String, usize)> {
    doc.descendants()
        .filter(|n| has_class(n, "panel"))
        .map(|p| {
            let n = p.descendants().filter(|n| has_class(n, "point")).count();
            (p.attribute("data-series").unwrap().to_string(), n)
        })
        .collect()
}

async fn assert_problem(app: &TestApp, path: &str, status: u16) {
    let res = app.get(path).await;
    assert_eq!(res.status(), status, "{path}");
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["status"], status);
}

#[tokio::test]
async fn a_finished_job_draws_one_route_per_busy_agent_and_every_depot_and_task() {
    let app = spawn_app().await;
    let p = problem(7, 120, 4);
    let id = app.submit(&body(&p, json!({}))).await;
    app.wait_final(&id).await;
    let solution = app.solution(&id).await;
    let text = svg(&app, &format!("/v1/jobs/{id}/solution.svg")).await;
    let doc = roxmltree::Document::parse(&text).expect("the plan is XML");
    let busy: Vec<&str> = solution
        .routes
        .iter()
        .filter(|r| !r.tasks.is_empty())
        .map(|r| r.agent.as_str())
        .collect();
    let drawn: Vec<&str> = doc
        .descendants()
        .filter(|n| has_class(n, "route"))
        .map(|n| n.attribute("data-agent").unwrap())
        .collect();
    assert_eq!(drawn.len(), busy.len());
    assert!(busy.iter().all(|a| drawn.contains(a)));
    assert_eq!(count(&doc, "longest"), 1);
    assert_eq!(count(&doc, "depot"), 7);
    let tasks = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .filter(|n| n.parent().is_some_and(|g| has_class(&g, "tasks")))
        .count();
    assert_eq!(tasks, 120);
    assert!(text.contains(&format!("stop_reason {}", solution.stop_reason)));
}

#[tokio::test]
async fn the_convergence_has_one_point_per_progress_event() {
    let app = spawn_app().await;
    let id = app
        .submit(&body(&problem(4, 150, 2), json!({"iterations": 2000})))
        .await;
    let events = app.events(&id, Some(0)).await;
    assert!(events.done.is_some());
    let reports = events.progress.len();
    assert!(reports > 1, "{reports}");
    let text = svg(&app, &format!("/v1/jobs/{id}/convergence.svg")).await;
    let doc = roxmltree::Document::parse(&text).expect("the chart is XML");
    assert_eq!(
        panel_points(&doc),
        [
            ("max_cost".to_string(), reports),
            ("total_cost".to_string(), reports)
        ]
    );
    let phases: Vec<&str> = doc
        .descendants()
        .filter(|n| has_class(n, "point"))
        .take(reports)
        .map(|n| n.attribute("data-phase").unwrap())
        .collect();
    let sent: Vec<&str> = events
        .progress
        .iter()
        .map(|(_, p)| p.phase.as_str())
        .collect();
    assert_eq!(phases, sent, "in the stream's order");
}

#[tokio::test]
async fn a_running_job_has_a_curve_so_far_but_no_plan_yet() {
    let app = spawn_app().await;
    let id = app.submit(&big_body(json!({"time_limit_s": 600}))).await;
    app.wait_running(&id).await;
    let text = svg(&app, &format!("/v1/jobs/{id}/convergence.svg")).await;
    let doc = roxmltree::Document::parse(&text).unwrap();
    let points = panel_points(&doc);
    assert!(points[0].1 >= 1, "{points:?}");
    assert!(text.contains("running"));
    assert_problem(&app, &format!("/v1/jobs/{id}/solution.svg"), 409).await;
    assert_eq!(app.delete(&format!("/v1/jobs/{id}")).await.status(), 200);
}

#[tokio::test]
async fn pictures_of_an_unknown_job_are_404_problem_json() {
    let app = spawn_app().await;
    for picture in ["solution.svg", "convergence.svg"] {
        let path = format!("/v1/jobs/0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e/{picture}");
        assert_problem(&app, &path, 404).await;
        assert_problem(&app, &format!("/v1/jobs/nope/{picture}"), 404).await;
    }
}

#[tokio::test]
async fn the_page_is_served_whole_and_fetches_nothing_from_elsewhere() {
    let app = spawn_app().await;
    let res = app.get("/").await;
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/html"));
    let page = res.text().await.unwrap();
    assert!(page.contains("<title>mtsp</title>"));
    for outside in ["<script src", "<link", "https://", "@import"] {
        assert!(!page.contains(outside), "{outside}");
    }
}
