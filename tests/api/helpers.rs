//! `spawn_app()`: a real server on 127.0.0.1 port 0, and typed client helpers.

use std::net::SocketAddr;
use std::sync::OnceLock;
use std::time::Duration;

use futures::StreamExt;
use mtsp::auth::Owner;
use mtsp::config::Config;
use mtsp::instances::generate::{generate, Layout};
use mtsp::jobs::{JobStatus, JobView, Jobs};
use mtsp::server::Server;
use mtsp::wire::{PlanDto, ProblemDto, ProgressDto, SolutionDto};
use mtsp_solver::{Agent, Problem, Task};
use serde_json::Value;
use tokio::net::TcpListener;

pub struct TestApp {
    pub addr: SocketAddr,
    pub client: reqwest::Client,
    pub jobs: Jobs,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    pub handle: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

pub async fn spawn_app() -> TestApp {
    spawn_with(|_| {}).await
}

/// A server with the defaults, two workers, and whatever `adjust` changes.
pub async fn spawn_with(adjust: impl FnOnce(&mut Config)) -> TestApp {
    let mut config = Config {
        workers: Some(2),
        database_url: "sqlite::memory:".into(),
        ..Config::default()
    };
    adjust(&mut config);
    let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind port 0");
    let addr = listener.local_addr().unwrap();
    let server = Server::new(config).await.expect("the server starts");
    let jobs = server.jobs();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(server.run(listener, async {
        let _ = rx.await;
    }));
    TestApp {
        addr,
        client: reqwest::Client::new(),
        jobs,
        stop: Some(tx),
        handle: Some(handle),
    }
}

impl Drop for TestApp {
    fn drop(&mut self) {
        // No solve outlives its test.
        self.jobs.abort();
    }
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("http://{}{}", self.addr, path)
    }

    /// Triggers the graceful shutdown and waits for the server to return.
    pub async fn shutdown(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.handle.take() {
            h.await.unwrap().unwrap();
        }
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("request")
    }

    /// POSTs JSON with an `Idempotency-Key`.
    pub async fn post_keyed(&self, path: &str, key: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header("Idempotency-Key", key)
            .json(body)
            .send()
            .await
            .expect("request")
    }

    /// Submits a job; asserts 202 and returns its id.
    pub async fn submit(&self, body: &Value) -> String {
        let res = self.post_json("/v1/jobs", body).await;
        assert_eq!(res.status(), 202, "{:?}", res.text().await);
        let location = res.headers()["location"].to_str().unwrap().to_string();
        let job: JobView = res.json().await.unwrap();
        assert_eq!(location, format!("/v1/jobs/{}", job.id));
        job.id.to_string()
    }

    /// GETs a path of the server.
    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    /// DELETEs a path of the server.
    pub async fn delete(&self, path: &str) -> reqwest::Response {
        self.client.delete(self.url(path)).send().await.unwrap()
    }

    /// How many jobs the list shows (up to 100).
    pub async fn job_count(&self) -> usize {
        let res = self.get("/v1/jobs?limit=100").await;
        assert_eq!(res.status(), 200);
        let list: Value = res.json().await.unwrap();
        list["jobs"].as_array().unwrap().len()
    }

    /// The jobs in the store of the test keys' owners and the anonymous one.
    pub async fn stored_jobs(&self) -> usize {
        let mut n = 0;
        for owner in [Owner::anonymous(), Owner::named("ci"), Owner::named("ops")] {
            n += self.jobs.list(&owner, None, 100).await.unwrap().jobs.len();
        }
        n
    }

    /// Queued jobs in the store.
    pub async fn queued(&self) -> u64 {
        self.jobs.store().counts().await.unwrap().0
    }

    pub async fn job(&self, id: &str) -> JobView {
        let res = self.get(&format!("/v1/jobs/{id}")).await;
        assert_eq!(res.status(), 200);
        res.json().await.unwrap()
    }

    pub async fn solution(&self, id: &str) -> SolutionDto {
        let res = self.get(&format!("/v1/jobs/{id}/solution")).await;
        assert_eq!(res.status(), 200);
        res.json().await.unwrap()
    }

    /// Polls until the job is in a state `done` accepts (at most 60 s).
    pub async fn wait_until(&self, id: &str, done: impl Fn(&JobView) -> bool) -> JobView {
        for _ in 0..3000 {
            let job = self.job(id).await;
            if done(&job) {
                return job;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        panic!("job {id} never reached the state");
    }

    pub async fn wait_running(&self, id: &str) -> JobView {
        self.wait_until(id, |j| {
            j.status == JobStatus::Running && j.progress.is_some()
        })
        .await
    }

    pub async fn wait_final(&self, id: &str) -> JobView {
        self.wait_until(id, |j| j.status.is_final()).await
    }

    /// Reads the job's event stream to its end.
    pub async fn events(&self, id: &str, last_event_id: Option<u64>) -> Events {
        let mut req = self.client.get(self.url(&format!("/v1/jobs/{id}/events")));
        if let Some(last) = last_event_id {
            req = req.header("Last-Event-ID", last.to_string());
        }
        let res = req.send().await.unwrap();
        read_events(res).await
    }
}

/// What an event stream carried.
#[derive(Debug, Default)]
pub struct Events {
    pub progress: Vec<(u64, ProgressDto)>,
    /// The `plan` events, with how many progress events came before each.
    pub plans: Vec<(usize, PlanDto)>,
    pub done: Option<(u64, JobView)>,
    /// Events after `done` (there must be none).
    pub after_done: usize,
}

pub async fn read_events(res: reqwest::Response) -> Events {
    assert_eq!(res.status(), 200);
    let ct = res.headers()["content-type"].to_str().unwrap().to_string();
    assert!(ct.starts_with("text/event-stream"), "{ct}");
    let mut out = Events::default();
    let mut buf = String::new();
    let mut body = res.bytes_stream();
    while let Some(chunk) = body.next().await {
        buf.push_str(&String::from_utf8_lossy(&chunk.expect("stream chunk")));
        while let Some(end) = buf.find("\n\n") {
            let block: String = buf.drain(..end + 2).collect();
            let (mut event, mut id, mut data) = (None, None, String::new());
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    event = Some(v.trim().to_string());
                } else if let Some(v) = line.strip_prefix("id:") {
                    id = Some(v.trim().parse::<u64>().expect("numeric id"));
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim_start());
                }
            }
            match event.as_deref() {
                _ if out.done.is_some() && event.is_some() => out.after_done += 1,
                Some("progress") => out.progress.push((
                    id.expect("progress ids"),
                    serde_json::from_str(&data).unwrap(),
                )),
                Some("plan") => {
                    assert_eq!(
                        id, None,
                        "plans carry no id, so Last-Event-ID names progress"
                    );
                    out.plans
                        .push((out.progress.len(), serde_json::from_str(&data).unwrap()))
                }
                Some("done") => {
                    out.done = Some((id.expect("done id"), serde_json::from_str(&data).unwrap()))
                }
                Some(other) => panic!("unexpected event {other}"),
                None => {} // a keep-alive comment
            }
        }
    }
    out
}

/// A problem whose ids are the caller's own (`uav-*`, `site-*`), as JSON with `options`.
pub fn problem(agents: usize, tasks: usize, seed: u64) -> Problem {
    let p = generate(Layout::Uniform, agents, tasks, 100.0, seed);
    Problem::new(
        p.agents()
            .iter()
            .enumerate()
            .map(|(i, a)| Agent {
                id: format!("uav-{i}"),
                depot: a.depot,
            })
            .collect(),
        p.tasks()
            .iter()
            .enumerate()
            .map(|(i, t)| Task {
                id: format!("site-{i}"),
                location: t.location,
            })
            .collect(),
        p.distance().clone(),
    )
    .unwrap()
}

pub fn body(problem: &Problem, options: Value) -> Value {
    let mut v = serde_json::to_value(ProblemDto::from_problem(problem, None)).unwrap();
    v["options"] = options;
    v
}

/// 200 agents × 20000 tasks: a solve of many seconds in a debug build, long enough to cancel mid-run.
pub fn big_body(options: Value) -> Value {
    static BIG: OnceLock<Value> = OnceLock::new();
    let mut v = BIG
        .get_or_init(|| {
            serde_json::to_value(ProblemDto::from_problem(&big_problem(), None)).unwrap()
        })
        .clone();
    v["options"] = options;
    v
}

pub fn big_problem() -> Problem {
    generate(Layout::Uniform, 200, 20_000, 100.0, 3)
}

/// Checks a solution with the solver's own checker.
pub fn assert_valid(problem: &Problem, s: &SolutionDto) {
    let sol = s.to_solution(problem).expect("ids are the problem's");
    let errors = mtsp_solver::check(problem, &sol);
    assert!(errors.is_empty(), "{errors:?}");
}

/// The pointers of a problem JSON's `errors`, in order.
pub fn pointers(p: &Value) -> Vec<&str> {
    p["errors"]
        .as_array()
        .unwrap_or_else(|| panic!("no errors in {p}"))
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect()
}
