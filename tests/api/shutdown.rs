//! The real binary: `mtsp serve` on port 0, a job running, SIGTERM.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mtsp::jobs::{JobStatus, JobView};
use serde_json::json;

use crate::helpers::{big_body, read_events};

#[tokio::test]
async fn sigterm_while_a_job_runs_ends_its_stream_and_exits_cleanly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--workers",
            "1",
            "--shutdown-grace-s",
            "1",
        ])
        .env("RUST_LOG", "warn")
        .env("MTSP_DATABASE_URL", "sqlite::memory:")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let base = line
        .trim()
        .strip_prefix("mtsp listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    let health = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["healthcheck", "--url", &format!("{base}/healthz")])
        .status()
        .unwrap();
    assert!(health.success(), "healthcheck against a live server");
    let missing = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["healthcheck", "--url", &format!("{base}/nope")])
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(!missing.success(), "healthcheck fails on a 404");
    let client = reqwest::Client::new();
    let res = client
        .post(format!("{base}/v1/jobs"))
        .json(&big_body(json!({})))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202);
    let job: JobView = res.json().await.unwrap();
    let url = format!("{base}/v1/jobs/{}", job.id);
    loop {
        let j: JobView = client.get(&url).send().await.unwrap().json().await.unwrap();
        if j.status == JobStatus::Running {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let stream = client.get(format!("{url}/events")).send().await.unwrap();
    let reader = tokio::spawn(read_events(stream));

    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the server did not stop after SIGTERM");
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert!(status.success(), "exit status {status:?}");
    let down = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args([
            "healthcheck",
            "--url",
            &format!("{base}/healthz"),
            "--timeout-s",
            "1",
        ])
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(!down.success(), "healthcheck fails once the server is gone");
    let events = tokio::time::timeout(Duration::from_secs(10), reader)
        .await
        .expect("the stream ended")
        .unwrap();
    assert_eq!(events.done.expect("done").1.status, JobStatus::Cancelled);
}
