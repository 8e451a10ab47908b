//! The robot process's side: the calls of the other processes run on the real
//! functional layer.
//!
//! Each [`ToRobot::Call`] becomes a tokio task running the generated `dispatch` on the
//! [`FunctionalLayer`] inside a publishing relay ([`with_publish_relay`]) that sends
//! every publication back to the caller, followed by the answer; the publications and
//! the answer travel on one key from one task, so they arrive in order. A cancel aborts
//! the task (the action's future is dropped, as in one process). A caller whose
//! liveliness token goes away has all its calls aborted and its recipes forgotten.
//! The recipes the callers report running are noted on the [`Rover`], so the mission's
//! active strategy sees every process's agents.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use tokio::sync::mpsc;
use tokio::task::AbortHandle;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use super::wire::{self, Keys, ToCaller, ToRobot, WireCounters};
use crate::agents::spec::dispatch;
use crate::agents::{FunctionalLayer, RecipeLog, Rover, with_publish_relay};

/// A call in flight, by caller and call id.
type CallKey = (String, u64);

/// Serves the other processes' action calls until dropped.
pub struct ActionServer {
    inner: Arc<Inner>,
    _declared: Vec<Box<dyn Send>>,
    worker: tokio::task::JoinHandle<()>,
}

struct Inner {
    session: Session,
    keys: Keys,
    layer: FunctionalLayer,
    rover: Rover,
    calls: Mutex<BTreeMap<CallKey, AbortHandle>>,
    /// The callers' running recipes: (caller, their run) to the rover's run.
    recipes: Mutex<BTreeMap<CallKey, (String, u64)>>,
    counters: WireCounters,
}

/// What the subscriptions hand to the server's task.
enum Event {
    Message(ToRobot),
    CallerGone(String),
}

impl ActionServer {
    /// Serves the rover of `system` on `session`; runs the calls on `rover`'s layer.
    pub async fn start(
        session: &Session,
        system: &str,
        rover: &Rover,
    ) -> Result<Self, zenoh::Error> {
        let keys = Keys::new(system);
        let inner = Arc::new(Inner {
            session: session.clone(),
            keys: keys.clone(),
            layer: FunctionalLayer::new(rover.clone()),
            rover: rover.clone(),
            calls: Mutex::default(),
            recipes: Mutex::default(),
            counters: WireCounters::default(),
        });
        let (tx, mut rx) = mpsc::unbounded_channel();
        let calls_tx = tx.clone();
        let weak = Arc::downgrade(&inner);
        let calls = session
            .declare_subscriber(keys.robot())
            .callback(move |sample| {
                let Some(inner) = weak.upgrade() else { return };
                match wire::decode::<ToRobot>(&sample.payload().to_bytes()) {
                    Ok(msg) => {
                        let _ = calls_tx.send(Event::Message(msg));
                    }
                    Err(e) => inner.counters.refused(&inner.keys.robot(), &e),
                }
            })
            .await?;
        let token_keys = keys.clone();
        let callers = session
            .liveliness()
            .declare_subscriber(keys.callers_alive())
            .callback(move |sample| {
                if sample.kind() == SampleKind::Delete
                    && let Some(caller) = token_keys.caller_of_token(sample.key_expr().as_str())
                {
                    let _ = tx.send(Event::CallerGone(caller.to_string()));
                }
            })
            .await?;
        let token = session
            .liveliness()
            .declare_token(keys.robot_alive())
            .await?;
        let worker = tokio::spawn({
            let inner = inner.clone();
            async move {
                while let Some(event) = rx.recv().await {
                    match event {
                        Event::Message(msg) => inner.handle(msg),
                        Event::CallerGone(caller) => inner.forget(&caller),
                    }
                }
            }
        });
        Ok(ActionServer {
            inner,
            _declared: vec![Box::new(calls), Box::new(callers), Box::new(token)],
            worker,
        })
    }

    /// Calls running now.
    pub fn calls_in_flight(&self) -> usize {
        self.inner.calls().len()
    }

    /// Messages refused or not sent so far.
    pub fn counters(&self) -> &WireCounters {
        &self.inner.counters
    }
}

impl Drop for ActionServer {
    fn drop(&mut self) {
        self.worker.abort();
        for (_, call) in std::mem::take(&mut *self.inner.calls()) {
            call.abort();
        }
    }
}

impl Inner {
    fn calls(&self) -> MutexGuard<'_, BTreeMap<CallKey, AbortHandle>> {
        self.calls.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn recipes(&self) -> MutexGuard<'_, BTreeMap<CallKey, (String, u64)>> {
        self.recipes.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn handle(self: &Arc<Self>, msg: ToRobot) {
        match msg {
            ToRobot::Call { caller, id, call } => {
                let inner = self.clone();
                let key = (caller.clone(), id);
                // Noted before the task can end and remove itself.
                let mut calls = self.calls();
                let task = tokio::spawn(async move {
                    let relay_to = inner.clone();
                    let relay_caller = caller.clone();
                    let relay = Arc::new(move |var: &str, value| {
                        relay_to.reply(
                            &relay_caller,
                            &ToCaller::Publish {
                                id,
                                var: var.to_string(),
                                value,
                            },
                        );
                    });
                    let result = with_publish_relay(relay, dispatch(&inner.layer, call)).await;
                    inner.calls().remove(&(caller.clone(), id));
                    inner.reply(&caller, &ToCaller::Done { id, result });
                });
                calls.insert(key, task.abort_handle());
            }
            ToRobot::Cancel { caller, id } => {
                if let Some(call) = self.calls().remove(&(caller, id)) {
                    call.abort();
                }
            }
            ToRobot::RecipeStarted {
                caller,
                agent,
                recipe,
                run,
            } => {
                let ours = self.rover.started(&agent, &recipe);
                self.recipes().insert((caller, run), (agent, ours));
            }
            ToRobot::RecipeEnded { caller, run, .. } => {
                if let Some((agent, ours)) = self.recipes().remove(&(caller, run)) {
                    self.rover.ended(&agent, ours);
                }
            }
        }
    }

    /// A caller went away: its calls stop, its recipes are no longer running.
    fn forget(&self, caller: &str) {
        let calls: Vec<AbortHandle> = {
            let mut calls = self.calls();
            let keys: Vec<CallKey> = calls.keys().filter(|(c, _)| c == caller).cloned().collect();
            keys.iter().filter_map(|k| calls.remove(k)).collect()
        };
        for call in calls {
            call.abort();
        }
        let runs: Vec<(String, u64)> = {
            let mut recipes = self.recipes();
            let keys: Vec<CallKey> = recipes
                .keys()
                .filter(|(c, _)| c == caller)
                .cloned()
                .collect();
            keys.iter().filter_map(|k| recipes.remove(k)).collect()
        };
        for (agent, ours) in runs {
            self.rover.ended(&agent, ours);
        }
        tracing::info!(target: "roar::rover::wire", caller, "caller gone: its calls stopped");
    }

    fn reply(&self, caller: &str, msg: &ToCaller) {
        let key = self.keys.caller(caller);
        let sent = wire::encode(msg)
            .map_err(|e| e.to_string())
            .and_then(|bytes| {
                self.session
                    .put(&key, bytes)
                    .wait()
                    .map_err(|e| e.to_string())
            });
        if let Err(e) = sent {
            self.counters.unsent(&key, &e);
        }
    }
}
