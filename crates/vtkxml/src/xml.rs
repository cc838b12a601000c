//! The shared skeleton of `.vtp`/`.vtr` files: an XML header whose
//! `DataArray`s point (by `offset`) into one raw appended section, plus the
//! bits of XML text handling that the writers and the PVD reader need.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use crate::atomic::write_atomic;
use crate::data::Data;

/// Escapes text for use inside a double-quoted XML attribute. Whitespace
/// control characters become character references because XML parsers
/// would otherwise normalise them to spaces.
pub(crate) fn escape_attr(s: &str) -> Cow<'_, str> {
    if !s.contains(['&', '<', '>', '"', '\'', '\n', '\r', '\t']) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg)
}

/// Inverse of [`escape_attr`]; also accepts any numeric character reference.
pub(crate) fn unescape(s: &str) -> io::Result<String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        let semi = rest[amp..]
            .find(';')
            .ok_or_else(|| invalid(format!("unterminated entity in {s:?}")))?;
        let entity = &rest[amp + 1..amp + semi];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x") {
                    u32::from_str_radix(hex, 16).ok()
                } else if let Some(dec) = entity.strip_prefix('#') {
                    dec.parse().ok()
                } else {
                    None
                };
                code.and_then(char::from_u32)
                    .ok_or_else(|| invalid(format!("unknown entity &{entity}; in {s:?}")))?
            }
        };
        out.push(c);
        rest = &rest[amp + semi + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// A tag's attributes in document order: name, unescaped value.
pub(crate) type Attrs<'t> = Vec<(&'t str, String)>;

/// Parses the attributes of a start tag, starting just after its name, up to
/// and including `>` or `/>`. Returns the attributes (values unescaped) and
/// the number of bytes consumed. Quoted values may contain `>`.
pub(crate) fn parse_attrs(s: &str) -> io::Result<(Attrs<'_>, usize)> {
    let b = s.as_bytes();
    let mut attrs = Vec::new();
    let mut i = 0;
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        match b.get(i) {
            None => return Err(invalid("unterminated tag".into())),
            Some(b'>') => return Ok((attrs, i + 1)),
            Some(b'/') if b.get(i + 1) == Some(&b'>') => return Ok((attrs, i + 2)),
            Some(_) => {}
        }
        let name_start = i;
        while i < b.len() && !b[i].is_ascii_whitespace() && !b"=/>".contains(&b[i]) {
            i += 1;
        }
        let name = &s[name_start..i];
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if name.is_empty() || b.get(i) != Some(&b'=') {
            return Err(invalid(format!(
                "malformed attribute near {:?}",
                &s[name_start..]
            )));
        }
        i += 1;
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let quote = match b.get(i) {
            Some(&q @ (b'"' | b'\'')) => q,
            _ => return Err(invalid(format!("unquoted value for attribute {name:?}"))),
        };
        let len = s.as_bytes()[i + 1..]
            .iter()
            .position(|&c| c == quote)
            .ok_or_else(|| invalid(format!("unterminated value for attribute {name:?}")))?;
        attrs.push((name, unescape(&s[i + 1..i + 1 + len])?));
        i += len + 2;
    }
}

/// One block of the appended section.
#[derive(Clone, Copy)]
pub(crate) enum Block<'a> {
    /// Caller data.
    Data(Data<'a>),
    /// The Int64 sequence `first, first+1, ..` of length `count`, generated
    /// on the fly (vertex connectivity and offsets need no allocation).
    Iota { first: i64, count: usize },
}

impl Block<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Block::Data(d) => d.vtk_type(),
            Block::Iota { .. } => "Int64",
        }
    }

    fn components(&self) -> usize {
        match self {
            Block::Data(d) => d.components(),
            Block::Iota { .. } => 1,
        }
    }

    fn byte_len(&self) -> u64 {
        match self {
            Block::Data(d) => d.byte_len(),
            Block::Iota { count, .. } => *count as u64 * 8,
        }
    }

    fn write_raw<W: Write>(&self, w: &mut W) -> io::Result<()> {
        match *self {
            Block::Data(d) => d.write_raw(w),
            Block::Iota { first, count } => {
                (first..first + count as i64).try_for_each(|v| w.write_all(&v.to_le_bytes()))
            }
        }
    }
}

/// Text that closes the file after the binary blob. It starts with a newline
/// so the blob is followed by whitespace, which the reader skips.
pub(crate) const FOOTER: &str = "\n  </AppendedData>\n</VTKFile>\n";

/// Builds the XML header while laying out the appended blocks, then writes
/// both in one pass. Offsets are known up front because every block's size
/// is, so the header never has to be patched.
pub(crate) struct VtkFile<'a> {
    xml: String,
    blocks: Vec<Block<'a>>,
    next_offset: u64,
}

impl<'a> VtkFile<'a> {
    /// Starts a file of the given dataset type (`PolyData`, ...).
    pub(crate) fn new(kind: &str) -> Self {
        let mut xml = String::with_capacity(2048);
        xml.push_str("<?xml version=\"1.0\"?>\n");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        );
        Self {
            xml,
            blocks: Vec::new(),
            next_offset: 0,
        }
    }

    /// Appends one line of XML at the given nesting depth.
    pub(crate) fn line(&mut self, depth: usize, text: &str) {
        let _ = writeln!(self.xml, "{:width$}{text}", "", width = 2 * depth);
    }

    /// Appends a `DataArray` element and reserves its appended block.
    pub(crate) fn array(&mut self, depth: usize, name: &str, block: Block<'a>) {
        let tag = format!(
            "<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>",
            block.vtk_type(),
            escape_attr(name),
            block.components(),
            self.next_offset,
        );
        self.line(depth, &tag);
        self.next_offset += 8 + block.byte_len();
        self.blocks.push(block);
    }

    /// Writes header, appended data and footer atomically to `path`. The
    /// caller must have closed every element it opened below `VTKFile`.
    pub(crate) fn finish(mut self, path: &Path) -> io::Result<()> {
        self.line(1, "<AppendedData encoding=\"raw\">");
        self.xml.push_str("   _");
        write_atomic(path, |w| {
            w.write_all(self.xml.as_bytes())?;
            for block in &self.blocks {
                w.write_all(&block.byte_len().to_le_bytes())?;
                block.write_raw(w)?;
            }
            w.write_all(FOOTER.as_bytes())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_roundtrip() {
        let s = "a&b<c>d\"e'f\ng\th\ri é";
        let e = escape_attr(s);
        assert!(!e.contains(['<', '>', '"', '\'', '\n', '\t', '\r']));
        assert_eq!(unescape(&e).unwrap(), s);
        assert!(matches!(escape_attr("plain"), Cow::Borrowed("plain")));
        assert_eq!(unescape("&#x41;&#66;").unwrap(), "AB");
        assert!(unescape("&bogus;").is_err());
        assert!(unescape("a & b").is_err());
    }

    #[test]
    fn parse_attrs_handles_quotes_and_self_closing() {
        let (attrs, used) = parse_attrs(r#" a="1" b = 'x>y' c="&amp;"/>tail"#).unwrap();
        assert_eq!(
            attrs,
            vec![
                ("a", "1".to_string()),
                ("b", "x>y".to_string()),
                ("c", "&".to_string())
            ]
        );
        assert_eq!(&r#" a="1" b = 'x>y' c="&amp;"/>tail"#[used..], "tail");
        let (attrs, used) = parse_attrs(">rest").unwrap();
        assert!(attrs.is_empty());
        assert_eq!(used, 1);
        for bad in [
            r#" a="1""#,
            " a=1/>",
            r#" ="1"/>"#,
            r#" a"1"/>"#,
            r#" a="1/>"#,
        ] {
            assert!(parse_attrs(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn iota_block_generates_int64_sequence() {
        let b = Block::Iota { first: 1, count: 3 };
        let mut out = Vec::new();
        b.write_raw(&mut out).unwrap();
        let expected: Vec<u8> = [1i64, 2, 3].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(out, expected);
        assert_eq!(b.byte_len(), 24);
        assert_eq!((b.vtk_type(), b.components()), ("Int64", 1));
    }
}
