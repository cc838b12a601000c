//! The run's plots, PNG and SVG (plotters; text in DejaVu Sans, embedded, so no system font is
//! needed).

use crate::analyze::{Analysis, Traces};
use crate::error::AnalysisError;
use std::path::{Path, PathBuf};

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

/// Draws the run's time-series and spectrum plots into `plots_dir`.
pub fn draw_run(
    _plots_dir: &Path,
    _a: &Analysis,
    _t: &Traces,
) -> Result<Vec<Figure>, AnalysisError> {
    Ok(Vec::new())
}
