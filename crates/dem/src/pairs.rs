//! The pair pass: each pair of the half list is evaluated once and its force added to both
//! particles at once (Newton's third law), with no per-pair output to gather afterwards.
//!
//! Two particles of one pair may be handled by different threads, so the slots are cut into
//! blocks of consecutive slots at least as long as the longest reach j − i of a pair in a
//! spatially sorted list. A pair whose first particle is in block b then touches only blocks b
//! and b + 1: the even blocks run in parallel, then the odd ones, and each task writes to its
//! own two blocks alone. A pair that reaches farther (a particle appended since the last sort)
//! waits for a short serial pass at the end. The blocks depend on the list alone, so every sum
//! is taken in the same order on any number of threads.

use crate::neighbour::NeighbourList;
use glam::DVec3;
use rayon::prelude::*;
use std::marker::PhantomData;

mod kernel;

pub(crate) use kernel::ContactKernel;

/// Fewest slots in a block: a smaller block buys no parallelism and costs a task.
const MIN_BLOCK: usize = 256;

/// Blocks at least this many for a large system, so that two phases keep a few threads busy even
/// when one pair reaches far (the rest of such pairs go to the serial pass).
const MIN_BLOCKS: usize = 16;

/// What one pair hands to its two particles.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairOut {
    /// Force on the first particle; the second gets the opposite.
    pub force: DVec3,
    /// n × F_t: torque per unit lever arm, the same for both particles (paper eq. 8).
    pub arm: DVec3,
    /// Energy dissipated this step (paper eq. 19), shared half and half.
    pub dissipated: f64,
}

/// The sums over a particle's pairs, one cache line per particle so that a scatter writes one.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct Acc {
    pub force: DVec3,
    pub arm: DVec3,
    /// Twice the particle's share of the pair dissipation.
    pub dissipated: f64,
}

impl Acc {
    #[inline(always)]
    fn add(&mut self, o: &PairOut) {
        self.force += o.force;
        self.arm += o.arm;
        self.dissipated += o.dissipated;
    }

    /// The partner's share: the opposite force, the same lever (r_j n × F_t under −F_t along −n).
    #[inline(always)]
    fn add_partner(&mut self, o: &PairOut) {
        self.force -= o.force;
        self.arm += o.arm;
        self.dissipated += o.dissipated;
    }
}

/// How the slots are cut into blocks for the current list.
#[derive(Debug, Clone, Default)]
pub(crate) struct Blocks {
    len: usize,
    /// Pairs whose partner lies beyond the first particle's next block, in list order.
    far: Vec<u32>,
}

impl Blocks {
    /// Cuts `n` slots for the list `nl` (after every build).
    pub fn plan(&mut self, nl: &NeighbourList, n: usize) {
        let span = (nl.first.iter().zip(&nl.partner))
            .map(|(&i, &j)| (j - i) as usize)
            .max()
            .unwrap_or(0);
        let cap = n.div_ceil(MIN_BLOCKS).max(MIN_BLOCK);
        self.len = (span + 1).clamp(MIN_BLOCK, cap);
        let len = self.len;
        self.far.clear();
        self.far.extend(
            (nl.first.iter().zip(&nl.partner))
                .enumerate()
                .filter(|&(_, (&i, &j))| j as usize >= (i as usize / len + 2) * len)
                .map(|(q, _)| q as u32),
        );
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    #[cfg(test)]
    pub fn far(&self) -> &[u32] {
        &self.far
    }
}

/// Mutable access to distinct elements of one slice from several tasks.
struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _slice: PhantomData<&'a mut [T]>,
}

// SAFETY: `Disjoint` hands out `&mut T` only through `get`, whose callers touch distinct indices.
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    fn new(slice: &'a mut [T]) -> Self {
        Self {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
            _slice: PhantomData,
        }
    }

    /// # Safety
    /// No two live references from `get` may name the same index.
    #[allow(clippy::mut_from_ref)]
    #[inline(always)]
    unsafe fn get(&self, q: usize) -> &mut T {
        debug_assert!(q < self.len);
        // SAFETY: in bounds (pair indices come from the list), distinct by the caller's contract.
        unsafe { &mut *self.ptr.add(q) }
    }

    /// # Safety
    /// No two live references from `get` or `slice` may share an index.
    #[allow(clippy::mut_from_ref)]
    #[inline(always)]
    unsafe fn slice(&self, start: usize, len: usize) -> &mut [T] {
        debug_assert!(start + len <= self.len);
        // SAFETY: in bounds, and disjoint by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), len) }
    }
}

/// What the pair pass runs on the pairs of the list.
pub(crate) trait PairKernel: Sync {
    /// Pair q = (i, j), i < j, with its tangential spring.
    fn one(&self, i: usize, j: usize, q: usize, hist: &mut DVec3) -> PairOut;

    /// The pairs q0 + k for k in `sel` (ascending), each with its spring `hist[k]`: the same
    /// outputs as [`PairKernel::one`] pair by pair, however they are grouped. Returns how many
    /// of `sel` to add to the sums, having moved those to its front in order and written their
    /// `out[k]`; the others' outputs are all +0, which would change no sum (a sum that starts at
    /// +0 never becomes −0).
    fn batch(
        &self,
        q0: usize,
        sel: &mut [u8],
        list: List,
        hist: &mut [DVec3],
        out: &mut [PairOut],
    ) -> usize {
        for &k in sel.iter() {
            let (k, q) = (k as usize, q0 + k as usize);
            let (i, j) = list.pair(q);
            out[k] = self.one(i, j, q, &mut hist[k]);
        }
        sel.len()
    }
}

/// The two particles of every pair of the list.
#[derive(Clone, Copy)]
pub(crate) struct List<'a> {
    first: &'a [u32],
    partner: &'a [u32],
}

impl List<'_> {
    #[inline(always)]
    pub fn pair(&self, q: usize) -> (usize, usize) {
        (self.first[q] as usize, self.partner[q] as usize)
    }
}

/// Consecutive pairs handed to [`PairKernel::batch`] at once (at most 256, so that an offset
/// fits a byte).
pub(crate) const BATCH: usize = 64;

/// Runs `kernel` on every pair q = (i, j) of `nl` and adds its output to `acc[i]` and `acc[j]`,
/// in list order; `acc` is `n` long and holds the sums on return.
pub(crate) fn accumulate<K: PairKernel>(
    blocks: &Blocks,
    nl: &mut NeighbourList,
    acc: &mut [Acc],
    kernel: &K,
) {
    let n = acc.len();
    let b = blocks.len;
    let offsets = &nl.offsets;
    let list = List {
        first: &nl.first,
        partner: &nl.partner,
    };
    let history = Disjoint::new(&mut nl.history);
    for parity in 0..2 {
        let start = (parity * b).min(n);
        acc[start..]
            .par_chunks_mut(2 * b)
            .enumerate()
            .for_each(|(k, window)| {
                let base = start + 2 * k * b;
                let rows = offsets[base] as usize..offsets[(base + b).min(n)] as usize;
                let mut out = [PairOut::default(); BATCH];
                let mut sel = [0u8; BATCH];
                for q0 in rows.clone().step_by(BATCH) {
                    let len = BATCH.min(rows.end - q0);
                    // A pair reaching past this task's two blocks waits for the serial pass.
                    let mut count = 0;
                    for (k, &j) in list.partner[q0..q0 + len].iter().enumerate() {
                        sel[count] = k as u8;
                        count += usize::from((j as usize - base) < window.len());
                    }
                    // SAFETY: pairs q0..q0 + len lie in rows of this task's block alone.
                    let hist = unsafe { history.slice(q0, len) };
                    let kept = kernel.batch(q0, &mut sel[..count], list, hist, &mut out);
                    for &k in &sel[..kept] {
                        let (i, j) = list.pair(q0 + k as usize);
                        let o = &out[k as usize];
                        window[i - base].add(o);
                        window[j - base].add_partner(o);
                    }
                }
            });
    }
    for &q in &blocks.far {
        let q = q as usize;
        let (i, j) = list.pair(q);
        // SAFETY: the parallel phases are over, so this is the only reference.
        let out = kernel.one(i, j, q, unsafe { history.get(q) });
        acc[i].add(&out);
        acc[j].add_partner(&out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A list with rows as given: `rows[i]` are the partners j > i of slot i.
    fn list(rows: &[&[u32]]) -> NeighbourList {
        let mut nl = NeighbourList::new(0.0);
        nl.offsets = vec![0];
        for (i, row) in rows.iter().enumerate() {
            nl.partner.extend_from_slice(row);
            nl.first.extend(std::iter::repeat_n(i as u32, row.len()));
            nl.offsets.push(nl.partner.len() as u32);
        }
        nl.history = vec![DVec3::ZERO; nl.partner.len()];
        nl
    }

    /// A kernel of one closure, pair by pair.
    struct Each<F>(F);

    impl<F: Fn(usize, usize, usize, &mut DVec3) -> PairOut + Sync> PairKernel for Each<F> {
        fn one(&self, i: usize, j: usize, q: usize, hist: &mut DVec3) -> PairOut {
            (self.0)(i, j, q, hist)
        }
    }

    /// A pair's output that names the pair: force (q+1, i, j), arm (1, 0, 0), dissipation 1.
    fn tag(i: usize, j: usize, q: usize, h: &mut DVec3) -> PairOut {
        h.x += 1.0;
        PairOut {
            force: DVec3::new(q as f64 + 1.0, i as f64, j as f64),
            arm: DVec3::X,
            dissipated: 1.0,
        }
    }

    /// The sums by brute force, pair by pair.
    fn brute(nl: &NeighbourList, n: usize) -> Vec<Acc> {
        let mut acc = vec![Acc::default(); n];
        for q in 0..nl.partner.len() {
            let (i, j) = (nl.first[q] as usize, nl.partner[q] as usize);
            let mut spring = DVec3::ZERO;
            let out = tag(i, j, q, &mut spring);
            acc[i].add(&out);
            acc[j].add_partner(&out);
        }
        acc
    }

    /// A chain of n slots where each pairs with the next `reach` ones, plus one far pair.
    fn chain(n: usize, reach: usize) -> NeighbourList {
        let rows: Vec<Vec<u32>> = (0..n)
            .map(|i| {
                let mut r: Vec<u32> = (i + 1..(i + 1 + reach).min(n)).map(|j| j as u32).collect();
                if i == 3 {
                    r.push((n - 1) as u32);
                    r.dedup();
                }
                r
            })
            .collect();
        let refs: Vec<&[u32]> = rows.iter().map(|r| r.as_slice()).collect();
        list(&refs)
    }

    #[test]
    fn every_pair_is_counted_once_on_both_particles() {
        let n = 5000;
        let mut nl = chain(n, 300);
        let mut blocks = Blocks::default();
        blocks.plan(&nl, n);
        assert_eq!(
            blocks.len(),
            5000usize.div_ceil(MIN_BLOCKS),
            "capped by the far pair"
        );
        assert_eq!(
            blocks.far().len(),
            1,
            "the pair (3, n−1) reaches past the next block"
        );
        let mut acc = vec![Acc::default(); n];
        accumulate(&blocks, &mut nl, &mut acc, &Each(tag));
        let want = brute(&nl, n);
        for (a, w) in acc.iter().zip(&want) {
            // Integer-valued sums below 2^53 are exact in any order.
            assert_eq!(a.force, w.force);
            assert_eq!(a.arm, w.arm);
            assert_eq!(a.dissipated, w.dissipated);
        }
        assert!(
            nl.history.iter().all(|h| h.x == 1.0),
            "each spring visited once"
        );
    }

    #[test]
    fn sums_do_not_depend_on_the_thread_count() {
        let n = 20_000;
        let mut nl = chain(n, 40);
        // Values that round differently in another order.
        let kernel = |i: usize, j: usize, q: usize, _: &mut DVec3| PairOut {
            force: DVec3::splat(1.0 / (q as f64 + 3.0) + (i as f64).sqrt()),
            arm: DVec3::splat((j as f64).ln()),
            dissipated: 0.1 * q as f64,
        };
        let mut blocks = Blocks::default();
        blocks.plan(&nl, n);
        let run = |threads: usize, nl: &mut NeighbourList| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut acc = vec![Acc::default(); n];
            pool.install(|| accumulate(&blocks, nl, &mut acc, &Each(kernel)));
            acc
        };
        let one = run(1, &mut nl);
        let three = run(3, &mut nl);
        for (a, b) in one.iter().zip(&three) {
            assert_eq!(
                a.force.to_array().map(f64::to_bits),
                b.force.to_array().map(f64::to_bits)
            );
            assert_eq!(
                a.arm.to_array().map(f64::to_bits),
                b.arm.to_array().map(f64::to_bits)
            );
            assert_eq!(a.dissipated.to_bits(), b.dissipated.to_bits());
        }
    }

    #[test]
    fn a_small_system_is_one_block() {
        let n = 10;
        let mut nl = chain(n, 9);
        let mut blocks = Blocks::default();
        blocks.plan(&nl, n);
        assert_eq!(blocks.len(), MIN_BLOCK);
        assert!(blocks.far().is_empty());
        let mut acc = vec![Acc::default(); n];
        accumulate(&blocks, &mut nl, &mut acc, &Each(tag));
        let want = brute(&nl, n);
        for (a, w) in acc.iter().zip(&want) {
            assert_eq!(a.force, w.force);
        }
    }
}
