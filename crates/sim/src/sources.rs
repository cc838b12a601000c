//! Sources and sinks in the run (docs/physics.md, "Sources, sinks and fixed beds"): `[[discharge]]`
//! and `[[consume]]` take particles out at a mass rate, `[[feed]]` puts them in to keep the bed top
//! at the stock level.
//!
//! They act every [`INTERVAL`] of simulated time, at the first DEM step within half a step of
//! each multiple of it, before that step. The gas sees the change at its next step: until then
//! new particles feel no gas force, and the drag the last gas step paid for a removed particle
//! goes with it (at most one sub-cycle). The gas takes what they remove or add as converted in
//! place, not as solid that moved, so a removal drives no flow ([`Coupling::convert_solids`]). Everything is sequential and keyed on particle ids and
//! positions, never on slots, so the result is the same for any thread count.
//!
//! **Sinks.** Each keeps a mass budget, rate × the time since its `start`. At each action it lists
//! the particles whose centres lie in its box (inclusive) and removes them in order while the
//! budget covers the next one, paying for each with its mass. A discharge takes the lowest
//! centre first (ties by id): the outlet is at the bottom of its box. A consume takes them in a
//! seeded random order (from `run.seed`, the sink and the action) from its zone: the raceway and
//! the cells around it ([`crate::raceway::burn_zone`]), where combustion burns coke, or the whole
//! box. Sinks act in file order, discharges before
//! consumes; a particle in two boxes goes to the first. If the box holds too little, the budget
//! carries over, so the mean rate is kept as soon as particles arrive.
//!
//! **Feeds.** The *column* of a feed is its box's x–y extent, over the whole height, split into
//! bins of at least [`BIN_DIAMETERS`] fed diameters d on a side. A bin's top is the top z + r of
//! its k-th highest particle (by centre), k half the particles of one layer over the bin
//! (a/d², a its area), or the bottom of the particles' box if it holds fewer: a particle bouncing
//! above the bed, or a gap in the top layer, does not move it, and it lies within a diameter of
//! the surface. The bed top is the mean over the bins, so a crater over a discharge lowers it as
//! it should. The particles of the feed's latest batch are left out of that measure while they
//! fall and settle; instead their volume counts as bed already there, V/(A φ) with A the column's
//! area and φ = [`PACKED_SOLIDS`]. When the bed top so measured is below the stock level, the
//! feed adds the particles that raise it to the level, n = ⌈(level − top) A φ / V_p⌉, placed at
//! rest without overlap ([`crate::fill::fill_region`], seeded as above) in the part of its box
//! above the bed top, low down in it (a layer about twice as loose as packed): enough to restore
//! the level, no more. With no room for all of them it adds those that fit.

use crate::coupling::{Coupling, Sphere};
use crate::fill::fill_region;
use crate::raceway::{self, Opening};
use crate::scenario::{Scenario, Zone};
use dem::{NewParticle, Particles, System};
use glam::DVec3;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Simulated time between two actions of the sources and sinks, s: short against the time one
/// particle takes to leave at the paper's rates (14 ms in the lab rig, 20 ms at blast-furnace
/// scale), so the removed mass follows the budget closely.
pub const INTERVAL: f64 = 1e-3;

/// Solids fraction of the bed a feed tops up, for the number of particles a height deficit
/// needs: random packings of spheres lie between 0.55 (loose) and 0.64 (close).
pub const PACKED_SOLIDS: f64 = 0.6;

/// Solids fraction of the layer a feed inserts, loose enough for the lattice of `fill_region`.
const INSERT_SOLIDS: f64 = 0.3;

/// A bin's top is its k-th highest particle top, k this fraction of a layer over the bin.
const TOP_LAYER_FRACTION: f64 = 0.5;

/// Smallest side of a bin of a feed's column, in fed diameters.
pub const BIN_DIAMETERS: f64 = 2.0;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Order {
    /// Lowest centre first (discharge).
    LowestFirst,
    /// Seeded random over the box (a consume of zone "box").
    Random,
    /// Seeded random over the raceway's zone in the box, the cavity at this voidage and the cells
    /// around it (a consume of zone "raceway", [`crate::raceway::burn_zone`]).
    Raceway { voidage: f64 },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SinkState {
    lo: DVec3,
    hi: DVec3,
    rate: f64,
    start: f64,
    order: Order,
    /// Mass the sink may still remove, and has removed, kg.
    budget: f64,
    removed: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct FeedState {
    lo: DVec3,
    hi: DVec3,
    level: f64,
    diameter: f64,
    /// Ids of the latest batch, `batch.0..batch.1`.
    batch: (u64, u64),
}

/// The sources and sinks of a run and their state (budgets, the latest batches, the clock), so
/// that a checkpoint can carry them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sources {
    sinks: Vec<SinkState>,
    feeds: Vec<FeedState>,
    density: f64,
    seed: u64,
    /// Bottom of the particles' box, the bed top of an empty column.
    floor: f64,
    /// Id of the next fed particle.
    next_id: u64,
    /// Index of the next action (due at `next_action` × [`INTERVAL`]), and the time of the last.
    next_action: u64,
    last: f64,
    #[serde(skip)]
    scratch: Scratch,
}

/// Buffers reused from one action to the next.
#[derive(Debug, Clone, Default)]
struct Scratch {
    candidates: Vec<(f64, u64, usize)>,
    taken: Vec<bool>,
    gone: Vec<usize>,
    /// Centre and radius of the particles the latest action removed, and of those it added.
    removed_at: Vec<Sphere>,
    added_at: Vec<Sphere>,
    /// (bin, particle top) of a feed's column.
    heights: Vec<(usize, f64)>,
    /// Per gas cell: in a raceway consume's zone.
    zone: Vec<bool>,
}

/// Whether `x` lies in [lo, hi].
fn inside(x: DVec3, lo: DVec3, hi: DVec3) -> bool {
    x.cmpge(lo).all() && x.cmple(hi).all()
}

/// A seed for action `action` of source `k` of `kind`, from the run's seed.
fn seed_of(seed: u64, kind: u64, k: usize, action: u64) -> u64 {
    let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
    for v in [kind, k as u64, action] {
        h = (h ^ v).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 31;
    }
    h
}

impl Sources {
    /// The sources and sinks of `sc`, for the model `system` at its start.
    pub fn new(sc: &Scenario, system: &System) -> Self {
        let sink = |s: &crate::scenario::Sink, order| SinkState {
            lo: s.min.into(),
            hi: s.max.into(),
            rate: s.rate,
            start: sc.sink_start(s, order != Order::LowestFirst),
            order,
            budget: 0.0,
            removed: 0.0,
        };
        let zone = |s: &crate::scenario::Sink| match sc.consume_zone(s) {
            Zone::Box => Order::Random,
            Zone::Raceway => Order::Raceway {
                voidage: sc.output.raceway_voidage,
            },
        };
        let sinks = sc
            .discharges
            .iter()
            .map(|s| sink(s, Order::LowestFirst))
            .chain(sc.consumes.iter().map(|s| sink(s, zone(s))))
            .collect();
        let feeds = sc
            .feeds
            .iter()
            .enumerate()
            .map(|(i, f)| FeedState {
                lo: f.min.into(),
                hi: f.max.into(),
                level: f.stock_level,
                diameter: sc.feed_diameter(i),
                batch: (0, 0),
            })
            .collect();
        Self {
            sinks,
            feeds,
            density: sc.particles.density,
            seed: sc.run.seed,
            floor: system.config().domain_min.z,
            next_id: system.particles.id.iter().max().map_or(0, |m| m + 1),
            next_action: (system.time() / INTERVAL).ceil() as u64,
            last: system.time(),
            scratch: Scratch::default(),
        }
    }

    /// True when the scenario has no sources or sinks.
    pub fn is_empty(&self) -> bool {
        self.sinks.is_empty() && self.feeds.is_empty()
    }

    /// Call before every DEM step of `dt`: acts when an [`INTERVAL`] has passed, and then
    /// returns true ([`Sources::changed`] says what it did). `gas` is the coupling whose void
    /// fraction places a raceway consume.
    pub fn before_dem_step(
        &mut self,
        system: &mut System,
        dt: f64,
        gas: Option<&Coupling>,
    ) -> bool {
        let t = system.time();
        if self.is_empty() || t + 0.5 * dt < self.next_action as f64 * INTERVAL {
            return false;
        }
        self.scratch.removed_at.clear();
        self.scratch.added_at.clear();
        self.remove(system, t, gas);
        self.feed(system);
        self.last = t;
        self.next_action = ((t + 0.5 * dt) / INTERVAL).floor() as u64 + 1;
        true
    }

    /// Centre and radius of each particle the latest action removed, then of each it added:
    /// for the gas, which takes them as converted in place, not as solid moved away
    /// ([`Coupling::convert_solids`]).
    pub fn changed(&self) -> (&[Sphere], &[Sphere]) {
        (&self.scratch.removed_at, &self.scratch.added_at)
    }

    /// Mass each sink has removed, kg: the discharges in file order, then the consumes.
    pub fn removed_by_sink(&self) -> Vec<f64> {
        self.sinks.iter().map(|s| s.removed).collect()
    }

    /// Bed top of `feed.{i}` as the feed measures it, m (see the module documentation).
    pub fn bed_top(&self, system: &System, i: usize) -> f64 {
        measure(
            &self.feeds[i],
            &system.particles,
            self.floor,
            &mut Vec::new(),
        )
    }

    /// Each sink's removals, by its budget.
    fn remove(&mut self, system: &mut System, t: f64, gas: Option<&Coupling>) {
        let p = &system.particles;
        let Scratch {
            candidates,
            taken,
            gone,
            zone,
            removed_at,
            ..
        } = &mut self.scratch;
        taken.clear();
        taken.resize(p.len(), false);
        gone.clear();
        for (k, sink) in self.sinks.iter_mut().enumerate() {
            sink.budget += sink.rate * (t - self.last.max(sink.start)).max(0.0);
            // The cell of each particle, where the sink keeps to a zone of cells.
            let cells = match (sink.order, gas) {
                (Order::Raceway { voidage }, Some(c)) => {
                    let grid = c.gas().grid();
                    let openings: Vec<Opening> = c
                        .gas()
                        .boundary_conditions()
                        .tuyeres
                        .iter()
                        .map(Opening::from)
                        .collect();
                    raceway::burn_zone(c.void_fraction(), grid, &openings, voidage, zone);
                    Some(grid)
                }
                _ => None,
            };
            let in_zone = |x: DVec3| {
                cells.is_none_or(|g| {
                    let c = g.cell_containing(x.to_array());
                    zone[c[0] + g.n[0] * (c[1] + g.n[1] * c[2])]
                })
            };
            candidates.clear();
            candidates.extend(
                (0..p.len())
                    .filter(|&i| {
                        !taken[i] && inside(p.pos[i], sink.lo, sink.hi) && in_zone(p.pos[i])
                    })
                    .map(|i| (p.pos[i].z, p.id[i], i)),
            );
            match sink.order {
                Order::LowestFirst => {
                    candidates.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                }
                Order::Random | Order::Raceway { .. } => {
                    candidates.sort_unstable_by_key(|c| c.1);
                    let seed = seed_of(self.seed, 1, k, self.next_action);
                    candidates.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
                }
            }
            for &(_, _, i) in candidates.iter() {
                let m = p.mass[i];
                if m > sink.budget {
                    break;
                }
                sink.budget -= m;
                sink.removed += m;
                taken[i] = true;
                gone.push(i);
            }
        }
        if !gone.is_empty() {
            removed_at.extend(gone.iter().map(|&i| (p.pos[i], p.radius[i])));
            system.remove_particles(gone);
        }
    }

    /// Each feed's batch, if its bed top is below the stock level.
    fn feed(&mut self, system: &mut System) {
        for k in 0..self.feeds.len() {
            let f = &self.feeds[k];
            let (d, r) = (f.diameter, 0.5 * f.diameter);
            let top = measure(f, &system.particles, self.floor, &mut self.scratch.heights);
            let area = (f.hi.x - f.lo.x) * (f.hi.y - f.lo.y);
            let volume = PI * d * d * d / 6.0;
            let deficit = f.level - top;
            if deficit <= 0.0 {
                continue;
            }
            let need = (deficit * area * PACKED_SOLIDS / volume).ceil() as usize;
            let lo = DVec3::new(f.lo.x, f.lo.y, f.lo.z.max(top));
            let height = need as f64 * volume / (area * INSERT_SOLIDS) + d;
            let hi = DVec3::new(f.hi.x, f.hi.y, f.hi.z.min(lo.z + height));
            if hi.z - lo.z < d {
                continue;
            }
            let reach = DVec3::splat(system.particles.max_radius() + r);
            let p = &system.particles;
            let existing: Vec<(DVec3, f64)> = (0..p.len())
                .filter(|&i| inside(p.pos[i], lo - reach, hi + reach))
                .map(|i| (p.pos[i], p.radius[i]))
                .collect();
            let seed = seed_of(self.seed, 2, k, self.next_action);
            let sites = match fill_region(lo, hi, d, need, &existing, seed) {
                Ok(s) => s,
                Err(e) => fill_region(lo, hi, d, e.free_sites, &existing, seed).unwrap_or_default(),
            };
            if sites.is_empty() {
                continue;
            }
            let (first, count) = (self.next_id, sites.len() as u64);
            self.scratch.added_at.extend(sites.iter().map(|&x| (x, r)));
            let density = self.density;
            system.add_particles(sites.into_iter().enumerate().map(|(j, pos)| NewParticle {
                id: first + j as u64,
                pos,
                vel: DVec3::ZERO,
                omega: DVec3::ZERO,
                diameter: d,
                density,
            }));
            self.next_id = first + count;
            self.feeds[k].batch = (first, self.next_id);
        }
    }
}

/// The bed top of `f`'s column: the mean of its bins' tops, the latest batch counted by its
/// packed volume instead (module documentation). `heights` is scratch.
fn measure(f: &FeedState, p: &Particles, floor: f64, heights: &mut Vec<(usize, f64)>) -> f64 {
    let d = f.diameter;
    let extent = f.hi - f.lo;
    let bins = [0, 1].map(|a| ((extent[a] / (BIN_DIAMETERS * d)).floor() as usize).max(1));
    let bin_area = extent.x * extent.y / (bins[0] * bins[1]) as f64;
    let k = ((TOP_LAYER_FRACTION * bin_area / (d * d)).round() as usize).max(1);
    heights.clear();
    let mut batch_volume = 0.0;
    for i in 0..p.len() {
        let x = p.pos[i];
        if x.x < f.lo.x || x.x > f.hi.x || x.y < f.lo.y || x.y > f.hi.y {
            continue;
        }
        let r = p.radius[i];
        if (f.batch.0..f.batch.1).contains(&p.id[i]) {
            batch_volume += 4.0 / 3.0 * PI * r * r * r;
            continue;
        }
        let b =
            |a: usize| (((x[a] - f.lo[a]) / extent[a] * bins[a] as f64) as usize).min(bins[a] - 1);
        heights.push((b(0) + bins[0] * b(1), x.z + r));
    }
    // Each bin's heights together, highest first.
    heights.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
    let mut sum = 0.0;
    let mut rest = &heights[..];
    for bin in 0..bins[0] * bins[1] {
        let len = rest.iter().take_while(|h| h.0 == bin).count();
        sum += if len >= k { rest[k - 1].1 } else { floor };
        rest = &rest[len..];
    }
    let area = extent.x * extent.y;
    sum / (bins[0] * bins[1]) as f64 + batch_volume / (area * PACKED_SOLIDS)
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: f64 = 0.006;

    /// A square lattice of `layers` layers over the column 0.06 × 0.03 m, spacing D.
    fn lattice(layers: usize, keep: impl Fn(DVec3) -> bool) -> Particles {
        let mut p = Particles::default();
        for k in 0..layers {
            for j in 0..5 {
                for i in 0..10 {
                    let pos = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * D;
                    if keep(pos) {
                        p.push(NewParticle {
                            id: p.len() as u64,
                            pos,
                            vel: DVec3::ZERO,
                            omega: DVec3::ZERO,
                            diameter: D,
                            density: 1000.0,
                        });
                    }
                }
            }
        }
        p
    }

    fn feed() -> FeedState {
        FeedState {
            lo: DVec3::new(0.0, 0.0, 0.1),
            hi: DVec3::new(0.06, 0.03, 0.2),
            level: 0.1,
            diameter: D,
            batch: (0, 0),
        }
    }

    /// Bins of 12 × 15 mm (5 × 2) hold 4 or 6 lattice columns; k is half a layer of 5, rounded.
    #[test]
    fn bed_top_is_the_mean_of_the_bins_top_layers() {
        let f = feed();
        let mut scratch = Vec::new();
        let flat = lattice(8, |_| true);
        assert!((measure(&f, &flat, 0.0, &mut scratch) - 8.0 * D).abs() < 1e-15);
        // A particle bouncing high above each of two bins does not move it.
        let mut bouncing = flat.clone();
        for (id, x) in [(1000, 0.003), (1001, 0.015)] {
            bouncing.push(NewParticle {
                id,
                pos: DVec3::new(x, 0.003, 0.15),
                vel: DVec3::ZERO,
                omega: DVec3::ZERO,
                diameter: D,
                density: 1000.0,
            });
        }
        assert!((measure(&f, &bouncing, 0.0, &mut scratch) - 8.0 * D).abs() < 1e-15);
        // A crater a layer deep over the two bins x < 24 mm lowers it by 2/5 of a layer.
        let crater = lattice(8, |x| x.x > 0.024 || x.z < 7.0 * D);
        let top = measure(&f, &crater, 0.0, &mut scratch);
        assert!((top - (8.0 - 0.4) * D).abs() < 1e-15);
        // The latest batch counts by its packed volume: here the top layer, 50 spheres.
        let mut batched = f.clone();
        batched.batch = (350, 400);
        let volume = 50.0 * PI * D * D * D / 6.0;
        let expected = 7.0 * D + volume / (0.06 * 0.03 * PACKED_SOLIDS);
        assert!((measure(&batched, &flat, 0.0, &mut scratch) - expected).abs() < 1e-15);
        // An empty column is at the floor.
        assert_eq!(measure(&f, &Particles::default(), -0.5, &mut scratch), -0.5);
    }
}
