//! Every bad input, through the real server: its status, its problem JSON and its pointer.

use serde_json::Value;

use crate::helpers::*;

const OK: &str = r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}]}"#;

/// What is wrong, the content type, the body, the status, and the pointer expected among
/// `errors`.
type Case = (
    &'static str,
    Option<&'static str>,
    &'static str,
    u16,
    Option<&'static str>,
);

const CASES: &[Case] = &[
    (
        "truncated JSON",
        Some("application/json"),
        r#"{"agents": ["#,
        400,
        None,
    ),
    ("empty body", Some("application/json"), "", 400, None),
    (
        "trailing garbage",
        Some("application/json"),
        r#"{"agents": [], "tasks": []} x"#,
        400,
        None,
    ),
    ("text content type", Some("text/plain"), OK, 415, None),
    ("no content type", None, OK, 415, None),
    (
        "form content type",
        Some("application/x-www-form-urlencoded"),
        OK,
        415,
        None,
    ),
    (
        "not an object",
        Some("application/json"),
        "[1, 2]",
        422,
        Some(""),
    ),
    (
        "no agents",
        Some("application/json"),
        r#"{"agents": [], "tasks": [{"location": [1, 1]}]}"#,
        422,
        Some("/agents"),
    ),
    (
        "no tasks",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": []}"#,
        422,
        Some("/tasks"),
    ),
    (
        "missing tasks",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}]}"#,
        422,
        None,
    ),
    (
        "short location",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}, {"location": [2]}]}"#,
        422,
        Some("/tasks/1/location"),
    ),
    (
        "depot of the wrong type",
        Some("application/json"),
        r#"{"agents": [{"depot": "x"}], "tasks": [{"location": [1, 1]}]}"#,
        422,
        Some("/agents/0/depot"),
    ),
    (
        "duplicate task ids",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"id": "a", "location": [1, 1]}, {"id": "a", "location": [2, 2]}]}"#,
        422,
        Some("/tasks/1/id"),
    ),
    (
        "duplicate agent ids",
        Some("application/json"),
        r#"{"agents": [{"id": "u", "depot": [0, 0]}, {"id": "u", "depot": [0, 0]}], "tasks": [{"location": [1, 1]}]}"#,
        422,
        Some("/agents/1/id"),
    ),
    (
        "zero neighbors",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"neighbors": 0}}"#,
        422,
        Some("/options/neighbors"),
    ),
    (
        "negative time limit",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"time_limit_s": -1}}"#,
        422,
        Some("/options/time_limit_s"),
    ),
    (
        "unknown algorithm",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"algorithm": "slow"}}"#,
        422,
        Some("/options/algorithm"),
    ),
    (
        "matrix of the wrong size",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "matrix", "matrix": [[0]]}}"#,
        422,
        Some("/distance/matrix"),
    ),
    (
        "unknown distance",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "distance": {"type": "manhattan"}}"#,
        422,
        None,
    ),
    (
        "unknown field",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "colour": "red"}"#,
        422,
        Some("/colour"),
    ),
    (
        "huge coordinate",
        Some("application/json"),
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1e13, 1]}]}"#,
        422,
        Some("/tasks/0/location"),
    ),
];

fn assert_problem_json(what: &str, status: u16, headers: &reqwest::header::HeaderMap, p: &Value) {
    assert_eq!(
        headers["content-type"], "application/problem+json",
        "{what}"
    );
    assert_eq!(p["status"], status, "{what}: {p}");
    for field in ["type", "title", "detail"] {
        assert!(p[field].is_string(), "{what}: {field} in {p}");
    }
}

#[tokio::test]
async fn every_bad_body_gets_its_status_and_pointer() {
    let app = spawn_app().await;
    for path in ["/v1/jobs", "/v1/solve"] {
        for &(what, ct, body, status, pointer) in CASES {
            let mut req = app.client.post(app.url(path)).body(body.to_string());
            if let Some(ct) = ct {
                req = req.header("content-type", ct);
            }
            let res = req.send().await.unwrap();
            assert_eq!(res.status().as_u16(), status, "{what} on {path}");
            let headers = res.headers().clone();
            let p: Value = res.json().await.unwrap();
            assert_problem_json(what, status, &headers, &p);
            if let Some(pointer) = pointer {
                let pointers: Vec<&str> = p["errors"]
                    .as_array()
                    .unwrap_or_else(|| panic!("{what}: no errors in {p}"))
                    .iter()
                    .map(|e| e["pointer"].as_str().unwrap())
                    .collect();
                assert!(pointers.contains(&pointer), "{what}: {pointers:?}");
            }
        }
    }
    assert!(app.job_count().await == 0, "no bad input became a job");
}

#[tokio::test]
async fn size_limits_give_413_and_422() {
    let app = spawn_with(|c| {
        c.max_body_bytes = 2000;
        c.max_agents = 2;
    })
    .await;
    let big = body(&problem(2, 100, 1), serde_json::json!({}));
    let res = app.post_json("/v1/jobs", &big).await;
    assert_eq!(res.status(), 413);
    let headers = res.headers().clone();
    assert_problem_json(
        "over the body limit",
        413,
        &headers,
        &res.json().await.unwrap(),
    );

    let many = body(&problem(3, 2, 1), serde_json::json!({}));
    let res = app.post_json("/v1/jobs", &many).await;
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["errors"][0]["pointer"], "/agents");
}

#[tokio::test]
async fn unknown_jobs_routes_and_methods_are_problem_json() {
    let app = spawn_app().await;
    let unknown = "0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e";
    let cases = [
        ("GET", format!("/v1/jobs/{unknown}"), 404),
        ("GET", "/v1/jobs/not-a-uuid".to_string(), 404),
        ("GET", format!("/v1/jobs/{unknown}/solution"), 404),
        ("GET", format!("/v1/jobs/{unknown}/events"), 404),
        ("DELETE", format!("/v1/jobs/{unknown}"), 404),
        ("GET", "/nope".to_string(), 404),
        ("PUT", "/v1/jobs".to_string(), 405),
        ("POST", "/healthz".to_string(), 405),
        ("DELETE", "/v1/solve".to_string(), 405),
    ];
    for (method, path, status) in cases {
        let res = app
            .client
            .request(method.parse().unwrap(), app.url(&path))
            .send()
            .await
            .unwrap();
        assert_eq!(res.status().as_u16(), status, "{method} {path}");
        let headers = res.headers().clone();
        if status == 405 {
            assert!(headers.contains_key("allow"), "{method} {path}");
        }
        let p: Value = res.json().await.unwrap();
        assert_problem_json(&path, status, &headers, &p);
    }
}

#[tokio::test]
async fn a_running_job_has_no_solution_yet() {
    let app = spawn_app().await;
    let id = app.submit(&big_body(serde_json::json!({}))).await;
    app.wait_running(&id).await;
    let res = app.get(&format!("/v1/jobs/{id}/solution")).await;
    assert_eq!(res.status(), 409);
    let headers = res.headers().clone();
    assert_problem_json("running", 409, &headers, &res.json().await.unwrap());
}

/// POSTs `body` to `/v1/solve` and returns its status and problem JSON.
async fn refusal(app: &TestApp, body: &str) -> (u16, Value) {
    let res = app
        .client
        .post(app.url("/v1/solve"))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .unwrap();
    (res.status().as_u16(), res.json().await.unwrap())
}

#[tokio::test]
async fn every_fault_is_reported_at_its_own_pointer() {
    let app = spawn_app().await;
    let (status, p) = refusal(
        &app,
        r#"{"agents": [{"id": "a", "depot": [0, 0]}, {"id": "a", "depot": "here"}],
            "tasks": [{"location": [1, 1]}, {"location": [2, 2]}, {"location": [3, 3]}, {"location": [4, 4], "colour": "red"}],
            "options": {"speeed": 2, "iterations": 0}}"#,
    )
    .await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(
        pointers(&p),
        [
            "/agents/1/depot",
            "/tasks/3/colour",
            "/options/speeed",
            "/options/iterations",
            "/agents/1/id"
        ],
        "{p}"
    );
    assert!(p["detail"].as_str().unwrap().contains("5 errors"), "{p}");
    for e in p["errors"].as_array().unwrap() {
        let m = e["message"].as_str().unwrap();
        for rust in ["f64", "u64", "u32", "struct ", "variant"] {
            assert!(!m.contains(rust), "a Rust type in {m:?}");
        }
    }
}

#[tokio::test]
async fn a_time_limit_past_the_ceiling_names_the_ceiling() {
    let app = spawn_app().await;
    let (status, p) = refusal(
        &app,
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": {"time_limit_s": 1e12}}"#,
    )
    .await;
    assert_eq!(status, 422);
    assert_eq!(p["errors"][0]["pointer"], "/options/time_limit_s");
    let message = p["errors"][0]["message"].as_str().unwrap();
    assert!(message.contains("at most 1000000000 seconds"), "{message}");
}

#[tokio::test]
async fn an_array_body_is_refused_with_an_object_expected_at_the_root() {
    let app = spawn_app().await;
    let (status, p) = refusal(&app, r#"[[{"depot":[0,0]}],[{"location":[3,4]}]]"#).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers(&p), [""], "{p}");
    let message = p["errors"][0]["message"].as_str().unwrap();
    assert!(message.contains("expected an object"), "{message}");
}

#[tokio::test]
async fn default_ids_do_not_collide_with_given_ones() {
    let app = spawn_app().await;
    let res = app
        .post_json(
            "/v1/solve",
            &serde_json::json!({
                "agents": [{"depot": [0, 0]}],
                "tasks": [{"id": "1", "location": [1, 1]}, {"location": [2, 2]}],
            }),
        )
        .await;
    assert_eq!(res.status(), 200);
    let s: Value = res.json().await.unwrap();
    let mut tasks: Vec<&str> = s["routes"][0]["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    tasks.sort();
    assert_eq!(tasks, ["1", "2"], "{s}");
}

#[tokio::test]
async fn integer_ids_are_echoed_as_integers_and_strings_as_strings() {
    let app = spawn_app().await;
    let body = serde_json::json!({
        "agents": [{"id": 10, "depot": [0, 0]}, {"id": "u-2", "depot": [5, 5]}],
        "tasks": [
            {"id": 1, "location": [1, 1]},
            {"id": "2", "location": [2, 2]},
            {"id": 3, "location": [4, 4]},
            {"id": "t-4", "location": [6, 6]},
        ],
    });
    let res = app.post_json("/v1/solve", &body).await;
    assert_eq!(res.status(), 200);
    let s: Value = res.json().await.unwrap();
    let given = |v: &Value| {
        body["agents"]
            .as_array()
            .unwrap()
            .iter()
            .chain(body["tasks"].as_array().unwrap())
            .any(|e| e["id"] == *v)
    };
    let routes = s["routes"].as_array().unwrap();
    let mut seen = 0;
    for r in routes {
        assert!(given(&r["agent"]), "agent {} echoed as given", r["agent"]);
        for t in r["tasks"].as_array().unwrap() {
            assert!(given(t), "task {t} echoed as given");
            seen += 1;
        }
    }
    assert_eq!(seen, 4);
    for (task, agent) in s["assignment"].as_object().unwrap() {
        assert!(given(agent), "assignment {task}: {agent}");
    }

    // The same in the GeoJSON of a job's solution.
    let id = app.submit(&body).await;
    app.wait_final(&id).await;
    let res = app
        .get(&format!("/v1/jobs/{id}/solution?format=geojson"))
        .await;
    assert_eq!(res.status(), 200);
    let fc: Value = res.json().await.unwrap();
    let mut ids = 0;
    for f in fc["features"].as_array().unwrap() {
        for key in ["agent", "task"] {
            let v = &f["properties"][key];
            if !v.is_null() {
                assert!(given(v), "geojson {key} {v} echoed as given");
                ids += 1;
            }
        }
    }
    assert!(ids >= 6 + 4, "{fc}");
}

#[tokio::test]
async fn an_integer_id_and_a_string_id_with_the_same_digits_collide() {
    let app = spawn_app().await;
    let (status, p) = refusal(
        &app,
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"id": 1, "location": [1, 1]}, {"id": "1", "location": [2, 2]}]}"#,
    )
    .await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers(&p), ["/tasks/1/id"], "{p}");
}
