//! The coupler between the particles and the gas (docs/physics.md, "The gas and its coupling",
//! paper eqs. 3–6 and 14).
//!
//! Each exchange with the particles covers N DEM steps (the sub-cycle) and m gas steps of
//! Δt_g = N·Δt/m (m = [`CouplingParams::substeps`], 1 by default), in this order:
//!
//! 1. the DEM advances N steps under the gas forces of the previous exchange, held constant;
//! 2. each sphere's volume is spread over the cells it overlaps ([`segment_fraction`] per axis),
//!    which gives ε at t + N·Δt, the solid volume and the solid momentum of every cell;
//! 3. per cell: the drag coefficient B_c = β/(1−ε) of eq. 4 from ε_c and Re_c (eq. 6, with the
//!    slip of the gas through the cell); per face: the drag rate K and mean solid velocity v_s
//!    that the gas solver takes;
//! 4. m gas steps (SOLA, semi-implicit drag) from the old to the new ε, taken linearly in
//!    between, with K and v_s held;
//! 5. the force on every particle from the new gas field: drag plus −V_p∇p plus buoyancy, held
//!    for the next N DEM steps.
//!
//! N is as many DEM steps as fit in m gas steps at the Courant limit, so each gas step keeps to
//! it. More than one gas step per exchange pays where the gas step is much shorter than what the
//! particles need: a tuyere jet of 200 m/s in 10 mm cells sets it to about 5 DEM steps, in which
//! the fastest particles move a tenth of a millimetre.
//!
//! # Consistent pairing (model A)
//!
//! A particle's volume in cell c, V_{i,c}, is split half and half between the cell's two faces
//! along each axis, the way a staggered grid assigns cell halves to faces. The gas that flows
//! through face f with superficial velocity ε_f u_f moves through cell c at ε_f u_f/ε_c, so
//! particle i feels along axis a
//!
//! ```text
//! F_i,a = Σ_c V_{i,c} · ½ Σ_{f = faces of c along a} [ B_c (ε_f u_f/ε_c − v_i,a) − (∂p/∂x_a)_f ]
//! ```
//!
//! and the gas on face f loses C_f u_f − W_f with C_f = ½ε_f Σ_c B_c S_c/ε_c and
//! W_f = ½Σ_c B_c Σ_i V_{i,c} v_i,a over the face's one or two cells (S_c the solid volume of c).
//! That is what the solver's −ε_f K_f (u_f − v_s,f) removes with K_f = C_f/(ρ_g ε_f V_f) and
//! v_s,f = W_f/C_f, V_f being the face's control volume, so the drag on the particles and on the
//! gas cancel face by face, to round-off. Through a packed bed at rest this is Ergun's equation
//! in every cell with that cell's own ε. Where the face is a wall, the gas velocity there is
//! prescribed (zero) and the reaction goes to the wall; on an inflow face the gas pays for it
//! with a higher inlet pressure ([`Coupling::pressure_at`]).
//!
//! The pressure p of the gas solver is the gauge pressure without the gas's hydrostatic head, so
//! the particles also get the buoyancy −ρ_g V_p g that the head would exert; a fluidised bed then
//! carries ΔP = (1 − ε)(ρ_p − ρ_g) g L.
//!
//! # Fixed beds
//!
//! A [`FixedBed`] adds a frozen solid volume to every cell it covers, (1 − ε_fix) times the
//! cell's overlap with it (so a partly covered cell gets its share), at rest. It enters ε, and
//! so B_c and C_f, like particles do: the gas feels the fixed bed's Ergun resistance. It adds
//! nothing to W_f (it does not move), and no particle receives its reaction: the fixed bed takes
//! it ([`Exchange::on_fixed_beds`]). A fixed bed of `voidage = "initial"` takes the mean voidage
//! of the particle bed when the blast starts ([`InitialVoidage`]): the settled bed, not the fill
//! it settled from.

use dem::{Particles, System};
use gas::{drag, BoxFace, CellField, FaceBc, FaceFields, GasError, GasSolver, StepReport};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

mod bed;
mod exchange;
mod footprint;

pub use bed::initial_bed_voidage;
use bed::{fixed_solid, smooth};
pub use footprint::segment_fraction;
use footprint::{face_mean, face_shape, flat, sphere_volume, Footprint};

/// Most DEM steps in one exchange with the gas, so that the void fraction moves little between
/// two even where the Courant limit of a quiet gas would allow more; also the most gas steps in
/// one DEM step.
pub const MAX_SUBCYCLE: usize = 100;

/// Particles per parallel task.
const CHUNK: usize = 1024;

/// How the coupler spreads particles over the grid and bounds ε.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CouplingParams {
    /// D_p of the drag law, m (may differ from the DEM diameter).
    pub drag_diameter: f64,
    /// How the drag law joins Ergun to Wen & Yu.
    pub drag: drag::Closure,
    /// Lower clamp ε_min of the void fraction.
    pub min_voidage: f64,
    /// Standard deviation of the conservative smoothing of the solid volume, m; 0 = none.
    pub smoothing: f64,
    /// Consecutive gas steps without a converged pressure iteration before the run fails.
    pub max_unconverged_steps: usize,
    /// m/s², for the buoyancy of the gas's hydrostatic head.
    pub gravity: DVec3,
    /// Gas steps per exchange with the particles, m ≥ 1. The exchange interval is m times the
    /// Courant-limited gas step, so the particles are spread, and their forces set, once per m
    /// gas steps: where a jet sets the gas step (the tuyere), that is the coupling's cost divided
    /// by m, while the particles still move a small part of a cell between exchanges.
    pub substeps: usize,
}

/// Why the coupled step failed.
#[derive(Debug, Clone, PartialEq)]
pub struct GasFailure {
    pub time: f64,
    pub what: String,
}

impl std::fmt::Display for GasFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "gas solver failed at t = {:.6e} s: {}",
            self.time, self.what
        )
    }
}

impl std::error::Error for GasFailure {}

/// Momentum exchanged at the last force evaluation, N: the drag on the particles, on the gas
/// (faces whose velocity the gas solves), on the boundaries (prescribed faces) and on the fixed
/// beds. The four sum to zero.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Exchange {
    pub on_particles: DVec3,
    pub on_gas: DVec3,
    pub on_boundaries: DVec3,
    pub on_fixed_beds: DVec3,
    /// The pressure-gradient and buoyancy force on the particles (not part of the drag).
    pub pressure_on_particles: DVec3,
}

/// A gas-only box with frozen voidage (`[[fixed_bed]]`; the particles are walled off from it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FixedBed {
    pub min: DVec3,
    pub max: DVec3,
    /// ε_fix, in (0, 1].
    pub voidage: f64,
}

/// Fixed beds whose voidage is `"initial"`: until `at` (the blast's start) they hold a provisional
/// value; at the first gas step from `at` on they take [`initial_bed_voidage`] of the particles in
/// `[lo, hi]` (the particles' box) as they then lie, settled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InitialVoidage {
    pub at: f64,
    pub beds: Vec<usize>,
    pub lo: DVec3,
    pub hi: DVec3,
}

/// Sums over the grid (physical cells, x fastest).
#[derive(Debug, Serialize, Deserialize)]
struct CellSums {
    solid: Vec<f64>,
    momentum: [Vec<f64>; 3],
    /// Scratch for smoothing.
    scratch: Vec<f64>,
}

/// A sphere's centre and radius, m.
pub type Sphere = (DVec3, f64);

/// The coupled state: the gas solver and everything exchanged with the particles.
/// Everything here is state: a checkpoint serialises it whole, so that a resumed run continues bit
/// for bit.
#[derive(Serialize, Deserialize)]
pub struct Coupling {
    gas: GasSolver,
    params: CouplingParams,
    /// Scratch, recomputed at every exchange.
    #[serde(skip)]
    foot: Footprint,
    sums: CellSums,
    eps_old: CellField,
    eps_new: CellField,
    drag_k: FaceFields,
    solid_vel: FaceFields,
    grad: FaceFields,
    beds: Vec<FixedBed>,
    /// The `"initial"` beds still to be resolved, if any.
    pending: Option<InitialVoidage>,
    /// Solid volume of the fixed beds per cell, m³.
    fixed: Vec<f64>,
    /// B_c = β/(1−ε) per cell, frozen over the gas step (0 where the cell holds no solid).
    cell_b: Vec<f64>,
    face: FaceDrag,
    /// Boundary faces where gas flows in at the last force evaluation.
    inflow: [Vec<bool>; 3],
    /// Flat copies of the gas velocity, its superficial value ε_f u_f and ∇p on faces.
    u_face: [Vec<f64>; 3],
    flux_face: [Vec<f64>; 3],
    g_face: [Vec<f64>; 3],
    /// Per cell and axis, over the cell's two faces: ½B_c Σ ε_f u_f/ε_c and ½Σ∂p/∂x_a.
    cell_bu: [Vec<f64>; 3],
    cell_dp: [Vec<f64>; 3],
    forces: Vec<DVec3>,
    /// ε at the inner ends of the gas steps of one exchange, linear between `eps_old` and
    /// `eps_new` (with more than one gas step per exchange). Refilled at every use.
    #[serde(skip)]
    eps_between: Vec<CellField>,
    /// Scratch of the parallel sums: per particle chunk (drag, pressure), per face plane
    /// (gas, boundaries, fixed beds). Refilled at every use, so not part of a checkpoint.
    #[serde(skip)]
    chunk_sums: Vec<(DVec3, DVec3)>,
    #[serde(skip)]
    plane_sums: Vec<[f64; 3]>,
    /// Scratch of [`Coupling::convert_solids`]: the solid volume converted per cell.
    #[serde(skip)]
    converted: Vec<f64>,
    /// Scratch of the smoothing (`bed::smooth`).
    #[serde(skip)]
    smooth_work: Vec<f64>,
    exchange: Exchange,
    cycle: SubCycle,
    tally: Tally,
}

/// The drag on each face (flat, per axis), from the latest exchange.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FaceDrag {
    /// The drag's C_f and W_f (the gas loses C_f u_f − W_f), and the fixed beds' part of C_f.
    c: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    c_fixed: [Vec<f64>; 3],
    /// K_f, v_s,f, ε_f and the face's control volume in the box, as handed to the gas step.
    k: [Vec<f64>; 3],
    vs: [Vec<f64>; 3],
    eps: [Vec<f64>; 3],
    cv: [Vec<f64>; 3],
}

/// Where the DEM stands in the current exchange interval (the sub-cycle).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SubCycle {
    /// DEM steps in the sub-cycle, and how many are left.
    block: usize,
    left: usize,
    /// Time at the start of the sub-cycle.
    block_start: f64,
}

/// What the coupling has counted since the run began.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Tally {
    /// Blast energy of the inlets, J (paper eq. 18).
    blast_energy: f64,
    unconverged_in_a_row: usize,
    unconverged: u64,
    gas_steps: u64,
    sweeps: u64,
    /// Wall time spent spreading particles, computing drag and forces; and in the gas solver.
    coupling_time: Duration,
    sola_time: Duration,
}

impl Coupling {
    /// Couples `gas` to the particles of `system` and sets their first gas forces (the gas as it
    /// is, normally at rest: buoyancy and the drag of still gas).
    pub fn new(gas: GasSolver, params: CouplingParams, system: &mut System) -> Self {
        Self::with_fixed_beds(gas, params, &[], None, system)
    }

    /// Whether the state fits together: the gas solver's fields its grid ([`GasSolver::check`]),
    /// and every per-cell and per-face array the grid's counts. A coupling read back from a file
    /// is checked before it steps.
    pub fn check(&self) -> Result<(), String> {
        self.gas.check()?;
        let grid = self.gas.grid();
        let cells = grid.num_cells();
        let faces = |a: usize| face_shape(grid.n, a).iter().product::<usize>();
        let fields = [&self.eps_old, &self.eps_new].iter().all(|f| f.fits(grid))
            && [&self.drag_k, &self.solid_vel, &self.grad]
                .iter()
                .all(|f| f.fits(grid));
        let s = &self.sums;
        let per_cell = [&s.solid, &s.scratch, &self.fixed, &self.cell_b]
            .into_iter()
            .chain(&s.momentum)
            .chain(&self.cell_bu)
            .chain(&self.cell_dp)
            .all(|v| v.len() == cells);
        let per_face = [
            &self.face.c,
            &self.face.w,
            &self.face.c_fixed,
            &self.face.k,
            &self.face.vs,
            &self.face.eps,
            &self.face.cv,
            &self.u_face,
            &self.flux_face,
            &self.g_face,
        ]
        .iter()
        .all(|per_axis| (0..3).all(|a| per_axis[a].len() == faces(a)))
            && (0..3).all(|a| self.inflow[a].len() == faces(a));
        if fields && per_cell && per_face {
            Ok(())
        } else {
            Err(format!(
                "the coupling's arrays do not fit its {:?} gas cells",
                grid.n
            ))
        }
    }

    /// [`Coupling::new`] with fixed beds in the gas, some of them perhaps resolved later.
    pub fn with_fixed_beds(
        gas: GasSolver,
        params: CouplingParams,
        beds: &[FixedBed],
        pending: Option<InitialVoidage>,
        system: &mut System,
    ) -> Self {
        let grid = gas.grid().clone();
        let n = grid.n;
        let cells = grid.num_cells();
        let faces = |a: usize| face_shape(n, a).iter().product::<usize>();
        let per_face = || std::array::from_fn(|a| vec![0.0; faces(a)]);
        let per_cell = || std::array::from_fn(|_| vec![0.0; cells]);
        let mut c = Coupling {
            params,
            foot: Footprint::default(),
            sums: CellSums {
                solid: vec![0.0; cells],
                momentum: per_cell(),
                scratch: vec![0.0; cells],
            },
            eps_old: CellField::filled(&grid, 1.0),
            eps_new: CellField::filled(&grid, 1.0),
            drag_k: FaceFields::zeros(&grid),
            solid_vel: FaceFields::zeros(&grid),
            grad: FaceFields::zeros(&grid),
            fixed: fixed_solid(&grid, beds),
            beds: beds.to_vec(),
            pending,
            cell_b: vec![0.0; cells],
            face: FaceDrag {
                c: per_face(),
                w: per_face(),
                c_fixed: per_face(),
                k: per_face(),
                vs: per_face(),
                eps: per_face(),
                cv: per_face(),
            },
            inflow: std::array::from_fn(|a| vec![false; faces(a)]),
            u_face: per_face(),
            flux_face: per_face(),
            g_face: per_face(),
            cell_bu: per_cell(),
            cell_dp: per_cell(),
            forces: Vec::new(),
            eps_between: Vec::new(),
            chunk_sums: Vec::new(),
            plane_sums: Vec::new(),
            converted: Vec::new(),
            smooth_work: Vec::new(),
            exchange: Exchange::default(),
            cycle: SubCycle {
                block: 0,
                left: 0,
                block_start: system.time(),
            },
            tally: Tally {
                blast_energy: 0.0,
                unconverged_in_a_row: 0,
                unconverged: 0,
                gas_steps: 0,
                sweeps: 0,
                coupling_time: Duration::ZERO,
                sola_time: Duration::ZERO,
            },
            gas,
        };
        c.sample_particles(&system.particles);
        std::mem::swap(&mut c.eps_old, &mut c.eps_new);
        c.update_forces(system);
        c
    }

    pub fn gas(&self) -> &GasSolver {
        &self.gas
    }

    /// Replaces the gas solver's numerical parameters ([`GasSolver::set_params`]).
    pub fn set_sola_params(&mut self, params: gas::SolaParams) -> Result<(), GasError> {
        self.gas.set_params(params)
    }

    /// Sets the gas steps per exchange (at least 1), from the next sub-cycle on.
    pub fn set_substeps(&mut self, m: usize) {
        self.params.substeps = m.max(1);
    }

    /// ε at cell centres from the particles (and the fixed beds) at the last gas step.
    pub fn void_fraction(&self) -> &CellField {
        &self.eps_old
    }

    /// Cumulative blast energy of the inlets, J (paper eq. 18; see `Coupling::step_gas`).
    pub fn blast_energy(&self) -> f64 {
        self.tally.blast_energy
    }

    /// The momentum exchange of the last force evaluation.
    pub fn exchange(&self) -> Exchange {
        self.exchange
    }

    /// Gas steps so far and pressure sweeps they took.
    pub fn gas_steps(&self) -> (u64, u64) {
        (self.tally.gas_steps, self.tally.sweeps)
    }

    /// Gas steps whose pressure iteration hit its cap.
    pub fn unconverged_steps(&self) -> u64 {
        self.tally.unconverged
    }

    /// Wall time in the coupling (void fraction, drag, forces) and in the gas solver.
    pub fn timing(&self) -> [Duration; 2] {
        [self.tally.coupling_time, self.tally.sola_time]
    }

    /// The gas force on each particle (slot order) of the current sub-cycle.
    pub fn forces(&self) -> &[DVec3] {
        &self.forces
    }

    /// Solid volume of the particles as the grid holds it, m³, before clamping and smoothing
    /// and without the fixed beds (for the conservation check against ΣV_p).
    pub fn grid_solid_volume(&self) -> f64 {
        self.sums.solid.iter().sum()
    }

    /// Call before every DEM step of `dt`: at the end of a sub-cycle it steps the gas over it and
    /// sets the particles' new gas forces, then starts the next sub-cycle. A sub-cycle is as
    /// many DEM steps as fit in m = `substeps` gas steps at the Courant limit, so each of its m
    /// gas steps of (block·Δt)/m keeps within the limit.
    pub fn before_dem_step(&mut self, system: &mut System, dt: f64) -> Result<(), GasFailure> {
        if self.cycle.left == 0 {
            self.resolve_initial_voidage(&system.particles, system.time());
            if self.cycle.block > 0 {
                self.step_gas(system, self.cycle.block as f64 * dt)?;
            }
            // The longest sub-cycle that could start now: an inlet still off at its end counts
            // for nothing, so the gas before the blast steps at its own pace.
            let horizon = system.time() + MAX_SUBCYCLE as f64 * dt;
            let limit = self.gas.max_stable_dt_until(&self.eps_old, horizon);
            self.cycle.block = if limit.is_finite() {
                ((self.params.substeps as f64 * limit / dt).floor() as usize).clamp(1, MAX_SUBCYCLE)
            } else {
                MAX_SUBCYCLE
            };
            self.cycle.left = self.cycle.block;
            self.cycle.block_start = system.time();
        }
        self.cycle.left -= 1;
        Ok(())
    }

    /// The gas steps over the finished sub-cycle of length `dt_c`, then the new particle forces.
    /// The particles' ε is known at the sub-cycle's ends; the m gas steps take it linearly in
    /// between, so that ∂ε/∂t is the same over each, and hold the drag coefficients of the new ε.
    /// A sub-cycle of one DEM step longer than m gas steps at the Courant limit takes as many
    /// gas steps as the limit needs (up to [`MAX_SUBCYCLE`]; beyond, the run fails).
    fn step_gas(&mut self, system: &mut System, dt_c: f64) -> Result<(), GasFailure> {
        let t = self.cycle.block_start;
        let t0 = Instant::now();
        self.sample_particles(&system.particles);
        let t1 = Instant::now();
        let mut m = self.params.substeps.max(1);
        if self.cycle.block == 1 {
            // The gas may need a shorter step than one DEM step: as many as its limit asks.
            let limit = self.gas.max_stable_dt_until(&self.eps_old, t + dt_c);
            let needed = (dt_c / limit).ceil();
            if needed > MAX_SUBCYCLE as f64 {
                return Err(GasFailure {
                    time: t,
                    what: format!(
                        "the gas's Courant limit, {limit:.3e} s, is more than {MAX_SUBCYCLE} \
                         times shorter than the DEM step of {dt_c:.3e} s (a shorter run.dt or \
                         coarser gas.cells would keep up with it)"
                    ),
                });
            }
            m = m.max(needed as usize);
        }
        let dt_g = dt_c / m as f64;
        if m > 1 && self.eps_between.len() != 2 {
            self.eps_between = vec![self.eps_old.clone(), self.eps_old.clone()];
        }
        for j in 0..m {
            let tj = t + j as f64 * dt_g;
            if j + 1 < m {
                let s = (j + 1) as f64 / m as f64;
                self.eps_between[1].lerp(&self.eps_old, &self.eps_new, s);
            }
            let from = if j == 0 {
                &self.eps_old
            } else {
                &self.eps_between[0]
            };
            let to = if j + 1 == m {
                &self.eps_new
            } else {
                &self.eps_between[1]
            };
            let report = self
                .gas
                .step(dt_g, tj, to, from, &self.drag_k, &self.solid_vel)
                .map_err(|e: GasError| GasFailure {
                    time: tj + dt_g,
                    what: e.to_string(),
                })?;
            self.count_gas_step(&report, tj + dt_g)?;
            if j + 1 < m {
                self.tally.blast_energy += dt_g * self.inlet_power(tj + dt_g, &self.eps_between[1]);
                self.eps_between.swap(0, 1);
            }
        }
        let t2 = Instant::now();
        std::mem::swap(&mut self.eps_old, &mut self.eps_new);
        self.update_forces(system);
        self.tally.blast_energy += dt_g * self.inlet_power(t + dt_c, &self.eps_old);
        self.tally.coupling_time += (t1 - t0) + t2.elapsed();
        self.tally.sola_time += t2 - t1;
        Ok(())
    }

    /// Counts a gas step ending at `t_end` and its sweeps; fails the run after
    /// `max_unconverged_steps` unconverged ones in a row, and warns at the first of a run of them.
    fn count_gas_step(&mut self, report: &StepReport, t_end: f64) -> Result<(), GasFailure> {
        self.tally.gas_steps += 1;
        self.tally.sweeps += report.iterations as u64;
        if report.converged {
            self.tally.unconverged_in_a_row = 0;
            return Ok(());
        }
        self.tally.unconverged_in_a_row += 1;
        self.tally.unconverged += 1;
        let what = format!(
            "the pressure iteration did not converge in {} sweeps (max|D| = {:.3e} 1/s, \
             threshold {:.3e} 1/s)",
            report.iterations, report.max_divergence, report.threshold
        );
        if self.tally.unconverged_in_a_row >= self.params.max_unconverged_steps {
            return Err(GasFailure {
                time: t_end,
                what: format!(
                    "{what}, {} gas steps in a row (gas.max_unconverged_steps)",
                    self.tally.unconverged_in_a_row
                ),
            });
        }
        if self.tally.unconverged_in_a_row == 1 {
            eprintln!("warning: t = {t_end:.6e} s: gas {what}");
        }
        Ok(())
    }

    /// Paper eq. 18, e_b = (½ρ_g u² + p)·V per unit time, summed over the inlets at time `t`:
    /// for a tuyere the true tuyere velocity s·u_g, its volume flow s·V_act and the gauge pressure
    /// of the cell in front of it; for a uniform inlet face the same per face cell, with its
    /// interstitial velocity, the voidage `eps` and the pressure of the cell behind it.
    fn inlet_power(&self, t: f64, eps: &CellField) -> f64 {
        let rho = self.gas.props().density;
        let bcs = self.gas.boundary_conditions();
        let mut power = 0.0;
        for (k, ty) in bcs.tuyeres.iter().enumerate() {
            let s = ty.ramp.factor(t);
            let flow = ty.flow();
            let p = self.gas.tuyere_inlet_pressure(k).unwrap_or(0.0);
            let u = s * flow.velocity;
            power += (0.5 * rho * u * u + p) * s * flow.actual_volume_flow;
        }
        let grid = self.gas.grid();
        let n = grid.n;
        for face in BoxFace::ALL {
            if !matches!(bcs.faces[face.index()], FaceBc::Inlet { .. }) {
                continue;
            }
            let a = face.axis();
            let (b, c) = match a {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            let area = grid.face_area(a);
            let vel = self.gas.velocity();
            for jc in 0..n[c] {
                for jb in 0..n[b] {
                    let mut q = [0usize; 3];
                    q[a] = if face.is_max() { n[a] } else { 0 };
                    q[b] = jb;
                    q[c] = jc;
                    let mut cell = q;
                    cell[a] = if face.is_max() { n[a] - 1 } else { 0 };
                    let u = match a {
                        0 => vel.x.get(q[0], q[1], q[2]),
                        1 => vel.y.get(q[0], q[1], q[2]),
                        _ => vel.z.get(q[0], q[1], q[2]),
                    } * face.inward_sign();
                    let eps = eps.get(cell[0], cell[1], cell[2]);
                    let p = self.gas.pressure().get(cell[0], cell[1], cell[2]);
                    power += (0.5 * rho * u * u + p) * eps * u * area;
                }
            }
        }
        power
    }

    /// On boundary faces where gas flows in (a uniform inlet, a tuyere's open cells), the gas
    /// velocity is prescribed, so the solver has no momentum equation there. The drag D_f that
    /// the particles of the inlet half-cell get from that face is then balanced by the pressure
    /// gradient of the half-cell's steady momentum balance, ε_f V_f ∂p/∂x_a = −D_f (gas inertia
    /// neglected): the gas pays for it through a higher inlet pressure, as a distributor does,
    /// and a tap at the inlet face reads the weight a fluidised bed puts on it.
    fn inflow_gradients(&mut self, a: usize) {
        let n = self.gas.grid().n;
        let faces = &self.gas.boundary_conditions().faces;
        let s = face_shape(n, a);
        for (along, face) in [(0, 2 * a), (n[a], 2 * a + 1)] {
            let outlet = matches!(faces[face], FaceBc::Outlet { .. });
            let inward = if face % 2 == 0 { 1.0 } else { -1.0 };
            let (b, c) = match a {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            for jc in 0..s[c] {
                for jb in 0..s[b] {
                    let mut q = [0; 3];
                    (q[a], q[b], q[c]) = (along, jb, jc);
                    let f = flat(s, q[0], q[1], q[2]);
                    let u = self.u_face[a][f];
                    let inflow = !outlet && inward * u > 0.0;
                    self.inflow[a][f] = inflow;
                    if inflow {
                        let d = self.face.c[a][f] * u - self.face.w[a][f];
                        self.g_face[a][f] = -d / (self.face.eps[a][f] * self.face.cv[a][f]);
                    }
                }
            }
        }
    }

    /// Gauge pressure at `point`, Pa: the gas solver's interpolation, extended across the
    /// half-cell in front of an inflow face with that face's pressure gradient
    /// (`Coupling::inflow_gradients`), so that a probe on the face reads the inlet pressure.
    pub fn pressure_at(&self, point: [f64; 3]) -> f64 {
        let grid = self.gas.grid();
        let n = grid.n;
        let mut p = self.gas.pressure_at(point);
        let cell = grid.cell_containing(point);
        for a in 0..3 {
            let lo_centre = grid.min[a] + 0.5 * grid.dx[a];
            let hi_centre = grid.max[a] - 0.5 * grid.dx[a];
            let (along, centre) = if point[a] < lo_centre {
                (0, lo_centre)
            } else if point[a] > hi_centre {
                (n[a], hi_centre)
            } else {
                continue;
            };
            let mut q = cell;
            q[a] = along;
            let f = flat(face_shape(n, a), q[0], q[1], q[2]);
            if self.inflow[a][f] {
                p += (point[a] - centre) * self.g_face[a][f];
            }
        }
        p
    }

    /// The drag reaction face by face: B_f(Φ_f u_f − Σφv) on the gas where the solver computes
    /// the face velocity (as ρ_g ε_f K_f (u_f − v_s,f) V_f, the form the solver uses), on the
    /// boundary where it is prescribed.
    fn exchange_balance(&mut self, on_particles: DVec3, pressure: DVec3) -> Exchange {
        let n = self.gas.grid().n;
        let rho = self.gas.props().density;
        let faces = &self.gas.boundary_conditions().faces;
        let mut on_gas = DVec3::ZERO;
        let mut on_boundaries = DVec3::ZERO;
        let mut on_fixed_beds = DVec3::ZERO;
        for a in 0..3 {
            let s = face_shape(n, a);
            let plane = s[0] * s[1];
            let (u, c, w, fix) = (
                &self.u_face[a],
                &self.face.c[a],
                &self.face.w[a],
                &self.face.c_fixed[a],
            );
            let (inflow, e, kf, vs, cv) = (
                &self.inflow[a],
                &self.face.eps[a],
                &self.face.k[a],
                &self.face.vs[a],
                &self.face.cv[a],
            );
            self.plane_sums.resize(s[2], [0.0; 3]);
            // Per face plane (gas, boundaries, fixed beds), then summed in plane order.
            self.plane_sums
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, out)| {
                    *out = [0.0; 3];
                    for j in 0..s[1] {
                        for i in 0..s[0] {
                            let f = plane * k + i + s[0] * j;
                            let along = [i, j, k][a];
                            let solved = if along == 0 || along == n[a] {
                                let face = 2 * a + usize::from(along == n[a]);
                                matches!(faces[face], FaceBc::Outlet { .. })
                            } else {
                                true
                            };
                            let drag = c[f] * u[f] - w[f];
                            out[2] += fix[f] * u[f];
                            if inflow[f] {
                                // Paid for by the inlet pressure (`inflow_gradients`).
                                out[0] -= drag;
                            } else if solved {
                                out[0] -= rho * e[f] * kf[f] * (u[f] - vs[f]) * cv[f];
                            } else {
                                out[1] -= drag;
                            }
                        }
                    }
                });
            for p in &self.plane_sums {
                on_gas[a] += p[0];
                on_boundaries[a] += p[1];
                on_fixed_beds[a] += p[2];
            }
        }
        Exchange {
            on_particles,
            on_gas,
            on_boundaries,
            on_fixed_beds,
            pressure_on_particles: pressure,
        }
    }
}

#[cfg(test)]
mod tests;
