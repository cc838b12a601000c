//! Writing one run's analysis: `analysis.json`, `plots/` and `report.html`.

use crate::analyze::{analyze, write_json_atomic, Analysis, Options, Traces};
use crate::error::AnalysisError;
use crate::plots::Figure;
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
    let pictures = particles::pictures(dir, &plots_dir, a, &times)?;
    remove_other_pictures(&plots_dir, &pictures)?;
    figures.extend(pictures);
    report::write_run(&dir.join("report.html"), a, &figures)
}

/// Removes the particle pictures an earlier analysis left in `plots_dir` at other times, so that
/// the folder shows this analysis alone.
fn remove_other_pictures(plots_dir: &Path, keep: &[Figure]) -> Result<(), AnalysisError> {
    let entries = std::fs::read_dir(plots_dir).map_err(|e| AnalysisError::write(plots_dir, e))?;
    for entry in entries {
        let path = entry
            .map_err(|e| AnalysisError::write(plots_dir, e))?
            .path();
        let (Some(stem), Some(ext)) = (path.file_stem(), path.extension()) else {
            continue;
        };
        let stem = stem.to_string_lossy();
        let ours = stem.starts_with("particles-t") && (ext == "png" || ext == "svg");
        if ours && !keep.iter().any(|f| f.name == stem) {
            std::fs::remove_file(&path).map_err(|e| AnalysisError::write(&path, e))?;
        }
    }
    Ok(())
}

/// Four times spread across the window: the middles of its four quarters.
pub fn default_picture_times(window: [f64; 2]) -> Vec<f64> {
    let len = window[1] - window[0];
    (0..4)
        .map(|k| window[0] + (k as f64 + 0.5) * len / 4.0)
        .collect()
}
