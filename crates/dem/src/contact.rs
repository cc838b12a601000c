//! Contact laws as orthogonal pieces (normal × tangential), after LAMMPS GRANULAR and MercuryDPM.
//!
//! The pair loop in [`crate::System`] is generic over [`NormalLaw`] and [`TangentialLaw`], so a
//! combination is monomorphised once and no contact pays for dynamic dispatch.

use crate::lanes::{F4, V4};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// k_t/k_n from Mindlin's no-slip solution, 2(1−ν)/(2−ν), at ν = 0.3 (docs/physics.md, "Particles
/// and contacts", "Thornton & Yin").
pub const MINDLIN_RATIO: f64 = 2.0 * (1.0 - 0.3) / (2.0 - 0.3);

/// Material constants of one kind of contact (particle–particle or particle–wall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// k_n, N/m.
    pub stiffness: f64,
    /// Coefficient of normal restitution e, in (0, 1].
    pub restitution: f64,
    /// Coulomb coefficient μ.
    pub friction: f64,
    /// k_t/k_n.
    #[serde(default = "mindlin_ratio")]
    pub stiffness_ratio: f64,
}

fn mindlin_ratio() -> f64 {
    MINDLIN_RATIO
}

/// Damping ratio γ = α/√(1+α²) with α = −ln(e)/π (paper eq. 12).
///
/// With η = 2γ√(Mk) a linear spring-dashpot oscillator of mass M rebounds with exactly e.
pub fn damping_ratio(restitution: f64) -> f64 {
    let alpha = -restitution.ln() / std::f64::consts::PI;
    alpha / (1.0 + alpha * alpha).sqrt()
}

/// Reduced mass m_i m_j/(m_i+m_j) (docs/physics.md, "Particles and contacts"; the paper's eq. 11
/// writes m_i).
pub fn reduced_mass(mi: f64, mj: f64) -> f64 {
    mi * mj / (mi + mj)
}

/// Fraction of the step around the force evaluation, [t − Δt/2, t + Δt/2], during which the
/// contact is closed, from the overlap and the closing speed at t.
///
/// The spring force vanishes at the contact boundary, but the dashpot force jumps to η v_n. A
/// force sampled once per step then misplaces up to half a step of dashpot impulse, depending on
/// where in the step the contact opens or closes; at Δt = t_c/50 that moves e = 0.3 by up to 5%.
/// Weighting the dashpot by the closed fraction makes the impulse second-order accurate for
/// every phase (e = 0.3 within 0.3%), and lets it act from half a step before first touch.
#[inline(always)]
pub fn dashpot_weight(overlap: f64, closing: f64, dt: f64) -> f64 {
    let travel = closing.abs() * dt;
    if travel > 0.0 {
        (0.5 + overlap / travel).clamp(0.0, 1.0)
    } else if overlap > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// [`dashpot_weight`] in every lane.
#[inline(always)]
pub(crate) fn dashpot_weight_lanes(overlap: F4, closing: F4, dt: f64) -> F4 {
    let travel = closing.abs() * dt;
    let zero = F4::splat(0.0);
    let touching = overlap.gt(zero).select(F4::splat(1.0), zero);
    travel
        .gt(zero)
        .select((0.5 + overlap / travel).clamp(0.0, 1.0), touching)
}

/// Normal force of one contact along the line of centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalResponse {
    /// Signed magnitude, positive when repulsive. Not clamped: the dashpot may pull near the
    /// end of a contact, which is what makes the rebound exactly e.
    pub force: f64,
    /// Power dissipated by the dashpot, W (first term of paper eq. 19).
    pub power: f64,
}

/// Laws that can be built from material constants: how a scenario's `ContactParams` become a
/// law, alike for pairs and for walls.
pub trait FromParams {
    fn from_params(p: &ContactParams) -> Self;
}

impl FromParams for LinearSpringDashpot {
    fn from_params(p: &ContactParams) -> Self {
        Self::new(p)
    }
}

impl FromParams for MindlinCoulomb {
    fn from_params(p: &ContactParams) -> Self {
        Self::new(p)
    }
}

/// A normal contact law.
pub trait NormalLaw: Sync + Send + Copy {
    /// `overlap` (negative when apart), `closing` = relative normal speed (positive when
    /// approaching), `m_eff` the reduced mass, `weight` ∈ [0, 1] the fraction of the step the
    /// dashpot acts (see [`dashpot_weight`]).
    fn respond(&self, overlap: f64, closing: f64, m_eff: f64, weight: f64) -> NormalResponse;
    /// [`NormalLaw::respond`] for four contacts, bit for bit: (force, power) per lane.
    fn respond_lanes(&self, overlap: F4, closing: F4, m_eff: F4, weight: F4) -> (F4, F4);
    /// Energy stored in the normal spring.
    fn elastic_energy(&self, overlap: f64) -> f64;
    /// Duration of a binary contact of reduced mass `m_eff` (sets the time step).
    fn contact_time(&self, m_eff: f64) -> f64;
}

/// Linear spring-dashpot, F_n = k_n δ + η_n v_n (paper eq. 9), η_n = 2γ√(M k_n) (eq. 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSpringDashpot {
    pub stiffness: f64,
    pub damping_ratio: f64,
}

impl LinearSpringDashpot {
    pub fn new(p: &ContactParams) -> Self {
        Self {
            stiffness: p.stiffness,
            damping_ratio: damping_ratio(p.restitution),
        }
    }

    /// η_n = 2γ√(M k_n) (paper eq. 11, with the reduced mass).
    pub fn damping(&self, m_eff: f64) -> f64 {
        2.0 * self.damping_ratio * (m_eff * self.stiffness).sqrt()
    }
}

impl NormalLaw for LinearSpringDashpot {
    #[inline(always)]
    fn respond(&self, overlap: f64, closing: f64, m_eff: f64, weight: f64) -> NormalResponse {
        let eta = weight * self.damping(m_eff);
        NormalResponse {
            force: self.stiffness * overlap.max(0.0) + eta * closing,
            power: eta * closing * closing,
        }
    }

    #[inline(always)]
    fn respond_lanes(&self, overlap: F4, closing: F4, m_eff: F4, weight: F4) -> (F4, F4) {
        let eta = weight * (2.0 * self.damping_ratio * (m_eff * self.stiffness).sqrt());
        let force = self.stiffness * overlap.max(F4::splat(0.0)) + eta * closing;
        (force, eta * closing * closing)
    }

    fn elastic_energy(&self, overlap: f64) -> f64 {
        0.5 * self.stiffness * overlap * overlap
    }

    /// t_c = π/√(k/M − (η/2M)²) (docs/physics.md, "Particles and contacts").
    fn contact_time(&self, m_eff: f64) -> f64 {
        let eta = self.damping(m_eff);
        let w2 = self.stiffness / m_eff - (eta / (2.0 * m_eff)).powi(2);
        std::f64::consts::PI / w2.sqrt()
    }
}

/// Tangential force of one contact for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialResponse {
    /// Force on particle i, in the tangent plane.
    pub force: DVec3,
    /// Energy dissipated during the step, J.
    pub dissipated: f64,
}

/// A tangential contact law with history.
pub trait TangentialLaw: Sync + Send + Copy {
    /// Advances the spring `history` (already rotated into the current tangent plane) by the
    /// tangential displacement `slip_step` of this step, and returns the force on i.
    /// `slip_rate` is the tangential velocity of i relative to j at the contact point, `normal`
    /// the normal force magnitude (signed), `m_eff` the reduced mass.
    fn respond(
        &self,
        history: &mut DVec3,
        slip_step: DVec3,
        slip_rate: DVec3,
        normal: f64,
        m_eff: f64,
        dt: f64,
    ) -> TangentialResponse;
    /// [`TangentialLaw::respond`] for four contacts, bit for bit: (force, dissipated) per lane.
    fn respond_lanes(
        &self,
        history: &mut V4,
        slip_step: V4,
        slip_rate: V4,
        normal: F4,
        m_eff: F4,
        dt: f64,
    ) -> (V4, F4);
    /// Energy stored in the tangential spring for a given history.
    fn elastic_energy(&self, history: DVec3) -> f64;
    /// [`TangentialLaw::elastic_energy`] in every lane.
    fn elastic_energy_lanes(&self, history: V4) -> F4;
}

/// Linear tangential spring on the accumulated displacement with a dashpot, capped by Coulomb
/// friction (paper eqs. 10 and 13).
///
/// η_t = 2γ√(M k_t): the same damping ratio as the normal law, with the tangential stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MindlinCoulomb {
    pub stiffness: f64,
    pub damping_ratio: f64,
    pub friction: f64,
}

impl MindlinCoulomb {
    pub fn new(p: &ContactParams) -> Self {
        Self {
            stiffness: p.stiffness * p.stiffness_ratio,
            damping_ratio: damping_ratio(p.restitution),
            friction: p.friction,
        }
    }

    /// η_t = 2γ√(M k_t).
    pub fn damping(&self, m_eff: f64) -> f64 {
        2.0 * self.damping_ratio * (m_eff * self.stiffness).sqrt()
    }
}

impl TangentialLaw for MindlinCoulomb {
    #[inline(always)]
    fn respond(
        &self,
        history: &mut DVec3,
        slip_step: DVec3,
        slip_rate: DVec3,
        normal: f64,
        m_eff: f64,
        dt: f64,
    ) -> TangentialResponse {
        let eta = self.damping(m_eff);
        let stored_before = self.elastic_energy(*history);
        *history += slip_step;
        let trial = -self.stiffness * *history - eta * slip_rate;
        let cap = self.friction * normal.max(0.0);
        let trial2 = trial.length_squared();
        if trial2 <= cap * cap {
            // Sticking: the dashpot dissipates η_t v_t² (paper eq. 19, second term).
            return TangentialResponse {
                force: trial,
                dissipated: eta * slip_rate.length_squared() * dt,
            };
        }
        // Sliding (eq. 13): |F_t| = μ F_n along the trial force; the spring is rescaled so that it
        // alone carries the capped force. What the contact absorbed and did not store is
        // dissipated by friction (μ|F_n||v_t| in steady sliding, eq. 19 third term).
        let force = if trial2 > 0.0 {
            trial * (cap / trial2.sqrt())
        } else {
            DVec3::ZERO
        };
        *history = -force / self.stiffness;
        // The force's work on the particles over the step, at the end-of-step velocity.
        let absorbed = -force.dot(slip_rate) * dt;
        TangentialResponse {
            force,
            dissipated: absorbed - (self.elastic_energy(*history) - stored_before),
        }
    }

    fn elastic_energy(&self, history: DVec3) -> f64 {
        0.5 * self.stiffness * history.length_squared()
    }

    #[inline(always)]
    fn respond_lanes(
        &self,
        history: &mut V4,
        slip_step: V4,
        slip_rate: V4,
        normal: F4,
        m_eff: F4,
        dt: f64,
    ) -> (V4, F4) {
        let eta = 2.0 * self.damping_ratio * (m_eff * self.stiffness).sqrt();
        let stored_before = self.elastic_energy_lanes(*history);
        let held = *history + slip_step;
        let trial = -self.stiffness * held - eta * slip_rate;
        let cap = self.friction * normal.max(F4::splat(0.0));
        let trial2 = trial.length_squared();
        let sticks = trial2.le(cap * cap);
        let stick_loss = eta * slip_rate.length_squared() * dt;
        let capped = trial2
            .gt(F4::splat(0.0))
            .select_v(trial * (cap / trial2.sqrt()), V4::ZERO);
        let slid = -capped / F4::splat(self.stiffness);
        let absorbed = -capped.dot(slip_rate) * dt;
        let slide_loss = absorbed - (self.elastic_energy_lanes(slid) - stored_before);
        *history = sticks.select_v(held, slid);
        (
            sticks.select_v(trial, capped),
            sticks.select(stick_loss, slide_loss),
        )
    }

    #[inline(always)]
    fn elastic_energy_lanes(&self, history: V4) -> F4 {
        0.5 * self.stiffness * history.length_squared()
    }
}

/// Rotates a tangential history into the tangent plane of `normal`, keeping its length, so that
/// the stored spring energy is not changed by the rotation of the contact.
#[inline(always)]
pub fn rotate_into_plane(history: DVec3, normal: DVec3) -> DVec3 {
    let len2 = history.length_squared();
    if len2 == 0.0 {
        return history;
    }
    let projected = history - normal * normal.dot(history);
    let p2 = projected.length_squared();
    if p2 > 0.0 {
        projected * (len2 / p2).sqrt()
    } else {
        DVec3::ZERO
    }
}

/// [`rotate_into_plane`] in every lane.
#[inline(always)]
pub(crate) fn rotate_into_plane_lanes(history: V4, normal: V4) -> V4 {
    let zero = F4::splat(0.0);
    let len2 = history.length_squared();
    let projected = history - normal * normal.dot(history);
    let p2 = projected.length_squared();
    let rotated = p2
        .gt(zero)
        .select_v(projected * (len2 / p2).sqrt(), V4::ZERO);
    len2.eq(zero).select_v(history, rotated)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: ContactParams = ContactParams {
        stiffness: 1.6e4,
        restitution: 0.9,
        friction: 0.3,
        stiffness_ratio: 0.8,
    };

    #[test]
    fn damping_ratio_matches_eq12_by_hand() {
        // e = 0.9: α = −ln 0.9/π = 0.03353729..., γ = α/√(1+α²) = 0.03351845...
        let a = -(0.9f64).ln() / std::f64::consts::PI;
        assert!((a - 0.033_537_29).abs() < 1e-8);
        assert!((damping_ratio(0.9) - 0.033_518_45).abs() < 1e-8);
        // e = 1: no damping.
        assert_eq!(damping_ratio(1.0), 0.0);
        // e = 0.3: α = 0.3832339, γ = 0.3578571
        assert!((damping_ratio(0.3) - 0.357_857_1).abs() < 1e-7);
    }

    #[test]
    fn normal_force_eq9_by_hand() {
        let law = LinearSpringDashpot::new(&P);
        // M = 1e-4 kg: η = 2·0.03351845·√(1e-4·1.6e4) = 0.0847962...
        let eta = law.damping(1e-4);
        assert!((eta - 2.0 * 0.033_518_45 * 1.264_911_06).abs() < 1e-8);
        let r = law.respond(1e-5, 0.5, 1e-4, 1.0);
        assert!((r.force - (0.16 + eta * 0.5)).abs() < 1e-12);
        assert!((r.power - eta * 0.25).abs() < 1e-12);
        // Receding: the dashpot may pull (not clamped).
        let r = law.respond(1e-6, -1.0, 1e-4, 1.0);
        assert!(r.force < 0.0);
        // Apart, half weight: dashpot only.
        let r = law.respond(-1e-6, 0.5, 1e-4, 0.5);
        assert!((r.force - 0.5 * eta * 0.5).abs() < 1e-15);
    }

    #[test]
    fn dashpot_weight_is_the_closed_fraction() {
        // Travel 1e-6 per step: overlap +0.25e-6 → 0.75 of the step closed.
        assert!((dashpot_weight(0.25e-6, 1.0, 1e-6) - 0.75).abs() < 1e-12);
        assert!((dashpot_weight(-0.25e-6, -1.0, 1e-6) - 0.25).abs() < 1e-12);
        assert_eq!(dashpot_weight(2e-6, 1.0, 1e-6), 1.0);
        assert_eq!(dashpot_weight(-2e-6, 1.0, 1e-6), 0.0);
        assert_eq!(dashpot_weight(1e-9, 0.0, 1e-6), 1.0);
        assert_eq!(dashpot_weight(-1e-9, 0.0, 1e-6), 0.0);
    }

    #[test]
    fn contact_time_by_hand() {
        // e = 1: t_c = π√(M/k).
        let law = LinearSpringDashpot::new(&ContactParams {
            restitution: 1.0,
            ..P
        });
        let t = law.contact_time(1e-4);
        assert!((t - std::f64::consts::PI * (1e-4f64 / 1.6e4).sqrt()).abs() < 1e-15);
        // Damped: t_c = π/(ω₀√(1−γ²)).
        let law = LinearSpringDashpot::new(&P);
        let w0 = (1.6e4f64 / 1e-4).sqrt();
        let g = damping_ratio(0.9);
        let expect = std::f64::consts::PI / (w0 * (1.0 - g * g).sqrt());
        assert!((law.contact_time(1e-4) / expect - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tangential_sticks_below_cap_and_slides_above() {
        let law = MindlinCoulomb::new(&P);
        assert!((law.stiffness - 1.28e4).abs() < 1e-9);
        // Stick: |F_t| = k_t|δ| + dashpot, below μF_n.
        let mut h = DVec3::ZERO;
        let r = law.respond(
            &mut h,
            DVec3::new(1e-6, 0.0, 0.0),
            DVec3::ZERO,
            1.0,
            1e-4,
            1e-6,
        );
        assert_eq!(h, DVec3::new(1e-6, 0.0, 0.0));
        assert!((r.force.x + 1.28e4 * 1e-6).abs() < 1e-15);
        assert_eq!(r.dissipated, 0.0);
        // Slide: trial 1.28e4·1e-4 = 1.28 N > μF_n = 0.3 N.
        let mut h = DVec3::ZERO;
        let step = DVec3::new(1e-4, 0.0, 0.0);
        let r = law.respond(&mut h, step, step / 1e-6, 1.0, 1e-4, 1e-6);
        assert!((r.force.x + 0.3).abs() < 1e-12);
        assert!((h.x - 0.3 / 1.28e4).abs() < 1e-15);
        // absorbed μF_n·v_t·Δt = 0.3·100·1e-6 J, of which ½·0.3²/k_t is now stored
        let expect = 0.3e-4 - 0.5 * 0.09 / 1.28e4;
        assert!((r.dissipated - expect).abs() < 1e-15);
        // Attractive normal force: no friction at all.
        let mut h = DVec3::ZERO;
        let r = law.respond(&mut h, step, step / 1e-6, -1.0, 1e-4, 1e-6);
        assert_eq!(r.force, DVec3::ZERO);
        assert_eq!(h, DVec3::ZERO);
    }

    #[test]
    fn steady_sliding_dissipates_mu_fn_vt() {
        let law = MindlinCoulomb::new(&P);
        let (v, dt, fnorm) = (0.2, 1e-6, 2.0);
        let mut h = DVec3::new(1.0, 0.0, 0.0); // stretched along the slip: deep in sliding
        let slip = DVec3::new(v * dt, 0.0, 0.0);
        law.respond(&mut h, slip, slip / dt, fnorm, 1e-4, dt);
        let r = law.respond(&mut h, slip, slip / dt, fnorm, 1e-4, dt);
        let expect = 0.3 * fnorm * v * dt;
        assert!((r.dissipated / expect - 1.0).abs() < 1e-9);
    }

    #[test]
    fn rotation_keeps_length_in_plane() {
        let n = DVec3::new(0.0, 0.0, 1.0);
        let h = rotate_into_plane(DVec3::new(3.0, 0.0, 4.0), n);
        assert!((h - DVec3::new(5.0, 0.0, 0.0)).length() < 1e-12);
        assert_eq!(rotate_into_plane(DVec3::new(0.0, 0.0, 2.0), n), DVec3::ZERO);
    }

    #[test]
    fn mindlin_ratio_value() {
        assert!((MINDLIN_RATIO - 0.823_529_4).abs() < 1e-6);
    }
}
