//! An agent's peers: who it talks to, the variables it shares and subscribes to, and
//! what its targets tell it about the constraints it sent.
//!
//! It owns the peer table (an inbox per agent met, found once in the directory and
//! then kept), the subscriptions both ways, the agent's own variables as the loop
//! changes them, and the handling of a target's updates and of a peer's end. A peer is
//! watched from the first time it is met: a helper task waits for its inbox to close
//! and ends with `Note::TargetDown`, so an agent that disappears turns what depends on
//! it into *agent down* (docs/DESIGN.md, §6) whether it ran in this process or another.
//! Why one layer: all of this is what crosses between agents; the logic and execution
//! layers above only see values changed and constraints answered.

use std::sync::Arc;

use tokio::sync::oneshot;

use super::{Agent, Answer, Negotiation, Note};
use crate::constraint::{ConstraintId, ConstraintKind};
use crate::expr::VarRef;
use crate::failure::{Failure, FailureKind};
use crate::mailbox::{AgentName, Inbox, Msg, Update};
use crate::model::VarKind;
use crate::record::Event;
use crate::value::Value;

impl Agent {
    /// The inbox of `agent`, found in the directory the first time and watched from
    /// then on.
    pub(super) fn peer(&mut self, agent: &str) -> Option<Inbox> {
        if let Some(p) = self.peers.get(agent) {
            return Some(p.clone());
        }
        let inbox = self.directory.inbox(agent)?;
        self.peers.insert(inbox.name.clone(), inbox.clone());
        if *agent != *self.name {
            // An agent that disappears turns what depends on it into "agent down".
            let watched = inbox.clone();
            self.helpers.spawn(async move {
                watched.closed().await;
                Note::TargetDown {
                    agent: watched.name,
                }
            });
        }
        Some(inbox)
    }

    /// Subscribes to the remote variables among `vars`; false if an agent is unknown.
    pub(super) fn subscribe(&mut self, vars: &[VarRef]) -> bool {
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

    /// Subscribes to the other agents' variables its tasks and recipes read (those of
    /// agents it can reach); the ones subscribed whose value has not arrived yet.
    pub(super) fn watch_model_reads(&mut self) -> Vec<VarRef> {
        let reads = Arc::clone(&self.model_reads);
        self.subscribe(&reads);
        let view = self.view.borrow();
        reads
            .iter()
            .filter(|v| self.subscribed.contains(*v) && !view.contains_key(*v))
            .cloned()
            .collect()
    }

    pub(super) fn on_subscribe(&mut self, var: Arc<str>, subscriber: Inbox) {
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

    /// A subscribed variable of a peer changed.
    pub(super) fn on_var_changed(&mut self, var: VarRef, value: Value) {
        self.view.send_modify(|v| {
            v.insert(var.clone(), value);
        });
        self.monitor(Some(&var));
    }

    /// The value of one of this agent's variables, unless it is private.
    pub(super) fn on_read(&self, var: Arc<str>, reply: oneshot::Sender<Option<Value>>) {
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

    /// Tells subscribers, then re-checks what depends on values.
    pub(super) fn changed(&mut self, var: &Arc<str>) {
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
            if let Some(subs) = self.subscribers.get_mut(var) {
                // A subscriber that stopped is forgotten.
                subs.retain(|s| {
                    s.send(Msg::VarChanged {
                        var: key.clone(),
                        value: value.clone(),
                    })
                });
            }
            self.monitor(Some(&key));
        }
    }

    pub(super) fn set_own(&mut self, var: &VarRef, value: Value) {
        self.view.send_modify(|v| {
            v.insert(var.clone(), value);
        });
        self.changed(&var.var);
    }

    /// A target's news of a constraint this agent sent.
    pub(super) fn on_update(&mut self, id: ConstraintId, update: Update) {
        let Some(sent) = self.sent.get_mut(&id) else {
            return;
        };
        let run = sent.run;
        match update {
            Update::Holding | Update::Succeeded => {
                let answer = std::mem::replace(&mut sent.answer, Answer::Held);
                if let Answer::Awaited { waiter, .. } = answer {
                    let _ = waiter.send(Ok(id));
                }
                if update == Update::Succeeded {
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
                if sent.kind == ConstraintKind::Ensure
                    && matches!(sent.answer, Answer::Held)
                    && let Some(r) = self.runs.get_mut(&run)
                {
                    r.paused_by.insert(id);
                    self.refresh_pauses(run);
                }
            }
            Update::HoldingAgain => {
                if let Some(r) = self.runs.get_mut(&run) {
                    r.paused_by.remove(&id);
                    self.refresh_pauses(run);
                }
            }
            Update::Failed(f) => {
                let conflict = matches!(f.kind, FailureKind::Conflict { .. });
                if conflict
                    && let Answer::Awaited { negotiation, .. } = &mut sent.answer
                    && *negotiation == Negotiation::NotTried
                {
                    *negotiation = Negotiation::Tried;
                    return self.negotiate(id, &f);
                }
                self.sent_failed(id, f);
            }
        }
    }

    /// A peer is gone: what this agent sent it fails, what it asked of this agent is
    /// released.
    pub(super) fn on_target_down(&mut self, agent: AgentName) {
        self.record(Event::AgentDown {
            agent: agent.to_string(),
        });
        self.peers.remove(&agent);
        self.subscribed.retain(|v| *v.agent != *agent);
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
}
