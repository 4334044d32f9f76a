//! The durable store, process by process: real `mtsp serve` binaries killed (`kill -9`),
//! stopped (SIGTERM) and started again on one SQLite file, and replicas sharing one PostgreSQL
//! database. The PostgreSQL tests run when `MTSP_TEST_DATABASE_URL` names a server (CI sets
//! it), each in a database of its own, dropped after.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use futures::StreamExt;
use mtsp::jobs::{JobStatus, JobView};
use mtsp::wire::SolutionDto;
use mtsp_solver::Problem;
use serde_json::{json, Value};
use sqlx::{AssertSqlSafe, PgPool, Row};
use tokio::sync::mpsc;

use crate::helpers::{assert_valid, body, problem};

/// One test of this file at a time: each starts servers that solve, and the timings some of
/// them assert (a cancel within 1 s) should not depend on how many others share the cores.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The longest any wait here lasts before the test fails.
const PATIENCE: Duration = Duration::from_secs(40);

/// A directory made for one test, removed with it.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> TempDir {
        let dir = std::env::temp_dir().join(format!("mtsp-durable-{}", uuid::Uuid::new_v4()));
        std::fs::create_dir_all(&dir).expect("a temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A PostgreSQL database made for one test, dropped with it.
struct Scratch {
    admin: String,
    name: String,
    url: String,
}

impl Scratch {
    /// A fresh database on the server `MTSP_TEST_DATABASE_URL` names, or `None` (the test is
    /// skipped) when the variable is unset.
    async fn new() -> Option<Scratch> {
        let Some(admin) = std::env::var("MTSP_TEST_DATABASE_URL")
            .ok()
            .filter(|u| !u.is_empty())
        else {
            eprintln!("MTSP_TEST_DATABASE_URL is unset: skipped");
            return None;
        };
        let name = format!("mtsp_durable_{}", uuid::Uuid::new_v4().simple());
        let pool = PgPool::connect(&admin)
            .await
            .expect("MTSP_TEST_DATABASE_URL names a server that answers");
        sqlx::query(AssertSqlSafe(format!("CREATE DATABASE {name}")))
            .execute(&pool)
            .await
            .expect("create a scratch database");
        pool.close().await;
        let base = admin.rsplit_once('/').map_or(admin.as_str(), |(b, _)| b);
        let url = format!("{base}/{name}");
        Some(Scratch { admin, name, url })
    }

    async fn pool(&self) -> PgPool {
        PgPool::connect(&self.url)
            .await
            .expect("the scratch database")
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let (admin, name) = (self.admin.clone(), self.name.clone());
        // Drop may run inside a runtime, which cannot block: a thread with a runtime of its own
        // does the DROP (FORCE: a server still connected does not keep it).
        let _ = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("a runtime");
            rt.block_on(async {
                if let Ok(pool) = PgPool::connect(&admin).await {
                    let sql = format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)");
                    let _ = sqlx::query(AssertSqlSafe(sql)).execute(&pool).await;
                    pool.close().await;
                }
            });
        })
        .join();
    }
}

/// A running `mtsp serve`, killed (`kill -9`) when dropped, so that no test leaves one behind
/// even when it fails. Its log goes to a file, shown when the test fails.
struct Server {
    child: Child,
    base: String,
    log: PathBuf,
    client: reqwest::Client,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if std::thread::panicking() {
            let log = std::fs::read_to_string(&self.log).unwrap_or_default();
            let tail: Vec<&str> = log.lines().rev().take(40).collect();
            eprintln!("--- {} ({}), last lines:", self.base, self.log.display());
            for line in tail.iter().rev() {
                eprintln!("{line}");
            }
        }
    }
}

/// Starts a server without waiting for it to listen.
fn launch(database_url: &str, log: &Path) -> Child {
    let log_file = std::fs::File::create(log).expect("a log file");
    Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--workers",
            "1",
            "--lease-s",
            "2",
            "--shutdown-grace-s",
            "1",
            "--database-url",
            database_url,
        ])
        .env("RUST_LOG", "info")
        .env_remove("MTSP_API_KEYS_FILE")
        .stdout(Stdio::piped())
        .stderr(log_file)
        .spawn()
        .expect("the binary starts")
}

impl Server {
    /// Starts `mtsp serve` on `database_url` and waits until it listens.
    async fn start(database_url: &str, dir: &Path) -> Server {
        let log = dir.join(format!("server-{}.log", uuid::Uuid::new_v4().simple()));
        let child = launch(database_url, &log);
        Server::listening(child, log).await
    }

    /// Waits, off the runtime, for the child's first line: the address it listens on.
    async fn listening(mut child: Child, log: PathBuf) -> Server {
        let stdout = child.stdout.take().expect("a piped stdout");
        let line = tokio::task::spawn_blocking(move || {
            let mut line = String::new();
            let _ = BufReader::new(stdout).read_line(&mut line);
            line
        })
        .await
        .unwrap();
        // The guard first: a server that printed something else is killed all the same.
        let mut server = Server {
            child,
            base: String::new(),
            log,
            client: reqwest::Client::new(),
        };
        server.base = line
            .trim()
            .strip_prefix("mtsp listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_string();
        server
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    async fn submit(&self, body: &Value) -> String {
        let res = self
            .client
            .post(self.url("/v1/jobs"))
            .json(body)
            .send()
            .await
            .unwrap();
        assert_eq!(res.status(), 202);
        res.json::<JobView>().await.unwrap().id.to_string()
    }

    async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    async fn job(&self, id: &str) -> JobView {
        let res = self.get(&format!("/v1/jobs/{id}")).await;
        assert_eq!(res.status(), 200, "GET job {id} on {}", self.base);
        res.json().await.unwrap()
    }

    async fn wait_until(&self, id: &str, done: impl Fn(&JobView) -> bool) -> JobView {
        let started = Instant::now();
        loop {
            let j = self.job(id).await;
            if done(&j) {
                return j;
            }
            assert!(
                started.elapsed() < PATIENCE,
                "job {id} on {} is still {:?}",
                self.base,
                j.status
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Waits until the job runs and its solver has reported progress (it is mid-solve).
    async fn wait_solving(&self, id: &str) -> JobView {
        self.wait_until(id, |j| {
            j.status == JobStatus::Running && j.progress.is_some() || j.status.is_final()
        })
        .await
    }

    async fn wait_final(&self, id: &str) -> JobView {
        self.wait_until(id, |j| j.status.is_final()).await
    }

    async fn solution(&self, id: &str) -> SolutionDto {
        let res = self.get(&format!("/v1/jobs/{id}/solution")).await;
        assert_eq!(res.status(), 200);
        res.json().await.unwrap()
    }

    async fn solution_json(&self, id: &str) -> Value {
        let res = self.get(&format!("/v1/jobs/{id}/solution")).await;
        assert_eq!(res.status(), 200);
        res.json().await.unwrap()
    }

    /// The `mtsp_jobs_running` gauge: the solves this process holds.
    async fn running_here(&self) -> f64 {
        let text = self.get("/metrics").await.text().await.unwrap();
        text.lines()
            .find_map(|l| l.strip_prefix("mtsp_jobs_running "))
            .map_or(0.0, |v| v.trim().parse().unwrap())
    }

    /// `kill -9`: the process dies at once, with no chance to write anything.
    fn kill9(&mut self) {
        self.child.kill().expect("SIGKILL");
        let status = self.child.wait().unwrap();
        assert!(!status.success(), "killed: {status:?}");
    }

    /// SIGTERM, then the exit status.
    async fn terminate(&mut self) -> ExitStatus {
        let sent = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let started = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(started.elapsed() < PATIENCE, "no exit after SIGTERM");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Follows the job's event stream live: every event, with when it arrived.
    async fn follow(&self, id: &str) -> mpsc::UnboundedReceiver<Arrival> {
        let res = self.get(&format!("/v1/jobs/{id}/events")).await;
        assert_eq!(res.status(), 200);
        let (tx, rx) = mpsc::unbounded_channel();
        tokio::spawn(async move {
            let mut buf = String::new();
            let mut body = res.bytes_stream();
            while let Some(Ok(chunk)) = body.next().await {
                buf.push_str(&String::from_utf8_lossy(&chunk));
                while let Some(end) = buf.find("\n\n") {
                    let block: String = buf.drain(..end + 2).collect();
                    let (mut event, mut id, mut data) = (None, None, String::new());
                    for line in block.lines() {
                        if let Some(v) = line.strip_prefix("event:") {
                            event = Some(v.trim().to_string());
                        } else if let Some(v) = line.strip_prefix("id:") {
                            id = v.trim().parse::<u64>().ok();
                        } else if let Some(v) = line.strip_prefix("data:") {
                            data.push_str(v.trim_start());
                        }
                    }
                    if let Some(event) = event {
                        let at = Instant::now();
                        let data = serde_json::from_str(&data).unwrap_or(Value::Null);
                        if tx
                            .send(Arrival {
                                event,
                                id,
                                data,
                                at,
                            })
                            .is_err()
                        {
                            return;
                        }
                    }
                }
            }
        });
        rx
    }
}

/// One event of a stream and when it arrived.
#[derive(Debug)]
struct Arrival {
    event: String,
    id: Option<u64>,
    data: Value,
    at: Instant,
}

/// Reads a followed stream until its `done` event (which it returns last).
async fn until_done(rx: &mut mpsc::UnboundedReceiver<Arrival>) -> Vec<Arrival> {
    let mut out = Vec::new();
    loop {
        let a = tokio::time::timeout(PATIENCE, rx.recv())
            .await
            .expect("the stream ends with done")
            .expect("the stream ended before done");
        let done = a.event == "done";
        out.push(a);
        if done {
            return out;
        }
    }
}

/// A problem that solves for `seconds` (the solver improves until its time limit), with its
/// request body.
fn long_job(seed: u64, seconds: f64) -> (Problem, Value) {
    let p = problem(5, 300, seed);
    let b = body(&p, json!({"time_limit_s": seconds, "seed": seed}));
    (p, b)
}

fn short_job(seed: u64) -> (Problem, Value) {
    let p = problem(3, 30, seed);
    let b = body(&p, json!({"time_limit_s": 0.2, "seed": seed}));
    (p, b)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sqlite_kill_9_then_restart_runs_the_running_and_queued_jobs_and_keeps_the_finished() {
    let _serial = SERIAL.lock().await;
    let dir = TempDir::new();
    let db = format!("sqlite:{}", dir.0.join("mtsp.db").display());
    let mut a = Server::start(&db, &dir.0).await;

    let (done_problem, done_body) = short_job(1);
    let done = a.submit(&done_body).await;
    assert_eq!(a.wait_final(&done).await.status, JobStatus::Succeeded);
    let done_solution = a.solution_json(&done).await;

    let (long_problem, long_body) = long_job(2, 3.0);
    let long = a.submit(&long_body).await;
    let (queued_problem, queued_body) = short_job(3);
    let queued = a.submit(&queued_body).await;
    let solving = a.wait_solving(&long).await;
    assert_eq!(solving.status, JobStatus::Running, "{solving:?}");
    assert_eq!(solving.attempts, 1);
    assert_eq!(a.job(&queued).await.status, JobStatus::Queued, "one worker");
    a.kill9();

    let b = Server::start(&db, &dir.0).await;
    let long_view = b.wait_final(&long).await;
    assert_eq!(long_view.status, JobStatus::Succeeded, "{long_view:?}");
    assert_eq!(
        long_view.attempts, 2,
        "the lost run, then the one that finished"
    );
    assert_valid(&long_problem, &b.solution(&long).await);

    let queued_view = b.wait_final(&queued).await;
    assert_eq!(queued_view.status, JobStatus::Succeeded, "{queued_view:?}");
    assert_eq!(queued_view.attempts, 1);
    assert_valid(&queued_problem, &b.solution(&queued).await);

    let done_view = b.job(&done).await;
    assert_eq!(done_view.status, JobStatus::Succeeded);
    assert_eq!(done_view.attempts, 1);
    assert_eq!(
        b.solution_json(&done).await,
        done_solution,
        "kept as it was"
    );
    assert_valid(&done_problem, &b.solution(&done).await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_submitted_to_one_replica_is_read_and_streamed_live_from_the_other() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let a = Server::start(&pg.url, &dir.0).await;
    let (p, job_body) = long_job(4, 3.0);
    let id = a.submit(&job_body).await;
    // B starts once A has claimed the job, so that A is the one solving it.
    a.wait_until(&id, |j| j.status != JobStatus::Queued).await;
    let b = Server::start(&pg.url, &dir.0).await;

    let mut on_a = a.follow(&id).await;
    let mut on_b = b.follow(&id).await;
    let seen = b.job(&id).await;
    assert_eq!(seen.id.to_string(), id);
    assert_eq!(seen.status, JobStatus::Running, "{seen:?}");
    let list: Value = b.get("/v1/jobs").await.json().await.unwrap();
    let listed: Vec<&str> = list["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed, vec![id.as_str()]);

    let (from_a, from_b) = (until_done(&mut on_a).await, until_done(&mut on_b).await);
    let done_on_b = from_b.last().unwrap();
    assert_eq!(done_on_b.data["status"], "succeeded");
    let progress_b: Vec<&Arrival> = from_b.iter().filter(|e| e.event == "progress").collect();
    let ids: Vec<u64> = progress_b.iter().map(|e| e.id.unwrap()).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
    // Live: B's stream carries A's progress as it happens, not only once the job is done.
    let early = progress_b
        .iter()
        .filter(|e| done_on_b.at.duration_since(e.at) >= Duration::from_millis(500))
        .count();
    assert!(
        early >= 2,
        "{early} progress events on B at least 0.5 s before done"
    );
    // The same event on A's stream (woken by A's own writes) and on B's (polling the store).
    let mut lags: Vec<Duration> = progress_b
        .iter()
        .filter_map(|e| {
            from_a
                .iter()
                .find(|x| x.event == "progress" && x.id == e.id)
                .map(|x| e.at.saturating_duration_since(x.at))
        })
        .collect();
    lags.sort();
    assert!(lags.len() >= 2, "{} events on both streams", lags.len());
    let (median, max) = (lags[lags.len() / 2], *lags.last().unwrap());
    eprintln!(
        "progress from A's stream to B's: {} events, median {:?}, max {:?}",
        lags.len(),
        median,
        max
    );
    assert!(max < Duration::from_secs(1), "max lag {max:?}");

    let view = b.job(&id).await;
    assert_eq!(view.status, JobStatus::Succeeded);
    assert_eq!(view.attempts, 1);
    assert_valid(&p, &b.solution(&id).await);
    for path in ["solution.svg", "convergence.svg"] {
        let res = b.get(&format!("/v1/jobs/{id}/{path}")).await;
        assert_eq!(res.status(), 200, "{path}");
        let ct = res.headers()["content-type"].to_str().unwrap().to_string();
        assert!(ct.starts_with("image/svg+xml"), "{path}: {ct}");
        let svg = res.text().await.unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{path}");
    }
    let convergence = b.get(&format!("/v1/jobs/{id}/convergence.svg")).await;
    let a_convergence = a.get(&format!("/v1/jobs/{id}/convergence.svg")).await;
    assert_eq!(
        convergence.text().await.unwrap(),
        a_convergence.text().await.unwrap(),
        "both replicas draw the stored curve"
    );
    let geo: Value = b
        .get(&format!("/v1/jobs/{id}/solution?format=geojson"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(geo["type"], "FeatureCollection");
    assert!(!geo["features"].as_array().unwrap().is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_through_one_replica_stops_the_solve_on_the_other_within_a_second() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let a = Server::start(&pg.url, &dir.0).await;
    let (_, job_body) = long_job(5, 30.0);
    let id = a.submit(&job_body).await;
    a.wait_solving(&id).await;
    let b = Server::start(&pg.url, &dir.0).await;
    assert_eq!(a.running_here().await, 1.0, "A solves it");

    let sent = Instant::now();
    let res = b
        .client
        .post(b.url(&format!("/v1/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    let answered = Instant::now();
    let answer_took = answered - sent;
    // 200: B waited for the run on A to end (202 had it not within its wait).
    assert_eq!(res.status(), 200, "after {answer_took:?}");
    let view: JobView = res.json().await.unwrap();
    assert_eq!(view.status, JobStatus::Cancelled);
    let (mut cancelled, mut stopped) = (None, None);
    while cancelled.is_none() || stopped.is_none() {
        if cancelled.is_none() && a.job(&id).await.status == JobStatus::Cancelled {
            cancelled = Some(answered.elapsed());
        }
        if stopped.is_none() && a.running_here().await == 0.0 {
            stopped = Some(answered.elapsed());
        }
        assert!(
            answered.elapsed() < Duration::from_secs(5),
            "cancelled after {cancelled:?}, solve stopped after {stopped:?}"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let (cancelled, stopped) = (cancelled.unwrap(), stopped.unwrap());
    eprintln!(
        "cancel through B: answered after {answer_took:?}; then on A cancelled after \
         {cancelled:?}, solve stopped after {stopped:?}"
    );
    assert!(
        answer_took < Duration::from_secs(1),
        "answered after {answer_took:?}"
    );
    assert!(
        cancelled < Duration::from_secs(1),
        "cancelled after {cancelled:?}"
    );
    assert!(
        stopped < Duration::from_secs(1),
        "stopped after {stopped:?}"
    );
    assert_eq!(b.job(&id).await.status, JobStatus::Cancelled);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_of_the_solving_replica_lets_the_other_reclaim_and_finish_the_job() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let mut a = Server::start(&pg.url, &dir.0).await;
    let (p, job_body) = long_job(6, 3.0);
    let id = a.submit(&job_body).await;
    a.wait_solving(&id).await;
    let b = Server::start(&pg.url, &dir.0).await;
    let mut on_b = b.follow(&id).await;
    // B's stream has shown A's progress before A dies (a plan may come first).
    let mut events = Vec::new();
    while !events.iter().any(|e: &Arrival| e.event == "progress") {
        let next = tokio::time::timeout(PATIENCE, on_b.recv()).await.unwrap();
        events.push(next.expect("the stream goes on"));
    }

    a.kill9();
    let killed = Instant::now();
    let rerun = b
        .wait_until(&id, |j| j.attempts >= 2 || j.status.is_final())
        .await;
    let reclaimed = killed.elapsed();
    eprintln!("kill -9 of A: B runs the job again after {reclaimed:?} (lease 2 s)");
    assert_eq!(rerun.attempts, 2, "{rerun:?}");
    events.extend(until_done(&mut on_b).await);
    let done = b.job(&id).await;
    assert_eq!(done.status, JobStatus::Succeeded, "{done:?}");
    assert_eq!(done.attempts, 2);
    assert_valid(&p, &b.solution(&id).await);

    // Plans carry no id; progress and done do.
    let ids: Vec<u64> = events.iter().filter_map(|e| e.id).collect();
    assert_eq!(
        ids.len(),
        events.iter().filter(|e| e.event != "plan").count()
    );
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
    let (before, after) = (
        events
            .iter()
            .filter(|e| e.event == "progress" && e.at < killed)
            .count(),
        events
            .iter()
            .filter(|e| e.event == "progress" && e.at > killed)
            .count(),
    );
    assert!(
        before >= 1 && after >= 1,
        "events of both runs on one stream: {before} before the kill, {after} after"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_hands_the_running_job_back_and_the_other_replica_finishes_it() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let mut a = Server::start(&pg.url, &dir.0).await;
    let (p, job_body) = long_job(7, 4.0);
    let id = a.submit(&job_body).await;
    let solving = a.wait_solving(&id).await;
    assert_eq!(solving.status, JobStatus::Running);
    let status = a.terminate().await;
    assert!(status.success(), "exit status {status:?}");

    // Nothing runs now: the store shows what A left.
    let db = pg.pool().await;
    let row = sqlx::query("SELECT status, attempts FROM jobs WHERE id = $1")
        .bind(&id)
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(row.get::<String, _>("status"), "queued", "handed back");
    assert_eq!(row.get::<i64, _>("attempts"), 1);
    let checkpoint =
        sqlx::query("SELECT final, max_cost, total_cost FROM job_results WHERE job_id = $1")
            .bind(&id)
            .fetch_one(&db)
            .await
            .expect("A's best plan is checkpointed");
    assert_eq!(checkpoint.get::<i64, _>("final"), 0, "a checkpoint");
    let checkpoint_max: f64 = checkpoint.get("max_cost");
    db.close().await;

    let b = Server::start(&pg.url, &dir.0).await;
    let done = b.wait_final(&id).await;
    assert_eq!(done.status, JobStatus::Succeeded, "{done:?}");
    assert_eq!(done.attempts, 2);
    let solution = b.solution(&id).await;
    assert_valid(&p, &solution);
    assert!(
        solution.max_cost <= checkpoint_max,
        "final {} against A's checkpoint {checkpoint_max}",
        solution.max_cost
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotent_retry_through_the_other_replica_returns_the_same_job() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let a = Server::start(&pg.url, &dir.0).await;
    let b = Server::start(&pg.url, &dir.0).await;
    let (_, first) = short_job(8);
    let post = |s: &Server, body: &Value| {
        s.client
            .post(s.url("/v1/jobs"))
            .header("Idempotency-Key", "dispatch-42")
            .json(body)
            .send()
    };
    let created = post(&a, &first).await.unwrap();
    assert_eq!(created.status(), 202);
    let location = created.headers()["location"].to_str().unwrap().to_string();
    let job: JobView = created.json().await.unwrap();
    assert_eq!(location, format!("/v1/jobs/{}", job.id));

    let again = post(&b, &first).await.unwrap();
    assert_eq!(again.status(), 200, "a replay");
    assert_eq!(again.headers()["location"].to_str().unwrap(), location);
    let replayed: JobView = again.json().await.unwrap();
    assert_eq!(replayed.id, job.id);
    let list: Value = b.get("/v1/jobs").await.json().await.unwrap();
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1, "{list}");

    let (_, other) = short_job(9);
    let reused = post(&b, &other).await.unwrap();
    assert_eq!(reused.status(), 422);
    let ct = reused.headers()["content-type"]
        .to_str()
        .unwrap()
        .to_string();
    assert_eq!(ct, "application/problem+json");
    let problem: Value = reused.json().await.unwrap();
    assert_eq!(problem["status"], 422);
    assert_eq!(problem["type"], "urn:mtsp:problem:idempotency-key-reused");
    let detail = problem["detail"].as_str().unwrap();
    assert!(detail.contains("Idempotency-Key"), "{detail}");
    let list: Value = a.get("/v1/jobs").await.json().await.unwrap();
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1, "{list}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_replicas_starting_together_on_an_empty_database_all_come_up() {
    let _serial = SERIAL.lock().await;
    let Some(pg) = Scratch::new().await else {
        return;
    };
    let dir = TempDir::new();
    let logs: Vec<PathBuf> = (0..3)
        .map(|i| dir.0.join(format!("replica-{i}.log")))
        .collect();
    // All three launched before any is waited for: their migrations race.
    let children: Vec<Child> = logs.iter().map(|l| launch(&pg.url, l)).collect();
    let mut servers = Vec::new();
    for (child, log) in children.into_iter().zip(logs) {
        servers.push(Server::listening(child, log).await);
    }
    for s in &servers {
        assert_eq!(s.get("/readyz").await.status(), 200, "{}", s.base);
    }
    let db = pg.pool().await;
    let applied: Vec<(i64, bool)> =
        sqlx::query_as("SELECT version, success FROM _sqlx_migrations ORDER BY version")
            .fetch_all(&db)
            .await
            .unwrap();
    db.close().await;
    let shipped = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/migrations/postgres"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "sql"))
        })
        .count();
    assert_eq!(applied.len(), shipped, "each migration once: {applied:?}");
    assert!(applied.iter().all(|(_, ok)| *ok), "{applied:?}");

    let (_, job_body) = short_job(10);
    let id = servers[0].submit(&job_body).await;
    for s in &servers {
        assert_eq!(s.job(&id).await.id.to_string(), id);
    }
    assert_eq!(
        servers[2].wait_final(&id).await.status,
        JobStatus::Succeeded
    );
}

/// The progress events a server streams for the job after event `after`, up to `done`.
async fn progress_after(server: &Server, id: &str, after: i64) -> Vec<Value> {
    let res = server
        .client
        .get(server.url(&format!("/v1/jobs/{id}/events")))
        .header("last-event-id", after.to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    let text = tokio::time::timeout(PATIENCE, res.text())
        .await
        .expect("the stream ends with done")
        .unwrap();
    text.split("\n\n")
        .filter(|block| block.lines().any(|l| l == "event: progress"))
        .filter_map(|block| {
            let data = block.lines().find_map(|l| l.strip_prefix("data:"))?;
            serde_json::from_str(data.trim()).ok()
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sqlite_sigterm_then_restart_resumes_the_run_from_its_checkpoint() {
    let _serial = SERIAL.lock().await;
    let dir = TempDir::new();
    let db = format!("sqlite:{}", dir.0.join("mtsp.db").display());
    let mut a = Server::start(&db, &dir.0).await;
    let (p, job_body) = long_job(8, 3.0);
    let id = a.submit(&job_body).await;
    a.wait_solving(&id).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let status = a.terminate().await;
    assert!(status.success(), "exit status {status:?}");

    // What A left: the job queued again with its best plan as a checkpoint.
    let pool = sqlx::SqlitePool::connect(&db).await.unwrap();
    let row = sqlx::query("SELECT status, last_seq FROM jobs WHERE id = $1")
        .bind(&id)
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(row.get::<String, _>("status"), "queued", "handed back");
    let last_seq: i64 = row.get("last_seq");
    let checkpoint = sqlx::query("SELECT final, max_cost FROM job_results WHERE job_id = $1")
        .bind(&id)
        .fetch_one(&pool)
        .await
        .expect("A's best plan is checkpointed");
    assert_eq!(checkpoint.get::<i64, _>("final"), 0, "a checkpoint");
    let checkpoint_max: f64 = checkpoint.get("max_cost");
    pool.close().await;

    let b = Server::start(&db, &dir.0).await;
    let resumed = progress_after(&b, &id, last_seq).await;
    let first = resumed
        .iter()
        .find(|p| p["phase"] == "construct")
        .unwrap_or_else(|| panic!("the resumed run's events: {resumed:?}"));
    let start = first["max_cost"].as_f64().unwrap();
    assert!(
        (start - checkpoint_max).abs() <= 1e-6 * checkpoint_max,
        "the resumed run starts from {start}, the checkpoint is {checkpoint_max}"
    );
    let done = b.wait_final(&id).await;
    assert_eq!(done.status, JobStatus::Succeeded, "{done:?}");
    assert_eq!(done.attempts, 2);
    let solution = b.solution(&id).await;
    assert_valid(&p, &solution);
    assert!(
        solution.max_cost <= checkpoint_max,
        "final {} against the checkpoint {checkpoint_max}",
        solution.max_cost
    );
}
