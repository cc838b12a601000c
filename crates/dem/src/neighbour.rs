//! Neighbour search: a cell list feeds a Verlet list with a skin.
//!
//! The list is a half list in compressed-row form: row `i` holds every slot `j > i` within
//! r_i + r_j + h_i + h_j, sorted. Each pair carries its tangential spring, so contact history lives
//! exactly as long as the pair is listed. A reverse index lets every particle gather the pairs
//! where it is the second partner, in a fixed order: that is what makes the forces bit-identical
//! for any thread count.
//!
//! Each particle has its own half-skin h_i (Verlet skin = h_i + h_j for a pair). It is the base
//! skin/2, grown for one of the fastest few that moved far over the previous list's life
//! ([`half_skin`]): in a raceway a few hundred particles in the jet move a hundred times faster
//! than the bed, and with one skin for all they alone would force a rebuild every few steps. Their
//! larger half-skins lengthen only their own rows, in the dilute cavity. The list is stale once
//! two particles may have closed the gap between them ([`NeighbourList::is_stale`]).

mod cells;

/// A stable counting sort: `items` gets the indices of `keys` grouped by key (each group in index
/// order) and `offsets[k]..offsets[k + 1]` the group of key k, for `buckets` keys. `fill` is
/// scratch, kept by the caller so that nothing is allocated per call.
fn bucket(
    keys: &[u32],
    buckets: usize,
    offsets: &mut Vec<u32>,
    items: &mut Vec<u32>,
    fill: &mut Vec<u32>,
) {
    offsets.clear();
    offsets.resize(buckets + 1, 0);
    for &k in keys {
        offsets[k as usize + 1] += 1;
    }
    for k in 0..buckets {
        offsets[k + 1] += offsets[k];
    }
    items.clear();
    items.resize(keys.len(), 0);
    fill.clear();
    fill.extend_from_slice(&offsets[..buckets]);
    for (i, &k) in keys.iter().enumerate() {
        let slot = &mut fill[k as usize];
        items[*slot as usize] = i as u32;
        *slot += 1;
    }
}

pub use cells::CellGrid;
use glam::DVec3;
use rayon::prelude::*;

/// Rows smaller than this are filled sequentially inside one rayon task.
const ROWS_PER_TASK: usize = 512;
/// Partners a row may have for a single search pass; monodisperse beds have at most about 8
/// within the skin (half of the 12 touching neighbours of close packing, plus a few), and a longer
/// row is searched a second time.
const ROW_CAPACITY: usize = 24;

/// A particle's half-skin may grow to this many times the base half-skin (skin/2): a fast
/// particle's pairs then reach 2.5 skins, a pair of fast ones 4.
const MAX_GROWTH: f64 = 4.0;
/// A particle that moved d over the previous list's life gets the base half-skin plus this many
/// times d, expecting to move about as far again: a particle that keeps its speed then no longer
/// decides when the list is rebuilt, and its half-skin grows from list to list up to the cap.
const LOOKAHEAD: f64 = 2.0;

/// At most this fraction of the particles, the fastest, get a grown half-skin. Growing a few
/// pays: they no longer trigger the rebuilds. Growing many does not: in a bed that moves as a
/// whole (pouring, settling) every particle moves about as far, the next fastest trigger the
/// rebuild just as soon, and every grown row is longer and searched farther.
const MAX_FAST_FRACTION: f64 = 1.0 / 64.0;

/// The half-skin of one of the fastest particles (`MAX_FAST_FRACTION`) that moved `moved`
/// since the last build, for base half-skin `h0`: h0 while LOOKAHEAD·moved ≤ h0, else
/// min(h0 + LOOKAHEAD·moved, MAX_GROWTH·h0); not a number gives the cap.
pub fn half_skin(h0: f64, moved: f64) -> f64 {
    if LOOKAHEAD * moved <= h0 {
        h0
    } else {
        (h0 + LOOKAHEAD * moved).min(MAX_GROWTH * h0)
    }
}

/// The Verlet half list with per-pair tangential history.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighbourList {
    skin: f64,
    /// Row `i` of the half list is `partner[offsets[i]..offsets[i+1]]`.
    pub offsets: Vec<u32>,
    pub partner: Vec<u32>,
    /// Row of each pair (its first particle), so pair loops need no row search.
    pub first: Vec<u32>,
    /// Tangential spring δ_t of each pair (docs/physics.md, "Particles and contacts"), zero while
    /// not in contact.
    pub history: Vec<DVec3>,
    /// Pairs where slot `j` is the partner: `rev_pairs[rev_offsets[j]..rev_offsets[j+1]]`.
    pub rev_offsets: Vec<u32>,
    pub rev_pairs: Vec<u32>,
    pos_at_build: Vec<DVec3>,
    pub grid: CellGrid,
    builds: u64,
    // Buffers of the previous list, kept to carry history over without allocating anew.
    old_offsets: Vec<u32>,
    old_partner: Vec<u32>,
    old_history: Vec<DVec3>,
    /// Half-skin h_i of each particle at the last build ([`half_skin`]).
    half_skin: Vec<f64>,
    /// Scratch of the reverse index: the next free place per particle.
    #[serde(skip)]
    rev_fill: Vec<u32>,
    /// Scratch of the search: [`ROW_CAPACITY`] places per row.
    #[serde(skip)]
    row_scratch: Vec<u32>,
    /// Scratch of the search: the particles with a grown half-skin, their positions, and a cell
    /// grid over them alone.
    #[serde(skip)]
    fast: Vec<u32>,
    #[serde(skip)]
    fast_pos: Vec<DVec3>,
    #[serde(skip)]
    fast_grid: CellGrid,
    /// Scratch of [`NeighbourList::set_half_skins`]: the displacements, partly sorted.
    #[serde(skip)]
    moved_scratch: Vec<f64>,
}

/// One row's search: slots j > i within r_i + r_j + h_i + h_j.
///
/// A slow particle (base half-skin) finds its slow partners in the 27 cells around it, and its
/// fast ones in the 27 cells of the fast particles' own grid, whose cells span any fast pair. A
/// fast particle searches the main grid as far as its reach. So every pair is found once, in the
/// row of its smaller slot.
struct Search<'a> {
    grid: &'a CellGrid,
    fast_grid: &'a CellGrid,
    fast: &'a [u32],
    pos: &'a [DVec3],
    radius: &'a [f64],
    half: &'a [f64],
    h0: f64,
    /// Largest radius plus largest half-skin: how far beyond its own r_i + h_i a row must look.
    reach: f64,
}

impl Search<'_> {
    #[inline]
    fn within(&self, i: usize, j: usize) -> bool {
        // h_i + h_j first: for two base half-skins that is the skin exactly.
        let r = self.radius[i] + self.radius[j] + (self.half[i] + self.half[j]);
        self.pos[i].distance_squared(self.pos[j]) < r * r
    }

    #[inline]
    fn row(&self, i: usize, mut f: impl FnMut(usize)) {
        let p = self.pos[i];
        if self.half[i] > self.h0 {
            let m = self
                .grid
                .cells_within(self.radius[i] + self.half[i] + self.reach);
            self.grid.for_each_within(p, m, |j| {
                if j > i && self.within(i, j) {
                    f(j);
                }
            });
            return;
        }
        self.grid.for_each_near(p, |j| {
            if j > i && self.half[j] <= self.h0 && self.within(i, j) {
                f(j);
            }
        });
        if !self.fast.is_empty() {
            self.fast_grid.for_each_near(p, |k| {
                let j = self.fast[k] as usize;
                if j > i && self.within(i, j) {
                    f(j);
                }
            });
        }
    }
}

impl NeighbourList {
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ..Default::default()
        }
    }

    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Changes the skin; the list is stale until the next [`NeighbourList::build`].
    pub fn set_skin(&mut self, skin: f64) {
        self.skin = skin;
    }

    pub fn builds(&self) -> u64 {
        self.builds
    }

    pub fn pairs(&self) -> usize {
        self.partner.len()
    }

    /// Whether the list may miss a contact, given the sum of the two largest excesses
    /// e_i = |x_i − x_i,build| − h_i since it was built: a pair left out was at least h_i + h_j
    /// beyond touching, and closing that gap takes e_i + e_j > 0. With uniform half-skins this is
    /// the two largest displacements against the skin (the usual criterion, twice the largest
    /// displacement against the skin, waits for no more than half as long when few particles move
    /// fast, as in a jet). NaN counts as stale.
    pub fn is_stale(&self, two_largest_excess: f64) -> bool {
        two_largest_excess.is_nan() || two_largest_excess > 0.0
    }

    pub fn pos_at_build(&self) -> &[DVec3] {
        &self.pos_at_build
    }

    /// Half-skin of each particle at the last build.
    pub fn half_skins(&self) -> &[f64] {
        &self.half_skin
    }

    /// Whether this list can belong to `n` particles: every index in range and every array as
    /// long as its partners say. A state read from a file is checked before it is stepped, since a
    /// length out of step would index out of bounds deep inside a pass.
    pub fn check(&self, n: usize) -> Result<(), String> {
        let pairs = self.partner.len();
        let rows_ok = self.offsets.len() == n + 1
            && self.offsets.first() == Some(&0)
            && self.offsets.last().map(|&o| o as usize) == Some(pairs)
            && self.offsets.windows(2).all(|w| w[0] <= w[1]);
        if !rows_ok {
            return Err(format!(
                "neighbour rows ({} offsets) do not fit {n} particles and {pairs} pairs",
                self.offsets.len()
            ));
        }
        if self.first.len() != pairs || self.history.len() != pairs {
            return Err(format!(
                "{pairs} pairs, but {} rows and {} springs",
                self.first.len(),
                self.history.len()
            ));
        }
        let in_range = |v: &[u32], bound: usize| v.iter().all(|&k| (k as usize) < bound);
        if !in_range(&self.partner, n) || !in_range(&self.first, n) {
            return Err(format!("a pair names a particle beyond the {n} there are"));
        }
        let rev_ok = self.rev_offsets.len() == n + 1
            && self.rev_pairs.len() == pairs
            && self.rev_offsets.last().map(|&o| o as usize) == Some(pairs)
            && self.rev_offsets.windows(2).all(|w| w[0] <= w[1])
            && in_range(&self.rev_pairs, pairs);
        if !rev_ok {
            return Err("the reverse pair index does not match the pairs".into());
        }
        if self.pos_at_build.len() != n || self.half_skin.len() != n {
            return Err(format!(
                "{} build positions and {} half-skins for {n} particles",
                self.pos_at_build.len(),
                self.half_skin.len()
            ));
        }
        if !(self.skin.is_finite() && self.skin > 0.0) {
            return Err(format!("skin {} is not a positive length", self.skin));
        }
        Ok(())
    }

    /// Rebuilds the list for `pos`/`radius` (already binned in `self.grid`).
    ///
    /// `old_of_new[k]` names the slot that particle `k` had when the previous list was built
    /// (`u32::MAX` for a new particle); `None` means slots did not change. History of every
    /// pair present in both lists is carried over.
    pub fn build(&mut self, pos: &[DVec3], radius: &[f64], old_of_new: Option<&[u32]>) {
        let n = pos.len();
        std::mem::swap(&mut self.offsets, &mut self.old_offsets);
        std::mem::swap(&mut self.partner, &mut self.old_partner);
        std::mem::swap(&mut self.history, &mut self.old_history);
        self.set_half_skins(pos, old_of_new);
        let (h0, reach) = self.bin_fast(pos, radius);
        let search = Search {
            grid: &self.grid,
            fast_grid: &self.fast_grid,
            fast: &self.fast,
            pos,
            radius,
            half: &self.half_skin,
            h0,
            reach,
        };
        search_rows(
            &search,
            &mut self.offsets,
            &mut self.row_scratch,
            &mut self.partner,
        );
        let total = self.partner.len();
        self.first.clear();
        self.first.resize(total, 0);
        for_each_row(&mut self.first, &self.offsets, 0, &|i, row| {
            row.fill(i as u32)
        });
        self.carry_springs(old_of_new);
        self.reverse_index(n);
        self.pos_at_build.clear();
        self.pos_at_build.extend_from_slice(pos);
        self.builds += 1;
    }

    /// The fast particles (a half-skin above the base) binned in their own grid; returns the
    /// base half-skin and the reach of a search, the largest radius plus the largest half-skin.
    fn bin_fast(&mut self, pos: &[DVec3], radius: &[f64]) -> (f64, f64) {
        let n = pos.len();
        let h0 = 0.5 * self.skin;
        let rmax = radius.iter().copied().fold(0.0, f64::max);
        let hmax = self.half_skin.iter().copied().fold(h0, f64::max);
        self.fast.clear();
        self.fast
            .extend((0..n as u32).filter(|&i| self.half_skin[i as usize] > h0));
        if !self.fast.is_empty() {
            self.fast_pos.clear();
            self.fast_pos
                .extend(self.fast.iter().map(|&i| pos[i as usize]));
            let (lo, hi) = self.grid.bounds();
            self.fast_grid
                .bin(&self.fast_pos, lo, hi, 2.0 * (rmax + hmax));
        }
        (h0, rmax + hmax)
    }

    /// The tangential springs of the pairs of the previous list carried over to the new one
    /// (zero for a new pair); `old_of_new` as in [`build`](Self::build).
    fn carry_springs(&mut self, old_of_new: Option<&[u32]>) {
        let total = self.partner.len();
        self.history.clear();
        self.history.resize(total, DVec3::ZERO);
        if self.old_partner.is_empty() {
            return;
        }
        let (old_offsets, old_partner, old_history) =
            (&self.old_offsets, &self.old_partner, &self.old_history);
        let lookup = |a: u32, b: u32| -> DVec3 {
            if a == u32::MAX || b == u32::MAX {
                return DVec3::ZERO;
            }
            let (a, b) = (a.min(b) as usize, a.max(b));
            if a + 1 >= old_offsets.len() {
                return DVec3::ZERO;
            }
            let range = old_offsets[a] as usize..old_offsets[a + 1] as usize;
            match old_partner[range.clone()].binary_search(&b) {
                Ok(k) => old_history[range.start + k],
                Err(_) => DVec3::ZERO,
            }
        };
        let (partner, offsets) = (&self.partner, &self.offsets);
        for_each_row(&mut self.history, offsets, 0, &|i, row| {
            let start = offsets[i] as usize;
            for (k, h) in row.iter_mut().enumerate() {
                let j = partner[start + k];
                *h = match old_of_new {
                    None => lookup(i as u32, j),
                    Some(map) => lookup(map[i], map[j as usize]),
                };
            }
        });
    }

    /// The reverse index of the pairs, in pair order so that gathers are deterministic.
    fn reverse_index(&mut self, n: usize) {
        let (offsets, items, fill) = (
            &mut self.rev_offsets,
            &mut self.rev_pairs,
            &mut self.rev_fill,
        );
        bucket(&self.partner, n, offsets, items, fill);
    }

    /// The half-skin of every particle from how far it moved since the last build (a new
    /// particle, or the first build: not at all): [`half_skin`] for the fastest
    /// [`MAX_FAST_FRACTION`] of them (those that moved farther than the next fastest), the base
    /// half-skin for the rest.
    fn set_half_skins(&mut self, pos: &[DVec3], old_of_new: Option<&[u32]>) {
        let (n, h0) = (pos.len(), 0.5 * self.skin);
        let old = &self.pos_at_build;
        self.half_skin.resize(n, 0.0);
        self.half_skin
            .par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, moved)| {
                let before = match old_of_new {
                    None => old.get(i),
                    Some(map) => old.get(map[i] as usize),
                };
                *moved = before.map_or(0.0, |&b| pos[i].distance(b));
            });
        // The fastest `k` moved farther than the (k + 1)-th largest displacement.
        let k = (n as f64 * MAX_FAST_FRACTION) as usize;
        let floor = if k == 0 {
            f64::INFINITY
        } else {
            self.moved_scratch.clone_from(&self.half_skin);
            *self
                .moved_scratch
                .select_nth_unstable_by(n - k - 1, f64::total_cmp)
                .1
        };
        self.half_skin
            .par_iter_mut()
            .with_min_len(1024)
            .for_each(|h| *h = if *h > floor { half_skin(h0, *h) } else { h0 });
    }
}

/// Runs `f(row, slice)` over the rows of a compressed-row buffer, splitting recursively so that
/// every task owns a disjoint slice. Safe code; the split points are the row offsets.
fn for_each_row<T: Send>(
    buf: &mut [T],
    offsets: &[u32],
    first_row: usize,
    f: &(impl Fn(usize, &mut [T]) + Sync),
) {
    let rows = offsets.len() - 1;
    if rows <= ROWS_PER_TASK {
        let mut rest = buf;
        for r in 0..rows {
            let len = (offsets[r + 1] - offsets[r]) as usize;
            let (row, tail) = rest.split_at_mut(len);
            f(first_row + r, row);
            rest = tail;
        }
        return;
    }
    let mid = rows / 2;
    let cut = (offsets[mid] - offsets[0]) as usize;
    let (left, right) = buf.split_at_mut(cut);
    rayon::join(
        || for_each_row(left, &offsets[..=mid], first_row, f),
        || for_each_row(right, &offsets[mid..], first_row + mid, f),
    );
}

/// Passes 1 and 2 of a build: each row searched once into a scratch of [`ROW_CAPACITY`] places
/// per row and sorted, the row lengths summed into `offsets`, then the rows copied into
/// `partner` (rows are disjoint, so in parallel); a row too long for the scratch (a large sphere
/// among small ones) is searched again.
fn search_rows(
    search: &Search<'_>,
    offsets: &mut Vec<u32>,
    row_scratch: &mut Vec<u32>,
    partner: &mut Vec<u32>,
) {
    let n = search.pos.len();
    offsets.clear();
    offsets.resize(n + 1, 0);
    row_scratch.resize(n * ROW_CAPACITY, 0);
    offsets[1..]
        .par_iter_mut()
        .zip(row_scratch.par_chunks_mut(ROW_CAPACITY))
        .enumerate()
        .with_min_len(64)
        .for_each(|(i, (count, row))| {
            let mut c = 0;
            search.row(i, |j| {
                if c < ROW_CAPACITY {
                    row[c] = j as u32;
                }
                c += 1;
            });
            row[..c.min(ROW_CAPACITY)].sort_unstable();
            *count = c as u32;
        });
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }

    // Pass 2: copy the rows into place (rows are disjoint, so in parallel); a row too long for
    // the scratch (a large sphere among small ones) is searched again.
    let total = offsets[n] as usize;
    partner.clear();
    partner.resize(total, 0);
    let scratch = &*row_scratch;
    for_each_row(partner, offsets, 0, &|i, row| {
        if row.len() <= ROW_CAPACITY {
            row.copy_from_slice(&scratch[i * ROW_CAPACITY..i * ROW_CAPACITY + row.len()]);
            return;
        }
        let mut k = 0;
        search.row(i, |j| {
            row[k] = j as u32;
            k += 1;
        });
        row.sort_unstable();
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Stale once the two largest excesses over the half-skins add up past zero; NaN is stale.
    #[test]
    fn stale_when_two_displacements_close_the_gap() {
        let nl = NeighbourList::new(6e-4);
        assert!(!nl.is_stale(-1e-4));
        assert!(!nl.is_stale(0.0));
        assert!(nl.is_stale(1e-12));
        assert!(nl.is_stale(f64::NAN));
    }

    /// The half-skin rule by hand, base h0 = 0.3 mm: the base until 2·moved exceeds it, then
    /// h0 + 2·moved, capped at 4·h0 = 1.2 mm.
    #[test]
    fn half_skin_hand_values() {
        let h0 = 3e-4;
        assert_eq!(half_skin(h0, 0.0), h0);
        assert_eq!(half_skin(h0, 1.5e-4), h0);
        assert!((half_skin(h0, 2e-4) - 7e-4).abs() < 1e-18);
        assert!((half_skin(h0, 4.5e-4) - 1.2e-3).abs() < 1e-18);
        assert!((half_skin(h0, 1.0) - 1.2e-3).abs() < 1e-18);
        assert!((half_skin(h0, f64::NAN) - 1.2e-3).abs() < 1e-18);
        assert_eq!(half_skin(0.0, 1.0), 0.0);
    }

    /// Every pair within r_i + r_j + h_i + h_j, by the O(N²) search.
    fn brute(pos: &[DVec3], radius: &[f64], half: &[f64]) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let r = radius[i] + radius[j] + (half[i] + half[j]);
                if pos[i].distance_squared(pos[j]) < r * r {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn listed(nl: &NeighbourList) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..nl.offsets.len() - 1 {
            for p in nl.offsets[i]..nl.offsets[i + 1] {
                v.push((i as u32, nl.partner[p as usize]));
            }
        }
        v
    }

    /// A large sphere (slot 0) among 200 small ones has more partners than a row's scratch holds
    /// (its row is searched a second time); the list is still exactly the O(N²) one.
    #[test]
    fn a_row_longer_than_the_scratch_is_searched_again() {
        let mut pos = vec![DVec3::splat(0.05)];
        let mut radius = vec![0.02];
        for k in 0..200u32 {
            // A golden-angle spiral on the big sphere's surface, just touching it.
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / 200.0;
            let phi = 2.399_963 * k as f64;
            let rho = (1.0 - z * z).sqrt();
            let dir = DVec3::new(rho * phi.cos(), rho * phi.sin(), z);
            pos.push(DVec3::splat(0.05) + 0.0209 * dir);
            radius.push(0.001);
        }
        let mut nl = NeighbourList::new(1e-4);
        nl.grid
            .bin(&pos, DVec3::ZERO, DVec3::splat(0.1), 0.021 + 1e-4 + 0.001);
        nl.build(&pos, &radius, None);
        assert!(
            nl.offsets[1] as usize > ROW_CAPACITY,
            "row 0 has {}",
            nl.offsets[1]
        );
        assert_eq!(listed(&nl), brute(&pos, &radius, &[5e-5; 201]));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The cell-list search finds exactly the pairs of an O(N²) search, polydisperse,
        /// including particles outside the binning box.
        #[test]
        fn matches_brute_force(
            pts in prop::collection::vec(
                ((-0.02f64..0.12, -0.02f64..0.12, -0.02f64..0.12), 0.002f64..0.008), 0..400),
            skin in 0.0f64..0.003,
        ) {
            let pos: Vec<DVec3> = pts.iter().map(|&((x, y, z), _)| DVec3::new(x, y, z)).collect();
            let radius: Vec<f64> = pts.iter().map(|&(_, r)| r).collect();
            let rmax = radius.iter().copied().fold(0.0, f64::max);
            let mut nl = NeighbourList::new(skin);
            nl.grid.bin(&pos, DVec3::ZERO, DVec3::splat(0.1), 2.0 * rmax + skin);
            nl.build(&pos, &radius, None);
            prop_assert!(nl.half_skins().iter().all(|&h| h == 0.5 * skin));
            prop_assert_eq!(listed(&nl), brute(&pos, &radius, &vec![0.5 * skin; pos.len()]));
            // Reverse index covers every pair exactly once.
            let mut seen = vec![0u32; nl.pairs()];
            for &p in &nl.rev_pairs { seen[p as usize] += 1; }
            prop_assert!(seen.iter().all(|&s| s == 1));
            for p in 0..nl.pairs() {
                let i = nl.first[p] as usize;
                prop_assert!(p >= nl.offsets[i] as usize && p < nl.offsets[i + 1] as usize);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// After the particles moved, each by its own distance (some a few skins, as in a jet),
        /// the rebuilt list has grown half-skins and is still exactly the O(N²) list for them.
        #[test]
        fn grown_half_skins_match_brute_force(
            pts in prop::collection::vec(
                ((0.0f64..0.1, 0.0f64..0.1, 0.0f64..0.1), 0.002f64..0.005,
                 (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 0.0f64..1.0), 0..400),
            skin in 1e-4f64..0.002,
        ) {
            let pos: Vec<DVec3> = pts.iter().map(|&((x, y, z), ..)| DVec3::new(x, y, z)).collect();
            let radius: Vec<f64> = pts.iter().map(|&(_, r, ..)| r).collect();
            let rmax = radius.iter().copied().fold(0.0, f64::max);
            let mut nl = NeighbourList::new(skin);
            nl.grid.bin(&pos, DVec3::ZERO, DVec3::splat(0.1), 2.0 * rmax + skin);
            nl.build(&pos, &radius, None);
            // A quarter of the particles move up to 3 skins, the rest up to a tenth of one.
            let moved: Vec<DVec3> = pts
                .iter()
                .zip(&pos)
                .map(|(&(_, _, (x, y, z), u), &p)| {
                    let far = if u < 0.25 { 3.0 } else { 0.1 };
                    p + far * skin * DVec3::new(x, y, z)
                })
                .collect();
            nl.grid.bin(&moved, DVec3::ZERO, DVec3::splat(0.1), 2.0 * rmax + skin);
            nl.build(&moved, &radius, None);
            let h0 = 0.5 * skin;
            let grown: Vec<usize> = (0..pos.len()).filter(|&i| nl.half_skins()[i] > h0).collect();
            prop_assert!(grown.len() as f64 <= pos.len() as f64 * MAX_FAST_FRACTION);
            for &i in &grown {
                prop_assert_eq!(nl.half_skins()[i], half_skin(h0, pos[i].distance(moved[i])));
            }
            prop_assert_eq!(listed(&nl), brute(&moved, &radius, nl.half_skins()));
        }
    }

    /// Only the fastest 1/64 grow their half-skins: of 640 particles (10 may grow), 3 moved 2
    /// skins, 20 moved 0.4 to 0.59 skins (2·moved above the base half-skin, skin/2), the rest
    /// nothing. The 3 and the 7 fastest of the 20 grow, by the hand rule; the others keep skin/2.
    #[test]
    fn only_the_fastest_grow_their_half_skins() {
        let skin = 6e-4;
        let pos: Vec<DVec3> = (0..640)
            .map(|k| DVec3::new((k % 16) as f64, ((k / 16) % 8) as f64, (k / 128) as f64) * 0.01)
            .collect();
        let radius = vec![0.003; 640];
        let mut nl = NeighbourList::new(skin);
        nl.grid.bin(&pos, DVec3::ZERO, DVec3::splat(0.2), 0.0066);
        nl.build(&pos, &radius, None);
        let moved = |k: usize| match k {
            0..=2 => 2.0 * skin,
            3..=22 => (0.4 + 0.01 * (k - 3) as f64) * skin,
            _ => 0.0,
        };
        let new: Vec<DVec3> = (0..640).map(|k| pos[k] + moved(k) * DVec3::X).collect();
        nl.grid.bin(&new, DVec3::ZERO, DVec3::splat(0.2), 0.0066);
        nl.build(&new, &radius, None);
        for k in 0..640 {
            let want = if k <= 2 || (16..=22).contains(&k) {
                half_skin(0.5 * skin, new[k].distance(pos[k]))
            } else {
                0.5 * skin
            };
            assert_eq!(nl.half_skins()[k], want, "particle {k}");
        }
        assert!(nl.half_skins()[0] > nl.half_skins()[22]);
        assert!(nl.half_skins()[22] > 0.5 * skin);
    }

    #[test]
    fn history_follows_a_permutation() {
        let pos = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.009, 0.0, 0.0),
            DVec3::new(0.05, 0.0, 0.0),
            DVec3::new(0.059, 0.0, 0.0),
        ];
        let radius = vec![0.005; 4];
        let mut nl = NeighbourList::new(0.001);
        nl.grid.bin(&pos, DVec3::ZERO, DVec3::splat(0.1), 0.011);
        nl.build(&pos, &radius, None);
        assert_eq!(listed(&nl), vec![(0, 1), (2, 3)]);
        nl.history[0] = DVec3::X;
        nl.history[1] = DVec3::Y;
        // Reverse the slots: new k = old 3-k.
        let map = [3u32, 2, 1, 0];
        let perm: Vec<DVec3> = map.iter().map(|&o| pos[o as usize]).collect();
        nl.grid.bin(&perm, DVec3::ZERO, DVec3::splat(0.1), 0.011);
        nl.build(&perm, &radius, Some(&map));
        assert_eq!(listed(&nl), vec![(0, 1), (2, 3)]);
        assert_eq!(nl.history, vec![DVec3::Y, DVec3::X]);
        // A new particle gets no history; a vanished one takes its history with it.
        let map = [u32::MAX, 1, 2, 3];
        nl.grid.bin(&perm, DVec3::ZERO, DVec3::splat(0.1), 0.011);
        nl.build(&perm, &radius, Some(&map));
        assert_eq!(nl.history, vec![DVec3::ZERO, DVec3::X]);
    }
}
