//! Router-level tests with `tower::ServiceExt::oneshot`: no socket, the error forms only.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use mtsp::config::Config;
use mtsp::server::Server;
use serde_json::Value;
use tower::ServiceExt;

async fn call(req: Request<Body>) -> (StatusCode, String, Value) {
    let server = Server::new(Config {
        workers: Some(1),
        database_url: "sqlite::memory:".into(),
        ..Config::default()
    })
    .await
    .unwrap();
    let jobs = server.jobs();
    let res = server.router().oneshot(req).await.unwrap();
    jobs.abort();
    let status = res.status();
    let ct = res
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    let bytes = res.into_body().collect().await.unwrap().to_bytes();
    let json = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    (status, ct, json)
}

fn post(path: &str, ct: &str, body: &str) -> Request<Body> {
    Request::post(path)
        .header("content-type", ct)
        .body(Body::from(body.to_string()))
        .unwrap()
}

#[tokio::test]
async fn malformed_json_is_400_problem_json() {
    let (status, ct, p) = call(post("/v1/jobs", "application/json", "{")).await;
    assert_eq!(status, 400);
    assert_eq!(ct, "application/problem+json");
    assert_eq!(p["type"], "urn:mtsp:problem:malformed-json");
}

#[tokio::test]
async fn an_invalid_problem_is_422_with_pointers() {
    let body = r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, "y"]}]}"#;
    let (status, ct, p) = call(post("/v1/solve", "application/json", body)).await;
    assert_eq!(status, 422);
    assert_eq!(ct, "application/problem+json");
    assert_eq!(p["errors"][0]["pointer"], "/tasks/0/location/1");
}

#[tokio::test]
async fn a_wrong_content_type_is_415() {
    let (status, ct, _) = call(post("/v1/jobs", "text/csv", "a,b")).await;
    assert_eq!(status, 415);
    assert_eq!(ct, "application/problem+json");
}

#[tokio::test]
async fn an_unknown_route_is_404_and_a_wrong_method_405() {
    let (status, ct, p) = call(Request::get("/v2/x").body(Body::empty()).unwrap()).await;
    assert_eq!(
        (status, ct.as_str()),
        (StatusCode::NOT_FOUND, "application/problem+json")
    );
    assert_eq!(p["status"], 404);
    let (status, ct, _) = call(Request::patch("/v1/jobs").body(Body::empty()).unwrap()).await;
    assert_eq!(
        (status, ct.as_str()),
        (StatusCode::METHOD_NOT_ALLOWED, "application/problem+json")
    );
}

#[tokio::test]
async fn every_response_carries_a_request_id() {
    let server = Server::new(Config {
        workers: Some(1),
        database_url: "sqlite::memory:".into(),
        ..Config::default()
    })
    .await
    .unwrap();
    let res = server
        .router()
        .oneshot(Request::get("/healthz").body(Body::empty()).unwrap())
        .await
        .unwrap();
    server.jobs().abort();
    assert_eq!(res.status(), 200);
    let id = res.headers()["x-request-id"].to_str().unwrap();
    assert!(uuid::Uuid::parse_str(id).is_ok(), "{id}");
}

/// `/readyz` reads state and queues nothing: under a recorder of its own (the thread's, so no
/// other test's jobs count), readiness calls add no job, while one real submission counts one.
#[test]
fn readiness_calls_are_not_counted_as_jobs() {
    let recorder = metrics_exporter_prometheus::PrometheusBuilder::new().build_recorder();
    let handle = recorder.handle();
    let submitted = || {
        handle
            .render()
            .lines()
            .find_map(|l| l.strip_prefix("mtsp_jobs_submitted_total "))
            .map_or(0, |v| v.trim().parse::<u64>().unwrap())
    };
    metrics::with_local_recorder(&recorder, || {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let server = Server::new(Config {
                workers: Some(1),
                database_url: "sqlite::memory:".into(),
                ..Config::default()
            })
            .await
            .unwrap();
            for _ in 0..3 {
                let req = Request::get("/readyz").body(Body::empty()).unwrap();
                let res = server.router().oneshot(req).await.unwrap();
                assert_eq!(res.status(), 200);
            }
            assert_eq!(submitted(), 0, "readiness submitted jobs");
            let body = r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [3, 4]}]}"#;
            let res = server
                .router()
                .oneshot(post("/v1/jobs", "application/json", body))
                .await
                .unwrap();
            assert_eq!(res.status(), 202);
            assert_eq!(submitted(), 1, "a submission counts");
            server.jobs().abort();
        });
    });
}
