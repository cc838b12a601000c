//! Binary impacts against closed-form answers (docs/physics.md, "Particles and contacts").
//!
//! Normal restitution and contact duration of the linear spring-dashpot with reduced-mass
//! damping, and oblique impact in gross sliding against rigid-body impulse theory.

mod common;
use common::*;
use dem::contact::{reduced_mass, LinearSpringDashpot, NormalLaw};
use glam::DVec3;

/// Steps until the contact has opened again; returns its duration, from the times the gap
/// crosses zero, interpolated between steps.
fn contact_duration(
    sys: &mut dem::System,
    dt: f64,
    tc: f64,
    gap: impl Fn(&dem::System) -> f64,
) -> f64 {
    let (mut start, mut end) = (None, None);
    let mut prev = gap(sys);
    let mut t = 0.0;
    while end.is_none() {
        sys.step(dt).unwrap();
        t += dt;
        let g = gap(sys);
        if prev > 0.0 && g <= 0.0 {
            start = Some(t - dt * g / (g - prev));
        }
        if prev <= 0.0 && g > 0.0 {
            end = Some(t - dt * g / (g - prev));
        }
        prev = g;
        assert!(t < 100.0 * tc);
    }
    end.unwrap() - start.expect("the contact must have started")
}

fn wall_impact(e: f64, gap: f64, per_contact: f64) -> (f64, f64, f64) {
    let mut walls = [false; 6];
    walls[4] = true; // z-
    let cfg = config(e, 0.3, walls);
    let r = 0.5 * D;
    let z0 = -0.5 + r + gap;
    let v0 = 1.0;
    let mut sys: dem::System = dem::System::new(
        cfg,
        [particle(
            0,
            DVec3::new(0.0, 0.0, z0),
            DVec3::new(0.0, 0.0, -v0),
            DVec3::ZERO,
        )],
    )
    .unwrap();
    let tc = LinearSpringDashpot::new(&params(1.6e4, e, 0.3)).contact_time(mass());
    let dt = tc / per_contact;
    let duration = contact_duration(&mut sys, dt, tc, |s| s.particles.pos[0].z - (-0.5) - r);
    let v1 = sys.particles.vel[0].z;
    (v1 / v0, duration, tc)
}

fn pair_impact(e: f64, gap: f64, per_contact: f64) -> (f64, f64, f64) {
    let cfg = config(e, 0.3, [false; 6]);
    let v0 = 0.5;
    let x0 = 0.5 * D + gap;
    let mut sys: dem::System = dem::System::new(
        cfg,
        [
            particle(
                0,
                DVec3::new(-x0, 0.0, 0.0),
                DVec3::new(v0, 0.0, 0.0),
                DVec3::ZERO,
            ),
            particle(
                1,
                DVec3::new(x0, 0.0, 0.0),
                DVec3::new(-v0, 0.0, 0.0),
                DVec3::ZERO,
            ),
        ],
    )
    .unwrap();
    let m = mass();
    let tc = LinearSpringDashpot::new(&params(1.6e4, e, 0.3)).contact_time(reduced_mass(m, m));
    assert!((sys.min_contact_time() - tc).abs() < 1e-15 || sys.min_contact_time() < tc);
    let dt = tc / per_contact;
    let duration = contact_duration(&mut sys, dt, tc, |s| {
        s.particles.pos[0].distance(s.particles.pos[1]) - D
    });
    let rel_after = sys.particles.vel[1].x - sys.particles.vel[0].x;
    (rel_after / (2.0 * v0), duration, tc)
}

/// A 6 mm sphere against a 12 mm one (eight times its mass), both moving, head on: the rebound
/// and the contact time are those of the reduced mass M = m_a m_b/(m_a + m_b) (t_c and e of
/// the relative motion, docs/physics.md, "Particles and contacts"), and momentum is conserved to
/// round-off. With the smaller mass in place of M (as the paper's eq. 11 writes m_i), t_c would be
/// 6% longer.
fn unequal_impact(e: f64, gap: f64, per_contact: f64) -> (f64, f64, f64) {
    let cfg = config(e, 0.3, [false; 6]);
    let (da, db) = (D, 2.0 * D);
    let (va, vb) = (0.5, -0.1);
    let xa = -0.5 * da - 0.5 * gap;
    let xb = 0.5 * db + 0.5 * gap;
    let body = |id, x: f64, v: f64, d: f64| dem::NewParticle {
        diameter: d,
        ..particle(
            id,
            DVec3::new(x, 0.0, 0.0),
            DVec3::new(v, 0.0, 0.0),
            DVec3::ZERO,
        )
    };
    let mut sys: dem::System =
        dem::System::new(cfg, [body(0, xa, va, da), body(1, xb, vb, db)]).unwrap();
    let (ma, mb) = (sys.particles.mass[0], sys.particles.mass[1]);
    assert!((mb / ma - 8.0).abs() < 1e-12);
    let tc = LinearSpringDashpot::new(&params(1.6e4, e, 0.3)).contact_time(reduced_mass(ma, mb));
    let p0 = ma * va + mb * vb;
    let duration = contact_duration(&mut sys, tc / per_contact, tc, |s| {
        s.particles.pos[0].distance(s.particles.pos[1]) - 0.5 * (da + db)
    });
    let v = &sys.particles.vel;
    let p1 = ma * v[0].x + mb * v[1].x;
    assert!(
        (p1 - p0).abs() < 1e-12 * p0.abs(),
        "momentum {p0} then {p1}"
    );
    let off_axis = |u: DVec3| u.y.abs() + u.z.abs();
    assert!(
        off_axis(v[0]) + off_axis(v[1]) == 0.0,
        "head on stays head on"
    );
    ((v[1].x - v[0].x) / (va - vb), duration, tc)
}

/// Gaps before impact, chosen so that contact starts at different phases within a step.
///
/// The dashpot force jumps to η v at contact onset and end, so without the weighting of
/// `dem::contact::dashpot_weight` the discrete rebound would depend on the phase (up to 5% for
/// e = 0.3 at Δt = t_c/50).
const GAPS: [f64; 3] = [0.37e-4, 1.13e-4, 2.71e-4];

/// Steps per contact time and the restitutions checked with them: the contract's default step
/// for strong and weak damping, and the coarser step of the shipped scenarios (t_c/25) with
/// their restitutions, 0.9 in the laboratory and 0.5 at furnace scale. (At t_c/25, e = 0.3
/// rebounds 1.1% low.)
const CASES: [(f64, &[f64]); 2] = [(50.0, &[0.3, 0.9]), (25.0, &[0.5, 0.9])];

/// Rebound within 1% of e and contact duration within 2% of t_c, at every gap.
fn check_rebound(impact: fn(f64, f64, f64) -> (f64, f64, f64)) {
    let cases = CASES
        .into_iter()
        .flat_map(|(n, es)| es.iter().map(move |&e| (n, e)))
        .flat_map(|(n, e)| GAPS.map(|g| (n, e, g)));
    for (n, e, gap) in cases {
        let (measured, duration, tc) = impact(e, gap, n);
        eprintln!(
            "t_c/{n}, e = {e}, gap {gap}: measured {measured}, duration/t_c {}",
            duration / tc
        );
        assert!(
            (measured / e - 1.0).abs() < 0.01,
            "e = {e}, gap {gap}: measured {measured}"
        );
        assert!(
            (duration / tc - 1.0).abs() < 0.02,
            "e = {e}: duration {duration} vs t_c {tc}"
        );
    }
}

#[test]
fn restitution_particle_wall() {
    check_rebound(wall_impact);
}

#[test]
fn restitution_particle_particle() {
    check_rebound(pair_impact);
}

#[test]
fn restitution_of_unequal_spheres() {
    check_rebound(unequal_impact);
}

/// Oblique impact on a wall in gross sliding (tan θ > 7μ(1+e)/2): rigid-body impulse theory
/// gives v_t'/v_t = 1 − μ(1+e)/tan θ and ω' = 5μ(1+e)v_n/(2R).
#[test]
fn oblique_impact_gross_sliding() {
    let (e, mu) = (0.9, 0.3);
    for tan_theta in [3.0, 6.0] {
        let mut walls = [false; 6];
        walls[4] = true;
        let cfg = config(e, mu, walls);
        let r = 0.5 * D;
        let vn = 1.0;
        let vt = vn * tan_theta;
        let mut sys: dem::System = dem::System::new(
            cfg,
            [particle(
                0,
                DVec3::new(0.0, 0.0, -0.5 + r + 1e-5),
                DVec3::new(vt, 0.0, -vn),
                DVec3::ZERO,
            )],
        )
        .unwrap();
        let dt = sys.min_contact_time() / 50.0;
        run_until(&mut sys, dt, 10_000, |s| {
            s.particles.vel[0].z > 0.0 && s.particles.pos[0].z > -0.5 + r + 1e-5
        });
        let v = sys.particles.vel[0];
        let w = sys.particles.omega[0];
        let et = v.x / vt;
        let et_theory = 1.0 - mu * (1.0 + e) / tan_theta;
        assert!(
            (et / et_theory - 1.0).abs() < 0.02,
            "tanθ {tan_theta}: e_t {et} vs {et_theory}"
        );
        // Sliding along +x on the floor (n = −z): friction −x at the contact point spins ω_y > 0 (towards rolling).
        let w_theory = 5.0 * mu * (1.0 + e) * vn / (2.0 * r);
        assert!(
            (w.y / w_theory - 1.0).abs() < 0.02,
            "tanθ {tan_theta}: ω {} vs {w_theory}",
            w.y
        );
        assert!(w.x.abs() < 1e-9 && w.z.abs() < 1e-9);
    }
}

/// Each face has its own wall law: in one box, an oblique impact on a smooth front wall (y−,
/// μ = 0, e = 0.5) keeps its tangential velocity exactly and rebounds with e = 0.5, while the same
/// impact on the floor (z−, μ = 0.3, e = 0.9) loses tangential speed by rigid-body impulse theory,
/// v_t'/v_t = 1 − μ(1+e)/tan θ.
#[test]
fn faces_have_their_own_wall_law() {
    let mut walls = [false; 6];
    walls[2] = true;
    walls[4] = true;
    let mut cfg = config(0.9, 0.3, walls);
    cfg.wall_contact[2] = params(1.6e4, 0.5, 0.0);
    let r = 0.5 * D;
    let (vn, vt) = (1.0, 3.0);
    let near = -0.5 + r + 1e-5;
    let mut sys: dem::System = dem::System::new(
        cfg,
        [
            particle(
                0,
                DVec3::new(0.0, near, 0.0),
                DVec3::new(vt, -vn, 0.0),
                DVec3::ZERO,
            ),
            particle(
                1,
                DVec3::new(0.0, 0.0, near),
                DVec3::new(vt, 0.0, -vn),
                DVec3::ZERO,
            ),
        ],
    )
    .unwrap();
    let dt = sys.min_contact_time() / 50.0;
    // Slots follow a spatial sort: find the particles by id.
    let slot = |s: &dem::System, id: u64| s.particles.id.iter().position(|&i| i == id).unwrap();
    run_until(&mut sys, dt, 10_000, |s| {
        let (p, a, b) = (&s.particles, slot(s, 0), slot(s, 1));
        p.vel[a].y > 0.0 && p.pos[a].y > near && p.vel[b].z > 0.0 && p.pos[b].z > near
    });
    let (p, a, b) = (&sys.particles, slot(&sys, 0), slot(&sys, 1));
    let (front, floor) = (p.vel[a], p.vel[b]);
    assert_eq!(
        front.x, vt,
        "a frictionless wall exerts no tangential force"
    );
    assert_eq!(p.omega[a], DVec3::ZERO);
    assert!(
        (front.y / vn - 0.5).abs() < 0.005,
        "front wall e = {}",
        front.y / vn
    );
    let et_theory = 1.0 - 0.3 * (1.0 + 0.9) / (vt / vn);
    assert!(
        (floor.x / vt / et_theory - 1.0).abs() < 0.02,
        "floor e_t {} vs {et_theory}",
        floor.x / vt
    );
    assert!(
        (floor.z / vn - 0.9).abs() < 0.005,
        "floor e = {}",
        floor.z / vn
    );
}

/// Pair forces obey Newton's third law exactly and conserve linear momentum, including
/// tangential forces with spin.
#[test]
fn newton_third_law_and_momentum() {
    let cfg = config(0.5, 0.3, [false; 6]);
    let x0 = 0.5 * D - 1e-4;
    let mut sys: dem::System = dem::System::new(
        cfg,
        [
            particle(
                0,
                DVec3::new(-x0, 0.0, 0.0),
                DVec3::new(0.3, 0.2, -0.1),
                DVec3::new(5.0, -3.0, 1.0),
            ),
            particle(
                1,
                DVec3::new(x0, 0.001, 0.0),
                DVec3::new(-0.3, 0.0, 0.4),
                DVec3::new(-2.0, 0.0, 7.0),
            ),
        ],
    )
    .unwrap();
    let dt = sys.min_contact_time() / 50.0;
    let p0 =
        sys.particles.vel[0] * sys.particles.mass[0] + sys.particles.vel[1] * sys.particles.mass[1];
    for _ in 0..20 {
        sys.step(dt).unwrap();
        let f = &sys.particles.force;
        assert_eq!(f[0], -f[1], "forces must be exactly opposite");
        assert!(f[0].length() > 0.0);
        let p = sys.particles.vel[0] * sys.particles.mass[0]
            + sys.particles.vel[1] * sys.particles.mass[1];
        assert!((p - p0).length() < 1e-15);
    }
}

/// The stick regime, dynamically: a sphere released at rest on the floor under gravity tilted by
/// θ = 20° (the floor is an incline). With μ = 0.3 above (2/7)·tan θ = 0.104 the tangential
/// spring holds the contact point and the sphere rolls without slipping, accelerating at
/// (5/7)·g·sin θ = 2.396 m/s² with v = ω r; with μ = 0.05 below it the contact slides and the
/// sphere accelerates at g(sin θ − μ cos θ) = 2.894 m/s², spun by the friction μ m g cos θ
/// alone, dω/dt = 5 μ g cos θ/(2r) (a solid sphere, I = m d²/10).
#[test]
fn a_sphere_rolls_down_an_incline_when_friction_holds_and_slides_when_not() {
    let (theta, g) = (20f64.to_radians(), 9.81);
    let r = 0.5 * D;
    for (mu, rolls) in [(0.3, true), (0.05, false)] {
        let mut walls = [false; 6];
        walls[4] = true;
        let mut cfg = config(0.5, mu, walls);
        cfg.gravity = DVec3::new(g * theta.sin(), 0.0, -g * theta.cos());
        // Resting on the floor at the static overlap m g cos θ / k.
        let overlap = mass() * g * theta.cos() / 1.6e4;
        let start = DVec3::new(-0.4, 0.0, -0.5 + r - overlap);
        let mut sys: dem::System =
            dem::System::new(cfg, [particle(0, start, DVec3::ZERO, DVec3::ZERO)]).unwrap();
        let dt = sys.min_contact_time() / 50.0;
        // Past the start-up of the tangential spring, then 0.2 s measured.
        let (t0, t1) = (0.02, 0.22);
        run_until(&mut sys, dt, 1_000_000, |s| s.time() >= t0);
        let (v0, w0) = (sys.particles.vel[0].x, sys.particles.omega[0].y);
        run_until(&mut sys, dt, 1_000_000, |s| s.time() >= t1);
        let (v1, w1) = (sys.particles.vel[0].x, sys.particles.omega[0].y);
        let a = (v1 - v0) / (t1 - t0);
        let alpha = (w1 - w0) / (t1 - t0);
        let (a_theory, alpha_theory) = if rolls {
            let a = 5.0 / 7.0 * g * theta.sin();
            (a, a / r)
        } else {
            let a = g * (theta.sin() - mu * theta.cos());
            (a, 5.0 * mu * g * theta.cos() / (2.0 * r))
        };
        println!(
            "μ = {mu}: a = {a:.4} m/s² ({a_theory:.4}), dω/dt = {alpha:.1} 1/s² ({alpha_theory:.1}), \
             slip at the end {:.2e} m/s",
            v1 - w1 * r
        );
        assert!((a / a_theory - 1.0).abs() < 2e-3, "μ = {mu}: a = {a}");
        assert!(
            (alpha / alpha_theory - 1.0).abs() < 2e-3,
            "μ = {mu}: dω/dt = {alpha}"
        );
        if rolls {
            assert!(
                (v1 - w1 * r).abs() < 1e-3 * v1,
                "rolling, the contact point slips"
            );
        }
    }
}
