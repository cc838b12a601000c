//! The memory a run needs, estimated from the scenario before anything is allocated, and held
//! against the machine's, so that a grid or a bed too large is refused with a message instead of
//! aborting the process in the middle of an allocation.

/// Resident bytes per gas cell of a coupled model: the solver's and the coupling's fields. The
/// test `memory_estimate_bounds_the_resident_growth` measures 595–665 on grids of 60,000 and
/// 200,000 cells (ghost layers included).
pub const BYTES_PER_CELL: f64 = 700.0;

/// Resident bytes per particle: its arrays (about 650, `memory_bytes_per_particle` in
/// summary.json) and its share of the neighbour list and contact springs.
pub const BYTES_PER_PARTICLE: f64 = 1000.0;

/// Estimated memory at the start of a run, bytes.
#[derive(Debug, Clone, Copy)]
pub struct Estimate {
    pub gas: f64,
    pub particles: f64,
}

impl Estimate {
    /// For `cells` gas cells (none without a gas) and `particles` particles.
    pub fn new(cells: f64, particles: usize) -> Self {
        Estimate {
            gas: cells * BYTES_PER_CELL,
            particles: particles as f64 * BYTES_PER_PARTICLE,
        }
    }

    pub fn total(&self) -> f64 {
        self.gas + self.particles
    }
}

/// The machine's memory, bytes (`MemTotal` of /proc/meminfo); `None` where that is not readable.
pub fn machine_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Bytes as "1.2 GB", "340 MB" or "56 kB".
pub fn human_bytes(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}
