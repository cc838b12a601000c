//! Unit tests of the solver's internals: ghosts, face void fractions, the tuyere's momentum and
//! its opening's shares.

use super::*;
use crate::bc::Tuyere;

const AIR: GasProps = GasProps::AIR_20C;

fn solver(n: [usize; 3], size: [f64; 3], tuyeres: &[Tuyere]) -> GasSolver {
    let grid = Grid::new(n, [0.0; 3], size).unwrap();
    let mut bcs =
        BoundaryConditions::walls().with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    bcs.tuyeres = tuyeres.to_vec();
    GasSolver::new(grid, AIR, bcs).unwrap()
}

fn tuyere(face: BoxFace, center: [f64; 3], diameter: f64, ramp: Ramp) -> Tuyere {
    Tuyere {
        face,
        center,
        diameter,
        blast_volume: 1.33e-2,
        temperature: 293.15,
        ramp,
    }
}

/// Face void fractions by hand on a 3 × 2 × 4 grid of distinct ε: the mean of the two cells
/// inside, the adjacent cell's value on the boundary; the same by z-planes in parallel.
#[test]
fn face_voidage_is_the_mean_of_the_two_cells() {
    let grid = Grid::new([3, 2, 4], [0.0; 3], [0.03, 0.02, 0.04]).unwrap();
    let mut eps = CellField::filled(&grid, 1.0);
    let cell = |i: usize, j: usize, k: usize| 0.3 + 0.01 * (i + 3 * j + 6 * k) as f64;
    for (i, j, k) in (0..4).flat_map(|k| (0..2).flat_map(move |j| (0..3).map(move |i| (i, j, k)))) {
        eps.set(i, j, k, cell(i, j, k));
    }
    for parallel in [false, true] {
        let mut out = FaceFields::zeros(&grid);
        face_eps(&eps.raw, &mut out, grid.n, parallel);
        for a in 0..3 {
            let r = out.raw(a);
            let hi: [usize; 3] = std::array::from_fn(|b| grid.n[b] + usize::from(b == a));
            for k in 0..hi[2] {
                for j in 0..hi[1] {
                    for i in 0..hi[0] {
                        let q = [i, j, k];
                        let lo = q[a].checked_sub(1).map(|m| {
                            let mut c = q;
                            c[a] = m;
                            cell(c[0], c[1], c[2])
                        });
                        let up = (q[a] < grid.n[a]).then(|| cell(i, j, k));
                        let want = match (lo, up) {
                            (Some(l), Some(u)) => 0.5 * (l + u),
                            (Some(x), None) | (None, Some(x)) => x,
                            (None, None) => unreachable!(),
                        };
                        assert_eq!(r.at([i + 1, j + 1, k + 1]), want, "axis {a} face {q:?}");
                    }
                }
            }
        }
    }
}

/// Rate of change of the grid's total momentum, ρ_g Σ_faces ε_f (u* − uⁿ) V / Δt, produced by
/// the explicit momentum step of a gas at rest whose inlet faces are already blowing
/// (p = 0, no drag): the momentum the inlets inject into the momentum equations.
fn injected_momentum(s: &mut GasSolver, eps: f64, t: f64) -> [f64; 3] {
    let grid = s.grid.clone();
    let e = CellField::filled(&grid, eps);
    let zero = FaceFields::zeros(&grid);
    face_eps(&e.raw, &mut s.w.efn, grid.n, false);
    s.apply_boundary_values(t);
    let before = s.vel.clone();
    let dt = 1e-5;
    s.momentum_stage(dt, t, [&e, &e], &zero, &zero, false);
    std::array::from_fn(|a| {
        let (u0, u1, ef) = (before.raw(a), s.vel.raw(a), s.w.efn.raw(a));
        let (b, c) = other_axes(a);
        let mut sum = 0.0;
        for kc in 1..=grid.n[c] {
            for kb in 1..=grid.n[b] {
                for ka in 2..=grid.n[a] {
                    let mut p = [0; 3];
                    p[a] = ka;
                    p[b] = kb;
                    p[c] = kc;
                    let i = u0.idx(p);
                    sum += ef.data[i] * (u1.data[i] - u0.data[i]);
                }
            }
        }
        AIR.density * sum * grid.cell_volume() / dt
    })
}

/// Momentum flux ρ_g u_g² A_ty, for a tuyere smaller than a cell face, one spanning several,
/// one on the x+ face (momentum towards −x), one blowing upwards from z-, and in a bed.
#[test]
fn tuyere_momentum_flux() {
    let full = Ramp::default();
    let cases = [
        (
            [10, 1, 12],
            [0.3, 0.03, 0.36],
            BoxFace::XMin,
            [0.0, 0.015, 0.1],
            0.008,
            1.0,
        ),
        (
            [20, 1, 24],
            [0.3, 0.03, 0.36],
            BoxFace::XMin,
            [0.0, 0.015, 0.1],
            0.03,
            1.0,
        ),
        (
            [12, 6, 12],
            [0.3, 0.3, 0.36],
            BoxFace::XMin,
            [0.0, 0.13, 0.1],
            0.08,
            1.0,
        ),
        (
            [12, 6, 12],
            [0.3, 0.3, 0.36],
            BoxFace::XMax,
            [0.3, 0.15, 0.2],
            0.05,
            1.0,
        ),
        (
            [8, 8, 12],
            [0.3, 0.3, 0.36],
            BoxFace::ZMin,
            [0.11, 0.17, 0.0],
            0.1,
            1.0,
        ),
        (
            [12, 6, 12],
            [0.3, 0.3, 0.36],
            BoxFace::XMin,
            [0.0, 0.13, 0.1],
            0.08,
            0.42,
        ),
    ];
    for (n, size, face, center, d, eps) in cases {
        let t = tuyere(face, center, d, full.clone());
        let f = t.flow();
        let expected = AIR.density * f.velocity * f.velocity * f.area;
        let mut s = solver(n, size, &[t]);
        let m = injected_momentum(&mut s, eps, 1.0);
        let a = face.axis();
        let want = face.inward_sign() * expected;
        assert!(
            (m[a] - want).abs() < 1e-12 * expected,
            "{face} D = {d}: {} vs {want}",
            m[a]
        );
        for b in (0..3).filter(|&b| b != a) {
            assert!(m[b].abs() < 1e-12 * expected, "{face}: transverse {}", m[b]);
        }
        // The volume flux over the open face cells is V_act exactly.
        assert!((-s.boundary_volume_flux(face) - f.actual_volume_flow).abs() < 1e-15);
    }
}

/// During the ramp the velocity scales as s, the momentum flux as s².
#[test]
fn tuyere_momentum_scales_as_s_squared() {
    let ramp = Ramp::linear(0.5, 0.2);
    let t = tuyere(BoxFace::XMin, [0.0, 0.015, 0.1], 0.008, ramp);
    let f = t.flow();
    let mut s = solver([10, 1, 12], [0.3, 0.03, 0.36], &[t]);
    let m = injected_momentum(&mut s, 1.0, 0.55);
    let full = AIR.density * f.velocity * f.velocity * f.area;
    assert!((m[0] - full / 16.0).abs() < 1e-12 * full);
    assert!((-s.boundary_volume_flux(BoxFace::XMin) - f.actual_volume_flow / 4.0).abs() < 1e-15);
    let mut before_start = solver([10, 1, 12], [0.3, 0.03, 0.36], &s.bcs.tuyeres);
    assert_eq!(injected_momentum(&mut before_start, 1.0, 0.4)[0], 0.0);
}

/// The shares of the opening over the face cells sum to one and match the exact areas.
#[test]
fn opening_shares() {
    let r = 0.01;
    let whole = disc_rect_area((0.0, 0.0), r, (-1.0, 1.0), (-1.0, 1.0));
    assert!((whole - std::f64::consts::PI * r * r).abs() < 1e-9 * whole);
    // A quarter disc.
    let q = disc_rect_area((0.0, 0.0), r, (0.0, 1.0), (0.0, 1.0));
    assert!((q - whole / 4.0).abs() < 1e-7 * whole);
    // The segment beyond x = r/2: r²(acos(1/2) − (1/2)√(3/4)).
    let seg = disc_rect_area((0.0, 0.0), r, (0.5 * r, 1.0), (-1.0, 1.0));
    let exact = r * r * ((0.5_f64).acos() - 0.5 * 0.75_f64.sqrt());
    assert!((seg - exact).abs() < 1e-6 * exact, "{seg} vs {exact}");
    let t = tuyere(BoxFace::XMin, [0.0, 0.13, 0.1], 0.08, Ramp::default());
    let s = solver([12, 6, 12], [0.3, 0.3, 0.36], &[t]);
    let shares: f64 = s.tuyeres[0].open.iter().map(|o| o.2).sum();
    assert!((shares - 1.0).abs() < 1e-14);
    assert!(s.tuyeres[0].open.len() > 4);
}

/// The cells an opening overlaps, by hand: a 6 mm disc centred in a 10 mm cell lies in that
/// cell alone; centred on the face between two cells, half in each; 12 mm wide on a cell's
/// corner, a quarter in each of four.
#[test]
fn the_cells_an_opening_overlaps() {
    let grid = Grid::new([15, 1, 45], [0.0; 3], [0.15, 0.02, 0.45]).unwrap();
    let centred = tuyere(BoxFace::XMin, [0.0, 0.01, 0.055], 0.006, Ramp::default());
    assert_eq!(centred.open_cells(&grid), vec![(0, 5, 1.0)]);
    let on_face = tuyere(BoxFace::XMin, [0.0, 0.01, 0.05], 0.006, Ramp::default());
    let cells = on_face.open_cells(&grid);
    assert_eq!(
        cells.iter().map(|c| (c.0, c.1)).collect::<Vec<_>>(),
        [(0, 4), (0, 5)]
    );
    assert!(cells.iter().all(|c| (c.2 - 0.5).abs() < 1e-9), "{cells:?}");
    let grid = Grid::new([3, 4, 4], [0.0; 3], [0.03, 0.04, 0.04]).unwrap();
    let corner = tuyere(BoxFace::XMax, [0.03, 0.02, 0.02], 0.012, Ramp::default());
    let cells = corner.open_cells(&grid);
    let at: Vec<_> = cells.iter().map(|c| (c.0, c.1)).collect();
    assert_eq!(at, [(1, 1), (2, 1), (1, 2), (2, 2)]);
    assert!(cells.iter().all(|c| (c.2 - 0.25).abs() < 1e-9), "{cells:?}");
}

/// A solver as built passes its check; one whose pressure field belongs to another grid, or
/// whose tuyere points off the grid, is refused.
#[test]
fn a_solver_out_of_step_with_its_grid_is_refused() {
    let t = tuyere(BoxFace::XMin, [0.0, 0.015, 0.1], 0.008, Ramp::default());
    let solver = solver([6, 3, 20], [0.06, 0.03, 0.2], &[t]);
    solver.check().unwrap();
    let mut other = solver.clone();
    let bigger = Grid::new([7, 3, 20], [0.0; 3], [0.07, 0.03, 0.2]).unwrap();
    other.p = CellField::zeros(&bigger);
    assert!(other.check().unwrap_err().contains("does not fit"));
    let mut off = solver.clone();
    off.tuyeres[0].front = [99, 0, 0];
    assert!(off.check().unwrap_err().contains("off the grid"));
}
