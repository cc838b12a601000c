//! The red-black pressure sweep: the cells of one colour share no face, so each colour runs
//! plane by plane in parallel with the same arithmetic as in sequence.

use super::*;

/// Everything a pressure sweep reads besides the velocities.
///
/// A red-black sweep visits the cells of one colour, then the other. Cells of one colour share no
/// face, so within a colour the order of the cells does not matter, and each face is read and
/// corrected by exactly one cell of the colour. The sweep runs z-plane by z-plane
/// ([`Sweep::plane_pass`]): D, δp, p, u and v in the plane's own slices, and the w faces below and
/// above each cell in the shared w field ([`SharedFaces`]). The sequential and the parallel path
/// run this same function on the same values, so they agree bit for bit.
pub(super) struct Sweep<'a> {
    pub(super) n: [usize; 3],
    pub(super) deps: &'a [f64],
    pub(super) inv: &'a [f64],
    pub(super) coef: [&'a [f64]; 3],
    /// Strides of the cell arrays.
    pub(super) cst: [usize; 3],
    /// Strides of the face arrays, per axis.
    pub(super) fst: [[usize; 3]; 3],
    pub(super) inv_dx: [f64; 3],
}

/// The w faces, written by the plane tasks of one colour at once. A w face lies between the cells
/// below and above it, which have opposite colours: in a colour pass one cell alone reads and
/// corrects it, so no two tasks touch the same face. Relaxed atomics make that a matter of
/// correct numbers, not of memory safety; on x86-64 they are plain loads and stores.
struct SharedFaces<'a>(&'a [AtomicU64]);

impl<'a> SharedFaces<'a> {
    fn new(w: &'a mut [f64]) -> Self {
        const {
            assert!(std::mem::size_of::<f64>() == std::mem::size_of::<AtomicU64>());
            assert!(std::mem::align_of::<f64>() == std::mem::align_of::<AtomicU64>());
        }
        // SAFETY: same size and alignment (checked above), every bit pattern is valid for both,
        // and the exclusive borrow of `w` is held for the lifetime of the atomic view.
        SharedFaces(unsafe { &*(w as *mut [f64] as *const [AtomicU64]) })
    }

    /// The `len` faces from `from`.
    #[inline]
    fn row(&self, from: usize, len: usize) -> &'a [AtomicU64] {
        &self.0[from..from + len]
    }
}

#[inline]
fn load(w: &AtomicU64) -> f64 {
    f64::from_bits(w.load(Ordering::Relaxed))
}

#[inline]
fn add(w: &AtomicU64, x: f64) {
    w.store((load(w) + x).to_bits(), Ordering::Relaxed);
}

impl Sweep<'_> {
    /// First padded i of colour `colour` in row (j, k): (i + j + k) mod 2 = colour.
    #[inline]
    fn first_i(j: usize, k: usize, colour: usize) -> usize {
        1 + ((1 + j + k + colour) & 1)
    }

    /// The cells of `colour` in plane `k`: D = (εⁿ⁺¹ − εⁿ)/Δt + Σ_a (ε_f u_f|₊ − ε_f u_f|₋)/Δx_a,
    /// δp = −D·ω/(∂D/∂p), p += δp, and the six faces' fluxes ε_f u_f corrected. `p`, `u`, `v`
    /// are plane k's slices of p and of the fluxes, `w` the whole w flux. Returns max|D| of the
    /// plane.
    fn plane_pass(
        &self,
        k: usize,
        colour: usize,
        p: &mut [f64],
        [u, v]: [&mut [f64]; 2],
        w: &SharedFaces,
    ) -> f64 {
        let (cs, [fx, fy, fz]) = (self.cst, self.fst);
        let [cx, cy, cz] = self.coef;
        let n0 = self.n[0];
        // Row by row, each array sliced to the row's faces or cells (padded 0..=n0 + 1), so
        // that the loop indexes them by i alone.
        let len = n0 + 2;
        let [idx, idy, idz] = self.inv_dx;
        let mut maxd = 0.0;
        for j in 1..=self.n[1] {
            let c0 = cs[1] * j;
            let (deps, inv) = (
                &self.deps[c0 + cs[2] * k..][..len],
                &self.inv[c0 + cs[2] * k..][..len],
            );
            let p = &mut p[c0..][..len];
            let x0 = fx[1] * j;
            let (u, cx) = (&mut u[x0..][..len], &cx[fx[2] * k + x0..][..len]);
            let y0 = fy[1] * j;
            let (v_lo, v_hi) = v.split_at_mut(y0 + fy[1]);
            let (v_lo, v_hi) = (&mut v_lo[y0..], &mut v_hi[..len]);
            let y0 = fy[2] * k + y0;
            let (cy_lo, cy_hi) = (&cy[y0..][..len], &cy[y0 + fy[1]..][..len]);
            let z0 = fz[1] * j + fz[2] * k;
            let (w_lo, w_hi) = (w.row(z0, len), w.row(z0 + fz[2], len));
            let (cz_lo, cz_hi) = (&cz[z0..][..len], &cz[z0 + fz[2]..][..len]);
            let mut i = Self::first_i(j, k, colour);
            while i <= n0 {
                let mut d = deps[i];
                d += (u[i + 1] - u[i]) * idx;
                d += (v_hi[i] - v_lo[i]) * idy;
                d += (load(&w_hi[i]) - load(&w_lo[i])) * idz;
                maxd = max_abs(maxd, d);
                let delta = -d * inv[i];
                p[i] += delta;
                u[i + 1] += cx[i + 1] * delta;
                u[i] -= cx[i] * delta;
                v_hi[i] += cy_hi[i] * delta;
                v_lo[i] -= cy_lo[i] * delta;
                add(&w_hi[i], cz_hi[i] * delta);
                add(&w_lo[i], -(cz_lo[i] * delta));
                i += 2;
            }
        }
        maxd
    }

    /// One red-black sweep over the whole grid; returns max|D|.
    pub(super) fn sweep(&self, p: &mut [f64], vel: [&mut [f64]; 3], parallel: bool) -> f64 {
        let [u, v, w] = vel;
        let (cp, up, vp) = (self.cst[2], self.fst[0][2], self.fst[1][2]);
        let planes = 1..=self.n[2];
        let w = SharedFaces::new(w);
        let mut maxd = 0.0;
        for colour in 0..2 {
            let m = if parallel {
                p.par_chunks_mut(cp)
                    .zip(u.par_chunks_mut(up))
                    .zip(v.par_chunks_mut(vp))
                    .enumerate()
                    .with_min_len(PLANES_PER_TASK)
                    .filter(|(k, _)| planes.contains(k))
                    .map(|(k, ((p, u), v))| self.plane_pass(k, colour, p, [u, v], &w))
                    .reduce(|| 0.0, |a, b| if b > a { b } else { a })
            } else {
                let mut m = 0.0;
                for (k, ((p, u), v)) in p
                    .chunks_mut(cp)
                    .zip(u.chunks_mut(up))
                    .zip(v.chunks_mut(vp))
                    .enumerate()
                    .filter(|(k, _)| planes.contains(k))
                {
                    let d = self.plane_pass(k, colour, p, [u, v], &w);
                    m = if d > m { d } else { m };
                }
                m
            };
            maxd = max_abs(maxd, m);
        }
        maxd
    }
}
