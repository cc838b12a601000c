//! Reading back what this crate writes: the points and point data of a `.vtp` PolyData file
//! (appended raw binary), and the entries of a `.pvd` collection, for the analysis's particle
//! pictures.
//!
//! The reader is fallible throughout: a truncated snapshot (a run killed by the operating system
//! mid-write on a file system without atomic rename), a foreign file or plain garbage gives an
//! `io::Error` of kind `InvalidData` that says what is wrong, never a panic. It reads the
//! variants this crate writes and the nearby ones other writers use: `header_type` UInt32 or
//! UInt64, any integer or float element type (converted to `f64`). It does not read compressed,
//! base64 or inline ASCII arrays, nor big-endian files; those are reported as unsupported.

use std::fs;
use std::io;
use std::path::Path;

use crate::xml::{parse_attrs, Attrs};

/// One named point-data array, its values converted to `f64`, tuple by tuple.
#[derive(Clone, Debug, PartialEq)]
pub struct PointArray {
    pub name: String,
    pub components: usize,
    /// `components` values per point, in point order. Integers above 2^53 lose precision.
    pub values: Vec<f64>,
}

impl PointArray {
    /// The tuple of point `i`, or `None` past the end.
    pub fn tuple(&self, i: usize) -> Option<&[f64]> {
        self.values
            .get(i * self.components..(i + 1) * self.components)
    }
}

/// The points of a `.vtp` file and its point-data arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f64; 3]>,
    pub arrays: Vec<PointArray>,
}

impl PointCloud {
    /// The point-data array called `name`.
    pub fn array(&self, name: &str) -> Option<&PointArray> {
        self.arrays.iter().find(|a| a.name == name)
    }
}

fn invalid(msg: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg.into())
}

/// One tag of an XML text: its name, whether it closes an element, whether it closes itself,
/// and its attributes.
struct Tag<'t> {
    name: &'t str,
    end: bool,
    empty: bool,
    attrs: Attrs<'t>,
}

/// The tags of `text` in document order, skipping the declaration and comments; an error for a
/// tag that does not parse.
fn tags(text: &str) -> io::Result<Vec<Tag<'_>>> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt + 1..];
        let skip = [("?", "?>"), ("!--", "-->")]
            .iter()
            .find(|(open, _)| rest.starts_with(open));
        if let Some((_, close)) = skip {
            let at = rest
                .find(close)
                .ok_or_else(|| invalid("unterminated declaration or comment"))?;
            rest = &rest[at + close.len()..];
            continue;
        }
        let end = rest.starts_with('/');
        let body = if end { &rest[1..] } else { rest };
        let name_len = body
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .ok_or_else(|| invalid("unterminated tag"))?;
        let name = &body[..name_len];
        if name.is_empty() {
            return Err(invalid("a tag without a name"));
        }
        let (attrs, used) = parse_attrs(&body[name_len..])?;
        let empty = body[name_len..name_len + used].ends_with("/>");
        out.push(Tag {
            name,
            end,
            empty,
            attrs,
        });
        rest = &body[name_len + used..];
    }
    Ok(out)
}

fn attr<'v>(attrs: &'v [(&str, String)], name: &str) -> Option<&'v str> {
    attrs
        .iter()
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.as_str())
}

/// Reads the `(time, file name)` entries of a `.pvd` collection, in file order. File names are
/// as written, relative to the collection's directory.
pub fn read_collection(path: &Path) -> io::Result<Vec<(f64, String)>> {
    let text = fs::read_to_string(path)?;
    let tags = tags(&text).map_err(|e| invalid(format!("{}: {e}", path.display())))?;
    let root = tags.iter().find(|t| t.name == "VTKFile" && !t.end);
    if root.and_then(|r| attr(&r.attrs, "type")) != Some("Collection") {
        return Err(invalid(format!(
            "{}: not a VTK collection (no <VTKFile type=\"Collection\">)",
            path.display()
        )));
    }
    tags.iter()
        .filter(|t| t.name == "DataSet" && !t.end)
        .map(|t| {
            let time = attr(&t.attrs, "timestep")
                .and_then(|v| v.trim().parse::<f64>().ok())
                .ok_or_else(|| {
                    invalid(format!("{}: a DataSet without a timestep", path.display()))
                })?;
            let file = attr(&t.attrs, "file")
                .ok_or_else(|| invalid(format!("{}: a DataSet without a file", path.display())))?;
            Ok((time, file.to_owned()))
        })
        .collect()
}

/// Reads the points and the point-data arrays of a `.vtp` file with appended raw data.
pub fn read_points(path: &Path) -> io::Result<PointCloud> {
    let bytes = fs::read(path)?;
    parse_points(&bytes).map_err(|e| invalid(format!("{}: {e}", path.display())))
}

/// The layout the header declares: the size of the block headers and the number of points.
struct Layout {
    header_size: usize,
    points: usize,
}

/// A `DataArray` to decode: where it sits in the appended blob and what it holds.
struct ArraySpec {
    name: String,
    kind: String,
    components: usize,
    offset: usize,
}

/// Parses the bytes of a `.vtp` file (see [`read_points`]).
fn parse_points(bytes: &[u8]) -> io::Result<PointCloud> {
    let marker = b"<AppendedData";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .ok_or_else(|| invalid("no <AppendedData> section (only appended raw data is read)"))?;
    let header =
        std::str::from_utf8(&bytes[..at]).map_err(|_| invalid("the XML header is not UTF-8"))?;
    let tail = &bytes[at + marker.len()..];
    let tail_text = std::str::from_utf8(&tail[..tail.len().min(256)])
        .or_else(|e| std::str::from_utf8(&tail[..e.valid_up_to()]))
        .map_err(|_| invalid("the <AppendedData> tag is not UTF-8"))?;
    let (attrs, used) = parse_attrs(tail_text)?;
    if attr(&attrs, "encoding") != Some("raw") {
        return Err(invalid("the appended data is not raw (base64 is not read)"));
    }
    let after = &tail[used..];
    let underscore = after
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .filter(|&i| after[i] == b'_')
        .ok_or_else(|| invalid("no `_` marker at the start of the appended data"))?;
    let blob = &after[underscore + 1..];
    let tags = tags(header)?;
    let layout = layout(&tags)?;
    let specs = array_specs(&tags)?;
    check_complete(blob, &layout, &specs)?;
    let points = specs
        .iter()
        .find(|(section, _)| *section == "Points")
        .map(|(_, spec)| spec)
        .ok_or_else(|| invalid("no <Points> array"))?;
    if points.components != 3 {
        return Err(invalid("the Points array does not have 3 components"));
    }
    let coords = decode(blob, &layout, points)?;
    let arrays = specs
        .iter()
        .filter(|(section, _)| *section == "PointData")
        .map(|(_, spec)| {
            Ok(PointArray {
                name: spec.name.clone(),
                components: spec.components,
                values: decode(blob, &layout, spec)?,
            })
        })
        .collect::<io::Result<_>>()?;
    Ok(PointCloud {
        points: coords.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        arrays,
    })
}

/// Checks the `VTKFile` and `Piece` attributes and reads the layout from them.
fn layout(tags: &[Tag<'_>]) -> io::Result<Layout> {
    let root = tags
        .iter()
        .find(|t| t.name == "VTKFile" && !t.end)
        .ok_or_else(|| invalid("no <VTKFile> element"))?;
    let get = |name| attr(&root.attrs, name);
    if get("type") != Some("PolyData") {
        return Err(invalid("VTKFile type is not \"PolyData\""));
    }
    if get("byte_order") != Some("LittleEndian") {
        return Err(invalid("only little-endian files are read"));
    }
    if get("compressor").is_some() {
        return Err(invalid("compressed files are not read"));
    }
    let header_size = match get("header_type").unwrap_or("UInt32") {
        "UInt32" => 4,
        "UInt64" => 8,
        other => return Err(invalid(format!("unknown header_type {other:?}"))),
    };
    let pieces: Vec<&Tag<'_>> = tags
        .iter()
        .filter(|t| t.name == "Piece" && !t.end)
        .collect();
    let [piece] = pieces[..] else {
        return Err(invalid(format!(
            "{} <Piece> elements, where one is read",
            pieces.len()
        )));
    };
    let points = attr(&piece.attrs, "NumberOfPoints")
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| invalid("the Piece has no valid NumberOfPoints"))?;
    Ok(Layout {
        header_size,
        points,
    })
}

/// Every `DataArray` with the name of the element it sits in (`Points`, `PointData`, `Verts`,
/// ...), in document order; an error for mismatched tags.
fn array_specs<'t>(tags: &[Tag<'t>]) -> io::Result<Vec<(&'t str, ArraySpec)>> {
    let mut stack: Vec<&str> = Vec::new();
    let mut specs = Vec::new();
    for t in tags {
        if t.end {
            if stack.pop() != Some(t.name) {
                return Err(invalid(format!("mismatched </{}>", t.name)));
            }
            continue;
        }
        if t.name == "DataArray" {
            specs.push((stack.last().copied().unwrap_or(""), spec(t)?));
        }
        if !t.empty {
            stack.push(t.name);
        }
    }
    Ok(specs)
}

fn spec(t: &Tag<'_>) -> io::Result<ArraySpec> {
    let name = attr(&t.attrs, "Name").unwrap_or("").to_owned();
    if attr(&t.attrs, "format") != Some("appended") {
        return Err(invalid(format!(
            "array {name:?} is not appended (only appended raw data is read)"
        )));
    }
    let number = |key: &str, default: Option<usize>| {
        attr(&t.attrs, key)
            .map(|v| v.trim().parse::<usize>().ok())
            .unwrap_or(default)
            .ok_or_else(|| invalid(format!("array {name:?} has no valid {key}")))
    };
    let components = number("NumberOfComponents", Some(1))?;
    let offset = number("offset", None)?;
    let kind = attr(&t.attrs, "type")
        .ok_or_else(|| invalid(format!("array {name:?} has no type")))?
        .to_owned();
    if components == 0 {
        return Err(invalid(format!("array {name:?} has 0 components")));
    }
    Ok(ArraySpec {
        name,
        kind,
        components,
        offset,
    })
}

/// Reads one little-endian value as `f64`.
type ReadValue = fn(&[u8]) -> f64;

/// The size of one value of a VTK element type and how to read it as `f64`.
fn element(kind: &str) -> Option<(usize, ReadValue)> {
    macro_rules! le {
        ($t:ty) => {
            |b: &[u8]| <$t>::from_le_bytes(b.try_into().unwrap_or_default()) as f64
        };
    }
    Some(match kind {
        "Float64" => (8, le!(f64)),
        "Float32" => (4, le!(f32)),
        "Int64" => (8, le!(i64)),
        "UInt64" => (8, le!(u64)),
        "Int32" => (4, le!(i32)),
        "UInt32" => (4, le!(u32)),
        "Int16" => (2, le!(i16)),
        "UInt16" => (2, le!(u16)),
        "Int8" => (1, le!(i8)),
        "UInt8" => (1, le!(u8)),
        _ => return None,
    })
}

/// The payload of the block at `offset`, after its byte count; every index is checked, so a
/// lying header gives an error.
fn block<'b>(blob: &'b [u8], layout: &Layout, spec: &ArraySpec) -> io::Result<&'b [u8]> {
    let short = || {
        invalid(format!(
            "array {:?} runs past the end of the file",
            spec.name
        ))
    };
    let start = spec
        .offset
        .checked_add(layout.header_size)
        .ok_or_else(short)?;
    let head = blob.get(spec.offset..start).ok_or_else(short)?;
    let declared = match *head {
        [a, b, c, d] => u64::from(u32::from_le_bytes([a, b, c, d])),
        _ => u64::from_le_bytes(head.try_into().map_err(|_| short())?),
    };
    let end = usize::try_from(declared)
        .ok()
        .and_then(|len| start.checked_add(len))
        .ok_or_else(short)?;
    blob.get(start..end).ok_or_else(short)
}

/// A file cut short anywhere, even in the blocks that are not decoded, is an error: the last
/// block must be followed by the closing `</AppendedData>`.
fn check_complete(blob: &[u8], layout: &Layout, specs: &[(&str, ArraySpec)]) -> io::Result<()> {
    let mut end = 0;
    for (_, spec) in specs {
        let payload = block(blob, layout, spec)?;
        end = end.max(spec.offset + layout.header_size + payload.len());
    }
    let rest = blob.get(end..).unwrap_or_default();
    let text = rest.trim_ascii_start();
    if text.starts_with(b"</AppendedData>") {
        Ok(())
    } else {
        Err(invalid(
            "the appended data is cut short (no </AppendedData> after its last block)",
        ))
    }
}

/// Decodes one array's values, checking that it holds one tuple per point.
fn decode(blob: &[u8], layout: &Layout, spec: &ArraySpec) -> io::Result<Vec<f64>> {
    let name = &spec.name;
    let (size, read) = element(&spec.kind)
        .ok_or_else(|| invalid(format!("array {name:?} has unknown type {:?}", spec.kind)))?;
    let bytes = block(blob, layout, spec)?;
    let expected = layout
        .points
        .checked_mul(spec.components)
        .and_then(|v| v.checked_mul(size));
    if expected != Some(bytes.len()) {
        return Err(invalid(format!(
            "array {name:?} holds {} bytes, not {} points of {} × {}",
            bytes.len(),
            layout.points,
            spec.components,
            spec.kind
        )));
    }
    Ok(bytes.chunks_exact(size).map(read).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::scratch_dir;
    use crate::{write_points, Array, Data, PvdSeries};

    fn sample(path: &Path) {
        let points = [[0.0, 1.0, 2.0], [3.0, -4.5, 5.25]];
        write_points(
            path,
            &points,
            &[
                Array::new("id", Data::U64(&[7, 8])),
                Array::new("diameter", Data::F64(&[1e-3, 2e-3])),
                Array::new("f32", Data::F32(&[1.5, -2.5])),
                Array::new("i32", Data::I32(&[-1, 3])),
                Array::new("i64", Data::I64(&[-9, 9])),
                Array::new(
                    "velocity",
                    Data::Vec3F64(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]),
                ),
                Array::new("v32", Data::Vec3F32(&[[0.5, 0.25, 1.0], [2.0, 4.0, 8.0]])),
            ],
        )
        .unwrap();
    }

    #[test]
    fn written_points_read_back() {
        let dir = scratch_dir("read_roundtrip");
        let path = dir.join("p.vtp");
        sample(&path);
        let cloud = read_points(&path).unwrap();
        assert_eq!(cloud.points, [[0.0, 1.0, 2.0], [3.0, -4.5, 5.25]]);
        let values = |n: &str| cloud.array(n).unwrap().values.clone();
        assert_eq!(values("id"), [7.0, 8.0]);
        assert_eq!(values("diameter"), [1e-3, 2e-3]);
        assert_eq!(values("f32"), [1.5, -2.5]);
        assert_eq!(values("i32"), [-1.0, 3.0]);
        assert_eq!(values("i64"), [-9.0, 9.0]);
        let v = cloud.array("velocity").unwrap();
        assert_eq!(v.components, 3);
        assert_eq!(v.tuple(1), Some(&[4.0, 5.0, 6.0][..]));
        assert_eq!(v.tuple(2), None);
        assert_eq!(
            cloud.array("v32").unwrap().tuple(0),
            Some(&[0.5, 0.25, 1.0][..])
        );
        // The vertex cells' connectivity and offsets are not point data.
        assert_eq!(cloud.arrays.len(), 7);
        assert!(cloud.array("connectivity").is_none());
    }

    #[test]
    fn zero_points_read_back() {
        let dir = scratch_dir("read_zero");
        let path = dir.join("p.vtp");
        write_points(&path, &[], &[Array::new("d", Data::F64(&[]))]).unwrap();
        let cloud = read_points(&path).unwrap();
        assert!(cloud.points.is_empty());
        assert!(cloud.array("d").unwrap().values.is_empty());
    }

    /// Every truncation of a valid file, and every single-byte corruption of its header, is an
    /// error or (for a corruption that keeps it valid) a result, never a panic.
    #[test]
    fn truncated_and_corrupted_files_are_errors() {
        let dir = scratch_dir("read_truncated");
        let path = dir.join("p.vtp");
        sample(&path);
        let good = fs::read(&path).unwrap();
        let footer = crate::xml::FOOTER.len();
        for len in 0..good.len() - footer {
            let err = parse_points(&good[..len]).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidData, "{len}");
        }
        for i in 0..good.len() {
            for b in [0u8, b'"', b'<', b'9', 0xff] {
                let mut bad = good.clone();
                bad[i] = b;
                let _ = parse_points(&bad);
            }
        }
    }

    #[test]
    fn garbage_and_foreign_files_are_errors() {
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        let noise: Vec<u8> = (0..4096)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                s as u8
            })
            .collect();
        assert!(parse_points(&noise).is_err());
        let with_marker = [b"<AppendedData encoding=\"raw\">_".as_slice(), &noise].concat();
        assert!(parse_points(&with_marker).is_err());
        for text in [
            "",
            "<VTKFile type=\"PolyData\"><AppendedData encoding=\"base64\">_",
            "<VTKFile type=\"ImageData\" byte_order=\"LittleEndian\"><AppendedData encoding=\"raw\">_",
            "<VTKFile type=\"PolyData\" byte_order=\"BigEndian\"><AppendedData encoding=\"raw\">_",
            "<VTKFile type=\"PolyData\" byte_order=\"LittleEndian\"><Piece NumberOfPoints=\"1\">\
             <Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" \
             offset=\"18446744073709551615\"/></Points></Piece><AppendedData encoding=\"raw\">_",
        ] {
            let err = parse_points(text.as_bytes()).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidData, "{text}");
        }
        let dir = scratch_dir("read_missing");
        let missing = read_points(&dir.join("nope.vtp")).unwrap_err();
        assert_eq!(missing.kind(), io::ErrorKind::NotFound);
    }

    #[test]
    fn collections_read_back() {
        let dir = scratch_dir("read_pvd");
        let path = dir.join("s.pvd");
        let mut series = PvdSeries::new(&path);
        series.push(0.0, "a_0.vtp").unwrap();
        series.push(0.06, "a&b.vtp").unwrap();
        assert_eq!(read_collection(&path).unwrap(), series.entries());
        for text in [
            "junk",
            "<VTKFile type=\"PolyData\"/>",
            "<VTKFile type=\"Collection\"><DataSet file=\"x\"/>",
            "<VTKFile type=\"Collection\"><DataSet timestep=\"1\"/>",
            "<VTKFile type=\"Collection\"><DataSet timestep=\"1\" file=\"x",
        ] {
            fs::write(&path, text).unwrap();
            let err = read_collection(&path).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidData, "{text}");
        }
    }
}
