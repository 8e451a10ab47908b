//! The agent actor: one tokio task per agent that owns its variables, its constraints
//! and the recipes running for them (docs/DESIGN.md, §3–§5).
//!
//! The loop handles one message at a time and never awaits anything but its inbox and
//! the completion of its recipe tasks, so pause, resume, abort and negotiation are
//! always answered. Everything that must wait (a recipe body, the acknowledgements of
//! a teardown, a negotiation walk) runs in a task of its own and reports back by
//! message. The state is split by role:
//!
//! - `served`: constraints this agent serves, each with its plan, current task and run
//!   (the logic layer, §3.1, and the execution layer, §3.2);
//! - `runs`: recipe runs, each with the constraints it sent in order (causality, §3.3),
//!   its assertions and its gate;
//! - `sent`: constraints this agent's recipes sent, with their last known state.
//!
//! A run ends in three phases: body, `end` block, teardown (every constraint it sent
//! released, and the releases acknowledged); only then is its outcome used, so a
//! constraint never outlives its recipe and a negotiation's "yes" means the blocking
//! constraint is gone.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use tokio::sync::{mpsc, oneshot, watch};
use tokio::task::{AbortHandle, JoinError, JoinSet};

use crate::constraint::{ConstraintId, ConstraintKind, LifeState, LiveConstraint, Update};
use crate::context::{ContextParts, RecipeContext};
use crate::expr::{Expr, Scope, VarRef};
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::model::{AgentModel, VarKind};
use crate::reasoner::{Reasoner, Step};
use crate::record::{Event, SentRecord};
use crate::system::Shared;
use crate::value::{EvalError, Value};

/// The values an agent sees: its own variables and the remote ones it subscribed to.
pub(crate) type View = BTreeMap<VarRef, Value>;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct RunId(u64);

/// Where to send an agent (or the mission) a message.
#[derive(Clone)]
pub(crate) struct Inbox {
    pub name: Arc<str>,
    pub tx: mpsc::UnboundedSender<Msg>,
}

impl Inbox {
    /// False when the receiver is gone.
    pub fn send(&self, msg: Msg) -> bool {
        self.tx.send(msg).is_ok()
    }
}

/// A constraint as its target receives it.
pub(crate) struct Request {
    pub id: ConstraintId,
    pub kind: ConstraintKind,
    /// Shared with the sender's record of the constraint and with the recorder.
    pub goal: Arc<Expr>,
    pub from: Inbox,
    /// Who asked, nearest first, up to the mission. Shared with the sender.
    pub provenance: ProvenanceStack,
    pub context: ErrorContext,
}

/// A make offered to its target by the recipe itself: answered `true` when the goal
/// already holds on the target's values (recorded as sent, pending and succeeded), or
/// `false`, and then nothing was created or recorded (see `RecipeContext::post`).
pub(crate) struct Probe {
    pub from: Arc<str>,
    pub sent: SentRecord,
    pub answer: oneshot::Sender<bool>,
}

pub(crate) enum Msg {
    Constrain(Request),
    Probe(Probe),
    Release {
        id: ConstraintId,
        ack: Option<oneshot::Sender<()>>,
    },
    Pause {
        id: ConstraintId,
    },
    Resume {
        id: ConstraintId,
    },
    /// From a target, about a constraint this agent sent.
    Update {
        id: ConstraintId,
        update: Update,
    },
    Subscribe {
        var: Arc<str>,
        subscriber: Inbox,
    },
    VarChanged {
        var: VarRef,
        value: Value,
    },
    /// Can you keep `serving` without constraining `avoid`? Answers the recipe switched
    /// to, after the switch.
    Negotiate {
        serving: ConstraintId,
        avoid: String,
        blocked: ConstraintId,
        reply: oneshot::Sender<Option<String>>,
    },
    Live {
        reply: oneshot::Sender<Vec<LiveConstraint>>,
    },
    Read {
        var: Arc<str>,
        reply: oneshot::Sender<Option<Value>>,
    },
    FromRecipe(RecipeMsg),
    TornDown {
        run: RunId,
    },
    NegotiationDone {
        id: ConstraintId,
        switched: bool,
    },
    TargetDown {
        agent: Arc<str>,
    },
    Stop,
}

pub(crate) enum RecipeMsg {
    Post {
        run: RunId,
        id: ConstraintId,
        kind: ConstraintKind,
        goal: Arc<Expr>,
        reply: oneshot::Sender<Result<ConstraintId, Failure>>,
    },
    Abort {
        run: RunId,
        id: ConstraintId,
    },
    Assert {
        run: RunId,
        id: ConstraintId,
        cond: Expr,
    },
    Watch {
        vars: Vec<VarRef>,
    },
    Changed {
        var: Arc<str>,
    },
}

/// A task of the plan being carried out, and what it has tried.
struct TaskExec {
    task: usize,
    context: ErrorContext,
    tried: BTreeSet<usize>,
}

struct Served {
    req: Request,
    /// The variables the goal reads: only a change of one of them can change its truth.
    reads: Vec<VarRef>,
    state: LifeState,
    /// The state to go back to on resume.
    before_pause: Option<LifeState>,
    excluded: BTreeSet<usize>,
    failures: Vec<Failure>,
    plan: VecDeque<Step>,
    exec: Option<TaskExec>,
    run: Option<RunId>,
    waiting_values: bool,
    release_acks: Vec<oneshot::Sender<()>>,
    releasing: bool,
    /// Agents this constraint gave up constraining in a negotiation that re-planned it
    /// (§5): no recipe chosen for it from then on constrains them.
    avoid: BTreeSet<String>,
}

enum Cancel {
    Released,
    Failed(Failure),
    Switch {
        to: usize,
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

#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Body,
    End,
    Teardown,
}

struct Run {
    recipe: usize,
    task: usize,
    serving: ConstraintId,
    context: ErrorContext,
    ctx: RecipeContext,
    gate: watch::Sender<bool>,
    sent: Vec<ConstraintId>,
    /// The provenance of what the run sends: one stack for all of it.
    provenance: ProvenanceStack,
    asserts: Vec<(ConstraintId, Expr)>,
    paused_by: BTreeSet<ConstraintId>,
    paused_above: bool,
    phase: Phase,
    abort: Option<AbortHandle>,
    cancel: Option<Cancel>,
    outcome: Option<Result<(), Failure>>,
}

struct Sent {
    target: Arc<str>,
    kind: ConstraintKind,
    goal: Arc<Expr>,
    run: RunId,
    state: LifeState,
    paused: bool,
    waiter: Option<oneshot::Sender<Result<ConstraintId, Failure>>>,
    negotiated: bool,
    provenance: ProvenanceStack,
    context: ErrorContext,
}

struct Agent {
    name: Arc<str>,
    model: Arc<AgentModel>,
    shared: Arc<Shared>,
    reasoner: Reasoner,
    inbox: Inbox,
    view: Arc<watch::Sender<View>>,
    subscribers: BTreeMap<Arc<str>, Vec<Inbox>>,
    subscribed: BTreeSet<VarRef>,
    peers: BTreeMap<Arc<str>, Inbox>,
    served: BTreeMap<ConstraintId, Served>,
    runs: BTreeMap<RunId, Run>,
    sent: BTreeMap<ConstraintId, Sent>,
    recipes: JoinSet<Result<(), Failure>>,
    phases: BTreeMap<tokio::task::Id, RunId>,
    /// Conflicts being negotiated, by the constraint they blocked.
    pending_conflicts: BTreeMap<ConstraintId, Failure>,
    next_run: u64,
}

/// Spawns the actor of `model`; returns its inbox.
pub(crate) fn start(model: AgentModel, shared: Arc<Shared>) -> Inbox {
    let (tx, rx) = mpsc::unbounded_channel();
    let name = model.name.clone();
    let inbox = Inbox {
        name: name.clone(),
        tx,
    };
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
    let reasoner = Reasoner::new(&model, &shared.domain);
    let agent = Agent {
        name,
        model: Arc::new(model),
        shared,
        reasoner,
        inbox: inbox.clone(),
        view: Arc::new(watch::Sender::new(view)),
        subscribers: BTreeMap::new(),
        subscribed: BTreeSet::new(),
        peers: BTreeMap::new(),
        served: BTreeMap::new(),
        runs: BTreeMap::new(),
        sent: BTreeMap::new(),
        recipes: JoinSet::new(),
        phases: BTreeMap::new(),
        pending_conflicts: BTreeMap::new(),
        next_run: 0,
    };
    tokio::spawn(agent.run(rx));
    inbox
}

/// The error context as recipe `Pre` reads it, over the agent's values.
struct PreScope<'a> {
    view: &'a View,
    context: &'a ErrorContext,
}

/// An agent's view restricted to its own variables.
struct OwnValues<'a> {
    agent: &'a str,
    view: &'a View,
}

impl Scope for OwnValues<'_> {
    fn value(&self, var: &VarRef) -> Option<&Value> {
        if *var.agent == *self.agent {
            self.view.get(var)
        } else {
            None
        }
    }
}

impl Scope for PreScope<'_> {
    fn value(&self, var: &VarRef) -> Option<&Value> {
        self.view.get(var)
    }
    fn failure_is(&self, error: Option<&str>) -> bool {
        self.context.failure_is(error)
    }
}

fn panic_message(e: JoinError) -> String {
    match e.try_into_panic() {
        Ok(payload) => payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "non-string panic payload".to_string()),
        Err(e) => e.to_string(),
    }
}

impl Agent {
    async fn run(mut self, mut rx: mpsc::UnboundedReceiver<Msg>) {
        loop {
            tokio::select! {
                biased;
                Some(done) = self.recipes.join_next_with_id(), if !self.recipes.is_empty() => {
                    self.on_task_done(done);
                }
                msg = rx.recv() => match msg {
                    None | Some(Msg::Stop) => break,
                    Some(msg) => self.handle(msg),
                },
            }
        }
        self.recipes.abort_all();
    }

    fn record(&self, event: Event) {
        self.shared.recorder.record_as(&self.name, event);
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
            Msg::VarChanged { var, value } => {
                self.view.send_modify(|v| {
                    v.insert(var.clone(), value);
                });
                self.monitor(Some(&var));
            }
            Msg::Negotiate {
                serving,
                avoid,
                blocked,
                reply,
            } => self.on_negotiate(serving, &avoid, blocked, reply),
            Msg::Live { reply } => {
                let _ = reply.send(self.live());
            }
            Msg::Read { var, reply } => {
                let key = VarRef {
                    agent: self.name.clone(),
                    var,
                };
                let visible = self
                    .model
                    .var_kind(&key.var)
                    .is_some_and(|k| k != VarKind::Private);
                let _ = reply.send(
                    visible
                        .then(|| self.view.borrow().get(&key).cloned())
                        .flatten(),
                );
            }
            Msg::FromRecipe(m) => self.on_recipe_msg(m),
            Msg::TornDown { run } => self.on_torn_down(run),
            Msg::NegotiationDone { id, switched } => self.on_negotiation_done(id, switched),
            Msg::TargetDown { agent } => self.on_target_down(agent),
            Msg::Stop => {}
        }
    }

    // ----- peers and subscriptions -------------------------------------------------

    fn peer(&mut self, agent: &Arc<str>) -> Option<Inbox> {
        if let Some(p) = self.peers.get(agent) {
            return Some(p.clone());
        }
        let inbox = self.shared.inbox(agent)?;
        self.peers.insert(agent.clone(), inbox.clone());
        if *agent != self.name {
            // An agent that disappears turns what depends on it into "agent down".
            let (watched, me, name) = (inbox.tx.clone(), self.inbox.clone(), agent.clone());
            tokio::spawn(async move {
                watched.closed().await;
                me.send(Msg::TargetDown { agent: name });
            });
        }
        Some(inbox)
    }

    /// Subscribes to the remote variables among `vars`; false if an agent is unknown.
    fn subscribe(&mut self, vars: &[VarRef]) -> bool {
        let mut ok = true;
        for var in vars {
            if var.agent == self.name || self.subscribed.contains(var) {
                continue;
            }
            match self.peer(&var.agent) {
                Some(p) => {
                    p.send(Msg::Subscribe {
                        var: var.var.clone(),
                        subscriber: self.inbox.clone(),
                    });
                    self.subscribed.insert(var.clone());
                }
                None => ok = false,
            }
        }
        ok
    }

    fn on_subscribe(&mut self, var: Arc<str>, subscriber: Inbox) {
        if !matches!(
            self.model.var_kind(&var),
            Some(VarKind::Readable | VarKind::Controllable)
        ) {
            return;
        }
        let key = VarRef {
            agent: self.name.clone(),
            var: var.clone(),
        };
        if let Some(value) = self.view.borrow().get(&key).cloned() {
            subscriber.send(Msg::VarChanged { var: key, value });
        }
        let subs = self.subscribers.entry(var).or_default();
        if !subs.iter().any(|s| s.name == subscriber.name) {
            subs.push(subscriber);
        }
    }

    /// Tells subscribers, then re-checks what depends on values.
    fn changed(&mut self, var: &Arc<str>) {
        let key = VarRef {
            agent: self.name.clone(),
            var: var.clone(),
        };
        let value = self.view.borrow().get(&key).cloned();
        if let Some(value) = value {
            self.record(Event::VariableSet {
                var: key.to_string(),
                value: value.to_string(),
            });
            if let Some(subs) = self.subscribers.get(var) {
                for s in subs {
                    s.send(Msg::VarChanged {
                        var: key.clone(),
                        value: value.clone(),
                    });
                }
            }
            self.monitor(Some(&key));
        }
    }

    fn set_own(&mut self, var: &VarRef, value: Value) {
        self.view.send_modify(|v| {
            v.insert(var.clone(), value);
        });
        self.changed(&var.var);
    }

    fn holds(&self, e: &Expr) -> Result<bool, EvalError> {
        e.holds(&*self.view.borrow(), &self.shared.domain)
    }

    // ----- the logic layer (§3.1) -------------------------------------------------

    /// A goal that holds on this agent's own values (§3.1 step 1): a make of it is
    /// answered at once, with nothing to watch, to subscribe to, or to keep. One walk
    /// of the term: a variable of another agent is not known here.
    fn holds_at_once(&self, goal: &Expr) -> bool {
        let own = OwnValues {
            agent: &self.name,
            view: &self.view.borrow(),
        };
        goal.holds(&own, &self.shared.domain) == Ok(true)
    }

    fn on_probe(&mut self, probe: Probe) {
        // A recipe cancelled meanwhile is not answered, nor its make recorded.
        if probe.answer.is_closed() || !self.holds_at_once(&probe.sent.goal) {
            let _ = probe.answer.send(false);
            return;
        }
        self.shared
            .recorder
            .record_answered_at_once(&probe.from, probe.sent);
        let _ = probe.answer.send(true);
    }

    fn on_constrain(&mut self, req: Request) {
        let id = req.id;
        if req.kind == ConstraintKind::Make && self.holds_at_once(&req.goal) {
            let transition = |state| Event::Transition {
                id,
                state,
                failure: None,
            };
            self.shared.recorder.record_all_as(
                &self.name,
                [
                    transition(LifeState::Pending),
                    transition(LifeState::Succeeded),
                ],
            );
            req.from.send(Msg::Update {
                id,
                update: Update::Succeeded,
            });
            return;
        }
        // Watch the requester too: if it disappears, what it asked for is released.
        self.peer(&req.from.name.clone());
        let reads = req.goal.reads();
        let unknown: Vec<String> = if self.subscribe(&reads) {
            Vec::new()
        } else {
            reads
                .iter()
                .filter(|r| self.shared.inbox(&r.agent).is_none())
                .map(|r| r.to_string())
                .collect()
        };
        self.served.insert(
            id,
            Served {
                req,
                reads,
                state: LifeState::Pending,
                before_pause: None,
                excluded: BTreeSet::new(),
                failures: Vec::new(),
                plan: VecDeque::new(),
                exec: None,
                run: None,
                waiting_values: false,
                release_acks: Vec::new(),
                releasing: false,
                avoid: BTreeSet::new(),
            },
        );
        self.record(Event::Transition {
            id,
            state: LifeState::Pending,
            failure: None,
        });
        if !unknown.is_empty() {
            return self.fail(
                id,
                FailureKind::Unsatisfiable {
                    reasons: vec![format!("unknown agent for {}", unknown.join(", "))],
                },
                Vec::new(),
            );
        }
        self.decide(id);
    }

    fn decide(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        let holds = self.holds(&s.req.goal);
        match holds {
            Err(EvalError::NotKnown(_)) => {
                // A subscription has not answered yet; `monitor` comes back here.
                if let Some(s) = self.served.get_mut(&id) {
                    s.waiting_values = true;
                }
                return;
            }
            Err(e) => {
                return self.fail(
                    id,
                    FailureKind::Unsatisfiable {
                        reasons: vec![e.to_string()],
                    },
                    Vec::new(),
                );
            }
            Ok(true) => return self.reached(id),
            Ok(false) => {}
        }
        let goal = s.req.goal.clone();
        let active: Vec<(ConstraintId, &Expr)> = self
            .served
            .iter()
            .filter(|(other, o)| **other != id && o.state.is_live() && !o.releasing)
            .map(|(other, o)| (*other, &*o.req.goal))
            .collect();
        let clash = self.reasoner.conflict(&goal, &active).and_then(|c| {
            let o = self.served.get(&c.with)?;
            Some((c.with, o.req.goal.to_string(), o.req.provenance.to_vec()))
        });
        if let Some((with, with_goal, provenance)) = clash {
            return self.fail(
                id,
                FailureKind::Conflict {
                    with,
                    with_goal,
                    provenance,
                },
                Vec::new(),
            );
        }
        self.replan(id);
    }

    fn replan(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        let view = self.view.borrow().clone();
        let mut excluded = s.excluded.clone();
        excluded.extend(unavoidable_tasks(&self.model, &s.avoid));
        let planned = self.reasoner.plan(&view, &s.req.goal, &excluded);
        match planned {
            Err(no) => {
                let causes = s.failures.clone();
                self.fail(
                    id,
                    FailureKind::Unsatisfiable {
                        reasons: no.reasons,
                    },
                    causes,
                )
            }
            Ok(steps) => {
                let names = steps.iter().map(|st| st.describe(&self.model)).collect();
                s.plan = steps.into();
                self.record(Event::Planned { id, steps: names });
                self.advance(id);
            }
        }
    }

    fn advance(&mut self, id: ConstraintId) {
        loop {
            let Some(s) = self.served.get_mut(&id) else {
                return;
            };
            if s.state == LifeState::Paused || s.run.is_some() {
                return;
            }
            match s.plan.pop_front() {
                None => return self.plan_done(id),
                Some(Step::Assign(var, value)) => self.set_own(&var, value),
                Some(Step::Task(task)) => {
                    let mut context = s.req.context.clone();
                    for f in &s.failures {
                        context.push(f.clone());
                    }
                    s.exec = Some(TaskExec {
                        task,
                        context,
                        tried: BTreeSet::new(),
                    });
                    return self.choose_and_run(id);
                }
            }
        }
    }

    fn plan_done(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        match self.holds(&s.req.goal) {
            Ok(true) => self.reached(id),
            _ => {
                let reason = format!("the plan ran but `{}` does not hold", s.req.goal);
                let causes = s.failures.clone();
                self.fail(
                    id,
                    FailureKind::Unsatisfiable {
                        reasons: vec![reason],
                    },
                    causes,
                )
            }
        }
    }

    /// The goal holds: a make succeeds, an ensure (again) holds.
    fn reached(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        match (s.req.kind, s.state) {
            (ConstraintKind::Make, _) => {
                self.transition(id, LifeState::Succeeded, None);
                self.notify(id, Update::Succeeded);
                self.served.remove(&id);
                self.reasoner.forget(id);
            }
            (ConstraintKind::Ensure, LifeState::Pending) => {
                self.transition(id, LifeState::Holding, None);
                self.notify(id, Update::Holding);
            }
            (ConstraintKind::Ensure, LifeState::TemporarilyFailed) => {
                self.transition(id, LifeState::HoldingAgain, None);
                self.notify(id, Update::HoldingAgain);
            }
            _ => {}
        }
    }

    fn transition(&mut self, id: ConstraintId, state: LifeState, failure: Option<Failure>) {
        if let Some(s) = self.served.get_mut(&id) {
            s.state = state;
        }
        self.record(Event::Transition { id, state, failure });
    }

    fn notify(&self, id: ConstraintId, update: Update) {
        if let Some(s) = self.served.get(&id) {
            s.req.from.send(Msg::Update { id, update });
        }
    }

    fn fail(&mut self, id: ConstraintId, kind: FailureKind, causes: Vec<Failure>) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        let failure = Failure::new(&self.name, kind)
            .on(id, &s.req.goal)
            .with_causes(causes);
        self.transition(id, LifeState::Failed, Some(failure.clone()));
        self.notify(id, Update::Failed(failure));
        self.reasoner.forget(id);
        if let Some(s) = self.served.remove(&id)
            && let Some(run) = s.run
        {
            self.cancel_run(run, Cancel::Released);
        }
    }

    fn on_release(&mut self, id: ConstraintId, ack: Option<oneshot::Sender<()>>) {
        let Some(s) = self.served.get_mut(&id) else {
            if let Some(ack) = ack {
                let _ = ack.send(());
            }
            return;
        };
        s.release_acks.extend(ack);
        if s.releasing {
            return;
        }
        s.releasing = true;
        s.plan.clear();
        let run = s.run;
        self.transition(id, LifeState::Released, None);
        match run {
            Some(run) => self.cancel_run(run, Cancel::Released),
            None => self.finish_release(id),
        }
    }

    fn finish_release(&mut self, id: ConstraintId) {
        self.reasoner.forget(id);
        if let Some(s) = self.served.remove(&id) {
            for ack in s.release_acks {
                let _ = ack.send(());
            }
        }
    }

    fn on_pause(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        if s.state == LifeState::Paused || s.releasing {
            return;
        }
        s.before_pause = Some(s.state);
        let run = s.run;
        self.transition(id, LifeState::Paused, None);
        if let Some(run) = run
            && let Some(r) = self.runs.get_mut(&run)
        {
            r.paused_above = true;
            self.refresh_pauses(run);
        }
    }

    fn on_resume(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        if s.state != LifeState::Paused {
            return;
        }
        let back = s.before_pause.take().unwrap_or(LifeState::Pending);
        let run = s.run;
        self.transition(id, back, None);
        match run.and_then(|run| self.runs.get_mut(&run).map(|r| (run, r))) {
            Some((run, r)) => {
                r.paused_above = false;
                self.refresh_pauses(run);
            }
            None => self.advance(id),
        }
        self.monitor(None);
    }

    /// Ensures are monitored; values waited for are re-checked; assertions enforced.
    /// After a change of `changed`, only what reads it (a term's truth depends on the
    /// variables it reads alone); `None`: everything.
    fn monitor(&mut self, changed: Option<&VarRef>) {
        let affected = |reads: &[VarRef]| changed.is_none_or(|v| reads.contains(v));
        let waiting: Vec<ConstraintId> = self
            .served
            .iter()
            .filter(|(_, s)| s.waiting_values && affected(&s.reads))
            .map(|(id, _)| *id)
            .collect();
        for id in waiting {
            if let Some(s) = self.served.get_mut(&id) {
                s.waiting_values = false;
            }
            self.decide(id);
        }
        let ensures: Vec<(ConstraintId, LifeState, bool)> = self
            .served
            .iter()
            .filter(|(_, s)| {
                s.req.kind == ConstraintKind::Ensure
                    && !s.waiting_values
                    && !s.releasing
                    && affected(&s.reads)
            })
            .map(|(id, s)| (*id, s.state, s.run.is_none() && s.plan.is_empty()))
            .collect();
        for (id, state, idle) in ensures {
            let Some(s) = self.served.get(&id) else {
                continue;
            };
            let holds = self.holds(&s.req.goal) == Ok(true);
            match (state, holds) {
                (LifeState::Holding | LifeState::HoldingAgain, false) => {
                    self.transition(id, LifeState::TemporarilyFailed, None);
                    self.notify(id, Update::TemporarilyFailed);
                    if idle {
                        self.replan(id);
                    }
                }
                (LifeState::Pending | LifeState::TemporarilyFailed, true) => self.reached(id),
                _ => {}
            }
        }
        let violated: Vec<(RunId, String)> = self
            .runs
            .iter()
            .filter(|(_, r)| r.phase == Phase::Body && r.cancel.is_none())
            .filter_map(|(run, r)| {
                r.asserts
                    .iter()
                    .filter(|(_, c)| changed.is_none_or(|v| c.reads_var(v)))
                    .find(|(_, c)| self.holds(c) == Ok(false))
                    .map(|(_, c)| (*run, c.to_string()))
            })
            .collect();
        for (run, assertion) in violated {
            let Some(r) = self.runs.get(&run) else {
                continue;
            };
            let f = r.ctx.failure(FailureKind::AssertionViolated { assertion });
            self.cancel_run(run, Cancel::Failed(f));
        }
    }

    // ----- the execution layer (§3.2) ---------------------------------------------

    /// The best applicable recipe for the task, and why the others were not taken.
    fn choose(
        &self,
        task: usize,
        context: &ErrorContext,
        skip: &BTreeSet<usize>,
        avoid: &BTreeSet<String>,
    ) -> (Option<usize>, Vec<(String, String)>) {
        let view = self.view.borrow();
        let scope = PreScope {
            view: &view,
            context,
        };
        let failing = context.failing_agents();
        let mut rejected = Vec::new();
        let mut best: Option<(usize, i64, usize)> = None;
        for r in self.model.recipes_of(task) {
            let recipe = &self.model.recipes[r];
            let name = recipe.name.to_string();
            if let Some(pre) = recipe
                .pre
                .iter()
                .find(|c| c.holds(&scope, &self.shared.domain) != Ok(true))
            {
                rejected.push((name, format!("Pre `{}` does not hold", pre.term)));
                continue;
            }
            if skip.contains(&r) {
                rejected.push((name, "already tried for this task".to_string()));
                continue;
            }
            // A recipe that tests for a failure is its handler (Listing 3): it may
            // constrain the agent that failed.
            let handler = recipe
                .pre
                .iter()
                .any(|c| matches!(c.term, Expr::Failure(Some(_))));
            if let Some(agent) = recipe
                .constrains
                .iter()
                .find(|a| !handler && failing.iter().any(|f| f == &***a))
            {
                rejected.push((name, format!("constrains failing agent {agent}")));
                continue;
            }
            if let Some(agent) = recipe.constrains.iter().find(|c| avoid.contains(&***c)) {
                rejected.push((
                    name,
                    format!("constrains {agent}, which the negotiation avoids"),
                ));
                continue;
            }
            let key = (recipe.pre.len(), recipe.prefer, r);
            let better = match best {
                None => true,
                Some((n, p, _)) => (key.0, key.1) > (n, p),
            };
            if better {
                if let Some((_, _, loser)) = best {
                    let lost = &self.model.recipes[loser];
                    rejected.push((
                        lost.name.to_string(),
                        format!("{} is preferred", recipe.name),
                    ));
                }
                best = Some(key);
            } else if let Some((_, _, winner)) = best {
                let won = &self.model.recipes[winner];
                rejected.push((name, format!("{} is preferred", won.name)));
            }
        }
        (best.map(|(_, _, r)| r), rejected)
    }

    fn choose_and_run(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        let Some(exec) = &s.exec else { return };
        let task = exec.task;
        let (chosen, rejected) = self.choose(task, &exec.context, &exec.tried, &s.avoid);
        let task_name = self.model.tasks[task].name.to_string();
        match chosen {
            Some(r) => {
                self.record(Event::RecipeChosen {
                    serving: Some(id),
                    task: task_name,
                    recipe: self.model.recipes[r].name.to_string(),
                    rejected,
                });
                let context = exec.context.clone();
                self.start_run(id, task, r, context);
            }
            None => {
                let Some(s) = self.served.get_mut(&id) else {
                    return;
                };
                let Some(exec) = s.exec.take() else { return };
                let inherited = s.req.context.failures.len() + s.failures.len();
                let mut reasons = vec![format!("no recipe left for task {task_name}")];
                reasons.extend(rejected.iter().map(|(r, why)| format!("{r}: {why}")));
                let failure = Failure::new(&self.name, FailureKind::Unsatisfiable { reasons })
                    .in_task(Some(&task_name))
                    .with_causes(exec.context.failures.into_iter().skip(inherited));
                s.failures.push(failure);
                s.excluded.insert(task);
                s.plan.clear();
                self.replan(id);
            }
        }
    }

    fn start_run(&mut self, id: ConstraintId, task: usize, recipe: usize, context: ErrorContext) {
        let paused = self
            .served
            .get(&id)
            .is_some_and(|s| s.state == LifeState::Paused);
        self.next_run += 1;
        let run = RunId(self.next_run);
        let gate = watch::Sender::new(!paused);
        let decl = &self.model.recipes[recipe];
        let ctx = RecipeContext::new(ContextParts {
            agent: self.name.clone(),
            task: self.model.tasks[task].name.clone(),
            recipe: decl.name.clone(),
            run,
            serving: id,
            avoid: context.failing_agents(),
            inbox: self.inbox.clone(),
            view: self.view.clone(),
            gate: gate.subscribe(),
            shared: self.shared.clone(),
            model: self.model.clone(),
        });
        let provenance = match self.served.get(&id) {
            Some(s) => s.req.provenance.push(self.name.clone(), id),
            None => ProvenanceStack::new(self.name.clone(), Some(id)),
        };
        let handle = self.recipes.spawn((decl.body)(ctx.clone()));
        self.phases.insert(handle.id(), run);
        self.runs.insert(
            run,
            Run {
                recipe,
                task,
                serving: id,
                context,
                ctx,
                gate,
                sent: Vec::new(),
                provenance,
                asserts: Vec::new(),
                paused_by: BTreeSet::new(),
                paused_above: paused,
                phase: Phase::Body,
                abort: Some(handle),
                cancel: None,
                outcome: None,
            },
        );
        if let Some(s) = self.served.get_mut(&id) {
            s.run = Some(run);
        }
    }

    fn cancel_run(&mut self, run: RunId, cancel: Cancel) {
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        match (&r.cancel, &cancel) {
            (Some(Cancel::Released), _) => return,
            (Some(c), Cancel::Failed(_)) if c.is_switch() => return,
            _ => {}
        }
        if let Some(overridden) = r.cancel.replace(cancel) {
            overridden.refuse();
        }
        if r.phase == Phase::Body
            && let Some(handle) = &r.abort
        {
            handle.abort();
        }
    }

    fn on_task_done(&mut self, done: Result<(tokio::task::Id, Result<(), Failure>), JoinError>) {
        let (task_id, result) = match done {
            Ok((task_id, out)) => (task_id, Ok(out)),
            Err(e) => (e.id(), Err(e)),
        };
        let Some(run) = self.phases.remove(&task_id) else {
            return;
        };
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        let outcome = match result {
            Ok(out) => out,
            Err(e) if e.is_panic() => Err(r.ctx.failure(FailureKind::Panic {
                message: panic_message(e),
            })),
            // Cancelled by us: the reason is in `cancel`.
            Err(_) => Ok(()),
        };
        match r.phase {
            Phase::Body => {
                r.outcome = Some(match &r.cancel {
                    Some(Cancel::Failed(f)) => Err(f.clone()),
                    _ => outcome,
                });
                r.abort = None;
                match self.model.recipes[r.recipe].end.clone() {
                    Some(end) => {
                        r.phase = Phase::End;
                        // `end` runs however the body ended, paused or not.
                        let ctx = r.ctx.with_gate(watch::Sender::new(true).subscribe());
                        let handle = self.recipes.spawn(end(ctx));
                        self.phases.insert(handle.id(), run);
                    }
                    None => self.teardown(run),
                }
            }
            Phase::End => {
                if let (Err(f), Some(Ok(()))) = (outcome, &r.outcome) {
                    r.outcome = Some(Err(f));
                }
                self.teardown(run);
            }
            Phase::Teardown => {}
        }
    }

    /// Releases everything the run sent; `TornDown` follows once all is acknowledged.
    fn teardown(&mut self, run: RunId) {
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        r.phase = Phase::Teardown;
        r.asserts.clear();
        let ids = r.sent.clone();
        let mut acks = Vec::new();
        for id in ids {
            if let Some(ack) = self.release_sent(id) {
                acks.push(ack);
            }
        }
        if acks.is_empty() {
            return self.on_torn_down(run);
        }
        let me = self.inbox.clone();
        tokio::spawn(async move {
            for ack in acks {
                let _ = ack.await;
            }
            me.send(Msg::TornDown { run });
        });
    }

    fn release_sent(&mut self, id: ConstraintId) -> Option<oneshot::Receiver<()>> {
        let sent = self.sent.remove(&id)?;
        if !sent.state.is_live() {
            return None;
        }
        let (tx, rx) = oneshot::channel();
        let peer = self.peer(&sent.target)?;
        peer.send(Msg::Release { id, ack: Some(tx) }).then_some(rx)
    }

    fn on_torn_down(&mut self, run: RunId) {
        let Some(r) = self.runs.remove(&run) else {
            return;
        };
        let recipe = self.model.recipes[r.recipe].name.to_string();
        let task = self.model.tasks[r.task].name.to_string();
        let outcome = match r.cancel {
            None => r
                .outcome
                .unwrap_or(Ok(()))
                .and_then(|()| self.check_post(r.task, r.recipe)),
            _ => r.outcome.unwrap_or(Ok(())),
        };
        self.record(Event::RecipeEnded {
            task: task.clone(),
            recipe: recipe.clone(),
            failure: outcome.clone().err(),
        });
        if let Some(s) = self.served.get_mut(&r.serving) {
            s.run = None;
        }
        match r.cancel {
            Some(Cancel::Released) => self.finish_release(r.serving),
            Some(Cancel::Switch { to, reply }) => {
                let Some(s) = self.served.get_mut(&r.serving) else {
                    let _ = reply.send(None);
                    return;
                };
                if let Some(exec) = &mut s.exec {
                    exec.tried.insert(r.recipe);
                }
                self.record(Event::RecipeChosen {
                    serving: Some(r.serving),
                    task,
                    recipe: self.model.recipes[to].name.to_string(),
                    rejected: vec![(recipe, "negotiation: switched away".to_string())],
                });
                self.start_run(r.serving, r.task, to, r.context);
                let _ = reply.send(Some(self.model.recipes[to].name.to_string()));
            }
            Some(Cancel::Replan {
                steps,
                avoid,
                reply,
            }) => {
                let Some(s) = self.served.get_mut(&r.serving) else {
                    let _ = reply.send(None);
                    return;
                };
                s.avoid.insert(avoid);
                s.exec = None;
                let names: Vec<String> = steps.iter().map(|st| st.describe(&self.model)).collect();
                let answer = plan_answer(&names);
                s.plan = steps.into();
                self.record(Event::Planned {
                    id: r.serving,
                    steps: names,
                });
                self.advance(r.serving);
                let _ = reply.send(Some(answer));
            }
            _ => self.task_result(r.serving, r.recipe, outcome),
        }
    }

    /// A body that ended without making its task's post true has failed (§3.2).
    fn check_post(&self, task: usize, recipe: usize) -> Result<(), Failure> {
        let decl = &self.model.tasks[task];
        let view = self.view.borrow();
        match decl
            .post
            .iter()
            .find(|p| p.holds(&*view, &self.shared.domain) != Ok(true))
        {
            None => Ok(()),
            Some(p) => Err(Failure::new(
                &self.name,
                FailureKind::PostConditionNotReached {
                    post: p.term.to_string(),
                },
            )
            .in_task(Some(&decl.name))
            .in_recipe(Some(&self.model.recipes[recipe].name))),
        }
    }

    fn task_result(&mut self, id: ConstraintId, recipe: usize, outcome: Result<(), Failure>) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        if s.releasing {
            return self.finish_release(id);
        }
        match outcome {
            Ok(()) => {
                s.exec = None;
                self.advance(id);
            }
            Err(f) => {
                if let Some(exec) = &mut s.exec {
                    exec.context.push(f);
                    exec.tried.insert(recipe);
                }
                // A held ensure whose recipe failed is in trouble while the agent
                // looks for another way (§3.1 step 5).
                if s.req.kind == ConstraintKind::Ensure && s.state.is_holding() {
                    self.transition(id, LifeState::TemporarilyFailed, None);
                    self.notify(id, Update::TemporarilyFailed);
                }
                self.choose_and_run(id);
            }
        }
    }

    // ----- constraints this agent sends, and their causality (§3.3) ---------------

    fn on_recipe_msg(&mut self, msg: RecipeMsg) {
        match msg {
            RecipeMsg::Post {
                run,
                id,
                kind,
                goal,
                reply,
            } => self.post(run, id, kind, goal, reply),
            RecipeMsg::Abort { run, id } => {
                if let Some(rx) = self.release_sent(id) {
                    drop(rx);
                }
                if let Some(r) = self.runs.get_mut(&run) {
                    r.asserts.retain(|(a, _)| *a != id);
                    r.paused_by.remove(&id);
                    self.refresh_pauses(run);
                }
            }
            RecipeMsg::Assert { run, id, cond } => {
                self.subscribe(&cond.reads());
                if let Some(r) = self.runs.get_mut(&run) {
                    r.asserts.push((id, cond));
                }
                self.monitor(None);
            }
            RecipeMsg::Watch { vars } => {
                self.subscribe(&vars);
            }
            RecipeMsg::Changed { var } => self.changed(&var),
        }
    }

    fn post(
        &mut self,
        run: RunId,
        id: ConstraintId,
        kind: ConstraintKind,
        goal: Arc<Expr>,
        reply: oneshot::Sender<Result<ConstraintId, Failure>>,
    ) {
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        if r.phase == Phase::Teardown {
            return;
        }
        let target = goal.target(&self.name).unwrap_or_else(|| self.name.clone());
        let provenance = r.provenance.clone();
        r.sent.push(id);
        let context = r.context.clone();
        let recipe = self.model.recipes[r.recipe].name.clone();
        let serving = r.serving;
        self.sent.insert(
            id,
            Sent {
                target: target.clone(),
                kind,
                goal: goal.clone(),
                run,
                state: LifeState::Pending,
                paused: false,
                waiter: Some(reply),
                negotiated: false,
                provenance: provenance.clone(),
                context: context.clone(),
            },
        );
        self.shared.recorder.record_sent(
            &self.name,
            SentRecord {
                id,
                kind,
                to: target.clone(),
                goal: goal.clone(),
                recipe: Some(recipe),
                serving: Some(serving),
                avoid: context.failing_agents(),
            },
        );
        self.deliver(id, target, goal, kind, provenance, context);
    }

    fn deliver(
        &mut self,
        id: ConstraintId,
        target: Arc<str>,
        goal: Arc<Expr>,
        kind: ConstraintKind,
        provenance: ProvenanceStack,
        context: ErrorContext,
    ) {
        let req = Request {
            id,
            kind,
            goal,
            from: self.inbox.clone(),
            provenance,
            context,
        };
        // A known peer is sent to in place, not cloned out of the table first.
        let delivered = match self.peers.get(&target) {
            Some(p) => p.send(Msg::Constrain(req)),
            None => self
                .peer(&target)
                .is_some_and(|p| p.send(Msg::Constrain(req))),
        };
        if !delivered {
            let f = Failure::new(
                &target,
                FailureKind::AgentDown {
                    agent: target.to_string(),
                },
            );
            self.on_update(id, Update::Failed(f));
        }
    }

    /// Pauses what comes after a temporarily failed ensure (or everything, when the
    /// constraint served is paused), resumes the rest, and sets the gate.
    fn refresh_pauses(&mut self, run: RunId) {
        let Some(r) = self.runs.get(&run) else { return };
        let first_blocked = r.sent.iter().position(|id| r.paused_by.contains(id));
        let mut changes = Vec::new();
        for (i, id) in r.sent.iter().enumerate() {
            let Some(sent) = self.sent.get(id) else {
                continue;
            };
            let pause = r.paused_above || first_blocked.is_some_and(|k| i > k);
            if pause != sent.paused && sent.state.is_live() {
                changes.push((*id, pause));
            }
        }
        let open = !r.paused_above && r.paused_by.is_empty();
        r.gate.send_replace(open);
        for (id, pause) in changes {
            let Some(sent) = self.sent.get_mut(&id) else {
                continue;
            };
            sent.paused = pause;
            let target = sent.target.clone();
            if let Some(p) = self.peer(&target) {
                p.send(if pause {
                    Msg::Pause { id }
                } else {
                    Msg::Resume { id }
                });
            }
        }
    }

    fn on_update(&mut self, id: ConstraintId, update: Update) {
        let Some(sent) = self.sent.get_mut(&id) else {
            return;
        };
        let run = sent.run;
        match update {
            Update::Holding | Update::Succeeded => {
                sent.state = if update == Update::Holding {
                    LifeState::Holding
                } else {
                    LifeState::Succeeded
                };
                if let Some(w) = sent.waiter.take() {
                    let _ = w.send(Ok(id));
                }
                if sent.state == LifeState::Succeeded {
                    self.sent.remove(&id);
                    // A recipe making one thing after another keeps no trace of each.
                    if let Some(r) = self.runs.get_mut(&run)
                        && r.sent.last() == Some(&id)
                    {
                        r.sent.pop();
                    }
                }
            }
            Update::TemporarilyFailed => {
                sent.state = LifeState::TemporarilyFailed;
                if sent.kind == ConstraintKind::Ensure
                    && sent.waiter.is_none()
                    && let Some(r) = self.runs.get_mut(&run)
                {
                    r.paused_by.insert(id);
                    self.refresh_pauses(run);
                }
            }
            Update::HoldingAgain => {
                sent.state = LifeState::HoldingAgain;
                if let Some(r) = self.runs.get_mut(&run) {
                    r.paused_by.remove(&id);
                    self.refresh_pauses(run);
                }
            }
            Update::Failed(f) => {
                let conflict = matches!(f.kind, FailureKind::Conflict { .. });
                if conflict && sent.waiter.is_some() && !sent.negotiated {
                    sent.negotiated = true;
                    return self.negotiate(id, &f);
                }
                self.sent_failed(id, f);
            }
        }
    }

    fn sent_failed(&mut self, id: ConstraintId, cause: Failure) {
        let Some(mut sent) = self.sent.remove(&id) else {
            return;
        };
        let Some(r) = self.runs.get_mut(&sent.run) else {
            return;
        };
        r.paused_by.remove(&id);
        let failure = r
            .ctx
            .failure(FailureKind::ConstraintFailed)
            .on(id, &sent.goal)
            .caused_by(cause);
        let run = sent.run;
        match sent.waiter.take() {
            Some(w) => {
                let _ = w.send(Err(failure));
                self.refresh_pauses(run);
            }
            // An ensure that held and failed: the recipe fails (§3.3).
            None => self.cancel_run(run, Cancel::Failed(failure)),
        }
    }

    fn on_target_down(&mut self, agent: Arc<str>) {
        self.record(Event::AgentDown {
            agent: agent.to_string(),
        });
        self.peers.remove(&agent);
        self.subscribed.retain(|v| v.agent != agent);
        let ids: Vec<ConstraintId> = self
            .sent
            .iter()
            .filter(|(_, s)| s.target == agent)
            .map(|(id, _)| *id)
            .collect();
        for id in ids {
            let f = Failure::new(
                &agent,
                FailureKind::AgentDown {
                    agent: agent.to_string(),
                },
            );
            self.sent_failed(id, f);
        }
        let orphans: Vec<ConstraintId> = self
            .served
            .iter()
            .filter(|(_, s)| s.req.from.name == agent)
            .map(|(id, _)| *id)
            .collect();
        for id in orphans {
            self.on_release(id, None);
        }
    }

    // ----- negotiation (§5) --------------------------------------------------------

    /// Walks up the provenance of the blocking constraint, nearest first.
    fn negotiate(&mut self, id: ConstraintId, conflict: &Failure) {
        let FailureKind::Conflict { provenance, .. } = &conflict.kind else {
            return;
        };
        let mut asks = Vec::new();
        let mut avoid = conflict.agent.clone();
        for link in provenance {
            let Some(serving) = link.serving else { break };
            let Some(peer) = self.shared.inbox(&link.agent) else {
                break;
            };
            asks.push((peer, serving, avoid.clone()));
            avoid = link.agent.clone();
        }
        let (me, recorder, name) = (
            self.inbox.clone(),
            self.shared.recorder.clone(),
            self.name.clone(),
        );
        tokio::spawn(async move {
            for (peer, serving, avoid) in asks {
                recorder.record_as(
                    &name,
                    Event::NegotiationAsked {
                        blocked: id,
                        asked: peer.name.to_string(),
                        serving,
                    },
                );
                let (tx, rx) = oneshot::channel();
                if !peer.send(Msg::Negotiate {
                    serving,
                    avoid,
                    blocked: id,
                    reply: tx,
                }) {
                    continue;
                }
                if let Ok(Some(_)) = rx.await {
                    me.send(Msg::NegotiationDone { id, switched: true });
                    return;
                }
            }
            me.send(Msg::NegotiationDone {
                id,
                switched: false,
            });
        });
        self.pending_conflicts.insert(id, conflict.clone());
    }

    fn on_negotiation_done(&mut self, id: ConstraintId, switched: bool) {
        let Some(conflict) = self.pending_conflicts.remove(&id) else {
            return;
        };
        let Some(sent) = self.sent.get(&id) else {
            return;
        };
        if !switched {
            return self.sent_failed(id, conflict);
        }
        let (target, goal, kind) = (sent.target.clone(), sent.goal.clone(), sent.kind);
        let (provenance, context) = (sent.provenance.clone(), sent.context.clone());
        self.shared.recorder.record_sent(
            &self.name,
            SentRecord {
                id,
                kind,
                to: target.clone(),
                goal: goal.clone(),
                recipe: self
                    .runs
                    .get(&sent.run)
                    .map(|r| self.model.recipes[r.recipe].name.clone()),
                serving: self.runs.get(&sent.run).map(|r| r.serving),
                avoid: context.failing_agents(),
            },
        );
        self.deliver(id, target, goal, kind, provenance, context);
    }

    /// A dry run: another recipe for the task that serves `serving`, or else another
    /// plan for `serving`, that does not constrain `avoid` (docs/DESIGN.md, §5). Nothing
    /// running is disturbed unless the answer is yes.
    fn on_negotiate(
        &mut self,
        serving: ConstraintId,
        avoid: &str,
        blocked: ConstraintId,
        reply: oneshot::Sender<Option<String>>,
    ) {
        let found = match self.other_recipe(serving, avoid) {
            Some((run, to)) => Some((run, Alternative::Recipe(to))),
            None => self
                .other_plan(serving, avoid)
                .map(|(run, steps)| (run, Alternative::Plan(steps))),
        };
        let asker = self.name.to_string();
        self.record(Event::NegotiationAnswered {
            blocked,
            asked: asker,
            serving,
            switched_to: found.as_ref().map(|(_, alt)| alt.describe(&self.model)),
        });
        match found {
            Some((run, Alternative::Recipe(to))) => {
                self.cancel_run(run, Cancel::Switch { to, reply })
            }
            Some((run, Alternative::Plan(steps))) => self.cancel_run(
                run,
                Cancel::Replan {
                    steps,
                    avoid: avoid.to_string(),
                    reply,
                },
            ),
            None => {
                let _ = reply.send(None);
            }
        }
    }

    /// Another recipe for the task running for `serving`, not constraining `avoid`.
    fn other_recipe(&self, serving: ConstraintId, avoid: &str) -> Option<(RunId, usize)> {
        let s = self.served.get(&serving)?;
        let run = s.run?;
        let r = self.runs.get(&run)?;
        let exec = s.exec.as_ref()?;
        let mut skip = exec.tried.clone();
        skip.insert(r.recipe);
        let mut avoided = s.avoid.clone();
        avoided.insert(avoid.to_string());
        let (alt, _) = self.choose(exec.task, &exec.context, &skip, &avoided);
        alt.map(|alt| (run, alt))
    }

    /// Another plan for `serving` without the task running for it, nor any task whose
    /// every recipe constrains `avoid`. It is planned from the values as they would be
    /// once that task stops: what the task's post says is no longer counted on (the
    /// planner's frame rule), so a goal that holds only thanks to the task given up
    /// is planned for again, and an empty plan is no alternative.
    fn other_plan(&mut self, serving: ConstraintId, avoid: &str) -> Option<(RunId, Vec<Step>)> {
        let s = self.served.get(&serving)?;
        let run = s.run?;
        let task = s.exec.as_ref()?.task;
        let mut avoided = s.avoid.clone();
        avoided.insert(avoid.to_string());
        let mut excluded = s.excluded.clone();
        excluded.insert(task);
        excluded.extend(unavoidable_tasks(&self.model, &avoided));
        let given_up: BTreeSet<VarRef> = self.model.tasks[task]
            .post
            .iter()
            .flat_map(|c| c.term.reads())
            .collect();
        let mut view = self.view.borrow().clone();
        view.retain(|var, _| !given_up.contains(var));
        let goal = s.req.goal.clone();
        let steps = self.reasoner.plan(&view, &goal, &excluded).ok()?;
        (!steps.is_empty()).then_some((run, steps))
    }

    fn live(&self) -> Vec<LiveConstraint> {
        self.served
            .iter()
            .filter(|(_, s)| s.state.is_live())
            .map(|(id, s)| LiveConstraint {
                id: *id,
                kind: s.req.kind,
                from: s.req.from.name.to_string(),
                to: self.name.to_string(),
                goal: s.req.goal.to_string(),
                state: s.state,
            })
            .collect()
    }
}

/// What a negotiation's dry run found instead of the work that leads to the blocking
/// constraint.
enum Alternative {
    /// Another recipe for the same task.
    Recipe(usize),
    /// Another plan for the constraint served.
    Plan(Vec<Step>),
}

impl Alternative {
    /// As the negotiation's answer names it.
    fn describe(&self, model: &AgentModel) -> String {
        match self {
            Alternative::Recipe(r) => model.recipes[*r].name.to_string(),
            Alternative::Plan(steps) => {
                let names: Vec<String> = steps.iter().map(|st| st.describe(model)).collect();
                plan_answer(&names)
            }
        }
    }
}

/// A negotiation's answer for a switch to another plan: `plan unfold, navigate_2d`.
fn plan_answer(steps: &[String]) -> String {
    format!("plan {}", steps.join(", "))
}

/// Tasks every recipe of which constrains one of `avoid` (so a task without recipes
/// too): a plan that must not lead to those agents cannot use them.
fn unavoidable_tasks(model: &AgentModel, avoid: &BTreeSet<String>) -> Vec<usize> {
    if avoid.is_empty() {
        return Vec::new();
    }
    (0..model.tasks.len())
        .filter(|&t| {
            model.recipes_of(t).iter().all(|&r| {
                model.recipes[r]
                    .constrains
                    .iter()
                    .any(|a| avoid.contains(&**a))
            })
        })
        .collect()
}
