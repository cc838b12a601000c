//! Interphase drag closures of the paper (eqs. 4–6), as docs/physics.md ("Drag and forces")
//! writes them.
//!
//! All functions are pure. `eps` is the void fraction ε ∈ (0, 1] (values above 1 are treated as
//! 1: no particles, no drag), `re` the Reynolds number of eq. 6, `d_p` the *drag* diameter D_p.
//!
//! How they are used (docs/physics.md, "Drag and forces"):
//! - the gas momentum equation for εu carries the source −β(u − v_s)/ρ_g = −ε F_p (u − v_s);
//!   written per unit of εu that is the drag *rate* K = F_p (1/s), which is what
//!   [`GasSolver::step`](crate::GasSolver::step) takes per face;
//! - each particle feels V_p β/(1−ε)·(u − v_i) ([`particle_coefficient`]) plus −V_p∇p.
//!
//! Since Re is built with the interstitial slip ε|v − u| (eq. 6), it is the Reynolds number of the
//! superficial velocity, and β is exactly the Ergun/Gidaspow coefficient for ε ≤ 0.8.
//!
//! The paper switches from Ergun to Wen & Yu at ε = 0.8, where the drag drops 1.01 to 3.8 times
//! with the Reynolds number (1.14 in creeping flow, 3.78 just above Re = 1000).
//! [`Closure::Blend`] joins the same two laws smoothly instead, so that a study can ask whether
//! that jump shapes the raceway.

use crate::GasProps;

/// How Ergun's packed-bed law and Wen & Yu's dilute law are joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Closure {
    /// The paper's eq. 4: Ergun for ε ≤ 0.8, Wen & Yu above, with a jump at the switch.
    #[default]
    Switch,
    /// Both laws weighted by φ(ε) of [`blend_weight`] (Lathouwers & Bellan 2000; Lu & Gidaspow
    /// 2003): continuous in ε; once |ε − 0.8| ≥ 0.13 the other law keeps under 1% of the weight.
    Blend,
}

/// The weight of Wen & Yu in [`Closure::Blend`]: φ = ½ + arctan(262.5(ε − 0.8))/π, so φ = ½ at
/// the switch, 0.003 at ε = 0.4 and 0.990 at ε = 0.92. The slope 262.5 = 150·1.75 is the
/// blend's published constant, not ours.
pub fn blend_weight(eps: f64) -> f64 {
    0.5 + (262.5 * (eps - ERGUN_MAX_VOIDAGE)).atan() / std::f64::consts::PI
}

/// Void fraction at and below which Ergun's equation is used (eq. 4).
pub const ERGUN_MAX_VOIDAGE: f64 = 0.8;
/// Reynolds number above which C_D is constant (eq. 5).
pub const NEWTON_MIN_REYNOLDS: f64 = 1000.0;
/// C_D in the Newton regime, Re > 1000 (eq. 5 of the paper prints 0.43; the textbook value is
/// 0.44).
pub const NEWTON_DRAG_COEFFICIENT: f64 = 0.43;

/// Particle Reynolds number, eq. 6: Re = ε ρ_g |v − u| D_p / μ_g, with `slip` = |v − u|.
pub fn reynolds(eps: f64, slip: f64, gas: &GasProps, d_p: f64) -> f64 {
    eps.min(1.0) * gas.density * slip.abs() * d_p / gas.viscosity
}

/// Drag coefficient of a single sphere, eq. 5: 24(1 + 0.15 Re^0.687)/Re for Re ≤ 1000, 0.43 above.
///
/// Infinite at Re = 0; use [`cd_times_re`] where Re may vanish.
pub fn drag_coefficient(re: f64) -> f64 {
    if re > NEWTON_MIN_REYNOLDS {
        NEWTON_DRAG_COEFFICIENT
    } else {
        cd_times_re(re) / re
    }
}

/// C_D·Re from eq. 5, finite as Re → 0: 24(1 + 0.15 Re^0.687) for Re ≤ 1000, 0.43 Re above.
pub fn cd_times_re(re: f64) -> f64 {
    if re > NEWTON_MIN_REYNOLDS {
        NEWTON_DRAG_COEFFICIENT * re
    } else {
        24.0 * (1.0 + 0.15 * re.powf(0.687))
    }
}

/// F_p/(1 − ε): eq. 4 with the factor (1 − ε) taken out, finite for every ε ∈ (0, 1].
fn fp_per_solid(closure: Closure, eps: f64, re: f64, gas: &GasProps, d_p: f64) -> f64 {
    let e = eps.min(1.0);
    let visc = gas.viscosity / (gas.density * d_p * d_p);
    let ergun = || visc / (e * e) * (150.0 * (1.0 - e) + 1.75 * re);
    let wen_yu = || 0.75 * visc / e.powf(3.7) * cd_times_re(re);
    match closure {
        Closure::Switch if e <= ERGUN_MAX_VOIDAGE => ergun(),
        Closure::Switch => wen_yu(),
        Closure::Blend => {
            let phi = blend_weight(e);
            (1.0 - phi) * ergun() + phi * wen_yu()
        }
    }
}

/// F_p of eq. 4, in 1/s; this is the drag rate K of the gas momentum equation.
///
/// - ε ≤ 0.8 (Ergun): F_p = μ_g(1−ε)/(ρ_g ε² D_p²)·[150(1−ε) + 1.75 Re];
/// - ε > 0.8 (Wen & Yu): F_p = ¾ C_D μ_g(1−ε)/(ρ_g ε^3.7 D_p²)·Re;
/// - or, with [`Closure::Blend`], (1 − φ)·Ergun + φ·Wen & Yu at every ε.
///
/// Zero at ε ≥ 1; finite at Re = 0 (C_D·Re is evaluated as one term).
pub fn fp(closure: Closure, eps: f64, re: f64, gas: &GasProps, d_p: f64) -> f64 {
    (1.0 - eps.min(1.0)) * fp_per_solid(closure, eps, re, gas, d_p)
}

/// Momentum-exchange coefficient β = ρ_g ε F_p, kg/(m³·s) (docs/physics.md, "Drag and forces").
/// Zero at ε ≥ 1.
pub fn beta(closure: Closure, eps: f64, re: f64, gas: &GasProps, d_p: f64) -> f64 {
    gas.density * eps.min(1.0) * fp(closure, eps, re, gas, d_p)
}

/// Drag of one particle per unit slip, V_p β/(1−ε), kg/s: the particle feels this times (u − v_i)
/// (paper eq. 14 without its pressure part; docs/physics.md, "Drag and forces"). `v_p` is the
/// particle's own (DEM) volume.
///
/// Finite as ε → 1, where it becomes the single-sphere drag ¾ V_p μ_g C_D Re/D_p²
/// (3πμ_g D_p for a Stokes sphere with V_p = πD_p³/6).
pub fn particle_coefficient(
    closure: Closure,
    eps: f64,
    re: f64,
    gas: &GasProps,
    d_p: f64,
    v_p: f64,
) -> f64 {
    v_p * gas.density * eps.min(1.0) * fp_per_solid(closure, eps, re, gas, d_p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const AIR: GasProps = GasProps {
        density: 1.205,
        viscosity: 1.81e-5,
    };
    const DP: f64 = 0.003;

    /// The paper's switch, as most tests take it.
    fn fp_s(eps: f64, re: f64) -> f64 {
        fp(Closure::Switch, eps, re, &AIR, DP)
    }

    fn beta_s(eps: f64, re: f64) -> f64 {
        beta(Closure::Switch, eps, re, &AIR, DP)
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    /// Eq. 6: ε = 0.4, |v − u| = 1 m/s: Re = 0.4·1.205·1·0.003/1.81e-5 = 79.8895.
    #[test]
    fn reynolds_eq6() {
        assert!(close(reynolds(0.4, 1.0, &AIR, DP), 79.889_502_762, 1e-10));
        assert!(close(reynolds(0.4, -1.0, &AIR, DP), 79.889_502_762, 1e-10));
        assert_eq!(reynolds(0.4, 0.0, &AIR, DP), 0.0);
    }

    /// Eq. 5 on both sides of Re = 1000: 24(1 + 0.15·1000^0.687)/1000 = 0.438288, then 0.43.
    #[test]
    fn drag_coefficient_eq5() {
        assert!(close(drag_coefficient(1000.0), 0.438_288_14, 1e-8));
        assert_eq!(drag_coefficient(1000.0001), 0.43);
        assert_eq!(drag_coefficient(5.0e4), 0.43);
        // Re = 79.8895: 24(1 + 0.15·79.8895^0.687)/79.8895 = 1.214156.
        assert!(close(drag_coefficient(79.889_502_762), 1.214_156_162, 1e-8));
        // Stokes limit: C_D·Re → 24 without NaN.
        assert_eq!(cd_times_re(0.0), 24.0);
        assert!(drag_coefficient(0.0).is_infinite());
        assert!(close(cd_times_re(2000.0), 860.0, 1e-14));
    }

    /// Eq. 4, Ergun side. ε = 0.4, Re = 79.8895:
    /// F_p = 1.81e-5·0.6/(1.205·0.16·9e-6)·[90 + 1.75·79.8895] = 6.258644·229.8066 = 1438.278 1/s;
    /// β = ρ ε F_p = 693.25 = 150(1−ε)²μ/(εD²) + 1.75ρ(1−ε)|v−u|/D = 271.50 + 421.75 (Gidaspow).
    #[test]
    fn ergun_side_eq4() {
        let re = reynolds(0.4, 1.0, &AIR, DP);
        assert!(close(fp_s(0.4, re), 1_438.278_008, 1e-8));
        assert!(close(beta_s(0.4, re), 693.25, 1e-10));
        // ε = 0.8 exactly is still Ergun (|v−u| = 2): F_p = 307.3133, β = 296.25.
        let re = reynolds(0.8, 2.0, &AIR, DP);
        assert!(close(fp_s(0.8, re), 307.313_278, 1e-8));
        assert!(close(beta_s(0.8, re), 296.25, 1e-10));
    }

    /// Eq. 4, Wen & Yu side, Re ≤ 1000 and Re > 1000.
    /// ε = 0.9, |v−u| = 2: Re = 359.503, C_D = 0.637406, F_p = 42.35761 1/s,
    /// β = ¾C_D ρ(1−ε)|v−u| ε^−1.7/D = 45.93683.
    /// ε = 0.9, |v−u| = 10: Re = 1797.51 > 1000, C_D = 0.43, F_p = 142.87416, β = 154.94703.
    #[test]
    fn wen_yu_side_eq4() {
        let re = reynolds(0.9, 2.0, &AIR, DP);
        assert!(close(fp_s(0.9, re), 42.357_609_05, 1e-8));
        assert!(close(beta_s(0.9, re), 45.936_827_01, 1e-8));
        let re = reynolds(0.9, 10.0, &AIR, DP);
        assert!(re > 1000.0);
        assert!(close(fp_s(0.9, re), 142.874_159_6, 1e-8));
        assert!(close(beta_s(0.9, re), 154.947_026_1, 1e-8));
        // The switch at ε = 0.8 is a jump (the paper's closure is discontinuous there).
        let re = reynolds(0.8, 2.0, &AIR, DP);
        let above = fp_s(0.800_000_1, re);
        assert!(above != fp_s(0.8, re));
    }

    /// The blend's weight φ = ½ + arctan(262.5(ε − 0.8))/π by hand: ½ at the switch,
    /// arctan(1/105)/π = 0.0030314 at ε = 0.4, 0.5 + arctan(13.125)/π = 0.9757946 at ε = 0.85.
    #[test]
    fn blend_weight_by_hand() {
        assert_eq!(blend_weight(0.8), 0.5);
        assert!(close(blend_weight(0.4), 0.003_031_431_07, 1e-8));
        assert!(close(blend_weight(0.85), 0.975_794_583, 1e-9));
        assert!(blend_weight(0.67) < 0.01 && blend_weight(0.93) > 0.99);
    }

    /// The blend at the switch is the mean of the two laws. ε = 0.8, |v−u| = 2: Re = 319.558,
    /// Ergun F_p = 307.31328 (as above), Wen & Yu F_p = ¾·0.2·μ/(ρD²)·C_D Re/0.8^3.7 = 121.87111,
    /// so the blend is 214.59219 1/s. At ε = 0.85 (Re = 339.530): φ = 0.9757946 of Wen & Yu's
    /// 75.793857 plus 0.0242054 of Ergun's 213.67859 gives 79.131415.
    #[test]
    fn blend_by_hand() {
        let b = Closure::Blend;
        let re = reynolds(0.8, 2.0, &AIR, DP);
        assert!(close(fp(b, 0.8, re, &AIR, DP), 214.592_192_4, 1e-8));
        let re = reynolds(0.85, 2.0, &AIR, DP);
        assert!(close(fp(b, 0.85, re, &AIR, DP), 79.131_414_85, 1e-8));
        assert!(close(fp_s(0.85, re), 75.793_857_48, 1e-8));
        // β and the particle's coefficient follow F_p as for the switch.
        let vp = 1e-7;
        assert!(close(
            particle_coefficient(b, 0.85, re, &AIR, DP, vp),
            vp * beta(b, 0.85, re, &AIR, DP) / 0.15,
            1e-12
        ));
    }

    /// The switch's jump at ε = 0.8 is Ergun over Wen & Yu: 46.875/41.100 = 1.1405 as Re → 0,
    /// and 3.7133745 at Re = 10⁶, on its way to (1.75/0.64)/(¾·0.43/0.8^3.7) = 3.71331 as Re → ∞.
    /// The blend has none.
    #[test]
    fn the_switch_jumps_and_the_blend_does_not() {
        let (below, above) = (0.8 - 1e-9, 0.8 + 1e-9);
        let jump = |c: Closure, re: f64| fp(c, below, re, &AIR, DP) / fp(c, above, re, &AIR, DP);
        assert!(close(jump(Closure::Switch, 0.0), 1.140_516_9, 1e-6));
        assert!(close(jump(Closure::Switch, 1e6), 3.713_374_5, 1e-6));
        for re in [0.0, 10.0, 319.558, 1e6] {
            assert!(close(jump(Closure::Blend, re), 1.0, 1e-5), "Re {re}");
        }
        // Far from the switch the other law keeps under 1% of the weight: eq. 4's two sides
        // written out, F_p = (1−ε)·ν/D²·[150(1−ε) + 1.75 Re]/ε² and (1−ε)·ν/D²·¾C_D Re/ε^3.7.
        let nu_d2 = AIR.viscosity / (AIR.density * DP * DP);
        let ergun = |e: f64, re: f64| (1.0 - e) * nu_d2 * (150.0 * (1.0 - e) + 1.75 * re) / (e * e);
        let wen_yu = |e: f64, re: f64| (1.0 - e) * nu_d2 * 0.75 * cd_times_re(re) / e.powf(3.7);
        for (eps, re) in [(0.4, 80.0), (0.67, 500.0), (0.93, 300.0), (0.99, 10.0)] {
            let s = fp_s(eps, re);
            let bl = fp(Closure::Blend, eps, re, &AIR, DP);
            let spread = (ergun(eps, re) - wen_yu(eps, re)).abs();
            assert!((bl - s).abs() < 0.01 * spread, "ε {eps}: {s} against {bl}");
        }
    }

    #[test]
    fn limits_are_finite() {
        for &e in &[1e-3, 0.4, 0.8, 0.81, 0.999_999, 1.0, 1.2] {
            for &re in &[0.0, 1e-12, 1.0, 1000.0, 1e6] {
                for cl in [Closure::Switch, Closure::Blend] {
                    let b = beta(cl, e, re, &AIR, DP);
                    let c = particle_coefficient(cl, e, re, &AIR, DP, 1e-7);
                    assert!(b.is_finite() && b >= 0.0, "β({e}, {re}) = {b}");
                    assert!(c.is_finite() && c > 0.0, "coef({e}, {re}) = {c}");
                }
            }
        }
        assert_eq!(beta_s(1.0, 10.0), 0.0);
        assert_eq!(fp_s(1.0, 0.0), 0.0);
    }

    /// ε = 1, Re → 0: V_p β/(1−ε) with V_p = πD³/6 is Stokes drag 3πμD.
    #[test]
    fn single_sphere_stokes_limit() {
        let vp = std::f64::consts::PI * DP.powi(3) / 6.0;
        let c = particle_coefficient(Closure::Switch, 1.0, 0.0, &AIR, DP, vp);
        assert!(close(
            c,
            3.0 * std::f64::consts::PI * AIR.viscosity * DP,
            1e-12
        ));
    }

    /// Summed over a cell, V_p β/(1−ε) gives back β·V_cell: Σ V_p = (1−ε)V_cell (force pairing).
    #[test]
    fn particle_and_gas_forces_pair() {
        let (eps, re, v_cell) = (0.45, 50.0, 1e-6);
        let n = 100.0;
        let vp = (1.0 - eps) * v_cell / n;
        let total = n * particle_coefficient(Closure::Switch, eps, re, &AIR, DP, vp);
        assert!(close(total, beta_s(eps, re) * v_cell, 1e-12));
    }

    proptest::proptest! {
        #[test]
        fn beta_finite_nonnegative(eps in 0.05f64..1.0, slip in 0.0f64..500.0) {
            let re = reynolds(eps, slip, &AIR, DP);
            let b = beta_s(eps, re);
            proptest::prop_assert!(b.is_finite() && b >= 0.0);
            proptest::prop_assert!(fp_s(eps, re).is_finite());
        }
    }
}
