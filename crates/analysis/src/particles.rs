//! Particle pictures like the paper's Figs. 3, 6 and 8: a slice through the tuyere axis, the
//! particles as discs coloured by speed, with velocity arrows, from the run's `.vtp` snapshots.
//!
//! The slice is a slab one mean particle diameter thick, centred on the plane that holds the
//! tuyere's axis: the x–z plane through the tuyere's y for a tuyere on an x face (or a z face),
//! the y–z plane through its x for one on a y face, and the x–z plane through the middle of the
//! bed without a tuyere. All pictures of a run share one frame (the particles' extent over the
//! chosen snapshots) and one speed scale, so that they can be compared side by side.

mod draw;

use crate::analyze::Analysis;
use crate::error::AnalysisError;
use crate::plots::Figure;
use crate::scale::Tuyere;
use std::path::{Path, PathBuf};
use vtkxml::{read_collection, read_points, PointCloud};

/// At most this many pictures per run.
const MAX_PICTURES: usize = 4;

/// Draws one picture for the snapshot nearest each of `times` (s) into `plots_dir`, at most
/// four, each snapshot once. A run without snapshots has no pictures; a snapshot that does not
/// read is bad input.
pub fn pictures(
    run_dir: &Path,
    plots_dir: &Path,
    a: &Analysis,
    times: &[f64],
) -> Result<Vec<Figure>, AnalysisError> {
    let pvd = run_dir.join("snapshots").join("particles.pvd");
    let entries = match read_collection(&pvd) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_error(&pvd, e)),
    };
    let base = pvd.parent().unwrap_or(run_dir);
    let mut clouds = Vec::new();
    for (time, file) in nearest(&entries, times) {
        let path = base.join(file);
        let cloud = read_points(&path).map_err(|e| io_error(&path, e))?;
        clouds.push(Snapshot::of(time, &cloud, &path)?);
    }
    clouds.retain(|s| !s.diameter.is_empty());
    if clouds.is_empty() {
        return Ok(Vec::new());
    }
    let plane = Plane::of(a.tuyere.as_ref(), &clouds);
    let slices: Vec<draw::Slice> = clouds.iter().map(|s| plane.slice(s)).collect();
    let frame = draw::Frame::of(&clouds, &slices, &plane, a.tuyere.as_ref());
    let names = file_names(&clouds.iter().map(|c| c.time).collect::<Vec<_>>());
    slices
        .iter()
        .zip(&names)
        .map(|(slice, name)| draw::picture(plots_dir, name, &frame, slice))
        .collect()
}

fn io_error(path: &Path, source: std::io::Error) -> AnalysisError {
    AnalysisError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The entries nearest each of `times` (finite ones only), each once, in time order, at most
/// [`MAX_PICTURES`].
fn nearest<'e>(entries: &'e [(f64, String)], times: &[f64]) -> Vec<(f64, &'e str)> {
    let mut chosen: Vec<usize> = times
        .iter()
        .filter(|t| t.is_finite())
        .filter_map(|&t| {
            (0..entries.len()).min_by(|&i, &j| {
                (entries[i].0 - t)
                    .abs()
                    .total_cmp(&(entries[j].0 - t).abs())
            })
        })
        .collect();
    chosen.sort_by(|&i, &j| entries[i].0.total_cmp(&entries[j].0));
    chosen.dedup();
    chosen.truncate(MAX_PICTURES);
    chosen
        .iter()
        .map(|&i| (entries[i].0, entries[i].1.as_str()))
        .collect()
}

/// `particles-t<ms>ms` for each time, with as many decimals of the millisecond as it takes for
/// the names to differ (whole milliseconds for the usual snapshot spacing).
fn file_names(times: &[f64]) -> Vec<String> {
    let names = |decimals: usize| -> Vec<String> {
        times
            .iter()
            .map(|t| format!("particles-t{:.*}ms", decimals, 1e3 * t))
            .collect()
    };
    for decimals in [0, 1, 2, 3, 6] {
        let n = names(decimals);
        let mut unique = n.clone();
        unique.sort();
        unique.dedup();
        if unique.len() == n.len() {
            return n;
        }
    }
    names(6)
        .into_iter()
        .enumerate()
        .map(|(i, n)| format!("{n}-{i}"))
        .collect()
}

/// What a picture needs of one snapshot.
pub(crate) struct Snapshot {
    pub time: f64,
    pub position: Vec<[f64; 3]>,
    pub diameter: Vec<f64>,
    pub velocity: Vec<[f64; 3]>,
}

impl Snapshot {
    /// Takes the positions, `diameter` and `velocity` from a snapshot; an error names the file
    /// and the missing array.
    fn of(time: f64, cloud: &PointCloud, path: &Path) -> Result<Snapshot, AnalysisError> {
        let array = |name: &str, components: usize| {
            cloud
                .array(name)
                .filter(|a| a.components == components)
                .ok_or_else(|| {
                    AnalysisError::input(
                        PathBuf::from(path),
                        format!("no `{name}` point array of {components} components"),
                    )
                })
        };
        let diameter = array("diameter", 1)?.values.clone();
        let velocity = array("velocity", 3)?
            .values
            .chunks_exact(3)
            .map(|v| [v[0], v[1], v[2]])
            .collect();
        Ok(Snapshot {
            time,
            position: cloud.points.clone(),
            diameter,
            velocity,
        })
    }
}

/// The plane of the pictures: its two in-plane axes (0 = x, 1 = y, 2 = z), the axis across it,
/// and the slab kept around it.
pub(crate) struct Plane {
    pub axes: [usize; 2],
    pub normal: usize,
    /// The slab's middle on the normal axis, m, and its half thickness, m.
    pub centre: f64,
    pub half: f64,
}

impl Plane {
    fn of(tuyere: Option<&Tuyere>, clouds: &[Snapshot]) -> Plane {
        let all = || {
            clouds
                .iter()
                .flat_map(|c| c.position.iter().zip(&c.diameter))
        };
        let (sum, count) = all()
            .filter(|(_, d)| d.is_finite() && **d > 0.0)
            .fold((0.0, 0usize), |(s, n), (_, d)| (s + d, n + 1));
        let mean = if count > 0 { sum / count as f64 } else { 0.0 };
        let face_axis = tuyere.and_then(|t| match t.face.chars().next() {
            Some('x') => Some(0),
            Some('y') => Some(1),
            Some('z') => Some(2),
            _ => None,
        });
        let (axes, normal) = if face_axis == Some(1) {
            ([1, 2], 0)
        } else {
            ([0, 2], 1)
        };
        let centre = match (tuyere, face_axis) {
            (Some(t), Some(_)) => t.center[normal],
            _ => {
                let span = crate::plots::span(all().map(|(p, _)| p[normal]));
                span.map_or(0.0, |(lo, hi)| 0.5 * (lo + hi))
            }
        };
        Plane {
            axes,
            normal,
            centre,
            half: 0.5 * mean,
        }
    }

    /// The particles of `s` in the slab, as discs in the plane.
    fn slice(&self, s: &Snapshot) -> draw::Slice {
        let [a, b] = self.axes;
        let discs = s
            .position
            .iter()
            .zip(&s.diameter)
            .zip(&s.velocity)
            .filter(|((p, d), v)| {
                (p[self.normal] - self.centre).abs() < self.half
                    && d.is_finite()
                    && p.iter().chain(v.iter()).all(|x| x.is_finite())
            })
            .map(|((p, d), v)| draw::Disc {
                centre: (p[a], p[b]),
                radius: 0.5 * d,
                velocity: (v[a], v[b]),
                speed: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
            })
            .collect();
        draw::Slice {
            time: s.time,
            discs,
        }
    }
}

#[cfg(test)]
mod tests;
