//! Particles leaving and entering the model, with the energy and mass they carry booked in the
//! ledger.

use super::{System, FACES};
use crate::contact::{NormalLaw, TangentialLaw};
use crate::particles::NewParticle;
use glam::DVec3;

impl<N: NormalLaw, T: TangentialLaw> System<N, T> {
    /// Removes every particle whose centre is outside the box, booking the energy it carries.
    /// It leaves between the drift and the second half kick, with its position at the step's end
    /// and its velocity at the half step; the half kick of its last force completes the velocity
    /// first, so that the energy booked is the one at the step's end (exact in free fall, where
    /// the half-step velocity alone was short by m·v·g·Δt/2).
    pub(super) fn remove_escaped(&mut self, dt: f64) {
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
            self.wall_history.push([DVec3::ZERO; 3]);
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
        self.after_build();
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
