//! Sources, sinks and fixed beds in the run (docs/physics.md, "Sources, sinks and fixed beds"):
//! discharge and consume rates, a feed holding the stock level, the ledger with particles coming
//! and going, and the gas through fixed beds (a plenum under a fluidised bed, Ergun through a
//! frozen slab).

mod common;

use common::{build, ergun, step, AIR_MU, AIR_RHO, G};
use sim::build::{prepare, Prepared};
use sim::scenario::parse_str;

/// A slot of 6 mm spheres, 1150 of them settling about 12 cm deep, `extra` appended. Soft
/// contacts and Δt = t_c/21 keep it quick.
fn hopper(extra: &str) -> String {
    format!(
        r#"
[run]
end_time = 1.0
seed = 3
dt = 3.5e-5

[domain]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.03, 0.2]

[particles]
diameter = 0.006
density = 1000.0

[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.03, 0.13]
count = 1150

[contact.particle]
stiffness = 1000
restitution = 0.5
friction = 0.3

[contact.wall]
stiffness = 1000
restitution = 0.5
friction = 0.3
{extra}
"#
    )
}

const DISCHARGE: &str = r#"
[[discharge]]
min = [0.02, 0.0, 0.0]
max = [0.04, 0.03, 0.012]
rate = 0.02
start = 0.2
"#;

const CONSUME: &str = r#"
[[consume]]
min = [0.0, 0.0, 0.04]
max = [0.02, 0.03, 0.08]
rate = 0.01
start = 0.2
"#;

const FEED: &str = r#"
[[feed]]
min = [0.0, 0.0, 0.12]
max = [0.06, 0.03, 0.19]
stock_level = 0.12
"#;

/// What a hopper run did from `START` to `END`.
struct Hopper {
    /// Mass removed by each sink, kg.
    removed: Vec<f64>,
    /// Lowest and highest bed top the feed measured, m.
    top: (f64, f64),
    added: f64,
    /// Ledger drift over the run and the energy dissipated, J.
    drift: f64,
    dissipated: f64,
}

const START: f64 = 0.2;
const END: f64 = 0.8;

fn run_hopper(extra: &str, feed: bool) -> Hopper {
    let mut m = build(&hopper(&format!(
        "{extra}\n{}",
        if feed { FEED } else { "" }
    )));
    let e0 = m.model.system.energy();
    // The bed top as a feed over the whole slot measures it, fed or not.
    let probe = build(&hopper(FEED));
    let mut top = (f64::INFINITY, f64::NEG_INFINITY);
    let mut added0 = 0.0;
    while m.model.system.time() < END {
        step(&mut m);
        if m.model.system.time() >= START {
            if added0 == 0.0 {
                added0 = m.model.system.added_mass();
            }
            let h = probe.model.sources.bed_top(&m.model.system, 0);
            top = (top.0.min(h), top.1.max(h));
        }
    }
    let e = m.model.system.energy();
    assert_eq!(m.model.system.lost(), 0);
    Hopper {
        removed: m.model.sources.removed_by_sink(),
        top,
        added: m.model.system.added_mass() - added0,
        drift: e.total() - e0.total(),
        dissipated: e.dissipated - e0.dissipated,
    }
}

#[test]
fn sinks_hold_their_rates_while_the_feed_keeps_the_level() {
    let fed = run_hopper(&format!("{DISCHARGE}\n{CONSUME}"), true);
    let unfed = run_hopper(DISCHARGE, false);
    let span = END - START;
    let mass = 1000.0 * std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    println!(
        "fed: discharged {:.6} kg (expected {:.5}), consumed {:.6} kg (expected {:.5}), added \
         {:.5} kg, bed top {:.4} .. {:.4} m; unfed: bed top {:.4} .. {:.4} m; ledger drift \
         {:.3e} J of {:.3e} J dissipated",
        fed.removed[0],
        0.02 * span,
        fed.removed[1],
        0.01 * span,
        fed.added,
        fed.top.0,
        fed.top.1,
        unfed.top.0,
        unfed.top.1,
        fed.drift,
        fed.dissipated
    );
    // Each sink removes whole particles while its budget covers one: within one particle mass.
    assert!((fed.removed[0] - 0.02 * span).abs() <= 0.05 * 0.02 * span);
    assert!((fed.removed[0] - 0.02 * span).abs() <= mass);
    assert!((fed.removed[1] - 0.01 * span).abs() <= 0.05 * 0.01 * span);
    // The feed holds the bed top within a third of a diameter of the stock level, where the
    // discharge alone lowers it by more than two thirds of one.
    assert!(fed.top.0 > 0.12 - 0.002 && fed.top.1 < 0.12 + 0.002);
    assert!(unfed.top.0 < 0.12 - 0.004);
    assert!(fed.added > 0.25 * (fed.removed[0] + fed.removed[1]));
    // The ledger closes with particles coming and going (docs/physics.md, "Energy ledger").
    assert!(fed.drift.abs() <= 0.01 * fed.dissipated);
}

/// Same scenario, 1 or 2 threads: the sources and sinks act identically.
#[test]
fn sources_and_sinks_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let text = hopper(&format!("{DISCHARGE}\n{CONSUME}\n{FEED}"))
                .replace("start = 0.2", "start = 0.0");
            let mut m = build(&text);
            while m.model.system.time() < 0.1 {
                step(&mut m);
            }
            let p = &m.model.system.particles;
            let mut state: Vec<(u64, [u64; 3])> = (0..p.len())
                .map(|i| (p.id[i], p.pos[i].to_array().map(f64::to_bits)))
                .collect();
            state.sort();
            let masses =
                [m.model.system.removed_mass(), m.model.system.added_mass()].map(f64::to_bits);
            (state, masses, m.model.system.energy().total().to_bits())
        })
    };
    let one = run(1);
    assert!(one.1[0] != 0 && one.1[1] != 0, "particles came and went");
    assert!(one == run(2), "1 and 2 threads differ");
}

/// A column 40 × 20 mm across, blown from below at `u` through a plenum z < `plenum` m (a fixed
/// bed of voidage 1, `[[fixed_bed]]`), or straight into the bed when `plenum` is 0.
fn column(plenum: f64, cells_z: usize, particles: &str, u: f64) -> String {
    let top = 0.3 + plenum;
    let bed = if plenum > 0.0 {
        format!(
            "[[fixed_bed]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.04, 0.02, {plenum}]\nvoidage = 1.0\n"
        )
    } else {
        String::new()
    };
    format!(
        r#"
[run]
end_time = 1.0
dt = 2.4e-5

[domain]
min = [0.0, 0.0, 0.0]
max = [0.04, 0.02, {top}]

{particles}

[contact.particle]
stiffness = 300
restitution = 0.9
friction = 0.3

[contact.wall]
stiffness = 300
restitution = 0.9
friction = 0.0

[gas]
density = {AIR_RHO}
viscosity = {AIR_MU}
cells = [4, 1, {cells_z}]

[[gas.inlet]]
face = "z-"
velocity = {u}

[[gas.outlet]]
face = "z+"

[[probe]]
name = "plenum"
position = [0.02, 0.01, {probe}]

{bed}
"#,
        probe = 0.5 * plenum,
    )
}

/// A bubbling bed of 3000 spheres of 3 mm on the wall over a 5 cm plenum, blown at twice the
/// bed's Ergun onset in `coupling.rs` (0.752 m/s): the plenum's pressure, time-averaged, carries
/// the bed's weight per area, as a distributor does.
///
/// What the gas does not carry rests on the wall under the bed: the mean load of the wall
/// springs, k·overlap, equals the support that Newton's law leaves, W + Σm dv/dt − F_gas. That is
/// 2.5% of W here. At 1.25 times the onset, as in `coupling.rs`, this narrow column of slugs
/// leaves 3.1% of its weight on the wall, the same for gas steps at Courant 0.3, 0.6 and 0.9 with
/// either Courant rule, so ΔP·A/W = 0.966–0.971 there.
#[test]
fn a_plenum_under_a_fluidised_bed_carries_its_weight() {
    let particles = "[particles]\ndiameter = 0.003\ndensity = 1000.0\n[[particles.fill]]\n\
                     min = [0.0, 0.0, 0.05]\nmax = [0.04, 0.02, 0.15]\ncount = 3000\n";
    let mut m = build(&column(0.05, 35, particles, 1.5));
    assert_eq!(m.model.system.config().domain_min.z, 0.05);
    assert!(
        m.model.system.config().walls[4],
        "the plenum's top is a wall"
    );
    let weight = m.model.system.particles.mass.iter().sum::<f64>() * G;
    let momentum = |m: &Prepared| -> f64 {
        let p = &m.model.system.particles;
        p.mass.iter().zip(&p.vel).map(|(m, v)| m * v.z).sum()
    };
    let (mut pressure, mut force, mut floor, mut n, mut m0) = (0.0, 0.0, 0.0, 0.0, None);
    while m.model.system.time() < 1.2 {
        step(&mut m);
        if m.model.system.time() >= 0.4 {
            m0.get_or_insert((momentum(&m), m.model.system.time()));
            let c = m.model.coupling.as_ref().unwrap();
            pressure += c.pressure_at([0.02, 0.01, 0.025]);
            let ex = c.exchange();
            force += ex.on_particles.z + ex.pressure_on_particles.z;
            // The wall springs of `[contact.wall]`, stiffness 300 N/m, on the plenum's top.
            let p = &m.model.system.particles;
            floor += (0..p.len())
                .map(|i| 300.0 * (p.radius[i] - (p.pos[i].z - 0.05)).max(0.0))
                .sum::<f64>();
            n += 1.0;
        }
    }
    let (pressure, force) = (pressure / n * 0.04 * 0.02 / weight, force / n / weight);
    let floor = floor / n / weight;
    // Σ m dv/dt = F_gas + F_wall − W: what the wall under the bed carries.
    let (mom0, t0) = m0.unwrap();
    let wall = ((momentum(&m) - mom0) / (m.model.system.time() - t0)) / weight + 1.0 - force;
    println!(
        "plenum: ΔP·A/W = {pressure:.4}, gas force on the bed / W = {force:.4}, the wall \
         carries {wall:.4} of W, its springs {floor:.4}"
    );
    assert!((pressure - 1.0).abs() <= 0.03);
    assert!(
        (wall - floor).abs() <= 0.002,
        "wall {wall}, springs {floor}"
    );
    // The plenum passes the bed's whole gas force on to its pressure.
    assert!((pressure - force).abs() <= 0.01 * force);
    // Nothing below the bed takes momentum: ε = 1 there, and the fixed bed takes none.
    let c = m.model.coupling.as_ref().unwrap();
    assert_eq!(c.exchange().on_fixed_beds.length(), 0.0);
    assert!((0..4).all(|k| c.void_fraction().get(1, 0, k) == 1.0));
}

/// A 1 × 1 × 30 column of 10 mm cells over a frozen slab of 3 mm spheres at voidage `eps`, ending
/// half-way up cell 10, blown at 0.4 m/s (`gas_line` added to `[gas]`), after 3,000 steps.
fn frozen_slab(eps: f64, gas_line: &str) -> Prepared {
    let particles = "[particles]\ndiameter = 0.003\ndensity = 1000.0\nfrozen = true\n\
                     [[particles.insert]]\nposition = [0.02, 0.01, 0.25]\n";
    let text = column(0.0, 35, particles, 0.4).replace(
        "cells = [4, 1, 35]",
        &format!("cells = [1, 1, 30]\n{gas_line}"),
    ) + &format!(
        "[[fixed_bed]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.04, 0.02, 0.105]\nvoidage = {eps}\n"
    );
    let mut m = build(&text);
    for _ in 0..3000 {
        step(&mut m);
    }
    m
}

/// A frozen slab of ε = 0.4 under the gas: Ergun's pressure drop through it, the gas's momentum
/// going to the fixed bed, and a partly covered cell gets its share of the solid.
#[test]
fn a_fixed_bed_gives_ergun_pressure_drop() {
    let (d, u, eps) = (0.003, 0.4, 0.4);
    let m = frozen_slab(eps, "");
    let c = m.model.coupling.as_ref().unwrap();
    let eps_field = c.void_fraction();
    assert!((eps_field.get(0, 0, 3) - eps).abs() < 1e-12);
    assert!((eps_field.get(0, 0, 10) - (1.0 - 0.5 * (1.0 - eps))).abs() < 1e-12);
    // Between the centres of cells 1 and 8, inside the slab.
    let dp = c.pressure_at([0.02, 0.01, 0.015]) - c.pressure_at([0.02, 0.01, 0.085]);
    let expected = ergun(eps, u, d) * 0.07;
    println!("fixed bed ε = {eps}: ΔP = {dp:.4} Pa, Ergun {expected:.4} Pa");
    assert!((dp - expected).abs() <= 1e-3 * expected);
    // The gas's drag goes to the fixed bed: its share balances the gas's, the particle's is nil.
    let ex = c.exchange();
    let sum = ex.on_particles + ex.on_gas + ex.on_boundaries + ex.on_fixed_beds;
    println!(
        "momentum: fixed bed {:.4e} N, imbalance {:.1e} of it",
        ex.on_fixed_beds.z,
        sum.length() / ex.on_fixed_beds.length()
    );
    assert!(ex.on_fixed_beds.z > 0.0);
    assert!(sum.length() <= 1e-12 * ex.on_fixed_beds.length(), "{ex:?}");
}

/// `gas.drag = "blend"` reaches the coupled drag: a frozen slab at the switch, ε = 0.8, under
/// U = 0.4 m/s of air through 3 mm spheres (Re = ρUD/μ = 79.8895, C_D = 1.214156) has the mean
/// of the two laws' gradients. Ergun: 150μ(1−ε)²U/(ε³D²) + 1.75ρ(1−ε)U²/(ε³D) = 53.359375 Pa/m;
/// Wen & Yu: ¾C_D ρ(1−ε)U² ε^−4.7/D = 33.406320 Pa/m; so 43.382848 Pa/m, or 3.036799 Pa between
/// the centres of cells 1 and 8.
#[test]
fn a_blended_drag_gives_the_mean_of_both_laws_at_the_switch() {
    let m = frozen_slab(0.8, "drag = \"blend\"");
    let c = m.model.coupling.as_ref().unwrap();
    let dp = c.pressure_at([0.02, 0.01, 0.015]) - c.pressure_at([0.02, 0.01, 0.085]);
    println!("blended drag at ε = 0.8: ΔP = {dp:.5} Pa, expected 3.036799 Pa");
    assert!((dp - 3.036_799).abs() <= 1e-3 * 3.036_799, "{dp}");
}

/// Two columns of three spheres, at x = 0.01 and 0.03 m; `layer(k)` is the k-th one's height and
/// diameter.
fn two_columns(layer: impl Fn(usize) -> (f64, f64)) -> String {
    let mut inserts = String::from("[particles]\ndiameter = 0.01\ndensity = 1000.0\n");
    for k in 0..3 {
        let (z, d) = layer(k);
        for x in [0.01, 0.03] {
            inserts +=
                &format!("[[particles.insert]]\nposition = [{x}, 0.01, {z}]\ndiameter = {d}\n");
        }
    }
    inserts
}

/// A 0.04 × 0.02 × 0.1 m column of 20 mm cells holding `particles`, under a 2 cm slab of
/// `voidage = "initial"`.
fn initial_slab(particles: &str) -> String {
    column(0.0, 5, particles, 0.0)
        .replace("max = [0.04, 0.02, 0.3]", "max = [0.04, 0.02, 0.1]")
        .replace("cells = [4, 1, 5]", "cells = [2, 1, 5]")
        + "[[fixed_bed]]\nmin = [0.0, 0.0, 0.08]\nmax = [0.04, 0.02, 0.1]\nvoidage = \"initial\"\n"
}

/// `voidage = "initial"`: the mean ε of the gas cells wholly inside the particles' box and below
/// the top of the highest particle. One sphere sits in each 20 mm cell: 10 mm ones in two layers,
/// 15 mm ones in a third, whose cells reach above the bed top (0.0575 m), so only the two lower
/// layers count; a slab at the top takes the third layers' voidage.
#[test]
fn initial_voidage_is_the_mean_of_the_cells_inside_the_bed() {
    let inserts = two_columns(|k| (0.01 + 0.02 * k as f64, if k == 2 { 0.015 } else { 0.01 }));
    let text = initial_slab(&inserts);
    let sc = parse_str("initial.toml", &text, &[]).unwrap();
    let m = prepare(&sc).unwrap();
    let expected = 1.0 - std::f64::consts::PI * 0.01f64.powi(3) / 6.0 / 0.02f64.powi(3);
    let got = m.derived.fixed_bed_voidage[0];
    println!("initial voidage {got:.6}, expected {expected:.6}");
    assert!((got - expected).abs() < 1e-12);
    let eps = m.model.coupling.as_ref().unwrap().void_fraction();
    assert!(
        (eps.get(0, 0, 4) - expected).abs() < 1e-12,
        "the slab's cells"
    );
    assert!(
        eps.get(0, 0, 2) < expected,
        "the larger spheres of the third layer"
    );
    // A bed less than a cell deep has no cell inside it: "initial" is undefined.
    let one = "[particles]\ndiameter = 0.01\ndensity = 1000.0\n\
               [[particles.insert]]\nposition = [0.01, 0.01, 0.005]\n";
    let shallow = initial_slab(one);
    let sc = parse_str("initial.toml", &shallow, &[]).unwrap();
    let err = prepare(&sc)
        .err()
        .expect("no cell lies inside the bed")
        .to_string();
    assert!(
        err.contains("fixed_bed.0.voidage: \"initial\" is the mean voidage"),
        "{err}"
    );
}

/// `"initial"` is the bed the blast meets: a fill settles first, so the fixed bed takes the mean
/// voidage of the particles as they lie at the first gas step from the inlet's `start` on, not of
/// the fill they fell from (which `raceway check` shows provisionally).
#[test]
fn initial_voidage_is_taken_when_the_blast_starts() {
    // Two columns of three 10 mm spheres, 7 mm apart, falling onto the floor of 20 mm cells.
    let inserts = two_columns(|k| (0.012 + 0.017 * k as f64, 0.01));
    let text = initial_slab(&inserts).replace("velocity = 0\n", "velocity = 0\nstart = 0.3\n");
    let mut m = build(&text);
    let (lo, hi) = (glam::DVec3::ZERO, glam::DVec3::new(0.04, 0.02, 0.08));
    let grid = m.model.coupling.as_ref().unwrap().gas().grid().clone();
    let placed =
        sim::coupling::initial_bed_voidage(&grid, &m.model.system.particles, lo, hi).unwrap();
    assert_eq!(m.derived.fixed_bed_voidage, vec![placed]);
    let dt = m.derived.dt;
    let (mut resolved, mut expected) = (None, 0.0);
    while m.model.system.time() < 0.4 && resolved.is_none() {
        // `common::step` taken apart, to see the particles the coupling resolves against.
        expected =
            sim::coupling::initial_bed_voidage(&grid, &m.model.system.particles, lo, hi).unwrap();
        let before = m.model.system.time();
        let c = m.model.coupling.as_mut().unwrap();
        c.before_dem_step(&mut m.model.system, dt).unwrap();
        if c.fixed_bed_voidage()[0] != placed {
            resolved = Some(before);
        }
        m.model.system.step(dt).unwrap();
    }
    let at = resolved.expect("the fixed bed's voidage was never resolved");
    let got = m.model.coupling.as_ref().unwrap().fixed_bed_voidage()[0];
    println!(
        "fixed bed voidage: placed {placed:.6}, at t = {at:.5} s {got:.6} (settled {expected:.6})"
    );
    assert!((0.3..0.3 + 100.0 * dt).contains(&at), "resolved at {at} s");
    assert!((got - expected).abs() < 1e-12);
    assert!(
        (got - placed).abs() > 0.01,
        "the bed did not change as it settled"
    );
}

/// `series.csv` carries `added_energy`, `removed_mass` and `added_mass` after the ledger's
/// columns, and `ledger_total` closes with them.
#[test]
fn series_has_the_mass_columns() {
    let text = hopper(&format!("{DISCHARGE}\n{FEED}"))
        .replace("start = 0.2", "start = 0.0")
        .replace("end_time = 1.0", "end_time = 0.05");
    let sc = parse_str("sources-series.toml", &text, &[]).unwrap();
    let out = std::env::temp_dir().join(format!("raceway-sources-series-{}", std::process::id()));
    let stop = std::sync::atomic::AtomicBool::new(false);
    sim::run::run(&sc, prepare(&sc).unwrap(), &out, &mut |_| {}, &stop).unwrap();
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    assert_eq!(header, sim::output::SERIES_COLUMNS);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let last: Vec<f64> = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let first: Vec<f64> = series
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // 0.05 s at 0.02 kg/s is 8.8 particles of 0.113 g: 8 whole ones.
    let mass = 1000.0 * std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    assert!((last[col("removed_mass")] - 8.0 * mass).abs() < 1e-12);
    assert!(last[col("added_mass")] > 0.0 && last[col("added_energy")] > 0.0);
    let terms = [
        "kinetic_energy",
        "potential_energy",
        "elastic_energy",
        "dissipated_energy",
        "removed_energy",
    ];
    let total = terms.iter().map(|t| last[col(t)]).sum::<f64>()
        - last[col("gas_work")]
        - last[col("added_energy")];
    assert!((total - last[col("ledger_total")]).abs() <= 1e-12 * total.abs());
    assert!(
        (last[col("ledger_total")] - first[col("ledger_total")]).abs()
            <= 1e-3 * first[col("ledger_total")]
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// A run stopped and resumed from its checkpoint takes particles out and puts them in exactly as
/// one never stopped: the sources' budgets and batches travel in the checkpoint.
#[test]
fn resumed_sources_continue_row_for_row() {
    let text = hopper(&format!("{DISCHARGE}\n{CONSUME}\n{FEED}"))
        .replace("start = 0.2", "start = 0.0")
        .replace("end_time = 1.0", "end_time = 0.06");
    let dir = |name: &str| {
        std::env::temp_dir().join(format!("raceway-sources-{name}-{}", std::process::id()))
    };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let sc = parse_str("resume.toml", &text, &[]).unwrap();
    let whole = dir("whole");
    sim::run::run(&sc, prepare(&sc).unwrap(), &whole, &mut |_| {}, &stop).unwrap();
    let half = parse_str("resume.toml", &text, &["run.end_time=0.0305".into()]).unwrap();
    let split = dir("split");
    sim::run::run(&half, prepare(&half).unwrap(), &split, &mut |_| {}, &stop).unwrap();
    sim::run::resume(
        &split,
        sim::run::ResumeOptions {
            end_time: Some(0.06),
            other_build: false,
        },
        &mut |_| {},
        &stop,
    )
    .unwrap();
    let series = |d: &std::path::Path| std::fs::read_to_string(d.join("series.csv")).unwrap();
    let (a, b) = (series(&whole), series(&split));
    let col = |s: &str, name: &str| -> f64 {
        let header: Vec<&str> = s.lines().next().unwrap().split(',').collect();
        let k = header.iter().position(|h| *h == name).unwrap();
        s.lines()
            .last()
            .unwrap()
            .split(',')
            .nth(k)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(col(&a, "removed_mass") > 0.0 && col(&a, "added_mass") > 0.0);
    assert_eq!(a, b);
    for d in [whole, split] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// A consume of zone "raceway" (the default with a tuyere) in the golden tuyere slot, its box over
/// the whole bed above the discharge: it starts with the blast (5 ms; no `start` given), keeps
/// its rate, and takes only particles whose cells lie in the cavity or the layer of cells around
/// it ([`sim::raceway::burn_zone`]), from the void fraction the coupling holds at that step.
#[test]
fn a_raceway_consume_burns_in_and_around_the_cavity_from_the_blast_on() {
    let text = include_str!("../../../tests/scenarios/golden/tuyere-slot.toml")
        .replace("end_time = 0.06", "end_time = 0.1")
        + r#"
[[consume]]
min = [0.0, 0.0, 0.02]
max = [0.12, 0.02, 0.16]
rate = 0.02
"#;
    let mut m = build(&text);
    let e0 = m.model.system.energy();
    let (rate, blast, end) = (0.02, 0.005, 0.1);
    let mut zone = Vec::new();
    let mut burnt = 0;
    // Σ z of the burnt particles as they went: their potential energy over m·g.
    let mut burnt_heights = 0.0;
    let mut outside_box_zone = 0;
    while m.model.system.time() < end {
        let t = m.model.system.time();
        let before: std::collections::HashMap<u64, [f64; 3]> = (0..m.model.system.particles.len())
            .map(|i| {
                (
                    m.model.system.particles.id[i],
                    m.model.system.particles.pos[i].to_array(),
                )
            })
            .collect();
        let c = m.model.coupling.as_ref().unwrap();
        let grid = c.gas().grid().clone();
        let openings: Vec<_> = c
            .gas()
            .boundary_conditions()
            .tuyeres
            .iter()
            .map(Into::into)
            .collect();
        sim::raceway::burn_zone(c.void_fraction(), &grid, &openings, 0.6, &mut zone);
        step(&mut m);
        let p = &m.model.system.particles;
        let after: std::collections::HashSet<u64> = p.id.iter().copied().collect();
        for (id, x) in before.iter().filter(|(id, _)| !after.contains(id)) {
            if x[2] < 0.02 {
                continue; // the discharge's
            }
            assert!(
                t >= blast - 1e-12,
                "particle {id} consumed at t = {t}, before the blast"
            );
            let cell = grid.cell_containing(*x);
            let n = grid.n;
            if !zone[cell[0] + n[0] * (cell[1] + n[1] * cell[2])] {
                outside_box_zone += 1;
            }
            burnt += 1;
            burnt_heights += x[2];
        }
    }
    let removed = m.model.sources.removed_by_sink()[1];
    let mass = 1000.0 * std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    let expected = rate * (m.model.system.time() - blast);
    assert_eq!(
        outside_box_zone, 0,
        "{outside_box_zone} of {burnt} burnt outside the zone"
    );
    assert!(burnt >= 10, "only {burnt} particles burnt");
    assert!(
        (removed - expected).abs() <= mass * (1.0 + 1e-9),
        "consumed {removed} kg, expected {expected} kg within one particle ({mass} kg)"
    );
    // The ledger closes with the burnt particles' energy carried out (docs/physics.md, "Energy
    // ledger"), as with the box sinks.
    let e = m.model.system.energy();
    let (drift, dissipated) = (e.total() - e0.total(), e.dissipated - e0.dissipated);
    // At least their potential energy left with the burnt particles: more than the bound below,
    // so a consume that dropped it from the ledger would break the bound.
    let carried = mass * 9.81 * burnt_heights;
    assert!(
        carried > 0.01 * dissipated,
        "the burnt particles carried {carried:.3e} J, within the bound of {dissipated:.3e} J"
    );
    assert!(
        drift.abs() <= 0.01 * dissipated,
        "ledger drift {drift:.3e} J against {dissipated:.3e} J dissipated"
    );
}

/// A frozen bed in still gas under an outlet, with a consume and a discharge taking particles
/// out and a feed putting them in: the gas takes each as converted in place, so it stays still.
/// The bed does not move, so every change of ε is a source's, and the known answer is no flow.
#[test]
fn particles_taken_out_or_put_in_move_no_gas() {
    let gas = "[gas]\ndensity = 1.2\nviscosity = 1.8e-5\ncells = [6, 1, 20]\n\
               [[gas.outlet]]\nface = \"z+\"\n";
    let text = hopper(&format!("{DISCHARGE}\n{CONSUME}\n{FEED}\n{gas}"))
        .replace("density = 1000.0", "density = 1000.0\nfrozen = true")
        .replace("start = 0.2", "start = 0.0")
        .replace("stock_level = 0.12", "stock_level = 0.15");
    let mut m = build(&text);
    let (mut largest_p, mut largest_u) = (0.0_f64, 0.0_f64);
    let n0 = m.model.system.particles.len();
    while m.model.system.time() < 0.2 {
        step(&mut m);
        let gas = m.model.coupling.as_ref().unwrap().gas();
        largest_p = gas
            .pressure()
            .values()
            .fold(largest_p, |a, p| a.max(p.abs()));
        for f in [
            gas.u().values().collect::<Vec<_>>(),
            gas.w().values().collect(),
        ] {
            largest_u = f.iter().fold(largest_u, |a, u| a.max(u.abs()));
        }
    }
    let removed: f64 = m.model.sources.removed_by_sink().iter().sum();
    let one = 1000.0 * std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    assert!(removed > 10.0 * one, "only {removed} kg taken out");
    assert!(m.model.system.added_mass() > 0.0, "the feed added nothing");
    assert_ne!(m.model.system.particles.len(), n0);
    // Round-off, not a flow. Taken as solid that moved instead, the same removals drove up to
    // 84 Pa and 3.9 m/s here (and, with no outlet, 78 kPa: a closed box has no incompressible
    // flow that fills a vanished volume).
    assert!(largest_p < 1e-9, "pressure up to {largest_p} Pa");
    assert!(largest_u < 1e-9, "gas velocity up to {largest_u} m/s");
}
