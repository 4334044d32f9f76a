//! `GET /`: one self-contained page (inline CSS and script, nothing fetched from elsewhere, no
//! build step) that submits problems and watches them solve through the public API; and its
//! icon, so that a browser's icon request gets an answer rather than a 404 on every load.

use axum::http::header;
use axum::response::{Html, IntoResponse};

const PAGE: &str = include_str!("page/index.html");
const FAVICON: &str = include_str!("page/favicon.svg");

pub async fn index() -> Html<&'static str> {
    Html(PAGE)
}

/// `GET /favicon.svg`: a triangle of three routes, the page's icon.
pub async fn favicon() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "image/svg+xml"),
            (header::CACHE_CONTROL, "public, max-age=86400"),
        ],
        FAVICON,
    )
}
