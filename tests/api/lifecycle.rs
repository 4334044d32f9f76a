//! A job's life through the real server: submit, events, solution, cancel, limits, expiry.

use std::collections::HashSet;
use std::time::{Duration, Instant};

use mtsp::jobs::{JobStatus, JobView};
use serde_json::{json, Value};

use crate::helpers::*;

/// `max_cost` in a stream never rises (a rounding-sized wobble from recomputed costs aside).
fn assert_never_rises(events: &Events) {
    let costs: Vec<(&str, f64)> = events
        .progress
        .iter()
        .map(|(_, p)| (p.phase.as_str(), p.max_cost))
        .collect();
    for w in costs.windows(2) {
        assert!(
            w[1].1 <= w[0].1 * (1.0 + 1e-12) + 1e-9,
            "max_cost rose in the stream: {:?} -> {:?}",
            w[0],
            w[1]
        );
    }
}

#[tokio::test]
async fn a_job_streams_to_done_and_its_solution_passes_the_checker() {
    let app = spawn_app().await;
    let p = problem(5, 400, 11);
    let id = app.submit(&body(&p, json!({"seed": 3}))).await;
    let events = app.events(&id, Some(0)).await;
    let (done_id, job) = events.done.clone().expect("a done event");
    assert_eq!(job.status, JobStatus::Succeeded);
    assert_eq!(events.after_done, 0);
    assert!(!events.progress.is_empty());
    let ids: Vec<u64> = events.progress.iter().map(|(i, _)| *i).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "ids increase: {ids:?}");
    assert!(done_id > *ids.last().unwrap());
    assert_never_rises(&events);

    let solution = app.solution(&id).await;
    assert_valid(&p, &solution);
    let agents: HashSet<&str> = p.agents().iter().map(|a| a.id.as_str()).collect();
    assert!(solution
        .routes
        .iter()
        .all(|r| agents.contains(r.agent.as_str())));
    assert_eq!(solution.assignment.len(), 400);
    assert!(solution.assignment.keys().all(|t| t.starts_with("site-")));
    assert_eq!(job.progress.unwrap().max_cost, solution.max_cost);
}

#[tokio::test]
async fn a_late_subscriber_gets_the_latest_state_then_done_and_can_resume() {
    let app = spawn_app().await;
    let p = problem(3, 100, 2);
    let id = app.submit(&body(&p, json!({}))).await;
    app.wait_final(&id).await;
    let late = app.events(&id, None).await;
    assert_eq!(late.progress.len(), 1, "only the latest state");
    let all = app.events(&id, Some(0)).await;
    assert!(all.progress.len() >= 2);
    assert_eq!(late.progress[0], *all.progress.last().unwrap());
    let first = all.progress[0].0;
    let resumed = app.events(&id, Some(first)).await;
    assert_eq!(resumed.progress.len(), all.progress.len() - 1);
    assert_eq!(resumed.progress[0].0, all.progress[1].0);
    assert!(resumed.done.is_some());
}

/// Asserts that `plan` serves every task of `p` exactly once, on agents of `p`.
fn assert_partition(p: &mtsp_solver::Problem, plan: &mtsp::wire::PlanDto) {
    let agents: HashSet<&str> = p.agents().iter().map(|a| a.id.as_str()).collect();
    let mut served: Vec<&str> = plan
        .routes
        .iter()
        .inspect(|r| assert!(agents.contains(r.agent.as_str()), "{}", r.agent))
        .flat_map(|r| r.tasks.iter().map(mtsp::wire::Id::as_str))
        .collect();
    served.sort_unstable();
    let mut tasks: Vec<&str> = p.tasks().iter().map(|t| t.id.as_str()).collect();
    tasks.sort_unstable();
    assert_eq!(served, tasks, "every task exactly once");
}

#[tokio::test]
async fn a_running_job_streams_plans_that_partition_the_tasks_and_end_on_the_solution() {
    let app = spawn_app().await;
    let p = problem(5, 300, 4);
    let id = app.submit(&body(&p, json!({"time_limit_s": 1}))).await;
    let events = app.events(&id, Some(0)).await;
    assert!(events.done.is_some());
    assert_eq!(events.after_done, 0);
    let (before, _) = events.plans.first().expect("a plan event");
    assert!(*before < events.progress.len(), "a plan while the job ran");
    for (_, plan) in &events.plans {
        assert_partition(&p, plan);
    }
    let solution = app.solution(&id).await;
    let (_, last) = events.plans.last().unwrap();
    assert_eq!(last.routes, solution.routes, "the final plan is kept");
    assert_eq!(
        (last.max_cost, last.total_cost),
        (solution.max_cost, solution.total_cost)
    );
    // A late subscriber gets that plan first, then the latest progress, then done.
    let late = app.events(&id, None).await;
    assert_eq!(late.progress.len(), 1);
    assert_eq!(late.plans, [(0, last.clone())]);
    assert!(late.done.is_some());
    // So does a resumed stream, before the progress it replays.
    let resumed = app.events(&id, Some(0)).await;
    assert!(resumed.progress.len() > 1);
    assert_eq!(resumed.plans, [(0, last.clone())]);
}

/// `POST /v1/jobs/{id}/cancel`: 200 with the job once it is final, 202 while it still stops.
async fn cancel(app: &TestApp, id: &str) -> (u16, JobView) {
    let res = app
        .client
        .post(app.url(&format!("/v1/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    let status = res.status().as_u16();
    assert!(matches!(status, 200 | 202), "{status}");
    let job: JobView = res.json().await.unwrap();
    assert_eq!(job.status.is_final(), status == 200, "{job:?}");
    (status, job)
}

#[tokio::test]
async fn cancelling_a_running_job_stops_it_and_keeps_the_best_so_far() {
    let app = spawn_app().await;
    let id = app.submit(&big_body(json!({}))).await;
    app.wait_running(&id).await;
    let asked = Instant::now();
    cancel(&app, &id).await;
    let job = app.wait_final(&id).await;
    let took = asked.elapsed();
    assert_eq!(job.status, JobStatus::Cancelled);
    assert!(took < Duration::from_secs(5), "stopped after {took:?}");
    let solution = app.solution(&id).await;
    assert_eq!(solution.stop_reason, "cancelled");
    assert_valid(&big_problem(), &solution);
}

#[tokio::test]
async fn a_queued_job_cancelled_never_starts() {
    let app = spawn_with(|c| c.workers = Some(1)).await;
    let long = app.submit(&big_body(json!({}))).await;
    app.wait_running(&long).await;
    let queued = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    let (status, answered) = cancel(&app, &queued).await;
    assert_eq!((status, answered.status), (200, JobStatus::Cancelled));
    let job = app.job(&queued).await;
    assert_eq!(job.status, JobStatus::Cancelled);
    assert!(job.started_at.is_none());
    let res = app.get(&format!("/v1/jobs/{queued}/solution")).await;
    assert_eq!(res.status(), 409);
}

#[tokio::test]
async fn cancelling_a_finished_job_leaves_it_as_it_is() {
    let app = spawn_app().await;
    let id = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    let done = app.wait_final(&id).await;
    assert_eq!(done.status, JobStatus::Succeeded);
    let (status, job) = cancel(&app, &id).await;
    assert_eq!((status, job), (200, done));
    let res = app
        .client
        .post(app.url("/v1/jobs/00000000-0000-4000-8000-000000000000/cancel"))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 404);
}

/// Every endpoint of job `id` answers 404, and the list does not show it.
async fn assert_gone(app: &TestApp, id: &str) {
    for path in [
        "",
        "/events",
        "/solution",
        "/solution.svg",
        "/convergence.svg",
    ] {
        let res = app.get(&format!("/v1/jobs/{id}{path}")).await;
        assert_eq!(res.status(), 404, "GET {path}");
    }
    let res = app
        .client
        .post(app.url(&format!("/v1/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 404, "POST /cancel");
    assert_eq!(app.delete(&format!("/v1/jobs/{id}")).await.status(), 404);
    let page: Value = app.get("/v1/jobs?limit=100").await.json().await.unwrap();
    assert!(
        page["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|j| j["id"] != id),
        "{page}"
    );
}

#[tokio::test]
async fn deleting_a_running_job_stops_it_and_removes_it_everywhere() {
    let app = spawn_with(|c| c.workers = Some(1)).await;
    let id = app.submit(&big_body(json!({}))).await;
    app.wait_running(&id).await;
    let res = app.delete(&format!("/v1/jobs/{id}")).await;
    assert_eq!(res.status(), 204);
    assert!(res.bytes().await.unwrap().is_empty());
    assert_gone(&app, &id).await;
    let stopped = Instant::now();
    while app.jobs.running_here() > 0 {
        assert!(
            stopped.elapsed() < Duration::from_secs(5),
            "the solve goes on"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn deleting_a_finished_or_queued_job_removes_it() {
    let app = spawn_with(|c| c.workers = Some(1)).await;
    let finished = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    app.wait_final(&finished).await;
    let long = app.submit(&big_body(json!({}))).await;
    app.wait_running(&long).await;
    let queued = app.submit(&body(&problem(2, 10, 2), json!({}))).await;
    for id in [&finished, &queued] {
        assert_eq!(app.delete(&format!("/v1/jobs/{id}")).await.status(), 204);
        assert_gone(&app, id).await;
    }
    assert_eq!(app.queued().await, 0, "the queued one left the queue");
    assert_eq!(app.job(&long).await.status, JobStatus::Running);
}

#[tokio::test]
async fn the_time_limit_is_capped_by_the_server_and_keeps_the_best() {
    let app = spawn_with(|c| c.max_time_limit_s = 0.5).await;
    let started = Instant::now();
    let id = app.submit(&big_body(json!({"time_limit_s": 1000}))).await;
    let events = app.events(&id, Some(0)).await;
    assert_never_rises(&events);
    let job = app.wait_final(&id).await;
    assert_eq!(job.status, JobStatus::Succeeded);
    assert!(started.elapsed() < Duration::from_secs(30));
    let solution = app.solution(&id).await;
    assert_eq!(solution.stop_reason, "time_limit");
    assert_valid(&big_problem(), &solution);
}

#[tokio::test]
async fn a_full_queue_answers_429_with_retry_after() {
    let app = spawn_with(|c| {
        c.workers = Some(1);
        c.queue_capacity = 1;
    })
    .await;
    let long = app.submit(&big_body(json!({}))).await;
    app.wait_running(&long).await;
    let small = body(&problem(2, 10, 1), json!({}));
    app.submit(&small).await;
    let res = app.post_json("/v1/jobs", &small).await;
    assert_eq!(res.status(), 429);
    let retry: u64 = res.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(retry >= 1);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["status"], 429);
    let res = app.post_json("/v1/solve", &small).await;
    assert_eq!(res.status(), 429, "sync solves share the queue");
}

#[tokio::test]
async fn readiness_answers_at_once_with_every_worker_busy_and_the_queue_full() {
    let app = spawn_with(|c| {
        c.workers = Some(1);
        c.queue_capacity = 1;
    })
    .await;
    let long = app.submit(&big_body(json!({}))).await;
    app.wait_running(&long).await;
    let small = body(&problem(2, 10, 1), json!({}));
    app.submit(&small).await;
    assert_eq!(app.post_json("/v1/jobs", &small).await.status(), 429);
    for _ in 0..3 {
        let asked = Instant::now();
        let res = app.get("/readyz").await;
        let took = asked.elapsed();
        assert_eq!(res.status(), 200, "{:?}", res.text().await);
        assert!(took < Duration::from_secs(1), "answered after {took:?}");
    }
    assert_eq!(app.queued().await, 1, "readiness took no queue slot");
    assert_eq!(app.jobs.running_here(), 1);
    assert_eq!(app.job_count().await, 2, "readiness stored no job");
    assert_eq!(
        app.post_json("/v1/jobs", &small).await.status(),
        429,
        "saturation is still a 429 on submit"
    );
}

#[tokio::test]
async fn twenty_concurrent_jobs_all_succeed() {
    let app = spawn_app().await;
    let problems: Vec<_> = (0..20).map(|i| problem(3, 60, i)).collect();
    let bodies: Vec<Value> = problems
        .iter()
        .map(|p| body(p, json!({"seed": 1})))
        .collect();
    let ids = futures::future::join_all(bodies.iter().map(|b| app.submit(b))).await;
    let ends = futures::future::join_all(ids.iter().map(|id| app.events(id, None))).await;
    for ((p, id), events) in problems.iter().zip(&ids).zip(ends) {
        assert_eq!(events.done.unwrap().1.status, JobStatus::Succeeded);
        assert_valid(p, &app.solution(id).await);
    }
}

#[tokio::test]
async fn finished_jobs_expire_after_their_ttl() {
    let app = spawn_with(|c| c.job_ttl_s = 1).await;
    let id = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    app.wait_final(&id).await;
    tokio::time::sleep(Duration::from_millis(1300)).await;
    for path in ["", "/solution", "/events"] {
        let res = app.get(&format!("/v1/jobs/{id}{path}")).await;
        assert_eq!(res.status(), 404, "{path}");
    }
    assert!(app.job_count().await == 0, "the sweeper removed it");
}

#[tokio::test]
async fn jobs_are_listed_newest_first_a_page_at_a_time() {
    let app = spawn_app().await;
    let mut ids = Vec::new();
    for i in 0..5 {
        ids.push(app.submit(&body(&problem(2, 5, i), json!({}))).await);
    }
    // Settled, so that two reads of a page compare equal.
    for id in &ids {
        app.wait_final(id).await;
    }
    ids.reverse();
    let mut seen = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let mut url = app.url("/v1/jobs?limit=2");
        if let Some(c) = &cursor {
            url.push_str(&format!("&cursor={c}"));
        }
        let page: Value = app
            .client
            .get(url)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let jobs = page["jobs"].as_array().unwrap();
        assert!(jobs.len() <= 2);
        seen.extend(jobs.iter().map(|j| j["id"].as_str().unwrap().to_string()));
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    assert_eq!(seen, ids);
    // An empty parameter is an absent one.
    let first: Value = app.get("/v1/jobs?limit=2").await.json().await.unwrap();
    for empty in ["limit=2&cursor=", "cursor=&limit=2"] {
        let res = app.get(&format!("/v1/jobs?{empty}")).await;
        assert_eq!(res.status(), 200, "{empty}");
        let page: Value = res.json().await.unwrap();
        assert_eq!(page, first, "{empty}");
    }
    for bad in [
        "limit=0",
        "limit=101",
        "limit=x",
        "limit=",
        "cursor=abc",
        "cursor=-1",
    ] {
        let res = app.get(&format!("/v1/jobs?{bad}")).await;
        assert_eq!(res.status(), 400, "{bad}");
        assert_eq!(res.headers()["content-type"], "application/problem+json");
    }
}

#[tokio::test]
async fn a_small_problem_solves_synchronously_and_a_big_one_is_sent_to_jobs() {
    let app = spawn_with(|c| c.sync_max_tasks = 50).await;
    let p = problem(3, 50, 5);
    let res = app.post_json("/v1/solve", &body(&p, json!({}))).await;
    assert_eq!(res.status(), 200);
    let solution: mtsp::wire::SolutionDto = res.json().await.unwrap();
    assert_valid(&p, &solution);
    assert!(app.job_count().await == 0, "sync solves are not listed");

    let res = app
        .post_json("/v1/solve", &body(&problem(3, 51, 5), json!({})))
        .await;
    assert_eq!(res.status(), 413);
    let problem: Value = res.json().await.unwrap();
    assert!(problem["detail"].as_str().unwrap().contains("/v1/jobs"));
}

#[tokio::test]
async fn health_readiness_contract_and_metrics_answer() {
    let app = spawn_app().await;
    let get = |path: &'static str| app.client.get(app.url(path)).send();
    let res = get("/healthz").await.unwrap();
    assert_eq!(res.status(), 200);
    let res = get("/readyz").await.unwrap();
    assert_eq!(res.status(), 200);
    let res = get("/openapi.yaml").await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.text().await.unwrap(), mtsp::api::health::OPENAPI_YAML);
    let id = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    app.wait_final(&id).await;
    let text = get("/metrics").await.unwrap().text().await.unwrap();
    for name in [
        "mtsp_jobs_submitted_total",
        "mtsp_jobs_finished_total{status=\"succeeded\"}",
        "mtsp_queue_depth",
        "mtsp_jobs_running",
        "mtsp_solve_duration_seconds_bucket",
        "mtsp_problem_tasks_bucket",
        "mtsp_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"202\"}",
        "mtsp_http_request_duration_seconds_bucket",
    ] {
        assert!(text.contains(name), "{name} missing from\n{text}");
    }
}

#[tokio::test]
async fn a_graceful_shutdown_cancels_running_jobs_and_ends_their_streams() {
    let app = spawn_with(|c| c.shutdown_grace_s = 0).await;
    let id = app.submit(&big_body(json!({}))).await;
    app.wait_running(&id).await;
    let stream = app.get(&format!("/v1/jobs/{id}/events")).await;
    let reader = tokio::spawn(read_events(stream));
    let jobs = app.jobs.clone();
    tokio::time::timeout(Duration::from_secs(30), app.shutdown())
        .await
        .expect("the server stops");
    let events = reader.await.unwrap();
    assert_eq!(events.done.unwrap().1.status, JobStatus::Cancelled);
    assert_eq!(jobs.running_here(), 0);
}

#[tokio::test]
async fn a_stream_of_a_queued_job_gets_keep_alives() {
    use futures::StreamExt;
    let app = spawn_with(|c| {
        c.workers = Some(1);
        c.sse_keep_alive_s = 1;
    })
    .await;
    let long = app.submit(&big_body(json!({}))).await;
    app.wait_running(&long).await;
    let queued = app.submit(&body(&problem(2, 10, 1), json!({}))).await;
    let res = app.get(&format!("/v1/jobs/{queued}/events")).await;
    let mut body = res.bytes_stream();
    let mut seen = String::new();
    let found = tokio::time::timeout(Duration::from_secs(10), async {
        while let Some(chunk) = body.next().await {
            seen.push_str(&String::from_utf8_lossy(&chunk.unwrap()));
            if seen.contains(": keep-alive") {
                return true;
            }
        }
        false
    })
    .await;
    assert_eq!(found, Ok(true), "got {seen:?}");
    assert_eq!(app.job(&queued).await.status, JobStatus::Queued);
}

#[tokio::test]
async fn the_solution_also_comes_as_geojson() {
    let app = spawn_app().await;
    let p = problem(3, 40, 5);
    let id = app.submit(&body(&p, json!({}))).await;
    app.wait_final(&id).await;
    let solution = app.solution(&id).await;
    let res = app
        .get(&format!("/v1/jobs/{id}/solution?format=geojson"))
        .await;
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "application/geo+json");
    let fc: serde_json::Value = res.json().await.unwrap();
    assert_eq!(fc["type"], "FeatureCollection");
    let features = fc["features"].as_array().unwrap();
    let count = |k: &str| {
        features
            .iter()
            .filter(|f| f["properties"]["kind"] == k)
            .count()
    };
    let busy = solution
        .routes
        .iter()
        .filter(|r| !r.tasks.is_empty())
        .count();
    assert_eq!(count("route"), busy);
    assert_eq!(count("depot"), 3);
    assert_eq!(count("task"), 40);
    let bad = app.get(&format!("/v1/jobs/{id}/solution?format=svg")).await;
    assert_eq!(bad.status(), 400);
    assert_eq!(bad.headers()["content-type"], "application/problem+json");
}

#[tokio::test]
async fn a_retry_with_the_same_idempotency_key_returns_the_same_job() {
    let app = spawn_app().await;
    let small = body(&problem(2, 10, 1), json!({}));
    let first = app.post_keyed("/v1/jobs", "\"order-1\"", &small).await;
    assert_eq!(first.status(), 202);
    let location = first.headers()["location"].clone();
    let job: JobView = first.json().await.unwrap();
    // The quotes of an RFC 8941 string are not part of the key.
    let again = app.post_keyed("/v1/jobs", "order-1", &small).await;
    assert_eq!(again.status(), 200);
    assert_eq!(again.headers()["location"], location);
    let replayed: JobView = again.json().await.unwrap();
    assert_eq!(replayed.id, job.id);
    assert_eq!(app.job_count().await, 1, "one job for two submissions");

    let other = body(&problem(2, 10, 2), json!({}));
    let res = app.post_keyed("/v1/jobs", "order-1", &other).await;
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["type"], "urn:mtsp:problem:idempotency-key-reused");
    assert!(problem["detail"]
        .as_str()
        .unwrap()
        .contains("Idempotency-Key"));

    for bad in ["\"\"", &"k".repeat(256)] {
        let res = app.post_keyed("/v1/jobs", bad, &small).await;
        assert_eq!(res.status(), 400, "{bad}");
    }
    assert_eq!(app.job_count().await, 1);
}
