//! The recipe context: every body statement of LANGUAGE.md §7 as an async method.
//!
//! A recipe body runs as its own tokio task; the context is its only handle on the
//! world. It talks to its agent's loop by message (the loop owns constraints and
//! decides pauses), with one shortcut: a `make` is first offered to its target when
//! that agent runs in this process, which answers it at once if the goal already
//! holds there and otherwise declines, having created nothing (the make then goes
//! through the loop). It reads the agent's values from a `watch` channel that the loop
//! and `set` update, which makes `wait` event-driven: it wakes on a change, never
//! polls. Every statement first passes the run's *gate*, which the loop closes while
//! an earlier `ensure` is temporarily failed or the constraint served is paused
//! (docs/DESIGN.md, §3.3). Cancelling the task (abort, release, negotiation) drops whatever
//! the body was awaiting, actions included.
//!
//! The gate also reaches inside an action already running: [`RecipeContext::action`]
//! polls the action's future only while the gate is open, so a paused action makes no
//! progress and resumes where it stopped (its `await` point) when the gate opens. For
//! a robot this means the functional layer sees no more calls from a paused recipe;
//! it is not told to stop. An action that must stop the hardware on a pause is the
//! spec's business (e.g. a recipe that ensures a stopped state, or an action that is
//! short and called in a loop). Timers an action awaits keep running on the clock
//! while it is paused: an action that sleeps sees the deadline passed when it resumes.
//! Cancellation is not gated: an abort or release drops the action at once, paused or
//! not, and the `end` block runs with its gate always open.
//!
//! Where it sits: a run reaches its agent's loop through `RecipeMsg` on a channel the
//! loop gives it, its target through the mailbox (the offered make), and its
//! system's ids and functions through the directory. It owns the recipe's
//! types ([`RecipeFn`]) because a model's recipes are functions of a context; the model
//! imports them, and the context sees the model only as a `RecipeBook`. It never
//! reaches into the agent's state: what it may change (a constraint, an assertion, a
//! variable's subscribers) it asks the loop for.
//!
//! Generated code maps statements one to one:
//!
//! | spec                 | generated                                         |
//! |----------------------|---------------------------------------------------|
//! | `make (p)`           | `ctx.make(p).await?`                              |
//! | `let ok = make (p)`  | `let ok = ctx.make(p).await.is_ok();`             |
//! | `let x = ensure (p)` | `let x = ctx.ensure(p).await?;`                   |
//! | `wait (p)`           | `ctx.wait(p).await?`                              |
//! | `assert (p)`         | `ctx.assert(p).await?`                            |
//! | `abort x`            | `ctx.abort(x).await`                              |
//! | `set v e`            | `ctx.set("v", e).await?`                          |
//! | `let p = plan(a, b)` | `let p = ctx.action(\|c\| Ok(actions.plan(AContext(c), a, b))).await?;` |
//! | `r()`                | `ctx.call_recipe("r").await?`                     |
//! | `s within b`         | `let within = ctx.within(b)?;` then `s` on `within.context()`, its future awaited by `within.run(...)` (`within.call_recipe("r")` for a recipe call) |
//! | `fail(E)`            | `return Err(ctx.fail("E"))`                       |

use std::collections::BTreeMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{mpsc, oneshot, watch};

use crate::action::{ActionContext, AgentVariables, SetFuture};
use crate::constraint::{ConstraintId, ConstraintKind};
use crate::directory::Directory;
use crate::expr::{Expr, VarRef};
use crate::failure::{Failure, FailureKind};
use crate::mailbox::{Msg, Probe};
use crate::record::SentRecord;
use crate::schema;
use crate::value::{EvalError, Value};

/// The future a recipe body (or `end` block) returns.
pub type RecipeFuture = Pin<Box<dyn Future<Output = Result<(), Failure>> + Send>>;
/// A recipe body or `end` block: an async function of its context.
pub type RecipeFn = Arc<dyn Fn(RecipeContext) -> RecipeFuture + Send + Sync>;

/// Wraps an `async` closure or `async fn` as a [`RecipeFn`].
pub fn recipe<F, Fut>(f: F) -> RecipeFn
where
    F: Fn(RecipeContext) -> Fut + Send + Sync + 'static,
    Fut: Future<Output = Result<(), Failure>> + Send + 'static,
{
    Arc::new(move |ctx| Box::pin(f(ctx)))
}

/// One branch of a `parallel` block, as generated code builds it.
pub type Branch<'a> = Pin<Box<dyn Future<Output = Result<(), Failure>> + Send + 'a>>;

/// What a run looks up by name in its agent's model: a variable `set` assigns, a
/// recipe it calls. The model implements it ([`crate::model`]); the context holds it
/// as this trait so that the context, which every recipe of a model takes, never
/// names the model (no import cycle between the two).
pub(crate) trait RecipeBook: Send + Sync {
    fn has_variable(&self, name: &str) -> bool;
    /// The body and `end` block of the recipe called `name`.
    fn recipe_named(&self, name: &str) -> Option<(RecipeFn, Option<RecipeFn>)>;
    /// How long an action that said it is alive may stay silent (`AgentModel::stall_limit`).
    fn stall_limit(&self) -> Duration;
}

/// The values an agent sees: its own variables and the remote ones it subscribed to.
/// Its loop and its recipes' `set` write them; its recipes read them.
pub(crate) type View = BTreeMap<VarRef, Value>;

/// One run of a recipe, as its agent numbers them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct RunId(u64);

impl RunId {
    /// The id before the first run.
    pub const NONE: RunId = RunId(0);

    pub fn next(self) -> RunId {
        RunId(self.0 + 1)
    }
}

/// What a run tells its agent's loop, on a channel of the agent's own that no peer and
/// no transport holds.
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

/// An error of an agent's functional layer (the generated error enum implements it).
pub trait AgentError {
    /// The error's name in the spec, without the agent: `Path_not_found`.
    fn name(&self) -> &str;
}

impl AgentError for &str {
    fn name(&self) -> &str {
        self
    }
}

impl AgentError for String {
    fn name(&self) -> &str {
        self
    }
}

/// What a recipe body works with. Cheap to clone.
#[derive(Clone)]
pub struct RecipeContext {
    inner: Arc<Inner>,
}

struct Inner {
    agent: Arc<str>,
    task: Arc<str>,
    recipe: Arc<str>,
    run: RunId,
    /// The constraint the run serves, and the agents its error context names as
    /// failing: what a constraint it sends is recorded with.
    serving: ConstraintId,
    avoid: Vec<String>,
    to_agent: mpsc::UnboundedSender<RecipeMsg>,
    view: Arc<watch::Sender<View>>,
    gate: watch::Receiver<bool>,
    directory: Arc<Directory>,
    book: Arc<dyn RecipeBook>,
    /// The values of the task's parameters for this run (LANGUAGE.md §7.6).
    bindings: Bindings,
    /// The `within` statements this context runs inside, innermost last: each records
    /// the constraints and assertions made under it, to withdraw them if it fails.
    scopes: Vec<WithinScope>,
}

/// The values of a parametrised task's parameters for one step (LANGUAGE.md §7.6),
/// in the order of [`crate::TaskDecl::params`]; empty for a task without parameters.
pub type Bindings = Arc<[(Arc<str>, Value)]>;

/// What one `within` statement has asked for so far.
type WithinScope = Arc<std::sync::Mutex<Vec<ConstraintId>>>;

pub(crate) struct ContextParts {
    pub agent: Arc<str>,
    pub task: Arc<str>,
    pub recipe: Arc<str>,
    pub run: RunId,
    pub serving: ConstraintId,
    pub avoid: Vec<String>,
    pub to_agent: mpsc::UnboundedSender<RecipeMsg>,
    pub view: Arc<watch::Sender<View>>,
    pub gate: watch::Receiver<bool>,
    pub directory: Arc<Directory>,
    pub book: Arc<dyn RecipeBook>,
    pub bindings: Bindings,
}

impl RecipeContext {
    pub(crate) fn new(p: ContextParts) -> Self {
        RecipeContext {
            inner: Arc::new(Inner {
                agent: p.agent,
                task: p.task,
                recipe: p.recipe,
                run: p.run,
                serving: p.serving,
                avoid: p.avoid,
                to_agent: p.to_agent,
                view: p.view,
                gate: p.gate,
                directory: p.directory,
                book: p.book,
                bindings: p.bindings,
                scopes: Vec::new(),
            }),
        }
    }

    /// The same run with another gate (the `end` block runs even when paused).
    pub(crate) fn with_gate(&self, gate: watch::Receiver<bool>) -> Self {
        self.derived(gate, self.inner.scopes.clone())
    }

    fn derived(&self, gate: watch::Receiver<bool>, scopes: Vec<WithinScope>) -> Self {
        let i = &self.inner;
        RecipeContext {
            inner: Arc::new(Inner {
                agent: i.agent.clone(),
                task: i.task.clone(),
                recipe: i.recipe.clone(),
                run: i.run,
                serving: i.serving,
                avoid: i.avoid.clone(),
                to_agent: i.to_agent.clone(),
                view: i.view.clone(),
                gate,
                directory: i.directory.clone(),
                book: i.book.clone(),
                bindings: i.bindings.clone(),
                scopes,
            }),
        }
    }

    /// Notes a constraint or assertion in every `within` scope it is made under.
    fn record(&self, id: ConstraintId) {
        for scope in &self.inner.scopes {
            scope.lock().unwrap_or_else(|e| e.into_inner()).push(id);
        }
    }

    /// `s within b` (LANGUAGE.md §7.1): the bound `seconds` on the runtime's clock,
    /// from now. Run the statement's future with [`Within::run`] on
    /// [`Within::context`]. A bound that is no finite number of seconds at least 0 has
    /// no value: the statement fails at once (`Unsatisfiable`, the bound as reason).
    pub fn within(&self, seconds: f64) -> Result<Within, Failure> {
        let limit = Duration::try_from_secs_f64(seconds).map_err(|_| {
            self.failure(FailureKind::Unsatisfiable {
                reasons: vec![format!(
                    "`within {seconds}`: a bound is a finite number of seconds, at least 0"
                )],
            })
        })?;
        // A bound too far to be an instant of the clock never expires.
        Ok(self.scope(tokio::time::Instant::now().checked_add(limit)))
    }

    /// A scope of statements that withdraws what they asked for if they fail, until
    /// `deadline` (`None`: no deadline).
    fn scope(&self, deadline: Option<tokio::time::Instant>) -> Within {
        let scope = WithinScope::default();
        let mut scopes = self.inner.scopes.clone();
        scopes.push(scope.clone());
        Within {
            ctx: self.derived(self.inner.gate.clone(), scopes),
            deadline,
            scope,
        }
    }

    /// `parallel { s1 s2 … }` (LANGUAGE.md §7.5): every branch starts at once, in the
    /// order written, all on this task; the block ends when all have ended. The first
    /// branch to fail (the first polled, on a tie) fails the block with its failure, and
    /// the others are dropped there (cancelled, as an abort cancels a statement).
    pub async fn parallel<'a>(
        &self,
        branches: impl IntoIterator<Item = Branch<'a>>,
    ) -> Result<(), Failure> {
        let mut branches: Vec<Branch<'a>> = branches.into_iter().collect();
        self.gated().await?;
        std::future::poll_fn(move |cx| {
            let mut i = 0;
            while i < branches.len() {
                match branches[i].as_mut().poll(cx) {
                    std::task::Poll::Ready(Ok(())) => {
                        drop(branches.remove(i));
                    }
                    std::task::Poll::Ready(Err(failure)) => {
                        branches.clear();
                        return std::task::Poll::Ready(Err(failure));
                    }
                    std::task::Poll::Pending => i += 1,
                }
            }
            if branches.is_empty() {
                std::task::Poll::Ready(Ok(()))
            } else {
                std::task::Poll::Pending
            }
        })
        .await
    }

    /// The pause and cancel point of a loop's iteration (LANGUAGE.md §7.4): waits while
    /// the run is suspended, and lets the other tasks run, so that a loop that waits
    /// for nothing else can still be paused, cancelled or outlived by a bound.
    pub async fn iteration(&self) -> Result<(), Failure> {
        self.gated().await?;
        tokio::task::yield_now().await;
        Ok(())
    }

    /// `retry (n) { … }` (LANGUAGE.md §7.4): at most `n` attempts of the block, each in
    /// a scope of its own; a count below 1 fails at once (`Unsatisfiable`).
    pub fn retry(&self, count: i64) -> Result<Retry, Failure> {
        if count < 1 {
            return Err(self.failure(FailureKind::Unsatisfiable {
                reasons: vec![format!("`retry ({count})`: a block is tried at least once")],
            }));
        }
        Ok(Retry {
            ctx: self.clone(),
            left: count as u64,
            done: false,
            started: false,
        })
    }

    pub fn agent(&self) -> &str {
        &self.inner.agent
    }

    pub fn task(&self) -> &str {
        &self.inner.task
    }

    pub fn recipe(&self) -> &str {
        &self.inner.recipe
    }

    /// A failure located at this recipe.
    pub fn failure(&self, kind: FailureKind) -> Failure {
        Failure::new(&self.inner.agent, kind)
            .in_task(Some(&self.inner.task))
            .in_recipe(Some(&self.inner.recipe))
    }

    /// `fail(E)`: the failure to return from the body.
    pub fn fail(&self, error: &str) -> Failure {
        self.failure(FailureKind::ActionError {
            error: format!("{}::{error}", self.inner.agent),
        })
    }

    /// The value of a parameter of the task this run carries out (LANGUAGE.md §7.6),
    /// bound when the plan's step started; `None` for a name that is none of them.
    pub fn param(&self, name: &str) -> Option<&Value> {
        (self.inner.bindings.iter())
            .find(|(n, _)| &**n == name)
            .map(|(_, v)| v)
    }

    /// Every parameter of the task this run carries out, with its value, in order.
    pub fn params(&self) -> &Bindings {
        &self.inner.bindings
    }

    /// The current value of one of this agent's variables.
    pub fn get(&self, var: &str) -> Option<Value> {
        self.read(&VarRef {
            agent: self.inner.agent.clone(),
            var: var.into(),
        })
    }

    /// The last known value of any variable this agent sees.
    pub fn read(&self, var: &VarRef) -> Option<Value> {
        self.inner.view.borrow().get(var).cloned()
    }

    /// Evaluates a term on the current values (for `let x = e` over variables).
    pub fn eval(&self, e: &Expr) -> Result<Value, Failure> {
        e.eval(&*self.inner.view.borrow(), &self.inner.directory.domain)
            .map_err(|e| self.eval_failure(e))
    }

    fn eval_failure(&self, e: EvalError) -> Failure {
        self.failure(FailureKind::Unsatisfiable {
            reasons: vec![e.to_string()],
        })
    }

    fn down(&self) -> Failure {
        self.failure(FailureKind::AgentDown {
            agent: self.inner.agent.to_string(),
        })
    }

    /// Waits while the run is suspended (docs/DESIGN.md, §3.3).
    async fn gated(&self) -> Result<(), Failure> {
        // The gate is almost always open: look before cloning a receiver to wait on.
        if *self.inner.gate.borrow() {
            return Ok(());
        }
        let mut gate = self.inner.gate.clone();
        gate.wait_for(|open| *open)
            .await
            .map(|_| ())
            .map_err(|_| self.down())
    }

    fn send(&self, msg: RecipeMsg) -> Result<(), Failure> {
        if self.inner.to_agent.send(msg).is_ok() {
            Ok(())
        } else {
            Err(self.down())
        }
    }

    /// A term that names what does not exist is refused where it is made, before
    /// anything is sent or watched (docs/DESIGN.md, §3.1 step 0).
    fn checked(&self, term: &Expr) -> Result<(), Failure> {
        self.checked_sent(term).map(|_| ())
    }

    /// [`Self::checked`] for a goal this recipe sends, and the agents it names.
    fn checked_sent(&self, goal: &Expr) -> Result<schema::Named, Failure> {
        let i = &*self.inner;
        schema::check_sent(goal, &i.agent, &*i.directory, &i.directory.domain)
            .map_err(|kind| self.failure(kind))
    }

    async fn post(&self, kind: ConstraintKind, goal: Expr) -> Result<ConstraintId, Failure> {
        self.gated().await?;
        let named = self.checked_sent(&goal)?;
        // LANGUAGE.md §8: the sender's variables are snapshotted and the target's stay
        // symbolic. A sub-goal of the agent itself (no other agent named) has the sender
        // as its target, so its own variables are what it reasons about: no snapshot.
        let agent = &self.inner.agent;
        let target = named.target;
        let goal = if target.is_some() && named.reads_sender {
            goal.snapshot(agent, &*self.inner.view.borrow())
                .map_err(|e| self.eval_failure(e))?
        } else {
            goal
        };
        let id = self.inner.directory.next_id();
        self.record(id);
        let goal = Arc::new(goal);
        let target = target.unwrap_or_else(|| agent.clone());
        if kind == ConstraintKind::Make && self.answered_at_once(id, &target, &goal).await {
            return Ok(id);
        }
        let (tx, rx) = oneshot::channel();
        self.send(RecipeMsg::Post {
            run: self.inner.run,
            id,
            kind,
            goal,
            reply: tx,
        })?;
        rx.await.map_err(|_| self.down())?
    }

    /// Offers a make to its target directly, which answers it when the goal already
    /// holds on its own values (docs/DESIGN.md, §3.1 step 1); true if it did. Two hand-offs
    /// instead of four through this agent's loop, and safe against a teardown: a make
    /// answered at once leaves nothing alive, and a declined one has not been created
    /// anywhere (it goes on through this agent's loop, which owns what lives). Only a
    /// target in this process is asked; a remote one always goes the usual way.
    async fn answered_at_once(
        &self,
        id: ConstraintId,
        target: &Arc<str>,
        goal: &Arc<Expr>,
    ) -> bool {
        let i = &self.inner;
        let Some(inbox) = i.directory.local_inbox(target) else {
            return false;
        };
        let (answer, answered) = oneshot::channel();
        let probe = Probe {
            from: i.agent.clone(),
            sent: SentRecord {
                id,
                kind: ConstraintKind::Make,
                to: target.clone(),
                goal: goal.clone(),
                recipe: Some(i.recipe.clone()),
                serving: Some(i.serving),
                avoid: i.avoid.clone(),
            },
            answer,
        };
        inbox.send(Msg::Probe(probe)) && answered.await == Ok(true)
    }

    /// `make (p)`: ask for `p` and wait until it holds (or fails).
    pub async fn make(&self, goal: Expr) -> Result<(), Failure> {
        self.post(ConstraintKind::Make, goal).await.map(|_| ())
    }

    /// `ensure (p)`: ask for `p` for as long as this recipe runs; returns when it first
    /// holds.
    pub async fn ensure(&self, goal: Expr) -> Result<ConstraintId, Failure> {
        self.post(ConstraintKind::Ensure, goal).await
    }

    /// `abort x`: release the constraint or assertion `x`.
    pub async fn abort(&self, id: ConstraintId) {
        let _ = self.send(RecipeMsg::Abort {
            run: self.inner.run,
            id,
        });
    }

    /// `assert (p)`: from now on `p` must stay true, or the recipe fails.
    pub async fn assert(&self, cond: Expr) -> Result<ConstraintId, Failure> {
        self.gated().await?;
        self.checked(&cond)?;
        let id = self.inner.directory.next_id();
        self.record(id);
        self.send(RecipeMsg::Assert {
            run: self.inner.run,
            id,
            cond,
        })?;
        Ok(id)
    }

    /// `wait (p)`: until `p` is true; wakes on every change of a value it reads.
    pub async fn wait(&self, cond: Expr) -> Result<(), Failure> {
        self.gated().await?;
        self.checked(&cond)?;
        let remote: Vec<VarRef> = cond
            .reads()
            .into_iter()
            .filter(|r| *r.agent != *self.inner.agent)
            .collect();
        if !remote.is_empty() {
            self.send(RecipeMsg::Watch { vars: remote })?;
        }
        let mut rx = self.inner.view.subscribe();
        loop {
            {
                let view = rx.borrow_and_update();
                match cond.holds(&*view, &self.inner.directory.domain) {
                    Ok(true) => return Ok(()),
                    Ok(false) | Err(EvalError::NotKnown(_)) => {}
                    Err(e) => return Err(self.eval_failure(e)),
                }
            }
            rx.changed().await.map_err(|_| self.down())?;
        }
    }

    /// `set v e`: assign one of this agent's variables.
    pub async fn set(&self, var: &str, value: impl Into<Value>) -> Result<(), Failure> {
        self.gated().await?;
        if !self.inner.book.has_variable(var) {
            return Err(self.failure(FailureKind::Unsatisfiable {
                reasons: vec![format!("`{}` has no variable `{var}`", self.inner.agent)],
            }));
        }
        let key = VarRef {
            agent: self.inner.agent.clone(),
            var: var.into(),
        };
        let value = value.into();
        self.inner.view.send_modify(|v| {
            v.insert(key, value);
        });
        self.send(RecipeMsg::Changed { var: var.into() })
    }

    /// Calls one of the agent's actions; its error `E` becomes the failure `A::E`.
    ///
    /// `start` receives the action's context ([`ActionContext`]: the agent's
    /// variables, the call's pause and cancellation) and returns the action's future,
    /// or the failure of evaluating its arguments. The action is polled only while the
    /// gate is open: a pause reaches an action already running, which resumes where it
    /// was when the gate opens again. Dropping this future cancels the call.
    pub async fn action<T, E, F>(
        &self,
        start: impl FnOnce(ActionContext) -> Result<F, Failure>,
    ) -> Result<T, Failure>
    where
        E: AgentError,
        F: Future<Output = Result<T, E>>,
    {
        self.gated().await?;
        let (acting, call) = ActionContext::new(
            self.inner.agent.clone(),
            Some(self.inner.recipe.clone()),
            Arc::new(self.clone()),
            self.inner.gate.clone(),
        );
        let beats = acting.beats();
        let out = self.while_open_and_alive(start(acting)?, beats).await;
        call.returned();
        out?.map_err(|e| self.fail(e.name()))
    }

    /// Drives an action's `work` only while the gate is open; waits at the gate,
    /// without polling `work`, while it is closed. Dropping the result (cancellation)
    /// drops `work`. With the action's stall watchdog: once the action said it is alive ([`ActionContext::alive`]), a silence of the agent's
    /// stall limit while the gate is open cancels it with `roar::timeout`. A pause
    /// starts the silence anew (the action is not polled meanwhile).
    async fn while_open_and_alive<T>(
        &self,
        work: impl Future<Output = T>,
        mut beats: watch::Receiver<u64>,
    ) -> Result<T, Failure> {
        let limit = self.inner.book.stall_limit();
        let mut gate = self.inner.gate.clone();
        let mut work = std::pin::pin!(work);
        let mut armed = false;
        loop {
            if *gate.borrow_and_update() {
                let stall = tokio::time::sleep(limit);
                let mut stall = std::pin::pin!(stall);
                loop {
                    tokio::select! {
                        biased;
                        out = &mut work => return Ok(out),
                        changed = gate.changed() => {
                            // No one can close the gate any more (an `end` block's,
                            // which its own limit bounds).
                            if changed.is_err() {
                                return Ok(work.await);
                            }
                            break;
                        }
                        Ok(()) = beats.changed() => {
                            armed = true;
                            stall.as_mut().reset(tokio::time::Instant::now() + limit);
                        }
                        () = &mut stall, if armed => {
                            return Err(self.failure(FailureKind::Timeout));
                        }
                    }
                }
            } else {
                gate.changed().await.map_err(|_| self.down())?;
            }
        }
    }

    /// Sleeps on the runtime's clock (simulated functional layers use it).
    pub async fn sleep(&self, d: Duration) -> Result<(), Failure> {
        self.gated().await?;
        tokio::time::sleep(d).await;
        Ok(())
    }

    /// `r()`: runs recipe `r` of this agent inline; its constraints live as long as
    /// the calling recipe.
    pub async fn call_recipe(&self, name: &str) -> Result<(), Failure> {
        self.gated().await?;
        let (body, end) = self.recipe_named(name)?;
        let result = Box::pin(body(self.clone())).await;
        if let Some(end) = end {
            Box::pin(end(self.clone())).await?;
        }
        result
    }

    fn recipe_named(&self, name: &str) -> Result<(RecipeFn, Option<RecipeFn>), Failure> {
        self.inner.book.recipe_named(name).ok_or_else(|| {
            self.failure(FailureKind::Unsatisfiable {
                reasons: vec![format!("`{}` has no recipe `{name}`", self.inner.agent)],
            })
        })
    }
}

/// A `retry (n)` under way: how many attempts are left, and whether one succeeded.
/// Generated code drives it: `while let Some(attempt) = retry.next().await? { …
/// retry.settle(attempt.run(block).await)?; }`.
pub struct Retry {
    ctx: RecipeContext,
    left: u64,
    done: bool,
    started: bool,
}

impl Retry {
    /// The scope of the next attempt, after the loop's pause and cancel point; `None`
    /// once an attempt succeeded.
    pub async fn next(&mut self) -> Result<Option<Within>, Failure> {
        if self.done || self.left == 0 {
            return Ok(None);
        }
        if self.started {
            self.ctx.iteration().await?;
        }
        self.started = true;
        self.left -= 1;
        Ok(Some(self.ctx.scope(None)))
    }

    /// The outcome of an attempt (whose scope withdrew what it asked for if it
    /// failed): the failure of the last one allowed is the statement's.
    pub fn settle(&mut self, outcome: Result<(), Failure>) -> Result<(), Failure> {
        match outcome {
            Ok(()) => {
                self.done = true;
                Ok(())
            }
            Err(failure) if self.left == 0 => Err(failure),
            Err(_) => Ok(()),
        }
    }
}

/// One `within` statement under way (LANGUAGE.md §7.1): its deadline, and what the
/// statement has asked for so far. A statement bounded this way that fails, by its
/// deadline (`Timeout`) or otherwise, withdraws every constraint and assertion it made,
/// those of a recipe it called included, before its failure goes on: a `let ok = make
/// (p) within 2.0` that gave up leaves no constraint behind for the rest of the body.
/// What it made and succeeded lives on as usual (an `ensure` held in time, the
/// constraints of a called recipe that ended in time).
pub struct Within {
    ctx: RecipeContext,
    /// `None`: beyond what the clock can represent, never reached.
    deadline: Option<tokio::time::Instant>,
    scope: WithinScope,
}

impl Within {
    /// The context the bounded statement runs on: the recipe's, recording what it asks.
    pub fn context(&self) -> RecipeContext {
        self.ctx.clone()
    }

    /// Runs the statement's future until the deadline; at the deadline it is dropped
    /// (an action is cancelled, a `wait` stops) and the statement fails with
    /// `Timeout`.
    pub async fn run<T>(
        &self,
        work: impl Future<Output = Result<T, Failure>>,
    ) -> Result<T, Failure> {
        let outcome = match self.deadline {
            Some(deadline) => tokio::time::timeout_at(deadline, work)
                .await
                .unwrap_or_else(|_| Err(self.ctx.failure(FailureKind::Timeout))),
            None => work.await,
        };
        if outcome.is_err() {
            self.withdraw();
        }
        outcome
    }

    /// `r() within b`: the body of `r` is bounded; its `end` block runs however the
    /// body ended, the deadline passed or not, as for any recipe.
    pub async fn call_recipe(&self, name: &str) -> Result<(), Failure> {
        self.ctx.gated().await?;
        let (body, end) = self.ctx.recipe_named(name)?;
        let result = self.run(Box::pin(body(self.ctx.clone()))).await;
        if let Some(end) = end {
            Box::pin(end(self.ctx.clone())).await?;
        }
        result
    }

    fn withdraw(&self) {
        let made = std::mem::take(&mut *self.scope.lock().unwrap_or_else(|e| e.into_inner()));
        for id in made {
            let _ = self.ctx.send(RecipeMsg::Abort {
                run: self.ctx.inner.run,
                id,
            });
        }
    }
}

/// An action called by a recipe sets and reads the recipe's agent (crate::action).
impl AgentVariables for RecipeContext {
    fn set<'a>(&'a self, var: &'a str, value: Value) -> SetFuture<'a> {
        Box::pin(RecipeContext::set(self, var, value))
    }

    fn get(&self, var: &str) -> Option<Value> {
        RecipeContext::get(self, var)
    }

    fn values(&self) -> Vec<(String, Value)> {
        let agent = &self.inner.agent;
        let view = self.inner.view.borrow();
        (view.iter())
            .filter(|(var, _)| var.agent == *agent)
            .map(|(var, value)| (var.var.to_string(), value.clone()))
            .collect()
    }
}
