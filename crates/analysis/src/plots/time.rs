//! The time-series figures: pressure and kinetic energy against time (the paper's Figs. 7 and
//! 9), and the raceway's size with the burden descent and its stoppages.

use super::colour::{DEPTH, DESCENT, HEIGHT, KINETIC, PRESSURE, STOPPED};
use super::{
    legend, mesh_style, padded, render, runs, span, stroke_key, tick, title_font, titled,
    DrawResult, Figure, Picture, FONT,
};
use crate::analyze::{Analysis, Trace, Traces};
use crate::error::AnalysisError;
use plotters::chart::SeriesAnno;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// Draws `pressure-kinetic`: the probe's pressure on the left axis and the kinetic energy on
/// the right, each raw and low-passed; the kinetic energy alone without a probe.
pub(super) fn pressure_kinetic(
    dir: &Path,
    a: &Analysis,
    t: &Traces,
) -> Result<Figure, AnalysisError> {
    let pressure = t.pressure.as_ref().zip(a.probe.as_deref());
    let caption = match pressure {
        Some((_, probe)) => format!(
            "Pressure at probe “{probe}” (left axis, blue) and the bed's kinetic energy (right \
             axis, red) over the analysis window: raw (thin) and their parts below the cutoff of \
             {:.2} Hz (thick).",
            a.cutoff
        ),
        None => format!(
            "The bed's kinetic energy over the analysis window (the run has no pressure probe): \
             raw (thin) and its part below the cutoff of {:.2} Hz (thick).",
            a.cutoff
        ),
    };
    let picture = PressureKinetic {
        time: &t.time,
        pressure,
        kinetic: &t.kinetic,
    };
    render(dir, "pressure-kinetic", caption, &picture)
}

struct PressureKinetic<'a> {
    time: &'a [f64],
    pressure: Option<(&'a Trace, &'a str)>,
    kinetic: &'a Trace,
}

/// A drawing function for one stretch of a line: its points, its style and, for the first
/// stretch of a series, its legend label.
type LineSink<'s> = dyn FnMut(Vec<(f64, f64)>, ShapeStyle, Option<&str>) -> DrawResult + 's;

/// Labels a drawn series for the legend, once.
fn annotate<DB: DrawingBackend>(
    anno: &mut SeriesAnno<'_, DB>,
    label: Option<&str>,
    style: ShapeStyle,
) {
    if let Some(label) = label {
        anno.label(label).legend(stroke_key(style));
    }
}

/// Draws a trace as its raw signal, thin and light, under its long-term part, thick.
fn trace_lines(
    sink: &mut LineSink<'_>,
    time: &[f64],
    trace: &Trace,
    name: &str,
    colour: RGBColor,
) -> DrawResult {
    let layers = [
        (
            &trace.raw,
            colour.mix(0.35).stroke_width(1),
            format!("{name}, raw"),
        ),
        (
            &trace.low,
            colour.stroke_width(3),
            format!("{name}, long-term"),
        ),
    ];
    lines(sink, time, &layers)
}

/// Draws each (values, style, label) as lines broken at `NaN`, labelling the first stretch.
fn lines(
    sink: &mut LineSink<'_>,
    time: &[f64],
    layers: &[(&Vec<f64>, ShapeStyle, String)],
) -> DrawResult {
    for (values, style, label) in layers {
        for (k, run) in runs(time, values).into_iter().enumerate() {
            sink(run, *style, (k == 0).then_some(label.as_str()))?;
        }
    }
    Ok(())
}

/// The window's times, end to end (padded only for a window of one sample).
fn time_range(time: &[f64]) -> Range<f64> {
    match span(time.iter().copied()) {
        Some((t0, t1)) if t1 > t0 => t0..t1,
        other => padded(other, 0.0),
    }
}

fn trace_span(trace: &Trace) -> Option<(f64, f64)> {
    span(trace.raw.iter().chain(&trace.low).copied())
}

/// The figures' width and height, pixels.
const SIZE: (u32, u32) = (1200, 700);

impl Picture for PressureKinetic<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let x = time_range(self.time);
        let ke = padded(trace_span(self.kinetic), 0.3);
        let mut builder = ChartBuilder::on(root);
        builder
            .margin(20)
            .caption("Pressure and kinetic energy", title_font())
            .set_label_area_size(LabelAreaPosition::Left, 100)
            .set_label_area_size(LabelAreaPosition::Bottom, 60);
        let Some((p, probe)) = self.pressure else {
            let mut chart = builder.build_cartesian_2d(x, ke)?;
            mesh_style(
                &mut chart.configure_mesh(),
                "Time (s)",
                "Kinetic energy (J)",
            )
            .draw()?;
            let mut sink = |run, style, label: Option<&str>| -> DrawResult {
                annotate(
                    chart.draw_series(LineSeries::new(run, style))?,
                    label,
                    style,
                );
                Ok(())
            };
            trace_lines(
                &mut sink,
                self.time,
                self.kinetic,
                "kinetic energy",
                KINETIC,
            )?;
            return legend(&mut chart);
        };
        builder.set_label_area_size(LabelAreaPosition::Right, 100);
        let py = padded(trace_span(p), 0.3);
        let mut chart = builder
            .build_cartesian_2d(x.clone(), py)?
            .set_secondary_coord(x, ke);
        mesh_style(&mut chart.configure_mesh(), "Time (s)", "Pressure (Pa)").draw()?;
        chart
            .configure_secondary_axes()
            .y_desc("Kinetic energy (J)")
            .y_label_formatter(&tick)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .draw()?;
        let mut primary = |run, style, label: Option<&str>| -> DrawResult {
            annotate(
                chart.draw_series(LineSeries::new(run, style))?,
                label,
                style,
            );
            Ok(())
        };
        trace_lines(
            &mut primary,
            self.time,
            p,
            &format!("pressure at {probe}"),
            PRESSURE,
        )?;
        let mut secondary = |run, style, label: Option<&str>| -> DrawResult {
            annotate(
                chart.draw_secondary_series(LineSeries::new(run, style))?,
                label,
                style,
            );
            Ok(())
        };
        trace_lines(
            &mut secondary,
            self.time,
            self.kinetic,
            "kinetic energy",
            KINETIC,
        )?;
        legend(&mut chart)
    }
}

/// Draws `raceway`: the raceway's depth and height, and below them the burden descent raw and
/// smoothed, with the stoppages shaded in both; `None` without the raceway columns.
pub(super) fn raceway(
    dir: &Path,
    a: &Analysis,
    t: &Traces,
) -> Result<Option<Figure>, AnalysisError> {
    let (Some(depth), Some(height)) = (&t.depth, &t.height) else {
        return Ok(None);
    };
    let mm = |v: &Vec<f64>| v.iter().map(|x| 1e3 * x).collect::<Vec<f64>>();
    let descent = t
        .descent
        .as_ref()
        .map(|(raw, smooth)| (mm(raw), mm(smooth)));
    let picture = RacewayPicture {
        time: &t.time,
        depth: mm(depth),
        height: mm(height),
        descent,
        threshold: a.burden.as_ref().map(|b| 1e3 * b.threshold),
        stoppages: &t.stoppages,
        falls: a.raceway.as_ref().map_or_else(Vec::new, |r| {
            (r.roof_falls.falls.iter())
                .map(|f| (f.at, 1e3 * f.from))
                .collect()
        }),
    };
    let falls = match picture.falls.len() {
        0 => "no fall of the roof".to_owned(),
        1 => "its one roof fall marked at its peak".to_owned(),
        n => format!("its {n} roof falls marked at their peaks"),
    };
    let stops = match (&a.burden, t.stoppages.len()) {
        (None, _) => "no stoppages judged (the burden does not descend on average)".to_owned(),
        (Some(_), 0) => "no stoppage of the burden".to_owned(),
        (Some(_), 1) => "its one stoppage shaded".to_owned(),
        (Some(_), n) => format!("its {n} stoppages shaded"),
    };
    let caption = if picture.descent.is_some() {
        format!(
            "Raceway depth and height (top), with {falls}, and the burden's descent above the \
             roof, raw (thin) and smoothed (thick) (bottom), with {stops}."
        )
    } else {
        format!(
            "Raceway depth and height over the analysis window, with {falls} (the series has \
             no burden descent)."
        )
    };
    render(dir, "raceway", caption, &picture).map(Some)
}

struct RacewayPicture<'a> {
    time: &'a [f64],
    /// mm.
    depth: Vec<f64>,
    height: Vec<f64>,
    /// Raw and smoothed, mm/s.
    descent: Option<(Vec<f64>, Vec<f64>)>,
    /// The descent below which the burden counts as stopped, mm/s.
    threshold: Option<f64>,
    stoppages: &'a [[f64; 2]],
    /// The roof's falls: time, s, and the height at the peak, mm.
    falls: Vec<(f64, f64)>,
}

impl Picture for RacewayPicture<'_> {
    fn size(&self) -> (u32, u32) {
        (SIZE.0, if self.descent.is_some() { 900 } else { SIZE.1 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = titled(root, "Raceway size and burden descent")?;
        let Some((raw, smooth)) = &self.descent else {
            return self.size_panel(&root);
        };
        let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
        self.size_panel(&top)?;
        let y = padded(span(raw.iter().chain(smooth).copied()), 0.3);
        let mut chart = self.panel(&bottom, y)?;
        mesh_style(
            &mut chart.configure_mesh(),
            "Time (s)",
            "Burden descent (mm/s)",
        )
        .draw()?;
        self.shade(&mut chart)?;
        let mut sink = |run, style, label: Option<&str>| -> DrawResult {
            annotate(
                chart.draw_series(LineSeries::new(run, style))?,
                label,
                style,
            );
            Ok(())
        };
        let layers = [
            (
                raw,
                DESCENT.mix(0.35).stroke_width(1),
                "descent, raw".to_owned(),
            ),
            (
                smooth,
                DESCENT.stroke_width(3),
                "descent, smoothed".to_owned(),
            ),
        ];
        lines(&mut sink, self.time, &layers)?;
        if let Some(th) = self.threshold {
            let x = chart.x_range();
            let style = BLACK.mix(0.6).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    [(x.start, th), (x.end, th)],
                    8,
                    5,
                    style,
                ))?
                .label("stopped below")
                .legend(stroke_key(style));
        }
        legend(&mut chart)
    }
}

type Panel<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl RacewayPicture<'_> {
    fn panel<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
        y: Range<f64>,
    ) -> Result<Panel<'a, DB>, Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static,
    {
        let x = time_range(self.time);
        Ok(ChartBuilder::on(area)
            .margin(15)
            .set_label_area_size(LabelAreaPosition::Left, 100)
            .set_label_area_size(LabelAreaPosition::Bottom, 55)
            .build_cartesian_2d(x, y)?)
    }

    /// The depth and height panel.
    fn size_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let y = padded(span(self.depth.iter().chain(&self.height).copied()), 0.3);
        let mut chart = self.panel(area, y)?;
        mesh_style(&mut chart.configure_mesh(), "Time (s)", "Raceway size (mm)").draw()?;
        self.shade(&mut chart)?;
        let mut sink = |run, style, label: Option<&str>| -> DrawResult {
            annotate(
                chart.draw_series(LineSeries::new(run, style))?,
                label,
                style,
            );
            Ok(())
        };
        let layers = [
            (&self.depth, DEPTH.stroke_width(2), "depth".to_owned()),
            (&self.height, HEIGHT.stroke_width(2), "height".to_owned()),
        ];
        lines(&mut sink, self.time, &layers)?;
        if !self.falls.is_empty() {
            let style = BLACK.filled();
            chart
                .draw_series(
                    (self.falls.iter()).map(|&(t, h)| TriangleMarker::new((t, h), 7, style)),
                )?
                .label("roof fall")
                .legend(move |(x, y)| TriangleMarker::new((x + 12, y), 7, style));
        }
        legend(&mut chart)
    }

    /// Shades the stoppage episodes over the panel's height.
    fn shade<DB: DrawingBackend>(&self, chart: &mut Panel<'_, DB>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let y = chart.y_range();
        let style = STOPPED.mix(0.3).filled();
        let anno = chart.draw_series(
            self.stoppages
                .iter()
                .map(|e| Rectangle::new([(e[0], y.start), (e[1], y.end)], style)),
        )?;
        if !self.stoppages.is_empty() {
            anno.label("burden stopped")
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], style));
        }
        Ok(())
    }
}
