//! The first offending index of a parallel pass, the same whatever the thread count.

use std::sync::atomic::{AtomicU32, Ordering};

/// The first offending index, found deterministically whatever the thread count.
pub(crate) struct FirstBad(AtomicU32);

impl FirstBad {
    pub fn new() -> Self {
        Self(AtomicU32::new(u32::MAX))
    }
    pub fn flag(&self, i: usize) {
        self.0.fetch_min(i as u32, Ordering::Relaxed);
    }
    pub fn get(&self) -> Option<usize> {
        let v = self.0.load(Ordering::Relaxed);
        (v != u32::MAX).then_some(v as usize)
    }
}
