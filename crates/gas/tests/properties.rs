//! Property tests: mass conservation for arbitrary void-fraction fields and changes.

use gas::{BoundaryConditions, BoxFace, CellField, FaceBc, FaceFields, GasProps, GasSolver, Grid};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any ε field, any change of it over the step, any drag: the gas leaving through the outlet
    /// is −Σ_c (ε_cⁿ⁺¹ − ε_cⁿ)V_c/Δt plus what the inlet brings, to the solver's bound
    /// (threshold × box volume), and the iteration converges.
    #[test]
    fn outflow_balances_storage_and_inflow(
        old in proptest::collection::vec(0.3f64..1.0, 60),
        change in proptest::collection::vec(-0.02f64..0.02, 60),
        k in 0.0f64..5000.0,
        inflow in 0.0f64..2.0,
    ) {
        let grid = Grid::new([5, 2, 6], [0.0; 3], [0.1, 0.04, 0.12]).unwrap();
        let bcs = BoundaryConditions::walls()
            .with_face(BoxFace::XMin, FaceBc::Inlet { velocity: inflow, ramp: Default::default() })
            .with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
        let mut s = GasSolver::new(grid.clone(), GasProps::AIR_20C, bcs).unwrap();
        let at = |i: usize, j: usize, l: usize| i + 5 * (j + 2 * l);
        let eo = CellField::from_fn(&grid, |i, j, l| old[at(i, j, l)]);
        let en = CellField::from_fn(&grid, |i, j, l| {
            (old[at(i, j, l)] + change[at(i, j, l)]).clamp(0.3, 1.0)
        });
        let dt = 1e-3;
        let drag = FaceFields::filled(&grid, k);
        let zero = FaceFields::zeros(&grid);
        let r = s.step(dt, 0.0, &en, &eo, &drag, &zero).unwrap();
        prop_assert!(r.converged, "{:?}", r);
        let storage: f64 = en.values().zip(eo.values()).map(|(a, b)| a - b).sum::<f64>()
            * grid.cell_volume() / dt;
        let q_in = inflow * 0.04 * 0.12;
        let out = s.boundary_volume_flux(BoxFace::ZMax);
        let bound = r.threshold * 0.1 * 0.04 * 0.12 + 1e-15;
        prop_assert!((out - (q_in - storage)).abs() <= bound,
            "out {} expected {} bound {}", out, q_in - storage, bound);
    }
}
