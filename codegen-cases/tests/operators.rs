//! Every operator on its edge values through the three evaluators of the language
//! (LANGUAGE.md §8.1): the compiled evaluators of `cases/operators.roar`, the
//! runtime's interpreter of the same conditions' terms, and the logic engine's ground
//! evaluation of them. The compiled and interpreted answers are the same
//! `Result<bool, EvalError>`, error included; the engine answers true, false, or
//! unknown where they fail.

use std::collections::BTreeMap;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::logic::Truth;
use roar_runtime::ops::{BinOp, Operation, UnOp};
use roar_runtime::reasoner::Reasoner;
use roar_runtime::value::EvalError;
use roar_runtime::{AgentModel, Condition, Domain, Value, VarRef};

use roar_codegen_cases::codegen_operators as spec;

struct NoFunctions;

impl spec::Domain for NoFunctions {}

/// A value of each kind a variable holds at an edge: `None` is a variable not known.
type Scope = BTreeMap<VarRef, Value>;

fn v(name: &str) -> VarRef {
    VarRef::new("edges", name)
}

fn point(x: &Value, y: &Value) -> Value {
    Value::structure("point", &[("x", x.clone()), ("y", y.clone())])
}

fn truth(answer: &Result<bool, EvalError>) -> Truth {
    match answer {
        Ok(true) => Truth::True,
        Ok(false) => Truth::False,
        Err(_) => Truth::Unknown,
    }
}

/// The spec's conditions, each with its text as written (`a + b == r`), and the
/// three evaluators.
struct Paths {
    domain: Domain,
    conditions: Vec<(String, Condition)>,
    reasoner: Reasoner,
}

impl Paths {
    fn new() -> Paths {
        let agents = spec::agents(spec::Implementations {
            domain: NoFunctions,
        });
        let model: &AgentModel = &agents.models[0];
        let reasoner = Reasoner::new(model, &agents.domain);
        let conditions = model
            .tasks
            .iter()
            .flat_map(|t| t.pre.iter().chain(&t.post))
            .map(|c| (c.term.to_string().replace("edges::", ""), c.clone()))
            .collect();
        Paths {
            domain: agents.domain,
            conditions,
            reasoner,
        }
    }

    /// The answer of condition `i`'s compiled evaluator, after checking that the
    /// interpreter gives the same one and the engine the same truth.
    fn answer_of(&mut self, i: usize, scope: &Scope) -> Result<bool, EvalError> {
        let (text, c) = &self.conditions[i];
        assert!(c.eval.is_some(), "`{text}` is compiled");
        let compiled = c.holds(scope, &self.domain);
        let interpreted = c.term.holds(scope, &self.domain);
        assert_eq!(compiled, interpreted, "`{text}` on {scope:?}");
        let engine = self.reasoner.holds(scope, &c.term);
        assert_eq!(engine, truth(&compiled), "`{text}` on {scope:?}");
        compiled
    }

    /// [`Paths::answer_of`] the condition written `text`.
    fn answer(&mut self, text: &str, scope: &Scope) -> Result<bool, EvalError> {
        let i = self
            .conditions
            .iter()
            .position(|(t, _)| t == text)
            .unwrap_or_else(|| panic!("no condition `{text}` in the spec"));
        self.answer_of(i, scope)
    }

    /// Every condition of the spec agrees on `scope`; how many there are.
    fn all_agree(&mut self, scope: &Scope) -> usize {
        for i in 0..self.conditions.len() {
            let _ = self.answer_of(i, scope);
        }
        self.conditions.len()
    }
}

const INTS: [i64; 11] = [
    i64::MIN,
    i64::MIN + 1,
    -7,
    -2,
    -1,
    0,
    1,
    2,
    7,
    i64::MAX - 1,
    i64::MAX,
];

/// Doubles at their edges, and an int in a double variable (as a requester may write
/// `val(3)` for a double goal): with a double it is converted.
fn doubles() -> Vec<Value> {
    [
        -0.0,
        0.0,
        1.0,
        -1.5,
        1e308,
        f64::MAX,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ]
    .into_iter()
    .map(Value::Double)
    .chain([Value::Int(3)])
    .collect()
}

fn bools() -> [Option<bool>; 3] {
    [Some(true), Some(false), None]
}

/// A scope: ints `a`, `b` with result `r`; doubles `x`, `y` with result `s` (the
/// structs and newtypes built from them); booleans `p`, `q` (`None`: not known).
fn scope(a: i64, b: i64, r: i64, x: &Value, y: &Value, s: f64, p: Option<bool>) -> Scope {
    let mut scope = BTreeMap::from([
        (v("a"), Value::Int(a)),
        (v("b"), Value::Int(b)),
        (v("r"), Value::Int(r)),
        (v("x"), x.clone()),
        (v("y"), y.clone()),
        (v("s"), Value::Double(s)),
        (v("q"), Value::Bool(true)),
    ]);
    // Struct fields and newtypes hold doubles: only plain variables test the mix.
    let double = |value: &Value| Value::Double(value.number().unwrap_or(0.0));
    scope.insert(v("u"), point(&double(x), &double(y)));
    scope.insert(v("w"), point(&double(y), &double(x)));
    scope.insert(v("d"), double(x));
    scope.insert(v("e"), double(y));
    if let Some(p) = p {
        scope.insert(v("p"), Value::Bool(p));
    }
    scope
}

#[test]
fn the_three_paths_agree_on_every_operator_at_every_edge() {
    let mut paths = Paths::new();
    let (mut checked, mut scopes) = (0, 0);
    let (one, zero) = (Value::Double(1.0), Value::Double(0.0));
    for a in INTS {
        for b in INTS {
            // `r` is each result in turn, so that each `a op b == r` is once true.
            let results = [a.checked_add(b), a.checked_sub(b), a.checked_mul(b)]
                .into_iter()
                .chain([a.checked_div(b), a.checked_neg(), Some(0)])
                .flatten();
            for r in results {
                // `p` in turn true, false and not known.
                let p = bools()[scopes % 3];
                scopes += 1;
                checked += paths.all_agree(&scope(a, b, r, &one, &zero, 0.0, p));
            }
        }
    }
    let values = doubles();
    for x in &values {
        for y in &values {
            let (fx, fy) = (x.number().unwrap_or(0.0), y.number().unwrap_or(0.0));
            for s in [fx + fy, fx - fy, fx * fy, fx / fy, -fx, fx + 1.0, 0.0] {
                let p = bools()[scopes % 3];
                scopes += 1;
                checked += paths.all_agree(&scope(7, 0, 0, x, y, s, p));
            }
        }
    }
    assert!(checked > 50_000, "{checked} evaluations");
}

fn ints(a: i64, b: i64, r: i64) -> Scope {
    scope(
        a,
        b,
        r,
        &Value::Double(1.0),
        &Value::Double(2.0),
        0.0,
        Some(true),
    )
}

fn doubles_of(x: f64, y: f64, s: f64) -> Scope {
    scope(1, 1, 0, &Value::Double(x), &Value::Double(y), s, Some(true))
}

fn binary(op: BinOp, a: impl Into<Value>, b: impl Into<Value>) -> Operation {
    Operation::Binary(op, a.into(), b.into())
}

#[test]
fn ints_are_checked_and_divide_toward_zero() {
    let mut paths = Paths::new();
    let (max, min) = (i64::MAX, i64::MIN);
    let overflow = |op, a: i64, b: i64| Err(EvalError::IntOverflow(binary(op, a, b)));
    assert_eq!(
        paths.answer("a + b == r", &ints(max, 1, 0)),
        overflow(BinOp::Add, max, 1)
    );
    assert_eq!(
        paths.answer("a - b == r", &ints(min, 1, 0)),
        overflow(BinOp::Sub, min, 1)
    );
    assert_eq!(
        paths.answer("a * b == r", &ints(max, 2, 0)),
        overflow(BinOp::Mul, max, 2)
    );
    assert_eq!(
        paths.answer("a / b == r", &ints(min, -1, 0)),
        overflow(BinOp::Div, min, -1)
    );
    assert_eq!(
        paths.answer("-a == r", &ints(min, 0, 0)),
        Err(EvalError::IntOverflow(Operation::Unary(
            UnOp::Neg,
            Value::Int(min)
        )))
    );
    let by_zero = paths.answer("a / b == r", &ints(1, 0, 0));
    assert_eq!(
        by_zero,
        Err(EvalError::DivisionByZero(binary(BinOp::Div, 1, 0)))
    );
    assert_eq!(
        by_zero.map_err(|e| e.to_string()),
        Err("division by zero: `1 / 0`".to_owned())
    );
    assert_eq!(paths.answer("a / b == r", &ints(7, -2, -3)), Ok(true));
    assert_eq!(paths.answer("a / b == r", &ints(-7, 2, -3)), Ok(true));
    assert_eq!(
        paths.answer("a + b == r", &ints(max, -1, max - 1)),
        Ok(true)
    );
    assert_eq!(
        paths
            .answer("-a == r", &ints(min, 0, 0))
            .map_err(|e| e.to_string()),
        Err("`-(-9223372036854775808)` overflows a 64-bit int".to_owned())
    );
}

#[test]
fn doubles_never_produce_nan_nor_infinities() {
    let mut paths = Paths::new();
    assert_eq!(
        paths.answer("x / y == s", &doubles_of(1.0, 0.0, 0.0)),
        Err(EvalError::DivisionByZero(binary(BinOp::Div, 1.0, 0.0)))
    );
    assert_eq!(
        paths.answer("x / y == s", &doubles_of(0.0, 0.0, 0.0)),
        Err(EvalError::DivisionByZero(binary(BinOp::Div, 0.0, 0.0)))
    );
    assert_eq!(
        paths.answer("x * y == s", &doubles_of(1e308, 10.0, 0.0)),
        Err(EvalError::NotFinite(binary(BinOp::Mul, 1e308, 10.0)))
    );
    let nan = f64::NAN;
    assert!(matches!(
        paths.answer("x + y == s", &doubles_of(nan, 1.0, 0.0)),
        Err(EvalError::NotFinite(_))
    ));
    assert!(matches!(
        paths.answer("-x == s", &doubles_of(f64::INFINITY, 1.0, 0.0)),
        Err(EvalError::NotFinite(_))
    ));
    assert_eq!(
        paths.answer("x * y == s", &doubles_of(1e154, 1e154, 1e308)),
        Ok(true)
    );
}

#[test]
fn nan_has_no_equality_nor_order_and_negative_zero_is_zero() {
    let mut paths = Paths::new();
    let nan = doubles_of(f64::NAN, 1.0, 0.0);
    for text in ["x == y", "x != y", "x < y", "x <= y", "x > y", "x >= y"] {
        let answer = paths.answer(text, &nan);
        assert!(
            matches!(&answer, Err(EvalError::NaNCompared(_))),
            "`{text}`: {answer:?}"
        );
    }
    assert!(matches!(
        paths.answer("u == w", &nan),
        Err(EvalError::NaNCompared(_))
    ));
    assert!(matches!(
        paths.answer("d < e", &nan),
        Err(EvalError::NaNCompared(_))
    ));
    let zeros = doubles_of(-0.0, 0.0, 0.0);
    assert_eq!(paths.answer("x == y", &zeros), Ok(true));
    assert_eq!(paths.answer("x != y", &zeros), Ok(false));
    assert_eq!(paths.answer("x < y", &zeros), Ok(false));
    assert_eq!(paths.answer("x <= y", &zeros), Ok(true));
    assert_eq!(paths.answer("u == w", &zeros), Ok(true));
}

#[test]
fn an_int_meets_a_double_as_a_double() {
    let mut paths = Paths::new();
    let mixed = scope(
        1,
        1,
        0,
        &Value::Int(3),
        &Value::Double(3.0),
        4.0,
        Some(true),
    );
    assert_eq!(paths.answer("x == y", &mixed), Ok(true));
    assert_eq!(paths.answer("x < y", &mixed), Ok(false));
    assert_eq!(paths.answer("x + 1.0 == s", &mixed), Ok(true));
    assert_eq!(paths.answer("x - y == s", &mixed), Ok(false));
    let nan = scope(1, 1, 0, &Value::Int(3), &Value::Double(f64::NAN), 0.0, None);
    assert_eq!(
        paths.answer("x == y", &nan),
        Err(EvalError::NaNCompared(binary(BinOp::Eq, 3.0, f64::NAN)))
    );
}

#[test]
fn connectives_decide_however_the_other_side_fails() {
    let mut paths = Paths::new();
    let with = |p| scope(1, 0, 0, &Value::Double(1.0), &Value::Double(0.0), 0.0, p);
    let by_zero = Err(EvalError::DivisionByZero(binary(BinOp::Div, 1, 0)));
    assert_eq!(
        paths.answer("a / b > 0 && p", &with(Some(false))),
        Ok(false)
    );
    assert_eq!(
        paths.answer("p && a / b > 0", &with(Some(false))),
        Ok(false)
    );
    assert_eq!(paths.answer("a / b > 0 && p", &with(Some(true))), by_zero);
    assert_eq!(paths.answer("a / b > 0 || p", &with(Some(true))), Ok(true));
    assert_eq!(paths.answer("a / b > 0 || p", &with(Some(false))), by_zero);
    assert_eq!(
        paths.answer("p || x / y > 0.0", &with(Some(true))),
        Ok(true)
    );
    // Both sides fail: the left one's error.
    assert_eq!(paths.answer("a / b > 0 && p", &with(None)), by_zero);
    assert_eq!(
        paths.answer("p && q", &with(None)),
        Err(EvalError::NotKnown("edges::p".into()))
    );
    let mut unknown_p_false_q = with(None);
    unknown_p_false_q.insert(v("q"), Value::Bool(false));
    assert_eq!(paths.answer("p && q", &unknown_p_false_q), Ok(false));
}

#[test]
fn literals_alone_follow_the_same_rules() {
    let mut paths = Paths::new();
    let empty = Scope::new();
    let max = i64::MAX;
    assert_eq!(
        paths.answer("9223372036854775807 + 1 > 0", &empty),
        Err(EvalError::IntOverflow(binary(BinOp::Add, max, 1)))
    );
    assert_eq!(
        paths.answer("-9223372036854775807 - 2 < 0", &empty),
        Err(EvalError::IntOverflow(binary(BinOp::Sub, -max, 2)))
    );
    assert_eq!(
        paths.answer("9223372036854775807 * 2 > 0", &empty),
        Err(EvalError::IntOverflow(binary(BinOp::Mul, max, 2)))
    );
    assert!(matches!(
        paths.answer("1 / 0 == 0", &empty),
        Err(EvalError::DivisionByZero(_))
    ));
    assert!(matches!(
        paths.answer("1.0 / 0.0 > 0.0", &empty),
        Err(EvalError::DivisionByZero(_))
    ));
    assert!(matches!(
        paths.answer("0.0 / 0.0 == 0.0", &empty),
        Err(EvalError::DivisionByZero(_))
    ));
    assert_eq!(paths.answer("-0.0 == 0.0", &empty), Ok(true));
    assert_eq!(paths.answer("!(-0.0 < 0.0)", &empty), Ok(true));
    assert_eq!(paths.answer("7 / -2 == -3", &empty), Ok(true));
}

#[test]
fn an_initial_value_without_a_value_is_the_types_default() {
    let agents = spec::agents(spec::Implementations {
        domain: NoFunctions,
    });
    let initial = |name: &str| {
        agents.models[0]
            .variables
            .iter()
            .find(|v| &*v.name == name)
            .map(|v| v.initial.clone())
            .expect("declared")
    };
    assert_eq!(initial("overflowed"), Value::Int(0));
    assert_eq!(initial("infinite"), Value::Double(0.0));
    assert_eq!(initial("negative_zero"), Value::Double(-0.0), "bit for bit");
}

/// A recipe body: `set q a / b > 0 || b == 0`, `set r a + b`, `set summed true`.
#[tokio::test(start_paused = true)]
async fn a_body_sets_what_has_a_value_and_fails_on_an_overflow() {
    let system = spec::agents(spec::Implementations {
        domain: NoFunctions,
    })
    .spawn()
    .expect("valid model");
    let summed = || eq(var("edges", "summed"), val(true));
    system.make(eq(var("edges", "a"), val(6))).await.expect("a");
    system.make(eq(var("edges", "b"), val(0))).await.expect("b");
    system.make(summed()).await.expect("6 + 0");
    assert_eq!(system.value(&v("q")).await, Some(Value::Bool(true)));
    assert_eq!(system.value(&v("r")).await, Some(Value::Int(6)));

    let system = spec::agents(spec::Implementations {
        domain: NoFunctions,
    })
    .spawn()
    .expect("valid model");
    system
        .make(eq(var("edges", "a"), val(i64::MAX)))
        .await
        .expect("a");
    system.make(eq(var("edges", "b"), val(1))).await.expect("b");
    let failure = system.make(summed()).await.expect_err("an overflow");
    let text = failure.to_string();
    assert!(
        text.contains("`9223372036854775807 + 1` overflows a 64-bit int"),
        "{text}"
    );
    assert_eq!(system.value(&v("r")).await, Some(Value::Int(0)));
}
