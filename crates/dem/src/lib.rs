//! The discrete element engine of raceway: spheres, linear spring-dashpot contacts with
//! tangential history and Coulomb friction, plane walls, a Verlet neighbour list, velocity-Verlet
//! integration and an energy ledger (docs/physics.md, "Particles and contacts", paper eqs. 7–13 and
//! 19).
//!
//! Knows nothing of gas or scenarios: the coupler and the run loop live in `sim`.

pub mod contact;
mod first_bad;
pub mod lanes;
pub mod ledger;
pub mod neighbour;
mod pairs;
pub mod particles;
pub mod system;
mod walls;

pub use contact::{ContactParams, LinearSpringDashpot, MindlinCoulomb, MINDLIN_RATIO};
pub use ledger::Energy;
pub use particles::{NewParticle, Particles};
pub use system::{Config, Divergence, System, SystemState, FACES};
