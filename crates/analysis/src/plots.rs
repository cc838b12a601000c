//! The run's plots, PNG and SVG (plotters; text in DejaVu Sans, embedded, so no system font is
//! needed).
//!
//! Every figure is one `Picture`: a drawing over any plotters backend, rendered once onto a
//! bitmap and once onto an SVG document by `render`, so that both files show the same thing.

pub(crate) mod colour;
mod hysteresis;
mod spectra;
mod time;

use crate::analyze::{Analysis, Traces};
use crate::error::AnalysisError;
use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One drawn figure, in both formats.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem under `plots/`, e.g. `pressure-kinetic`.
    pub name: String,
    /// One sentence for the report.
    pub caption: String,
    pub png: PathBuf,
    pub svg: PathBuf,
}

/// Draws the run's time-series and spectrum plots into `plots_dir`: `pressure-kinetic`,
/// `spectra`, `raceway` when the series has the raceway columns, and `hysteresis` when the blast
/// follows a schedule with holds.
pub fn draw_run(plots_dir: &Path, a: &Analysis, t: &Traces) -> Result<Vec<Figure>, AnalysisError> {
    let mut figures = vec![
        time::pressure_kinetic(plots_dir, a, t)?,
        spectra::spectra(plots_dir, a, t)?,
    ];
    figures.extend(time::raceway(plots_dir, a, t)?);
    figures.extend(hysteresis::hysteresis(plots_dir, a, t)?);
    Ok(figures)
}

/// The font family of every text; [`render`] registers DejaVu Sans under this name.
pub(crate) const FONT: &str = "sans-serif";

/// What drawing can fail with, whatever the backend's own error type.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A figure that draws itself on any backend.
pub(crate) trait Picture {
    /// Width and height, pixels (and SVG user units).
    fn size(&self) -> (u32, u32);

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws `picture` into `dir/name.png` and `dir/name.svg`. A failure is a failure to write
/// (exit status 1), named by the file.
pub(crate) fn render(
    dir: &Path,
    name: &str,
    caption: String,
    picture: &impl Picture,
) -> Result<Figure, AnalysisError> {
    register_fonts()?;
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    let size = picture.size();
    draw_on(BitMapBackend::new(&png, size).into_drawing_area(), picture)
        .map_err(|e| AnalysisError::write(&png, e))?;
    draw_on(SVGBackend::new(&svg, size).into_drawing_area(), picture)
        .map_err(|e| AnalysisError::write(&svg, e))?;
    Ok(Figure {
        name: name.to_owned(),
        caption,
        png,
        svg,
    })
}

fn draw_on<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, picture: &impl Picture) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    picture.draw(&root)?;
    root.present()?;
    Ok(())
}

/// Registers the embedded DejaVu Sans (regular and bold) once per process: plotters is built
/// without its system-font lookup, so that the plots look the same on every machine.
fn register_fonts() -> Result<(), AnalysisError> {
    static LOADED: OnceLock<bool> = OnceLock::new();
    let ok = *LOADED.get_or_init(|| {
        let regular =
            plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let bold = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
        regular.is_ok() && bold.is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(AnalysisError::write(
            "plots",
            "the embedded DejaVu Sans font does not load",
        ))
    }
}

/// The area below a title across the top of `root`.
pub(crate) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.margin(12, 0, 0, 0).titled(title, title_font())
}

/// The text style of titles.
pub(crate) fn title_font() -> TextStyle<'static> {
    (FONT, 24).into_font().style(FontStyle::Bold).into()
}

/// A tick label: the value to six significant digits in its shortest form (`2000`, not
/// `2000.0`; `0.028`; `1e-5`), so that the labels of one axis read alike.
pub(crate) fn tick(v: &f64) -> String {
    let r: f64 = format!("{v:.5e}").parse().unwrap_or(*v);
    if r == 0.0 {
        "0".to_owned()
    } else if (1e-3..1e6).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

/// The smallest and largest finite values, `None` when there is none.
pub(crate) fn span(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// An axis range around `span` (0..1 without one), widened by 5% below and by `top` of the span
/// above (room for a legend); a constant signal gets ±5% of its value, or ±0.5 at zero, so that
/// no axis is ever empty.
pub(crate) fn padded(span: Option<(f64, f64)>, top: f64) -> Range<f64> {
    let (lo, hi) = span.unwrap_or((0.0, 1.0));
    let d = hi - lo;
    if d > 1e-12 * lo.abs().max(hi.abs()) {
        (lo - 0.05 * d)..(hi + top.max(0.05) * d)
    } else {
        let half = if lo != 0.0 { 0.05 * lo.abs() } else { 0.5 };
        (lo - half)..(hi + half)
    }
}

/// The finite stretches of a sampled line, each as (t, v) points: a `NaN` breaks the line rather
/// than being drawn as a jump to an arbitrary pixel.
pub(crate) fn runs(t: &[f64], v: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for (&t, &v) in t.iter().zip(v) {
        if t.is_finite() && v.is_finite() {
            match out.last_mut() {
                Some(run) if open => run.push((t, v)),
                _ => out.push(vec![(t, v)]),
            }
            open = true;
        } else {
            open = false;
        }
    }
    out
}

/// The common look of the axes: labels with units, a faint grid.
pub(crate) fn mesh_style<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    x: &str,
    y: &str,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    DB: DrawingBackend,
{
    mesh.x_desc(x)
        .y_desc(y)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(BLACK.mix(0.08))
        .light_line_style(TRANSPARENT)
}

/// A legend entry: a short stroke in the series' style.
pub(crate) fn stroke_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style)
}

/// Draws the legend of `chart` in its upper right corner.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, 15))
        .draw()?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analyze::{analyze, Options};

    /// A fresh directory for one test, under the system's temporary directory; left in place
    /// afterwards, so that the pictures can be looked at.
    pub(crate) fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir()
            .join("raceway-analysis-unit")
            .join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A synthetic run: 2 s sampled at 1 kHz with a pressure probe, the raceway columns, a
    /// burden that stops twice (with a gap of `NaN`s), and the energy columns; a summary with a
    /// tuyere and full blast at 0.
    pub(crate) fn synthetic_run(name: &str) -> PathBuf {
        let dir = scratch(name);
        let mut csv = String::from(
            "time,kinetic_energy,pressure_tap,raceway_depth,raceway_height,raceway_volume,\
             burden_descent,blast_energy,dissipated_energy\n",
        );
        for i in 0..2000 {
            let t = i as f64 * 1e-3;
            let w = |f: f64| (2.0 * std::f64::consts::PI * f * t).sin();
            let stopped = (0.5..0.7).contains(&t) || (1.2..1.5).contains(&t);
            let descent = if (0.9..0.95).contains(&t) {
                "NaN".to_owned()
            } else if stopped {
                "0.0001".to_owned()
            } else {
                format!("{}", 0.004 + 0.001 * w(37.0))
            };
            csv.push_str(&format!(
                "{t},{},{},{},{},1e-5,{descent},{},{}\n",
                0.02 + 0.005 * w(1.5) + 0.001 * w(60.0),
                1500.0 + 300.0 * w(2.0) + 50.0 * w(45.0),
                0.05 + 0.01 * w(1.0),
                0.04 + 0.005 * w(3.0),
                10.0 * t,
                0.1 * t
            ));
        }
        std::fs::write(dir.join("series.csv"), csv).unwrap();
        let summary = r#"{"scenario": {"name": "synthetic <slot> & co"},
            "derived": {"full_blast": 0.0, "efficiency_margin": 0.0, "tuyeres": [{
              "face": "x-", "center": [0.0, 0.01, 0.035], "diameter": 0.006,
              "blast_volume": 0.004, "velocity": 150.0, "raceway_factor": 470.0,
              "raceway_factor_drag": 940.0, "dem_diameter": 0.006, "drag_diameter": 0.003}]},
            "efficiency": 0.01, "efficiency_window": [1.0, 2.0]}"#;
        std::fs::write(dir.join("summary.json"), summary).unwrap();
        dir
    }

    pub(crate) fn is_png(path: &Path) -> bool {
        let bytes = std::fs::read(path).unwrap();
        bytes.len() > 1000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n")
    }

    pub(crate) fn is_svg(path: &Path) -> bool {
        std::fs::read_to_string(path).unwrap().contains("<svg")
    }

    #[test]
    fn run_figures_are_drawn_in_both_formats() {
        let dir = synthetic_run("run");
        let (a, t) = analyze(&dir, &Options::default()).unwrap();
        assert!(
            t.descent.is_some() && !t.stoppages.is_empty(),
            "{:?}",
            a.burden
        );
        let figures = draw_run(&dir, &a, &t).unwrap();
        let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["pressure-kinetic", "spectra", "raceway"]);
        for f in &figures {
            assert!(is_png(&f.png), "{}", f.png.display());
            assert!(is_svg(&f.svg), "{}", f.svg.display());
            assert!(f.caption.ends_with('.'), "{}", f.caption);
        }
    }

    /// Constant and all-`NaN` signals, no probe and no raceway: two figures, no panic.
    #[test]
    fn degenerate_signals_are_drawn() {
        let dir = synthetic_run("degenerate");
        let (a, mut t) = analyze(&dir, &Options::default()).unwrap();
        t.pressure = None;
        t.kinetic.raw.iter_mut().for_each(|v| *v = 0.0);
        t.kinetic.low.iter_mut().for_each(|v| *v = 0.0);
        t.kinetic.spectrum.power.iter_mut().for_each(|v| *v = 0.0);
        let figures = draw_run(&dir, &a, &t).unwrap();
        assert_eq!(figures.len(), 3);
        t.descent = t.descent.map(|(r, s)| (vec![f64::NAN; r.len()], s));
        t.depth = Some(vec![0.0; t.time.len()]);
        assert_eq!(draw_run(&dir, &a, &t).unwrap().len(), 3);
        t.depth = None;
        assert_eq!(draw_run(&dir, &a, &t).unwrap().len(), 2);
    }

    #[test]
    fn an_unwritable_directory_is_a_write_error() {
        let dir = synthetic_run("unwritable");
        let (a, t) = analyze(&dir, &Options::default()).unwrap();
        let err = draw_run(&dir.join("missing"), &a, &t).unwrap_err();
        assert_eq!(err.exit_code(), 1, "{err}");
    }

    #[test]
    fn ranges_and_runs() {
        assert_eq!(padded(Some((2.0, 2.0)), 0.0), 1.9..2.1);
        assert_eq!(padded(Some((0.0, 0.0)), 0.0), -0.5..0.5);
        assert_eq!(padded(Some((0.0, 10.0)), 0.2), -0.5..12.0);
        assert_eq!(padded(None, 0.0), -0.05..1.05);
        assert_eq!(
            span([f64::NAN, 3.0, -1.0, f64::INFINITY]),
            Some((-1.0, 3.0))
        );
        assert_eq!(span([f64::NAN]), None);
        assert_eq!(tick(&2000.0), "2000");
        assert_eq!(tick(&(0.1 + 0.2)), "0.3");
        assert_eq!(tick(&1.0000000000000002e-5), "1e-5");
        assert_eq!(tick(&-0.0), "0");
        let r = runs(
            &[0.0, 1.0, 2.0, 3.0, 4.0],
            &[1.0, f64::NAN, 2.0, 3.0, f64::NAN],
        );
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
