//! Scenario errors, and finding the line of a dotted key in the scenario text.

use std::ops::Range;

use serde_path_to_error::Segment;
use toml_edit::{Array, ArrayOfTables, ImDocument, InlineTable, Item, Table, Value};

use super::overrides::Override;

/// Bad input in a scenario: one line that names the file, the key (and line where known) and what is
/// wrong, e.g. `examples/x.toml: line 12: contact.particle.restitution: must be in (0, 1], got 1.5`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {}{}", location(.line, .key), one_line(.message))]
pub struct ScenarioError {
    /// The scenario file as given, or `--set` for a malformed override.
    pub file: String,
    /// The dotted key, e.g. `particles.fill.0.count`; `None` for errors not about one key (syntax).
    pub key: Option<String>,
    /// 1-based line in the scenario file, where known.
    pub line: Option<usize>,
    /// What is wrong, on one line.
    pub message: String,
}

fn location(line: &Option<usize>, key: &Option<String>) -> String {
    let mut s = String::new();
    if let Some(n) = line {
        s.push_str(&format!("line {n}: "));
    }
    if let Some(k) = key {
        s.push_str(&shorten(k));
        s.push_str(": ");
    }
    s
}

/// The scenario text as the user wrote it, and the overrides applied on top.
///
/// Lines are looked up in the user's text rather than the overridden one: an override that adds a key
/// shifts the lines below it, and the user reads their own file.
#[derive(Debug, Clone, Default)]
pub(super) struct Source {
    file: String,
    text: String,
    overrides: Vec<Override>,
}

impl Source {
    pub(super) fn new(file: &str, text: &str, overrides: Vec<Override>) -> Self {
        Source {
            file: file.to_owned(),
            text: text.to_owned(),
            overrides,
        }
    }

    pub(super) fn file(&self) -> &str {
        &self.file
    }

    pub(super) fn text(&self) -> &str {
        &self.text
    }

    pub(super) fn overrides(&self) -> &[Override] {
        &self.overrides
    }

    /// An error about `key`. A value that came from `--set` has no line in the file, so the message
    /// names the override instead.
    pub(super) fn error(&self, key: &str, message: String) -> ScenarioError {
        self.error_at(key, key, message)
    }

    /// An error about `key`, located at the line of `line_key` (`key` itself, or the table lacking it).
    pub(super) fn error_at(&self, key: &str, line_key: &str, message: String) -> ScenarioError {
        let segments: Vec<&str> = key.split('.').collect();
        let (line, message) = match self.overrides.iter().find(|o| o.covers(&segments)) {
            Some(o) => (None, format!("{message} (from --set {})", o.arg())),
            None => (line_of_key(&self.text, line_key), message),
        };
        ScenarioError {
            file: self.file.clone(),
            key: Some(key.to_owned()),
            line,
            message: one_line(&message),
        }
    }

    /// An error at a byte span of the user's text, not about one key (a TOML syntax error).
    pub(super) fn span_error(&self, span: Option<Range<usize>>, message: &str) -> ScenarioError {
        ScenarioError {
            file: self.file.clone(),
            key: None,
            line: span.map(|s| line_at(&self.text, s.start)),
            message: one_line(message),
        }
    }

    /// Converts a strict-parsing error: the path comes from `serde_path_to_error`, completed with the
    /// field a "missing field" message names, so that the key is always in full.
    pub(super) fn parse_error(
        &self,
        err: &serde_path_to_error::Error<toml::de::Error>,
    ) -> ScenarioError {
        let inner = err.inner();
        let message = inner.message();
        let mut segments: Vec<String> = err
            .path()
            .iter()
            .filter_map(|s| match s {
                Segment::Seq { index } => Some(index.to_string()),
                Segment::Map { key } => Some(key.clone()),
                Segment::Enum { .. } | Segment::Unknown => None,
            })
            .collect();
        // The path names an unknown key itself, but stops at the table that lacks a missing one.
        let missing = quoted_after(message, "missing field `");
        if let Some(field) = missing {
            segments.push(field.to_owned());
        }
        if segments.is_empty() {
            // Without a key the span is all there is; it is only trusted on the user's own text.
            let span = if self.overrides.is_empty() {
                inner.span()
            } else {
                None
            };
            return self.span_error(span, message);
        }
        let key = segments.join(".");
        // An absent key has no line of its own; the table that lacks it does.
        let line_key = match missing {
            Some(_) => &key[..key.rfind('.').unwrap_or(0)],
            None => &key,
        };
        self.error_at(&key, line_key, message.to_owned())
    }
}

/// The field serde names in a message that starts with `prefix`, e.g. in "missing field `end_time`".
fn quoted_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    Some(&rest[..rest.find('`')?])
}

/// Error messages must stay on one line (the contract: one message on stderr), with the
/// deserialiser's type names in words and no word (an echoed key, a long string) beyond
/// [`LONGEST`] bytes.
fn one_line(message: &str) -> String {
    let joined = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    plain_types(&joined)
        .split(' ')
        .map(shorten)
        .collect::<Vec<_>>()
        .join(" ")
}

/// Longest word of a message, or key, echoed back, bytes.
const LONGEST: usize = 200;

/// `s` cut to [`LONGEST`] bytes (at a character boundary) with the full length said, if longer.
fn shorten(s: &str) -> String {
    if s.len() <= LONGEST {
        return s.to_owned();
    }
    let mut end = LONGEST;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} bytes in all)", &s[..end], s.len())
}

/// serde's Rust type names as a user reads them.
fn plain_types(message: &str) -> String {
    [
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected i64", "expected a whole number"),
        ("expected f64", "expected a number"),
    ]
    .iter()
    .fold(message.to_owned(), |m, (rust, words)| {
        m.replace(rust, words)
    })
}

/// 1-based line of a byte offset (clamped to the text, so any offset is safe).
fn line_at(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// 1-based line of the dotted `key` (numeric segments index arrays) in `text`. A key without a span of
/// its own (an implicit table) takes its parent's line; an absent key, or unparsable text, has none.
pub(super) fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let doc = ImDocument::parse(text).ok()?;
    let mut node = Node::of_item(doc.as_item());
    let mut span = None;
    for segment in key.split('.') {
        let (own, next) = node.child(segment)?;
        span = own.or(span);
        node = next;
    }
    span.map(|s| line_at(text, s.start))
}

/// A position in a parsed document; toml_edit's containers hand out different types for their
/// children (items, tables, values), so they are unified here for the walk.
#[derive(Clone, Copy)]
enum Node<'a> {
    Table(&'a Table),
    Inline(&'a InlineTable),
    Array(&'a Array),
    Tables(&'a ArrayOfTables),
    Leaf,
}

impl<'a> Node<'a> {
    fn of_item(item: &'a Item) -> Self {
        match item {
            Item::Table(t) => Node::Table(t),
            Item::ArrayOfTables(a) => Node::Tables(a),
            Item::Value(v) => Node::of_value(v),
            Item::None => Node::Leaf,
        }
    }

    fn of_value(value: &'a Value) -> Self {
        match value {
            Value::Array(a) => Node::Array(a),
            Value::InlineTable(t) => Node::Inline(t),
            _ => Node::Leaf,
        }
    }

    /// The child named by `segment`, with the span that locates it (the key's, else the item's).
    fn child(self, segment: &str) -> Option<(Option<Range<usize>>, Node<'a>)> {
        match self {
            Node::Table(t) => {
                let (k, v) = t.get_key_value(segment)?;
                Some((k.span().or_else(|| v.span()), Node::of_item(v)))
            }
            Node::Inline(t) => {
                let (k, v) = t.get_key_value(segment)?;
                Some((k.span().or_else(|| v.span()), Node::of_item(v)))
            }
            Node::Array(a) => {
                let v = a.get(segment.parse().ok()?)?;
                Some((v.span(), Node::of_value(v)))
            }
            Node::Tables(a) => {
                let t = a.get(segment.parse().ok()?)?;
                Some((t.span(), Node::Table(t)))
            }
            Node::Leaf => None,
        }
    }
}
