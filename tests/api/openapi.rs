//! `openapi.yaml` against the code: the same routes, and examples the code accepts.

use std::collections::BTreeSet;

use axum::body::Body;
use axum::http::Request;
use http_body_util::BodyExt;
use mtsp::api::jobs::JobList;
use mtsp::api::ROUTES;
use mtsp::config::Config;
use mtsp::jobs::JobView;
use mtsp::server::Server;
use mtsp::wire::SolutionDto;
use serde_yaml::Value;
use tower::ServiceExt;

fn spec() -> Value {
    serde_yaml::from_str(mtsp::api::health::OPENAPI_YAML).expect("openapi.yaml parses")
}

const METHODS: &[&str] = &[
    "get", "put", "post", "delete", "patch", "head", "options", "trace",
];

fn spec_routes(spec: &Value) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for (path, item) in spec["paths"].as_mapping().unwrap() {
        for (method, _) in item.as_mapping().unwrap() {
            let m = method.as_str().unwrap();
            if METHODS.contains(&m) {
                out.insert((m.to_uppercase(), path.as_str().unwrap().to_string()));
            }
        }
    }
    out
}

/// Follows a local `$ref`.
fn resolve<'a>(spec: &'a Value, v: &'a Value) -> &'a Value {
    match v.get("$ref").and_then(|r| r.as_str()) {
        Some(r) => {
            let mut cur = spec;
            for part in r.trim_start_matches("#/").split('/') {
                cur = &cur[part];
            }
            resolve(spec, cur)
        }
        None => v,
    }
}

fn to_json(v: &Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap()
}

#[test]
fn every_route_is_in_the_spec_and_every_spec_path_is_a_route() {
    let spec = spec();
    assert_eq!(spec["openapi"].as_str().unwrap(), "3.1.0");
    let routes: BTreeSet<(String, String)> = ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    assert_eq!(spec_routes(&spec), routes);
}

#[tokio::test]
async fn every_route_in_the_table_is_served_by_the_router() {
    let server = Server::new(Config {
        workers: Some(1),
        database_url: "sqlite::memory:".into(),
        ..Config::default()
    })
    .await
    .unwrap();
    let router = server.router();
    for (method, path) in ROUTES {
        let path = path.replace("{id}", "0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e");
        let req = Request::builder()
            .method(*method)
            .uri(&path)
            .body(Body::empty())
            .unwrap();
        let res = router.clone().oneshot(req).await.unwrap();
        let status = res.status();
        let body = res.into_body().collect().await.unwrap().to_bytes();
        let text = String::from_utf8_lossy(&body);
        assert_ne!(status, 405, "{method} {path}");
        assert!(
            !(status == 404 && text.contains("no such resource")),
            "{method} {path} fell through to the fallback"
        );
    }
    server.jobs().abort();
}

#[test]
fn every_operation_documents_its_responses_with_examples() {
    let spec = spec();
    for (path, item) in spec["paths"].as_mapping().unwrap() {
        for (method, op) in item.as_mapping().unwrap() {
            if !METHODS.contains(&method.as_str().unwrap()) {
                continue;
            }
            let where_ = format!("{method:?} {path:?}");
            let responses = op["responses"].as_mapping().expect("responses");
            assert!(
                responses.contains_key("default"),
                "{where_}: a default error"
            );
            for (code, res) in responses {
                let res = resolve(&spec, res);
                if code.as_str() == Some("204") {
                    assert!(res.get("content").is_none(), "{where_}: 204 has no body");
                    continue;
                }
                let content = res["content"]
                    .as_mapping()
                    .unwrap_or_else(|| panic!("{where_} {code:?}: content"));
                for (ct, media) in content {
                    assert!(
                        media.get("example").is_some() || media.get("examples").is_some(),
                        "{where_} {code:?} {ct:?}: an example"
                    );
                }
            }
        }
    }
}

#[test]
fn the_request_examples_are_valid_problems() {
    let spec = spec();
    let mut n = 0;
    for (_, item) in spec["paths"].as_mapping().unwrap() {
        for (_, op) in item.as_mapping().unwrap() {
            let Some(body) = op.get("requestBody") else {
                continue;
            };
            if op["operationId"] == "replanJob" {
                // A patch, not a problem: the replan tests apply it.
                continue;
            }
            for (_, media) in body["content"].as_mapping().unwrap() {
                for (name, ex) in media["examples"].as_mapping().unwrap() {
                    let value = to_json(&resolve(&spec, ex)["value"]);
                    let bytes = serde_json::to_vec(&value).unwrap();
                    mtsp::wire::decode(&bytes, &Default::default())
                        .unwrap_or_else(|e| panic!("{name:?}: {e}"));
                    n += 1;
                }
            }
        }
    }
    assert!(n >= 4);
}

#[test]
fn the_phase_enum_names_every_phase() {
    use mtsp_solver::Phase::{self, *};
    let every = [Distances, Construct, Search, Improve, Polish].map(|p: Phase| {
        // Exhaustive, so that a new phase fails to compile here until the list has it.
        match p {
            Distances | Construct | Search | Improve | Polish => p.as_str(),
        }
    });
    let spec = spec();
    let listed: Vec<&str> = spec["components"]["schemas"]["Progress"]["properties"]["phase"]
        ["enum"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(listed, every);
}

#[test]
fn the_response_examples_decode_into_the_response_types() {
    let spec = spec();
    let examples = &spec["components"]["examples"];
    for name in [
        "QueuedJob",
        "SucceededJob",
        "CancelledJob",
        "StoppingJob",
        "ReplannedJob",
    ] {
        let v = to_json(&examples[name]["value"]);
        serde_json::from_value::<JobView>(v).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    serde_json::from_value::<JobList>(to_json(&examples["JobPage"]["value"])).unwrap();
    let solution: SolutionDto =
        serde_json::from_value(to_json(&examples["Solution"]["value"])).unwrap();
    let small = to_json(&examples["SmallProblem"]["value"]);
    let problem = mtsp::wire::decode(&serde_json::to_vec(&small).unwrap(), &Default::default())
        .unwrap()
        .problem;
    solution
        .to_solution(&problem)
        .expect("the example solution names the example's ids");
    // The re-planning answers, against their requests.
    for (answer, request) in [
        ("WarmStartedSolution", "WarmStartProblem"),
        ("Evaluation", "EvaluateProblem"),
    ] {
        let s: SolutionDto = serde_json::from_value(to_json(&examples[answer]["value"]))
            .unwrap_or_else(|e| panic!("{answer}: {e}"));
        let body = serde_json::to_vec(&to_json(&examples[request]["value"])).unwrap();
        let d = mtsp::wire::decode(&body, &Default::default()).unwrap();
        let read = s
            .to_solution(&d.problem)
            .unwrap_or_else(|e| panic!("{answer}: {e}"));
        match d.plan {
            // An evaluation is what evaluating the request's plan answers, up to the time.
            Some(plan) => {
                let mut fresh = SolutionDto::evaluated(&d.problem, &plan);
                fresh.elapsed_ms = s.elapsed_ms;
                assert_eq!(fresh, s, "{answer}");
            }
            None => {
                assert!(s.warm_start.is_some() && read.changes.is_some(), "{answer}");
                assert!(mtsp_solver::check(&d.problem, &read).is_empty(), "{answer}");
            }
        }
    }
}

#[test]
fn every_v1_operation_and_no_other_declares_the_bearer_key_and_its_401() {
    let spec = spec();
    let scheme = &spec["components"]["securitySchemes"]["bearerKey"];
    assert_eq!(scheme["type"].as_str(), Some("http"));
    assert_eq!(scheme["scheme"].as_str(), Some("bearer"));
    let unauthorized = &spec["components"]["responses"]["Unauthorized"];
    assert!(unauthorized["headers"].get("WWW-Authenticate").is_some());
    let mut keyed = 0;
    for (path, item) in spec["paths"].as_mapping().unwrap() {
        let path = path.as_str().unwrap();
        for (method, op) in item.as_mapping().unwrap() {
            if !METHODS.contains(&method.as_str().unwrap()) {
                continue;
            }
            let security = to_json(&op["security"]);
            let has_401 = op["responses"].get("401").is_some();
            if path.starts_with("/v1/") {
                keyed += 1;
                assert_eq!(
                    security,
                    serde_json::json!([{"bearerKey": []}, {}]),
                    "{method:?} {path}: the key, or none on an open server"
                );
                assert!(has_401, "{method:?} {path}: 401");
            } else {
                assert!(op.get("security").is_none(), "{method:?} {path} is open");
                assert!(!has_401, "{method:?} {path} never answers 401");
            }
        }
    }
    assert_eq!(
        keyed,
        ROUTES.iter().filter(|(_, p)| p.starts_with("/v1/")).count()
    );
}
