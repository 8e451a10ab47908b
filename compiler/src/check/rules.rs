//! Rules (LANGUAGE.md §6): a name that is not declared is a logic variable of its rule,
//! and its type is inferred from its uses.
//!
//! Inference reuses the expression checker rather than a separate unifier: a variable
//! takes the first type the context expects of it (a parameter, the other side of a
//! comparison). The rule is walked muted until no variable learns a type, which
//! settles chains like `X < Y, Y < f(Z)`; then once more with reports on, so that every
//! error is reported once and a variable still untyped is E0403.

use crate::model::{self, AgentId, Type};
use crate::syntax::ast;

use super::Checker;
use super::expr::{Cx, Place};

impl<'a> Checker<'a> {
    pub(super) fn check_rules(&mut self, agent: Option<AgentId>, block: &'a ast::Rules) {
        for rule in &block.rules {
            if let Some(label) = &rule.label {
                match self.rule_labels.get(label.name.as_str()) {
                    Some(&first) => self.duplicate("rule", label, first),
                    None => {
                        self.rule_labels.insert(&label.name, label.span);
                    }
                }
            }
            if let Some(rule) = self.check_rule(agent, rule) {
                self.rules.push(rule);
            }
        }
    }

    fn check_rule(&mut self, agent: Option<AgentId>, rule: &ast::Rule) -> Option<model::Rule> {
        let mut cx = Cx::new(agent, Place::Rule);
        let was_muted = std::mem::replace(&mut self.muted, true);
        let typed_count = |cx: &Cx| cx.rule_vars.iter().filter(|v| v.ty.is_some()).count();
        loop {
            let before = typed_count(&cx);
            self.rule_pass(&mut cx, rule);
            if typed_count(&cx) == before {
                break;
            }
        }
        self.muted = was_muted;
        let (premises, conclusions, complete) = self.rule_pass(&mut cx, rule);
        let vars = cx
            .rule_vars
            .into_iter()
            .map(|v| {
                Some(model::LogicVar {
                    name: v.name,
                    ty: v.ty?,
                    span: v.span,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        complete.then(|| model::Rule {
            label: rule.label.as_ref().map(|l| l.name.clone()),
            span: rule.span,
            agent,
            vars,
            premises,
            conclusions,
        })
    }

    /// One walk over a rule: its premises and conclusions, and whether all typed.
    fn rule_pass(
        &mut self,
        cx: &mut Cx,
        rule: &ast::Rule,
    ) -> (Vec<model::Expr>, Vec<model::Expr>, bool) {
        let mut complete = true;
        let mut walk = |checker: &mut Self, exprs: &[ast::Expr]| {
            let mut out = Vec::with_capacity(exprs.len());
            for e in exprs {
                match checker.expect(cx, e, Type::Bool) {
                    Some(e) => out.push(e),
                    None => complete = false,
                }
            }
            out
        };
        let premises = walk(self, &rule.premises);
        let conclusions = walk(self, &rule.conclusions);
        (premises, conclusions, complete)
    }
}
