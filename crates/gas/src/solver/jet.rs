//! The tuyere jet where it is narrower than the grid.
//!
//! A jet of diameter D_T issuing into cells wider than itself carries the momentum flux
//! ρ_g u_g² A_T, while the cell-mean flow through the same face carries only ρ_g u_f² A_f with
//! u_f = V_act/A_f. A free jet keeps its momentum flux but shares it with the gas it entrains,
//! and that gas is what the grid resolves. So the grid is given the jet's momentum at the rate
//! the jet entrains, along the axis, until the jet meets the packed bed. Putting it all on the
//! first face instead makes the mouth cell a pressure sink that draws gas and bed in from beside
//! the jet.
//! Resolving the opening is no cure here: cells a few times smaller than the tuyere would be
//! smaller than the particles, below the scale at which the void fraction and drag of an
//! unresolved CFD-DEM mean anything.

use super::*;

/// Entrainment of a round free jet into gas of its own density (Ricou & Spalding, J. Fluid Mech.
/// 11, 21–32, 1961): the jet's mass flux is ṁ(x) = 0.32 ṁ₀ x/D at x nozzle diameters from the
/// nozzle, and ṁ₀ nearer than x = D/0.32 (the potential core).
pub(super) const ENTRAINMENT: f64 = 0.32;

impl TuyereSetup {
    /// Nozzle diameter D_T = √(4A_T/π), m.
    fn diameter(&self) -> f64 {
        (4.0 * self.flow.area / std::f64::consts::PI).sqrt()
    }

    /// The share of the jet's momentum still carried by its own gas at distance `x` from the
    /// nozzle, φ(x) = ṁ₀/ṁ(x) = min(1, D_T/(0.32x)) ([`ENTRAINMENT`]): the jet shares its
    /// momentum flux with the gas it entrains, and the grid resolves the entrained gas. The rest,
    /// 1 − φ, has passed to the grid's flow.
    pub(super) fn subgrid_share(&self, x: f64) -> f64 {
        (self.diameter() / (ENTRAINMENT * x)).min(1.0)
    }
}

/// Void fraction below which a cell is packed bed, where there is no free jet: what is left of
/// the jet's momentum goes into the grid on the face before it (and through the drag into the
/// bed). The cavity's own default threshold.
pub(super) const JET_VOIDAGE: f64 = 0.6;

impl GasSolver {
    /// Tuyere momentum (crate docs, "tuyere"). In front of each open face cell the advective flux
    /// through the inlet cell's centre becomes the jets' J = Σ s²u_g²A_T·a_f/A_f, which puts
    /// their momentum into the grid exactly. Through each following centre along the axis the
    /// flux is the blend φ(x)·J + (1 − φ(x))·F_grid ([`TuyereSetup::subgrid_share`]), so the jet
    /// hands its momentum to the grid where it entrains, not all on the first face. The blend only
    /// moves momentum between interior faces.
    pub(super) fn inject_tuyere_momentum(
        &mut self,
        dt: f64,
        t_new: f64,
        eps: &CellField,
        drag_k: &FaceFields,
        solid_vel: &FaceFields,
    ) {
        let n = self.grid.n;
        for face in BoxFace::ALL {
            let a = face.axis();
            let (b, c) = other_axes(a);
            let area = self.grid.face_area(a);
            // Per face cell: J, the largest part of it from one tuyere, and that tuyere.
            let mut values = std::mem::take(&mut self.w.face_values);
            values.clear();
            values.resize(3 * n[b] * n[c], 0.0);
            let (jet, rest) = values.split_at_mut(n[b] * n[c]);
            let (best, owner) = rest.split_at_mut(n[b] * n[c]);
            let mut any = false;
            for (index, ty) in self.tuyeres.iter().enumerate() {
                let s = ty.ramp.factor(t_new);
                if ty.face != face || s == 0.0 {
                    continue;
                }
                let m = ty.flow.velocity * ty.flow.velocity * ty.flow.area * s * s / area;
                for &(jb, jc, share) in &ty.open {
                    let q = jb + n[b] * jc;
                    if m * share > best[q] {
                        (best[q], owner[q]) = (m * share, index as f64);
                    }
                    jet[q] += m * share;
                    any = true;
                }
            }
            if !any {
                self.w.face_values = values;
                continue;
            }
            let mut corr = std::mem::take(&mut self.w.corrections);
            corr.clear();
            {
                let pred = self.predictor(a, dt, drag_k, solid_vel);
                let sign = face.inward_sign();
                // Velocity change of face `f` for a flux change `delta` at the centre behind it
                // (`ahead`: the face lies downstream of that centre).
                let push = |f: [usize; 3], delta: f64, ahead: bool| {
                    let i = pred.old[a].idx(f);
                    let du = dt * delta * pred.inv_dx[a]
                        / (pred.efn.data[i] * (1.0 + dt * pred.k.data[i]));
                    (i, if ahead { sign * du } else { -sign * du })
                };
                for jc in 0..n[c] {
                    for jb in 0..n[b] {
                        let q = jb + n[b] * jc;
                        if jet[q] == 0.0 {
                            continue;
                        }
                        let ty = &self.tuyeres[owner[q] as usize];
                        let mut cell = [0; 3];
                        cell[b] = jb + 1;
                        cell[c] = jc + 1;
                        // Centres from the face whose downstream face is interior, while the
                        // jet is in open cells.
                        for k in 0..n[a].saturating_sub(1) {
                            cell[a] = if face.is_max() { n[a] - k } else { k + 1 };
                            let mut next = cell;
                            next[a] += 1;
                            let (up, down) = if face.is_max() {
                                (next, cell)
                            } else {
                                (cell, next)
                            };
                            let phi = if k == 0 {
                                1.0
                            } else if eps.raw.data[eps.raw.idx(cell)] < JET_VOIDAGE {
                                0.0
                            } else {
                                ty.subgrid_share((k as f64 + 0.5) * self.grid.dx[a])
                            };
                            if phi == 0.0 {
                                break;
                            }
                            let delta = phi * (jet[q] - pred.axial(cell));
                            if k > 0 {
                                corr.push(push(up, delta, false));
                            }
                            corr.push(push(down, delta, true));
                        }
                    }
                }
            }
            let u = self.vel.raw_mut(a);
            for &(i, du) in &corr {
                u.data[i] += du;
            }
            self.w.face_values = values;
            self.w.corrections = corr;
        }
    }
}
