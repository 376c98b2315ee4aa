//! `GET /api/runs/{id}/events`: Server-Sent Events of one run. First a `status` event with
//! where the run stands, then `progress` events (at most a few per second, set by the runner)
//! and a `status` event at every change. A client too slow to keep up gets a `lagged` event
//! saying how many it missed, and the stream goes on. The stream ends after a status that
//! ends training (stopped, finished, failed, interrupted), or when the server shuts down.

use std::convert::Infallible;

use axum::extract::{Path, State};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream};
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::{broadcast, watch};

use crate::error::ApiResult;
use crate::events::RunEvent;
use crate::names::checked;
use crate::state::AppState;

fn sse(event: &RunEvent) -> Event {
    Event::default().event(event.name()).data(event.data())
}

fn ends_stream(event: &RunEvent) -> bool {
    matches!(event, RunEvent::Status { status, .. } if !status.is_active())
}

/// The event stream.
#[utoipa::path(get, path = "/api/runs/{id}/events", tag = "runs",
    summary = "Server-Sent Events: `status` first and at every change, `progress` at a bounded rate, `lagged` when a slow client missed some. Ends after a status that ends training.",
    params(crate::routes::runs::RunId),
    responses(
        (status = 200, description = "An event stream", content_type = "text/event-stream", body = String),
        (status = 400, description = "The id is not a valid id", body = crate::error::ErrorBody),
        (status = 404, description = "No run with that id", body = crate::error::ErrorBody)))]
pub async fn stream(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Sse<impl Stream<Item = Result<Event, Infallible>>>> {
    let id = checked("id", &id)?;
    let (run, receiver) = state.runner.subscribe(id)?;
    let first = RunEvent::Status {
        status: run.status,
        step: run.step,
        error: run.error,
    };
    let events = broadcast_stream(first, receiver, state.shutdown.clone(), sse, ends_stream);
    Ok(Sse::new(events).keep_alive(KeepAlive::default()))
}

/// A broadcast channel as Server-Sent Events, the one mechanism of every stream of the API:
/// `first` (where things stand now), then each event as `to_sse` writes it, and a `lagged`
/// event with the count when this follower fell behind the channel. It ends after an event
/// that `ends` accepts (`first` included), when the channel closes, or at shutdown.
pub fn broadcast_stream<E: Clone + Send + 'static>(
    first: E,
    receiver: broadcast::Receiver<E>,
    shutdown: watch::Receiver<bool>,
    to_sse: fn(&E) -> Event,
    ends: fn(&E) -> bool,
) -> impl Stream<Item = Result<Event, Infallible>> {
    // State: (receiver, the first event still to send, stream over, shutdown).
    stream::unfold(
        (receiver, Some(first), false, shutdown),
        move |(mut receiver, first, over, mut shutdown)| async move {
            if let Some(first) = first {
                let over = ends(&first);
                return Some((Ok(to_sse(&first)), (receiver, None, over, shutdown)));
            }
            if over || *shutdown.borrow() {
                return None;
            }
            let next = tokio::select! {
                next = receiver.recv() => next,
                _ = shutdown.changed() => return None,
            };
            match next {
                Ok(event) => {
                    let over = ends(&event);
                    Some((Ok(to_sse(&event)), (receiver, None, over, shutdown)))
                }
                Err(RecvError::Lagged(missed)) => {
                    let event = Event::default()
                        .event("lagged")
                        .data(serde_json::json!({ "missed": missed }).to_string());
                    Some((Ok(event), (receiver, None, false, shutdown)))
                }
                Err(RecvError::Closed) => None,
            }
        },
    )
}
