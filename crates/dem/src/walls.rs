//! Contacts of one particle with the box's walls: a wall is a particle of infinite mass and
//! radius, with the face's own law (paper eqs. 8–13), so the pair laws apply with the particle's
//! own mass for the reduced mass.

use crate::contact::{dashpot_weight, NormalLaw, TangentialLaw};
use glam::DVec3;

/// Box faces in the order x-, x+, y-, y+, z-, z+.
pub const FACES: usize = 6;

/// The state of one particle that its wall contacts read.
pub(crate) struct Body {
    pub x: DVec3,
    pub r: f64,
    pub m: f64,
    /// Velocities at the half step, which move the contact point this step.
    pub v: DVec3,
    pub w: DVec3,
    /// Velocities predicted to the end of the step, which drive the dashpots.
    pub vp: DVec3,
    pub wp: DVec3,
}

/// What the contacts add to, in the order they are found.
pub(crate) struct WallSums {
    pub force: DVec3,
    pub torque: DVec3,
    pub dissipated: f64,
}

/// The walled faces and their laws for one force evaluation.
pub(crate) struct Walls<'a, N, T> {
    /// Which faces are walls.
    walled: [bool; FACES],
    min: DVec3,
    max: DVec3,
    /// Deepest overlap allowed, as a fraction of the particle's diameter.
    max_overlap: f64,
    laws: &'a [(N, T); FACES],
    /// Distance to the nearest wall is the smaller of `x − lo` and `hi − x`, per axis; open
    /// faces sit at infinity.
    lo: DVec3,
    hi: DVec3,
}

impl<'a, N: NormalLaw, T: TangentialLaw> Walls<'a, N, T> {
    /// The box `min`–`max` with walls on the faces marked in `walled`.
    pub fn new(
        (min, max): (DVec3, DVec3),
        walled: [bool; FACES],
        max_overlap: f64,
        laws: &'a [(N, T); FACES],
    ) -> Self {
        let open = |f: usize| if walled[f] { 0.0 } else { f64::INFINITY };
        Self {
            walled,
            min,
            max,
            max_overlap,
            laws,
            lo: min - DVec3::new(open(0), open(2), open(4)),
            hi: max + DVec3::new(open(1), open(3), open(5)),
        }
    }

    /// Adds the wall forces on `b` to `sums`, advancing its springs (`loaded_bits` has bit f
    /// set while the spring against face f holds energy); returns whether an overlap is deeper
    /// than `run.max_overlap` allows.
    ///
    /// `springs` holds one spring per axis, shared by the axis's two faces: a particle narrower
    /// than the box releases its spring against one before it can touch the other.
    #[inline(always)]
    pub fn touch(
        &self,
        b: &Body,
        springs: &mut [DVec3; 3],
        loaded_bits: &mut u8,
        slip_dt: f64,
        sums: &mut WallSums,
    ) -> bool {
        let mut loaded = *loaded_bits;
        // Most particles are far from every wall and hold no wall spring: the face loop below
        // would skip every face (a margin above round-off keeps the shortcut exact).
        let gap = (b.x - self.lo).min(self.hi - b.x).min_element();
        let reach = b.r + 0.5 * slip_dt * b.vp.abs().max_element();
        if loaded == 0 && gap > reach * (1.0 + 1e-9) {
            return false;
        }
        let mut deep = false;
        for face in 0..FACES {
            if !self.walled[face] {
                continue;
            }
            let hist = &mut springs[face / 2];
            let (a, is_max) = (face / 2, face % 2 == 1);
            let sign = if is_max { 1.0 } else { -1.0 };
            let gap = if is_max {
                self.max[a] - b.x[a]
            } else {
                b.x[a] - self.min[a]
            };
            let overlap = b.r - gap;
            let closing = sign * b.vp[a];
            let bit = 1u8 << face;
            if overlap <= 0.0 {
                if loaded & bit != 0 {
                    sums.dissipated += self.laws[face].1.elastic_energy(*hist);
                    *hist = DVec3::ZERO;
                    loaded &= !bit;
                }
                // Farther than half a step of approach: nothing at all.
                if overlap + 0.5 * slip_dt * closing.abs() <= 0.0 {
                    continue;
                }
            }
            // The axis's spring still held against the opposite wall (a slot within a step's
            // travel of a diameter) is released before this face takes it up.
            let opposite = 1u8 << (face ^ 1);
            if overlap > 0.0 && loaded & bit == 0 && loaded & opposite != 0 {
                sums.dissipated += self.laws[face ^ 1].1.elastic_energy(*hist);
                *hist = DVec3::ZERO;
                loaded &= !opposite;
            }
            let (wall_n, wall_t) = self.laws[face];
            let mut n = DVec3::ZERO;
            n[a] = sign;
            let weight = dashpot_weight(overlap, closing, slip_dt);
            let nr = wall_n.respond(overlap, closing, b.m, weight);
            sums.dissipated += nr.power * slip_dt;
            if overlap <= 0.0 {
                sums.force -= nr.force * n;
                continue;
            }
            deep |= overlap > self.max_overlap * 2.0 * b.r;
            let rel_h = b.v + b.r * b.w.cross(n);
            let rel_p = b.vp + b.r * b.wp.cross(n);
            let slip_h = rel_h - n * rel_h.dot(n);
            let slip_p = rel_p - n * closing;
            let tr = wall_t.respond(hist, slip_h * slip_dt, slip_p, nr.force, b.m, slip_dt);
            if *hist != DVec3::ZERO {
                loaded |= bit;
            }
            sums.force += -nr.force * n + tr.force;
            sums.torque += b.r * n.cross(tr.force);
            sums.dissipated += tr.dissipated;
        }
        *loaded_bits = loaded;
        deep
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{ContactParams, LinearSpringDashpot, MindlinCoulomb, MINDLIN_RATIO};

    fn no_sums() -> WallSums {
        WallSums {
            force: DVec3::ZERO,
            torque: DVec3::ZERO,
            dissipated: 0.0,
        }
    }

    /// A sphere in a slot a micrometre wider than itself, pressed into x+ while sliding, then into
    /// x− a step later: x+'s spring is released (its energy dissipated) before x− takes up the
    /// axis's spring, so x− starts from no spring, as a sphere that never touched x+ does.
    #[test]
    fn the_opposite_wall_starts_from_no_spring() {
        let c = ContactParams {
            stiffness: 1.6e4,
            restitution: 0.9,
            friction: 0.3,
            stiffness_ratio: MINDLIN_RATIO,
        };
        let laws = [(LinearSpringDashpot::new(&c), MindlinCoulomb::new(&c)); FACES];
        let (r, dt) = (0.003, 1e-5);
        let width = 2.0 * r + 1e-6;
        let mut walled = [false; FACES];
        walled[0] = true;
        walled[1] = true;
        let walls = Walls::new(
            (DVec3::ZERO, DVec3::new(width, 1.0, 1.0)),
            walled,
            0.25,
            &laws,
        );
        let slide = DVec3::new(0.0, 0.0, 0.1);
        let body = |x: f64| Body {
            x: DVec3::new(x, 0.5, 0.5),
            r,
            m: 1e-4,
            v: slide,
            w: DVec3::ZERO,
            vp: slide,
            wp: DVec3::ZERO,
        };
        let (mut springs, mut loaded, mut sums) = ([DVec3::ZERO; 3], 0u8, no_sums());
        walls.touch(
            &body(width - r + 1e-6),
            &mut springs,
            &mut loaded,
            dt,
            &mut sums,
        );
        assert_eq!(loaded, 0b10, "loaded against x+");
        let held = springs[0];
        let released = laws[1].1.elastic_energy(held);
        assert!(released > 0.0);
        let mut after = no_sums();
        walls.touch(&body(r - 1e-6), &mut springs, &mut loaded, dt, &mut after);
        assert_eq!(loaded, 0b01, "x+ released, x− loaded");
        let (mut alone, mut alone_loaded, mut alone_sums) = ([DVec3::ZERO; 3], 0u8, no_sums());
        walls.touch(
            &body(r - 1e-6),
            &mut alone,
            &mut alone_loaded,
            dt,
            &mut alone_sums,
        );
        assert_eq!(springs, alone);
        assert_eq!(after.force, alone_sums.force);
        let extra = after.dissipated - alone_sums.dissipated;
        assert!(
            (extra - released).abs() <= 1e-9 * after.dissipated,
            "{extra} against {released}"
        );
    }
}
