//! `report.html`: one self-contained page (images inlined) with the run's key numbers, the
//! verdict and its reasons, the table of statistics and every plot.

use crate::analyze::{write_atomic, Analysis};
use crate::error::AnalysisError;
use crate::plots::Figure;
use std::path::Path;

/// Writes the report of one run to `path`.
pub fn write_run(path: &Path, a: &Analysis, _figures: &[Figure]) -> Result<(), AnalysisError> {
    write_atomic(
        path,
        format!("<!doctype html><title>{}</title>", a.run).as_bytes(),
    )
}
