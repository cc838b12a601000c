//! From a validated scenario to a ready model: particles, the gas and its coupling, the time step
//! and derived numbers.

use crate::checkpoint;
use crate::coupling::{initial_bed_voidage, Coupling, FixedBed, InitialVoidage};
use crate::derived::{blast_numbers, Derived};
use crate::fill::fill_region;
use crate::model::Model;
use crate::scenario::{Face, GasSetup, Scenario, ScenarioError, Voidage};
use crate::sources::Sources;
use dem::{Config, NewParticle, System, SystemState};
use glam::DVec3;
use std::f64::consts::PI;
use std::path::Path;

/// Default time step in contact durations (docs/physics.md, "Particles and contacts").
pub const STEPS_PER_CONTACT: f64 = 50.0;
/// Largest time step a user may ask for, in contact durations.
pub const MAX_DT_OF_CONTACT: f64 = 0.1;
/// Verlet skin as a fraction of the largest diameter.
pub const SKIN_OF_DIAMETER: f64 = 0.1;

/// A model ready to run, with what the run needs to know of it.
pub struct Prepared {
    pub model: Model,
    /// Probe names and positions, in file order.
    pub probes: Vec<(String, [f64; 3])>,
    pub derived: Derived,
}

/// Builds the model. Errors name the scenario key at fault.
pub fn prepare(sc: &Scenario) -> Result<Prepared, ScenarioError> {
    let (mut system, dmax) = particle_system(sc)?;
    let n = system.particles.len();
    let (solid_volume, total_mass) = {
        let p = &system.particles;
        let v: f64 = p.radius.iter().map(|&r| 4.0 / 3.0 * PI * r * r * r).sum();
        (v, p.mass.iter().sum::<f64>())
    };
    let (tc, dt) = time_step(sc, &system)?;
    // The last step ends within half a step of end_time, where the last scheduled row falls. A
    // prepared bed starts at its own time and step count.
    let (t0, steps0) = (system.time(), system.steps());
    if sc.run.end_time <= t0 {
        return Err(sc.error(
            "run.end_time",
            format!(
                "{} s is not after the prepared bed's time, {t0} s",
                sc.run.end_time
            ),
        ));
    }
    let steps = last_step((t0, steps0), sc.run.end_time, dt);
    let setup = sc.gas_setup();
    let (gas_cells, gas_cell_size) = match &setup {
        Some(g) => (Some(g.grid.n), Some(g.grid.dx)),
        None => (None, None),
    };
    let (tuyeres, full_blast, efficiency_margin) = blast_numbers(sc, setup.as_ref());
    let gas = match setup {
        Some(g) => coupled_gas(sc, g, &mut system)?,
        None => CoupledGas::default(),
    };
    let sources = Sources::new(sc, &system);
    Ok(Prepared {
        model: Model {
            system,
            coupling: gas.coupling,
            sources,
        },
        probes: gas.probes,
        derived: Derived {
            particles: n,
            contact_time: tc,
            dt,
            dt_over_contact_time: dt / tc,
            steps,
            skin: SKIN_OF_DIAMETER * dmax,
            solid_volume,
            total_mass,
            gas_cells,
            gas_cell_size,
            fixed_bed_voidage: gas.fixed_bed_voidage,
            tuyeres,
            full_blast,
            efficiency_margin,
        },
    })
}

/// The particles' system, from the fill or a prepared bed, with the largest diameter.
fn particle_system(sc: &Scenario) -> Result<(System, f64), ScenarioError> {
    let bed = prepared_bed(sc)?;
    let particles = match bed {
        Some(_) => Vec::new(),
        None => initial_particles(sc)?,
    };
    let dmax = match &bed {
        Some((state, _)) => 2.0 * state.particles().max_radius(),
        None => particles.iter().map(|p| p.diameter).fold(0.0, f64::max),
    };
    // The fixed beds' inner faces are walls of the particles' box.
    let pbox = sc.particle_box();
    let config = Config {
        domain_min: pbox.min.into(),
        domain_max: pbox.max.into(),
        walls: sc.particle_walls(),
        gravity: sc.domain.gravity.into(),
        particle_contact: sc.contact.particle,
        wall_contact: Face::ALL.map(|f| sc.contact.wall_on(f)),
        max_overlap: sc.run.max_overlap,
        // A prepared bed keeps the skin its neighbour list was built with.
        skin: bed
            .as_ref()
            .map_or(SKIN_OF_DIAMETER * dmax, |(_, skin)| *skin),
        frozen: sc.particles.frozen,
    };
    let system = match bed {
        Some((state, _)) => {
            let system = System::from_state(config, state);
            check_bed_fits(sc, &system)?;
            system
        }
        None => System::new(config, particles).map_err(|d| {
            sc.error(
                "particles",
                format!(
                    "the initial state is not valid: particle {} {}",
                    d.particle, d.what
                ),
            )
        })?,
    };
    Ok((system, dmax))
}

/// The shortest contact time t_c and the time step: `run.dt`, at most t_c/10, else t_c/50.
fn time_step(sc: &Scenario, system: &System) -> Result<(f64, f64), ScenarioError> {
    // The feeds' particles are not there yet, but the step must resolve their contacts too.
    let lightest_fed = sc
        .feeds
        .iter()
        .map(|f| {
            let d = sc.particles.diameter_of(f.diameter);
            sc.particles.density * PI / 6.0 * d * d * d
        })
        .fold(f64::INFINITY, f64::min);
    let tc = system.contact_time_with(lightest_fed);
    let dt = match sc.run.dt {
        None => tc / STEPS_PER_CONTACT,
        Some(dt) if dt > MAX_DT_OF_CONTACT * tc => {
            return Err(sc.error(
                "run.dt",
                format!(
                    "{dt:e} s is above t_c/10 = {:e} s (t_c = {tc:e} s, the shortest contact); \
                     leave it out for the default t_c/50 = {:e} s",
                    tc * MAX_DT_OF_CONTACT,
                    tc / STEPS_PER_CONTACT
                ),
            ))
        }
        Some(dt) => dt,
    };
    Ok((tc, dt))
}

/// The gas of a scenario, coupled to its particles.
#[derive(Default)]
struct CoupledGas {
    coupling: Option<Coupling>,
    /// Probe names and positions, in file order.
    probes: Vec<(String, [f64; 3])>,
    /// The voidage of each fixed bed as placed.
    fixed_bed_voidage: Vec<f64>,
}

/// The gas solver of `g` and its coupling to `system`, with the fixed beds.
fn coupled_gas(
    sc: &Scenario,
    g: GasSetup,
    system: &mut System,
) -> Result<CoupledGas, ScenarioError> {
    let grid = g.grid.clone();
    let params = g.coupling_params(sc.domain.gravity);
    let solver = gas::GasSolver::with_params(g.grid, g.props, g.bcs, g.params)
        .map_err(|e| sc.error("gas", e.to_string()))?;
    let (beds, pending) = fixed_beds(sc, &grid, system)?;
    Ok(CoupledGas {
        fixed_bed_voidage: beds.iter().map(|b| b.voidage).collect(),
        coupling: Some(Coupling::with_fixed_beds(
            solver, params, &beds, pending, system,
        )),
        probes: g.probes,
    })
}

/// The state and Verlet skin of the prepared bed named by `particles.from_checkpoint`, if any.
fn prepared_bed(sc: &Scenario) -> Result<Option<(SystemState, f64)>, ScenarioError> {
    let Some(path) = &sc.particles.from_checkpoint else {
        return Ok(None);
    };
    let key = "particles.from_checkpoint";
    let bed = checkpoint::read_bed(Path::new(path)).map_err(|e| sc.error(key, e.to_string()))?;
    Ok(Some(bed))
}

/// A prepared bed must hold particles, among them every tracked one; every particle centre must
/// lie inside this scenario's particle box (spheres may touch its walls, as they did in the run
/// that prepared them), and between two walls of one axis the box must be wider than the bed's
/// largest sphere (as the scenario's checks ask of its own particles).
fn check_bed_fits(sc: &Scenario, system: &System) -> Result<(), ScenarioError> {
    let c = system.config();
    let p = &system.particles;
    if p.is_empty() {
        return Err(sc.error(
            "particles.from_checkpoint",
            "the prepared bed has no particles".to_owned(),
        ));
    }
    if let Some((k, id)) = (sc.output.track.iter().enumerate()).find(|(_, id)| !p.id.contains(id)) {
        return Err(sc.error(
            &format!("output.track.{k}"),
            format!("there is no particle {id} in the prepared bed"),
        ));
    }
    let largest = 2.0 * p.max_radius();
    if let Some((a, width)) = sc.particle_box().too_narrow_for(c.walls, largest) {
        return Err(sc.error(
            "particles.from_checkpoint",
            format!(
                "the prepared bed's largest particle ({largest} m) is not narrower than this \
                 scenario's particle box along {} ({width} m between two walls): it would touch \
                 both",
                ["x", "y", "z"][a]
            ),
        ));
    }
    let outside = (0..p.len()).find(|&i| {
        let x = p.pos[i];
        x.cmplt(c.domain_min).any() || x.cmpgt(c.domain_max).any()
    });
    match outside {
        Some(i) => Err(sc.error(
            "particles.from_checkpoint",
            format!(
                "particle {} of the prepared bed at ({:.4}, {:.4}, {:.4}) m is outside this \
                 scenario's particle box",
                p.id[i], p.pos[i].x, p.pos[i].y, p.pos[i].z
            ),
        )),
        None => Ok(()),
    }
}

/// The `[[fixed_bed]]` slabs for the coupling: their ends on the domain's faces snapped onto
/// them, `"initial"` provisionally from the particles of `system` as placed, and the
/// [`InitialVoidage`] that resolves it from the settled bed when the blast starts.
fn fixed_beds(
    sc: &Scenario,
    grid: &gas::Grid,
    system: &System,
) -> Result<(Vec<FixedBed>, Option<InitialVoidage>), ScenarioError> {
    let (dmin, dmax) = (sc.domain.min, sc.domain.max);
    let pbox = sc.particle_box();
    let initial = || {
        let (lo, hi) = (pbox.min.into(), pbox.max.into());
        initial_bed_voidage(grid, &system.particles, lo, hi)
    };
    let mut out = Vec::new();
    for (i, bed) in sc.fixed_beds.iter().enumerate() {
        let (mut min, mut max) = (dmin, dmax);
        if let Some(slab) = bed.slab(dmin, dmax) {
            let a = slab.axis;
            if slab.at_max {
                min[a] = bed.min[a];
            } else {
                max[a] = bed.max[a];
            }
        }
        let voidage = match bed.voidage {
            Voidage::Value(v) => v,
            Voidage::Initial => initial().ok_or_else(|| {
                sc.error(
                    &format!("fixed_bed.{i}.voidage"),
                    "\"initial\" is the mean voidage of the gas cells lying wholly inside the \
                     initial bed, but no cell does (the bed is less than a cell deep or narrower \
                     than one); give a number",
                )
            })?,
        };
        out.push(FixedBed {
            min: min.into(),
            max: max.into(),
            voidage,
        });
    }
    let initial: Vec<usize> = (sc.fixed_beds.iter().enumerate())
        .filter(|(_, b)| b.voidage == Voidage::Initial)
        .map(|(i, _)| i)
        .collect();
    // The earliest inlet start; with no inlet the bed as placed is the one the gas sees.
    let blast = sc.blast_start();
    let pending = (!initial.is_empty()).then(|| InitialVoidage {
        at: blast.map_or(system.time(), |s| s.max(system.time())),
        beds: initial,
        lo: pbox.min.into(),
        hi: pbox.max.into(),
    });
    Ok((out, pending))
}

/// Explicit particles first (ids 0, 1, ... in file order), then each fill in turn.
fn initial_particles(sc: &Scenario) -> Result<Vec<NewParticle>, ScenarioError> {
    let p = &sc.particles;
    let mut out: Vec<NewParticle> = p
        .insert
        .iter()
        .enumerate()
        .map(|(k, ins)| NewParticle {
            id: k as u64,
            pos: ins.position.into(),
            vel: ins.velocity.into(),
            omega: ins.angular_velocity.into(),
            diameter: p.diameter_of(ins.diameter),
            density: p.density,
        })
        .collect();
    for (k, fill) in p.fill.iter().enumerate() {
        let d = p.diameter_of(fill.diameter);
        let existing: Vec<(DVec3, f64)> = out.iter().map(|q| (q.pos, 0.5 * q.diameter)).collect();
        let seed = sc
            .run
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(k as u64);
        let sites = fill_region(fill.min.into(), fill.max.into(), d, fill.count, &existing, seed)
            .map_err(|e| {
                sc.error(
                    &format!("particles.fill.{k}.count"),
                    format!(
                        "{} particles of {d} m do not fit in the region (room for about {} \
                         beside the particles already placed); enlarge the region or lower the count",
                        fill.count, e.free_sites
                    ),
                )
            })?;
        let first = out.len() as u64;
        out.extend(sites.into_iter().enumerate().map(|(j, pos)| NewParticle {
            id: first + j as u64,
            pos,
            vel: DVec3::ZERO,
            omega: DVec3::ZERO,
            diameter: d,
            density: p.density,
        }));
    }
    Ok(out)
}

/// The step a run that began at `(time, steps)` ends on: the last within half a step of
/// `end_time`, and at least one step on.
pub(crate) fn last_step((time, steps): (f64, u64), end_time: f64, dt: f64) -> u64 {
    steps + ((end_time - time) / dt).round().max(1.0) as u64
}
