//! Where a scenario came from: the user's text and file, and the `--set` overrides on top, with
//! the errors located in what the user wrote.

use std::ops::Range;
use std::str::FromStr;

use serde_path_to_error::Segment;
use toml_edit::DocumentMut;

use super::error::{line_at, line_of_key, one_line, quoted_after, ScenarioError};
use super::overrides::{set, Override};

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

    /// The user's text with every override applied, in order.
    pub(super) fn apply(&self) -> Result<String, ScenarioError> {
        let mut doc = DocumentMut::from_str(self.text())
            .map_err(|e| self.span_error(e.span(), e.message()))?;
        for o in self.overrides() {
            set(doc.as_item_mut(), o).map_err(|message| ScenarioError {
                file: "--set".to_owned(),
                key: Some(o.key()),
                line: None,
                message: format!("{message} in {}", self.file()),
            })?;
        }
        Ok(doc.to_string())
    }
}
