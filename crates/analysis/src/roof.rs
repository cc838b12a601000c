//! Falls of the raceway's roof: the paper's "expansion of the cavity followed by burden slip
//! near the side wall above the gas inlet", and its 12 mm raceway "slugging from the raceway
//! roof", as events in the `raceway_height` series.
//!
//! The detected cavity is the void face-connected to the mouth, so its height drops at once
//! when the roof gives way or a void pinches off it and the particles between close the
//! connection. A roof that only wanders up and down, or sinks slowly as the bed fills the
//! cavity, does neither fast. A fall is therefore a drop of the height from a peak, by at least
//! `fraction` of the peak and at least `min_drop` (the floor), within `within` seconds of it:
//! the peak is the highest sample over `within` before the first sample that lies a floor below
//! it, and the trough the lowest within `within` of the peak, followed down while the height
//! keeps falling, so that a long drop counts once. The next fall's peak comes after the trough.
//! And the fall must hold: over `within` after the trough the height stays below the peak less
//! half the floor. A neck of the cavity that a few particles close for a moment cuts the
//! detected height for a few rows and lets it back; that flicker is not a fall.

use crate::verdict::{Thresholds, Verdict};
use crate::words::counted;
use serde::Serialize;

/// One fall: when its peak and its trough were, and the heights there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fall {
    /// Time of the peak, s: from the first sample in [`falls`], in the run's time in
    /// [`RoofFalls`].
    pub at: f64,
    /// Time of the trough, s, counted as `at` is.
    pub trough_at: f64,
    /// Heights at the peak and at the trough, m.
    pub from: f64,
    pub to: f64,
}

/// How a signal moves across the roof's falls: its mean over `within` before each fall's peak,
/// against its mean over `within` after the fall's trough (the time over which the fall holds),
/// averaged over the falls whose two spans lie in the window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Response {
    /// How many falls it is averaged over.
    pub falls: usize,
    pub before: f64,
    pub after: f64,
    /// `after − before`, and its standard error over the falls (`null` with one).
    pub change: f64,
    pub stderr: Option<f64>,
}

impl Response {
    /// The response of `signal` (sampled from `t0` every `dt`) to `falls`, over spans of
    /// `within` s; `None` when no fall has both spans inside the signal.
    pub fn of(falls: &[Fall], signal: &[f64], t0: f64, dt: f64, within: f64) -> Option<Response> {
        let n = signal.len();
        let span = ((within / dt).round() as usize).clamp(1, n.max(1));
        let index = |t: f64| ((t - t0) / dt).round().max(0.0) as usize;
        let mean = |r: std::ops::Range<usize>| {
            let (sum, count) = (signal[r].iter())
                .filter(|x| x.is_finite())
                .fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
            (count > 0).then(|| sum / count as f64)
        };
        let pairs: Vec<(f64, f64)> = (falls.iter())
            .filter_map(|f| {
                let (peak, trough) = (index(f.at), index(f.trough_at));
                if peak < span || trough + span >= n {
                    return None;
                }
                Some((
                    mean(peak - span..peak)?,
                    mean(trough + 1..trough + span + 1)?,
                ))
            })
            .collect();
        let k = pairs.len();
        if k == 0 {
            return None;
        }
        let before = pairs.iter().map(|p| p.0).sum::<f64>() / k as f64;
        let after = pairs.iter().map(|p| p.1).sum::<f64>() / k as f64;
        let change = after - before;
        let stderr = (k >= 2).then(|| {
            let var = pairs
                .iter()
                .map(|p| (p.1 - p.0 - change).powi(2))
                .sum::<f64>()
                / (k - 1) as f64;
            (var / k as f64).sqrt()
        });
        Some(Response {
            falls: k,
            before,
            after,
            change,
            stderr,
        })
    }
}

/// The roof's falls over a window, and the floors they were found with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoofFalls {
    pub count: usize,
    /// Each fall, its `at` in the run's time, s.
    pub falls: Vec<Fall>,
    /// s; `null` with fewer than two falls.
    pub mean_interval: Option<f64>,
    /// The floors: a fraction of the peak, m, and the time the drop must take at most, s.
    pub fraction: f64,
    pub min_drop: f64,
    pub within: f64,
    /// How the pressure (Pa, at the verdict's probe) and the particles' kinetic energy (J) move
    /// across a fall; `null` without falls to average over (or, for the pressure, a probe).
    pub pressure: Option<Response>,
    pub kinetic_energy: Option<Response>,
}

impl RoofFalls {
    /// The falls in a window's `height` starting at `t0` and sampled every `dt`, by the
    /// thresholds (`fall_drop` in particle `diameter`s, none without one; `fall_within` in
    /// periods of the `cutoff`).
    pub fn find(
        height: &[f64],
        t0: f64,
        dt: f64,
        cutoff: f64,
        th: &Thresholds,
        diameter: Option<f64>,
    ) -> RoofFalls {
        let min_drop = th.fall_drop * diameter.unwrap_or(0.0);
        let within = th.fall_within / cutoff;
        let mut found = falls(height, dt, th.fall_fraction, min_drop, within);
        found.iter_mut().for_each(|f| {
            f.at += t0;
            f.trough_at += t0;
        });
        RoofFalls {
            count: found.len(),
            mean_interval: mean_interval(&found),
            falls: found,
            fraction: th.fall_fraction,
            min_drop,
            within,
            pressure: None,
            kinetic_energy: None,
        }
    }

    /// How the pressure and the kinetic energy move across a fall, in words: the change ± its
    /// standard error, from the level before; `None` without a response to tell.
    pub fn across(&self) -> Option<String> {
        let ke = self.kinetic_energy?;
        let se = |r: &Response, scale: f64, digits: usize| {
            r.stderr
                .map_or_else(String::new, |e| format!(" ± {:.*}", digits, scale * e))
        };
        let pressure = self.pressure.map_or_else(String::new, |p| {
            format!(
                "pressure {:+.0}{} Pa from {:.0} Pa, ",
                p.change,
                se(&p, 1.0, 0),
                p.before
            )
        });
        let kinetic = if ke.before > 0.0 {
            let pct = 100.0 / ke.before;
            format!(
                "{:+.1}{}% from {} J",
                pct * ke.change,
                se(&ke, pct, 1),
                figures(ke.before)
            )
        } else {
            format!("{}{} J from 0 J", figures(ke.change), se(&ke, 1.0, 4))
        };
        let over = counted(ke.falls, "one fall", "falls");
        Some(format!("over {over}, {pressure}kinetic energy {kinetic}"))
    }

    /// Reads how `pressure` and `kinetic` (sampled as the height was) move across the falls.
    pub fn respond(&mut self, pressure: Option<&[f64]>, kinetic: &[f64], t0: f64, dt: f64) {
        let of = |s: &[f64]| Response::of(&self.falls, s, t0, dt, self.within);
        self.pressure = pressure.and_then(of);
        self.kinetic_energy = of(kinetic);
    }

    /// A caveat where a raceway read stable has its roof fall at least `min_falls` times: the
    /// paper's cycle of expansion and slip, which the verdict weighs only over a burden whose
    /// stoppages it cannot judge (so here the burden descends without repeated stoppages).
    pub fn caveat(&self, verdict: Verdict, th: &Thresholds) -> Option<String> {
        let repeated = verdict == Verdict::Stable && self.count as f64 >= th.min_falls;
        repeated.then(|| {
            let every = self
                .mean_interval
                .map_or_else(String::new, |p| format!(", every {p:.2} s on average"));
            format!(
                "the roof falls repeatedly: {} times in the window{every} (min_falls {}), each a \
                 drop of the raceway's height by at least {:.0}% of its peak and {:.1} mm within \
                 {:.3} s (fall_fraction, fall_drop, fall_within): the cavity gives way, or a void \
                 pinches off its roof, as in the paper's cycle of expansion and slip above the \
                 inlet; the verdict weighs the falls only where the burden does not descend by \
                 at least min_travel, and here it descends without stopping repeatedly",
                self.count,
                th.min_falls,
                100.0 * self.fraction,
                1e3 * self.min_drop,
                self.within
            )
        })
    }
}

/// The falls in `height` (m) sampled every `dt` s. `NaN` samples are neither peaks nor
/// troughs. A fall whose hold would run past the last sample is not judged.
pub fn falls(height: &[f64], dt: f64, fraction: f64, min_drop: f64, within: f64) -> Vec<Fall> {
    let n = height.len();
    // Cut to the series, so that a huge `within` cannot overflow the index arithmetic.
    let span = ((within / dt).round() as usize).clamp(1, n.max(1));
    let finite = |r: std::ops::Range<usize>| r.filter(|&k| height[k].is_finite());
    // The last of the highest samples (a plateau falls from its end), the first of the lowest.
    let highest = |r| finite(r).reduce(|a, k| if height[k] >= height[a] { k } else { a });
    let lowest = |r| finite(r).reduce(|a, k| if height[k] < height[a] { k } else { a });
    let mut out = Vec::new();
    // Samples before `start` belong to an earlier fall, and start none.
    let mut start = 0;
    let mut j = 0;
    while j < n {
        let fall = highest(j.saturating_sub(span).max(start)..j).and_then(|p| {
            let top = height[p];
            let floor = (fraction * top).max(min_drop);
            if !(top > 0.0 && top - height[j] >= floor) {
                return None;
            }
            let mut trough = lowest(j..(p + span + 1).min(n))?;
            // A drop that takes longer than `within` is still one fall: follow it down.
            while let Some(k) = lowest(trough + 1..(trough + span + 1).min(n))
                .filter(|&k| height[k] < height[trough])
            {
                trough = k;
            }
            if trough + span >= n {
                return None;
            }
            // A NaN row neither breaks the hold nor makes it.
            let holds = (trough + 1..=trough + span)
                .all(|k| height[k].is_nan() || height[k] < top - 0.5 * floor);
            holds.then_some((p, trough))
        });
        match fall {
            Some((p, trough)) => {
                out.push(Fall {
                    at: p as f64 * dt,
                    trough_at: trough as f64 * dt,
                    from: height[p],
                    to: height[trough],
                });
                start = trough + 1;
                j = start;
            }
            None => j += 1,
        }
    }
    out
}

/// A number without an exponent, to three significant figures, or whole where it has more
/// digits before the point.
fn figures(x: f64) -> String {
    let digits = if x == 0.0 || !x.is_finite() {
        0
    } else {
        (2 - x.abs().log10().floor() as i64).max(0) as usize
    };
    format!("{x:.digits$}")
}

/// The mean time between successive falls, s; `None` with fewer than two.
pub fn mean_interval(falls: &[Fall]) -> Option<f64> {
    (falls.len() >= 2).then(|| (falls[falls.len() - 1].at - falls[0].at) / (falls.len() - 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    /// A sawtooth: the roof climbs from 50 to 150 mm over 0.5 s and drops back in one sample,
    /// four times over 2.2 s, with ±2 mm of alternating noise. The four falls are found at the
    /// teeth's highest samples, 0.498 + 0.5k s (the noise lifts the even ones), each from
    /// 151.6 to 48.2 mm, 0.5 s apart; the noise and the climbs add none.
    #[test]
    fn a_sawtooth_roof_falls_at_each_tooth() {
        let h: Vec<f64> = (0..2200)
            .map(|i| {
                let phase = (i % 500) as f64 / 500.0;
                let noise = if i % 2 == 0 { 2e-3 } else { -2e-3 };
                0.05 + 0.1 * phase + noise
            })
            .collect();
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 4, "{f:?}");
        for (k, fall) in f.iter().enumerate() {
            assert!((fall.at - (0.498 + 0.5 * k as f64)).abs() < 1e-9, "{f:?}");
            assert!((fall.from - 0.1516).abs() < 1e-9, "{f:?}");
            assert!((fall.to - 0.0482).abs() < 1e-9, "{f:?}");
        }
        assert!((mean_interval(&f).unwrap() - 0.5).abs() < 1e-9);
    }

    /// A clean sawtooth, four falls at rows 499 + 500k with troughs one row later. The pressure
    /// stands at 1000 Pa and at 1200 + 100k Pa over the 150 rows after the k-th drop, so over the
    /// 100 rows before each peak it reads 1000 and over the 100 after each trough 1200 + 100k:
    /// changes of 200, 300, 400 and 500 Pa, mean 350, sample std 129.10, standard error 64.55.
    /// A kinetic energy of 0.01 J/s · t moves by 0.01 × 102 rows × 1 ms = 1.02e-3 J every time.
    #[test]
    fn the_response_to_falls_is_the_mean_change_across_them() {
        let h: Vec<f64> = (0..2200)
            .map(|i| 0.05 + 0.1 * (i % 500) as f64 / 500.0)
            .collect();
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 4, "{f:?}");
        assert!(f.iter().all(|f| (f.trough_at - f.at - DT).abs() < 1e-12));
        let p: Vec<f64> = (0..2200)
            .map(|i| match (i % 500, i / 500) {
                (0..150, k) if k > 0 => 1200.0 + 100.0 * (k - 1) as f64,
                _ => 1000.0,
            })
            .collect();
        let r = Response::of(&f, &p, 0.0, DT, 0.1).unwrap();
        assert_eq!((r.falls, r.before), (4, 1000.0));
        assert!((r.after - 1350.0).abs() < 1e-9, "{r:?}");
        assert!((r.change - 350.0).abs() < 1e-9, "{r:?}");
        assert!((r.stderr.unwrap() - 64.5497).abs() < 1e-3, "{r:?}");
        let ke: Vec<f64> = (0..2200).map(|i| 0.01 * i as f64 * DT).collect();
        let r = Response::of(&f, &ke, 0.0, DT, 0.1).unwrap();
        assert!((r.change - 1.02e-3).abs() < 1e-12, "{r:?}");
        assert!(r.stderr.unwrap() < 1e-12, "{r:?}");
        // Counted from the run's time, the same; a fall too early for its span is left out.
        let shifted: Vec<Fall> = (f.iter())
            .map(|f| Fall {
                at: f.at + 2.0,
                trough_at: f.trough_at + 2.0,
                ..*f
            })
            .collect();
        assert_eq!(
            Response::of(&shifted, &p, 2.0, DT, 0.1),
            Response::of(&f, &p, 0.0, DT, 0.1)
        );
        let r = Response::of(&f, &p, 0.0, DT, 0.6).unwrap();
        assert_eq!(
            r.falls, 2,
            "the first peak has 499 rows before it and the last trough 199 after it, under 600"
        );
        assert!(Response::of(&f[..1], &p, 0.0, DT, 0.1)
            .unwrap()
            .stderr
            .is_none());
        assert!(Response::of(&[], &p, 0.0, DT, 0.1).is_none());
    }

    /// One fall whose drop takes 20 rows, at the edges of the window: its peak at row 100 has
    /// exactly 100 rows (0.1 s) before it, its trough at row 120 exactly 100 after it. The
    /// pressure reads 1000 Pa before the peak, 5000 at it, 9000 down the drop and 1500 after the
    /// trough, so only spans [0, 100) and [121, 220] give a change of exactly +500 Pa.
    #[test]
    fn the_response_reads_before_the_peak_and_after_the_trough() {
        let h: Vec<f64> = (0..221)
            .map(|i| match i {
                0..=100 => 0.15,
                101..=120 => 0.15 - 0.005 * (i - 100) as f64,
                _ => 0.05,
            })
            .collect();
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!((f[0].at - 0.100).abs() < 1e-12 && (f[0].trough_at - 0.120).abs() < 1e-12);
        let p: Vec<f64> = (0..221)
            .map(|i| match i {
                0..100 => 1000.0,
                100 => 5000.0,
                101..=120 => 9000.0,
                _ => 1500.0,
            })
            .collect();
        let r = Response::of(&f, &p, 0.0, DT, 0.1).unwrap();
        assert_eq!((r.falls, r.before, r.after), (1, 1000.0, 1500.0), "{r:?}");
        assert_eq!((r.change, r.stderr), (500.0, None));
        assert!(
            Response::of(&f, &p[..220], 0.0, DT, 0.1).is_none(),
            "one row short after"
        );
    }

    /// The words of a response: the pressure's change to the pascal, the kinetic energy's in
    /// per cent of the level before, to three figures.
    #[test]
    fn the_response_in_words() {
        assert_eq!(
            [0.0891, 0.0013, 1798.2, 0.0].map(figures),
            ["0.0891", "0.00130", "1798", "0"]
        );
        let response = |before, change, stderr| Response {
            falls: 6,
            before,
            after: before + change,
            change,
            stderr,
        };
        let mut r = RoofFalls::find(&[0.1; 10], 0.0, DT, 8.0, &Thresholds::default(), None);
        assert_eq!(r.across(), None);
        r.pressure = Some(response(1802.0, -28.4, Some(39.2)));
        r.kinetic_energy = Some(response(0.0891, 0.0015147, Some(0.004544)));
        assert_eq!(
            r.across().unwrap(),
            "over 6 falls, pressure -28 ± 39 Pa from 1802 Pa, kinetic energy +1.7 ± 5.1% from \
             0.0891 J"
        );
        r.pressure = None;
        r.kinetic_energy = Some(Response {
            falls: 1,
            ..response(0.0013, 0.0, None)
        });
        assert_eq!(
            r.across().unwrap(),
            "over one fall, kinetic energy +0.0% from 0.00130 J"
        );
        // A bed at rest before the falls has no level to take a share of: the change in joules.
        r.kinetic_energy = Some(response(0.0, 0.0042, Some(0.0011)));
        assert_eq!(
            r.across().unwrap(),
            "over 6 falls, kinetic energy 0.00420 ± 0.0011 J from 0 J"
        );
    }

    /// A steady roof of 50 mm with ±3 mm of noise (12% peak to peak), and a roof that sinks from
    /// 150 to 50 mm over 1 s (10 mm in each 0.1 s): neither falls.
    #[test]
    fn a_noisy_or_sinking_roof_does_not_fall() {
        let noisy: Vec<f64> = (0..2000)
            .map(|i| 0.05 + 3e-3 * ((i * 7919 % 13) as f64 / 6.0 - 1.0))
            .collect();
        assert!(falls(&noisy, DT, 0.3, 0.012, 0.1).is_empty());
        let sinking: Vec<f64> = (0..1000).map(|i| 0.15 - 1e-4 * i as f64).collect();
        assert!(falls(&sinking, DT, 0.3, 0.012, 0.1).is_empty());
    }

    /// Both floors hold: a drop from 10 to 4 mm is 60% but under 12 mm; a drop from 200 to
    /// 150 mm is 50 mm but 25%. Neither is a fall; a drop from 200 to 100 mm, past both, is.
    #[test]
    fn a_fall_clears_both_floors() {
        let step = |from: f64, to: f64| -> Vec<f64> {
            (0..400).map(|i| if i < 200 { from } else { to }).collect()
        };
        assert!(falls(&step(0.010, 0.004), DT, 0.3, 0.012, 0.1).is_empty());
        assert!(falls(&step(0.200, 0.150), DT, 0.3, 0.012, 0.1).is_empty());
        let f = falls(&step(0.200, 0.100), DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 1);
        // At the plateau's last sample, not at the first that sees the drop 0.1 s ahead.
        assert!((f[0].at - 0.199).abs() < 1e-9, "{f:?}");
        assert_eq!((f[0].from, f[0].to), (0.200, 0.100));
    }

    /// A roof that sags from 222 mm at 0.150 s by 0.17 mm a row and then drops to 115 mm at
    /// 0.280 s: its peak is the highest sample within 0.1 s before the drop, 0.180 s at 216.9 mm
    /// (a peak that had to top everything since 0.150 s would be missed).
    #[test]
    fn a_sagging_roof_falls_from_its_height_before_the_drop() {
        let h: Vec<f64> = (0..500)
            .map(|i| match i {
                0..150 => 0.222,
                150..280 => 0.222 - 1.7e-4 * (i - 150) as f64,
                _ => 0.115,
            })
            .collect();
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!((f[0].at - 0.180).abs() < 1e-9, "{f:?}");
        assert!((f[0].from - 0.2169).abs() < 1e-9, "{f:?}");
        assert_eq!(f[0].to, 0.115);
    }

    /// A roof that comes down from 200 mm to 0 over 150 rows, longer than `within`, fell once,
    /// from 200 mm at 0.199 s to 0 (not twice, the second from partway down). A drop in the
    /// last 0.1 s has no rows to hold it and is not judged.
    #[test]
    fn a_long_drop_is_one_fall_and_the_last_rows_judge_none() {
        let h: Vec<f64> = (0..600)
            .map(|i| match i {
                0..200 => 0.2,
                200..350 => 0.2 * (1.0 - (i - 199) as f64 / 150.0),
                _ => 0.0,
            })
            .collect();
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!((f[0].at - 0.199).abs() < 1e-9, "{f:?}");
        assert_eq!((f[0].from, f[0].to), (0.2, 0.0));
        let mut late = vec![0.1; 300];
        late[295..].iter_mut().for_each(|v| *v = 0.06);
        assert!(falls(&late, DT, 0.3, 0.012, 0.1).is_empty());
    }

    /// A roof at 100 mm that dips to 60 mm for 10 ms and climbs back to 110 mm flickered: the
    /// floor is a drop of 30 mm, so the fall holds only below 85 mm. Then the same roof falls
    /// to 60 mm and climbs back to 84 mm within 0.1 s: that fall holds. NaN rows where the
    /// peak's 0.1 s begins and inside the hold neither hide it nor add one; a cavity that
    /// closes (height 0) fell.
    #[test]
    fn flickers_gaps_and_closures() {
        let mut h = vec![0.1; 600];
        h[150..160].iter_mut().for_each(|v| *v = 0.06);
        h[160..200].iter_mut().for_each(|v| *v = 0.11);
        h[200..400].iter_mut().for_each(|v| *v = 0.1);
        h[400..450].iter_mut().for_each(|v| *v = 0.06);
        h[450..].iter_mut().for_each(|v| *v = 0.084);
        h[300..310].iter_mut().for_each(|v| *v = f64::NAN);
        h[420] = f64::NAN;
        let f = falls(&h, DT, 0.3, 0.012, 0.1);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!((f[0].at - 0.399).abs() < 1e-9, "{f:?}");
        assert_eq!((f[0].from, f[0].to), (0.1, 0.06));
        let mut closed = vec![0.08; 400];
        closed[200..].iter_mut().for_each(|v| *v = 0.0);
        assert_eq!(falls(&closed, DT, 0.3, 0.012, 0.1).len(), 1);
        assert!(mean_interval(&f).is_none());
    }
}
