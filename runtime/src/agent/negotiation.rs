//! Negotiation on conflicts (docs/DESIGN.md, §5).
//!
//! When a constraint this agent sent is refused because it clashes with one its target
//! already serves, the agent asks the agents up the blocking constraint's provenance,
//! nearest first, whether they can do without it. The walk waits on answers, so it
//! runs in a helper task that ends with `Note::NegotiationDone`; the conflict is kept
//! meanwhile, and the constraint is delivered again if someone gave way, or fails with
//! the conflict. Asked in turn, an agent answers with a dry run: another recipe for the
//! task that leads to the blocker, or else another plan, neither constraining the agent
//! to avoid. A "yes" cancels the run concerned and is sent only once the run is torn
//! down (`switch_done`, `replan_done`), so the blocking constraint is gone when the
//! asker hears it. Why its own layer: it is the one conversation between agents that
//! is not about one constraint's life cycle, and it touches the others only through
//! their methods (choose, plan, cancel a run, deliver).

use std::collections::BTreeSet;

use tokio::sync::oneshot;

use super::{Agent, Cancel, Note};
use crate::constraint::ConstraintId;
use crate::context::RunId;
use crate::expr::{Expr, VarRef};
use crate::failure::{ErrorContext, Failure, FailureKind};
use crate::mailbox::Msg;
use crate::model::{AgentModel, RecipeId, TaskId};
use crate::reasoner::Step;
use crate::record::{Event, SentRecord};

/// What a negotiation's dry run found instead of the work that leads to the blocking
/// constraint.
enum Alternative {
    /// Another recipe for the same task.
    Recipe(RecipeId),
    /// Another plan for the constraint served.
    Plan(Vec<Step>),
}

impl Alternative {
    /// As the negotiation's answer names it.
    fn describe(&self, model: &AgentModel) -> String {
        match self {
            Alternative::Recipe(r) => model.recipe_decl(*r).name.to_string(),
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

impl Agent {
    /// Walks up the provenance of the blocking constraint, nearest first.
    pub(super) fn negotiate(&mut self, id: ConstraintId, conflict: &Failure) {
        let FailureKind::Conflict { provenance, .. } = &conflict.kind else {
            return;
        };
        let mut asks = Vec::new();
        let mut avoid = conflict.agent.clone();
        for link in provenance {
            let Some(serving) = link.serving else { break };
            let Some(peer) = self.directory.inbox(&link.agent) else {
                break;
            };
            asks.push((peer, serving, avoid.clone()));
            avoid = link.agent.clone();
        }
        let (recorder, name) = (self.directory.recorder.clone(), self.name.clone());
        self.helpers.spawn(async move {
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
                    return Note::NegotiationDone { id, switched: true };
                }
            }
            Note::NegotiationDone {
                id,
                switched: false,
            }
        });
        self.pending_conflicts.insert(id, conflict.clone());
    }

    pub(super) fn on_negotiation_done(&mut self, id: ConstraintId, switched: bool) {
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
        self.directory.recorder.record_sent(
            &self.name,
            SentRecord {
                id,
                kind,
                to: target.shared().clone(),
                goal: goal.clone(),
                recipe: self
                    .runs
                    .get(&sent.run)
                    .map(|r| self.model.recipe_decl(r.recipe).name.clone()),
                serving: self.runs.get(&sent.run).map(|r| r.serving),
                avoid: context.failing_agents(),
            },
        );
        self.deliver(id, &target, goal, kind, provenance, context);
    }

    /// A dry run: another recipe for the task that serves `serving`, or else another
    /// plan for `serving`, that does not constrain `avoid` (docs/DESIGN.md, §5). Nothing
    /// running is disturbed unless the answer is yes.
    pub(super) fn on_negotiate(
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
    fn other_recipe(&self, serving: ConstraintId, avoid: &str) -> Option<(RunId, RecipeId)> {
        let s = self.served.get(&serving)?;
        let run = s.run?;
        let r = self.runs.get(&run)?;
        let exec = s.exec.as_ref()?;
        let mut skip = exec.tried.clone();
        skip.insert(r.recipe);
        let mut avoided = s.avoid.clone();
        avoided.insert(avoid.to_string());
        let (alt, _) = self.choose(exec.task, &exec.bindings, &exec.context, &skip, &avoided);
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
        let excluded: BTreeSet<usize> = (s.excluded.iter().copied())
            .chain([task])
            .chain(self.model.unavoidable_tasks(&avoided))
            .map(|t| t.0)
            .collect();
        let given_up: BTreeSet<VarRef> = (self.model.task_decl(task).post.iter())
            .flat_map(|c| c.term.reads())
            .collect();
        let mut view = self.view.borrow().clone();
        view.retain(|var, _| !given_up.contains(var));
        let goal = s.req.goal.clone();
        let held = self.held(serving);
        let held: Vec<(ConstraintId, &Expr)> = held.iter().map(|(i, e)| (*i, &**e)).collect();
        let steps = self.reasoner.plan(&view, &goal, &excluded, &held).ok()?;
        (!steps.is_empty()).then_some((run, steps))
    }

    /// The run given up for a negotiation is torn down: its task goes on with recipe
    /// `to`, and the asker hears the switch.
    pub(super) fn switch_done(
        &mut self,
        serving: ConstraintId,
        task: TaskId,
        from: RecipeId,
        context: ErrorContext,
        to: RecipeId,
        reply: oneshot::Sender<Option<String>>,
    ) {
        let Some(s) = self.served.get_mut(&serving) else {
            let _ = reply.send(None);
            return;
        };
        if let Some(exec) = &mut s.exec {
            exec.tried.insert(from);
        }
        let switched_from = self.model.recipe_decl(from).name.to_string();
        self.record(Event::RecipeChosen {
            serving: Some(serving),
            task: self.model.task_decl(task).name.to_string(),
            recipe: self.model.recipe_decl(to).name.to_string(),
            rejected: vec![(switched_from, "negotiation: switched away".to_string())],
        });
        self.start_run(serving, task, to, context);
        let _ = reply.send(Some(self.model.recipe_decl(to).name.to_string()));
    }

    /// The run given up for a negotiation is torn down: the constraint it served goes
    /// on with the other plan, and the asker hears it.
    pub(super) fn replan_done(
        &mut self,
        serving: ConstraintId,
        steps: Vec<Step>,
        avoid: String,
        reply: oneshot::Sender<Option<String>>,
    ) {
        let Some(s) = self.served.get_mut(&serving) else {
            let _ = reply.send(None);
            return;
        };
        s.avoid.insert(avoid);
        s.exec = None;
        let names: Vec<String> = steps.iter().map(|st| st.describe(&self.model)).collect();
        let answer = plan_answer(&names);
        s.plan = steps.into();
        self.record(Event::Planned {
            id: serving,
            steps: names,
        });
        self.advance(serving);
        let _ = reply.send(Some(answer));
    }
}
