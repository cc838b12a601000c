//! The energy ledger (docs/physics.md, "Energy ledger", paper eqs. 15–19).
//!
//! Kinetic, potential and elastic energy are state functions, summed when read. Dissipation is
//! booked on the particles as it happens, every step; energy that leaves with removed particles
//! is booked at removal and energy that comes with added ones at insertion, so that the total is
//! constant to within time-step error.

use rayon::prelude::*;

/// Terms per chunk of a deterministic sum: the chunking, not the thread count, fixes the order.
const CHUNK: usize = 4096;

/// Σ f(k) for k in 0..n, in an order that does not depend on the number of threads.
pub fn sum_fixed_order(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    let partial: Vec<f64> = (0..chunks)
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum())
        .collect();
    partial.iter().sum()
}

/// A snapshot of the ledger, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energy {
    pub translational: f64,
    pub rotational: f64,
    /// Gravitational, −Σ m g·x (zero at the origin).
    pub potential: f64,
    /// Stored in normal and tangential springs of all contacts, walls included.
    pub elastic: f64,
    /// Cumulative dissipation (paper eq. 19), walls included.
    pub dissipated: f64,
    /// Cumulative energy carried out by removed particles.
    pub removed: f64,
    /// Cumulative energy brought in by added particles (kinetic, potential and their springs at
    /// insertion).
    pub added: f64,
    /// Cumulative work of external (gas) forces on the particles.
    pub external_work: f64,
}

impl Energy {
    pub fn kinetic(&self) -> f64 {
        self.translational + self.rotational
    }

    /// Conserved sum: constant to within time-step error. The external work and the energy of
    /// added particles were put in from outside, so they are subtracted.
    pub fn total(&self) -> f64 {
        self.kinetic() + self.potential + self.elastic + self.dissipated + self.removed
            - self.external_work
            - self.added
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_order_sum_is_thread_independent() {
        let f = |k: usize| 1.0 / (k as f64 + 1.0);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let a = one.install(|| sum_fixed_order(100_003, f));
        let b = four.install(|| sum_fixed_order(100_003, f));
        assert_eq!(a.to_bits(), b.to_bits());
        let naive: f64 = (0..100_003).map(f).sum();
        assert!((a - naive).abs() < 1e-10);
        assert_eq!(sum_fixed_order(0, f), 0.0);
    }
}
