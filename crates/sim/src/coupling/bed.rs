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
/// a wall reflects what would leave, so the sum is unchanged.
pub(super) fn smooth(field: &mut [f64], n: [usize; 3], grid: &Grid, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    for a in 0..3 {
        if n[a] < 2 {
            continue;
        }
        let passes = (2.0 * sigma * sigma / (grid.dx[a] * grid.dx[a])).round() as usize;
        let stride = [1, n[0], n[0] * n[1]][a];
        // Every line along a: its first cell is where the a-index is 0.
        let starts = (0..field.len()).filter(|s| (s / stride).is_multiple_of(n[a]));
        for start in starts {
            let at = |m: usize| start + m * stride;
            for _ in 0..passes {
                // In place, holding the old value of the cell before.
                let mut left = field[at(0)];
                for m in 0..n[a] {
                    let here = field[at(m)];
                    let right = if m + 1 < n[a] { field[at(m + 1)] } else { here };
                    field[at(m)] = 0.25 * left + 0.5 * here + 0.25 * right;
                    left = here;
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
