//! A soak, outside the suite: a coupled run of a small column for a long simulated time, once
//! straight through while its resident memory is sampled, and once killed (SIGKILL) every few
//! seconds and resumed from its last checkpoint until it finishes. The memory must stay flat and
//! the killed run must write what the straight one wrote, byte for byte.
//!
//! `cargo test --release -p raceway --test soak -- --ignored --nocapture`;
//! `RACEWAY_SOAK_END` sets the simulated time (s, default 20), `RACEWAY_SOAK_KILL_AFTER` how many
//! wall seconds after each new checkpoint the run is killed (default 3).

use std::fs;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

mod common;

use common::{checkpointed_column, scratch, write_scenario};

fn env_f64(key: &str, default: f64) -> f64 {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Resident set size of a live process, KiB (Linux).
fn rss_kib(child: &Child) -> Option<u64> {
    let status = fs::read_to_string(format!("/proc/{}/status", child.id())).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(args)
        .args(["--threads", "1"])
        .spawn()
        .expect("start raceway")
}

#[test]
#[ignore = "a soak of many minutes; run it by name"]
fn memory_stays_flat_and_kills_resume_byte_for_byte() {
    let end = env_f64("RACEWAY_SOAK_END", 20.0);
    let kill_after = Duration::from_secs_f64(env_f64("RACEWAY_SOAK_KILL_AFTER", 3.0));
    // Checkpoints every 0.1 s of simulated time, a few seconds of wall time apart.
    let text = checkpointed_column()
        .replace("checkpoint_interval = 0.02", "checkpoint_interval = 0.1")
        .replace("snapshot_interval = 1e-2\n", "snapshot_interval = 1.0\n")
        .replace("end_time = 0.05", &format!("end_time = {end}"));
    let path = write_scenario("soak", &text);
    let p = path.to_str().unwrap();

    let whole = scratch("soak-whole");
    let started = Instant::now();
    let mut child = spawn(&["run", p, "--out", whole.to_str().unwrap(), "--quiet"]);
    let mut trace = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Some(kib) = rss_kib(&child) {
            trace.push((started.elapsed().as_secs_f64(), kib));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let wall = started.elapsed().as_secs_f64();
    assert!(child.wait().unwrap().success());
    assert!(
        trace.len() >= 8,
        "too short a run to judge: {} samples",
        trace.len()
    );
    // After the first tenth (allocation of the model and the first neighbour lists), the memory
    // must not grow: the last quarter's peak against the second tenth's.
    let n = trace.len();
    let early = trace[n / 10..n / 5].iter().map(|s| s.1).max().unwrap();
    let late = trace[3 * n / 4..].iter().map(|s| s.1).max().unwrap();
    let peak = trace.iter().map(|s| s.1).max().unwrap();
    println!(
        "straight run: {end} s simulated in {wall:.0} s; RSS {} samples, early {early} KiB, \
         late {late} KiB, peak {peak} KiB",
        trace.len()
    );
    assert!(
        (late as f64) <= 1.05 * early as f64 + 1024.0,
        "resident memory grew from {early} to {late} KiB"
    );

    let split = scratch("soak-split");
    let s = split.to_str().unwrap();
    let checkpoint = split.join("checkpoint.bin");
    let written = || fs::metadata(&checkpoint).and_then(|m| m.modified()).ok();
    let mut kills = 0;
    let mut child = spawn(&["run", p, "--out", s, "--quiet"]);
    loop {
        // Killed a while after a checkpoint newer than its start, so that every life moves on.
        let before = written();
        while written() == before && child.try_wait().unwrap().is_none() {
            std::thread::sleep(Duration::from_millis(50));
        }
        let since = Instant::now();
        while since.elapsed() < kill_after && child.try_wait().unwrap().is_none() {
            std::thread::sleep(Duration::from_millis(50));
        }
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "the killed run ended with {status}");
            break;
        }
        child.kill().unwrap();
        child.wait().unwrap();
        kills += 1;
        child = spawn(&["resume", s, "--quiet"]);
    }
    println!("killed and resumed {kills} times");
    assert!(kills >= 2, "too few kills to judge: {kills}");
    for file in ["series.csv", "tracks.csv", "snapshots/particles.pvd"] {
        assert!(
            fs::read(whole.join(file)).unwrap() == fs::read(split.join(file)).unwrap(),
            "{file} differs after {kills} kills"
        );
    }
}
