//! The explicit momentum predictor of one axis: donor-cell advection, the old pressure gradient
//! and the semi-implicit drag, row by row.

use super::*;

/// Everything the momentum predictor of one axis reads.
pub(super) struct Predictor<'a> {
    pub(super) a: usize,
    pub(super) old: [&'a Raw; 3],
    pub(super) flux: [&'a Raw; 3],
    pub(super) efo: &'a Raw,
    pub(super) efn: &'a Raw,
    pub(super) p: &'a Raw,
    pub(super) k: &'a Raw,
    pub(super) vs: &'a Raw,
    pub(super) dt: f64,
    pub(super) rho: f64,
    pub(super) alpha: f64,
    pub(super) inv_dx: [f64; 3],
}

impl Predictor<'_> {
    /// Flux of a-momentum along a through the centre of cell `c` (per unit area, per ρ_g).
    #[inline]
    pub(super) fn axial(&self, c: [usize; 3]) -> f64 {
        let a = self.a;
        let (f, u) = (self.flux[a], self.old[a]);
        let i = f.idx(c);
        let s = f.st[a];
        let m = 0.5 * (f.data[i] + f.data[i + s]);
        donor(m, u.data[i], u.data[i + s], self.alpha)
    }

    /// The predicted velocity (crate docs, "momentum predictor") on the faces `i0..=i1` of the
    /// x-row (j, k), into `out[i]`. The advection is the donor-cell ∇·(εu u_a): the axial fluxes
    /// through the cells above and below the face ([`Predictor::axial`]), and per transverse axis
    /// b the fluxes through the edges above and below it. Each array is sliced once per row at
    /// the offsets the stencil reads, so that the loop indexes by i alone.
    pub(super) fn predict_row(
        &self,
        j: usize,
        k: usize,
        (i0, i1): (usize, usize),
        out: &mut [f64],
    ) {
        let a = self.a;
        let len = i1 + 1;
        fn row(d: &[f64], from: usize, len: usize) -> &[f64] {
            &d[from..from + len]
        }
        let (ua, al) = (self.old[a], self.alpha);
        let (sa, u) = (ua.st, &ua.data);
        let base = ua.idx([0, j, k]);
        let s = sa[a];
        let (u0, u_up, u_dn) = (
            row(u, base, len),
            row(u, base + s, len),
            row(u, base - s, len),
        );
        let fa = &self.flux[a].data;
        let (f0, f_up, f_dn) = (
            row(fa, base, len),
            row(fa, base + s, len),
            row(fa, base - s, len),
        );
        let (efo, efn) = (
            row(&self.efo.data, base, len),
            row(&self.efn.data, base, len),
        );
        let (kf, vs) = (row(&self.k.data, base, len), row(&self.vs.data, base, len));
        let pc = self.p.idx([0, j, k]);
        let (p0, p_dn) = (
            row(&self.p.data, pc, len),
            row(&self.p.data, pc - self.p.st[a], len),
        );
        // Per transverse axis b: the b-faces beside the edges above (at the face's position +
        // e_b) and below (at its position), and u beyond those edges.
        let across = other_axes(a);
        let edges = [across.0, across.1].map(|b| {
            let fb = self.flux[b];
            let sb = fb.st;
            let dn = fb.idx([0, j, k]);
            let up = dn + sb[b];
            let t = sa[b];
            let d = &fb.data;
            (
                [
                    row(d, up - sb[a], len),
                    row(d, up, len),
                    row(d, dn - sb[a], len),
                    row(d, dn, len),
                ],
                [row(u, base + t, len), row(u, base - t, len)],
                self.inv_dx[b],
            )
        });
        for i in i0..=i1 {
            let hi = donor(0.5 * (f0[i] + f_up[i]), u0[i], u_up[i], al);
            let lo = donor(0.5 * (f_dn[i] + f0[i]), u_dn[i], u0[i], al);
            let mut adv = (hi - lo) * self.inv_dx[a];
            for ([fu_a, fu, fd_a, fd], [u_b_up, u_b_dn], inv) in &edges {
                let m_up = 0.5 * (fu_a[i] + fu[i]);
                let m_dn = 0.5 * (fd_a[i] + fd[i]);
                let g_up = donor(m_up, u0[i], u_b_up[i], al);
                let g_dn = donor(m_dn, u_b_dn[i], u0[i], al);
                adv += (g_up - g_dn) * inv;
            }
            let grad = (p0[i] - p_dn[i]) * self.inv_dx[a];
            let inertia = (efo[i] * u0[i] - self.dt * adv) / efn[i];
            out[i] = (inertia - self.dt * grad / self.rho + self.dt * kf[i] * vs[i])
                / (1.0 + self.dt * kf[i]);
        }
    }
}
