//! Reads a run's output and answers the users' question: is this raceway stable, how do its
//! pressure and kinetic energy fluctuate, how much of the blast does the bed dissipate. One run
//! gives `analysis.json`, plots and `report.html` ([`analyze()`](analyze::analyze)); a study of
//! many collects them into a table, a regime map and `sweep.html` ([`study`]).
//!
//! The methods and every threshold are described in `docs/analysis.md`.

pub mod analyze;
pub mod burden;
pub mod error;
pub mod hysteresis;
pub mod outputs;
pub mod particles;
pub mod plots;
pub mod report;
pub mod roof;
pub mod scale;
pub mod series;
mod settling;
pub mod signal;
pub mod study;
pub mod verdict;
pub mod words;

pub use analyze::{analyze, Analysis, Options, Traces};
pub use error::AnalysisError;
pub use outputs::{analyze_and_write, write_outputs};
pub use verdict::{Thresholds, Verdict};
