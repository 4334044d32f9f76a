//! `POST /v1/jobs/{id}/replan` against the real server: the new job, its parent, the patched
//! problem it stores and solves; 404, 409, and each 422 at the patch's pointer.

use std::collections::HashSet;

use mtsp::jobs::{JobId, JobStatus, JobView};
use mtsp::wire::SolutionDto;
use serde_json::{json, Value};

use crate::helpers::*;

/// A finished parent: 3 agents (`uav-0`…), 20 tasks (`site-0`…), and its solution.
async fn finished_parent(app: &TestApp) -> (String, SolutionDto) {
    let id = app
        .submit(&body(
            &problem(3, 20, 5),
            json!({"seed": 1, "iterations": 100}),
        ))
        .await;
    assert_eq!(app.wait_final(&id).await.status, JobStatus::Succeeded);
    let res = app.get(&format!("/v1/jobs/{id}/solution")).await;
    assert_eq!(res.status(), 200);
    (id, res.json().await.unwrap())
}

async fn replan(app: &TestApp, id: &str, patch: &Value) -> reqwest::Response {
    app.post_json(&format!("/v1/jobs/{id}/replan"), patch).await
}

/// The 422's pointers, in order.
async fn pointers(res: reqwest::Response) -> Vec<String> {
    assert_eq!(res.status(), 422);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let p: Value = res.json().await.unwrap();
    p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap().to_string())
        .collect()
}

fn route_of<'a>(s: &'a SolutionDto, agent: &str) -> Vec<&'a str> {
    s.routes
        .iter()
        .find(|r| r.agent == agent)
        .map(|r| r.tasks.iter().map(|t| t.as_str()).collect())
        .unwrap_or_default()
}

#[tokio::test]
async fn a_replan_is_a_new_job_with_its_parent_solving_the_patched_problem() {
    let app = spawn_app().await;
    let (parent, before) = finished_parent(&app).await;
    let done: Vec<&str> = route_of(&before, "uav-0").into_iter().take(2).collect();
    let patch = json!({
        "done": done,
        "remove_tasks": ["site-19"],
        "add_tasks": [{"id": "new-1", "location": [50, 50]}, {"id": "new-2", "location": [10, 90]}],
        "unavailable": ["uav-2"],
        "positions": {"uav-1": [40, 40]},
        "lock_next": 1,
        "options": {"seed": 2},
    });
    let res = replan(&app, &parent, &patch).await;
    assert_eq!(res.status(), 202, "{:?}", res.text().await);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let job: JobView = res.json().await.unwrap();
    assert_eq!(location, format!("/v1/jobs/{}", job.id));
    assert_eq!(job.parent.map(|p| p.to_string()), Some(parent.clone()));
    assert_eq!((job.agents, job.tasks), (3, 20 - 3 + 2));
    let shown = app.job(&job.id.to_string()).await;
    assert_eq!(shown.parent, job.parent, "GET shows the parent too");
    assert_eq!(
        app.job(&parent).await.parent,
        None,
        "a submitted job has none"
    );

    // The stored problem: the patch applied, the parent's plan as the start.
    let stored: Value =
        serde_json::from_slice(&app.jobs.store().input(job.id).await.unwrap().unwrap()).unwrap();
    let ids: Vec<&str> = stored["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["id"].as_str().unwrap())
        .collect();
    for gone in done.iter().chain(&["site-19"]) {
        assert!(!ids.contains(gone), "{gone} left");
    }
    assert!(ids.contains(&"new-1") && ids.contains(&"new-2"));
    assert_eq!(stored["agents"][2]["available"], false);
    assert_eq!(stored["agents"][1]["start"], json!([40, 40]));
    assert_eq!(stored["options"]["seed"], 2);
    assert_eq!(
        stored["options"]["iterations"], 100,
        "the parent's options stay"
    );
    let kept_route: Vec<&str> = route_of(&before, "uav-0")
        .into_iter()
        .filter(|t| !done.contains(t) && *t != "site-19")
        .collect();
    assert_eq!(stored["agents"][0]["route"], json!(kept_route));
    assert_eq!(stored["agents"][0]["locked"], 1);

    // The new job's result: done tasks gone, added ones served, the unavailable agent idle,
    // the locked prefix first.
    assert_eq!(
        app.wait_final(&job.id.to_string()).await.status,
        JobStatus::Succeeded
    );
    let res = app.get(&format!("/v1/jobs/{}/solution", job.id)).await;
    assert_eq!(res.status(), 200);
    let after: SolutionDto = res.json().await.unwrap();
    let served: HashSet<&str> = after.assignment.keys().map(String::as_str).collect();
    assert!(served.contains("new-1") && served.contains("new-2"));
    for gone in done.iter().chain(&["site-19"]) {
        assert!(!served.contains(gone), "{gone} is done");
    }
    assert!(route_of(&after, "uav-2").is_empty(), "unavailable");
    assert_eq!(route_of(&after, "uav-0").first(), kept_route.first());
}

#[tokio::test]
async fn a_replan_retried_with_its_idempotency_key_returns_the_same_job() {
    let app = spawn_app().await;
    let (parent, _) = finished_parent(&app).await;
    let path = format!("/v1/jobs/{parent}/replan");
    let patch = json!({"remove_tasks": ["site-3"], "options": {"iterations": 50}});
    let first = app.post_keyed(&path, "replan-1", &patch).await;
    assert_eq!(first.status(), 202);
    let job: JobView = first.json().await.unwrap();
    // The retry comes after the first re-plan was stored; the same job answers, 200.
    let again = app.post_keyed(&path, "replan-1", &patch).await;
    assert_eq!(again.status(), 200);
    assert_eq!(
        again.headers()["location"],
        format!("/v1/jobs/{}", job.id).as_str()
    );
    let replayed: JobView = again.json().await.unwrap();
    assert_eq!((replayed.id, replayed.parent), (job.id, job.parent));
    assert_eq!(app.job_count().await, 2, "the parent and one re-plan");

    // The same key with another patch, or for another parent, is refused.
    let other = json!({"remove_tasks": ["site-4"]});
    let res = app.post_keyed(&path, "replan-1", &other).await;
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["type"], "urn:mtsp:problem:idempotency-key-reused");
    let child = format!("/v1/jobs/{}/replan", job.id);
    app.wait_final(&job.id.to_string()).await;
    let res = app.post_keyed(&child, "replan-1", &patch).await;
    assert_eq!(res.status(), 422);
    // Without a key every re-plan is a new job.
    assert_eq!(replan(&app, &parent, &patch).await.status(), 202);
    assert_eq!(app.job_count().await, 3);
}

#[tokio::test]
async fn a_replan_of_an_unknown_or_another_keys_job_is_404() {
    let app = spawn_with(|c| c.api_keys = Some(crate::keys::keys())).await;
    let key = |k: &str| format!("Bearer {k}");
    let res = app
        .client
        .post(app.url("/v1/jobs"))
        .header("authorization", key(crate::keys::KEY))
        .json(&body(&problem(2, 8, 1), json!({"iterations": 20})))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202);
    let id = res.json::<JobView>().await.unwrap().id.to_string();
    let unknown = JobId::random().to_string();
    for (job, caller) in [
        (unknown.as_str(), crate::keys::KEY),
        ("not-a-job", crate::keys::KEY),
        (id.as_str(), "mtsp_test-key-of-ops"),
    ] {
        let res = app
            .client
            .post(app.url(&format!("/v1/jobs/{job}/replan")))
            .header("authorization", key(caller))
            .json(&json!({}))
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 404, "{job} as {caller}");
        assert_eq!(res.headers()["content-type"], "application/problem+json");
    }
}

#[tokio::test]
async fn a_replan_of_a_job_without_a_plan_yet_is_409() {
    let app = spawn_with(|c| c.workers = Some(1)).await;
    let busy = app.submit(&big_body(json!({}))).await;
    app.wait_running(&busy).await;
    let queued = app.submit(&body(&problem(2, 8, 1), json!({}))).await;
    assert_eq!(app.job(&queued).await.status, JobStatus::Queued);
    let res = replan(&app, &queued, &json!({"done": ["site-0"]})).await;
    assert_eq!(res.status(), 409);
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["type"], "urn:mtsp:problem:no-solution");
    assert_eq!(app.job_count().await, 2, "no job was made");
}

#[tokio::test]
async fn each_fault_of_a_patch_is_named_at_its_pointer() {
    let app = spawn_app().await;
    let (parent, _) = finished_parent(&app).await;
    let patch = json!({
        "done": ["site-0", "site-1", 2, "site-99"],
        "remove_tasks": ["gone"],
        "unavailable": ["uav-0", "uav-7"],
        "positions": {"uav-9": [1, 1]},
        "add_tasks": [{"id": "site-5", "location": [1, 1]}],
        "lock_next": -1,
        "colour": "red",
    });
    let got = pointers(replan(&app, &parent, &patch).await).await;
    let want = [
        "/colour",
        "/done/2",
        "/done/3",
        "/remove_tasks/0",
        "/unavailable/1",
        "/positions/uav-9",
        "/add_tasks/0/id",
        "/lock_next",
    ];
    assert_eq!(got, want);
    assert_eq!(app.job_count().await, 1, "no job was made");

    // What only the decoder finds, at the patch's pointer: a new task without a location.
    let res = replan(&app, &parent, &json!({"add_tasks": [{"id": "x"}]})).await;
    assert_eq!(pointers(res).await, ["/add_tasks/0/location"]);
}

#[tokio::test]
async fn a_position_inside_an_obstacle_is_named_at_the_positions_entry() {
    let app = spawn_app().await;
    let parent = app
        .submit(&json!({
            "agents": [{"id": "r1", "depot": [0, 0]}, {"id": "r2", "depot": [10, 0]}],
            "tasks": [{"id": "a", "location": [0, 8]}, {"id": "b", "location": [9, 8]}],
            "options": {"iterations": 50},
            "distance": {"type": "obstacles", "polygons": [[[4, -2], [6, -2], [6, 6], [4, 6]]]},
        }))
        .await;
    assert_eq!(app.wait_final(&parent).await.status, JobStatus::Succeeded);
    let res = replan(&app, &parent, &json!({"positions": {"r2": [5, 2]}})).await;
    assert_eq!(pointers(res).await, ["/positions/r2"]);
}

#[tokio::test]
async fn a_matrix_problem_takes_no_positions_or_new_tasks_but_drops_done_rows() {
    let app = spawn_app().await;
    let parent = app
        .submit(&json!({
            "agents": [{"id": "van", "depot": [0, 0]}],
            "tasks": [{"id": "a", "location": [0, 1]}, {"id": "b", "location": [1, 0]}],
            "distance": {"type": "matrix", "matrix": [[0, 1, 1], [1, 0, 2], [1, 2, 0]]},
            "options": {"iterations": 10},
        }))
        .await;
    assert_eq!(app.wait_final(&parent).await.status, JobStatus::Succeeded);
    let res = replan(
        &app,
        &parent,
        &json!({"positions": {"van": [1, 1]}, "add_tasks": [{"location": [2, 2]}]}),
    )
    .await;
    assert_eq!(pointers(res).await, ["/positions/van", "/add_tasks"]);

    let res = replan(&app, &parent, &json!({"done": ["a"]})).await;
    assert_eq!(res.status(), 202, "{:?}", res.text().await);
    let job: JobView = res.json().await.unwrap();
    let stored: Value =
        serde_json::from_slice(&app.jobs.store().input(job.id).await.unwrap().unwrap()).unwrap();
    assert_eq!(
        stored["distance"]["matrix"],
        json!([[0, 1], [1, 0]]),
        "depot and b stay"
    );
    assert_eq!(stored["tasks"], json!([{"id": "b", "location": [1, 0]}]));
}
