//! API keys against the real server: every `/v1` route refuses a request without a known
//! bearer key (401 problem JSON with `WWW-Authenticate`), a known key works on all of them, the
//! operational routes and the page stay open, and without keys nothing changes. Then the real
//! binary: a key from `mtsp keys new` admits its caller to `mtsp serve --api-keys-file`, and an
//! open service on a reachable address warns at start.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use mtsp::api::ROUTES;
use mtsp::auth::ApiKeys;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::helpers::*;

pub const KEY: &str = "mtsp_test-key-of-ci";
const OTHER_KEY: &str = "mtsp_test-key-of-ops";

pub fn keys() -> ApiKeys {
    let line = |name: &str, key: &str| format!("{name}:{}", hex::encode(Sha256::digest(key)));
    ApiKeys::parse(
        &format!(
            "# test keys\n{}\n{}\n",
            line("ci", KEY),
            line("ops", OTHER_KEY)
        ),
        "test keys",
    )
    .unwrap()
}

async fn spawn_keyed() -> TestApp {
    spawn_with(|c| c.api_keys = Some(keys())).await
}

/// Every `/v1` route of the table, with a job id (of a job that need not exist).
fn v1_routes() -> Vec<(&'static str, String)> {
    ROUTES
        .iter()
        .filter(|(_, p)| p.starts_with("/v1/"))
        .map(|(m, p)| {
            (
                *m,
                p.replace("{id}", "0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e"),
            )
        })
        .collect()
}

fn small_body() -> Value {
    body(&problem(2, 12, 4), json!({"seed": 1, "iterations": 50}))
}

async fn send(app: &TestApp, method: &str, path: &str, auth: Option<&str>) -> reqwest::Response {
    let mut req = app
        .client
        .request(method.parse().unwrap(), app.url(path))
        .json(&small_body());
    if let Some(a) = auth {
        req = req.header("authorization", a);
    }
    req.send().await.unwrap()
}

/// Asserts a 401 problem answer with the given challenge.
async fn assert_refused(res: reqwest::Response, challenge: &str, what: &str) {
    assert_eq!(res.status(), 401, "{what}");
    assert_eq!(
        res.headers()["www-authenticate"].to_str().unwrap(),
        challenge,
        "{what}"
    );
    assert_eq!(
        res.headers()["content-type"].to_str().unwrap(),
        "application/problem+json",
        "{what}"
    );
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["type"], "urn:mtsp:problem:unauthorized", "{what}");
    assert_eq!(problem["status"], 401, "{what}");
    assert_eq!(problem["title"], "Unauthorized", "{what}");
}

#[tokio::test]
async fn with_keys_every_v1_route_refuses_no_key_and_a_wrong_one() {
    let app = spawn_keyed().await;
    let routes = v1_routes();
    assert!(routes.len() >= 10, "{routes:?}");
    for (method, path) in &routes {
        for auth in [None, Some("Basic Y2k6a2V5"), Some(KEY)] {
            let res = send(&app, method, path, auth).await;
            assert_refused(
                res,
                r#"Bearer realm="mtsp""#,
                &format!("{method} {path} {auth:?}"),
            )
            .await;
        }
        let wrong = format!("Bearer {KEY}x");
        let res = send(&app, method, path, Some(&wrong)).await;
        assert_refused(
            res,
            r#"Bearer realm="mtsp", error="invalid_token""#,
            &format!("{method} {path} with a wrong key"),
        )
        .await;
    }
    // Nothing got through: no job was made.
    assert_eq!(app.stored_jobs().await, 0);
}

#[tokio::test]
async fn a_known_key_submits_follows_and_fetches_a_job() {
    let app = spawn_keyed().await;
    let bearer = |req: reqwest::RequestBuilder| req.bearer_auth(KEY);
    let res = bearer(app.client.post(app.url("/v1/jobs")))
        .json(&small_body())
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202, "{:?}", res.text().await);
    let id = res.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let events = bearer(app.client.get(app.url(&format!("/v1/jobs/{id}/events"))))
        .send()
        .await
        .unwrap();
    let events = read_events(events).await;
    let (_, done) = events.done.expect("a done event");
    assert_eq!(done.status, mtsp::jobs::JobStatus::Succeeded);
    for path in [
        format!("/v1/jobs/{id}"),
        format!("/v1/jobs/{id}/solution"),
        format!("/v1/jobs/{id}/solution.svg"),
        format!("/v1/jobs/{id}/convergence.svg"),
        "/v1/jobs".to_string(),
    ] {
        let res = bearer(app.client.get(app.url(&path))).send().await.unwrap();
        assert_eq!(res.status(), 200, "{path}");
        assert!(res.headers().get("www-authenticate").is_none(), "{path}");
    }
    // The second key is as good as the first (ownership is the store's business).
    let res = app
        .client
        .post(app.url("/v1/solve"))
        .bearer_auth(OTHER_KEY)
        .json(&small_body())
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    let res = bearer(app.client.delete(app.url(&format!("/v1/jobs/{id}"))))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 204);
}

#[tokio::test]
async fn with_keys_the_operational_routes_and_the_page_stay_open() {
    let app = spawn_keyed().await;
    let open: Vec<&str> = ROUTES
        .iter()
        .filter(|(m, p)| *m == "GET" && !p.starts_with("/v1/"))
        .map(|(_, p)| *p)
        .collect();
    assert_eq!(
        open,
        [
            "/healthz",
            "/readyz",
            "/openapi.yaml",
            "/metrics",
            "/",
            "/favicon.svg"
        ]
    );
    for path in open {
        let res = app.get(path).await;
        assert_eq!(res.status(), 200, "{path}");
        assert!(res.headers().get("www-authenticate").is_none(), "{path}");
    }
}

#[tokio::test]
async fn without_keys_every_caller_is_served_as_before_whatever_it_sends() {
    let app = spawn_app().await;
    let id = app.submit(&small_body()).await;
    assert_eq!(
        app.wait_final(&id).await.status,
        mtsp::jobs::JobStatus::Succeeded
    );
    for auth in [None, Some("Bearer anything"), Some("Basic Zm9vOmJhcg==")] {
        let res = send(&app, "GET", &format!("/v1/jobs/{id}"), auth).await;
        assert_eq!(res.status(), 200, "{auth:?}");
        let res = send(&app, "POST", "/v1/solve", auth).await;
        assert_eq!(res.status(), 200, "{auth:?}");
    }
}

/// Kills the child when dropped, so no server outlives its test.
struct Serve(Child);

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[tokio::test]
async fn a_key_from_mtsp_keys_new_admits_its_caller_to_the_real_binary() {
    let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["keys", "new", "dispatch"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let (key, line) = stdout.trim_end().split_once('\n').expect("two lines");
    let dir = std::env::temp_dir().join(format!("mtsp-keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("keys");
    std::fs::write(&file, format!("# made by mtsp keys new\n{line}\n")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["serve", "--listen", "127.0.0.1:0", "--workers", "1"])
        .env("MTSP_DATABASE_URL", "sqlite::memory:")
        .env("MTSP_API_KEYS_FILE", &file)
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let stderr = child.stderr.take().unwrap();
    let server = Serve(child);
    let log = tokio::task::spawn_blocking(move || {
        BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .collect::<Vec<String>>()
    });
    let base = tokio::task::spawn_blocking(move || {
        let mut first = String::new();
        BufReader::new(stdout).read_line(&mut first).unwrap();
        first
            .trim()
            .strip_prefix("mtsp listening on ")
            .map(str::to_string)
    });
    let base = tokio::time::timeout(Duration::from_secs(30), base)
        .await
        .expect("the server starts")
        .unwrap()
        .expect("it prints where it listens");
    let client = reqwest::Client::new();
    let url = format!("{base}/v1/jobs");
    let res = client.get(&url).send().await.unwrap();
    assert_eq!(res.status(), 401);
    let res = client.get(&url).bearer_auth(key).send().await.unwrap();
    assert_eq!(res.status(), 200);
    drop(server);
    let log = tokio::time::timeout(Duration::from_secs(30), log)
        .await
        .expect("the log ends with the server")
        .unwrap();
    assert!(
        log.iter()
            .any(|l| l.contains("API keys required") && l.contains("keys=1")),
        "{log:?}"
    );
    assert!(
        log.iter()
            .any(|l| l.contains("owner=\"dispatch\"") && l.contains("status=200")),
        "the caller is named in its request's log line: {log:?}"
    );
    assert!(
        log.iter().all(|l| !l.contains(key)),
        "the key is never logged"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn an_open_service_on_every_address_warns_at_start() {
    let child = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["serve", "--listen", "0.0.0.0:0", "--workers", "1"])
        .env("MTSP_DATABASE_URL", "sqlite::memory:")
        .env_remove("MTSP_API_KEYS_FILE")
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut server = Serve(child);
    let stderr = server.0.stderr.take().unwrap();
    let warning = tokio::task::spawn_blocking(move || {
        BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .find(|l| l.contains("WARN"))
    });
    let warning = tokio::time::timeout(Duration::from_secs(30), warning)
        .await
        .expect("a warning within 30 s")
        .unwrap()
        .expect("a warning before the log ends");
    assert!(warning.contains("no API keys are configured"), "{warning}");
    assert!(warning.contains("MTSP_API_KEYS_FILE"), "{warning}");
    drop(server);
}

async fn as_key(app: &TestApp, key: &str, method: &str, path: &str) -> reqwest::Response {
    app.client
        .request(method.parse().unwrap(), app.url(path))
        .bearer_auth(key)
        .json(&small_body())
        .send()
        .await
        .unwrap()
}

#[tokio::test]
async fn a_job_belongs_to_its_key_another_key_never_sees_it() {
    let app = spawn_keyed().await;
    let res = as_key(&app, KEY, "POST", "/v1/jobs").await;
    assert_eq!(res.status(), 202);
    let id = res.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    for path in [
        format!("/v1/jobs/{id}"),
        format!("/v1/jobs/{id}/events"),
        format!("/v1/jobs/{id}/solution"),
        format!("/v1/jobs/{id}/solution.svg"),
        format!("/v1/jobs/{id}/convergence.svg"),
    ] {
        let res = as_key(&app, OTHER_KEY, "GET", &path).await;
        assert_eq!(res.status(), 404, "{path}");
    }
    for (method, path) in [
        ("POST", format!("/v1/jobs/{id}/cancel")),
        ("DELETE", format!("/v1/jobs/{id}")),
    ] {
        assert_eq!(
            as_key(&app, OTHER_KEY, method, &path).await.status(),
            404,
            "{method} {path}"
        );
    }
    let theirs: Value = as_key(&app, OTHER_KEY, "GET", "/v1/jobs")
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(theirs["jobs"], json!([]), "not in another key's list");
    let mine: Value = as_key(&app, KEY, "GET", "/v1/jobs")
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(mine["jobs"][0]["id"], id.as_str());
    assert_eq!(
        as_key(&app, KEY, "GET", &format!("/v1/jobs/{id}"))
            .await
            .status(),
        200
    );
}

#[tokio::test]
async fn one_key_s_active_jobs_are_capped_and_the_others_are_not() {
    let app = spawn_with(|c| {
        c.api_keys = Some(keys());
        c.key_max_active = 1;
        c.workers = Some(1);
    })
    .await;
    let long = app
        .client
        .post(app.url("/v1/jobs"))
        .bearer_auth(KEY)
        .json(&big_body(json!({})))
        .send()
        .await
        .unwrap();
    assert_eq!(long.status(), 202);
    let res = as_key(&app, KEY, "POST", "/v1/jobs").await;
    assert_eq!(res.status(), 429);
    assert!(res.headers().contains_key("retry-after"));
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["type"], "urn:mtsp:problem:too-many-active-jobs");
    assert_eq!(
        as_key(&app, OTHER_KEY, "POST", "/v1/jobs").await.status(),
        202
    );
}
