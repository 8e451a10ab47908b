//! The execution layer (docs/DESIGN.md, §3.2, §3.3): which recipe carries out a task
//! step, its run from body to teardown, and the causality of the ensures it sent.
//!
//! It owns the runs: it chooses a recipe (preconditions, preference, the error
//! context's failing agents, what a negotiation avoids), starts its body as a task of
//! the agent's `recipes` set with a context of its own, and follows it through its
//! stages: body, `end` block, teardown (every constraint the run sent released, and
//! the releases acknowledged by a helper task that ends with `Note::TornDown`). Only
//! then is the outcome used: a task's post checked, the task's result given back to
//! the logic layer, or the negotiation's switch carried out. It also holds each run's
//! gate: what follows a temporarily failed ensure waits, and so does everything while
//! the constraint served is paused (§3.3). Why one layer: everything here is about a
//! run's life, and nothing here decides whether a goal is accepted.

use std::collections::BTreeSet;

use tokio::sync::watch;
use tokio::task::JoinError;

use super::{Activity, Agent, Cancel, Note, Run, Stage, Standing, Suspension};
use crate::constraint::{ConstraintId, ConstraintKind};
use crate::context::{Bindings, ContextParts, RecipeContext, RunId, View};
use crate::expr::{Expr, Scope, VarRef};
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::mailbox::{Msg, Update};
use crate::model::{Condition, RecipeId, TaskId};
use crate::record::Event;
use crate::value::Value;

/// The error context as recipe `Pre` reads it, over the agent's values.
struct PreScope<'a> {
    view: &'a View,
    context: &'a ErrorContext,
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
    /// The best applicable recipe for the task, and why the others were not taken.
    pub(super) fn choose(
        &self,
        task: TaskId,
        bindings: &Bindings,
        context: &ErrorContext,
        skip: &BTreeSet<RecipeId>,
        avoid: &BTreeSet<String>,
    ) -> (Option<RecipeId>, Vec<(String, String)>) {
        let view = self.view.borrow();
        let scope = PreScope {
            view: &view,
            context,
        };
        let failing = context.failing_agents();
        let mut rejected = Vec::new();
        let mut best: Option<(usize, i64, RecipeId)> = None;
        for r in self.model.recipes_of(task) {
            let recipe = self.model.recipe_decl(r);
            let name = recipe.name.to_string();
            if let Some(pre) = (recipe.pre.iter())
                .find(|c| c.holds_bound(&scope, &self.directory.domain, bindings) != Ok(true))
            {
                let pre = pre.term.bind(bindings);
                rejected.push((name, format!("Pre `{pre}` does not hold")));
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
                    let lost = self.model.recipe_decl(loser);
                    rejected.push((
                        lost.name.to_string(),
                        format!("{} is preferred", recipe.name),
                    ));
                }
                best = Some(key);
            } else if let Some((_, _, winner)) = best {
                let won = self.model.recipe_decl(winner);
                rejected.push((name, format!("{} is preferred", won.name)));
            }
        }
        (best.map(|(_, _, r)| r), rejected)
    }

    pub(super) fn choose_and_run(&mut self, id: ConstraintId) {
        let Some(s) = self.served.get(&id) else {
            return;
        };
        let Some(exec) = &s.exec else { return };
        let task = exec.task;
        let (chosen, rejected) =
            self.choose(task, &exec.bindings, &exec.context, &exec.tried, &s.avoid);
        let task_name = self.model.task_decl(task).name.to_string();
        match chosen {
            Some(r) => {
                self.record(Event::RecipeChosen {
                    serving: Some(id),
                    task: task_name,
                    recipe: self.model.recipe_decl(r).name.to_string(),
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

    pub(super) fn start_run(
        &mut self,
        id: ConstraintId,
        task: TaskId,
        recipe: RecipeId,
        context: ErrorContext,
    ) {
        let requested = match self.served.get(&id).map(|s| &s.standing) {
            Some(Standing::Paused(_)) => Suspension::Paused,
            _ => Suspension::Running,
        };
        self.last_run = self.last_run.next();
        let run = self.last_run;
        let gate = watch::Sender::new(requested == Suspension::Running);
        let to_agent = self.recipe_sender();
        let decl = self.model.recipe_decl(recipe);
        let bindings = (self.served.get(&id))
            .and_then(|s| s.exec.as_ref())
            .map_or_else(|| Bindings::from([]), |exec| exec.bindings.clone());
        let ctx = RecipeContext::new(ContextParts {
            agent: self.name.clone(),
            task: self.model.task_decl(task).name.clone(),
            recipe: decl.name.clone(),
            run,
            serving: id,
            avoid: context.failing_agents(),
            to_agent,
            view: self.view.clone(),
            gate: gate.subscribe(),
            directory: self.directory.clone(),
            book: self.model.clone(),
            bindings,
        });
        let provenance = match self.served.get(&id) {
            Some(s) => s.req.provenance.push(self.name.clone(), id),
            None => ProvenanceStack::new(self.name.clone(), Some(id)),
        };
        let abort = self.recipes.spawn((decl.body)(ctx.clone()));
        self.stages.insert(abort.id(), run);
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
                requested,
                stage: Stage::Body { abort },
                cancel: None,
            },
        );
        if let Some(s) = self.served.get_mut(&id) {
            s.run = Some(run);
        }
    }

    pub(super) fn cancel_run(&mut self, run: RunId, cancel: Cancel) {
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
        if let Stage::Body { abort } = &r.stage {
            abort.abort();
        }
    }

    /// A body or `end` block ended (returned, panicked or was aborted).
    pub(super) fn on_task_done(
        &mut self,
        done: Result<(tokio::task::Id, Result<(), Failure>), JoinError>,
    ) {
        let (task_id, result) = match done {
            Ok((task_id, out)) => (task_id, Ok(out)),
            Err(e) => (e.id(), Err(e)),
        };
        let Some(run) = self.stages.remove(&task_id) else {
            return;
        };
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        let ended = match result {
            Ok(out) => out,
            Err(e) if e.is_panic() => Err(r.ctx.failure(FailureKind::Panic {
                message: panic_message(e),
            })),
            // Cancelled by us: the reason is in `cancel`.
            Err(_) => Ok(()),
        };
        match &r.stage {
            Stage::Body { .. } => {
                let outcome = match &r.cancel {
                    Some(Cancel::Failed(f)) => Err(f.clone()),
                    _ => ended,
                };
                match self.model.recipe_decl(r.recipe).end.clone() {
                    Some(end) => {
                        r.stage = Stage::End { outcome };
                        // `end` runs however the body ended, paused or not.
                        let ctx = r.ctx.with_gate(watch::Sender::new(true).subscribe());
                        // Bounded: a cleanup that hangs must not hold the release.
                        let timed_out = ctx.failure(FailureKind::Timeout);
                        let limit = self.model.end_limit;
                        let handle = self.recipes.spawn(async move {
                            tokio::time::timeout(limit, end(ctx))
                                .await
                                .unwrap_or(Err(timed_out))
                        });
                        self.stages.insert(handle.id(), run);
                    }
                    None => self.teardown(run, outcome),
                }
            }
            Stage::End { outcome } => {
                let outcome = match (ended, outcome) {
                    (Err(f), Ok(())) => Err(f),
                    (_, outcome) => outcome.clone(),
                };
                self.teardown(run, outcome);
            }
            Stage::Teardown { .. } => {}
        }
    }

    /// Releases everything the run sent; `Note::TornDown` follows once all is
    /// acknowledged.
    fn teardown(&mut self, run: RunId, outcome: Result<(), Failure>) {
        let Some(r) = self.runs.get_mut(&run) else {
            return;
        };
        r.stage = Stage::Teardown { outcome };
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
        self.helpers.spawn(async move {
            for ack in acks {
                let _ = ack.await;
            }
            Note::TornDown { run }
        });
    }

    pub(super) fn on_torn_down(&mut self, run: RunId) {
        let Some(r) = self.runs.remove(&run) else {
            return;
        };
        let recipe = self.model.recipe_decl(r.recipe).name.to_string();
        let task = self.model.task_decl(r.task).name.to_string();
        let ended = match r.stage {
            Stage::Teardown { outcome } => outcome,
            _ => Ok(()),
        };
        let outcome = match r.cancel {
            None => ended.and_then(|()| self.check_post(r.task, r.recipe, r.ctx.params())),
            _ => ended,
        };
        self.record(Event::RecipeEnded {
            task,
            recipe,
            failure: outcome.clone().err(),
        });
        if let Some(s) = self.served.get_mut(&r.serving) {
            s.run = None;
        }
        match r.cancel {
            Some(Cancel::Released) => self.finish_release(r.serving),
            Some(Cancel::Switch { to, reply }) => {
                self.switch_done(r.serving, r.task, r.recipe, r.context, to, reply)
            }
            Some(Cancel::Replan {
                steps,
                avoid,
                reply,
            }) => self.replan_done(r.serving, steps, avoid, reply),
            None | Some(Cancel::Failed(_)) => self.task_result(r.serving, r.recipe, outcome),
        }
    }

    /// A body that ended without making its task's post true has failed (§3.2); so
    /// has one that did not make its own `Post` true, the atoms it promises beyond
    /// the task's (LANGUAGE.md §7).
    fn check_post(
        &self,
        task: TaskId,
        recipe: RecipeId,
        bindings: &Bindings,
    ) -> Result<(), Failure> {
        let (decl, recipe_decl) = (self.model.task_decl(task), self.model.recipe_decl(recipe));
        let view = self.view.borrow();
        let unmet =
            |p: &&Condition| p.holds_bound(&*view, &self.directory.domain, bindings) != Ok(true);
        let missed = match decl.post.iter().find(unmet) {
            Some(p) => Some((p, None)),
            None => recipe_decl
                .post
                .iter()
                .filter(|p| !decl.post.iter().any(|q| q.term == p.term))
                .find(unmet)
                .map(|p| (p, Some(recipe_decl.name.to_string()))),
        };
        match missed {
            None => Ok(()),
            Some((p, recipe_post)) => Err(Failure::new(
                &self.name,
                FailureKind::PostConditionNotReached {
                    post: p.term.bind(bindings).to_string(),
                    recipe: recipe_post,
                },
            )
            .in_task(Some(&decl.name))
            .in_recipe(Some(&recipe_decl.name))),
        }
    }

    fn task_result(&mut self, id: ConstraintId, recipe: RecipeId, outcome: Result<(), Failure>) {
        let Some(s) = self.served.get_mut(&id) else {
            return;
        };
        if s.standing.is_releasing() {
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
                if s.req.kind == ConstraintKind::Ensure && s.standing.life().is_holding() {
                    self.transition(id, Standing::Active(Activity::TemporarilyFailed));
                    self.notify(id, Update::TemporarilyFailed);
                }
                self.choose_and_run(id);
            }
        }
    }

    /// `assert (p)`: from now on the run fails if `cond` turns false.
    pub(super) fn on_assert(&mut self, run: RunId, id: ConstraintId, cond: Expr) {
        self.subscribe(&cond.reads());
        if let Some(r) = self.runs.get_mut(&run) {
            r.asserts.push((id, cond));
        }
        self.monitor(None);
    }

    /// Pauses what comes after a temporarily failed ensure (or everything, when the
    /// constraint served is paused), resumes the rest, and sets the gate.
    pub(super) fn refresh_pauses(&mut self, run: RunId) {
        let Some(r) = self.runs.get(&run) else { return };
        let first_blocked = r.sent.iter().position(|id| r.paused_by.contains(id));
        let paused_above = r.requested == Suspension::Paused;
        let mut changes = Vec::new();
        for (i, id) in r.sent.iter().enumerate() {
            let Some(sent) = self.sent.get(id) else {
                continue;
            };
            let pause = if paused_above || first_blocked.is_some_and(|k| i > k) {
                Suspension::Paused
            } else {
                Suspension::Running
            };
            if pause != sent.suspension {
                changes.push((*id, pause));
            }
        }
        let open = !paused_above && r.paused_by.is_empty();
        r.gate.send_replace(open);
        for (id, pause) in changes {
            let Some(sent) = self.sent.get_mut(&id) else {
                continue;
            };
            sent.suspension = pause;
            let target = sent.target.clone();
            if let Some(p) = self.peer(&target) {
                p.send(match pause {
                    Suspension::Paused => Msg::Pause { id },
                    Suspension::Running => Msg::Resume { id },
                });
            }
        }
    }
}
