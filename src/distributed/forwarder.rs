//! The agent process's side: actions forwarded to the robot process.
//!
//! One [`ZenohForwarder`] per process, shared by every agent there. A call gets an id,
//! goes to the robot as [`ToRobot::Call`], and its future then waits for that id's
//! messages: each [`ToCaller::Publish`] is applied with [`crate::agents::publish`],
//! which works because the future is polled inside the calling recipe's publishing
//! scope, exactly where the local action would have published; [`ToCaller::Done`] is
//! the answer. The call may last as long as its recipe: dropping the future (the recipe
//! ended, was aborted or cancelled) sends [`ToRobot::Cancel`]. When the robot's
//! liveliness token goes away, every pending call ends with a transport failure, so
//! nothing waits for an answer that cannot come.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use roar_runtime::Value;
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use tokio::sync::{mpsc, watch};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use super::wire::{self, Keys, ToCaller, ToRobot, WireCounters};
use crate::agents::{RecipeLog, publish};

/// How long a call waits for the robot process to be seen up, real time.
const ROBOT_PATIENCE: Duration = Duration::from_secs(5);

/// What a pending call receives: its publications, then its answer.
type Replies = mpsc::UnboundedSender<ToCaller>;

/// Forwards this process's action calls to the robot process. Cheap to clone.
#[derive(Clone)]
pub struct ZenohForwarder {
    inner: Arc<Inner>,
}

struct Inner {
    session: Session,
    keys: Keys,
    /// This process's name on the wire (its Zenoh id).
    caller: String,
    pending: Mutex<BTreeMap<u64, Replies>>,
    next_id: AtomicU64,
    robot_up: watch::Sender<bool>,
    counters: WireCounters,
    /// Keep the subscriptions and the token declared while the forwarder lives.
    _declared: Mutex<Vec<Box<dyn Send>>>,
}

impl ZenohForwarder {
    /// Declares this process as a caller on `session` for the rover of `system`.
    pub async fn open(session: &Session, system: &str) -> Result<Self, zenoh::Error> {
        let keys = Keys::new(system);
        let caller = session.zid().to_string();
        let inner = Arc::new(Inner {
            session: session.clone(),
            keys: keys.clone(),
            caller: caller.clone(),
            pending: Mutex::default(),
            next_id: AtomicU64::new(0),
            robot_up: watch::Sender::new(false),
            counters: WireCounters::default(),
            _declared: Mutex::default(),
        });
        let weak = Arc::downgrade(&inner);
        let replies = session
            .declare_subscriber(keys.caller(&caller))
            .callback(move |sample| {
                if let Some(inner) = weak.upgrade() {
                    inner.receive(&sample.payload().to_bytes());
                }
            })
            .await?;
        let weak = Arc::downgrade(&inner);
        let robot = session
            .liveliness()
            .declare_subscriber(keys.robot_alive())
            .history(true)
            .callback(move |sample| {
                if let Some(inner) = weak.upgrade() {
                    inner.robot_is(sample.kind() == SampleKind::Put);
                }
            })
            .await?;
        let token = session
            .liveliness()
            .declare_token(keys.caller_alive(&caller))
            .await?;
        inner.declared().extend([
            Box::new(replies) as Box<dyn Send>,
            Box::new(robot),
            Box::new(token),
        ]);
        Ok(ZenohForwarder { inner })
    }

    /// Whether the robot process is up, as its liveliness token says; follow it.
    pub fn robot_up(&self) -> watch::Receiver<bool> {
        self.inner.robot_up.subscribe()
    }

    /// Messages refused or not sent so far.
    pub fn counters(&self) -> &WireCounters {
        &self.inner.counters
    }

    /// The active recipes of this process's agents, told to the robot.
    pub fn recipe_log(&self) -> Arc<dyn RecipeLog> {
        Arc::new(RemoteRecipeLog {
            forwarder: self.clone(),
            next_run: AtomicU64::new(0),
        })
    }
}

impl Inner {
    fn declared(&self) -> MutexGuard<'_, Vec<Box<dyn Send>>> {
        self._declared
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    fn pending(&self) -> MutexGuard<'_, BTreeMap<u64, Replies>> {
        self.pending.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn receive(&self, bytes: &[u8]) {
        let key = self.keys.caller(&self.caller);
        match wire::decode::<ToCaller>(bytes) {
            Ok(msg) => {
                let id = match &msg {
                    ToCaller::Publish { id, .. } | ToCaller::Done { id, .. } => *id,
                };
                // A call already dropped has no one to tell: nothing to do.
                if let Some(replies) = self.pending().get(&id) {
                    let _ = replies.send(msg);
                }
            }
            Err(e) => self.counters.refused(&key, &e),
        }
    }

    /// The robot's token appeared (`true`) or went away: a robot gone ends every
    /// pending call (their channels close).
    fn robot_is(&self, up: bool) {
        self.robot_up.send_replace(up);
        if !up {
            self.pending().clear();
        }
    }

    /// Sends `msg` to the robot; a message that cannot be sent is counted and logged
    /// (the call it belongs to then ends by the robot's liveliness or its recipe).
    fn send(&self, msg: &ToRobot) -> bool {
        let key = self.keys.robot();
        let sent = wire::encode(msg)
            .map_err(|e| e.to_string())
            .and_then(|bytes| {
                self.session
                    .put(&key, bytes)
                    .wait()
                    .map_err(|e| e.to_string())
            });
        match sent {
            Ok(()) => true,
            Err(e) => {
                self.counters.unsent(&key, &e);
                false
            }
        }
    }
}

impl ActionForwarder for ZenohForwarder {
    async fn call(&self, call: ActionCall) -> Result<Value, ActionFailure> {
        let inner = &self.inner;
        // Right after start-up the robot's token may not have reached this process yet.
        let mut up = inner.robot_up.subscribe();
        if tokio::time::timeout(ROBOT_PATIENCE, up.wait_for(|up| *up))
            .await
            .is_err()
        {
            return Err(ActionFailure::Transport("the robot process is down".into()));
        }
        let id = inner.next_id.fetch_add(1, Ordering::Relaxed) + 1;
        let (tx, mut rx) = mpsc::unbounded_channel();
        inner.pending().insert(id, tx);
        let mut guard = PendingCall {
            inner: inner.clone(),
            id,
            answered: false,
        };
        let what = call.to_string();
        let sent = inner.send(&ToRobot::Call {
            caller: inner.caller.clone(),
            id,
            call,
        });
        if !sent {
            return Err(ActionFailure::Transport(format!(
                "{what} could not be sent"
            )));
        }
        while let Some(msg) = rx.recv().await {
            match msg {
                ToCaller::Publish { var, value, .. } => {
                    // Refused only when the calling agent is going down, which drops
                    // this future (and cancels the call) anyway.
                    let _ = publish(&var, value).await;
                }
                ToCaller::Done { result, .. } => {
                    guard.answered = true;
                    return result;
                }
            }
        }
        guard.answered = true;
        Err(ActionFailure::Transport(format!(
            "{what}: the robot process went down"
        )))
    }
}

/// A call in flight: dropped unanswered, it is cancelled on the robot.
struct PendingCall {
    inner: Arc<Inner>,
    id: u64,
    answered: bool,
}

impl Drop for PendingCall {
    fn drop(&mut self) {
        self.inner.pending().remove(&self.id);
        if !self.answered {
            self.inner.send(&ToRobot::Cancel {
                caller: self.inner.caller.clone(),
                id: self.id,
            });
        }
    }
}

/// Tells the robot which recipes this process's agents run (the mission's strategy).
struct RemoteRecipeLog {
    forwarder: ZenohForwarder,
    next_run: AtomicU64,
}

impl RecipeLog for RemoteRecipeLog {
    fn started(&self, agent: &str, recipe: &str) -> u64 {
        let run = self.next_run.fetch_add(1, Ordering::Relaxed) + 1;
        let inner = &self.forwarder.inner;
        inner.send(&ToRobot::RecipeStarted {
            caller: inner.caller.clone(),
            agent: agent.to_string(),
            recipe: recipe.to_string(),
            run,
        });
        run
    }

    fn ended(&self, agent: &str, run: u64) {
        let inner = &self.forwarder.inner;
        inner.send(&ToRobot::RecipeEnded {
            caller: inner.caller.clone(),
            agent: agent.to_string(),
            run,
        });
    }
}
