//! The load driver behind BENCHMARKS.md "Durable jobs": it measures a running `mtsp serve`
//! over HTTP, so the same command compares `sqlite::memory:`, a SQLite file and PostgreSQL.
//!
//!     cargo run --release --example durable_load -- latency --url http://127.0.0.1:8080 --body p.json
//!     cargo run --release --example durable_load -- throughput --url ... --body p.json --clients 8 --secs 10
//!     cargo run --release --example durable_load -- progress --submit URL_A --watch URL_B --body big.json
//!
//! `latency` submits one job at a time and times `POST /v1/jobs` until its event stream ends
//! with `done`; `throughput` counts the 202s of concurrent submitters (a 429 is counted apart,
//! not as throughput); `progress` streams one job's events from the replica solving it and from
//! another, and reports how much later each progress event reaches the other.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use futures::StreamExt;

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    mode: Mode,
}

#[derive(Subcommand)]
enum Mode {
    /// Submit-to-done latency, one job at a time.
    Latency {
        #[arg(long)]
        url: String,
        #[arg(long)]
        body: std::path::PathBuf,
        #[arg(long, default_value_t = 200)]
        jobs: usize,
    },
    /// Accepted submits per second from concurrent clients.
    Throughput {
        #[arg(long)]
        url: String,
        #[arg(long)]
        body: std::path::PathBuf,
        #[arg(long, default_value_t = 8)]
        clients: usize,
        #[arg(long, default_value_t = 10.0)]
        secs: f64,
    },
    /// How much later a progress event reaches a subscriber on another replica.
    Progress {
        /// The replica the job is submitted to (and, with one worker busy-free, solved on).
        #[arg(long)]
        submit: String,
        /// The other replica.
        #[arg(long)]
        watch: String,
        #[arg(long)]
        body: std::path::PathBuf,
    },
}

type Failure = Box<dyn std::error::Error + Send + Sync>;

#[tokio::main]
async fn main() -> Result<(), Failure> {
    let cli = Cli::parse();
    let client = reqwest::Client::new();
    match cli.mode {
        Mode::Latency { url, body, jobs } => {
            let body = std::fs::read(body)?;
            let mut took = Vec::with_capacity(jobs);
            for _ in 0..jobs {
                let start = Instant::now();
                let location = submit(&client, &url, &body).await?;
                let mut events = client
                    .get(format!("{url}{location}/events"))
                    .send()
                    .await?
                    .error_for_status()?
                    .bytes_stream();
                // The stream ends after its `done` event.
                while let Some(chunk) = events.next().await {
                    chunk?;
                }
                took.push(start.elapsed());
            }
            println!(
                "latency: {jobs} jobs, p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms",
                ms(percentile(&mut took, 50)),
                ms(percentile(&mut took, 95)),
                ms(percentile(&mut took, 100)),
            );
        }
        Mode::Throughput {
            url,
            body,
            clients,
            secs,
        } => {
            let body = Arc::new(std::fs::read(body)?);
            let (accepted, refused, other) = (
                Arc::new(AtomicU64::new(0)),
                Arc::new(AtomicU64::new(0)),
                Arc::new(AtomicU64::new(0)),
            );
            let start = Instant::now();
            let until = start + Duration::from_secs_f64(secs);
            let mut tasks = Vec::new();
            for _ in 0..clients {
                let (client, url, body) = (client.clone(), url.clone(), body.clone());
                let (accepted, refused, other) = (accepted.clone(), refused.clone(), other.clone());
                tasks.push(tokio::spawn(async move {
                    while Instant::now() < until {
                        let answer = client
                            .post(format!("{url}/v1/jobs"))
                            .header("content-type", "application/json")
                            .body(body.to_vec())
                            .send()
                            .await;
                        let counter = match answer.map(|r| r.status().as_u16()) {
                            Ok(202) => &accepted,
                            Ok(429) => &refused,
                            _ => &other,
                        };
                        counter.fetch_add(1, Ordering::Relaxed);
                    }
                }));
            }
            for t in tasks {
                t.await?;
            }
            let elapsed = start.elapsed().as_secs_f64();
            let ok = accepted.load(Ordering::Relaxed);
            println!(
                "throughput: {clients} clients, {elapsed:.1} s, {ok} accepted = {:.0} jobs/s, \
                 {} refused (429), {} other",
                ok as f64 / elapsed,
                refused.load(Ordering::Relaxed),
                other.load(Ordering::Relaxed),
            );
        }
        Mode::Progress {
            submit: a,
            watch: b,
            body,
        } => {
            let body = std::fs::read(body)?;
            let location = submit(&client, &a, &body).await?;
            let (on_a, on_b) = tokio::join!(
                arrivals(&client, format!("{a}{location}/events")),
                arrivals(&client, format!("{b}{location}/events")),
            );
            let (on_a, on_b) = (on_a?, on_b?);
            let mut late: Vec<Duration> = on_b
                .iter()
                .filter_map(|(id, tb)| on_a.get(id).map(|ta| tb.saturating_duration_since(*ta)))
                .collect();
            if late.is_empty() {
                return Err("no progress event reached both replicas".into());
            }
            let n = late.len();
            println!(
                "progress: {n} events on both replicas, the other one later by p50 {:.1} ms, \
                 p95 {:.1} ms, max {:.1} ms",
                ms(percentile(&mut late, 50)),
                ms(percentile(&mut late, 95)),
                ms(percentile(&mut late, 100)),
            );
        }
    }
    Ok(())
}

/// `POST /v1/jobs`; the job's `Location`.
async fn submit(client: &reqwest::Client, url: &str, body: &[u8]) -> Result<String, Failure> {
    let r = client
        .post(format!("{url}/v1/jobs"))
        .header("content-type", "application/json")
        .body(body.to_vec())
        .send()
        .await?;
    if r.status() != 202 {
        return Err(format!("submit: {} {}", r.status(), r.text().await?).into());
    }
    let location = r
        .headers()
        .get("location")
        .ok_or("submit: no Location")?
        .to_str()?
        .to_string();
    Ok(location)
}

/// When each `progress` event (by id) of a stream arrived.
async fn arrivals(
    client: &reqwest::Client,
    url: String,
) -> Result<HashMap<String, Instant>, Failure> {
    let mut events = client
        .get(url)
        .send()
        .await?
        .error_for_status()?
        .bytes_stream();
    let (mut seen, mut buf) = (HashMap::new(), String::new());
    while let Some(chunk) = events.next().await {
        let now = Instant::now();
        buf.push_str(&String::from_utf8_lossy(&chunk?));
        // One event per blank-line-terminated block; a partial one waits for its rest.
        while let Some(end) = buf.find("\n\n") {
            let block: String = buf.drain(..end + 2).collect();
            let progress = block.lines().any(|l| l == "event: progress");
            let id = block.lines().find_map(|l| l.strip_prefix("id: "));
            if let (true, Some(id)) = (progress, id) {
                seen.entry(id.to_string()).or_insert(now);
            }
        }
    }
    Ok(seen)
}

/// The nearest-rank `p`th percentile.
fn percentile(xs: &mut [Duration], p: usize) -> Duration {
    xs.sort();
    let rank = (p * xs.len()).div_ceil(100).max(1);
    xs[rank - 1]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
