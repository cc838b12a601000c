//! Closed-form checks of the gas–particle coupling (docs/physics.md, "The gas and its coupling"):
//! void fraction, momentum exchange, Ergun through a frozen bed, a fluidised bed carrying its
//! weight, the terminal velocity of one sphere, and the coupled energy ledger.

mod common;

use common::{build, ergun, step, AIR_MU, AIR_RHO, G};
use sim::build::Prepared;

fn sphere_volume(d: f64) -> f64 {
    std::f64::consts::PI * d * d * d / 6.0
}

/// A column blown from below, with a probe on the distributor and one at the outlet.
fn column(
    box_max: [f64; 3],
    cells: [usize; 3],
    particles: &str,
    inlet: f64,
    extra: &str,
) -> String {
    format!(
        r#"
[run]
end_time = 1.0
{extra}

[domain]
min = [0.0, 0.0, 0.0]
max = [{}, {}, {}]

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
cells = [{}, {}, {}]

[[gas.inlet]]
face = "z-"
velocity = {inlet}

[[gas.outlet]]
face = "z+"

[[probe]]
name = "distributor"
position = [{}, {}, 0.0]
"#,
        box_max[0],
        box_max[1],
        box_max[2],
        cells[0],
        cells[1],
        cells[2],
        0.5 * box_max[0],
        0.5 * box_max[1],
    )
}

#[test]
fn void_fraction_conserves_particle_volume() {
    // A thin slot, one cell across its depth, with particles everywhere, walls included.
    let text = column(
        [0.1, 0.03, 0.2],
        [10, 1, 20],
        r#"
[particles]
diameter = 0.006
density = 1000.0

[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.03, 0.2]
count = 600
"#,
        0.0,
        "",
    );
    let m = build(&text);
    let c = m.model.coupling.as_ref().unwrap();
    let total: f64 = m.model.system.particles.radius.len() as f64 * sphere_volume(0.006);
    let grid = c.gas().grid();
    let from_eps: f64 = c
        .void_fraction()
        .values()
        .map(|e| (1.0 - e) * grid.cell_volume())
        .sum();
    assert!(
        (c.grid_solid_volume() - total).abs() <= 1e-12 * total,
        "grid holds {} m³ of {} m³",
        c.grid_solid_volume(),
        total
    );
    // No cell reaches the clamp here, so the field itself conserves volume.
    assert!((from_eps - total).abs() <= 1e-12 * total);
}

#[test]
fn void_fraction_of_single_spheres_is_exact() {
    // One sphere inside a cell of a one-cell-deep slot: the cell holds all of it. One sphere
    // centred on a cell face along x: half on each side (spherical segments, h = 0).
    let text = column(
        [0.1, 0.03, 0.1],
        [10, 1, 10],
        r#"
[particles]
diameter = 0.006
density = 1000.0

[[particles.insert]]
position = [0.015, 0.015, 0.055]

[[particles.insert]]
position = [0.05, 0.015, 0.025]
"#,
        0.0,
        "",
    );
    let m = build(&text);
    let c = m.model.coupling.as_ref().unwrap();
    let vc = c.gas().grid().cell_volume();
    let vp = sphere_volume(0.006);
    let eps = c.void_fraction();
    assert!((eps.get(1, 0, 5) - (1.0 - vp / vc)).abs() < 1e-15);
    for i in [4, 5] {
        assert!((eps.get(i, 0, 2) - (1.0 - 0.5 * vp / vc)).abs() < 1e-15);
    }
    // The sphere off-centre by r/2 across the face at z = 0.03 (h = r/2 below it): 0.84375 of
    // it in the lower cell (spherical segment, by hand).
    let text = text.replace("[0.05, 0.015, 0.025]", "[0.05, 0.015, 0.0285]");
    let m = build(&text);
    let eps = m.model.coupling.as_ref().unwrap().void_fraction();
    // It is also halved across x = 0.05, so sum the two x cells.
    let below = 1.0 - eps.get(4, 0, 2) + 1.0 - eps.get(5, 0, 2);
    let above = 1.0 - eps.get(4, 0, 3) + 1.0 - eps.get(5, 0, 3);
    assert!((below * vc / vp - 0.84375).abs() < 1e-12);
    assert!((above * vc / vp - 0.15625).abs() < 1e-12);
}

/// Random velocities from a fixed sequence, so that the exchange is not symmetric by accident.
fn wobble(k: usize) -> f64 {
    ((k as f64 * 12.9898).sin() * 43758.5453).fract()
}

#[test]
fn momentum_exchange_balances_to_round_off() {
    // Particles well inside a 3D grid: all their drag goes to faces the gas solves.
    let mut inserts = String::from("[particles]\ndiameter = 0.004\ndensity = 1000.0\n");
    for k in 0..40 {
        inserts += &format!(
            "[[particles.insert]]\nposition = [{}, {}, {}]\nvelocity = [{}, {}, {}]\n",
            0.021 + 0.006 * (k % 4) as f64,
            0.021 + 0.006 * ((k / 4) % 4) as f64,
            0.031 + 0.006 * (k / 16) as f64,
            wobble(5 * k),
            wobble(5 * k + 1),
            wobble(5 * k + 2),
        );
    }
    let text = column([0.06, 0.06, 0.12], [6, 6, 12], &inserts, 0.8, "");
    let mut m = build(&text);
    for _ in 0..400 {
        step(&mut m);
    }
    let ex = m.model.coupling.as_ref().unwrap().exchange();
    assert!(ex.on_particles.length() > 1e-6, "the gas moves: {ex:?}");
    assert_eq!(ex.on_boundaries.length(), 0.0);
    let imbalance = (ex.on_particles + ex.on_gas).length();
    assert!(imbalance <= 1e-12 * ex.on_particles.length(), "{ex:?}");

    // A bed on the distributor and against the walls: walls take their share, the rest balances.
    let text = column(
        [0.06, 0.03, 0.12],
        [6, 1, 12],
        "[particles]\ndiameter = 0.004\ndensity = 1000.0\n[[particles.fill]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.06, 0.03, 0.05]\ncount = 800\n",
        1.0,
        "",
    );
    let mut m = build(&text);
    for _ in 0..400 {
        step(&mut m);
    }
    let ex = m.model.coupling.as_ref().unwrap().exchange();
    let sum = ex.on_particles + ex.on_gas + ex.on_boundaries;
    assert!(sum.length() <= 1e-12 * ex.on_particles.length(), "{ex:?}");
}

#[test]
fn ergun_pressure_drop_through_a_frozen_bed() {
    let d = 0.003;
    let u = 0.4;
    let text = column(
        [0.02, 0.02, 0.2],
        [1, 1, 20],
        &format!(
            "[particles]\ndiameter = {d}\ndensity = 1000.0\nfrozen = true\n\
             [[particles.fill]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.12]\ncount = 1800\n"
        ),
        u,
        "",
    );
    let mut m = build(&text);
    for _ in 0..3000 {
        step(&mut m);
    }
    let c = m.model.coupling.as_ref().unwrap();
    let (gas, eps) = (c.gas(), c.void_fraction());
    // Between the centres of layers 2 and 9, well inside the bed.
    let (k1, k2) = (2, 9);
    let dp = gas.pressure().get(0, 0, k1) - gas.pressure().get(0, 0, k2);
    let mean_eps = (k1..=k2).map(|k| eps.get(0, 0, k)).sum::<f64>() / (k2 - k1 + 1) as f64;
    let length = (k2 - k1) as f64 * 0.01;
    let expected = ergun(mean_eps, u, d) * length;
    // The discrete balance: each face carries half the drag of each of its two cells, each with
    // its own ε, and the gas, which fills ε_f of the face, turns that drag into its pressure
    // gradient: Δp_f = ½(E_L ε_L + E_R ε_R)Δz/ε_f with E = Ergun's gradient. What is left (a few
    // 1e-4 here) is the gas's inertia as it speeds up and slows down through layers of different
    // voidage (∇·(εuu)), which Ergun's formula leaves out.
    let face_sum: f64 = (k1 + 1..=k2)
        .map(|k| {
            let (el, er) = (eps.get(0, 0, k - 1), eps.get(0, 0, k));
            0.5 * (ergun(el, u, d) * el + ergun(er, u, d) * er) / (0.5 * (el + er)) * 0.01
        })
        .sum();
    println!(
        "ε = {mean_eps:.4}: ΔP = {dp:.4} Pa, Ergun {expected:.4} Pa, discrete {face_sum:.4} Pa"
    );
    assert!((0.3..0.5).contains(&mean_eps));
    assert!((dp - expected).abs() <= 0.05 * expected);
    assert!((dp - face_sum).abs() <= 1e-3 * face_sum);

    // A probe (the `pressure_<name>` columns) reads this field: at a cell's centre the cell's
    // pressure, halfway between two centres their mean, and between two points inside the bed
    // Ergun's gradient over their distance.
    let p = |z: f64| gas.pressure_at([0.01, 0.01, z]);
    let cell = |k: usize| gas.pressure().get(0, 0, k);
    for k in [k1, k2] {
        let z = (k as f64 + 0.5) * 0.01;
        assert!(
            (p(z) - cell(k)).abs() <= 1e-9 * cell(k).abs(),
            "centre of layer {k}"
        );
    }
    let midway = 0.5 * (cell(5) + cell(6));
    assert!((p(0.06) - midway).abs() <= 1e-9 * midway.abs());
    let probed = p(0.03) - p(0.09);
    let eps_between = (3..=8).map(|k| eps.get(0, 0, k)).sum::<f64>() / 6.0;
    let ergun_between = ergun(eps_between, u, d) * 0.06;
    println!("probes 0.03 and 0.09 m: ΔP = {probed:.4} Pa, Ergun {ergun_between:.4} Pa");
    assert!((probed - ergun_between).abs() <= 0.05 * ergun_between);

    // The blast energy (paper eq. 18) in the steady state, against (½ρ_g u_i² + p)·V̇ computed
    // here: the superficial inflow u through the 0.02 × 0.02 m face, V̇ = u·A, the interstitial
    // velocity u_i = u/ε and the pressure of the cell behind the face.
    let (eps0, p0) = (eps.get(0, 0, 0), cell(0));
    let power = (0.5 * AIR_RHO * (u / eps0).powi(2) + p0) * u * 0.02 * 0.02;
    let (e0, t0) = (c.blast_energy(), m.model.system.time());
    for _ in 0..500 {
        step(&mut m);
    }
    let c = m.model.coupling.as_ref().unwrap();
    let booked = (c.blast_energy() - e0) / (m.model.system.time() - t0);
    println!("blast power: booked {booked:.6e} W, (½ρu² + p)·V̇ = {power:.6e} W");
    assert!((booked - power).abs() <= 1e-3 * power);
}

/// What a blown column does, time-averaged over `[from, to]` s.
struct Blown {
    /// Distributor pressure times area over the bed's weight.
    pressure: f64,
    /// Gas force on the particles over their weight.
    force: f64,
    /// Mean voidage of each 10 mm layer, bottom up, at the end.
    layers: Vec<f64>,
    /// Weight per area, Pa.
    weight_per_area: f64,
}

impl Blown {
    /// The voidage of the packed bed: the mean over the layers it fills, leaving out the bottom
    /// one (loosened by the wall) and the partly filled top one.
    fn packed_voidage(&self) -> f64 {
        let inner: Vec<f64> = self.layers[1..]
            .iter()
            .copied()
            .take_while(|&e| e < 0.5)
            .collect();
        inner.iter().sum::<f64>() / inner.len() as f64
    }
}

/// `text` with `m` gas steps per exchange with the particles.
fn with_substeps(text: &str, m: usize) -> String {
    text.replace("[[gas.inlet]]", &format!("substeps = {m}\n[[gas.inlet]]"))
}

/// A bed of 3000 spheres of 3 mm, about 9 cm deep, in a column 40 × 20 mm across, `across`
/// cells along x, with `m` gas steps per exchange.
fn blow(u: f64, across: usize, from: f64, to: f64, m: usize) -> Blown {
    let text = column(
        [0.04, 0.02, 0.3],
        [across, 1, 30],
        "[particles]\ndiameter = 0.003\ndensity = 1000.0\n[[particles.fill]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.04, 0.02, 0.1]\ncount = 3000\n",
        u,
        "dt = 2.4e-5",
    );
    let mut m = build(&with_substeps(&text, m));
    let weight: f64 = m.model.system.particles.mass.iter().sum::<f64>() * G;
    let (mut p_sum, mut f_sum, mut n) = (0.0, 0.0, 0.0);
    let momentum = |m: &Prepared| -> f64 {
        let p = &m.model.system.particles;
        p.mass.iter().zip(&p.vel).map(|(m, v)| m * v.z).sum()
    };
    let mut m0 = None;
    while m.model.system.time() < to {
        step(&mut m);
        if m.model.system.time() >= from {
            m0.get_or_insert((momentum(&m), m.model.system.time()));
            let c = m.model.coupling.as_ref().unwrap();
            p_sum += c.pressure_at([0.02, 0.01, 0.0]);
            let ex = c.exchange();
            f_sum += ex.on_particles.z + ex.pressure_on_particles.z;
            n += 1.0;
        }
    }
    let (mom0, t0) = m0.unwrap();
    let dpdt = (momentum(&m) - mom0) / (m.model.system.time() - t0);
    // Σ m dv/dt = F_gas + F_walls − W (buoyancy is in F_gas).
    let wall = (dpdt + weight - f_sum / n) / weight;
    println!(
        "u = {u} m/s: the walls carry {wall:.4} of the weight (the distributor: particles resting \
         on it or raining onto it); momentum rate {:.4} of it",
        dpdt / weight
    );
    let eps = m.model.coupling.as_ref().unwrap().void_fraction();
    let layers = (0..30)
        .map(|k| (0..across).map(|i| eps.get(i, 0, k)).sum::<f64>() / across as f64)
        .collect();
    Blown {
        pressure: p_sum / n * 0.04 * 0.02 / weight,
        force: f_sum / n / weight,
        layers,
        weight_per_area: weight / (0.04 * 0.02),
    }
}

/// Minimum fluidisation from Ergun: the u at which Ergun's gradient carries the bed's weight per
/// volume, (1 − ε)(ρ_p − ρ_g)g (Kunii & Levenspiel, eq. 3.19 with sphericity 1).
fn ergun_umf(eps: f64, d: f64, rho_p: f64) -> f64 {
    let weight = (1.0 - eps) * (rho_p - AIR_RHO) * G;
    let (mut lo, mut hi) = (0.0, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ergun(eps, mid, d) < weight {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn fluidisation_starts_at_the_ergun_velocity_and_then_carries_the_weight() {
    // Below u_mf the bed stays packed and the pressure drop follows Ergun layer by layer with
    // the code's own voidage (one cell across, so that the layers are in series).
    let below = blow(0.6, 1, 0.3, 0.5, 1);
    let through_layers = |u: f64| {
        below
            .layers
            .iter()
            .map(|&e| ergun(e, u, 0.003) * 0.01)
            .sum::<f64>()
            / below.weight_per_area
    };
    let packed = through_layers(0.6);
    println!(
        "at 0.6 m/s: ΔP·A/W = {:.4}, Ergun through the layers {packed:.4}, F/W = {:.4}",
        below.pressure, below.force
    );
    assert!(packed < 0.9, "the bed is packed at 0.6 m/s");
    assert!((below.pressure - packed).abs() <= 0.05 * packed);
    // The bed lifts where Ergun through its layers reaches its weight. That is near the
    // textbook u_mf of its inner voidage; a little above it, because the layer holding the
    // bed's surface is only partly filled and so, averaged over the cell, offers less resistance
    // than the packing it holds.
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if through_layers(mid) < 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let onset = 0.5 * (lo + hi);
    let eps = below.packed_voidage();
    let u_mf = ergun_umf(eps, 0.003, 1000.0);
    println!("inner ε = {eps:.4}: Ergun u_mf = {u_mf:.4} m/s, onset {onset:.4} m/s");
    assert!((onset / u_mf - 1.0).abs() < 0.1);
    // Above it the bed is fluidised, bubbles, and carries its weight (time-averaged), whether
    // the particles exchange with the gas at every gas step or at every second one.
    for m in [1, 2] {
        let above = blow(1.25 * onset, 4, 0.4, 1.2, m);
        println!(
            "at 1.25 onset, {m} gas steps per exchange: ΔP·A/W = {:.4}, F/W = {:.4}",
            above.pressure, above.force
        );
        assert!((above.pressure - 1.0).abs() <= 0.03);
        assert!((above.force - 1.0).abs() <= 0.03);
    }
}

/// The onset measured, not computed: how much of the bed's weight the gas carries (the
/// distributor pressure times the area, over the weight) in [`blow`]'s bed at 0.9 and 1.1 times
/// the textbook u_mf of its packed voidage (Ergun's, [`ergun_umf`]). Below the onset the floor
/// carries the rest of the weight; above it the gas carries all of it but for the few per cent
/// of particles raining onto the floor. So the bed lifts between 0.9 and 1.1 u_mf.
#[test]
fn the_bed_lifts_between_0_9_and_1_1_of_the_minimum_fluidisation_velocity() {
    let u_mf = ergun_umf(blow(0.6, 1, 0.3, 0.5, 1).packed_voidage(), 0.003, 1000.0);
    let carried = |f: f64| blow(f * u_mf, 1, 0.3, 0.6, 1).pressure;
    let (below, above) = (carried(0.9), carried(1.1));
    println!(
        "u_mf = {u_mf:.4} m/s; the gas carries {below:.4} of the weight at 0.9 u_mf, {above:.4} \
         at 1.1 u_mf"
    );
    assert!(below < 0.9, "the gas carries the bed at 0.9 u_mf");
    assert!(
        (above - 1.0).abs() <= 0.03,
        "the gas does not carry the bed at 1.1 u_mf"
    );
}

/// Terminal slip of a sphere by Schiller & Naumann (1933), C_D = 24(1 + 0.15 Re^0.687)/Re (paper
/// eq. 5): (ρ_p − ρ_g)V g = ½ρ_g v² (πd²/4) C_D, solved by bisection.
fn schiller_naumann_terminal(d: f64, rho_p: f64) -> f64 {
    let excess = (rho_p - AIR_RHO) * sphere_volume(d) * G;
    let drag = |v: f64| {
        let re = AIR_RHO * v * d / AIR_MU;
        0.5 * AIR_RHO * v * v * std::f64::consts::PI * d * d / 4.0
            * 24.0
            * (1.0 + 0.15 * re.powf(0.687))
            / re
    };
    let (mut lo, mut hi) = (1e-6, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if drag(mid) < excess {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn single_sphere_reaches_schiller_naumann_terminal_velocity() {
    let (d, rho_p) = (2e-4, 1000.0);
    let v_t = schiller_naumann_terminal(d, rho_p);
    // An updraft of 0.9 v_t keeps the sphere in the column while it settles at 0.1 v_t.
    let text = column(
        [0.01, 0.01, 0.3],
        [1, 1, 30],
        &format!(
            "[particles]\ndiameter = {d}\ndensity = {rho_p}\n\
             [[particles.insert]]\nposition = [0.005, 0.005, 0.2]\n"
        ),
        0.9 * v_t,
        "",
    )
    .replace("stiffness = 300", "stiffness = 1e-4");
    let mut m = build(&text);
    while m.model.system.time() < 1.0 {
        step(&mut m);
    }
    let p = &m.model.system.particles;
    let c = m.model.coupling.as_ref().unwrap();
    let gas = c.gas().velocity_at(p.pos[0].to_array());
    let slip = gas[2] - p.vel[0].z;
    let re = AIR_RHO * v_t * d / AIR_MU;
    println!("v_t = {v_t:.5} m/s (Re = {re:.2}); slip = {slip:.5} m/s");
    assert!(re > 1.0, "beyond Stokes, where the correction matters");
    assert!((slip - v_t).abs() <= 0.01 * v_t);
}

/// The column of [`bubbling`], at rest, with `m` gas steps per exchange.
fn bubbling_column(u: f64, m: usize) -> String {
    let text = column(
        [0.04, 0.02, 0.25],
        [4, 1, 25],
        "[particles]\ndiameter = 0.003\ndensity = 1000.0\n[[particles.fill]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.04, 0.02, 0.05]\ncount = 1500\n",
        u,
        "dt = 2.4e-5",
    );
    with_substeps(&text, m)
}

/// A bubbling column of 1500 spheres blown at `u` for `t` s, `m` gas steps per exchange.
fn bubbling(u: f64, t: f64, m: usize) -> Prepared {
    let mut model = build(&bubbling_column(u, m));
    while model.model.system.time() < t {
        step(&mut model);
    }
    model
}

#[test]
fn coupled_energy_ledger_closes() {
    // Kinetic + potential + elastic + dissipated − gas work stays constant (docs/physics.md,
    // "Energy ledger"): the gas force is held over each DEM sub-cycle and its work booked as F·Δx,
    // like gravity's, whatever the gas steps per sub-cycle.
    for m in [1, 2] {
        let initial = build(&bubbling_column(1.3, m)).model.system.energy();
        let e = bubbling(1.3, 0.5, m).model.system.energy();
        let drift = e.total() - initial.total();
        println!(
            "{m} gas steps per exchange: gas work {:.4e} J, dissipated {:.4e} J, kinetic {:.4e} J: \
             drift {drift:.3e} J",
            e.external_work,
            e.dissipated,
            e.kinetic()
        );
        assert!(e.external_work > 1e-3, "the gas does work");
        assert!(drift.abs() <= 0.01 * e.external_work);
    }
}

#[test]
fn coupled_results_do_not_depend_on_thread_count() {
    let run = |threads: usize, m: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let model = bubbling(1.3, 0.12, m);
            let c = model.model.coupling.as_ref().unwrap();
            let p = &model.model.system.particles;
            let mut bits: Vec<u64> = p
                .pos
                .iter()
                .chain(&p.vel)
                .flat_map(|v| v.to_array())
                .map(f64::to_bits)
                .collect();
            bits.extend(c.gas().pressure().values().map(f64::to_bits));
            bits.push(model.model.system.energy().external_work.to_bits());
            bits.push(c.blast_energy().to_bits());
            bits
        })
    };
    let every_step = run(1, 1);
    assert!(every_step == run(2, 1), "1 and 2 threads differ");
    let every_second = run(1, 2);
    assert!(
        every_second == run(2, 2),
        "1 and 2 threads differ with two gas steps per exchange"
    );
    assert!(every_step != every_second, "gas.substeps changes nothing");
}

/// A gas that needs a shorter step than the DEM's: a 50 m/s updraft through 1 mm cells asks for
/// 0.9 mm / 50 m/s = 1.8e-5 s against the DEM's 1e-4 s, so each DEM step takes as many gas steps
/// as the Courant limit needs, and the column carries the updraft. A gas a hundred times too fast
/// for the DEM step stops the run, saying so.
#[test]
fn a_gas_faster_than_the_dem_step_takes_more_gas_steps() {
    let text = |u: f64| {
        column(
            [0.01, 0.01, 0.05],
            [1, 1, 50],
            "[particles]\ndiameter = 2e-4\ndensity = 1000.0\n\
             [[particles.insert]]\nposition = [0.005, 0.005, 0.0001]\n",
            u,
            "dt = 1e-4",
        )
        .replace("stiffness = 300", "stiffness = 1e-4")
    };
    let mut m = build(&text(50.0));
    for _ in 0..20 {
        step(&mut m);
    }
    let c = m.model.coupling.as_ref().unwrap();
    let limit = c.gas().max_stable_dt(c.void_fraction());
    let per_dem_step = (1e-4 / limit).ceil();
    let (gas_steps, _) = c.gas_steps();
    println!("limit {limit:.3e} s: {gas_steps} gas steps in 20 DEM steps");
    assert!(per_dem_step >= 6.0, "{limit}");
    // One sub-cycle of one DEM step ends at every call but the first.
    assert_eq!(gas_steps, 19 * per_dem_step as u64);
    let top = c.gas().velocity_at([0.005, 0.005, 0.0495]);
    assert!((top[2] - 50.0).abs() <= 0.01 * 50.0, "{top:?}");

    let mut m = build(&text(1e4));
    let failure = (0..3).find_map(|_| m.model.step(1e-4).err());
    let Some(sim::model::StepError::Gas(failure)) = failure else {
        panic!("the gas step fails, not {failure:?}")
    };
    println!("{failure}");
    assert!(
        failure
            .what
            .contains("more than 100 times shorter than the DEM step"),
        "{failure}"
    );
}

/// Before its blast the gas steps at the pace of its own motion: an inlet of 20 m/s that starts
/// at 1 s does not shorten the sub-cycles of the first 400 DEM steps (2.4e-5 s each), which run
/// to the longest, 100 DEM steps, since the settling column barely moves the gas. Blowing from
/// the start, the same inlet limits them to C·Δz/(u/ε) ≈ 0.9 × 0.01/(20/0.45) = 2.0e-4 s, about
/// 8 DEM steps.
#[test]
fn an_inlet_not_yet_on_leaves_the_sub_cycle_long() {
    let gas_steps = |start: f64| {
        let text = bubbling_column(20.0, 1).replace(
            "velocity = 20\n",
            &format!("velocity = 20\nstart = {start}\n"),
        );
        let mut m = build(&text);
        for _ in 0..400 {
            step(&mut m);
        }
        m.model.coupling.as_ref().unwrap().gas_steps().0
    };
    let (before, blowing) = (gas_steps(1.0), gas_steps(0.0));
    println!("gas steps in 400 DEM steps: {before} before the blast, {blowing} blowing");
    assert!(before <= 4, "{before}");
    assert!(blowing >= 40, "{blowing}");
}
