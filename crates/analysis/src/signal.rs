//! Signal processing of a sampled series: the linear trend, the split at a cutoff frequency into
//! long-term and short-term parts, Welch's spectrum, the autocorrelation and the correlation of
//! two signals. All of it is deterministic and allocation per call only.
//!
//! The split is spectral. The detrended signal is mirrored onto twice its length, so that the
//! extended signal is periodic without a jump at its ends (the discrete cosine transform's
//! trick), and its Fourier components below the cutoff make the long-term part, those above the
//! short-term part. The two parts add up to the signal exactly, and by Parseval's theorem their
//! energies add up to its energy, so the long-term share is a share of the variance.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// `x` less its least-squares straight line through the sample index, so that a slow drift of
/// the whole window (a bed still settling, a stock level creeping) is not read as a fluctuation.
pub fn detrend(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let index: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let slope = slope(&index, x);
    let (mean_i, mean_x) = ((n - 1) as f64 / 2.0, x.iter().sum::<f64>() / n as f64);
    x.iter()
        .zip(&index)
        .map(|(&v, &i)| v - mean_x - slope * (i - mean_i))
        .collect()
}

/// The least-squares slope of `y` against `x`; 0 without two distinct `x`.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// Mean and population standard deviation.
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// The split of a detrended signal at a cutoff frequency.
#[derive(Debug, Clone)]
pub struct Split {
    /// The components below the cutoff (the long-term fluctuation).
    pub long: Vec<f64>,
    /// The components at and above it (the short-term fluctuation): `long + short` is the input.
    pub short: Vec<f64>,
    /// The long-term part's share of the energy, 0..1 (0 for a signal that is all zero).
    pub long_term_share: f64,
}

/// Splits `x`, sampled every `dt` s, at `cutoff` Hz (see the module's doc for the method).
pub fn split(x: &[f64], dt: f64, cutoff: f64) -> Split {
    let n = x.len();
    let m = 2 * n;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .chain(x.iter().rev())
        .map(|&v| Complex::new(v, 0.0))
        .collect();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(m).process(&mut buf);
    let df = 1.0 / (m as f64 * dt);
    let (mut e_long, mut e_all) = (0.0, 0.0);
    let mut low = buf.clone();
    for k in 0..m {
        // The frequency of bin k, folded: bins above m/2 are the negative frequencies.
        let f = k.min(m - k) as f64 * df;
        let e = buf[k].norm_sqr();
        e_all += e;
        if f < cutoff {
            e_long += e;
        } else {
            low[k] = Complex::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(m).process(&mut low);
    let long: Vec<f64> = low[..n].iter().map(|c| c.re / m as f64).collect();
    let short = x.iter().zip(&long).map(|(a, b)| a - b).collect();
    Split {
        long,
        short,
        long_term_share: if e_all > 0.0 { e_long / e_all } else { 0.0 },
    }
}

/// Zero-padding factor of Welch's segments.
pub const PADDING: usize = 4;

/// A one-sided power spectral density, (signal unit)²/Hz.
#[derive(Debug, Clone)]
pub struct Spectrum {
    pub frequency: Vec<f64>,
    pub power: Vec<f64>,
}

/// Welch's estimate of the spectrum of `x` (P. D. Welch, IEEE Trans. Audio Electroacoust. 15,
/// 1967): Hann-windowed segments of `segment` samples overlapping by half, each detrended to its
/// mean, their periodograms averaged. Scaled so that the power integrates (Σ P·Δf) to the
/// variance of the signal. Each segment is zero-padded to [`PADDING`] times its length: that
/// does not sharpen the resolution (one over the segment's length) but samples the spectrum
/// finely enough to place a peak within it.
pub fn welch(x: &[f64], dt: f64, segment: usize) -> Spectrum {
    let l = segment.clamp(2, x.len().max(2));
    let m = PADDING * l;
    let step = (l / 2).max(1);
    let window: Vec<f64> = (0..l)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / l as f64).cos())
        .collect();
    let w2: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::new().plan_fft_forward(m);
    let bins = m / 2 + 1;
    let mut power = vec![0.0; bins];
    let mut segments = 0;
    let mut buf = vec![Complex::new(0.0, 0.0); m];
    let mut start = 0;
    while start + l <= x.len() {
        let seg = &x[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        buf.fill(Complex::new(0.0, 0.0));
        for (b, (v, w)) in buf.iter_mut().zip(seg.iter().zip(&window)) {
            *b = Complex::new((v - mean) * w, 0.0);
        }
        fft.process(&mut buf);
        for (k, p) in power.iter_mut().enumerate() {
            // One-sided: every bin but DC and Nyquist stands for its negative twin too.
            let twice = if k == 0 || 2 * k == m { 1.0 } else { 2.0 };
            *p += twice * buf[k].norm_sqr() * dt / w2;
        }
        segments += 1;
        start += step;
    }
    for p in &mut power {
        *p /= segments.max(1) as f64;
    }
    let df = 1.0 / (m as f64 * dt);
    Spectrum {
        frequency: (0..bins).map(|k| k as f64 * df).collect(),
        power,
    }
}

/// The periods, s, of the `count` strongest local maxima of a spectrum (DC excluded), strongest
/// first, each refined by a parabola through the peak bin and its two neighbours.
pub fn dominant_periods(s: &Spectrum, count: usize) -> Vec<f64> {
    let p = &s.power;
    if p.len() < 3 {
        return Vec::new();
    }
    let df = s.frequency[1] - s.frequency[0];
    let mut peaks: Vec<(f64, f64)> = (1..p.len() - 1)
        .filter(|&k| p[k] > p[k - 1] && p[k] >= p[k + 1])
        .map(|k| {
            let (a, b, c) = (p[k - 1], p[k], p[k + 1]);
            let denom = a - 2.0 * b + c;
            let shift = if denom != 0.0 {
                (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            ((k as f64 + shift) * df, b)
        })
        .collect();
    peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
    peaks.iter().take(count).map(|&(f, _)| 1.0 / f).collect()
}

/// The autocorrelation of `x` (its mean removed) at lags 0..n/2, normalised to 1 at lag 0; zeros
/// for a constant signal. Computed through a zero-padded FFT (Wiener–Khinchin).
pub fn autocorrelation(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let (mean, _) = mean_std(x);
    let m = (2 * n).next_power_of_two();
    let mut buf: Vec<Complex<f64>> = (0..m)
        .map(|i| Complex::new(if i < n { x[i] - mean } else { 0.0 }, 0.0))
        .collect();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(m).process(&mut buf);
    for b in &mut buf {
        *b = Complex::new(b.norm_sqr(), 0.0);
    }
    planner.plan_fft_inverse(m).process(&mut buf);
    let r0 = buf[0].re;
    (0..=n / 2)
        .map(|k| if r0 > 0.0 { buf[k].re / r0 } else { 0.0 })
        .collect()
}

/// The autocorrelation's first peak: the highest point between its first crossing below zero
/// and its next crossing below zero, as (lag in s, value). `None` when it never turns back up.
pub fn first_peak(acf: &[f64], dt: f64) -> Option<(f64, f64)> {
    let below = acf.iter().position(|&r| r < 0.0)?;
    let up = below + acf[below..].iter().position(|&r| r > 0.0)?;
    let end = up
        + acf[up..]
            .iter()
            .position(|&r| r < 0.0)
            .unwrap_or(acf.len() - up);
    let k = (up..end).max_by(|&a, &b| acf[a].total_cmp(&acf[b]))?;
    Some((k as f64 * dt, acf[k]))
}

/// Pearson's correlation coefficient of two equally long signals; 0 when either is constant.
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ma, _) = mean_std(a);
    let (mb, _) = mean_std(b);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn wave(n: usize, dt: f64, parts: &[(f64, f64, f64)]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                parts
                    .iter()
                    .map(|&(a, f, ph)| a * (2.0 * PI * f * t + ph).sin())
                    .sum()
            })
            .collect()
    }

    /// A deterministic pseudo-random sequence in [-1, 1) (a 64-bit LCG, Knuth's MMIX constants).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    #[test]
    fn detrend_removes_a_line_exactly() {
        let x: Vec<f64> = (0..50).map(|i| 3.0 + 0.25 * i as f64).collect();
        assert!(detrend(&x).iter().all(|v| v.abs() < 1e-12));
    }

    /// Two sines, 2 Hz of amplitude 3 and 40 Hz of amplitude 1, cut at 10 Hz: the long-term share
    /// is the ratio of their variances, 9/(9 + 1) = 0.9, and the parts are the two sines.
    #[test]
    fn split_finds_the_share_of_a_known_long_term_component() {
        let (n, dt) = (2000, 1e-3);
        let x = wave(n, dt, &[(3.0, 2.0, 0.3), (1.0, 40.0, 1.1)]);
        let s = split(&x, dt, 10.0);
        assert!(
            (s.long_term_share - 0.9).abs() < 0.005,
            "{}",
            s.long_term_share
        );
        let slow = wave(n, dt, &[(3.0, 2.0, 0.3)]);
        let worst = (100..n - 100)
            .map(|i| (s.long[i] - slow[i]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "long part off by {worst}");
        for ((l, h), v) in s.long.iter().zip(&s.short).zip(&x) {
            assert!((l + h - v).abs() < 1e-9);
        }
    }

    /// A sine that does not fit a whole number of periods into the window still splits cleanly:
    /// the mirrored extension has no jump at the ends.
    #[test]
    fn split_of_an_incommensurate_sine_stays_on_its_side() {
        let x = detrend(&wave(1500, 1e-3, &[(1.0, 2.7, 0.0)]));
        assert!(split(&x, 1e-3, 10.0).long_term_share > 0.99);
        let y = wave(1500, 1e-3, &[(1.0, 37.3, 0.4)]);
        assert!(split(&y, 1e-3, 10.0).long_term_share < 0.01);
    }

    /// White noise of variance 1/3 (uniform in [-1, 1)) spread evenly to the Nyquist frequency
    /// of 500 Hz: a 10 Hz cutoff takes about 2% of it.
    #[test]
    fn split_of_white_noise_is_proportional_to_bandwidth() {
        let x = noise(8000, 3);
        let share = split(&x, 1e-3, 10.0).long_term_share;
        assert!((share - 0.02).abs() < 0.01, "{share}");
    }

    /// Welch's spectrum of a 5 Hz sine (0.2 s) with noise peaks at 0.2 s, and its power
    /// integrates to the variance, a²/2 + 1/3.
    #[test]
    fn welch_finds_the_period_and_keeps_the_variance() {
        let (n, dt) = (4000, 1e-3);
        let mut x = wave(n, dt, &[(2.0, 5.0, 0.0)]);
        for (v, e) in x.iter_mut().zip(noise(n, 9)) {
            *v += e;
        }
        let s = welch(&x, dt, 1000);
        let periods = dominant_periods(&s, 3);
        assert!((periods[0] - 0.2).abs() < 0.005, "{periods:?}");
        let df = s.frequency[1];
        let var: f64 = s.power.iter().sum::<f64>() * df;
        let want = 2.0 + 1.0 / 3.0;
        assert!((var - want).abs() < 0.1 * want, "{var} against {want}");
    }

    /// The autocorrelation of a 4 Hz sine peaks again after one period, 0.25 s.
    #[test]
    fn autocorrelation_peaks_after_one_period() {
        let x = wave(2000, 1e-3, &[(1.0, 4.0, 0.0)]);
        let (lag, r) = first_peak(&autocorrelation(&x), 1e-3).unwrap();
        assert!((lag - 0.25).abs() < 0.003, "{lag}");
        assert!(r > 0.8, "{r}");
    }

    #[test]
    fn correlation_signs() {
        let a = wave(500, 1e-3, &[(1.0, 3.0, 0.0)]);
        let b: Vec<f64> = a.iter().map(|v| -2.0 * v + 7.0).collect();
        assert!((correlation(&a, &b) + 1.0).abs() < 1e-12);
        assert!((correlation(&a, &a) - 1.0).abs() < 1e-12);
        let c = wave(500, 1e-3, &[(1.0, 3.0, PI / 2.0)]);
        assert!(correlation(&a, &c).abs() < 0.1);
        assert_eq!(correlation(&a, &[1.0; 500]), 0.0);
    }
}
