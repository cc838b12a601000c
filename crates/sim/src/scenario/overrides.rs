//! `--set KEY=VALUE`: overrides applied to the TOML document before strict parsing, so that an
//! overridden value goes through exactly the same checks as one written in the file.

use std::str::FromStr;

use toml_edit::{Array, ArrayOfTables, InlineTable, Item, Table, Value};

use super::error::ScenarioError;

/// One parsed `--set` argument.
#[derive(Debug, Clone)]
pub(super) struct Override {
    /// The argument as given, for messages.
    arg: String,
    /// The dotted key, split; numeric segments index arrays and arrays of tables.
    path: Vec<String>,
    value: Value,
}

impl Override {
    /// Splits `KEY=VALUE`. VALUE is a TOML value (`0.5`, `true`, `"x-"`, `["x-", "z-"]`); anything that
    /// does not parse as one is taken as a bare string, so that `--set domain.walls.0=x-` needs no quotes.
    pub(super) fn parse(arg: &str) -> Result<Self, ScenarioError> {
        let bad = |key: Option<&str>, message: String| ScenarioError {
            file: "--set".to_owned(),
            key: key.map(str::to_owned),
            line: None,
            message,
        };
        let Some((key, raw)) = arg.split_once('=') else {
            return Err(bad(None, format!("expected KEY=VALUE, got `{arg}`")));
        };
        let key = key.trim();
        let path: Vec<String> = key.split('.').map(str::to_owned).collect();
        if path.iter().any(|s| s.is_empty()) {
            return Err(bad(
                Some(key),
                format!("`{key}` is not a dotted key such as run.end_time"),
            ));
        }
        let raw = raw.trim();
        if let Some(message) = out_of_range(raw) {
            return Err(bad(Some(key), message));
        }
        let mut value = Value::from_str(raw).unwrap_or_else(|_| Value::from(raw));
        value.decor_mut().clear();
        Ok(Override {
            arg: arg.to_owned(),
            path,
            value,
        })
    }

    pub(super) fn arg(&self) -> &str {
        &self.arg
    }

    /// True when the dotted key `segments` is this override's key or lies inside it.
    pub(super) fn covers(&self, segments: &[&str]) -> bool {
        self.path.len() <= segments.len() && self.path.iter().zip(segments).all(|(a, b)| a == b)
    }

    pub(super) fn key(&self) -> String {
        self.path.join(".")
    }
}

/// Why a number written as `raw` cannot be a TOML value, if that is why it would otherwise be
/// taken as a string: TOML's integers are 64-bit signed, and a float must be finite.
fn out_of_range(raw: &str) -> Option<String> {
    let digits = raw.strip_prefix(['-', '+']).unwrap_or(raw).replace('_', "");
    if !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
        && raw.parse::<i64>().is_err()
    {
        return Some(format!(
            "{raw} is out of range: a whole number goes from -2^63 to 2^63-1 ({}), TOML's limit",
            i64::MAX
        ));
    }
    let number = raw.parse::<f64>().ok()?;
    let word = raw.trim_start_matches(['-', '+']).to_ascii_lowercase();
    (number.is_infinite() && !word.starts_with("inf"))
        .then(|| format!("{raw} is out of range: a number must be finite, within ±1.8e308"))
}

/// The face names of `[contact.face."F"]`.
const FACE_NAMES: [&str; 6] = ["x-", "x+", "y-", "y+", "z-", "z+"];

/// Whether `--set` may create the table at `path` when the file lacks it: only `contact.face`
/// and a face's table under it, whose names are fixed, so that a typo cannot create one.
fn may_create(path: &[String]) -> bool {
    match path {
        [c, f] => c == "contact" && f == "face",
        [c, f, face] => c == "contact" && f == "face" && FACE_NAMES.contains(&face.as_str()),
        _ => false,
    }
}

/// Walks to the parent of the override's last segment through existing tables and entries only (a
/// typo in a table name must not silently create a table; [`may_create`] names the exceptions)
/// and sets the value there.
pub(super) fn set(root: &mut Item, o: &Override) -> Result<(), String> {
    let Some((last, parents)) = o.path.split_last() else {
        return Err("the key is empty".to_owned());
    };
    let mut node = NodeMut::of_item(root);
    for (depth, segment) in parents.iter().enumerate() {
        let at = || o.path[..=depth].join(".");
        node = match node {
            NodeMut::Table(t) if t.get(segment).is_none() && may_create(&o.path[..=depth]) => {
                let mut table = Table::new();
                table.set_implicit(depth == 1);
                t.insert(segment, Item::Table(table));
                t.get_mut(segment).map(NodeMut::of_item)
            }
            NodeMut::Table(t) => t.get_mut(segment).map(NodeMut::of_item),
            NodeMut::Inline(t) => t.get_mut(segment).map(NodeMut::of_value),
            NodeMut::Array(a) => {
                let len = a.len();
                let i = index(segment, len, &at)?;
                a.get_mut(i).map(NodeMut::of_value)
            }
            NodeMut::Tables(a) => {
                let len = a.len();
                let i = index(segment, len, &at)?;
                a.get_mut(i).map(NodeMut::Table)
            }
            NodeMut::Leaf => return Err(format!("`{}` is not a table", o.path[..depth].join("."))),
        }
        .ok_or_else(|| format!("there is no `{}`", at()))?;
    }
    let parent = || parents.join(".");
    let value = o.value.clone();
    match node {
        NodeMut::Table(t) => {
            t.insert(last, Item::Value(value));
        }
        NodeMut::Inline(t) => {
            t.insert(last.as_str(), value);
        }
        NodeMut::Array(a) => {
            let i = index(last, a.len(), &|| o.key())?;
            a.replace(i, value);
        }
        NodeMut::Tables(_) => {
            return Err(format!(
                "`{}` is a table; set one of its keys, e.g. {}.{last}.KEY",
                o.key(),
                parent()
            ))
        }
        NodeMut::Leaf => return Err(format!("`{}` is not a table", parent())),
    }
    Ok(())
}

/// An array index that exists.
fn index(segment: &str, len: usize, at: &dyn Fn() -> String) -> Result<usize, String> {
    match segment.parse::<usize>() {
        Ok(i) if i < len => Ok(i),
        Ok(_) => Err(format!(
            "there is no `{}`: the array has {len} entries",
            at()
        )),
        Err(_) => Err(format!("`{}`: `{segment}` is not an array index", at())),
    }
}

/// A mutable position in the document (see `error::Node`).
enum NodeMut<'a> {
    Table(&'a mut Table),
    Inline(&'a mut InlineTable),
    Array(&'a mut Array),
    Tables(&'a mut ArrayOfTables),
    Leaf,
}

impl<'a> NodeMut<'a> {
    fn of_item(item: &'a mut Item) -> Self {
        match item {
            Item::Table(t) => NodeMut::Table(t),
            Item::ArrayOfTables(a) => NodeMut::Tables(a),
            Item::Value(v) => NodeMut::of_value(v),
            Item::None => NodeMut::Leaf,
        }
    }

    fn of_value(value: &'a mut Value) -> Self {
        match value {
            Value::Array(a) => NodeMut::Array(a),
            Value::InlineTable(t) => NodeMut::Inline(t),
            _ => NodeMut::Leaf,
        }
    }
}
