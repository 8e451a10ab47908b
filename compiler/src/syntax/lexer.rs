//! The lexer: `.roar` text to tokens, with logos.
//!
//! Shaped by two constraints. Speed: tokens borrow from the source (`Ident(&str)`,
//! `Str(&str)`), so lexing allocates nothing but diagnostics; keywords and punctuation
//! are plain variants. Recovery: lalrpop stops at the first lexer *error* and its error
//! recovery cannot catch one (docs/DESIGN.md, §9 trap 1), so [`Tokens`] never yields an error: it
//! reports the problem itself and hands the parser a [`Token::Error`], which the grammar
//! accepts wherever an expression may stand and otherwise recovers from without a second
//! message.
//!
//! Choices where LANGUAGE.md is silent (recorded in its section 10):
//! - The contextual field names (`pre post body prefer end controllable readable private
//!   errors`, each also capitalised, and `Task`) are tokens of their own; the grammar
//!   accepts each of them wherever a name may stand, so they stay usable as names.
//!   `task` is reserved (§2), so only `Task` is contextual.
//! - A string may not span lines (write `\n`): an unterminated string then ends at the
//!   end of its line instead of swallowing the rest of the file.
//! - Adjacent stray characters (`@@`) are one diagnostic.

use logos::{FilterResult, Logos};

use crate::diagnostics::{Code, Diagnostic, Span};
use crate::source::FileId;

/// Why logos could not make a token; turned into a diagnostic by [`Tokens`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LexError {
    /// A character that starts no token (a NUL byte is told apart by [`Tokens`]).
    #[default]
    UnexpectedCharacter,
    IntOutOfRange,
    DoubleOutOfRange,
    UnterminatedString,
    UnterminatedComment,
}

/// A token of LANGUAGE.md §2.
#[derive(Logos, Clone, Copy, Debug, PartialEq)]
#[logos(error = LexError)]
// Blanks, and the byte-order mark some editors put at the start of a file.
#[logos(skip r"[ \t\r\n\f\u{feff}]+")]
// A line comment reads to the end of its line: that greed is the intent.
#[logos(skip(r"//[^\n]*", allow_greedy = true))]
pub enum Token<'s> {
    // Reserved words.
    #[token("agent")]
    Agent,
    #[token("task")]
    Task,
    #[token("recipe")]
    Recipe,
    #[token("struct")]
    Struct,
    #[token("newtype")]
    Newtype,
    #[token("enum")]
    Enum,
    #[token("opaque")]
    Opaque,
    #[token("action")]
    Action,
    #[token("rules")]
    Rules,
    #[token("import")]
    Import,
    #[token("make")]
    Make,
    #[token("ensure")]
    Ensure,
    #[token("wait")]
    Wait,
    #[token("assert")]
    Assert,
    #[token("abort")]
    Abort,
    #[token("let")]
    Let,
    #[token("set")]
    Set,
    #[token("fail")]
    Fail,
    #[token("true")]
    True,
    #[token("false")]
    False,
    #[token("none")]
    None,
    #[token("failure")]
    Failure,
    #[token("within")]
    Within,
    #[token("if")]
    If,
    #[token("else")]
    Else,
    #[token("while")]
    While,
    #[token("retry")]
    Retry,
    #[token("parallel")]
    Parallel,

    // Contextual field names: names everywhere else.
    #[token("pre")]
    #[token("Pre")]
    Pre,
    #[token("post")]
    #[token("Post")]
    Post,
    #[token("body")]
    #[token("Body")]
    Body,
    #[token("prefer")]
    #[token("Prefer")]
    Prefer,
    #[token("end")]
    #[token("End")]
    End,
    #[token("controllable")]
    #[token("Controllable")]
    Controllable,
    #[token("readable")]
    #[token("Readable")]
    Readable,
    #[token("private")]
    #[token("Private")]
    Private,
    #[token("errors")]
    #[token("Errors")]
    Errors,
    /// `Task`: the capitalised field name of `task = name` (`task` itself is reserved).
    #[token("Task")]
    TaskField,

    // Punctuation.
    #[token("|-")]
    Turnstile,
    #[token("::")]
    ColonColon,
    #[token("==")]
    EqEq,
    #[token("!=")]
    NotEq,
    #[token("<=")]
    Le,
    #[token(">=")]
    Ge,
    #[token("&&")]
    AndAnd,
    #[token("||")]
    OrOr,
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token(",")]
    Comma,
    #[token(";")]
    Semi,
    #[token(":")]
    Colon,
    #[token(".")]
    Dot,
    #[token("=")]
    Eq,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("<")]
    Lt,
    #[token(">")]
    Gt,
    #[token("!")]
    Bang,

    // Names and literals.
    /// `isEmpty`, and digit-led names with a letter: `3DMap`, `3DPath_reach_goal`, `3e5`.
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    #[regex(r"[0-9]+[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'s str),
    #[regex(r"[0-9]+", |lex| lex.slice().parse::<i64>().map_err(|_| LexError::IntOutOfRange))]
    Int(i64),
    /// A `.` is required: `0.5`, `1.0e-3`, `2.5E+4`.
    #[regex(r"[0-9]+\.[0-9]+([eE][+-]?[0-9]+)?", parse_double)]
    Double(f64),
    /// The text between the quotes, escapes not yet resolved (see [`unescape`]).
    #[regex(r#""([^"\\\n]|\\[^\n])*""#, |lex| { let s = lex.slice(); &s[1..s.len() - 1] })]
    Str(&'s str),
    #[regex(r#""([^"\\\n]|\\[^\n])*\\?"#, unterminated_string)]
    #[token("/*", block_comment)]
    Skipped,

    /// A lexical error, already reported; never produced by logos itself.
    Error,
}

fn unterminated_string<'s>(_: &mut logos::Lexer<'s, Token<'s>>) -> FilterResult<(), LexError> {
    FilterResult::Error(LexError::UnterminatedString)
}

fn parse_double<'s>(lex: &mut logos::Lexer<'s, Token<'s>>) -> Result<f64, LexError> {
    match lex.slice().parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        _ => Err(LexError::DoubleOutOfRange),
    }
}

/// Skips a block comment, nested ones included; an unterminated one is an error.
fn block_comment<'s>(lex: &mut logos::Lexer<'s, Token<'s>>) -> FilterResult<(), LexError> {
    let rest = lex.remainder().as_bytes();
    let mut depth = 1usize;
    let mut i = 0;
    while i < rest.len() {
        match (rest[i], rest.get(i + 1)) {
            (b'/', Some(b'*')) => {
                depth += 1;
                i += 2;
            }
            (b'*', Some(b'/')) => {
                depth -= 1;
                i += 2;
                if depth == 0 {
                    lex.bump(i);
                    return FilterResult::Skip;
                }
            }
            _ => i += 1,
        }
    }
    lex.bump(rest.len());
    FilterResult::Error(LexError::UnterminatedComment)
}

/// Resolves the escapes of a string's content (`\" \\ \n \t`). Unknown escapes are
/// kept as written and their byte offsets (of the `\`, relative to `raw`) returned.
pub fn unescape(raw: &str) -> (String, Vec<usize>) {
    let mut out = String::with_capacity(raw.len());
    let mut bad = Vec::new();
    let mut chars = raw.char_indices();
    while let Some((i, c)) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some((_, '"')) => out.push('"'),
            Some((_, '\\')) => out.push('\\'),
            Some((_, 'n')) => out.push('\n'),
            Some((_, 't')) => out.push('\t'),
            Some((_, other)) => {
                bad.push(i);
                out.push('\\');
                out.push(other);
            }
            None => {
                bad.push(i);
                out.push('\\');
            }
        }
    }
    (out, bad)
}

/// What lexing a file found besides its tokens.
#[derive(Debug, Default)]
pub struct LexReport {
    pub diagnostics: Vec<Diagnostic>,
    /// The file ends inside a block comment: an "unexpected end of file" after it would
    /// only repeat the problem.
    pub unterminated_comment: bool,
}

/// The token stream the parser reads: `(start, token, end)` byte triples, lexical
/// errors reported into a [`LexReport`] and replaced by [`Token::Error`].
pub struct Tokens<'s, 'r> {
    file: FileId,
    inner: logos::SpannedIter<'s, Token<'s>>,
    text: &'s str,
    report: &'r mut LexReport,
    /// A token read ahead while merging adjacent stray characters.
    peeked: Option<(Result<Token<'s>, LexError>, logos::Span)>,
}

impl<'s, 'r> Tokens<'s, 'r> {
    pub fn new(file: FileId, text: &'s str, report: &'r mut LexReport) -> Self {
        Tokens {
            file,
            inner: Token::lexer(text).spanned(),
            text,
            report,
            peeked: None,
        }
    }

    fn next_raw(&mut self) -> Option<(Result<Token<'s>, LexError>, logos::Span)> {
        self.peeked.take().or_else(|| self.inner.next())
    }

    fn span(&self, range: std::ops::Range<usize>) -> Span {
        Span::new(self.file, range.start, range.end)
    }

    fn report(&mut self, code: Code, message: String, range: std::ops::Range<usize>, label: &str) {
        let span = self.span(range);
        self.report
            .diagnostics
            .push(Diagnostic::new(code, message, span, label));
    }

    /// Reports the unknown escapes of a string token whose content starts at `start`.
    fn check_escapes(&mut self, raw: &str, start: usize) {
        if let Some(at) = raw.find('\0') {
            self.report(
                Code::NulByte,
                "the source contains a NUL byte".into(),
                start + at..start + at + 1,
                "NUL byte in a string",
            );
        }
        if !raw.contains('\\') {
            return;
        }
        for at in unescape(raw).1 {
            let escape = &raw[at..];
            let len = escape.chars().nth(1).map_or(1, |c| 1 + c.len_utf8());
            let written = &escape[..len];
            self.report(
                Code::InvalidEscape,
                format!("unknown escape `{written}` in a string"),
                start + at..start + at + len,
                "unknown escape",
            );
            if let Some(last) = self.report.diagnostics.last_mut() {
                last.hint = Some("the escapes are `\\\"`, `\\\\`, `\\n` and `\\t`".into());
            }
        }
    }

    /// Reports a lexical error and returns the span its `Error` token covers.
    fn lex_error(&mut self, error: LexError, range: logos::Span) -> logos::Span {
        match error {
            LexError::UnexpectedCharacter => self.stray_characters(range),
            LexError::IntOutOfRange => {
                let text = &self.text[range.clone()];
                self.report(
                    Code::NumberOutOfRange,
                    format!("integer `{text}` does not fit a 64-bit `int`"),
                    range.clone(),
                    "out of range",
                );
                if let Some(last) = self.report.diagnostics.last_mut() {
                    last.hint = Some(format!("the largest `int` is {}", i64::MAX));
                }
                range
            }
            LexError::DoubleOutOfRange => {
                let text = &self.text[range.clone()];
                self.report(
                    Code::NumberOutOfRange,
                    format!("number `{text}` does not fit a 64-bit `double`"),
                    range.clone(),
                    "out of range",
                );
                range
            }
            LexError::UnterminatedString => {
                self.report(
                    Code::UnterminatedString,
                    "unterminated string".into(),
                    range.clone(),
                    "this string has no closing `\"` on its line",
                );
                range
            }
            LexError::UnterminatedComment => {
                self.report.unterminated_comment = true;
                self.report(
                    Code::UnterminatedComment,
                    "unterminated block comment".into(),
                    range.start..range.start + 2,
                    "this comment is never closed",
                );
                if let Some(last) = self.report.diagnostics.last_mut() {
                    last.hint = Some("block comments nest: every `/*` needs its own `*/`".into());
                }
                range
            }
        }
    }

    /// Merges a run of adjacent stray characters into one diagnostic. NUL bytes are
    /// their own run, with their own code.
    fn stray_characters(&mut self, first: logos::Span) -> logos::Span {
        let nul = &self.text[first.clone()] == "\0";
        let mut range = first;
        loop {
            match self.inner.next() {
                Some((Err(LexError::UnexpectedCharacter), next))
                    if next.start == range.end && (&self.text[next.clone()] == "\0") == nul =>
                {
                    range.end = next.end;
                }
                other => {
                    self.peeked = other;
                    break;
                }
            }
        }
        if nul {
            self.report(
                Code::NulByte,
                "the source contains a NUL byte".into(),
                range.clone(),
                "NUL byte",
            );
        } else {
            let written = &self.text[range.clone()];
            let text = written.escape_debug().to_string();
            let (what, label) = if written.chars().count() == 1 {
                (
                    format!("unexpected character `{text}`"),
                    "no token starts with this character",
                )
            } else {
                (
                    format!("unexpected characters `{text}`"),
                    "no token starts with these characters",
                )
            };
            self.report(Code::UnexpectedCharacter, what, range.clone(), label);
        }
        range
    }
}

impl<'s> Iterator for Tokens<'s, '_> {
    type Item = (usize, Token<'s>, usize);

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let (result, range) = self.next_raw()?;
            match result {
                // Block comments and unterminated strings: skipped or errors, never tokens.
                Ok(Token::Skipped) => continue,
                Ok(token) => {
                    if let Token::Str(raw) = token {
                        self.check_escapes(raw, range.start + 1);
                    }
                    return Some((range.start, token, range.end));
                }
                Err(error) => {
                    let range = self.lex_error(error, range);
                    return Some((range.start, Token::Error, range.end));
                }
            }
        }
    }
}

/// Lexes a whole file: every token, lexical errors reported into `sink` and replaced by
/// [`Token::Error`]. The parser streams [`Tokens`] instead; this is for tests and tools.
pub fn lex<'s>(
    file: FileId,
    text: &'s str,
    sink: &mut crate::diagnostics::Diagnostics,
) -> Vec<(usize, Token<'s>, usize)> {
    let mut report = LexReport::default();
    let tokens: Vec<_> = Tokens::new(file, text, &mut report).collect();
    sink.extend(report.diagnostics);
    tokens
}
