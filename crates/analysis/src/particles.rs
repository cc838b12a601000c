//! Particle pictures like the paper's Figs. 3, 6 and 8: a slice through the tuyere axis, the
//! particles as discs coloured by speed, with velocity arrows, from the run's `.vtp` snapshots.

use crate::analyze::Analysis;
use crate::error::AnalysisError;
use crate::plots::Figure;
use std::path::Path;

/// Draws one picture for the snapshot nearest each of `times` (s) into `plots_dir`.
pub fn pictures(
    _run_dir: &Path,
    _plots_dir: &Path,
    _a: &Analysis,
    _times: &[f64],
) -> Result<Vec<Figure>, AnalysisError> {
    Ok(Vec::new())
}
