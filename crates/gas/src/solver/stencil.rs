//! Small pieces the solver's stages share: neighbour indices, the donor-cell blend, ghost cells
//! and boundary planes, face voidage, the first bad value and a loop over planes.

use super::*;

#[inline]
pub(super) fn plus(mut p: [usize; 3], a: usize) -> [usize; 3] {
    p[a] += 1;
    p
}

#[inline]
pub(super) fn minus(mut p: [usize; 3], a: usize) -> [usize; 3] {
    p[a] -= 1;
    p
}

/// SOLA's blended donor-cell flux m·û, with û = ½(lo + hi) + ½α·sign(m)(lo − hi); `lo` is the
/// value on the negative side of the flux surface.
#[inline]
pub(super) fn donor(m: f64, lo: f64, hi: f64, alpha: f64) -> f64 {
    let s = if m >= 0.0 { 1.0 } else { -1.0 };
    m * (0.5 * (lo + hi) + 0.5 * alpha * s * (lo - hi))
}

/// |d| for a running maximum, with NaN counted as infinite so it can never pass a test.
#[inline]
pub(super) fn max_abs(m: f64, d: f64) -> f64 {
    let a = if d.is_nan() { f64::INFINITY } else { d.abs() };
    if a > m {
        a
    } else {
        m
    }
}

/// Area of the disc of centre (cx, cy) and radius r inside [x0, x1]×[y0, y1], by the midpoint rule
/// in θ (x = cx + r sin θ), which removes the square-root singularity at the rim.
pub(super) fn disc_rect_area(c: (f64, f64), r: f64, x: (f64, f64), y: (f64, f64)) -> f64 {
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
pub(super) fn mobile_range(n: usize, outlet_lo: bool, outlet_hi: bool) -> (usize, usize) {
    (
        if outlet_lo { 1 } else { 2 },
        if outlet_hi { n + 1 } else { n },
    )
}

/// Fills the ghost layers of a face field of axis `a`: beyond the boundary faces along `a` a copy
/// of the boundary value; across the other axes a copy (free slip, outlets) or zero where
/// `zero_tangential` marks the box face.
pub(super) fn fill_face_ghosts(r: &mut Raw, a: usize, n: [usize; 3], zero_tangential: [bool; 6]) {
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
pub(super) fn fill_pressure_ghosts(p: &mut Raw, n: [usize; 3], faces: &[FaceBc; 6]) {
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
pub(super) fn face_eps(eps: &Raw, out: &mut FaceFields, n: [usize; 3], parallel: bool) {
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
pub(super) fn first_bad(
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

/// Fewest z-planes per parallel task: a plane of the laboratory grid (50 × 5 cells) is a few
/// microseconds of work, not much more than handing out a task. In the coupled bench, 3 planes
/// per task gave the pressure iteration 0.71–0.74 s against 0.74–0.77 s for single planes, and 8
/// gave 0.83–0.90 s (too few tasks to balance two threads).
pub(super) const PLANES_PER_TASK: usize = 3;

/// Runs `body(plane_index, plane)` over the z-planes of `data`, in parallel or not; the work per
/// plane is the same either way, so the result is too.
pub(super) fn for_planes<F>(data: &mut [f64], plane: usize, parallel: bool, body: F)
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
