//! `GET /v1/jobs/{id}/events`: the job's progress as server-sent events.
//!
//! One `progress` event per report, with increasing ids; a client that reconnects with
//! `Last-Event-ID` gets the events after it that the job still holds. A new subscriber first
//! gets the latest state. Between them come `plan` events, the latest plan snapshot whenever it
//! changes; every subscriber, new or resumed, gets the latest one first, before any progress.
//! Plans carry no id, so that `Last-Event-ID` keeps naming a progress event. The stream ends
//! with one `done` event carrying the job.

use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures::Stream;
use tokio::sync::watch;

use super::error::ApiError;
use super::jobs::find;
use super::AppState;
use crate::jobs::Job;

pub async fn events(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let job = find(&state, &id)?;
    let last = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .and_then(|s| s.trim().parse::<u64>().ok());
    let keep_alive = KeepAlive::new()
        .interval(state.limits.keep_alive)
        .text("keep-alive");
    Ok(Sse::new(stream(job, last)).keep_alive(keep_alive))
}

struct Cursor {
    rx: watch::Receiver<u64>,
    job: Arc<Job>,
    /// The last progress id sent; `None` before the first look (then only the latest is sent).
    seen: Option<u64>,
    /// The number of the last plan sent (plans count from 1).
    plans_seen: u64,
    pending: VecDeque<Event>,
    done: bool,
}

fn json_event(name: &str, id: u64, data: &impl serde::Serialize) -> Event {
    let event = Event::default().event(name).id(id.to_string());
    match serde_json::to_string(data) {
        Ok(s) => event.data(s),
        Err(_) => event.data("{}"),
    }
}

/// The events of `job` after `last`, ending with `done`.
pub fn stream(job: Arc<Job>, last: Option<u64>) -> impl Stream<Item = Result<Event, Infallible>> {
    let cursor = Cursor {
        rx: job.subscribe(),
        job,
        seen: last,
        plans_seen: 0,
        pending: VecDeque::new(),
        done: false,
    };
    futures::stream::unfold(cursor, |mut c| async move {
        loop {
            if let Some(e) = c.pending.pop_front() {
                return Some((Ok(e), c));
            }
            if c.done {
                return None;
            }
            c.rx.borrow_and_update();
            let new = c.job.events_after(c.seen);
            // The plan first: a new or resumed subscriber draws the latest plan at once, before
            // the progress it replays.
            if let Some((number, plan)) = new.plan.filter(|(n, _)| *n > c.plans_seen) {
                c.plans_seen = number;
                c.pending
                    .push_back(Event::default().event("plan").data(&*plan));
            }
            let mut seen = c.seen.unwrap_or(0);
            for (id, p) in &new.progress {
                seen = seen.max(*id);
                c.pending.push_back(json_event("progress", *id, p));
            }
            c.seen = Some(seen);
            if let Some((id, view)) = new.done {
                c.pending.push_back(json_event("done", id, &view));
                c.done = true;
            }
            if c.pending.is_empty() && c.rx.changed().await.is_err() {
                return None;
            }
        }
    })
}
