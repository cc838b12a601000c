//! A tuyere blows a cavity into a thin packed bed, and raceway detection finds it: its depth
//! against Nomura's correlation, its indifference to the threshold, the particles' time-averaged
//! speed as a cross-check, the burden above it at rest, and the `series.csv` columns.

mod common;

use common::step;
use sim::build::{prepare, Prepared};
use sim::output::{Writers, RACEWAY_COLUMNS, SERIES_COLUMNS};
use sim::raceway::{
    burden_descent, cavity, cavity_cells, followed, roof, Cavity, Opening, DEFAULT_VOIDAGE,
};
use sim::scenario::parse_str;

const BLAST: f64 = 3e-3; // Nm³/s
const D_T: f64 = 0.008;
const D_P: f64 = 0.006;

/// 5000 spheres of 6 mm (drag at 3 mm, as in the paper's laboratory case) in a slot
/// 0.2 × 0.03 m, a bed about 0.17 m deep, 10 mm cells with one across the slot. The 8 mm tuyere
/// on x- at z = 0.045 blows 3e-3 Nm³/s from 0.05 s, at full from 0.1 s. Softer springs than the
/// paper's (4e3 N/m) halve the steps; the bed settles in 0.05 s. The whole blast over the bed's
/// section is 0.54 m/s, below the 0.84 m/s of minimum fluidisation at 3 mm (docs/physics.md,
/// "Reference numbers").
const SLOT: &str = r#"
[run]
end_time = 0.4

[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.03, 0.25]

[particles]
diameter = 0.006
density = 1000.0
drag_diameter = 0.003

[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.03, 0.175]
count = 5000

[contact.particle]
stiffness = 4e3
restitution = 0.9
friction = 0.3

[contact.wall]
stiffness = 4e3
restitution = 0.9
friction = 0.3

[gas]
density = 1.205
viscosity = 1.81e-5
cells = [20, 1, 25]

[[gas.inlet]]
face = "x-"
center = [0.0, 0.015, 0.045]
diameter = 0.008
blast_volume = 3e-3
start = 0.05
ramp = 0.05

[[gas.outlet]]
face = "z+"
"#;

/// Nomura's raceway depth, D_R = 0.315·RF^0.587·D_T with RF = ρ_g u_g²/(ρ_p g d_p)
/// (docs/physics.md, "Reference numbers").
fn nomura() -> f64 {
    let u_g = gas::tuyere_flow(BLAST, 293.15, D_T).velocity;
    let rf = gas::raceway_factor(1.205, u_g, 1000.0, 9.81, D_P);
    0.315 * rf.powf(0.587) * D_T
}

#[test]
fn a_tuyere_blows_a_cavity_that_detection_finds() {
    let sc = parse_str("slot.toml", SLOT, &[]).unwrap_or_else(|e| panic!("{e}"));
    let mut m = prepare(&sc).unwrap_or_else(|e| panic!("{e}"));
    let c = m.model.coupling.as_ref().unwrap();
    let opening = followed(c.gas().boundary_conditions()).unwrap();
    let grid = c.gas().grid().clone();
    let n = grid.n;
    // Over the last 0.1 s, every 5 ms: the particles' speed summed per cell (by centre), and the
    // burden descent.
    let cells = grid.num_cells();
    let (mut speed, mut count) = (vec![0.0; cells], vec![0.0; cells]);
    let mut descent = Vec::new();
    let mut next = 0.3;
    while m.model.system.time() < 0.4 {
        step(&mut m);
        if m.model.system.time() >= next {
            next += 5e-3;
            let p = &m.model.system.particles;
            for (x, v) in p.pos.iter().zip(&p.vel) {
                let [i, j, k] = grid.cell_containing(x.to_array());
                speed[i + n[0] * (j + n[1] * k)] += v.length();
                count[i + n[0] * (j + n[1] * k)] += 1.0;
            }
            let c = m.model.coupling.as_ref().unwrap();
            let cav = cavity(c.void_fraction(), &grid, &opening, DEFAULT_VOIDAGE);
            descent.push(burden_descent(p, &opening, roof(&cav, &opening)));
        }
    }
    let c = m.model.coupling.as_ref().unwrap();
    let eps = c.void_fraction();
    let found = cavity(eps, &grid, &opening, DEFAULT_VOIDAGE);
    let expected = nomura();
    println!(
        "cavity at t = {:.3} s: {found:?}; Nomura's depth {expected:.4} m",
        m.model.system.time()
    );
    assert!(found.depth > 0.0 && found.cells >= 3, "{found:?}");
    // Plausible against Nomura's correlation (a deep bed, an experiment): within a factor 2.
    let ratio = found.depth / expected;
    assert!((0.5..2.0).contains(&ratio), "depth / Nomura = {ratio:.3}");
    // The cavity's edge is sharp: the depth moves by less than a cell across θ = 0.55 … 0.7.
    let [lo, hi]: [Cavity; 2] = [0.55, 0.7].map(|t| cavity(eps, &grid, &opening, t));
    println!("θ = 0.55: {lo:?}\nθ = 0.7: {hi:?}");
    assert!(lo.depth - hi.depth < grid.dx[0], "{lo:?} {hi:?}");

    // Cross-check: the particles in the cavity move, those in the bed away from it do not.
    let members = cavity_cells(eps, &grid, &opening, DEFAULT_VOIDAGE);
    let flat = |[i, j, k]: [usize; 3]| i + n[0] * (j + n[1] * k);
    let (mut inside, mut bed) = ((0.0, 0.0), (0.0, 0.0));
    for &cell in &members {
        inside = (inside.0 + speed[flat(cell)], inside.1 + count[flat(cell)]);
    }
    // The bed: below z = 0.12 and more than two cells from the cavity (by its depth and roof).
    for k in 0..n[2] {
        for i in 0..n[0] {
            let x = grid.cell_centre(i, 0, k);
            let far = x[0] > found.depth + 0.02 || x[2] > found.roof.unwrap() + 0.02;
            if far && x[2] < 0.12 {
                let c = flat([i, 0, k]);
                bed = (bed.0 + speed[c], bed.1 + count[c]);
            }
        }
    }
    let (v_cavity, v_bed) = (inside.0 / inside.1, bed.0 / bed.1);
    println!(
        "time-averaged particle speed: {v_cavity:.4} m/s in the cavity ({} samples), {v_bed:.5} m/s \
         in the bed ({} samples)",
        inside.1, bed.1
    );
    assert!(v_cavity > 20.0 * v_bed, "{v_cavity} against {v_bed}");

    // A stable raceway with no discharge: the burden above it is nearly at rest, an order of
    // magnitude slower than the particles circulating in the cavity.
    let mean = descent.iter().sum::<f64>() / descent.len() as f64;
    println!("burden descent over the last 0.1 s: mean {mean:.5} m/s, {descent:?}");
    assert!(mean.abs() < 0.1 * v_cavity, "{mean}");

    series_row_carries_the_cavity(&m, opening, &found);
}

/// The series row of `m` carries the cavity `found` and the burden descent above it, after the
/// fixed columns.
fn series_row_carries_the_cavity(m: &Prepared, opening: Opening, found: &Cavity) {
    let c = m.model.coupling.as_ref().unwrap();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("raceway-row");
    let mut w = Writers::create(
        &dir,
        &[],
        &[],
        false,
        true,
        (Some((opening, DEFAULT_VOIDAGE)), false),
    )
    .unwrap();
    w.series_row(&m.model.system, &m.model.system.energy(), Some(c))
        .unwrap();
    w.flush().unwrap();
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[SERIES_COLUMNS.len()..], RACEWAY_COLUMNS);
    let row: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let descent = burden_descent(&m.model.system.particles, &opening, roof(found, &opening));
    let got = &row[SERIES_COLUMNS.len()..];
    assert_eq!(got[..3], [found.depth, found.height, found.volume]);
    assert!(got[3] == descent || (got[3].is_nan() && descent.is_nan()));
}

/// With two gas steps per exchange, as the laboratory scenarios ship, the same blast digs a
/// cavity that detection finds, as deep against Nomura's as with one.
#[test]
fn two_gas_steps_per_exchange_blow_a_cavity_too() {
    let text = SLOT.replace("cells = [20, 1, 25]", "cells = [20, 1, 25]\nsubsteps = 2");
    let sc = parse_str("slot.toml", &text, &[]).unwrap_or_else(|e| panic!("{e}"));
    let mut m = prepare(&sc).unwrap_or_else(|e| panic!("{e}"));
    while m.model.system.time() < 0.4 {
        step(&mut m);
    }
    let c = m.model.coupling.as_ref().unwrap();
    let (gas_steps, _) = c.gas_steps();
    let opening = followed(c.gas().boundary_conditions()).unwrap();
    let found = cavity(c.void_fraction(), c.gas().grid(), &opening, DEFAULT_VOIDAGE);
    let ratio = found.depth / nomura();
    println!(
        "two gas steps per exchange: {found:?}, depth / Nomura = {ratio:.3}, {gas_steps} gas steps"
    );
    assert!(found.cells >= 3, "{found:?}");
    assert!((0.5..2.0).contains(&ratio), "depth / Nomura = {ratio:.3}");
}
