//! Closed-form checks of the gas solver (docs/physics.md, "The gas and its coupling").

mod common;

use gas::{
    drag, BoundaryConditions, BoxFace, CellField, FaceBc, FaceFields, GasProps, GasSolver, Grid,
    Ramp, SolaParams, StepReport, Tuyere,
};

const AIR: GasProps = GasProps::AIR_20C;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Steps with a fixed ε and the given drag closure until the velocity stops changing.
/// Returns the last report and the number of steps.
fn run_frozen(
    s: &mut GasSolver,
    eps: &CellField,
    drag_k: impl Fn(&GasSolver) -> FaceFields,
    max_steps: usize,
) -> (StepReport, usize) {
    let zero = FaceFields::zeros(s.grid());
    let mut t = 0.0;
    let mut last = None;
    for step in 1..=max_steps {
        let k = drag_k(s);
        let dt = s.max_stable_dt(eps).min(1e-2);
        let before = s.velocity().clone();
        let r = s.step(dt, t, eps, eps, &k, &zero).unwrap();
        assert!(r.converged, "step {step}: {r:?}");
        t += dt;
        let change = before
            .z
            .values()
            .zip(s.w().values())
            .chain(before.x.values().zip(s.u().values()))
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        last = Some(r);
        if step > 5 && change < 1e-11 {
            return (r, step);
        }
    }
    (last.unwrap(), max_steps)
}

/// A tolerance far below the default, to show the discretisation itself is exact.
fn tight() -> SolaParams {
    SolaParams {
        tolerance: 1e-11,
        max_iterations: 200_000,
        ..SolaParams::default()
    }
}

fn column(n: [usize; 3], size: [f64; 3], u_in: f64, params: SolaParams) -> GasSolver {
    let grid = Grid::new(n, [0.0; 3], size).unwrap();
    let bcs = BoundaryConditions::walls()
        .with_face(
            BoxFace::ZMin,
            FaceBc::Inlet {
                velocity: u_in,
                ramp: Ramp::default(),
            },
        )
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    GasSolver::with_params(grid, AIR, bcs, params).unwrap()
}

/// An empty box (ε = 1) with a uniform inlet at z- and an outlet at z+: the flow stays uniform,
/// the pressure stays zero, and what comes in goes out.
#[test]
fn uniform_flow_through_empty_box() {
    let u_in = 0.5;
    let mut s = column([4, 3, 10], [0.4, 0.3, 1.0], u_in, tight());
    let eps = CellField::filled(s.grid(), 1.0);
    let (_, steps) = run_frozen(&mut s, &eps, |s| FaceFields::zeros(s.grid()), 200);
    assert!(steps < 200, "no steady state");
    let wmax = s.w().values().fold(0.0_f64, |m, w| m.max(rel(w, u_in)));
    let uvmax = s
        .u()
        .values()
        .chain(s.v().values())
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    let pmax = s.pressure().values().fold(0.0_f64, |m, p| m.max(p.abs()));
    assert!(wmax < 1e-9, "w deviates from U by {wmax:e} (relative)");
    assert!(uvmax < 1e-9 * u_in, "transverse velocity {uvmax:e}");
    assert!(pmax < 1e-9, "pressure {pmax:e} Pa");
    let q_in = -s.boundary_volume_flux(BoxFace::ZMin);
    let q_out = s.boundary_volume_flux(BoxFace::ZMax);
    assert!(rel(q_in, u_in * 0.4 * 0.3) < 1e-14);
    assert!(rel(q_out, q_in) < 1e-9, "in {q_in}, out {q_out}");
    for f in [BoxFace::XMin, BoxFace::XMax, BoxFace::YMin, BoxFace::YMax] {
        assert_eq!(s.boundary_volume_flux(f), 0.0);
    }
}

/// The same with the default tolerance: mass in = mass out to the solver's bound
/// (threshold × box volume) at every step.
#[test]
fn uniform_flow_default_tolerance() {
    let u_in = 0.5;
    let mut s = column([4, 3, 10], [0.4, 0.3, 1.0], u_in, SolaParams::default());
    let eps = CellField::filled(s.grid(), 1.0);
    let zero = FaceFields::zeros(s.grid());
    let mut t = 0.0;
    for _ in 0..100 {
        let dt = s.max_stable_dt(&eps).min(1e-2);
        let r = s.step(dt, t, &eps, &eps, &zero, &zero).unwrap();
        assert!(r.converged);
        t += dt;
        let q_in = -s.boundary_volume_flux(BoxFace::ZMin);
        let q_out = s.boundary_volume_flux(BoxFace::ZMax);
        assert!(
            (q_out - q_in).abs() <= r.threshold * 0.4 * 0.3 * 1.0,
            "{q_in} {q_out}"
        );
        let wmax = s.w().values().fold(0.0_f64, |m, w| m.max(rel(w, u_in)));
        assert!(wmax < 1e-3, "{wmax}");
    }
}

/// K_f = F_p(ε_f, Re_f) with Re_f = ε_f ρ|u_f|D_p/μ: the drag rate of the momentum equation.
fn fixed_bed_drag(s: &GasSolver, eps: f64, d_p: f64) -> FaceFields {
    let g = s.grid();
    let k = |u: f64| {
        drag::fp(
            drag::Closure::Switch,
            eps,
            drag::reynolds(eps, u, &AIR, d_p),
            &AIR,
            d_p,
        )
    };
    let mut f = FaceFields::zeros(g);
    f.x = gas::FaceField::from_fn(g, |i, j, l| k(s.u().get(i, j, l)));
    f.y = gas::FaceField::from_fn(g, |i, j, l| k(s.v().get(i, j, l)));
    f.z = gas::FaceField::from_fn(g, |i, j, l| k(s.w().get(i, j, l)));
    f
}

/// Ergun's equation with the superficial velocity U.
fn ergun(eps: f64, u: f64, d_p: f64) -> f64 {
    150.0 * AIR.viscosity * (1.0 - eps).powi(2) * u / (eps.powi(3) * d_p * d_p)
        + 1.75 * AIR.density * (1.0 - eps) * u * u / (eps.powi(3) * d_p)
}

/// Steady pressure drop over a frozen bed, by a linear fit of p at the cell centres.
fn bed_pressure_drop(eps: f64, u_in: f64, d_p: f64) -> (f64, GasSolver) {
    let n = [3, 1, 40];
    let size = [0.06, 0.02, 0.8];
    let mut s = column(n, size, u_in, tight());
    let e = CellField::filled(s.grid(), eps);
    let (_, steps) = run_frozen(&mut s, &e, |s| fixed_bed_drag(s, eps, d_p), 2000);
    assert!(steps < 2000, "no steady state");
    let dz = size[2] / n[2] as f64;
    // Between cell centres 5 and 35 along z, averaged over x.
    let p = |k: usize| (0..n[0]).map(|i| s.pressure().get(i, 0, k)).sum::<f64>() / n[0] as f64;
    ((p(5) - p(35)) / (30.0 * dz), s)
}

/// Ergun branch (ε = 0.4 ≤ 0.8) of eq. 4: the steady bed gives Ergun's ΔP/L with the
/// superficial velocity, because ∇p = −ρ_g K u = −ρ_g F_p U/ε and Re (eq. 6) is then ρ_g U D_p/μ.
#[test]
fn ergun_pressure_drop() {
    let (eps, u_in, d_p) = (0.4, 0.3, 0.003);
    let (dpdz, s) = bed_pressure_drop(eps, u_in, d_p);
    let expected = ergun(eps, u_in, d_p);
    assert!(
        rel(dpdz, expected) < 1e-8,
        "ΔP/L = {dpdz} Pa/m, Ergun {expected} Pa/m"
    );
    // The interstitial velocity is U/ε, and p → 0 at the outlet face.
    assert!(rel(s.w().get(1, 0, 20), u_in / eps) < 1e-9);
    let top = s.pressure().get(1, 0, 39);
    assert!(rel(top, expected * 0.01) < 1e-8, "top cell {top} Pa");
    let total = s.pressure_at([0.03, 0.01, 0.0]);
    assert!(rel(total, expected * 0.79) < 1e-8, "bottom cell {total}");
    // Probes: p is linear between centres, ∇p uniform up to both boundaries, u = U/ε.
    let mid = s.pressure_at([0.011, 0.003, 0.4]);
    assert!(rel(mid, expected * 0.4) < 1e-8, "{mid}");
    for z in [0.0, 0.001, 0.37, 0.799, 0.8] {
        let g = s.pressure_gradient_at([0.02, 0.01, z]);
        assert!(rel(-g[2], expected) < 1e-8, "z = {z}: {g:?}");
        assert!(g[0].abs() < 1e-8 * expected && g[1] == 0.0, "{g:?}");
        let u = s.velocity_at([0.02, 0.01, z]);
        assert!(
            rel(u[2], u_in / eps) < 1e-9 && u[0].abs() < 1e-9 && u[1] == 0.0,
            "{u:?}"
        );
    }
    let c = s.velocity_at_cell_centre(2, 0, 39);
    assert!(rel(c[2], u_in / eps) < 1e-9, "{c:?}");
}

/// Wen & Yu branch (ε = 0.9 > 0.8): ΔP/L = β U/ε² with β from eq. 4 at Re = ρ U D_p/μ.
#[test]
fn wen_yu_pressure_drop() {
    let (eps, u_in, d_p) = (0.9, 1.5, 0.003);
    let (dpdz, _) = bed_pressure_drop(eps, u_in, d_p);
    let re = AIR.density * u_in * d_p / AIR.viscosity;
    let expected = drag::beta(drag::Closure::Switch, eps, re, &AIR, d_p) * u_in / (eps * eps);
    assert!(rel(dpdz, expected) < 1e-8, "{dpdz} vs {expected}");
}

/// A closed box with one outlet and ε falling uniformly: the gas leaving equals −V dε/dt, to the
/// solver tolerance (Σ_cells D·V_cell ≤ threshold·V_box) with the default parameters, and to
/// round-off with a tight tolerance.
#[test]
fn continuity_with_changing_voidage() {
    for params in [SolaParams::default(), tight()] {
        let grid = Grid::new([6, 2, 8], [0.0; 3], [0.3, 0.1, 0.4]).unwrap();
        let bcs =
            BoundaryConditions::walls().with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
        let mut s = GasSolver::with_params(grid.clone(), AIR, bcs, params).unwrap();
        let volume = 0.3 * 0.1 * 0.4;
        let zero = FaceFields::zeros(&grid);
        let k = FaceFields::filled(&grid, 50.0);
        let dt = 1e-3;
        let mut eps_old = CellField::filled(&grid, 0.9);
        let mut t = 0.0;
        // dε/dt = −0.5 1/s for 20 steps (gas is expelled), then +0.2 1/s (gas is drawn in).
        for step in 0..25 {
            let rate = if step < 20 { -0.5 } else { 0.2 };
            let eps_new = CellField::filled(&grid, eps_old.get(0, 0, 0) + rate * dt);
            let r = s.step(dt, t, &eps_new, &eps_old, &k, &zero).unwrap();
            assert!(r.converged, "{r:?}");
            let out = s.boundary_volume_flux(BoxFace::ZMax);
            let expected = -volume * rate;
            let bound = (r.threshold * volume).max(1e-14 * expected.abs());
            assert!(
                (out - expected).abs() <= bound,
                "step {step}: out {out}, expected {expected}, bound {bound}"
            );
            eps_old = eps_new;
            t += dt;
        }
    }
}

/// Uniform inlet with a ramp: the inflow is s(t+Δt)·U·A.
#[test]
fn inlet_ramp_scales_the_flow() {
    let grid = Grid::new([2, 1, 4], [0.0; 3], [0.2, 0.1, 0.4]).unwrap();
    let ramp = Ramp::linear(0.1, 0.2);
    let bcs = BoundaryConditions::walls()
        .with_face(
            BoxFace::ZMin,
            FaceBc::Inlet {
                velocity: 2.0,
                ramp: ramp.clone(),
            },
        )
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    let mut s = GasSolver::new(grid.clone(), AIR, bcs).unwrap();
    let eps = CellField::filled(&grid, 0.5);
    let zero = FaceFields::zeros(&grid);
    let dt = 0.01;
    for step in 0..40 {
        let t = step as f64 * dt;
        s.step(dt, t, &eps, &eps, &zero, &zero).unwrap();
        let q = -s.boundary_volume_flux(BoxFace::ZMin);
        let expected = ramp.factor(t + dt) * 2.0 * 0.2 * 0.1;
        assert!((q - expected).abs() < 1e-15, "t = {t}: {q} vs {expected}");
        // Superficial velocity U·s: the interstitial inlet velocity is U·s/ε.
        assert!((s.w().get(0, 0, 0) - ramp.factor(t + dt) * 2.0 / 0.5).abs() < 1e-14);
    }
}

/// A tuyere on a schedule up, down by a step and back to nothing: at every step the opening
/// delivers s(t+Δt)·ρ_g·V_act with s the schedule's straight line by hand, and the outlet passes
/// the same volume.
#[test]
fn tuyere_follows_its_schedule() {
    let v_act = 1.33e-2 * 293.15 / 273.15;
    let grid = Grid::new([10, 1, 12], [0.0; 3], [0.3, 0.03, 0.36]).unwrap();
    let points = vec![
        [0.0, 0.0],
        [0.02, 1.0],
        [0.04, 1.0],
        [0.04, 0.5],
        [0.06, 0.0],
    ];
    let by_hand = |t: f64| match t {
        t if t < 0.02 => t / 0.02,
        t if t < 0.04 => 1.0,
        t if t < 0.06 => 0.5 * (0.06 - t) / 0.02,
        _ => 0.0,
    };
    let bcs = BoundaryConditions::walls()
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 })
        .with_tuyere(Tuyere {
            face: BoxFace::XMin,
            center: [0.0, 0.015, 0.1],
            diameter: 0.008,
            blast_volume: 1.33e-2,
            temperature: 293.15,
            ramp: Ramp::scheduled(points),
        });
    let mut s = GasSolver::with_params(grid.clone(), AIR, bcs, tight()).unwrap();
    let eps = CellField::filled(&grid, 1.0);
    let zero = FaceFields::zeros(&grid);
    let k = FaceFields::filled(&grid, 20.0);
    let dt = 1e-3;
    let volume = 0.3 * 0.03 * 0.36;
    for step in 0..70 {
        let t = step as f64 * dt;
        let r = s.step(dt, t, &eps, &eps, &k, &zero).unwrap();
        assert!(r.converged);
        let q_in = -s.boundary_volume_flux(BoxFace::XMin);
        let want = by_hand(t + dt) * v_act;
        assert!(
            (q_in - want).abs() <= 1e-12 * v_act,
            "t = {t}: {q_in} vs {want}"
        );
        let q_out = s.boundary_volume_flux(BoxFace::ZMax);
        assert!((q_out - q_in).abs() <= (r.threshold * volume).max(1e-12 * v_act));
    }
}

fn tuyere_box(
    n: [usize; 3],
    size: [f64; 3],
    diameter: f64,
    center_yz: [f64; 2],
    params: SolaParams,
) -> GasSolver {
    let grid = Grid::new(n, [0.0; 3], size).unwrap();
    let bcs = BoundaryConditions::walls()
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 })
        .with_tuyere(Tuyere {
            face: BoxFace::XMin,
            center: [0.0, center_yz[0], center_yz[1]],
            diameter,
            blast_volume: 1.33e-2,
            temperature: 293.15,
            ramp: Ramp::linear(0.0, 0.005),
        });
    GasSolver::with_params(grid, AIR, bcs, params).unwrap()
}

/// The tuyere injects ρ_g V_act (times s) whether it is smaller than one cell face or spans
/// several, and it comes out of the outlet (to the solver tolerance).
#[test]
fn tuyere_mass_flux() {
    let v_act = 1.33e-2 * 293.15 / 273.15;
    for (n, d) in [
        ([10, 1, 12], 0.008),
        ([20, 1, 24], 0.03),
        ([12, 6, 12], 0.08),
    ] {
        for params in [SolaParams::default(), tight()] {
            let size = [0.3, if n[1] == 1 { 0.03 } else { 0.3 }, 0.36];
            let mut s = tuyere_box(n, size, d, [size[1] / 2.0, 0.1], params);
            let grid = s.grid().clone();
            let eps = CellField::filled(&grid, 1.0);
            let zero = FaceFields::zeros(&grid);
            let k = FaceFields::filled(&grid, 20.0);
            let volume = size[0] * size[1] * size[2];
            let mut t = 0.0;
            for _ in 0..30 {
                let dt = s.max_stable_dt(&eps);
                let r = s.step(dt, t, &eps, &eps, &k, &zero).unwrap();
                assert!(r.converged);
                t += dt;
                let s_t = (t / 0.005).min(1.0);
                let q_in = -s.boundary_volume_flux(BoxFace::XMin);
                let q_out = s.boundary_volume_flux(BoxFace::ZMax);
                assert!(rel(q_in, s_t * v_act) < 1e-12, "n {n:?}: in {q_in}");
                let bound = (r.threshold * volume).max(1e-12 * q_in);
                assert!(
                    (q_out - q_in).abs() <= bound,
                    "n {n:?}: in {q_in}, out {q_out}, bound {bound}"
                );
            }
            let mass = AIR.density * -s.boundary_volume_flux(BoxFace::XMin);
            assert!(rel(mass, AIR.density * v_act) < 1e-12);
        }
    }
}

/// The pressure in front of the tuyere is reported from the cell adjacent to the opening.
#[test]
fn tuyere_inlet_pressure_is_the_front_cell() {
    let mut s = tuyere_box(
        [10, 1, 12],
        [0.3, 0.03, 0.36],
        0.008,
        [0.015, 0.1],
        SolaParams::default(),
    );
    let grid = s.grid().clone();
    let eps = CellField::filled(&grid, 0.45);
    let zero = FaceFields::zeros(&grid);
    let k = FaceFields::filled(&grid, 300.0);
    s.step(1e-4, 0.1, &eps, &eps, &k, &zero).unwrap();
    let front = grid.cell_containing([0.0, 0.015, 0.1]);
    assert_eq!(front, [0, 0, 3]);
    let p = s.tuyere_inlet_pressure(0).unwrap();
    assert_eq!(p, s.pressure().get(0, 0, 3));
    assert!(p > 0.0);
    assert!(s.tuyere_inlet_pressure(1).is_none());
}

fn determinism_case() -> Vec<f64> {
    let mut s = {
        let grid = Grid::new([16, 3, 24], [0.0; 3], [0.32, 0.06, 0.48]).unwrap();
        let bcs = BoundaryConditions::walls()
            .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 })
            .with_face(
                BoxFace::ZMin,
                FaceBc::Inlet {
                    velocity: 0.05,
                    ramp: Ramp::default(),
                },
            )
            .with_tuyere(Tuyere {
                face: BoxFace::XMin,
                center: [0.0, 0.03, 0.1],
                diameter: 0.012,
                blast_volume: 1.33e-2,
                temperature: 293.15,
                ramp: Ramp::default(),
            });
        let params = SolaParams {
            parallel_min_cells: 0,
            ..SolaParams::default()
        };
        GasSolver::with_params(grid, AIR, bcs, params).unwrap()
    };
    let grid = s.grid().clone();
    let zero = FaceFields::zeros(&grid);
    let mut t = 0.0;
    let eps_at = |t: f64| {
        CellField::from_fn(&grid, |i, j, k| {
            0.4 + 0.3 * (((i * 7 + j * 3 + k * 5) % 11) as f64 / 11.0) * (1.0 + (10.0 * t).sin())
                / 2.0
        })
    };
    for _ in 0..15 {
        let dt = 2e-4;
        let (eo, en) = (eps_at(t), eps_at(t + dt));
        let k = FaceFields {
            x: gas::FaceField::from_fn(&grid, |i, _, k| 100.0 + (i + k) as f64),
            y: gas::FaceField::filled(&grid, 150.0),
            z: gas::FaceField::from_fn(&grid, |i, j, _| 120.0 + (i * j) as f64),
        };
        s.step(dt, t, &en, &eo, &k, &zero).unwrap();
        t += dt;
    }
    s.pressure()
        .values()
        .chain(s.u().values())
        .chain(s.v().values())
        .chain(s.w().values())
        .collect()
}

/// Bit-identical results with 1 and 4 rayon threads (the parallel kernels forced on).
#[test]
fn deterministic_across_thread_counts() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(determinism_case)
    };
    let one = run(1);
    let four = run(4);
    assert_eq!(one.len(), four.len());
    for (i, (a, b)) in one.iter().zip(&four).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "entry {i}: {a} vs {b}");
    }
    assert!(one.iter().any(|x| *x != 0.0));
}

#[test]
fn invalid_setups_are_errors() {
    let grid = Grid::new([4, 1, 4], [0.0; 3], [0.4, 0.1, 0.4]).unwrap();
    let inlet_only = BoundaryConditions::walls().with_face(
        BoxFace::ZMin,
        FaceBc::Inlet {
            velocity: 1.0,
            ramp: Ramp::default(),
        },
    );
    assert!(GasSolver::new(grid.clone(), AIR, inlet_only).is_err());
    let t = Tuyere {
        face: BoxFace::XMin,
        center: [0.0, 0.05, 0.2],
        diameter: 0.2,
        blast_volume: 0.01,
        temperature: 293.15,
        ramp: Ramp::default(),
    };
    let outlet =
        BoundaryConditions::walls().with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    let e = GasSolver::new(grid.clone(), AIR, outlet.clone().with_tuyere(t.clone())).unwrap_err();
    assert!(e.to_string().contains("outside face"), "{e}");
    let off = Tuyere {
        center: [0.01, 0.05, 0.2],
        diameter: 0.05,
        ..t.clone()
    };
    assert!(GasSolver::new(grid.clone(), AIR, outlet.clone().with_tuyere(off)).is_err());
    let on_outlet = Tuyere {
        face: BoxFace::ZMax,
        center: [0.2, 0.05, 0.4],
        diameter: 0.05,
        ..t
    };
    assert!(GasSolver::new(grid.clone(), AIR, outlet.clone().with_tuyere(on_outlet)).is_err());
    let mut s = GasSolver::new(grid.clone(), AIR, outlet).unwrap();
    let bad = CellField::filled(&grid, 0.0);
    let ok = CellField::filled(&grid, 0.5);
    let z = FaceFields::zeros(&grid);
    assert!(s.step(1e-3, 0.0, &bad, &ok, &z, &z).is_err());
    assert!(s.step(-1e-3, 0.0, &ok, &ok, &z, &z).is_err());
    let neg = FaceFields::filled(&grid, -1.0);
    assert!(s.step(1e-3, 0.0, &ok, &ok, &neg, &z).is_err());
    let other = Grid::new([2, 1, 4], [0.0; 3], [0.4, 0.1, 0.4]).unwrap();
    assert!(s
        .step(1e-3, 0.0, &CellField::filled(&other, 0.5), &ok, &z, &z)
        .is_err());
}

/// A closed box cannot absorb a uniform change of ε: the iteration reports non-convergence
/// instead of pretending.
#[test]
fn impossible_continuity_is_reported() {
    let grid = Grid::new([3, 1, 3], [0.0; 3], [0.3, 0.1, 0.3]).unwrap();
    let params = SolaParams {
        max_iterations: 50,
        ..SolaParams::default()
    };
    let mut s =
        GasSolver::with_params(grid.clone(), AIR, BoundaryConditions::walls(), params).unwrap();
    let z = FaceFields::zeros(&grid);
    let r = s
        .step(
            1e-3,
            0.0,
            &CellField::filled(&grid, 0.5),
            &CellField::filled(&grid, 0.6),
            &z,
            &z,
        )
        .unwrap();
    assert!(!r.converged);
    assert_eq!(r.iterations, 50);
}

/// The gas step is the donor-cell bound C / max_c Σ_a s_a/Δx_a (hand values): 2 × 1 × 2 cells of
/// 0.1 × 0.2 × 0.4 m, u = −3 m/s on the middle x-face of the lower row, w = 2 m/s between the
/// left cells, an inlet of 1 m/s superficial at z- that has not started yet and a left bottom cell
/// of ε = 0.5. That cell sums 3/0.1 + max(1/0.5, 2)/0.4 = 35 1/s; its neighbour
/// 3/0.1 + 1/0.4 = 32.5; the upper left cell 2/0.4 = 5.
#[test]
fn courant_limit_sums_the_axes_of_each_cell() {
    let grid = Grid::new([2, 1, 2], [0.0; 3], [0.2, 0.2, 0.8]).unwrap();
    let later = Ramp::linear(1.0, 1.0);
    let bcs = BoundaryConditions::walls()
        .with_face(
            BoxFace::ZMin,
            FaceBc::Inlet {
                velocity: 1.0,
                ramp: later,
            },
        )
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    let mut vel = FaceFields::zeros(&grid);
    vel.x.set(1, 0, 0, -3.0);
    vel.z.set(0, 0, 1, 2.0);
    let eps = CellField::from_fn(&grid, |i, _, k| if i + k == 0 { 0.5 } else { 1.0 });
    for (courant, alpha, c) in [(0.9, 1.0, 0.9), (0.9, 0.5, 0.5), (0.3, 1.0, 0.3)] {
        let params = SolaParams {
            courant,
            alpha,
            ..SolaParams::default()
        };
        let mut s = GasSolver::with_params(grid.clone(), AIR, bcs.clone(), params).unwrap();
        s.set_state(&CellField::zeros(&grid), &vel).unwrap();
        let dt = s.max_stable_dt(&eps);
        assert!(rel(dt, c / 35.0) < 1e-14, "C = {c}: dt = {dt}");
    }
    let still = GasSolver::with_params(grid.clone(), AIR, BoundaryConditions::walls(), tight());
    assert_eq!(still.unwrap().max_stable_dt(&eps), f64::INFINITY);
}

/// An inlet that is still off by the end of the steps does not count in their Courant limit,
/// and counts at full flow from its start on. The field of the test above with an inlet of
/// 8 m/s superficial on z− from t = 1 s: in cell (0, 0, 0), ε = 0.5, the inlet face carries
/// 8/0.5 = 16 m/s against the face's own 2, so Σ s/Δx = 3/0.1 + 16/0.4 = 70 with it, and
/// 3/0.1 + 2/0.4 = 35 without (cell (1, 0, 0) gives 3/0.1 + 8/0.4 = 50 with it).
#[test]
fn an_inlet_not_yet_on_does_not_limit_the_gas_step() {
    let grid = Grid::new([2, 1, 2], [0.0; 3], [0.2, 0.2, 0.8]).unwrap();
    let bcs = BoundaryConditions::walls()
        .with_face(
            BoxFace::ZMin,
            FaceBc::Inlet {
                velocity: 8.0,
                ramp: Ramp::linear(1.0, 1.0),
            },
        )
        .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
    let mut vel = FaceFields::zeros(&grid);
    vel.x.set(1, 0, 0, -3.0);
    vel.z.set(0, 0, 1, 2.0);
    let eps = CellField::from_fn(&grid, |i, _, k| if i + k == 0 { 0.5 } else { 1.0 });
    let mut s =
        GasSolver::with_params(grid.clone(), AIR, bcs.clone(), SolaParams::default()).unwrap();
    s.set_state(&CellField::zeros(&grid), &vel).unwrap();
    assert_eq!(s.first_inflow(), Some(1.0));
    let c = 0.9;
    for (until, want) in [(0.5, c / 35.0), (1.0, c / 35.0), (1.0 + 1e-9, c / 70.0)] {
        let dt = s.max_stable_dt_until(&eps, until);
        assert!(
            rel(dt, want) < 1e-14,
            "until {until}: dt = {dt}, want {want}"
        );
    }
    assert!(rel(s.max_stable_dt(&eps), c / 70.0) < 1e-14);
    // A gas at rest before its blast: no limit at all.
    let s = GasSolver::with_params(grid.clone(), AIR, bcs, SolaParams::default()).unwrap();
    assert_eq!(s.max_stable_dt_until(&eps, 0.5), f64::INFINITY);
}

/// The laboratory jet (an 8 mm tuyere blowing 1.33e-2 Nm³/s into a 0.5 × 0.05 × 0.9 m slot of
/// 10 mm cells) through a frozen bed of ε = 0.4 with an open cavity in front of the tuyere,
/// Ergun/Wen–Yu drag at D_p = 3 mm, until the flow has settled (0.02 to 0.035 s).
///
/// Returns the time-mean and standard deviation of the pressure in front of the tuyere over
/// the last 0.015 s and the mean pressure sweeps per step.
fn cavity_jet(courant: f64, overshoot: f64) -> (f64, f64, f64) {
    let n = [50, 5, 90];
    let params = SolaParams {
        courant,
        ..SolaParams::default()
    };
    let mut s = tuyere_box(n, [0.5, 0.05, 0.9], 0.008, [0.025, 0.105], params);
    let g = s.grid().clone();
    let open = |i: usize, k: usize| {
        let (x, z) = ((i as f64 + 0.5) * 0.01, (k as f64 + 0.5) * 0.01);
        z > 0.45 || (x < 0.1 && (z - 0.105).abs() < 0.05)
    };
    let eps = CellField::from_fn(&g, |i, _, k| if open(i, k) { 1.0 } else { 0.4 });
    let zero = FaceFields::zeros(&g);
    let mut k = FaceFields::zeros(&g);
    let (mut t, mut sum, mut sum2, mut span, mut sweeps, mut steps) = (0.0, 0.0, 0.0, 0.0, 0, 0);
    while t < 0.035 {
        common::frozen_bed_drag(&s, &eps, &AIR, &mut k);
        let dt = overshoot * s.max_stable_dt(&eps);
        let r = s.step(dt, t, &eps, &eps, &k, &zero).unwrap();
        assert!(r.converged, "t = {t}: {r:?}");
        t += dt;
        if t > 0.02 {
            let p = s.pressure_at([0.1, 0.025, 0.105]);
            (sum, sum2, span) = (sum + p * dt, sum2 + p * p * dt, span + dt);
            (sweeps, steps) = (sweeps + r.iterations, steps + 1);
        }
    }
    let mean = sum / span;
    let sd = (sum2 / span - mean * mean).max(0.0).sqrt();
    (mean, sd, sweeps as f64 / steps as f64)
}

/// The default Courant number of the summed bound gives the laboratory jet the same flow as a
/// third of it, and no more pressure sweeps per step; three times the bound makes it oscillate.
/// The bound is a sufficient condition: this flow still stands at twice it (it oscillated at 1.5
/// times while the jet's whole momentum went onto the first face), so the default keeps a wide
/// margin below where the scheme's stability ends.
#[test]
fn cavity_jet_is_the_same_at_the_default_courant_number() {
    let (p_ref, sd_ref, sweeps_ref) = cavity_jet(0.3, 1.0);
    let (p, sd, sweeps) = cavity_jet(SolaParams::default().courant, 1.0);
    assert!(p_ref > 5000.0, "the jet should load the bed: {p_ref} Pa");
    assert!(rel(p, p_ref) < 1e-3, "tap {p} Pa against {p_ref} Pa");
    assert!(
        (sd - sd_ref).abs() < 0.01 * p_ref,
        "sd {sd} against {sd_ref} Pa"
    );
    assert!(
        sweeps <= 1.1 * sweeps_ref,
        "{sweeps} sweeps against {sweeps_ref}"
    );
    let (p_over, sd_over, _) = cavity_jet(1.0, 3.0);
    assert!(
        sd_over > 5.0 * sd_ref.max(0.005 * p_ref),
        "beyond the bound: tap {p_over} ± {sd_over} Pa against {p_ref} ± {sd_ref} Pa"
    );
}
