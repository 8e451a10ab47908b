//! Terms of conditions and constraints: one tree both evaluated and reasoned about.
//!
//! A constraint travels between agents, so it must be data, not a closure: the sender
//! snapshots its own variables into constants ([`Expr::snapshot`]), the target reads
//! its variables symbolically, and a third agent's variables stay [`Expr::Var`]
//! references that the target subscribes to. The same tree is what the reasoner
//! matches against task post-conditions. Compiled evaluators (closures) are an
//! optional fast path on [`crate::model::Condition`]; this interpreter is the reference.
//! Neither carries operator rules of its own: both call [`crate::ops`], as the logic
//! engine does, so the three agree on every value (LANGUAGE.md §8.1).
//!
//! Builders live in [`build`] as free functions (`eq(var("3DMap", "isEmpty"),
//! val(true))`) so generated code reads like the spec.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::logic::ops::{self, POSTFIX_PRECEDENCE};
use crate::value::{EvalError, Value};

/// `agent::variable`. Every variable in a term is qualified by its agent.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct VarRef {
    pub agent: Arc<str>,
    pub var: Arc<str>,
}

impl VarRef {
    pub fn new(agent: &str, var: &str) -> Self {
        VarRef {
            agent: agent.into(),
            var: var.into(),
        }
    }
}

impl fmt::Display for VarRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}::{}", self.agent, self.var)
    }
}

/// The operators, the logic engine's: one definition for the interpreter, the engine
/// and generated code (LANGUAGE.md §8.1).
pub use crate::logic::ops::{BinOp, UnOp};

/// A term of the language (LANGUAGE.md §8). Sub-terms are shared: a goal is cloned on
/// every make, and a clone copies no tree.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Expr {
    Const(Value),
    Var(VarRef),
    /// A pure function of the domain.
    Call(Arc<str>, Vec<Expr>),
    Field(Arc<Expr>, Arc<str>),
    /// A struct literal `point { x = e, ... }` whose fields are not all constants yet
    /// (fields in declaration order); [`build::structure`] folds one whose fields are.
    Struct(Arc<str>, Arc<[(Arc<str>, Expr)]>),
    Unary(UnOp, Arc<Expr>),
    Binary(BinOp, Arc<Expr>, Arc<Expr>),
    /// `failure == none` (`None`) or `failure == A::E` (`Some("A::E")`): only meaningful in
    /// a recipe's `Pre`, where it reads the task's error context.
    Failure(Option<Arc<str>>),
    /// A logic variable of a rule (LANGUAGE.md §6), which matches any term, or a
    /// parameter of a task (LANGUAGE.md §7.6) in the conditions of the task and of its
    /// recipes: it belongs in a [`crate::model::RuleDecl`] or a parametrised
    /// [`crate::model::TaskDecl`] and its recipes alone. It has no value until
    /// [`Expr::bind`] gives it one, so a condition or a constraint that holds one fails
    /// to evaluate.
    Hole(Arc<str>),
}

impl PartialEq for Expr {
    fn eq(&self, other: &Expr) -> bool {
        use Expr::*;
        match (self, other) {
            (Const(a), Const(b)) => a.same(b),
            (Var(a), Var(b)) => a == b,
            (Call(f, a), Call(g, b)) => f == g && a == b,
            (Field(a, f), Field(b, g)) => f == g && a == b,
            (Struct(s, a), Struct(t, b)) => s == t && a == b,
            (Unary(o, a), Unary(p, b)) => o == p && a == b,
            (Binary(o, a1, a2), Binary(p, b1, b2)) => o == p && a1 == b1 && a2 == b2,
            (Failure(a), Failure(b)) => a == b,
            (Hole(a), Hole(b)) => a == b,
            _ => false,
        }
    }
}

/// A pure function of the logic domain, written by the user.
pub type PureFn = Arc<dyn Fn(&[Value]) -> Result<Value, String> + Send + Sync>;

/// The pure functions shared by all agents of a spec set (LANGUAGE.md §4).
#[derive(Clone, Default)]
pub struct Domain {
    functions: BTreeMap<Arc<str>, PureFn>,
}

impl Domain {
    pub fn new() -> Self {
        Domain::default()
    }

    pub fn with_function(
        mut self,
        name: &str,
        f: impl Fn(&[Value]) -> Result<Value, String> + Send + Sync + 'static,
    ) -> Self {
        self.functions.insert(name.into(), Arc::new(f));
        self
    }

    /// The names of the functions, sorted.
    pub fn names(&self) -> Vec<String> {
        self.functions.keys().map(|k| k.to_string()).collect()
    }

    pub fn call(&self, name: &str, args: &[Value]) -> Result<Value, EvalError> {
        let f = self
            .functions
            .get(name)
            .ok_or_else(|| EvalError::UnknownFunction(name.to_string()))?;
        f(args).map_err(|reason| EvalError::FunctionFailed {
            name: name.to_string(),
            reason,
        })
    }
}

/// What an evaluation reads: variable values and, for recipe `Pre`, the error context.
pub trait Scope {
    fn value(&self, var: &VarRef) -> Option<&Value>;
    /// Whether `failure == error` holds (`None`: no failure at all).
    fn failure_is(&self, _error: Option<&str>) -> bool {
        false
    }
}

impl Scope for BTreeMap<VarRef, Value> {
    fn value(&self, var: &VarRef) -> Option<&Value> {
        self.get(var)
    }
}

impl Expr {
    pub fn eval(&self, scope: &dyn Scope, domain: &Domain) -> Result<Value, EvalError> {
        match self {
            Expr::Const(v) => Ok(v.clone()),
            Expr::Var(r) => scope
                .value(r)
                .cloned()
                .ok_or_else(|| EvalError::NotKnown(r.to_string())),
            Expr::Call(name, args) => {
                let args = args
                    .iter()
                    .map(|a| a.eval(scope, domain))
                    .collect::<Result<Vec<_>, _>>()?;
                domain.call(name, &args)
            }
            Expr::Field(e, name) => Ok(e.eval(scope, domain)?.field(name)?.clone()),
            Expr::Struct(ty, fields) => {
                let fields = fields
                    .iter()
                    .map(|(n, e)| Ok((n.clone(), e.eval(scope, domain)?)))
                    .collect::<Result<Vec<_>, EvalError>>()?;
                Ok(Value::Struct {
                    ty: ty.clone(),
                    fields: fields.into(),
                })
            }
            Expr::Unary(op, e) => ops::unary(*op, &*e.eval_ref(scope, domain)?),
            // Kleene's connectives: a side may decide however the other fails.
            Expr::Binary(BinOp::And, a, b) => {
                ops::and(|| a.holds(scope, domain), || b.holds(scope, domain)).map(Value::Bool)
            }
            Expr::Binary(BinOp::Or, a, b) => {
                ops::or(|| a.holds(scope, domain), || b.holds(scope, domain)).map(Value::Bool)
            }
            Expr::Binary(op, a, b) => {
                let (x, y) = (a.eval_ref(scope, domain)?, b.eval_ref(scope, domain)?);
                ops::binary(*op, &x, &y)
            }
            Expr::Failure(error) => Ok(Value::Bool(scope.failure_is(error.as_deref()))),
            Expr::Hole(name) => Err(EvalError::LogicVariable(name.to_string())),
        }
    }

    /// [`Expr::eval`] without copying a constant or a variable's value: what operators
    /// read (most conditions compare a variable with a constant).
    fn eval_ref<'a>(
        &'a self,
        scope: &'a dyn Scope,
        domain: &Domain,
    ) -> Result<Cow<'a, Value>, EvalError> {
        match self {
            Expr::Const(v) => Ok(Cow::Borrowed(v)),
            Expr::Var(r) => scope
                .value(r)
                .map(Cow::Borrowed)
                .ok_or_else(|| EvalError::NotKnown(r.to_string())),
            e => e.eval(scope, domain).map(Cow::Owned),
        }
    }

    /// Evaluates a condition; anything but `true` (including an error) does not hold.
    /// `&&` and `||` are Kleene's ([`crate::ops::and`]): `x && false` is false even
    /// when `x` is not known.
    pub fn holds(&self, scope: &dyn Scope, domain: &Domain) -> Result<bool, EvalError> {
        self.eval(scope, domain)?.as_bool()
    }

    /// Every variable read, left to right, each once.
    pub fn reads(&self) -> Vec<VarRef> {
        let mut out = Vec::new();
        self.walk(&mut |e| {
            if let Expr::Var(r) = e
                && !out.contains(r)
            {
                out.push(r.clone());
            }
        });
        out
    }

    /// The first agent other than `current` named in the term (LANGUAGE.md §8).
    pub fn target(&self, current: &str) -> Option<Arc<str>> {
        // On every constraint sent and received: search, do not collect the reads.
        self.find_var(&|r| &*r.agent != current)
            .map(|r| r.agent.clone())
    }

    /// Whether the term reads `var`.
    pub fn reads_var(&self, var: &VarRef) -> bool {
        self.find_var(&|r| r == var).is_some()
    }

    /// Whether the term reads a variable of `agent`.
    pub fn mentions(&self, agent: &str) -> bool {
        self.find_var(&|r| &*r.agent == agent).is_some()
    }

    /// The first variable read, left to right, that satisfies `wanted`.
    fn find_var(&self, wanted: &impl Fn(&VarRef) -> bool) -> Option<&VarRef> {
        match self {
            Expr::Var(r) => wanted(r).then_some(r),
            Expr::Call(_, args) => args.iter().find_map(|a| a.find_var(wanted)),
            Expr::Struct(_, fields) => fields.iter().find_map(|(_, e)| e.find_var(wanted)),
            Expr::Field(e, _) | Expr::Unary(_, e) => e.find_var(wanted),
            Expr::Binary(_, a, b) => a.find_var(wanted).or_else(|| b.find_var(wanted)),
            Expr::Const(_) | Expr::Failure(_) | Expr::Hole(_) => None,
        }
    }

    /// Replaces `agent`'s variables by their current values (the sender's snapshot).
    pub fn snapshot(&self, agent: &str, scope: &dyn Scope) -> Result<Expr, EvalError> {
        Ok(match self {
            Expr::Var(r) if &*r.agent == agent => Expr::Const(
                scope
                    .value(r)
                    .cloned()
                    .ok_or_else(|| EvalError::UnknownVariable(r.to_string()))?,
            ),
            Expr::Const(_) | Expr::Var(_) | Expr::Failure(_) | Expr::Hole(_) => self.clone(),
            Expr::Call(f, args) => Expr::Call(
                f.clone(),
                args.iter()
                    .map(|a| a.snapshot(agent, scope))
                    .collect::<Result<_, _>>()?,
            ),
            Expr::Field(e, n) => Expr::Field(Arc::new(e.snapshot(agent, scope)?), n.clone()),
            Expr::Struct(ty, fields) => build::structure(
                ty,
                fields
                    .iter()
                    .map(|(n, e)| Ok((&**n, e.snapshot(agent, scope)?)))
                    .collect::<Result<Vec<_>, EvalError>>()?,
            ),
            Expr::Unary(o, e) => Expr::Unary(*o, Arc::new(e.snapshot(agent, scope)?)),
            Expr::Binary(o, a, b) => Expr::Binary(
                *o,
                Arc::new(a.snapshot(agent, scope)?),
                Arc::new(b.snapshot(agent, scope)?),
            ),
        })
    }

    /// The term with each parameter of `bindings` replaced by its value (a task's
    /// parameters, bound by the step that runs it); other holes stay.
    pub fn bind(&self, bindings: &[(Arc<str>, Value)]) -> Expr {
        let bind = |e: &Arc<Expr>| Arc::new(e.bind(bindings));
        match self {
            Expr::Hole(name) => match bindings.iter().find(|(n, _)| n == name) {
                Some((_, value)) => Expr::Const(value.clone()),
                None => self.clone(),
            },
            Expr::Const(_) | Expr::Var(_) | Expr::Failure(_) => self.clone(),
            Expr::Call(f, args) => {
                Expr::Call(f.clone(), args.iter().map(|a| a.bind(bindings)).collect())
            }
            Expr::Field(e, n) => Expr::Field(bind(e), n.clone()),
            Expr::Struct(ty, fields) => Expr::Struct(
                ty.clone(),
                fields
                    .iter()
                    .map(|(n, e)| (n.clone(), e.bind(bindings)))
                    .collect(),
            ),
            Expr::Unary(o, e) => Expr::Unary(*o, bind(e)),
            Expr::Binary(o, a, b) => Expr::Binary(*o, bind(a), bind(b)),
        }
    }

    /// The conjuncts of a top-level `&&` chain.
    pub fn conjuncts(&self) -> Vec<&Expr> {
        match self {
            Expr::Binary(BinOp::And, a, b) => {
                let mut out = a.conjuncts();
                out.extend(b.conjuncts());
                out
            }
            e => vec![e],
        }
    }

    /// The logic variables of the term, left to right, each once.
    pub fn holes(&self) -> Vec<Arc<str>> {
        let mut out: Vec<Arc<str>> = Vec::new();
        self.walk(&mut |e| {
            if let Expr::Hole(name) = e
                && !out.contains(name)
            {
                out.push(name.clone());
            }
        });
        out
    }

    /// `v == c` or `c == v`: the variable and the constant.
    pub fn as_binding(&self) -> Option<(&VarRef, &Value)> {
        match self {
            Expr::Binary(BinOp::Eq, a, b) => match (&**a, &**b) {
                (Expr::Var(r), Expr::Const(c)) | (Expr::Const(c), Expr::Var(r)) => Some((r, c)),
                _ => None,
            },
            _ => None,
        }
    }

    fn walk(&self, f: &mut dyn FnMut(&Expr)) {
        f(self);
        match self {
            Expr::Call(_, args) => args.iter().for_each(|a| a.walk(f)),
            Expr::Struct(_, fields) => fields.iter().for_each(|(_, e)| e.walk(f)),
            Expr::Field(e, _) | Expr::Unary(_, e) => e.walk(f),
            Expr::Binary(_, a, b) => {
                a.walk(f);
                b.walk(f);
            }
            Expr::Const(_) | Expr::Var(_) | Expr::Failure(_) | Expr::Hole(_) => {}
        }
    }

    fn fmt_prec(&self, f: &mut fmt::Formatter<'_>, outer: u8) -> fmt::Result {
        match self {
            Expr::Const(v) => write!(f, "{v}"),
            Expr::Var(r) => write!(f, "{r}"),
            Expr::Call(name, args) => {
                write!(f, "{name}(")?;
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    a.fmt_prec(f, 0)?;
                }
                write!(f, ")")
            }
            Expr::Field(e, n) => {
                e.fmt_prec(f, POSTFIX_PRECEDENCE)?;
                write!(f, ".{n}")
            }
            Expr::Struct(ty, fields) => {
                write!(f, "{ty} {{")?;
                for (i, (n, e)) in fields.iter().enumerate() {
                    let sep = if i > 0 { ", " } else { " " };
                    write!(f, "{sep}{n}: ")?;
                    e.fmt_prec(f, 0)?;
                }
                write!(f, " }}")
            }
            Expr::Unary(op, e) => {
                write!(f, "{op}")?;
                e.fmt_prec(f, UnOp::PRECEDENCE)
            }
            Expr::Binary(op, a, b) => {
                let p = op.precedence();
                if p < outer {
                    write!(f, "(")?;
                }
                a.fmt_prec(f, p)?;
                write!(f, " {op} ")?;
                b.fmt_prec(f, p + 1)?;
                if p < outer {
                    write!(f, ")")?;
                }
                Ok(())
            }
            Expr::Failure(None) => write!(f, "failure == none"),
            Expr::Failure(Some(e)) => write!(f, "failure == {e}"),
            Expr::Hole(name) => write!(f, "{name}"),
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_prec(f, 0)
    }
}

/// Builders for terms, the vocabulary of generated code.
pub mod build {
    use super::*;

    pub fn var(agent: &str, name: &str) -> Expr {
        Expr::Var(VarRef::new(agent, name))
    }
    pub fn val(v: impl Into<Value>) -> Expr {
        Expr::Const(v.into())
    }
    pub fn call(f: &str, args: Vec<Expr>) -> Expr {
        Expr::Call(f.into(), args)
    }
    pub fn field(e: Expr, name: &str) -> Expr {
        Expr::Field(Arc::new(e), name.into())
    }
    /// `ty { name = e, ... }`, fields in declaration order: a constant when every field
    /// is one (what the logic engine reasons about), a term to evaluate otherwise.
    pub fn structure<'a>(ty: &str, fields: impl IntoIterator<Item = (&'a str, Expr)>) -> Expr {
        let fields: Vec<(&str, Expr)> = fields.into_iter().collect();
        let constants: Option<Vec<(&str, Value)>> = fields
            .iter()
            .map(|(n, e)| match e {
                Expr::Const(v) => Some((*n, v.clone())),
                _ => None,
            })
            .collect();
        if let Some(values) = constants {
            return Expr::Const(Value::structure(ty, &values));
        }
        let fields: Vec<(Arc<str>, Expr)> =
            fields.into_iter().map(|(n, e)| (n.into(), e)).collect();
        Expr::Struct(ty.into(), fields.into())
    }
    pub fn not(e: Expr) -> Expr {
        Expr::Unary(UnOp::Not, Arc::new(e))
    }
    pub fn neg(e: Expr) -> Expr {
        Expr::Unary(UnOp::Neg, Arc::new(e))
    }
    /// `failure == none`.
    pub fn no_failure() -> Expr {
        Expr::Failure(None)
    }
    /// `failure == A::E`.
    pub fn failure_is(error: &str) -> Expr {
        Expr::Failure(Some(error.into()))
    }
    /// A rule's logic variable (LANGUAGE.md §6), or a task's parameter (§7.6).
    pub fn hole(name: &str) -> Expr {
        Expr::Hole(name.into())
    }

    macro_rules! binary {
        ($($name:ident => $op:ident),* $(,)?) => {$(
            pub fn $name(a: Expr, b: Expr) -> Expr {
                Expr::Binary(BinOp::$op, Arc::new(a), Arc::new(b))
            }
        )*};
    }
    binary!(or => Or, and => And, eq => Eq, ne => Ne, lt => Lt, le => Le, gt => Gt, ge => Ge,
        add => Add, sub => Sub, mul => Mul, div => Div);
}

#[cfg(test)]
mod tests {
    use super::build::*;
    use super::*;

    fn domain() -> Domain {
        Domain::new().with_function("distance", |args| match args {
            [a, b] => Ok(Value::Double(
                (a.as_f64().map_err(|e| e.to_string())? - b.as_f64().map_err(|e| e.to_string())?)
                    .abs(),
            )),
            _ => Err("distance takes two arguments".into()),
        })
    }

    #[test]
    fn evaluates_prints_and_finds_the_target_left_to_right() {
        let goal = lt(
            call(
                "distance",
                vec![var("3DMap", "lastMerged"), var("pos", "current")],
            ),
            var("3DMap", "threshold"),
        );
        assert_eq!(
            goal.to_string(),
            "distance(3DMap::lastMerged, pos::current) < 3DMap::threshold"
        );
        assert_eq!(goal.target("pos").as_deref(), Some("3DMap"));
        assert_eq!(goal.target("3DMap").as_deref(), Some("pos"));
        let mut scope = BTreeMap::new();
        scope.insert(VarRef::new("3DMap", "lastMerged"), Value::Double(1.0));
        scope.insert(VarRef::new("pos", "current"), Value::Double(1.2));
        scope.insert(VarRef::new("3DMap", "threshold"), Value::Double(0.5));
        assert_eq!(goal.holds(&scope, &domain()), Ok(true));
        let snap = goal.snapshot("pos", &scope).expect("pos::current is known");
        assert_eq!(
            snap.to_string(),
            "distance(3DMap::lastMerged, 1.2) < 3DMap::threshold"
        );
        assert_eq!(snap.reads().len(), 2);
    }

    #[test]
    fn errors_instead_of_panics_and_prints_parentheses_only_when_needed() {
        let scope = BTreeMap::new();
        assert!(matches!(
            div(val(1), val(0)).eval(&scope, &Domain::new()),
            Err(EvalError::DivisionByZero(_))
        ));
        assert!(matches!(
            var("a", "x").eval(&scope, &Domain::new()),
            Err(EvalError::NotKnown(_))
        ));
        assert!(call("nope", vec![]).eval(&scope, &Domain::new()).is_err());
        let e = and(
            or(val(true), val(false)),
            eq(add(val(1), mul(val(2), val(3))), val(7)),
        );
        assert_eq!(e.to_string(), "(true || false) && 1 + 2 * 3 == 7");
        assert_eq!(e.holds(&scope, &Domain::new()), Ok(true));
        assert_eq!(e.conjuncts().len(), 2);
    }

    #[test]
    fn a_struct_literal_evaluates_live_and_is_a_constant_once_snapshotted() {
        let literal = structure(
            "point",
            [
                ("x", var("dispatcher", "bay")),
                ("y", mul(val(2.0), var("dispatcher", "bay"))),
                ("z", var("crane", "height")),
            ],
        );
        assert_eq!(
            literal.to_string(),
            "point { x: dispatcher::bay, y: 2.0 * dispatcher::bay, z: crane::height }"
        );
        let mut scope = BTreeMap::new();
        scope.insert(VarRef::new("dispatcher", "bay"), Value::Double(3.0));
        let expected = |z: f64| {
            Value::structure(
                "point",
                &[("x", 3.0.into()), ("y", 6.0.into()), ("z", z.into())],
            )
        };
        assert!(matches!(
            literal.eval(&scope, &Domain::new()),
            Err(EvalError::NotKnown(v)) if v == "crane::height"
        ));
        scope.insert(VarRef::new("crane", "height"), Value::Double(1.0));
        assert_eq!(literal.eval(&scope, &Domain::new()), Ok(expected(1.0)));
        assert_eq!(literal.target("dispatcher").as_deref(), Some("crane"));
        // The sender's snapshot leaves the target's variable symbolic...
        let snap = literal
            .snapshot("dispatcher", &scope)
            .expect("bay is known");
        assert_eq!(snap.reads(), vec![VarRef::new("crane", "height")]);
        // ... and the target's own snapshot makes it a constant.
        let ground = snap.snapshot("crane", &scope).expect("height is known");
        assert!(
            matches!(&ground, Expr::Struct(..)),
            "2.0 * 3.0 is still a term"
        );
        assert_eq!(
            ground.eval(&BTreeMap::new(), &Domain::new()),
            Ok(expected(1.0))
        );
        let constants = structure("point", [("x", val(1.0)), ("y", val(2.0))]);
        assert!(matches!(constants, Expr::Const(Value::Struct { .. })));
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        const OPS: [BinOp; 12] = BinOp::ALL;

        fn value() -> impl Strategy<Value = Value> {
            prop_oneof![
                any::<bool>().prop_map(Value::Bool),
                any::<i64>().prop_map(Value::Int),
                any::<f64>().prop_map(Value::Double),
                "[a-z]{0,3}".prop_map(|s| Value::str(&s)),
            ]
        }

        fn expr() -> impl Strategy<Value = Expr> {
            let leaf = prop_oneof![
                value().prop_map(Expr::Const),
                "[ab]".prop_map(|v| var("a", &v)),
                "[ab]".prop_map(|v| var("other", &v)),
            ];
            leaf.prop_recursive(4, 32, 3, |inner| {
                prop_oneof![
                    (inner.clone(), inner.clone(), 0..OPS.len())
                        .prop_map(|(a, b, op)| Expr::Binary(OPS[op], Arc::new(a), Arc::new(b))),
                    inner.clone().prop_map(not),
                    inner.clone().prop_map(neg),
                    proptest::collection::vec(inner, 0..3).prop_map(|args| call("first", args)),
                ]
            })
        }

        proptest! {
            /// Bad terms never panic, and a snapshot evaluates like the live term.
            #[test]
            fn evaluation_is_total_and_snapshots_agree(e in expr(), a in value(), b in value()) {
                let scope = BTreeMap::from([
                    (VarRef::new("a", "a"), a),
                    (VarRef::new("a", "b"), b.clone()),
                    (VarRef::new("other", "a"), b),
                ]);
                let domain = Domain::new().with_function("first", |args| {
                    args.first().cloned().ok_or_else(|| "no argument".to_string())
                });
                let live = e.eval(&scope, &domain);
                let _ = e.to_string();
                let snap = e.snapshot("a", &scope).expect("every variable of `a` is known");
                prop_assert!(snap.reads().iter().all(|r| &*r.agent != "a"));
                prop_assert_eq!(snap.eval(&scope, &domain), live);
            }
        }
    }
}
