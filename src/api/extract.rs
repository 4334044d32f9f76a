//! The problem body extractor: content type and size here, then the contract's one decoder
//! (`wire::decode`, shared with the CLI), each refusal with its own problem JSON (415, 413,
//! 400, 422). Parse, don't validate twice: a handler that takes `ProblemJson` holds a valid
//! `Problem`.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{header, StatusCode};

use super::error::ApiError;
use super::AppState;
use crate::wire::{self, Caps, DecodeError};
use mtsp_solver::Options;
use mtsp_solver::Problem;

/// Bodies larger than this are decoded on a blocking thread, off the async workers.
const DECODE_INLINE_MAX: usize = 64 * 1024;

/// A validated problem and its options, from a JSON body, with the body as received (what a
/// job stores), and in evaluate mode the plan to measure (`wire::Decoded::plan`).
#[derive(Debug)]
pub struct ProblemJson(
    pub Problem,
    pub Options,
    pub Bytes,
    pub Option<Vec<Vec<usize>>>,
);

/// Returns true if and only if `value` names JSON (`application/json` or `application/*+json`,
/// with any parameters).
pub fn is_json(value: &str) -> bool {
    let essence = value
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

impl FromRequest<AppState> for ProblemJson {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<ProblemJson, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        if !is_json(content_type) {
            return Err(ApiError::UnsupportedMediaType(format!(
                "the body must be application/json, not {:?}",
                content_type
            )));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::TooLarge(format!(
                    "the body is larger than {} bytes",
                    state.limits.max_body_bytes
                ))
            } else {
                ApiError::BadRequest(rejection.body_text())
            }
        })?;
        let caps = state.limits.caps();
        // Obstacle geometry is checked while decoding, so a large or obstacle body is decoded
        // on a blocking thread, never on the runtime. A byte search tells cheaply; a body with
        // any escape (`"obst\u0061cles"`) counts as costly too.
        let costly = bytes.len() > DECODE_INLINE_MAX
            || contains(&bytes, b"obstacles")
            || bytes.contains(&b'\\');
        let (problem, options, plan) = if costly {
            let body = bytes.clone();
            tokio::task::spawn_blocking(move || decode(&body, &caps))
                .await
                .map_err(|e| ApiError::Internal(format!("decoding task: {e}")))??
        } else {
            decode(&bytes, &caps)?
        };
        Ok(ProblemJson(problem, options, bytes, plan))
    }
}

/// A decoded body: the problem, its options, and in evaluate mode its plan.
pub type Parts = (Problem, Options, Option<Vec<Vec<usize>>>);

/// Decodes and validates a problem body with the server's caps, as `wire::decode` does for
/// the CLI too, and maps its errors to 400 (not JSON) and 422 (not a valid problem).
pub fn decode(bytes: &[u8], caps: &Caps) -> Result<Parts, ApiError> {
    match wire::decode(bytes, caps) {
        Ok(d) => Ok((d.problem, d.options, d.plan)),
        Err(DecodeError::Syntax(s)) => Err(ApiError::MalformedJson(s)),
        Err(DecodeError::Invalid(p)) => Err(ApiError::from(p)),
    }
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_content_types_are_recognised() {
        assert!(is_json("application/json"));
        assert!(is_json("Application/JSON; charset=utf-8"));
        assert!(is_json("application/problem+json"));
        assert!(!is_json("text/plain"));
        assert!(!is_json(""));
    }

    #[test]
    fn decode_errors_map_to_400_and_422() {
        let caps = Caps::default();
        assert!(matches!(
            decode(b"{", &caps),
            Err(ApiError::MalformedJson(_))
        ));
        match decode(br#"{"agents": [], "tasks": [{"location": [1, 1]}]}"#, &caps) {
            Err(ApiError::Invalid(e)) => assert_eq!(e[0].pointer, "/agents"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn obstacle_bodies_are_recognised_as_costly() {
        assert!(contains(
            br#"{"distance": {"type": "obstacles"}}"#,
            b"obstacles"
        ));
        assert!(!contains(
            br#"{"distance": {"type": "matrix"}}"#,
            b"obstacles"
        ));
    }
}
