//! Test-only reader for the files this crate writes: it checks the XML
//! header is well formed and that the appended blocks tile the binary
//! section exactly as the `offset` attributes claim.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::xml::{parse_attrs, FOOTER};

/// A fresh, empty directory private to this test process, removed on drop
/// so test runs leave nothing behind in the system temp directory.
pub(crate) struct ScratchDir(PathBuf);

impl std::ops::Deref for ScratchDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

pub(crate) fn scratch_dir(name: &str) -> ScratchDir {
    let dir = std::env::temp_dir().join(format!("vtkxml-unit-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    ScratchDir(dir)
}

/// One element of the header: name and attributes.
pub(crate) struct Element {
    pub name: String,
    pub attrs: HashMap<String, String>,
}

pub(crate) struct ParsedArray {
    pub attrs: HashMap<String, String>,
    /// The block payload, after its UInt64 byte-count header.
    pub bytes: Vec<u8>,
}

pub(crate) struct ParsedVtk {
    pub elements: Vec<Element>,
    pub arrays: Vec<ParsedArray>,
}

impl ParsedVtk {
    pub fn element(&self, name: &str) -> &Element {
        self.elements
            .iter()
            .find(|e| e.name == name)
            .unwrap_or_else(|| panic!("no <{name}>"))
    }

    pub fn array(&self, name: &str) -> &ParsedArray {
        self.arrays
            .iter()
            .find(|a| a.attrs["Name"] == name)
            .unwrap_or_else(|| panic!("no array {name}"))
    }
}

fn chunks<const N: usize>(bytes: &[u8]) -> impl Iterator<Item = [u8; N]> + '_ {
    assert_eq!(bytes.len() % N, 0);
    bytes.chunks_exact(N).map(|c| c.try_into().unwrap())
}

impl ParsedArray {
    pub fn f64s(&self) -> Vec<f64> {
        assert_eq!(self.attrs["type"], "Float64");
        chunks(&self.bytes).map(f64::from_le_bytes).collect()
    }
    pub fn f32s(&self) -> Vec<f32> {
        assert_eq!(self.attrs["type"], "Float32");
        chunks(&self.bytes).map(f32::from_le_bytes).collect()
    }
    pub fn i64s(&self) -> Vec<i64> {
        assert_eq!(self.attrs["type"], "Int64");
        chunks(&self.bytes).map(i64::from_le_bytes).collect()
    }
    pub fn u64s(&self) -> Vec<u64> {
        assert_eq!(self.attrs["type"], "UInt64");
        chunks(&self.bytes).map(u64::from_le_bytes).collect()
    }
    pub fn i32s(&self) -> Vec<i32> {
        assert_eq!(self.attrs["type"], "Int32");
        chunks(&self.bytes).map(i32::from_le_bytes).collect()
    }
}

/// Parses and checks a file written by [`crate::xml::VtkFile`]; panics with
/// a description of the first problem found.
pub(crate) fn parse_vtk(path: &Path) -> ParsedVtk {
    let bytes = fs::read(path).unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("no raw AppendedData");
    let underscore = at + bytes[at..].iter().position(|&b| b == b'_').unwrap();
    let header = std::str::from_utf8(&bytes[..underscore]).expect("header is not UTF-8");
    assert!(
        header[at + marker.len()..].trim().is_empty(),
        "junk before the _ marker"
    );
    assert!(bytes.ends_with(FOOTER.as_bytes()), "bad footer");
    let blob = &bytes[underscore + 1..bytes.len() - FOOTER.len()];

    let elements = parse_header(header);
    let vtkfile = &elements[0];
    assert_eq!(vtkfile.name, "VTKFile");
    assert_eq!(vtkfile.attrs["byte_order"], "LittleEndian");
    assert_eq!(vtkfile.attrs["header_type"], "UInt64");
    assert_eq!(vtkfile.attrs["version"], "1.0");

    // Blocks must be laid out back to back in header order and cover the
    // whole blob: any gap or overlap would mean a wrong offset.
    let mut expected_offset = 0usize;
    let mut arrays = Vec::new();
    for e in elements.iter().filter(|e| e.name == "DataArray") {
        assert_eq!(e.attrs["format"], "appended");
        let offset: usize = e.attrs["offset"].parse().unwrap();
        assert_eq!(offset, expected_offset, "offset of {}", e.attrs["Name"]);
        let len = u64::from_le_bytes(blob[offset..offset + 8].try_into().unwrap()) as usize;
        let bytes = blob[offset + 8..offset + 8 + len].to_vec();
        expected_offset = offset + 8 + len;
        arrays.push(ParsedArray {
            attrs: e.attrs.clone(),
            bytes,
        });
    }
    assert_eq!(
        expected_offset,
        blob.len(),
        "appended data has trailing bytes"
    );
    ParsedVtk { elements, arrays }
}

/// Checks tag nesting of the header (which ends inside `<AppendedData>`)
/// and returns its elements in document order.
fn parse_header(header: &str) -> Vec<Element> {
    let mut rest = header
        .strip_prefix("<?xml version=\"1.0\"?>\n")
        .expect("no XML declaration");
    let mut stack: Vec<String> = Vec::new();
    let mut elements = Vec::new();
    while let Some(lt) = rest.find('<') {
        assert!(
            rest[..lt].trim().is_empty(),
            "text between tags: {:?}",
            &rest[..lt]
        );
        rest = &rest[lt + 1..];
        if let Some(close) = rest.strip_prefix('/') {
            let gt = close.find('>').unwrap();
            assert_eq!(
                stack.pop().as_deref(),
                Some(&close[..gt]),
                "mismatched close tag"
            );
            rest = &close[gt + 1..];
            continue;
        }
        let name_len = rest
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .unwrap();
        let name = rest[..name_len].to_string();
        let (attrs, used) = parse_attrs(&rest[name_len..]).unwrap();
        let self_closing = rest[name_len..name_len + used].ends_with("/>");
        rest = &rest[name_len + used..];
        if !self_closing {
            stack.push(name.clone());
        }
        let attrs = attrs.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        elements.push(Element { name, attrs });
    }
    assert!(rest.trim().is_empty());
    assert_eq!(stack, ["VTKFile", "AppendedData"], "unclosed elements");
    elements
}
