//! Shared by the coupled test files: building a model from TOML text and stepping it as
//! `raceway run` does, with the air and the Ergun gradient they compare against.
#![allow(dead_code)]

use sim::build::{prepare, Prepared};
use sim::scenario::parse_str;

/// Air at 20 °C (docs/physics.md, "Reference numbers").
pub const AIR_RHO: f64 = 1.205;
pub const AIR_MU: f64 = 1.81e-5;
pub const G: f64 = 9.81;

/// A validated, prepared model from scenario text; any error fails the test with its message.
pub fn build(text: &str) -> Prepared {
    let sc = parse_str("test.toml", text, &[]).unwrap_or_else(|e| panic!("{e}"));
    prepare(&sc).unwrap_or_else(|e| panic!("{e}"))
}

/// One DEM step, the model's own, as `raceway run` takes it.
pub fn step(m: &mut Prepared) {
    m.model.step(m.derived.dt).unwrap_or_else(|e| panic!("{e}"));
}

/// Ergun's pressure gradient, Pa/m, at superficial velocity `u` (Ergun 1952; paper eq. 4 with
/// β = ρ_g ε F_p).
pub fn ergun(eps: f64, u: f64, d: f64) -> f64 {
    150.0 * AIR_MU * (1.0 - eps).powi(2) * u / (eps.powi(3) * d * d)
        + 1.75 * AIR_RHO * (1.0 - eps) * u * u / (eps.powi(3) * d)
}
