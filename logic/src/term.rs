//! Terms: hash-consed trees over symbols, constants and operators.
//!
//! Every condition the engine sees is built once, by generated code or by the runtime,
//! then compared and indexed many times while reasoning and planning. So terms are
//! interned in a [`TermStore`]: a [`TermId`] is a `u32`, equal terms have equal ids,
//! and equality, hashing and "have I seen this atom" are integer operations. Names
//! (variables, functions, types) are interned the same way as [`Symbol`]s.
//!
//! Values ([`Value`]) are *not* interned by the reasoning core: a sensor pushes a new
//! position many times a second, and interning each one would grow the store without
//! bound. Values enter a [`TermStore`] only when code writes them as constants of a
//! term (a condition's literal), which is a bounded set.

use std::collections::HashMap;
use std::fmt;
use std::hash::Hash;

use crate::ops::POSTFIX_PRECEDENCE;

/// An interned name: a state variable (`isEmpty`, `pos::current`), a domain function
/// (`distance`), a rule hole (`X`) or a struct field (`x`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Symbol(pub(crate) u32);

impl Symbol {
    /// The symbol's index in its store (dense, in order of first interning).
    pub fn index(self) -> u32 {
        self.0
    }
}

/// An interned term of one [`TermStore`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TermId(pub(crate) u32);

impl TermId {
    /// The term's index in its store (dense, in order of first interning).
    pub fn index(self) -> u32 {
        self.0
    }
}

/// A constant: the value of a variable, a literal, the result of a domain function.
/// The runtime's one value type (see [`crate::value`] for its equalities); the engine
/// never sees its `Opaque` variant.
pub use crate::value::Value;

/// The operators of conditions, defined once for the whole project (LANGUAGE.md §8).
pub use crate::ops::{BinOp, UnOp};

/// One node of a term; its children are [`TermId`]s of the same store.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Term {
    /// A literal.
    Const(Value),
    /// A state variable, known or not: `isEmpty`, `pos::current`. The engine treats
    /// it as an unknown constant unless a fact gives its value.
    Var(Symbol),
    /// A logic variable of a rule (`X` in `X < Y, Y < Z |- X < Z`): it matches any
    /// term. It never appears in facts.
    Hole(Symbol),
    /// A call of a domain (pure) function.
    App(Symbol, Box<[TermId]>),
    /// `p.x`: a struct field.
    Field(TermId, Symbol),
    Unary(UnOp, TermId),
    Binary(BinOp, TermId, TermId),
}

/// The interner of terms and symbols of one agent's logic.
///
/// Constructors return the existing id when the term was built before, so building a
/// condition twice costs two hash look-ups per node and no new memory.
#[derive(Clone, Debug, Default)]
pub struct TermStore {
    symbols: Vec<Box<str>>,
    symbol_ids: HashMap<Box<str>, Symbol>,
    terms: Vec<Term>,
    term_ids: HashMap<Term, TermId>,
}

impl TermStore {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Interns a name.
    pub fn symbol(&mut self, name: &str) -> Symbol {
        if let Some(&symbol) = self.symbol_ids.get(name) {
            return symbol;
        }
        let symbol = Symbol(self.symbols.len() as u32);
        self.symbols.push(name.into());
        self.symbol_ids.insert(name.into(), symbol);
        symbol
    }

    /// The symbol of a name already interned.
    pub fn find_symbol(&self, name: &str) -> Option<Symbol> {
        self.symbol_ids.get(name).copied()
    }

    /// The name of a symbol. A symbol of another store yields `"?"`.
    pub fn name(&self, symbol: Symbol) -> &str {
        self.symbols.get(symbol.0 as usize).map_or("?", |name| name)
    }

    /// Interns a term node.
    pub fn intern(&mut self, term: Term) -> TermId {
        if let Some(&id) = self.term_ids.get(&term) {
            return id;
        }
        let id = TermId(self.terms.len() as u32);
        self.terms.push(term.clone());
        self.term_ids.insert(term, id);
        id
    }

    /// The term of an id, `None` for an id of another store.
    pub fn get(&self, id: TermId) -> Option<&Term> {
        self.terms.get(id.0 as usize)
    }

    /// The id of a term already interned, without interning it.
    pub fn find(&self, term: &Term) -> Option<TermId> {
        self.term_ids.get(term).copied()
    }

    /// Number of distinct terms interned.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether no term was interned yet.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// A literal.
    pub fn constant(&mut self, value: impl Into<Value>) -> TermId {
        self.intern(Term::Const(value.into()))
    }

    /// A state variable by name (`"isEmpty"`, `"pos::current"`).
    pub fn var(&mut self, name: &str) -> TermId {
        let symbol = self.symbol(name);
        self.intern(Term::Var(symbol))
    }

    /// A rule's logic variable by name.
    pub fn hole(&mut self, name: &str) -> TermId {
        let symbol = self.symbol(name);
        self.intern(Term::Hole(symbol))
    }

    /// A call of the domain function `function`.
    pub fn app(&mut self, function: &str, args: &[TermId]) -> TermId {
        let symbol = self.symbol(function);
        self.intern(Term::App(symbol, args.into()))
    }

    /// `base.field`.
    pub fn field(&mut self, base: TermId, field: &str) -> TermId {
        let symbol = self.symbol(field);
        self.intern(Term::Field(base, symbol))
    }

    /// `op a`.
    pub fn unary(&mut self, op: UnOp, a: TermId) -> TermId {
        self.intern(Term::Unary(op, a))
    }

    /// `a op b`.
    pub fn binary(&mut self, op: BinOp, a: TermId, b: TermId) -> TermId {
        self.intern(Term::Binary(op, a, b))
    }

    pub fn eq(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Eq, a, b)
    }

    pub fn ne(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Ne, a, b)
    }

    pub fn lt(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Lt, a, b)
    }

    pub fn le(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Le, a, b)
    }

    pub fn gt(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Gt, a, b)
    }

    pub fn ge(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Ge, a, b)
    }

    pub fn and(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::And, a, b)
    }

    pub fn or(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Or, a, b)
    }

    pub fn not(&mut self, a: TermId) -> TermId {
        self.unary(UnOp::Not, a)
    }

    pub fn neg(&mut self, a: TermId) -> TermId {
        self.unary(UnOp::Neg, a)
    }

    pub fn add(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Add, a, b)
    }

    pub fn sub(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Sub, a, b)
    }

    pub fn mul(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Mul, a, b)
    }

    pub fn div(&mut self, a: TermId, b: TermId) -> TermId {
        self.binary(BinOp::Div, a, b)
    }

    /// The state variables a term mentions, sorted, without duplicates.
    pub fn vars_of(&self, id: TermId) -> Vec<Symbol> {
        let mut out = Vec::new();
        self.collect_vars(id, &mut out);
        out.sort_unstable();
        out.dedup();
        out
    }

    pub(crate) fn collect_vars(&self, id: TermId, out: &mut Vec<Symbol>) {
        match self.get(id) {
            Some(Term::Var(symbol)) => out.push(*symbol),
            Some(Term::App(_, args)) => args.iter().for_each(|&arg| self.collect_vars(arg, out)),
            Some(Term::Field(base, _)) | Some(Term::Unary(_, base)) => {
                self.collect_vars(*base, out)
            }
            Some(Term::Binary(_, a, b)) => {
                self.collect_vars(*a, out);
                self.collect_vars(*b, out);
            }
            Some(Term::Const(_)) | Some(Term::Hole(_)) | None => {}
        }
    }

    /// Whether a term contains a rule hole.
    pub fn has_holes(&self, id: TermId) -> bool {
        match self.get(id) {
            Some(Term::Hole(_)) => true,
            Some(Term::App(_, args)) => args.iter().any(|&arg| self.has_holes(arg)),
            Some(Term::Field(base, _)) | Some(Term::Unary(_, base)) => self.has_holes(*base),
            Some(Term::Binary(_, a, b)) => self.has_holes(*a) || self.has_holes(*b),
            Some(Term::Const(_)) | Some(Term::Var(_)) | None => false,
        }
    }

    /// A printable form of a term, in the spec's syntax.
    pub fn display(&self, id: TermId) -> TermDisplay<'_> {
        TermDisplay { store: self, id }
    }
}

/// A term printed in the spec's syntax; see [`TermStore::display`].
pub struct TermDisplay<'a> {
    store: &'a TermStore,
    id: TermId,
}

impl TermDisplay<'_> {
    fn write(&self, f: &mut fmt::Formatter<'_>, id: TermId, parent: u8) -> fmt::Result {
        let store = self.store;
        match store.get(id) {
            None => write!(f, "<term {}>", id.0),
            Some(Term::Const(value)) => write!(f, "{value}"),
            Some(Term::Var(symbol)) | Some(Term::Hole(symbol)) => f.write_str(store.name(*symbol)),
            Some(Term::App(function, args)) => {
                write!(f, "{}(", store.name(*function))?;
                for (i, &arg) in args.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    self.write(f, arg, 0)?;
                }
                f.write_str(")")
            }
            Some(Term::Field(base, field)) => {
                self.write(f, *base, POSTFIX_PRECEDENCE)?;
                write!(f, ".{}", store.name(*field))
            }
            Some(Term::Unary(op, a)) => {
                f.write_str(op.as_str())?;
                self.write(f, *a, UnOp::PRECEDENCE)
            }
            Some(Term::Binary(op, a, b)) => {
                let precedence = op.precedence();
                let parens = precedence <= parent;
                if parens {
                    f.write_str("(")?;
                }
                // Left-associative: the left operand may share our precedence.
                self.write(f, *a, precedence - 1)?;
                write!(f, " {} ", op.as_str())?;
                self.write(f, *b, precedence)?;
                if parens {
                    f.write_str(")")?;
                }
                Ok(())
            }
        }
    }
}

impl fmt::Display for TermDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write(f, self.id, 0)
    }
}
