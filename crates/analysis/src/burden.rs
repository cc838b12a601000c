//! Stoppages of the burden descent: the paper's "stoppage of burden descent ... followed by burden
//! slip", as episodes in the `burden_descent` series.
//!
//! The descent is first smoothed by a centred moving mean (the particles above the roof are few,
//! and their mean velocity at one row is noisy). An episode is a run of samples whose smoothed
//! descent lies below `fraction` of the window's mean descent, lasting at least `min_duration`;
//! two runs apart by less than the smoothing's width are one episode. A `NaN` sample (no
//! particle above the roof) ends no episode and starts none.

use crate::signal::mean_std;
use crate::verdict::Thresholds;
use serde::Serialize;

/// The stoppages found in a window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stoppages {
    /// Number of episodes.
    pub count: usize,
    /// Time in episodes over the window's length, 0..1.
    pub stopped_fraction: f64,
    /// Each episode's [start, end], s from the window's start.
    pub episodes: Vec<[f64; 2]>,
    /// The descent threshold, m/s.
    pub threshold: f64,
}

/// Centred moving mean over `width` samples (fewer at the ends), skipping `NaN`s; `NaN` where a
/// whole stretch is `NaN`.
pub fn moving_mean(x: &[f64], width: usize) -> Vec<f64> {
    let h = width / 2;
    (0..x.len())
        .map(|i| {
            let part = &x[i.saturating_sub(h)..(i + h + 1).min(x.len())];
            let (s, n) = part
                .iter()
                .filter(|v| v.is_finite())
                .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            if n > 0 {
                s / n as f64
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Finds the stoppages in `descent` (m/s, positive downward) sampled every `dt` s, below
/// `fraction · mean` for at least `min_duration` s after smoothing over `smoothing` s.
pub fn stoppages(
    descent: &[f64],
    dt: f64,
    mean: f64,
    fraction: f64,
    min_duration: f64,
    smoothing: f64,
) -> Stoppages {
    let width = ((smoothing / dt).round() as usize).max(1);
    let smooth = moving_mean(descent, width);
    let threshold = fraction * mean;
    // Runs below the threshold, as sample ranges [start, end).
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut start: Option<usize> = None;
    for (i, &v) in smooth.iter().enumerate() {
        match (start, v.is_finite() && v < threshold) {
            (None, true) => start = Some(i),
            (Some(s), false) if v.is_finite() => {
                runs.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push((s, smooth.len()));
    }
    // A gap shorter than the smoothing is finer than the smoothed descent can resolve: a
    // descent hovering at the threshold crosses it back and forth there, which is one
    // stoppage, not several.
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(runs.len());
    for r in runs {
        match merged.last_mut() {
            Some(last) if r.0 - last.1 < width => last.1 = r.1,
            _ => merged.push(r),
        }
    }
    let episodes: Vec<[f64; 2]> = merged
        .into_iter()
        .filter(|&(s, e)| (e - s) as f64 * dt >= min_duration)
        .map(|(s, e)| [s as f64 * dt, e as f64 * dt])
        .collect();
    // `+ 0.0`: the empty sum is −0.0, which would print as "-0%".
    let stopped: f64 = episodes.iter().map(|e| e[1] - e[0]).sum::<f64>() + 0.0;
    Stoppages {
        count: episodes.len(),
        stopped_fraction: stopped / (smooth.len() as f64 * dt),
        episodes,
        threshold,
    }
}

/// The burden descent over the window.
#[derive(Debug, Clone, Serialize)]
pub struct Burden {
    /// Mean downward velocity of the burden above the roof, m/s.
    pub mean_descent: f64,
    pub stoppages: usize,
    pub stopped_fraction: f64,
    /// Each stoppage's [start, end], s.
    pub episodes: Vec<[f64; 2]>,
    /// The descent below which the burden counts as stopped, m/s; the shortest stoppage, s; the
    /// smoothing, s.
    pub threshold: f64,
    pub min_duration: f64,
    pub smoothing: f64,
}

/// The burden's motion over the window: its mean descent, smoothed descent and travel, and its
/// stoppages when they can be judged. All `None` without a descent column.
#[derive(Default)]
pub struct BurdenMotion {
    /// `None` when the descent has no finite sample.
    pub mean: Option<f64>,
    pub smoothed: Option<Vec<f64>>,
    /// Particle diameters the mean descent carries the burden over the window.
    pub travel: Option<f64>,
    /// `None` when the burden does not descend, or less than `min_travel` diameters.
    pub judged: Option<Burden>,
}

/// The burden's statistics from its `descent`, with stoppages judged only when the mean descent
/// carries it at least `min_travel` particle `diameter`s over the window.
pub fn burden_stats(
    descent: &[f64],
    dt: f64,
    cutoff: f64,
    th: &Thresholds,
    diameter: Option<f64>,
) -> BurdenMotion {
    let finite: Vec<f64> = descent.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return BurdenMotion::default();
    }
    let (mean, _) = mean_std(&finite);
    let period = 1.0 / cutoff;
    let smoothing = th.stop_smoothing * period;
    let smoothed = moving_mean(descent, ((smoothing / dt).round() as usize).max(1));
    let travel = diameter
        .filter(|&d| d > 0.0)
        .map(|d| mean * descent.len() as f64 * dt / d);
    let judged = (mean > 0.0 && !travel.is_some_and(|t| t < th.min_travel)).then(|| {
        let min_duration = th.stop_duration * period;
        let s: Stoppages = stoppages(descent, dt, mean, th.stop_fraction, min_duration, smoothing);
        Burden {
            mean_descent: mean,
            stoppages: s.count,
            stopped_fraction: s.stopped_fraction,
            episodes: s.episodes,
            threshold: s.threshold,
            min_duration,
            smoothing,
        }
    });
    BurdenMotion {
        mean: Some(mean),
        smoothed: Some(smoothed),
        travel,
        judged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A descent of 2 mm/s with three planted stops (0.10, 0.05 and 0.20 s long) and one blip too
    /// short to count (0.01 s), sampled every 1 ms over 2 s, with ±0.5 mm/s of alternating noise:
    /// three episodes, stopped for 0.35 of 2 s.
    #[test]
    fn planted_stoppages_are_found() {
        let dt = 1e-3;
        let stops = [(0.3, 0.4), (0.8, 0.85), (1.2, 1.4), (1.7, 1.71)];
        let x: Vec<f64> = (0..2000)
            .map(|i| {
                let t = i as f64 * dt;
                let stopped = stops.iter().any(|&(a, b)| t >= a - 1e-9 && t < b - 1e-9);
                let noise = if i % 2 == 0 { 5e-4 } else { -5e-4 };
                if stopped {
                    noise * 0.1
                } else {
                    2e-3 + noise
                }
            })
            .collect();
        let s = stoppages(&x, dt, 2e-3, 0.2, 0.025, 0.004);
        assert_eq!(s.count, 3, "{:?}", s.episodes);
        assert!(
            (s.stopped_fraction - 0.35 / 2.0).abs() < 0.005,
            "{}",
            s.stopped_fraction
        );
        assert!((s.episodes[2][0] - 1.2).abs() < 0.003, "{:?}", s.episodes);
    }

    /// One stop of 0.12 s whose descent comes back to 2 mm/s for 6 ms in its middle, smoothed
    /// over 21 samples: the smoothed descent peaks at 2 × 6/21 = 0.57 mm/s there, over the
    /// threshold of 0.4 mm/s, for about 6 + 21 − 2 × 4.2 = 19 samples, fewer than the smoothing's
    /// 21. So one stoppage, 0.12 s less the smoothing's erosion of 2 × 0.8 × 21/2 × 1 ms at its
    /// ends, 0.103 s (not two of about 0.045 s each); and a second stop 50 ms later stays its own.
    #[test]
    fn a_stop_that_touches_the_threshold_is_one_stoppage() {
        let dt = 1e-3;
        let x: Vec<f64> = (0..2000)
            .map(|i| {
                let t = i as f64 * dt;
                let blip = (0.557..0.563).contains(&t);
                let stopped = (0.5..0.62).contains(&t) || (0.67..0.75).contains(&t);
                if stopped && !blip {
                    0.0
                } else {
                    2e-3
                }
            })
            .collect();
        let s = stoppages(&x, dt, 2e-3, 0.2, 0.04, 0.021);
        assert_eq!(s.count, 2, "{:?}", s.episodes);
        let first = s.episodes[0][1] - s.episodes[0][0];
        assert!((first - 0.103).abs() < 0.006, "{:?}", s.episodes);
        assert!((s.episodes[1][0] - 0.67).abs() < 0.012, "{:?}", s.episodes);
    }

    #[test]
    fn steady_descent_has_no_stoppage_and_nan_breaks_nothing() {
        let mut x = vec![1e-3; 1000];
        x[400..420].iter_mut().for_each(|v| *v = f64::NAN);
        let s = stoppages(&x, 1e-3, 1e-3, 0.2, 0.02, 0.005);
        assert_eq!(s.count, 0);
        assert!(s.stopped_fraction == 0.0 && s.stopped_fraction.is_sign_positive());
    }
}
