//! Evaluation on a built closure: the class and value of a term, and the truth of
//! a boolean term (equality, bounds and the order graph), with rule holes bound.

use super::*;

impl<'l> Closure<'l> {
    /// The class and value of a term (store term, rule holes bound by `env`), without
    /// adding it to the closure.
    pub(crate) fn resolve(&self, term: TermId, env: &Env) -> Resolved {
        if let Some(&node) = self.term_nodes.get(&term) {
            let class = self.find(node);
            return Resolved {
                class: Some(class),
                value: self.state[class as usize].value.clone(),
            };
        }
        let store = self.logic.terms();
        let single: [TermId; 1];
        let pair: [TermId; 2];
        let (key_op, args): (OpKey, &[TermId]) = match store.get(term) {
            // A constant outside the closure: its value says all (bounds, equality).
            Some(Term::Const(value)) => {
                return Resolved {
                    class: None,
                    value: Some(value.clone()),
                };
            }
            Some(Term::Var(symbol)) => {
                let Some(node) = self.lookup(&NodeKey::Var(*symbol)) else {
                    let value = self
                        .loose
                        .binary_search_by_key(symbol, |(var, _)| *var)
                        .ok()
                        .map(|i| self.loose[i].1.clone());
                    return Resolved { class: None, value };
                };
                let class = self.find(node);
                return Resolved {
                    class: Some(class),
                    value: self.state[class as usize].value.clone(),
                };
            }
            Some(Term::Hole(hole)) => return env_get(env, *hole).cloned().unwrap_or_default(),
            None => return Resolved::default(),
            Some(Term::App(f, args)) => (OpKey::App(*f), &args[..]),
            Some(Term::Field(base, field)) => {
                single = [*base];
                (OpKey::Field(*field), &single[..])
            }
            Some(Term::Unary(op, a)) => {
                single = [*a];
                (OpKey::Un(*op), &single[..])
            }
            Some(Term::Binary(op, a, b)) => {
                pair = [*a, *b];
                (OpKey::Bin(*op), &pair[..])
            }
        };
        // Up to three operands (every operator, most domain functions) on the stack.
        let mut inline: [Resolved; 3] = Default::default();
        let mut heap: Vec<Resolved> = Vec::new();
        let resolved: &mut [Resolved] = if args.len() <= 3 {
            for (slot, &arg) in inline.iter_mut().zip(args) {
                *slot = self.resolve(arg, env);
            }
            &mut inline[..args.len()]
        } else {
            heap.extend(args.iter().map(|&arg| self.resolve(arg, env)));
            &mut heap
        };
        let roots: Option<Args> = resolved.iter().map(|r| r.class).collect();
        let class =
            roots.and_then(|roots| self.sig.get(&(key_op, roots)).map(|&node| self.find(node)));
        if let Some(class) = class
            && let Some(value) = &self.state[class as usize].value
        {
            return Resolved {
                class: Some(class),
                value: Some(value.clone()),
            };
        }
        let value = if let OpKey::Bin(connective @ (BinOp::And | BinOp::Or)) = key_op {
            let side = |i: usize| resolved.get(i).and_then(|r| r.value.as_ref());
            kleene(connective, side(0), side(1))
        } else {
            let values = resolved.iter_mut().map(|r| r.value.take());
            self.eval_known(key_op, args.len(), values).flatten()
        };
        Resolved { class, value }
    }

    /// The truth of a boolean term (rule holes bound by `env`).
    pub(crate) fn truth(&self, term: TermId, env: &Env) -> Truth {
        let store = self.logic.terms();
        match store.get(term) {
            Some(Term::Unary(UnOp::Not, a)) => self.truth(*a, env).negate(),
            Some(Term::Binary(BinOp::And, a, b)) => self.truth(*a, env).and(self.truth(*b, env)),
            Some(Term::Binary(BinOp::Or, a, b)) => self.truth(*a, env).or(self.truth(*b, env)),
            Some(Term::Binary(op, a, b)) if op.is_comparison() => {
                let (rel, a, b) = normalise(*op, *a, *b, true);
                if a == b && !self.logic.terms().has_holes(a) {
                    // The same term: reflexivity, even for a term no fact mentions. Not
                    // for a value (NaN is not equal to itself), nor for a term whose
                    // evaluation failed (`1 / 0 == 1 / 0` has no value).
                    let same = self.resolve(a, env);
                    if same.value.is_none() && !self.evaluation_failed(a) {
                        return Truth::from_bool(matches!(rel, Rel::Eq | Rel::Le));
                    }
                    return self.relation(rel, &same, &same);
                }
                self.relation(rel, &self.resolve(a, env), &self.resolve(b, env))
            }
            Some(Term::Const(Value::Bool(b))) => Truth::from_bool(*b),
            Some(_) => {
                let resolved = self.resolve(term, env);
                if let Some(Value::Bool(b)) = resolved.value {
                    return Truth::from_bool(b);
                }
                Truth::Unknown
            }
            None => Truth::Unknown,
        }
    }

    /// Whether a term without a value reads only variables that have one: then its
    /// evaluation failed (LANGUAGE.md §8.1), it is not merely unknown yet.
    pub(super) fn evaluation_failed(&self, term: TermId) -> bool {
        let mut vars = Vec::new();
        self.logic.terms().collect_vars(term, &mut vars);
        vars.iter().all(|&var| self.var_value(var).is_some())
    }

    /// The value of a state variable in this closure, when known.
    pub(super) fn var_value(&self, var: Symbol) -> Option<&Value> {
        match self.lookup(&NodeKey::Var(var)) {
            Some(node) => self.state[self.find(node) as usize].value.as_ref(),
            None => self
                .loose
                .binary_search_by_key(&var, |(v, _)| *v)
                .ok()
                .map(|i| &self.loose[i].1),
        }
    }

    pub(super) fn relation(&self, rel: Rel, a: &Resolved, b: &Resolved) -> Truth {
        match rel {
            Rel::Eq => self.equal(a, b),
            Rel::Ne => self.equal(a, b).negate(),
            Rel::Lt => self.less(a, b, true),
            Rel::Le => self.less(a, b, false),
        }
    }

    pub(super) fn equal(&self, a: &Resolved, b: &Resolved) -> Truth {
        // Values first: a class whose value is NaN is not equal to itself.
        if let (Some(x), Some(y)) = (&a.value, &b.value) {
            return x.equals(y).map_or(Truth::Unknown, Truth::from_bool);
        }
        if a.class.is_some() && a.class == b.class {
            return Truth::True;
        }
        if let (Some(ca), Some(cb)) = (a.class, b.class)
            && self.diseqs.contains(&(ca.min(cb), ca.max(cb)))
        {
            return Truth::False;
        }
        if self.less(a, b, true) == Truth::True || self.less(b, a, true) == Truth::True {
            return Truth::False;
        }
        Truth::Unknown
    }

    pub(super) fn bounds(&self, r: &Resolved) -> (Option<Bound>, Option<Bound>) {
        if let Some(number) = r.value.as_ref().and_then(bound_number) {
            let exact = Some(Bound {
                value: number,
                strict: false,
            });
            return (exact, exact);
        }
        match r.class {
            Some(class) => (
                self.bounds.get(class as usize).and_then(|b| b.0),
                self.bounds.get(class as usize).and_then(|b| b.1),
            ),
            None => (None, None),
        }
    }

    /// `a < b` (`strict`) or `a <= b`.
    pub(super) fn less(&self, a: &Resolved, b: &Resolved, strict: bool) -> Truth {
        if let (Some(x), Some(y)) = (&a.value, &b.value) {
            return match x.compare(y) {
                Some(ordering) => Truth::from_bool(if strict {
                    ordering.is_lt()
                } else {
                    ordering.is_le()
                }),
                None => Truth::Unknown,
            };
        }
        if a.class.is_some() && a.class == b.class {
            return Truth::from_bool(!strict);
        }
        let (low_a, up_a) = self.bounds(a);
        let (low_b, up_b) = self.bounds(b);
        if let (Some(up), Some(low)) = (up_a, low_b) {
            let proved = if strict {
                up.value < low.value || (up.value == low.value && (up.strict || low.strict))
            } else {
                up.value <= low.value
            };
            if proved {
                return Truth::True;
            }
        }
        if let (Some(low), Some(up)) = (low_a, up_b) {
            // `a < b` is false when `a >= b`; `a <= b` is false when `a > b`.
            let refuted = if strict {
                low.value >= up.value
            } else {
                low.value > up.value || (low.value == up.value && (low.strict || up.strict))
            };
            if refuted {
                return Truth::False;
            }
        }
        if let (Some(ca), Some(cb)) = (a.class, b.class) {
            if let Some(path_strict) = self.path(ca, cb)
                && (path_strict || !strict)
            {
                return Truth::True;
            }
            if let Some(path_strict) = self.path(cb, ca)
                && (!strict || path_strict)
            {
                // b <= a refutes a < b; b < a refutes a <= b.
                return Truth::False;
            }
        }
        Truth::Unknown
    }
}
