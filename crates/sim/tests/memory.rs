//! The memory estimate of `raceway check` against what building a coupled model really takes.
//! Alone in its test binary, so that no other test allocates while it reads the resident size.

mod common;

/// Resident bytes of this process (Linux: /proc/self/statm, in pages of 4 KiB).
fn resident() -> f64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap();
    s.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap() * 4096.0
}

/// A gas grid of 60,000 and of 200,000 cells over a handful of particles: the resident size
/// grows by no more than [`sim::memory::BYTES_PER_CELL`] per cell when the model is built and
/// stepped, and by at least 60% of it, so the estimate bounds the need without being a guess
/// far above it.
#[cfg(target_os = "linux")]
#[test]
fn memory_estimate_bounds_the_resident_growth() {
    for cells in [[60, 10, 100], [100, 20, 100]] {
        let text = format!(
            r#"
[run]
end_time = 0.01
[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.1, 1.0]
[particles]
diameter = 0.006
density = 1000.0
[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.1, 0.2]
count = 10
[contact.particle]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3
[contact.wall]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [{}, {}, {}]
[[gas.inlet]]
face = "x-"
center = [0.0, 0.05, 0.1]
diameter = 0.006
blast_volume = 1e-3
[[gas.outlet]]
face = "z+"
"#,
            cells[0], cells[1], cells[2]
        );
        let before = resident();
        let mut m = common::build(&text);
        for _ in 0..3 {
            common::step(&mut m);
        }
        let n = (cells[0] * cells[1] * cells[2]) as f64;
        let per_cell = (resident() - before) / n;
        let bound = sim::memory::BYTES_PER_CELL;
        assert!(
            per_cell <= bound && per_cell >= 0.6 * bound,
            "{cells:?}: {per_cell:.0} bytes per cell against the estimate's {bound}"
        );
        drop(m);
    }
}
