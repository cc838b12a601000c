//! Seeded random, non-overlapping placement of particles in a region.
//!
//! A fill is random sequential addition (RSA): candidate centres are drawn uniformly and kept when
//! they clear every sphere placed so far. Its positions have no order, so the bed they settle
//! into is a random packing (solids near 0.6), as a poured bed is. RSA jams near 38% solids and
//! slows long before, so a region asked to hold more than [`RANDOM_SOLIDS`] is filled from the
//! sites of a face-centred cubic lattice instead, with the widest spacing that offers enough free
//! sites, each site moved by a random vector shorter than half the spare gap: any solids fraction
//! up to ~70% is reachable, but such a bed keeps the lattice's order and settles into a crystal
//! (solids near 0.66), which is why [`crate::scenario::Scenario::warnings`] warns of it.

use glam::DVec3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Highest solids fraction of a region that random sequential addition is asked to reach.
pub const RANDOM_SOLIDS: f64 = 0.32;

/// Candidates drawn per particle asked for before random addition gives way to the lattice.
const ATTEMPTS_PER_PARTICLE: usize = 400;

/// Solids fraction that `count` spheres of diameter `d` take of the box [lo, hi].
pub fn solids_fraction(lo: DVec3, hi: DVec3, d: f64, count: usize) -> f64 {
    let volume = (hi - lo).max(DVec3::ZERO).element_product();
    count as f64 * std::f64::consts::PI * d * d * d / 6.0 / volume
}

/// Why a fill could not be placed.
#[derive(Debug, Clone, PartialEq)]
pub struct FillError {
    pub free_sites: usize,
}

/// Centres of `count` spheres of diameter `d` inside [lo, hi] (whole spheres inside), not
/// overlapping `existing` (centre, radius) spheres, drawn from the seeded generator.
pub fn fill_region(
    lo: DVec3,
    hi: DVec3,
    d: f64,
    count: usize,
    existing: &[(DVec3, f64)],
    seed: u64,
) -> Result<Vec<DVec3>, FillError> {
    let r = 0.5 * d;
    let (a, b) = (lo + DVec3::splat(r), hi - DVec3::splat(r));
    if count == 0 {
        return Ok(Vec::new());
    }
    if a.cmpgt(b).any() {
        return Err(FillError { free_sites: 0 });
    }
    let blocker = Blockers::new(existing, d);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    if solids_fraction(lo, hi, d, count) <= RANDOM_SOLIDS {
        if let Some(sites) = random_sites(a, b, d, count, &blocker, &mut rng) {
            return Ok(sites);
        }
    }
    // Widest spacing first: the volume per particle sets an upper bound.
    let volume = (b - a + DVec3::splat(d)).element_product();
    let mut spacing = ((volume / count as f64) * std::f64::consts::SQRT_2).cbrt() * 1.2;
    spacing = spacing.max(d * 1.0001);
    let mut best = 0;
    loop {
        // A site is moved by up to half the spare gap, so it must clear the others by that much.
        let reach = r + 0.5 * (spacing - d);
        let sites = fcc_sites(a, b, spacing, |p| !blocker.blocks(p, reach));
        best = best.max(sites.len());
        if sites.len() >= count {
            return Ok(pick(sites, count, spacing - d, a, b, &mut rng));
        }
        if spacing <= d * 1.0001 {
            return Err(FillError { free_sites: best });
        }
        spacing = (spacing * 0.99).max(d * 1.0001);
    }
}

/// Random subset of `sites`, each jittered inside a ball of radius `spare`/2 and kept in [a, b].
fn pick(
    mut sites: Vec<DVec3>,
    count: usize,
    spare: f64,
    a: DVec3,
    b: DVec3,
    rng: &mut ChaCha8Rng,
) -> Vec<DVec3> {
    let (chosen, _) = sites.partial_shuffle(rng, count);
    let radius = 0.5 * spare * 0.999;
    let mut out: Vec<DVec3> = chosen
        .iter()
        .map(|&s| {
            let j = loop {
                let v = DVec3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                );
                if v.length_squared() <= 1.0 {
                    break v;
                }
            };
            (s + radius * j).clamp(a, b)
        })
        .collect();
    bottom_up(&mut out);
    out
}

/// Fill bottom-up in id order: ids then read like a pour.
fn bottom_up(out: &mut [DVec3]) {
    out.sort_by(|p, q| {
        p.z.total_cmp(&q.z)
            .then(p.y.total_cmp(&q.y))
            .then(p.x.total_cmp(&q.x))
    });
}

/// Random sequential addition of `count` centres in [a, b], clear of each other by `d` and of
/// `blocker`; `None` when the attempt budget runs out first.
fn random_sites(
    a: DVec3,
    b: DVec3,
    d: f64,
    count: usize,
    blocker: &Blockers,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<DVec3>> {
    // Cells of at least d, so that a sphere can only touch the 27 around its own; not more cells
    // than the count calls for, or a few particles in a huge region would sweep a huge grid.
    let span = (b - a).max(DVec3::splat(f64::MIN_POSITIVE));
    let most = (8 * count).max(4096) as f64;
    let cell = d.max((span.element_product() / most).cbrt());
    let n = (span / cell).floor().as_uvec3() + glam::UVec3::ONE;
    let (nx, ny, nz) = (n.x as usize, n.y as usize, n.z as usize);
    let index = |p: DVec3| {
        let c = ((p - a) / cell)
            .floor()
            .as_uvec3()
            .min(n - glam::UVec3::ONE);
        (c.x as usize, c.y as usize, c.z as usize)
    };
    const NONE: u32 = u32::MAX;
    let mut head = vec![NONE; nx * ny * nz];
    let mut next: Vec<u32> = Vec::with_capacity(count);
    let mut out: Vec<DVec3> = Vec::with_capacity(count);
    let d2 = d * d;
    for _ in 0..count.saturating_mul(ATTEMPTS_PER_PARTICLE) {
        if out.len() == count {
            break;
        }
        let p = DVec3::new(
            sample(rng, a.x, b.x),
            sample(rng, a.y, b.y),
            sample(rng, a.z, b.z),
        );
        let (i, j, k) = index(p);
        let clear = (k.saturating_sub(1)..(k + 2).min(nz)).all(|kk| {
            (j.saturating_sub(1)..(j + 2).min(ny)).all(|jj| {
                (i.saturating_sub(1)..(i + 2).min(nx)).all(|ii| {
                    let mut q = head[(kk * ny + jj) * nx + ii];
                    while q != NONE {
                        if out[q as usize].distance_squared(p) < d2 {
                            return false;
                        }
                        q = next[q as usize];
                    }
                    true
                })
            })
        });
        if !clear || blocker.blocks(p, 0.5 * d) {
            continue;
        }
        let c = (k * ny + j) * nx + i;
        next.push(head[c]);
        head[c] = out.len() as u32;
        out.push(p);
    }
    if out.len() < count {
        return None;
    }
    bottom_up(&mut out);
    Some(out)
}

/// Uniform in [lo, hi]; a flat region (lo = hi) gives lo.
fn sample(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.gen_range(lo..=hi)
    } else {
        lo
    }
}

/// FCC lattice points with nearest-neighbour distance `s` inside [a, b], where `keep` holds.
fn fcc_sites(a: DVec3, b: DVec3, s: f64, keep: impl Fn(DVec3) -> bool) -> Vec<DVec3> {
    let c = s * std::f64::consts::SQRT_2; // cubic cell edge
    let basis = [
        DVec3::ZERO,
        DVec3::new(0.5, 0.5, 0.0),
        DVec3::new(0.5, 0.0, 0.5),
        DVec3::new(0.0, 0.5, 0.5),
    ];
    let n = ((b - a) / c).floor().as_uvec3() + glam::UVec3::ONE;
    // Centre the lattice in the region so the spare room is shared by both sides.
    let used = DVec3::new(
        (n.x as f64 - 0.5) * c,
        (n.y as f64 - 0.5) * c,
        (n.z as f64 - 0.5) * c,
    );
    let offset = a + ((b - a - used) * 0.5).max(DVec3::ZERO);
    let mut out = Vec::new();
    for k in 0..=n.z {
        for j in 0..=n.y {
            for i in 0..=n.x {
                for o in basis {
                    let p = offset + (DVec3::new(i as f64, j as f64, k as f64) + o) * c;
                    let p = DVec3::new(
                        if b.x == a.x { a.x } else { p.x },
                        if b.y == a.y { a.y } else { p.y },
                        if b.z == a.z { a.z } else { p.z },
                    );
                    if p.cmpge(a).all() && p.cmple(b).all() && keep(p) {
                        out.push(p);
                    }
                }
            }
        }
    }
    out.sort_by(|p, q| {
        p.x.total_cmp(&q.x)
            .then(p.y.total_cmp(&q.y))
            .then(p.z.total_cmp(&q.z))
    });
    out.dedup();
    out
}

/// Spheres already placed, hashed on a grid for fast overlap queries.
struct Blockers<'a> {
    spheres: &'a [(DVec3, f64)],
    cell: f64,
    map: std::collections::BTreeMap<(i64, i64, i64), Vec<usize>>,
    rmax: f64,
}

impl<'a> Blockers<'a> {
    fn new(spheres: &'a [(DVec3, f64)], d: f64) -> Self {
        let rmax = spheres.iter().map(|s| s.1).fold(0.0, f64::max);
        let cell = (2.0 * rmax).max(d);
        let mut map: std::collections::BTreeMap<_, Vec<usize>> = Default::default();
        for (k, (c, _)) in spheres.iter().enumerate() {
            map.entry(Self::key(*c, cell)).or_default().push(k);
        }
        Self {
            spheres,
            cell,
            map,
            rmax,
        }
    }

    fn key(p: DVec3, cell: f64) -> (i64, i64, i64) {
        let k = (p / cell).floor();
        (k.x as i64, k.y as i64, k.z as i64)
    }

    fn blocks(&self, p: DVec3, r: f64) -> bool {
        if self.spheres.is_empty() {
            return false;
        }
        let reach = ((r + self.rmax) / self.cell).ceil() as i64;
        let (x, y, z) = Self::key(p, self.cell);
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    if let Some(list) = self.map.get(&(x + dx, y + dy, z + dz)) {
                        for &k in list {
                            let (c, rc) = self.spheres[k];
                            if c.distance_squared(p) < (r + rc) * (r + rc) {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn min_gap(ps: &[DVec3], d: f64) -> f64 {
        let mut g = f64::INFINITY;
        for i in 0..ps.len() {
            for j in i + 1..ps.len() {
                g = g.min(ps[i].distance(ps[j]) - d);
            }
        }
        g
    }

    #[test]
    fn dense_fill_in_a_slot_does_not_overlap() {
        // The contract's example density: 50% solids in a 5-particle-deep slot.
        let (lo, hi, d) = (DVec3::ZERO, DVec3::new(0.06, 0.03, 0.1), 0.006);
        let volume = 0.06 * 0.03 * 0.1;
        let count = (0.5 * volume / (std::f64::consts::PI * d * d * d / 6.0)) as usize;
        let ps = fill_region(lo, hi, d, count, &[], 1).unwrap();
        assert_eq!(ps.len(), count);
        assert!(min_gap(&ps, d) > 0.0);
        let r = 0.5 * d;
        assert!(ps
            .iter()
            .all(|p| p.cmpge(lo + r).all() && p.cmple(hi - r).all()));
    }

    #[test]
    fn same_seed_same_fill_other_seed_other_fill() {
        let (lo, hi) = (DVec3::ZERO, DVec3::splat(0.05));
        let a = fill_region(lo, hi, 0.005, 100, &[], 7).unwrap();
        assert_eq!(a, fill_region(lo, hi, 0.005, 100, &[], 7).unwrap());
        assert_ne!(a, fill_region(lo, hi, 0.005, 100, &[], 8).unwrap());
    }

    #[test]
    fn avoids_existing_particles_and_reports_overfull() {
        let (lo, hi, d) = (DVec3::ZERO, DVec3::splat(0.03), 0.006);
        let existing = [(DVec3::splat(0.015), 0.006)];
        let ps = fill_region(lo, hi, d, 20, &existing, 3).unwrap();
        assert!(ps.iter().all(|p| p.distance(existing[0].0) >= 0.009));
        // Sparse spheres already in the box, as a feed finds a bed surface: the jittered new ones
        // clear every one of them, for many seeds.
        let old: Vec<(DVec3, f64)> = fill_region(lo, hi, d, 12, &[], 9)
            .unwrap()
            .into_iter()
            .map(|p| (p, 0.5 * d))
            .collect();
        for seed in 0..50 {
            let ps = fill_region(lo, hi, d, 15, &old, seed).unwrap();
            let gap = ps
                .iter()
                .flat_map(|p| old.iter().map(move |(q, rq)| p.distance(*q) - 0.5 * d - rq))
                .fold(f64::INFINITY, f64::min);
            assert!(gap >= 0.0, "seed {seed}: overlap {gap}");
        }
        let err = fill_region(lo, hi, d, 10_000, &[], 3).unwrap_err();
        assert!(err.free_sites > 0 && err.free_sites < 10_000);
    }

    #[test]
    fn a_hundred_thousand_particles_fill_fast_enough() {
        let ps = fill_region(
            DVec3::ZERO,
            DVec3::new(0.5, 0.1, 0.6),
            0.006,
            100_000,
            &[],
            1,
        )
        .unwrap();
        assert_eq!(ps.len(), 100_000);
    }
}
