//! The SOLA solver: explicit momentum predictor, semi-implicit drag, and the red-black
//! pressure–velocity iteration on the void-fraction continuity. The discrete equations are written
//! out in the crate documentation.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::bc::{BoundaryConditions, BoxFace, FaceBc, Ramp, TuyereFlow};
use crate::grid::{other_axes, CellField, FaceField, FaceFields, Grid, Raw, X, Y, Z};
use crate::GasError;

/// Physical properties of the gas.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GasProps {
    /// Density ρ_g, kg/m³ (constant: the gas is incompressible).
    pub density: f64,
    /// Dynamic viscosity μ_g, Pa·s (used only by the drag closures; the flow is inviscid).
    pub viscosity: f64,
}

impl GasProps {
    /// Air at 20 °C (DESIGN §2.6).
    pub const AIR_20C: GasProps = GasProps {
        density: 1.205,
        viscosity: 1.81e-5,
    };

    fn validate(&self) -> Result<(), GasError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(self.density) && positive(self.viscosity)) {
            return Err(GasError::Props(format!(
                "density = {} and viscosity = {} must be positive and finite",
                self.density, self.viscosity
            )));
        }
        Ok(())
    }
}

/// Numerical parameters of the SOLA method.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolaParams {
    /// Donor-cell weight α ∈ (0, 1] of SOLA's advection blend: 1 is full donor cell (upwind),
    /// smaller values add centred differencing. Also caps the Courant number (Hirt et al.:
    /// stability needs |u|Δt/Δx < α).
    pub alpha: f64,
    /// Over-relaxation ω ∈ (0, 2) of the pressure iteration.
    pub omega: f64,
    /// Convergence: max|D| ≤ tolerance·U_ref/Δx_min (see [`StepReport::threshold`]).
    pub tolerance: f64,
    /// Sweeps after which the iteration gives up and reports `converged = false`.
    pub max_iterations: usize,
    /// Courant number of [`GasSolver::max_stable_dt`].
    pub courant: f64,
    /// Lower bound of the velocity scale U_ref of the convergence test, m/s.
    pub reference_velocity: f64,
    /// Grids with at least this many cells run their kernels on the rayon pool; smaller ones run
    /// sequentially. Either way the arithmetic, and so the result, is the same bit for bit.
    pub parallel_min_cells: usize,
}

impl Default for SolaParams {
    fn default() -> Self {
        SolaParams {
            alpha: 1.0,
            omega: 1.7,
            tolerance: 1e-4,
            max_iterations: 20_000,
            courant: 0.9,
            reference_velocity: 0.0,
            parallel_min_cells: 10_000,
        }
    }
}

impl SolaParams {
    fn validate(&self) -> Result<(), GasError> {
        let bad = |m: String| Err(GasError::Params(m));
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad(format!("alpha = {} must be in (0, 1]", self.alpha));
        }
        if !(self.omega > 0.0 && self.omega < 2.0) {
            return bad(format!("omega = {} must be in (0, 2)", self.omega));
        }
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return bad(format!("tolerance = {} must be positive", self.tolerance));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations must be at least 1".into());
        }
        if !(self.courant > 0.0 && self.courant <= 1.0) {
            return bad(format!("courant = {} must be in (0, 1]", self.courant));
        }
        if !(self.reference_velocity >= 0.0 && self.reference_velocity.is_finite()) {
            return bad(format!(
                "reference_velocity = {} must be ≥ 0",
                self.reference_velocity
            ));
        }
        Ok(())
    }
}

/// What one gas step did. The caller decides what to do with a step that did not converge
/// (warn, and fail after several in a row).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Sweeps of the pressure iteration.
    pub iterations: usize,
    /// Whether max|D| fell to the threshold within [`SolaParams::max_iterations`].
    pub converged: bool,
    /// max|D| over the cells in the last sweep, 1/s (infinite if NaN appeared).
    pub max_divergence: f64,
    /// The threshold tolerance·U_ref/Δx_min, 1/s.
    pub threshold: f64,
}

/// A tuyere prepared for the grid.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct TuyereSetup {
    face: BoxFace,
    flow: TuyereFlow,
    ramp: Ramp,
    /// Open face cells: tangential physical indices and the share of the opening's area.
    open: Vec<(usize, usize, f64)>,
    /// Physical index of the cell in front of the opening's centre.
    front: [usize; 3],
}

thread_local! {
    /// Set while reading a solver that stored the sweep's δp ([`with_sweep_dp_stored`]).
    static SWEEP_DP_STORED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `read`, a deserialisation of a solver written when the pressure sweep kept a δp field per
/// cell for a separate pass over the w faces (raceway checkpoint formats up to 7). That field is
/// read and dropped: the sweep now corrects the w faces as it goes.
pub fn with_sweep_dp_stored<R>(read: impl FnOnce() -> R) -> R {
    SWEEP_DP_STORED.with(|f| f.set(true));
    let out = read();
    SWEEP_DP_STORED.with(|f| f.set(false));
    out
}

mod dropped_dp {
    use crate::grid::CellField;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(_: &(), s: S) -> Result<S::Ok, S::Error> {
        s.serialize_unit()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<(), D::Error> {
        if super::SWEEP_DP_STORED.with(std::cell::Cell::get) {
            CellField::deserialize(d)?;
        } else {
            <()>::deserialize(d)?;
        }
        Ok(())
    }
}

/// Scratch fields reused every step.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Work {
    /// uⁿ with its ghosts.
    old: FaceFields,
    /// εⁿ_f uⁿ_f, the volume fluxes that carry momentum; then, in the pressure iteration, the
    /// εⁿ⁺¹_f u_f that it corrects.
    flux: FaceFields,
    /// εⁿ at faces.
    efo: FaceFields,
    /// εⁿ⁺¹ at faces.
    efn: FaceFields,
    /// ∂(ε_f u_f)/∂p of the pressure iteration: εⁿ⁺¹_f·m·Δt/(ρ_g Δx (1 + ΔtK_f)), m = 1
    /// interior, 2 outlet, 0 for prescribed faces.
    coef: FaceFields,
    /// ω/(∂D/∂p) per cell (0 where no face can move).
    inv: CellField,
    /// (εⁿ⁺¹ − εⁿ)/Δt per cell.
    deps: CellField,
    /// Nothing: a solver written when the sweep kept its δp per cell (raceway checkpoint formats
    /// up to 7) is read past that field ([`with_sweep_dp_stored`]).
    #[serde(with = "dropped_dp")]
    dropped_dp: (),
    /// Per boundary face: the jet momentum or inflow of each face cell, and the tuyere's velocity
    /// corrections. Refilled where used, so not part of a checkpoint.
    #[serde(skip)]
    face_values: Vec<f64>,
    #[serde(skip)]
    corrections: Vec<(usize, f64)>,
}

/// The gas solver: grid, properties, boundary conditions and state (p at cell centres, the
/// interstitial velocity on faces).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct GasSolver {
    grid: Grid,
    props: GasProps,
    params: SolaParams,
    bcs: BoundaryConditions,
    tuyeres: Vec<TuyereSetup>,
    /// Superficial inflow velocity at full blast on each boundary face cell, per box face.
    full_inflow: [Vec<f64>; 6],
    /// Box faces whose tangential ghost velocity is zero (inflow carries no tangential momentum).
    zero_tangential: [bool; 6],
    p: CellField,
    vel: FaceFields,
    eps: CellField,
    w: Work,
}

#[inline]
fn plus(mut p: [usize; 3], a: usize) -> [usize; 3] {
    p[a] += 1;
    p
}

#[inline]
fn minus(mut p: [usize; 3], a: usize) -> [usize; 3] {
    p[a] -= 1;
    p
}

/// SOLA's blended donor-cell flux m·û, with û = ½(lo + hi) + ½α·sign(m)(lo − hi); `lo` is the
/// value on the negative side of the flux surface.
#[inline]
fn donor(m: f64, lo: f64, hi: f64, alpha: f64) -> f64 {
    let s = if m >= 0.0 { 1.0 } else { -1.0 };
    m * (0.5 * (lo + hi) + 0.5 * alpha * s * (lo - hi))
}

/// |d| for a running maximum, with NaN counted as infinite so it can never pass a test.
#[inline]
fn max_abs(m: f64, d: f64) -> f64 {
    let a = if d.is_nan() { f64::INFINITY } else { d.abs() };
    if a > m {
        a
    } else {
        m
    }
}

/// Area of the disc of centre (cx, cy) and radius r inside [x0, x1]×[y0, y1], by the midpoint rule
/// in θ (x = cx + r sin θ), which removes the square-root singularity at the rim.
fn disc_rect_area(c: (f64, f64), r: f64, x: (f64, f64), y: (f64, f64)) -> f64 {
    let lo = x.0.max(c.0 - r);
    let hi = x.1.min(c.0 + r);
    if hi <= lo {
        return 0.0;
    }
    let t0 = ((lo - c.0) / r).clamp(-1.0, 1.0).asin();
    let t1 = ((hi - c.0) / r).clamp(-1.0, 1.0).asin();
    const N: usize = 2048;
    let h = (t1 - t0) / N as f64;
    let mut sum = 0.0;
    for s in 0..N {
        let th = t0 + (s as f64 + 0.5) * h;
        let half = r * th.cos();
        let len = (y.1.min(c.1 + half) - y.0.max(c.1 - half)).max(0.0);
        sum += len * r * th.cos();
    }
    sum * h
}

/// Padded index range of the faces along `a` whose velocity the momentum equation updates.
fn mobile_range(n: usize, outlet_lo: bool, outlet_hi: bool) -> (usize, usize) {
    (
        if outlet_lo { 1 } else { 2 },
        if outlet_hi { n + 1 } else { n },
    )
}

/// Fills the ghost layers of a face field of axis `a`: beyond the boundary faces along `a` a copy
/// of the boundary value; across the other axes a copy (free slip, outlets) or zero where
/// `zero_tangential` marks the box face.
fn fill_face_ghosts(r: &mut Raw, a: usize, n: [usize; 3], zero_tangential: [bool; 6]) {
    for b in 0..3 {
        // Ghost and source planes on the high side (the low side is plane 0 from plane 1).
        let hi = if b == a {
            (n[b] + 2, n[b] + 1)
        } else {
            (n[b] + 1, n[b])
        };
        let keep = |side: usize| !(b != a && zero_tangential[2 * b + side]);
        set_plane(r, b, 0, keep(0).then_some(1));
        set_plane(r, b, hi.0, keep(1).then_some(hi.1));
    }
}

/// Sets padded plane `dst` normal to `b` to a copy of plane `src`, or to zero.
fn set_plane(r: &mut Raw, b: usize, dst: usize, src: Option<usize>) {
    match src {
        Some(src) => {
            for (d, s) in r.plane_ranges(b, dst).zip(r.plane_ranges(b, src)) {
                r.data.copy_within(s, d.start);
            }
        }
        None => {
            for d in r.plane_ranges(b, dst) {
                r.data[d].fill(0.0);
            }
        }
    }
}

/// Pressure ghosts: p_ghost = 2p_out − p_adjacent at outlets (p = p_out on the face), a copy
/// elsewhere (unused there: those face velocities are prescribed).
fn fill_pressure_ghosts(p: &mut Raw, n: [usize; 3], faces: &[FaceBc; 6]) {
    for b in 0..3 {
        for side in 0..2 {
            let (dst, src) = if side == 0 { (0, 1) } else { (n[b] + 1, n[b]) };
            set_plane(p, b, dst, Some(src));
            if let FaceBc::Outlet { pressure } = faces[2 * b + side] {
                for d in p.plane_ranges(b, dst) {
                    p.data[d].iter_mut().for_each(|x| *x = 2.0 * pressure - *x);
                }
            }
        }
    }
}

/// ε at the faces: the mean of the two neighbouring cells inside, the adjacent cell's value on
/// the boundary; ghosts are copies.
fn face_eps(eps: &Raw, out: &mut FaceFields, n: [usize; 3], parallel: bool) {
    for a in 0..3 {
        let r = out.raw_mut(a);
        let (cs, fs) = (eps.st, r.st);
        let hi: [usize; 3] = std::array::from_fn(|b| n[b] + usize::from(b == a));
        for_planes(&mut r.data, fs[2], parallel, |k, plane| {
            if k < 1 || k > hi[2] {
                return;
            }
            // Row by row: the cells' row at (j, k) starts at `cell_row(j, k)`.
            let cell_row = |j: usize, k: usize| &eps.data[cs[1] * j + cs[2] * k + 1..][..n[0]];
            for j in 1..=hi[1] {
                let out = &mut plane[fs[1] * j + 1..][..hi[0]];
                if a == 0 {
                    let e = cell_row(j, k);
                    out[0] = e[0];
                    for (o, w) in out[1..n[0]].iter_mut().zip(e.windows(2)) {
                        *o = 0.5 * (w[0] + w[1]);
                    }
                    out[n[0]] = e[n[0] - 1];
                    continue;
                }
                // Along y or z: the face row lies between two cell rows, or on the boundary.
                let ka = if a == 1 { j } else { k };
                let below = |m: usize| {
                    if a == 1 {
                        cell_row(m, k)
                    } else {
                        cell_row(j, m)
                    }
                };
                if ka == 1 {
                    out.copy_from_slice(below(1));
                } else if ka == n[a] + 1 {
                    out.copy_from_slice(below(n[a]));
                } else {
                    let (lo, hi) = (below(ka - 1), below(ka));
                    for ((o, l), h) in out.iter_mut().zip(lo).zip(hi) {
                        *o = 0.5 * (l + h);
                    }
                }
            }
        });
        fill_face_ghosts(r, a, n, [false; 6]);
    }
}

/// The first physical value of `raw` (of `shape`, in storage order) for which `bad` holds.
fn first_bad(
    raw: &Raw,
    shape: [usize; 3],
    parallel: bool,
    bad: impl Fn(f64) -> bool + Sync,
) -> Option<f64> {
    let plane = |k: usize| {
        (1..=shape[1]).find_map(|j| {
            let s = raw.idx([1, j, k]);
            let row = &raw.data[s..s + shape[0]];
            // A branch-free pass first: rows are almost always all good.
            if row.iter().fold(false, |any, &x| any | bad(x)) {
                row.iter().copied().find(|&x| bad(x))
            } else {
                None
            }
        })
    };
    if parallel {
        (1..shape[2] + 1)
            .into_par_iter()
            .with_min_len(PLANES_PER_TASK)
            .find_map_first(plane)
    } else {
        (1..=shape[2]).find_map(plane)
    }
}

/// Everything the momentum predictor of one axis reads.
struct Predictor<'a> {
    a: usize,
    old: [&'a Raw; 3],
    flux: [&'a Raw; 3],
    efo: &'a Raw,
    efn: &'a Raw,
    p: &'a Raw,
    k: &'a Raw,
    vs: &'a Raw,
    dt: f64,
    rho: f64,
    alpha: f64,
    inv_dx: [f64; 3],
}

impl Predictor<'_> {
    /// Flux of a-momentum along a through the centre of cell `c` (per unit area, per ρ_g).
    #[inline]
    fn axial(&self, c: [usize; 3]) -> f64 {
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
    fn predict_row(&self, j: usize, k: usize, (i0, i1): (usize, usize), out: &mut [f64]) {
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

/// Fewest z-planes per parallel task: a plane of the laboratory grid (50 × 5 cells) is a few
/// microseconds of work, not much more than handing out a task. In the coupled bench, 3 planes
/// per task gave the pressure iteration 0.71–0.74 s against 0.74–0.77 s for single planes, and 8
/// gave 0.83–0.90 s (too few tasks to balance two threads).
const PLANES_PER_TASK: usize = 3;

/// Runs `body(plane_index, plane)` over the z-planes of `data`, in parallel or not; the work per
/// plane is the same either way, so the result is too.
fn for_planes<F>(data: &mut [f64], plane: usize, parallel: bool, body: F)
where
    F: Fn(usize, &mut [f64]) + Sync + Send,
{
    if parallel {
        data.par_chunks_mut(plane)
            .enumerate()
            .with_min_len(PLANES_PER_TASK)
            .for_each(|(k, c)| body(k, c));
    } else {
        data.chunks_mut(plane)
            .enumerate()
            .for_each(|(k, c)| body(k, c));
    }
}

/// Everything a pressure sweep reads besides the velocities.
///
/// A red-black sweep visits the cells of one colour, then the other. Cells of one colour share no
/// face, so within a colour the order of the cells does not matter, and each face is read and
/// corrected by exactly one cell of the colour. The sweep runs z-plane by z-plane
/// ([`Sweep::plane_pass`]): D, δp, p, u and v in the plane's own slices, and the w faces below and
/// above each cell in the shared w field ([`SharedFaces`]). The sequential and the parallel path
/// run this same function on the same values, so they agree bit for bit.
struct Sweep<'a> {
    n: [usize; 3],
    deps: &'a [f64],
    inv: &'a [f64],
    coef: [&'a [f64]; 3],
    /// Strides of the cell arrays.
    cst: [usize; 3],
    /// Strides of the face arrays, per axis.
    fst: [[usize; 3]; 3],
    inv_dx: [f64; 3],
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
    fn sweep(&self, p: &mut [f64], vel: [&mut [f64]; 3], parallel: bool) -> f64 {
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

impl GasSolver {
    /// A solver at rest (u = 0, p = 0, ε = 1) with the default [`SolaParams`].
    pub fn new(grid: Grid, props: GasProps, bcs: BoundaryConditions) -> Result<Self, GasError> {
        Self::with_params(grid, props, bcs, SolaParams::default())
    }

    /// A solver at rest with the given numerical parameters.
    pub fn with_params(
        grid: Grid,
        props: GasProps,
        bcs: BoundaryConditions,
        params: SolaParams,
    ) -> Result<Self, GasError> {
        grid.validate()?;
        props.validate()?;
        params.validate()?;
        let n = grid.n;
        let mut full_inflow: [Vec<f64>; 6] = std::array::from_fn(|f| {
            let (b, c) = other_axes(f / 2);
            vec![0.0; n[b] * n[c]]
        });
        let mut zero_tangential = [false; 6];
        let mut has_outlet = false;
        let mut has_inflow = false;
        for f in BoxFace::ALL {
            match &bcs.faces[f.index()] {
                FaceBc::Wall => {}
                FaceBc::Inlet { velocity, ramp } => {
                    if !(velocity.is_finite() && *velocity >= 0.0) {
                        return Err(GasError::Boundary(format!(
                            "inlet on {f}: velocity = {velocity} must be finite and ≥ 0"
                        )));
                    }
                    ramp.validate()
                        .map_err(|m| GasError::Boundary(format!("inlet on {f}: {m}")))?;
                    full_inflow[f.index()]
                        .iter_mut()
                        .for_each(|q| *q = *velocity);
                    zero_tangential[f.index()] = true;
                    has_inflow = true;
                }
                FaceBc::Outlet { pressure } => {
                    if !pressure.is_finite() {
                        return Err(GasError::Boundary(format!(
                            "outlet on {f}: pressure = {pressure} must be finite"
                        )));
                    }
                    has_outlet = true;
                }
            }
        }
        let mut tuyeres = Vec::with_capacity(bcs.tuyeres.len());
        for (index, t) in bcs.tuyeres.iter().enumerate() {
            let err = |message: String| GasError::Tuyere { index, message };
            let f = t.face;
            let a = f.axis();
            let (b, c) = other_axes(a);
            if bcs.faces[f.index()] != FaceBc::Wall {
                return Err(err(format!("face {f} must be a wall to hold a tuyere")));
            }
            if n[a] < 2 {
                return Err(err(format!(
                    "needs at least 2 cells along its axis (face {f}), the grid has {}",
                    n[a]
                )));
            }
            if !(t.diameter.is_finite() && t.diameter > 0.0) {
                return Err(err(format!("diameter = {} must be positive", t.diameter)));
            }
            if !(t.blast_volume.is_finite() && t.blast_volume >= 0.0) {
                return Err(err(format!(
                    "blast_volume = {} must be finite and ≥ 0",
                    t.blast_volume
                )));
            }
            if !(t.temperature.is_finite() && t.temperature > 0.0) {
                return Err(err(format!(
                    "temperature = {} K must be positive",
                    t.temperature
                )));
            }
            t.ramp.validate().map_err(err)?;
            let plane = if f.is_max() { grid.max[a] } else { grid.min[a] };
            if (t.center[a] - plane).abs() > 1e-6 * grid.dx[a] {
                return Err(err(format!(
                    "center {:?} is not on face {f} (coordinate {a} must be {plane})",
                    t.center
                )));
            }
            let r = 0.5 * t.diameter;
            for &d in &[b, c] {
                let slack = 1e-9 * grid.dx[d];
                if t.center[d] - r < grid.min[d] - slack || t.center[d] + r > grid.max[d] + slack {
                    return Err(err(format!(
                        "opening (center {:?}, diameter {}) extends outside face {f}",
                        t.center, t.diameter
                    )));
                }
            }
            let mut open = Vec::new();
            let mut total = 0.0;
            for jc in 0..n[c] {
                for jb in 0..n[b] {
                    let x0 = grid.min[b] + jb as f64 * grid.dx[b];
                    let y0 = grid.min[c] + jc as f64 * grid.dx[c];
                    let area = disc_rect_area(
                        (t.center[b], t.center[c]),
                        r,
                        (x0, x0 + grid.dx[b]),
                        (y0, y0 + grid.dx[c]),
                    );
                    if area > 0.0 {
                        open.push((jb, jc, area));
                        total += area;
                    }
                }
            }
            let flow = t.flow();
            let area_face = grid.face_area(a);
            for o in &mut open {
                o.2 /= total;
                full_inflow[f.index()][o.0 + n[b] * o.1] +=
                    flow.actual_volume_flow * o.2 / area_face;
            }
            let mut front = grid.cell_containing(t.center);
            front[a] = if f.is_max() { n[a] - 1 } else { 0 };
            zero_tangential[f.index()] = true;
            has_inflow = true;
            tuyeres.push(TuyereSetup {
                face: f,
                flow,
                ramp: t.ramp,
                open,
                front,
            });
        }
        if has_inflow && !has_outlet {
            return Err(GasError::Boundary(
                "there are inlets but no outlet: the incompressible gas has nowhere to go".into(),
            ));
        }
        let zeros = FaceFields::zeros(&grid);
        let w = Work {
            old: zeros.clone(),
            flux: zeros.clone(),
            efo: FaceFields::filled(&grid, 1.0),
            efn: FaceFields::filled(&grid, 1.0),
            coef: zeros.clone(),
            inv: CellField::zeros(&grid),
            deps: CellField::zeros(&grid),
            dropped_dp: (),
            face_values: Vec::new(),
            corrections: Vec::new(),
        };
        Ok(GasSolver {
            p: CellField::zeros(&grid),
            vel: zeros,
            eps: CellField::filled(&grid, 1.0),
            grid,
            props,
            params,
            bcs,
            tuyeres,
            full_inflow,
            zero_tangential,
            w,
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The gas properties.
    pub fn props(&self) -> &GasProps {
        &self.props
    }

    /// The numerical parameters.
    pub fn params(&self) -> &SolaParams {
        &self.params
    }

    /// Replaces the numerical parameters, e.g. of a solver read from a checkpoint that another
    /// binary wrote. Invalid parameters are refused and the old ones kept.
    pub fn set_params(&mut self, params: SolaParams) -> Result<(), GasError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// The boundary conditions.
    pub fn boundary_conditions(&self) -> &BoundaryConditions {
        &self.bcs
    }

    /// Gauge pressure at cell centres, Pa.
    pub fn pressure(&self) -> &CellField {
        &self.p
    }

    /// Interstitial x-velocity on x-faces, m/s.
    pub fn u(&self) -> &FaceField<X> {
        &self.vel.x
    }

    /// Interstitial y-velocity on y-faces, m/s.
    pub fn v(&self) -> &FaceField<Y> {
        &self.vel.y
    }

    /// Interstitial z-velocity on z-faces, m/s.
    pub fn w(&self) -> &FaceField<Z> {
        &self.vel.z
    }

    /// All three face velocities.
    pub fn velocity(&self) -> &FaceFields {
        &self.vel
    }

    /// The void fraction of the last step (1 before the first).
    pub fn void_fraction(&self) -> &CellField {
        &self.eps
    }

    /// Replaces pressure and velocity (e.g. from a checkpoint). Ghost values are rebuilt at the
    /// next step, so physical values are all that matter.
    pub fn set_state(
        &mut self,
        pressure: &CellField,
        velocity: &FaceFields,
    ) -> Result<(), GasError> {
        if pressure.grid_cells() != self.grid.n || velocity.grid_cells() != self.grid.n {
            return Err(GasError::Input("state fields are for another grid".into()));
        }
        self.p = pressure.clone();
        self.vel = velocity.clone();
        Ok(())
    }

    fn parallel(&self) -> bool {
        self.grid.num_cells() >= self.params.parallel_min_cells && rayon::current_num_threads() > 1
    }

    fn check_inputs(
        &self,
        dt: f64,
        t: f64,
        cells: [&CellField; 2],
        faces: [(&FaceFields, &str, bool); 2],
    ) -> Result<(), GasError> {
        if !(dt.is_finite() && dt > 0.0 && t.is_finite()) {
            return Err(GasError::Input(format!(
                "dt = {dt} must be positive and t = {t} finite"
            )));
        }
        for (e, name) in cells.iter().zip(["eps_new", "eps_old"]) {
            if e.grid_cells() != self.grid.n {
                return Err(GasError::Input(format!("{name} is for another grid")));
            }
            let bad = |x: f64| !(x > 0.0 && x <= 1.0);
            if let Some(x) = first_bad(&e.raw, e.shape(), self.parallel(), bad) {
                return Err(GasError::Input(format!(
                    "{name} holds {x}: void fraction must be in (0, 1]"
                )));
            }
        }
        for (ff, name, nonneg) in faces {
            if ff.grid_cells() != self.grid.n {
                return Err(GasError::Input(format!("{name} is for another grid")));
            }
            let bad = |x: f64| !(x.is_finite() && (!nonneg || x >= 0.0));
            let parallel = self.parallel();
            let found = first_bad(&ff.x.raw, ff.x.shape(), parallel, bad)
                .or_else(|| first_bad(&ff.y.raw, ff.y.shape(), parallel, bad))
                .or_else(|| first_bad(&ff.z.raw, ff.z.shape(), parallel, bad));
            if let Some(x) = found {
                return Err(GasError::Input(format!(
                    "{name} holds {x}: must be finite{}",
                    if nonneg { " and ≥ 0" } else { "" }
                )));
            }
        }
        Ok(())
    }

    /// Advances the gas from t to t + dt.
    ///
    /// - `eps_new`, `eps_old`: ε at cell centres at t + dt and t, in (0, 1];
    /// - `drag_k`: the drag rate K_f ≥ 0 (1/s) per face, read on every face whose velocity is
    ///   computed (interior faces and outlet faces); K = F_p of eq. 4 (see [`crate::drag::fp`]);
    /// - `solid_vel`: the face-averaged solid velocity v_s on the same faces, m/s.
    ///
    /// Inlet velocities are taken at t + dt. A step that does not converge still leaves the
    /// solver in its last iterate; the report says so.
    pub fn step(
        &mut self,
        dt: f64,
        t: f64,
        eps_new: &CellField,
        eps_old: &CellField,
        drag_k: &FaceFields,
        solid_vel: &FaceFields,
    ) -> Result<StepReport, GasError> {
        self.check_inputs(
            dt,
            t,
            [eps_new, eps_old],
            [(drag_k, "drag_k", true), (solid_vel, "solid_vel", false)],
        )?;
        let t_new = t + dt;
        let parallel = self.parallel();
        self.momentum_stage(dt, t_new, [eps_new, eps_old], drag_k, solid_vel, parallel);
        self.apply_boundary_values(t_new);
        self.prepare_iteration(dt, eps_new, eps_old, drag_k);
        let report = self.iterate(parallel);

        fill_pressure_ghosts(&mut self.p.raw, self.grid.n, &self.bcs.faces);
        self.eps.clone_from(eps_new);
        Ok(report)
    }

    /// Face void fractions, ghosts, and the explicit momentum step (tuyere jets included).
    fn momentum_stage(
        &mut self,
        dt: f64,
        t_new: f64,
        [eps_new, eps_old]: [&CellField; 2],
        drag_k: &FaceFields,
        solid_vel: &FaceFields,
        parallel: bool,
    ) {
        let n = self.grid.n;
        face_eps(&eps_old.raw, &mut self.w.efo, n, parallel);
        face_eps(&eps_new.raw, &mut self.w.efn, n, parallel);
        for a in 0..3 {
            fill_face_ghosts(self.vel.raw_mut(a), a, n, self.zero_tangential);
        }
        fill_pressure_ghosts(&mut self.p.raw, n, &self.bcs.faces);
        self.w.old.clone_from(&self.vel);
        for a in 0..3 {
            let (e, u) = (self.w.efo.raw(a), self.w.old.raw(a));
            let f = self.w.flux.raw_mut(a);
            let plane = f.st[2];
            for_planes(&mut f.data, plane, parallel, |k, f| {
                let range = k * plane..(k + 1) * plane;
                for ((f, e), u) in f.iter_mut().zip(&e.data[range.clone()]).zip(&u.data[range]) {
                    *f = e * u;
                }
            });
        }

        self.predict(dt, drag_k, solid_vel, parallel);
        self.inject_tuyere_momentum(dt, t_new, eps_new, drag_k, solid_vel);
    }

    fn outlet(&self, face: usize) -> bool {
        matches!(self.bcs.faces[face], FaceBc::Outlet { .. })
    }

    fn predictor<'a>(
        &'a self,
        a: usize,
        dt: f64,
        drag_k: &'a FaceFields,
        solid_vel: &'a FaceFields,
    ) -> Predictor<'a> {
        Predictor {
            a,
            old: self.w.old.raws(),
            flux: self.w.flux.raws(),
            efo: self.w.efo.raw(a),
            efn: self.w.efn.raw(a),
            p: &self.p.raw,
            k: drag_k.raw(a),
            vs: solid_vel.raw(a),
            dt,
            rho: self.props.density,
            alpha: self.params.alpha,
            inv_dx: self.grid.dx.map(|d| 1.0 / d),
        }
    }

    /// Explicit momentum step with old pressure and semi-implicit drag, on every computed face.
    fn predict(&mut self, dt: f64, drag_k: &FaceFields, solid_vel: &FaceFields, parallel: bool) {
        let n = self.grid.n;
        for a in 0..3 {
            let (lo, hi) = mobile_range(n[a], self.outlet(2 * a), self.outlet(2 * a + 1));
            let hi_p: [usize; 3] = std::array::from_fn(|b| if b == a { hi } else { n[b] });
            let lo_p: [usize; 3] = std::array::from_fn(|b| if b == a { lo } else { 1 });
            // The predictor reads only the copy in `w.old`; the velocity storage is moved out
            // for writing while `self` is borrowed.
            let (d0, plane_len) = (self.vel.raw(a).dims[0], self.vel.raw(a).st[2]);
            let mut out = std::mem::take(&mut self.vel.raw_mut(a).data);
            {
                let pred = self.predictor(a, dt, drag_k, solid_vel);
                for_planes(&mut out, plane_len, parallel, |k, plane| {
                    if k < lo_p[2] || k > hi_p[2] {
                        return;
                    }
                    for j in lo_p[1]..=hi_p[1] {
                        let out = &mut plane[d0 * j..d0 * (j + 1)];
                        pred.predict_row(j, k, (lo_p[0], hi_p[0]), out);
                    }
                });
            }
            self.vel.raw_mut(a).data = out;
        }
    }

    /// Velocities on the prescribed boundary faces at time `t`: walls 0, inlets U·s/ε_f, tuyere
    /// openings Σ V_act·share·s/(A_f ε_f), into the domain.
    fn apply_boundary_values(&mut self, t: f64) {
        let n = self.grid.n;
        for face in BoxFace::ALL {
            let a = face.axis();
            let (b, c) = other_axes(a);
            let mut q = std::mem::take(&mut self.w.face_values);
            q.clear();
            match &self.bcs.faces[face.index()] {
                FaceBc::Outlet { .. } => {
                    self.w.face_values = q;
                    continue;
                }
                FaceBc::Inlet { velocity, ramp } => {
                    q.resize(n[b] * n[c], velocity * ramp.factor(t))
                }
                FaceBc::Wall => {
                    q.resize(n[b] * n[c], 0.0);
                    for ty in self.tuyeres.iter().filter(|t| t.face == face) {
                        let s = ty.ramp.factor(t);
                        let per_area = ty.flow.actual_volume_flow * s / self.grid.face_area(a);
                        for &(jb, jc, share) in &ty.open {
                            q[jb + n[b] * jc] += per_area * share;
                        }
                    }
                }
            }
            let sign = face.inward_sign();
            let pa = if face.is_max() { n[a] + 1 } else { 1 };
            let efn = self.w.efn.raw(a);
            let u = self.vel.raw_mut(a);
            for jc in 0..n[c] {
                for jb in 0..n[b] {
                    let mut p = [0; 3];
                    p[a] = pa;
                    p[b] = jb + 1;
                    p[c] = jc + 1;
                    let i = u.idx(p);
                    u.data[i] = sign * q[jb + n[b] * jc] / efn.data[i];
                }
            }
            self.w.face_values = q;
        }
    }

    /// The coefficients of the pressure iteration and ∂ε/∂t.
    fn prepare_iteration(
        &mut self,
        dt: f64,
        eps_new: &CellField,
        eps_old: &CellField,
        drag_k: &FaceFields,
    ) {
        let n = self.grid.n;
        let rho = self.props.density;
        let parallel = self.parallel();
        for a in 0..3 {
            let outlet = [self.outlet(2 * a), self.outlet(2 * a + 1)];
            let (lo, hi) = mobile_range(n[a], outlet[0], outlet[1]);
            // The computed faces: lo..=hi along a, every cell across.
            let first: [usize; 3] = std::array::from_fn(|b| if b == a { lo } else { 1 });
            let last: [usize; 3] = std::array::from_fn(|b| if b == a { hi } else { n[b] });
            let (k, e) = (drag_k.raw(a), self.w.efn.raw(a));
            let dx = self.grid.dx[a];
            let coef = self.w.coef.raw_mut(a);
            let st = coef.st;
            for_planes(&mut coef.data, st[2], parallel, |kz, plane| {
                plane.fill(0.0);
                if kz < first[2] || kz > last[2] {
                    return;
                }
                for j in first[1]..=last[1] {
                    for i in first[0]..=last[0] {
                        let ka = [i, j, kz][a];
                        let f = i + st[1] * j;
                        let m = if ka == 1 || ka == n[a] + 1 { 2.0 } else { 1.0 };
                        let g = f + st[2] * kz;
                        plane[f] = e.data[g] * (m * dt / (rho * dx * (1.0 + dt * k.data[g])));
                    }
                }
            });
        }
        let inv_dx = self.grid.dx.map(|d| 1.0 / d);
        let omega = self.params.omega;
        let coef = self.w.coef.raws();
        let cst = self.p.raw.st;
        let (inv, deps) = (&mut self.w.inv.raw.data, &mut self.w.deps.raw.data);
        let body = |kk: usize, (inv, deps): (&mut [f64], &mut [f64])| {
            if kk < 1 || kk > n[2] {
                return;
            }
            for j in 1..=n[1] {
                for i in 1..=n[0] {
                    let p = [i, j, kk];
                    let c = i + cst[1] * j;
                    let ci = c + cst[2] * kk;
                    let mut diag = 0.0;
                    for (a, inv) in inv_dx.iter().enumerate() {
                        let cf = coef[a];
                        let (l, r) = (cf.idx(p), cf.idx(plus(p, a)));
                        diag += (cf.data[r] + cf.data[l]) * inv;
                    }
                    inv[c] = if diag > 0.0 { omega / diag } else { 0.0 };
                    deps[c] = (eps_new.raw.data[ci] - eps_old.raw.data[ci]) / dt;
                }
            }
        };
        if parallel {
            inv.par_chunks_mut(cst[2])
                .zip(deps.par_chunks_mut(cst[2]))
                .enumerate()
                .with_min_len(PLANES_PER_TASK)
                .for_each(|(k, x)| body(k, x));
        } else {
            (inv.chunks_mut(cst[2]).zip(deps.chunks_mut(cst[2])))
                .enumerate()
                .for_each(|(k, x)| body(k, x));
        }
    }

    /// The SOLA pressure–velocity iteration (red-black ordering).
    fn iterate(&mut self, parallel: bool) -> StepReport {
        let n = self.grid.n;
        let mut u_ref = self.params.reference_velocity;
        for a in 0..3 {
            let (e, u) = (self.w.efn.raw(a), self.vel.raw(a));
            let hi: [usize; 3] = std::array::from_fn(|b| n[b] + usize::from(b == a));
            let plane = |k: usize| {
                let mut m = 0.0_f64;
                for j in 1..=hi[1] {
                    let row = u.idx([1, j, k])..u.idx([hi[0] + 1, j, k]);
                    for (e, u) in e.data[row.clone()].iter().zip(&u.data[row]) {
                        m = m.max((e * u).abs());
                    }
                }
                m
            };
            let m = if parallel {
                (1..hi[2] + 1)
                    .into_par_iter()
                    .with_min_len(PLANES_PER_TASK)
                    .map(plane)
                    .reduce(|| 0.0, f64::max)
            } else {
                (1..=hi[2]).map(plane).fold(0.0, f64::max)
            };
            u_ref = u_ref.max(m);
        }
        let deps_max = self.w.deps.values().fold(0.0_f64, |m, d| m.max(d.abs()));
        let dx_min = self.grid.dx_min();
        u_ref = u_ref.max(deps_max * dx_min);
        let threshold = self.params.tolerance * u_ref / dx_min;

        let sweep = Sweep {
            n,
            deps: &self.w.deps.raw.data,
            inv: &self.w.inv.raw.data,
            coef: [
                &self.w.coef.x.raw.data,
                &self.w.coef.y.raw.data,
                &self.w.coef.z.raw.data,
            ],
            cst: self.p.raw.st,
            fst: [self.vel.x.raw.st, self.vel.y.raw.st, self.vel.z.raw.st],
            inv_dx: self.grid.dx.map(|d| 1.0 / d),
        };
        let mut report = StepReport {
            iterations: 0,
            converged: false,
            max_divergence: f64::INFINITY,
            threshold,
        };
        // The iteration corrects the fluxes ε_f u_f, so that D is their plain difference.
        for a in 0..3 {
            let (e, u) = (self.w.efn.raw(a), self.vel.raw(a));
            let f = self.w.flux.raw_mut(a);
            let plane = f.st[2];
            for_planes(&mut f.data, plane, parallel, |k, f| {
                let range = k * plane..(k + 1) * plane;
                for ((f, e), u) in f.iter_mut().zip(&e.data[range.clone()]).zip(&u.data[range]) {
                    *f = e * u;
                }
            });
        }
        let FaceFields { x, y, z } = &mut self.w.flux;
        let p = &mut self.p.raw.data;
        while report.iterations < self.params.max_iterations {
            report.iterations += 1;
            let vel = [
                &mut x.raw.data[..],
                &mut y.raw.data[..],
                &mut z.raw.data[..],
            ];
            report.max_divergence = sweep.sweep(p, vel, parallel);
            if report.max_divergence <= threshold {
                report.converged = true;
                break;
            }
        }
        // Back to velocities, on the faces the iteration moved.
        for a in 0..3 {
            let (e, f, c) = (self.w.efn.raw(a), self.w.flux.raw(a), self.w.coef.raw(a));
            let u = self.vel.raw_mut(a);
            let plane = u.st[2];
            for_planes(&mut u.data, plane, parallel, |k, u| {
                let range = k * plane..(k + 1) * plane;
                let (e, f, c) = (
                    &e.data[range.clone()],
                    &f.data[range.clone()],
                    &c.data[range],
                );
                for (i, u) in u.iter_mut().enumerate() {
                    if c[i] != 0.0 {
                        *u = f[i] / e[i];
                    }
                }
            });
        }
        report
    }
}

mod jet;
mod probe;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bc::Tuyere;

    const AIR: GasProps = GasProps::AIR_20C;

    fn solver(n: [usize; 3], size: [f64; 3], tuyeres: &[Tuyere]) -> GasSolver {
        let grid = Grid::new(n, [0.0; 3], size).unwrap();
        let mut bcs =
            BoundaryConditions::walls().with_face(BoxFace::ZMax, FaceBc::Outlet { pressure: 0.0 });
        bcs.tuyeres = tuyeres.to_vec();
        GasSolver::new(grid, AIR, bcs).unwrap()
    }

    fn tuyere(face: BoxFace, center: [f64; 3], diameter: f64, ramp: Ramp) -> Tuyere {
        Tuyere {
            face,
            center,
            diameter,
            blast_volume: 1.33e-2,
            temperature: 293.15,
            ramp,
        }
    }

    /// Face void fractions by hand on a 3 × 2 × 4 grid of distinct ε: the mean of the two cells
    /// inside, the adjacent cell's value on the boundary; the same by z-planes in parallel.
    /// The sweep's δp is written as nothing; where an older solver stored it (a cell field), it
    /// is read past, and what follows reads as written.
    #[test]
    fn a_stored_sweep_dp_is_read_past() {
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Around {
            before: u32,
            #[serde(with = "dropped_dp")]
            dp: (),
            after: f64,
        }
        let now = postcard::to_stdvec(&Around {
            before: 7,
            dp: (),
            after: 2.5,
        })
        .unwrap();
        assert_eq!(now, postcard::to_stdvec(&(7u32, 2.5f64)).unwrap());
        let grid = Grid::new([3, 2, 2], [0.0; 3], [0.03, 0.02, 0.02]).unwrap();
        let old = postcard::to_stdvec(&(7u32, CellField::zeros(&grid), 2.5f64)).unwrap();
        let back: Around = with_sweep_dp_stored(|| postcard::from_bytes(&old)).unwrap();
        assert_eq!((back.before, back.after), (7, 2.5));
        assert!(!SWEEP_DP_STORED.with(std::cell::Cell::get));
    }

    #[test]
    fn face_voidage_is_the_mean_of_the_two_cells() {
        let grid = Grid::new([3, 2, 4], [0.0; 3], [0.03, 0.02, 0.04]).unwrap();
        let mut eps = CellField::filled(&grid, 1.0);
        let cell = |i: usize, j: usize, k: usize| 0.3 + 0.01 * (i + 3 * j + 6 * k) as f64;
        for (i, j, k) in
            (0..4).flat_map(|k| (0..2).flat_map(move |j| (0..3).map(move |i| (i, j, k))))
        {
            eps.set(i, j, k, cell(i, j, k));
        }
        for parallel in [false, true] {
            let mut out = FaceFields::zeros(&grid);
            face_eps(&eps.raw, &mut out, grid.n, parallel);
            for a in 0..3 {
                let r = out.raw(a);
                let hi: [usize; 3] = std::array::from_fn(|b| grid.n[b] + usize::from(b == a));
                for k in 0..hi[2] {
                    for j in 0..hi[1] {
                        for i in 0..hi[0] {
                            let q = [i, j, k];
                            let lo = q[a].checked_sub(1).map(|m| {
                                let mut c = q;
                                c[a] = m;
                                cell(c[0], c[1], c[2])
                            });
                            let up = (q[a] < grid.n[a]).then(|| cell(i, j, k));
                            let want = match (lo, up) {
                                (Some(l), Some(u)) => 0.5 * (l + u),
                                (Some(x), None) | (None, Some(x)) => x,
                                (None, None) => unreachable!(),
                            };
                            assert_eq!(r.at([i + 1, j + 1, k + 1]), want, "axis {a} face {q:?}");
                        }
                    }
                }
            }
        }
    }

    /// Rate of change of the grid's total momentum, ρ_g Σ_faces ε_f (u* − uⁿ) V / Δt, produced by
    /// the explicit momentum step of a gas at rest whose inlet faces are already blowing
    /// (p = 0, no drag): the momentum the inlets inject into the momentum equations.
    fn injected_momentum(s: &mut GasSolver, eps: f64, t: f64) -> [f64; 3] {
        let grid = s.grid.clone();
        let e = CellField::filled(&grid, eps);
        let zero = FaceFields::zeros(&grid);
        face_eps(&e.raw, &mut s.w.efn, grid.n, false);
        s.apply_boundary_values(t);
        let before = s.vel.clone();
        let dt = 1e-5;
        s.momentum_stage(dt, t, [&e, &e], &zero, &zero, false);
        std::array::from_fn(|a| {
            let (u0, u1, ef) = (before.raw(a), s.vel.raw(a), s.w.efn.raw(a));
            let (b, c) = other_axes(a);
            let mut sum = 0.0;
            for kc in 1..=grid.n[c] {
                for kb in 1..=grid.n[b] {
                    for ka in 2..=grid.n[a] {
                        let mut p = [0; 3];
                        p[a] = ka;
                        p[b] = kb;
                        p[c] = kc;
                        let i = u0.idx(p);
                        sum += ef.data[i] * (u1.data[i] - u0.data[i]);
                    }
                }
            }
            AIR.density * sum * grid.cell_volume() / dt
        })
    }

    /// Momentum flux ρ_g u_g² A_ty, for a tuyere smaller than a cell face, one spanning several,
    /// one on the x+ face (momentum towards −x), one blowing upwards from z-, and in a bed.
    #[test]
    fn tuyere_momentum_flux() {
        let full = Ramp::default();
        let cases = [
            (
                [10, 1, 12],
                [0.3, 0.03, 0.36],
                BoxFace::XMin,
                [0.0, 0.015, 0.1],
                0.008,
                1.0,
            ),
            (
                [20, 1, 24],
                [0.3, 0.03, 0.36],
                BoxFace::XMin,
                [0.0, 0.015, 0.1],
                0.03,
                1.0,
            ),
            (
                [12, 6, 12],
                [0.3, 0.3, 0.36],
                BoxFace::XMin,
                [0.0, 0.13, 0.1],
                0.08,
                1.0,
            ),
            (
                [12, 6, 12],
                [0.3, 0.3, 0.36],
                BoxFace::XMax,
                [0.3, 0.15, 0.2],
                0.05,
                1.0,
            ),
            (
                [8, 8, 12],
                [0.3, 0.3, 0.36],
                BoxFace::ZMin,
                [0.11, 0.17, 0.0],
                0.1,
                1.0,
            ),
            (
                [12, 6, 12],
                [0.3, 0.3, 0.36],
                BoxFace::XMin,
                [0.0, 0.13, 0.1],
                0.08,
                0.42,
            ),
        ];
        for (n, size, face, center, d, eps) in cases {
            let t = tuyere(face, center, d, full);
            let f = t.flow();
            let expected = AIR.density * f.velocity * f.velocity * f.area;
            let mut s = solver(n, size, &[t]);
            let m = injected_momentum(&mut s, eps, 1.0);
            let a = face.axis();
            let want = face.inward_sign() * expected;
            assert!(
                (m[a] - want).abs() < 1e-12 * expected,
                "{face} D = {d}: {} vs {want}",
                m[a]
            );
            for b in (0..3).filter(|&b| b != a) {
                assert!(m[b].abs() < 1e-12 * expected, "{face}: transverse {}", m[b]);
            }
            // The volume flux over the open face cells is V_act exactly.
            assert!((-s.boundary_volume_flux(face) - f.actual_volume_flow).abs() < 1e-15);
        }
    }

    /// During the ramp the velocity scales as s, the momentum flux as s².
    #[test]
    fn tuyere_momentum_scales_as_s_squared() {
        let ramp = Ramp {
            start: 0.5,
            duration: 0.2,
        };
        let t = tuyere(BoxFace::XMin, [0.0, 0.015, 0.1], 0.008, ramp);
        let f = t.flow();
        let mut s = solver([10, 1, 12], [0.3, 0.03, 0.36], &[t]);
        let m = injected_momentum(&mut s, 1.0, 0.55);
        let full = AIR.density * f.velocity * f.velocity * f.area;
        assert!((m[0] - full / 16.0).abs() < 1e-12 * full);
        assert!(
            (-s.boundary_volume_flux(BoxFace::XMin) - f.actual_volume_flow / 4.0).abs() < 1e-15
        );
        let mut before_start = solver([10, 1, 12], [0.3, 0.03, 0.36], &s.bcs.tuyeres);
        assert_eq!(injected_momentum(&mut before_start, 1.0, 0.4)[0], 0.0);
    }

    /// The shares of the opening over the face cells sum to one and match the exact areas.
    #[test]
    fn opening_shares() {
        let r = 0.01;
        let whole = disc_rect_area((0.0, 0.0), r, (-1.0, 1.0), (-1.0, 1.0));
        assert!((whole - std::f64::consts::PI * r * r).abs() < 1e-9 * whole);
        // A quarter disc.
        let q = disc_rect_area((0.0, 0.0), r, (0.0, 1.0), (0.0, 1.0));
        assert!((q - whole / 4.0).abs() < 1e-7 * whole);
        // The segment beyond x = r/2: r²(acos(1/2) − (1/2)√(3/4)).
        let seg = disc_rect_area((0.0, 0.0), r, (0.5 * r, 1.0), (-1.0, 1.0));
        let exact = r * r * ((0.5_f64).acos() - 0.5 * 0.75_f64.sqrt());
        assert!((seg - exact).abs() < 1e-6 * exact, "{seg} vs {exact}");
        let t = tuyere(BoxFace::XMin, [0.0, 0.13, 0.1], 0.08, Ramp::default());
        let s = solver([12, 6, 12], [0.3, 0.3, 0.36], &[t]);
        let shares: f64 = s.tuyeres[0].open.iter().map(|o| o.2).sum();
        assert!((shares - 1.0).abs() < 1e-14);
        assert!(s.tuyeres[0].open.len() > 4);
    }
}
