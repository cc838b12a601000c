//! A study's collected results: one row per case of a sweep, `sweep.csv`, its regime map and
//! its efficiency plot ([`draw`]), and `sweep.html` ([`write_html`]).

mod map;
mod page;
pub mod replicates;

pub use map::draw;
pub use page::write_html;

use crate::analyze::{write_atomic, Analysis};
use crate::verdict::{Criterion, Verdict};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One axis of a sweep: a dotted scenario key and its values as written in the sweep file.
#[derive(Debug, Clone, Serialize)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

/// What a finished case's analysis says, for the study's table.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    pub verdict: Verdict,
    /// Of the pressure; `null` without a probe.
    pub long_term_share: Option<f64>,
    pub pressure_kinetic_correlation: Option<f64>,
    pub efficiency: Option<f64>,
    /// E_b^in over the analysis window, J, and per second of it, W.
    pub blast_energy: Option<f64>,
    pub blast_power: Option<f64>,
    pub depth_mean: Option<f64>,
    /// The mean depth's change over the window (first third to last, over the mean): a case
    /// beyond `settle_change` has not settled.
    pub depth_change: Option<f64>,
    /// The burden's stoppages and the share of the window it stood stopped; `null` where they
    /// were not judged.
    pub stoppages: Option<usize>,
    pub stopped_fraction: Option<f64>,
    /// The standard deviation of the raceway height's long-term part, m: how far the roof
    /// rises and falls over seconds.
    pub height_long_term_std: Option<f64>,
    /// How many times the roof fell in the window; `null` without the raceway columns.
    pub roof_falls: Option<usize>,
    /// Particle diameters the burden's mean descent carried it over the window; below
    /// `min_travel` its stoppages are not judged.
    pub burden_travel: Option<f64>,
    /// The criteria that made it unstable.
    pub unstable_by: Vec<Criterion>,
}

impl CaseResult {
    pub fn of(a: &Analysis) -> CaseResult {
        let length = a.window[1] - a.window[0];
        CaseResult {
            verdict: a.verdict,
            long_term_share: a.pressure.as_ref().map(|p| p.long_term_share),
            pressure_kinetic_correlation: a.pressure_kinetic_correlation,
            efficiency: a.efficiency,
            blast_energy: a.energy.as_ref().map(|e| e.blast_energy),
            blast_power: a.energy.as_ref().map(|e| e.blast_energy / length),
            depth_mean: a.raceway.as_ref().map(|r| r.depth_mean),
            depth_change: a.depth_change,
            stoppages: a.burden.as_ref().map(|b| b.stoppages),
            stopped_fraction: a.burden.as_ref().map(|b| b.stopped_fraction),
            height_long_term_std: a.raceway.as_ref().map(|r| r.height.long_term_std),
            roof_falls: a.raceway.as_ref().map(|r| r.roof_falls.count),
            burden_travel: a.burden_travel,
            unstable_by: a.unstable_by.clone(),
        }
    }
}

/// One case of a study.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    /// The case's directory name under `cases/`.
    pub name: String,
    /// Its value on each axis, in axis order, as written in the sweep file.
    pub values: Vec<String>,
    /// `pending`, `running`, `completed`, `interrupted`, `failed`, or `analysis failed`.
    pub status: String,
    pub result: Option<CaseResult>,
    /// Why it failed, when it did.
    pub error: Option<String>,
}

/// The columns of `sweep.csv` after `case` and the axis keys.
pub const RESULT_COLUMNS: [&str; 14] = [
    "status",
    "verdict",
    "long_term_share",
    "pressure_kinetic_correlation",
    "efficiency",
    "blast_energy",
    "depth_mean",
    "blast_power",
    "depth_change",
    "stoppages",
    "stopped_fraction",
    "height_long_term_std",
    "roof_falls",
    "unstable_by",
];

/// The text of `sweep.csv`: `case`, one column per axis key, then [`RESULT_COLUMNS`]; empty
/// fields where a case has no value.
pub fn csv(axes: &[Axis], cases: &[Case]) -> String {
    let mut out = String::from("case");
    for a in axes {
        out.push(',');
        out.push_str(&a.key);
    }
    for c in RESULT_COLUMNS {
        out.push(',');
        out.push_str(c);
    }
    out.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for c in cases {
        out.push_str(&c.name);
        for v in &c.values {
            let _ = write!(out, ",{}", v.replace(',', ";"));
        }
        let r = c.result.as_ref();
        let _ = writeln!(
            out,
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            c.status,
            r.map_or(String::new(), |r| r.verdict.to_string()),
            num(r.and_then(|r| r.long_term_share)),
            num(r.and_then(|r| r.pressure_kinetic_correlation)),
            num(r.and_then(|r| r.efficiency)),
            num(r.and_then(|r| r.blast_energy)),
            num(r.and_then(|r| r.depth_mean)),
            num(r.and_then(|r| r.blast_power)),
            num(r.and_then(|r| r.depth_change)),
            r.and_then(|r| r.stoppages)
                .map_or(String::new(), |n| n.to_string()),
            num(r.and_then(|r| r.stopped_fraction)),
            num(r.and_then(|r| r.height_long_term_std)),
            r.and_then(|r| r.roof_falls)
                .map_or(String::new(), |n| n.to_string()),
            r.map_or(String::new(), |r| unstable_by(&r.unstable_by)),
        );
    }
    out
}

/// The criteria joined by `+`, as `sweep.csv` writes them (empty for none).
pub fn unstable_by(by: &[Criterion]) -> String {
    by.iter().map(|c| c.name()).collect::<Vec<_>>().join("+")
}

/// Writes `sweep.csv` atomically.
pub fn write_csv(path: &Path, axes: &[Axis], cases: &[Case]) -> Result<(), crate::AnalysisError> {
    write_atomic(path, csv(axes, cases).as_bytes())
}

/// Writes `replicates.csv` atomically where an axis is the seed, and removes one left from an
/// earlier form of the study where none is.
pub fn write_replicates(
    path: &Path,
    axes: &[Axis],
    cases: &[Case],
) -> Result<(), crate::AnalysisError> {
    match replicates::groups(axes, cases) {
        Some(groups) => write_atomic(path, replicates::csv(axes, &groups).as_bytes()),
        None => match std::fs::remove_file(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(crate::AnalysisError::Io {
                path: path.to_path_buf(),
                source: e,
            }),
            _ => Ok(()),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::tests::{is_png, is_svg, scratch};

    fn result(verdict: Verdict, share: Option<f64>, power: f64, efficiency: f64) -> CaseResult {
        CaseResult {
            verdict,
            long_term_share: share,
            pressure_kinetic_correlation: Some(-0.3),
            efficiency: Some(efficiency),
            blast_energy: Some(2.0 * power),
            blast_power: Some(power),
            depth_mean: Some(0.05),
            depth_change: Some(0.02),
            stoppages: Some(2),
            stopped_fraction: Some(0.25),
            height_long_term_std: Some(0.004),
            roof_falls: Some(3),
            burden_travel: Some(3.0),
            unstable_by: match verdict {
                Verdict::Unstable => vec![Criterion::Stoppages],
                _ => Vec::new(),
            },
        }
    }

    /// A 2 × 3 sweep over a tuyere diameter and a blast velocity: five finished cases of each
    /// verdict, one failed (with an error to escape).
    pub(super) fn sample() -> (Vec<Axis>, Vec<Case>) {
        let axes = vec![
            Axis {
                key: "gas.inlet.0.diameter".into(),
                values: vec!["0.008".into(), "0.012".into()],
            },
            Axis {
                key: "gas.inlet.0.velocity".into(),
                values: vec!["10".into(), "50".into(), "200".into()],
            },
        ];
        let verdicts = [Verdict::None, Verdict::Stable, Verdict::Unstable];
        let mut cases = Vec::new();
        for (i, d) in axes[0].values.iter().enumerate() {
            for (j, v) in axes[1].values.iter().enumerate() {
                let failed = i == 1 && j == 2;
                let power = 0.1 * (1 + i) as f64 * 10f64.powi(j as i32);
                cases.push(Case {
                    name: format!("d{d}-v{v}"),
                    values: vec![d.clone(), v.clone()],
                    status: if failed { "failed" } else { "completed" }.into(),
                    result: (!failed).then(|| {
                        let share = (j > 0).then_some(0.3 * j as f64);
                        result(verdicts[j], share, power, 0.01 / (1.0 + j as f64))
                    }),
                    error: failed.then(|| "no such file & more".to_owned()),
                });
            }
        }
        (axes, cases)
    }

    #[test]
    fn study_figures_are_drawn() {
        let (axes, cases) = sample();
        let dir = scratch("study-figures");
        let figures = draw(&dir, &axes, &cases).unwrap();
        let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["regime-map", "efficiency"]);
        for f in &figures {
            assert!(is_png(&f.png) && is_svg(&f.svg), "{}", f.name);
        }
    }

    /// One axis (a strip), three axes (the first two and a note), words for values, and no
    /// result at all: drawn without a panic.
    #[test]
    fn other_shapes_of_sweeps_are_drawn() {
        let (mut axes, mut cases) = sample();
        let dir = scratch("study-shapes");
        let one = draw(&dir, &axes[..1], &cases).unwrap();
        assert_eq!(one.len(), 2);
        axes.push(Axis {
            key: "particles.kind".into(),
            values: vec!["coke".into(), "ore & <sinter>".into()],
        });
        for (k, c) in cases.iter_mut().enumerate() {
            c.values.push(axes[2].values[k % 2].clone());
        }
        let three = draw(&dir, &axes, &cases).unwrap();
        assert!(
            three[0].caption.contains("particles.kind"),
            "{}",
            three[0].caption
        );
        axes.swap(0, 2);
        for c in &mut cases {
            c.values.swap(0, 2);
            c.result = None;
            c.status = "pending".into();
        }
        let pending = draw(&dir, &axes, &cases).unwrap();
        assert_eq!(pending.len(), 1, "no efficiency without results");
        assert!(draw(&dir, &[], &[]).unwrap().is_empty());
    }

    #[test]
    fn csv_has_the_contract_columns() {
        let axes = vec![Axis {
            key: "gas.inlet.0.diameter".into(),
            values: vec!["0.008".into(), "0.012".into()],
        }];
        let cases = vec![
            Case {
                name: "d0.008".into(),
                values: vec!["0.008".into()],
                status: "completed".into(),
                result: Some(CaseResult {
                    verdict: Verdict::Stable,
                    long_term_share: Some(0.25),
                    pressure_kinetic_correlation: Some(-0.5),
                    efficiency: Some(0.01),
                    blast_energy: Some(12.0),
                    blast_power: Some(6.0),
                    depth_mean: Some(0.1),
                    depth_change: Some(0.12),
                    stoppages: None,
                    stopped_fraction: None,
                    height_long_term_std: Some(0.0035),
                    roof_falls: Some(4),
                    burden_travel: None,
                    unstable_by: Vec::new(),
                }),
                error: None,
            },
            Case {
                name: "d0.012".into(),
                values: vec!["0.012".into()],
                status: "pending".into(),
                result: None,
                error: None,
            },
        ];
        let text = csv(&axes, &cases);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "case,gas.inlet.0.diameter,status,verdict,long_term_share,\
             pressure_kinetic_correlation,efficiency,blast_energy,depth_mean,blast_power,\
             depth_change,stoppages,stopped_fraction,height_long_term_std,roof_falls,unstable_by"
        );
        assert_eq!(
            lines[1],
            "d0.008,0.008,completed,stable,0.25,-0.5,0.01,12,0.1,6,0.12,,,0.0035,4,"
        );
        assert_eq!(lines[2], "d0.012,0.012,pending,,,,,,,,,,,,,");
        // An unstable case names what made it so.
        let mut unstable = cases[0].clone();
        let r = unstable.result.as_mut().unwrap();
        r.verdict = Verdict::Unstable;
        r.unstable_by = vec![Criterion::LongTerm, Criterion::HangAndSlip];
        let text = csv(&axes, &[unstable]);
        assert!(
            text.lines().nth(1).unwrap().ends_with(
                ",unstable,0.25,-0.5,0.01,12,0.1,6,0.12,,,0.0035,4,long_term+hang_and_slip"
            ),
            "{text}"
        );
    }
}
