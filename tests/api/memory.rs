//! The real binary's memory is bounded by the work running, not by the queue: 64 queued jobs of
//! 100 × 500,000 tasks (a 33 MB body each) keep `mtsp serve` under the shipped Deployment's
//! 1 GiB limit, because a queued job lives in the store and only a claimed one is in memory.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// The shipped Deployment's memory limit (deploy/kubernetes/deployment.yaml).
const LIMIT: u64 = 1024 * 1024 * 1024;

/// `VmHWM` (peak resident set) of a process, in bytes.
fn peak_rss(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("/proc status");
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("a VmHWM line");
    kb * 1024
}

/// About 3.5 minutes on the debug build of the shared 2-core box (64 bodies of 33 MB decoded,
/// stored and fsynced), too long for every CI run:
/// `cargo test --release --test api memory -- --ignored --nocapture` (figures in BENCHMARKS.md).
#[cfg(target_os = "linux")]
#[tokio::test]
#[ignore = "minutes long: run with --ignored (BENCHMARKS.md, Durable jobs)"]
async fn sixty_four_queued_jobs_of_500k_tasks_stay_under_the_deployment_limit() {
    let bin = env!("CARGO_BIN_EXE_mtsp");
    let gen = Command::new(bin)
        .args(["gen", "-k", "100", "-n", "500000", "--seed", "12"])
        .output()
        .expect("mtsp gen runs");
    assert!(gen.status.success(), "mtsp gen: {:?}", gen.status);
    let body = gen.stdout;
    assert!(
        body.len() > 30_000_000,
        "a 500,000-task body is {} bytes",
        body.len()
    );

    // A SQLite file, not `sqlite::memory:`: an in-process database would hold the queue in RAM.
    let dir = std::env::temp_dir().join(format!("mtsp-memory-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("jobs.db");
    let mut child = Command::new(bin)
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--workers",
            "1",
            "--queue-capacity",
            "64",
            "--default-time-limit-s",
            "1",
        ])
        .env("RUST_LOG", "warn")
        .env("MTSP_DATABASE_URL", format!("sqlite:{}", db.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary starts");
    let pid = child.id();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let base = line
        .trim()
        .strip_prefix("mtsp listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();

    let client = reqwest::Client::new();
    let mut statuses = Vec::new();
    for _ in 0..64 {
        let res = client
            .post(format!("{base}/v1/jobs"))
            .header("content-type", "application/json")
            .body(body.clone())
            .send()
            .await
            .expect("the server answers");
        statuses.push(res.status().as_u16());
    }
    let list: serde_json::Value = client
        .get(format!("{base}/v1/jobs?limit=100"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let peak = peak_rss(pid);
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&dir);

    assert!(
        statuses.iter().all(|&s| s == 202),
        "every submission accepted: {statuses:?}"
    );
    let waiting = list["jobs"]
        .as_array()
        .expect("a job list")
        .iter()
        .filter(|j| j["status"] == "queued")
        .count();
    assert!(
        waiting >= 32,
        "most jobs still wait in the store ({waiting} queued), so the bound is tested"
    );
    eprintln!(
        "peak RSS with 64 jobs of 500,000 tasks submitted: {} MiB",
        peak >> 20
    );
    assert!(
        peak < LIMIT,
        "peak RSS {} MiB stays under the 1 GiB limit",
        peak >> 20
    );
}
