//! Golden runs: two short scenarios whose outputs are pinned by hash, so that a change meant to
//! keep results (a refactor, a faster loop) is shown to keep them bit for bit, on 1 and on 2
//! threads.
//!
//! `tests/scenarios/golden/settle-box.toml` is the DEM alone (a pour in a closed box, unequal
//! spheres, wall laws of their own); `tuyere-slot.toml` is the coupled path (void fraction, drag,
//! SOLA with two gas steps per exchange, a tuyere, a discharge and a feed, raceway detection,
//! eq. 17's window). The hashes are of this binary's own output on x86-64 in release mode; a
//! change that is meant to alter results re-pins them (the failure prints the new values) and
//! says so in its commit, with the closed-form tests showing the physics unchanged.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// FNV-1a, 64 bit (Fowler, Noll, Vo): enough to tell two outputs apart, no dependency.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The hashes of a run's series, tracks and final particle snapshot.
fn hashes(dir: &Path) -> [u64; 3] {
    let read = |p: PathBuf| fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let snaps = dir.join("snapshots");
    let mut vtp: Vec<PathBuf> = fs::read_dir(&snaps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vtp"))
        .collect();
    vtp.sort();
    [
        fnv1a(&read(dir.join("series.csv")), FNV_OFFSET),
        fnv1a(&read(dir.join("tracks.csv")), FNV_OFFSET),
        fnv1a(&read(vtp.pop().expect("a final snapshot")), FNV_OFFSET),
    ]
}

fn golden(name: &str, threads: &str) -> [u64; 3] {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scenario = root.join(format!("tests/scenarios/golden/{name}.toml"));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("golden-{name}-{threads}"));
    let _ = fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--quiet",
            "--threads",
            threads,
        ])
        .args(["--out", out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(status.success(), "{name} on {threads} threads: {status}");
    hashes(&out)
}

fn check(name: &str, pinned: [u64; 3]) {
    for threads in ["1", "2"] {
        let got = golden(name, threads);
        assert_eq!(
            got, pinned,
            "{name} on {threads} threads: series, tracks, final snapshot hash to \
             {got:x?}, pinned {pinned:x?}"
        );
    }
}

#[test]
fn settle_box_is_unchanged() {
    check(
        "settle-box",
        [0x314b8232c8a96747, 0xc3341af77de93be4, 0xa95ea31dfe6acc5b],
    );
}

#[test]
fn tuyere_slot_is_unchanged() {
    check(
        "tuyere-slot",
        [0xe1406949127fa571, 0x1795bca8fbb8b01b, 0x763dc98c934baf7a],
    );
}
