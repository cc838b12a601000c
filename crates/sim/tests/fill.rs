//! A fill settles into the packing a poured bed has.
//!
//! Random placement (a region at most `sim::fill::RANDOM_SOLIDS` solids) must settle into a
//! random packing: solids between random loose (0.55) and random close (0.64) packing (Scott &
//! Kilgour 1969; Onoda & Liniger 1990). A region asked to hold more starts on a jittered lattice,
//! which keeps its order: its bed is denser than random close packing, the crystal the shipped
//! laboratory scenarios once settled into.

mod common;
use common::*;
use sim::coupling::segment_fraction;

/// Solids fraction of the settled bed away from the walls and the surface: the particle volume
/// inside an inner box over its volume. Each sphere counts with the share of it that lies inside
/// (per axis, the spherical segments of [`segment_fraction`]), so that a sphere crossing the box's
/// faces does not swing the estimate by its whole volume, as counting centres would.
fn settled_solids(fill_top: f64) -> f64 {
    let text = format!(
        r#"
[run]
end_time = 0.4
seed = 3
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.3]
[particles]
diameter = 0.006
density = 1000.0
[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, {fill_top}]
count = 3000
[contact.particle]
stiffness = 2.0e3
restitution = 0.9
friction = 0.3
[contact.wall]
stiffness = 2.0e3
restitution = 0.9
friction = 0.3
"#
    );
    let mut m = build(&text);
    let steps = (0.4 / m.derived.dt).round() as usize;
    for _ in 0..steps {
        step(&mut m);
    }
    let p = &m.model.system.particles;
    // The surface: the 99th percentile of the centres' heights, so that a sphere still bouncing
    // on top does not lift the box into the voids above the bed.
    let mut z: Vec<f64> = p.pos.iter().map(|x| x.z).collect();
    z.sort_by(f64::total_cmp);
    let top = z[z.len() * 99 / 100];
    // Two diameters off the side walls and the floor, three below the surface.
    let (lo, hi) = ([0.012, 0.012, 0.012], [0.088, 0.088, top - 0.018]);
    // Settled where it is measured: the rms speed of the spheres centred in the box is below 5%
    // of the speed a fall of one diameter gives. (With e = 0.9 a few spheres on the free surface
    // go on bouncing long after the bed below them has come to rest.)
    let inside: Vec<usize> = (0..p.len())
        .filter(|&i| (0..3).all(|a| p.pos[i][a] > lo[a] && p.pos[i][a] < hi[a]))
        .collect();
    let ms: f64 = inside
        .iter()
        .map(|&i| p.vel[i].length_squared())
        .sum::<f64>()
        / inside.len() as f64;
    assert!(
        ms.sqrt() < 0.05 * (2.0 * G * 0.006f64).sqrt(),
        "the bed has not settled: rms speed {} m/s in the measured box",
        ms.sqrt()
    );
    let solids: f64 = (0..p.len())
        .map(|i| {
            let (x, r) = (p.pos[i], p.radius[i]);
            let share: f64 = (0..3)
                .map(|a| segment_fraction(hi[a] - x[a], r) - segment_fraction(lo[a] - x[a], r))
                .product();
            share * p.mass[i] / 1000.0
        })
        .sum();
    solids / ((hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]))
}

#[test]
fn random_fill_settles_into_a_random_packing() {
    // 3000 particles in 0.1 x 0.1 x 0.29 m: 12% solids, placed at random.
    let random = settled_solids(0.29);
    // The same particles in 0.1 x 0.1 x 0.09 m: 38% solids, above random placement: a lattice.
    let lattice = settled_solids(0.09);
    eprintln!("settled solids fraction: random fill {random:.4}, lattice fill {lattice:.4}");
    assert!(
        (0.55..0.64).contains(&random),
        "random fill settled to {random}"
    );
    assert!(lattice > 0.64, "lattice fill settled to {lattice}");
}
