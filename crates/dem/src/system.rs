//! The DEM model: particles, walls, contacts and the velocity-Verlet step.

use crate::contact::{
    reduced_mass, ContactParams, FromParams, LinearSpringDashpot, MindlinCoulomb, NormalLaw,
    TangentialLaw,
};
use crate::first_bad::FirstBad;
use crate::ledger::{sum_fixed_order, Energy};
use crate::neighbour::NeighbourList;
use crate::pairs::{self, Acc, Blocks, ContactKernel};
use crate::particles::{NewParticle, Particles};
use crate::walls::{Body, WallSums, Walls};
use glam::DVec3;
use rayon::prelude::*;

mod population;
mod state;

pub use state::SystemState;

/// Particles per parallel task in per-particle loops.
const CHUNK: usize = 512;

/// Rebuilds between two spatial sorts of the particle arrays.
const SORT_EVERY_BUILDS: u64 = 20;

pub use crate::walls::FACES;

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

/// A DEM model over a box, generic over the contact law so the pair loop is monomorphised.
pub struct System<N: NormalLaw = LinearSpringDashpot, T: TangentialLaw = MindlinCoulomb> {
    pub particles: Particles,
    config: Config,
    pair_law: (N, T),
    wall_law: [(N, T); FACES],
    neighbours: NeighbourList,
    /// Per-particle sums of the pair pass, zeroed again as the gather reads them.
    acc: Vec<Acc>,
    blocks: Blocks,
    /// Tangential spring of each particle against the wall it touches on each axis: a particle
    /// narrower than the box touches at most one of an axis's two walls, and `wall_touch` says
    /// which. Half the memory of a spring per face.
    wall_history: Vec<[DVec3; 3]>,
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

/// The particle–wall laws of the six faces.
fn wall_laws<N: FromParams, T: FromParams>(config: &Config) -> [(N, T); FACES] {
    config
        .wall_contact
        .map(|c| (N::from_params(&c), T::from_params(&c)))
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
            acc: Vec::new(),
            blocks: Blocks::default(),
            wall_history: vec![[DVec3::ZERO; 3]; n],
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

impl<N: NormalLaw + FromParams, T: TangentialLaw + FromParams> System<N, T> {
    /// The model `config` in the state of a checkpoint ([`System::state`]), which must pass
    /// [`SystemState::check`].
    ///
    /// If `config.skin` differs from the skin the state's neighbour list was built with, the list
    /// is rebuilt with the new skin; the springs of every pair in contact carry over, since
    /// contacts lie within any skin.
    pub fn from_state(config: Config, state: SystemState) -> Self {
        let reskin = config.skin != state.neighbours.skin();
        let neighbours = state.neighbours;
        let mut sys = Self {
            pair_law: (
                N::from_params(&config.particle_contact),
                T::from_params(&config.particle_contact),
            ),
            wall_law: wall_laws(&config),
            config,
            particles: state.particles,
            neighbours,
            acc: Vec::new(),
            blocks: Blocks::default(),
            wall_history: (state.wall_history.iter().zip(&state.wall_touch))
                .map(|(six, &touch)| state::per_axis(six, touch))
                .collect(),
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
        }
        sys.after_build();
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
        let per_particle = 6 * v3 + 7 * 8 + std::mem::size_of::<[DVec3; 3]>() + v3 + 2 * 4 + 4;
        let per_particle = per_particle + std::mem::size_of::<Acc>();
        let per_pair = v3 + 4 + 4;
        p.len() * per_particle + self.neighbours.pairs() * per_pair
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
        self.after_build();
    }

    /// Fits the pair pass to a new list: its blocks, and one sum per particle.
    fn after_build(&mut self) {
        self.blocks.plan(&self.neighbours, self.particles.len());
        self.acc.resize(self.particles.len(), Acc::default());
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
        self.after_build();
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
        let (normal, tangential) = self.pair_law;
        let max_overlap = self.config.max_overlap;
        let too_deep = FirstBad::new();
        let kernel = ContactKernel {
            particles: p,
            laws: (normal, tangential),
            slip_dt,
            predict,
            approach: slip_dt * max_speed,
            max_overlap,
            too_deep: &too_deep,
        };
        pairs::accumulate(&self.blocks, &mut self.neighbours, &mut self.acc, &kernel);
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
        let walls = Walls::new(
            (cfg.domain_min, cfg.domain_max),
            cfg.walls,
            cfg.max_overlap,
            &self.wall_law,
        );
        let bad = FirstBad::new();
        let too_deep = FirstBad::new();
        let has_external = self.has_external;
        let p = &mut self.particles;
        let (pos, radius, mass, inv_mass, inv_inertia, external) = (
            &p.pos,
            &p.radius,
            &p.mass,
            &p.inv_mass,
            &p.inv_inertia,
            &p.external,
        );
        // Chunks keep the per-particle loop a plain indexed loop over slices.
        (
            p.force.par_chunks_mut(CHUNK),
            p.torque.par_chunks_mut(CHUNK),
            p.vel.par_chunks_mut(CHUNK),
            p.omega.par_chunks_mut(CHUNK),
            p.dissipated.par_chunks_mut(CHUNK),
            self.wall_history.par_chunks_mut(CHUNK),
            self.wall_touch.par_chunks_mut(CHUNK),
            self.acc.par_chunks_mut(CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (fs, ts, vs, ws, dss, wallss, touchs, accs))| {
                for k in 0..fs.len() {
                    let i = c * CHUNK + k;
                    let (f, t, v, w) = (&mut fs[k], &mut ts[k], &mut vs[k], &mut ws[k]);
                    let (diss, wall_springs, touch) = (&mut dss[k], &mut wallss[k], &mut touchs[k]);
                    let (x, r, m, im, ii) =
                        (&pos[i], radius[i], mass[i], inv_mass[i], inv_inertia[i]);
                    let pair = std::mem::take(&mut accs[k]);
                    let body = Body {
                        x: *x,
                        r,
                        m,
                        v: *v,
                        w: *w,
                        vp: *v + predict * im * *f,
                        wp: *w + predict * ii * *t,
                    };
                    // A DEM-only run reads no external forces (all zero, so the sum is the same).
                    let outer = if has_external {
                        m * cfg.gravity + external[i]
                    } else {
                        m * cfg.gravity
                    };
                    let mut sums = WallSums {
                        force: outer + pair.force,
                        torque: r * pair.arm,
                        dissipated: 0.0,
                    };
                    if walls.touch(&body, wall_springs, touch, slip_dt, &mut sums) {
                        too_deep.flag(i);
                    }
                    let (force, torque) = (sums.force, sums.torque);
                    *diss += 0.5 * pair.dissipated + sums.dissipated;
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
        let loaded = self.wall_touch[i] & (1 << f) != 0;
        let tangential = if loaded {
            self.wall_law[f]
                .1
                .elastic_energy(self.wall_history[i][f / 2])
        } else {
            0.0
        };
        spring + tangential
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
            acc: _,
            blocks: _,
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
            wall_history: (wall_history.iter().zip(wall_touch))
                .map(|(axes, &touch)| state::per_face(axes, touch))
                .collect(),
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
}
