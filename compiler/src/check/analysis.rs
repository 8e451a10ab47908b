//! Whole-agent analyses that run on typed expressions once names are resolved: constant
//! folding (for recipes that can never be selected, W0003), cycles of recipe calls
//! (E0509). They work on the model's types so that they see exactly what the code
//! generator will.

use roar_logic::ops;
use roar_logic::value::Value;

use crate::model::{BinaryOp, Expr, ExprKind};

/// The value of a ground expression made of literals and operators, if it has one:
/// the operators are the runtime's (`roar_logic::ops`), so an overflow or a division
/// by zero has none here either, and `false && x` is false whatever `x` is.
fn fold(expr: &Expr) -> Result<Value, ()> {
    match &expr.kind {
        ExprKind::Bool(b) => Ok(Value::Bool(*b)),
        ExprKind::Int(i) => Ok(match expr.ty {
            crate::model::Type::Int => Value::Int(*i),
            // An int literal typed as a double (or a newtype over one) is that double.
            _ => Value::Double(*i as f64),
        }),
        ExprKind::Double(d) => Ok(Value::Double(*d)),
        ExprKind::Unary { op, operand } => ops::unary(*op, &fold(operand)?).map_err(drop),
        ExprKind::Binary { op, lhs, rhs } => {
            let side = |e: &Expr| fold(e).and_then(|v| v.boolean().ok_or(()));
            match op {
                BinaryOp::And => ops::and(|| side(lhs), || side(rhs)).map(Value::Bool),
                BinaryOp::Or => ops::or(|| side(lhs), || side(rhs)).map(Value::Bool),
                _ => ops::binary(*op, &fold(lhs)?, &fold(rhs)?).map_err(drop),
            }
        }
        _ => Err(()),
    }
}

/// Whether a condition is false whatever the state (`false`, `1 > 2`, `x && false`).
pub(super) fn always_false(cond: &Expr) -> bool {
    fold(cond) == Ok(Value::Bool(false))
}

/// What a `Pre` condition says about the task's error context, when it is one of the
/// `failure` tests of LANGUAGE.md §7.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum FailureTest {
    /// `failure == none` (`holds`) or `failure != none` (`!holds`).
    NoFailure { holds: bool },
    /// `failure == A::E` (`holds`) or `failure != A::E` (`!holds`).
    Error {
        agent: crate::model::AgentId,
        error: crate::model::ErrorId,
        holds: bool,
    },
    /// `failure == roar::timeout` (`holds`) or its `!=`.
    Kind {
        kind: crate::model::RuntimeFailure,
        holds: bool,
    },
}

pub(super) fn failure_test(cond: &Expr) -> Option<FailureTest> {
    let ExprKind::Binary { op, lhs, rhs } = &cond.kind else {
        return None;
    };
    let holds = match op {
        BinaryOp::Eq => true,
        BinaryOp::Ne => false,
        _ => return None,
    };
    let other = match (&lhs.kind, &rhs.kind) {
        (ExprKind::Failure, other) | (other, ExprKind::Failure) => other,
        _ => return None,
    };
    match other {
        ExprKind::NoFailure => Some(FailureTest::NoFailure { holds }),
        ExprKind::Error { agent, error } => Some(FailureTest::Error {
            agent: *agent,
            error: *error,
            holds,
        }),
        ExprKind::RuntimeFailure(kind) => Some(FailureTest::Kind { kind: *kind, holds }),
        _ => None,
    }
}

/// The first pair of `failure` tests (indices into `tests`) that cannot hold together:
/// `failure == none` with `failure == A::E` or `failure != none`, and `failure == A::E`
/// with `failure != A::E`.
pub(super) fn contradictory_failure_tests(
    tests: &[(usize, FailureTest)],
) -> Option<(usize, usize)> {
    use FailureTest as F;
    let clash = |a: FailureTest, b: FailureTest| match (a, b) {
        (F::NoFailure { holds: x }, F::NoFailure { holds: y }) => x != y,
        (F::NoFailure { holds: true }, F::Error { holds: true, .. })
        | (F::Error { holds: true, .. }, F::NoFailure { holds: true })
        | (F::NoFailure { holds: true }, F::Kind { holds: true, .. })
        | (F::Kind { holds: true, .. }, F::NoFailure { holds: true }) => true,
        (F::Kind { kind: a, holds: x }, F::Kind { kind: b, holds: y }) => a == b && x != y,
        (
            F::Error {
                agent: a,
                error: e,
                holds: x,
            },
            F::Error {
                agent: b,
                error: f,
                holds: y,
            },
        ) => a == b && e == f && x != y,
        _ => false,
    };
    // Recipes have a handful of `failure` tests: the pairwise scan is cheap.
    for (i, &(ia, a)) in tests.iter().enumerate() {
        for &(ib, b) in &tests[i + 1..] {
            if clash(a, b) {
                return Some((ia, ib));
            }
        }
    }
    None
}

/// A value a condition pins a variable to: a folded constant or an enum value.
#[derive(Clone, Debug)]
enum PinnedValue {
    Constant(Value),
    Enum(crate::model::TypeId, crate::model::EnumValueId),
}

impl PinnedValue {
    /// Whether the two are equal (`Some(true)`) or differ, by the language's `==`
    /// (`-0.0` is `0.0`).
    fn equals(&self, other: &PinnedValue) -> Option<bool> {
        match (self, other) {
            (PinnedValue::Constant(a), PinnedValue::Constant(b)) => a.equals(b),
            (PinnedValue::Enum(ta, a), PinnedValue::Enum(tb, b)) => Some(ta == tb && a == b),
            _ => None,
        }
    }
}

/// `v == c` (`equal`) or `v != c`, for a variable or local `v` and a constant `c`,
/// either way round.
fn pin(cond: &Expr) -> Option<(&Expr, bool, PinnedValue)> {
    let ExprKind::Binary { op, lhs, rhs } = &cond.kind else {
        return None;
    };
    let equal = match op {
        BinaryOp::Eq => true,
        BinaryOp::Ne => false,
        _ => return None,
    };
    let value = |e: &Expr| match &e.kind {
        ExprKind::EnumValue { ty, value } => Some(PinnedValue::Enum(*ty, *value)),
        _ => fold(e).ok().map(PinnedValue::Constant),
    };
    let subject = |e: &Expr| matches!(e.kind, ExprKind::Var { .. } | ExprKind::Local(_));
    if subject(lhs) {
        Some((lhs, equal, value(rhs)?))
    } else if subject(rhs) {
        Some((rhs, equal, value(lhs)?))
    } else {
        None
    }
}

/// The first pair of conditions (indices into `conds`) that pin one variable to two
/// different values (`x == 1`, `x == 2`), or to a value and not to it (`m == flat`,
/// `m != flat`): they cannot hold together.
pub(super) fn contradictory_pins(conds: &[Expr]) -> Option<(usize, usize)> {
    let pins: Vec<(usize, (&Expr, bool, PinnedValue))> = conds
        .iter()
        .enumerate()
        .filter_map(|(i, c)| pin(c).map(|p| (i, p)))
        .collect();
    // A `Pre` has a handful of conditions: the pairwise scan is cheap.
    for (k, (i, (v, eq_a, a))) in pins.iter().enumerate() {
        for (j, (w, eq_b, b)) in &pins[k + 1..] {
            let clash = match (eq_a, eq_b) {
                (true, true) => a.equals(b) == Some(false),
                (true, false) | (false, true) => a.equals(b) == Some(true),
                (false, false) => false,
            };
            if clash && v.same_as(w) {
                return Some((*i, *j));
            }
        }
    }
    None
}

/// An edge of a graph over indices: a recipe calling another (E0509), a type holding
/// another (E0405); `span` is where the source says so.
#[derive(Clone, Copy, Debug)]
pub(super) struct Edge {
    pub target: usize,
    pub span: crate::diagnostics::Span,
}

/// Every edge that closes a cycle (a back edge of a depth-first walk in index order),
/// with the node it leaves: each cycle is reported once. Iterative, so that a long
/// chain of recipes or types cannot overflow the stack.
pub(super) fn back_edges(calls: &[Vec<Edge>]) -> Vec<(usize, Edge)> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        OnPath,
        Done,
    }
    let mut mark = vec![Mark::New; calls.len()];
    let mut back_edges = Vec::new();
    for root in 0..calls.len() {
        if mark[root] != Mark::New {
            continue;
        }
        let mut path = vec![(root, 0usize)];
        mark[root] = Mark::OnPath;
        while let Some(&mut (node, ref mut next)) = path.last_mut() {
            let Some(&site) = calls[node].get(*next) else {
                mark[node] = Mark::Done;
                path.pop();
                continue;
            };
            *next += 1;
            match mark.get(site.target) {
                Some(Mark::New) => {
                    mark[site.target] = Mark::OnPath;
                    path.push((site.target, 0));
                }
                Some(Mark::OnPath) => back_edges.push((node, site)),
                _ => {}
            }
        }
    }
    back_edges
}
