//! Particle state as a struct of arrays: each hot loop streams only the columns it needs.

use glam::DVec3;

/// Spheres in struct-of-arrays layout. Index `i` is a storage slot that changes when the
/// particles are re-sorted for locality or removed; `id` is the user-visible identity.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    pub id: Vec<u64>,
    pub pos: Vec<DVec3>,
    pub vel: Vec<DVec3>,
    pub omega: Vec<DVec3>,
    /// Total force of the last evaluation (contacts, gravity, external).
    pub force: Vec<DVec3>,
    pub torque: Vec<DVec3>,
    /// Force that is not a contact or gravity (the gas, later); constant over a DEM sub-cycle.
    pub external: Vec<DVec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inv_mass: Vec<f64>,
    /// 1/I with I = m d²/10 (solid sphere, docs/physics.md, "Particles and contacts").
    pub inv_inertia: Vec<f64>,
    /// Cumulative energy dissipated at this particle's contacts: half of every pair's share,
    /// all of its wall contacts (paper eq. 19). Summed only when the ledger is read.
    pub dissipated: Vec<f64>,
    /// Cumulative work of `external` on this particle.
    pub external_work: Vec<f64>,
}

/// What a caller supplies to create one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewParticle {
    pub id: u64,
    pub pos: DVec3,
    pub vel: DVec3,
    pub omega: DVec3,
    pub diameter: f64,
    pub density: f64,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn push(&mut self, p: NewParticle) {
        let r = 0.5 * p.diameter;
        let m = p.density * std::f64::consts::PI * p.diameter.powi(3) / 6.0;
        let inertia = m * p.diameter * p.diameter / 10.0;
        self.id.push(p.id);
        self.pos.push(p.pos);
        self.vel.push(p.vel);
        self.omega.push(p.omega);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.external.push(DVec3::ZERO);
        self.radius.push(r);
        self.mass.push(m);
        self.inv_mass.push(1.0 / m);
        self.inv_inertia.push(1.0 / inertia);
        self.dissipated.push(0.0);
        self.external_work.push(0.0);
    }

    /// Reorders (and possibly shrinks) every column: new slot `k` takes old slot `old_of_new[k]`.
    pub fn permute(&mut self, old_of_new: &[u32]) {
        fn take<T: Copy>(v: &mut Vec<T>, map: &[u32]) {
            let out: Vec<T> = map.iter().map(|&o| v[o as usize]).collect();
            *v = out;
        }
        take(&mut self.id, old_of_new);
        take(&mut self.pos, old_of_new);
        take(&mut self.vel, old_of_new);
        take(&mut self.omega, old_of_new);
        take(&mut self.force, old_of_new);
        take(&mut self.torque, old_of_new);
        take(&mut self.external, old_of_new);
        take(&mut self.radius, old_of_new);
        take(&mut self.mass, old_of_new);
        take(&mut self.inv_mass, old_of_new);
        take(&mut self.inv_inertia, old_of_new);
        take(&mut self.dissipated, old_of_new);
        take(&mut self.external_work, old_of_new);
    }

    /// Largest radius present, 0 when empty.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }
}
