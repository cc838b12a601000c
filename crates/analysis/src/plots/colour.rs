//! Colours: the fixed colours of the series, a perceptually ordered colour map for magnitudes
//! (particle speed, long-term share) and the colour bar that reads it.

use super::{DrawResult, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) const PRESSURE: RGBColor = RGBColor(31, 119, 180);
pub(crate) const KINETIC: RGBColor = RGBColor(214, 39, 40);
pub(crate) const DEPTH: RGBColor = RGBColor(44, 160, 44);
pub(crate) const HEIGHT: RGBColor = RGBColor(148, 103, 189);
pub(crate) const DESCENT: RGBColor = RGBColor(140, 86, 75);
pub(crate) const CUTOFF: RGBColor = RGBColor(60, 60, 60);
/// The shading of stoppage episodes.
pub(crate) const STOPPED: RGBColor = RGBColor(255, 170, 60);

/// Distinguishable colours for the series of a study, one per value of its first axis (cycled
/// beyond ten).
const SERIES: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn series(i: usize) -> RGBColor {
    SERIES[i % SERIES.len()]
}

/// Samples of the viridis colour map (van der Walt and Smith, 2015) at ninths of its range:
/// dark blue to yellow, monotonic in lightness, so that magnitude reads in grey print and to
/// colour-blind readers.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// The colour of `s` in 0..1 (clamped; `NaN` is the low end), interpolated linearly between the
/// samples.
pub(crate) fn viridis(s: f64) -> RGBColor {
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
    let x = s * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws a vertical colour bar for values `lo..hi` at the right of `area`, with its scale on
/// its right and `label` along it.
pub(crate) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let (bar, labels, right) = (24, 95, 10);
    let width = area.dim_in_pixel().0;
    let mut chart = ChartBuilder::on(area)
        .margin_top(30)
        .margin_bottom(30)
        .margin_right(right)
        .margin_left(width.saturating_sub(bar + labels + right))
        .set_label_area_size(LabelAreaPosition::Right, labels)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .set_all_tick_mark_size(6)
        .y_labels(6)
        .y_label_formatter(&super::tick)
        .y_desc(label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()?;
    let steps = 100;
    let step = (hi - lo) / steps as f64;
    chart.draw_series((0..steps).map(|k| {
        let v = lo + k as f64 * step;
        Rectangle::new(
            [(0.0, v), (1.0, v + step)],
            viridis((k as f64 + 0.5) / steps as f64).filled(),
        )
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.mix(0.6),
    )))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5), RGBColor(33, 144, 141));
        assert_eq!(series(10), series(0));
    }
}
