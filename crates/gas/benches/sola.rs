//! Time per gas step (and SOLA sweeps per step) on a packed bed blown by a tuyere.
//!
//! `cargo bench -p gas --bench sola`. The state is first run to a quasi-steady raceway so that the
//! iteration counts are those of a running simulation, not of the impulsive start.

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use gas::{
    drag, BoundaryConditions, BoxFace, CellField, FaceBc, FaceField, FaceFields, GasProps,
    GasSolver, Grid, Ramp, SolaParams, Tuyere,
};

const AIR: GasProps = GasProps::AIR_20C;
const D_P: f64 = 0.003;

/// A packed bed (ε = 0.4) up to 3/4 of the height, with a looser raceway (ε = 0.8) in front of
/// the tuyere and free gas above.
fn bed(grid: &Grid) -> CellField {
    let top = grid.min[2] + 0.75 * (grid.max[2] - grid.min[2]);
    CellField::from_fn(grid, |i, j, k| {
        let c = grid.cell_centre(i, j, k);
        let r = (c[0].powi(2) + (c[2] - 0.1).powi(2)).sqrt();
        if c[2] > top {
            1.0
        } else if r < 0.06 {
            0.8
        } else {
            0.4
        }
    })
}

fn face_eps(grid: &Grid, eps: &CellField, a: usize, c: [usize; 3]) -> f64 {
    let get = |c: [usize; 3]| eps.get(c[0], c[1], c[2]);
    let mut l = c;
    if c[a] == 0 {
        return get(c);
    }
    l[a] -= 1;
    if c[a] == grid.n[a] {
        get(l)
    } else {
        0.5 * (get(l) + get(c))
    }
}

/// K_f = F_p(ε_f, Re_f) with the current face velocity (what the coupler will do).
fn drag_rates(s: &GasSolver, eps: &CellField) -> FaceFields {
    let g = s.grid();
    let k = |a: usize, i: usize, j: usize, l: usize, u: f64| {
        let e = face_eps(g, eps, a, [i, j, l]);
        drag::fp(
            drag::Closure::Switch,
            e,
            drag::reynolds(e, u, &AIR, D_P),
            &AIR,
            D_P,
        )
    };
    FaceFields {
        x: FaceField::from_fn(g, |i, j, l| k(0, i, j, l, s.u().get(i, j, l))),
        y: FaceField::from_fn(g, |i, j, l| k(1, i, j, l, s.v().get(i, j, l))),
        z: FaceField::from_fn(g, |i, j, l| k(2, i, j, l, s.w().get(i, j, l))),
    }
}

struct Case {
    solver: GasSolver,
    eps: CellField,
    k: FaceFields,
    zero: FaceFields,
    t: f64,
    dt: f64,
}

/// A tuyere of `diameter` blowing `blast` Nm³/s at z = 0.1 m on the x- wall.
fn case(
    n: [usize; 3],
    size: [f64; 3],
    (diameter, blast): (f64, f64),
    warm_up: usize,
    parallel_min_cells: usize,
) -> Case {
    let grid = Grid::new(n, [0.0; 3], size).unwrap();
    let bcs = BoundaryConditions::walls()
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 })
        .with_tuyere(Tuyere {
            face: BoxFace::XMin,
            center: [0.0, 0.5 * size[1], 0.1],
            diameter,
            blast_volume: blast,
            temperature: 293.15,
            ramp: Ramp::linear(0.0, 0.05),
        });
    let params = SolaParams {
        parallel_min_cells,
        ..SolaParams::default()
    };
    let mut solver = GasSolver::with_params(grid.clone(), AIR, bcs, params).unwrap();
    let eps = bed(&grid);
    let zero = FaceFields::zeros(&grid);
    let mut t = 0.0;
    let mut dt = 0.0;
    // Warm up to the quasi-steady jet; refresh K now and then, as a coupler would every step.
    let mut k = drag_rates(&solver, &eps);
    for step in 0..warm_up {
        if step % 20 == 0 {
            k = drag_rates(&solver, &eps);
        }
        dt = solver.max_stable_dt(&eps).min(1e-4);
        let r = solver.step(dt, t, &eps, &eps, &k, &zero).unwrap();
        assert!(r.converged, "warm-up step {step}: {r:?}");
        t += dt;
    }
    let k = drag_rates(&solver, &eps);
    Case {
        solver,
        eps,
        k,
        zero,
        t,
        dt,
    }
}

fn bench_case(group: &mut BenchmarkGroup<WallTime>, name: &str, mut case: Case) {
    let mut sweeps = 0usize;
    let mut steps = 0usize;
    group.bench_function(name, |b| {
        b.iter(|| {
            let r = case
                .solver
                .step(case.dt, case.t, &case.eps, &case.eps, &case.k, &case.zero)
                .unwrap();
            case.t += case.dt;
            sweeps += r.iterations;
            steps += 1;
            r
        })
    });
    eprintln!(
        "{name}: {:.2} SOLA sweeps per step (mean over {steps} steps, dt = {:.2e} s)",
        sweeps as f64 / steps as f64,
        case.dt
    );
}

fn sola(c: &mut Criterion) {
    let lab = (0.008, 1.33e-2);
    let mut group = c.benchmark_group("sola_step");
    bench_case(
        &mut group,
        "25x1x50",
        case([25, 1, 50], [0.25, 0.03, 0.5], lab, 2000, usize::MAX),
    );
    // Where the parallel kernels start to pay (SolaParams::parallel_min_cells).
    group.sample_size(20);
    let bigger = [
        ("50x4x100", [50, 4, 100], [0.5, 0.04, 1.0]),
        ("100x10x100", [100, 10, 100], [1.0, 0.1, 1.0]),
    ];
    for (name, n, size) in bigger {
        for (mode, min_cells) in [("sequential", usize::MAX), ("parallel", 0)] {
            let case = case(n, size, (0.03, 0.1), 200, min_cells);
            bench_case(&mut group, &format!("{name}_{mode}"), case);
        }
    }
    group.finish();
}

criterion_group!(benches, sola);
criterion_main!(benches);
