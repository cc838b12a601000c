//! Particles taken out and put in by the caller (sinks and sources): the energy and mass they
//! carry are booked, so that the ledger still closes, and the results stay thread-independent.

mod common;
use common::*;
use dem::System;
use glam::DVec3;

/// Particles thrown down into the bed from above, not overlapping anything, in row `row` of
/// five, so that the next rows miss those that bounce back.
fn drops(first_id: u64, n: usize, top: f64, row: usize) -> Vec<dem::NewParticle> {
    (0..n)
        .map(|k| {
            let pos = DVec3::new(
                0.01 + 0.0075 * k as f64,
                0.008 + 0.012 * (row % 5) as f64,
                top,
            );
            particle(
                first_id + k as u64,
                pos,
                DVec3::new(0.0, 0.0, -1.5),
                DVec3::X,
            )
        })
        .collect()
}

/// Relative size of the ledger's terms, for round-off tolerances.
fn scale(sys: &System) -> f64 {
    let e = sys.energy();
    e.kinetic().abs() + e.potential.abs() + e.elastic.abs() + e.dissipated.abs()
}

/// Removing or adding particles moves their energy between the state and the `removed` and
/// `added` terms: the total does not change, to round-off, even for particles in contact.
#[test]
fn removal_and_insertion_leave_the_total_unchanged() {
    let mut sys = lattice_bed(8, 6, 11);
    for _ in 0..3000 {
        sys.step(1e-5).unwrap();
    }
    assert!(sys.energy().elastic > 0.0, "particles are in contact");
    let (n, before) = (sys.particles.len(), sys.energy());
    let slots = [3, 40, 7, 40, 200];
    let taken: f64 = [3, 40, 7, 200].iter().map(|&i| sys.particles.mass[i]).sum();
    let gone_ids: Vec<u64> = [3, 40, 7, 200]
        .iter()
        .map(|&i| sys.particles.id[i])
        .collect();
    sys.remove_particles(&slots);
    let after = sys.energy();
    assert_eq!(sys.particles.len(), n - 4);
    assert!(gone_ids.iter().all(|id| !sys.particles.id.contains(id)));
    assert_eq!(sys.lost(), 0, "removed by a sink, not lost");
    assert!((sys.removed_mass() - taken).abs() <= 1e-15 * taken);
    assert!(after.removed > before.removed);
    assert!((after.total() - before.total()).abs() <= 1e-12 * scale(&sys));

    // New particles above the bed, one of them overlapping another (its spring is booked too).
    let top = sys.particles.pos.iter().map(|x| x.z).fold(0.0, f64::max) + 0.01;
    let mut new = drops(1000, 4, top, 1);
    let mut touching = new[0];
    touching.id = 1004;
    touching.pos += DVec3::new(0.0, 0.95 * D, 0.0);
    new.push(touching);
    let m_new = 5.0 * mass();
    sys.add_particles(new);
    let added = sys.energy();
    assert_eq!(sys.particles.len(), n + 1);
    assert!((sys.added_mass() - m_new).abs() <= 1e-15 * m_new);
    assert!(added.added > 0.0);
    assert!((added.total() - before.total()).abs() <= 1e-12 * scale(&sys));
    for _ in 0..10 {
        sys.step(1e-5).unwrap();
    }
}

/// A settling bed with a few particles taken out and dropped in every 5 ms: the ledger closes
/// as it does without them (docs/physics.md, "Energy ledger"), to 1% of the energy released.
#[test]
fn ledger_closes_with_sinks_and_sources() {
    let mut sys = lattice_bed(10, 8, 5);
    let dt = 1e-5;
    let e0 = sys.energy();
    let (mut worst, mut next_id) = (0.0f64, 10_000);
    let h = sys.config().domain_max.z;
    for round in 0..30 {
        for _ in 0..500 {
            sys.step(dt).unwrap();
        }
        // The two lowest particles, then three drops from near the lid.
        let mut order: Vec<usize> = (0..sys.particles.len()).collect();
        order.sort_by(|&a, &b| sys.particles.pos[a].z.total_cmp(&sys.particles.pos[b].z));
        sys.remove_particles(&order[..2]);
        if round < 25 {
            sys.add_particles(drops(next_id, 3, h - 0.01, round));
            next_id += 3;
        }
        let e = sys.energy();
        worst = worst.max((e.total() - e0.total()).abs());
    }
    let e = sys.energy();
    let released = e0.kinetic() + e0.potential + e0.elastic + e.added
        - (e.kinetic() + e.potential + e.elastic + e.removed);
    assert!(e.removed > 0.0 && e.added > 0.0 && e.dissipated > 0.0);
    assert_eq!(sys.lost(), 0);
    eprintln!(
        "released {released:.4e} J, added {:.4e} J, removed {:.4e} J, worst closure error \
         {worst:.3e} J ({:.3}%)",
        e.added,
        e.removed,
        100.0 * worst / released
    );
    assert!(worst < 0.01 * released);
}

/// Removal and insertion keep the results bit-identical for any thread count.
#[test]
fn sinks_and_sources_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sys = lattice_bed(10, 6, 9);
            let h = sys.config().domain_max.z;
            for round in 0..6 {
                for _ in 0..500 {
                    sys.step(1e-5).unwrap();
                }
                sys.remove_particles(&[round, 2 * round + 50]);
                sys.add_particles(drops(1000 + 3 * round as u64, 3, h - 0.01, round));
            }
            let p = &sys.particles;
            let mut state: Vec<(u64, [u64; 6])> = (0..p.len())
                .map(|i| {
                    let (x, v) = (p.pos[i], p.vel[i]);
                    let b = [x.x, x.y, x.z, v.x, v.y, v.z].map(f64::to_bits);
                    (p.id[i], b)
                })
                .collect();
            state.sort();
            (state, sys.energy().total().to_bits())
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
}

/// A removal rebuilds the neighbour list, which may then hold pairs that came into range since
/// the last build: their force slots must exist too.
#[test]
fn removal_may_add_pairs_to_the_list() {
    // A and B 0.1 mm beyond the listing range (2r + skin), closing at 0.2 m/s together; C far.
    let skin = 0.1 * D;
    let gap = D + skin + 1e-4;
    let a = particle(0, DVec3::ZERO, DVec3::new(0.1, 0.0, 0.0), DVec3::ZERO);
    let b = particle(
        1,
        DVec3::new(gap, 0.0, 0.0),
        DVec3::new(-0.1, 0.0, 0.0),
        DVec3::ZERO,
    );
    let c = particle(2, DVec3::new(0.0, 0.2, 0.0), DVec3::ZERO, DVec3::ZERO);
    let mut sys: System = System::new(config(0.9, 0.3, [false; 6]), [a, b, c]).unwrap();
    assert_eq!(sys.pair_count(), 0);
    // 1 ms: each moves 0.1 mm, below the half skin that triggers a rebuild.
    for _ in 0..100 {
        sys.step(1e-5).unwrap();
    }
    assert_eq!(sys.pair_count(), 0);
    let c_slot = sys.particles.id.iter().position(|&id| id == 2).unwrap();
    sys.remove_particles(&[c_slot]);
    assert_eq!(sys.pair_count(), 1);
    // They collide and rebound.
    for _ in 0..2000 {
        sys.step(1e-5).unwrap();
    }
    let p = &sys.particles;
    let (ia, ib) = (
        p.id.iter().position(|&i| i == 0).unwrap(),
        1 - p.id.iter().position(|&i| i == 0).unwrap(),
    );
    assert!(
        p.vel[ia].x < 0.0 && p.vel[ib].x > 0.0,
        "they bounced: {:?}",
        p.vel
    );
}

/// An open floor: spheres released from rest at heights h_k = (k + 1)·2 cm above it, 2 cm apart
/// so that they never touch, leave when their centres cross it, at t_k = √(2h_k/g). After each
/// step, `lost()` counts exactly those whose t_k has passed (to one step), nothing goes to
/// `removed_mass` (that is the sinks'), and the energy they carried out is booked, so the
/// ledger's total stays what it was.
#[test]
fn an_open_floor_counts_what_leaves_through_it() {
    let g = 9.81;
    let mut cfg = config(0.9, 0.3, [true, true, true, true, false, true]);
    cfg.gravity = DVec3::new(0.0, 0.0, -g);
    let floor = cfg.domain_min.z;
    let n = 20;
    let heights: Vec<f64> = (0..n).map(|k| 0.02 * (k + 1) as f64).collect();
    let ps: Vec<_> = heights
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            // Alternate sides of the box's axis, so that neighbours are 2.8 cm apart.
            let x = if k % 2 == 0 { -0.01 } else { 0.01 };
            particle(
                k as u64,
                DVec3::new(x, 0.0, floor + h),
                DVec3::ZERO,
                DVec3::ZERO,
            )
        })
        .collect();
    let mut sys: System = System::new(cfg, ps).unwrap();
    let before = sys.energy().total();
    let dt = 1e-4;
    for _ in 0..3000 {
        sys.step(dt).unwrap();
        let t = sys.time();
        let gone = heights
            .iter()
            .filter(|&&h| (2.0 * h / g).sqrt() < t - dt)
            .count() as u64;
        let maybe = heights
            .iter()
            .filter(|&&h| (2.0 * h / g).sqrt() <= t + dt)
            .count() as u64;
        assert!(
            sys.lost() >= gone && sys.lost() <= maybe,
            "t = {t}: lost {} with {gone}..{maybe} due",
            sys.lost()
        );
        assert_eq!(sys.lost() as usize + sys.particles.len(), n);
    }
    assert_eq!(sys.lost(), n as u64, "all have fallen through by 0.3 s");
    assert_eq!(sys.removed_mass(), 0.0);
    let after = sys.energy();
    assert!(after.removed != 0.0, "the energy carried out is booked");
    assert!(
        (after.total() - before).abs() <= 1e-9 * before.abs().max(mass() * g * 0.4),
        "ledger {} against {before}",
        after.total()
    );
}
