//! What a term may name: the agents of a system, their variables and the shape of
//! their values, and the domain's functions. A term that names what does not exist,
//! or puts together values that cannot go together, is refused where it is made, at
//! once, with the nearest name (docs/DESIGN.md, §3.1 step 0).
//!
//! Why here and not in the logic layer: a goal over `arm::holdng` is not false, it is
//! meaningless. Without this check it is a value "not known yet" and a make waits for
//! ever; with it, the mission, a recipe or the target refuses it before anything lives
//! (no constraint served, no subscription). The compiler checks the same for generated
//! code; the runtime checks what people build by hand and what comes off the wire.
//!
//! The shape of a variable is the shape of its initial value (a struct's fields and
//! their shapes, an enum's type): the model declares no types, and a value of another
//! shape could never be equal to it. Ints and doubles compare (`3 == 3.0`), so they are
//! one family here; an opaque value, or a variable of an agent whose variables are not
//! known here (a remote agent), has no shape and passes.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use crate::expr::{BinOp, Domain, Expr, UnOp, VarRef};
use crate::failure::{FailureKind, NameKind};
use crate::logic::names::nearest;
use crate::mailbox::AgentName;
use crate::value::Value;

/// The shape of a value, as far as names and types go.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Shape {
    Bool,
    Int,
    Double,
    Str,
    Enum(Arc<str>),
    Struct(Arc<str>, Vec<(Arc<str>, Shape)>),
    /// Opaque, or not known here: anything goes.
    Any,
}

impl Shape {
    pub fn of(value: &Value) -> Shape {
        match value {
            Value::Bool(_) => Shape::Bool,
            Value::Int(_) => Shape::Int,
            Value::Double(_) => Shape::Double,
            Value::Str(_) => Shape::Str,
            Value::Enum { ty, .. } => Shape::Enum(ty.clone()),
            Value::Struct { ty, fields } => Shape::Struct(
                ty.clone(),
                fields
                    .iter()
                    .map(|(n, v)| (n.clone(), Shape::of(v)))
                    .collect(),
            ),
            Value::Opaque(_) => Shape::Any,
        }
    }

    fn is_number(&self) -> bool {
        matches!(self, Shape::Int | Shape::Double | Shape::Any)
    }

    /// Whether a value of one shape can be compared with (`==`) a value of the other.
    fn compatible(&self, other: &Shape) -> bool {
        match (self, other) {
            (Shape::Any, _) | (_, Shape::Any) => true,
            (Shape::Int | Shape::Double, Shape::Int | Shape::Double) => true,
            (Shape::Enum(a), Shape::Enum(b)) => a == b,
            (Shape::Struct(a, fa), Shape::Struct(b, fb)) => {
                a == b
                    && fa.len() == fb.len()
                    && fa
                        .iter()
                        .zip(fb)
                        .all(|((na, sa), (nb, sb))| na == nb && sa.compatible(sb))
            }
            // Scalars: the same kind. (The derived `==` would be a call per compare,
            // on the path of every constraint.)
            (a, b) => std::mem::discriminant(a) == std::mem::discriminant(b),
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::Bool => write!(f, "bool"),
            Shape::Int => write!(f, "int"),
            Shape::Double => write!(f, "double"),
            Shape::Str => write!(f, "string"),
            Shape::Enum(ty) => write!(f, "{ty}"),
            Shape::Struct(ty, fields) => {
                let names: Vec<&str> = fields.iter().map(|(n, _)| &**n).collect();
                write!(f, "{ty} {{ {} }}", names.join(", "))
            }
            Shape::Any => write!(f, "any value"),
        }
    }
}

/// One agent's variables and their shapes.
#[derive(Debug)]
pub(crate) struct Schema {
    vars: BTreeMap<Arc<str>, Shape>,
}

impl Schema {
    pub fn new<'a>(vars: impl IntoIterator<Item = (&'a Arc<str>, &'a Value)>) -> Schema {
        Schema {
            vars: vars
                .into_iter()
                .map(|(n, v)| (n.clone(), Shape::of(v)))
                .collect(),
        }
    }
}

/// The variables of every local agent, by agent.
pub(crate) type Schemas = BTreeMap<AgentName, Arc<Schema>>;

/// The names a term may use: the agents (and what is known of each), the functions.
pub(crate) trait Names {
    /// The local agents' variables: one snapshot per term checked, so that a check
    /// borrows the shapes it compares instead of copying each.
    fn schemas(&self) -> Arc<Schemas>;
    /// Whether an agent whose variables are not known here (a remote one) exists.
    fn exists_elsewhere(&self, name: &str) -> bool;
    /// Every agent's name, for the nearest one.
    fn agents(&self) -> Vec<Arc<str>>;
}

/// Checks that `goal`, a condition, names only what exists and puts together only
/// values that go together; the refusal names the first culprit, left to right.
pub(crate) fn check(goal: &Expr, names: &dyn Names, domain: &Domain) -> Result<(), FailureKind> {
    check_sent(goal, "", names, domain).map(|_| ())
}

/// What a constraint's sender needs to know of the agents its goal names.
pub(crate) struct Named {
    /// The first agent named, left to right, other than the sender: the target.
    pub target: Option<Arc<str>>,
    /// Whether the goal reads one of the sender's variables (they are snapshotted).
    pub reads_sender: bool,
}

/// [`check`] for a goal `sender` is about to send, and the agents it names: the check
/// visits every variable anyway, so the sender walks its goal once instead of three
/// times (this is on the path of every constraint).
pub(crate) fn check_sent(
    goal: &Expr,
    sender: &str,
    names: &dyn Names,
    domain: &Domain,
) -> Result<Named, FailureKind> {
    let schemas = names.schemas();
    let mut checker = Checker {
        names,
        schemas: &schemas,
        domain,
        sender,
        named: Named {
            target: None,
            reads_sender: false,
        },
    };
    let shape = checker.shape(goal)?;
    expect(goal, &shape, &Shape::Bool, "a condition")?;
    Ok(checker.named)
}

/// Checks that `var` names a variable of an agent that exists (for a remote agent,
/// that the agent exists): what a read refuses at once, with the nearest name.
pub(crate) fn check_var(
    var: &VarRef,
    names: &dyn Names,
    domain: &Domain,
) -> Result<(), FailureKind> {
    let schemas = names.schemas();
    let mut checker = Checker {
        names,
        schemas: &schemas,
        domain,
        sender: "",
        named: Named {
            target: None,
            reads_sender: false,
        },
    };
    checker.var(var).map(|_| ())
}

struct Checker<'a> {
    names: &'a dyn Names,
    schemas: &'a Schemas,
    domain: &'a Domain,
    sender: &'a str,
    named: Named,
}

/// A shape borrowed from the schemas when it is a variable's, made when it is a
/// constant's or an operator's.
type Found<'a> = Result<Cow<'a, Shape>, FailureKind>;

impl<'a> Checker<'a> {
    fn shape(&mut self, e: &Expr) -> Found<'a> {
        Ok(Cow::Owned(match e {
            Expr::Const(v) => Shape::of(v),
            Expr::Var(r) => return self.var(r),
            Expr::Call(f, args) => {
                let names = self.domain.names();
                if !names.iter().any(|n| **n == **f) {
                    return Err(unknown(
                        NameKind::Function,
                        f.to_string(),
                        nearest(f, names.iter().map(String::as_str)).map(str::to_string),
                    ));
                }
                for a in args {
                    self.shape(a)?;
                }
                Shape::Any
            }
            Expr::Field(base, name) => {
                return match self.shape(base)? {
                    Cow::Borrowed(Shape::Struct(_, fields)) => {
                        field(fields, base, name).map(Cow::Borrowed)
                    }
                    Cow::Owned(Shape::Struct(_, fields)) => {
                        field(&fields, base, name).map(|s| Cow::Owned(s.clone()))
                    }
                    base if *base == Shape::Any => Ok(Cow::Owned(Shape::Any)),
                    other => Err(wrong(e, "a struct", &other)),
                };
            }
            Expr::Unary(UnOp::Not, a) => {
                expect(e, &*self.shape(a)?, &Shape::Bool, "a bool")?;
                Shape::Bool
            }
            Expr::Unary(UnOp::Neg, a) => {
                let s = self.shape(a)?;
                number(e, &s)?;
                return Ok(s);
            }
            Expr::Binary(op, a, b) => {
                let (sa, sb) = (self.shape(a)?, self.shape(b)?);
                match op {
                    BinOp::And | BinOp::Or => {
                        expect(e, &sa, &Shape::Bool, "a bool")?;
                        expect(e, &sb, &Shape::Bool, "a bool")?;
                        Shape::Bool
                    }
                    BinOp::Eq | BinOp::Ne => {
                        if !sa.compatible(&sb) {
                            return Err(FailureKind::WrongType {
                                term: e.to_string(),
                                expected: sa.to_string(),
                                found: sb.to_string(),
                            });
                        }
                        Shape::Bool
                    }
                    BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                        number(e, &sa)?;
                        number(e, &sb)?;
                        Shape::Bool
                    }
                    BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => {
                        number(e, &sa)?;
                        number(e, &sb)?;
                        match (&*sa, &*sb) {
                            (Shape::Int, Shape::Int) => Shape::Int,
                            (Shape::Any, _) | (_, Shape::Any) => Shape::Any,
                            _ => Shape::Double,
                        }
                    }
                }
            }
            Expr::Failure(_) => Shape::Bool,
            Expr::Struct(ty, fields) => Shape::Struct(
                ty.clone(),
                fields
                    .iter()
                    .map(|(name, field)| Ok((name.clone(), self.shape(field)?.into_owned())))
                    .collect::<Result<_, FailureKind>>()?,
            ),
            // A rule's logic variable stands for any term.
            Expr::Hole(_) => Shape::Any,
        }))
    }

    fn var(&mut self, r: &VarRef) -> Found<'a> {
        if *r.agent == *self.sender {
            self.named.reads_sender = true;
        } else if self.named.target.is_none() {
            self.named.target = Some(r.agent.clone());
        }
        if let Some(schema) = self.schemas.get(&*r.agent) {
            return match schema.vars.get(&r.var) {
                Some(s) => Ok(Cow::Borrowed(s)),
                None => {
                    let near = nearest(&r.var, schema.vars.keys().map(|n| &**n));
                    Err(unknown(
                        NameKind::Variable,
                        r.to_string(),
                        near.map(|n| format!("{}::{n}", r.agent)),
                    ))
                }
            };
        }
        if self.names.exists_elsewhere(&r.agent) {
            return Ok(Cow::Owned(Shape::Any));
        }
        let agents = self.names.agents();
        let near = nearest(&r.agent, agents.iter().map(|a| &**a));
        Err(unknown(
            NameKind::Agent,
            r.agent.to_string(),
            near.map(str::to_string),
        ))
    }
}

/// The shape of `base.name`, among the fields of `base`'s struct.
fn field<'s>(
    fields: &'s [(Arc<str>, Shape)],
    base: &Expr,
    name: &str,
) -> Result<&'s Shape, FailureKind> {
    match fields.iter().find(|(n, _)| &**n == name) {
        Some((_, s)) => Ok(s),
        None => {
            let near = nearest(name, fields.iter().map(|(n, _)| &**n));
            Err(unknown(
                NameKind::Field,
                format!("{base}.{name}"),
                near.map(|n| format!("{base}.{n}")),
            ))
        }
    }
}

fn unknown(what: NameKind, name: String, nearest: Option<String>) -> FailureKind {
    FailureKind::UnknownName {
        what,
        name,
        nearest,
    }
}

fn wrong(term: &Expr, expected: &str, found: &Shape) -> FailureKind {
    FailureKind::WrongType {
        term: term.to_string(),
        expected: expected.to_string(),
        found: found.to_string(),
    }
}

fn expect(term: &Expr, found: &Shape, wanted: &Shape, expected: &str) -> Result<(), FailureKind> {
    if found.compatible(wanted) {
        Ok(())
    } else {
        Err(wrong(term, expected, found))
    }
}

fn number(term: &Expr, found: &Shape) -> Result<(), FailureKind> {
    if found.is_number() {
        Ok(())
    } else {
        Err(wrong(term, "a number", found))
    }
}
