//! Shared by the gas tests that blow through a frozen bed.

use gas::{drag, CellField, FaceField, FaceFields, GasProps, GasSolver};

/// The drag rate K on every face of a frozen bed of void fraction `eps`, at the solver's current
/// velocities: Ergun/Wen–Yu (paper eq. 4) at D_p = 3 mm from the mean ε of the two cells beside
/// the face (the one cell at a boundary), and none in open gas (ε = 1).
pub fn frozen_bed_drag(s: &GasSolver, eps: &CellField, air: &GasProps, k: &mut FaceFields) {
    let n = s.grid().n;
    let face_k = |a: usize, c: [usize; 3], u: f64| {
        let mut lo = c;
        lo[a] = lo[a].saturating_sub(1);
        let hi: [usize; 3] = std::array::from_fn(|b| c[b].min(n[b] - 1));
        let e = 0.5 * (eps.get(lo[0], lo[1], lo[2]) + eps.get(hi[0], hi[1], hi[2]));
        if e == 1.0 {
            0.0
        } else {
            drag::fp(
                drag::Closure::Switch,
                e,
                drag::reynolds(e, u, air, 0.003),
                air,
                0.003,
            )
        }
    };
    let g = s.grid();
    k.x = FaceField::from_fn(g, |i, j, l| face_k(0, [i, j, l], s.u().get(i, j, l)));
    k.y = FaceField::from_fn(g, |i, j, l| face_k(1, [i, j, l], s.v().get(i, j, l)));
    k.z = FaceField::from_fn(g, |i, j, l| face_k(2, [i, j, l], s.w().get(i, j, l)));
}
