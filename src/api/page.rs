//! `GET /`: one self-contained page (inline CSS and script, nothing fetched from elsewhere, no
//! build step) that submits problems and watches them solve through the public API.

use axum::response::Html;

const PAGE: &str = include_str!("page/index.html");

pub async fn index() -> Html<&'static str> {
    Html(PAGE)
}
