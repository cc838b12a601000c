//! Whether the raceway has settled over the analysis window: a caveat, not part of the verdict.

/// The raceway's mean depth over the window's first third, its last third and the whole window,
/// m; and where the last third starts, as a sample index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Thirds {
    first: f64,
    last: f64,
    mean: f64,
    last_from: usize,
}

impl Thirds {
    /// `None` without a cavity or with fewer than three samples.
    pub(crate) fn of(depth: &[f64]) -> Option<Thirds> {
        let third = depth.len() / 3;
        let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
        let all = mean(depth);
        if third == 0 || all.is_nan() || all <= 0.0 {
            return None;
        }
        let last_from = depth.len() - third;
        Some(Thirds {
            first: mean(&depth[..third]),
            last: mean(&depth[last_from..]),
            mean: all,
            last_from,
        })
    }

    /// The change of the mean depth from the first third to the last, over the window's mean.
    pub(crate) fn change(&self) -> f64 {
        (self.last - self.first) / self.mean
    }

    /// A caveat when the change exceeds `settle_change` (samples every `dt` from `t0`): the
    /// statistics are then of a cavity still growing or shrinking, and the pressure's trend,
    /// removed as a straight line, leaves a slow curve that counts as long-term fluctuation.
    pub(crate) fn caveat(&self, t0: f64, dt: f64, settle_change: f64) -> Option<String> {
        let change = self.change();
        if change.abs() <= settle_change {
            return None;
        }
        let word = if change > 0.0 { "deepens" } else { "shallows" };
        let t_last = t0 + self.last_from as f64 * dt;
        Some(format!(
            "the raceway has not settled over the window: it {word} from a mean depth of {:.1} mm \
             over the window's first third to {:.1} mm over its last (from {t_last:.2} s), {:+.0}% \
             of its mean (settle_change {:.0}%); the statistics may be of a cavity still \
             developing, or of a cycle as long as the window, and a later --from or a longer run \
             tells which",
            1e3 * self.first,
            1e3 * self.last,
            100.0 * change,
            100.0 * settle_change
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 300 samples rising linearly from `a` to `b` (m).
    fn ramp(a: f64, b: f64) -> Vec<f64> {
        (0..300).map(|k| a + (b - a) * k as f64 / 299.0).collect()
    }

    /// A ramp from 80 to 120 mm: the thirds' means are 86.6 and 113.4 mm (each third's mean is
    /// the ramp at the third's middle sample, 49.5 and 249.5 of 299), against a mean of 100 mm,
    /// so the change is +26.8%.
    #[test]
    fn a_deepening_cavity_is_named_with_its_thirds() {
        let c = Thirds::of(&ramp(0.08, 0.12))
            .and_then(|t| t.caveat(1.0, 0.01, 0.1))
            .unwrap();
        assert!(c.starts_with("the raceway has not settled"), "{c}");
        assert!(c.contains("deepens from a mean depth of 86.6 mm"), "{c}");
        assert!(
            c.contains("113.4 mm over its last (from 3.00 s), +27%"),
            "{c}"
        );
        let shrinking = Thirds::of(&ramp(0.12, 0.08))
            .and_then(|t| t.caveat(1.0, 0.01, 0.1))
            .unwrap();
        assert!(shrinking.contains("it shallows from"), "{shrinking}");
        assert!(shrinking.contains("-27%"), "{shrinking}");
    }

    /// From 95 to 105 mm the change is 6.7% of the mean: under the default 10%, over 5%.
    #[test]
    fn a_small_drift_passes_under_the_threshold() {
        assert_eq!(
            Thirds::of(&ramp(0.095, 0.105)).and_then(|t| t.caveat(0.0, 0.01, 0.1)),
            None
        );
        assert!(Thirds::of(&ramp(0.095, 0.105))
            .and_then(|t| t.caveat(0.0, 0.01, 0.05))
            .is_some());
        assert_eq!(
            Thirds::of(&[0.1; 300]).and_then(|t| t.caveat(0.0, 0.01, 0.0)),
            None
        );
        assert_eq!(Thirds::of(&[0.1; 300]).map(|t| t.change()), Some(0.0));
        let drift = Thirds::of(&ramp(0.095, 0.105)).unwrap().change();
        assert!(
            (drift - 0.01 * 200.0 / 299.0 / 0.1).abs() < 1e-12,
            "{drift}"
        );
    }

    /// No cavity at all, or too few samples for thirds, says nothing.
    #[test]
    fn no_cavity_or_too_short_says_nothing() {
        assert_eq!(Thirds::of(&[0.0; 300]), None);
        assert_eq!(Thirds::of(&[0.05, 0.1]), None);
    }
}
