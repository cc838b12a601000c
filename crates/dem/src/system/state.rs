//! The evolving part of a DEM model, as a checkpoint holds it, and the check that a state read
//! back fits together.

use super::FACES;
use crate::neighbour::NeighbourList;
use crate::particles::Particles;
use glam::DVec3;

/// The evolving part of a [`System`](super::System) (see [`System::state`](super::System::state)); the configuration and the laws
/// come from the scenario again.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SystemState {
    pub(super) particles: Particles,
    pub(super) neighbours: NeighbourList,
    pub(super) wall_history: Vec<[DVec3; FACES]>,
    pub(super) wall_touch: Vec<u8>,
    pub(super) time: f64,
    pub(super) steps: u64,
    pub(super) removed_energy: f64,
    pub(super) removed_dissipated: f64,
    pub(super) removed_external_work: f64,
    pub(super) added_energy: f64,
    pub(super) removed_mass: f64,
    pub(super) added_mass: f64,
    pub(super) has_external: bool,
    pub(super) lost: u64,
}

impl SystemState {
    /// The particles as they were.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The Verlet skin its neighbour list was built with.
    pub fn skin(&self) -> f64 {
        self.neighbours.skin()
    }

    /// Whether the arrays fit together: one entry per particle in each, and a neighbour list of
    /// these particles ([`NeighbourList::check`]). [`System::from_state`](super::System::from_state) needs a checked state.
    pub fn check(&self) -> Result<(), String> {
        let p = &self.particles;
        let n = p.len();
        let lens = [
            p.id.len(),
            p.vel.len(),
            p.omega.len(),
            p.force.len(),
            p.torque.len(),
            p.external.len(),
            p.radius.len(),
            p.mass.len(),
            p.inv_mass.len(),
            p.inv_inertia.len(),
            p.dissipated.len(),
            p.external_work.len(),
            self.wall_history.len(),
            self.wall_touch.len(),
        ];
        if let Some(bad) = lens.iter().find(|&&l| l != n) {
            return Err(format!(
                "{n} particle positions, but an array of {bad} entries beside them"
            ));
        }
        self.neighbours.check(n)
    }
}

#[cfg(test)]
mod tests {
    use crate::{ContactParams, NewParticle};
    use glam::DVec3;

    fn two_touching() -> crate::System {
        let contact = ContactParams {
            stiffness: 1.6e4,
            restitution: 0.9,
            friction: 0.3,
            stiffness_ratio: crate::MINDLIN_RATIO,
        };
        let config = crate::Config {
            domain_min: DVec3::ZERO,
            domain_max: DVec3::splat(0.1),
            walls: [true; 6],
            gravity: DVec3::ZERO,
            particle_contact: contact,
            wall_contact: [contact; 6],
            max_overlap: 0.25,
            skin: 6e-4,
            frozen: false,
        };
        let ball = |id: u64, x: f64| NewParticle {
            id,
            pos: DVec3::new(x, 0.05, 0.05),
            vel: DVec3::ZERO,
            omega: DVec3::ZERO,
            diameter: 0.006,
            density: 1000.0,
        };
        crate::System::new(config, [ball(0, 0.04), ball(1, 0.0459)]).unwrap()
    }

    /// A state taken from a model passes; one with an array short or a pair out of range fails,
    /// naming what is wrong.
    #[test]
    fn a_state_out_of_step_is_refused() {
        let good = two_touching().state();
        good.check().unwrap();
        let mut short = good.clone();
        short.wall_touch.pop();
        assert!(short.check().unwrap_err().contains("2 particle positions"));
        let mut far = good.clone();
        far.neighbours.partner[0] = 7;
        assert!(far.check().unwrap_err().contains("beyond the 2"));
        let mut springs = good.clone();
        springs.neighbours.history.clear();
        assert!(springs.check().unwrap_err().contains("springs"));
    }
}
