//! The HTTP layer: the router, its middleware, and the route table the OpenAPI test reads.
//!
//! Handlers are thin: the body extractor yields a validated problem, `jobs` runs it, and every
//! failure is an `ApiError` answered as problem JSON.

pub mod auth;
pub mod error;
pub mod events;
pub mod extract;
pub mod health;
pub mod jobs;
pub mod page;
pub mod pictures;
pub mod replan;

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::{DefaultBodyLimit, MatchedPath, Request};
use axum::http::StatusCode;
use axum::middleware::{self, Next};
use axum::response::Response;
use axum::routing::{get, post};
use axum::Router;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;

use crate::auth::ApiKeys;
use crate::config::Config;
use crate::jobs::Jobs;

/// Every route: method and path, exactly as `openapi.yaml` spells them.
pub const ROUTES: &[(&str, &str)] = &[
    ("GET", "/v1/jobs"),
    ("POST", "/v1/jobs"),
    ("GET", "/v1/jobs/{id}"),
    ("DELETE", "/v1/jobs/{id}"),
    ("POST", "/v1/jobs/{id}/cancel"),
    ("POST", "/v1/jobs/{id}/replan"),
    ("GET", "/v1/jobs/{id}/events"),
    ("GET", "/v1/jobs/{id}/solution"),
    ("GET", "/v1/jobs/{id}/solution.svg"),
    ("GET", "/v1/jobs/{id}/convergence.svg"),
    ("POST", "/v1/solve"),
    ("GET", "/healthz"),
    ("GET", "/readyz"),
    ("GET", "/openapi.yaml"),
    ("GET", "/metrics"),
    ("GET", "/"),
    ("GET", "/favicon.svg"),
];

/// The limits the handlers apply.
#[derive(Clone, Debug)]
pub struct Limits {
    pub max_body_bytes: usize,
    pub max_agents: usize,
    pub max_tasks: usize,
    /// The largest distance table an obstacle problem may need, in bytes.
    pub max_table_bytes: u64,
    pub sync_max_tasks: usize,
    pub sync_time_limit: Duration,
    pub request_timeout: Duration,
    /// How often an idle event stream gets a keep-alive comment.
    pub keep_alive: Duration,
    /// Who may call the `/v1` routes: `None` is everyone (as the anonymous owner).
    pub api_keys: Option<ApiKeys>,
}

impl Limits {
    pub fn from_config(c: &Config) -> Limits {
        Limits {
            max_body_bytes: c.max_body_bytes,
            max_agents: c.max_agents,
            max_tasks: c.max_tasks,
            max_table_bytes: c.max_table_bytes,
            sync_max_tasks: c.sync_max_tasks,
            sync_time_limit: c.sync_time_limit(),
            request_timeout: c.request_timeout(),
            keep_alive: Duration::from_secs(c.sse_keep_alive_s.max(1)),
            api_keys: c.api_keys.clone(),
        }
    }

    /// The caps a problem body is decoded under.
    pub fn caps(&self) -> crate::wire::Caps {
        crate::wire::Caps {
            max_agents: self.max_agents,
            max_tasks: self.max_tasks,
            max_table_bytes: self.max_table_bytes,
        }
    }
}

/// What every handler can reach.
#[derive(Clone)]
pub struct AppState {
    pub jobs: Jobs,
    pub limits: Arc<Limits>,
}

/// The application: routes, the API key check on every `/v1` route, the problem-JSON rewrite
/// of bare errors, metrics, compression, body limit, timeouts (not on the event stream),
/// tracing and request ids.
pub fn router(state: AppState) -> Router {
    let limits = state.limits.clone();
    let keyed = || middleware::from_fn_with_state(limits.api_keys.clone(), auth::require_key);
    let v1 = Router::new()
        .route("/v1/jobs", post(jobs::create).get(jobs::list))
        .route("/v1/jobs/{id}", get(jobs::show).delete(jobs::delete))
        .route("/v1/jobs/{id}/cancel", post(jobs::cancel))
        .route("/v1/jobs/{id}/replan", post(replan::replan))
        .route("/v1/jobs/{id}/solution", get(jobs::solution))
        .route("/v1/jobs/{id}/solution.svg", get(pictures::solution_svg))
        .route(
            "/v1/jobs/{id}/convergence.svg",
            get(pictures::convergence_svg),
        )
        .route("/v1/solve", post(jobs::solve))
        .route_layer(keyed());
    let timed = Router::new()
        .route("/healthz", get(health::healthz))
        .route("/readyz", get(health::readyz))
        .route("/openapi.yaml", get(health::openapi))
        .route("/metrics", get(health::metrics))
        .route("/", get(page::index))
        .route("/favicon.svg", get(page::favicon))
        .merge(v1)
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            limits.request_timeout,
        ));
    let streaming = Router::new()
        .route("/v1/jobs/{id}/events", get(events::events))
        .route_layer(keyed());
    timed
        .merge(streaming)
        .fallback(not_found)
        .layer(CatchPanicLayer::custom(panic_response))
        .layer(DefaultBodyLimit::disable())
        .layer(RequestBodyLimitLayer::new(limits.max_body_bytes))
        .layer(middleware::map_response(error::problemize))
        .layer(middleware::map_response(error::log_internal))
        .layer(CompressionLayer::new())
        .layer(middleware::from_fn(track_metrics))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request| {
                    let route = req
                        .extensions()
                        .get::<MatchedPath>()
                        .map(|m| m.as_str().to_string())
                        .unwrap_or_else(|| "unmatched".into());
                    let request_id = req
                        .headers()
                        .get("x-request-id")
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("");
                    tracing::info_span!(
                        "request",
                        method = %req.method(),
                        route,
                        uri = %req.uri(),
                        request_id,
                        owner = tracing::field::Empty,
                        status = tracing::field::Empty,
                        latency_ms = tracing::field::Empty,
                    )
                })
                .on_request(())
                .on_response(|res: &Response, latency: Duration, span: &tracing::Span| {
                    span.record("status", res.status().as_u16());
                    span.record("latency_ms", latency.as_millis() as u64);
                    tracing::info!("response");
                }),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .with_state(state)
}

/// A handler that panicked (a bug) answers 500 problem JSON; the panic is logged.
fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let message = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a handler panicked".into());
    axum::response::IntoResponse::into_response(error::ApiError::Internal(message))
}

async fn not_found() -> error::ApiError {
    error::ApiError::NotFound("no such resource".into())
}

/// Counts requests by method, matched route and status, and records their latency.
async fn track_metrics(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|m| m.as_str().to_string())
        .unwrap_or_else(|| "unmatched".into());
    let method = req.method().to_string();
    let start = Instant::now();
    let res = next.run(req).await;
    let labels = [
        ("method", method),
        ("route", route),
        ("status", res.status().as_u16().to_string()),
    ];
    metrics::counter!("mtsp_http_requests_total", &labels).increment(1);
    metrics::histogram!("mtsp_http_request_duration_seconds", &labels)
        .record(start.elapsed().as_secs_f64());
    res
}
