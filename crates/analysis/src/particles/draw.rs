//! Drawing one particle picture: the slab's particles as discs of their true size on an
//! undistorted frame, coloured by speed, with velocity arrows, the tuyere opening and a colour
//! bar.

use super::{Plane, Snapshot};
use crate::error::AnalysisError;
use crate::plots::colour::{colour_bar, viridis};
use crate::plots::{mesh_style, render, span, title_font, DrawResult, Figure, Picture};
use crate::scale::Tuyere;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::Path;

/// Particles faster than this fraction of the fastest get an arrow: the slow ones would be dots
/// that hide the discs.
const ARROW_FRACTION: f64 = 0.15;
/// The fastest particle's arrow is this many mean diameters long.
const ARROW_DIAMETERS: f64 = 3.0;
/// The longer side of the particles' frame, pixels; the shorter is at least `MIN_SIDE`, and the
/// longer at most `MAX_SIDE`, to keep a slender bed readable.
const LONG_SIDE: f64 = 900.0;
const MIN_SIDE: f64 = 200.0;
const MAX_SIDE: f64 = 2400.0;
/// The layout around the frame, pixels: title strip, axis label areas, margin, colour bar.
const TITLE: u32 = 60;
const LEFT: u32 = 85;
const BOTTOM: u32 = 60;
const MARGIN: u32 = 15;
const BAR: u32 = 150;
const OPENING: RGBColor = RGBColor(230, 85, 13);

/// One particle of the slab, in the plane's coordinates: m and m/s.
pub(crate) struct Disc {
    pub centre: (f64, f64),
    pub radius: f64,
    pub velocity: (f64, f64),
    pub speed: f64,
}

/// The slab of one snapshot.
pub(crate) struct Slice {
    pub time: f64,
    pub discs: Vec<Disc>,
}

/// What all pictures of a run share: the frame and its scale, the speed scale, the slab and the
/// tuyere opening.
pub(crate) struct Frame {
    a: Range<f64>,
    b: Range<f64>,
    /// Pixels per metre, on both axes.
    scale: f64,
    max_speed: f64,
    /// Arrow length per speed, m per m/s.
    arrow: f64,
    labels: [String; 2],
    /// The slab, e.g. `y = 10.0 ± 3.0 mm`.
    slab: String,
    mean_diameter: f64,
    opening: Option<[(f64, f64); 2]>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Frame {
    pub(crate) fn of(
        clouds: &[Snapshot],
        slices: &[Slice],
        plane: &Plane,
        tuyere: Option<&Tuyere>,
    ) -> Frame {
        let [ia, ib] = plane.axes;
        let opening = tuyere.and_then(|t| opening(t, plane));
        let particles = || {
            clouds
                .iter()
                .flat_map(|c| c.position.iter().zip(&c.diameter))
        };
        let extent = |axis: usize, end: usize| {
            let ends = particles()
                .filter(|(_, d)| d.is_finite())
                .flat_map(|(p, d)| [p[axis] - 0.5 * d, p[axis] + 0.5 * d]);
            let tuyere = opening.iter().flat_map(move |o| [o[0], o[1]]);
            let tuyere = tuyere.map(move |(a, b)| if end == 0 { a } else { b });
            widened(span(ends.chain(tuyere)))
        };
        let (a, b) = (extent(ia, 0), extent(ib, 1));
        let (w, h) = (a.end - a.start, b.end - b.start);
        let mut scale = LONG_SIDE / w.max(h);
        if w.min(h) * scale < MIN_SIDE {
            scale = (MIN_SIDE / w.min(h)).min(MAX_SIDE / w.max(h));
        }
        let max_speed = slices
            .iter()
            .flat_map(|s| s.discs.iter().map(|d| d.speed))
            .fold(0.0, f64::max);
        let mean_diameter = 2.0 * plane.half;
        Frame {
            a,
            b,
            scale,
            max_speed,
            arrow: if max_speed > 0.0 {
                ARROW_DIAMETERS * mean_diameter / max_speed
            } else {
                0.0
            },
            labels: [format!("{} (m)", AXES[ia]), format!("{} (m)", AXES[ib])],
            slab: format!(
                "{} = {:.1} ± {:.1} mm",
                AXES[plane.normal],
                1e3 * plane.centre,
                1e3 * plane.half
            ),
            mean_diameter,
            opening,
        }
    }

    /// The frame's size, pixels.
    fn plot(&self) -> (u32, u32) {
        let px = |r: &Range<f64>| ((r.end - r.start) * self.scale).round().max(1.0) as u32;
        (px(&self.a), px(&self.b))
    }
}

/// A range around `span`, 2% wider on each side (so that the discs at a wall are not cut by
/// the frame), or ±5 cm around a single point.
fn widened(span: Option<(f64, f64)>) -> Range<f64> {
    match span {
        Some((lo, hi)) if hi > lo => {
            let pad = 0.02 * (hi - lo);
            (lo - pad)..(hi + pad)
        }
        Some((v, _)) => (v - 0.05)..(v + 0.05),
        None => 0.0..1.0,
    }
}

/// The tuyere opening as a segment in the plane: across the tuyere's diameter, on its face.
fn opening(t: &Tuyere, plane: &Plane) -> Option<[(f64, f64); 2]> {
    let face = match t.face.chars().next()? {
        'x' => 0,
        'y' => 1,
        'z' => 2,
        _ => return None,
    };
    let [ia, ib] = plane.axes;
    let (ca, cb) = (t.center[ia], t.center[ib]);
    let r = 0.5 * t.diameter;
    if face == ia {
        Some([(ca, cb - r), (ca, cb + r)])
    } else if face == ib {
        Some([(ca - r, cb), (ca + r, cb)])
    } else {
        None
    }
}

/// Draws the picture of `slice` into `dir/name.png` and `.svg`.
pub(crate) fn picture(
    dir: &Path,
    name: &str,
    frame: &Frame,
    slice: &Slice,
) -> Result<Figure, AnalysisError> {
    let caption = format!(
        "Particles at t = {:.4} s in a slab one mean diameter ({:.1} mm) thick, {}, coloured by \
         speed; arrows show the in-plane velocity of the particles faster than {:.0}% of the \
         fastest ({:.3} m/s over all pictures){}.",
        slice.time,
        1e3 * frame.mean_diameter,
        frame.slab,
        100.0 * ARROW_FRACTION,
        frame.max_speed,
        if frame.opening.is_some() {
            "; the orange bar is the tuyere opening"
        } else {
            ""
        }
    );
    render(dir, name, caption, &ParticlePicture { frame, slice })
}

struct ParticlePicture<'a> {
    frame: &'a Frame,
    slice: &'a Slice,
}

impl Picture for ParticlePicture<'_> {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.frame.plot();
        (w + LEFT + 2 * MARGIN + BAR, h + TITLE + BOTTOM + MARGIN)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let f = self.frame;
        let (w, _) = f.plot();
        let (title, rest) = root.split_vertically(TITLE);
        let text = format!(
            "Particles at t = {:.4} s, slice {}",
            self.slice.time, f.slab
        );
        let centre = Pos::new(HPos::Center, VPos::Center);
        let width = root.dim_in_pixel().0 as i32;
        title.draw_text(
            &text,
            &title_font().pos(centre),
            (width / 2, TITLE as i32 / 2),
        )?;
        let (left, bar) = rest.split_horizontally(w + LEFT + 2 * MARGIN);
        let mut chart = ChartBuilder::on(&left)
            .margin_left(MARGIN)
            .margin_right(MARGIN)
            .margin_bottom(MARGIN)
            .set_label_area_size(LabelAreaPosition::Left, LEFT)
            .set_label_area_size(LabelAreaPosition::Bottom, BOTTOM)
            .build_cartesian_2d(f.a.clone(), f.b.clone())?;
        mesh_style(&mut chart.configure_mesh(), &f.labels[0], &f.labels[1])
            .disable_mesh()
            .draw()?;
        chart.draw_series(self.slice.discs.iter().flat_map(|d| self.disc(d)))?;
        chart.draw_series(self.slice.discs.iter().flat_map(|d| self.arrow(d)))?;
        if let Some(o) = f.opening {
            chart.draw_series(std::iter::once(PathElement::new(
                o.to_vec(),
                OPENING.stroke_width(8),
            )))?;
        }
        let bar = bar.margin(0, MARGIN, 10, 0);
        colour_bar(&bar, 0.0, f.max_speed, "Speed (m/s)")
    }
}

impl ParticlePicture<'_> {
    /// A disc of the particle's true radius in its speed's colour, outlined when it is large
    /// enough for an outline to show.
    fn disc(&self, d: &Disc) -> Vec<Circle<(f64, f64), i32>> {
        let f = self.frame;
        let r = (d.radius * f.scale).round().max(1.0) as i32;
        let s = if f.max_speed > 0.0 {
            d.speed / f.max_speed
        } else {
            0.0
        };
        let mut out = vec![Circle::new(d.centre, r, viridis(s).filled())];
        if r >= 4 {
            out.push(Circle::new(d.centre, r, BLACK.mix(0.35).stroke_width(1)));
        }
        out
    }

    /// The velocity arrow of a fast particle: a shaft from its centre and a head of two barbs,
    /// drawn dark under light so that it shows on every colour of the map.
    fn arrow(&self, d: &Disc) -> Vec<PathElement<(f64, f64)>> {
        let f = self.frame;
        let (vx, vy) = d.velocity;
        let v = vx.hypot(vy);
        if d.speed < ARROW_FRACTION * f.max_speed || v <= 0.0 {
            return Vec::new();
        }
        let len = v * f.arrow;
        let (dx, dy) = (vx / v, vy / v);
        let tip = (d.centre.0 + len * dx, d.centre.1 + len * dy);
        let head = 0.3 * len.max(f.mean_diameter);
        let (cos, sin) = (25f64.to_radians().cos(), 25f64.to_radians().sin());
        let barb = |side: f64| {
            let (bx, by) = (dx * cos - side * dy * sin, dy * cos + side * dx * sin);
            (tip.0 - head * bx, tip.1 - head * by)
        };
        let paths = [vec![d.centre, tip], vec![barb(1.0), tip, barb(-1.0)]];
        let mut out = Vec::new();
        for (colour, width) in [(BLACK.mix(0.8), 3), (WHITE.mix(1.0), 1)] {
            for p in &paths {
                out.push(PathElement::new(p.clone(), colour.stroke_width(width)));
            }
        }
        out
    }
}
