//! The solid of fixed beds and the voidage of a settled bed, per cell.

use super::footprint::{flat, sphere_volume, Footprint};
use super::{Coupling, FixedBed};
use dem::Particles;
use gas::Grid;
use glam::DVec3;

/// Solid volume of the fixed beds in each cell, (1 − ε_fix) times the cell's overlap with each.
pub(super) fn fixed_solid(grid: &Grid, beds: &[FixedBed]) -> Vec<f64> {
    let n = grid.n;
    let mut out = vec![0.0; grid.num_cells()];
    for bed in beds {
        // Overlap of cell m along axis a with the bed.
        let overlap = |a: usize, m: usize| {
            let lo = grid.min[a] + m as f64 * grid.dx[a];
            ((lo + grid.dx[a]).min(bed.max[a]) - lo.max(bed.min[a])).max(0.0)
        };
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let v = overlap(0, i) * overlap(1, j) * overlap(2, k);
                    out[flat(n, i, j, k)] += (1.0 - bed.voidage) * v;
                }
            }
        }
    }
    out
}

/// The mean voidage of the initial bed, for `voidage = "initial"`: the mean ε = 1 − S/V_cell
/// (the particles' solid volume by [`segment_fraction`](super::segment_fraction), unsmoothed and unclamped) over the gas
/// cells lying wholly inside the particles' box `[lo, hi]` and wholly below the top of the
/// highest particle. `None` if no cell qualifies (a bed less than a cell deep).
pub fn initial_bed_voidage(grid: &Grid, p: &Particles, lo: DVec3, hi: DVec3) -> Option<f64> {
    let n = grid.n;
    let mut foot = Footprint::default();
    foot.compute(grid, p);
    let mut solid = vec![0.0; grid.num_cells()];
    for i in 0..p.len() {
        foot.for_each_cell(p, i, sphere_volume(p.radius[i]), |c, w| solid[c] += w);
    }
    let top = (0..p.len())
        .map(|i| p.pos[i].z + p.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = DVec3::new(hi.x, hi.y, hi.z.min(top));
    // Small slack, so that a cell whose face is the box's face (to round-off) counts as inside.
    let within = |a: usize, m: usize| {
        let (c0, c1) = (
            grid.min[a] + m as f64 * grid.dx[a],
            grid.min[a] + (m + 1) as f64 * grid.dx[a],
        );
        let slack = 1e-9 * grid.dx[a];
        c0 >= lo[a] - slack && c1 <= hi[a] + slack
    };
    let (mut sum, mut count) = (0.0, 0usize);
    for k in (0..n[2]).filter(|&k| within(2, k)) {
        for j in (0..n[1]).filter(|&j| within(1, j)) {
            for i in (0..n[0]).filter(|&i| within(0, i)) {
                sum += 1.0 - solid[flat(n, i, j, k)] / grid.cell_volume();
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// Conservative smoothing of a cell field: passes of the (¼, ½, ¼) filter along each axis with
/// more than one cell, each of variance Δx²/2, as many as give the standard deviation `sigma`;
/// a wall reflects what would leave, so the sum is unchanged. Along y and z the filter runs over
/// whole rows or planes at once; along x the field is first turned so that x varies slowest, the
/// same arithmetic on every cell, in `work` (grown as needed, kept by the caller between calls).
pub(super) fn smooth(
    field: &mut [f64],
    n: [usize; 3],
    grid: &Grid,
    sigma: f64,
    work: &mut Vec<f64>,
) {
    if sigma <= 0.0 {
        return;
    }
    let cells = field.len();
    for a in 0..3 {
        let passes = (2.0 * sigma * sigma / (grid.dx[a] * grid.dx[a])).round() as usize;
        if n[a] < 2 || passes == 0 {
            continue;
        }
        let inner = [1, n[0], n[0] * n[1]][a];
        if a == 0 {
            let rest = cells / n[0];
            grow(work, cells + rest);
            let (turned, left) = work.split_at_mut(cells);
            transpose(field, turned, rest, n[0]);
            filter_layers(turned, n[0], rest, passes, &mut left[..rest]);
            transpose(turned, field, n[0], rest);
        } else {
            grow(work, inner);
            for block in field.chunks_exact_mut(inner * n[a]) {
                filter_layers(block, n[a], inner, passes, &mut work[..inner]);
            }
        }
    }
}

/// Makes `work` at least `len` long; it never shrinks, so a kept scratch is zeroed only once.
fn grow(work: &mut Vec<f64>, len: usize) {
    if work.len() < len {
        work.resize(len, 0.0);
    }
}

/// `to[c · rows + r] = from[r · cols + c]`: a rows × cols array stored by rows, stored by columns.
fn transpose(from: &[f64], to: &mut [f64], rows: usize, cols: usize) {
    for (r, row) in from.chunks_exact(cols).enumerate() {
        for (c, &x) in row.iter().enumerate() {
            to[c * rows + r] = x;
        }
    }
}

/// `passes` of the reflecting (¼, ½, ¼) filter along the middle index of `block`, `layers` layers
/// of `inner` values each, every line across the layers at once; `left` holds the old values of
/// the layer before, `inner` long.
fn filter_layers(block: &mut [f64], layers: usize, inner: usize, passes: usize, left: &mut [f64]) {
    for _ in 0..passes {
        left.copy_from_slice(&block[..inner]);
        for m in 0..layers {
            let (head, tail) = block.split_at_mut((m + 1) * inner);
            let here = &mut head[m * inner..];
            if m + 1 < layers {
                let right = &tail[..inner];
                for ((h, l), &r) in here.iter_mut().zip(left.iter_mut()).zip(right) {
                    let old = *h;
                    *h = 0.25 * *l + 0.5 * old + 0.25 * r;
                    *l = old;
                }
            } else {
                for (h, &l) in here.iter_mut().zip(left.iter()) {
                    let old = *h;
                    *h = 0.25 * l + 0.5 * old + 0.25 * old;
                }
            }
        }
    }
}

impl Coupling {
    /// The voidage of each fixed bed, as used now.
    pub fn fixed_bed_voidage(&self) -> Vec<f64> {
        self.beds.iter().map(|b| b.voidage).collect()
    }

    /// Gives the `"initial"` fixed beds the settled bed's voidage once the blast is due (at the
    /// end of the sub-cycle that reaches it, time `t`). The last step's ε moves with them, so the
    /// change is no ∂ε/∂t for the gas. A bed less than a cell deep keeps the provisional value,
    /// which `raceway check` showed.
    pub(super) fn resolve_initial_voidage(&mut self, p: &Particles, t: f64) {
        let Some(pending) = self.pending.as_ref() else {
            return;
        };
        if t < pending.at {
            return;
        }
        let grid = self.gas.grid().clone();
        if let Some(v) = initial_bed_voidage(&grid, p, pending.lo, pending.hi) {
            for &b in &pending.beds {
                self.beds[b].voidage = v;
            }
            let fixed = fixed_solid(&grid, &self.beds);
            let scratch = &mut self.sums.scratch;
            self.eps_old.copy_to_slice(scratch);
            for ((e, new), old) in scratch.iter_mut().zip(&fixed).zip(&self.fixed) {
                *e = (*e - (new - old) / grid.cell_volume()).clamp(self.params.min_voidage, 1.0);
            }
            self.eps_old.copy_from_slice(scratch);
            self.fixed = fixed;
        }
        self.pending = None;
    }
}
