//! The analysis of one run: its window, its signals split at the cutoff, their spectra, the
//! burden's stoppages, the raceway's size against Nomura's, η, and the verdict.

use crate::burden::{burden_stats, Burden, BurdenMotion};
use crate::error::AnalysisError;
use crate::hysteresis::{hysteresis, Hysteresis};
use crate::roof::RoofFalls;
use crate::scale::{default_cutoff, fallback_cutoff, Nomura, RunInfo, Tuyere};
use crate::series::{resample, Series};
use crate::settling::Thirds;
use crate::signal::{
    autocorrelation, correlation, detrend, dominant_periods, first_peak, mean_std, split, welch,
    Spectrum,
};
use crate::verdict::{judge, marginal_share, Criterion, Evidence, Thresholds, Verdict};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What `raceway analyze` is asked.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub from: Option<f64>,
    pub to: Option<f64>,
    /// Hz.
    pub cutoff: Option<f64>,
    pub probe: Option<String>,
    pub thresholds: Thresholds,
    /// Times of the particle pictures, s (default: four across the window).
    pub pictures: Option<Vec<f64>>,
}

/// The statistics of one signal over the window.
#[derive(Debug, Clone, Serialize)]
pub struct SignalStats {
    pub mean: f64,
    pub std: f64,
    /// Share of the detrended variance below the cutoff, 0..1.
    pub long_term_share: f64,
    /// Standard deviations of the long-term and short-term parts.
    pub long_term_std: f64,
    pub short_term_std: f64,
    /// The periods of the strongest peaks of Welch's spectrum, s, strongest first.
    pub dominant_periods: Vec<f64>,
    /// The autocorrelation's first peak: lag, s, and value; `null` when it has none.
    pub autocorrelation_peak: Option<[f64; 2]>,
}

/// The pressure's long-term evidence at one probe, judged by the verdict's thresholds.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeReading {
    pub name: String,
    /// Pa.
    pub mean: f64,
    pub long_term_share: f64,
    /// The long-term part's standard deviation over |mean|.
    pub long_term_amplitude: f64,
    /// Whether the thresholds find a long-term fluctuation at this probe.
    pub long_term: bool,
}

/// The raceway's size over the window.
#[derive(Debug, Clone, Serialize)]
pub struct Raceway {
    pub depth_mean: f64,
    pub depth_std: f64,
    pub height_mean: f64,
    pub height_std: f64,
    /// The height as a signal: a roof that rises and falls over seconds shows as a long-term
    /// part. Reported, not judged: the verdict weighs the pressure and the burden.
    pub height: SignalStats,
    /// The roof's falls: fast drops of the height. Judged over a burden whose stoppages are
    /// not (hang and slip); elsewhere reported, with a caveat where a stable raceway has them
    /// repeatedly.
    pub roof_falls: RoofFalls,
    pub volume_mean: f64,
    pub volume_std: f64,
    /// Fraction of samples with an open cavity.
    pub open_fraction: f64,
    /// Mean depth over Nomura's with the DEM diameter in RF; `null` without a tuyere.
    pub depth_over_nomura: Option<f64>,
    /// The same with the drag diameter.
    pub depth_over_nomura_drag: Option<f64>,
    pub nomura: Option<Nomura>,
}

/// The blast energy and dissipation over the window (paper eqs. 17–19).
#[derive(Debug, Clone, Serialize)]
pub struct Energy {
    /// E_b^in, J (eq. 18).
    pub blast_energy: f64,
    /// E_loss, J (eq. 19).
    pub dissipated_energy: f64,
}

impl Energy {
    /// η = E_loss/E_b^in (eq. 17); `None` without a blast.
    fn efficiency(&self) -> Option<f64> {
        (self.blast_energy > 0.0).then(|| self.dissipated_energy / self.blast_energy)
    }
}

/// The version of `analysis.json`'s contents, raised whenever they gain a field or a number is
/// computed differently, so that a sweep writes a case's outputs again rather than keep the old.
pub const FORMAT: u32 = 13;

/// Below this fraction of its mean's size a signal's spread is rounding: the signal is constant.
const ROUNDING: f64 = 1e-12;

/// Whether a spread `std` about `mean` is rounding ([`ROUNDING`]).
fn rounding(mean: f64, std: f64) -> bool {
    std <= ROUNDING * mean.abs()
}

/// Whether a signal is constant: its spread is rounding.
fn constant(x: &[f64]) -> bool {
    let (mean, std) = mean_std(x);
    rounding(mean, std)
}

/// Everything `analysis.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// [`FORMAT`].
    pub format: u32,
    pub run: String,
    pub scenario: Option<String>,
    /// [t0, t1], s.
    pub window: [f64; 2],
    /// Hz, and how it was chosen.
    pub cutoff: f64,
    pub cutoff_basis: String,
    pub sample_interval: f64,
    pub samples: usize,
    pub verdict: Verdict,
    pub reasons: Vec<String>,
    /// The criteria that made the verdict unstable, in the order of `reasons`.
    pub unstable_by: Vec<Criterion>,
    /// What the verdict does not cover, such as a blast that changes within the window.
    pub caveats: Vec<String>,
    pub probe: Option<String>,
    pub pressure: Option<SignalStats>,
    /// The long-term evidence at every probe of the series, in its order: the verdict reads one
    /// tap, and at another it may read differently.
    pub probes: Vec<ProbeReading>,
    pub kinetic_energy: SignalStats,
    /// Of the long-term parts of pressure and kinetic energy, -1..1; `null` without a probe
    /// or where either signal is constant.
    pub pressure_kinetic_correlation: Option<f64>,
    /// The burden's stoppages; `null` when it does not descend, or too little to judge them.
    pub burden: Option<Burden>,
    /// Mean downward velocity of the burden above the roof over the window, m/s, judged or not;
    /// `null` without a `burden_descent` column.
    pub burden_mean_descent: Option<f64>,
    /// How many particle diameters that descent carries the burden over the window; `null`
    /// without a tuyere.
    pub burden_travel: Option<f64>,
    pub raceway: Option<Raceway>,
    /// The change of the mean depth from the window's first third to its last, over its mean
    /// (`settle_change` bounds it for a settled raceway); `null` without a cavity.
    pub depth_change: Option<f64>,
    /// η = E_loss/E_b^in over the window (eq. 17); `null` without a summary or a blast.
    pub efficiency: Option<f64>,
    pub energy: Option<Energy>,
    /// η over the run's own efficiency window, from `summary.json`.
    pub run_efficiency: Option<f64>,
    pub run_efficiency_window: Option<[f64; 2]>,
    pub tuyere: Option<Tuyere>,
    pub thresholds: Thresholds,
    /// The settled depth at each held blast, up and down, over the whole run; `null` unless a
    /// tuyere follows a schedule.
    pub hysteresis: Option<Hysteresis>,
}

/// A signal on the window's time base, with its long-term part (trend included, to overlay
/// the raw signal) and Welch's spectrum.
#[derive(Debug, Clone)]
pub struct Trace {
    pub raw: Vec<f64>,
    pub low: Vec<f64>,
    pub spectrum: Spectrum,
}

/// The arrays behind the plots.
#[derive(Debug, Clone)]
pub struct Traces {
    /// Absolute times of the samples, s.
    pub time: Vec<f64>,
    pub pressure: Option<Trace>,
    pub kinetic: Trace,
    /// Raceway depth and height, m.
    pub depth: Option<Vec<f64>>,
    pub height: Option<Vec<f64>>,
    /// Burden descent raw and smoothed, m/s; stoppages in absolute times.
    pub descent: Option<(Vec<f64>, Vec<f64>)>,
    pub stoppages: Vec<[f64; 2]>,
    /// From the blast's start to the end of the run, where the series has a blast volume: blast
    /// (Nm³/s) and raceway depth (m) at each row.
    pub blast_path: Option<(Vec<f64>, Vec<f64>)>,
}

/// The window, sampling and cutoff, once chosen.
struct Frame {
    t0: f64,
    dt: f64,
    n: usize,
    cutoff: f64,
    basis: String,
}

impl Frame {
    /// The times of the resampled base.
    fn times(&self) -> Vec<f64> {
        (0..self.n).map(|k| self.t0 + k as f64 * self.dt).collect()
    }

    /// The burden's stoppages in the run's time (they are judged from the window's start).
    fn absolute(&self, burden: Option<&Burden>) -> Vec<[f64; 2]> {
        burden.map_or_else(Vec::new, |b| {
            b.episodes
                .iter()
                .map(|e| [e[0] + self.t0, e[1] + self.t0])
                .collect()
        })
    }
}

/// Analyses the run in `dir` (its `series.csv`, and its `summary.json` when there is one).
pub fn analyze(dir: &Path, opts: &Options) -> Result<(Analysis, Traces), AnalysisError> {
    let series_path = dir.join("series.csv");
    let series = Series::read(&series_path)?;
    let info = RunInfo::read(&dir.join("summary.json"))?;
    let frame = frame(&series, &series_path, info.as_ref(), opts)?;
    let on_base = |name: &str| {
        series
            .column(name)
            .map(|c| resample(series.time(), c, frame.t0, frame.dt, frame.n))
    };
    let probe = pick_probe(&series, &series_path, opts)?;
    check_signals(&series, &on_base, &frame, &series_path)?;
    let pressure = probe
        .as_ref()
        .map(|p| trace(&on_base(&format!("pressure_{p}")).unwrap(), &frame));
    let pressure_stats = pressure.as_ref().map(|p| stats(p, &frame));
    let ke = on_base("kinetic_energy")
        .ok_or_else(|| AnalysisError::input(&series_path, "no `kinetic_energy` column"))?;
    let kinetic = trace(&ke, &frame);
    let th = &opts.thresholds;
    let tuyere = info.as_ref().and_then(|i| i.tuyere.clone());
    let signals = (
        pressure.as_ref().map(|p| p.raw.as_slice()),
        kinetic.raw.as_slice(),
    );
    let raceway = raceway_stats(&on_base, tuyere.as_ref(), &frame, th, signals);
    let descent = on_base("burden_descent");
    let diameter = tuyere.as_ref().map(|t| t.dem_diameter);
    let motion = descent.as_ref().map_or_else(BurdenMotion::default, |d| {
        burden_stats(d, frame.dt, frame.cutoff, th, diameter)
    });
    let t1 = frame.t0 + (frame.n - 1) as f64 * frame.dt;
    let energy = info.as_ref().and_then(|_| window_energy(&on_base, frame.n));
    let efficiency = energy.as_ref().and_then(Energy::efficiency);
    let evidence = evidence(
        raceway.as_ref(),
        tuyere.as_ref(),
        pressure_stats.as_ref(),
        &motion,
    );
    let (verdict, reasons, unstable_by) = judge(&evidence, th);
    let probes = probe_readings(&series, &on_base, &frame, th);
    let depth = on_base("raceway_depth");
    let thirds = depth.as_deref().and_then(Thirds::of);
    let caveats = (caveats(&on_base).into_iter())
        .chain(tuyere.as_ref().and_then(Tuyere::supersonic))
        .chain(thirds.and_then(|t| t.caveat(frame.t0, frame.dt, th.settle_change)))
        .chain(marginal_share(&evidence, verdict, th))
        .chain(
            raceway
                .as_ref()
                .and_then(|r| r.roof_falls.caveat(verdict, th)),
        )
        .chain(probes_disagree(&probes, probe.as_deref()))
        .collect();
    let correlation = pressure
        .as_ref()
        .and_then(|p| long_term_correlation(p, &kinetic, &frame));
    let (blast_path, looped) = blast_schedule(&series);
    let analysis = Analysis {
        format: FORMAT,
        run: dir.display().to_string(),
        scenario: info.as_ref().and_then(|i| i.name.clone()),
        window: [frame.t0, t1],
        cutoff: frame.cutoff,
        cutoff_basis: frame.basis.clone(),
        sample_interval: frame.dt,
        samples: frame.n,
        verdict,
        reasons,
        unstable_by,
        caveats,
        probe: probe.clone(),
        pressure: pressure_stats,
        probes,
        kinetic_energy: stats(&kinetic, &frame),
        pressure_kinetic_correlation: correlation,
        burden: motion.judged,
        burden_mean_descent: motion.mean,
        burden_travel: motion.travel,
        raceway,
        depth_change: thirds.map(|t| t.change()),
        efficiency,
        energy,
        run_efficiency: info.as_ref().and_then(|i| i.efficiency),
        run_efficiency_window: info.as_ref().and_then(|i| i.efficiency_window),
        tuyere,
        thresholds: opts.thresholds,
        hysteresis: looped,
    };
    let traces = Traces {
        time: frame.times(),
        pressure,
        kinetic,
        depth,
        height: on_base("raceway_height"),
        stoppages: frame.absolute(analysis.burden.as_ref()),
        descent: descent.zip(motion.smoothed),
        blast_path,
    };
    Ok((analysis, traces))
}

/// The correlation of two traces' long-term parts (below the window's cutoff frequency), or
/// none where either signal is constant: what detrending leaves of a constant is rounding, and
/// a correlation of rounding would read as a sign that is not there.
fn long_term_correlation(a: &Trace, b: &Trace, f: &Frame) -> Option<f64> {
    let long =
        |t: &Trace| (!constant(&t.raw)).then(|| split(&detrend(&t.raw), f.dt, f.cutoff).long);
    Some(correlation(&long(a)?, &long(b)?))
}

/// What the verdict weighs, from the window's statistics.
fn evidence(
    raceway: Option<&Raceway>,
    tuyere: Option<&Tuyere>,
    pressure: Option<&SignalStats>,
    motion: &BurdenMotion,
) -> Evidence {
    Evidence {
        open_fraction: raceway.map(|r| r.open_fraction),
        depth_in_diameters: raceway.zip(tuyere).map(|(r, t)| r.depth_mean / t.diameter),
        long_term: pressure.map(long_term_evidence),
        stoppages: (motion.judged.as_ref()).map(|b| (b.stoppages, b.stopped_fraction)),
        burden_mean: motion.mean,
        burden_travel: motion.travel,
        roof_falls: raceway.map(|r| r.roof_falls.count),
    }
}

/// The blast energy delivered and the energy dissipated over the `n` resampled rows of the
/// window, where the series has both columns.
fn window_energy(on_base: &dyn Fn(&str) -> Option<Vec<f64>>, n: usize) -> Option<Energy> {
    let blast = on_base("blast_energy")?;
    let diss = on_base("dissipated_energy")?;
    Some(Energy {
        blast_energy: blast[n - 1] - blast[0],
        dissipated_energy: diss[n - 1] - diss[0],
    })
}

/// What the verdict does not cover: a blast that changes by more than 1% within the window,
/// where the verdict and the statistics are of the whole window and not of one blast.
fn caveats(on_base: &dyn Fn(&str) -> Option<Vec<f64>>) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(blast) = on_base("blast_volume") {
        let lo = blast.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = blast.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi > 0.0 && hi - lo > 0.01 * hi {
            out.push(format!(
                "the blast changes within the window, from {lo:.4e} to {hi:.4e} Nm³/s: the verdict \
                 and the statistics are of the whole window, not of one blast; the blast schedule \
                 table gives the settled raceway at each held blast"
            ));
        }
    }
    out
}

/// The long-term evidence at every probe of the series.
fn probe_readings(
    series: &Series,
    on_base: &dyn Fn(&str) -> Option<Vec<f64>>,
    frame: &Frame,
    th: &Thresholds,
) -> Vec<ProbeReading> {
    let mut out = Vec::new();
    for name in series.probes() {
        let Some(column) = on_base(&format!("pressure_{name}")) else {
            continue;
        };
        let s = stats(&trace(&column, frame), frame);
        let (share, amplitude) = long_term_evidence(&s);
        out.push(ProbeReading {
            name: name.to_owned(),
            mean: s.mean,
            long_term_share: share,
            long_term_amplitude: amplitude,
            long_term: th.long_term(share, amplitude),
        });
    }
    out
}

/// A caveat where the probes disagree on the long-term fluctuation: the pressure's evidence is
/// then a property of where it is read, and the verdict reads `chosen` alone.
fn probes_disagree(probes: &[ProbeReading], chosen: Option<&str>) -> Option<String> {
    let (present, absent): (Vec<&ProbeReading>, Vec<&ProbeReading>) =
        probes.iter().partition(|p| p.long_term);
    if present.is_empty() || absent.is_empty() {
        return None;
    }
    let list = |ps: &[&ProbeReading]| {
        ps.iter()
            .map(|p| {
                format!(
                    "{} ({:.0}%, {:.1}%)",
                    p.name,
                    100.0 * p.long_term_share,
                    100.0 * p.long_term_amplitude
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    Some(format!(
        "the probes disagree: a long-term pressure fluctuation at {}, none at {} (the long-term \
         share and amplitude in brackets); the verdict reads {}, and another tap may read \
         otherwise (choose it with --probe)",
        list(&present),
        list(&absent),
        chosen.unwrap_or("no probe")
    ))
}

/// A blast and the raceway depth at each row, Nm³/s and m.
type BlastPath = (Vec<f64>, Vec<f64>);

/// Where the series follows a blast schedule: the blast and the depth from the blast's first
/// breath (before it, the depth reads the pour), and the holds of the loop.
fn blast_schedule(series: &Series) -> (Option<BlastPath>, Option<Hysteresis>) {
    let scheduled = series
        .column("blast_volume")
        .zip(series.column("raceway_depth"));
    let blast_path = scheduled.map(|(b, d)| {
        let on = b.iter().position(|&v| v > 0.0).unwrap_or(b.len());
        (b[on..].to_vec(), d[on..].to_vec())
    });
    let looped = scheduled.and_then(|(b, d)| {
        let h = series.column("raceway_height").unwrap_or(d);
        hysteresis(series.time(), b, d, h)
    });
    (blast_path, looped)
}

/// The window (from the options, else from full blast plus the margin to the end), its uniform
/// sampling at the series interval, and the cutoff; errors for a window outside the series or
/// too short for the cutoff.
fn frame(
    series: &Series,
    path: &Path,
    info: Option<&RunInfo>,
    opts: &Options,
) -> Result<Frame, AnalysisError> {
    let t = series.time();
    let (first, last) = (t[0], t[t.len() - 1]);
    let default_from = info
        .and_then(|i| i.full_blast.map(|f| f + i.margin))
        .unwrap_or(first);
    let from = opts.from.unwrap_or(default_from);
    let to = opts.to.unwrap_or(last);
    for (name, v) in [("--from", from), ("--to", to)] {
        if !v.is_finite() || v < first || v > last {
            return Err(AnalysisError::option(
                name,
                format!(
                    "{v} s is outside the series of {}, which runs from {first} to {last} s",
                    path.display()
                ),
            ));
        }
    }
    if to <= from {
        return Err(AnalysisError::option(
            "--to",
            format!("the window [{from}, {to}] s is empty"),
        ));
    }
    // The rows' own gaps differ from the interval by up to a DEM step; a base of any other
    // length slides against them, and the interpolation then damps the short-term part.
    let dt = info
        .and_then(|i| i.series_interval)
        .unwrap_or_else(|| series.interval());
    let n = ((to - from) / dt + 1e-9).floor() as usize + 1;
    let (cutoff, basis) = match (opts.cutoff, info.and_then(|i| i.tuyere.as_ref())) {
        (Some(c), _) => (c, "given on the command line".to_owned()),
        (None, Some(tu)) => {
            let g = info.map_or(9.81, |i| i.gravity);
            (
                default_cutoff(tu.diameter, g),
                format!(
                    "1/4·sqrt(g/D_T) with D_T = {} m: the inverse of a free fall through eight \
                     tuyere diameters",
                    tu.diameter
                ),
            )
        }
        (None, None) => (
            fallback_cutoff(to - from),
            "twenty cycles in the window (no tuyere in a summary.json)".to_owned(),
        ),
    };
    check_cutoff(cutoff, dt, n, to - from)?;
    Ok(Frame {
        t0: from,
        dt,
        n,
        cutoff,
        basis,
    })
}

/// Every pressure probe's signal and the kinetic energy, which the verdict reads, must be
/// finite throughout the window ([`finite`]).
fn check_signals(
    series: &Series,
    on_base: &dyn Fn(&str) -> Option<Vec<f64>>,
    frame: &Frame,
    path: &Path,
) -> Result<(), AnalysisError> {
    let judged = (series.probes().into_iter().map(|p| format!("pressure_{p}")))
        .chain(["kinetic_energy".to_owned()]);
    for name in judged {
        if let Some(c) = on_base(&name) {
            finite(&c, &name, frame, path)?;
        }
    }
    Ok(())
}

/// A signal the verdict reads must be a number throughout the window: a NaN would otherwise
/// pass every comparison and read as no fluctuation at all.
fn finite(values: &[f64], name: &str, f: &Frame, path: &Path) -> Result<(), AnalysisError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(AnalysisError::input(
            path,
            format!(
                "`{name}` is not a finite number at t = {} s, inside the window",
                f.t0 + k as f64 * f.dt
            ),
        )),
    }
}

/// The cutoff must lie below the Nyquist frequency, and the window must hold three of its
/// periods and 64 samples, or there is no long-term part to speak of.
fn check_cutoff(cutoff: f64, dt: f64, n: usize, length: f64) -> Result<(), AnalysisError> {
    if !(cutoff.is_finite() && cutoff > 0.0) {
        return Err(AnalysisError::option(
            "--cutoff",
            format!("{cutoff} is not a frequency > 0"),
        ));
    }
    let nyquist = 0.5 / dt;
    if cutoff >= nyquist {
        return Err(AnalysisError::option(
            "--cutoff",
            format!("{cutoff} Hz is not below the Nyquist frequency of the series, {nyquist} Hz"),
        ));
    }
    if length < 3.0 / cutoff || n < 64 {
        return Err(AnalysisError::option(
            "--from/--to",
            format!(
                "the window of {length:.4} s ({n} samples) is too short for the cutoff of \
                 {cutoff:.3} Hz: it needs three periods, {:.4} s, and 64 samples",
                3.0 / cutoff
            ),
        ));
    }
    Ok(())
}

fn pick_probe(
    series: &Series,
    path: &Path,
    opts: &Options,
) -> Result<Option<String>, AnalysisError> {
    let probes = series.probes();
    match &opts.probe {
        Some(p) if probes.contains(&p.as_str()) => Ok(Some(p.clone())),
        Some(p) => Err(AnalysisError::option(
            "--probe",
            format!(
                "{} has no probe `{p}`; it has {}",
                path.display(),
                if probes.is_empty() {
                    "none".to_owned()
                } else {
                    probes.join(", ")
                }
            ),
        )),
        None => Ok(probes.first().map(|p| p.to_string())),
    }
}

fn trace(raw: &[f64], f: &Frame) -> Trace {
    let d = detrend(raw);
    let parts = split(&d, f.dt, f.cutoff);
    let low = raw
        .iter()
        .zip(&d)
        .zip(&parts.long)
        .map(|((r, d), l)| r - d + l)
        .collect();
    Trace {
        raw: raw.to_vec(),
        low,
        spectrum: welch(&d, f.dt, segment(f)),
    }
}

/// Welch's segment: half the window, so that three segments overlap by half. The long-term
/// periods are what the spectrum is read for, and they need the longest segments the average
/// allows (the resolution is one over the segment's length).
fn segment(f: &Frame) -> usize {
    f.n / 2
}

fn stats(t: &Trace, f: &Frame) -> SignalStats {
    let (mean, std) = mean_std(&t.raw);
    if rounding(mean, std) {
        // Detrending leaves rounding, which the split would count as all long-term.
        return SignalStats {
            mean,
            std,
            long_term_share: 0.0,
            long_term_std: 0.0,
            short_term_std: 0.0,
            dominant_periods: Vec::new(),
            autocorrelation_peak: None,
        };
    }
    let d = detrend(&t.raw);
    let parts = split(&d, f.dt, f.cutoff);
    SignalStats {
        mean,
        std,
        long_term_share: parts.long_term_share,
        long_term_std: mean_std(&parts.long).1,
        short_term_std: mean_std(&parts.short).1,
        dominant_periods: dominant_periods(&t.spectrum, 3),
        autocorrelation_peak: first_peak(&autocorrelation(&d), f.dt).map(|(l, r)| [l, r]),
    }
}

/// The pressure's long-term share, and its long-term std over |mean|.
fn long_term_evidence(s: &SignalStats) -> (f64, f64) {
    let scale = s.mean.abs();
    let amplitude = if scale > 0.0 {
        s.long_term_std / scale
    } else {
        0.0
    };
    (s.long_term_share, amplitude)
}

/// The raceway's size and roof over the window, and how the pressure and the kinetic energy move
/// across the roof's falls.
fn raceway_stats(
    on_base: &dyn Fn(&str) -> Option<Vec<f64>>,
    tuyere: Option<&Tuyere>,
    f: &Frame,
    th: &Thresholds,
    (pressure, kinetic): (Option<&[f64]>, &[f64]),
) -> Option<Raceway> {
    let depth = on_base("raceway_depth")?;
    let height = on_base("raceway_height")?;
    let volume = on_base("raceway_volume")?;
    let (dm, ds) = mean_std(&depth);
    let (hm, hs) = mean_std(&height);
    let (vm, vs) = mean_std(&volume);
    let open = depth.iter().filter(|&&d| d > 0.0).count() as f64 / depth.len() as f64;
    let nomura = tuyere.and_then(Nomura::of);
    Some(Raceway {
        depth_mean: dm,
        depth_std: ds,
        height_mean: hm,
        height_std: hs,
        height: stats(&trace(&height, f), f),
        roof_falls: {
            let diameter = tuyere.map(|t| t.dem_diameter);
            let mut falls = RoofFalls::find(&height, f.t0, f.dt, f.cutoff, th, diameter);
            falls.respond(pressure, kinetic, f.t0, f.dt);
            falls
        },
        volume_mean: vm,
        volume_std: vs,
        open_fraction: open,
        depth_over_nomura: nomura.as_ref().map(|n| dm / n.depth_dem),
        depth_over_nomura_drag: nomura.as_ref().map(|n| dm / n.depth_drag),
        nomura,
    })
}

/// Writes `value` as pretty JSON to `path` through a temporary file, so that a failed write
/// leaves no half-written file.
pub fn write_json_atomic(path: &Path, value: &impl Serialize) -> Result<(), AnalysisError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| AnalysisError::write(path, e))?;
    write_atomic(path, text.as_bytes())
}

/// Writes `bytes` to `path` through a sibling temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AnalysisError> {
    let mut tmp = PathBuf::from(path);
    tmp.as_mut_os_string().push(".tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            AnalysisError::write(path, e)
        })
}
