//! Tests of the syntax layer: tokens, trees (printed as compact s-expressions),
//! diagnostics and their locations, recovery, depth, and never panicking.

use super::ast::*;
use super::lexer::{Token, lex};
use super::parse;
use crate::diagnostics::{Code, Diagnostic, Diagnostics};

// -- helpers -------------------------------------------------------------------------

fn parse_ok(text: &str) -> File {
    let mut sink = Diagnostics::new();
    let file = parse(0, text, &mut sink);
    let diagnostics: Vec<_> = sink
        .into_iter()
        .map(|d| format!("{} {} at {:?}", d.code, d.message, d.primary.span))
        .collect();
    assert!(
        diagnostics.is_empty(),
        "unexpected diagnostics for {text:?}: {diagnostics:#?}"
    );
    file
}

fn parse_err(text: &str) -> (File, Vec<Diagnostic>) {
    let mut sink = Diagnostics::new();
    let file = parse(0, text, &mut sink);
    (file, sink.into_sorted())
}

fn codes(text: &str) -> Vec<Code> {
    parse_err(text).1.iter().map(|d| d.code).collect()
}

fn tokens(text: &str) -> Vec<Token<'_>> {
    let mut sink = Diagnostics::new();
    let tokens = lex(0, text, &mut sink).into_iter().map(|t| t.1).collect();
    assert!(
        sink.is_empty(),
        "unexpected lexical diagnostics for {text:?}"
    );
    tokens
}

fn sexpr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Bool(b) => b.to_string(),
        ExprKind::Int(i) => i.to_string(),
        ExprKind::Double(d) => format!("{d:?}"),
        ExprKind::Str(s) => format!("{s:?}"),
        ExprKind::None => "none".into(),
        ExprKind::Failure => "failure".into(),
        ExprKind::Path(p) => p.to_text(),
        ExprKind::Field { base, field } => format!("(. {} {})", sexpr(base), field.name),
        ExprKind::Call { callee, args } => {
            let args: Vec<_> = args.iter().map(sexpr).collect();
            format!(
                "(call {}{}{})",
                callee.to_text(),
                if args.is_empty() { "" } else { " " },
                args.join(" ")
            )
        }
        ExprKind::Unary { op, operand, .. } => format!("({} {})", op.as_str(), sexpr(operand)),
        ExprKind::Binary { op, lhs, rhs, .. } => {
            format!("({} {} {})", op.as_str(), sexpr(lhs), sexpr(rhs))
        }
        ExprKind::Primitive { primitive, arg, .. } => {
            format!("({} {})", primitive.as_str(), sexpr(arg))
        }
        ExprKind::StructLit { ty, names, values } => {
            let fields: Vec<_> = names
                .iter()
                .zip(values)
                .map(|(n, v)| format!(" ({} {})", n.name, sexpr(v)))
                .collect();
            format!("(struct {}{})", ty.name, fields.concat())
        }
        ExprKind::Error => "<error>".into(),
    }
}

fn stmt_sexpr(s: &Stmt) -> String {
    let kind = match &s.kind {
        StmtKind::Expr(e) => sexpr(e),
        StmtKind::Abort(e) => format!("(abort {})", sexpr(e)),
        StmtKind::Let { name, value } => format!("(let {} {})", name.name, sexpr(value)),
        StmtKind::Set { target, value } => format!("(set {} {})", target.to_text(), sexpr(value)),
        StmtKind::Fail(p) => format!("(fail {})", p.to_text()),
        StmtKind::If {
            cond,
            then,
            otherwise,
        } => format!(
            "(if {} ({}) ({}))",
            sexpr(cond),
            block_sexpr(then),
            block_sexpr(otherwise)
        ),
        StmtKind::While { cond, body } => {
            format!("(while {} ({}))", sexpr(cond), block_sexpr(body))
        }
        StmtKind::Retry { count, body } => {
            format!("(retry {} ({}))", sexpr(count), block_sexpr(body))
        }
        StmtKind::Parallel { branches, .. } => format!("(parallel {})", block_sexpr(branches)),
        StmtKind::Error => "<error>".into(),
    };
    match &s.within {
        Some(w) => format!("(within {} {kind})", sexpr(&w.bound)),
        None => kind,
    }
}

fn block_sexpr(stmts: &[Stmt]) -> String {
    stmts.iter().map(stmt_sexpr).collect::<Vec<_>>().join(" ")
}

/// The expression of `rules { e |- ; }`.
fn expr_of(text: &str) -> String {
    let file = parse_ok(&format!("rules {{ {text} |- ; }}"));
    match &file.items[0].kind {
        ItemKind::Rules(r) => sexpr(&r.rules[0].premises[0]),
        other => panic!("not rules: {other:?}"),
    }
}

fn recipe_of(file: &File) -> &Recipe {
    file.items
        .iter()
        .find_map(|i| match &i.kind {
            ItemKind::Recipe(r) => Some(r),
            _ => None,
        })
        .expect("a recipe")
}

fn body_of(stmts: &str) -> Vec<String> {
    let file = parse_ok(&format!(
        "r = recipe {{ Post = {{{{ x }}}} body = {{ {stmts} }} }}"
    ));
    recipe_of(&file).body.stmts.iter().map(stmt_sexpr).collect()
}

fn text_at(text: &str, d: &Diagnostic) -> String {
    text[d.primary.span.range()].to_string()
}

fn line_of(text: &str, offset: u32) -> usize {
    text[..offset as usize].matches('\n').count() + 1
}

/// Runs `f` on a thread with a 2 MiB stack, as a small test thread would have.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(2 * 1024 * 1024)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("no stack overflow")
}

// -- the paper's listings ------------------------------------------------------------

const LISTING_1: &str = r#"
struct point {
    double x, y, z;
};

newtype dist double;
dist distance(point A, point B);

clear = task {
    pre = {{isEmpty == false}}
    post = {{isEmpty == true}}
}

merge = task {
    pre = {{isEmpty == false}}
    post = {{isEmpty == false}
            {distance(lastMerged, pos::current) < threshold}}
}

panoramicView = task {
    pre = {{isEmpty == true}}
    post = {{isEmpty == false}
            {distance(lastMerged, pos::current) < threshold}}
}
"#;

const LISTING_2_FIXED: &str = r#"
3DPath_reach_goal = recipe {
 Pre = {{ failure == none }}
 Post = {{ distance(goal, pos::current) < goalThreshold }}
 body = {
 ensure (distance(3DMap::lastMerged, pos::current) <
 threshold)
 ensure (3DPath::goal == goal)
 ensure (control::tracker == 3DPath::plan)
 wait (distance(goal, pos::current) < goalThreshold)
 }
}
"#;

const LISTING_2_PRINTED: &str = r#"
3DPath_reach_goal = recipe {
 Pre = {{ failure == none }}
 Post = {{ distance(goal, pos::current) < goalThreshold }}
 }
 body = {
 ensure (distance(3DMap::lastMerged, pos::current) <
 threshold))
 ensure (3DPath::goal == goal)
 ensure (control::tracker == 3DPath::plan)
 wait (distance(goal, pos::current) < goalThreshold)
}
"#;

const LISTING_3: &str = r#"
3DPath_reach_goal_planning_failed = recipe {
 Pre = {{failure == 3DPath::Path_not_found}}
 Post = {{distance(goal, pos::current) < goalThreshold}}
 Body = {
   /* Often, 3DPath fails because map is incorrect,
    clear the map and take new information */
   make(3DMap::empty == true)
   make(distance(3DMap::lastMerged, pos::current) < 0.0)

   /* call regular method */
   3dPath_reach_goal()
}}
"#;

const AGENT: &str = r#"
3DMap = agent {
    controllable = { bool isEmpty = true; }
    readable     = { point lastMerged; dist threshold = 0.5; }
    private      = { int merges = 0; }
    errors       = { No_data, Incoherent }
}
rules {
    symmetry:     distance(A, B) < D |- distance(B, A) < D;
    transitivity: X < Y, Y < Z |- X < Z;
    never_both:   isEmpty == true, merges > 0 |- ;     // empty conclusion: inconsistent
}
"#;

#[test]
fn listing_1_parses() {
    let file = parse_ok(LISTING_1);
    let kinds: Vec<_> = file
        .items
        .iter()
        .map(|i| std::mem::discriminant(&i.kind))
        .collect();
    assert_eq!(kinds.len(), 6);
    let ItemKind::Struct(point) = &file.items[0].kind else {
        panic!("struct")
    };
    let fields: Vec<_> = point
        .fields
        .iter()
        .map(|f| format!("{} {}", f.ty.name, f.name.name))
        .collect();
    assert_eq!(fields, ["double x", "double y", "double z"]);
    let ItemKind::Function(distance) = &file.items[2].kind else {
        panic!("function")
    };
    assert_eq!(distance.ret.name, "dist");
    assert_eq!(distance.params.len(), 2);
    let ItemKind::Task(merge) = &file.items[4].kind else {
        panic!("task")
    };
    assert_eq!(merge.name.name, "merge");
    let post: Vec<_> = merge.post.conds.iter().map(sexpr).collect();
    assert_eq!(
        post,
        [
            "(== isEmpty false)",
            "(< (call distance lastMerged pos::current) threshold)"
        ]
    );
    assert_eq!(
        &LISTING_1[merge.post.key.expect("post written").range()],
        "post"
    );
}

#[test]
fn listing_2_fixed_parses() {
    let file = parse_ok(LISTING_2_FIXED);
    let recipe = recipe_of(&file);
    assert_eq!(recipe.name.name, "3DPath_reach_goal");
    assert_eq!(
        recipe.pre.conds.iter().map(sexpr).collect::<Vec<_>>(),
        ["(== failure none)"]
    );
    let body: Vec<_> = recipe.body.stmts.iter().map(stmt_sexpr).collect();
    assert_eq!(
        body,
        [
            "(ensure (< (call distance 3DMap::lastMerged pos::current) threshold))",
            "(ensure (== 3DPath::goal goal))",
            "(ensure (== control::tracker 3DPath::plan))",
            "(wait (< (call distance goal pos::current) goalThreshold))",
        ]
    );
}

#[test]
fn listing_3_parses() {
    let file = parse_ok(LISTING_3);
    let recipe = recipe_of(&file);
    let body: Vec<_> = recipe.body.stmts.iter().map(stmt_sexpr).collect();
    assert_eq!(
        body,
        [
            "(make (== 3DMap::empty true))",
            "(make (< (call distance 3DMap::lastMerged pos::current) 0.0))",
            "(call 3dPath_reach_goal)",
        ]
    );
    assert_eq!(&LISTING_3[recipe.body.key.expect("Body").range()], "Body");
}

#[test]
fn agent_and_rules_parse() {
    let file = parse_ok(AGENT);
    let ItemKind::Agent(agent) = &file.items[0].kind else {
        panic!("agent")
    };
    assert_eq!(agent.name.name, "3DMap");
    let readable: Vec<_> = agent
        .readable
        .vars
        .iter()
        .map(|v| {
            format!(
                "{} {} {}",
                v.ty.name,
                v.name.name,
                v.init.as_ref().map_or("-".into(), sexpr)
            )
        })
        .collect();
    assert_eq!(readable, ["point lastMerged -", "dist threshold 0.5"]);
    assert_eq!(
        agent
            .errors
            .errors
            .iter()
            .map(|e| e.name.as_str())
            .collect::<Vec<_>>(),
        ["No_data", "Incoherent"]
    );
    let ItemKind::Rules(rules) = &file.items[1].kind else {
        panic!("rules")
    };
    assert_eq!(rules.rules.len(), 3);
    assert_eq!(
        rules.rules[1].label.as_ref().map(|l| l.name.as_str()),
        Some("transitivity")
    );
    assert_eq!(rules.rules[1].premises.len(), 2);
    assert!(rules.rules[2].conclusions.is_empty());
}

#[test]
fn printed_listing_2_points_at_the_stray_brace_first() {
    let (file, diagnostics) = parse_err(LISTING_2_PRINTED);
    assert!(diagnostics.len() >= 2, "{diagnostics:#?}");
    let first = &diagnostics[0];
    assert_eq!(first.code, Code::UnexpectedToken);
    assert_eq!(text_at(LISTING_2_PRINTED, first), "}");
    assert_eq!(
        line_of(LISTING_2_PRINTED, first.primary.span.start),
        5,
        "the `}}` after `Post`"
    );
    assert!(
        first.message.contains("before its `body`"),
        "{}",
        first.message
    );
    assert_eq!(&LISTING_2_PRINTED[first.secondary[0].span.range()], "body");
    // The extra `)` after `threshold` has its own diagnostic.
    let paren = diagnostics
        .iter()
        .find(|d| text_at(LISTING_2_PRINTED, d) == ")")
        .expect("the extra `)`");
    assert_eq!(line_of(LISTING_2_PRINTED, paren.primary.span.start), 8);
    // And the body is still the recipe's: the checker sees all of it but the broken
    // statement.
    let recipe = recipe_of(&file);
    assert!(
        LISTING_2_PRINTED[file.items[0].span.range()]
            .trim_end()
            .ends_with("goalThreshold)\n}")
    );
    let body: Vec<_> = recipe.body.stmts.iter().map(stmt_sexpr).collect();
    assert_eq!(body.len(), 5, "{body:?}");
    assert_eq!(body[1], "<error>");
    assert!(!diagnostics.iter().any(|d| d.code == Code::MissingField));
}

// -- lexer -----------------------------------------------------------------------------

#[test]
fn every_keyword_and_punctuation_is_a_token() {
    let text = "agent task recipe struct newtype enum opaque action rules import make ensure wait \
                assert abort let set fail true false none failure within if else while retry \
                parallel";
    use Token::*;
    assert_eq!(
        tokens(text),
        [
            Agent, Task, Recipe, Struct, Newtype, Enum, Opaque, Action, Rules, Import, Make,
            Ensure, Wait, Assert, Abort, Let, Set, Fail, True, False, None, Failure, Within, If,
            Else, While, Retry, Parallel
        ]
    );
    assert_eq!(
        tokens("|- :: == != <= >= && || { } ( ) , ; : . = + - * / < > !"),
        [
            Turnstile, ColonColon, EqEq, NotEq, Le, Ge, AndAnd, OrOr, LBrace, RBrace, LParen,
            RParen, Comma, Semi, Colon, Dot, Eq, Plus, Minus, Star, Slash, Lt, Gt, Bang
        ]
    );
    assert_eq!(
        tokens("pre Pre post Post body Body prefer Prefer end End Task"),
        [
            Pre, Pre, Post, Post, Body, Body, Prefer, Prefer, End, End, TaskField
        ]
    );
    assert_eq!(
        tokens("controllable Controllable readable Readable private Private errors Errors"),
        [
            Controllable,
            Controllable,
            Readable,
            Readable,
            Private,
            Private,
            Errors,
            Errors
        ]
    );
}

#[test]
fn digit_led_names_and_numbers() {
    use Token::*;
    assert_eq!(
        tokens("3DMap 2DPath 3DPath_reach_goal 3e5 42 0.5 1.0e-3 2.5E+4 _x x_1"),
        [
            Ident("3DMap"),
            Ident("2DPath"),
            Ident("3DPath_reach_goal"),
            Ident("3e5"),
            Int(42),
            Double(0.5),
            Double(1.0e-3),
            Double(2.5e4),
            Ident("_x"),
            Ident("x_1")
        ]
    );
    // A byte-order mark and CRLF line ends are blanks.
    assert_eq!(tokens("\u{feff}a\r\nb"), [Ident("a"), Ident("b")]);
    // `1.` is an int and a dot; keywords inside names stay names.
    assert_eq!(
        tokens("1. agents pre_x"),
        [Int(1), Dot, Ident("agents"), Ident("pre_x")]
    );
}

#[test]
fn comments_nest_and_strings_unescape() {
    use Token::*;
    assert_eq!(
        tokens("a /* x /* y */ z */ b // c\n d"),
        [Ident("a"), Ident("b"), Ident("d")]
    );
    assert_eq!(tokens(r#""a\"b""#), [Str(r#"a\"b"#)]);
    let file = parse_ok(r#"import "dir/a\"b\\c\n\t.roar";"#);
    let ItemKind::Import(import) = &file.items[0].kind else {
        panic!("import")
    };
    assert_eq!(import.path, "dir/a\"b\\c\n\t.roar");
}

#[test]
fn lexical_errors_have_their_codes_and_places() {
    let cases: &[(&str, Code, &str)] = &[
        ("rules { a @ b |- ; }", Code::UnexpectedCharacter, "@"),
        ("rules { a \0 b |- ; }", Code::NulByte, "\0"),
        ("import \"a\0b\";", Code::NulByte, "\0"),
        ("import \"abc", Code::UnterminatedString, "\"abc"),
        (r#"import "a\qb";"#, Code::InvalidEscape, "\\q"),
        ("/* a /* b */ c", Code::UnterminatedComment, "/*"),
        (
            "rules { x == 99999999999999999999 |- ; }",
            Code::NumberOutOfRange,
            "99999999999999999999",
        ),
        (
            "rules { x == 1.0e999 |- ; }",
            Code::NumberOutOfRange,
            "1.0e999",
        ),
    ];
    for (text, code, at) in cases {
        let (_, diagnostics) = parse_err(text);
        assert_eq!(diagnostics.len(), 1, "{text:?}: {diagnostics:#?}");
        assert_eq!(diagnostics[0].code, *code, "{text:?}");
        assert_eq!(text_at(text, &diagnostics[0]), *at, "{text:?}");
    }
    // Adjacent stray characters are one diagnostic, and lexing goes on after them.
    let (_, diagnostics) = parse_err("rules { a @@# b |- ; } $ ");
    assert_eq!(
        diagnostics.iter().map(|d| d.code).collect::<Vec<_>>(),
        [Code::UnexpectedCharacter; 2]
    );
    assert_eq!(text_at("rules { a @@# b |- ; } $ ", &diagnostics[0]), "@@#");
}

// -- expressions -----------------------------------------------------------------------

#[test]
fn precedence_and_associativity() {
    let cases = [
        ("a || b && c", "(|| a (&& b c))"),
        ("a && b || c", "(|| (&& a b) c)"),
        ("a < b && c < d", "(&& (< a b) (< c d))"),
        ("a == b < c", "(== a (< b c))"),
        ("a < b == c", "(== (< a b) c)"),
        ("a + b < c * d", "(< (+ a b) (* c d))"),
        ("a - b - c", "(- (- a b) c)"),
        ("a / b * c", "(* (/ a b) c)"),
        ("a + b * c", "(+ a (* b c))"),
        ("-a * b", "(* (- a) b)"),
        ("!a && b", "(&& (! a) b)"),
        ("- -a", "(- (- a))"),
        ("-p.x", "(- (. p x))"),
        ("f(a).b.c", "(. (. (call f a) b) c)"),
        ("A::x.y", "(. A::x y)"),
        ("(a + b) * c", "(* (+ a b) c)"),
        ("a || b || c", "(|| (|| a b) c)"),
        ("mode::flat == m", "(== mode::flat m)"),
        (
            "f() + g(1, 2.5, \"s\", none, true)",
            "(+ (call f) (call g 1 2.5 \"s\" none true))",
        ),
        (
            "failure != 3DPath::Path_not_found",
            "(!= failure 3DPath::Path_not_found)",
        ),
        ("(a < b) < c", "(< (< a b) c)"),
        ("end + pre", "(+ end pre)"),
    ];
    for (text, expected) in cases {
        assert_eq!(expr_of(text), expected, "{text}");
    }
}

#[test]
fn comparisons_do_not_chain() {
    for text in [
        "rules { a < b < c |- ; }",
        "rules { a == b == c |- ; }",
        "rules { a <= b > c >= d |- ; }",
    ] {
        let (_, diagnostics) = parse_err(text);
        assert_eq!(diagnostics.len(), 1, "{text}: {diagnostics:#?}");
        assert_eq!(diagnostics[0].code, Code::ChainedComparison);
        assert!(
            diagnostics[0].hint.as_deref().unwrap_or("").contains("&&"),
            "{:?}",
            diagnostics[0].hint
        );
    }
    let (_, diagnostics) = parse_err("rules { a < b < c |- ; }");
    assert_eq!(
        diagnostics[0].hint.as_deref(),
        Some("write `a < b && b < c`")
    );
}

#[test]
fn spans_cover_what_was_written() {
    let text = "rules { (a + b) * f(c) |- ; }";
    let file = parse_ok(text);
    let ItemKind::Rules(rules) = &file.items[0].kind else {
        panic!("rules")
    };
    let e = &rules.rules[0].premises[0];
    assert_eq!(&text[e.span.range()], "(a + b) * f(c)");
    let ExprKind::Binary {
        lhs, rhs, op_span, ..
    } = &e.kind
    else {
        panic!("binary")
    };
    assert_eq!(&text[lhs.span.range()], "(a + b)");
    assert_eq!(&text[rhs.span.range()], "f(c)");
    assert_eq!(&text[op_span.range()], "*");
    assert_eq!(&text[rules.rules[0].span.range()], "(a + b) * f(c) |- ;");
}

// -- statements --------------------------------------------------------------------------

#[test]
fn every_statement_form() {
    assert_eq!(
        body_of(
            "make(p) ensure(q); wait (r) assert(s) abort x abort(y) let a b let c = ensure(d) \
             set v 1 set w = v + 1 set A::v 2 f(a, b) r() fail(E) fail(A::E) fail E; let ok = make(p)"
        ),
        [
            "(make p)",
            "(ensure q)",
            "(wait r)",
            "(assert s)",
            "(abort x)",
            "(abort y)",
            "(let a b)",
            "(let c (ensure d))",
            "(set v 1)",
            "(set w (+ v 1))",
            "(set A::v 2)",
            "(call f a b)",
            "(call r)",
            "(fail E)",
            "(fail A::E)",
            "(fail E)",
            "(let ok (make p))",
        ]
    );
}

#[test]
fn recipe_fields_are_collected() {
    let text = "r = recipe { task = t Pre = {} Post = {{a}{b}} prefer = -2 body = {} end = { set busy false } }";
    let file = parse_ok(text);
    let recipe = recipe_of(&file);
    assert_eq!(recipe.task.as_ref().map(|t| t.name.as_str()), Some("t"));
    assert!(recipe.pre.conds.is_empty());
    assert_eq!(recipe.post.conds.len(), 2);
    let prefer = recipe.prefer.as_ref().expect("prefer");
    assert_eq!(prefer.value, -2);
    assert_eq!(&text[prefer.span.range()], "-2");
    assert_eq!(recipe.end.as_ref().map(|e| e.stmts.len()), Some(1));
}

#[test]
fn field_names_are_names_elsewhere() {
    let file = parse_ok("end = task { post = {{ pre == body }} } errors pre(end x, Task);");
    assert!(matches!(&file.items[0].kind, ItemKind::Task(t) if t.name.name == "end"));
    let ItemKind::Function(f) = &file.items[1].kind else {
        panic!("function")
    };
    assert_eq!(
        (f.ret.name.as_str(), f.name.name.as_str()),
        ("errors", "pre")
    );
}

#[test]
fn field_problems_are_reported() {
    assert_eq!(
        codes("t = task { pre = {} post = {} bodyy = { f() } }"),
        [Code::UnknownField]
    );
    let (_, d) = parse_err("t = task { pre = {} post = {} bodyy = { f() } }");
    assert!(
        d[0].hint.as_deref().unwrap_or("").contains("`body`")
            || d[0].notes.iter().any(|n| n.contains("pre"))
    );
    assert_eq!(
        codes("t = task { post = {} body = {} }"),
        [Code::UnknownField]
    );
    assert_eq!(
        codes("t = task { post = {} post = {} }"),
        [Code::DuplicateField]
    );
    assert_eq!(codes("t = task { pre = {} }"), [Code::MissingField]);
    assert_eq!(codes("r = recipe { Post = {} }"), [Code::MissingField]);
    assert_eq!(codes("r = recipe { body = {} }"), [Code::MissingField]);
    assert_eq!(codes("r = recipe { task = t body = {} }"), []);
    let (_, d) = parse_err("r = recipe { Bod = {} Post = {} }");
    assert_eq!(
        d.iter().map(|d| d.code).collect::<Vec<_>>(),
        [Code::MissingField, Code::UnknownField]
    );
    assert_eq!(d[1].hint.as_deref(), Some("did you mean `body`?"));
}

// -- recovery ----------------------------------------------------------------------------

#[test]
fn three_independent_errors_give_three_diagnostics() {
    let text = THREE_ERRORS;
    let (file, diagnostics) = parse_err(text);
    let found: Vec<_> = diagnostics
        .iter()
        .map(|d| (d.code, line_of(text, d.primary.span.start)))
        .collect();
    assert_eq!(
        found,
        [
            (Code::UnexpectedToken, 2),
            (Code::UnexpectedToken, 4),
            (Code::UnexpectedToken, 6)
        ],
        "{diagnostics:#?}"
    );
    // Every item survived, and the statement after the broken one too.
    assert_eq!(file.items.len(), 3);
    assert_eq!(
        recipe_of(&file)
            .body
            .stmts
            .iter()
            .map(stmt_sexpr)
            .collect::<Vec<_>>(),
        ["(make (== x 1))", "<error>", "(wait (== x 2))"]
    );
}

const THREE_ERRORS: &str = r#"
a = agent { readable = { int x = 1 + ; } }
r = recipe {
    Post = {{ x > }}
    body = {
        make(x == 1))
        wait(x == 2)
    }
}
t = task { post = {{ x == 2 }} }
"#;

#[test]
fn errors_name_what_was_expected() {
    let (_, d) = parse_err("r = recipe { Post = {} body = { make(x) ) } }");
    assert_eq!(d.len(), 1, "{d:#?}");
    assert!(d[0].message.starts_with("expected "), "{}", d[0].message);
    assert!(d[0].message.contains("a statement"), "{}", d[0].message);
    assert!(d[0].message.ends_with("found `)`"), "{}", d[0].message);
    let (_, d) = parse_err("r = recipe { Post = {} body = { make(x) }");
    assert_eq!(
        d.iter().map(|d| d.code).collect::<Vec<_>>(),
        [Code::UnexpectedEof]
    );
}

#[test]
fn a_misspelt_keyword_gets_a_suggestion() {
    let (_, d) = parse_err("r = recipie { body = {} }");
    assert_eq!(d.len(), 1, "{d:#?}");
    assert_eq!(
        d[0].message,
        "expected `agent`, `task` or `recipe`, found name `recipie`"
    );
    assert_eq!(d[0].hint.as_deref(), Some("did you mean `recipe`?"));
}

#[test]
fn a_broken_item_does_not_hide_the_next() {
    let (file, d) = parse_err("struct p { double x, , z } newtype dist double; opaque image");
    assert_eq!(d.len(), 1, "{d:#?}");
    assert_eq!(file.items.len(), 3);
    let (file, d) = parse_err("+ + ) newtype dist double");
    assert_eq!(d.len(), 1, "{d:#?}");
    assert!(matches!(
        file.items.last().map(|i| &i.kind),
        Some(ItemKind::Newtype(_))
    ));
}

// -- depth and size ----------------------------------------------------------------------

#[test]
fn twenty_thousand_parentheses() {
    on_small_stack(|| {
        let n = 20_000;
        let text = format!("rules {{ {}1{} |- ; }}", "(".repeat(n), ")".repeat(n));
        let file = parse_ok(&text);
        let ItemKind::Rules(rules) = &file.items[0].kind else {
            panic!("rules")
        };
        assert_eq!(sexpr(&rules.rules[0].premises[0]), "1");
        // Nested operators are bounded instead: one E0103, and the tree stays shallow.
        let text = format!("rules {{ {}1{} |- ; }}", "-(".repeat(n), ")".repeat(n));
        let (file, d) = parse_err(&text);
        assert_eq!(
            d.iter().map(|d| d.code).collect::<Vec<_>>(),
            [Code::NestingTooDeep]
        );
        let ItemKind::Rules(rules) = &file.items[0].kind else {
            panic!("rules")
        };
        assert!(rules.rules[0].premises[0].is_error());
        // Unclosed: a clean end-of-file diagnostic.
        let text = format!("rules {{ {}1", "(".repeat(n));
        assert_eq!(codes(&text), [Code::UnexpectedEof]);
    });
}

#[test]
fn fifty_thousand_terms() {
    on_small_stack(|| {
        for op in [" + ", " && ", " * ", " || "] {
            let terms = vec!["1"; 50_000].join(op);
            let text = format!("rules {{ {terms} |- ; }}");
            let (file, d) = parse_err(&text);
            assert_eq!(
                d.iter().map(|d| d.code).collect::<Vec<_>>(),
                [Code::NestingTooDeep],
                "{op}"
            );
            let ItemKind::Rules(rules) = &file.items[0].kind else {
                panic!("rules")
            };
            let e = &rules.rules[0].premises[0];
            assert!(e.is_error() && e.depth() <= MAX_EXPR_DEPTH);
            assert_eq!(
                e.span.range(),
                8..8 + terms.len(),
                "the error covers the whole expression"
            );
        }
        // Up to the bound is fine.
        let terms = vec!["1"; MAX_EXPR_DEPTH as usize].join(" + ");
        let file = parse_ok(&format!("rules {{ {terms} |- ; }}"));
        let ItemKind::Rules(rules) = &file.items[0].kind else {
            panic!("rules")
        };
        assert_eq!(rules.rules[0].premises[0].depth(), MAX_EXPR_DEPTH);
    });
}

#[test]
fn deep_and_stray_braces() {
    on_small_stack(|| {
        let n = 20_000;
        let text = format!("r = recipe {{ body = {{ {}", "{".repeat(n));
        assert_eq!(codes(&text), [Code::UnexpectedEof]);
        let text = format!("newtype d double {} opaque image", "}".repeat(n));
        let (file, d) = parse_err(&text);
        assert_eq!(d.len(), 1, "one diagnostic for the run of `}}`");
        assert!(matches!(
            file.items.last().map(|i| &i.kind),
            Some(ItemKind::Opaque(_))
        ));
        let text = format!("rules {{ {}}} opaque image", "(".repeat(n));
        let (file, d) = parse_err(&text);
        assert_eq!(d.len(), 1, "{d:#?}");
        assert!(matches!(
            file.items.last().map(|i| &i.kind),
            Some(ItemKind::Opaque(_))
        ));
    });
}

// -- never panics ------------------------------------------------------------------------

mod never_panics {
    use super::*;
    use proptest::prelude::*;

    const PIECES: &[&str] = &[
        "agent",
        "task",
        "recipe",
        "struct",
        "newtype",
        "enum",
        "opaque",
        "action",
        "rules",
        "import",
        "make",
        "ensure",
        "wait",
        "assert",
        "abort",
        "let",
        "set",
        "fail",
        "true",
        "false",
        "none",
        "failure",
        "pre",
        "Post",
        "body",
        "end",
        "prefer",
        "controllable",
        "readable",
        "private",
        "errors",
        "Task",
        "|-",
        "::",
        "==",
        "!=",
        "<=",
        ">=",
        "&&",
        "||",
        "{",
        "}",
        "(",
        ")",
        ",",
        ";",
        ":",
        ".",
        "=",
        "+",
        "-",
        "*",
        "/",
        "<",
        ">",
        "!",
        "x",
        "3DMap",
        "42",
        "0.5",
        "\"s\"",
        "\"",
        "/*",
        "*/",
        "//",
        "\n",
        "@",
        "\0",
        "{{",
        "}}",
    ];

    fn check(text: &str) {
        let mut sink = Diagnostics::new();
        let file = parse(0, text, &mut sink);
        assert_eq!(file.span.range(), 0..text.len());
        for d in sink.iter() {
            assert!(d.primary.span.end as usize <= text.len());
            assert!(text.is_char_boundary(d.primary.span.start as usize));
            assert!(text.is_char_boundary(d.primary.span.end as usize));
        }
    }

    proptest! {
        #[test]
        fn on_token_soup(pieces in proptest::collection::vec(0..PIECES.len(), 0..80)) {
            let text: Vec<&str> = pieces.iter().map(|&i| PIECES[i]).collect();
            check(&text.join(" "));
        }

        #[test]
        fn on_random_text(text in "\\PC{0,200}") {
            check(&text);
        }

        /// Random bytes, made text the way `SourceDb` does.
        #[test]
        fn on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            check(&String::from_utf8_lossy(&bytes));
        }

        #[test]
        fn on_mutated_listings(cut in 0usize..400, len in 0usize..12, insert in 0..PIECES.len()) {
            for listing in [LISTING_1, LISTING_2_PRINTED, LISTING_3, AGENT] {
                let mut text = listing.to_string();
                let start = cut.min(text.len());
                let end = (start + len).min(text.len());
                if text.is_char_boundary(start) && text.is_char_boundary(end) {
                    text.replace_range(start..end, PIECES[insert]);
                }
                check(&text);
            }
        }
    }
}

#[test]
fn struct_literals_are_primaries_with_fields_in_the_order_written() {
    assert_eq!(
        expr_of("point { y = 2.0, x = a + 1, } == p"),
        "(== (struct point (y 2.0) (x (+ a 1))) p)"
    );
    assert_eq!(expr_of("point {}.x"), "(. (struct point) x)");
    assert_eq!(
        expr_of("leg { from = point { x = 0.0 }, to = q }"),
        "(struct leg (from (struct point (x 0.0))) (to q))"
    );
    assert_eq!(
        body_of("set p point { x = 1.0 } wait (p == q)"),
        ["(set p (struct point (x 1.0)))", "(wait (== p q))"]
    );
}

#[test]
fn if_else_chains_and_within_suffixes_parse_as_statements() {
    assert_eq!(
        body_of("if (a) { set x 1 } else if (b) { wait (c) } else { fail E } set y 2"),
        [
            "(if a ((set x 1)) ((if b ((wait c)) ((fail E)))))",
            "(set y 2)"
        ]
    );
    assert_eq!(
        body_of("make (p) within 2.0 let ok = f(x) within t * 2.0; r() within 1"),
        [
            "(within 2.0 (make p))",
            "(within (* t 2.0) (let ok (call f x)))",
            "(within 1 (call r))"
        ]
    );
    assert_eq!(
        body_of("while (n < 3) { retry (2) { f() } } within 9.0"),
        ["(within 9.0 (while (< n 3) ((retry 2 ((call f))))))"]
    );
    assert_eq!(
        body_of("parallel { make (p) wait (q) within 1.0 } within 2.0"),
        ["(within 2.0 (parallel (make p) (within 1.0 (wait q))))"]
    );
}

// -- parametrised tasks (LANGUAGE.md §7.6) ------------------------------------------

fn tasks_of(file: &File) -> Vec<&Task> {
    file.items
        .iter()
        .filter_map(|item| match &item.kind {
            ItemKind::Task(t) => Some(t),
            _ => None,
        })
        .collect()
}

#[test]
fn task_parameters_parse_in_order_each_typed_and_named() {
    let file = parse_ok(
        "goto = task(point p, double speed) { pre = {{reachable(p)}} post = {{distance(current, p) < speed}} }\n\
         rest = task() { post = {{idle}} }\n\
         plain = task { post = {{idle}} }",
    );
    let tasks = tasks_of(&file);
    let params: Vec<Vec<(String, String)>> = tasks
        .iter()
        .map(|t| {
            (t.params.iter())
                .map(|p| (p.ty.name.clone(), p.name.name.clone()))
                .collect()
        })
        .collect();
    assert_eq!(
        params,
        vec![
            vec![
                ("point".to_owned(), "p".to_owned()),
                ("double".to_owned(), "speed".to_owned())
            ],
            vec![],
            vec![],
        ]
    );
    assert_eq!(sexpr(&tasks[0].pre.conds[0]), "(call reachable p)");
}

#[test]
fn a_task_parameter_without_a_name_or_a_type_is_a_syntax_error() {
    for text in [
        "goto = task(point) { post = {{x}} }",
        "goto = task(p) { post = {{x}} }",
        "goto = task(point p { post = {{x}} }",
    ] {
        let codes = codes(text);
        assert!(codes.contains(&Code::UnexpectedToken), "{text}: {codes:?}");
    }
}
