//! Running the service: state, router, the expiry sweeper and graceful shutdown.

use std::future::Future;
use std::io::Write;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;

use crate::api::{self, AppState, Limits};
use crate::config::Config;
use crate::jobs::{self, Jobs, Store, StoreError};

/// A configured service, ready to run on a listener.
pub struct Server {
    config: Config,
    state: AppState,
}

impl Server {
    /// Opens the store (applying its migrations) and starts the workers; nothing listens
    /// until `run`.
    pub async fn new(config: Config) -> Result<Server, StoreError> {
        crate::telemetry::metrics();
        let limits = Limits::from_config(&config);
        let store = Store::open(&config.database_url, config.lease()).await?;
        let jobs = Jobs::start(
            jobs::Settings {
                workers: config.workers(),
                queue_capacity: config.queue_capacity,
                ttl: config.job_ttl(),
                default_time_limit: config.default_time_limit(),
                max_time_limit: config.max_time_limit(),
                caps: limits.caps(),
                memory_budget: config.solve_memory_mb.saturating_mul(1024 * 1024),
                owner_max_active: config.key_max_active,
                poll: Duration::from_millis(250),
                solve: mtsp_solver::solve,
            },
            store,
        )
        .await?;
        let state = AppState {
            jobs,
            limits: Arc::new(limits),
        };
        Ok(Server { config, state })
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
    let (workers, queue_capacity) = (config.workers(), config.queue_capacity);
    let listen = config.listen;
    let api_keys = config.api_keys.clone();
    // The store first: a wrong database URL fails before anything listens.
    let server = Server::new(config)
        .await
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let listener = TcpListener::bind(listen).await?;
    let addr = listener.local_addr()?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "mtsp listening on http://{addr}")?;
        out.flush()?;
    }
    tracing::info!(%addr, workers, queue_capacity, "listening");
    crate::auth::log_access(api_keys.as_ref(), addr);
    server.run(listener, shutdown_signal()).await
}
