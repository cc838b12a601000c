//! The study's two figures: the regime map (each case at its values of the first two axes,
//! shaped by its verdict and coloured by its pressure's long-term share) and the efficiency
//! against the blast power, one line per value of the first axis (the paper's Fig. 10).
//!
//! Axis values are plotted at their numbers when every value of the axis is a number (on a
//! logarithmic scale when they are positive and span a decade or more), else at equally spaced
//! positions labelled with the values. Logarithms are taken here, so that every chart has plain
//! `f64` coordinates and the tick labels say the values.

use super::replicates::SEED_KEY;
use super::{Axis, Case};
use crate::error::AnalysisError;
use crate::plots::colour::{colour_bar, series, viridis};
use crate::plots::{
    legend, mesh_style, render, span, stroke_key, tick, title_font, DrawResult, Figure, Picture,
    FONT,
};
use crate::verdict::Verdict;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::Path;

/// Draws the regime map (when there is an axis) and the efficiency plot (when some case has a
/// blast power and an efficiency) into `plots_dir`.
pub fn draw(plots_dir: &Path, axes: &[Axis], cases: &[Case]) -> Result<Vec<Figure>, AnalysisError> {
    let mut figures = Vec::new();
    if !axes.is_empty() && !cases.is_empty() {
        figures.push(regime_map(plots_dir, axes, cases)?);
    }
    figures.extend(efficiency(plots_dir, axes, cases)?);
    Ok(figures)
}

/// `range` extended upwards by 30%: room above the cases for the legend, which would hide them.
fn legend_room(range: Range<f64>) -> Range<f64> {
    range.start..(range.end + 0.3 * (range.end - range.start))
}

/// `range` extended downwards by 10%: room under the lowest cases for the two lines written
/// under each marker.
fn label_room(range: Range<f64>) -> Range<f64> {
    (range.start - 0.1 * (range.end - range.start))..range.end
}

/// How values are placed along a chart axis.
#[derive(Debug, Clone, PartialEq)]
enum Scale {
    Linear,
    /// Positions are log10 of the values.
    Log,
    /// Positions are the indices of these labels.
    Category(Vec<String>),
}

impl Scale {
    /// The scale for numbers, if they are all finite: logarithmic when they are positive and
    /// span at least a decade.
    fn numeric(values: &[f64]) -> Scale {
        match span(values.iter().copied()) {
            Some((lo, hi)) if lo > 0.0 && hi / lo >= 10.0 => Scale::Log,
            _ => Scale::Linear,
        }
    }

    /// A seed names a realization, not a magnitude: its values are labels.
    fn of_axis(axis: &Axis) -> Scale {
        if axis.key == SEED_KEY {
            return Scale::Category(axis.values.clone());
        }
        let numbers: Option<Vec<f64>> = axis
            .values
            .iter()
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect();
        match numbers {
            Some(n) if !n.is_empty() => Scale::numeric(&n),
            _ => Scale::Category(axis.values.clone()),
        }
    }

    /// The position of a value as the sweep file writes it.
    fn place(&self, value: &str) -> Option<f64> {
        match self {
            Scale::Category(labels) => labels.iter().position(|l| l == value).map(|i| i as f64),
            _ => self.position(value.trim().parse().ok()?),
        }
    }

    /// The position of a number; `None` where the scale cannot show it.
    fn position(&self, v: f64) -> Option<f64> {
        match self {
            Scale::Linear if v.is_finite() => Some(v),
            Scale::Log if v.is_finite() && v > 0.0 => Some(v.log10()),
            _ => None,
        }
    }

    /// The chart range around `positions`, with room for the markers at the ends.
    fn range(&self, positions: impl Iterator<Item = f64>) -> Range<f64> {
        if let Scale::Category(labels) = self {
            return -0.5..(labels.len().max(1) as f64 - 0.5);
        }
        match span(positions) {
            Some((lo, hi)) if hi > lo => (lo - 0.08 * (hi - lo))..(hi + 0.08 * (hi - lo)),
            Some((v, _)) => {
                let half = if *self == Scale::Log || v == 0.0 {
                    0.5
                } else {
                    0.1 * v.abs()
                };
                (v - half)..(v + half)
            }
            None => 0.0..1.0,
        }
    }

    /// The tick label at position `p`: the value; on a logarithmic scale only at whole
    /// decades, and on a category scale only at the categories (the grid lines between them
    /// stay unlabelled).
    fn label(&self, p: f64) -> String {
        let whole = p.round();
        let on_whole = (p - whole).abs() < 1e-6;
        match self {
            Scale::Linear => tick(&p),
            Scale::Log if on_whole => tick(&10f64.powf(whole)),
            Scale::Category(labels) if on_whole && whole >= 0.0 => {
                labels.get(whole as usize).cloned().unwrap_or_default()
            }
            _ => String::new(),
        }
    }

    /// Pixels of the axis's label area: the longest category name (an array value such as
    /// `[0.05, 0.01, 0.055]` is long) at about 8 pixels a character, with room for the axis
    /// title; at least what a number needs.
    fn label_room(&self) -> u32 {
        let widest = match self {
            Scale::Category(labels) => labels.iter().map(|l| l.chars().count()).max(),
            _ => None,
        };
        widest.map_or(110, |n| (8 * n as u32 + 50).max(110))
    }

    fn describe(&self, name: &str) -> String {
        match self {
            Scale::Log => format!("{name} (log scale)"),
            _ => name.to_owned(),
        }
    }
}

/// What one of the usual study keys means, and its unit ("" for none).
fn meaning(key: &str) -> Option<(&'static str, &'static str)> {
    let parts: Vec<&str> = key.split('.').collect();
    Some(match parts.as_slice() {
        ["gas", "inlet", _, "diameter"] => ("tuyere diameter", "m"),
        ["gas", "inlet", _, "blast_volume"] => ("blast volume", "Nm³/s"),
        ["gas", "inlet", _, "velocity"] => ("inlet velocity", "m/s"),
        ["gas", "inlet", _, "ramp"] => ("ramp of the blast", "s"),
        ["gas", "smoothing"] => ("smoothing length of the solid", "m"),
        ["gas", "cells"] => ("gas cells", ""),
        ["gas", "drag"] => ("drag law", ""),
        ["run", "dt"] => ("time step Δt", "s"),
        ["particles", "diameter"] => ("particle diameter", "m"),
        ["particles", "drag_diameter"] => ("drag diameter", "m"),
        ["contact", .., "friction"] => ("friction coefficient μ", ""),
        _ => return None,
    })
}

/// An axis's title: what the key means and its unit where it is one of the usual study keys,
/// with the key itself in brackets, so that the figure reads without the scenario reference and
/// still names what was set.
fn title(key: &str) -> String {
    match meaning(key) {
        Some((name, "")) => format!("{name} [{key}]"),
        Some((name, unit)) => format!("{name}, {unit} [{key}]"),
        None => key.to_owned(),
    }
}

/// A legend entry for the cases at `value` of the axis `key`: "tuyere diameter 0.008 m".
fn group_label(key: &str, value: &str) -> String {
    match meaning(key) {
        Some((name, "")) => format!("{name} {value}"),
        Some((name, unit)) => format!("{name} {value} {unit}"),
        None => format!("{key}={value}"),
    }
}

/// The marker shapes: by verdict, and for a case without a result.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Stable,
    Unstable,
    NoRaceway,
    Failed,
    Pending,
}

impl Shape {
    const ALL: [Shape; 5] = [
        Shape::Stable,
        Shape::Unstable,
        Shape::NoRaceway,
        Shape::Failed,
        Shape::Pending,
    ];

    fn of(c: &Case) -> Shape {
        match (&c.result, c.status.as_str()) {
            (Some(r), _) => match r.verdict {
                Verdict::Stable => Shape::Stable,
                Verdict::Unstable => Shape::Unstable,
                Verdict::None => Shape::NoRaceway,
            },
            (None, "failed" | "analysis failed" | "interrupted") => Shape::Failed,
            (None, _) => Shape::Pending,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Shape::Stable => "stable",
            Shape::Unstable => "unstable",
            Shape::NoRaceway => "no raceway",
            Shape::Failed => "failed or interrupted",
            Shape::Pending => "not run yet",
        }
    }

    /// Whether the marker is filled (and outlined in black, so that a light colour shows on
    /// white), rather than a coloured outline.
    fn filled(self) -> bool {
        !matches!(self, Shape::NoRaceway | Shape::Failed)
    }

    /// Draws `points` (position, colour) as this shape, with a legend entry when `label`.
    fn draw<'a, DB>(
        self,
        chart: &mut Chart<'a, DB>,
        points: &[((f64, f64), RGBColor)],
        label: bool,
    ) -> DrawResult
    where
        DB: DrawingBackend + 'a,
        DB::ErrorType: 'static,
    {
        let look = Look {
            label: label.then_some(self.label()),
            filled: self.filled(),
            size: match self {
                Shape::Stable => 9,
                Shape::Unstable => 11,
                Shape::NoRaceway => 8,
                Shape::Failed => 6,
                Shape::Pending => 3,
            },
        };
        match self {
            Shape::Stable | Shape::Pending => {
                markers(chart, points, &look, |s, r| Circle::new((0, 0), r, s))
            }
            Shape::Unstable => markers(chart, points, &look, |s, r| {
                TriangleMarker::new((0, 0), r, s)
            }),
            Shape::NoRaceway => markers(chart, points, &look, |s, r| {
                Rectangle::new([(-r, -r), (r, r)], s)
            }),
            Shape::Failed => markers(chart, points, &look, |s, r| Cross::new((0, 0), r, s)),
        }
    }
}

/// How a shape's markers are drawn: their legend label, whether filled, their size in pixels.
struct Look {
    label: Option<&'static str>,
    filled: bool,
    size: i32,
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws one marker shape at every point, `mark(style, size)` giving the shape in pixels around
/// the point: filled shapes over a black one two pixels larger, outlines three pixels wide.
fn markers<'a, DB, T>(
    chart: &mut Chart<'a, DB>,
    points: &[((f64, f64), RGBColor)],
    look: &Look,
    mark: fn(ShapeStyle, i32) -> T,
) -> DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    T: Drawable<DB> + 'a,
    for<'b> &'b T: PointCollection<'b, (i32, i32)>,
{
    let (filled, size) = (look.filled, look.size);
    let style = move |c: RGBColor| {
        if filled {
            c.filled()
        } else {
            c.stroke_width(3)
        }
    };
    if filled {
        let edge = BLACK.mix(0.75).filled();
        chart.draw_series(
            points
                .iter()
                .map(|&(at, _)| EmptyElement::at(at) + mark(edge, size + 2)),
        )?;
    }
    let anno = chart.draw_series(
        points
            .iter()
            .map(|&(at, c)| EmptyElement::at(at) + mark(style(c), size)),
    )?;
    if let Some(label) = look.label {
        let grey = style(RGBColor(120, 120, 120));
        anno.label(label)
            .legend(move |at| EmptyElement::at(at) + mark(grey, size));
    }
    Ok(())
}

/// Grey for a case without a long-term share; the colours of the cases without a result.
const NO_SHARE: RGBColor = RGBColor(170, 170, 170);
const FAILED: RGBColor = RGBColor(200, 30, 30);
const PENDING: RGBColor = RGBColor(90, 90, 90);

/// One case on the regime map.
struct Marker {
    at: (f64, f64),
    shape: Shape,
    colour: RGBColor,
    /// The verdict's evidence, written under the marker.
    lines: Vec<String>,
}

struct RegimeMap {
    x: Scale,
    y: Option<Scale>,
    labels: [String; 2],
    points: Vec<Marker>,
    note: Option<String>,
}

/// What the verdict weighed, to write under a case's marker, a line each: the pressure's
/// long-term share, and the share of the window the burden stood stopped, or where its stoppages
/// were not judged whether it stood still or rose (by less or more than a particle diameter over
/// the window); then how often the roof fell, which the verdict weighs only over a burden whose
/// stoppages are not judged (hang and slip). The colour shows only the first, and a verdict
/// often rests on the second or the third.
fn evidence(c: &Case) -> Vec<String> {
    let Some(r) = &c.result else {
        return Vec::new();
    };
    let share = r.long_term_share.map(|s| format!("share {s:.2}"));
    let burden = match (r.stopped_fraction, r.burden_travel) {
        (Some(f), _) => Some(format!("stopped {:.0}%", 100.0 * f)),
        (None, Some(t)) if t.abs() < 1.0 => Some("burden still".to_owned()),
        (None, Some(t)) if t < 0.0 => Some("burden rose".to_owned()),
        (None, Some(t)) => Some(format!("burden moved {t:.1} d")),
        (None, None) => None,
    };
    let falls = r
        .roof_falls
        .filter(|&n| n > 0)
        .map(|n| format!("roof fell {n}×"));
    share.into_iter().chain(burden).chain(falls).collect()
}

fn regime_map(dir: &Path, axes: &[Axis], cases: &[Case]) -> Result<Figure, AnalysisError> {
    let x = Scale::of_axis(&axes[0]);
    let y = axes.get(1).map(Scale::of_axis);
    let points = cases
        .iter()
        .filter_map(|c| {
            let px = x.place(c.values.first()?)?;
            let py = match &y {
                Some(s) => s.place(c.values.get(1)?)?,
                None => 0.0,
            };
            let shape = Shape::of(c);
            let share = c.result.as_ref().and_then(|r| r.long_term_share);
            let colour = match shape {
                Shape::Failed => FAILED,
                Shape::Pending => PENDING,
                _ => share.map_or(NO_SHARE, viridis),
            };
            Some(Marker {
                at: (px, py),
                shape,
                colour,
                lines: evidence(c),
            })
        })
        .collect();
    let hidden: Vec<&str> = axes.iter().skip(2).map(|a| a.key.as_str()).collect();
    let note = (!hidden.is_empty()).then(|| {
        format!(
            "not shown: {} (cases that differ only there overlap)",
            hidden.join(", ")
        )
    });
    let labels = [
        x.describe(&title(&axes[0].key)),
        y.as_ref()
            .map_or_else(String::new, |s| s.describe(&title(&axes[1].key))),
    ];
    let caption =
        format!(
        "Regime map: each case at its {}, shaped by its verdict and coloured by its pressure's \
         long-term share (grey without a probe or a result), with that share written under it and \
         the share of the window the burden stood stopped (or, where the burden moved too little \
         for its stoppages to be judged, whether it stood still or rose), and how often the roof \
         fell, which the verdict counts as hang and slip over a burden whose stoppages are not \
         judged{}.",
        if y.is_some() { "values of the first two axes" } else { "value of the axis" },
        note.as_ref().map_or_else(String::new, |n| format!("; {n}"))
    );
    let map = RegimeMap {
        x,
        y,
        labels,
        points,
        note,
    };
    render(dir, "regime-map", caption, &map)
}

impl Picture for RegimeMap {
    fn size(&self) -> (u32, u32) {
        (1100, if self.y.is_some() { 800 } else { 420 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let width = root.dim_in_pixel().0;
        let (left, bar) = root.split_horizontally(width - 150);
        let title = match &self.note {
            Some(n) => format!("Regime map ({n})"),
            None => "Regime map".to_owned(),
        };
        let xr = self.x.range(self.points.iter().map(|p| p.at.0));
        let yr = match &self.y {
            Some(s) => label_room(s.range(self.points.iter().map(|p| p.at.1))),
            None => -1.0..1.0,
        };
        let yr = legend_room(yr);
        let mut chart = ChartBuilder::on(&left)
            .margin(20)
            .caption(title, title_font())
            .set_label_area_size(
                LabelAreaPosition::Left,
                self.y.as_ref().map_or(20, Scale::label_room),
            )
            .set_label_area_size(LabelAreaPosition::Bottom, 60)
            .build_cartesian_2d(xr, yr)?;
        let xl = |p: &f64| self.x.label(*p);
        let yl = |p: &f64| self.y.as_ref().map_or_else(String::new, |s| s.label(*p));
        let mut mesh = chart.configure_mesh();
        mesh_style(&mut mesh, &self.labels[0], &self.labels[1])
            .x_label_formatter(&xl)
            .y_label_formatter(&yl);
        if self.y.is_none() {
            mesh.disable_y_axis().disable_y_mesh();
        }
        mesh.draw()?;
        for shape in Shape::ALL {
            let mine: Vec<_> = self.points.iter().filter(|p| p.shape == shape).collect();
            if mine.is_empty() {
                continue;
            }
            let mine: Vec<((f64, f64), RGBColor)> = mine.iter().map(|p| (p.at, p.colour)).collect();
            shape.draw(&mut chart, &mine, true)?;
        }
        let ink = BLACK.mix(0.8);
        let font = TextStyle::from((FONT, 14).into_font())
            .color(&ink)
            .pos(Pos::new(HPos::Center, VPos::Top));
        let lines = self.points.iter().flat_map(|p| {
            (p.lines.iter().enumerate()).map(|(k, line)| {
                let below = (16 + 17 * k) as i32;
                EmptyElement::at(p.at) + Text::new(line.clone(), (0, below), font.clone())
            })
        });
        chart.draw_series(lines)?;
        legend(&mut chart)?;
        colour_bar(&bar, 0.0, 1.0, "Long-term share of pressure variance")
    }
}

/// One line of the efficiency plot: the cases at one value of the first axis.
struct Line {
    label: String,
    /// Blast power, W, and efficiency, with the case's marker.
    points: Vec<(f64, f64, Shape)>,
}

struct EfficiencyPlot {
    lines: Vec<Line>,
    x: Scale,
    y: Scale,
}

fn efficiency(dir: &Path, axes: &[Axis], cases: &[Case]) -> Result<Option<Figure>, AnalysisError> {
    let numbers = |c: &Case| {
        let r = c.result.as_ref()?;
        let (p, e) = (r.blast_power?, r.efficiency?);
        (p.is_finite() && e.is_finite()).then_some((p, e, Shape::of(c)))
    };
    let all: Vec<(f64, f64, Shape)> = cases.iter().filter_map(numbers).collect();
    if all.is_empty() {
        return Ok(None);
    }
    let log = all.iter().all(|&(p, e, _)| p > 0.0 && e > 0.0);
    let scale = |v: Vec<f64>| {
        if log {
            Scale::numeric(&v)
        } else {
            Scale::Linear
        }
    };
    let x = scale(all.iter().map(|p| p.0).collect());
    let y = scale(all.iter().map(|p| p.1).collect());
    let groups: Vec<(String, Vec<&Case>)> = match axes.first() {
        Some(axis) => axis
            .values
            .iter()
            .map(|v| {
                let mine = cases
                    .iter()
                    .filter(|c| c.values.first() == Some(v))
                    .collect();
                (group_label(&axis.key, v), mine)
            })
            .collect(),
        None => vec![("cases".to_owned(), cases.iter().collect())],
    };
    let lines = groups
        .into_iter()
        .map(|(label, mine)| {
            let mut points: Vec<(f64, f64, Shape)> = mine.into_iter().filter_map(numbers).collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Line { label, points }
        })
        .filter(|l| !l.points.is_empty())
        .collect();
    let caption = "Efficiency η = E_loss/E_b over each case's analysis window against its blast \
                   power, one line per value of the first axis; circles stable, triangles \
                   unstable, hollow squares no raceway."
        .to_owned();
    let plot = EfficiencyPlot { lines, x, y };
    render(dir, "efficiency", caption, &plot).map(Some)
}

impl Picture for EfficiencyPlot {
    fn size(&self) -> (u32, u32) {
        (1100, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let place = |p: &(f64, f64, Shape)| Some((self.x.position(p.0)?, self.y.position(p.1)?));
        let placed = || {
            self.lines
                .iter()
                .flat_map(|l| l.points.iter().filter_map(place))
        };
        let xr = self.x.range(placed().map(|p| p.0));
        let yr = legend_room(self.y.range(placed().map(|p| p.1)));
        let mut chart = ChartBuilder::on(root)
            .margin(20)
            .caption("Efficiency against blast power", title_font())
            .set_label_area_size(LabelAreaPosition::Left, 100)
            .set_label_area_size(LabelAreaPosition::Bottom, 60)
            .build_cartesian_2d(xr, yr)?;
        let xl = |p: &f64| self.x.label(*p);
        let yl = |p: &f64| self.y.label(*p);
        mesh_style(
            &mut chart.configure_mesh(),
            &self.x.describe("Blast power (W)"),
            &self.y.describe("Efficiency η"),
        )
        .x_label_formatter(&xl)
        .y_label_formatter(&yl)
        .draw()?;
        for (i, line) in self.lines.iter().enumerate() {
            let colour = series(i);
            let style = colour.stroke_width(2);
            let at: Vec<((f64, f64), Shape)> = line
                .points
                .iter()
                .filter_map(|p| Some((place(p)?, p.2)))
                .collect();
            chart
                .draw_series(LineSeries::new(at.iter().map(|p| p.0), style))?
                .label(line.label.as_str())
                .legend(stroke_key(style));
            for shape in Shape::ALL {
                let mine: Vec<((f64, f64), RGBColor)> = at
                    .iter()
                    .filter(|p| p.1 == shape)
                    .map(|p| (p.0, colour))
                    .collect();
                shape.draw(&mut chart, &mine, false)?;
            }
        }
        legend(&mut chart)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usual_keys_are_titled_with_their_unit_and_others_by_the_key() {
        assert_eq!(
            title("gas.inlet.0.diameter"),
            "tuyere diameter, m [gas.inlet.0.diameter]"
        );
        assert_eq!(
            title("gas.inlet.1.blast_volume"),
            "blast volume, Nm³/s [gas.inlet.1.blast_volume]"
        );
        assert_eq!(
            title("contact.face.y+.friction"),
            "friction coefficient μ [contact.face.y+.friction]"
        );
        assert_eq!(title("domain.max"), "domain.max");
        assert_eq!(title("gas.drag"), "drag law [gas.drag]");
        assert_eq!(
            group_label("gas.inlet.0.diameter", "0.008"),
            "tuyere diameter 0.008 m"
        );
        assert_eq!(group_label("gas.drag", "blend"), "drag law blend");
        assert_eq!(
            group_label("domain.max", "[1, 2, 3]"),
            "domain.max=[1, 2, 3]"
        );
        assert_eq!(title("gas.inlet.diameter"), "gas.inlet.diameter");
    }

    #[test]
    fn scales_place_values() {
        let numbers = Axis {
            key: "a".into(),
            values: vec!["0.001".into(), "0.1".into()],
        };
        let log = Scale::of_axis(&numbers);
        assert_eq!(log, Scale::Log);
        assert_eq!(log.place("0.1"), Some(-1.0));
        assert_eq!(log.label(-1.0), "0.1");
        assert_eq!(log.label(-0.5), "");
        let words = Axis {
            key: "b".into(),
            values: vec!["lab".into(), "furnace".into()],
        };
        let cat = Scale::of_axis(&words);
        assert_eq!(cat.place("furnace"), Some(1.0));
        assert_eq!(cat.place("other"), None);
        assert_eq!(cat.label(1.0), "furnace");
        assert_eq!(cat.label(0.5), "");
        assert_eq!(cat.range(std::iter::empty()), -0.5..1.5);
        let lin = Scale::numeric(&[2.0, 3.0]);
        assert_eq!(lin, Scale::Linear);
        assert_eq!(lin.range([2.0, 2.0].into_iter()), 1.8..2.2);
        assert_eq!(Scale::Log.position(-1.0), None);
        let seeds = Axis {
            key: SEED_KEY.into(),
            values: vec!["1".into(), "2".into(), "7".into()],
        };
        let seed = Scale::of_axis(&seeds);
        assert_eq!(seed.place("7"), Some(2.0));
        assert_eq!(seed.label(1.5), "");
    }

    #[test]
    fn markers_name_the_verdicts_evidence() {
        let (_, mut cases) = super::super::tests::sample();
        // The sample's results: share 0.3, stopped 25% and three roof falls; no share without
        // a probe; nothing for a failed case; no line for a roof that did not fall.
        assert_eq!(
            evidence(&cases[1]),
            ["share 0.30", "stopped 25%", "roof fell 3×"]
        );
        assert_eq!(evidence(&cases[0]), ["stopped 25%", "roof fell 3×"]);
        assert!(evidence(&cases[5]).is_empty());
        for r in cases.iter_mut().filter_map(|c| c.result.as_mut()) {
            r.roof_falls = Some(0);
        }
        let mut travel = |t: Option<f64>| {
            let r = cases[2].result.as_mut().unwrap();
            (r.stopped_fraction, r.burden_travel) = (None, t);
            evidence(&cases[2])
        };
        assert_eq!(travel(Some(0.05)), ["share 0.60", "burden still"]);
        assert_eq!(travel(Some(-0.9)), ["share 0.60", "burden still"]);
        assert_eq!(travel(Some(-25.0)), ["share 0.60", "burden rose"]);
        assert_eq!(travel(Some(3.0)), ["share 0.60", "burden moved 3.0 d"]);
        assert_eq!(travel(None), ["share 0.60"]);
    }
}
