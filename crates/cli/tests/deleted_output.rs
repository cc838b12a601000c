//! An output directory, or part of it, deleted under a running run: the run stops with exit 1
//! and says what is gone and what is kept.

use std::fs;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{finish_within, root, scratch};

/// A run of the settle box that would go on for ever, writing a snapshot every millisecond, once
/// its `series.csv` exists and half a second more has passed.
fn endless_run(out: &Path) -> Child {
    let sc = root().join("examples/settle-box.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(["run", sc.to_str().unwrap(), "--quiet", "--threads", "1"])
        .args(["--out", out.to_str().unwrap()])
        .args([
            "--set",
            "run.end_time=1000",
            "--set",
            "output.snapshot_interval=1e-3",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !out.join("series.csv").exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    child
}

/// Removes `dir` at once, as the run sees it: renamed away first, so that the run cannot catch
/// `remove_dir_all` half-way (a subdirectory gone, the directory still there).
fn delete_at_once(dir: &Path) {
    let trash = dir.with_extension("trash");
    let _ = fs::remove_dir_all(&trash);
    fs::rename(dir, &trash).unwrap();
    fs::remove_dir_all(&trash).unwrap();
}

/// An output directory deleted under a running run: the next file the run cannot write (here
/// its checkpoint, which used to exit 2 as if the input were bad) stops it with exit 1, naming
/// that file and saying the directory is gone.
#[test]
fn a_deleted_output_directory_stops_the_run_with_exit_1() {
    let out = scratch("deleted-out");
    let mut child = endless_run(&out);
    delete_at_once(&out);
    let (status, stderr) = finish_within(
        &mut child,
        Duration::from_secs(120),
        "the run went on for two minutes after its directory was deleted",
    );
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write output: "), "{stderr}");
    assert!(stderr.contains(out.to_str().unwrap()), "{stderr}");
    assert!(stderr.contains("is gone"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

/// Only the snapshots' directory deleted: the run stops with exit 1, says that directory is gone
/// and that the rest of the output is kept.
#[test]
fn a_deleted_snapshot_directory_is_named() {
    let out = scratch("deleted-snapshots");
    let mut child = endless_run(&out);
    let snapshots = out.join("snapshots");
    delete_at_once(&snapshots);
    let (status, stderr) = finish_within(
        &mut child,
        Duration::from_secs(120),
        "the run went on for two minutes after its snapshots were deleted",
    );
    assert_eq!(status.code(), Some(1), "{stderr}");
    let named = format!("the directory {} is gone", snapshots.display());
    assert!(stderr.contains(&named), "{stderr}");
    let kept = format!("the rest of the output is kept in {}", out.display());
    assert!(stderr.contains(&kept), "{stderr}");
    assert!(out.join("series.csv").exists());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}
