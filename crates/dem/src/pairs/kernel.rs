//! The contact forces of particle pairs (paper eqs. 8–13), one pair at a time and four at a time.
//!
//! The four-lane kernel repeats the one-pair kernel operation for operation, with every branch
//! a select, so that a dense bed's unpredictable outcomes (touching or not, sticking or sliding)
//! cost no mispredicted jumps; a test holds the two equal bit for bit.

use super::{List, PairKernel, PairOut, BATCH};
use crate::contact::{
    dashpot_weight, dashpot_weight_lanes, reduced_mass, rotate_into_plane, rotate_into_plane_lanes,
    NormalLaw, TangentialLaw,
};
use crate::first_bad::FirstBad;
use crate::lanes::{F4, LANES, V4};
use crate::particles::Particles;
use glam::DVec3;

/// The pair forces of one evaluation.
pub(crate) struct ContactKernel<'a, N, T> {
    pub particles: &'a Particles,
    pub laws: (N, T),
    /// Δt of the slip increment (0 in the first evaluation).
    pub slip_dt: f64,
    /// How far ahead of the half-step velocity the dashpots look (½Δt).
    pub predict: f64,
    /// Largest approach of two particles within half a step.
    pub approach: f64,
    /// Deepest overlap allowed, as a fraction of the smaller diameter.
    pub max_overlap: f64,
    /// The first pair found deeper than that.
    pub too_deep: &'a FirstBad,
}

impl<N: NormalLaw, T: TangentialLaw> ContactKernel<'_, N, T> {
    /// A pair farther apart than any approach within half a step: no force, and only a spring
    /// to release (None when nearer).
    #[inline(always)]
    fn beyond_reach(&self, (i, j): (usize, usize), hist: &mut DVec3) -> Option<PairOut> {
        let p = self.particles;
        let dist2 = (p.pos[j] - p.pos[i]).length_squared();
        let far = p.radius[i] + p.radius[j] + self.approach;
        if dist2 < far * far {
            return None;
        }
        let mut out = PairOut::default();
        if *hist != DVec3::ZERO {
            out.dissipated = self.laws.1.elastic_energy(*hist);
            *hist = DVec3::ZERO;
        }
        Some(out)
    }

    /// Forces of one particle pair within reach (paper eqs. 8–13), i < j, n from i to j.
    ///
    /// The slip increment uses the half-step velocities, which are exactly the motion of this
    /// step; the dashpots use the velocities predicted to the end of the step.
    #[inline(always)]
    fn within_reach(&self, i: usize, j: usize, q: usize, hist: &mut DVec3) -> PairOut {
        let p = self.particles;
        let (normal, tangential) = self.laws;
        let (slip_dt, predict) = (self.slip_dt, self.predict);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let d = p.pos[j] - p.pos[i];
        let dist2 = d.length_squared();
        let reach = ri + rj;
        let vi = p.vel[i] + predict * p.inv_mass[i] * p.force[i];
        let vj = p.vel[j] + predict * p.inv_mass[j] * p.force[j];
        let mut out = PairOut::default();
        if dist2 >= reach * reach {
            // Apart: a spring left over from the contact is released as dissipation.
            if *hist != DVec3::ZERO {
                out.dissipated = tangential.elastic_energy(*hist);
                *hist = DVec3::ZERO;
            }
            // Within half a step of touching, the dashpot acts for part of the step:
            // dist < reach + h with h = ½Δt|v_i − v_j|, tested without a square root.
            let h2 = 0.25 * slip_dt * slip_dt * (vi - vj).length_squared();
            let lhs = dist2 - reach * reach - h2;
            if lhs >= 0.0 && lhs * lhs >= 4.0 * reach * reach * h2 {
                return out;
            }
        }
        let dist = dist2.sqrt();
        let n = d / dist;
        let overlap = reach - dist;
        let m_eff = reduced_mass(p.mass[i], p.mass[j]);
        let closing = (vi - vj).dot(n);
        let weight = dashpot_weight(overlap, closing, slip_dt);
        let nr = normal.respond(overlap, closing, m_eff, weight);
        out.force = -nr.force * n;
        out.dissipated += nr.power * slip_dt;
        if overlap <= 0.0 {
            return out;
        }
        if overlap > self.max_overlap * 2.0 * ri.min(rj) {
            self.too_deep.flag(q);
        }
        let rel =
            |vi: DVec3, vj: DVec3, wi: DVec3, wj: DVec3| vi - vj + (ri * wi + rj * wj).cross(n);
        let rel_h = rel(p.vel[i], p.vel[j], p.omega[i], p.omega[j]);
        let rel_p = rel(
            vi,
            vj,
            p.omega[i] + predict * p.inv_inertia[i] * p.torque[i],
            p.omega[j] + predict * p.inv_inertia[j] * p.torque[j],
        );
        *hist = rotate_into_plane(*hist, n);
        let slip_h = rel_h - n * rel_h.dot(n);
        let slip_p = rel_p - n * closing;
        let tr = tangential.respond(hist, slip_h * slip_dt, slip_p, nr.force, m_eff, slip_dt);
        out.force += tr.force;
        out.arm = n.cross(tr.force);
        out.dissipated += tr.dissipated;
        out
    }

    /// [`Self::within_reach`] for four pairs, lane l being pair `q0 + ks[l]`.
    #[inline(always)]
    fn four(
        &self,
        q0: usize,
        ks: [u8; LANES],
        list: List,
        hist: &mut [DVec3],
        out: &mut [PairOut],
    ) {
        let p = self.particles;
        let (normal, tangential) = self.laws;
        let (slip_dt, predict) = (self.slip_dt, self.predict);
        let zero = F4::splat(0.0);
        let ij: [(usize, usize); LANES] = std::array::from_fn(|l| list.pair(q0 + ks[l] as usize));
        let fi: [usize; LANES] = std::array::from_fn(|l| ij[l].0);
        let fj: [usize; LANES] = std::array::from_fn(|l| ij[l].1);
        let scalar = |col: &[f64], at: &[usize; LANES]| F4::new(at.map(|k| col[k]));
        let vector = |col: &[DVec3], at: &[usize; LANES]| V4::gather(|l| col[at[l]]);
        let (ri, rj) = (scalar(&p.radius, &fi), scalar(&p.radius, &fj));
        let d = vector(&p.pos, &fj) - vector(&p.pos, &fi);
        let (vel_i, vel_j) = (vector(&p.vel, &fi), vector(&p.vel, &fj));
        let (omega_i, omega_j) = (vector(&p.omega, &fi), vector(&p.omega, &fj));
        let vi = vel_i + (predict * scalar(&p.inv_mass, &fi)) * vector(&p.force, &fi);
        let vj = vel_j + (predict * scalar(&p.inv_mass, &fj)) * vector(&p.force, &fj);
        let hist0 = V4::gather(|l| hist[ks[l] as usize]);
        let dist2 = d.length_squared();
        let reach = ri + rj;

        let apart = dist2.ge(reach * reach);
        let release = apart & hist0.nonzero();
        let released = release.select(tangential.elastic_energy_lanes(hist0), zero);
        let hist1 = release.select_v(V4::ZERO, hist0);
        let h2 = 0.25 * slip_dt * slip_dt * (vi - vj).length_squared();
        let lhs = dist2 - reach * reach - h2;
        let skip = apart & lhs.ge(zero) & (lhs * lhs).ge(4.0 * reach * reach * h2);

        let dist = dist2.sqrt();
        let n = d / dist;
        let overlap = reach - dist;
        let (mi, mj) = (scalar(&p.mass, &fi), scalar(&p.mass, &fj));
        let m_eff = mi * mj / (mi + mj);
        let closing = (vi - vj).dot(n);
        let weight = dashpot_weight_lanes(overlap, closing, slip_dt);
        let (f_n, power) = normal.respond_lanes(overlap, closing, m_eff, weight);
        let push = -f_n * n;
        let damped = released + power * slip_dt;
        let touching = !overlap.le(zero) & !skip;
        let deep = touching & overlap.gt(self.max_overlap * 2.0 * ri.min(rj));

        let rel = |vi: V4, vj: V4, wi: V4, wj: V4| vi - vj + (ri * wi + rj * wj).cross(n);
        let rel_h = rel(vel_i, vel_j, omega_i, omega_j);
        let wpi = omega_i + (predict * scalar(&p.inv_inertia, &fi)) * vector(&p.torque, &fi);
        let wpj = omega_j + (predict * scalar(&p.inv_inertia, &fj)) * vector(&p.torque, &fj);
        let rel_p = rel(vi, vj, wpi, wpj);
        let mut spring = rotate_into_plane_lanes(hist1, n);
        let slip_h = rel_h - n * rel_h.dot(n);
        let slip_p = rel_p - n * closing;
        let (f_t, lost) =
            tangential.respond_lanes(&mut spring, slip_h * slip_dt, slip_p, f_n, m_eff, slip_dt);

        let force = touching.select_v(push + f_t, skip.select_v(V4::ZERO, push));
        let arm = touching.select_v(n.cross(f_t), V4::ZERO);
        let dissipated = touching.select(damped + lost, skip.select(released, damped));
        let spring = touching.select_v(spring, hist1);
        let (force, arm, spring) = (force.lanes(), arm.lanes(), spring.lanes());
        let dissipated = dissipated.to_array();
        for l in 0..LANES {
            let k = ks[l] as usize;
            out[k] = PairOut {
                force: force[l],
                arm: arm[l],
                dissipated: dissipated[l],
            };
            hist[k] = spring[l];
        }
        if deep.any() {
            for l in (0..LANES).filter(|&l| deep.holds(l)) {
                self.too_deep.flag(q0 + ks[l] as usize);
            }
        }
    }
}

impl<N: NormalLaw, T: TangentialLaw> PairKernel for ContactKernel<'_, N, T> {
    #[inline(always)]
    fn one(&self, i: usize, j: usize, q: usize, hist: &mut DVec3) -> PairOut {
        match self.beyond_reach((i, j), hist) {
            Some(out) => out,
            None => self.within_reach(i, j, q, hist),
        }
    }

    /// Pairs beyond reach are settled one by one, and only those that release a spring are kept;
    /// those within reach go four at a time, and the last few one by one.
    #[inline(always)]
    fn batch(
        &self,
        q0: usize,
        sel: &mut [u8],
        list: List,
        hist: &mut [DVec3],
        out: &mut [PairOut],
    ) -> usize {
        let mut near = [0u8; BATCH];
        let (mut count, mut kept) = (0, 0);
        for s in 0..sel.len() {
            let k = sel[s];
            let ku = k as usize;
            match self.beyond_reach(list.pair(q0 + ku), &mut hist[ku]) {
                // The energy of a released spring is ½k_t|δ|² ≥ +0: zero means all +0.
                Some(o) if o.dissipated == 0.0 => continue,
                Some(o) => out[ku] = o,
                None => {
                    near[count] = k;
                    count += 1;
                }
            }
            sel[kept] = k;
            kept += 1;
        }
        let groups = near[..count].chunks_exact(LANES);
        let rest = groups.remainder();
        for g in groups {
            self.four(q0, [g[0], g[1], g[2], g[3]], list, hist, out);
        }
        for &k in rest {
            let (k, q) = (k as usize, q0 + k as usize);
            let (i, j) = list.pair(q);
            out[k] = self.within_reach(i, j, q, &mut hist[k]);
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{ContactParams, LinearSpringDashpot, MindlinCoulomb};
    use crate::particles::NewParticle;
    use proptest::prelude::*;

    /// One pair of its own: the gap between the surfaces as a fraction of the smaller radius
    /// (negative: overlapping), the direction from i to j, velocities, the last step's forces and
    /// torques, and the tangential spring as a fraction of μ F_n / k_t (above 1: sliding).
    #[derive(Debug, Clone)]
    struct Case {
        radii: (f64, f64),
        gap: f64,
        dir: [f64; 3],
        motion: [f64; 12],
        loads: [f64; 12],
        spring: [f64; 3],
    }

    fn case() -> impl Strategy<Value = Case> {
        let gap = prop_oneof![
            Just(0.0),
            -0.3..0.0f64,
            -0.02..0.02f64,
            0.0..0.3f64,
            // Within a step's approach of touching, and beyond it.
            0.0..1e-3f64,
        ];
        let spring = prop_oneof![
            Just([0.0; 3]),
            proptest::array::uniform3(-1.0..1.0f64),
            proptest::array::uniform3(-1e-4..1e-4f64),
        ];
        (
            (0.002..0.004f64, 0.002..0.004f64),
            gap,
            proptest::array::uniform3(-1.0..1.0f64),
            proptest::array::uniform12(-2.0..2.0f64),
            proptest::array::uniform12(-1.0..1.0f64),
            spring,
        )
            .prop_map(|(radii, gap, dir, motion, loads, spring)| Case {
                radii,
                gap,
                dir,
                motion,
                loads,
                spring,
            })
    }

    /// Two particles per case and the list of their pairs.
    fn bed(cases: &[Case]) -> (Particles, Vec<u32>, Vec<u32>, Vec<DVec3>) {
        let mut p = Particles::default();
        let (mut first, mut partner, mut hist) = (vec![], vec![], vec![]);
        for (k, c) in cases.iter().enumerate() {
            let dir = DVec3::from_array(c.dir).try_normalize().unwrap_or(DVec3::X);
            let (ri, rj) = c.radii;
            let xi = DVec3::new(k as f64, 0.0, 0.0);
            let xj = xi + dir * (ri + rj + c.gap * ri.min(rj));
            let m = |a: usize| DVec3::new(c.motion[a], c.motion[a + 1], c.motion[a + 2]);
            for (x, r, v, w) in [(xi, ri, m(0), m(3)), (xj, rj, m(6), m(9))] {
                p.push(NewParticle {
                    id: p.len() as u64,
                    pos: x,
                    vel: v,
                    omega: w * 100.0,
                    diameter: 2.0 * r,
                    density: 1000.0,
                });
            }
            let l = |a: usize| DVec3::new(c.loads[a], c.loads[a + 1], c.loads[a + 2]);
            let n = p.len();
            (p.force[n - 2], p.torque[n - 2]) = (l(0) * 0.2, l(3) * 1e-4);
            (p.force[n - 1], p.torque[n - 1]) = (l(6) * 0.2, l(9) * 1e-4);
            first.push(2 * k as u32);
            partner.push(2 * k as u32 + 1);
            // μ F_n / k_t for an overlap of 1% of a radius.
            let scale = 0.3 * 1.6e4 * 0.01 * ri / (1.6e4 * 2.0 / 7.0);
            hist.push(DVec3::from_array(c.spring) * scale);
        }
        (p, first, partner, hist)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Four pairs at a time give every pair exactly what one pair at a time gives: the
        /// force, the lever, the dissipation, the spring and the too-deep flag, bit for bit.
        #[test]
        fn four_lanes_equal_one_pair_bit_for_bit(cases in proptest::collection::vec(case(), 1..40)) {
            let (p, first, partner, hist0) = bed(&cases);
            let params = ContactParams {
                stiffness: 1.6e4,
                restitution: 0.9,
                friction: 0.3,
                stiffness_ratio: 2.0 / 7.0,
            };
            let laws = (LinearSpringDashpot::new(&params), MindlinCoulomb::new(&params));
            let dt = 1e-5;
            let (deep_one, deep_four) = (FirstBad::new(), FirstBad::new());
            let kernel = |too_deep| ContactKernel {
                particles: &p,
                laws,
                slip_dt: dt,
                predict: 0.5 * dt,
                approach: dt * 4.0,
                max_overlap: 0.1,
                too_deep,
            };
            let list = List { first: &first, partner: &partner };
            let (one, four) = (kernel(&deep_one), kernel(&deep_four));
            let mut hist_one = hist0.clone();
            let want: Vec<PairOut> = (0..first.len())
                .map(|q| one.one(2 * q, 2 * q + 1, q, &mut hist_one[q]))
                .collect();
            let mut hist_four = hist0.clone();
            let mut got = vec![PairOut::default(); first.len()];
            let mut sel: Vec<u8> = (0..first.len() as u8).collect();
            let kept = four.batch(0, &mut sel, list, &mut hist_four, &mut got);
            let b = |v: DVec3| v.to_array().map(f64::to_bits);
            // The pairs left out are those whose output is all +0; the kept stay in order.
            prop_assert!(sel[..kept].windows(2).all(|w| w[0] < w[1]));
            for q in (0..first.len()).filter(|&q| !sel[..kept].contains(&(q as u8))) {
                let zero = [0.0f64.to_bits(); 3];
                prop_assert_eq!(b(want[q].force), zero, "left out pair {}", q);
                prop_assert_eq!(b(want[q].arm), zero);
                prop_assert_eq!(want[q].dissipated.to_bits(), 0.0f64.to_bits());
            }
            for q in 0..first.len() {
                prop_assert_eq!(b(got[q].force), b(want[q].force), "force of pair {}", q);
                prop_assert_eq!(b(got[q].arm), b(want[q].arm), "lever of pair {}", q);
                prop_assert_eq!(got[q].dissipated.to_bits(), want[q].dissipated.to_bits());
                prop_assert_eq!(b(hist_four[q]), b(hist_one[q]), "spring of pair {}", q);
            }
            prop_assert_eq!(deep_four.get(), deep_one.get());
        }
    }
}
