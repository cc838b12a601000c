//! `raceway sweep` beside other processes: a case shown running while it runs, one process at
//! a time in a directory, and cases that another process takes or runs while they wait.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

mod common;

use common::study::{case_statuses, slot_study, sweep_args};
use common::{hold_lock, raceway, scratch_dir as scratch};

/// The page shows a started case as running, not pending, while it runs; a signal to the sweep
/// marks it interrupted.
#[test]
fn a_running_case_is_marked_running() {
    let dir = scratch("sweep-running");
    let sweep = dir.join("slot-study.toml");
    let long = slot_study()
        .replace("\"run.end_time\" = 0.03", "\"run.end_time\" = 30.0")
        .replace("[3.0e-3, 4.0e-3]", "[3.0e-3]");
    fs::write(&sweep, long).unwrap();
    let out_dir = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(["sweep", sweep.to_str().unwrap(), "--out"])
        .arg(&out_dir)
        .args(["--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status_of = || Some(case_statuses(&out_dir)?.first()?.1.clone());
    let started = Instant::now();
    let mut seen = Vec::new();
    while started.elapsed().as_secs() < 120 {
        if let Some(s) = status_of() {
            if seen.last() != Some(&s) {
                seen.push(s.clone());
            }
            if s == "running" {
                break;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let sent = Command::new("kill")
        .args(["-s", "INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let signalled = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if signalled.elapsed().as_secs() > 60 {
            let _ = child.kill();
            panic!("the sweep went on for a minute after SIGINT");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        seen.last().map(String::as_str),
        Some("running"),
        "{seen:?}: {stderr}"
    );
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert_eq!(status_of().as_deref(), Some("interrupted"), "{stderr}");
}

/// A second sweep on a study's directory is refused, naming the first one's pid; a case whose
/// run directory another process holds is left alone, marked so, and the sweep says it is not
/// finished (exit 1).
#[test]
fn one_process_at_a_time_in_a_directory() {
    let dir = scratch("sweep-lock");
    let sweep = dir.join("slot-study.toml");
    fs::write(&sweep, slot_study()).unwrap();
    let out_dir = dir.join("out");
    let args = sweep_args(&sweep, &out_dir, "1");
    let me = std::process::id();

    fs::create_dir_all(&out_dir).unwrap();
    let study = hold_lock(&out_dir.join(".raceway-sweep.lock"));
    let out = raceway(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("is in use by another raceway sweep (pid {me})")),
        "{stderr}"
    );
    assert!(!out_dir.join("sweep.csv").exists(), "nothing written");
    drop(study);

    let case = out_dir.join("cases/blast_volume-0.003");
    fs::create_dir_all(&case).unwrap();
    let run = hold_lock(&case.join(".raceway-run.lock"));
    let out = raceway(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "blast_volume-0.003: running elsewhere: its directory is held by raceway process {me}; left alone"
        )),
        "{stderr}"
    );
    assert!(
        !case.join("series.csv").exists(),
        "the held case is not run"
    );
    let csv = fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    assert!(csv.contains(",running elsewhere,"), "{csv}");
    assert!(
        out_dir
            .join("cases/blast_volume-0.004/analysis.json")
            .is_file(),
        "the other case runs"
    );
    drop(run);
    let out = raceway(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("started blast_volume-0.003"), "{stderr}");
}

/// A two-case study run with `--jobs 1`: once the first case runs, `meanwhile` is done to the
/// second's directory (as another process would), then the sweep ends. Returns the second
/// case's directory, the sweep's exit status and stderr, and the two statuses.
fn second_case_meanwhile(
    name: &str,
    meanwhile: impl FnOnce(&Path),
) -> (PathBuf, Option<i32>, String, Vec<String>) {
    let dir = scratch(name);
    let sweep = dir.join("slot-study.toml");
    let study = slot_study()
        .replace("\"run.end_time\" = 0.03\n", "")
        .replace(
            "\"gas.inlet.0.blast_volume\" = [3.0e-3, 4.0e-3]",
            "\"run.end_time\" = [0.05, 0.03]",
        );
    fs::write(&sweep, study).unwrap();
    let out_dir = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(sweep_args(&sweep, &out_dir, "1"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The second case's name and both statuses, once the table is written.
    let table = || -> Option<(String, Vec<String>)> {
        let rows = case_statuses(&out_dir)?;
        let second = rows.get(1)?.0.clone();
        Some((second, rows.into_iter().map(|(_, status)| status).collect()))
    };
    let started = Instant::now();
    let second = loop {
        if let Some((name, s)) = table() {
            if s[0] == "running" {
                break name;
            }
        }
        if started.elapsed().as_secs() > 120 {
            let _ = child.kill();
            panic!("the first case never ran");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let case = out_dir.join("cases").join(&second);
    fs::create_dir_all(&case).unwrap();
    meanwhile(&case);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let (_, statuses) = table().unwrap();
    assert_eq!(statuses[0], "completed", "{stderr}");
    assert!(!case.join("run.log").exists(), "not started: {stderr}");
    (case, out.status.code(), stderr, statuses)
}

/// A case that another process takes while it waits in the queue is not started, and nothing
/// in its directory is touched: the sweep checks the lock again before it starts a case.
#[test]
fn a_queued_case_taken_meanwhile_is_left_alone() {
    let mut held = None;
    let (case, code, stderr, statuses) = second_case_meanwhile("sweep-queued", |case| {
        held = Some(hold_lock(&case.join(".raceway-run.lock")));
        fs::write(case.join("series.csv"), "another run's rows\n").unwrap();
    });
    assert_eq!(statuses[1], "running elsewhere", "{stderr}");
    assert_eq!(code, Some(1), "{stderr}");
    let me = std::process::id();
    assert!(
        stderr.contains(&format!(
            "running elsewhere: its directory is held by raceway process {me}"
        )),
        "{stderr}"
    );
    assert_eq!(
        fs::read_to_string(case.join("series.csv")).unwrap(),
        "another run's rows\n",
        "not cleared"
    );
    drop(held);
}

/// A case queued to run afresh that another process has run meanwhile (it now has a
/// checkpoint) is not started either: its task no longer fits, and `run --force` would remove
/// that run.
#[test]
fn a_queued_case_run_meanwhile_is_not_cleared() {
    let (case, code, stderr, statuses) = second_case_meanwhile("sweep-ran-meanwhile", |case| {
        fs::write(case.join("checkpoint.bin"), "another run's checkpoint").unwrap();
    });
    assert_eq!(statuses[1], "pending", "{stderr}");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("pending: another process ran it while it waited; run the sweep again"),
        "{stderr}"
    );
    assert_eq!(
        fs::read_to_string(case.join("checkpoint.bin")).unwrap(),
        "another run's checkpoint"
    );
}
