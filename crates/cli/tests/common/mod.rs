//! Helpers shared by the binary's integration tests. Each test file uses its own subset, so the
//! rest is unused there.
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary under test with `args`.
pub fn raceway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(args)
        .output()
        .expect("run raceway")
}

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A path under the target's scratch folder, with whatever an earlier run left there removed.
pub fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&d);
    d
}

/// [`scratch`], created empty.
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = scratch(name);
    fs::create_dir_all(&d).unwrap();
    d
}

/// True for a sweep file (a `base` key before any table): a study, not a scenario.
pub fn is_sweep(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .take_while(|l| !l.starts_with('['))
        .any(|l| {
            l.strip_prefix("base")
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
}

#[path = "../../../vtkxml/tests/support/python_vtk.rs"]
mod python_vtk;
pub use python_vtk::python_with_vtk;
