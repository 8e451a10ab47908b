//! The HTTP server: the page, its live events and the state as JSON.
//!
//! Shape. One task reads the feed into the [`MonitorState`] and publishes a snapshot
//! on a `watch` channel at most every [`MonitorOptions::publish_every`]: a burst of
//! records costs one snapshot, and a slow page skips the states it had no time for
//! instead of queueing them. Each page's event stream (server-sent events, `GET
//! /events`) sends the latest snapshot and then each new one; `GET /state` returns it
//! once. When the feed ends the last snapshot says so (`live: false`) and every event
//! stream ends after it. The server is axum on the caller's tokio runtime; its tasks
//! end when the [`MonitorServer`] is dropped.
//!
//! Access: the monitor shows everything a system decides, so it binds loopback only
//! unless [`MonitorOptions::allow_remote`] is set.

use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::State;
use axum::http::header;
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{Html, IntoResponse};
use axum::routing::get;
use futures_util::Stream;
use tokio::sync::watch;
use tokio::task::JoinSet;

use crate::feed::Feed;
use crate::state::{MonitorState, Snapshot};

/// The page: HTML, CSS and script in one file, embedded in the binary (no network
/// needed to show it).
pub const PAGE: &str = include_str!("page.html");

/// How a monitor serves.
#[derive(Clone, Debug)]
pub struct MonitorOptions {
    /// Accept a non-loopback address (other machines then see the system's state).
    pub allow_remote: bool,
    /// The least time between two snapshots sent to the pages, on tokio's clock.
    pub publish_every: Duration,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        MonitorOptions {
            allow_remote: false,
            publish_every: Duration::from_millis(100),
        }
    }
}

/// Why a monitor could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(
        "the monitor binds loopback only: {0} is reachable from other machines \
         (allow remote access explicitly to serve it there)"
    )]
    RemoteRefused(SocketAddr),
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
}

/// A running monitor; dropping it stops it.
pub struct MonitorServer {
    addr: SocketAddr,
    tasks: JoinSet<()>,
    state: watch::Receiver<Published>,
}

impl MonitorServer {
    /// The address it listens on (the port chosen when port 0 was asked).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Waits until the feed has ended and the last snapshot was published.
    pub async fn feed_ended(&mut self) {
        let _ = self.state.wait_for(|p| !p.snapshot.live).await;
    }

    /// Stops serving (as dropping it does).
    pub fn stop(mut self) {
        self.tasks.abort_all();
    }
}

/// What the pages are sent: the snapshot and its JSON.
#[derive(Clone)]
struct Published {
    snapshot: Arc<Snapshot>,
    json: Arc<str>,
}

impl Published {
    fn of(snapshot: Snapshot) -> Published {
        // A snapshot is plain data: serialising it cannot fail.
        let json = serde_json::to_string(&snapshot).unwrap_or_default();
        Published {
            snapshot: Arc::new(snapshot),
            json: json.into(),
        }
    }
}

#[derive(Clone)]
struct Shared {
    state: watch::Receiver<Published>,
    clients: Arc<AtomicUsize>,
}

/// Serves the monitor of `feed` on `addr` (port 0: any free port), on the current
/// tokio runtime. Refuses a non-loopback address unless `options.allow_remote`.
pub async fn serve(
    addr: SocketAddr,
    feed: Feed,
    options: MonitorOptions,
) -> Result<MonitorServer, ServeError> {
    if !addr.ip().is_loopback() && !options.allow_remote {
        return Err(ServeError::RemoteRefused(addr));
    }
    let bind = |source| ServeError::Bind { addr, source };
    let listener = tokio::net::TcpListener::bind(addr).await.map_err(bind)?;
    let local = listener.local_addr().map_err(bind)?;

    let clients = Arc::new(AtomicUsize::new(0));
    let mut state = MonitorState::new(feed.description.clone());
    let (publish, published) = watch::channel(Published::of(state.snapshot(0)));
    let mut tasks = JoinSet::new();
    tasks.spawn(follow(feed, state, publish, clients.clone(), options));
    let shared = Shared {
        state: published.clone(),
        clients,
    };
    let app = Router::new()
        .route("/", get(page))
        .route("/state", get(state_json))
        .route("/events", get(events))
        .with_state(shared);
    tasks.spawn(async move {
        if let Err(e) = axum::serve(listener, app).await {
            tracing::warn!(target: "roar::monitor", "the monitor stopped serving: {e}");
        }
    });
    tracing::info!(target: "roar::monitor", "monitor on http://{local}/");
    Ok(MonitorServer {
        addr: local,
        tasks,
        state: published,
    })
}

/// Reads the feed into the state and publishes snapshots until the feed ends: at
/// most one per `publish_every`, when records came or the number of pages changed.
async fn follow(
    mut feed: Feed,
    mut state: MonitorState,
    publish: watch::Sender<Published>,
    clients: Arc<AtomicUsize>,
    options: MonitorOptions,
) {
    let mut tick = tokio::time::interval(options.publish_every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut dirty = false;
    let mut seen_clients = 0;
    loop {
        tokio::select! {
            batch = feed.records.recv() => match batch {
                Some(batch) => {
                    state.apply(batch);
                    dirty = true;
                }
                None => break,
            },
            _ = tick.tick() => {
                let now = clients.load(Ordering::Relaxed);
                if dirty || now != seen_clients {
                    publish.send_replace(Published::of(state.snapshot(now)));
                    dirty = false;
                    seen_clients = now;
                }
            }
        }
    }
    state.end();
    let now = clients.load(Ordering::Relaxed);
    publish.send_replace(Published::of(state.snapshot(now)));
}

async fn page() -> impl IntoResponse {
    ([(header::CACHE_CONTROL, "no-store")], Html(PAGE))
}

async fn state_json(State(shared): State<Shared>) -> impl IntoResponse {
    let json = shared.state.borrow().json.clone();
    (
        [(header::CONTENT_TYPE, "application/json")],
        json.to_string(),
    )
}

/// Counts a page following the events while it lives.
struct ClientGuard(Arc<AtomicUsize>);

impl Drop for ClientGuard {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

async fn events(
    State(shared): State<Shared>,
) -> Sse<impl Stream<Item = Result<SseEvent, Infallible>>> {
    shared.clients.fetch_add(1, Ordering::Relaxed);
    let guard = ClientGuard(shared.clients.clone());
    let mut rx = shared.state;
    rx.mark_changed();
    let stream =
        futures_util::stream::unfold((rx, guard, false), |(mut rx, guard, done)| async move {
            if done || rx.changed().await.is_err() {
                return None;
            }
            let published = rx.borrow_and_update().clone();
            let ended = !published.snapshot.live;
            let event = SseEvent::default().event("state").data(&*published.json);
            Some((Ok(event), (rx, guard, ended)))
        });
    Sse::new(stream).keep_alive(KeepAlive::default())
}
