//! What the gas costs: DEM-only against coupled throughput on the laboratory slot of the issue, and
//! where the coupled wall time goes (DEM, coupling, SOLA).
//!
//! `cargo bench -p sim --bench coupled` (threads: `RACEWAY_BENCH_THREADS`, else rayon's default).
//! About 1.5 min on 2 idle cores, 3 min on one; most of it is settling the two beds.
//!
//! The case: about 30 000 spheres of 6 mm (ρ_p = 1000 kg/m³, k = 1.6e4 N/m, e = 0.9, μ = 0.3) in a
//! slot 0.5 m (x) × 0.05 m (y) × 0.6 m (z); air at 20 °C on a 25 × 1 × 50 grid; drag at 3 mm; an
//! 8 mm tuyere on the x- face at z = 0.1 m blowing 1.33e-2 Nm³/s; the gas leaves at z+; two gas
//! steps per exchange with the particles, as the laboratory scenarios ship.
//!
//! A plain timed loop rather than criterion: the state evolves (the bed settles, the raceway
//! grows), so repeated samples of "one step" are not identical work anyway, and the split of the
//! coupled time is read from the coupler's own clocks over the same window.
//!
//! With `RACEWAY_BENCH_CHECKPOINT=PATH`, the bench instead starts from the checkpoint of a coupled
//! run (e.g. `runs/lab-d8mm/checkpoint.bin` of `raceway run examples/lab-d8mm.toml`): the run's
//! own particles, gas and Δt, so the laboratory case itself is measured in the state it has
//! reached (a packed bed at full blast, or a developed raceway). The DEM-only twin is the same
//! particles with the gas forces set to zero. Each side then takes `RACEWAY_BENCH_STEPS` steps
//! (default 800), in alternating chunks; `RACEWAY_BENCH_REPEATS=N` measures N such windows, each
//! from the checkpoint afresh, and reports the median ratio. `RACEWAY_SKIN=F` rebuilds both neighbour lists with a
//! Verlet skin of F diameters (the run's is 0.1), to weigh rebuilds against longer lists.
//! `RACEWAY_COURANT=C` sets the gas Courant number and `RACEWAY_SUBSTEPS=M` the gas steps per
//! exchange with the particles: a checkpoint carries the numerical parameters of the run that
//! wrote it. `RACEWAY_BENCH_GAS_STEPS=G` times the gas step alone instead ([`gas_only`]).
//!
//! Sequence (without a checkpoint):
//! 1. two identical beds (the fill is seeded, the DEM deterministic): the lower 0.23 m filled
//!    densely (solids fraction ≈ 0.59 of the region), falling into contact and coming to rest
//!    under gravity for 0.1 s (DEM only, at t_c/12: coarse, but within the t_c/10 limit and
//!    enough for settling);
//! 2. the gas coupled to the second bed, blast on at full from the start; a few gas steps
//!    untimed, so that the expensive first pressure solve from rest is not counted;
//! 3. chunks of DEM-only steps on the first bed and coupled steps on the second, alternating, at
//!    the run's Δt = t_c/50, so that a drift in the machine's load hits both alike.

use sim::build::prepare;
use sim::coupling::Coupling;
use sim::model::Model;
use sim::scenario::parse_str;
use sim::sources::Sources;
use std::time::{Duration, Instant};

/// The bed and the box, without `[gas]`.
const BED: &str = r#"
[run]
end_time = 1.0

[domain]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.05, 0.6]

[particles]
diameter = 0.006
density = 1000.0
drag_diameter = 0.003

[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.05, 0.23]
count = 30000

[contact.particle]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3

[contact.wall]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3
"#;

/// The gas of the laboratory slot, appended to [`BED`].
const GAS: &str = r#"
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [25, 1, 50]
substeps = 2

[[gas.inlet]]
face = "x-"
center = [0.0, 0.025, 0.1]
diameter = 0.008
blast_volume = 1.33e-2
temperature = 293.15

[[gas.outlet]]
face = "z+"
pressure = 0.0
"#;

/// Simulated settling time before any measurement, s: the rms speed is then below 2 cm/s.
const SETTLE_TIME: f64 = 0.1;
/// Settling step in contact durations (coarser than the run's t_c/50, within the t_c/10 limit).
const SETTLE_STEPS_PER_CONTACT: f64 = 12.0;
/// Untimed coupled steps: at least this many gas steps, to get past the first solve from rest.
const WARMUP_GAS_STEPS: u64 = 5;
/// Steps timed, DEM-only and coupled alike, in this many alternating chunks (the spread of the
/// chunks shows the noise).
const STEPS: usize = 6000;
const CHUNKS: usize = 6;

fn main() {
    if let Some(n) = std::env::var("RACEWAY_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
    {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .expect("thread pool");
    }
    let threads = rayon::current_num_threads();
    let Ok(path) = std::env::var("RACEWAY_BENCH_CHECKPOINT") else {
        return from_a_fresh_bed(threads);
    };
    let steps = std::env::var("RACEWAY_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(800);
    let path = std::path::Path::new(&path);
    match std::env::var("RACEWAY_BENCH_GAS_STEPS").ok() {
        Some(g) => gas_only(path, g.parse().expect("RACEWAY_BENCH_GAS_STEPS: a count")),
        None => from_checkpoint(path, steps, threads),
    }
}

/// The sequence of the module doc: two beds settled alike, the gas coupled to the second, then
/// alternating timed chunks.
fn from_a_fresh_bed(threads: usize) {
    let bed = parse_str("coupled-bench.toml", BED, &[]).unwrap_or_else(|e| panic!("{e}"));
    let with_gas = parse_str("coupled-bench.toml", &format!("{BED}{GAS}"), &[])
        .unwrap_or_else(|e| panic!("{e}"));
    let dem_bed = prepare(&bed).unwrap_or_else(|e| panic!("{e}"));
    let (dt, tc) = (dem_bed.derived.dt, dem_bed.derived.contact_time);
    let mut dem_sys = dem_bed.model.system;
    let mut sys = prepare(&bed).unwrap_or_else(|e| panic!("{e}")).model.system;
    let n = sys.particles.len();
    println!("coupled bench: {n} particles, {threads} threads, dt = {dt:.3e} s (t_c/50)");

    // 1. Settle both beds.
    let settle_dt = tc / SETTLE_STEPS_PER_CONTACT;
    let settle_steps = (SETTLE_TIME / settle_dt).round() as usize;
    let t0 = Instant::now();
    for _ in 0..settle_steps {
        dem_sys.step(settle_dt).expect("settling diverged");
        sys.step(settle_dt).expect("settling diverged");
    }
    assert!(
        dem_sys.particles.pos == sys.particles.pos,
        "the two beds should settle identically"
    );
    report_bed(&sys, "settled", settle_steps, t0.elapsed() / 2);

    // 2. Couple the gas to the second bed, as `sim::build::prepare` would to a fresh one.
    let mut model = coupled(&with_gas, sys);
    let t0 = Instant::now();
    let mut warmup_steps = 0;
    while gas_steps(&model).0 < WARMUP_GAS_STEPS {
        model
            .step(dt)
            .unwrap_or_else(|e| panic!("coupled step: {e}"));
        warmup_steps += 1;
    }
    let warmup = Warmup {
        steps: warmup_steps,
        wall: t0.elapsed(),
        gas_steps: gas_steps(&model),
        unconverged: coupling(&model).unconverged_steps(),
    };
    // The DEM-only bed takes as many steps, so that both start the timing from the same state.
    for _ in 0..warmup_steps {
        dem_sys.step(dt).expect("DEM-only step diverged");
    }

    // 3. Alternating chunks.
    let before = Counters::of(&dem_sys, &model);
    let (dem, coupled) = alternate(&mut dem_sys, &mut model, dt, STEPS);
    let after = Counters::of(&dem_sys, &model);
    report_bed(&dem_sys, "DEM-only bed after timing", STEPS, dem.total);
    report_bed(
        &model.system,
        "coupled bed after timing",
        STEPS,
        coupled.total,
    );
    print_fresh_table(n, (&dem, &coupled), (&before, &after), &warmup);
}

/// The gas coupled to a settled bed, blast on at full from the start.
fn coupled(sc: &sim::scenario::Scenario, mut system: dem::System) -> Model {
    let g = sc.gas_setup().expect("the scenario has [gas]");
    let params = g.coupling_params(sc.domain.gravity);
    let solver = gas::GasSolver::with_params(g.grid, g.props, g.bcs, g.params)
        .unwrap_or_else(|e| panic!("{e}"));
    let coupling = Coupling::new(solver, params, &mut system);
    Model {
        sources: Sources::new(sc, &system),
        system,
        coupling: Some(coupling),
    }
}

fn coupling(model: &Model) -> &Coupling {
    model.coupling.as_ref().expect("a coupled model")
}

fn gas_steps(model: &Model) -> (u64, u64) {
    coupling(model).gas_steps()
}

/// The untimed start of the coupled bed.
struct Warmup {
    steps: usize,
    wall: Duration,
    gas_steps: (u64, u64),
    unconverged: u64,
}

/// The counters a window is measured by: the coupler's clocks (coupling, SOLA), gas steps and
/// sweeps, unconverged gas steps, and both beds' neighbour builds.
struct Counters {
    clocks: [Duration; 2],
    gas: (u64, u64),
    unconverged: u64,
    builds: [u64; 2],
}

impl Counters {
    fn of(dem_sys: &dem::System, model: &Model) -> Self {
        let c = coupling(model);
        Counters {
            clocks: c.timing(),
            gas: c.gas_steps(),
            unconverged: c.unconverged_steps(),
            builds: [dem_sys.neighbour_builds(), model.system.neighbour_builds()],
        }
    }
}

/// The table of [`from_a_fresh_bed`].
fn print_fresh_table(
    n: usize,
    (dem, coupled): (&Timed, &Timed),
    (before, after): (&Counters, &Counters),
    warmup: &Warmup,
) {
    let coupling_s = (after.clocks[0] - before.clocks[0]).as_secs_f64();
    let sola_s = (after.clocks[1] - before.clocks[1]).as_secs_f64();
    let total_s = coupled.total.as_secs_f64();
    let dem_s = total_s - coupling_s - sola_s;
    let gas_steps = after.gas.0 - before.gas.0;
    let per_gas = |x: f64| x / gas_steps.max(1) as f64;
    let rate = |steps: usize, d: Duration| (n * steps) as f64 / d.as_secs_f64();
    let share = |x: f64| format!("{x:.3} ({:.1} %)", 100.0 * x / total_s);
    println!();
    println!("| quantity                                   | value |");
    println!("|--------------------------------------------|-------|");
    println!(
        "| DEM-only throughput, particle-steps/s       | {:.3e} (chunks {}) |",
        rate(STEPS, dem.total),
        dem.spread(n)
    );
    println!(
        "| coupled throughput, particle-steps/s        | {:.3e} (chunks {}) |",
        rate(STEPS, coupled.total),
        coupled.spread(n)
    );
    println!(
        "| coupled / DEM-only throughput               | {:.3} |",
        dem.total.as_secs_f64() / total_s
    );
    println!("| coupled wall time, s                        | {total_s:.3} |");
    println!(
        "|   DEM                                       | {} |",
        share(dem_s)
    );
    println!(
        "|   coupling (void fraction + drag + forces)  | {} |",
        share(coupling_s)
    );
    println!(
        "|   SOLA                                      | {} |",
        share(sola_s)
    );
    println!(
        "| (coupling + SOLA) / total                   | {:.3} |",
        (coupling_s + sola_s) / total_s
    );
    println!("| gas steps in the window                     | {gas_steps} |");
    println!(
        "| DEM steps per gas step                      | {:.1} |",
        STEPS as f64 / gas_steps.max(1) as f64
    );
    println!(
        "| pressure sweeps per gas step                | {:.1} |",
        per_gas((after.gas.1 - before.gas.1) as f64)
    );
    println!(
        "| wall time per gas step: coupling, SOLA, ms  | {:.3}, {:.3} |",
        1e3 * per_gas(coupling_s),
        1e3 * per_gas(sola_s)
    );
    // The jet stirs the bed near the tuyere: more rebuilds make the DEM part of a coupled step
    // dearer than a DEM-only step on the quiet bed, without any cost of the coupling itself.
    println!(
        "| neighbour builds in the window: DEM-only, coupled | {}, {} |",
        after.builds[0] - before.builds[0],
        after.builds[1] - before.builds[1]
    );
    println!(
        "| unconverged gas steps in the window         | {} |",
        after.unconverged - before.unconverged
    );
    let (warm_gas, warm_sweeps) = warmup.gas_steps;
    println!(
        "| warm-up (untimed): DEM steps, gas steps     | {}, {warm_gas} ({:.2} s, {:.0} sweeps per gas step, {} unconverged) |",
        warmup.steps,
        warmup.wall.as_secs_f64(),
        warm_sweeps as f64 / warm_gas.max(1) as f64,
        warmup.unconverged
    );
}

/// DEM-only against coupled from the state of a coupled run's checkpoint, `steps` each, as
/// many times as `RACEWAY_BENCH_REPEATS` says (default 1), each from the checkpoint afresh. This
/// VM's speed drifts by tens of percent from run to run, mostly on the DEM side, so one window
/// says little about the ratio; the median of several does.
fn from_checkpoint(path: &std::path::Path, steps: usize, threads: usize) {
    let repeats: usize = std::env::var("RACEWAY_BENCH_REPEATS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
        .max(1);
    let mut ratios: Vec<f64> = (0..repeats).map(|_| window(path, steps, threads)).collect();
    if repeats > 1 {
        ratios.sort_by(f64::total_cmp);
        let listed: Vec<String> = ratios.iter().map(|r| format!("{r:.3}")).collect();
        println!();
        println!(
            "coupled / DEM-only over {repeats} windows: median {:.3}, mean {:.3} ({})",
            0.5 * (ratios[(repeats - 1) / 2] + ratios[repeats / 2]),
            ratios.iter().sum::<f64>() / repeats as f64,
            listed.join(", ")
        );
    }
}

/// One window of [`from_checkpoint`]; prints its table and returns coupled / DEM-only.
fn window(path: &std::path::Path, steps: usize, threads: usize) -> f64 {
    let (mut model, dt) = coupled_checkpoint(path);
    if let Some(f) = std::env::var("RACEWAY_SKIN")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        let mut config = model.system.config().clone();
        config.skin = f * 2.0 * model.system.particles.max_radius();
        model.system = dem::System::from_state(config, model.system.state());
    }
    let config = model.system.config().clone();
    let mut dem_sys = dem::System::from_state(config, model.system.state());
    let n = model.system.particles.len();
    dem_sys.set_external_forces(&vec![glam::DVec3::ZERO; n]);
    println!(
        "coupled bench from {} at t = {:.4} s: {n} particles, {threads} threads, dt = {dt:.3e} s, \
         {} gas cells",
        path.display(),
        model.system.time(),
        coupling(&model).gas().grid().num_cells()
    );
    let before = Counters::of(&dem_sys, &model);
    let (dem, coupled) = alternate(&mut dem_sys, &mut model, dt, steps);
    let after = Counters::of(&dem_sys, &model);
    let coupling_s = (after.clocks[0] - before.clocks[0]).as_secs_f64();
    let sola_s = (after.clocks[1] - before.clocks[1]).as_secs_f64();
    let total_s = coupled.total.as_secs_f64();
    let gas_steps = (after.gas.0 - before.gas.0).max(1);
    let rate = |d: Duration| (n * steps) as f64 / d.as_secs_f64();
    println!();
    println!("| quantity | value |");
    println!("|---|---|");
    println!(
        "| DEM-only, particle-steps/s | {:.3e} (chunks {}) |",
        rate(dem.total),
        dem.spread(n)
    );
    println!(
        "| coupled, particle-steps/s | {:.3e} (chunks {}) |",
        rate(coupled.total),
        coupled.spread(n)
    );
    let ratio = dem.total.as_secs_f64() / total_s;
    println!("| coupled / DEM-only | {ratio:.3} |");
    println!(
        "| coupled: DEM, coupling, SOLA, s | {:.3}, {coupling_s:.3}, {sola_s:.3} |",
        total_s - coupling_s - sola_s
    );
    println!(
        "| simulated seconds per wall hour, coupled | {:.2} |",
        steps as f64 * dt * 3600.0 / total_s
    );
    println!(
        "| DEM steps per gas step; sweeps per gas step | {:.2}; {:.1} |",
        steps as f64 / gas_steps as f64,
        (after.gas.1 - before.gas.1) as f64 / gas_steps as f64
    );
    println!(
        "| neighbour builds: DEM-only, coupled | {}, {} |",
        after.builds[0] - before.builds[0],
        after.builds[1] - before.builds[1]
    );
    ratio
}

/// The model of a coupled run's checkpoint, with `RACEWAY_COURANT` and `RACEWAY_SUBSTEPS`
/// applied, and the run's Δt.
fn coupled_checkpoint(path: &std::path::Path) -> (Model, f64) {
    let ck = sim::checkpoint::read(path, true).unwrap_or_else(|e| panic!("{e}"));
    let mut model = Model::from_state(ck.model);
    let coupling = model
        .coupling
        .as_mut()
        .unwrap_or_else(|| panic!("{}: not a checkpoint of a run with gas", path.display()));
    numerics_from_env(coupling);
    (model, ck.run.derived.dt)
}

/// `RACEWAY_COURANT` and `RACEWAY_SUBSTEPS`, where set, replace the checkpoint's.
fn numerics_from_env(coupling: &mut Coupling) {
    if let Some(c) = std::env::var("RACEWAY_COURANT")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        let params = gas::SolaParams {
            courant: c,
            ..*coupling.gas().params()
        };
        coupling
            .set_sola_params(params)
            .unwrap_or_else(|e| panic!("RACEWAY_COURANT: {e}"));
    }
    if let Some(m) = std::env::var("RACEWAY_SUBSTEPS")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
    {
        coupling.set_substeps(m);
    }
}

/// The gas step alone, on the checkpoint's particles held still: `RACEWAY_BENCH_REPEATS` batches
/// (default 5) of `gas_steps` gas steps or more (whole exchanges), timed by the coupler's clocks.
/// With nothing else running and no state that drifts, the fastest batch is a repeatable measure
/// of the work, so that a change to the coupling or the solver can be weighed on a VM whose speed
/// drifts.
fn gas_only(path: &std::path::Path, gas_steps: u64) {
    let repeats: usize = std::env::var("RACEWAY_BENCH_REPEATS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5)
        .max(1);
    let (model, dt) = coupled_checkpoint(path);
    let Model {
        system: mut sys,
        coupling: Some(mut coupling),
        ..
    } = model
    else {
        unreachable!("coupled_checkpoint returns a coupled model")
    };
    println!(
        "gas steps from {} at t = {:.4} s, particles held still: {} particles, {} threads, {} gas \
         cells",
        path.display(),
        sys.time(),
        sys.particles.len(),
        rayon::current_num_threads(),
        coupling.gas().grid().num_cells()
    );
    let mut batches = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let before = coupling.timing();
        let (gas0, sweeps0) = coupling.gas_steps();
        while coupling.gas_steps().0 < gas0 + gas_steps {
            coupling
                .before_dem_step(&mut sys, dt)
                .unwrap_or_else(|e| panic!("{e}"));
        }
        let after = coupling.timing();
        let (gas1, sweeps1) = coupling.gas_steps();
        let taken = (gas1 - gas0) as f64;
        let per_step = |k: usize| 1e3 * (after[k] - before[k]).as_secs_f64() / taken;
        let sweeps = (sweeps1 - sweeps0) as f64 / taken;
        batches.push([per_step(0), per_step(1), sweeps]);
    }
    let column = |k: usize| {
        let mut v: Vec<f64> = batches.iter().map(|b| b[k]).collect();
        v.sort_by(f64::total_cmp);
        (v[0], 0.5 * (v[(v.len() - 1) / 2] + v[v.len() / 2]))
    };
    let (coupling_min, coupling_median) = column(0);
    let (sola_min, sola_median) = column(1);
    let (sweeps_min, _) = column(2);
    println!();
    println!("| per gas step, over {repeats} batches of {gas_steps} | fastest | median |");
    println!("|---|---|---|");
    println!("| coupling, ms | {coupling_min:.3} | {coupling_median:.3} |");
    println!("| SOLA, ms | {sola_min:.3} | {sola_median:.3} |");
    println!("| sweeps (fewest) | {sweeps_min:.1} | |");
}

/// `steps` DEM-only steps and as many coupled ones, in [`CHUNKS`] alternating chunks, so that a
/// drift in the machine's load hits both alike.
fn alternate(
    dem_sys: &mut dem::System,
    model: &mut Model,
    dt: f64,
    steps: usize,
) -> (Timed, Timed) {
    let mut dem = Timed::default();
    let mut coupled = Timed::default();
    for k in 0..CHUNKS {
        let chunk = steps * (k + 1) / CHUNKS - steps * k / CHUNKS;
        dem.time(chunk, || {
            for _ in 0..chunk {
                dem_sys.step(dt).expect("DEM-only step diverged");
            }
        });
        coupled.time(chunk, || {
            for _ in 0..chunk {
                model
                    .step(dt)
                    .unwrap_or_else(|e| panic!("coupled step: {e}"));
            }
        });
    }
    (dem, coupled)
}

/// Wall time of a measurement taken in chunks.
#[derive(Default)]
struct Timed {
    total: Duration,
    chunks: Vec<(usize, Duration)>,
}

impl Timed {
    fn time(&mut self, steps: usize, run: impl FnOnce()) {
        let t0 = Instant::now();
        run();
        let d = t0.elapsed();
        self.total += d;
        self.chunks.push((steps, d));
    }

    /// Slowest and fastest chunk, particle-steps/s.
    fn spread(&self, n: usize) -> String {
        let rates: Vec<f64> = self
            .chunks
            .iter()
            .map(|(s, d)| (n * s) as f64 / d.as_secs_f64())
            .collect();
        let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = rates.iter().copied().fold(0.0, f64::max);
        format!("{lo:.2e} .. {hi:.2e}")
    }
}

/// Evidence that the bed is packed: its height, solids fraction and how still it is.
fn report_bed(sys: &dem::System, label: &str, steps: usize, wall: Duration) {
    let p = &sys.particles;
    let mut z: Vec<f64> = p.pos.iter().map(|x| x.z).collect();
    z.sort_by(f64::total_cmp);
    // The 99th percentile of the centres, plus a radius: the free surface without stray bouncers.
    let top = z[(z.len() * 99 / 100).min(z.len() - 1)] + p.radius[0];
    let volume: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let c = sys.config();
    let area = (c.domain_max.x - c.domain_min.x) * (c.domain_max.y - c.domain_min.y);
    let e = sys.energy();
    let mass: f64 = p.mass.iter().sum();
    println!(
        "{label}: t = {:.4} s after {steps} steps ({:.1} s wall); bed top {:.3} m, solids \
         fraction below it {:.3}, rms speed {:.3e} m/s, {} neighbour pairs, {} lost",
        sys.time(),
        wall.as_secs_f64(),
        top,
        volume / (area * top),
        (2.0 * e.translational / mass).sqrt(),
        sys.pair_count(),
        sys.lost()
    );
}
