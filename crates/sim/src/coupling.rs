//! The coupler between the particles and the gas (DESIGN §2.3–2.4, paper eqs. 3–6 and 14).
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
use gas::{drag, BoxFace, CellField, FaceBc, FaceFields, GasError, GasSolver, Grid, StepReport};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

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
    #[serde(deserialize_with = "crate::checkpoint::substeps_since_format_9")]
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

/// Which cells a particle overlaps along each axis, and the share of its volume in each: worked
/// out from the particle's centre whenever asked. Storing them costs more than computing them
/// (60 bytes a particle, written once and read twice per gas step, where the arithmetic is a few
/// segment volumes), so only the particles' order by z-layer is kept. Scratch of one gas step,
/// not part of a checkpoint.
#[derive(Debug, Default)]
struct Footprint {
    /// Most cells a particle spans along one axis.
    span: usize,
    /// The grid: its low corner, cell widths and their inverses, cells per axis.
    min: [f64; 3],
    dx: [f64; 3],
    inv_dx: [f64; 3],
    n: [usize; 3],
    /// First z-layer of each particle.
    first_z: Vec<u32>,
    /// Particles by the z-layer of their first cell, in slot order within a layer:
    /// `by_layer[layer_start[k]..layer_start[k + 1]]`. Lets runs of `span` layers be summed in
    /// parallel, each in a fixed order.
    layer_start: Vec<u32>,
    by_layer: Vec<u32>,
    /// Per particle chunk and layer: the count, then the next free place while sorting.
    chunk_counts: Vec<u32>,
}

/// The footprint is scratch: nothing is written for it. Checkpoints of formats 4 and 5 stored its
/// cells and shares (span, first cells, counts, shares), which are read and dropped.
mod footprint_scratch {
    use super::Footprint;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(_: &Footprint, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_unit()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Footprint, D::Error> {
        if crate::checkpoint::footprint_stored() {
            type Stored = (usize, Vec<[u32; 3]>, Vec<[u8; 3]>, Vec<f64>);
            Stored::deserialize(d)?;
        } else {
            <()>::deserialize(d)?;
        }
        Ok(Footprint::default())
    }
}

/// Sums over the grid (physical cells, x fastest).
#[derive(Debug, Serialize, Deserialize)]
struct CellSums {
    solid: Vec<f64>,
    momentum: [Vec<f64>; 3],
    /// Scratch for smoothing.
    scratch: Vec<f64>,
}

/// The coupled state: the gas solver and everything exchanged with the particles.
/// Everything here is state: a checkpoint serialises it whole, so that a resumed run continues bit
/// for bit.
#[derive(Serialize, Deserialize)]
pub struct Coupling {
    gas: GasSolver,
    params: CouplingParams,
    #[serde(with = "footprint_scratch")]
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
    /// Per face (flat, per axis): the drag's C_f and W_f (the gas loses C_f u_f − W_f), and the
    /// fixed beds' part of C_f.
    c_face: [Vec<f64>; 3],
    w_face: [Vec<f64>; 3],
    c_fixed: [Vec<f64>; 3],
    /// K_f, v_s,f, ε_f and the face's control volume in the box, as handed to the gas step.
    k_face: [Vec<f64>; 3],
    vs_face: [Vec<f64>; 3],
    eps_face: [Vec<f64>; 3],
    cv_face: [Vec<f64>; 3],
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
    exchange: Exchange,
    /// DEM steps in the current exchange interval (the sub-cycle), and how many are left.
    block: usize,
    left: usize,
    /// Time at the start of the current sub-cycle.
    block_start: f64,
    blast_energy: f64,
    unconverged_in_a_row: usize,
    unconverged: u64,
    gas_steps: u64,
    sweeps: u64,
    /// Wall time spent spreading particles, computing drag and forces; and in the gas solver.
    coupling_time: Duration,
    sola_time: Duration,
}

/// Fraction of a sphere of radius r below the plane at height h over its centre, h ∈ [−r, r]:
/// the spherical segment π(r+h)²(2r−h)/3 over 4πr³/3 (the volume of a spherical cap, e.g.
/// Bronshtein & Semendyayev §3.3.4). Clamped outside [−r, r].
pub fn segment_fraction(h: f64, r: f64) -> f64 {
    let h = h.clamp(-r, r);
    (r + h) * (r + h) * (2.0 * r - h) / (4.0 * r * r * r)
}

impl Footprint {
    /// Takes the grid and sorts the particles by the z-layer of their first cell. The shares
    /// along each axis are the exact fraction of the sphere between the cell's planes
    /// ([`segment_fraction`]); the outermost cells take what lies beyond the box, so the shares
    /// sum to 1 to round-off.
    fn compute(&mut self, grid: &Grid, p: &Particles) {
        let n = p.len();
        let rmax = p.max_radius();
        self.span = (0..3)
            .map(|a| ((2.0 * rmax / grid.dx[a]).ceil() as usize + 1).min(grid.n[a]))
            .max()
            .unwrap_or(1)
            .max(1);
        self.min = grid.min;
        self.dx = grid.dx;
        self.inv_dx = grid.dx.map(|d| 1.0 / d);
        self.n = grid.n;
        let mut first_z = std::mem::take(&mut self.first_z);
        first_z.resize(n, 0);
        let this = &*self;
        first_z
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, f) in out.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    *f = this.range(2, p.pos[i].z, p.radius[i]).0 as u32;
                }
            });
        self.first_z = first_z;
        // Counting sort by first z-layer (stable), in parallel by chunks of particles: each
        // chunk counts its particles per layer, and places them from its own offsets, which
        // follow from the counts of the layers below and of the chunks before it.
        let layers = grid.n[2];
        let chunks = n.div_ceil(CHUNK);
        let mut counts = std::mem::take(&mut self.chunk_counts);
        counts.clear();
        counts.resize(chunks * layers, 0);
        counts
            .par_chunks_mut(layers)
            .zip(self.first_z.par_chunks(CHUNK))
            .for_each(|(count, first)| {
                for &f in first {
                    count[f as usize] += 1;
                }
            });
        self.layer_start.clear();
        self.layer_start.resize(layers + 1, 0);
        let mut next = 0;
        for k in 0..layers {
            self.layer_start[k] = next;
            for c in 0..chunks {
                let m = counts[c * layers + k];
                counts[c * layers + k] = next;
                next += m;
            }
        }
        self.layer_start[layers] = next;
        self.by_layer.clear();
        self.by_layer.resize(n, 0);
        let slots = SlotWriter::new(&mut self.by_layer);
        counts
            .par_chunks_mut(layers)
            .zip(self.first_z.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(c, (offset, first))| {
                for (k, &f) in first.iter().enumerate() {
                    let slot = &mut offset[f as usize];
                    slots.set(*slot as usize, (c * CHUNK + k) as u32);
                    *slot += 1;
                }
            });
        self.chunk_counts = counts;
    }

    /// First and last cell along axis `a` of a sphere at `x` of radius `r` (at most `span`).
    #[inline]
    fn range(&self, a: usize, x: f64, r: f64) -> (usize, usize) {
        // Truncation is the floor here: below the box the index clamps to 0 anyway (and `as`
        // saturates), and it avoids a libm call per axis; to i64, as a single conversion.
        let last = self.n[a] as i64 - 1;
        let cell = |y: f64| (((y - self.min[a]) * self.inv_dx[a]) as i64).clamp(0, last) as usize;
        let c0 = cell(x - r);
        (c0, cell(x + r).min(c0 + self.span - 1))
    }

    /// Fraction of the sphere below the upper plane of cell `m` of its `range` along axis `a`
    /// (all of it for the last cell).
    #[inline]
    fn below_top(&self, a: usize, m: usize, range: (usize, usize), x: f64, r: f64) -> f64 {
        if m == range.1 {
            1.0
        } else {
            segment_fraction(self.min[a] + (m + 1) as f64 * self.dx[a] - x, r)
        }
    }

    /// Calls `f(cell, share)` for the cells of `range` along axis `a` in order, each share the
    /// volume below the cell's upper plane less that below the previous cell's.
    #[inline]
    fn for_each_share(
        &self,
        a: usize,
        range: (usize, usize),
        x: f64,
        r: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let mut below = 0.0;
        for cc in range.0..=range.1 {
            let top = self.below_top(a, cc, range, x, r);
            f(cc, top - below);
            below = top;
        }
    }

    /// Calls `f(cell, volume share)` for every cell particle i overlaps, V_{i,c} = V_p·s_x·s_y·s_z.
    #[inline]
    fn for_each_cell(&self, p: &Particles, i: usize, volume: f64, mut f: impl FnMut(usize, f64)) {
        let (x, r) = (p.pos[i], p.radius[i]);
        let layer = self.n[0] * self.n[1];
        let (rx, ry) = (self.range(0, x.x, r), self.range(1, x.y, r));
        self.for_each_share(2, self.range(2, x.z, r), x.z, r, |kz, sz| {
            let wz = volume * sz;
            self.for_each_share(1, ry, x.y, r, |cy, sy| {
                let (wy, row) = (wz * sy, layer * kz + self.n[0] * cy);
                self.for_each_share(0, rx, x.x, r, |cx, sx| f(row + cx, wy * sx));
            });
        });
    }

    /// Particles whose first cell is in z-layer `kz`, in slot order. Their footprints lie in
    /// layers `kz..kz + span`.
    fn starting_in_layer(&self, kz: usize) -> &[u32] {
        &self.by_layer[self.layer_start[kz] as usize..self.layer_start[kz + 1] as usize]
    }
}

/// `by_layer`, written by the particle chunks of the sort at once: each writes the places that
/// its offsets reserved for it, so no two write the same entry. Relaxed atomics make that a
/// matter of correct numbers, not of memory safety; on x86-64 they are plain stores.
struct SlotWriter<'a>(&'a [AtomicU32]);

impl<'a> SlotWriter<'a> {
    fn new(slots: &'a mut [u32]) -> Self {
        const {
            assert!(std::mem::size_of::<u32>() == std::mem::size_of::<AtomicU32>());
            assert!(std::mem::align_of::<u32>() == std::mem::align_of::<AtomicU32>());
        }
        // SAFETY: same size and alignment (checked above), every bit pattern is valid for both,
        // and the exclusive borrow of `slots` is held for the lifetime of the atomic view.
        SlotWriter(unsafe { &*(slots as *mut [u32] as *const [AtomicU32]) })
    }

    #[inline]
    fn set(&self, i: usize, v: u32) {
        self.0[i].store(v, Ordering::Relaxed);
    }
}

/// Flat index helpers over a field of `shape` entries, x fastest.
#[inline]
fn flat(shape: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    i + shape[0] * (j + shape[1] * k)
}

fn face_shape(n: [usize; 3], a: usize) -> [usize; 3] {
    std::array::from_fn(|b| n[b] + usize::from(b == a))
}

/// ε on face `q` (physical face index along axis `a`) as the gas solver takes it: the mean of
/// the two cells, or the one cell's value on a boundary face.
fn face_mean(eps: &CellField, n: [usize; 3], a: usize, q: [usize; 3]) -> f64 {
    let mut lo = q;
    match q[a] {
        0 => eps.get(q[0], q[1], q[2]),
        m if m == n[a] => {
            lo[a] -= 1;
            eps.get(lo[0], lo[1], lo[2])
        }
        _ => {
            lo[a] -= 1;
            0.5 * (eps.get(q[0], q[1], q[2]) + eps.get(lo[0], lo[1], lo[2]))
        }
    }
}

fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

impl Coupling {
    /// Couples `gas` to the particles of `system` and sets their first gas forces (the gas as it
    /// is, normally at rest: buoyancy and the drag of still gas).
    pub fn new(gas: GasSolver, params: CouplingParams, system: &mut System) -> Self {
        Self::with_fixed_beds(gas, params, &[], None, system)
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
            c_face: per_face(),
            w_face: per_face(),
            c_fixed: per_face(),
            k_face: per_face(),
            vs_face: per_face(),
            eps_face: per_face(),
            cv_face: per_face(),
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
            exchange: Exchange::default(),
            block: 0,
            left: 0,
            block_start: system.time(),
            blast_energy: 0.0,
            unconverged_in_a_row: 0,
            unconverged: 0,
            gas_steps: 0,
            sweeps: 0,
            coupling_time: Duration::ZERO,
            sola_time: Duration::ZERO,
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
        self.blast_energy
    }

    /// The momentum exchange of the last force evaluation.
    pub fn exchange(&self) -> Exchange {
        self.exchange
    }

    /// Gas steps so far and pressure sweeps they took.
    pub fn gas_steps(&self) -> (u64, u64) {
        (self.gas_steps, self.sweeps)
    }

    /// Gas steps whose pressure iteration hit its cap.
    pub fn unconverged_steps(&self) -> u64 {
        self.unconverged
    }

    /// Wall time in the coupling (void fraction, drag, forces) and in the gas solver.
    pub fn timing(&self) -> [Duration; 2] {
        [self.coupling_time, self.sola_time]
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
        if self.left == 0 {
            self.resolve_initial_voidage(&system.particles, system.time());
            if self.block > 0 {
                self.step_gas(system, self.block as f64 * dt)?;
            }
            let limit = self.gas.max_stable_dt(&self.eps_old);
            self.block = if limit.is_finite() {
                ((self.params.substeps as f64 * limit / dt).floor() as usize).clamp(1, MAX_SUBCYCLE)
            } else {
                MAX_SUBCYCLE
            };
            self.left = self.block;
            self.block_start = system.time();
        }
        self.left -= 1;
        Ok(())
    }

    /// The voidage of each fixed bed, as used now.
    pub fn fixed_bed_voidage(&self) -> Vec<f64> {
        self.beds.iter().map(|b| b.voidage).collect()
    }

    /// Gives the `"initial"` fixed beds the settled bed's voidage once the blast is due (at the
    /// end of the sub-cycle that reaches it, time `t`). The last step's ε moves with them, so the
    /// change is no ∂ε/∂t for the gas. A bed less than a cell deep keeps the provisional value,
    /// which `raceway check` showed.
    fn resolve_initial_voidage(&mut self, p: &Particles, t: f64) {
        let Some(pending) = self.pending.as_ref() else {
            return;
        };
        if t < pending.at {
            return;
        }
        let grid = self.gas.grid().clone();
        if let Some(v) = initial_bed_voidage(&grid, p, pending.lo, pending.hi) {
            for &b in &pending.beds {
                self.beds[b].voidage = v;
            }
            let fixed = fixed_solid(&grid, &self.beds);
            let scratch = &mut self.sums.scratch;
            self.eps_old.copy_to_slice(scratch);
            for ((e, new), old) in scratch.iter_mut().zip(&fixed).zip(&self.fixed) {
                *e = (*e - (new - old) / grid.cell_volume()).clamp(self.params.min_voidage, 1.0);
            }
            self.eps_old.copy_from_slice(scratch);
            self.fixed = fixed;
        }
        self.pending = None;
    }

    /// The gas steps over the finished sub-cycle of length `dt_c`, then the new particle forces.
    /// The particles' ε is known at the sub-cycle's ends; the m gas steps take it linearly in
    /// between, so that ∂ε/∂t is the same over each, and hold the drag coefficients of the new ε.
    /// A sub-cycle of one DEM step longer than m gas steps at the Courant limit takes as many
    /// gas steps as the limit needs (up to [`MAX_SUBCYCLE`]; beyond, the run fails).
    fn step_gas(&mut self, system: &mut System, dt_c: f64) -> Result<(), GasFailure> {
        let t = self.block_start;
        let t0 = Instant::now();
        self.sample_particles(&system.particles);
        let t1 = Instant::now();
        let mut m = self.params.substeps.max(1);
        if self.block == 1 {
            // The gas may need a shorter step than one DEM step: as many as its limit asks.
            let limit = self.gas.max_stable_dt(&self.eps_old);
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
                self.blast_energy += dt_g * self.inlet_power(tj + dt_g, &self.eps_between[1]);
                self.eps_between.swap(0, 1);
            }
        }
        let t2 = Instant::now();
        std::mem::swap(&mut self.eps_old, &mut self.eps_new);
        self.update_forces(system);
        self.blast_energy += dt_g * self.inlet_power(t + dt_c, &self.eps_old);
        self.coupling_time += (t1 - t0) + t2.elapsed();
        self.sola_time += t2 - t1;
        Ok(())
    }

    /// Counts a gas step ending at `t_end` and its sweeps; fails the run after
    /// `max_unconverged_steps` unconverged ones in a row, and warns at the first of a run of them.
    fn count_gas_step(&mut self, report: &StepReport, t_end: f64) -> Result<(), GasFailure> {
        self.gas_steps += 1;
        self.sweeps += report.iterations as u64;
        if report.converged {
            self.unconverged_in_a_row = 0;
            return Ok(());
        }
        self.unconverged_in_a_row += 1;
        self.unconverged += 1;
        let what = format!(
            "the pressure iteration did not converge in {} sweeps (max|D| = {:.3e} 1/s, \
             threshold {:.3e} 1/s)",
            report.iterations, report.max_divergence, report.threshold
        );
        if self.unconverged_in_a_row >= self.params.max_unconverged_steps {
            return Err(GasFailure {
                time: t_end,
                what: format!(
                    "{what}, {} gas steps in a row (gas.max_unconverged_steps)",
                    self.unconverged_in_a_row
                ),
            });
        }
        if self.unconverged_in_a_row == 1 {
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

    /// Steps 2–3: ε (into `eps_new`), then K_f and v_s,f from the particles as they are now and
    /// the gas velocity of the last step.
    fn sample_particles(&mut self, p: &Particles) {
        let grid = self.gas.grid().clone();
        let n = grid.n;
        self.foot.compute(&grid, p);
        let sums = &mut self.sums;
        let foot = &self.foot;
        let [mx, my, mz] = &mut sums.momentum;
        // Each particle once, with the particles of every `span`-th starting layer in parallel:
        // their footprints cover disjoint runs of `span` layers, so each cell has one writer at
        // a time, and it takes its particles in a fixed order (by starting layer in phase order,
        // then by slot), whatever the thread count.
        let layer = n[0] * n[1];
        for x in [&mut sums.solid, &mut *mx, &mut *my, &mut *mz] {
            x.fill(0.0);
        }
        let run = foot.span * layer;
        for phase in 0..foot.span.min(n[2]) {
            let from = phase * layer;
            (
                sums.solid[from..].par_chunks_mut(run),
                mx[from..].par_chunks_mut(run),
                my[from..].par_chunks_mut(run),
                mz[from..].par_chunks_mut(run),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(m, (solid, mx, my, mz))| {
                    let kz = phase + m * foot.span;
                    let base = kz * layer;
                    for &i in foot.starting_in_layer(kz) {
                        let i = i as usize;
                        let (v, vol) = (p.vel[i], sphere_volume(p.radius[i]));
                        foot.for_each_cell(p, i, vol, |c, w| {
                            let c = c - base;
                            solid[c] += w;
                            mx[c] += w * v.x;
                            my[c] += w * v.y;
                            mz[c] += w * v.z;
                        });
                    }
                });
        }
        // ε from the (optionally smoothed) solid volume, clamped.
        let vc = grid.cell_volume();
        sums.scratch.copy_from_slice(&sums.solid);
        smooth(&mut sums.scratch, n, &grid, self.params.smoothing);
        for (x, fixed) in sums.scratch.iter_mut().zip(&self.fixed) {
            *x = (1.0 - (*x + fixed) / vc).clamp(self.params.min_voidage, 1.0);
        }
        self.eps_new.copy_from_slice(&sums.scratch);
        let eps: &[f64] = &sums.scratch;

        // Per cell: the slip of the gas through it (superficial flux of the last gas step over
        // ε_c, minus the mean solid velocity), Re_c and B_c.
        let props = *self.gas.props();
        let d_p = self.params.drag_diameter;
        let fs: [[usize; 3]; 3] = std::array::from_fn(|a| face_shape(n, a));
        for a in 0..3 {
            self.gas
                .velocity()
                .copy_to_face_slice(a, &mut self.u_face[a]);
        }
        // The superficial velocity ε_f u_f of the last gas step, with the face ε it had. Here and
        // below, z-planes in parallel: every entry has one writer, so any thread count agrees.
        for (a, s) in fs.into_iter().enumerate() {
            let (eps_old, u) = (&self.eps_old, &self.u_face[a]);
            let plane = s[0] * s[1];
            self.flux_face[a]
                .par_chunks_mut(plane)
                .enumerate()
                .for_each(|(k, out)| {
                    for j in 0..s[1] {
                        for i in 0..s[0] {
                            let f = i + s[0] * j;
                            out[f] = face_mean(eps_old, n, a, [i, j, k]) * u[plane * k + f];
                        }
                    }
                });
        }
        let (flux, solid, fixed, momentum) =
            (&self.flux_face, &sums.solid, &self.fixed, &sums.momentum);
        self.cell_b
            .par_chunks_mut(layer)
            .enumerate()
            .for_each(|(k, out)| {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let c = flat(n, i, j, k);
                        let (e, solid) = (eps[c], solid[c] + fixed[c]);
                        // No solid, no drag: B_c only ever multiplies the solid of its cell.
                        if solid == 0.0 {
                            out[i + n[0] * j] = 0.0;
                            continue;
                        }
                        let mut slip2 = 0.0;
                        for a in 0..3 {
                            let mut hi = [i, j, k];
                            hi[a] += 1;
                            let superficial = 0.5
                                * (flux[a][flat(fs[a], i, j, k)]
                                    + flux[a][flat(fs[a], hi[0], hi[1], hi[2])]);
                            let vs = momentum[a][c] / solid;
                            slip2 += (superficial / e - vs).powi(2);
                        }
                        let re = drag::reynolds(e, slip2.sqrt(), &props, d_p);
                        out[i + n[0] * j] = drag::particle_coefficient(e, re, &props, d_p, 1.0);
                    }
                }
            });

        // Per face: C_f, W_f, then K_f and v_s,f for the solver, with the new ε.
        let vc = grid.cell_volume();
        let cell_b = &self.cell_b;
        for a in 0..3 {
            let s = fs[a];
            let plane = s[0] * s[1];
            (
                self.c_face[a].par_chunks_mut(plane),
                self.w_face[a].par_chunks_mut(plane),
                self.c_fixed[a].par_chunks_mut(plane),
                self.k_face[a].par_chunks_mut(plane),
                self.vs_face[a].par_chunks_mut(plane),
                self.cv_face[a].par_chunks_mut(plane),
                self.eps_face[a].par_chunks_mut(plane),
            )
                .into_par_iter()
                .enumerate()
                .for_each(
                    |(k, (c_out, w_out, fix_out, k_out, vs_out, cv_out, e_out))| {
                        for j in 0..s[1] {
                            for i in 0..s[0] {
                                let f = i + s[0] * j;
                                let q = [i, j, k];
                                let left = (q[a] > 0).then(|| {
                                    let mut l = q;
                                    l[a] -= 1;
                                    flat(n, l[0], l[1], l[2])
                                });
                                let right = (q[a] < n[a]).then(|| flat(n, i, j, k));
                                // ε_f as the solver takes it, and the face's control volume in the box.
                                let (eps_f, cv) = match (left, right) {
                                    (Some(l), Some(r)) => (0.5 * (eps[l] + eps[r]), vc),
                                    (Some(c), None) | (None, Some(c)) => (eps[c], 0.5 * vc),
                                    (None, None) => {
                                        unreachable!("every face has a cell on one side")
                                    }
                                };
                                let (mut cf, mut wf, mut c_fix) = (0.0, 0.0, 0.0);
                                for c in [left, right].into_iter().flatten() {
                                    let b = cell_b[c];
                                    cf += 0.5 * eps_f * b * (solid[c] + fixed[c]) / eps[c];
                                    c_fix += 0.5 * eps_f * b * fixed[c] / eps[c];
                                    wf += 0.5 * b * momentum[a][c];
                                }
                                c_out[f] = cf;
                                w_out[f] = wf;
                                fix_out[f] = c_fix;
                                k_out[f] = cf / (props.density * eps_f * cv);
                                vs_out[f] = if cf > 0.0 { wf / cf } else { 0.0 };
                                cv_out[f] = cv;
                                e_out[f] = eps_f;
                            }
                        }
                    },
                );
            self.drag_k.set_axis_from_slice(a, &self.k_face[a]);
            self.solid_vel.set_axis_from_slice(a, &self.vs_face[a]);
        }
    }

    /// Step 5: per-cell force coefficients from the gas field, then each particle's force.
    fn update_forces(&mut self, system: &mut System) {
        let grid = self.gas.grid();
        let n = grid.n;
        self.gas.pressure_gradient_faces_into(&mut self.grad);
        for a in 0..3 {
            self.gas
                .velocity()
                .copy_to_face_slice(a, &mut self.u_face[a]);
            self.grad.copy_to_face_slice(a, &mut self.g_face[a]);
            self.inflow_gradients(a);
            let s = face_shape(n, a);
            let (u, g, e) = (&self.u_face[a], &self.g_face[a], &self.eps_face[a]);
            let (cell_b, eps_old) = (&self.cell_b, &self.eps_old);
            let layer = n[0] * n[1];
            (
                self.cell_bu[a].par_chunks_mut(layer),
                self.cell_dp[a].par_chunks_mut(layer),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(k, (bu, dp))| {
                    for j in 0..n[1] {
                        for i in 0..n[0] {
                            let c = flat(n, i, j, k);
                            let lo = flat(s, i, j, k);
                            let mut h = [i, j, k];
                            h[a] += 1;
                            let hi = flat(s, h[0], h[1], h[2]);
                            let to_cell = cell_b[c] / eps_old.get(i, j, k);
                            bu[i + n[0] * j] = 0.5 * to_cell * (e[lo] * u[lo] + e[hi] * u[hi]);
                            dp[i + n[0] * j] = 0.5 * (g[lo] + g[hi]);
                        }
                    }
                });
        }
        let p = &system.particles;
        let buoyancy = -self.gas.props().density * self.params.gravity;
        self.forces.resize(p.len(), DVec3::ZERO);
        let (foot, bu, b, dp) = (&self.foot, &self.cell_bu, &self.cell_b, &self.cell_dp);
        // Per chunk: the drag and the pressure-plus-buoyancy parts of the forces, summed in chunk
        // order afterwards (so in the same order for any thread count).
        self.chunk_sums
            .resize(p.len().div_ceil(CHUNK), (DVec3::ZERO, DVec3::ZERO));
        self.forces
            .par_chunks_mut(CHUNK)
            .zip(self.chunk_sums.par_iter_mut())
            .enumerate()
            .for_each(|(c, (fs, acc))| {
                *acc = (DVec3::ZERO, DVec3::ZERO);
                for (k, f) in fs.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let (v, vol) = (p.vel[i], sphere_volume(p.radius[i]));
                    let mut drag = DVec3::ZERO;
                    let mut pressure = vol * buoyancy;
                    foot.for_each_cell(p, i, vol, |cell, w| {
                        for a in 0..3 {
                            drag[a] += w * (bu[a][cell] - b[cell] * v[a]);
                            pressure[a] -= w * dp[a][cell];
                        }
                    });
                    *f = drag + pressure;
                    acc.0 += drag;
                    acc.1 += pressure;
                }
            });
        let (drag, pressure) = self
            .chunk_sums
            .iter()
            .fold((DVec3::ZERO, DVec3::ZERO), |a, b| (a.0 + b.0, a.1 + b.1));
        system.set_external_forces(&self.forces);
        self.exchange = self.exchange_balance(drag, pressure);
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
                        let d = self.c_face[a][f] * u - self.w_face[a][f];
                        self.g_face[a][f] = -d / (self.eps_face[a][f] * self.cv_face[a][f]);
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
                &self.c_face[a],
                &self.w_face[a],
                &self.c_fixed[a],
            );
            let (inflow, e, kf, vs, cv) = (
                &self.inflow[a],
                &self.eps_face[a],
                &self.k_face[a],
                &self.vs_face[a],
                &self.cv_face[a],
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

/// Solid volume of the fixed beds in each cell, (1 − ε_fix) times the cell's overlap with each.
fn fixed_solid(grid: &Grid, beds: &[FixedBed]) -> Vec<f64> {
    let n = grid.n;
    let mut out = vec![0.0; grid.num_cells()];
    for bed in beds {
        // Overlap of cell m along axis a with the bed.
        let overlap = |a: usize, m: usize| {
            let lo = grid.min[a] + m as f64 * grid.dx[a];
            ((lo + grid.dx[a]).min(bed.max[a]) - lo.max(bed.min[a])).max(0.0)
        };
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let v = overlap(0, i) * overlap(1, j) * overlap(2, k);
                    out[flat(n, i, j, k)] += (1.0 - bed.voidage) * v;
                }
            }
        }
    }
    out
}

/// The mean voidage of the initial bed, for `voidage = "initial"`: the mean ε = 1 − S/V_cell
/// (the particles' solid volume by [`segment_fraction`], unsmoothed and unclamped) over the gas
/// cells lying wholly inside the particles' box `[lo, hi]` and wholly below the top of the
/// highest particle. `None` if no cell qualifies (a bed less than a cell deep).
pub fn initial_bed_voidage(grid: &Grid, p: &Particles, lo: DVec3, hi: DVec3) -> Option<f64> {
    let n = grid.n;
    let mut foot = Footprint::default();
    foot.compute(grid, p);
    let mut solid = vec![0.0; grid.num_cells()];
    for i in 0..p.len() {
        foot.for_each_cell(p, i, sphere_volume(p.radius[i]), |c, w| solid[c] += w);
    }
    let top = (0..p.len())
        .map(|i| p.pos[i].z + p.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = DVec3::new(hi.x, hi.y, hi.z.min(top));
    // Small slack, so that a cell whose face is the box's face (to round-off) counts as inside.
    let within = |a: usize, m: usize| {
        let (c0, c1) = (
            grid.min[a] + m as f64 * grid.dx[a],
            grid.min[a] + (m + 1) as f64 * grid.dx[a],
        );
        let slack = 1e-9 * grid.dx[a];
        c0 >= lo[a] - slack && c1 <= hi[a] + slack
    };
    let (mut sum, mut count) = (0.0, 0usize);
    for k in (0..n[2]).filter(|&k| within(2, k)) {
        for j in (0..n[1]).filter(|&j| within(1, j)) {
            for i in (0..n[0]).filter(|&i| within(0, i)) {
                sum += 1.0 - solid[flat(n, i, j, k)] / grid.cell_volume();
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// Conservative smoothing of a cell field: passes of the (¼, ½, ¼) filter along each axis with
/// more than one cell, each of variance Δx²/2, as many as give the standard deviation `sigma`;
/// a wall reflects what would leave, so the sum is unchanged.
fn smooth(field: &mut [f64], n: [usize; 3], grid: &Grid, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    let mut line = Vec::new();
    for a in 0..3 {
        if n[a] < 2 {
            continue;
        }
        let passes = (2.0 * sigma * sigma / (grid.dx[a] * grid.dx[a])).round() as usize;
        let stride = [1, n[0], n[0] * n[1]][a];
        for _ in 0..passes {
            for start in 0..field.len() {
                // Each line along a starts where the a-index is 0.
                if !(start / stride).is_multiple_of(n[a]) {
                    continue;
                }
                line.clear();
                line.extend((0..n[a]).map(|m| field[start + m * stride]));
                for m in 0..n[a] {
                    let left = line[m.saturating_sub(1)];
                    let right = line[(m + 1).min(n[a] - 1)];
                    field[start + m * stride] = 0.25 * left + 0.5 * line[m] + 0.25 * right;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The footprint is written as nothing; where a checkpoint of format 4 or 5 stored one (span,
    /// first cells, counts, shares), it is read past, and what follows reads as written.
    #[test]
    fn a_stored_footprint_is_read_past() {
        #[derive(Serialize, Deserialize)]
        struct Around {
            before: u32,
            #[serde(with = "footprint_scratch")]
            foot: Footprint,
            after: f64,
        }
        let now = postcard::to_stdvec(&Around {
            before: 7,
            foot: Footprint::default(),
            after: 2.5,
        })
        .unwrap();
        assert_eq!(now, postcard::to_stdvec(&(7u32, 2.5f64)).unwrap());
        let back: Around = postcard::from_bytes(&now).unwrap();
        assert_eq!((back.before, back.after), (7, 2.5));
        let stored = (2usize, vec![[1u32, 2, 3]], vec![[2u8, 1, 2]], vec![0.25; 6]);
        let old = postcard::to_stdvec(&(7u32, stored, 2.5f64)).unwrap();
        let back: Around = crate::checkpoint::reading(5, || postcard::from_bytes(&old)).unwrap();
        assert_eq!((back.before, back.after), (7, 2.5));
        assert!(!crate::checkpoint::footprint_stored());
    }

    /// Checkpoints before format 9 exchanged at every gas step and stored no `substeps`: their
    /// parameters read as one gas step per exchange, and those of format 9 as written.
    #[test]
    fn substeps_before_format_9_read_as_one() {
        let params = CouplingParams {
            drag_diameter: 0.003,
            min_voidage: 0.2,
            smoothing: 0.0,
            max_unconverged_steps: 20,
            gravity: DVec3::new(0.0, 0.0, -9.81),
            substeps: 2,
        };
        let now = postcard::to_stdvec(&(params, 7u32)).unwrap();
        let back: (CouplingParams, u32) = postcard::from_bytes(&now).unwrap();
        assert_eq!(back, (params, 7));
        let old = postcard::to_stdvec(&(
            (0.003, 0.2, 0.0, 20usize, DVec3::new(0.0, 0.0, -9.81)),
            7u32,
        ))
        .unwrap();
        let back: (CouplingParams, u32) =
            crate::checkpoint::reading(8, || postcard::from_bytes(&old)).unwrap();
        assert_eq!(
            back,
            (
                CouplingParams {
                    substeps: 1,
                    ..params
                },
                7
            )
        );
    }

    /// The parallel counting sort gives the stable order by first z-layer, on any thread
    /// count, over several chunks of particles and layers left empty.
    #[test]
    fn particles_sorted_by_first_layer() {
        let grid = Grid::new([4, 2, 9], [0.0; 3], [0.04, 0.02, 0.09]).unwrap();
        let mut p = Particles::default();
        for i in 0..(3 * CHUNK + 17) {
            let t = i as f64;
            p.push(dem::NewParticle {
                id: i as u64,
                pos: DVec3::new(
                    0.04 * (0.37 * t).sin().abs(),
                    0.01,
                    0.01 + 0.05 * (0.61 * t).cos().abs(),
                ),
                vel: DVec3::ZERO,
                omega: DVec3::ZERO,
                diameter: 0.003,
                density: 1000.0,
            });
        }
        let mut want: Vec<u32> = (0..p.len() as u32).collect();
        let first = |i: u32| {
            let z = p.pos[i as usize].z - p.radius[i as usize];
            (z / 0.01).floor().max(0.0) as usize
        };
        want.sort_by_key(|&i| first(i));
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut foot = Footprint::default();
            pool.install(|| foot.compute(&grid, &p));
            assert_eq!(foot.by_layer, want, "{threads} threads");
            for k in 0..9 {
                let starting = foot.starting_in_layer(k);
                assert!(starting.iter().all(|&i| first(i) == k), "layer {k}");
            }
            assert!(foot.starting_in_layer(7).is_empty());
        }
    }

    /// Spherical segment by hand: V(h)/V = (r+h)²(2r−h)/(4r³).
    #[test]
    fn segment_fraction_hand_values() {
        let r = 0.003;
        assert_eq!(segment_fraction(-r, r), 0.0);
        assert_eq!(segment_fraction(r, r), 1.0);
        assert!((segment_fraction(0.0, r) - 0.5).abs() < 1e-15);
        // h = r/2: (1.5)²(1.5)/4 = 0.84375; h = −r/2: (0.5)²(2.5)/4 = 0.15625.
        assert!((segment_fraction(0.5 * r, r) - 0.84375).abs() < 1e-15);
        assert!((segment_fraction(-0.5 * r, r) - 0.15625).abs() < 1e-15);
        // Outside the sphere: clamped.
        assert_eq!(segment_fraction(2.0 * r, r), 1.0);
        assert_eq!(segment_fraction(-2.0 * r, r), 0.0);
    }

    #[test]
    fn smoothing_conserves_and_spreads() {
        let grid = Grid::new([8, 1, 6], [0.0; 3], [0.08, 0.01, 0.06]).unwrap();
        let mut f = vec![0.0; 48];
        f[flat([8, 1, 6], 0, 0, 0)] = 1.0;
        f[flat([8, 1, 6], 4, 0, 3)] = 2.0;
        let before: f64 = f.iter().sum();
        smooth(&mut f, [8, 1, 6], &grid, 0.02);
        let after: f64 = f.iter().sum();
        assert!((after - before).abs() < 1e-14);
        assert!(f[flat([8, 1, 6], 4, 0, 3)] < 1.0);
        assert!(f[flat([8, 1, 6], 5, 0, 3)] > 0.0);
    }
}
