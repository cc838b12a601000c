//! The DEM model: particles, walls, contacts and the velocity-Verlet step.

use crate::contact::{
    dashpot_weight, reduced_mass, rotate_into_plane, ContactParams, LinearSpringDashpot,
    MindlinCoulomb, NormalLaw, TangentialLaw,
};
use crate::ledger::{sum_fixed_order, Energy};
use crate::neighbour::NeighbourList;
use crate::particles::{NewParticle, Particles};
use glam::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Particles per parallel task in per-particle loops.
const CHUNK: usize = 512;

/// Rebuilds between two spatial sorts of the particle arrays.
const SORT_EVERY_BUILDS: u64 = 20;

/// Box faces in the order x-, x+, y-, y+, z-, z+.
pub const FACES: usize = 6;

/// Static description of a DEM model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    pub domain_min: DVec3,
    pub domain_max: DVec3,
    /// Which box faces are walls (order x-, x+, y-, y+, z-, z+). A particle whose centre leaves
    /// through an open face is removed and counted.
    pub walls: [bool; FACES],
    pub gravity: DVec3,
    pub particle_contact: ContactParams,
    /// The particle–wall law of each face (order x-, x+, y-, y+, z-, z+): a slot's front and
    /// back walls may be smoother than its floor.
    pub wall_contact: [ContactParams; FACES],
    /// Largest overlap, as a fraction of the smaller diameter, before the run is declared diverged.
    pub max_overlap: f64,
    /// Verlet skin, m.
    pub skin: f64,
    /// Positions never change (a fixed bed).
    pub frozen: bool,
}

/// Why a step could not be completed.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    pub time: f64,
    pub step: u64,
    pub particle: u64,
    pub position: DVec3,
    pub what: String,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulation diverged at t = {:.6e} s (step {}): particle {} at ({:.6}, {:.6}, {:.6}) m: {}",
            self.time,
            self.step,
            self.particle,
            self.position.x,
            self.position.y,
            self.position.z,
            self.what
        )
    }
}

impl std::error::Error for Divergence {}

/// Result of one pair's force evaluation, gathered per particle afterwards.
#[derive(Debug, Clone, Copy, Default)]
struct PairOut {
    /// Force on the first particle; the second gets the opposite.
    force: DVec3,
    /// n × F_t: torque per unit lever arm, the same for both particles (DESIGN §2.1, eq. 8).
    arm: DVec3,
    /// Energy dissipated this step (paper eq. 19), shared half and half.
    dissipated: f64,
}

/// A DEM model over a box, generic over the contact law so the pair loop is monomorphised.
pub struct System<N: NormalLaw = LinearSpringDashpot, T: TangentialLaw = MindlinCoulomb> {
    pub particles: Particles,
    config: Config,
    pair_law: (N, T),
    wall_law: [(N, T); FACES],
    neighbours: NeighbourList,
    pairs: Vec<PairOut>,
    /// Tangential spring of each particle against each face.
    wall_history: Vec<[DVec3; FACES]>,
    /// Bit f set when the spring against face f is loaded, so that idle springs are never read.
    wall_touch: Vec<u8>,
    time: f64,
    steps: u64,
    /// Energy carried out of the system by removed particles (kinetic, potential, their springs).
    removed_energy: f64,
    /// Dissipation booked on particles that have since been removed.
    removed_dissipated: f64,
    /// External (gas) work booked on particles that have since been removed.
    removed_external_work: f64,
    /// Energy brought in by added particles (kinetic, potential, their springs at insertion).
    added_energy: f64,
    /// Mass taken out by [`System::remove_particles`] and brought in by [`System::add_particles`].
    removed_mass: f64,
    added_mass: f64,
    /// Whether any external force has been set, so that DEM-only runs skip its bookkeeping.
    has_external: bool,
    lost: u64,
}

/// The evolving part of a [`System`] (see [`System::state`]); the configuration and the laws
/// come from the scenario again.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SystemState {
    particles: Particles,
    neighbours: NeighbourList,
    wall_history: Vec<[DVec3; FACES]>,
    wall_touch: Vec<u8>,
    time: f64,
    steps: u64,
    removed_energy: f64,
    removed_dissipated: f64,
    removed_external_work: f64,
    added_energy: f64,
    removed_mass: f64,
    added_mass: f64,
    has_external: bool,
    lost: u64,
}

/// Laws that can be built from material constants.
pub trait FromParams {
    fn from_params(p: &ContactParams) -> Self;
}

impl FromParams for LinearSpringDashpot {
    fn from_params(p: &ContactParams) -> Self {
        Self::new(p)
    }
}

impl FromParams for MindlinCoulomb {
    fn from_params(p: &ContactParams) -> Self {
        Self::new(p)
    }
}

/// The particle–wall laws of the six faces.
fn wall_laws<N: FromParams, T: FromParams>(config: &Config) -> [(N, T); FACES] {
    config
        .wall_contact
        .map(|c| (N::from_params(&c), T::from_params(&c)))
}

/// The first offending index, found deterministically whatever the thread count.
struct FirstBad(AtomicU32);

impl FirstBad {
    fn new() -> Self {
        Self(AtomicU32::new(u32::MAX))
    }
    fn flag(&self, i: usize) {
        self.0.fetch_min(i as u32, Ordering::Relaxed);
    }
    fn get(&self) -> Option<usize> {
        let v = self.0.load(Ordering::Relaxed);
        (v != u32::MAX).then_some(v as usize)
    }
}

impl<N: NormalLaw + FromParams, T: TangentialLaw + FromParams> System<N, T> {
    /// Creates the model and evaluates the initial forces, so that the first step starts from
    /// a consistent state.
    pub fn new(
        config: Config,
        new: impl IntoIterator<Item = NewParticle>,
    ) -> Result<Self, Divergence> {
        let mut particles = Particles::default();
        for p in new {
            particles.push(p);
        }
        let n = particles.len();
        let mut sys = Self {
            pair_law: (
                N::from_params(&config.particle_contact),
                T::from_params(&config.particle_contact),
            ),
            wall_law: wall_laws(&config),
            neighbours: NeighbourList::new(config.skin),
            config,
            particles,
            pairs: Vec::new(),
            wall_history: vec![[DVec3::ZERO; FACES]; n],
            wall_touch: vec![0; n],
            time: 0.0,
            steps: 0,
            removed_energy: 0.0,
            removed_dissipated: 0.0,
            removed_external_work: 0.0,
            added_energy: 0.0,
            removed_mass: 0.0,
            added_mass: 0.0,
            has_external: false,
            lost: 0,
        };
        sys.rebuild(true);
        // Initial forces from v₀: no prediction and no slip increment.
        sys.evaluate_forces(0.0, 0.0, 0.0, 0.0)?;
        Ok(sys)
    }
}

impl SystemState {
    /// The particles as they were.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }
}

impl<N: NormalLaw + FromParams, T: TangentialLaw + FromParams> System<N, T> {
    /// The model `config` in the state of a checkpoint ([`System::state`]).
    ///
    /// If `config.skin` differs from the skin the state's neighbour list was built with, the list
    /// is rebuilt with the new skin; the springs of every pair in contact carry over, since
    /// contacts lie within any skin.
    pub fn from_state(config: Config, state: SystemState) -> Self {
        let pairs = vec![PairOut::default(); state.neighbours.pairs()];
        let reskin = config.skin != state.neighbours.skin();
        let mut neighbours = state.neighbours;
        neighbours.restore_half_skins(state.particles.len());
        let mut sys = Self {
            pair_law: (
                N::from_params(&config.particle_contact),
                T::from_params(&config.particle_contact),
            ),
            wall_law: wall_laws(&config),
            config,
            particles: state.particles,
            neighbours,
            pairs,
            wall_history: state.wall_history,
            wall_touch: state.wall_touch,
            time: state.time,
            steps: state.steps,
            removed_energy: state.removed_energy,
            removed_dissipated: state.removed_dissipated,
            removed_external_work: state.removed_external_work,
            added_energy: state.added_energy,
            removed_mass: state.removed_mass,
            added_mass: state.added_mass,
            has_external: state.has_external,
            lost: state.lost,
        };
        if reskin {
            sys.neighbours.set_skin(sys.config.skin);
            sys.bin();
            sys.neighbours
                .build(&sys.particles.pos, &sys.particles.radius, None);
            sys.pairs.resize(sys.neighbours.pairs(), PairOut::default());
        }
        sys
    }
}

impl<N: NormalLaw, T: TangentialLaw> System<N, T> {
    pub fn config(&self) -> &Config {
        &self.config
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Particles that left through open faces (not those taken by [`System::remove_particles`]).
    pub fn lost(&self) -> u64 {
        self.lost
    }

    /// Cumulative mass taken out by [`System::remove_particles`], kg.
    pub fn removed_mass(&self) -> f64 {
        self.removed_mass
    }

    /// Cumulative mass brought in by [`System::add_particles`], kg.
    pub fn added_mass(&self) -> f64 {
        self.added_mass
    }

    pub fn neighbour_builds(&self) -> u64 {
        self.neighbours.builds()
    }

    /// The Verlet half list, for diagnostics and checks.
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }

    pub fn pair_count(&self) -> usize {
        self.neighbours.pairs()
    }

    /// Bytes held by the per-particle and per-pair arrays (for the memory budget).
    pub fn memory_bytes(&self) -> usize {
        let p = &self.particles;
        let v3 = std::mem::size_of::<DVec3>();
        let per_particle = 6 * v3 + 7 * 8 + std::mem::size_of::<[DVec3; FACES]>() + v3 + 2 * 4 + 4;
        let per_pair = std::mem::size_of::<PairOut>() + v3 + 4 + 4;
        p.len() * per_particle + self.pairs.len() * per_pair
    }

    /// Smallest contact duration over particle–particle and particle–wall contacts.
    pub fn min_contact_time(&self) -> f64 {
        self.contact_time_with(f64::INFINITY)
    }

    /// The shortest contact duration with a particle of mass `lightest` among those present (a
    /// particle yet to be added, say); `f64::INFINITY` when there is none.
    pub fn contact_time_with(&self, lightest: f64) -> f64 {
        let m = self.particles.mass.iter().copied().fold(lightest, f64::min);
        if !m.is_finite() {
            return f64::INFINITY;
        }
        let walls = (self.wall_law.iter().enumerate())
            .filter(|&(f, _)| self.config.walls[f])
            .map(|(_, law)| law.0.contact_time(m));
        walls.fold(self.pair_law.0.contact_time(reduced_mass(m, m)), f64::min)
    }

    /// Advances one velocity-Verlet step of `dt`.
    ///
    /// Order: half kick and drift; rebuild the neighbour list once the two largest displacements
    /// add up to the skin (and remove particles that left through open faces); pair forces;
    /// per-particle gather with walls and gravity; second half kick.
    pub fn step(&mut self, dt: f64) -> Result<(), Divergence> {
        if !self.config.frozen {
            let (excess, outside, max_speed2) = self.kick_drift(dt);
            if outside && self.check_faces()? {
                self.remove_escaped(dt);
            }
            if self.neighbours.is_stale(excess[0] + excess[1]) {
                self.rebuild(false);
            }
            self.evaluate_forces(dt, 0.5 * dt, 0.5 * dt, max_speed2.sqrt())?;
        }
        self.time += dt;
        self.steps += 1;
        Ok(())
    }

    /// v += ½Δt F/m, ω += ½Δt T/I, x += Δt v; returns the two largest excesses of a displacement
    /// since the last neighbour build over the particle's half-skin (largest first; see
    /// [`NeighbourList::is_stale`]), and whether any centre is outside the box (or not finite).
    ///
    /// Also returns the largest speed predicted to the end of the step (with last step's force),
    /// which bounds how close two particles must be for their dashpot to act this step.
    fn kick_drift(&mut self, dt: f64) -> ([f64; 2], bool, f64) {
        let h = 0.5 * dt;
        let (lo, hi) = (self.config.domain_min, self.config.domain_max);
        let p = &mut self.particles;
        let (built, half) = (self.neighbours.pos_at_build(), self.neighbours.half_skins());
        let (force, torque, inv_mass, inv_inertia, external) = (
            &p.force,
            &p.torque,
            &p.inv_mass,
            &p.inv_inertia,
            &p.external,
        );
        let has_external = self.has_external;
        (
            p.pos.par_chunks_mut(CHUNK),
            p.vel.par_chunks_mut(CHUNK),
            p.omega.par_chunks_mut(CHUNK),
            p.external_work.par_chunks_mut(CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .map(|(c, (xs, vs, ws, works))| {
                let mut acc = ([f64::NEG_INFINITY; 2], false, 0.0f64);
                for k in 0..xs.len() {
                    let i = c * CHUNK + k;
                    let (x, v, w) = (&mut xs[k], &mut vs[k], &mut ws[k]);
                    let im = inv_mass[i];
                    *v += h * im * force[i];
                    *w += h * inv_inertia[i] * torque[i];
                    let dx = dt * *v;
                    *x += dx;
                    if has_external {
                        // Constant over the step, so its work is F·Δx, exactly as gravity's is −ΔE_p.
                        works[k] += external[i].dot(dx);
                    }
                    let inside = x.cmpge(lo).all() && x.cmple(hi).all();
                    let speed2 = (*v + h * im * force[i]).length_squared();
                    acc = (
                        top_two(acc.0, [x.distance(built[i]) - half[i], f64::NEG_INFINITY]),
                        acc.1 || !inside,
                        acc.2.max(speed2),
                    );
                }
                acc
            })
            .reduce(
                || ([f64::NEG_INFINITY; 2], false, 0.0),
                |a, b| (top_two(a.0, b.0), a.1 || b.1, a.2.max(b.2)),
            )
    }

    /// Finds particles outside the box: through a wall is a divergence, through an open face
    /// marks them for removal (returns true).
    fn check_faces(&self) -> Result<bool, Divergence> {
        let (lo, hi, walls) = (
            self.config.domain_min,
            self.config.domain_max,
            self.config.walls,
        );
        let through_wall = FirstBad::new();
        let escaped = FirstBad::new();
        self.particles
            .pos
            .par_iter()
            .enumerate()
            .for_each(|(i, x)| {
                for (f, &walled) in walls.iter().enumerate() {
                    let (a, is_max) = (f / 2, f % 2 == 1);
                    let out = if is_max { x[a] > hi[a] } else { x[a] < lo[a] };
                    if out || !x[a].is_finite() {
                        if walled || !x[a].is_finite() {
                            through_wall.flag(i);
                        } else {
                            escaped.flag(i);
                        }
                    }
                }
            });
        if let Some(i) = through_wall.get() {
            let x = self.particles.pos[i];
            let what = if x.is_finite() {
                "its centre passed through a wall".to_string()
            } else {
                "its position is not a finite number (NaN or infinite)".to_string()
            };
            return Err(self.divergence(i, what));
        }
        Ok(escaped.get().is_some())
    }

    fn divergence(&self, i: usize, what: String) -> Divergence {
        Divergence {
            time: self.time,
            step: self.steps,
            particle: self.particles.id[i],
            position: self.particles.pos[i],
            what,
        }
    }

    /// Removes every particle whose centre is outside the box, booking the energy it carries.
    /// It leaves between the drift and the second half kick, with its position at the step's end
    /// and its velocity at the half step; the half kick of its last force completes the velocity
    /// first, so that the energy booked is the one at the step's end (exact in free fall, where
    /// the half-step velocity alone was short by m·v·g·Δt/2).
    fn remove_escaped(&mut self, dt: f64) {
        let (lo, hi) = (self.config.domain_min, self.config.domain_max);
        let outside = |x: DVec3| x.cmplt(lo).any() || x.cmpgt(hi).any();
        let keep: Vec<u32> = (0..self.particles.len() as u32)
            .filter(|&i| !outside(self.particles.pos[i as usize]))
            .collect();
        let gone: Vec<usize> = (0..self.particles.len())
            .filter(|&i| outside(self.particles.pos[i]))
            .collect();
        let p = &mut self.particles;
        for &i in &gone {
            p.vel[i] += 0.5 * dt * p.inv_mass[i] * p.force[i];
            p.omega[i] += 0.5 * dt * p.inv_inertia[i] * p.torque[i];
        }
        self.remove(&gone, &keep);
        self.lost += gone.len() as u64;
    }

    /// Removes the particles in the given slots (any order, repeats ignored), booking the energy
    /// they carry (kinetic, potential, their springs) and their mass. For sinks: they do not
    /// count as lost. Slots change afterwards; ids do not.
    pub fn remove_particles(&mut self, slots: &[usize]) {
        let n = self.particles.len();
        let mut gone = slots.to_vec();
        gone.sort_unstable();
        gone.dedup();
        if gone.is_empty() {
            return;
        }
        let mut is_gone = vec![false; n];
        for &i in &gone {
            is_gone[i] = true;
        }
        let keep: Vec<u32> = (0..n as u32).filter(|&i| !is_gone[i as usize]).collect();
        self.removed_mass += gone.iter().map(|&i| self.particles.mass[i]).sum::<f64>();
        self.remove(&gone, &keep);
    }

    /// Removes the slots in `gone` (sorted), keeping `keep` (the complement, sorted).
    fn remove(&mut self, gone: &[usize], keep: &[u32]) {
        let g = self.config.gravity;
        let p = &self.particles;
        for &i in gone {
            let m = p.mass[i];
            self.removed_energy += 0.5 * m * p.vel[i].length_squared()
                + 0.5 * p.omega[i].length_squared() / p.inv_inertia[i]
                - m * g.dot(p.pos[i]);
            self.removed_dissipated += p.dissipated[i];
            self.removed_external_work += p.external_work[i];
            // Springs of its contacts vanish with it.
            let nl = &self.neighbours;
            let own = nl.offsets[i] as usize..nl.offsets[i + 1] as usize;
            let rev = nl.rev_pairs[nl.rev_offsets[i] as usize..nl.rev_offsets[i + 1] as usize]
                .iter()
                .map(|&q| q as usize);
            for q in own.chain(rev) {
                let (a, b) = (nl.first[q] as usize, nl.partner[q] as usize);
                self.removed_energy += self.pair_elastic(a, b, nl.history[q]);
            }
            for f in 0..FACES {
                self.removed_energy += self.wall_elastic(i, f);
            }
        }
        self.permute(keep);
    }

    /// Reorders the particles (new slot k = old slot `old_of_new[k]`) and rebuilds.
    fn permute(&mut self, old_of_new: &[u32]) {
        self.particles.permute(old_of_new);
        self.wall_history = old_of_new
            .iter()
            .map(|&o| self.wall_history[o as usize])
            .collect();
        self.wall_touch = old_of_new
            .iter()
            .map(|&o| self.wall_touch[o as usize])
            .collect();
        self.bin();
        self.neighbours.build(
            &self.particles.pos,
            &self.particles.radius,
            Some(old_of_new),
        );
        self.pairs
            .resize(self.neighbours.pairs(), PairOut::default());
    }

    fn bin(&mut self) {
        let range = 2.0 * self.particles.max_radius() + self.neighbours.skin();
        self.neighbours.grid.bin(
            &self.particles.pos,
            self.config.domain_min,
            self.config.domain_max,
            range.max(f64::MIN_POSITIVE),
        );
    }

    /// Rebuilds the neighbour list; every few builds first sorts the particles by cell, so that
    /// neighbours sit close in memory.
    fn rebuild(&mut self, force_sort: bool) {
        self.bin();
        if force_sort || self.neighbours.builds() % SORT_EVERY_BUILDS == SORT_EVERY_BUILDS - 1 {
            let order = self.neighbours.grid.order().to_vec();
            self.permute(&order);
        } else {
            self.neighbours
                .build(&self.particles.pos, &self.particles.radius, None);
        }
        self.pairs
            .resize(self.neighbours.pairs(), PairOut::default());
    }

    /// Evaluates all forces and torques, then applies the second half kick of `kick`.
    ///
    /// `slip_dt` scales the tangential displacement increment (Δt in a step, 0 initially);
    /// `predict` is the time by which the dashpots look ahead from the half-step velocity
    /// (½Δt in a step), so that damping uses a second-order estimate of v(t+Δt).
    ///
    /// `max_speed` bounds every particle's predicted speed, so pairs farther apart than
    /// Δt·max_speed beyond touching are skipped without reading their velocities.
    fn evaluate_forces(
        &mut self,
        slip_dt: f64,
        predict: f64,
        kick: f64,
        max_speed: f64,
    ) -> Result<(), Divergence> {
        self.pair_forces(slip_dt, predict, max_speed)?;
        self.gather(slip_dt, predict, kick)
    }

    fn pair_forces(
        &mut self,
        slip_dt: f64,
        predict: f64,
        max_speed: f64,
    ) -> Result<(), Divergence> {
        let p = &self.particles;
        let nl = &mut self.neighbours;
        let (normal, tangential) = self.pair_law;
        let max_overlap = self.config.max_overlap;
        let too_deep = FirstBad::new();
        self.pairs
            .par_iter_mut()
            .zip(nl.history.par_iter_mut())
            .zip(nl.first.par_iter().zip(nl.partner.par_iter()))
            .enumerate()
            .with_min_len(1024)
            .for_each(|(q, ((out, hist), (&i, &j)))| {
                *out = pair_kernel(
                    p,
                    (i as usize, j as usize),
                    hist,
                    (normal, tangential),
                    (slip_dt, predict, slip_dt * max_speed),
                    (max_overlap, &too_deep, q),
                );
            });
        if let Some(q) = too_deep.get() {
            let i = self.neighbours.first[q] as usize;
            let j = self.neighbours.partner[q] as usize;
            let gap = self.particles.radius[i] + self.particles.radius[j]
                - self.particles.pos[i].distance(self.particles.pos[j]);
            let dmin = 2.0 * self.particles.radius[i].min(self.particles.radius[j]);
            return Err(self.divergence(
                i,
                format!(
                    "overlap with particle {} is {:.3} of the smaller diameter, beyond run.max_overlap = {}",
                    self.particles.id[j],
                    gap / dmin,
                    max_overlap
                ),
            ));
        }
        Ok(())
    }

    fn gather(&mut self, slip_dt: f64, predict: f64, kick: f64) -> Result<(), Divergence> {
        let cfg = &self.config;
        let face_laws = self.wall_law;
        let nl = &self.neighbours;
        let pairs = &self.pairs;
        let bad = FirstBad::new();
        let too_deep = FirstBad::new();
        let p = &mut self.particles;
        let (pos, radius, mass, inv_mass, inv_inertia, external) = (
            &p.pos,
            &p.radius,
            &p.mass,
            &p.inv_mass,
            &p.inv_inertia,
            &p.external,
        );
        // Distance to the nearest wall is the smaller of these two, per axis; open faces sit at
        // infinity.
        let open = |f: usize| if cfg.walls[f] { 0.0 } else { f64::INFINITY };
        let wall_lo = cfg.domain_min - DVec3::new(open(0), open(2), open(4));
        let wall_hi = cfg.domain_max + DVec3::new(open(1), open(3), open(5));
        // Chunks keep the per-particle loop a plain indexed loop over slices.
        (
            p.force.par_chunks_mut(CHUNK),
            p.torque.par_chunks_mut(CHUNK),
            p.vel.par_chunks_mut(CHUNK),
            p.omega.par_chunks_mut(CHUNK),
            p.dissipated.par_chunks_mut(CHUNK),
            self.wall_history.par_chunks_mut(CHUNK),
            self.wall_touch.par_chunks_mut(CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (fs, ts, vs, ws, dss, wallss, touchs))| {
                for k in 0..fs.len() {
                    let i = c * CHUNK + k;
                    let (f, t, v, w) = (&mut fs[k], &mut ts[k], &mut vs[k], &mut ws[k]);
                    let (diss, walls, touch) = (&mut dss[k], &mut wallss[k], &mut touchs[k]);
                    let (x, r, m, im, ii) =
                        (&pos[i], radius[i], mass[i], inv_mass[i], inv_inertia[i]);
                    let mut force = m * cfg.gravity + external[i];
                    let mut arm_sum = DVec3::ZERO;
                    let mut d = 0.0;
                    for o in &pairs[nl.offsets[i] as usize..nl.offsets[i + 1] as usize] {
                        force += o.force;
                        arm_sum += o.arm;
                        d += o.dissipated;
                    }
                    for &q in
                        &nl.rev_pairs[nl.rev_offsets[i] as usize..nl.rev_offsets[i + 1] as usize]
                    {
                        let o = &pairs[q as usize];
                        force -= o.force;
                        // The second particle's lever is r_j along −n under −F_t: r_j (n × F_t).
                        arm_sum += o.arm;
                        d += o.dissipated;
                    }
                    let mut torque = r * arm_sum;
                    let mut dw = 0.0;
                    let vp = *v + predict * im * *f;
                    let wp = *w + predict * ii * *t;
                    let mut loaded = *touch;
                    // Most particles are far from every wall and hold no wall spring: the
                    // face loop below would skip every face (a margin above round-off keeps
                    // the shortcut exact).
                    let gap = (*x - wall_lo).min(wall_hi - *x).min_element();
                    let reach = r + 0.5 * slip_dt * vp.abs().max_element();
                    let faces = if loaded == 0 && gap > reach * (1.0 + 1e-9) {
                        &mut walls[..0]
                    } else {
                        &mut walls[..]
                    };
                    for (face, hist) in faces.iter_mut().enumerate() {
                        if !cfg.walls[face] {
                            continue;
                        }
                        let (a, is_max) = (face / 2, face % 2 == 1);
                        let sign = if is_max { 1.0 } else { -1.0 };
                        let gap = if is_max {
                            cfg.domain_max[a] - x[a]
                        } else {
                            x[a] - cfg.domain_min[a]
                        };
                        let overlap = r - gap;
                        let closing = sign * vp[a];
                        let bit = 1u8 << face;
                        if overlap <= 0.0 {
                            if loaded & bit != 0 {
                                dw += face_laws[face].1.elastic_energy(*hist);
                                *hist = DVec3::ZERO;
                                loaded &= !bit;
                            }
                            // Farther than half a step of approach: nothing at all.
                            if overlap + 0.5 * slip_dt * closing.abs() <= 0.0 {
                                continue;
                            }
                        }
                        let (wall_n, wall_t) = face_laws[face];
                        let mut n = DVec3::ZERO;
                        n[a] = sign;
                        let weight = dashpot_weight(overlap, closing, slip_dt);
                        let nr = wall_n.respond(overlap, closing, m, weight);
                        dw += nr.power * slip_dt;
                        if overlap <= 0.0 {
                            force -= nr.force * n;
                            continue;
                        }
                        if overlap > max_overlap_wall(cfg, r) {
                            too_deep.flag(i);
                        }
                        let rel_h = *v + r * w.cross(n);
                        let rel_p = vp + r * wp.cross(n);
                        let slip_h = rel_h - n * rel_h.dot(n);
                        let slip_p = rel_p - n * closing;
                        let tr =
                            wall_t.respond(hist, slip_h * slip_dt, slip_p, nr.force, m, slip_dt);
                        if *hist != DVec3::ZERO {
                            loaded |= bit;
                        }
                        force += -nr.force * n + tr.force;
                        torque += r * n.cross(tr.force);
                        dw += tr.dissipated;
                    }
                    *touch = loaded;
                    *diss += 0.5 * d + dw;
                    *f = force;
                    *t = torque;
                    *v += kick * im * force;
                    *w += kick * ii * torque;
                    if !(v.is_finite() && w.is_finite()) {
                        bad.flag(i);
                    }
                }
            });
        if let Some(i) = bad.get() {
            return Err(self.divergence(i, "its velocity is not a finite number".into()));
        }
        if let Some(i) = too_deep.get() {
            let what = format!(
                "its overlap with a wall is beyond run.max_overlap = {} of its diameter",
                self.config.max_overlap
            );
            return Err(self.divergence(i, what));
        }
        Ok(())
    }
}

/// The two largest of four values, each pair given largest first; NaN counts as largest, so a
/// particle that is no longer finite forces a rebuild (and the divergence check that follows).
/// Max and min commute, so any order of merging gives the same result.
#[inline]
fn top_two(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let big = |x: f64, y: f64| if x.is_nan() || x > y { x } else { y };
    let small = |x: f64, y: f64| if x.is_nan() || x > y { y } else { x };
    let first = big(a[0], b[0]);
    let second = big(small(a[0], b[0]), big(a[1], b[1]));
    [first, second]
}

/// Forces of one particle pair (paper eqs. 8–13), i < j, n from i to j.
///
/// The slip increment uses the half-step velocities, which are exactly the motion of this step;
/// the dashpots use the velocities predicted to the end of the step.
#[inline(always)]
fn pair_kernel<N: NormalLaw, T: TangentialLaw>(
    p: &Particles,
    (i, j): (usize, usize),
    hist: &mut DVec3,
    (normal, tangential): (N, T),
    (slip_dt, predict, approach): (f64, f64, f64),
    (max_overlap, too_deep, q): (f64, &FirstBad, usize),
) -> PairOut {
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let d = p.pos[j] - p.pos[i];
    let dist2 = d.length_squared();
    let reach = ri + rj;
    // Farther than any approach within half a step: no force, and only a spring to release.
    let far = reach + approach;
    if dist2 >= far * far {
        let mut out = PairOut::default();
        if *hist != DVec3::ZERO {
            out.dissipated = tangential.elastic_energy(*hist);
            *hist = DVec3::ZERO;
        }
        return out;
    }
    let vi = p.vel[i] + predict * p.inv_mass[i] * p.force[i];
    let vj = p.vel[j] + predict * p.inv_mass[j] * p.force[j];
    let mut out = PairOut::default();
    if dist2 >= reach * reach {
        // Apart: a spring left over from the contact is released as dissipation.
        if *hist != DVec3::ZERO {
            out.dissipated = tangential.elastic_energy(*hist);
            *hist = DVec3::ZERO;
        }
        // Within half a step of touching, the dashpot acts for part of the step:
        // dist < reach + h with h = ½Δt|v_i − v_j|, tested without a square root.
        let h2 = 0.25 * slip_dt * slip_dt * (vi - vj).length_squared();
        let lhs = dist2 - reach * reach - h2;
        if lhs >= 0.0 && lhs * lhs >= 4.0 * reach * reach * h2 {
            return out;
        }
    }
    let dist = dist2.sqrt();
    let n = d / dist;
    let overlap = reach - dist;
    let m_eff = reduced_mass(p.mass[i], p.mass[j]);
    let closing = (vi - vj).dot(n);
    let weight = dashpot_weight(overlap, closing, slip_dt);
    let nr = normal.respond(overlap, closing, m_eff, weight);
    out.force = -nr.force * n;
    out.dissipated += nr.power * slip_dt;
    if overlap <= 0.0 {
        return out;
    }
    if overlap > max_overlap * 2.0 * ri.min(rj) {
        too_deep.flag(q);
    }
    let rel = |vi: DVec3, vj: DVec3, wi: DVec3, wj: DVec3| vi - vj + (ri * wi + rj * wj).cross(n);
    let rel_h = rel(p.vel[i], p.vel[j], p.omega[i], p.omega[j]);
    let rel_p = rel(
        vi,
        vj,
        p.omega[i] + predict * p.inv_inertia[i] * p.torque[i],
        p.omega[j] + predict * p.inv_inertia[j] * p.torque[j],
    );
    *hist = rotate_into_plane(*hist, n);
    let slip_h = rel_h - n * rel_h.dot(n);
    let slip_p = rel_p - n * closing;
    let tr = tangential.respond(hist, slip_h * slip_dt, slip_p, nr.force, m_eff, slip_dt);
    out.force += tr.force;
    out.arm = n.cross(tr.force);
    out.dissipated += tr.dissipated;
    out
}

/// Deepest wall overlap allowed for a particle of radius `r`.
#[inline(always)]
fn max_overlap_wall(cfg: &Config, r: f64) -> f64 {
    cfg.max_overlap * 2.0 * r
}

impl<N: NormalLaw, T: TangentialLaw> System<N, T> {
    /// Energy stored in the springs of pair (i, j) with tangential history `hist`.
    fn pair_elastic(&self, i: usize, j: usize, hist: DVec3) -> f64 {
        let p = &self.particles;
        let overlap = p.radius[i] + p.radius[j] - p.pos[i].distance(p.pos[j]);
        if overlap <= 0.0 {
            return self.pair_law.1.elastic_energy(hist);
        }
        self.pair_law.0.elastic_energy(overlap) + self.pair_law.1.elastic_energy(hist)
    }

    /// Energy stored in the springs of particle i against face f.
    fn wall_elastic(&self, i: usize, f: usize) -> f64 {
        if !self.config.walls[f] {
            return 0.0;
        }
        let (a, is_max) = (f / 2, f % 2 == 1);
        let x = self.particles.pos[i][a];
        let gap = if is_max {
            self.config.domain_max[a] - x
        } else {
            x - self.config.domain_min[a]
        };
        let overlap = self.particles.radius[i] - gap;
        let spring = if overlap > 0.0 {
            self.wall_law[f].0.elastic_energy(overlap)
        } else {
            0.0
        };
        spring + self.wall_law[f].1.elastic_energy(self.wall_history[i][f])
    }

    /// Reads the ledger. Sums run in a fixed order, so the result is the same for any thread count.
    pub fn energy(&self) -> Energy {
        let p = &self.particles;
        let g = self.config.gravity;
        let n = p.len();
        let nl = &self.neighbours;
        Energy {
            translational: sum_fixed_order(n, |i| 0.5 * p.mass[i] * p.vel[i].length_squared()),
            rotational: sum_fixed_order(n, |i| {
                0.5 * p.omega[i].length_squared() / p.inv_inertia[i]
            }),
            potential: sum_fixed_order(n, |i| -p.mass[i] * g.dot(p.pos[i])),
            elastic: sum_fixed_order(nl.pairs(), |q| {
                self.pair_elastic(nl.first[q] as usize, nl.partner[q] as usize, nl.history[q])
            }) + sum_fixed_order(n, |i| (0..FACES).map(|f| self.wall_elastic(i, f)).sum()),
            dissipated: sum_fixed_order(n, |i| p.dissipated[i]) + self.removed_dissipated,
            removed: self.removed_energy,
            added: self.added_energy,
            external_work: sum_fixed_order(n, |i| p.external_work[i]) + self.removed_external_work,
        }
    }

    /// Replaces the external force on every particle (slot order). It then stays constant until
    /// the next call, over a whole DEM sub-cycle of the gas step, and its work is booked as
    /// F·Δx each step. The stored total force is updated too, so that the next half kick already
    /// uses the new value. Frozen particles ignore it.
    pub fn set_external_forces(&mut self, forces: &[DVec3]) {
        let p = &mut self.particles;
        assert_eq!(forces.len(), p.len(), "one external force per particle");
        if self.config.frozen {
            return;
        }
        self.has_external = true;
        p.external
            .par_iter_mut()
            .zip(p.force.par_iter_mut())
            .zip(forces.par_iter())
            .with_min_len(CHUNK)
            .for_each(|((ext, f), new)| {
                *f += *new - *ext;
                *ext = *new;
            });
    }

    /// Everything that evolves, for a checkpoint: restored with [`System::from_state`], the model
    /// continues bit for bit as if never stopped (contact springs included).
    pub fn state(&self) -> SystemState {
        // Destructured without `..`, so that a new field cannot be forgotten here.
        let System {
            particles,
            config: _,
            pair_law: _,
            wall_law: _,
            neighbours,
            pairs: _,
            wall_history,
            wall_touch,
            time,
            steps,
            removed_energy,
            removed_dissipated,
            removed_external_work,
            added_energy,
            removed_mass,
            added_mass,
            has_external,
            lost,
        } = self;
        SystemState {
            particles: particles.clone(),
            neighbours: neighbours.clone(),
            wall_history: wall_history.clone(),
            wall_touch: wall_touch.clone(),
            time: *time,
            steps: *steps,
            removed_energy: *removed_energy,
            removed_dissipated: *removed_dissipated,
            removed_external_work: *removed_external_work,
            added_energy: *added_energy,
            removed_mass: *removed_mass,
            added_mass: *added_mass,
            has_external: *has_external,
            lost: *lost,
        }
    }

    /// Inserts particles at the end of the slots, booking the energy they bring in (kinetic,
    /// potential, and the springs of any contact they start in) and their mass. Their force until
    /// the next evaluation is gravity (they should not overlap anything) and their external force
    /// is zero until the next [`System::set_external_forces`]. The neighbour list is rebuilt at
    /// once, without re-sorting, so that the new particles keep their slots until the next step.
    pub fn add_particles(&mut self, new: impl IntoIterator<Item = NewParticle>) {
        let first = self.particles.len();
        let g = self.config.gravity;
        for p in new {
            self.particles.push(p);
            let (m, x, v, w, ii) = {
                let q = &self.particles;
                let i = q.len() - 1;
                (q.mass[i], q.pos[i], q.vel[i], q.omega[i], q.inv_inertia[i])
            };
            *self.particles.force.last_mut().expect("just pushed") = m * g;
            self.wall_history.push([DVec3::ZERO; FACES]);
            self.wall_touch.push(0);
            self.added_mass += m;
            self.added_energy +=
                0.5 * m * v.length_squared() + 0.5 * w.length_squared() / ii - m * g.dot(x);
        }
        let n = self.particles.len();
        if n == first {
            return;
        }
        self.bin();
        self.neighbours
            .build(&self.particles.pos, &self.particles.radius, None);
        self.pairs
            .resize(self.neighbours.pairs(), PairOut::default());
        // Springs the new particles start in: their own rows, and the rows of old particles
        // that list them (each pair once).
        let nl = &self.neighbours;
        for j in first..n {
            let own = nl.offsets[j] as usize..nl.offsets[j + 1] as usize;
            let rev = nl.rev_pairs[nl.rev_offsets[j] as usize..nl.rev_offsets[j + 1] as usize]
                .iter()
                .map(|&q| q as usize)
                .filter(|&q| (nl.first[q] as usize) < first);
            for q in own.chain(rev) {
                let (a, b) = (nl.first[q] as usize, nl.partner[q] as usize);
                self.added_energy += self.pair_elastic(a, b, nl.history[q]);
            }
            for f in 0..FACES {
                self.added_energy += self.wall_elastic(j, f);
            }
        }
    }
}
