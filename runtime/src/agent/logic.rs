//! The logic layer (docs/DESIGN.md, §3.1): whether this agent accepts a constraint,
//! how it plans for it, and what it watches once accepted.
//!
//! It owns the table of served constraints and their life cycle: a constraint comes in
//! (`on_constrain`, or a make offered at once, `on_probe`), is decided on the values
//! known (does it hold? does it clash with an active one?), planned with the reasoner,
//! and its plan advanced step by step; the execution layer carries out each task step
//! and reports back. Monitoring re-checks ensures, values waited for and assertions
//! after a change. The requester's pause, resume and release end here too. Why here:
//! these are the decisions that depend on the truth of goals, and only they call the
//! reasoner's consistency check or planner for a served constraint.

use std::collections::{BTreeSet, VecDeque};
use std::sync::Arc;

use tokio::sync::oneshot;

use super::{Activity, Agent, Cancel, Served, Stage, Standing, Suspension, TaskExec};
use crate::constraint::{ConstraintId, ConstraintKind, LifeState};
use crate::context::{Bindings, RunId, View};
use crate::expr::{Expr, Scope, VarRef};
use crate::failure::{Failure, FailureKind};
use crate::mailbox::{LiveConstraint, Msg, Probe, Request, Update};
use crate::model::TaskId;
use crate::reasoner::{NoPlan, Step};
use crate::record::Event;
use crate::schema;
use crate::value::{EvalError, Value};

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

impl Agent {
    pub(super) fn holds(&self, e: &Expr) -> Result<bool, EvalError> {
        e.holds(&*self.view.borrow(), &self.directory.domain)
    }

    /// A goal that holds on this agent's own values (§3.1 step 1): a make of it is
    /// answered at once, with nothing to watch, to subscribe to, or to keep. One walk
    /// of the term: a variable of another agent is not known here.
    fn holds_at_once(&self, goal: &Expr) -> bool {
        let own = OwnValues {
            agent: &self.name,
            view: &self.view.borrow(),
        };
        goal.holds(&own, &self.directory.domain) == Ok(true)
    }

    pub(super) fn on_probe(&mut self, probe: Probe) {
        // A recipe cancelled meanwhile is not answered, nor its make recorded.
        if probe.answer.is_closed() || !self.holds_at_once(&probe.sent.goal) {
            let _ = probe.answer.send(false);
            return;
        }
        self.directory
            .recorder
            .record_answered_at_once(&probe.from, probe.sent);
        let _ = probe.answer.send(true);
    }

    pub(super) fn on_constrain(&mut self, req: Request) {
        let id = req.id;
        if req.kind == ConstraintKind::Make && self.holds_at_once(&req.goal) {
            let transition = |state| Event::Transition {
                id,
                state,
                failure: None,
            };
            self.directory.recorder.record_all_as(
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
        if let Err(kind) = schema::check(&req.goal, &*self.directory, &self.directory.domain) {
            return self.refuse(&req, kind);
        }
        // Watch the requester too: if it disappears, what it asked for is released.
        self.peer(&req.from.name);
        let reads = req.goal.reads();
        let unknown: Vec<String> = if self.subscribe(&reads) {
            Vec::new()
        } else {
            reads
                .iter()
                .filter(|r| self.directory.inbox(&r.agent).is_none())
                .map(|r| r.to_string())
                .collect()
        };
        self.served.insert(
            id,
            Served {
                req,
                reads,
                standing: Standing::Active(Activity::Pending),
                excluded: BTreeSet::new(),
                failures: Vec::new(),
                plan: VecDeque::new(),
                exec: None,
                run: None,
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

    /// A constraint that names what does not exist fails as it comes in: nothing is
    /// served, watched or subscribed to for it (docs/DESIGN.md, §3.1 step 0).
    fn refuse(&self, req: &Request, kind: FailureKind) {
        let id = req.id;
        let failure = Failure::new(&self.name, kind).on(id, &req.goal);
        self.record_end(id, LifeState::Failed, Some(failure.clone()));
        req.from.send(Msg::Update {
            id,
            update: Update::Failed(failure),
        });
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
                    s.standing.set_activity(Activity::AwaitingValues);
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
            .filter(|(other, o)| **other != id && !o.standing.is_releasing())
            .map(|(other, o)| (*other, &*o.req.goal))
            .collect();
        let clash = self.reasoner.conflict(&goal, &active).and_then(|c| {
            let o = self.served.get(&c.with)?;
            Some((
                c.with,
                o.req.goal.to_string(),
                o.req.provenance.to_vec(),
                c.reason,
            ))
        });
        if let Some((with, with_goal, provenance, proof)) = clash {
            return self.fail(
                id,
                FailureKind::Conflict {
                    with,
                    with_goal,
                    provenance,
                    proof,
                },
                Vec::new(),
            );
        }
        if self.awaits_model_values(id) {
            return;
        }
        self.replan(id);
    }

    /// Before the first plan: the other agents' variables the tasks and recipes read
    /// are subscribed to, and the decision waits for their values (`monitor` comes
    /// back here), so that their pres are evaluated on live values.
    fn awaits_model_values(&mut self, id: ConstraintId) -> bool {
        let missing = self.watch_model_reads();
        let Some(s) = self.served.get_mut(&id) else {
            return false;
        };
        if missing.is_empty() {
            return false;
        }
        for var in missing {
            if !s.reads.contains(&var) {
                s.reads.push(var);
            }
        }
        s.standing.set_activity(Activity::AwaitingValues);
        true
    }

    pub(super) fn replan(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        let view = self.view.borrow().clone();
        let excluded: BTreeSet<usize> = (s.excluded.iter().copied())
            .chain(self.model.unavoidable_tasks(&s.avoid))
            .map(|t| t.0)
            .collect();
        let goal = s.req.goal.clone();
        let held = self.held(id);
        let held: Vec<(ConstraintId, &Expr)> = held.iter().map(|(i, e)| (*i, &**e)).collect();
        let planned = self.reasoner.plan(&view, &goal, &excluded, &held);
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        match planned {
            Err(NoPlan::Breaks { with }) => {
                let causes = s.failures.clone();
                match self.conflict_with(with) {
                    Some(conflict) => self.fail(id, conflict, causes),
                    None => self.fail(id, NoPlan::Breaks { with }.into_kind(), causes),
                }
            }
            Err(no) => {
                let causes = s.failures.clone();
                self.fail(id, no.into_kind(), causes)
            }
            Ok(steps) => {
                let names = steps.iter().map(|st| st.describe(&self.model)).collect();
                s.plan = steps.into();
                self.record(Event::Planned { id, steps: names });
                self.advance(id);
            }
        }
    }

    /// The ensures this agent holds for others, but `except`: what a plan for another
    /// constraint must not make false (docs/DESIGN.md, §3.1 step 3).
    pub(super) fn held(&self, except: ConstraintId) -> Vec<(ConstraintId, Arc<Expr>)> {
        (self.served.iter())
            .filter(|(other, o)| {
                **other != except
                    && o.req.kind == ConstraintKind::Ensure
                    && o.standing.life().is_holding()
            })
            .map(|(other, o)| (*other, o.req.goal.clone()))
            .collect()
    }

    /// A conflict with the served constraint `with`, carrying its provenance (§5):
    /// every plan would make it false.
    fn conflict_with(&self, with: ConstraintId) -> Option<FailureKind> {
        let o = self.served.get(&with)?;
        let with_goal = o.req.goal.to_string();
        Some(FailureKind::Conflict {
            with,
            proof: format!("every plan makes the held `{with_goal}` false on the way"),
            with_goal,
            provenance: o.req.provenance.to_vec(),
        })
    }

    /// Carries out the plan until a task step needs a recipe (or the plan is done).
    pub(super) fn advance(&mut self, id: ConstraintId) {
        loop {
            let Some(s) = self.served.get_mut(&id) else {
                return;
            };
            if matches!(s.standing, Standing::Paused(_)) || s.run.is_some() {
                return;
            }
            match s.plan.pop_front() {
                None => return self.plan_done(id),
                Some(Step::Assign(var, value)) => self.set_own(&var, value),
                Some(Step::Task(task, terms)) => {
                    let mut context = s.req.context.clone();
                    for f in &s.failures {
                        context.push(f.clone());
                    }
                    let bindings = match self.bind_params(&terms) {
                        Ok(bindings) => bindings,
                        Err(reason) => return self.unbindable(id, TaskId(task), reason),
                    };
                    let Some(s) = self.served.get_mut(&id) else {
                        return;
                    };
                    s.exec = Some(TaskExec {
                        task: TaskId(task),
                        bindings,
                        context,
                        tried: BTreeSet::new(),
                    });
                    return self.choose_and_run(id);
                }
            }
        }
    }

    /// The values of a step's parameters, its bound terms read now (a variable's
    /// value when the step starts, not when it was planned).
    fn bind_params(&self, terms: &[(Arc<str>, Expr)]) -> Result<Bindings, String> {
        let view = self.view.borrow();
        (terms.iter())
            .map(
                |(param, term)| match term.eval(&*view, &self.directory.domain) {
                    Ok(value) => Ok((param.clone(), value)),
                    Err(e) => Err(format!(
                        "the parameter `{param}` = `{term}` has no value: {e}"
                    )),
                },
            )
            .collect()
    }

    /// A step whose parameters have no value cannot run: the task fails for this
    /// constraint, and the agent plans without it, as when no recipe is left.
    fn unbindable(&mut self, id: ConstraintId, task: TaskId, reason: String) {
        let name = self.model.task_decl(task).name.clone();
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        let kind = FailureKind::Unsatisfiable {
            reasons: vec![reason],
        };
        s.failures
            .push(Failure::new(&self.name, kind).in_task(Some(&name)));
        s.excluded.insert(task);
        s.plan.clear();
        self.replan(id);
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
        match (s.req.kind, s.standing.life()) {
            (ConstraintKind::Make, _) => {
                self.record_end(id, LifeState::Succeeded, None);
                self.notify(id, Update::Succeeded);
                self.served.remove(&id);
                self.reasoner.forget(id);
            }
            (ConstraintKind::Ensure, LifeState::Pending) => {
                self.transition(id, Standing::Active(Activity::Holding));
                self.notify(id, Update::Holding);
            }
            (ConstraintKind::Ensure, LifeState::TemporarilyFailed) => {
                self.transition(id, Standing::Active(Activity::HoldingAgain));
                self.notify(id, Update::HoldingAgain);
            }
            _ => {}
        }
    }

    /// Moves a served constraint to `standing`, and records the transition.
    pub(super) fn transition(&mut self, id: ConstraintId, standing: Standing) {
        let state = standing.life();
        if let Some(s) = self.served.get_mut(&id) {
            s.standing = standing;
        }
        self.record(Event::Transition {
            id,
            state,
            failure: None,
        });
    }

    /// Records that a served constraint succeeded or failed; the caller removes it.
    fn record_end(&self, id: ConstraintId, state: LifeState, failure: Option<Failure>) {
        self.record(Event::Transition { id, state, failure });
    }

    pub(super) fn notify(&self, id: ConstraintId, update: Update) {
        if let Some(s) = self.served.get(&id) {
            s.req.from.send(Msg::Update { id, update });
        }
    }

    pub(super) fn fail(&mut self, id: ConstraintId, kind: FailureKind, causes: Vec<Failure>) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        let failure = Failure::new(&self.name, kind)
            .on(id, &s.req.goal)
            .with_causes(causes);
        self.record_end(id, LifeState::Failed, Some(failure.clone()));
        self.notify(id, Update::Failed(failure));
        self.reasoner.forget(id);
        if let Some(s) = self.served.remove(&id)
            && let Some(run) = s.run
        {
            self.cancel_run(run, Cancel::Released);
        }
    }

    pub(super) fn on_release(&mut self, id: ConstraintId, ack: Option<oneshot::Sender<()>>) {
        let Some(s) = self.served.get_mut(&id) else {
            if let Some(ack) = ack {
                let _ = ack.send(());
            }
            return;
        };
        if let Standing::Releasing { acks } = &mut s.standing {
            acks.extend(ack);
            return;
        }
        s.plan.clear();
        let run = s.run;
        let acks = ack.into_iter().collect();
        self.transition(id, Standing::Releasing { acks });
        match run {
            Some(run) => self.cancel_run(run, Cancel::Released),
            None => self.finish_release(id),
        }
    }

    pub(super) fn finish_release(&mut self, id: ConstraintId) {
        self.reasoner.forget(id);
        if let Some(s) = self.served.remove(&id)
            && let Standing::Releasing { acks } = s.standing
        {
            for ack in acks {
                let _ = ack.send(());
            }
        }
    }

    pub(super) fn on_pause(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        let Standing::Active(activity) = s.standing else {
            return;
        };
        let run = s.run;
        self.transition(id, Standing::Paused(activity));
        if let Some(run) = run
            && let Some(r) = self.runs.get_mut(&run)
        {
            r.requested = Suspension::Paused;
            self.refresh_pauses(run);
        }
    }

    pub(super) fn on_resume(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        let Standing::Paused(back) = s.standing else {
            return;
        };
        let run = s.run;
        self.transition(id, Standing::Active(back));
        match run.and_then(|run| self.runs.get_mut(&run).map(|r| (run, r))) {
            Some((run, r)) => {
                r.requested = Suspension::Running;
                self.refresh_pauses(run);
            }
            None => self.advance(id),
        }
        self.monitor(None);
    }

    /// Ensures are monitored; values waited for are re-checked; assertions enforced.
    /// After a change of `changed`, only what reads it (a term's truth depends on the
    /// variables it reads alone); `None`: everything.
    pub(super) fn monitor(&mut self, changed: Option<&VarRef>) {
        let affected = |reads: &[VarRef]| changed.is_none_or(|v| reads.contains(v));
        let waiting: Vec<ConstraintId> = self
            .served
            .iter()
            .filter(|(_, s)| {
                s.standing.activity() == Some(Activity::AwaitingValues) && affected(&s.reads)
            })
            .map(|(id, _)| *id)
            .collect();
        for id in waiting {
            if let Some(s) = self.served.get_mut(&id) {
                s.standing.set_activity(Activity::Pending);
            }
            self.decide(id);
        }
        let ensures: Vec<(ConstraintId, LifeState, bool)> = self
            .served
            .iter()
            .filter(|(_, s)| {
                s.req.kind == ConstraintKind::Ensure
                    && !matches!(s.standing.activity(), None | Some(Activity::AwaitingValues))
                    && affected(&s.reads)
            })
            .map(|(id, s)| {
                let idle = s.run.is_none() && s.plan.is_empty();
                (*id, s.standing.life(), idle)
            })
            .collect();
        for (id, state, idle) in ensures {
            let Some(s) = self.served.get(&id) else {
                continue;
            };
            let holds = self.holds(&s.req.goal) == Ok(true);
            match (state, holds) {
                (LifeState::Holding | LifeState::HoldingAgain, false) => {
                    self.transition(id, Standing::Active(Activity::TemporarilyFailed));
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
            .filter(|(_, r)| matches!(r.stage, Stage::Body { .. }) && r.cancel.is_none())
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

    /// The constraints served here that are alive, as `System::live_constraints` lists
    /// them.
    pub(super) fn live(&self) -> Vec<LiveConstraint> {
        self.served
            .iter()
            .filter(|(_, s)| !s.standing.is_releasing())
            .map(|(id, s)| LiveConstraint {
                id: *id,
                kind: s.req.kind,
                from: s.req.from.name.to_string(),
                to: self.name.to_string(),
                goal: s.req.goal.to_string(),
                state: s.standing.life(),
            })
            .collect()
    }
}
