//! The operators of `roar_logic::ops` (LANGUAGE.md §8.1): the typed rules and the
//! dynamic ones agree, and the engine's closure evaluates ground terms by them,
//! Kleene's connectives included. The three evaluators of the language (compiled,
//! interpreted, engine) are compared on a compiled spec in the root package's
//! `codegen-cases/tests/operators.rs`.

use roar_logic::ops::{self, BinOp, Operation, UnOp};
use roar_logic::value::EvalError;
use roar_logic::{Facts, Logic, Provenance, Truth, Value};

const INTS: [i64; 9] = [
    i64::MIN,
    i64::MIN + 1,
    -7,
    -1,
    0,
    1,
    2,
    i64::MAX - 1,
    i64::MAX,
];

const DOUBLES: [f64; 9] = [
    -0.0,
    0.0,
    -1.5,
    2.0,
    1e308,
    f64::MIN_POSITIVE,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

fn typed_int(op: BinOp, a: i64, b: i64) -> Result<Value, EvalError> {
    match op {
        BinOp::Add => ops::int_add(a, b).map(Value::Int),
        BinOp::Sub => ops::int_sub(a, b).map(Value::Int),
        BinOp::Mul => ops::int_mul(a, b).map(Value::Int),
        BinOp::Div => ops::int_div(a, b).map(Value::Int),
        BinOp::Eq => Ok(Value::Bool(a == b)),
        BinOp::Ne => Ok(Value::Bool(a != b)),
        BinOp::Lt => Ok(Value::Bool(a < b)),
        BinOp::Le => Ok(Value::Bool(a <= b)),
        BinOp::Gt => Ok(Value::Bool(a > b)),
        BinOp::Ge => Ok(Value::Bool(a >= b)),
        BinOp::And | BinOp::Or => unreachable!("not on ints"),
    }
}

fn typed_double(op: BinOp, a: f64, b: f64) -> Result<Value, EvalError> {
    let bool = |r: Result<bool, EvalError>| r.map(Value::Bool);
    match op {
        BinOp::Add => ops::double_add(a, b).map(Value::Double),
        BinOp::Sub => ops::double_sub(a, b).map(Value::Double),
        BinOp::Mul => ops::double_mul(a, b).map(Value::Double),
        BinOp::Div => ops::double_div(a, b).map(Value::Double),
        BinOp::Eq => bool(ops::double_eq(a, b)),
        BinOp::Ne => bool(ops::double_ne(a, b)),
        BinOp::Lt => bool(ops::double_lt(a, b)),
        BinOp::Le => bool(ops::double_le(a, b)),
        BinOp::Gt => bool(ops::double_gt(a, b)),
        BinOp::Ge => bool(ops::double_ge(a, b)),
        BinOp::And | BinOp::Or => unreachable!("not on doubles"),
    }
}

fn numeric_ops() -> impl Iterator<Item = BinOp> {
    BinOp::ALL
        .into_iter()
        .filter(|op| !matches!(op, BinOp::And | BinOp::Or))
}

#[test]
fn the_typed_rules_are_the_dynamic_ones() {
    for op in numeric_ops() {
        for a in INTS {
            for b in INTS {
                let dynamic = ops::binary(op, &Value::Int(a), &Value::Int(b));
                assert_eq!(dynamic, typed_int(op, a, b), "{a} {op} {b}");
            }
            // An int against a double is converted to double, on either side.
            for b in DOUBLES {
                let typed = typed_double(op, a as f64, b);
                assert_eq!(
                    ops::binary(op, &Value::Int(a), &Value::Double(b)),
                    typed,
                    "{a} {op} {b}"
                );
                let typed = typed_double(op, b, a as f64);
                assert_eq!(
                    ops::binary(op, &Value::Double(b), &Value::Int(a)),
                    typed,
                    "{b} {op} {a}"
                );
            }
        }
        for a in DOUBLES {
            for b in DOUBLES {
                let dynamic = ops::binary(op, &Value::Double(a), &Value::Double(b));
                assert_eq!(
                    format!("{dynamic:?}"),
                    format!("{:?}", typed_double(op, a, b)),
                    "{a} {op} {b}"
                );
                if let Ok(Value::Double(d)) = dynamic {
                    assert!(d.is_finite(), "{a} {op} {b} = {d}");
                }
            }
        }
    }
    for a in INTS {
        let typed = ops::int_neg(a).map(Value::Int);
        assert_eq!(ops::unary(UnOp::Neg, &Value::Int(a)), typed);
    }
    for a in DOUBLES {
        let typed = ops::double_neg(a).map(Value::Double);
        assert_eq!(
            format!("{:?}", ops::unary(UnOp::Neg, &Value::Double(a))),
            format!("{typed:?}")
        );
    }
}

#[test]
fn errors_name_the_operation() {
    let max = Value::Int(i64::MAX);
    let overflow = ops::binary(BinOp::Add, &max, &Value::Int(1)).unwrap_err();
    assert_eq!(
        overflow,
        EvalError::IntOverflow(Operation::Binary(BinOp::Add, max, Value::Int(1)))
    );
    assert_eq!(
        overflow.to_string(),
        "`9223372036854775807 + 1` overflows a 64-bit int"
    );
    assert_eq!(
        ops::int_neg(i64::MIN).unwrap_err().to_string(),
        "`-(-9223372036854775808)` overflows a 64-bit int"
    );
    assert_eq!(
        ops::int_div(i64::MIN, -1).unwrap_err().to_string(),
        "`-9223372036854775808 / -1` overflows a 64-bit int"
    );
    assert_eq!(
        ops::int_div(1, 0).unwrap_err().to_string(),
        "division by zero: `1 / 0`"
    );
    assert_eq!(
        ops::double_div(0.0, 0.0).unwrap_err().to_string(),
        "division by zero: `0.0 / 0.0`"
    );
    assert_eq!(
        ops::double_mul(1e308, 10.0).unwrap_err().to_string(),
        "`1e308 * 10.0` is not a finite number"
    );
    assert_eq!(
        ops::double_lt(f64::NAN, 1.0).unwrap_err().to_string(),
        "`NaN < 1.0` compares NaN, which is not a number"
    );
    let mismatch = ops::binary(BinOp::Add, &Value::Bool(true), &Value::Int(1));
    assert_eq!(
        mismatch.unwrap_err().to_string(),
        "type mismatch: expected a number, found true"
    );
}

#[test]
fn the_connectives_are_kleenes() {
    let fail = || Err::<bool, &str>("no value");
    let (t, f) = (|| Ok::<bool, &str>(true), || Ok::<bool, &str>(false));
    assert_eq!(ops::and(fail, f), Ok(false), "false decides `&&`");
    assert_eq!(ops::and(f, fail), Ok(false));
    assert_eq!(ops::and(fail, t), Err("no value"));
    assert_eq!(ops::and(t, t), Ok(true));
    assert_eq!(ops::or(fail, t), Ok(true), "true decides `||`");
    assert_eq!(ops::or(t, fail), Ok(true));
    assert_eq!(ops::or(fail, f), Err("no value"));
    assert_eq!(ops::or(|| Err("left"), || Err("right")), Err("left"));
    // On values: a non-boolean side is a side without a value.
    let three = Value::Int(3);
    assert_eq!(
        ops::binary(BinOp::And, &three, &Value::Bool(false)),
        Ok(Value::Bool(false))
    );
    assert!(ops::binary(BinOp::Or, &three, &Value::Bool(false)).is_err());
    assert_eq!(Truth::Unknown.and(Truth::False), Truth::False);
    assert_eq!(Truth::Unknown.or(Truth::True), Truth::True);
    assert_eq!(Truth::Unknown.and(Truth::True), Truth::Unknown);
}

#[test]
fn negative_zero_is_zero_and_nan_is_not_a_number() {
    let (neg, zero, nan) = (
        Value::Double(-0.0),
        Value::Double(0.0),
        Value::Double(f64::NAN),
    );
    assert_eq!(ops::comparison(BinOp::Eq, &neg, &zero), Ok(true));
    assert_eq!(ops::comparison(BinOp::Lt, &neg, &zero), Ok(false));
    assert_eq!(ops::comparison(BinOp::Eq, &neg, &Value::Int(0)), Ok(true));
    for op in [BinOp::Eq, BinOp::Ne, BinOp::Lt, BinOp::Ge] {
        assert!(matches!(
            ops::comparison(op, &nan, &nan),
            Err(EvalError::NaNCompared(_))
        ));
    }
    let point = |x: f64| Value::structure("point", &[("x", Value::Double(x))]);
    assert!(matches!(
        ops::comparison(BinOp::Eq, &point(f64::NAN), &point(1.0)),
        Err(EvalError::NaNCompared(_))
    ));
    assert_eq!(
        ops::comparison(BinOp::Eq, &point(-0.0), &point(0.0)),
        Ok(true)
    );
}

// ---- the engine's ground evaluation ------------------------------------------------

#[test]
fn the_engine_leaves_an_operation_without_a_value_unknown() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, y) = (t.var("x"), t.var("y"));
    let sx = t.symbol("x");
    let zero = t.constant(0i64);
    let by_zero = t.div(x, zero);
    let by_zero_again = t.div(x, zero);
    let same = t.eq(by_zero, by_zero_again);
    let x_is_x = t.eq(x, x);
    let x_le_x = t.le(x, x);
    let y_is_y = t.eq(y, y);
    let falsity = t.constant(false);
    let failed_and_false = t.and(same, falsity);
    let truth = t.constant(true);
    let failed_or_true = t.or(same, truth);
    // Kleene inside a term: `(x / 0 == 0 && false) == false` has a value.
    let inner = t.eq(by_zero, zero);
    let conjunction = t.and(inner, falsity);
    let nested = t.eq(conjunction, falsity);
    let mut facts = Facts::new();
    facts.set_value(sx, Value::Int(1), Provenance::Query);
    assert_eq!(by_zero, by_zero_again, "one interned term");
    assert_eq!(
        logic.holds(&facts, same),
        Truth::Unknown,
        "`1 / 0` has no value"
    );
    assert_eq!(logic.holds(&facts, x_is_x), Truth::True);
    assert_eq!(
        logic.holds(&facts, y_is_y),
        Truth::True,
        "y is not known yet"
    );
    assert_eq!(logic.holds(&facts, failed_and_false), Truth::False);
    assert_eq!(logic.holds(&facts, failed_or_true), Truth::True);
    assert_eq!(logic.holds(&facts, nested), Truth::True);
    assert_eq!(
        logic.evaluate(&facts, conjunction),
        Some(Value::Bool(false))
    );
    facts.set_value(sx, Value::Double(f64::NAN), Provenance::Query);
    assert_eq!(logic.holds(&facts, x_is_x), Truth::Unknown, "NaN == NaN");
    assert_eq!(logic.holds(&facts, x_le_x), Truth::Unknown);
}

#[test]
fn a_nan_value_bounds_nothing() {
    // `y < x` with x NaN, and `y < 3`: y stays below 3.
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, y) = (t.var("x"), t.var("y"));
    let sx = t.symbol("x");
    let three = t.constant(3.0);
    let five = t.constant(5.0);
    let y_below_x = t.lt(y, x);
    let y_below_3 = t.lt(y, three);
    let y_below_5 = t.lt(y, five);
    let mut facts = Facts::new();
    facts.set_value(sx, Value::Double(f64::NAN), Provenance::Query);
    facts.assert(y_below_x, Provenance::Query);
    facts.assert(y_below_3, Provenance::Query);
    assert_eq!(logic.holds(&facts, y_below_5), Truth::True);
}
