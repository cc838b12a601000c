//! Which grid cells each particle overlaps, and the share of its volume in each.

use super::CHUNK;
use dem::Particles;
use gas::{CellField, Grid};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Which cells a particle overlaps along each axis, and the share of its volume in each: worked
/// out from the particle's centre whenever asked. Storing them costs more than computing them
/// (60 bytes a particle, written once and read twice per gas step, where the arithmetic is a few
/// segment volumes), so only the particles' order by z-layer is kept. Scratch of one gas step,
/// not part of a checkpoint.
#[derive(Debug, Default)]
pub(super) struct Footprint {
    /// Most cells a particle spans along one axis.
    pub(super) span: usize,
    /// The grid: its low corner, cell widths and their inverses, cells per axis.
    min: [f64; 3],
    dx: [f64; 3],
    inv_dx: [f64; 3],
    n: [usize; 3],
    /// First z-layer of each particle.
    first_z: Vec<u32>,
    /// Particles by the z-layer of their first cell, in slot order within a layer:
    /// `by_layer[layer_start[k]..layer_start[k + 1]]`. Lets runs of `span` layers be summed in
    /// parallel, each in a fixed order.
    layer_start: Vec<u32>,
    pub(super) by_layer: Vec<u32>,
    /// Per particle chunk and layer: the count, then the next free place while sorting.
    chunk_counts: Vec<u32>,
}

/// Fraction of a sphere of radius r below the plane at height h over its centre, h ∈ [−r, r]:
/// the spherical segment π(r+h)²(2r−h)/3 over 4πr³/3 (the volume of a spherical cap, e.g.
/// Bronshtein & Semendyayev §3.3.4). Clamped outside [−r, r].
pub fn segment_fraction(h: f64, r: f64) -> f64 {
    let h = h.clamp(-r, r);
    (r + h) * (r + h) * (2.0 * r - h) / (4.0 * r * r * r)
}

impl Footprint {
    /// Takes the grid and sorts the particles by the z-layer of their first cell. The shares
    /// along each axis are the exact fraction of the sphere between the cell's planes
    /// ([`segment_fraction`]); the outermost cells take what lies beyond the box, so the shares
    /// sum to 1 to round-off.
    pub(super) fn compute(&mut self, grid: &Grid, p: &Particles) {
        let n = p.len();
        self.place(grid, p.max_radius());
        let mut first_z = std::mem::take(&mut self.first_z);
        first_z.resize(n, 0);
        let this = &*self;
        first_z
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, f) in out.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    *f = this.range(2, p.pos[i].z, p.radius[i]).0 as u32;
                }
            });
        self.first_z = first_z;
        // Counting sort by first z-layer (stable), in parallel by chunks of particles: each
        // chunk counts its particles per layer, and places them from its own offsets, which
        // follow from the counts of the layers below and of the chunks before it.
        let layers = grid.n[2];
        let chunks = n.div_ceil(CHUNK);
        let mut counts = std::mem::take(&mut self.chunk_counts);
        counts.clear();
        counts.resize(chunks * layers, 0);
        counts
            .par_chunks_mut(layers)
            .zip(self.first_z.par_chunks(CHUNK))
            .for_each(|(count, first)| {
                for &f in first {
                    count[f as usize] += 1;
                }
            });
        self.layer_start.clear();
        self.layer_start.resize(layers + 1, 0);
        let mut next = 0;
        for k in 0..layers {
            self.layer_start[k] = next;
            for c in 0..chunks {
                let m = counts[c * layers + k];
                counts[c * layers + k] = next;
                next += m;
            }
        }
        self.layer_start[layers] = next;
        self.by_layer.clear();
        self.by_layer.resize(n, 0);
        let slots = SlotWriter::new(&mut self.by_layer);
        counts
            .par_chunks_mut(layers)
            .zip(self.first_z.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(c, (offset, first))| {
                for (k, &f) in first.iter().enumerate() {
                    let slot = &mut offset[f as usize];
                    slots.set(*slot as usize, (c * CHUNK + k) as u32);
                    *slot += 1;
                }
            });
        self.chunk_counts = counts;
    }

    /// Takes the grid, for spheres of radius up to `rmax`.
    pub(super) fn place(&mut self, grid: &Grid, rmax: f64) {
        self.span = (0..3)
            .map(|a| ((2.0 * rmax / grid.dx[a]).ceil() as usize + 1).min(grid.n[a]))
            .max()
            .unwrap_or(1)
            .max(1);
        self.min = grid.min;
        self.dx = grid.dx;
        self.inv_dx = grid.dx.map(|d| 1.0 / d);
        self.n = grid.n;
    }

    /// First and last cell along axis `a` of a sphere at `x` of radius `r` (at most `span`).
    #[inline]
    pub(super) fn range(&self, a: usize, x: f64, r: f64) -> (usize, usize) {
        // Truncation is the floor here: below the box the index clamps to 0 anyway (and `as`
        // saturates), and it avoids a libm call per axis; to i64, as a single conversion.
        let last = self.n[a] as i64 - 1;
        let cell = |y: f64| (((y - self.min[a]) * self.inv_dx[a]) as i64).clamp(0, last) as usize;
        let c0 = cell(x - r);
        (c0, cell(x + r).min(c0 + self.span - 1))
    }

    /// Fraction of the sphere below the upper plane of cell `m` of its `range` along axis `a`
    /// (all of it for the last cell).
    #[inline]
    pub(super) fn below_top(
        &self,
        a: usize,
        m: usize,
        range: (usize, usize),
        x: f64,
        r: f64,
    ) -> f64 {
        if m == range.1 {
            1.0
        } else {
            segment_fraction(self.min[a] + (m + 1) as f64 * self.dx[a] - x, r)
        }
    }

    /// Calls `f(cell, share)` for the cells of `range` along axis `a` in order, each share the
    /// volume below the cell's upper plane less that below the previous cell's. The fraction
    /// below is held within [previous, 1]: where a sphere's edge touches a plane, rounding can
    /// put [`segment_fraction`] a hair above 1, and the cell beyond would get a negative share,
    /// a negative solid volume in a cell the sphere only touches (and, in an empty cell, a
    /// negative drag the gas solver refuses).
    #[inline]
    pub(super) fn for_each_share(
        &self,
        a: usize,
        range: (usize, usize),
        x: f64,
        r: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let mut below = 0.0;
        for cc in range.0..=range.1 {
            let top = self.below_top(a, cc, range, x, r).clamp(below, 1.0);
            f(cc, top - below);
            below = top;
        }
    }

    /// Calls `f(cell, volume share)` for every cell particle i overlaps, V_{i,c} = V_p·s_x·s_y·s_z.
    #[inline]
    pub(super) fn for_each_cell(
        &self,
        p: &Particles,
        i: usize,
        volume: f64,
        f: impl FnMut(usize, f64),
    ) {
        self.for_each_cell_of(p.pos[i], p.radius[i], volume, f);
    }

    /// [`Footprint::for_each_cell`] of a sphere at `x` of radius `r` (at most the radius the
    /// footprint was placed for).
    #[inline]
    pub(super) fn for_each_cell_of(
        &self,
        x: glam::DVec3,
        r: f64,
        volume: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let layer = self.n[0] * self.n[1];
        let (rx, ry) = (self.range(0, x.x, r), self.range(1, x.y, r));
        self.for_each_share(2, self.range(2, x.z, r), x.z, r, |kz, sz| {
            let wz = volume * sz;
            self.for_each_share(1, ry, x.y, r, |cy, sy| {
                let (wy, row) = (wz * sy, layer * kz + self.n[0] * cy);
                self.for_each_share(0, rx, x.x, r, |cx, sx| f(row + cx, wy * sx));
            });
        });
    }

    /// Particles whose first cell is in z-layer `kz`, in slot order. Their footprints lie in
    /// layers `kz..kz + span`.
    pub(super) fn starting_in_layer(&self, kz: usize) -> &[u32] {
        &self.by_layer[self.layer_start[kz] as usize..self.layer_start[kz + 1] as usize]
    }
}

/// `by_layer`, written by the particle chunks of the sort at once: each writes the places that
/// its offsets reserved for it, so no two write the same entry. Relaxed atomics make that a
/// matter of correct numbers, not of memory safety; on x86-64 they are plain stores.
pub(super) struct SlotWriter<'a>(&'a [AtomicU32]);

impl<'a> SlotWriter<'a> {
    pub(super) fn new(slots: &'a mut [u32]) -> Self {
        const {
            assert!(std::mem::size_of::<u32>() == std::mem::size_of::<AtomicU32>());
            assert!(std::mem::align_of::<u32>() == std::mem::align_of::<AtomicU32>());
        }
        // SAFETY: same size and alignment (checked above), every bit pattern is valid for both,
        // and the exclusive borrow of `slots` is held for the lifetime of the atomic view.
        SlotWriter(unsafe { &*(slots as *mut [u32] as *const [AtomicU32]) })
    }

    #[inline]
    pub(super) fn set(&self, i: usize, v: u32) {
        self.0[i].store(v, Ordering::Relaxed);
    }
}

/// Flat index helpers over a field of `shape` entries, x fastest.
#[inline]
pub(super) fn flat(shape: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    i + shape[0] * (j + shape[1] * k)
}

pub(super) fn face_shape(n: [usize; 3], a: usize) -> [usize; 3] {
    std::array::from_fn(|b| n[b] + usize::from(b == a))
}

/// ε on face `q` (physical face index along axis `a`) as the gas solver takes it: the mean of
/// the two cells, or the one cell's value on a boundary face.
pub(super) fn face_mean(eps: &CellField, n: [usize; 3], a: usize, q: [usize; 3]) -> f64 {
    let mut lo = q;
    match q[a] {
        0 => eps.get(q[0], q[1], q[2]),
        m if m == n[a] => {
            lo[a] -= 1;
            eps.get(lo[0], lo[1], lo[2])
        }
        _ => {
            lo[a] -= 1;
            0.5 * (eps.get(q[0], q[1], q[2]) + eps.get(lo[0], lo[1], lo[2]))
        }
    }
}

pub(super) fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}
