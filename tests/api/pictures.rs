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
async fn the_convergence_draws_the_lower_bound_and_states_the_final_gap() {
    let app = spawn_app().await;
    let id = app.submit(&body(&problem(4, 150, 2), json!({}))).await;
    app.wait_final(&id).await;
    let solution = app.solution(&id).await;
    let lb = solution
        .lower_bound
        .expect("a Euclidean problem has a bound");
    let gap = solution.gap.expect("and a gap");
    assert!((gap - (solution.max_cost - lb) / lb).abs() < 1e-12);
    let text = svg(&app, &format!("/v1/jobs/{id}/convergence.svg")).await;
    let doc = roxmltree::Document::parse(&text).expect("the chart is XML");
    let panel = doc
        .descendants()
        .find(|n| has_class(n, "panel") && n.attribute("data-series") == Some("max_cost"))
        .expect("a max_cost panel");
    let bound = panel
        .descendants()
        .find(|n| has_class(n, "lower-bound"))
        .expect("the bound is drawn in the max_cost panel");
    let drawn: f64 = bound.attribute("data-value").unwrap().parse().unwrap();
    assert!((drawn - lb).abs() <= 1e-9 * lb, "{drawn} vs {lb}");
    let line = bound
        .descendants()
        .find(|n| n.has_tag_name("line"))
        .expect("a line");
    assert!(line.attribute("stroke-dasharray").is_some(), "dashed");
    assert_eq!(line.attribute("y1"), line.attribute("y2"), "level");
    assert_eq!(count(&doc, "lower-bound"), 1, "not in the total_cost panel");
    assert!(
        text.contains(&format!("gap {:.2}%", 100.0 * gap)),
        "the heading states the gap"
    );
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
    assert_eq!(app.delete(&format!("/v1/jobs/{id}")).await.status(), 204);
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
    for outside in ["<script src", "https://", "@import"] {
        assert!(!page.contains(outside), "{outside}");
    }
    // The one link is the icon, from this server.
    let links: Vec<&str> = page
        .match_indices("<link")
        .map(|(i, _)| &page[i..])
        .collect();
    assert_eq!(links.len(), 1);
    assert!(links[0].starts_with(r#"<link rel="icon" href="/favicon.svg""#));
    let res = app.get("/favicon.svg").await;
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "image/svg+xml");
    roxmltree::Document::parse(&res.text().await.unwrap()).expect("the icon is XML");
}

#[tokio::test]
async fn labels_stay_inside_the_canvas_at_every_edge() {
    let app = spawn_app().await;
    // Depots at the four extremes, with long ids, so that a label beside each would cross an
    // edge if nothing turned it inward.
    let body = json!({
        "agents": [
            {"id": "agent-at-the-far-right", "depot": [100, 50]},
            {"id": "agent-at-the-far-left", "depot": [0, 50]},
            {"id": "agent-at-the-top", "depot": [50, 100]},
            {"id": "agent-at-the-bottom", "depot": [50, 0]},
        ],
        "tasks": [
            {"id": "task-right-edge", "location": [100, 20]},
            {"id": "t-1", "location": [30, 30]},
            {"id": "t-2", "location": [70, 70]},
        ],
    });
    let id = app.submit(&body).await;
    app.wait_final(&id).await;
    let text = svg(&app, &format!("/v1/jobs/{id}/solution.svg")).await;
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    let number = |n: &roxmltree::Node, a: &str| -> f64 {
        n.attribute(a)
            .unwrap_or_else(|| panic!("{a} missing"))
            .parse()
            .unwrap()
    };
    let width = number(&root, "width");
    let labels = doc
        .descendants()
        .find(|n| has_class(n, "labels"))
        .expect("small plans are labelled");
    let font: f64 = number(&labels, "font-size");
    let mut seen = 0;
    for label in labels.descendants().filter(|n| n.has_tag_name("text")) {
        let name = label.text().unwrap();
        // A generous width for a sans-serif font: 0.6 em per character.
        let extent = 0.6 * font * name.chars().count() as f64;
        let x = number(&label, "x");
        let (from, to) = match label.attribute("text-anchor") {
            Some("end") => (x - extent, x),
            Some("middle") => (x - extent / 2.0, x + extent / 2.0),
            _ => (x, x + extent),
        };
        assert!(
            from >= 0.0 && to <= width,
            "{name} spans {from:.1}..{to:.1} of {width}"
        );
        let y = number(&label, "y");
        assert!(y - font >= 0.0, "{name} at y = {y}");
        seen += 1;
    }
    assert_eq!(seen, 7, "every depot and task is labelled");
}
