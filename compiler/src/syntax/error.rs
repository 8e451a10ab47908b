//! Parse-error messages: lalrpop's errors turned into diagnostics.
//!
//! Kept apart from the grammar's helpers ([`super::tree`], [`super::fields`]) because it
//! is the one part that speaks lalrpop's language: its recoveries, and its lists of
//! expected terminals (`"recipe"` with its quotes, `Ident`), which read as words here
//! (`a statement`, `a name`). A recovery is kept as it happens
//! ([`ParseState::recovered`]) and named only in [`ParseState::finish`], once the token
//! positions are known, so that the cascade of errors one mistake causes is silenced: as
//! yacc does, nothing is reported until three tokens have been read since the last
//! recovery.

use lalrpop_util::{ErrorRecovery, ParseError};
use roar_logic::names::nearest;

use super::lexer::Token;
use super::tree::ParseState;
use crate::diagnostics::{Code, Diagnostic};

pub(crate) type Recovery<'s> = ErrorRecovery<usize, Token<'s>, ()>;

/// Where an error was recovered, for the wording of its message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Context {
    Item,
    Field,
    Declaration,
    Condition,
    Statement,
    Rule,
}

impl<'s> ParseState<'s> {
    /// Whether the parser had to recover from an error (then [`ParseState::finish`] needs
    /// the token positions).
    pub fn has_recoveries(&self) -> bool {
        !self.recoveries.is_empty()
    }

    /// Keeps an error recovery to report in [`ParseState::finish`], and returns `value`.
    pub fn recovered<T>(&mut self, recovery: Recovery<'s>, context: Context, value: T) -> T {
        self.recoveries.push((recovery, context));
        value
    }

    /// A parse that lalrpop could not recover from (only EOF in the middle of an item
    /// whose every state refuses an error, in practice never): report it, keep nothing.
    pub fn fatal(&mut self, error: ParseError<usize, Token<'s>, ()>) {
        let recovery = ErrorRecovery {
            error,
            dropped_tokens: Vec::new(),
        };
        self.recoveries.push((recovery, Context::Item));
    }

    pub(super) fn report_recoveries(
        &mut self,
        recoveries: Vec<(Recovery<'s>, Context)>,
        token_starts: &[usize],
        eof_already_reported: bool,
    ) {
        let index_of = |offset: usize| token_starts.partition_point(|&s| s < offset);
        // A mistake often derails the next few tokens too: as yacc does, stay silent
        // until three tokens have been read since the last recovery.
        let mut quiet_until = 0usize;
        let mut last_eof = false;
        for (recovery, context) in recoveries {
            let ErrorRecovery {
                error,
                dropped_tokens,
            } = recovery;
            let (at, diagnostic) = match error {
                ParseError::UnrecognizedToken { token, expected } => {
                    let at = index_of(token.0);
                    let d = match token.1 {
                        // A lexical error: the lexer has said it.
                        Token::Error => None,
                        _ => Some(self.unexpected(token, &expected, context)),
                    };
                    (at, d)
                }
                ParseError::UnrecognizedEof { location, expected } => {
                    let d = if eof_already_reported || last_eof {
                        None
                    } else {
                        Some(self.unexpected_eof(location, &expected))
                    };
                    last_eof = true;
                    (token_starts.len(), d)
                }
                _ => (token_starts.len(), None),
            };
            let resume = dropped_tokens
                .last()
                .map_or(at, |(s, _, _)| index_of(*s) + 1);
            if let Some(d) = diagnostic
                && at >= quiet_until
            {
                self.diagnostics.push(d);
            }
            quiet_until = quiet_until.max(resume + 3);
        }
    }

    fn unexpected(
        &self,
        token: (usize, Token<'s>, usize),
        expected: &[String],
        context: Context,
    ) -> Diagnostic {
        let span = self.span(token.0, token.2);
        let found = describe_found(&token.1, self.slice(span));
        let wanted = describe_expected(expected);
        let mut d = Diagnostic::new(
            Code::UnexpectedToken,
            format!("expected {wanted}, found {found}"),
            span,
            format!("expected {wanted}"),
        );
        if let Token::Ident(written) = token.1
            && let Some(keyword) = nearest(written, quoted_words(expected))
        {
            d = d.with_hint(format!("did you mean `{keyword}`?"));
        } else if context == Context::Statement && matches!(token.1, Token::RParen) {
            d = d.with_hint("this `)` closes nothing: remove it");
        } else if context == Context::Rule && expected.iter().any(|e| e == "\";\"") {
            d = d.with_hint("each rule ends with `;`");
        }
        d
    }

    fn unexpected_eof(&self, location: usize, expected: &[String]) -> Diagnostic {
        let end = self.text.len();
        let start = location.min(end);
        let wanted = describe_expected(expected);
        Diagnostic::new(
            Code::UnexpectedEof,
            format!("unexpected end of file: expected {wanted}"),
            self.span(start, end),
            "the file ends here",
        )
    }
}

/// `` `a`, `b` or `c` `` from words already quoted.
pub(super) fn join_or(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn describe_found(token: &Token<'_>, written: &str) -> String {
    match token {
        Token::Ident(_) => format!("name `{written}`"),
        Token::Int(_) | Token::Double(_) => format!("number `{written}`"),
        Token::Str(_) => "a string".to_string(),
        _ => format!("`{written}`"),
    }
}

/// The keywords among lalrpop's expected terminals (`"recipe"`, not `Ident`), for "did
/// you mean" on a misspelt one.
fn quoted_words(expected: &[String]) -> impl Iterator<Item = &str> {
    expected
        .iter()
        .filter_map(|e| e.strip_prefix('"')?.strip_suffix('"'))
        .filter(|e| e.chars().all(|c| c.is_ascii_alphabetic()))
}

/// Groups of terminals that read better as one word in "expected ..." messages,
/// tried in order; a group is used when all its `required` terminals are expected, and
/// then it absorbs its `members`.
struct Group {
    name: &'static str,
    required: &'static [&'static str],
    members: &'static [&'static str],
}

const NAMES: &[&str] = &[
    "Ident",
    "pre",
    "post",
    "body",
    "end",
    "prefer",
    "controllable",
    "readable",
    "private",
    "errors",
    "Task",
];

const GROUPS: &[Group] = &[
    Group {
        name: "an item",
        required: &["struct", "enum", "rules", "Ident"],
        members: &[
            "struct",
            "newtype",
            "enum",
            "opaque",
            "action",
            "rules",
            "import",
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            ";",
        ],
    },
    Group {
        name: "a statement",
        required: &["let", "set", "abort"],
        members: &[
            "let",
            "set",
            "abort",
            "fail",
            "if",
            "while",
            "retry",
            "parallel",
            "make",
            "ensure",
            "wait",
            "assert",
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
        ],
    },
    Group {
        name: "a field",
        required: &["pre", "body", "controllable", "task", "Ident"],
        members: &[
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            "task",
            "Ident",
        ],
    },
    Group {
        name: "an expression",
        required: &["Int", "(", "!", "Ident"],
        members: &[
            "Ident",
            "pre",
            "post",
            "body",
            "end",
            "prefer",
            "controllable",
            "readable",
            "private",
            "errors",
            "Task",
            "Int",
            "Double",
            "Str",
            "true",
            "false",
            "none",
            "failure",
            "(",
            "-",
            "!",
            "make",
            "ensure",
            "wait",
            "assert",
            "LexError",
        ],
    },
    Group {
        name: "an operator",
        // After a complete expression LR(1) often expects only the loosest operator:
        // `||` alone stands for all of them.
        required: &["||"],
        members: &[
            "+", "-", "*", "/", "<", "<=", ">", ">=", "==", "!=", "&&", "||", ".",
        ],
    },
    Group {
        name: "a name",
        required: &["Ident"],
        members: NAMES,
    },
];

/// lalrpop's expected terminals as words: `` `}`, `;` or a statement ``.
fn describe_expected(expected: &[String]) -> String {
    let mut left: Vec<&str> = expected
        .iter()
        .map(|e| {
            e.strip_prefix('"')
                .and_then(|e| e.strip_suffix('"'))
                .unwrap_or(e)
        })
        .filter(|e| *e != "LexError")
        .collect();
    // `::` only ever extends a name already written: not worth listing beside others.
    if left.len() > 1 {
        left.retain(|e| *e != "::");
    }
    let mut groups = Vec::new();
    for group in GROUPS {
        if group.required.iter().all(|r| left.contains(r)) {
            left.retain(|e| !group.members.contains(e));
            groups.push(group.name.to_string());
        }
    }
    let mut words: Vec<String> = left
        .iter()
        .map(|e| match *e {
            "Int" => "an integer".to_string(),
            "Double" => "a number".to_string(),
            "Str" => "a string".to_string(),
            other => format!("`{other}`"),
        })
        .collect();
    words.extend(groups);
    if words.is_empty() {
        return "something else".to_string();
    }
    join_or(&words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expected_terminals_read_as_words() {
        let expected: Vec<String> = [
            "\"}\"",
            "\";\"",
            "\"let\"",
            "\"set\"",
            "\"abort\"",
            "\"fail\"",
            "Ident",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(describe_expected(&expected), "`}`, `;` or a statement");
        assert_eq!(describe_expected(&["\")\"".to_string()]), "`)`");
        assert_eq!(
            describe_expected(&["Ident".to_string(), "\"(\"".to_string()]),
            "`(` or a name"
        );
    }
}
