//! Scenario errors, and finding the line of a dotted key in the scenario text.

use std::ops::Range;

use toml_edit::{Array, ArrayOfTables, ImDocument, InlineTable, Item, Table, Value};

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

/// The field serde names in a message that starts with `prefix`, e.g. in "missing field `end_time`".
pub(super) fn quoted_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    Some(&rest[..rest.find('`')?])
}

/// Error messages must stay on one line (the contract: one message on stderr), with the
/// deserialiser's type names in words and no word (an echoed key, a long string) beyond
/// [`LONGEST`] bytes.
pub(super) fn one_line(message: &str) -> String {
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
pub(super) fn line_at(text: &str, offset: usize) -> usize {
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
