//! Types and operators: type mismatches, arity, operands, literals that take their
//! context's type, rule variables to infer, and the types the spec set declares.

use super::*;

#[test]
fn newtype_is_not_its_base() {
    let c = with_domain(
        "a = agent { readable = { dist d; double s; } }
         t = task { post = {{ d + s < 1.0 }} }
         r = recipe { task = t body = {} }",
    );
    let d = c.only(Code::TypeMismatch);
    assert_eq!(c.text(d.primary.span), "s");
    assert!(d.notes[0].contains("newtype"));
    // A literal converts; an int literal to a double too.
    let ok = with_domain(
        "a = agent { readable = { dist d = 1; double s = 2; } }
         t = task { post = {{ d + 1 < 2.5 && s * 2 > 1 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(ok.codes(), Vec::<&str>::new(), "{:#?}", ok.diags);
}

#[test]
fn condition_must_be_bool() {
    let c = run(&["a = agent { readable = { int scans; } }
         t = task { post = {{ scans }} }
         r = recipe { task = t body = {} }"]);
    assert_eq!(c.primary(Code::TypeMismatch), "scans");
    assert!(
        c.only(Code::TypeMismatch)
            .message
            .contains("expected `bool`, found `int`")
    );
}

#[test]
fn wrong_arity() {
    let c = with_domain(
        "a = agent { readable = { point g; } }
         t = task { post = {{ distance(g) < 1.0 }} }
         r = recipe { task = t body = {} }",
    );
    let d = c.only(Code::WrongArity);
    assert_eq!(c.text(d.primary.span), "distance(g)");
    assert_eq!(c.text(d.secondary[0].span), "distance");
}

#[test]
fn invalid_operands() {
    let c = run(&[
        "a = agent { controllable = { bool e; } readable = { int s; string n; } }
         t = task { post = {{ !s == 0 } { e + 1 == 2 } { n < n }} }
         r = recipe { task = t body = {} }",
    ]);
    assert_eq!(c.codes(), ["E0402", "E0402", "E0402"]);
    let ops: Vec<&str> = c.diags.iter().map(|d| c.text(d.primary.span)).collect();
    assert_eq!(ops, ["!", "+", "<"]);
}

#[test]
fn rule_variable_that_cannot_be_typed() {
    let c = run(&["rules { eq_symmetry: X == Y |- Y == X; }"]);
    assert_eq!(c.codes(), ["E0403", "E0403"]);
    assert_eq!(c.text(c.diags[0].primary.span), "X");
    // One typed use is enough, even at the end of a chain.
    let ok = run(&[
        DOMAIN,
        "rules { chain: X < Y, Y < distance(A, B) |- X < distance(A, B); }",
    ]);
    assert_eq!(ok.codes(), Vec::<&str>::new(), "{:#?}", ok.diags);
    let vars: Vec<Type> = ok.model().rules[0].vars.iter().map(|v| v.ty).collect();
    assert_eq!(vars.len(), 4);
    assert!(
        vars[..2]
            .iter()
            .all(|t| *t == Type::Named(model::TypeId(2)))
    );
}

#[test]
fn opaque_values_are_not_compared() {
    let c = with_domain(
        "a = agent { readable = { image left; image right; } }
         t = task { post = {{ left == right }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.primary(Code::OpaqueComparison), "==");
}

#[test]
fn recursive_types() {
    let c = with_domain("struct route { point head; route tail; };");
    let d = c.only(Code::RecursiveType);
    assert_eq!(c.text(d.primary.span), "tail");
    let mutual = run(&["struct a { b x; }; struct b { a y; };"]);
    assert_eq!(mutual.codes(), ["E0405"]);
}

#[test]
fn newtype_over_a_struct() {
    let c = with_domain("newtype waypoint point;");
    assert_eq!(c.primary(Code::InvalidNewtypeBase), "point");
}

#[test]
fn an_enum_without_values_is_rejected_and_gives_no_model() {
    let c = run(&["enum fault {}", "a = agent { readable = { fault f; } }"]);
    assert_eq!(c.primary(Code::EmptyEnum), "fault");
    assert!(
        c.model.is_none(),
        "nothing to generate for a variable of no value"
    );
    assert!(c.hint(Code::EmptyEnum).contains("at least one value"));
}

#[test]
fn initial_value_is_a_constant() {
    let c = with_domain("a = agent { readable = { dist g = 0.2; dist t = g * 5.0; } }");
    assert_eq!(c.primary(Code::NonConstantInit), "g");
    let mismatch = run(&["a = agent { controllable = { bool e = 1; } }"]);
    assert_eq!(mismatch.primary(Code::TypeMismatch), "1");
}

#[test]
fn literal_arithmetic_takes_the_newtype() {
    let c = with_domain(
        "a = agent { readable = { dist d = -2 * 0.5; } }
         t = task { post = {{ d < 1 + 2.5 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
    let init = c.model().agents[0].vars[0].init.as_ref().unwrap();
    let dist = Type::Named(model::TypeId(2));
    let ExprKind::Binary { lhs, rhs, .. } = &init.kind else {
        panic!()
    };
    assert_eq!((init.ty, lhs.ty, rhs.ty), (dist, dist, dist));
}

#[test]
fn failure_is_only_tested_against_none_or_an_error() {
    let c = run(&["a = agent { readable = { int x; } errors = { E } }
         t = task { post = {{ x == 1 }} }
         r1 = recipe { task = t Pre = {{ failure == failure } { failure == 3 }} body = {} }
         r2 = recipe { task = t Pre = {{ failure }} body = {} }
         r3 = recipe { task = t Pre = {{ E != failure }} body = {} }"]);
    assert_eq!(c.codes(), ["E0400", "E0400", "E0400"]);
    let texts: Vec<&str> = c.diags.iter().map(|d| c.text(d.primary.span)).collect();
    assert_eq!(texts, ["failure", "3", "failure"]);
    // `E != failure` is kept with `failure` on the left.
    let ok = run(&["a = agent { readable = { int x; } errors = { E } }
         t = task { post = {{ x == 1 }} }
         r3 = recipe { task = t Pre = {{ E != failure }} body = {} }"]);
    let pre = &ok.model().agents[0].recipes[0].pre[0];
    let ExprKind::Binary { op, lhs, .. } = &pre.kind else {
        panic!()
    };
    assert_eq!((*op, &lhs.kind), (model::BinaryOp::Ne, &ExprKind::Failure));
}

#[test]
fn the_deepest_expressions_check_on_a_test_thread_stack() {
    // Just under the syntax layer's bound, nested on the right (`+`) and through unary
    // operators and calls: the recursive walk must fit a 2 MiB test thread.
    let depth = crate::syntax::ast::MAX_EXPR_DEPTH as usize - 4;
    let sum = format!("{}x{}", "x + (".repeat(depth / 2), ")".repeat(depth / 2));
    let nots = format!("{}b", "!".repeat(depth - 2));
    let calls = format!("{}x{}", "f(".repeat(depth - 2), ")".repeat(depth - 2));
    let text = format!(
        "int f(int a);
         a = agent {{ readable = {{ int x; bool b; }} }}
         t = task {{ post = {{{{ {sum} > 0 }} {{ {nots} }} {{ {calls} > 0 }}}} }}
         r = recipe {{ task = t body = {{}} }}"
    );
    let c = run(&[&text]);
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
}
