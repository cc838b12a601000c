//! The raceway: the cavity the blast opens in front of a tuyere, found in the void fraction, its
//! size, and the descent of the burden above it (the paper's "stoppage of burden descent").
//!
//! Pure functions of the void-fraction field, the grid, the opening and the particles; the
//! definitions and defaults are in docs/physics.md ("Raceway detection").

use dem::Particles;
use gas::{BoundaryConditions, BoxFace, CellField, Grid, Tuyere};

/// Default voidage θ above which a cell belongs to the cavity (`output.raceway_voidage`): well
/// above a packed or sheared bed (about 0.4–0.5, and a cell of a few particle diameters
/// fluctuates by a few hundredths), well below the inside of a raceway (0.7–1).
pub const DEFAULT_VOIDAGE: f64 = 0.6;

/// Size of the burden region above the cavity, in tuyere diameters: near enough to the wall to
/// see the descent stop there, large enough to hold tens of particles.
pub const BURDEN_REGION_DIAMETERS: f64 = 3.0;

/// Where the blast enters: the wall, the centre of the opening (on the wall's plane) and its
/// diameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Opening {
    pub face: BoxFace,
    pub center: [f64; 3],
    pub diameter: f64,
}

impl From<&Tuyere> for Opening {
    fn from(t: &Tuyere) -> Self {
        Opening {
            face: t.face,
            center: t.center,
            diameter: t.diameter,
        }
    }
}

/// The opening whose raceway `series.csv` follows: the first tuyere.
pub fn followed(bcs: &BoundaryConditions) -> Option<Opening> {
    bcs.tuyeres.first().map(Opening::from)
}

/// The cavity in front of one opening. All zero (and no roof) when there is none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cavity {
    /// Along the tuyere axis from the wall to the farthest crossing of θ, m.
    pub depth: f64,
    /// From the lowest crossing of θ to the highest along z, m.
    pub height: f64,
    /// Σ V_cell over the cavity's cells, m³.
    pub volume: f64,
    pub cells: usize,
    /// z of the highest crossing, m.
    pub roof: Option<f64>,
}

/// The cavity: the cells with ε > `threshold` face-connected to a seed, a cell of the first layer
/// in front of the wall whose face the opening overlaps, below the freeboard. Its extent along an
/// axis ends where ε crosses the threshold, interpolated linearly between the centres of the last
/// cavity cell and its neighbour outside (a cell on the box boundary or against the freeboard
/// ends at the cell's face).
pub fn cavity(eps: &CellField, grid: &Grid, opening: &Opening, threshold: f64) -> Cavity {
    let members = cavity_cells(eps, grid, opening, threshold);
    if members.is_empty() {
        return Cavity::default();
    }
    let n = grid.n;
    let index = |c: [usize; 3]| c[0] + n[0] * (c[1] + n[1] * c[2]);
    let value = |c: [usize; 3]| eps.get(c[0], c[1], c[2]);
    let bed = bed_extent(eps, n, threshold);
    let mut inside = vec![false; grid.num_cells()];
    for &c in &members {
        inside[index(c)] = true;
    }
    // Where ε falls through the threshold leaving cell c along axis a in direction s; None when
    // the neighbour there is in the cavity too.
    let crossing = |c: [usize; 3], a: usize, s: isize| -> Option<f64> {
        let centre = grid.min[a] + (c[a] as f64 + 0.5) * grid.dx[a];
        let step = s as f64 * grid.dx[a];
        match neighbour(c, a, s, bed) {
            None => Some(centre + 0.5 * step),
            Some(nb) if inside[index(nb)] => None,
            Some(nb) => {
                let (e, e_nb) = (value(c), value(nb));
                Some(centre + step * (e - threshold) / (e - e_nb))
            }
        }
    };
    let a = opening.face.axis();
    let inward = opening.face.inward_sign();
    let s_in = inward as isize;
    let wall = opening.center[a];
    let mut depth = 0.0_f64;
    let (mut top, mut bottom) = (f64::NEG_INFINITY, f64::INFINITY);
    for &c in &members {
        if let Some(x) = crossing(c, a, s_in) {
            depth = depth.max(inward * (x - wall));
        }
        if let Some(z) = crossing(c, 2, 1) {
            top = top.max(z);
        }
        if let Some(z) = crossing(c, 2, -1) {
            bottom = bottom.min(z);
        }
    }
    Cavity {
        depth,
        height: top - bottom,
        volume: members.len() as f64 * grid.cell_volume(),
        cells: members.len(),
        roof: Some(top),
    }
}

/// The cells of the cavity (see [`cavity`]), in the order the flood fill reaches them.
///
/// The freeboard is the open space over the bed: the horizontal layers of cells, all above the
/// threshold, that reach the top of the box. A cavity that breaks through the bed reaches it, and
/// its height is then measured to the freeboard's bottom.
pub fn cavity_cells(
    eps: &CellField,
    grid: &Grid,
    opening: &Opening,
    threshold: f64,
) -> Vec<[usize; 3]> {
    let n = grid.n;
    let index = |c: [usize; 3]| c[0] + n[0] * (c[1] + n[1] * c[2]);
    let value = |c: [usize; 3]| eps.get(c[0], c[1], c[2]);
    let bed = bed_extent(eps, n, threshold);
    let mut inside = vec![false; grid.num_cells()];
    let mut stack: Vec<[usize; 3]> = seeds(grid, opening)
        .into_iter()
        .filter(|&c| c[2] < bed[2] && value(c) > threshold)
        .collect();
    for &c in &stack {
        inside[index(c)] = true;
    }
    let mut members = Vec::new();
    while let Some(c) = stack.pop() {
        members.push(c);
        for (a, s) in DIRECTIONS {
            if let Some(nb) = neighbour(c, a, s, bed) {
                if !inside[index(nb)] && value(nb) > threshold {
                    inside[index(nb)] = true;
                    stack.push(nb);
                }
            }
        }
    }
    members
}

/// Marks in `zone` (one flag per cell, x fastest) where a raceway consume burns: for each opening,
/// the cells of its cavity at `threshold` ([`cavity_cells`]) and their face neighbours, the
/// cavity's wall, where the blast's oxygen meets the bed; while an opening has no cavity yet, the
/// cells of the layer against its wall in front of it.
pub fn burn_zone(
    eps: &CellField,
    grid: &Grid,
    openings: &[Opening],
    threshold: f64,
    zone: &mut Vec<bool>,
) {
    let n = grid.n;
    let index = |c: [usize; 3]| c[0] + n[0] * (c[1] + n[1] * c[2]);
    zone.clear();
    zone.resize(grid.num_cells(), false);
    for o in openings {
        let cells = cavity_cells(eps, grid, o, threshold);
        if cells.is_empty() {
            for c in seeds(grid, o) {
                zone[index(c)] = true;
            }
        }
        for c in cells {
            zone[index(c)] = true;
            for (a, s) in DIRECTIONS {
                if let Some(nb) = neighbour(c, a, s, n) {
                    zone[index(nb)] = true;
                }
            }
        }
    }
}

/// The cells of the bed: all but the layers of the freeboard.
fn bed_extent(eps: &CellField, n: [usize; 3], threshold: f64) -> [usize; 3] {
    let open_layer = |k: usize| (0..n[1]).all(|j| (0..n[0]).all(|i| eps.get(i, j, k) > threshold));
    let freeboard = (0..n[2]).rev().take_while(|&k| open_layer(k)).count();
    [n[0], n[1], n[2] - freeboard]
}

/// The six face neighbours: axis and direction.
const DIRECTIONS: [(usize, isize); 6] = [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)];

fn neighbour(c: [usize; 3], a: usize, s: isize, n: [usize; 3]) -> Option<[usize; 3]> {
    let m = c[a].checked_add_signed(s).filter(|&m| m < n[a])?;
    let mut nb = c;
    nb[a] = m;
    Some(nb)
}

/// The cells of the layer against the opening's wall whose face the opening's disc overlaps.
fn seeds(grid: &Grid, o: &Opening) -> Vec<[usize; 3]> {
    let a = o.face.axis();
    let (b, c) = match a {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let layer = if o.face.is_max() { grid.n[a] - 1 } else { 0 };
    let r = 0.5 * o.diameter;
    // Distance from the disc's centre to the nearest point of the cell's face along `axis`.
    let gap = |axis: usize, m: usize| {
        let lo = grid.min[axis] + m as f64 * grid.dx[axis];
        o.center[axis].clamp(lo, lo + grid.dx[axis]) - o.center[axis]
    };
    let mut out = Vec::new();
    for mc in 0..grid.n[c] {
        for mb in 0..grid.n[b] {
            if gap(b, mb).powi(2) + gap(c, mc).powi(2) < r * r {
                let mut cell = [0; 3];
                cell[a] = layer;
                cell[b] = mb;
                cell[c] = mc;
                out.push(cell);
            }
        }
    }
    out
}

/// The burden descent above the cavity, m/s, positive downward: −Σ m v_z / Σ m over the particles
/// whose centres lie in the burden region, within L = [`BURDEN_REGION_DIAMETERS`] · D_T of the
/// wall along the tuyere axis and of the opening's centre along the wall's other horizontal axis,
/// and from `roof` up to L above it. NaN when the region holds no particle, or for an opening in
/// a floor or ceiling (a z face), which has no wall above it.
pub fn burden_descent(p: &Particles, opening: &Opening, roof: f64) -> f64 {
    let a = opening.face.axis();
    if a == 2 {
        return f64::NAN;
    }
    let b = 1 - a;
    let l = BURDEN_REGION_DIAMETERS * opening.diameter;
    let inward = opening.face.inward_sign();
    let (mut mass, mut momentum) = (0.0, 0.0);
    for (x, (v, m)) in p.pos.iter().zip(p.vel.iter().zip(&p.mass)) {
        let from_wall = inward * (x[a] - opening.center[a]);
        let along = (x[b] - opening.center[b]).abs();
        let above = x.z - roof;
        if (0.0..=l).contains(&from_wall) && along <= l && (0.0..=l).contains(&above) {
            mass += m;
            momentum -= m * v.z;
        }
    }
    momentum / mass
}

/// The roof the burden region sits on: the cavity's, else the top of the opening.
pub fn roof(cavity: &Cavity, opening: &Opening) -> f64 {
    cavity
        .roof
        .unwrap_or(opening.center[2] + 0.5 * opening.diameter)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem::NewParticle;
    use glam::DVec3;

    const PACKED: f64 = 0.4;

    /// A slot 0.2 × 0.03 × 0.3 m, 20 × 1 × 30 cells of 10 mm, and an 8 mm opening in x- at
    /// z = 0.105 (inside cell k = 10).
    fn slot() -> (Grid, Opening) {
        let grid = Grid::new([20, 1, 30], [0.0; 3], [0.2, 0.03, 0.3]).unwrap();
        let o = Opening {
            face: BoxFace::XMin,
            center: [0.0, 0.015, 0.105],
            diameter: 0.008,
        };
        (grid, o)
    }

    fn field(grid: &Grid, f: impl Fn([f64; 3]) -> f64) -> CellField {
        CellField::from_fn(grid, |i, j, k| f(grid.cell_centre(i, j, k)))
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn a_box_of_voids_gives_its_size() {
        // Void (ε = 1) over x < 0.05, 0.08 < z < 0.14: 5 × 1 × 6 cells. With θ halfway between
        // 1 and the packing, the crossings fall exactly on the box's faces.
        let (grid, o) = slot();
        let box_ = |x: [f64; 3]| x[0] < 0.05 && (0.08..0.14).contains(&x[2]);
        let eps = field(&grid, |x| if box_(x) { 1.0 } else { PACKED });
        let c = cavity(&eps, &grid, &o, 0.7);
        assert_eq!(c.cells, 30);
        assert!(close(c.depth, 0.05), "{c:?}");
        assert!(close(c.height, 0.06), "{c:?}");
        assert!(close(c.volume, 30.0 * grid.cell_volume()), "{c:?}");
        assert!(close(c.roof.unwrap(), 0.14), "{c:?}");
        // A lower threshold moves each crossing outward by (1 − θ)/(1 − ε_packed) − ½ of a cell.
        let c = cavity(&eps, &grid, &o, 0.55);
        let shift = (1.0 - 0.55) / (1.0 - PACKED) - 0.5;
        assert!(close(c.depth, 0.05 + shift * 0.01), "{c:?}");
        assert!(close(c.height, 0.06 + 2.0 * shift * 0.01), "{c:?}");
        assert_eq!(c.cells, 30);
    }

    #[test]
    fn a_sphere_of_voids_gives_its_size() {
        // A half sphere of radius 0.06 against the wall in a 3D grid of 5 mm cells: depth and
        // height to within the interpolation of a sharp edge (half a cell at most), volume to
        // the cells whose centres it holds.
        let grid = Grid::new([24, 24, 48], [0.0; 3], [0.12, 0.12, 0.24]).unwrap();
        let o = Opening {
            face: BoxFace::XMin,
            center: [0.0, 0.06, 0.12],
            diameter: 0.01,
        };
        let r = 0.06;
        let inside = |x: [f64; 3]| {
            let d = [x[0], x[1] - 0.06, x[2] - 0.12];
            d.iter().map(|v| v * v).sum::<f64>() < r * r
        };
        let eps = field(&grid, |x| if inside(x) { 1.0 } else { PACKED });
        let c = cavity(&eps, &grid, &o, 0.7);
        let dx = 0.005;
        assert!((c.depth - r).abs() <= 0.5 * dx, "{c:?}");
        assert!((c.height - 2.0 * r).abs() <= dx, "{c:?}");
        let half_sphere = 2.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((c.volume / half_sphere - 1.0).abs() < 0.05, "{c:?}");
    }

    #[test]
    fn disconnected_voids_are_not_counted() {
        // The cavity in front of the opening, and a bubble above it, one packed cell apart.
        let (grid, o) = slot();
        let eps = field(&grid, |x| {
            let cavity = x[0] < 0.03 && (0.08..0.13).contains(&x[2]);
            let bubble = x[0] < 0.06 && (0.14..0.2).contains(&x[2]);
            if cavity || bubble {
                0.9
            } else {
                PACKED
            }
        });
        let c = cavity(&eps, &grid, &o, 0.65);
        assert_eq!(c.cells, 3 * 5);
        assert!(close(c.depth, 0.03), "{c:?}");
        assert!(close(c.height, 0.05), "{c:?}");
        // Join them through the packed layer: one cavity.
        let mut joined = eps.clone();
        joined.set(0, 0, 13, 0.9);
        let c = cavity(&joined, &grid, &o, 0.65);
        assert_eq!(c.cells, 3 * 5 + 1 + 6 * 6);
        assert!(close(c.depth, 0.06) && close(c.height, 0.12), "{c:?}");
    }

    #[test]
    fn the_freeboard_is_not_raceway() {
        // A bed up to z = 0.2 with open space above it, and a cavity with a chimney along the
        // wall up to the bed's top: the cavity ends at the freeboard.
        let (grid, o) = slot();
        let eps = field(&grid, |x| {
            let cavity = x[0] < 0.03 && (0.08..0.13).contains(&x[2]);
            let chimney = x[0] < 0.01 && x[2] > 0.13;
            if x[2] > 0.2 {
                1.0
            } else if cavity || chimney {
                0.9
            } else {
                PACKED
            }
        });
        let c = cavity(&eps, &grid, &o, 0.65);
        assert_eq!(c.cells, 15 + 7);
        assert!(close(c.depth, 0.03) && close(c.height, 0.12), "{c:?}");
        // A bed blown away entirely: all freeboard, no cavity.
        let eps = field(&grid, |_| 1.0);
        assert_eq!(cavity(&eps, &grid, &o, 0.65), Cavity::default());
    }

    #[test]
    fn no_cavity_gives_zero() {
        let (grid, o) = slot();
        // Voids elsewhere, but packed in front of the opening.
        let eps = field(&grid, |x| if x[0] > 0.1 { 1.0 } else { PACKED });
        assert_eq!(cavity(&eps, &grid, &o, 0.6), Cavity::default());
        let eps = field(&grid, |_| PACKED);
        let c = cavity(&eps, &grid, &o, 0.6);
        assert_eq!((c.depth, c.height, c.volume, c.roof), (0.0, 0.0, 0.0, None));
    }

    #[test]
    fn seeds_are_the_cells_the_opening_overlaps() {
        // A 30 mm opening in x+ at a corner of four 20 mm cells takes all four; an 8 mm one
        // inside a cell only that cell.
        let grid = Grid::new([5, 4, 4], [0.0; 3], [0.1, 0.08, 0.08]).unwrap();
        let mut o = Opening {
            face: BoxFace::XMax,
            center: [0.1, 0.04, 0.04],
            diameter: 0.03,
        };
        let mut s = seeds(&grid, &o);
        s.sort();
        assert_eq!(s, vec![[4, 1, 1], [4, 1, 2], [4, 2, 1], [4, 2, 2]]);
        o.diameter = 0.008;
        o.center = [0.1, 0.05, 0.03];
        assert_eq!(seeds(&grid, &o), vec![[4, 2, 1]]);
    }

    #[test]
    fn a_cavity_from_the_far_wall_is_measured_from_that_wall() {
        // An opening in x+; the cavity reaches the x- boundary: depth is the whole box.
        let grid = Grid::new([10, 1, 10], [0.0; 3], [0.1, 0.01, 0.1]).unwrap();
        let o = Opening {
            face: BoxFace::XMax,
            center: [0.1, 0.005, 0.055],
            diameter: 0.004,
        };
        let eps = field(&grid, |x| {
            if (0.04..0.07).contains(&x[2]) {
                0.8
            } else {
                PACKED
            }
        });
        let c = cavity(&eps, &grid, &o, 0.6);
        assert!(close(c.depth, 0.1) && close(c.height, 0.03), "{c:?}");
    }

    fn particles(at: &[([f64; 3], f64)]) -> Particles {
        let mut p = Particles::default();
        for (k, &(x, vz)) in at.iter().enumerate() {
            p.push(NewParticle {
                id: k as u64,
                pos: DVec3::from(x),
                vel: DVec3::new(0.0, 0.0, vz),
                omega: DVec3::ZERO,
                diameter: 0.006,
                density: 1000.0,
            });
        }
        p
    }

    #[test]
    fn burden_descent_is_the_mean_fall_above_the_roof_near_the_wall() {
        let (_, o) = slot();
        // L = 24 mm. Roof at 0.15: inside the region z in [0.15, 0.174], x in [0, 0.024].
        let p = particles(&[
            ([0.01, 0.015, 0.16], -0.02),
            ([0.02, 0.005, 0.17], -0.04),
            ([0.03, 0.015, 0.16], -1.0), // too far from the wall
            ([0.01, 0.015, 0.14], -1.0), // below the roof
            ([0.01, 0.015, 0.18], 1.0),  // too high
        ]);
        assert!(close(burden_descent(&p, &o, 0.15), 0.03));
        // Nothing there: no measurement.
        assert!(burden_descent(&p, &o, 0.25).is_nan());
        // From x+, distances count from that wall.
        let far = Opening {
            face: BoxFace::XMax,
            center: [0.2, 0.015, 0.105],
            ..o
        };
        let p = particles(&[([0.19, 0.015, 0.16], -0.05), ([0.01, 0.015, 0.16], 1.0)]);
        assert!(close(burden_descent(&p, &far, 0.15), 0.05));
        // Without a cavity the region sits on the top of the opening.
        assert!(close(roof(&Cavity::default(), &o), 0.109));
    }
}
