//! The agent actor: one tokio task per agent that owns its variables, its constraints
//! and the recipes running for them (docs/DESIGN.md, §3–§5).
//!
//! The loop handles one message at a time and never awaits anything but its inbox, its
//! recipes' messages and the completion of its own tasks, so pause, resume, abort and
//! negotiation are always answered. Everything that must wait (a recipe body, the
//! acknowledgements of a teardown, a negotiation walk, a peer's end) runs in a task the
//! agent owns and reports back: a recipe through [`RecipeMsg`] on a channel of the
//! agent's own, a helper task by ending with a [`Note`]. Neither is a [`Msg`]: what an
//! agent tells only itself is private to this module, and the transport, which carries
//! `Msg`s, cannot see it. The agent's tasks (recipe runs in `recipes`, helpers in
//! `helpers`) live in `JoinSet`s the agent owns, so when the agent's own task ends
//! (stopped, or its system dropped) every task it started ends with it.
//!
//! The state is split by role:
//!
//! - `served`: constraints this agent serves, each with its plan, current task and run
//!   (the logic layer, §3.1, and the execution layer, §3.2);
//! - `runs`: recipe runs, each with the constraints it sent in order (causality, §3.3),
//!   its assertions and its gate;
//! - `sent`: constraints this agent's recipes sent, with their last known state.
//!
//! A run ends in three stages: body, `end` block, teardown (every constraint it sent
//! released, and the releases acknowledged); only then is its outcome used, so a
//! constraint never outlives its recipe and a negotiation's "yes" means the blocking
//! constraint is gone.
//!
//! This file holds that state and the loop; the behaviour is one file per layer, each
//! one `impl Agent` block:
//!
//! - `peers.rs`: peers, subscriptions and variables, and the updates targets send;
//! - `logic.rs`: the logic layer: accepting a constraint, planning, monitoring;
//! - `execution.rs`: recipe choice and runs, and the causality of ensures;
//! - `sent.rs`: the constraints the agent's recipes send;
//! - `negotiation.rs`: negotiation on conflicts (§5).
//!
//! The layers import this file and never each other: they call each other's methods on
//! the one `Agent`, so no layer module imports another that imports it back.

mod execution;
mod logic;
mod negotiation;
mod peers;
mod sent;

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::future::Future;
use std::sync::Arc;

use tokio::sync::{mpsc, oneshot, watch};
use tokio::task::{AbortHandle, JoinSet};

use crate::constraint::{ConstraintId, ConstraintKind, LifeState};
use crate::context::Bindings;
use crate::context::{RecipeContext, RecipeMsg, RunId, View};
use crate::directory::Directory;
use crate::expr::{Expr, VarRef};
use crate::failure::{ErrorContext, Failure, ProvenanceStack};
use crate::mailbox::{AgentName, Inbox, Msg, Request};
use crate::model::{AgentModel, RecipeId, TaskId};
use crate::reasoner::{Reasoner, Step};
use crate::record::Event;

/// What a helper task of the agent reports as it ends: the agent's messages to itself.
enum Note {
    /// Every release of a run's teardown was acknowledged.
    TornDown { run: RunId },
    /// A negotiation walked up the provenance of `id`'s blocker; `switched`: someone
    /// gave it up.
    NegotiationDone { id: ConstraintId, switched: bool },
    /// A peer's inbox closed: it stopped, or its process went away.
    TargetDown { agent: AgentName },
}

/// A task of the plan being carried out, and what it has tried.
struct TaskExec {
    task: TaskId,
    /// The values of the task's parameters for this step (LANGUAGE.md §7.6).
    bindings: Bindings,
    context: ErrorContext,
    tried: BTreeSet<RecipeId>,
}

/// What a served constraint is doing when it is not paused or released.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Activity {
    /// Accepted, and decided once the values its goal reads arrive (a subscription has
    /// not answered yet). Recorded as pending.
    AwaitingValues,
    /// Being decided, planned or carried out.
    Pending,
    Holding,
    /// An ensure that stopped holding; being repaired.
    TemporarilyFailed,
    HoldingAgain,
}

impl Activity {
    fn life(self) -> LifeState {
        match self {
            Activity::AwaitingValues | Activity::Pending => LifeState::Pending,
            Activity::Holding => LifeState::Holding,
            Activity::TemporarilyFailed => LifeState::TemporarilyFailed,
            Activity::HoldingAgain => LifeState::HoldingAgain,
        }
    }
}

/// Where a served constraint is in its life cycle (docs/DESIGN.md, §3.1). A constraint
/// that succeeds or fails leaves the table at once, so those states are not here.
enum Standing {
    Active(Activity),
    /// Paused by its requester; resumes to the activity it had.
    Paused(Activity),
    /// Released; its run is being torn down, and `acks` wait for the end.
    Releasing {
        acks: Vec<oneshot::Sender<()>>,
    },
}

impl Standing {
    /// The state recorded and reported.
    fn life(&self) -> LifeState {
        match self {
            Standing::Active(a) => a.life(),
            Standing::Paused(_) => LifeState::Paused,
            Standing::Releasing { .. } => LifeState::Released,
        }
    }

    /// The activity, paused or not; `None` once released.
    fn activity(&self) -> Option<Activity> {
        match self {
            Standing::Active(a) | Standing::Paused(a) => Some(*a),
            Standing::Releasing { .. } => None,
        }
    }

    /// The same standing (paused or not) with another activity.
    fn set_activity(&mut self, to: Activity) {
        if let Standing::Active(a) | Standing::Paused(a) = self {
            *a = to;
        }
    }

    fn is_releasing(&self) -> bool {
        matches!(self, Standing::Releasing { .. })
    }
}

struct Served {
    req: Request,
    /// The variables the goal reads: only a change of one of them can change its truth.
    reads: Vec<VarRef>,
    standing: Standing,
    excluded: BTreeSet<TaskId>,
    failures: Vec<Failure>,
    plan: VecDeque<Step>,
    exec: Option<TaskExec>,
    run: Option<RunId>,
    /// Agents this constraint gave up constraining in a negotiation that re-planned it
    /// (§5): no recipe chosen for it from then on constrains them.
    avoid: BTreeSet<String>,
}

/// Why a run is being ended before its body finished on its own.
enum Cancel {
    Released,
    Failed(Failure),
    Switch {
        to: RecipeId,
        reply: oneshot::Sender<Option<String>>,
    },
    /// A negotiation's other plan: run `steps` instead of the task given up, and
    /// constrain `avoid` no more.
    Replan {
        steps: Vec<Step>,
        avoid: String,
        reply: oneshot::Sender<Option<String>>,
    },
}

impl Cancel {
    /// A negotiation's switch, which a stronger reason to cancel overrides.
    fn is_switch(&self) -> bool {
        matches!(self, Cancel::Switch { .. } | Cancel::Replan { .. })
    }

    /// Tells the asker of an overridden switch that it did not happen.
    fn refuse(self) {
        if let Cancel::Switch { reply, .. } | Cancel::Replan { reply, .. } = self {
            let _ = reply.send(None);
        }
    }
}

/// Whether work is held back by a pause: the requester's pause of the constraint a run
/// serves, or this agent's pause of a constraint it sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Suspension {
    Running,
    Paused,
}

/// Where a run is on its way to its outcome.
enum Stage {
    /// The body runs; aborting it cancels the body.
    Body { abort: AbortHandle },
    /// The `end` block runs (never aborted), after the body ended with `outcome`.
    End { outcome: Result<(), Failure> },
    /// Everything the run sent is being released; its outcome is used once that is
    /// acknowledged.
    Teardown { outcome: Result<(), Failure> },
}

struct Run {
    recipe: RecipeId,
    task: TaskId,
    serving: ConstraintId,
    context: ErrorContext,
    ctx: RecipeContext,
    gate: watch::Sender<bool>,
    sent: Vec<ConstraintId>,
    /// The provenance of what the run sends: one stack for all of it.
    provenance: ProvenanceStack,
    asserts: Vec<(ConstraintId, Expr)>,
    /// Ensures it sent that are temporarily failed: what follows each waits (§3.3).
    paused_by: BTreeSet<ConstraintId>,
    /// Whether the requester of the constraint served paused it.
    requested: Suspension,
    stage: Stage,
    cancel: Option<Cancel>,
}

/// How far a constraint this agent sent has been answered.
enum Answer {
    /// Not yet: the recipe that sent it waits on `waiter`.
    Awaited {
        waiter: oneshot::Sender<Result<ConstraintId, Failure>>,
        negotiation: Negotiation,
    },
    /// An ensure that held: from now on the target's updates pause and resume what
    /// follows it in its run (§3.3).
    Held,
}

/// A conflict is negotiated once per constraint sent (§5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Negotiation {
    NotTried,
    Tried,
}

struct Sent {
    target: AgentName,
    kind: ConstraintKind,
    goal: Arc<Expr>,
    run: RunId,
    answer: Answer,
    /// Whether this agent paused it at its target.
    suspension: Suspension,
    provenance: ProvenanceStack,
    context: ErrorContext,
}

struct Agent {
    name: Arc<str>,
    model: Arc<AgentModel>,
    directory: Arc<Directory>,
    reasoner: Reasoner,
    /// This agent's own inbox, as its requests and subscriptions name it.
    inbox: Inbox,
    /// What its runs tell this loop: a sender for each run's context, and the
    /// receiver the loop reads. Opened with the first run, so that an agent that never
    /// runs a recipe (a resource agent) keeps no channel for it.
    to_self: Option<mpsc::UnboundedSender<RecipeMsg>>,
    from_recipes: Option<mpsc::UnboundedReceiver<RecipeMsg>>,
    view: Arc<watch::Sender<View>>,
    subscribers: BTreeMap<Arc<str>, Vec<Inbox>>,
    subscribed: BTreeSet<VarRef>,
    /// The other agents' variables its tasks and recipes read (`remote_reads`):
    /// subscribed to before it plans, so that it plans on their live values.
    model_reads: Arc<[VarRef]>,
    peers: BTreeMap<AgentName, Inbox>,
    served: BTreeMap<ConstraintId, Served>,
    runs: BTreeMap<RunId, Run>,
    sent: BTreeMap<ConstraintId, Sent>,
    recipes: JoinSet<Result<(), Failure>>,
    /// The run each task of `recipes` (a body or an `end` block) belongs to.
    stages: BTreeMap<tokio::task::Id, RunId>,
    helpers: JoinSet<Note>,
    /// Conflicts being negotiated, by the constraint they blocked.
    pending_conflicts: BTreeMap<ConstraintId, Failure>,
    last_run: RunId,
}

/// The actor of `model`: its inbox, and the loop to run. The caller owns the loop's
/// task (`System::spawn`): when it ends, the agent's own tasks end with it.
pub(crate) fn prepare(
    model: AgentModel,
    directory: Arc<Directory>,
) -> (Inbox, impl Future<Output = ()> + Send + 'static) {
    let (inbox, rx, agent) = build(model, directory);
    (inbox, agent.run(rx))
}

/// [`prepare`], with the agent's messages passed through `faults` on their way from
/// its inbox to its loop (`crate::faults`), in the agent's own task.
pub(crate) fn prepare_with_message_faults(
    model: AgentModel,
    directory: Arc<Directory>,
    faults: Box<dyn crate::faults::MessageFaults>,
) -> (Inbox, impl Future<Output = ()> + Send + 'static) {
    let (inbox, rx, agent) = build(model, directory);
    let (tx, delivered) = mpsc::unbounded_channel();
    let name = agent.name.clone();
    let actor = async move {
        tokio::join!(
            crate::faults::forward(name, rx, tx, faults),
            agent.run(delivered)
        );
    };
    (inbox, actor)
}

/// An agent ready to run, its inbox, and the receiver of that inbox.
fn build(
    model: AgentModel,
    directory: Arc<Directory>,
) -> (Inbox, mpsc::UnboundedReceiver<Msg>, Agent) {
    let name = model.name.clone();
    let (inbox, rx) = Inbox::open(AgentName::from(name.clone()));
    let view: View = model
        .variables
        .iter()
        .map(|v| {
            (
                VarRef {
                    agent: name.clone(),
                    var: v.name.clone(),
                },
                v.initial.clone(),
            )
        })
        .collect();
    let reasoner = Reasoner::new(&model, &directory.domain);
    let model_reads = model.remote_reads().into();
    let agent = Agent {
        name,
        model: Arc::new(model),
        directory,
        reasoner,
        inbox: inbox.clone(),
        to_self: None,
        from_recipes: None,
        view: Arc::new(watch::Sender::new(view)),
        subscribers: BTreeMap::new(),
        subscribed: BTreeSet::new(),
        model_reads,
        peers: BTreeMap::new(),
        served: BTreeMap::new(),
        runs: BTreeMap::new(),
        sent: BTreeMap::new(),
        recipes: JoinSet::new(),
        stages: BTreeMap::new(),
        helpers: JoinSet::new(),
        pending_conflicts: BTreeMap::new(),
        last_run: RunId::NONE,
    };
    (inbox, rx, agent)
}

impl Agent {
    /// Runs until the task is aborted: the agent holds a sender of both its channels,
    /// so neither ever closes under it.
    async fn run(mut self, mut inbox: mpsc::UnboundedReceiver<Msg>) {
        loop {
            tokio::select! {
                biased;
                Some(done) = self.recipes.join_next_with_id(), if !self.recipes.is_empty() => {
                    self.on_task_done(done);
                }
                Some(msg) = next_recipe_msg(&mut self.from_recipes), if self.recipes_may_speak() => {
                    self.on_recipe_msg(msg);
                }
                Some(note) = self.helpers.join_next(), if !self.helpers.is_empty() => match note {
                    Ok(note) => {
                        if let Note::TargetDown { .. } = note {
                            // What a peer said before it went is heard before its going.
                            while let Ok(msg) = inbox.try_recv() {
                                self.handle(msg);
                            }
                        }
                        self.on_note(note);
                    }
                    Err(e) => tracing::error!(
                        target: "roar::agent", agent = %self.name, error = %e, "helper task failed"
                    ),
                },
                msg = inbox.recv() => match msg {
                    Some(msg) => self.handle(msg),
                    None => return,
                },
            }
        }
    }

    /// Whether a recipe context may have something to say: one is alive (the loop
    /// holds a sender of its own, hence `> 1`), or what the last one said is still
    /// queued. The count is read first: a context sends before it is dropped, so
    /// once it is seen gone its messages are seen queued. An agent with no run does
    /// not poll the channel, which keeps its wake-ups (a make answered at once) as
    /// cheap as with one channel.
    fn recipes_may_speak(&self) -> bool {
        let Some(to_self) = &self.to_self else {
            return false;
        };
        to_self.strong_count() > 1 || self.from_recipes.as_ref().is_some_and(|rx| !rx.is_empty())
    }

    /// The sender a new run's context gets, the channel opened on the first run.
    fn recipe_sender(&mut self) -> mpsc::UnboundedSender<RecipeMsg> {
        match &self.to_self {
            Some(tx) => tx.clone(),
            None => {
                let (tx, rx) = mpsc::unbounded_channel();
                self.to_self = Some(tx.clone());
                self.from_recipes = Some(rx);
                tx
            }
        }
    }

    fn record(&self, event: Event) {
        self.directory.recorder.record_as(&self.name, event);
    }

    fn handle(&mut self, msg: Msg) {
        match msg {
            Msg::Constrain(req) => self.on_constrain(req),
            Msg::Probe(probe) => self.on_probe(probe),
            Msg::Release { id, ack } => self.on_release(id, ack),
            Msg::Pause { id } => self.on_pause(id),
            Msg::Resume { id } => self.on_resume(id),
            Msg::Update { id, update } => self.on_update(id, update),
            Msg::Subscribe { var, subscriber } => self.on_subscribe(var, subscriber),
            Msg::VarChanged { var, value } => self.on_var_changed(var, value),
            Msg::Negotiate {
                serving,
                avoid,
                blocked,
                reply,
            } => self.on_negotiate(serving, &avoid, blocked, reply),
            Msg::Live { reply } => {
                let _ = reply.send(self.live());
            }
            Msg::Read { var, reply } => self.on_read(var, reply),
        }
    }

    fn on_recipe_msg(&mut self, msg: RecipeMsg) {
        match msg {
            RecipeMsg::Post {
                run,
                id,
                kind,
                goal,
                reply,
            } => self.post(run, id, kind, goal, reply),
            RecipeMsg::Abort { run, id } => self.abort_sent(run, id),
            RecipeMsg::Assert { run, id, cond } => self.on_assert(run, id, cond),
            RecipeMsg::Watch { vars } => {
                self.subscribe(&vars);
            }
            RecipeMsg::Changed { var } => self.changed(&var),
        }
    }

    fn on_note(&mut self, note: Note) {
        match note {
            Note::TornDown { run } => self.on_torn_down(run),
            Note::NegotiationDone { id, switched } => self.on_negotiation_done(id, switched),
            Note::TargetDown { agent } => self.on_target_down(agent),
        }
    }
}

/// The next message of the agent's runs (`None` before its first run; the loop polls
/// it only when `Agent::recipes_may_speak`).
async fn next_recipe_msg(rx: &mut Option<mpsc::UnboundedReceiver<RecipeMsg>>) -> Option<RecipeMsg> {
    match rx {
        Some(rx) => rx.recv().await,
        None => None,
    }
}
