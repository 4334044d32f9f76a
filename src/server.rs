//! Running the service: state, router, the expiry sweeper and graceful shutdown; and the
//! `healthcheck` client for container health checks.

use std::future::Future;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;

use crate::api::{self, AppState, Limits};
use crate::config::Config;
use crate::jobs::{self, Jobs};

/// A configured service, ready to run on a listener.
pub struct Server {
    config: Config,
    state: AppState,
}

impl Server {
    /// Starts the worker pool; nothing listens until `run`.
    pub fn new(config: Config) -> Server {
        crate::telemetry::metrics();
        let jobs = Jobs::start(jobs::Settings {
            workers: config.workers(),
            queue_capacity: config.queue_capacity,
            ttl: config.job_ttl(),
            default_time_limit: config.default_time_limit(),
            max_time_limit: config.max_time_limit(),
            solve: mtsp_solver::solve,
        });
        let state = AppState {
            jobs,
            limits: Arc::new(Limits::from_config(&config)),
        };
        Server { config, state }
    }

    pub fn jobs(&self) -> Jobs {
        self.state.jobs.clone()
    }

    pub fn router(&self) -> axum::Router {
        api::router(self.state.clone())
    }

    /// Serves on `listener` until `shutdown` resolves; then stops taking connections and jobs,
    /// gives running jobs the grace period, cancels the rest (their event streams get `done`),
    /// and returns once every connection has closed and the workers have exited.
    pub async fn run(
        self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> std::io::Result<()> {
        let jobs = self.state.jobs.clone();
        let sweep_every =
            (self.config.job_ttl() / 4).clamp(Duration::from_millis(100), Duration::from_secs(30));
        let sweeper = {
            let jobs = jobs.clone();
            tokio::spawn(async move {
                let mut tick = tokio::time::interval(sweep_every);
                loop {
                    tick.tick().await;
                    jobs.sweep();
                }
            })
        };
        let grace = self.config.shutdown_grace();
        let (drain_tx, drain_rx) = tokio::sync::oneshot::channel();
        let draining = jobs.clone();
        let graceful = async move {
            shutdown.await;
            tracing::info!(grace_s = grace.as_secs_f64(), "shutting down");
            let drain = tokio::spawn(async move { draining.shutdown(grace).await });
            let _ = drain_tx.send(drain);
        };
        let app = self.router();
        let served = axum::serve(listener, app)
            .with_graceful_shutdown(graceful)
            .await;
        match drain_rx.await {
            Ok(drain) => {
                let _ = drain.await;
            }
            Err(_) => jobs.shutdown(Duration::ZERO).await,
        }
        sweeper.abort();
        tracing::info!("stopped");
        served
    }
}

/// Resolves on ctrl-c or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// `mtsp serve`: logs, binds, prints the bound address on standard output, serves until a
/// signal.
pub async fn serve(config: Config) -> std::io::Result<()> {
    crate::telemetry::init_tracing(config.log_format);
    crate::telemetry::metrics();
    let listener = TcpListener::bind(config.listen).await?;
    let addr = listener.local_addr()?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "mtsp listening on http://{addr}")?;
        out.flush()?;
    }
    tracing::info!(
        %addr,
        workers = config.workers(),
        queue_capacity = config.queue_capacity,
        "listening"
    );
    Server::new(config).run(listener, shutdown_signal()).await
}

/// `mtsp healthcheck`: a plain HTTP/1.1 GET; Ok if and only if the answer is 200.
pub fn healthcheck(url: &str, timeout: Duration) -> Result<(), String> {
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| format!("only http:// URLs are supported: {url}"))?;
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    let with_port = if authority.contains(':') {
        authority.to_string()
    } else {
        format!("{authority}:80")
    };
    let addr = with_port
        .to_socket_addrs()
        .map_err(|e| format!("{authority}: {e}"))?
        .next()
        .ok_or_else(|| format!("{authority}: no address"))?;
    let mut stream =
        TcpStream::connect_timeout(&addr, timeout).map_err(|e| format!("{addr}: {e}"))?;
    stream
        .set_read_timeout(Some(timeout))
        .and_then(|_| stream.set_write_timeout(Some(timeout)))
        .map_err(|e| e.to_string())?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {authority}\r\nConnection: close\r\nUser-Agent: mtsp-healthcheck\r\n\r\n"
    )
    .map_err(|e| e.to_string())?;
    let mut head = [0u8; 64];
    let mut n = 0;
    while n < 12 {
        let got = stream.read(&mut head[n..]).map_err(|e| e.to_string())?;
        if got == 0 {
            break;
        }
        n += got;
    }
    let line = String::from_utf8_lossy(&head[..n]);
    let status = line.split_whitespace().nth(1).unwrap_or("");
    if status == "200" {
        Ok(())
    } else {
        Err(format!(
            "{url}: {}",
            line.lines().next().unwrap_or("no answer")
        ))
    }
}
