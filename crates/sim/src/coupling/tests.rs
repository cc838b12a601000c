use super::*;
use gas::Grid;

/// The parallel counting sort gives the stable order by first z-layer, on any thread
/// count, over several chunks of particles and layers left empty.
#[test]
fn particles_sorted_by_first_layer() {
    let grid = Grid::new([4, 2, 9], [0.0; 3], [0.04, 0.02, 0.09]).unwrap();
    let mut p = Particles::default();
    for i in 0..(3 * CHUNK + 17) {
        let t = i as f64;
        p.push(dem::NewParticle {
            id: i as u64,
            pos: DVec3::new(
                0.04 * (0.37 * t).sin().abs(),
                0.01,
                0.01 + 0.05 * (0.61 * t).cos().abs(),
            ),
            vel: DVec3::ZERO,
            omega: DVec3::ZERO,
            diameter: 0.003,
            density: 1000.0,
        });
    }
    let mut want: Vec<u32> = (0..p.len() as u32).collect();
    let first = |i: u32| {
        let z = p.pos[i as usize].z - p.radius[i as usize];
        (z / 0.01).floor().max(0.0) as usize
    };
    want.sort_by_key(|&i| first(i));
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut foot = Footprint::default();
        pool.install(|| foot.compute(&grid, &p));
        assert_eq!(foot.by_layer, want, "{threads} threads");
        for k in 0..9 {
            let starting = foot.starting_in_layer(k);
            assert!(starting.iter().all(|&i| first(i) == k), "layer {k}");
        }
        assert!(foot.starting_in_layer(7).is_empty());
    }
}

/// Spherical segment by hand: V(h)/V = (r+h)²(2r−h)/(4r³).
#[test]
fn segment_fraction_hand_values() {
    let r = 0.003;
    assert_eq!(segment_fraction(-r, r), 0.0);
    assert_eq!(segment_fraction(r, r), 1.0);
    assert!((segment_fraction(0.0, r) - 0.5).abs() < 1e-15);
    // h = r/2: (1.5)²(1.5)/4 = 0.84375; h = −r/2: (0.5)²(2.5)/4 = 0.15625.
    assert!((segment_fraction(0.5 * r, r) - 0.84375).abs() < 1e-15);
    assert!((segment_fraction(-0.5 * r, r) - 0.15625).abs() < 1e-15);
    // Outside the sphere: clamped.
    assert_eq!(segment_fraction(2.0 * r, r), 1.0);
    assert_eq!(segment_fraction(-2.0 * r, r), 0.0);
}

#[test]
fn smoothing_conserves_and_spreads() {
    let grid = Grid::new([8, 1, 6], [0.0; 3], [0.08, 0.01, 0.06]).unwrap();
    let mut f = vec![0.0; 48];
    f[flat([8, 1, 6], 0, 0, 0)] = 1.0;
    f[flat([8, 1, 6], 4, 0, 3)] = 2.0;
    let before: f64 = f.iter().sum();
    smooth(&mut f, [8, 1, 6], &grid, 0.02);
    let after: f64 = f.iter().sum();
    assert!((after - before).abs() < 1e-14);
    assert!(f[flat([8, 1, 6], 4, 0, 3)] < 1.0);
    assert!(f[flat([8, 1, 6], 5, 0, 3)] > 0.0);
}
