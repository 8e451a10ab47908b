//! Nodes and patterns as people read them, for conflicts and derivations.

use super::*;

impl<'l> Closure<'l> {
    pub(crate) fn node_text(&self, node: NodeId) -> String {
        let mut out = String::new();
        self.write_node(node, &mut out, 0);
        out
    }

    pub(super) fn write_node(&self, node: NodeId, out: &mut String, depth: usize) {
        let store = self.logic.terms();
        let Some(key) = self.nodes.get(node as usize) else {
            return;
        };
        if depth > 8 {
            out.push('…');
            return;
        }
        match key {
            NodeKey::Var(symbol) => out.push_str(store.name(*symbol)),
            NodeKey::Const(value) => {
                let _ = write!(out, "{value}");
            }
            NodeKey::Opaque(term) => {
                let _ = write!(out, "{}", store.display(*term));
            }
            NodeKey::Op(OpKey::App(f), args) => {
                out.push_str(store.name(*f));
                out.push('(');
                for (i, &arg) in args.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    self.write_node(arg, out, depth + 1);
                }
                out.push(')');
            }
            NodeKey::Op(OpKey::Field(field), args) => {
                if let Some(&base) = args.first() {
                    self.write_node(base, out, depth + 1);
                }
                out.push('.');
                out.push_str(store.name(*field));
            }
            NodeKey::Op(OpKey::Un(op), args) => {
                out.push_str(op.as_str());
                out.push('(');
                if let Some(&a) = args.first() {
                    self.write_node(a, out, depth + 1);
                }
                out.push(')');
            }
            NodeKey::Op(OpKey::Bin(op), args) => {
                out.push('(');
                if let [a, b] = **args {
                    self.write_node(a, out, depth + 1);
                    let _ = write!(out, " {} ", op.as_str());
                    self.write_node(b, out, depth + 1);
                }
                out.push(')');
            }
        }
    }

    /// A rule pattern printed with its holes replaced by what they are bound to.
    pub(super) fn pattern_text(&self, pattern: TermId, env: &Env) -> String {
        let store = self.logic.terms();
        match store.get(pattern) {
            Some(Term::Hole(hole)) => match env_get(env, *hole) {
                Some(Resolved {
                    class: Some(class), ..
                }) => self.representative_text(*class),
                Some(Resolved {
                    value: Some(value), ..
                }) => value.to_string(),
                _ => store.name(*hole).to_owned(),
            },
            Some(Term::App(f, args)) => {
                let args: Vec<String> = args.iter().map(|&a| self.pattern_text(a, env)).collect();
                format!("{}({})", store.name(*f), args.join(", "))
            }
            Some(Term::Field(base, field)) => {
                format!("{}.{}", self.pattern_text(*base, env), store.name(*field))
            }
            Some(Term::Unary(op, a)) => format!("{op}({})", self.pattern_text(*a, env)),
            Some(Term::Binary(op, a, b)) => format!(
                "{} {} {}",
                self.pattern_text(*a, env),
                op.as_str(),
                self.pattern_text(*b, env)
            ),
            Some(Term::Const(_)) | Some(Term::Var(_)) | None => store.display(pattern).to_string(),
        }
    }

    /// The simplest member of a class, to name it: a variable, else a constant, else
    /// the first member.
    pub(super) fn representative_text(&self, class: NodeId) -> String {
        let members = self
            .members
            .get(class as usize)
            .map_or(&[][..], Vec::as_slice);
        let pick = members
            .iter()
            .find(|&&m| matches!(self.nodes[m as usize], NodeKey::Var(_)))
            .or_else(|| {
                members
                    .iter()
                    .find(|&&m| matches!(self.nodes[m as usize], NodeKey::Const(_)))
            })
            .or(members.first())
            .copied()
            .unwrap_or(class);
        self.node_text(pick)
    }
}
