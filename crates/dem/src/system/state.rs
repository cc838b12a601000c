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
    /// One spring per face, as checkpoints have always held them; the model keeps one per axis
    /// ([`per_axis`]).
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
    /// The simulated time it was taken at.
    pub fn time(&self) -> f64 {
        self.time
    }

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
        let both = |t: u8| (0..3).any(|a| t >> (2 * a) & 0b11 == 0b11);
        if let Some(i) = self.wall_touch.iter().position(|&t| both(t)) {
            return Err(format!(
                "particle slot {i} holds springs against two opposite walls"
            ));
        }
        self.neighbours.check(n)
    }
}

/// The model's springs, one per axis, from a state's six: each axis keeps the spring of the face
/// marked loaded in `touch` (an unloaded spring is zero).
pub(super) fn per_axis(six: &[DVec3; FACES], touch: u8) -> [DVec3; 3] {
    std::array::from_fn(|a| {
        let max_loaded = touch & (1 << (2 * a + 1)) != 0;
        six[2 * a + usize::from(max_loaded)]
    })
}

/// The inverse of [`per_axis`]: each axis's spring on its loaded face, zero on the other.
pub(super) fn per_face(axes: &[DVec3; 3], touch: u8) -> [DVec3; FACES] {
    let mut six = [DVec3::ZERO; FACES];
    for (a, &spring) in axes.iter().enumerate() {
        let max_loaded = touch & (1 << (2 * a + 1)) != 0;
        six[2 * a + usize::from(max_loaded)] = spring;
    }
    six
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
        let mut opposite = good.clone();
        opposite.wall_touch[1] = 0b0011_0000;
        assert!(opposite.check().unwrap_err().contains("two opposite walls"));
    }

    /// Six springs become three and back, each on its loaded face.
    #[test]
    fn springs_per_face_and_per_axis() {
        let mut six = [DVec3::ZERO; super::FACES];
        six[1] = DVec3::new(0.0, 1.0, 2.0); // x+
        six[4] = DVec3::new(3.0, 4.0, 0.0); // z-
        let touch = 0b01_00_10;
        let axes = super::per_axis(&six, touch);
        assert_eq!(axes, [six[1], DVec3::ZERO, six[4]]);
        assert_eq!(super::per_face(&axes, touch), six);
    }
}
