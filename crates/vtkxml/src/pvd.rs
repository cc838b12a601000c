//! `.pvd` collections: the index that lets ParaView open a whole time series
//! as one dataset with a time slider.

use std::fmt::Write as _;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::atomic::write_atomic;
use crate::xml::{escape_attr, parse_attrs, Attrs};

/// A `.pvd` file listing `(time, file name)` pairs, rewritten in full and
/// atomically on every [`push`](Self::push), so that the file on disk is
/// always a valid collection of the frames written so far, even if the run
/// is killed between two frames.
///
/// File names are written as given; ParaView resolves them relative to the
/// `.pvd`'s directory, so pass names relative to it.
#[derive(Clone, Debug)]
pub struct PvdSeries {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

fn invalid_input(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn invalid_data(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg)
}

impl PvdSeries {
    /// An empty series for a fresh run. Nothing is written until the first
    /// `push`, which replaces any existing file at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// Reloads a series written by this type so a resumed run can append to
    /// it, keeping only entries with `time <= up_to_time` (frames written
    /// after the checkpoint being resumed would otherwise reappear). If any
    /// entry is dropped the file is rewritten at once, so it never lists
    /// frames the resumed run is about to overwrite.
    ///
    /// Errors: `NotFound` (or another I/O error) if the file cannot be read,
    /// which callers may treat as "start a new series"; `InvalidData` if it
    /// is not a PVD collection; `InvalidInput` if `up_to_time` is NaN.
    pub fn open_existing(path: impl Into<PathBuf>, up_to_time: f64) -> io::Result<Self> {
        if up_to_time.is_nan() {
            return Err(invalid_input("up_to_time is NaN".into()));
        }
        let path = path.into();
        let text = fs::read_to_string(&path)?;
        let mut entries = parse_collection(&text)
            .map_err(|e| invalid_data(format!("{}: {e}", path.display())))?;
        let before = entries.len();
        entries.retain(|(t, _)| *t <= up_to_time);
        let series = Self { path, entries };
        if series.entries.len() != before {
            series.write()?;
        }
        Ok(series)
    }

    /// Appends a frame and rewrites the file. `time` must be finite. On
    /// error the entry is not kept, so [`entries`](Self::entries) always
    /// matches the file on disk.
    pub fn push(&mut self, time: f64, file_name: impl Into<String>) -> io::Result<()> {
        if !time.is_finite() {
            return Err(invalid_input(format!("PVD timestep {time} is not finite")));
        }
        self.entries.push((time, file_name.into()));
        let result = self.write();
        if result.is_err() {
            self.entries.pop();
        }
        result
    }

    /// The `(time, file name)` entries, in the order they were pushed.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Where the `.pvd` file lives.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&self) -> io::Result<()> {
        let mut xml = String::with_capacity(128 + 80 * self.entries.len());
        xml.push_str("<?xml version=\"1.0\"?>\n");
        xml.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        xml.push_str("  <Collection>\n");
        for (time, file) in &self.entries {
            // `{:?}` is the shortest text that parses back to the same f64.
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{time:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
                escape_attr(file)
            );
        }
        xml.push_str("  </Collection>\n");
        xml.push_str("</VTKFile>\n");
        write_atomic(&self.path, |w| w.write_all(xml.as_bytes()))
    }
}

/// Finds the start tag `<name ...>` (not a longer name sharing the prefix)
/// and returns its attributes and the text after it.
fn next_tag<'t>(text: &'t str, name: &str) -> io::Result<Option<(Attrs<'t>, &'t str)>> {
    let open = format!("<{name}");
    let mut rest = text;
    while let Some(at) = rest.find(&open) {
        let after = &rest[at + open.len()..];
        if after.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            let (attrs, used) = parse_attrs(after)?;
            return Ok(Some((attrs, &after[used..])));
        }
        rest = after;
    }
    Ok(None)
}

fn attr<'v>(attrs: &'v [(&str, String)], name: &str) -> Option<&'v str> {
    attrs
        .iter()
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.as_str())
}

/// Extracts the `DataSet` entries of a PVD collection.
fn parse_collection(text: &str) -> io::Result<Vec<(f64, String)>> {
    let (root, mut rest) =
        next_tag(text, "VTKFile")?.ok_or_else(|| invalid_data("no <VTKFile> element".into()))?;
    if attr(&root, "type") != Some("Collection") {
        return Err(invalid_data("VTKFile type is not \"Collection\"".into()));
    }
    let mut entries = Vec::new();
    while let Some((attrs, after)) = next_tag(rest, "DataSet")? {
        let time = attr(&attrs, "timestep")
            .ok_or_else(|| invalid_data("DataSet without timestep".into()))?;
        let time: f64 = time
            .trim()
            .parse()
            .map_err(|_| invalid_data(format!("bad DataSet timestep {time:?}")))?;
        let file =
            attr(&attrs, "file").ok_or_else(|| invalid_data("DataSet without file".into()))?;
        entries.push((time, file.to_string()));
        rest = after;
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tmp_path;
    use crate::testutil::scratch_dir;

    #[test]
    fn push_rewrites_a_valid_file_each_time() {
        let dir = scratch_dir("pvd_push");
        let path = dir.join("s.pvd");
        let mut s = PvdSeries::new(&path);
        assert!(!path.exists());
        s.push(0.0, "f_0.vtp").unwrap();
        let one = fs::read_to_string(&path).unwrap();
        assert_eq!(
            one,
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
             \x20 <Collection>\n\
             \x20   <DataSet timestep=\"0.0\" group=\"\" part=\"0\" file=\"f_0.vtp\"/>\n\
             \x20 </Collection>\n\
             </VTKFile>\n"
        );
        s.push(0.1, "f_1.vtp").unwrap();
        s.push(1e-7, "a&b \"c\".vtp").unwrap();
        assert!(!tmp_path(&path).unwrap().exists());
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(parse_collection(&text).unwrap(), s.entries());
        assert_eq!(s.entries()[2], (1e-7, "a&b \"c\".vtp".to_string()));
        assert_eq!(s.path(), path);
    }

    #[test]
    fn non_finite_time_is_rejected_and_not_kept() {
        let dir = scratch_dir("pvd_nan");
        let mut s = PvdSeries::new(dir.join("s.pvd"));
        for t in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                s.push(t, "x.vtp").unwrap_err().kind(),
                io::ErrorKind::InvalidInput
            );
        }
        assert!(s.entries().is_empty());
    }

    #[test]
    fn failed_write_does_not_keep_entry() {
        let dir = scratch_dir("pvd_fail");
        let mut s = PvdSeries::new(dir.join("missing_dir").join("s.pvd"));
        assert!(s.push(0.0, "x.vtp").is_err());
        assert!(s.entries().is_empty());
    }

    #[test]
    fn open_existing_keeps_entries_up_to_time() {
        let dir = scratch_dir("pvd_resume");
        let path = dir.join("s.pvd");
        let mut s = PvdSeries::new(&path);
        for i in 0..5 {
            s.push(i as f64 * 0.1, format!("f_{i}.vtp")).unwrap();
        }

        // Nothing dropped: all entries, file untouched.
        let all = PvdSeries::open_existing(&path, 10.0).unwrap();
        assert_eq!(all.entries(), s.entries());

        let mut resumed = PvdSeries::open_existing(&path, 0.2).unwrap();
        let names: Vec<&str> = resumed.entries().iter().map(|(_, f)| f.as_str()).collect();
        assert_eq!(names, ["f_0.vtp", "f_1.vtp", "f_2.vtp"]);
        // The truncation is already on disk.
        let on_disk = parse_collection(&fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(on_disk, resumed.entries());

        resumed.push(0.3, "g_3.vtp").unwrap();
        let again = PvdSeries::open_existing(&path, f64::INFINITY).unwrap();
        assert_eq!(again.entries().len(), 4);
        assert_eq!(again.entries()[3], (0.3, "g_3.vtp".to_string()));
    }

    #[test]
    fn open_existing_errors() {
        let dir = scratch_dir("pvd_errors");
        let missing = PvdSeries::open_existing(dir.join("nope.pvd"), 1.0).unwrap_err();
        assert_eq!(missing.kind(), io::ErrorKind::NotFound);

        let bad = dir.join("bad.pvd");
        for text in [
            "not xml",
            r#"<VTKFile type="PolyData"></VTKFile>"#,
            r#"<VTKFile type="Collection"><Collection><DataSet file="a"/></Collection></VTKFile>"#,
            r#"<VTKFile type="Collection"><Collection><DataSet timestep="x" file="a"/>"#,
            r#"<VTKFile type="Collection"><Collection><DataSet timestep="1" file="a"#,
        ] {
            fs::write(&bad, text).unwrap();
            let err = PvdSeries::open_existing(&bad, 1.0).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidData, "{text}: {err}");
        }
        let ok = dir.join("ok.pvd");
        fs::write(&ok, "<VTKFile type=\"Collection\"/>").unwrap();
        assert!(PvdSeries::open_existing(&ok, f64::NAN).is_err());
    }

    #[test]
    fn parses_foreign_but_valid_collections() {
        // Other writers (ParaView itself) use single quotes, extra attributes
        // and line breaks; `DataSetX` must not be mistaken for `DataSet`.
        let text = "<?xml version='1.0'?>\n<VTKFile type='Collection' version='0.1'>\n\
                    <Collection>\n<DataSetX timestep='9' file='no'/>\n\
                    <DataSet part='0'\n timestep=' 2.5e-3 ' file='dir/a&amp;b.vtr'>\n</DataSet>\n\
                    </Collection></VTKFile>";
        assert_eq!(
            parse_collection(text).unwrap(),
            [(2.5e-3, "dir/a&b.vtr".to_string())]
        );
    }
}
