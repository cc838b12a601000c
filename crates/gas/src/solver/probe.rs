//! Reading the gas field at points, boundary fluxes, and the Courant limit.

use super::*;

/// Sample positions along one axis: the first, the spacing, how many.
#[derive(Clone, Copy)]
struct Samples {
    origin: f64,
    h: f64,
    count: usize,
}

/// The two samples around `x` and the weight of the second; `x` is clamped to the samples.
fn weights(x: f64, s: Samples) -> [(usize, f64); 2] {
    if s.count == 1 {
        return [(0, 1.0), (0, 0.0)];
    }
    let r = ((x - s.origin) / s.h).clamp(0.0, (s.count - 1) as f64);
    let i0 = (r.floor() as usize).min(s.count - 2);
    let t = r - i0 as f64;
    [(i0, 1.0 - t), (i0 + 1, t)]
}

/// Trilinear interpolation of `f(i, j, k)` on the lattice `lat`, clamped at its ends.
fn trilinear(lat: [Samples; 3], x: [f64; 3], f: impl Fn(usize, usize, usize) -> f64) -> f64 {
    let w: [[(usize, f64); 2]; 3] = std::array::from_fn(|a| weights(x[a], lat[a]));
    let mut s = 0.0;
    for &(k, wk) in &w[2] {
        for &(j, wj) in &w[1] {
            for &(i, wi) in &w[0] {
                let ww = wi * wj * wk;
                if ww != 0.0 {
                    s += ww * f(i, j, k);
                }
            }
        }
    }
    s
}

impl GasSolver {
    /// Samples of quantity located at faces along `face_axis` (None: cell centres).
    fn lattice(&self, face_axis: Option<usize>) -> [Samples; 3] {
        let g = &self.grid;
        std::array::from_fn(|b| {
            if face_axis == Some(b) {
                Samples {
                    origin: g.min[b],
                    h: g.dx[b],
                    count: g.n[b] + 1,
                }
            } else {
                Samples {
                    origin: g.min[b] + 0.5 * g.dx[b],
                    h: g.dx[b],
                    count: g.n[b],
                }
            }
        })
    }

    /// Gauge pressure at `point`, Pa: trilinear interpolation of the cell-centre values,
    /// clamped to the outermost cell centres (constant within half a cell of the boundary).
    pub fn pressure_at(&self, point: [f64; 3]) -> f64 {
        trilinear(self.lattice(None), point, |i, j, k| self.p.get(i, j, k))
    }

    /// Interstitial gas velocity at `point`, m/s: each component interpolated trilinearly from
    /// its own faces (clamped at the boundary).
    pub fn velocity_at(&self, point: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|a| {
            let r = self.vel.raw(a);
            trilinear(self.lattice(Some(a)), point, |i, j, k| {
                r.at([i + 1, j + 1, k + 1])
            })
        })
    }

    /// Interstitial velocity at the centre of cell `(i, j, k)`: the mean of the two faces of each
    /// component, m/s.
    ///
    /// # Panics
    /// If the cell is outside the grid.
    pub fn velocity_at_cell_centre(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let c = [i, j, k];
        std::array::from_fn(|a| {
            let r = self.vel.raw(a);
            let p = [i + 1, j + 1, k + 1];
            assert!(c[a] < self.grid.n[a], "cell {c:?} outside the grid");
            0.5 * (r.at(p) + r.at(plus(p, a)))
        })
    }

    /// ∂p/∂x_a on face `q` (padded): the central difference inside; on an outlet face
    /// 2(p_c − p_out)/Δx from p = p_out on the face; on other boundary faces the value of the
    /// first interior face (0 with one cell across).
    fn face_gradient(&self, a: usize, mut q: [usize; 3]) -> f64 {
        let n = self.grid.n[a];
        let inv = 1.0 / self.grid.dx[a];
        let p = &self.p.raw;
        let side = if q[a] == 1 {
            Some(0)
        } else if q[a] == n + 1 {
            Some(1)
        } else {
            None
        };
        if let Some(side) = side {
            if let FaceBc::Outlet { pressure } = self.bcs.faces[2 * a + side] {
                return if side == 0 {
                    2.0 * (p.at(q) - pressure) * inv
                } else {
                    2.0 * (pressure - p.at(minus(q, a))) * inv
                };
            }
            if n < 2 {
                return 0.0;
            }
            q[a] = if side == 0 { 2 } else { n };
        }
        (p.at(q) - p.at(minus(q, a))) * inv
    }

    /// ∇p at `point`, Pa/m, for the pressure force −V_p∇p on a particle. Each component is the
    /// face difference of p interpolated trilinearly over its faces (see the crate docs for the
    /// boundary values).
    pub fn pressure_gradient_at(&self, point: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|a| {
            trilinear(self.lattice(Some(a)), point, |i, j, k| {
                self.face_gradient(a, [i + 1, j + 1, k + 1])
            })
        })
    }

    /// ∂p/∂x_a on every face normal to a, Pa/m, into `out` (the face values that
    /// [`pressure_gradient_at`](Self::pressure_gradient_at) interpolates; the boundary faces as
    /// described there). The coupler spreads these over the particles, as −V_p∇p.
    ///
    /// # Panics
    /// If `out` is for another grid.
    pub fn pressure_gradient_faces_into(&self, out: &mut FaceFields) {
        assert_eq!(out.grid_cells(), self.grid.n, "out is for another grid");
        for a in 0..3 {
            let f = out.raw_mut(a);
            let s: [usize; 3] = std::array::from_fn(|b| self.grid.n[b] + usize::from(b == a));
            for k in 1..=s[2] {
                for j in 1..=s[1] {
                    for i in 1..=s[0] {
                        let g = self.face_gradient(a, [i, j, k]);
                        f.set([i, j, k], g);
                    }
                }
            }
        }
    }

    /// Gauge pressure in the cell in front of tuyere `index` (the cell adjacent to the face at the
    /// opening's centre), Pa: the p of the blast energy e_b = (½ρ_g u_g² + p)·V_b (paper eq. 18).
    /// `None` if there is no such tuyere.
    pub fn tuyere_inlet_pressure(&self, index: usize) -> Option<f64> {
        self.tuyeres
            .get(index)
            .map(|t| self.p.get(t.front[0], t.front[1], t.front[2]))
    }

    /// Volume flow out of the domain through `face`, m³/s (negative for inflow): Σ ε_f u_f A_f,
    /// with the ε of the last step.
    pub fn boundary_volume_flux(&self, face: BoxFace) -> f64 {
        let n = self.grid.n;
        let a = face.axis();
        let (b, c) = other_axes(a);
        let (u, e) = (self.vel.raw(a), self.w.efn.raw(a));
        let mut sum = 0.0;
        for jc in 1..=n[c] {
            for jb in 1..=n[b] {
                let mut p = [0; 3];
                p[a] = if face.is_max() { n[a] + 1 } else { 1 };
                p[b] = jb;
                p[c] = jc;
                let i = u.idx(p);
                sum += e.data[i] * u.data[i];
            }
        }
        -face.inward_sign() * sum * self.grid.face_area(a)
    }

    /// The first time any uniform inlet or tuyere blows, s; `None` if none ever does.
    pub fn first_inflow(&self) -> Option<f64> {
        let inlets = self.bcs.faces.iter().filter_map(|f| match f {
            FaceBc::Inlet { ramp, .. } => Some(ramp),
            _ => None,
        });
        (inlets.chain(self.tuyeres.iter().map(|t| &t.ramp)))
            .filter_map(|r| r.first_on())
            .reduce(f64::min)
    }

    /// The largest stable gas step for the next step, s: C / max_c Σ_a s_a,c/Δx_a with
    /// C = min(courant, α), where s_a,c is the larger |u_a| of cell c's two a-faces. Inlet and
    /// tuyere faces count at full blast with the void fraction `eps` of that step. Infinite when
    /// nothing moves or will move.
    ///
    /// This is the stability bound of the three-dimensional donor-cell upwind scheme,
    /// Σ_a |u_a|Δt/Δx_a ≤ 1 (LeVeque, *Finite Volume Methods for Hyperbolic Problems*, 2002,
    /// ch. 20), applied cell by cell. A per-axis limit C'·Δx_a/max|u_a| has to take C' = C/3 to be
    /// as safe for diagonal flow; a jet along one axis gets three times its step here.
    ///
    /// # Panics
    /// If `eps` is for another grid.
    pub fn max_stable_dt(&self, eps: &CellField) -> f64 {
        self.max_stable_dt_until(eps, f64::INFINITY)
    }

    /// [`max_stable_dt`](Self::max_stable_dt) for steps that end by `until`: an inlet or tuyere
    /// that is still off at `until` (its flow's [`first_on`](crate::Ramp::first_on) is at or
    /// after it) blows nothing within them and does not count. Before the blast, the gas then
    /// steps at the pace of its own motion (the fill's displacement flow), not the jet's.
    ///
    /// # Panics
    /// If `eps` is for another grid.
    pub fn max_stable_dt_until(&self, eps: &CellField, until: f64) -> f64 {
        assert_eq!(eps.grid_cells(), self.grid.n, "eps is for another grid");
        let blowing = self.first_inflow().is_some_and(|t| t < until);
        let n = self.grid.n;
        let inv_dx: [f64; 3] = std::array::from_fn(|a| 1.0 / self.grid.dx[a]);
        let raws = self.vel.raws();
        // Full-blast interstitial speed through the boundary face of `cell` on `face`.
        let inflow = |face: BoxFace, cell: [usize; 3]| {
            let (b, c) = other_axes(face.axis());
            let q = self.full_inflow[face.index()][cell[b] + n[b] * cell[c]];
            if blowing && q > 0.0 {
                q / eps.get(cell[0], cell[1], cell[2])
            } else {
                0.0
            }
        };
        let plane_rate = |k: usize| {
            let mut worst = 0.0_f64;
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let cell = [i, j, k];
                    let mut rate = 0.0;
                    for (a, u) in raws.iter().enumerate() {
                        let lo = u.idx([i + 1, j + 1, k + 1]);
                        let mut s = u.data[lo].abs().max(u.data[lo + u.st[a]].abs());
                        if cell[a] == 0 {
                            s = s.max(inflow(BoxFace::ALL[2 * a], cell));
                        }
                        if cell[a] + 1 == n[a] {
                            s = s.max(inflow(BoxFace::ALL[2 * a + 1], cell));
                        }
                        rate += s * inv_dx[a];
                    }
                    worst = worst.max(rate);
                }
            }
            worst
        };
        let worst = if self.parallel() {
            (0..n[2])
                .into_par_iter()
                .with_min_len(super::PLANES_PER_TASK)
                .map(plane_rate)
                .reduce(|| 0.0, f64::max)
        } else {
            (0..n[2]).map(plane_rate).fold(0.0, f64::max)
        };
        if worst > 0.0 {
            self.params.courant.min(self.params.alpha) / worst
        } else {
            f64::INFINITY
        }
    }
}
