//! One exchange's two halves: the particles spread over the grid (ε, the drag coefficients, the
//! rate K and solid velocity of each face), and the gas forces set back on the particles; and the
//! particles the sources take out or put in between two exchanges.

use super::*;

impl Coupling {
    /// Takes the particles a sink has just removed and a feed has just added (centre, radius)
    /// out of and into the last exchange's ε as well, so that the gas sees them as converted in
    /// place, not as solid that moved: ∂ε/∂t over the next exchange carries the bed's motion
    /// alone. Otherwise a removal is a sink of gas volume in its cells (a 40 mm particle in a
    /// 1.3 L cell changes ε by 0.025 within one exchange of a few hundred microseconds), which
    /// the incompressible gas answers with a pressure pulse through the bed. Coke burns into
    /// gas, so no gas flows in to fill its place. The same footprint, smoothing and clamp as
    /// the exchange's own ε.
    pub fn convert_solids(&mut self, removed: &[Sphere], added: &[Sphere]) {
        if removed.is_empty() && added.is_empty() {
            return;
        }
        let grid = self.gas.grid().clone();
        let rmax = (removed.iter().chain(added)).fold(0.0_f64, |m, &(_, r)| m.max(r));
        let mut foot = Footprint::default();
        foot.place(&grid, rmax);
        let delta = &mut self.converted;
        delta.clear();
        delta.resize(grid.num_cells(), 0.0);
        for (list, sign) in [(removed, -1.0), (added, 1.0)] {
            for &(x, r) in list {
                foot.for_each_cell_of(x, r, sign * sphere_volume(r), |c, w| delta[c] += w);
            }
        }
        smooth(
            delta,
            grid.n,
            &grid,
            self.params.smoothing,
            &mut self.smooth_work,
        );
        let (vc, scratch) = (grid.cell_volume(), &mut self.sums.scratch);
        self.eps_old.copy_to_slice(scratch);
        for (e, d) in scratch.iter_mut().zip(delta.iter()) {
            *e = (*e - d / vc).clamp(self.params.min_voidage, 1.0);
        }
        self.eps_old.copy_from_slice(scratch);
    }

    /// Steps 2–3: ε (into `eps_new`), then K_f and v_s,f from the particles as they are now and
    /// the gas velocity of the last step.
    pub(super) fn sample_particles(&mut self, p: &Particles) {
        self.spread(p);
        self.resolve_void_fraction();
        self.superficial_flux();
        self.cell_drag();
        self.face_coefficients();
    }

    /// Each particle's volume and momentum spread over the cells its footprint covers.
    fn spread(&mut self, p: &Particles) {
        let grid = self.gas.grid().clone();
        let n = grid.n;
        self.foot.compute(&grid, p);
        let sums = &mut self.sums;
        let foot = &self.foot;
        let [mx, my, mz] = &mut sums.momentum;
        // Each particle once, with the particles of every `span`-th starting layer in parallel:
        // their footprints cover disjoint runs of `span` layers, so each cell has one writer at
        // a time, and it takes its particles in a fixed order (by starting layer in phase order,
        // then by slot), whatever the thread count.
        let layer = n[0] * n[1];
        for x in [&mut sums.solid, &mut *mx, &mut *my, &mut *mz] {
            x.fill(0.0);
        }
        let run = foot.span * layer;
        for phase in 0..foot.span.min(n[2]) {
            let from = phase * layer;
            (
                sums.solid[from..].par_chunks_mut(run),
                mx[from..].par_chunks_mut(run),
                my[from..].par_chunks_mut(run),
                mz[from..].par_chunks_mut(run),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(m, (solid, mx, my, mz))| {
                    let kz = phase + m * foot.span;
                    let base = kz * layer;
                    for &i in foot.starting_in_layer(kz) {
                        let i = i as usize;
                        let (v, vol) = (p.vel[i], sphere_volume(p.radius[i]));
                        foot.for_each_cell(p, i, vol, |c, w| {
                            let c = c - base;
                            solid[c] += w;
                            mx[c] += w * v.x;
                            my[c] += w * v.y;
                            mz[c] += w * v.z;
                        });
                    }
                });
        }
    }

    /// ε from the (optionally smoothed) solid volume, clamped, into `eps_new` and the scratch
    /// the drag reads it from.
    fn resolve_void_fraction(&mut self) {
        let grid = self.gas.grid().clone();
        let (n, sums) = (grid.n, &mut self.sums);
        let vc = grid.cell_volume();
        sums.scratch.copy_from_slice(&sums.solid);
        let sigma = self.params.smoothing;
        smooth(&mut sums.scratch, n, &grid, sigma, &mut self.smooth_work);
        for (x, fixed) in sums.scratch.iter_mut().zip(&self.fixed) {
            *x = (1.0 - (*x + fixed) / vc).clamp(self.params.min_voidage, 1.0);
        }
        self.eps_new.copy_from_slice(&sums.scratch);
    }

    /// The superficial velocity ε_f u_f of the last gas step on every face, with the face ε it
    /// had.
    fn superficial_flux(&mut self) {
        let n = self.gas.grid().n;
        let fs: [[usize; 3]; 3] = std::array::from_fn(|a| face_shape(n, a));
        for a in 0..3 {
            self.gas
                .velocity()
                .copy_to_face_slice(a, &mut self.u_face[a]);
        }
        // z-planes in parallel, here and in the next two steps: every entry has one writer, so
        // any thread count agrees.
        for (a, s) in fs.into_iter().enumerate() {
            let (eps_old, u) = (&self.eps_old, &self.u_face[a]);
            let plane = s[0] * s[1];
            self.flux_face[a]
                .par_chunks_mut(plane)
                .enumerate()
                .for_each(|(k, out)| {
                    for j in 0..s[1] {
                        for i in 0..s[0] {
                            let f = i + s[0] * j;
                            out[f] = face_mean(eps_old, n, a, [i, j, k]) * u[plane * k + f];
                        }
                    }
                });
        }
    }

    /// Per cell: the slip of the gas through it (the superficial flux over ε_c, minus the mean
    /// solid velocity), Re_c and B_c.
    fn cell_drag(&mut self) {
        let n = self.gas.grid().n;
        let layer = n[0] * n[1];
        let fs: [[usize; 3]; 3] = std::array::from_fn(|a| face_shape(n, a));
        let props = *self.gas.props();
        let (d_p, closure) = (self.params.drag_diameter, self.params.drag);
        let sums = &self.sums;
        let eps: &[f64] = &sums.scratch;
        let (flux, solid, fixed, momentum) =
            (&self.flux_face, &sums.solid, &self.fixed, &sums.momentum);
        self.cell_b
            .par_chunks_mut(layer)
            .enumerate()
            .for_each(|(k, out)| {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let c = flat(n, i, j, k);
                        let (e, solid) = (eps[c], solid[c] + fixed[c]);
                        // No solid, no drag: B_c only ever multiplies the solid of its cell.
                        if solid == 0.0 {
                            out[i + n[0] * j] = 0.0;
                            continue;
                        }
                        let mut slip2 = 0.0;
                        for a in 0..3 {
                            let mut hi = [i, j, k];
                            hi[a] += 1;
                            let superficial = 0.5
                                * (flux[a][flat(fs[a], i, j, k)]
                                    + flux[a][flat(fs[a], hi[0], hi[1], hi[2])]);
                            let vs = momentum[a][c] / solid;
                            slip2 += (superficial / e - vs).powi(2);
                        }
                        let re = drag::reynolds(e, slip2.sqrt(), &props, d_p);
                        out[i + n[0] * j] =
                            drag::particle_coefficient(closure, e, re, &props, d_p, 1.0);
                    }
                }
            });
    }

    /// Per face: C_f, W_f, then K_f and v_s,f for the solver, with the new ε.
    fn face_coefficients(&mut self) {
        let grid = self.gas.grid().clone();
        let n = grid.n;
        let fs: [[usize; 3]; 3] = std::array::from_fn(|a| face_shape(n, a));
        let props = *self.gas.props();
        let vc = grid.cell_volume();
        let sums = &self.sums;
        let eps: &[f64] = &sums.scratch;
        let (solid, fixed, momentum) = (&sums.solid, &self.fixed, &sums.momentum);
        let cell_b = &self.cell_b;
        for a in 0..3 {
            let s = fs[a];
            let plane = s[0] * s[1];
            (
                self.face.c[a].par_chunks_mut(plane),
                self.face.w[a].par_chunks_mut(plane),
                self.face.c_fixed[a].par_chunks_mut(plane),
                self.face.k[a].par_chunks_mut(plane),
                self.face.vs[a].par_chunks_mut(plane),
                self.face.cv[a].par_chunks_mut(plane),
                self.face.eps[a].par_chunks_mut(plane),
            )
                .into_par_iter()
                .enumerate()
                .for_each(
                    |(k, (c_out, w_out, fix_out, k_out, vs_out, cv_out, e_out))| {
                        for j in 0..s[1] {
                            for i in 0..s[0] {
                                let f = i + s[0] * j;
                                let q = [i, j, k];
                                let left = (q[a] > 0).then(|| {
                                    let mut l = q;
                                    l[a] -= 1;
                                    flat(n, l[0], l[1], l[2])
                                });
                                let right = (q[a] < n[a]).then(|| flat(n, i, j, k));
                                // ε_f as the solver takes it, and the face's control volume in the box.
                                let (eps_f, cv) = match (left, right) {
                                    (Some(l), Some(r)) => (0.5 * (eps[l] + eps[r]), vc),
                                    (Some(c), None) | (None, Some(c)) => (eps[c], 0.5 * vc),
                                    (None, None) => {
                                        unreachable!("every face has a cell on one side")
                                    }
                                };
                                let (mut cf, mut wf, mut c_fix) = (0.0, 0.0, 0.0);
                                for c in [left, right].into_iter().flatten() {
                                    let b = cell_b[c];
                                    cf += 0.5 * eps_f * b * (solid[c] + fixed[c]) / eps[c];
                                    c_fix += 0.5 * eps_f * b * fixed[c] / eps[c];
                                    wf += 0.5 * b * momentum[a][c];
                                }
                                c_out[f] = cf;
                                w_out[f] = wf;
                                fix_out[f] = c_fix;
                                k_out[f] = cf / (props.density * eps_f * cv);
                                vs_out[f] = if cf > 0.0 { wf / cf } else { 0.0 };
                                cv_out[f] = cv;
                                e_out[f] = eps_f;
                            }
                        }
                    },
                );
            self.drag_k.set_axis_from_slice(a, &self.face.k[a]);
            self.solid_vel.set_axis_from_slice(a, &self.face.vs[a]);
        }
    }

    /// Step 5: per-cell force coefficients from the gas field, then each particle's force.
    pub(super) fn update_forces(&mut self, system: &mut System) {
        let grid = self.gas.grid();
        let n = grid.n;
        self.gas.pressure_gradient_faces_into(&mut self.grad);
        for a in 0..3 {
            self.gas
                .velocity()
                .copy_to_face_slice(a, &mut self.u_face[a]);
            self.grad.copy_to_face_slice(a, &mut self.g_face[a]);
            self.inflow_gradients(a);
            let s = face_shape(n, a);
            let (u, g, e) = (&self.u_face[a], &self.g_face[a], &self.face.eps[a]);
            let (cell_b, eps_old) = (&self.cell_b, &self.eps_old);
            let layer = n[0] * n[1];
            (
                self.cell_bu[a].par_chunks_mut(layer),
                self.cell_dp[a].par_chunks_mut(layer),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(k, (bu, dp))| {
                    for j in 0..n[1] {
                        for i in 0..n[0] {
                            let c = flat(n, i, j, k);
                            let lo = flat(s, i, j, k);
                            let mut h = [i, j, k];
                            h[a] += 1;
                            let hi = flat(s, h[0], h[1], h[2]);
                            let to_cell = cell_b[c] / eps_old.get(i, j, k);
                            bu[i + n[0] * j] = 0.5 * to_cell * (e[lo] * u[lo] + e[hi] * u[hi]);
                            dp[i + n[0] * j] = 0.5 * (g[lo] + g[hi]);
                        }
                    }
                });
        }
        let p = &system.particles;
        let buoyancy = -self.gas.props().density * self.params.gravity;
        self.forces.resize(p.len(), DVec3::ZERO);
        let (foot, bu, b, dp) = (&self.foot, &self.cell_bu, &self.cell_b, &self.cell_dp);
        // Per chunk: the drag and the pressure-plus-buoyancy parts of the forces, summed in chunk
        // order afterwards (so in the same order for any thread count).
        self.chunk_sums
            .resize(p.len().div_ceil(CHUNK), (DVec3::ZERO, DVec3::ZERO));
        self.forces
            .par_chunks_mut(CHUNK)
            .zip(self.chunk_sums.par_iter_mut())
            .enumerate()
            .for_each(|(c, (fs, acc))| {
                *acc = (DVec3::ZERO, DVec3::ZERO);
                for (k, f) in fs.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let (v, vol) = (p.vel[i], sphere_volume(p.radius[i]));
                    let mut drag = DVec3::ZERO;
                    let mut pressure = vol * buoyancy;
                    foot.for_each_cell(p, i, vol, |cell, w| {
                        for a in 0..3 {
                            drag[a] += w * (bu[a][cell] - b[cell] * v[a]);
                            pressure[a] -= w * dp[a][cell];
                        }
                    });
                    *f = drag + pressure;
                    acc.0 += drag;
                    acc.1 += pressure;
                }
            });
        let (drag, pressure) = self
            .chunk_sums
            .iter()
            .fold((DVec3::ZERO, DVec3::ZERO), |a, b| (a.0 + b.0, a.1 + b.1));
        system.set_external_forces(&self.forces);
        self.exchange = self.exchange_balance(drag, pressure);
    }
}
