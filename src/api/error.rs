//! One error type for every handler, answered as RFC 9457 problem JSON
//! (`application/problem+json`), and the middleware that gives the same form to the errors
//! axum and tower-http produce themselves (unknown route, wrong method, body limit, timeout).
//!
//! Turning an error into a response has no side effects: an internal error's cause, which the
//! client never sees, rides on the response as an `InternalCause` extension, and one middleware
//! (`log_internal`, inside the request's span) logs it.

use axum::body::Body;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use mtsp_solver::ProblemError;

pub const PROBLEM_JSON: &str = "application/problem+json";

/// One field at fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldProblem {
    /// A JSON pointer into the request body, e.g. `/tasks/17/location`.
    pub pointer: String,
    pub message: String,
}

/// The problem JSON body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProblemDetails {
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldProblem>,
}

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON (400).
    #[error("malformed JSON: {0}")]
    MalformedJson(String),
    /// A query or path parameter is wrong (400).
    #[error("{0}")]
    BadRequest(String),
    /// Well-formed JSON that is not a valid problem (422).
    #[error("the problem is invalid")]
    Invalid(Vec<FieldProblem>),
    /// No API key, or one the service does not know (401 with `WWW-Authenticate`).
    #[error("{detail}")]
    Unauthorized {
        detail: String,
        /// A key was presented but is not one of the keys file's (RFC 6750's
        /// `error="invalid_token"`), rather than none at all.
        invalid_token: bool,
    },
    #[error("{0}")]
    NotFound(String),
    #[error("method not allowed")]
    MethodNotAllowed,
    #[error("request timed out")]
    Timeout,
    /// The job has no solution (yet) (409).
    #[error("{0}")]
    NoSolution(String),
    #[error("{0}")]
    TooLarge(String),
    #[error("{0}")]
    UnsupportedMediaType(String),
    #[error("the queue is full")]
    QueueFull { retry_after_s: u64 },
    /// The caller's API key has as many queued and running jobs as it may (429).
    #[error("this API key has as many active jobs as it may have; retry when one finishes")]
    OwnerFull { retry_after_s: u64 },
    /// An `Idempotency-Key` sent before with another body (422).
    #[error("the Idempotency-Key header {0:?} was sent before with another body; use a new key for a new job")]
    KeyReused(String),
    /// The job store did not answer (503 with `Retry-After`); the cause is logged.
    #[error("the job store is unavailable; retry shortly")]
    StoreDown(String),
    #[error("{0}")]
    Unavailable(String),
    /// Logged in full; the client only learns that something went wrong.
    #[error("internal error: {0}")]
    Internal(String),
    /// A synchronous solve failed: a 500 like `Internal`, but its job already logged the
    /// cause with the job's fields, so it is not logged again.
    #[error("the solve failed: {0}")]
    SolveFailed(String),
    /// Any other status an inner layer produced.
    #[error("{1}")]
    Other(StatusCode, String),
}

impl From<crate::jobs::StoreError> for ApiError {
    fn from(e: crate::jobs::StoreError) -> ApiError {
        ApiError::StoreDown(e.to_string())
    }
}

impl From<ProblemError> for ApiError {
    fn from(e: ProblemError) -> ApiError {
        ApiError::Invalid(
            e.errors
                .into_iter()
                .map(|f| FieldProblem {
                    pointer: f.path.pointer(),
                    message: f.message,
                })
                .collect(),
        )
    }
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson(_) | ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::Invalid(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Unauthorized { .. } => StatusCode::UNAUTHORIZED,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Timeout => StatusCode::REQUEST_TIMEOUT,
            ApiError::NoSolution(_) => StatusCode::CONFLICT,
            ApiError::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::QueueFull { .. } | ApiError::OwnerFull { .. } => {
                StatusCode::TOO_MANY_REQUESTS
            }
            ApiError::KeyReused(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Unavailable(_) | ApiError::StoreDown(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal(_) | ApiError::SolveFailed(_) => StatusCode::INTERNAL_SERVER_ERROR,
            ApiError::Other(s, _) => *s,
        }
    }

    /// A short name for the `type` URI.
    fn slug(&self) -> &'static str {
        match self {
            ApiError::MalformedJson(_) => "malformed-json",
            ApiError::BadRequest(_) => "bad-request",
            ApiError::Invalid(_) => "invalid-problem",
            ApiError::Unauthorized { .. } => "unauthorized",
            ApiError::NotFound(_) => "not-found",
            ApiError::MethodNotAllowed => "method-not-allowed",
            ApiError::Timeout => "timeout",
            ApiError::NoSolution(_) => "no-solution",
            ApiError::TooLarge(_) => "too-large",
            ApiError::UnsupportedMediaType(_) => "unsupported-media-type",
            ApiError::QueueFull { .. } => "queue-full",
            ApiError::OwnerFull { .. } => "too-many-active-jobs",
            ApiError::KeyReused(_) => "idempotency-key-reused",
            ApiError::Unavailable(_) => "unavailable",
            ApiError::StoreDown(_) => "store-unavailable",
            ApiError::Internal(_) | ApiError::SolveFailed(_) => "internal",
            ApiError::Other(..) => "error",
        }
    }

    pub fn details(&self) -> ProblemDetails {
        let status = self.status();
        let detail = match self {
            ApiError::Internal(_) | ApiError::SolveFailed(_) => {
                "the server could not complete the request".to_string()
            }
            ApiError::Invalid(errors) => {
                let n = errors.len();
                format!(
                    "the body is JSON but not a valid problem: {n} error{}",
                    if n == 1 { "" } else { "s" }
                )
            }
            ApiError::QueueFull { retry_after_s } => {
                format!("the job queue is full; retry in {retry_after_s} s")
            }
            other => other.to_string(),
        };
        ProblemDetails {
            kind: format!("urn:mtsp:problem:{}", self.slug()),
            title: status.canonical_reason().unwrap_or("Error").to_string(),
            status: status.as_u16(),
            detail,
            errors: match self {
                ApiError::Invalid(e) => e.clone(),
                _ => Vec::new(),
            },
        }
    }
}

/// The cause of an internal error, for the log only (`log_internal` writes it).
#[derive(Clone, Debug, PartialEq)]
pub struct InternalCause(pub String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.details()).unwrap_or_default();
        let mut res = (self.status(), body).into_response();
        res.headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        match self {
            ApiError::Internal(cause) => {
                res.extensions_mut().insert(InternalCause(cause));
            }
            ApiError::StoreDown(cause) => {
                res.extensions_mut().insert(InternalCause(cause));
                res.headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(1u64));
            }
            ApiError::QueueFull { retry_after_s } | ApiError::OwnerFull { retry_after_s } => {
                res.headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(retry_after_s));
            }
            ApiError::Unauthorized { invalid_token, .. } => {
                let challenge = if invalid_token {
                    r#"Bearer realm="mtsp", error="invalid_token""#
                } else {
                    r#"Bearer realm="mtsp""#
                };
                res.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static(challenge),
                );
            }
            _ => {}
        }
        res
    }
}

/// Middleware: logs the cause of an internal error, once, in the request's span; the cause
/// stays out of the body.
pub async fn log_internal(mut res: Response) -> Response {
    if let Some(InternalCause(cause)) = res.extensions_mut().remove::<InternalCause>() {
        tracing::error!(error = %cause, "internal error");
    }
    res
}

/// Middleware: an error response that is not problem JSON yet (axum's plain-text rejections,
/// the empty 404/405, tower-http's 413 and 408) is rewritten as problem JSON, keeping its
/// status and headers such as `Allow`.
pub async fn problemize(res: Response) -> Response {
    let status = res.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return res;
    }
    let is_problem = res
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with(PROBLEM_JSON));
    if is_problem {
        return res;
    }
    let (mut parts, body) = res.into_parts();
    let text = axum::body::to_bytes(body, 4096)
        .await
        .ok()
        .and_then(|b| String::from_utf8(b.to_vec()).ok())
        .filter(|s| !s.trim().is_empty());
    let err = match status {
        StatusCode::NOT_FOUND => ApiError::NotFound("no such resource".into()),
        StatusCode::METHOD_NOT_ALLOWED => ApiError::MethodNotAllowed,
        StatusCode::REQUEST_TIMEOUT => ApiError::Timeout,
        StatusCode::PAYLOAD_TOO_LARGE => ApiError::TooLarge(
            text.unwrap_or_else(|| "the request body is larger than the server accepts".into()),
        ),
        s => ApiError::Other(
            s,
            text.unwrap_or_else(|| s.canonical_reason().unwrap_or("error").to_string()),
        ),
    };
    let fresh = err.into_response();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.remove(header::CONTENT_ENCODING);
    for (k, v) in fresh.headers() {
        parts.headers.insert(k, v.clone());
    }
    let body = fresh.into_body();
    Response::from_parts(parts, Body::new(body))
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;

    use tracing_subscriber::layer::{Context, SubscriberExt};
    use tracing_subscriber::Layer;

    use super::*;

    /// Counts the events logged under it.
    struct Count(Arc<AtomicUsize>);

    impl<S: tracing::Subscriber> Layer<S> for Count {
        fn on_event(&self, _: &tracing::Event<'_>, _: Context<'_, S>) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Runs `f` under a subscriber of its own; returns what it gave and how many events it
    /// logged.
    fn logged<T>(f: impl FnOnce() -> T) -> (T, usize) {
        let n = Arc::new(AtomicUsize::new(0));
        let subscriber = tracing_subscriber::registry().with(Count(n.clone()));
        let out = tracing::subscriber::with_default(subscriber, f);
        (out, n.load(Ordering::Relaxed))
    }

    #[test]
    fn an_error_becomes_a_response_without_logging_and_the_middleware_logs_it_once() {
        let (res, n) = logged(|| ApiError::Internal("disk on fire".into()).into_response());
        assert_eq!(n, 0, "into_response logged");
        assert_eq!(res.status(), StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(
            res.extensions().get::<InternalCause>(),
            Some(&InternalCause("disk on fire".into()))
        );
        let (res, n) = logged(|| futures::executor::block_on(log_internal(res)));
        assert_eq!(n, 1);
        assert!(res.extensions().get::<InternalCause>().is_none());
        let (_, n) = logged(|| {
            let res = ApiError::NotFound("no job".into()).into_response();
            futures::executor::block_on(log_internal(res))
        });
        assert_eq!(n, 0, "a client's error is not the server's");
    }

    #[test]
    fn a_failed_solve_is_not_logged_again_and_tells_the_client_no_more_than_internal() {
        let (res, n) = logged(|| {
            let res = ApiError::SolveFailed("internal solver error: boom".into()).into_response();
            futures::executor::block_on(log_internal(res))
        });
        assert_eq!(n, 0, "its job logged it");
        assert_eq!(res.status(), StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(
            ApiError::SolveFailed("boom".into()).details(),
            ApiError::Internal("boom".into()).details()
        );
    }
}
