//! Shared by the tests that read our files with VTK's own readers (`vtkxml`'s and the binary's):
//! included by path, so that both find and provision the same Python.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// One line on the process's stderr itself, past the test harness's capture, so that a skip is
/// seen in a passing run.
fn loud(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// A Python that can import VTK's package, for the tests that read our files with VTK's own
/// readers: `python3` if it has `vtk`, else a virtual environment under the target's scratch
/// folder into which pip installs it (once; later runs reuse it). `None` where neither works
/// (no network, no `venv` module), after one loud line on stderr, so the caller skips. Also
/// `None`, quietly, with `RACEWAY_SKIP_VTK=1`.
pub fn python_with_vtk() -> Option<PathBuf> {
    static PYTHON: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PYTHON
        .get_or_init(|| {
            if std::env::var("RACEWAY_SKIP_VTK").as_deref() == Ok("1") {
                loud("NOTICE: RACEWAY_SKIP_VTK=1, skipping the VTK readers");
                return None;
            }
            let has_vtk = |python: &Path| {
                Command::new(python)
                    .args(["-c", "import vtk"])
                    .output()
                    .is_ok_and(|o| o.status.success())
            };
            let system = PathBuf::from("python3");
            if has_vtk(&system) {
                return Some(system);
            }
            let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("vtk-venv");
            let python = venv.join("bin/python3");
            if has_vtk(&python) {
                return Some(python);
            }
            let run = |cmd: &mut Command| {
                cmd.output()
                    .map_err(|e| e.to_string())
                    .and_then(|o| match o.status.success() {
                        true => Ok(()),
                        false => Err(String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("").trim().to_string()),
                    })
            };
            let made = run(Command::new("python3").args(["-m", "venv"]).arg(&venv))
                .and_then(|_| run(Command::new(&python).args(["-m", "pip", "install", "--quiet", "vtk"])));
            match made {
                Ok(()) if has_vtk(&python) => Some(python),
                Ok(()) => {
                    loud(&format!("SKIPPED: the VTK reader tests: pip installed vtk into {}, but it does not import", venv.display()));
                    None
                }
                Err(e) => {
                    loud(&format!(
                        "SKIPPED: the VTK reader tests: python3 has no `vtk` package and it could not be installed into {} ({e}); `python3 -m pip install vtk` enables them",
                        venv.display()
                    ));
                    None
                }
            }
        })
        .clone()
}
