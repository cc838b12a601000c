//! Gas fields on a structured (possibly non-uniform) grid as `.vtr`
//! RectilinearGrid.

use std::io;
use std::path::Path;

use crate::data::{check_lengths, Array, Data};
use crate::xml::{Block, VtkFile};

fn invalid_input(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Number of cells along an axis given its node coordinates, which must be
/// at least two finite, strictly increasing values (ParaView draws garbage,
/// silently, for anything else).
fn cells_along(axis: &str, nodes: &[f64]) -> io::Result<usize> {
    if nodes.len() < 2 {
        return Err(invalid_input(format!(
            "{axis} needs at least 2 node coordinates, got {}",
            nodes.len()
        )));
    }
    if let Some(i) = nodes.iter().position(|v| !v.is_finite()) {
        return Err(invalid_input(format!(
            "{axis}[{i}] = {} is not finite",
            nodes[i]
        )));
    }
    if let Some(i) = nodes.windows(2).position(|w| w[0] >= w[1]) {
        return Err(invalid_input(format!(
            "{axis} is not strictly increasing at index {i}"
        )));
    }
    Ok(nodes.len() - 1)
}

/// Writes a `.vtr` RectilinearGrid whose node coordinates along each axis
/// are `x`, `y` and `z` (so there are `x.len() - 1` cells along x, etc.),
/// with `cell_data` holding one tuple per cell.
///
/// **Cell ordering:** x varies fastest, then y, then z: cell `(i, j, k)` is
/// at index `i + nx * (j + ny * k)`, VTK's own structured ordering, so a
/// field stored that way is passed through without reshuffling.
///
/// The grid is written as a single piece with
/// `WholeExtent="0 nx 0 ny 0 nz"`. Fails with `InvalidInput` (leaving
/// `path` untouched) if an axis has fewer than 2 nodes, is not strictly
/// increasing, or an array does not have `nx * ny * nz` tuples.
pub fn write_rectilinear_grid(
    path: &Path,
    x: &[f64],
    y: &[f64],
    z: &[f64],
    cell_data: &[Array<'_>],
) -> io::Result<()> {
    let (nx, ny, nz) = (
        cells_along("x", x)?,
        cells_along("y", y)?,
        cells_along("z", z)?,
    );
    let cells = nx
        .checked_mul(ny)
        .and_then(|c| c.checked_mul(nz))
        .ok_or_else(|| invalid_input(format!("{nx}x{ny}x{nz} cells overflow usize")))?;
    check_lengths(cell_data, cells, "cell")?;

    let extent = format!("0 {nx} 0 {ny} 0 {nz}");
    let mut f = VtkFile::new("RectilinearGrid");
    f.line(1, &format!("<RectilinearGrid WholeExtent=\"{extent}\">"));
    f.line(2, &format!("<Piece Extent=\"{extent}\">"));
    f.line(3, "<CellData>");
    for a in cell_data {
        f.array(4, a.name, Block::Data(a.data));
    }
    f.line(3, "</CellData>");
    f.line(3, "<Coordinates>");
    for (name, nodes) in [("x", x), ("y", y), ("z", z)] {
        f.array(4, name, Block::Data(Data::F64(nodes)));
    }
    f.line(3, "</Coordinates>");
    f.line(2, "</Piece>");
    f.line(1, "</RectilinearGrid>");
    f.finish(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{parse_vtk, scratch_dir};

    #[test]
    fn grid_roundtrip() {
        let dir = scratch_dir("vtr");
        let path = dir.join("g.vtr");
        let (x, y, z) = ([0.0, 0.5, 1.5], [0.0, 1.0, 2.0, 3.0], [-1.0, 1.0]);
        let (nx, ny, nz) = (2, 3, 1);
        let voidage: Vec<f64> = (0..nx * ny * nz).map(|c| c as f64 / 10.0).collect();
        let vel: Vec<[f64; 3]> = (0..nx * ny * nz).map(|c| [c as f64, 0.0, -1.0]).collect();
        write_rectilinear_grid(
            &path,
            &x,
            &y,
            &z,
            &[
                Array::new("voidage", Data::F64(&voidage)),
                Array::new("u", Data::Vec3F64(&vel)),
            ],
        )
        .unwrap();
        let vtk = parse_vtk(&path);
        assert_eq!(vtk.element("VTKFile").attrs["type"], "RectilinearGrid");
        assert_eq!(
            vtk.element("RectilinearGrid").attrs["WholeExtent"],
            "0 2 0 3 0 1"
        );
        assert_eq!(vtk.element("Piece").attrs["Extent"], "0 2 0 3 0 1");
        assert_eq!(vtk.array("x").f64s(), x);
        assert_eq!(vtk.array("y").f64s(), y);
        assert_eq!(vtk.array("z").f64s(), z);
        assert_eq!(vtk.array("voidage").f64s(), voidage);
        assert_eq!(vtk.array("u").attrs["NumberOfComponents"], "3");
        assert_eq!(vtk.array("u").f64s(), vel.as_flattened());
        // Coordinates come after the cell data, in x, y, z order.
        let names: Vec<&str> = vtk
            .arrays
            .iter()
            .map(|a| a.attrs["Name"].as_str())
            .collect();
        assert_eq!(names, ["voidage", "u", "x", "y", "z"]);
    }

    #[test]
    fn single_cell_without_data() {
        let dir = scratch_dir("vtr_one");
        let path = dir.join("g.vtr");
        write_rectilinear_grid(&path, &[0.0, 1.0], &[0.0, 1.0], &[0.0, 1.0], &[]).unwrap();
        let vtk = parse_vtk(&path);
        assert_eq!(
            vtk.element("RectilinearGrid").attrs["WholeExtent"],
            "0 1 0 1 0 1"
        );
        assert_eq!(vtk.arrays.len(), 3);
    }

    #[test]
    fn bad_input_is_rejected() {
        let dir = scratch_dir("vtr_bad");
        let path = dir.join("g.vtr");
        let ok = [0.0, 1.0];
        let cases: [(&[f64], &[f64], &[Array]); 5] = [
            (&[0.0], &ok, &[]),
            (&[0.0, 0.0], &ok, &[]),
            (&[1.0, 0.0], &ok, &[]),
            (&ok, &[0.0, f64::NAN], &[]),
            (&ok, &ok, &[Array::new("p", Data::F64(&[1.0, 2.0]))]),
        ];
        for (x, y, data) in cases {
            let err = write_rectilinear_grid(&path, x, y, &ok, data).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput, "{err}");
        }
        assert!(!path.exists());
    }
}
