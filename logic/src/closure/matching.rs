//! Rules on a closure: forward saturation, and the matching of premises and
//! queries against classes modulo equality of their arguments.

use super::*;

impl<'l> Closure<'l> {
    /// One round of forward saturation; returns how many atoms were derived.
    pub(super) fn saturate(&mut self) -> usize {
        let logic = self.logic;
        let mut matches: Vec<(usize, Env)> = Vec::new();
        for (index, rule) in logic.rules().iter().enumerate() {
            let mut found = Vec::new();
            self.match_premises(&rule.premises, Env::new(), 0, &mut found);
            matches.extend(found.into_iter().map(|env| (index, env)));
        }
        let mut derived = 0;
        for (index, env) in matches {
            let rule = &logic.rules()[index];
            if rule.is_inconsistency() {
                let premises: Vec<String> = rule
                    .premises
                    .iter()
                    .map(|&p| self.pattern_text(p, &env))
                    .collect();
                self.set_conflict(format!(
                    "rule `{}` forbids {} together",
                    rule.name,
                    premises.join(", ")
                ));
                return derived;
            }
            for &conclusion in &rule.conclusions {
                if self.derived.len() >= logic.limits().max_derived {
                    return derived;
                }
                if self.add_pattern_atom(conclusion, &env, true) {
                    derived += 1;
                    let text = self.pattern_text(conclusion, &env);
                    self.derived.push(format!("{text}  (rule `{}`)", rule.name));
                }
            }
        }
        derived
    }

    const MAX_MATCHES: usize = 256;

    /// Every binding of the holes that makes all `premises` (from `index` on) true:
    /// unbound premises match the closure's atoms, bound ones are evaluated.
    pub(crate) fn match_premises(
        &self,
        premises: &[TermId],
        env: Env,
        index: usize,
        out: &mut Vec<Env>,
    ) {
        if out.len() >= Self::MAX_MATCHES {
            return;
        }
        let Some(&premise) = premises.get(index) else {
            out.push(env);
            return;
        };
        if self.pattern_bound(premise, &env) {
            if self.truth(premise, &env) == Truth::True {
                self.match_premises(premises, env, index + 1, out);
            }
            return;
        }
        let Some((rel, pa, pb)) = self.pattern_relation(premise) else {
            return;
        };
        for lit in &self.lits {
            if lit.rel != rel {
                continue;
            }
            let (a, b) = (self.find(lit.a), self.find(lit.b));
            let mut orientations = vec![(a, b)];
            if matches!(rel, Rel::Eq | Rel::Ne) && a != b {
                orientations.push((b, a));
            }
            for (a, b) in orientations {
                let mut first = Vec::new();
                self.match_class(pa, a, env.clone(), &mut first);
                for env in first {
                    let mut second = Vec::new();
                    self.match_class(pb, b, env, &mut second);
                    for env in second {
                        self.match_premises(premises, env, index + 1, out);
                    }
                }
            }
        }
    }

    /// A premise as a relation between two patterns.
    pub(super) fn pattern_relation(&self, premise: TermId) -> Option<(Rel, TermId, TermId)> {
        let store = self.logic.terms();
        let mut polarity = true;
        let mut term = premise;
        while let Some(Term::Unary(UnOp::Not, inner)) = store.get(term) {
            polarity = !polarity;
            term = *inner;
        }
        match store.get(term)? {
            Term::Binary(op, a, b) if op.is_comparison() => Some(normalise(*op, *a, *b, polarity)),
            _ => None,
        }
    }

    /// Whether every hole of a pattern is bound.
    pub(super) fn pattern_bound(&self, pattern: TermId, env: &Env) -> bool {
        let mut holes = Vec::new();
        crate::rules::collect_holes(self.logic.terms(), pattern, &mut holes);
        holes.iter().all(|&hole| env_get(env, hole).is_some())
    }

    /// Matches a pattern against the members of a class (modulo equality).
    pub(super) fn match_class(&self, pattern: TermId, class: NodeId, env: Env, out: &mut Vec<Env>) {
        let store = self.logic.terms();
        let class = self.find(class);
        let class_value = self.state.get(class as usize).and_then(|s| s.value.clone());
        match store.get(pattern) {
            Some(Term::Hole(hole)) => match env_get(&env, *hole) {
                Some(bound) => {
                    let same_class = bound.class == Some(class);
                    let same_value = matches!((&bound.value, &class_value),
                        (Some(x), Some(y)) if x.equals(y) == Some(true));
                    if same_class || same_value {
                        out.push(env);
                    }
                }
                None => {
                    let mut env = env;
                    env.push((
                        *hole,
                        Resolved {
                            class: Some(class),
                            value: class_value,
                        },
                    ));
                    out.push(env);
                }
            },
            Some(Term::Const(value))
                if class_value.is_some_and(|known| known.equals(value) == Some(true)) =>
            {
                out.push(env);
            }
            Some(Term::Const(_)) => {}
            Some(Term::Var(symbol)) => {
                if let Some(node) = self.lookup(&NodeKey::Var(*symbol))
                    && self.find(node) == class
                {
                    out.push(env);
                }
            }
            Some(term) => {
                let (op, args): (OpKey, Vec<TermId>) = match term {
                    Term::App(f, args) => (OpKey::App(*f), args.to_vec()),
                    Term::Field(base, field) => (OpKey::Field(*field), vec![*base]),
                    Term::Unary(op, a) => (OpKey::Un(*op), vec![*a]),
                    Term::Binary(op, a, b) => (OpKey::Bin(*op), vec![*a, *b]),
                    _ => return,
                };
                let Some(members) = self.members.get(class as usize) else {
                    return;
                };
                for &member in members {
                    let NodeKey::Op(member_op, member_args) = &self.nodes[member as usize] else {
                        continue;
                    };
                    if *member_op != op || member_args.len() != args.len() {
                        continue;
                    }
                    let mut envs = vec![env.clone()];
                    for (&pattern_arg, &node_arg) in args.iter().zip(member_args.iter()) {
                        let mut next = Vec::new();
                        for env in envs {
                            self.match_class(pattern_arg, node_arg, env, &mut next);
                        }
                        envs = next;
                    }
                    out.extend(envs);
                }
            }
            None => {}
        }
    }

    /// Matches a rule conclusion against a query term (backward chaining): holes bind
    /// to what the query's subterms denote.
    pub(crate) fn match_query(&self, pattern: TermId, query: TermId, env: Env, out: &mut Vec<Env>) {
        let store = self.logic.terms();
        match (store.get(pattern), store.get(query)) {
            (Some(Term::Hole(hole)), _) => {
                let resolved = self.resolve(query, &Env::new());
                match env_get(&env, *hole) {
                    Some(bound) => {
                        if self.equal(bound, &resolved) == Truth::True {
                            out.push(env);
                        }
                    }
                    None => {
                        let mut env = env;
                        env.push((*hole, resolved));
                        out.push(env);
                    }
                }
            }
            (Some(Term::App(f, pargs)), Some(Term::App(g, qargs)))
                if f == g && pargs.len() == qargs.len() =>
            {
                self.match_args(pargs, qargs, env, out);
            }
            (Some(Term::Binary(op, pa, pb)), Some(Term::Binary(oq, qa, qb))) if op == oq => {
                self.match_args(&[*pa, *pb], &[*qa, *qb], env, out);
            }
            (Some(Term::Unary(op, pa)), Some(Term::Unary(oq, qa))) if op == oq => {
                self.match_query(*pa, *qa, env, out);
            }
            (Some(Term::Field(pa, pf)), Some(Term::Field(qa, qf))) if pf == qf => {
                self.match_query(*pa, *qa, env, out);
            }
            _ => {
                let (p, q) = (
                    self.resolve(pattern, &env),
                    self.resolve(query, &Env::new()),
                );
                if self.equal(&p, &q) == Truth::True {
                    out.push(env);
                }
            }
        }
    }

    pub(super) fn match_args(
        &self,
        patterns: &[TermId],
        queries: &[TermId],
        env: Env,
        out: &mut Vec<Env>,
    ) {
        let mut envs = vec![env];
        for (&pattern, &query) in patterns.iter().zip(queries) {
            let mut next = Vec::new();
            for env in envs {
                self.match_query(pattern, query, env, &mut next);
            }
            envs = next;
        }
        out.extend(envs);
    }
}
