//! The constraints this agent's recipes send (docs/DESIGN.md, §3.3).
//!
//! It owns the table of sent constraints: a recipe's `make` or `ensure` comes in as
//! `RecipeMsg::Post`, is recorded and delivered to its target, and stays in the table
//! with its run, its last answer and whether it is paused, until it succeeds, fails,
//! or is released (by `abort`, or by its run's teardown). A constraint that cannot be
//! delivered fails at once as *agent down*. Why its own layer: the execution layer
//! orders these constraints (what follows a failed ensure waits) and the peers layer
//! hears their answers, but only this table says what the agent has asked of others,
//! which is what must be released so that no constraint outlives its recipe.

use std::sync::Arc;

use tokio::sync::oneshot;

use super::{Agent, Answer, Cancel, Negotiation, Sent, Stage, Suspension};
use crate::constraint::{ConstraintId, ConstraintKind};
use crate::context::RunId;
use crate::expr::Expr;
use crate::failure::{ErrorContext, Failure, FailureKind, ProvenanceStack};
use crate::mailbox::{AgentName, Msg, Request, Update};
use crate::record::SentRecord;

impl Agent {
    /// A recipe of run `run` sends constraint `id`; `reply` has its first answer.
    pub(super) fn post(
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
        if let Stage::Teardown { .. } = r.stage {
            return;
        }
        let target = goal.target(&self.name).unwrap_or_else(|| self.name.clone());
        let provenance = r.provenance.clone();
        r.sent.push(id);
        let context = r.context.clone();
        let recipe = self.model.recipe_decl(r.recipe).name.clone();
        let serving = r.serving;
        self.sent.insert(
            id,
            Sent {
                target: AgentName::from(target.clone()),
                kind,
                goal: goal.clone(),
                run,
                answer: Answer::Awaited {
                    waiter: reply,
                    negotiation: Negotiation::NotTried,
                },
                suspension: Suspension::Running,
                provenance: provenance.clone(),
                context: context.clone(),
            },
        );
        self.directory.recorder.record_sent(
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
        self.deliver(id, &target, goal, kind, provenance, context);
    }

    /// Sends the request for `id` to its target; a target that cannot be reached
    /// fails it as down.
    pub(super) fn deliver(
        &mut self,
        id: ConstraintId,
        target: &str,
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
        let delivered = match self.peers.get(target) {
            Some(p) => p.send(Msg::Constrain(req)),
            None => self
                .peer(target)
                .is_some_and(|p| p.send(Msg::Constrain(req))),
        };
        if !delivered {
            let f = Failure::new(
                target,
                FailureKind::AgentDown {
                    agent: target.to_string(),
                },
            );
            self.on_update(id, Update::Failed(f));
        }
    }

    /// Releases `id` at its target; the acknowledgement to wait for, if any.
    pub(super) fn release_sent(&mut self, id: ConstraintId) -> Option<oneshot::Receiver<()>> {
        let sent = self.sent.remove(&id)?;
        let (tx, rx) = oneshot::channel();
        let peer = self.peer(&sent.target)?;
        peer.send(Msg::Release { id, ack: Some(tx) }).then_some(rx)
    }

    /// `abort x`: the recipe of `run` releases what it sent or asserted as `id`.
    pub(super) fn abort_sent(&mut self, run: RunId, id: ConstraintId) {
        if let Some(rx) = self.release_sent(id) {
            drop(rx);
        }
        if let Some(r) = self.runs.get_mut(&run) {
            r.asserts.retain(|(a, _)| *a != id);
            r.paused_by.remove(&id);
            self.refresh_pauses(run);
        }
    }

    /// A constraint sent failed (`cause`): its recipe is told, or, if it was an ensure
    /// already held, its run fails (§3.3).
    pub(super) fn sent_failed(&mut self, id: ConstraintId, cause: Failure) {
        let Some(sent) = self.sent.remove(&id) else {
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
        match sent.answer {
            Answer::Awaited { waiter, .. } => {
                let _ = waiter.send(Err(failure));
                self.refresh_pauses(run);
            }
            Answer::Held => self.cancel_run(run, Cancel::Failed(failure)),
        }
    }
}
