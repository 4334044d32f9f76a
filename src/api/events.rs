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
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures::Stream;
use tokio::sync::watch;

use super::error::ApiError;
use super::jobs::find;
use super::AppState;
use crate::auth::Owner;
use crate::jobs::{JobId, Store};

pub async fn events(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let job = find(&state, &owner, &id).await?;
    let last = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .and_then(|s| s.trim().parse::<i64>().ok());
    let keep_alive = KeepAlive::new()
        .interval(state.limits.keep_alive)
        .text("keep-alive");
    let cursor = Cursor {
        store: state.jobs.store().clone(),
        id: job.id,
        changed: state.jobs.subscribe(job.id),
        closing: state.jobs.closing(),
        poll: state.jobs.settings().poll,
        seen: last,
        plans_seen: 0,
        pending: VecDeque::new(),
        done: false,
    };
    Ok(Sse::new(stream(cursor)).keep_alive(keep_alive))
}

/// Where a stream is. It reads the store, so it follows a job whichever replica runs it: woken
/// at once by this replica's writes, and by polling (`poll`) for the others'.
struct Cursor {
    store: Store,
    id: JobId,
    changed: watch::Receiver<u64>,
    /// Turns true at shutdown, once every run here was written: the stream ends, and the
    /// client reconnects (to another replica) with `Last-Event-ID`.
    closing: watch::Receiver<bool>,
    poll: Duration,
    /// The last progress id sent; `None` before the first look (then only the latest is sent).
    seen: Option<i64>,
    /// The number of the last plan sent (plans count from 1).
    plans_seen: i64,
    pending: VecDeque<Event>,
    done: bool,
}

fn event(name: &str, id: i64, data: &str) -> Event {
    Event::default().event(name).id(id.to_string()).data(data)
}

/// The events of the job after `seen`, ending with `done`.
fn stream(cursor: Cursor) -> impl Stream<Item = Result<Event, Infallible>> {
    futures::stream::unfold(cursor, |mut c| async move {
        loop {
            if let Some(e) = c.pending.pop_front() {
                return Some((Ok(e), c));
            }
            if c.done {
                return None;
            }
            c.changed.borrow_and_update();
            let closing = *c.closing.borrow_and_update();
            let tail = match c.store.events_after(c.id, c.seen, c.plans_seen).await {
                Ok(tail) => tail,
                Err(e) => {
                    tracing::warn!(id = %c.id, error = %e, "reading a job's events");
                    return None;
                }
            };
            if tail.gone {
                return None;
            }
            // The plan first: a new or resumed subscriber draws the latest plan at once, before
            // the progress it replays.
            if let Some((number, plan)) = tail.plan {
                c.plans_seen = number;
                c.pending
                    .push_back(Event::default().event("plan").data(plan));
            }
            let mut seen = c.seen.unwrap_or(0);
            for (id, p) in &tail.progress {
                seen = seen.max(*id);
                c.pending.push_back(event("progress", *id, p));
            }
            c.seen = Some(seen);
            if let Some((id, view)) = tail.done {
                let data = serde_json::to_string(&view).unwrap_or_else(|_| "{}".into());
                c.pending.push_back(event("done", id, &data));
                c.done = true;
            }
            if !c.pending.is_empty() {
                continue;
            }
            if closing {
                return Some((
                    Ok(Event::default().retry(Duration::from_secs(1))),
                    Cursor { done: true, ..c },
                ));
            }
            tokio::select! {
                _ = c.changed.changed() => {}
                _ = c.closing.changed() => {}
                _ = tokio::time::sleep(c.poll) => {}
            }
        }
    })
}
