//! The uniform box grid and fields that carry their staggered location in their type.
//!
//! Every field is stored with one layer of ghost entries around the physical ones, so that the
//! stencils of the solver never branch on the boundary. Public accessors take *physical* indices:
//! cells `0..n`, faces `0..=n` along the face's own axis (face `i` lies at `min + i·dx`, between
//! cells `i−1` and `i`).

use std::marker::PhantomData;
use std::ops::Range;

use crate::GasError;

/// A uniform, axis-aligned box grid of `n[0] × n[1] × n[2]` cells.
///
/// One cell across an axis is allowed (a thin slot such as `[30, 1, 60]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    /// Cells along x, y, z.
    pub n: [usize; 3],
    /// Lower corner of the box, m.
    pub min: [f64; 3],
    /// Upper corner of the box, m.
    pub max: [f64; 3],
    /// Cell size along each axis, m: `(max − min)/n`.
    pub dx: [f64; 3],
}

impl Grid {
    /// A grid of `n` cells over the box `[min, max]`.
    pub fn new(n: [usize; 3], min: [f64; 3], max: [f64; 3]) -> Result<Self, GasError> {
        let mut dx = [0.0; 3];
        for a in 0..3 {
            if n[a] == 0 {
                return Err(GasError::Grid(format!("axis {a} has no cells")));
            }
            if !(min[a].is_finite() && max[a].is_finite() && max[a] > min[a]) {
                return Err(GasError::Grid(format!(
                    "axis {a}: box [{}, {}] is empty or not finite",
                    min[a], max[a]
                )));
            }
            dx[a] = (max[a] - min[a]) / n[a] as f64;
        }
        Ok(Grid { n, min, max, dx })
    }

    /// Checks a grid built by hand (its fields are public).
    pub fn validate(&self) -> Result<(), GasError> {
        let g = Grid::new(self.n, self.min, self.max)?;
        for a in 0..3 {
            if (g.dx[a] - self.dx[a]).abs() > 1e-9 * g.dx[a] {
                return Err(GasError::Grid(format!(
                    "axis {a}: dx = {} but (max − min)/n = {}",
                    self.dx[a], g.dx[a]
                )));
            }
        }
        Ok(())
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Volume of one cell, m³.
    pub fn cell_volume(&self) -> f64 {
        self.dx[0] * self.dx[1] * self.dx[2]
    }

    /// Area of one cell face normal to `axis`, m².
    pub fn face_area(&self, axis: usize) -> f64 {
        let (b, c) = other_axes(axis);
        self.dx[b] * self.dx[c]
    }

    /// The smallest cell size, m.
    pub fn dx_min(&self) -> f64 {
        self.dx[0].min(self.dx[1]).min(self.dx[2])
    }

    /// Centre of cell `(i, j, k)`, m.
    pub fn cell_centre(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let c = [i, j, k];
        std::array::from_fn(|a| self.min[a] + (c[a] as f64 + 0.5) * self.dx[a])
    }

    /// The cell that contains `point`; points outside the box give the nearest cell.
    pub fn cell_containing(&self, point: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|a| {
            let s = ((point[a] - self.min[a]) / self.dx[a]).floor();
            if s.is_nan() || s < 0.0 {
                0
            } else {
                (s as usize).min(self.n[a] - 1)
            }
        })
    }
}

/// The two axes other than `axis`, in increasing order.
pub(crate) fn other_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// Where the values of a field live: cell centres or the faces normal to one axis.
pub trait Location: Copy + Send + Sync + 'static {
    /// One extra entry along the face's own axis (n + 1 faces for n cells).
    const STAGGER: [usize; 3];
}

/// Marker: cell centres (pressure, void fraction).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Cell;
/// Marker: faces normal to x (the u velocity).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct X;
/// Marker: faces normal to y (the v velocity).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Y;
/// Marker: faces normal to z (the w velocity).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Z;

impl Location for Cell {
    const STAGGER: [usize; 3] = [0, 0, 0];
}
impl Location for X {
    const STAGGER: [usize; 3] = [1, 0, 0];
}
impl Location for Y {
    const STAGGER: [usize; 3] = [0, 1, 0];
}
impl Location for Z {
    const STAGGER: [usize; 3] = [0, 0, 1];
}

/// Untyped storage shared by all fields: padded dimensions and data, x fastest.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Raw {
    /// Padded dimensions: physical entries plus one ghost layer on each side.
    pub dims: [usize; 3],
    /// Strides of the three axes in `data`.
    pub st: [usize; 3],
    pub data: Vec<f64>,
}

impl Raw {
    fn new(n: [usize; 3], stagger: [usize; 3], value: f64) -> Self {
        let dims: [usize; 3] = std::array::from_fn(|a| n[a] + stagger[a] + 2);
        let st = [1, dims[0], dims[0] * dims[1]];
        Raw {
            dims,
            st,
            data: vec![value; dims[0] * dims[1] * dims[2]],
        }
    }

    /// Index of padded position `p`.
    #[inline]
    pub fn idx(&self, p: [usize; 3]) -> usize {
        p[0] + self.st[1] * p[1] + self.st[2] * p[2]
    }

    #[inline]
    pub fn at(&self, p: [usize; 3]) -> f64 {
        self.data[self.idx(p)]
    }

    #[inline]
    pub fn set(&mut self, p: [usize; 3], v: f64) {
        let i = self.idx(p);
        self.data[i] = v;
    }

    /// The contiguous index ranges that make up padded plane `plane` normal to `b`: single
    /// entries for b = 0, x-rows for b = 1, one block for b = 2.
    pub fn plane_ranges(&self, b: usize, plane: usize) -> impl Iterator<Item = Range<usize>> {
        let (d, st) = (self.dims, self.st);
        let (len, outer, inner, so, si) = match b {
            0 => (1, d[2], d[1], st[2], st[1]),
            1 => (d[0], d[2], 1, st[2], 0),
            _ => (d[0] * d[1], 1, 1, 0, 0),
        };
        let base = plane * st[b];
        (0..outer).flat_map(move |o| {
            (0..inner).map(move |i| {
                let s = base + o * so + i * si;
                s..s + len
            })
        })
    }

    /// The physical entries as x-rows, for a field of `shape` physical entries per axis.
    pub fn rows(&self, shape: [usize; 3]) -> impl Iterator<Item = &[f64]> {
        (1..=shape[2]).flat_map(move |k| {
            (1..=shape[1]).map(move |j| {
                let s = self.idx([1, j, k]);
                &self.data[s..s + shape[0]]
            })
        })
    }
}

/// A scalar field on the grid at location `L` ([`Cell`], [`X`], [`Y`] or [`Z`]).
///
/// The location is part of the type, so a cell-centred field cannot be passed where a face field
/// is expected.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Field<L: Location> {
    n: [usize; 3],
    pub(crate) raw: Raw,
    _loc: PhantomData<L>,
}

/// A field at cell centres (p, ε).
pub type CellField = Field<Cell>;
/// A field on the faces normal to axis `A` (`FaceField<X>` holds u).
pub type FaceField<A> = Field<A>;

impl<L: Location> Field<L> {
    /// A field of zeros (ghosts included).
    pub fn zeros(grid: &Grid) -> Self {
        Self::filled(grid, 0.0)
    }

    /// A field holding `value` everywhere (ghosts included).
    pub fn filled(grid: &Grid, value: f64) -> Self {
        Field {
            n: grid.n,
            raw: Raw::new(grid.n, L::STAGGER, value),
            _loc: PhantomData,
        }
    }

    /// A field whose physical entries are `f(i, j, k)`; ghosts are zero.
    pub fn from_fn(grid: &Grid, mut f: impl FnMut(usize, usize, usize) -> f64) -> Self {
        let mut field = Self::zeros(grid);
        let s = field.shape();
        for k in 0..s[2] {
            for j in 0..s[1] {
                for i in 0..s[0] {
                    field.set(i, j, k, f(i, j, k));
                }
            }
        }
        field
    }

    /// Number of physical entries along each axis (n, or n + 1 along a face field's own axis).
    pub fn shape(&self) -> [usize; 3] {
        std::array::from_fn(|a| self.n[a] + L::STAGGER[a])
    }

    /// The cell counts of the grid this field was made for.
    pub fn grid_cells(&self) -> [usize; 3] {
        self.n
    }

    /// Whether this field is laid out for `grid`, as [`Field::zeros`] would make it (a field read
    /// back from a file may not be).
    pub fn fits(&self, grid: &Grid) -> bool {
        let want = Raw::new(grid.n, L::STAGGER, 0.0);
        self.n == grid.n
            && self.raw.dims == want.dims
            && self.raw.st == want.st
            && self.raw.data.len() == want.data.len()
    }

    #[inline]
    fn padded(&self, i: usize, j: usize, k: usize) -> [usize; 3] {
        let s = self.shape();
        assert!(
            i < s[0] && j < s[1] && k < s[2],
            "index ({i}, {j}, {k}) outside field of shape {s:?}"
        );
        [i + 1, j + 1, k + 1]
    }

    /// The value at physical index `(i, j, k)`.
    ///
    /// # Panics
    /// If the index is outside [`shape`](Self::shape).
    #[inline]
    pub fn get(&self, i: usize, j: usize, k: usize) -> f64 {
        self.raw.at(self.padded(i, j, k))
    }

    /// Sets the value at physical index `(i, j, k)`.
    ///
    /// # Panics
    /// If the index is outside [`shape`](Self::shape).
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, k: usize, value: f64) {
        let p = self.padded(i, j, k);
        self.raw.set(p, value);
    }

    /// Sets every entry, ghosts included, to a + s(b − a): the linear interpolation from `a`
    /// (s = 0) to `b` (s = 1). Exactly `a` at s = 0.
    ///
    /// # Panics
    /// If `a` or `b` is for another grid.
    pub fn lerp(&mut self, a: &Self, b: &Self, s: f64) {
        assert!(
            a.n == self.n && b.n == self.n,
            "lerp between fields of other grids"
        );
        for ((x, a), b) in self.raw.data.iter_mut().zip(&a.raw.data).zip(&b.raw.data) {
            *x = a + s * (b - a);
        }
    }

    /// Sets every entry, ghosts included.
    pub fn fill(&mut self, value: f64) {
        self.raw.data.iter_mut().for_each(|x| *x = value);
    }

    /// Physical values in storage order (x fastest, then y, then z).
    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.raw.rows(self.shape()).flatten().copied()
    }

    /// Copies the physical values, x fastest, into `out` (a flat array of `shape` entries):
    /// how callers outside the crate read a field without per-entry bounds checks.
    ///
    /// # Panics
    /// If `out` does not have one entry per physical value.
    pub fn copy_to_slice(&self, out: &mut [f64]) {
        let s = self.shape();
        assert_eq!(
            out.len(),
            s[0] * s[1] * s[2],
            "one entry per physical value"
        );
        for (dst, row) in out.chunks_exact_mut(s[0]).zip(self.raw.rows(s)) {
            dst.copy_from_slice(row);
        }
    }

    /// Sets the physical values from a flat array, x fastest (the inverse of
    /// [`copy_to_slice`](Self::copy_to_slice)); ghosts are left as they are.
    ///
    /// # Panics
    /// If `values` does not have one entry per physical value.
    pub fn copy_from_slice(&mut self, values: &[f64]) {
        let s = self.shape();
        assert_eq!(
            values.len(),
            s[0] * s[1] * s[2],
            "one entry per physical value"
        );
        for (k, plane) in values.chunks_exact(s[0] * s[1]).enumerate() {
            for (j, row) in plane.chunks_exact(s[0]).enumerate() {
                let start = self.raw.idx([1, j + 1, k + 1]);
                self.raw.data[start..start + s[0]].copy_from_slice(row);
            }
        }
    }
}

/// One field per face orientation: a face-centred vector quantity (velocity, drag rate, solid
/// velocity).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaceFields {
    /// On faces normal to x.
    pub x: FaceField<X>,
    /// On faces normal to y.
    pub y: FaceField<Y>,
    /// On faces normal to z.
    pub z: FaceField<Z>,
}

impl FaceFields {
    /// Whether all three are laid out for `grid` ([`Field::fits`]).
    pub fn fits(&self, grid: &Grid) -> bool {
        self.x.fits(grid) && self.y.fits(grid) && self.z.fits(grid)
    }

    /// All three fields zero.
    pub fn zeros(grid: &Grid) -> Self {
        Self::filled(grid, 0.0)
    }

    /// All three fields holding `value`.
    pub fn filled(grid: &Grid, value: f64) -> Self {
        FaceFields {
            x: Field::filled(grid, value),
            y: Field::filled(grid, value),
            z: Field::filled(grid, value),
        }
    }

    /// [`Field::copy_to_slice`] of the component normal to `axis`.
    pub fn copy_to_face_slice(&self, axis: usize, out: &mut [f64]) {
        match axis {
            0 => self.x.copy_to_slice(out),
            1 => self.y.copy_to_slice(out),
            _ => self.z.copy_to_slice(out),
        }
    }

    /// [`Field::copy_from_slice`] of the component normal to `axis`.
    pub fn set_axis_from_slice(&mut self, axis: usize, values: &[f64]) {
        match axis {
            0 => self.x.copy_from_slice(values),
            1 => self.y.copy_from_slice(values),
            _ => self.z.copy_from_slice(values),
        }
    }

    pub(crate) fn raw(&self, axis: usize) -> &Raw {
        match axis {
            0 => &self.x.raw,
            1 => &self.y.raw,
            _ => &self.z.raw,
        }
    }

    pub(crate) fn raw_mut(&mut self, axis: usize) -> &mut Raw {
        match axis {
            0 => &mut self.x.raw,
            1 => &mut self.y.raw,
            _ => &mut self.z.raw,
        }
    }

    pub(crate) fn raws(&self) -> [&Raw; 3] {
        [&self.x.raw, &self.y.raw, &self.z.raw]
    }

    pub(crate) fn grid_cells(&self) -> [usize; 3] {
        self.x.grid_cells()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interpolation is exactly `a` at s = 0, the mean at ½ (ghosts included), and refuses a
    /// field of another grid.
    #[test]
    fn lerp_between_two_fields() {
        let g = Grid::new([2, 1, 3], [0.0; 3], [1.0; 3]).unwrap();
        let a = CellField::from_fn(&g, |i, _, k| 0.1 + 0.3 * i as f64 + 0.07 * k as f64);
        let b = CellField::filled(&g, 0.9);
        let mut x = CellField::zeros(&g);
        x.lerp(&a, &b, 0.0);
        assert_eq!(x, a);
        x.lerp(&a, &b, 0.5);
        assert_eq!(x.get(1, 0, 2), 0.5 * (0.1 + 0.3 + 0.14 + 0.9));
        assert_eq!(x.raw.data[0], 0.45, "the ghost between 0 and 0.9");
        let other = CellField::zeros(&Grid::new([2, 1, 2], [0.0; 3], [1.0; 3]).unwrap());
        let refused = std::panic::catch_unwind(move || x.lerp(&a, &other, 0.5));
        assert!(refused.is_err());
    }

    #[test]
    fn shapes_and_indices() {
        let g = Grid::new([3, 1, 2], [0.0; 3], [0.3, 0.1, 0.4]).unwrap();
        for (d, e) in g.dx.iter().zip([0.1, 0.1, 0.2]) {
            assert!((d - e).abs() < 1e-15);
        }
        let c = CellField::zeros(&g);
        assert_eq!(c.shape(), [3, 1, 2]);
        let mut u = FaceField::<X>::zeros(&g);
        assert_eq!(u.shape(), [4, 1, 2]);
        u.set(3, 0, 1, 2.5);
        assert_eq!(u.get(3, 0, 1), 2.5);
        assert_eq!(FaceField::<Z>::zeros(&g).shape(), [3, 1, 3]);
        let f = CellField::from_fn(&g, |i, j, k| (i + 10 * j + 100 * k) as f64);
        let v: Vec<f64> = f.values().collect();
        assert_eq!(v, vec![0.0, 1.0, 2.0, 100.0, 101.0, 102.0]);
    }

    #[test]
    #[should_panic(expected = "outside field")]
    fn out_of_range_panics() {
        let g = Grid::new([2, 2, 2], [0.0; 3], [1.0; 3]).unwrap();
        CellField::zeros(&g).get(2, 0, 0);
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(Grid::new([0, 1, 1], [0.0; 3], [1.0; 3]).is_err());
        assert!(Grid::new([1, 1, 1], [0.0; 3], [1.0, 0.0, 1.0]).is_err());
        let mut g = Grid::new([2, 2, 2], [0.0; 3], [1.0; 3]).unwrap();
        g.dx[1] = 0.3;
        assert!(g.validate().is_err());
    }

    #[test]
    fn cell_lookup_clamps() {
        let g = Grid::new([4, 1, 2], [0.0; 3], [0.4, 0.1, 0.2]).unwrap();
        assert_eq!(g.cell_containing([0.15, 0.05, 0.15]), [1, 0, 1]);
        assert_eq!(g.cell_containing([-1.0, 5.0, 0.2]), [0, 0, 1]);
        let c = g.cell_centre(1, 0, 1);
        for (x, e) in c.iter().zip([0.15, 0.05, 0.15]) {
            assert!((x - e).abs() < 1e-15);
        }
    }
}
