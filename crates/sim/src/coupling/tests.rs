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

/// Spheres whose edge lies within a few ulps of a cell's plane, along each axis: every share is
/// ≥ 0 and they sum to 1. Unclamped, rounding put the fraction below the plane a hair above 1
/// at such a touch (at x = 0.04700000000000014, r = 0.003, cells of 10 mm: −2.2e-16 in the next
/// cell), which left a negative solid volume in a cell the sphere only touched.
#[test]
fn a_sphere_touching_a_plane_gives_no_negative_share() {
    let grid = Grid::new([8, 8, 8], [0.0; 3], [0.08, 0.08, 0.08]).unwrap();
    let mut foot = Footprint::default();
    foot.place(&grid, 0.003);
    let r = 0.003;
    let mut cases = 0;
    for plane in 1..8 {
        let at = plane as f64 * 0.01;
        for side in [-r, r] {
            let mut x = at + side;
            for _ in 0..64 {
                x = f64::from_bits(x.to_bits() + 1);
                let c = 0.0351;
                for centre in [
                    DVec3::new(x, c, c),
                    DVec3::new(c, x, c),
                    DVec3::new(c, c, x),
                ] {
                    let (mut sum, mut least) = (0.0, f64::INFINITY);
                    foot.for_each_cell_of(centre, r, 1.0, |_, w| {
                        sum += w;
                        least = least.min(w);
                    });
                    assert!(least >= 0.0, "{centre}: a share of {least}");
                    assert!((sum - 1.0).abs() < 1e-15, "{centre}: {sum}");
                    cases += 1;
                }
            }
        }
    }
    assert_eq!(cases, 7 * 2 * 64 * 3);
}

#[test]
fn smoothing_conserves_and_spreads() {
    let grid = Grid::new([8, 1, 6], [0.0; 3], [0.08, 0.01, 0.06]).unwrap();
    let mut f = vec![0.0; 48];
    f[flat([8, 1, 6], 0, 0, 0)] = 1.0;
    f[flat([8, 1, 6], 4, 0, 3)] = 2.0;
    let before: f64 = f.iter().sum();
    smooth(&mut f, [8, 1, 6], &grid, 0.02, &mut Vec::new());
    let after: f64 = f.iter().sum();
    assert!((after - before).abs() < 1e-14);
    assert!(f[flat([8, 1, 6], 4, 0, 3)] < 1.0);
    assert!(f[flat([8, 1, 6], 5, 0, 3)] > 0.0);
}

/// The filter line by line, cell by cell, as it is defined: every line along each axis in turn,
/// `passes` times, in place.
fn smooth_line_by_line(field: &mut [f64], n: [usize; 3], grid: &Grid, sigma: f64) {
    for a in 0..3 {
        if n[a] < 2 {
            continue;
        }
        let passes = (2.0 * sigma * sigma / (grid.dx[a] * grid.dx[a])).round() as usize;
        let stride = [1, n[0], n[0] * n[1]][a];
        for start in (0..field.len()).filter(|s| (s / stride).is_multiple_of(n[a])) {
            let at = |m: usize| start + m * stride;
            for _ in 0..passes {
                let mut left = field[at(0)];
                for m in 0..n[a] {
                    let here = field[at(m)];
                    let right = if m + 1 < n[a] { field[at(m + 1)] } else { here };
                    field[at(m)] = 0.25 * left + 0.5 * here + 0.25 * right;
                    left = here;
                }
            }
        }
    }
}

/// Filtering whole rows and planes at once, x through the turned field, gives the line-by-line
/// filter bit for bit, on grids flat along one axis or none and with cells of three sizes, with
/// one scratch kept between calls.
#[test]
fn smoothing_by_layers_equals_line_by_line() {
    let mut work = Vec::new();
    // The last grid's cells differ along each axis (2.5, 5 and 1.25 mm), so the axes take
    // different numbers of passes, none along y at the narrowest width.
    let grids = [
        ([7, 1, 5], [0.0025; 3]),
        ([1, 6, 4], [0.0025; 3]),
        ([5, 4, 6], [0.0025; 3]),
        ([12, 3, 1], [0.0025; 3]),
        ([30, 4, 18], [0.0025; 3]),
        ([9, 5, 16], [0.0025, 0.005, 0.00125]),
    ];
    for (n, dx) in grids {
        let hi = [
            dx[0] * n[0] as f64,
            dx[1] * n[1] as f64,
            dx[2] * n[2] as f64,
        ];
        let grid = Grid::new(n, [0.0; 3], hi).unwrap();
        let cells = n[0] * n[1] * n[2];
        let field: Vec<f64> = (0..cells)
            .map(|c| ((c as f64 * 0.731).sin() * 1e-7).abs())
            .collect();
        for sigma in [0.0018, 0.005, 0.01] {
            let mut want = field.clone();
            smooth_line_by_line(&mut want, n, &grid, sigma);
            let mut got = field.clone();
            smooth(&mut got, n, &grid, sigma, &mut work);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{n:?}, sigma {sigma}");
            assert_ne!(got, field, "{n:?}, sigma {sigma}: the filter acted");
        }
    }
}

/// The (¼, ½, ¼) filter by hand: two passes (σ = Δx, variance 2 · Δx²/2) give the binomial
/// weights (1, 4, 6, 4, 1)/16 around an interior cell, whose variance is σ²; against a wall the
/// reflected share stays in the line: (10, 5, 1)/16 from the wall cell.
#[test]
fn smoothing_by_hand() {
    let n = [5, 1, 1];
    let grid = Grid::new(n, [0.0; 3], [0.05, 0.01, 0.01]).unwrap();
    let mut mid = vec![0.0, 0.0, 1.0, 0.0, 0.0];
    smooth(&mut mid, n, &grid, 0.01, &mut Vec::new());
    let binomial = [1.0, 4.0, 6.0, 4.0, 1.0].map(|w| w / 16.0);
    for (got, want) in mid.iter().zip(binomial) {
        assert!((got - want).abs() < 1e-15, "{mid:?}");
    }
    let variance: f64 = (0..5)
        .map(|m| (m as f64 - 2.0).powi(2) * 1e-4 * mid[m])
        .sum();
    assert!((variance - 1e-4).abs() < 1e-18);
    let mut wall = vec![1.0, 0.0, 0.0, 0.0, 0.0];
    smooth(&mut wall, n, &grid, 0.01, &mut Vec::new());
    for (got, want) in wall
        .iter()
        .zip([10.0, 5.0, 1.0, 0.0, 0.0].map(|w| w / 16.0))
    {
        assert!((got - want).abs() < 1e-15, "{wall:?}");
    }
    // One pass (σ² = Δx²/2) along z leaves a line of one cell along y alone.
    let n = [1, 1, 3];
    let grid = Grid::new(n, [0.0; 3], [0.01, 0.01, 0.03]).unwrap();
    let mut column = vec![0.0, 1.0, 0.0];
    smooth(&mut column, n, &grid, 0.01 / 2f64.sqrt(), &mut Vec::new());
    assert_eq!(column, vec![0.25, 0.5, 0.25]);
}
