//! API keys over HTTP: the middleware on every `/v1` route that asks for
//! `Authorization: Bearer KEY` when the service has keys, and the `Owner` extractor handlers
//! take to learn who is calling.
//!
//! The key is read from the header only, never from the query: a URL ends up in logs, browser
//! history and proxies' records. The page reads the event stream with `fetch`, which can send
//! the header, so the events route needs no exception.

use std::convert::Infallible;

use axum::extract::{FromRequestParts, Request, State};
use axum::http::header::AUTHORIZATION;
use axum::http::request::Parts;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use crate::auth::{ApiKeys, Owner};

/// Middleware: with keys, a request without a known bearer key is answered 401 (problem JSON,
/// `WWW-Authenticate: Bearer`); a known one puts its `Owner` in the request's extensions and
/// its name in the request's log span. Without keys every request is the anonymous owner's
/// (and the log lines are as they were).
pub async fn require_key(
    State(keys): State<Option<ApiKeys>>,
    mut req: Request,
    next: Next,
) -> Response {
    let owner = match &keys {
        None => Owner::anonymous(),
        Some(keys) => match identify(keys, &req) {
            Ok(owner) => {
                tracing::Span::current().record("owner", owner.as_str());
                owner
            }
            Err(refusal) => return refusal.into_response(),
        },
    };
    req.extensions_mut().insert(owner);
    next.run(req).await
}

/// The owner of the request's bearer key, or why there is none.
fn identify(keys: &ApiKeys, req: &Request) -> Result<Owner, ApiError> {
    let missing = || ApiError::Unauthorized {
        detail: "this service needs an API key: send Authorization: Bearer KEY".into(),
        invalid_token: false,
    };
    let value = req.headers().get(AUTHORIZATION).ok_or_else(missing)?;
    let token = value
        .to_str()
        .ok()
        .and_then(|v| v.trim().split_once(' '))
        .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
        .map(|(_, token)| token.trim())
        .filter(|token| !token.is_empty())
        .ok_or_else(missing)?;
    keys.verify(token).ok_or_else(|| ApiError::Unauthorized {
        detail: "the API key is not one this service knows".into(),
        invalid_token: true,
    })
}

/// A handler's `owner: Owner`: the one `require_key` found, or the anonymous owner on a route
/// it does not guard (or a router built without it, as in unit tests).
impl<S: Send + Sync> FromRequestParts<S> for Owner {
    type Rejection = Infallible;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Owner, Infallible> {
        Ok(parts
            .extensions
            .get::<Owner>()
            .cloned()
            .unwrap_or_else(Owner::anonymous))
    }
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::{header, StatusCode};
    use axum::routing::get;
    use axum::Router;
    use http_body_util::BodyExt;
    use sha2::{Digest, Sha256};
    use tower::ServiceExt;

    use super::*;

    async fn whoami(owner: Owner) -> String {
        format!("owner={}", owner.as_str())
    }

    fn app(keys: Option<ApiKeys>) -> Router {
        Router::new()
            .route("/v1/whoami", get(whoami))
            .route_layer(axum::middleware::from_fn_with_state(keys, require_key))
            .route("/open", get(whoami))
    }

    fn keys() -> ApiKeys {
        let line = |name: &str, key: &str| format!("{name}:{}", hex::encode(Sha256::digest(key)));
        ApiKeys::parse(&format!("{}\n{}", line("ci", "k1"), line("ops", "k2")), "k").unwrap()
    }

    async fn call(
        app: &Router,
        path: &str,
        auth: Option<&str>,
    ) -> (StatusCode, Option<String>, String) {
        let mut req = axum::http::Request::builder().uri(path);
        if let Some(a) = auth {
            req = req.header(AUTHORIZATION, a);
        }
        let res = app
            .clone()
            .oneshot(req.body(Body::empty()).unwrap())
            .await
            .unwrap();
        let status = res.status();
        let challenge = res
            .headers()
            .get(header::WWW_AUTHENTICATE)
            .map(|v| v.to_str().unwrap().to_string());
        let body = res.into_body().collect().await.unwrap().to_bytes();
        (status, challenge, String::from_utf8(body.to_vec()).unwrap())
    }

    #[tokio::test]
    async fn a_known_key_is_its_owner_and_the_scheme_is_case_insensitive() {
        let app = app(Some(keys()));
        assert_eq!(
            call(&app, "/v1/whoami", Some("Bearer k1")).await,
            (StatusCode::OK, None, "owner=ci".into())
        );
        assert_eq!(
            call(&app, "/v1/whoami", Some("bearer  k2 ")).await,
            (StatusCode::OK, None, "owner=ops".into())
        );
    }

    #[tokio::test]
    async fn no_key_a_wrong_one_or_another_scheme_is_refused_with_its_challenge() {
        let app = app(Some(keys()));
        let plain = Some(r#"Bearer realm="mtsp""#.to_string());
        let invalid = Some(r#"Bearer realm="mtsp", error="invalid_token""#.to_string());
        for (auth, challenge) in [
            (None, &plain),
            (Some("Basic Y2k6azE="), &plain),
            (Some("Bearer"), &plain),
            (Some("Bearer "), &plain),
            (Some("k1"), &plain),
            (Some("Bearer k3"), &invalid),
            (Some("Bearer K1"), &invalid),
        ] {
            let (status, got, body) = call(&app, "/v1/whoami", auth).await;
            assert_eq!(status, StatusCode::UNAUTHORIZED, "{auth:?}");
            assert_eq!(&got, challenge, "{auth:?}");
            let problem: serde_json::Value = serde_json::from_str(&body).unwrap();
            assert_eq!(problem["type"], "urn:mtsp:problem:unauthorized");
            assert_eq!(problem["status"], 401);
        }
    }

    #[tokio::test]
    async fn without_keys_or_off_the_guarded_routes_the_caller_is_anonymous() {
        let open = app(None);
        assert_eq!(
            call(&open, "/v1/whoami", None).await,
            (StatusCode::OK, None, "owner=".into())
        );
        assert_eq!(
            call(&open, "/v1/whoami", Some("Bearer whatever")).await.0,
            StatusCode::OK
        );
        let guarded = app(Some(keys()));
        assert_eq!(
            call(&guarded, "/open", None).await,
            (StatusCode::OK, None, "owner=".into())
        );
    }
}
