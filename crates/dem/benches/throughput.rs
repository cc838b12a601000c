//! Throughput in particle-steps per second on the LAMMPS comparison's bed
//! (`tools/compare-lammps.py`): 6 mm spheres on a loose lattice with random velocities, pouring and settling in a walled box
//! (k = 1.6e4 N/m, e = 0.9, μ = 0.3, Δt = 1e-5 s). Measured on a bed that has already fallen
//! for 0.05 s, so that contacts are many, as in a packed bed.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

#[path = "../tests/common.rs"]
mod common;

const STEPS: u64 = 200;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("dem");
    group.sample_size(10);
    for (nx, nz) in [(20usize, 25usize), (20, 50)] {
        let mut sys = common::lattice_bed(nx, nz, 12345);
        for _ in 0..5000 {
            sys.step(1e-5).unwrap();
        }
        let n = sys.particles.len() as u64;
        group.throughput(Throughput::Elements(n * STEPS));
        group.bench_function(format!("settled bed, {n} particles"), |b| {
            b.iter(|| {
                for _ in 0..STEPS {
                    sys.step(1e-5).unwrap();
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
