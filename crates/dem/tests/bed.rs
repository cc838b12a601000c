//! Many-particle checks on a settling bed: energy closure and thread-count determinism.

mod common;
use common::*;

/// Ledger closure (docs/physics.md, "Energy ledger"): kinetic + potential + elastic + dissipated is
/// constant while a bed pours and settles, to within 1% of the energy released.
#[test]
fn ledger_closes_on_a_settling_bed() {
    let mut sys = lattice_bed(12, 8, 7);
    let dt = 1e-5;
    let e0 = sys.energy();
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        for _ in 0..500 {
            sys.step(dt).unwrap();
        }
        let e = sys.energy();
        worst = worst.max((e.total() - e0.total()).abs());
    }
    let e = sys.energy();
    let released =
        e0.kinetic() + e0.potential + e0.elastic - (e.kinetic() + e.potential + e.elastic);
    assert!(
        released > 0.5 * (e0.kinetic() + 0.0),
        "the bed must have settled: {e:?}"
    );
    assert!(e.dissipated > 0.0);
    assert!(
        worst < 0.01 * released,
        "closure error {worst} J vs released {released} J"
    );
    eprintln!(
        "released {released:.4e} J, worst closure error {worst:.3e} J ({:.3}%)",
        100.0 * worst / released
    );
}

/// Same input, 1, 2 or 4 threads: bit-identical state (rapier's parallel-parity test).
#[test]
fn results_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sys = lattice_bed(16, 10, 3);
            for _ in 0..3000 {
                sys.step(1e-5).unwrap();
            }
            let p = &sys.particles;
            let mut state: Vec<(u64, [u64; 9])> = (0..p.len())
                .map(|i| {
                    let b = |v: glam::DVec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
                    let (x, v, w) = (b(p.pos[i]), b(p.vel[i]), b(p.omega[i]));
                    (
                        p.id[i],
                        [x[0], x[1], x[2], v[0], v[1], v[2], w[0], w[1], w[2]],
                    )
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

/// A checkpoint taken mid-pour (through postcard, as `sim` writes it) continues bit for bit as the
/// uninterrupted run, tangential springs and all.
#[test]
fn restored_state_continues_bit_for_bit() {
    let bits = |sys: &dem::System| -> Vec<u64> {
        let p = &sys.particles;
        p.pos
            .iter()
            .chain(&p.vel)
            .chain(&p.omega)
            .flat_map(|v| v.to_array())
            .map(f64::to_bits)
            .chain([sys.energy().total().to_bits(), sys.time().to_bits()])
            .collect()
    };
    let mut straight = lattice_bed(12, 8, 7);
    let mut first = lattice_bed(12, 8, 7);
    let config = first.config().clone();
    for _ in 0..1500 {
        straight.step(1e-5).unwrap();
        first.step(1e-5).unwrap();
    }
    let bytes = postcard::to_stdvec(&first.state()).unwrap();
    drop(first);
    let state: dem::SystemState = postcard::from_bytes(&bytes).unwrap();
    let mut resumed: dem::System = dem::System::from_state(config, state);
    assert_eq!(bits(&straight), bits(&resumed));
    for _ in 0..1500 {
        straight.step(1e-5).unwrap();
        resumed.step(1e-5).unwrap();
    }
    assert!(straight.pair_count() > 0);
    assert_eq!(bits(&straight), bits(&resumed));
}

/// A state restored with another Verlet skin (`System::from_state`) gets a list built with that
/// skin, and keeps every contact and its tangential spring: the stored elastic energy, springs
/// included, is unchanged to the bit.
#[test]
fn restored_state_may_take_another_skin() {
    let mut sys = lattice_bed(12, 8, 7);
    for _ in 0..1500 {
        sys.step(1e-5).unwrap();
    }
    let mut config = sys.config().clone();
    config.skin *= 2.5;
    let wider: dem::System = dem::System::from_state(config.clone(), sys.state());
    assert_eq!(wider.neighbours().skin(), config.skin);
    assert!(wider.pair_count() > sys.pair_count());
    assert!(sys.energy().elastic > 0.0);
    assert_eq!(
        sys.energy().elastic.to_bits(),
        wider.energy().elastic.to_bits()
    );
}

/// The Verlet list is rebuilt before it can miss a contact (`NeighbourList::is_stale`: the two
/// largest displacements together reach the skin), also when a few particles move much faster
/// than the rest, as in a jet: after every step, every touching pair found by brute force is in
/// the list.
#[test]
fn the_verlet_list_never_misses_a_contact() {
    let s = 1.1 * D;
    let (nx, nz) = (8, 6);
    let mut ps = Vec::new();
    for k in 0..nz {
        for j in 0..nx {
            for i in 0..nx {
                let pos = glam::DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * s;
                // A few fast particles among slow ones, each on its own heading.
                let id = ps.len();
                let vel = if id % 97 == 0 {
                    glam::DVec3::new(3.0, -2.0, 1.5) * (1.0 + id as f64 / 400.0)
                } else {
                    glam::DVec3::new(0.01, -0.02, 0.0)
                };
                ps.push(particle(id as u64, pos, vel, glam::DVec3::ZERO));
            }
        }
    }
    let l = nx as f64 * s;
    let cfg = dem::Config {
        domain_min: glam::DVec3::ZERO,
        domain_max: glam::DVec3::new(l, l, nz as f64 * s + 0.02),
        walls: [true; 6],
        gravity: glam::DVec3::new(0.0, 0.0, -9.81),
        particle_contact: params(1.6e4, 0.9, 0.3),
        wall_contact: [params(1.6e4, 0.9, 0.3); 6],
        max_overlap: 0.25,
        skin: 0.1 * D,
        frozen: false,
    };
    let mut sys: dem::System = dem::System::new(cfg, ps).expect("initial state");
    let mut contacts_seen = 0usize;
    for step in 0..2000 {
        sys.step(1e-5).unwrap();
        let (p, nl) = (&sys.particles, sys.neighbours());
        for i in 0..p.len() {
            let row = &nl.partner[nl.offsets[i] as usize..nl.offsets[i + 1] as usize];
            for j in i + 1..p.len() {
                let reach = p.radius[i] + p.radius[j];
                if p.pos[i].distance_squared(p.pos[j]) < reach * reach {
                    contacts_seen += 1;
                    assert!(
                        row.contains(&(j as u32)),
                        "step {step}: touching pair ({i}, {j}) is not in the list"
                    );
                }
            }
        }
    }
    // The check saw real collisions, and the list was rebuilt along the way.
    assert!(contacts_seen > 10_000, "{contacts_seen} contacts");
    assert!(
        sys.neighbour_builds() > 20,
        "{} builds",
        sys.neighbour_builds()
    );
}
