//! The tuyere jet in a frozen bed with an open cavity in front of it: the mouth reads the
//! cavity's pressure, not a sink below its surroundings, and the pressure falls away from the
//! cavity through the bed.

mod common;

use std::sync::OnceLock;

use gas::{
    BoundaryConditions, BoxFace, CellField, FaceBc, FaceFields, GasProps, GasSolver, Grid, Ramp,
    Tuyere,
};

const AIR: GasProps = GasProps::AIR_20C;

/// A slot with a tuyere on x- at height `zc` and an elliptic cavity (semi-axes `cavity` along x,
/// 0.6·`cavity` up) in a bed of ε = 0.4 with Ergun/Wen–Yu drag at D_p = 3 mm. Returns the
/// time-mean pressure in the tuyere's y-plane over the last third of 0.06 s, indexed [i][k],
/// and the jet's dynamic pressure ½ρu_g².
fn cavity_flow(
    n: [usize; 3],
    size: [f64; 3],
    d: f64,
    blast: f64,
    zc: f64,
    cavity: f64,
) -> (Vec<Vec<f64>>, f64) {
    let grid = Grid::new(n, [0.0; 3], size).unwrap();
    let tuyere = Tuyere {
        face: BoxFace::XMin,
        center: [0.0, size[1] / 2.0, zc],
        diameter: d,
        blast_volume: blast,
        temperature: 293.15,
        ramp: Ramp::linear(0.0, 0.005),
    };
    let u_g = tuyere.flow().velocity;
    let bcs = BoundaryConditions::walls()
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 })
        .with_tuyere(tuyere);
    let mut s = GasSolver::new(grid.clone(), AIR, bcs).unwrap();
    let dx = grid.dx;
    let open = |i: usize, k: usize| {
        let (x, z) = ((i as f64 + 0.5) * dx[0], (k as f64 + 0.5) * dx[2]);
        (x / cavity).powi(2) + ((z - zc) / (0.6 * cavity)).powi(2) < 1.0
    };
    let eps = CellField::from_fn(&grid, |i, _, k| if open(i, k) { 1.0 } else { 0.4 });
    let zero = FaceFields::zeros(&grid);
    let mut k = FaceFields::zeros(&grid);
    let jy = grid.cell_containing([0.0, size[1] / 2.0, 0.0])[1];
    let mut mean = vec![vec![0.0; n[2]]; n[0]];
    let (mut t, mut span) = (0.0, 0.0);
    while t < 0.06 {
        common::frozen_bed_drag(&s, &eps, &AIR, &mut k);
        let dt = s.max_stable_dt(&eps);
        let r = s.step(dt, t, &eps, &eps, &k, &zero).unwrap();
        assert!(r.converged, "t = {t}: {r:?}");
        t += dt;
        if t > 0.04 {
            for (i, col) in mean.iter_mut().enumerate() {
                for (l, p) in col.iter_mut().enumerate() {
                    *p += s.pressure().get(i, jy, l) * dt;
                }
            }
            span += dt;
        }
    }
    mean.iter_mut().flatten().for_each(|p| *p /= span);
    (mean, 0.5 * AIR.density * u_g * u_g)
}

/// The cases: the quick slot's 6 mm tuyere at 3e-3 Nm³/s in 10 mm and in 5 mm cells (there the
/// centre falls on a cell face, so the opening spans two), and the laboratory's 8 mm at
/// 1.33e-2 Nm³/s in 10 mm cells five across the slot.
struct Case {
    n: [usize; 3],
    size: [f64; 3],
    d: f64,
    blast: f64,
    zc: f64,
    cavity: f64,
}

const CASES: [Case; 3] = [
    Case {
        n: [15, 1, 45],
        size: [0.15, 0.02, 0.45],
        d: 0.006,
        blast: 3.0e-3,
        zc: 0.055,
        cavity: 0.03,
    },
    Case {
        n: [30, 1, 90],
        size: [0.15, 0.02, 0.45],
        d: 0.006,
        blast: 3.0e-3,
        zc: 0.055,
        cavity: 0.03,
    },
    Case {
        n: [50, 5, 90],
        size: [0.5, 0.05, 0.9],
        d: 0.008,
        blast: 1.33e-2,
        zc: 0.105,
        cavity: 0.08,
    },
];

/// The flow of case `c`, computed once for all the tests that read it.
fn flow(c: usize) -> &'static (Vec<Vec<f64>>, f64) {
    static FLOWS: [OnceLock<(Vec<Vec<f64>>, f64)>; CASES.len()] =
        [const { OnceLock::new() }; CASES.len()];
    FLOWS[c].get_or_init(|| {
        let c = &CASES[c];
        cavity_flow(c.n, c.size, c.d, c.blast, c.zc, c.cavity)
    })
}

/// Rows (k) of the mouth: the cells whose z-span meets the opening's centre.
fn mouth_rows(c: &Case) -> Vec<usize> {
    let h = c.size[2] / c.n[2] as f64;
    let f = c.zc / h;
    if (f - f.round()).abs() < 1e-9 {
        vec![f.round() as usize - 1, f.round() as usize]
    } else {
        vec![f.floor() as usize]
    }
}

/// The mouth (the wall cells in front of the opening) is not a sink: its pressure is not below
/// that of the wall cells just above and below the opening by more than 1% of the jet's dynamic
/// pressure. With the jet's momentum handed over along its length they read 20, 51 and 320 Pa
/// below (0.25%, 0.65%, 0.66%); with all of it put on the first face, 219, 370 and 1,449 Pa
/// (2.8%, 4.7%, 3.0%).
#[test]
fn the_mouth_is_no_sink() {
    for (n, c) in CASES.iter().enumerate() {
        let (p, q) = flow(n);
        let q = *q;
        let rows = mouth_rows(c);
        let mouth = rows.iter().map(|&k| p[0][k]).fold(f64::INFINITY, f64::min);
        let (below, above) = (rows[0] - 1, rows[rows.len() - 1] + 1);
        let beside = p[0][below].max(p[0][above]);
        assert!(
            mouth >= beside - 0.01 * q,
            "{:?}: mouth {mouth:.0} Pa, beside {:.0} and {:.0} Pa, ½ρu² = {q:.0} Pa",
            c.n,
            p[0][below],
            p[0][above]
        );
    }
}

/// Outside the cavity the pressure falls away from it through the bed: along the tuyere axis
/// from the cavity's far edge to the far wall, and up the wall from the cavity's roof.
#[test]
fn pressure_falls_away_through_the_bed() {
    for (n, c) in CASES.iter().enumerate() {
        let (p, _) = flow(n);
        let h = c.size[2] / c.n[2] as f64;
        let k = mouth_rows(c)[0];
        let edge = (c.cavity / h).ceil() as usize;
        for i in edge..c.n[0] - 1 {
            assert!(
                p[i + 1][k] < p[i][k],
                "{:?}: along the axis at i = {i}: {:?}",
                c.n,
                &p[edge..]
                    .iter()
                    .map(|col| col[k].round())
                    .collect::<Vec<_>>()
            );
        }
        let roof = ((c.zc + 0.6 * c.cavity) / h).ceil() as usize;
        let top = (0.40 / h) as usize;
        for l in roof..top {
            assert!(
                p[0][l + 1] < p[0][l],
                "{:?}: up the wall at k = {l}: {:.0} then {:.0}",
                c.n,
                p[0][l],
                p[0][l + 1]
            );
        }
    }
}
