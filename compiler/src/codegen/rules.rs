//! The domain's rules (LANGUAGE.md §6) in the models of the agents that reason with
//! them.
//!
//! Rules are shared by the spec set, but each agent reasons alone, over the terms it
//! meets: its own variables, the conditions of its tasks and recipes, and the goals of
//! the constraints other recipes send it. A rule goes into the model of every agent
//! whose vocabulary (those terms' variables and functions) shares a name with the
//! rule; a rule that names no variable or function can match anything and goes into
//! every model. Giving an agent a rule it never matches would cost it on every
//! decision (an agent with rules reasons by forward search, see the logic crate's
//! `plan` module) and change nothing.

use std::collections::BTreeSet;

use proc_macro2::TokenStream;
use quote::quote;

use super::{CodegenError, Gen};
use crate::model::{AgentId, Expr, ExprKind, FunctionId, Rule, StmtKind, VarId};

/// A name a term can share with a rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Name {
    Var(AgentId, VarId),
    Function(FunctionId),
}

fn names(e: &Expr, out: &mut BTreeSet<Name>) {
    e.walk(&mut |sub| match &sub.kind {
        ExprKind::Var { agent, var } => {
            out.insert(Name::Var(*agent, *var));
        }
        ExprKind::Call { function, .. } => {
            out.insert(Name::Function(*function));
        }
        _ => {}
    });
}

impl Gen<'_> {
    /// What agent `id` reasons over: its variables, its tasks' and recipes'
    /// conditions, and the goals of every constraint that targets it.
    fn vocabulary(&self, id: AgentId) -> BTreeSet<Name> {
        let agent = self.model.agent(id);
        let mut out: BTreeSet<Name> = (0..agent.vars.len())
            .map(|v| Name::Var(id, VarId::from_index(v)))
            .collect();
        let conditions = agent
            .tasks
            .iter()
            .flat_map(|t| t.pre.iter().chain(&t.post))
            .chain(
                agent
                    .recipes
                    .iter()
                    .flat_map(|r| r.pre.iter().chain(&r.post)),
            );
        for c in conditions {
            names(c, &mut out);
        }
        for (sender, other) in self.model.agents.iter().enumerate() {
            let sender = AgentId::from_index(sender);
            let stmts = other
                .recipes
                .iter()
                .flat_map(|r| r.body.iter().chain(&r.end));
            for stmt in stmts {
                let constraint = match &stmt.kind {
                    StmtKind::Constraint(c) => c,
                    StmtKind::Let { value, .. } => match &value.kind {
                        ExprKind::Constraint(c) => &**c,
                        _ => continue,
                    },
                    _ => continue,
                };
                if constraint.target.unwrap_or(sender) == id {
                    names(&constraint.cond, &mut out);
                }
            }
        }
        out
    }

    /// The `.rule(...)` calls of agent `id`'s model, in the spec set's order.
    pub(super) fn agent_rules(&self, id: AgentId) -> Result<Vec<TokenStream>, CodegenError> {
        let vocabulary = self.vocabulary(id);
        let mut out = Vec::new();
        for (index, rule) in self.model.rules.iter().enumerate() {
            let mut named = BTreeSet::new();
            for e in rule.premises.iter().chain(&rule.conclusions) {
                names(e, &mut named);
            }
            if named.is_empty() || !named.is_disjoint(&vocabulary) {
                out.push(self.rule_decl(index, rule)?);
            }
        }
        Ok(out)
    }

    /// `.rule(rt::RuleDecl::new(label) .premise(..) .conclusion(..))`; an unlabelled
    /// rule is called by its place in the spec set, `rule 3`.
    fn rule_decl(&self, index: usize, rule: &Rule) -> Result<TokenStream, CodegenError> {
        let name = rule
            .label
            .clone()
            .unwrap_or_else(|| format!("rule {}", index + 1));
        let holes: Vec<String> = rule.vars.iter().map(|v| v.name.clone()).collect();
        let _in_rule = self.enter_rule(holes);
        let premises = rule
            .premises
            .iter()
            .map(|e| self.term(e))
            .collect::<Result<Vec<_>, _>>()?;
        let conclusions = rule
            .conclusions
            .iter()
            .map(|e| self.term(e))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(quote! {
            .rule(
                rt::RuleDecl::new(#name)
                    #(.premise(#premises))*
                    #(.conclusion(#conclusions))*
            )
        })
    }
}
