//! The `spectra` figure: Welch's spectra of the pressure and of the kinetic energy, side by side
//! on logarithmic power axes, with the cutoff that splits long-term from short-term.

use super::colour::{CUTOFF, KINETIC, PRESSURE};
use super::{legend, mesh_style, render, stroke_key, titled, DrawResult, Figure, Picture};
use crate::analyze::{Analysis, SignalStats, Traces};
use crate::error::AnalysisError;
use crate::signal::Spectrum;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// How far past the cutoff the frequency axis runs, in cutoffs: far enough to show the
/// short-term band, not so far that the long-term band is a sliver at the left.
const CUTOFFS_SHOWN: f64 = 10.0;

/// One panel: a signal's spectrum and its dominant periods.
struct Panel<'a> {
    title: String,
    unit: &'a str,
    spectrum: &'a Spectrum,
    periods: &'a [f64],
    colour: RGBColor,
}

struct Spectra<'a> {
    panels: Vec<Panel<'a>>,
    cutoff: f64,
}

pub(super) fn spectra(dir: &Path, a: &Analysis, t: &Traces) -> Result<Figure, AnalysisError> {
    let mut panels = Vec::new();
    if let (Some(p), Some(s), Some(probe)) = (&t.pressure, &a.pressure, &a.probe) {
        panels.push(panel(
            format!("Pressure at {probe}"),
            "Pa²/Hz",
            &p.spectrum,
            s,
            PRESSURE,
        ));
    }
    let ke = &a.kinetic_energy;
    panels.push(panel(
        "Kinetic energy".into(),
        "J²/Hz",
        &t.kinetic.spectrum,
        ke,
        KINETIC,
    ));
    let what = if panels.len() == 2 {
        "the pressure (left) and the kinetic energy (right)"
    } else {
        "the kinetic energy"
    };
    let caption = format!(
        "Welch spectra of {what} over the analysis window, with the {:.2} Hz cutoff between \
         long-term and short-term fluctuation (dashed) and the dominant peaks (dots).",
        a.cutoff
    );
    let picture = Spectra {
        panels,
        cutoff: a.cutoff,
    };
    render(dir, "spectra", caption, &picture)
}

fn panel<'a>(
    title: String,
    unit: &'a str,
    spectrum: &'a Spectrum,
    stats: &'a SignalStats,
    colour: RGBColor,
) -> Panel<'a> {
    Panel {
        title,
        unit,
        spectrum,
        periods: &stats.dominant_periods,
        colour,
    }
}

impl Picture for Spectra<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = titled(root, "Spectra")?;
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (p, area) in self.panels.iter().zip(&areas) {
            self.draw_panel(p, area)?;
        }
        Ok(())
    }
}

impl Spectra<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        p: &Panel<'_>,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let nyquist = p.spectrum.frequency.last().copied().unwrap_or(1.0);
        let x_max = (CUTOFFS_SHOWN * self.cutoff).min(nyquist);
        let x_max = if x_max > 0.0 { x_max } else { 1.0 };
        let points: Vec<(f64, f64)> = p
            .spectrum
            .frequency
            .iter()
            .zip(&p.spectrum.power)
            .map(|(&f, &w)| (f, w))
            .filter(|&(f, w)| f > 0.0 && f <= x_max && w.is_finite() && w > 0.0)
            .collect();
        let (lo, hi) = super::span(points.iter().map(|p| p.1)).unwrap_or((1e-12, 1.0));
        let (lo, hi) = if hi > lo {
            (lo / 3.0, hi * 30.0)
        } else {
            (lo / 10.0, hi * 10.0)
        };
        let mut chart = ChartBuilder::on(area)
            .margin(15)
            .caption(&p.title, (super::FONT, 20))
            .set_label_area_size(LabelAreaPosition::Left, 90)
            .set_label_area_size(LabelAreaPosition::Bottom, 55)
            .build_cartesian_2d(0.0..x_max, (lo..hi).log_scale())?;
        let unit = format!("Power density ({})", p.unit);
        mesh_style(&mut chart.configure_mesh(), "Frequency (Hz)", &unit).draw()?;
        let style = p.colour.stroke_width(2);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style))?
            .label("Welch spectrum")
            .legend(stroke_key(style));
        let dash = CUTOFF.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(
                [(self.cutoff, lo), (self.cutoff, hi)],
                10,
                6,
                dash,
            ))?
            .label(format!("cutoff {:.2} Hz", self.cutoff))
            .legend(stroke_key(dash));
        let peaks: Vec<(f64, f64)> = p
            .periods
            .iter()
            .map(|period| 1.0 / period)
            .filter_map(|f| nearest(&points, f))
            .collect();
        if !peaks.is_empty() {
            let dot = BLACK.filled();
            chart
                .draw_series(peaks.iter().map(|&c| Circle::new(c, 5, dot)))?
                .label("dominant peaks")
                .legend(move |(x, y)| Circle::new((x + 12, y), 5, dot));
        }
        legend(&mut chart)
    }
}

/// The point of the spectrum nearest frequency `f`, if `f` is on the drawn axis.
fn nearest(points: &[(f64, f64)], f: f64) -> Option<(f64, f64)> {
    let last = points.last()?.0;
    if !(f.is_finite() && f <= last) {
        return None;
    }
    points
        .iter()
        .copied()
        .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
}
