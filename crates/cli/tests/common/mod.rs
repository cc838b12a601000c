//! Helpers shared by the binary's integration tests. Each test file uses its own subset, so the
//! rest is unused there.
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub mod study;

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

pub fn write_scenario(name: &str, text: &str) -> PathBuf {
    let dir = scratch(name);
    fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    fs::write(&path, text).unwrap();
    path
}

/// A fluidised column blown from z- at 1.5 m/s after 10 ms (ramped over 10 ms), the gas leaving at
/// z+, with two probes whose file order is not their alphabetical order. Short enough for a test:
/// 50 ms, about a second.
pub const GAS_COLUMN: &str = r#"
[run]
end_time = 0.05
[domain]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.05, 0.2]
[particles]
diameter = 0.003
density = 2500.0
[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.05, 0.03]
count = 600
[contact.particle]
stiffness = 1.0e4
restitution = 0.9
friction = 0.3
[contact.wall]
stiffness = 1.0e4
restitution = 0.9
friction = 0.3
[output]
series_interval = 1e-3
snapshot_interval = 1e-2
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [5, 5, 20]
[[gas.inlet]]
face = "z-"
velocity = 1.5
start = 0.01
ramp = 0.01
[[gas.outlet]]
face = "z+"
[[probe]]
name = "bottom"
position = [0.025, 0.025, 0.0]
[[probe]]
name = "bed_top"
position = [0.025, 0.025, 0.03]
"#;

/// When the inlet of [`GAS_COLUMN`] starts, s.
pub const GAS_COLUMN_START: f64 = 0.01;

/// A run directory's `summary.json`.
pub fn read_summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `raceway resume DIR --end-time END`, which must succeed.
pub fn resume_to(dir: &Path, end: &str) {
    let resumed = raceway(&[
        "resume",
        dir.to_str().unwrap(),
        "--end-time",
        end,
        "--quiet",
    ]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
}

/// `series.csv` as its header and rows of numbers (every field must parse).
pub fn read_series(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| {
            let row: Vec<f64> = l
                .split(',')
                .map(|v| v.parse().unwrap_or_else(|_| panic!("`{v}` in `{l}`")))
                .collect();
            assert_eq!(row.len(), header.len(), "{l}");
            row
        })
        .collect();
    (header, rows)
}

/// [`GAS_COLUMN`] with a tracked particle and checkpoints every 20 ms.
pub fn checkpointed_column() -> String {
    GAS_COLUMN.replace(
        "snapshot_interval = 1e-2",
        "snapshot_interval = 1e-2\ncheckpoint_interval = 0.02\ntrack = [5]\ntrack_interval = 2e-3",
    )
}

/// Waits for `child` to end within `limit`, killing it and failing with `what` otherwise;
/// returns its status and what it wrote to its (piped) stderr.
pub fn finish_within(
    child: &mut std::process::Child,
    limit: std::time::Duration,
    what: &str,
) -> (std::process::ExitStatus, String) {
    let deadline = std::time::Instant::now() + limit;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            panic!("{what}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    (status, stderr)
}

#[path = "../../../vtkxml/tests/support/python_vtk.rs"]
mod python_vtk;
#[allow(unused_imports)]
pub use python_vtk::python_with_vtk;

/// Holds the lock file `path` as another raceway process would: flock(2), with a pid written in
/// it (this test's). The lock lasts as long as the returned file.
pub fn hold_lock(path: &Path) -> fs::File {
    use std::io::Write;
    use std::os::fd::AsRawFd;
    let mut file = fs::OpenOptions::new()
        .create(true)
        .truncate(true)
        .write(true)
        .open(path)
        .unwrap();
    writeln!(file, "{}", std::process::id()).unwrap();
    // SAFETY: flock(2) on a descriptor this test owns.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    assert_eq!(r, 0, "{}", std::io::Error::last_os_error());
    file
}
