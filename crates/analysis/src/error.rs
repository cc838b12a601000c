//! What can go wrong in an analysis. Every variant but [`AnalysisError::Write`] is bad input
//! (exit status 2); a failure to write the outputs is exit status 1.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: line {line}: {problem}", path.display())]
    Format {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("{}: {problem}", path.display())]
    Input { path: PathBuf, problem: String },
    #[error("{option}: {problem}")]
    Option { option: String, problem: String },
    #[error("cannot write {}: {problem}", path.display())]
    Write { path: PathBuf, problem: String },
}

impl AnalysisError {
    /// The exit status this error calls for: 1 for a failure to write, 2 for bad input.
    pub fn exit_code(&self) -> u8 {
        match self {
            AnalysisError::Write { .. } => 1,
            _ => 2,
        }
    }

    pub fn input(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        AnalysisError::Input {
            path: path.into(),
            problem: problem.into(),
        }
    }

    pub fn option(option: &str, problem: impl Into<String>) -> Self {
        AnalysisError::Option {
            option: option.to_owned(),
            problem: problem.into(),
        }
    }

    pub fn write(path: impl Into<PathBuf>, problem: impl std::fmt::Display) -> Self {
        AnalysisError::Write {
            path: path.into(),
            problem: problem.to_string(),
        }
    }
}
