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

/// The machine-readable form: one JSON object, no newline.
pub fn to_json(db: &SourceDb, d: &Diagnostic) -> String {
    let file = db.get(d.primary.span.file);
    let (line, column) = file.line_col(d.primary.span.start as usize);
    let (end_line, end_column) = file.line_col(d.primary.span.end as usize);
    let labels: Vec<_> = d
        .secondary
        .iter()
        .map(|l| {
            let f = db.get(l.span.file);
            let (line, column) = f.line_col(l.span.start as usize);
            serde_json::json!({
                "file": f.name, "line": line, "column": column, "message": l.message,
            })
        })
        .collect();
    serde_json::json!({
        "code": d.code.as_str(),
        "severity": d.severity(),
        "message": d.message,
        "label": d.primary.message,
        "file": file.name,
        "line": line,
        "column": column,
        "end_line": end_line,
        "end_column": end_column,
        "secondary": labels,
        "hint": d.hint,
        "notes": d.notes,
    })
    .to_string()
}

impl Diagnostic {
    fn severity_word(&self) -> &'static str {
        match self.severity() {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}
