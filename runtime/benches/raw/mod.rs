//! The make's message patterns in raw tokio, the baselines of `request_reply`: shared
//! by the criterion bench (time) and `examples/round_trip_count.rs` (instructions).

use std::time::{Duration, Instant};

use tokio::sync::{mpsc, oneshot};

/// `n` request/replies to a task that answers at once; returns the time of the loop.
pub async fn request_reply(n: u64) -> Duration {
    let (tx, mut rx) = mpsc::unbounded_channel::<oneshot::Sender<u64>>();
    tokio::spawn(async move {
        while let Some(reply) = rx.recv().await {
            let _ = reply.send(1);
        }
    });
    let start = Instant::now();
    for _ in 0..n {
        let (otx, orx) = oneshot::channel();
        let _ = tx.send(otx);
        let _ = std::hint::black_box(orx.await);
    }
    start.elapsed()
}

enum RelayMsg {
    Ask(oneshot::Sender<u64>),
    Answered(u64),
}

/// `n` requests to a relay that asks a server and is answered on its own channel
/// before it replies: recipe, agent, target, agent. Returns the time of the loop.
pub async fn relay(n: u64) -> Duration {
    let (server, mut requests) = mpsc::unbounded_channel::<mpsc::UnboundedSender<RelayMsg>>();
    tokio::spawn(async move {
        while let Some(back) = requests.recv().await {
            let _ = back.send(RelayMsg::Answered(1));
        }
    });
    let (tx, mut inbox) = mpsc::unbounded_channel::<RelayMsg>();
    let me = tx.clone();
    tokio::spawn(async move {
        let mut waiting = None;
        while let Some(msg) = inbox.recv().await {
            match msg {
                RelayMsg::Ask(reply) => {
                    waiting = Some(reply);
                    let _ = server.send(me.clone());
                }
                RelayMsg::Answered(v) => {
                    if let Some(reply) = waiting.take() {
                        let _ = reply.send(v);
                    }
                }
            }
        }
    });
    let start = Instant::now();
    for _ in 0..n {
        let (otx, orx) = oneshot::channel();
        let _ = tx.send(RelayMsg::Ask(otx));
        let _ = std::hint::black_box(orx.await);
    }
    start.elapsed()
}
