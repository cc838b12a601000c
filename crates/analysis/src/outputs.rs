//! Writing one run's analysis: `analysis.json`, `plots/` and `report.html`.

use crate::analyze::{analyze, write_json_atomic, Analysis, Options, Traces};
use crate::error::AnalysisError;
use crate::{particles, plots, report};
use std::path::Path;

/// Analyses the run in `dir` and writes its outputs there. Bad input writes nothing.
pub fn analyze_and_write(dir: &Path, opts: &Options) -> Result<Analysis, AnalysisError> {
    let (a, t) = analyze(dir, opts)?;
    write_outputs(dir, &a, &t, opts)?;
    Ok(a)
}

/// Writes `analysis.json` first (the record), then the plots and the report that show it.
pub fn write_outputs(
    dir: &Path,
    a: &Analysis,
    t: &Traces,
    opts: &Options,
) -> Result<(), AnalysisError> {
    write_json_atomic(&dir.join("analysis.json"), a)?;
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| AnalysisError::write(&plots_dir, e))?;
    let mut figures = plots::draw_run(&plots_dir, a, t)?;
    let times = opts
        .pictures
        .clone()
        .unwrap_or_else(|| default_picture_times(a.window));
    figures.extend(particles::pictures(dir, &plots_dir, a, &times)?);
    report::write_run(&dir.join("report.html"), a, &figures)
}

/// Four times spread across the window: the middles of its four quarters.
pub fn default_picture_times(window: [f64; 2]) -> Vec<f64> {
    let len = window[1] - window[0];
    (0..4)
        .map(|k| window[0] + (k as f64 + 0.5) * len / 4.0)
        .collect()
}
