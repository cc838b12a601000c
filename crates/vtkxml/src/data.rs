//! Borrowed data arrays: the writers never copy caller data, they stream it.

use std::io::{self, Write};

/// A borrowed array of tuples, one per point (or cell), in a VTK element type.
///
/// Scalar variants have one component per tuple; `Vec3*` variants have three
/// (written as `NumberOfComponents="3"`, which ParaView shows as a vector).
#[derive(Clone, Copy, Debug)]
pub enum Data<'a> {
    /// `Float64` scalars.
    F64(&'a [f64]),
    /// `Float32` scalars.
    F32(&'a [f32]),
    /// `Int64` scalars.
    I64(&'a [i64]),
    /// `UInt64` scalars (e.g. particle ids).
    U64(&'a [u64]),
    /// `Int32` scalars.
    I32(&'a [i32]),
    /// `Float64` 3-vectors.
    Vec3F64(&'a [[f64; 3]]),
    /// `Float32` 3-vectors.
    Vec3F32(&'a [[f32; 3]]),
}

/// A named data array, attached as point data or cell data.
#[derive(Clone, Copy, Debug)]
pub struct Array<'a> {
    /// Array name as ParaView lists it (any text; it is XML-escaped).
    pub name: &'a str,
    /// The values, one tuple per point or cell.
    pub data: Data<'a>,
}

impl<'a> Array<'a> {
    /// Shorthand for the struct literal.
    pub fn new(name: &'a str, data: Data<'a>) -> Self {
        Self { name, data }
    }
}

/// Streams `values` as little-endian bytes.
fn write_le<W: Write, T: Copy, const N: usize>(
    w: &mut W,
    values: &[T],
    to_le: impl Fn(T) -> [u8; N],
) -> io::Result<()> {
    values.iter().try_for_each(|&v| w.write_all(&to_le(v)))
}

impl Data<'_> {
    /// Number of tuples.
    pub(crate) fn len(&self) -> usize {
        match self {
            Data::F64(v) => v.len(),
            Data::F32(v) => v.len(),
            Data::I64(v) => v.len(),
            Data::U64(v) => v.len(),
            Data::I32(v) => v.len(),
            Data::Vec3F64(v) => v.len(),
            Data::Vec3F32(v) => v.len(),
        }
    }

    pub(crate) fn components(&self) -> usize {
        match self {
            Data::Vec3F64(_) | Data::Vec3F32(_) => 3,
            _ => 1,
        }
    }

    /// The `type` attribute of the `DataArray`.
    pub(crate) fn vtk_type(&self) -> &'static str {
        match self {
            Data::F64(_) | Data::Vec3F64(_) => "Float64",
            Data::F32(_) | Data::Vec3F32(_) => "Float32",
            Data::I64(_) => "Int64",
            Data::U64(_) => "UInt64",
            Data::I32(_) => "Int32",
        }
    }

    fn component_size(&self) -> usize {
        match self {
            Data::F64(_) | Data::I64(_) | Data::U64(_) | Data::Vec3F64(_) => 8,
            Data::F32(_) | Data::I32(_) | Data::Vec3F32(_) => 4,
        }
    }

    /// Size of the raw payload, i.e. the value of the block's UInt64 header.
    pub(crate) fn byte_len(&self) -> u64 {
        (self.len() * self.components() * self.component_size()) as u64
    }

    /// Writes the raw little-endian payload (without the block header).
    pub(crate) fn write_raw<W: Write>(&self, w: &mut W) -> io::Result<()> {
        match *self {
            Data::F64(v) => write_le(w, v, f64::to_le_bytes),
            Data::F32(v) => write_le(w, v, f32::to_le_bytes),
            Data::I64(v) => write_le(w, v, i64::to_le_bytes),
            Data::U64(v) => write_le(w, v, u64::to_le_bytes),
            Data::I32(v) => write_le(w, v, i32::to_le_bytes),
            Data::Vec3F64(v) => write_le(w, v.as_flattened(), f64::to_le_bytes),
            Data::Vec3F32(v) => write_le(w, v.as_flattened(), f32::to_le_bytes),
        }
    }
}

/// Checks that every array has exactly `expected` tuples, naming the culprit.
pub(crate) fn check_lengths(arrays: &[Array<'_>], expected: usize, what: &str) -> io::Result<()> {
    match arrays.iter().find(|a| a.data.len() != expected) {
        None => Ok(()),
        Some(a) => Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{what} data array {:?} has {} tuples, expected {expected}",
                a.name,
                a.data.len()
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_bytes_are_little_endian_and_sized() {
        let cases: [(Data, Vec<u8>); 4] = [
            (
                Data::I32(&[1, -2]),
                [1i32.to_le_bytes(), (-2i32).to_le_bytes()].concat(),
            ),
            (
                Data::U64(&[u64::MAX - 1]),
                (u64::MAX - 1).to_le_bytes().to_vec(),
            ),
            (Data::F32(&[1.5]), 1.5f32.to_le_bytes().to_vec()),
            (
                Data::Vec3F64(&[[1.0, 2.0, 3.0]]),
                [1.0f64, 2.0, 3.0]
                    .iter()
                    .flat_map(|v| v.to_le_bytes())
                    .collect(),
            ),
        ];
        for (data, expected) in cases {
            let mut out = Vec::new();
            data.write_raw(&mut out).unwrap();
            assert_eq!(out, expected, "{data:?}");
            assert_eq!(data.byte_len(), expected.len() as u64);
        }
    }

    #[test]
    fn vector_arrays_have_three_components() {
        let v = [[0.0f32; 3]; 4];
        let d = Data::Vec3F32(&v);
        assert_eq!((d.len(), d.components(), d.byte_len()), (4, 3, 48));
        assert_eq!(d.vtk_type(), "Float32");
    }

    #[test]
    fn length_mismatch_names_the_array() {
        let a = [1.0, 2.0];
        let err = check_lengths(&[Array::new("speed", Data::F64(&a))], 3, "point").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("\"speed\""), "{err}");
    }
}
