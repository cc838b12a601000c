//! The cell list that a Verlet list is built from: particles binned into cells of at least one
//! interaction range, so that every pair within range lies in neighbouring cells.

use glam::DVec3;

/// A uniform grid of cells, each at least one interaction range wide.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct CellGrid {
    origin: DVec3,
    inv_size: DVec3,
    dims: [usize; 3],
    /// `start[c]..start[c+1]` indexes `items` for cell `c`.
    start: Vec<u32>,
    /// Particle slots sorted by cell (stable in slot order).
    items: Vec<u32>,
    cell_of: Vec<u32>,
    /// Next free slot per cell while filling `items`, kept to avoid an allocation per build.
    fill: Vec<u32>,
}

impl CellGrid {
    /// Bins `pos` into cells of at least `range` over the box [lo, hi]. Positions outside are
    /// clamped into the edge cells, which keeps every pair within `range` in adjacent cells.
    ///
    /// Cells grow beyond `range` where a box is large for its particles (a few small spheres in
    /// a tall column), so that the grid never has many more cells than particles: binning and
    /// searching then cost O(N), not O(volume).
    pub fn bin(&mut self, pos: &[DVec3], lo: DVec3, hi: DVec3, range: f64) {
        let max_cells = (8.0 * pos.len() as f64).clamp(4096.0, (1u64 << 24) as f64);
        let extent = (hi - lo).max(DVec3::splat(range));
        let mut size = range;
        loop {
            let n = (extent / size).floor().max(DVec3::ONE);
            if n.x * n.y * n.z <= max_cells {
                self.dims = [n.x as usize, n.y as usize, n.z as usize];
                self.inv_size = n / extent;
                break;
            }
            size *= 1.5;
        }
        self.origin = lo;
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(pos.iter().map(|&p| self.cell_index(p)));
        self.cell_of = cell_of;
        super::bucket(
            &self.cell_of,
            ncell,
            &mut self.start,
            &mut self.items,
            &mut self.fill,
        );
    }

    /// The box binned over.
    pub(super) fn bounds(&self) -> (DVec3, DVec3) {
        let n = DVec3::new(
            self.dims[0] as f64,
            self.dims[1] as f64,
            self.dims[2] as f64,
        );
        (self.origin, self.origin + n / self.inv_size)
    }

    /// Cells each way that hold every point within `reach` of a point's cell.
    pub(super) fn cells_within(&self, reach: f64) -> [usize; 3] {
        let m = (reach * self.inv_size).ceil().max(DVec3::ONE);
        [m.x as usize, m.y as usize, m.z as usize]
    }

    pub(super) fn coords(&self, p: DVec3) -> [usize; 3] {
        let f = (p - self.origin) * self.inv_size;
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        [
            clamp(f.x, self.dims[0]),
            clamp(f.y, self.dims[1]),
            clamp(f.z, self.dims[2]),
        ]
    }

    pub(super) fn cell_index(&self, p: DVec3) -> u32 {
        let [x, y, z] = self.coords(p);
        (x + self.dims[0] * (y + self.dims[1] * z)) as u32
    }

    /// Slots in cell order: a permutation that puts spatial neighbours next to each other in memory.
    pub fn order(&self) -> &[u32] {
        &self.items
    }

    /// Calls `f(j)` for every slot in the 27 cells around `p`.
    #[inline]
    pub(super) fn for_each_near(&self, p: DVec3, f: impl FnMut(usize)) {
        self.for_each_within(p, [1; 3], f);
    }

    /// Calls `f(j)` for every slot within `m[a]` cells of `p`'s cell along each axis a.
    #[inline]
    pub(super) fn for_each_within(&self, p: DVec3, m: [usize; 3], mut f: impl FnMut(usize)) {
        let c = self.coords(p);
        let lo = |a: usize| c[a].saturating_sub(m[a]);
        let hi = |a: usize| (c[a] + m[a]).min(self.dims[a] - 1);
        for z in lo(2)..=hi(2) {
            for y in lo(1)..=hi(1) {
                let row = self.dims[0] * (y + self.dims[1] * z);
                let a = self.start[row + lo(0)] as usize;
                let b = self.start[row + hi(0) + 1] as usize;
                for &j in &self.items[a..b] {
                    f(j as usize);
                }
            }
        }
    }
}
