//! The raceway's depth against the blast volume over a scheduled run: the path it took, and the
//! settled depth at each held blast on the way up and on the way down.

use super::colour::{KINETIC, PRESSURE};
use super::{
    legend, mesh_style, padded, render, span, stroke_key, titled, DrawResult, Figure, Picture,
};
use crate::analyze::{Analysis, Traces};
use crate::error::AnalysisError;
use crate::hysteresis::{Hold, Leg};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draws `hysteresis` where the run has held blasts; `None` otherwise.
pub(super) fn hysteresis(
    dir: &Path,
    a: &Analysis,
    t: &Traces,
) -> Result<Option<Figure>, AnalysisError> {
    let (Some(h), Some((blast, depth))) = (&a.hysteresis, &t.blast_path) else {
        return Ok(None);
    };
    let gap = match h.pairs.iter().map(|p| p.down_minus_up).reduce(f64::max) {
        Some(most) => format!(
            "; at the blasts held both ways the cavity is up to {:.1} mm deeper on the way down",
            1e3 * most
        ),
        None => "; no blast is held on both legs".to_owned(),
    };
    let caption = format!(
        "Raceway depth against the blast volume over the whole run (grey), and its mean ± one \
         standard deviation over the settled second half of each hold, on the way up (blue) and \
         down (red){gap}."
    );
    let picture = Loop {
        path: blast
            .iter()
            .zip(depth)
            .map(|(&b, &d)| (b, 1e3 * d))
            .collect(),
        holds: &h.holds,
    };
    render(dir, "hysteresis", caption, &picture).map(Some)
}

struct Loop<'a> {
    /// (Nm³/s, mm).
    path: Vec<(f64, f64)>,
    holds: &'a [Hold],
}

impl Picture for Loop<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = titled(root, "Raceway depth against the blast")?;
        let x = padded(span(self.path.iter().map(|p| p.0)), 0.05);
        let y = padded(span(self.path.iter().map(|p| p.1)), 0.2);
        let mut chart = ChartBuilder::on(&root)
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(x, y)?;
        mesh_style(
            &mut chart.configure_mesh(),
            "blast volume, Nm³/s",
            "raceway depth, mm",
        )
        .draw()?;
        let grey = BLACK.mix(0.25).stroke_width(1);
        let finite = self
            .path
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        chart
            .draw_series(LineSeries::new(finite, grey))?
            .label("path")
            .legend(stroke_key(grey));
        for (leg, colour, label) in [(Leg::Up, PRESSURE, "up"), (Leg::Down, KINETIC, "down")] {
            let style = colour.stroke_width(3);
            let holds: Vec<&Hold> = self.holds.iter().filter(|h| h.leg == leg).collect();
            let bars = holds.iter().map(|h| {
                let (m, s) = (1e3 * h.depth_mean, 1e3 * h.depth_std);
                PathElement::new(
                    vec![(h.blast_volume, m - s), (h.blast_volume, m + s)],
                    style,
                )
            });
            chart.draw_series(bars)?;
            // The way down starts from the hold where the way up turned.
            let turn = self.holds.iter().position(|h| h.leg == Leg::Down);
            let from = match (leg, turn) {
                (Leg::Down, Some(k)) if k > 0 => Some(&self.holds[k - 1]),
                _ => None,
            };
            let means = from
                .into_iter()
                .chain(holds.iter().copied())
                .map(|h| (h.blast_volume, 1e3 * h.depth_mean));
            chart
                .draw_series(LineSeries::new(means, style).point_size(5))?
                .label(label)
                .legend(stroke_key(style));
        }
        legend(&mut chart)
    }
}

#[cfg(test)]
mod tests {
    use crate::analyze::{analyze, Options};
    use crate::plots::tests::{is_png, is_svg, scratch};

    /// A run whose blast steps up and down: `analyze` finds the holds, the figure is drawn in
    /// both formats, and the report lists the holds and the pair.
    #[test]
    fn a_scheduled_run_gets_its_loop() {
        let dir = scratch("hysteresis");
        let mut csv =
            String::from("time,kinetic_energy,raceway_depth,raceway_height,blast_volume\n");
        for i in 0..1500 {
            let t = i as f64 * 1e-3;
            let (blast, depth) = match t {
                t if t < 0.5 => (1e-3, 0.02),
                t if t < 1.0 => (2e-3, 0.04),
                _ => (1e-3, 0.03),
            };
            csv.push_str(&format!("{t},0.01,{depth},{},{blast}\n", 2.0 * depth));
        }
        std::fs::write(dir.join("series.csv"), csv).unwrap();
        let (a, t) = analyze(&dir, &Options::default()).unwrap();
        let h = a.hysteresis.as_ref().expect("holds");
        assert_eq!(h.holds.len(), 3);
        assert_eq!(h.pairs.len(), 1);
        assert!((h.pairs[0].down_minus_up - 0.01).abs() < 1e-15);
        let figures = crate::plots::draw_run(&dir, &a, &t).unwrap();
        let f = figures
            .iter()
            .find(|f| f.name == "hysteresis")
            .expect("drawn");
        assert!(is_png(&f.png) && is_svg(&f.svg));
        assert!(
            f.caption.contains("10.0 mm deeper on the way down"),
            "{}",
            f.caption
        );
        let report = dir.join("report.html");
        crate::report::write_run(&report, &a, &figures).unwrap();
        let html = std::fs::read_to_string(report).unwrap();
        assert!(html.contains("Blast schedule") && html.contains("Down − up (mm)"));
        // The window spans all three holds: the verdict is of no one blast, and says so; the
        // cavity deepens with the blast, so it has not settled either.
        assert_eq!(a.caveats.len(), 2, "{:?}", a.caveats);
        assert!(a.caveats[1].contains("deepens from a mean depth of 20.0 mm"));
        assert!(
            a.caveats[0].contains("from 1.0000e-3 to 2.0000e-3 Nm³/s"),
            "{}",
            a.caveats[0]
        );
        assert!(html.contains("Caveat: the blast changes within the window"));
    }
}
