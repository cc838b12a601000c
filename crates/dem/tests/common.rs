//! Shared set-ups for the physics tests.
#![allow(dead_code)]

use dem::{Config, ContactParams, NewParticle, System};
use glam::DVec3;

pub const D: f64 = 0.006;
pub const RHO: f64 = 1000.0;

pub fn params(k: f64, e: f64, mu: f64) -> ContactParams {
    ContactParams {
        stiffness: k,
        restitution: e,
        friction: mu,
        stiffness_ratio: dem::MINDLIN_RATIO,
    }
}

/// A box of side 1 m around the origin, no gravity, no walls unless asked.
pub fn config(e: f64, mu: f64, walls: [bool; 6]) -> Config {
    Config {
        domain_min: DVec3::splat(-0.5),
        domain_max: DVec3::splat(0.5),
        walls,
        gravity: DVec3::ZERO,
        particle_contact: params(1.6e4, e, mu),
        wall_contact: [params(1.6e4, e, mu); 6],
        max_overlap: 0.25,
        skin: 0.1 * D,
        frozen: false,
    }
}

pub fn particle(id: u64, pos: DVec3, vel: DVec3, omega: DVec3) -> NewParticle {
    NewParticle {
        id,
        pos,
        vel,
        omega,
        diameter: D,
        density: RHO,
    }
}

pub fn mass() -> f64 {
    RHO * std::f64::consts::PI * D.powi(3) / 6.0
}

/// Runs until `done` or `max_steps`; returns the steps taken.
pub fn run_until(
    sys: &mut System,
    dt: f64,
    max_steps: usize,
    done: impl Fn(&System) -> bool,
) -> usize {
    for s in 0..max_steps {
        if done(sys) {
            return s;
        }
        sys.step(dt).expect("step");
    }
    panic!("did not finish in {max_steps} steps");
}

/// A loose lattice of `nx × nx × nz` particles with seeded random velocities in a walled box
/// under gravity (the benchmark's bed).
pub fn lattice_bed(nx: usize, nz: usize, seed: u64) -> System {
    lattice_bed_with(nx, nz, seed, 0.9, 0.3)
}

pub fn lattice_bed_with(nx: usize, nz: usize, seed: u64, e: f64, mu: f64) -> System {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = 1.1 * D;
    let (l, h) = (nx as f64 * s, nz as f64 * s + 0.05);
    let mut ps = Vec::new();
    for k in 0..nz {
        for j in 0..nx {
            for i in 0..nx {
                let pos = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * s;
                let vel = DVec3::new(
                    rng.gen_range(-0.5..0.5),
                    rng.gen_range(-0.5..0.5),
                    rng.gen_range(-0.5..0.5),
                );
                ps.push(particle(ps.len() as u64, pos, vel, DVec3::ZERO));
            }
        }
    }
    let cfg = Config {
        domain_min: DVec3::ZERO,
        domain_max: DVec3::new(l, l, h),
        walls: [true; 6],
        gravity: DVec3::new(0.0, 0.0, -9.81),
        particle_contact: params(1.6e4, e, mu),
        wall_contact: [params(1.6e4, e, mu); 6],
        max_overlap: 0.25,
        skin: 0.1 * D,
        frozen: false,
    };
    System::new(cfg, ps).expect("initial state")
}
