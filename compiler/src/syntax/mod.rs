//! The syntax layer: `.roar` text to an [`ast::File`], never failing.
//!
//! Three parts, one per concern: [`lexer`] (logos) makes borrowed tokens and reports
//! lexical errors itself; the LR(1) grammar (`grammar.lalrpop`, lalrpop) gives the
//! shape; its actions call the `ParseState` of the file, whose work is split by job:
//! `tree.rs` builds the nodes, `fields.rs` assembles the fields of agents, tasks and
//! recipes, `error.rs` turns lalrpop's errors into diagnostics.
//!
//! Why LR with lalrpop: the language is small, operator-heavy and has optional `;`, and a
//! generated table-driven parser checks the grammar for ambiguity at build time and uses
//! an explicit stack, so deep input cannot overflow the machine stack. Why recovery the
//! way it is: lalrpop's `!` resumes at the innermost state that accepts the next token,
//! so each braced context has an error production followed by what it may skip, braces
//! balanced (see the grammar's header); a cascade of errors from one mistake is silenced
//! until three tokens have been read past it, as yacc does. Fields (`pre`, `Body`, ...)
//! are checked by the parser (E0104 to E0106), not the checker. Expressions are bounded
//! to [`ast::MAX_EXPR_DEPTH`] (E0103 beyond).

pub mod ast;
mod error;
mod fields;
pub mod lexer;
#[cfg(test)]
mod tests;
mod tree;

use crate::diagnostics::Diagnostics;
use crate::source::FileId;

lalrpop_util::lalrpop_mod!(
    #[allow(
        clippy::all,
        clippy::pedantic,
        unused,
        dead_code,
        unused_qualifications
    )]
    grammar,
    "/syntax/grammar.rs"
);

/// Parses one file. Never panics, always returns a tree: where the text is wrong the
/// tree holds `Error` nodes and `sink` the diagnostics, in source order.
pub fn parse(file: FileId, text: &str, sink: &mut Diagnostics) -> ast::File {
    let mut report = lexer::LexReport::default();
    let mut state = tree::ParseState::new(file, text);
    let tokens = lexer::Tokens::new(file, text, &mut report);
    let tops = match grammar::FileParser::new().parse(&mut state, tokens) {
        Ok(tops) => tops,
        Err(error) => {
            state.fatal(error);
            Vec::new()
        }
    };
    let starts = token_starts(file, text, &state);
    let (items, mut diagnostics) = state.finish(tops, &starts, report.unterminated_comment);
    diagnostics.append(&mut report.diagnostics);
    diagnostics.sort_by_key(|d| (d.primary.span.start, d.primary.span.end));
    sink.extend(diagnostics);
    ast::File {
        file,
        items,
        span: crate::diagnostics::Span::new(file, 0, text.len()),
    }
}

/// Where each token starts, to name the recoveries; a valid text has none, so the
/// tokens are lexed again (the same ones: lexing is deterministic) only then.
fn token_starts(file: FileId, text: &str, state: &tree::ParseState<'_>) -> Vec<usize> {
    if !state.has_recoveries() {
        return Vec::new();
    }
    let mut scratch = lexer::LexReport::default();
    lexer::Tokens::new(file, text, &mut scratch)
        .map(|t| t.0)
        .collect()
}

/// Parses a goal given on its own (one expression, as `make` takes it: the `roar`
/// command line's), with the same diagnostics as in a file. Never panics: where the
/// text is wrong the expression is an `Error` node and `sink` holds why.
pub fn parse_goal(file: FileId, text: &str, sink: &mut Diagnostics) -> ast::Expr {
    let mut report = lexer::LexReport::default();
    let mut state = tree::ParseState::new(file, text);
    let tokens = lexer::Tokens::new(file, text, &mut report);
    let whole = crate::diagnostics::Span::new(file, 0, text.len());
    let goal = match grammar::GoalParser::new().parse(&mut state, tokens) {
        Ok(goal) => *goal,
        Err(error) => {
            state.fatal(error);
            ast::Expr::error(whole)
        }
    };
    let starts = token_starts(file, text, &state);
    let (_, mut diagnostics) = state.finish(Vec::new(), &starts, report.unterminated_comment);
    diagnostics.append(&mut report.diagnostics);
    diagnostics.sort_by_key(|d| (d.primary.span.start, d.primary.span.end));
    sink.extend(diagnostics);
    goal
}
