//! Particle clouds as `.vtp` PolyData.

use std::io;
use std::path::Path;

use crate::data::{check_lengths, Array, Data};
use crate::xml::{Block, VtkFile};

/// Writes `points` as a `.vtp` PolyData file in which every point is its own
/// vertex cell, with one tuple of every `point_data` array per point.
///
/// Vertex cells are what make ParaView render the points directly (and let
/// filters such as Glyph treat them as cells); their connectivity `0..N` and
/// offsets `1..=N` are generated while writing, not allocated.
///
/// Fails with `InvalidInput` if an array's length differs from the number of
/// points; `path` is then left untouched.
pub fn write_points(path: &Path, points: &[[f64; 3]], point_data: &[Array<'_>]) -> io::Result<()> {
    check_lengths(point_data, points.len(), "point")?;
    let n = points.len();
    let mut f = VtkFile::new("PolyData");
    f.line(1, "<PolyData>");
    f.line(
        2,
        &format!(
            "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
        ),
    );
    f.line(3, "<PointData>");
    for a in point_data {
        f.array(4, a.name, Block::Data(a.data));
    }
    f.line(3, "</PointData>");
    f.line(3, "<Points>");
    f.array(4, "Points", Block::Data(Data::Vec3F64(points)));
    f.line(3, "</Points>");
    f.line(3, "<Verts>");
    f.array(4, "connectivity", Block::Iota { first: 0, count: n });
    f.array(4, "offsets", Block::Iota { first: 1, count: n });
    f.line(3, "</Verts>");
    f.line(2, "</Piece>");
    f.line(1, "</PolyData>");
    f.finish(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{parse_vtk, scratch_dir};

    #[test]
    fn points_with_all_array_kinds_roundtrip() {
        let dir = scratch_dir("vtp_kinds");
        let path = dir.join("p.vtp");
        let points = [
            [0.0, 1.0, 2.0],
            [3.0, -4.5, 5.25],
            [f64::MIN_POSITIVE, 1e300, -0.0],
        ];
        let f64s = [0.1, 0.2, 0.3];
        let f32s = [1.5f32, -2.5, 3.5];
        let i64s = [i64::MIN, 0, i64::MAX];
        let u64s = [0, 1, u64::MAX];
        let i32s = [-1, 0, i32::MAX];
        let v64 = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
        let v32 = [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
        write_points(
            &path,
            &points,
            &[
                Array::new("f64", Data::F64(&f64s)),
                Array::new("f32", Data::F32(&f32s)),
                Array::new("i64", Data::I64(&i64s)),
                Array::new("u64", Data::U64(&u64s)),
                Array::new("i32", Data::I32(&i32s)),
                Array::new("v64", Data::Vec3F64(&v64)),
                Array::new("v<32> & \"more\"", Data::Vec3F32(&v32)),
            ],
        )
        .unwrap();

        let vtk = parse_vtk(&path);
        assert_eq!(vtk.element("VTKFile").attrs["type"], "PolyData");
        let piece = &vtk.element("Piece").attrs;
        assert_eq!(piece["NumberOfPoints"], "3");
        assert_eq!(piece["NumberOfVerts"], "3");
        for k in ["NumberOfLines", "NumberOfStrips", "NumberOfPolys"] {
            assert_eq!(piece[k], "0");
        }
        assert_eq!(vtk.array("f64").f64s(), f64s);
        assert_eq!(vtk.array("f32").f32s(), f32s);
        assert_eq!(vtk.array("i64").i64s(), i64s);
        assert_eq!(vtk.array("u64").u64s(), u64s);
        assert_eq!(vtk.array("i32").i32s(), i32s);
        assert_eq!(vtk.array("v64").f64s(), v64.as_flattened());
        let v = vtk.array("v<32> & \"more\"");
        assert_eq!(v.attrs["NumberOfComponents"], "3");
        assert_eq!(v.f32s(), v32.as_flattened());
        let pts = vtk.array("Points");
        assert_eq!(pts.attrs["NumberOfComponents"], "3");
        let got = pts.f64s();
        assert_eq!(got.len(), 9);
        for (g, e) in got.iter().zip(points.as_flattened()) {
            assert_eq!(g.to_bits(), e.to_bits());
        }
        assert_eq!(vtk.array("connectivity").i64s(), [0, 1, 2]);
        assert_eq!(vtk.array("offsets").i64s(), [1, 2, 3]);
        assert!(!crate::atomic::tmp_path(&path).unwrap().exists());
    }

    #[test]
    fn zero_points() {
        let dir = scratch_dir("vtp_zero");
        let path = dir.join("p.vtp");
        write_points(&path, &[], &[Array::new("d", Data::F64(&[]))]).unwrap();
        let vtk = parse_vtk(&path);
        assert_eq!(vtk.element("Piece").attrs["NumberOfPoints"], "0");
        assert_eq!(vtk.element("Piece").attrs["NumberOfVerts"], "0");
        for name in ["d", "Points", "connectivity", "offsets"] {
            assert!(vtk.array(name).bytes.is_empty(), "{name}");
        }
    }

    #[test]
    fn single_point() {
        let dir = scratch_dir("vtp_one");
        let path = dir.join("p.vtp");
        write_points(
            &path,
            &[[1.0, 2.0, 3.0]],
            &[Array::new("id", Data::U64(&[42]))],
        )
        .unwrap();
        let vtk = parse_vtk(&path);
        assert_eq!(vtk.element("Piece").attrs["NumberOfPoints"], "1");
        assert_eq!(vtk.array("Points").f64s(), [1.0, 2.0, 3.0]);
        assert_eq!(vtk.array("id").u64s(), [42]);
        assert_eq!(vtk.array("connectivity").i64s(), [0]);
        assert_eq!(vtk.array("offsets").i64s(), [1]);
    }

    #[test]
    fn length_mismatch_is_rejected_and_leaves_no_file() {
        let dir = scratch_dir("vtp_mismatch");
        let path = dir.join("p.vtp");
        let err =
            write_points(&path, &[[0.0; 3]; 2], &[Array::new("d", Data::F64(&[1.0]))]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(!path.exists());
        assert!(!crate::atomic::tmp_path(&path).unwrap().exists());
    }

    #[test]
    fn hundred_thousand_points() {
        let dir = scratch_dir("vtp_large");
        let path = dir.join("p.vtp");
        let n = 100_000;
        let points: Vec<[f64; 3]> = (0..n)
            .map(|i| [i as f64, 0.5 * i as f64, -(i as f64)])
            .collect();
        let ids: Vec<u64> = (0..n as u64).collect();
        let vel: Vec<[f64; 3]> = points.iter().map(|p| [p[2], p[1], p[0]]).collect();
        write_points(
            &path,
            &points,
            &[
                Array::new("id", Data::U64(&ids)),
                Array::new("velocity", Data::Vec3F64(&vel)),
            ],
        )
        .unwrap();
        let vtk = parse_vtk(&path);
        assert_eq!(vtk.array("id").u64s(), ids);
        assert_eq!(vtk.array("velocity").f64s(), vel.as_flattened());
        let offsets = vtk.array("offsets").i64s();
        assert_eq!((offsets[0], offsets[n - 1]), (1, n as i64));
    }
}
