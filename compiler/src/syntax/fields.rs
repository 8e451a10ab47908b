//! Field assembly: the fields of agents, tasks and recipes, gathered as written and
//! assembled into items once the file is read.
//!
//! The grammar does not know which fields an item takes: every braced item reads the
//! same list of `key = value` fields, so that a misplaced or misspelt field is one clear
//! diagnostic instead of a syntax error that derails the parse. [`ParseState::finish`]
//! then assembles each item here, which reports unknown (E0104), duplicate (E0105) and
//! missing (E0106) fields, and re-attaches the fields that a stray `}` cut off from their
//! recipe (the printed Listing 2).

// The grammar hands over lists of boxed fields (boxed to keep its stack small; see the
// grammar's header), unboxed here once into the tree.
#![allow(clippy::vec_box)]

use roar_logic::names::nearest;

use super::ast::*;
use super::error::{Context, Recovery, join_or};
use super::tree::ParseState;
use crate::diagnostics::{Code, Diagnostic, Span};

/// One entry of a file as parsed, before fields are assembled into items.
pub enum Top {
    Item(Box<Item>),
    /// `name = agent|task|recipe { fields }`.
    Fielded(Box<Fielded>),
    /// A field at item level (`body = {...}` after a stray `}`).
    Orphan(Box<RawField>),
    /// A lone `;`.
    Nothing,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldedKind {
    Agent,
    Task,
    Recipe,
}

/// `agent { ... }`, `task { ... }` or `recipe { ... }` with its fields as written.
pub struct FieldsOf {
    kind: FieldedKind,
    /// A task's parameters (`task(point p) {...}`); empty for everything else.
    params: Vec<TaskParam>,
    list: FieldList,
}

pub struct FieldList {
    fields: Vec<Box<RawField>>,
    close: Span,
}

pub struct Fielded {
    kind: FieldedKind,
    name: Ident,
    params: Vec<TaskParam>,
    fields: Vec<Box<RawField>>,
    /// The `}` that closes the item.
    close: Span,
    span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FieldKey {
    Pre,
    Post,
    Body,
    End,
    Prefer,
    Task,
    Controllable,
    Readable,
    Private,
    Errors,
    Unknown(Ident),
    /// A field the parser could not read (already reported).
    Error,
}

pub enum FieldValue {
    Cond(CondBlock),
    Block(Block),
    Decls(Decls),
    Int(i64),
    Name(Ident),
    None,
}

/// The content of `controllable = {...}` or `errors = {...}`: declarations or names.
pub enum Decls {
    Vars(Vec<VarDecl>, Span),
    Names(Vec<Ident>),
}

pub struct RawField {
    key: FieldKey,
    /// The key as written.
    key_span: Span,
    value: FieldValue,
    span: Span,
}

/// A field's value at item level, or an item named like a field.
pub enum OrItem<V> {
    Item(Box<FieldsOf>),
    Value(V),
}

impl<V> OrItem<V> {
    pub fn map(self, f: impl FnOnce(V) -> FieldValue) -> OrItem<FieldValue> {
        match self {
            OrItem::Item(item) => OrItem::Item(item),
            OrItem::Value(v) => OrItem::Value(f(v)),
        }
    }
}

impl FieldsOf {
    pub fn new(kind: FieldedKind, list: FieldList) -> Box<FieldsOf> {
        Box::new(FieldsOf {
            kind,
            params: Vec::new(),
            list,
        })
    }

    /// `task(point p) { ... }`.
    pub fn with_params(params: Vec<TaskParam>, list: FieldList) -> Box<FieldsOf> {
        Box::new(FieldsOf {
            kind: FieldedKind::Task,
            params,
            list,
        })
    }
}

impl FieldList {
    pub fn new(fields: Vec<Box<RawField>>, close: Span) -> FieldList {
        FieldList { fields, close }
    }
}

impl<'s> ParseState<'s> {
    pub fn field(
        &self,
        key: FieldKey,
        start: usize,
        key_end: usize,
        value: FieldValue,
        end: usize,
    ) -> Box<RawField> {
        Box::new(RawField {
            key,
            key_span: self.span(start, key_end),
            value,
            span: self.span(start, end),
        })
    }

    pub fn prefer(
        &self,
        negative: bool,
        value: i64,
        start: usize,
        key_end: usize,
        end: usize,
    ) -> Box<RawField> {
        let value = if negative { -value } else { value };
        self.field(
            FieldKey::Prefer,
            start,
            key_end,
            FieldValue::Int(value),
            end,
        )
    }

    pub fn unknown_field(&self, name: Ident, start: usize, end: usize) -> Box<RawField> {
        let key_end = name.span.end as usize;
        self.field(
            FieldKey::Unknown(name),
            start,
            key_end,
            FieldValue::None,
            end,
        )
    }

    pub fn field_error(
        &mut self,
        recovery: Recovery<'s>,
        start: usize,
        end: usize,
    ) -> Box<RawField> {
        self.recoveries.push((recovery, Context::Field));
        self.field(FieldKey::Error, start, start, FieldValue::None, end)
    }

    pub fn fielded(&self, name: Ident, fields: FieldsOf, start: usize, end: usize) -> Top {
        let FieldsOf { kind, params, list } = fields;
        Top::Fielded(Box::new(Fielded {
            kind,
            name,
            params,
            fields: list.fields,
            close: list.close,
            span: self.span(start, end),
        }))
    }

    /// `pre = ...` at item level: an orphan field, or an item named `pre`.
    pub fn top_field(
        &self,
        key: FieldKey,
        start: usize,
        key_end: usize,
        value: OrItem<FieldValue>,
        end: usize,
    ) -> Top {
        match value {
            OrItem::Item(fields) => self.fielded(self.ident(start, key_end), *fields, start, end),
            OrItem::Value(value) => Top::Orphan(self.field(key, start, key_end, value, end)),
        }
    }

    pub fn item_error(&mut self, recovery: Recovery<'s>, start: usize, end: usize) -> Top {
        self.recoveries.push((recovery, Context::Item));
        Top::Item(self.item(ItemKind::Error, start, end))
    }

    pub(super) fn assemble(&mut self, tops: Vec<Top>) -> Vec<Item> {
        let mut items = Vec::with_capacity(tops.len());
        let mut pending: Option<Box<Fielded>> = None;
        let mut cut_reported = false;
        for top in tops {
            match top {
                Top::Nothing => {}
                Top::Orphan(field) => match pending.as_mut() {
                    Some(owner) if allowed(owner.kind, &field.key) => {
                        if !cut_reported && !owner.fields.iter().any(|f| f.key == FieldKey::Error) {
                            self.report_cut(owner, &field);
                            cut_reported = true;
                        }
                        owner.span = owner.span.to(field.span);
                        owner.fields.push(field);
                    }
                    _ => self.report_orphan(&field),
                },
                other => {
                    if let Some(done) = pending.take() {
                        items.push(self.assemble_fielded(*done));
                    }
                    cut_reported = false;
                    match other {
                        Top::Item(item) => items.push(*item),
                        Top::Fielded(fielded) => pending = Some(fielded),
                        Top::Orphan(_) | Top::Nothing => {}
                    }
                }
            }
        }
        if let Some(done) = pending.take() {
            items.push(self.assemble_fielded(*done));
        }
        items
    }

    /// The printed Listing 2: `}` after `Post` closes the recipe, and `body = {...}`
    /// follows at item level.
    fn report_cut(&mut self, owner: &Fielded, field: &RawField) {
        let what = owner.kind.as_str();
        let key = self.slice(field.key_span);
        let message = format!(
            "this `}}` closes {what} `{}` before its `{key}`",
            owner.name.name
        );
        self.diagnostics.push(
            Diagnostic::new(
                Code::UnexpectedToken,
                message,
                owner.close,
                format!("{what} `{}` ends here", owner.name.name),
            )
            .with_secondary(
                field.key_span,
                format!("`{key}` is a field of {what} `{}`", owner.name.name),
            )
            .with_hint(format!(
                "remove this `}}`: the {what} ends after its last field"
            )),
        );
    }

    fn report_orphan(&mut self, field: &RawField) {
        let key = self.slice(field.key_span);
        let owners = match field.key {
            FieldKey::Pre | FieldKey::Post => "a task or a recipe",
            FieldKey::Body | FieldKey::End | FieldKey::Prefer | FieldKey::Task => "a recipe",
            _ => "an agent",
        };
        self.diagnostics.push(Diagnostic::new(
            Code::UnexpectedToken,
            format!("`{key}` is a field of {owners}, not an item"),
            field.key_span,
            format!("`{key}` outside of {owners}"),
        ));
    }

    fn assemble_fielded(&mut self, fielded: Fielded) -> Item {
        let Fielded {
            kind,
            name,
            params,
            fields,
            span,
            ..
        } = fielded;
        let mut slots = Slots::default();
        for field in fields {
            self.place(kind, &name, &mut slots, *field);
        }
        let item_kind = match kind {
            FieldedKind::Agent => ItemKind::Agent(Agent {
                name,
                controllable: slots.controllable,
                readable: slots.readable,
                private: slots.private,
                errors: slots.errors,
            }),
            FieldedKind::Task => {
                if slots.post.is_none() {
                    self.report_missing(kind, &name, "post");
                }
                ItemKind::Task(Task {
                    params,
                    pre: slots.pre.unwrap_or_else(|| CondBlock::absent(name.span)),
                    post: slots.post.unwrap_or_else(|| CondBlock::absent(name.span)),
                    name,
                })
            }
            FieldedKind::Recipe => {
                if slots.post.is_none() && slots.task.is_none() {
                    self.report_missing(kind, &name, "Post");
                }
                if slots.body.is_none() {
                    self.report_missing(kind, &name, "body");
                }
                ItemKind::Recipe(Recipe {
                    task: slots.task,
                    pre: slots.pre.unwrap_or_else(|| CondBlock::absent(name.span)),
                    post: slots.post.unwrap_or_else(|| CondBlock::absent(name.span)),
                    prefer: slots.prefer,
                    body: slots.body.unwrap_or_else(|| Block::absent(name.span)),
                    end: slots.end,
                    name,
                })
            }
        };
        Item {
            kind: item_kind,
            span,
        }
    }

    fn report_missing(&mut self, kind: FieldedKind, name: &Ident, field: &str) {
        let what = kind.as_str();
        let hint = match field {
            "Post" => "add `Post = {{ ... }}`, or name the task with `task = name`".to_string(),
            "post" => "add `post = {{ ... }}`: what holds after the task".to_string(),
            _ => format!("add `{field} = {{ ... }}`"),
        };
        self.diagnostics.push(
            Diagnostic::new(
                Code::MissingField,
                format!("{what} `{}` has no `{field}`", name.name),
                name.span,
                format!("`{field}` missing"),
            )
            .with_hint(hint),
        );
    }

    fn place(&mut self, kind: FieldedKind, owner: &Ident, slots: &mut Slots, field: RawField) {
        let RawField {
            key,
            key_span,
            value,
            span,
        } = field;
        if key == FieldKey::Error {
            return;
        }
        if !allowed(kind, &key) {
            self.report_unknown(kind, owner, key_span);
            return;
        }
        let seen = slots.seen.iter().find(|(k, _)| *k == key).map(|(_, s)| *s);
        if let Some(first) = seen {
            let written = self.slice(key_span);
            let appendable = matches!(
                key,
                FieldKey::Controllable | FieldKey::Readable | FieldKey::Private | FieldKey::Errors
            );
            let hint = if appendable {
                "its entries are kept; write them in one field"
            } else {
                "this one is ignored; keep one"
            };
            self.diagnostics.push(
                Diagnostic::new(
                    Code::DuplicateField,
                    format!(
                        "field `{written}` given twice in {} `{}`",
                        kind.as_str(),
                        owner.name
                    ),
                    key_span,
                    "given again here",
                )
                .with_secondary(first, "first given here")
                .with_hint(hint),
            );
            if !appendable {
                return;
            }
        } else {
            slots.seen.push((key.clone(), key_span));
        }
        match (key, value) {
            (FieldKey::Pre, FieldValue::Cond(mut c)) => {
                c.key = Some(key_span);
                slots.pre = Some(c);
            }
            (FieldKey::Post, FieldValue::Cond(mut c)) => {
                c.key = Some(key_span);
                slots.post = Some(c);
            }
            (FieldKey::Body, FieldValue::Block(mut b)) => {
                b.key = Some(key_span);
                slots.body = Some(b);
            }
            (FieldKey::End, FieldValue::Block(mut b)) => {
                b.key = Some(key_span);
                slots.end = Some(b);
            }
            (FieldKey::Prefer, FieldValue::Int(value)) => {
                let value_span = Span {
                    start: key_span.end,
                    ..span
                };
                slots.prefer = Some(Prefer {
                    value,
                    span: self.trim_value(value_span),
                });
            }
            (FieldKey::Task, FieldValue::Name(n)) => slots.task = Some(n),
            (FieldKey::Errors, FieldValue::Decls(d)) => {
                slots.errors.key.get_or_insert(key_span);
                self.error_names(d, &mut slots.errors.errors);
            }
            (
                key @ (FieldKey::Controllable | FieldKey::Readable | FieldKey::Private),
                FieldValue::Decls(d),
            ) => {
                let section = match key {
                    FieldKey::Controllable => &mut slots.controllable,
                    FieldKey::Readable => &mut slots.readable,
                    _ => &mut slots.private,
                };
                section.key.get_or_insert(key_span);
                let written = self.slice(key_span);
                self.variables(written, d, &mut section.vars);
            }
            // The grammar pairs each key with its value's shape.
            _ => {}
        }
    }

    /// The span of `= 2` without the `=` and blanks: the number as written.
    fn trim_value(&self, span: Span) -> Span {
        let text = self.slice(span);
        let skip = text
            .find(|c: char| c == '-' || c.is_ascii_digit())
            .unwrap_or(0);
        Span {
            start: span.start + skip as u32,
            ..span
        }
    }

    fn error_names(&mut self, decls: Decls, into: &mut Vec<Ident>) {
        match decls {
            Decls::Names(names) => into.extend(names),
            Decls::Vars(vars, span) => {
                self.diagnostics.push(
                    Diagnostic::new(
                        Code::UnexpectedToken,
                        "`errors` lists names, not declarations",
                        vars.first().map_or(span, |v| v.span),
                        "a declaration",
                    )
                    .with_hint(
                        "separate the error names with `,`: `errors = { No_data, Incoherent }`",
                    ),
                );
            }
        }
    }

    fn variables(&mut self, field: &str, decls: Decls, into: &mut Vec<VarDecl>) {
        match decls {
            Decls::Vars(vars, _) => into.extend(vars),
            Decls::Names(names) => {
                if let Some(first) = names.first() {
                    self.diagnostics.push(
                        Diagnostic::new(
                            Code::UnexpectedToken,
                            format!("`{field}` declares variables: each needs a type"),
                            first.span,
                            "a name without a type",
                        )
                        .with_hint(format!("write `type {} [= value];`", first.name)),
                    );
                }
            }
        }
    }

    fn report_unknown(&mut self, kind: FieldedKind, owner: &Ident, key_span: Span) {
        let written = self.slice(key_span);
        let fields = kind.fields();
        let lower = written.to_ascii_lowercase();
        let mut diagnostic = Diagnostic::new(
            Code::UnknownField,
            format!(
                "{} `{}` has no field `{written}`",
                kind.as_str(),
                owner.name
            ),
            key_span,
            "unknown field",
        );
        diagnostic = match nearest(&lower, fields.iter().copied()) {
            Some(best) => diagnostic.with_hint(format!("did you mean `{best}`?")),
            None => diagnostic.with_note(format!(
                "the fields of {} are {}",
                kind.plural(),
                list(fields)
            )),
        };
        self.diagnostics.push(diagnostic);
    }
}

#[derive(Default)]
struct Slots {
    seen: Vec<(FieldKey, Span)>,
    pre: Option<CondBlock>,
    post: Option<CondBlock>,
    body: Option<Block>,
    end: Option<Block>,
    prefer: Option<Prefer>,
    task: Option<Ident>,
    controllable: VarSection,
    readable: VarSection,
    private: VarSection,
    errors: ErrorSection,
}

impl FieldedKind {
    fn as_str(self) -> &'static str {
        match self {
            FieldedKind::Agent => "agent",
            FieldedKind::Task => "task",
            FieldedKind::Recipe => "recipe",
        }
    }

    fn plural(self) -> &'static str {
        match self {
            FieldedKind::Agent => "an agent",
            FieldedKind::Task => "a task",
            FieldedKind::Recipe => "a recipe",
        }
    }

    fn fields(self) -> &'static [&'static str] {
        match self {
            FieldedKind::Agent => &["controllable", "readable", "private", "errors"],
            FieldedKind::Task => &["pre", "post"],
            FieldedKind::Recipe => &["task", "pre", "post", "prefer", "body", "end"],
        }
    }
}

fn allowed(kind: FieldedKind, key: &FieldKey) -> bool {
    match kind {
        FieldedKind::Agent => matches!(
            key,
            FieldKey::Controllable | FieldKey::Readable | FieldKey::Private | FieldKey::Errors
        ),
        FieldedKind::Task => matches!(key, FieldKey::Pre | FieldKey::Post),
        FieldedKind::Recipe => matches!(
            key,
            FieldKey::Task
                | FieldKey::Pre
                | FieldKey::Post
                | FieldKey::Prefer
                | FieldKey::Body
                | FieldKey::End
        ),
    }
}

/// `` `a`, `b` or `c` ``
fn list(items: &[&str]) -> String {
    let quoted: Vec<String> = items.iter().map(|i| format!("`{i}`")).collect();
    join_or(&quoted)
}
