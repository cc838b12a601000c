//! The sweep file: its strict parsing and the checks that need no scenario. Every error is one
//! line naming the sweep file and the key, so that a bad study is refused before anything runs.

use analysis::Thresholds;
use std::fmt;
use std::path::{Path, PathBuf};
use toml_edit::{ImDocument, Item, Value};

/// The top-level keys of a sweep file; any other is an error (a misspelt `[axis]` must not
/// silently become a study of one case).
const KEYS: [&str; 6] = ["base", "name", "set", "axes", "with", "analysis"];

/// The keys of `[analysis]`.
const ANALYSIS_KEYS: [&str; 5] = ["from", "to", "cutoff", "probe", "thresholds"];

/// A sweep file as written, checked on its own.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The sweep file as named on the command line, for messages.
    pub file: String,
    /// The study's name: `name`, else the file's stem.
    pub name: String,
    /// The base scenario, relative to the working directory (joined onto the sweep file's folder).
    pub base: PathBuf,
    /// `[set]`, in file order.
    pub sets: Vec<Setting>,
    /// `[axes]`, in file order: the grid's first axis varies slowest.
    pub axes: Vec<AxisSpec>,
    pub analysis: AnalysisSpec,
}

/// One dotted scenario key and a TOML value, as `--set` takes it.
#[derive(Debug, Clone)]
pub struct Setting {
    pub key: String,
    /// The value as TOML text (`0.0133`, `"x-"`, `[0.0, 0.1]`): `--set` parses it back as TOML,
    /// so numbers, strings, booleans and arrays arrive as written.
    pub value: String,
}

impl Setting {
    /// The `KEY=VALUE` argument of `--set`.
    pub fn arg(&self) -> String {
        format!("{}={}", self.key, self.value)
    }
}

/// One axis of the grid.
#[derive(Debug, Clone)]
pub struct AxisSpec {
    pub key: String,
    /// Each value as TOML text, for `--set`.
    pub values: Vec<String>,
    /// Each value as a reader writes it (strings without their quotes), for names and tables.
    pub labels: Vec<String>,
    /// `[with."KEY"]`: other keys that take their k-th value with the axis's k-th, so that one
    /// axis can move a geometry whose parts must agree (a slot's depth, its fill, its tuyere).
    pub followers: Vec<Follower>,
}

/// A key that follows an axis: one value (TOML text) per value of the axis.
#[derive(Debug, Clone)]
pub struct Follower {
    pub key: String,
    pub values: Vec<String>,
}

impl AxisSpec {
    /// The `--set` arguments of this axis's `j`-th value: its own key and its followers'.
    pub fn args(&self, j: usize) -> Vec<String> {
        std::iter::once(format!("{}={}", self.key, self.values[j]))
            .chain(
                self.followers
                    .iter()
                    .map(|f| format!("{}={}", f.key, f.values[j])),
            )
            .collect()
    }

    /// Its key and its followers' keys.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.key.as_str()).chain(self.followers.iter().map(|f| f.key.as_str()))
    }
}

/// `[analysis]`: the options of every case's analysis.
#[derive(Debug, Clone, Default)]
pub struct AnalysisSpec {
    pub from: Option<f64>,
    pub to: Option<f64>,
    /// Hz; `None`: the study's default (see `plan::study_cutoff`).
    pub cutoff: Option<f64>,
    pub probe: Option<String>,
    pub thresholds: Thresholds,
    /// The thresholds as `NAME=VALUE`, for `raceway analyze --threshold` in a Slurm script.
    pub threshold_args: Vec<String>,
}

/// Bad input in a sweep file: `FILE: KEY: message`, on one line.
#[derive(Debug, Clone)]
pub struct SpecError {
    pub file: String,
    /// Where in the sweep file, e.g. `[axes] gas.inlet.0.diameter`; `None` for the file itself.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(k) => write!(f, "{}: {k}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl Spec {
    /// An error about `key` of this sweep file.
    pub fn error(&self, key: impl Into<String>, message: impl Into<String>) -> SpecError {
        SpecError {
            file: self.file.clone(),
            key: Some(key.into()),
            message: one_line(&message.into()),
        }
    }
}

/// Reads and checks the sweep file at `path`.
pub fn load(path: &Path) -> Result<Spec, SpecError> {
    let file = path.display().to_string();
    let err = |key: Option<&str>, message: String| SpecError {
        file: file.clone(),
        key: key.map(str::to_owned),
        message: one_line(&message),
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(None, format!("cannot read the sweep file: {e}")))?;
    // toml_edit rather than toml: it keeps the order of the keys, which is the order of the axes.
    let doc = ImDocument::parse(text.as_str()).map_err(|e| {
        let line = e.span().map(|s| line_at(&text, s.start));
        let at = line.map_or(String::new(), |n| format!("line {n}: "));
        err(None, format!("{at}{}", e.message()))
    })?;
    let table = doc.as_table();
    if let Some((k, _)) = table.iter().find(|(k, _)| !KEYS.contains(k)) {
        return Err(err(
            Some(k),
            format!("unknown key; a sweep file has {}", KEYS.join(", ")),
        ));
    }
    let base = match table.get("base").and_then(Item::as_str) {
        Some(s) => path.parent().unwrap_or(Path::new("")).join(s),
        None if table.contains_key("base") => {
            return Err(err(Some("base"), "must be a string (a path)".into()))
        }
        None => {
            return Err(err(
                Some("base"),
                "missing: the scenario the cases vary, relative to the sweep file".into(),
            ))
        }
    };
    let name = study_name(path, table.get("name")).map_err(|m| err(Some("name"), m))?;
    let sets = match table.get("set") {
        None => Vec::new(),
        Some(v) => settings(v).map_err(|(k, m)| err(Some(&k), m))?,
    };
    let mut axes = match table.get("axes") {
        None => {
            return Err(err(
                Some("axes"),
                "missing: a study needs at least one axis".into(),
            ))
        }
        Some(v) => axes(v).map_err(|(k, m)| err(Some(&k), m))?,
    };
    if let Some(with) = table.get("with") {
        followers(with, &mut axes).map_err(|(k, m)| err(Some(&k), m))?;
    }
    overlaps(&sets, &axes).map_err(|(k, m)| err(Some(&k), m))?;
    let analysis = match table.get("analysis") {
        None => AnalysisSpec::default(),
        Some(v) => analysis(v).map_err(|(k, m)| err(Some(&k), m))?,
    };
    Ok(Spec {
        file,
        name,
        base,
        sets,
        axes,
        analysis,
    })
}

/// `name`, else the file stem; it names the default output directory, so it must be one
/// plain path component.
fn study_name(path: &Path, item: Option<&Item>) -> Result<String, String> {
    let name = match item {
        None => path
            .file_stem()
            .map_or_else(|| "sweep".to_owned(), |s| s.to_string_lossy().into_owned()),
        Some(i) => i.as_str().ok_or("must be a string")?.to_owned(),
    };
    let plain = !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && !name.chars().any(char::is_control);
    if plain {
        Ok(name)
    } else {
        Err(format!(
            "`{name}` is not a plain directory name (it names runs/NAME)"
        ))
    }
}

/// Flattens a table of dotted keys into `(key, value)` leaves in file order. Quoted keys
/// (`"run.end_time"`) and bare dotted ones (`run.end_time`, which TOML reads as nested tables)
/// give the same key, so both spellings work; the same key written both ways is an error.
fn leaves(item: &Item, section: &str) -> Result<Vec<(String, toml::Value)>, (String, String)> {
    if !item.is_table_like() {
        return Err((
            section.to_owned(),
            "must be a table of dotted keys".to_owned(),
        ));
    }
    let mut out: Vec<(usize, String, toml::Value)> = Vec::new();
    let mut stack: Vec<(String, &Item)> = vec![(String::new(), item)];
    while let Some((prefix, node)) = stack.pop() {
        let Some(table) = node.as_table_like() else {
            continue;
        };
        for (k, v) in table.iter() {
            let key = if prefix.is_empty() {
                k.to_owned()
            } else {
                format!("{prefix}.{k}")
            };
            let at = || format!("[{section}] {key}");
            if v.is_table_like() {
                stack.push((key, v));
            } else if out.iter().any(|(_, o, _)| *o == key) {
                return Err((at(), "is given twice (quoted and as nested tables)".into()));
            } else if let Some(value) = v.as_value() {
                let pos = v.span().map_or(usize::MAX, |s| s.start);
                out.push((pos, key, to_toml(value)));
            } else {
                return Err((at(), "must be a value, not an array of tables".into()));
            }
        }
    }
    out.sort_by_key(|(pos, _, _)| *pos);
    Ok(out.into_iter().map(|(_, k, v)| (k, v)).collect())
}

/// A toml_edit value as a plain TOML value: its text without the file's spacing and comments.
fn to_toml(v: &Value) -> toml::Value {
    use toml::Value as T;
    match v {
        Value::String(s) => T::String(s.value().clone()),
        Value::Integer(i) => T::Integer(*i.value()),
        Value::Float(x) => T::Float(*x.value()),
        Value::Boolean(b) => T::Boolean(*b.value()),
        Value::Datetime(d) => d
            .value()
            .to_string()
            .parse()
            .map_or_else(|_| T::String(d.value().to_string()), T::Datetime),
        Value::Array(a) => T::Array(a.iter().map(to_toml).collect()),
        Value::InlineTable(t) => {
            T::Table(t.iter().map(|(k, v)| (k.to_owned(), to_toml(v))).collect())
        }
    }
}

/// `[set]`: one `--set` per leaf.
fn settings(item: &Item) -> Result<Vec<Setting>, (String, String)> {
    Ok(leaves(item, "set")?
        .into_iter()
        .map(|(key, value)| Setting {
            key,
            value: value.to_string(),
        })
        .collect())
}

/// `[axes]`: each leaf a non-empty list of distinct values.
fn axes(item: &Item) -> Result<Vec<AxisSpec>, (String, String)> {
    let list = leaves(item, "axes")?;
    if list.is_empty() {
        return Err((
            "axes".to_owned(),
            "has no axis; give at least one, e.g. \"gas.inlet.0.diameter\" = [0.008, 0.012]"
                .to_owned(),
        ));
    }
    let mut out = Vec::new();
    for (key, value) in list {
        let at = format!("[axes] {key}");
        let toml::Value::Array(items) = value else {
            return Err((
                at,
                format!("an axis is a list of values, e.g. [{value}], got {value}"),
            ));
        };
        if items.is_empty() {
            return Err((at, "an axis needs at least one value".to_owned()));
        }
        let values: Vec<String> = items.iter().map(toml::Value::to_string).collect();
        if let Some(i) = (1..values.len()).find(|&i| values[..i].contains(&values[i])) {
            return Err((at, format!("the value {} is given twice", values[i])));
        }
        let labels = items.iter().map(label).collect();
        out.push(AxisSpec {
            key,
            values,
            labels,
            followers: Vec::new(),
        });
    }
    Ok(out)
}

/// True when `a` is `b` or lies inside it, or the other way round: `gas.cells` and
/// `gas.cells.1` are one setting, `gas.inlet.0.diameter` and `gas.inlet.0.blast_volume` two.
pub fn related(a: &str, b: &str) -> bool {
    let a: Vec<&str> = a.split('.').collect();
    let b: Vec<&str> = b.split('.').collect();
    a.iter().zip(&b).all(|(x, y)| x == y)
}

/// The keys each case sets beyond `[set]`, with the section that gives each (`[axes]` or
/// `[with."AXIS"]`): the axes first, then the followers.
pub fn case_keys(axes: &[AxisSpec]) -> Vec<(String, &str)> {
    let mut out: Vec<(String, &str)> = axes
        .iter()
        .map(|a| ("[axes]".into(), a.key.as_str()))
        .collect();
    for a in axes {
        let section = format!("[with.\"{}\"]", a.key);
        out.extend(
            a.followers
                .iter()
                .map(|f| (section.clone(), f.key.as_str())),
        );
    }
    out
}

/// Every key of `[set]`, the axes and their followers gives its own setting: two that are one
/// key, or one inside the other, would have the later `--set` override the earlier unseen. The
/// later of the two is blamed (the sets first, then the axes, then the followers).
fn overlaps(sets: &[Setting], axes: &[AxisSpec]) -> Result<(), (String, String)> {
    let mut keys: Vec<(String, &str)> = sets
        .iter()
        .map(|s| ("[set]".into(), s.key.as_str()))
        .collect();
    keys.extend(case_keys(axes));
    for (i, (section, key)) in keys.iter().enumerate() {
        if let Some((other, earlier)) = keys[..i].iter().find(|(_, k)| related(k, key)) {
            let how = if earlier == key {
                format!("is also in {other}; give it once")
            } else {
                format!("overlaps {other} {earlier}: one would override the other")
            };
            return Err((format!("{section} {key}"), how));
        }
    }
    Ok(())
}

/// `[with."AXIS"]`: per axis, keys with one value for each of the axis's values (the checks
/// of [`overlaps`] follow).
fn followers(item: &Item, axes: &mut [AxisSpec]) -> Result<(), (String, String)> {
    let Some(table) = item.as_table_like() else {
        return Err((
            "with".into(),
            "must be a table of [with.\"AXIS\"] tables".into(),
        ));
    };
    for (axis_key, inner) in table.iter() {
        let section = format!("with.\"{axis_key}\"");
        if !inner.is_table_like() {
            return Err((
                format!("[{section}]"),
                "must be a table of keys, each with one value per axis value".into(),
            ));
        }
        let Some(i) = axes.iter().position(|a| a.key == axis_key) else {
            let known: Vec<&str> = axes.iter().map(|a| a.key.as_str()).collect();
            return Err((
                format!("[{section}]"),
                format!(
                    "is not an axis (quote the axis's whole key); the axes are {}",
                    known.join(", ")
                ),
            ));
        };
        let n = axes[i].values.len();
        for (key, value) in leaves(inner, &section)? {
            let at = format!("[{section}] {key}");
            let toml::Value::Array(items) = value else {
                return Err((
                    at,
                    format!("needs a list of {n} values, one per axis value"),
                ));
            };
            if items.len() != n {
                return Err((
                    at,
                    format!(
                        "has {} values for the axis's {n}; give one per axis value",
                        items.len()
                    ),
                ));
            }
            let values = items.iter().map(toml::Value::to_string).collect();
            axes[i].followers.push(Follower { key, values });
        }
    }
    Ok(())
}

/// A value as a reader writes it: a string without quotes, anything else as TOML.
pub fn label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `[analysis]`: the window, cutoff, probe and thresholds of every case's analysis.
fn analysis(item: &Item) -> Result<AnalysisSpec, (String, String)> {
    let Some(t) = item.as_table_like() else {
        return Err(("analysis".into(), "must be a table".into()));
    };
    let at = |k: &str| format!("[analysis] {k}");
    if let Some((k, _)) = t.iter().find(|(k, _)| !ANALYSIS_KEYS.contains(k)) {
        return Err((
            at(k),
            format!("unknown key; [analysis] has {}", ANALYSIS_KEYS.join(", ")),
        ));
    }
    let number = |k: &str| -> Result<Option<f64>, (String, String)> {
        let Some(v) = t.get(k) else { return Ok(None) };
        match v.as_value().map(to_toml) {
            Some(toml::Value::Float(x)) if x.is_finite() => Ok(Some(x)),
            Some(toml::Value::Integer(i)) => Ok(Some(i as f64)),
            _ => Err((at(k), "must be a finite number".to_owned())),
        }
    };
    let mut spec = AnalysisSpec {
        from: number("from")?,
        to: number("to")?,
        cutoff: number("cutoff")?,
        ..AnalysisSpec::default()
    };
    if let (Some(a), Some(b)) = (spec.from, spec.to) {
        if b <= a {
            return Err((at("to"), format!("{b} s is not after `from`, {a} s")));
        }
    }
    if let Some(c) = spec.cutoff.filter(|c| *c <= 0.0) {
        return Err((at("cutoff"), format!("{c} is not a frequency > 0, Hz")));
    }
    spec.probe = match t.get("probe") {
        None => None,
        Some(v) => Some(
            v.as_str()
                .ok_or((at("probe"), "must be a string".to_owned()))?
                .to_owned(),
        ),
    };
    if let Some(v) = t.get("thresholds") {
        let Some(th) = v.as_table_like() else {
            return Err((at("thresholds"), "must be a table { name = value }".into()));
        };
        for (name, value) in th.iter() {
            let text = value
                .as_value()
                .map(|v| label(&to_toml(v)))
                .unwrap_or_default();
            let arg = format!("{name}={text}");
            spec.thresholds
                .set(&arg)
                .map_err(|m| (at(&format!("thresholds.{name}")), m))?;
            spec.threshold_args.push(arg);
        }
    }
    Ok(spec)
}

/// 1-based line of byte offset `at`.
fn line_at(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Messages are one line: line breaks become spaces.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `text` from a file of its own (the tests run in parallel).
    fn parse(text: &str) -> Result<Spec, SpecError> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("raceway-spec-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study.toml");
        std::fs::write(&path, text).unwrap();
        let spec = load(&path);
        let _ = std::fs::remove_dir_all(&dir);
        spec
    }

    #[test]
    fn values_become_set_arguments_as_toml() {
        let s = parse(
            r#"
            base = "b.toml"
            [set]
            "run.end_time" = 3.6
            output.snapshot_interval = 0
            [axes]
            "gas.inlet.0.diameter" = [8e-3, 0.012]
            "domain.walls" = [["x-", "z-"]]
            "gas.inlet.0.face" = ["x-"]
            "#,
        )
        .unwrap();
        assert_eq!(s.name, "study");
        let sets: Vec<String> = s.sets.iter().map(Setting::arg).collect();
        assert_eq!(sets, ["run.end_time=3.6", "output.snapshot_interval=0"]);
        assert_eq!(s.axes[0].values, ["0.008", "0.012"]);
        assert_eq!(s.axes[1].values, [r#"["x-", "z-"]"#]);
        assert_eq!(s.axes[2].values, [r#""x-""#]);
        assert_eq!(s.axes[2].labels, ["x-"]);
    }

    #[test]
    fn followers_join_their_axis() {
        let s = parse(
            r#"
            base = "b.toml"
            [axes]
            "domain.max.1" = [0.02, 0.03]
            "gas.inlet.0.diameter" = [0.005]
            [with."domain.max.1"]
            "particles.fill.0.count" = [2400, 3600]
            probe.0.position.1 = [0.01, 0.015]
            "#,
        )
        .unwrap();
        let depth = &s.axes[0];
        assert_eq!(
            depth.args(1),
            [
                "domain.max.1=0.03",
                "particles.fill.0.count=3600",
                "probe.0.position.1=0.015"
            ]
        );
        assert!(s.axes[1].followers.is_empty());
        assert_eq!(s.axes[1].args(0), ["gas.inlet.0.diameter=0.005"]);
    }

    #[test]
    fn bad_files_name_the_key() {
        let cases = [
            ("base = \"b.toml\"\n[axis]\nx = [1]", "axis"),
            ("base = \"b.toml\"\n[axes]\n\"a.b\" = []", "[axes] a.b"),
            ("base = \"b.toml\"\n[axes]\n\"a.b\" = 1.0", "[axes] a.b"),
            ("base = \"b.toml\"\n[axes]", "axes"),
            ("[axes]\n\"a.b\" = [1]", "base"),
            (
                "base = \"b.toml\"\n[set]\n\"a.b\" = 1\n[axes]\n\"a.b\" = [1]",
                "[axes] a.b",
            ),
            (
                "base = \"b.toml\"\n[axes]\n\"a.b\" = [1]\n[analysis]\nthresholds = { nope = 1 }",
                "[analysis] thresholds.nope",
            ),
            (
                "base = \"b.toml\"\n[axes]\n\"a.b\" = [1]\n\"c.d\" = [2]\n[with.\"a.b\"]\n\"c.d\" = [3]",
                "[with.\"a.b\"] c.d",
            ),
            (
                "base = \"b.toml\"\n[set]\n\"c.d\" = 1\n[axes]\n\"a.b\" = [1]\n[with.\"a.b\"]\n\"c.d\" = [3]",
                "[with.\"a.b\"] c.d",
            ),
            (
                "base = \"b.toml\"\n[axes]\n\"a.b\" = [1]\n[with.\"a.b\"]\n\"c.d\" = 3",
                "[with.\"a.b\"] c.d",
            ),
            (
                "base = \"b.toml\"\n[axes]\n\"a.b\" = [1]\n[with.a.b]\n\"c.d\" = [3]",
                "[with.\"a\"]",
            ),
            (
                "base = \"b.toml\"\n[axes]\n\"a.b\" = [1]\n[with]\n\"a.b\" = [3]",
                "[with.\"a.b\"]",
            ),
            // One key inside another is one setting given twice.
            (
                "base = \"b.toml\"\n[axes]\n\"g.cells\" = [1]\n[with.\"g.cells\"]\n\"g.cells.1\" = [3]",
                "[with.\"g.cells\"] g.cells.1",
            ),
            (
                "base = \"b.toml\"\n[set]\n\"g.c.1\" = 1\n[axes]\n\"a.b\" = [1]\n[with.\"a.b\"]\n\"g.c\" = [[3]]",
                "[with.\"a.b\"] g.c",
            ),
            (
                "base = \"b.toml\"\n[set]\n\"g.c\" = [1]\n[axes]\n\"g.c.0\" = [1, 2]",
                "[axes] g.c.0",
            ),
        ];
        for (text, key) in cases {
            let e = parse(text).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key), "{text}: {e}");
            assert!(!e.to_string().contains('\n'));
        }
    }
}
