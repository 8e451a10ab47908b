//! Rendering diagnostics for people (codespan-reporting, rustc style) and for tools
//! (one JSON object per line, the way `cargo --message-format json` does).

use codespan_reporting::diagnostic as cs;
use codespan_reporting::term;

use super::{Diagnostic, Severity};
use crate::source::SourceDb;

fn to_codespan(d: &Diagnostic) -> cs::Diagnostic<crate::source::FileId> {
    let severity = match d.severity() {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let mut labels = vec![
        cs::Label::primary(d.primary.span.file, d.primary.span.range())
            .with_message(d.primary.message.clone()),
    ];
    labels.extend(d.secondary.iter().map(|l| {
        cs::Label::secondary(l.span.file, l.span.range()).with_message(l.message.clone())
    }));
    let mut notes: Vec<String> = d.notes.iter().map(|n| format!("note: {n}")).collect();
    if let Some(hint) = &d.hint {
        notes.push(format!("help: {hint}"));
    }
    cs::Diagnostic::new(severity)
        .with_code(d.code.as_str())
        .with_message(d.message.clone())
        .with_labels(labels)
        .with_notes(notes)
}

/// Renders one diagnostic as plain text, rustc style, with `file:line:col`.
pub fn to_string(db: &SourceDb, d: &Diagnostic) -> String {
    let mut out = String::new();
    let config = term::Config::default();
    // The only failure is a span outside its file, which would be a compiler bug; the
    // message alone is still worth printing rather than losing it.
    if term::emit_to_string(&mut out, &config, db, &to_codespan(d)).is_err() {
        out = format!("{}[{}]: {}\n", d.severity_word(), d.code, d.message);
    }
    out
}

/// Renders one diagnostic to a terminal stream, coloured when the stream allows.
pub fn to_terminal(
    db: &SourceDb,
    d: &Diagnostic,
    stream: &mut codespan_reporting::term::termcolor::StandardStream,
) -> std::io::Result<()> {
    let config = term::Config::default();
    let mut lock = stream.lock();
    term::emit_to_write_style(&mut lock, &config, db, &to_codespan(d))
        .map_err(|e| std::io::Error::other(e.to_string()))
}

/// Where a label is: 1-based lines and columns, columns counted in characters, the end
/// exclusive.
#[derive(serde::Serialize)]
struct JsonSpan<'a> {
    file: &'a str,
    line: usize,
    column: usize,
    end_line: usize,
    end_column: usize,
}

impl<'a> JsonSpan<'a> {
    fn new(db: &'a SourceDb, span: super::Span) -> Self {
        let file = db.get(span.file);
        let (line, column) = file.line_col(span.start as usize);
        let (end_line, end_column) = file.line_col(span.end as usize);
        JsonSpan {
            file: &file.name,
            line,
            column,
            end_line,
            end_column,
        }
    }
}

#[derive(serde::Serialize)]
struct JsonLabel<'a> {
    #[serde(flatten)]
    span: JsonSpan<'a>,
    message: &'a str,
    primary: bool,
}

/// The JSON object of one diagnostic: the primary location flattened at the top, the way
/// tools want it, and every label (primary first) for those that draw them.
#[derive(serde::Serialize)]
struct JsonDiagnostic<'a> {
    code: &'static str,
    severity: Severity,
    message: &'a str,
    #[serde(flatten)]
    span: JsonSpan<'a>,
    labels: Vec<JsonLabel<'a>>,
    hint: Option<&'a str>,
    notes: &'a [String],
}

/// The machine-readable form: one JSON object, no newline. Lines and columns are 1-based;
/// columns count characters (Unicode scalar values), end positions are exclusive.
pub fn to_json<'a>(db: &'a SourceDb, d: &'a Diagnostic) -> String {
    let label = |l: &'a super::Label, primary| JsonLabel {
        span: JsonSpan::new(db, l.span),
        message: &l.message,
        primary,
    };
    let mut labels = vec![label(&d.primary, true)];
    labels.extend(d.secondary.iter().map(|l| label(l, false)));
    let json = JsonDiagnostic {
        code: d.code.as_str(),
        severity: d.severity(),
        message: &d.message,
        span: JsonSpan::new(db, d.primary.span),
        labels,
        hint: d.hint.as_deref(),
        notes: &d.notes,
    };
    // Serialising plain strings and numbers into a String cannot fail.
    serde_json::to_string(&json).unwrap_or_default()
}

/// The closing line, rustc style: `error: 3 errors, 1 warning`, `warning: 2 warnings`,
/// nothing when there is nothing to say.
pub fn summary(errors: usize, warnings: usize) -> Option<String> {
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    match (errors, warnings) {
        (0, 0) => None,
        (0, w) => Some(format!("warning: {}", plural(w, "warning"))),
        (e, 0) => Some(format!("error: {}", plural(e, "error"))),
        (e, w) => Some(format!(
            "error: {}, {}",
            plural(e, "error"),
            plural(w, "warning")
        )),
    }
}

impl Diagnostic {
    fn severity_word(&self) -> &'static str {
        match self.severity() {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::{Code, Span};

    #[test]
    fn summary_reads_like_rustc() {
        assert_eq!(summary(0, 0), None);
        assert_eq!(summary(1, 0).as_deref(), Some("error: 1 error"));
        assert_eq!(summary(3, 1).as_deref(), Some("error: 3 errors, 1 warning"));
        assert_eq!(summary(0, 2).as_deref(), Some("warning: 2 warnings"));
    }

    #[test]
    fn json_carries_positions_in_characters() {
        let mut db = SourceDb::new();
        let file = db.add("nav.roar", "// map\nset é xy\n".as_bytes());
        let start = "// map\nset é ".len();
        let d = Diagnostic::new(
            Code::UnknownName,
            "unknown name `xy`",
            Span::new(file, start, start + 2),
            "here",
        )
        .with_hint("did you mean `x`?");
        let v: serde_json::Value = serde_json::from_str(&to_json(&db, &d)).unwrap();
        assert_eq!(v["code"], "E0300");
        assert_eq!(v["severity"], "error");
        assert_eq!(v["file"], "nav.roar");
        assert_eq!(
            (v["line"].as_u64(), v["column"].as_u64()),
            (Some(2), Some(7))
        );
        assert_eq!(
            (v["end_line"].as_u64(), v["end_column"].as_u64()),
            (Some(2), Some(9))
        );
        assert_eq!(v["message"], "unknown name `xy`");
        assert_eq!(v["labels"][0]["message"], "here");
        assert_eq!(v["labels"][0]["primary"], true);
        assert_eq!(v["hint"], "did you mean `x`?");
    }
}
