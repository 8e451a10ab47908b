//! Failures as trees, and the error context that grows from them (docs/DESIGN.md, §4).
//!
//! A failure names where it happened (agent, task, recipe, constraint), what happened
//! (its [`FailureKind`]) and the failures that caused it. Each agent that cannot
//! recover wraps the failure it received in a node of its own before passing it up, so
//! the tree that reaches the mission reads top-down from the mission to the root cause.
//! The [`ErrorContext`] is the set of failures a task has seen: recipe `Pre` reads it
//! (`failure == 3DPath::Path_not_found`) and recipe choice avoids the agents at its
//! leaves (the root causes).

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::constraint::ConstraintId;

/// One step of a provenance stack: `agent` sent the constraint while serving `serving`
/// (`None`: the mission asked).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProvenanceLink {
    pub agent: String,
    pub serving: Option<ConstraintId>,
}

/// The provenance stack a constraint travels with, nearest first, up to the mission.
/// Shared: every constraint sent while serving `c` extends the stack of `c` by one
/// link, one allocation however deep the stack (a copy would cost one per link).
#[derive(Clone, Debug)]
pub(crate) struct ProvenanceStack(Arc<StackLink>);

#[derive(Debug)]
struct StackLink {
    agent: Arc<str>,
    serving: Option<ConstraintId>,
    up: Option<ProvenanceStack>,
}

impl ProvenanceStack {
    /// The stack of what `agent` asks while serving `serving` (`None`: the mission).
    pub fn new(agent: Arc<str>, serving: Option<ConstraintId>) -> Self {
        ProvenanceStack(Arc::new(StackLink {
            agent,
            serving,
            up: None,
        }))
    }

    /// This stack with `agent`, serving `serving`, on top.
    pub fn push(&self, agent: Arc<str>, serving: ConstraintId) -> Self {
        ProvenanceStack(Arc::new(StackLink {
            agent,
            serving: Some(serving),
            up: Some(self.clone()),
        }))
    }

    /// The stack received from another process, nearest first; `None` when empty (a
    /// constraint always has a requester, so an empty stack is a malformed message).
    #[cfg(feature = "zenoh")]
    pub fn from_links(links: Vec<ProvenanceLink>) -> Option<Self> {
        links.into_iter().rev().fold(None, |up, link| {
            Some(ProvenanceStack(Arc::new(StackLink {
                agent: link.agent.into(),
                serving: link.serving,
                up,
            })))
        })
    }

    /// The links, nearest first, as a failure carries them.
    pub fn to_vec(&self) -> Vec<ProvenanceLink> {
        let mut out = Vec::new();
        let mut link = Some(self);
        while let Some(ProvenanceStack(l)) = link {
            out.push(ProvenanceLink {
                agent: l.agent.to_string(),
                serving: l.serving,
            });
            link = l.up.as_ref();
        }
        out
    }
}

/// What kind of name a term got wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NameKind {
    Agent,
    Variable,
    Field,
    Function,
}

impl fmt::Display for NameKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NameKind::Agent => "agent",
            NameKind::Variable => "variable",
            NameKind::Field => "field",
            NameKind::Function => "function",
        })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureKind {
    /// No plan reaches the goal, or no recipe is left for a task.
    Unsatisfiable {
        reasons: Vec<String>,
    },
    /// The planner tried `budget` steps (nodes) and stopped after `explored` of them,
    /// before it found a plan or proved there is none (docs/DESIGN.md, §3.1 step 3).
    /// It proves nothing about the goal: a larger budget
    /// ([`AgentModel::planner_budget`](crate::model::AgentModel::planner_budget)) may
    /// find a plan.
    PlannerBudgetExhausted {
        budget: usize,
        explored: usize,
    },
    /// The term names what does not exist; `nearest` is the name it most likely meant
    /// (the compiler's "did you mean"), written as `name` is.
    UnknownName {
        what: NameKind,
        name: String,
        nearest: Option<String>,
    },
    /// The term puts together values that cannot go together: `expected` where `found`
    /// is (a double compared with a bool, a struct without one of its fields).
    WrongType {
        term: String,
        expected: String,
        found: String,
    },
    /// The constraint contradicts `with`, which the target holds for `provenance`;
    /// `proof` is the logic engine's why, naming the rules it used and any other held
    /// constraint that takes part.
    Conflict {
        with: ConstraintId,
        with_goal: String,
        provenance: Vec<ProvenanceLink>,
        #[serde(default)]
        proof: String,
    },
    /// An action failed, or the recipe ran `fail(E)`: `error` is `A::E`.
    ActionError {
        error: String,
    },
    AssertionViolated {
        assertion: String,
    },
    /// After the body, `post` does not hold: an atom of the task's post, or (`recipe`
    /// names it) one of the recipe's own `Post`.
    PostConditionNotReached {
        post: String,
        #[serde(default)]
        recipe: Option<String>,
    },
    /// A constraint the recipe needed failed (the cause says why).
    ConstraintFailed,
    AgentDown {
        agent: String,
    },
    Timeout,
    Panic {
        message: String,
    },
}

impl FailureKind {
    /// The name a recipe's `Pre` tests this kind by, `roar::timeout` (LANGUAGE.md §7.2);
    /// `None` for the kinds with names of their own (an action's error `A::E`) or none
    /// (a constraint that failed is tested by its cause).
    pub fn runtime_name(&self) -> Option<&'static str> {
        Some(match self {
            FailureKind::Timeout => "roar::timeout",
            FailureKind::Conflict { .. } => "roar::conflict",
            FailureKind::AgentDown { .. } => "roar::agent_down",
            FailureKind::Unsatisfiable { .. } => "roar::no_plan",
            FailureKind::PostConditionNotReached { .. } => "roar::post_not_reached",
            FailureKind::Panic { .. } => "roar::panic",
            // A budget that ran out proved nothing (it is not `no_plan`); a name or a
            // type that is wrong is the goal's mistake, which no recipe recovers from.
            FailureKind::ActionError { .. }
            | FailureKind::AssertionViolated { .. }
            | FailureKind::ConstraintFailed
            | FailureKind::PlannerBudgetExhausted { .. }
            | FailureKind::UnknownName { .. }
            | FailureKind::WrongType { .. } => return None,
        })
    }
}

impl fmt::Display for FailureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FailureKind::Unsatisfiable { reasons } => {
                write!(f, "unsatisfiable")?;
                if !reasons.is_empty() {
                    write!(f, ": {}", reasons.join("; "))?;
                }
                Ok(())
            }
            FailureKind::PlannerBudgetExhausted { budget, explored } => write!(
                f,
                "the planner's budget of {} was exhausted ({} explored) before it found a \
                 plan or proved there is none",
                nodes(*budget),
                nodes(*explored)
            ),
            FailureKind::UnknownName {
                what,
                name,
                nearest,
            } => {
                write!(f, "unknown {what} `{name}`")?;
                match nearest {
                    Some(n) => write!(f, "; did you mean `{n}`?"),
                    None => Ok(()),
                }
            }
            FailureKind::WrongType {
                term,
                expected,
                found,
            } => write!(
                f,
                "wrong type in `{term}`: expected {expected}, found {found}"
            ),
            FailureKind::Conflict {
                with,
                with_goal,
                provenance,
                proof,
            } => {
                write!(f, "conflict with {with} `{with_goal}`, held for ")?;
                let chain: Vec<&str> = provenance.iter().map(|l| l.agent.as_str()).collect();
                write!(f, "{}", chain.join(" <- "))?;
                if !proof.is_empty() {
                    write!(f, ": {proof}")?;
                }
                Ok(())
            }
            FailureKind::ActionError { error } => write!(f, "error {error}"),
            FailureKind::AssertionViolated { assertion } => {
                write!(f, "assertion violated: `{assertion}`")
            }
            FailureKind::PostConditionNotReached { post, recipe: None } => {
                write!(f, "post-condition not reached: `{post}`")
            }
            FailureKind::PostConditionNotReached {
                post,
                recipe: Some(recipe),
            } => write!(
                f,
                "post-condition of recipe `{recipe}` not reached: `{post}`"
            ),
            FailureKind::ConstraintFailed => write!(f, "a constraint it needs failed"),
            FailureKind::AgentDown { agent } => write!(f, "agent `{agent}` is down"),
            FailureKind::Timeout => write!(f, "timeout"),
            FailureKind::Panic { message } => write!(f, "panic: {message}"),
        }
    }
}

/// `n node(s)`.
fn nodes(n: usize) -> String {
    format!("{n} node{}", if n == 1 { "" } else { "s" })
}

/// Where a failure happened on the constraint it concerns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstraintRef {
    pub id: ConstraintId,
    pub goal: String,
}

/// A failure and its causes (boxed: failures travel in `Result`s and messages).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Failure(Box<FailureNode>);

/// One node of a failure tree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureNode {
    pub agent: String,
    pub task: Option<String>,
    pub recipe: Option<String>,
    pub constraint: Option<ConstraintRef>,
    pub kind: FailureKind,
    pub causes: Vec<Failure>,
}

impl std::ops::Deref for Failure {
    type Target = FailureNode;
    fn deref(&self) -> &FailureNode {
        &self.0
    }
}

impl std::ops::DerefMut for Failure {
    fn deref_mut(&mut self) -> &mut FailureNode {
        &mut self.0
    }
}

impl Failure {
    pub fn new(agent: &str, kind: FailureKind) -> Self {
        Failure(Box::new(FailureNode {
            agent: agent.to_string(),
            task: None,
            recipe: None,
            constraint: None,
            kind,
            causes: Vec::new(),
        }))
    }

    pub fn in_task(mut self, task: Option<&str>) -> Self {
        self.task = task.map(str::to_string);
        self
    }

    pub fn in_recipe(mut self, recipe: Option<&str>) -> Self {
        self.recipe = recipe.map(str::to_string);
        self
    }

    pub fn on(mut self, id: ConstraintId, goal: impl fmt::Display) -> Self {
        self.constraint = Some(ConstraintRef {
            id,
            goal: goal.to_string(),
        });
        self
    }

    pub fn caused_by(mut self, cause: Failure) -> Self {
        self.causes.push(cause);
        self
    }

    pub fn with_causes(mut self, causes: impl IntoIterator<Item = Failure>) -> Self {
        self.causes.extend(causes);
        self
    }

    /// Every node of the tree, depth first, this one first.
    pub fn nodes(&self) -> Vec<&Failure> {
        let mut out: Vec<&Failure> = vec![self];
        for c in &self.causes {
            out.extend(c.nodes());
        }
        out
    }

    /// The nodes without causes: where the trouble started.
    pub fn root_causes(&self) -> Vec<&Failure> {
        self.nodes()
            .into_iter()
            .filter(|n| n.causes.is_empty())
            .collect()
    }

    /// Whether `A::E` (or `E` raised by agent `A`), or a kind of the runtime named
    /// `roar::timeout` and the like, appears anywhere in the tree.
    pub fn mentions_error(&self, error: &str) -> bool {
        self.nodes().iter().any(|n| match &n.kind {
            FailureKind::ActionError { error: e } => e == error,
            kind => kind.runtime_name() == Some(error),
        })
    }

    fn fmt_tree(&self, f: &mut fmt::Formatter<'_>, depth: usize) -> fmt::Result {
        if depth > 0 {
            write!(f, "\n{:indent$}caused by: ", "", indent = 2 * depth)?;
        }
        write!(f, "{}", self.agent)?;
        if let Some(task) = &self.task {
            write!(f, " task {task}")?;
        }
        if let Some(recipe) = &self.recipe {
            write!(f, " recipe {recipe}")?;
        }
        if let Some(c) = &self.constraint {
            write!(f, " {} `{}`", c.id, c.goal)?;
        }
        write!(f, ": {}", self.kind)?;
        for c in &self.causes {
            c.fmt_tree(f, depth + 1)?;
        }
        Ok(())
    }
}

/// Printed as an indented tree, the root first.
impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_tree(f, 0)
    }
}

impl std::error::Error for Failure {}

/// The failures seen so far while serving a task; sent along with every constraint
/// made during recovery so that the receivers avoid what already failed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorContext {
    pub failures: Vec<Failure>,
}

impl ErrorContext {
    pub fn is_empty(&self) -> bool {
        self.failures.is_empty()
    }

    pub fn push(&mut self, failure: Failure) {
        self.failures.push(failure);
    }

    pub fn extend(&mut self, other: &ErrorContext) {
        for f in &other.failures {
            if !self.failures.contains(f) {
                self.failures.push(f.clone());
            }
        }
    }

    /// `failure == error` (`None`: `failure == none`).
    pub fn failure_is(&self, error: Option<&str>) -> bool {
        match error {
            None => self.failures.is_empty(),
            Some(e) => self.failures.iter().any(|f| f.mentions_error(e)),
        }
    }

    /// The agents where the failures started; recipe choice avoids constraining them.
    pub fn failing_agents(&self) -> Vec<String> {
        // Asked on every constraint sent; almost always of an empty context.
        if self.failures.is_empty() {
            return Vec::new();
        }
        let mut out: Vec<String> = self
            .failures
            .iter()
            .flat_map(|f| f.root_causes())
            .map(|n| n.agent.clone())
            .collect();
        out.sort();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_provenance_stack_lists_its_links_nearest_first() {
        let mission = ProvenanceStack::new("mission".into(), None);
        let pos = mission.push("pos".into(), ConstraintId(1));
        let map = pos.push("3DMap".into(), ConstraintId(2));
        let other = pos.push("2DMap".into(), ConstraintId(3));
        let link = |agent: &str, serving: Option<u64>| ProvenanceLink {
            agent: agent.into(),
            serving: serving.map(ConstraintId),
        };
        assert_eq!(
            map.to_vec(),
            vec![
                link("3DMap", Some(2)),
                link("pos", Some(1)),
                link("mission", None)
            ]
        );
        // Sharing the tail changes nothing for the other branch.
        assert_eq!(
            other.to_vec(),
            vec![
                link("2DMap", Some(3)),
                link("pos", Some(1)),
                link("mission", None)
            ]
        );
    }

    #[test]
    fn prints_as_an_indented_tree_and_exposes_root_causes() {
        let leaf = Failure::new(
            "stereo",
            FailureKind::ActionError {
                error: "stereo::Overexposed".into(),
            },
        )
        .in_task(Some("acquire"))
        .in_recipe(Some("capture"));
        let mid = Failure::new("3DMap", FailureKind::ConstraintFailed)
            .on(ConstraintId(2), "stereo::producing == true")
            .caused_by(leaf);
        let top = Failure::new(
            "pos",
            FailureKind::Unsatisfiable {
                reasons: vec!["no recipe left".into()],
            },
        )
        .caused_by(mid);
        assert_eq!(
            top.to_string(),
            "pos: unsatisfiable: no recipe left\n  caused by: 3DMap #2 `stereo::producing == true`: \
             a constraint it needs failed\n    caused by: stereo task acquire recipe capture: error stereo::Overexposed"
        );
        let mut ctx = ErrorContext::default();
        assert!(ctx.failure_is(None));
        ctx.push(top);
        assert!(ctx.failure_is(Some("stereo::Overexposed")));
        assert!(!ctx.failure_is(Some("3DPath::Path_not_found")));
        // The tree's top is unsatisfiable: `roar::no_plan`, and nothing timed out.
        assert!(ctx.failure_is(Some("roar::no_plan")));
        assert!(!ctx.failure_is(Some("roar::timeout")));
        assert_eq!(ctx.failing_agents(), vec!["stereo".to_string()]);
        ctx.push(Failure::new("pos", FailureKind::Timeout));
        assert!(ctx.failure_is(Some("roar::timeout")));
    }
}
