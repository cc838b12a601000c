//! Stopping and continuing: resume row for row, bad checkpoints refused, a prepared bed reused,
//! and a signal (Ctrl-C, a scheduler's SIGTERM) that stops a run with a checkpoint.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

use common::{
    checkpointed_column, raceway, read_series, read_summary, resume_to, scratch, write_scenario,
};

/// A run stopped half-way and resumed writes the same files, row for row and byte for byte, as
/// one never stopped; rows written after the checkpoint (a crash) are dropped on resume. Two gas
/// steps per exchange, so that the exchange interval's state is carried too.
#[test]
fn resume_continues_row_for_row() {
    let text =
        checkpointed_column().replace("cells = [5, 5, 20]", "cells = [5, 5, 20]\nsubsteps = 2");
    let path = write_scenario("resume", &text);
    let whole = scratch("resume-whole");
    let split = scratch("resume-split");
    let p = path.to_str().unwrap();
    assert!(
        raceway(&["run", p, "--out", whole.to_str().unwrap(), "--quiet"])
            .status
            .success()
    );
    let first = raceway(&[
        "run",
        p,
        "--out",
        split.to_str().unwrap(),
        "--quiet",
        "--set",
        "run.end_time=0.025",
    ]);
    assert!(first.status.success());
    assert!(split.join("checkpoint.bin").is_file());
    // As if the run had gone on writing after its last checkpoint and then crashed.
    let mut series = fs::read_to_string(split.join("series.csv")).unwrap();
    series.push_str("0.026,1,2,3\n");
    fs::write(split.join("series.csv"), series).unwrap();
    resume_to(&split, "0.05");
    for file in [
        "series.csv",
        "tracks.csv",
        "snapshots/particles.pvd",
        "snapshots/gas.pvd",
        "snapshots/particles_000005.vtp",
        "snapshots/gas_000005.vtr",
    ] {
        assert!(
            fs::read(whole.join(file)).unwrap() == fs::read(split.join(file)).unwrap(),
            "{file} differs after resume"
        );
    }
    let summary = read_summary(&split);
    assert_eq!(summary["status"], "completed");
}

/// A missing, foreign, other-format, older or other-build checkpoint is bad input: exit 2, one
/// line saying which.
#[test]
fn resume_rejects_bad_checkpoints() {
    let path = write_scenario("resume-bad", &checkpointed_column());
    let dir = scratch("resume-bad-run");
    let d = dir.to_str().unwrap();
    let expect = |what: &str| {
        let out = raceway(&["resume", d, "--quiet"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(what), "expected {what:?} in {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    };
    fs::create_dir_all(&dir).unwrap();
    expect("checkpoint.bin");
    assert!(
        raceway(&["run", path.to_str().unwrap(), "--out", d, "--quiet"])
            .status
            .success()
    );
    let good = fs::read(dir.join("checkpoint.bin")).unwrap();
    expect("not after the checkpoint");
    fs::write(dir.join("checkpoint.bin"), b"not a checkpoint at all").unwrap();
    expect("not a raceway checkpoint");
    let mut other_format = good.clone();
    other_format[8] = other_format[8].wrapping_add(1);
    fs::write(dir.join("checkpoint.bin"), &other_format).unwrap();
    expect("checkpoint format");
    // An older format is named as such, with the way out.
    let mut older = good.clone();
    older[8..12].copy_from_slice(&10u32.to_le_bytes());
    fs::write(dir.join("checkpoint.bin"), &older).unwrap();
    expect("written by an older raceway");
    // After the magic and format, the header holds the writer's build (length, then text).
    let len = u16::from_le_bytes([good[12], good[13]]) as usize;
    let build = String::from_utf8(good[14..14 + len].to_vec()).unwrap();
    assert!(build.starts_with(env!("CARGO_PKG_VERSION")), "{build}");
    let mut other = good.clone();
    other[14 + len - 1] = if good[14 + len - 1] == b'0' {
        b'1'
    } else {
        b'0'
    };
    fs::write(dir.join("checkpoint.bin"), &other).unwrap();
    expect("--other-build");
    // Asked for, another build's checkpoint is read (and this one is already at its end).
    let out = raceway(&["resume", d, "--quiet", "--other-build"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("not after the checkpoint"), "{err}");
    // One byte flipped near the end, or in the particle data, fails the checksum.
    for at in [good.len() - 3, good.len() / 2] {
        let mut flipped = good.clone();
        flipped[at] ^= 0x10;
        fs::write(dir.join("checkpoint.bin"), &flipped).unwrap();
        expect("checksum does not match");
    }
    let mut appended = good.clone();
    appended.extend_from_slice(&[0u8; 1000]);
    fs::write(dir.join("checkpoint.bin"), &appended).unwrap();
    expect("cut short or added to");
    let mut truncated = good.clone();
    truncated.truncate(truncated.len() / 2);
    fs::write(dir.join("checkpoint.bin"), &truncated).unwrap();
    expect("cut short or added to");
    fs::write(dir.join("checkpoint.bin"), &good).unwrap();
    for t in ["nan", "inf"] {
        let out = raceway(&["resume", d, "--quiet", "--end-time", t]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--end-time {t}: {err}");
        assert!(err.contains("--end-time"), "{err}");
    }
}

/// Settles the column with its gas off for 0.02 s in the scratch directory `name`; returns the
/// run's directory (its `checkpoint.bin` is the prepared bed).
fn prepare_bed(name: &str) -> PathBuf {
    let bed_text = checkpointed_column()
        .replace("velocity = 1.5\n", "velocity = 0.0\n")
        .replace("end_time = 0.05", "end_time = 0.02");
    let bed = write_scenario(name, &bed_text);
    let bed_out = scratch(&format!("{name}-run"));
    assert!(raceway(&[
        "run",
        bed.to_str().unwrap(),
        "--out",
        bed_out.to_str().unwrap(),
        "--quiet"
    ])
    .status
    .success());
    bed_out
}

/// A scenario may take all its particles from a prepared bed, with no fill of its own; a
/// tracked particle that the bed does not hold is bad input naming the key.
#[test]
fn a_prepared_bed_alone_is_enough() {
    let ck = prepare_bed("alone-bed").join("checkpoint.bin");
    let fill = "[[particles.fill]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.05, 0.05, 0.03]\ncount = 600\n";
    assert!(checkpointed_column().contains(fill));
    let alone = checkpointed_column().replace(fill, "").replace(
        "density = 2500.0\n",
        &format!(
            "density = 2500.0\nfrom_checkpoint = {:?}\n",
            ck.display().to_string()
        ),
    );
    let alone = write_scenario("prepared-alone", &alone);
    let check = |sets: &[&str]| {
        let mut args = vec!["check", alone.to_str().unwrap()];
        sets.iter().for_each(|s| args.extend(["--set", s]));
        raceway(&args)
    };
    let ok = check(&[]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let absent = check(&["output.track=[5, 600]"]);
    let err = String::from_utf8_lossy(&absent.stderr);
    assert_eq!(absent.status.code(), Some(2), "{err}");
    assert!(
        err.contains("output.track.1: there is no particle 600 in the prepared bed"),
        "{err}"
    );
}

/// A run can start from another run's checkpoint (a prepared bed): the particles, their springs
/// and the clock carry over, and the new scenario brings its own gas.
#[test]
fn prepared_bed_is_reused() {
    let bed_out = prepare_bed("prepared-bed");
    let ck = bed_out.join("checkpoint.bin");
    let blown = write_scenario("prepared-blown", &checkpointed_column());
    let out = scratch("prepared-blown-run");
    let set = format!("particles.from_checkpoint={}", ck.display());
    // A Δt other than the bed's (t_c/50 ≈ 2.6e-6 s), so that the bed's steps and this run's
    // differ in length.
    let blow = |out: &Path, end: &str| {
        let run = raceway(&[
            "run",
            blown.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--set",
            &set,
            "--set",
            "run.dt=2e-6",
            "--set",
            end,
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    };
    blow(&out, "run.end_time=0.05");
    let (header, bed_rows) = read_series(&bed_out.join("series.csv"));
    let (_, rows) = read_series(&out.join("series.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (last, first) = (bed_rows.last().unwrap(), &rows[0]);
    // The new run starts where the bed stopped: same time, particles and stored spring energy.
    for name in ["time", "particles", "elastic_energy", "kinetic_energy"] {
        assert_eq!(last[col(name)], first[col(name)], "{name}");
    }
    assert!(first[col("elastic_energy")] > 0.0, "the bed is in contact");
    assert!(rows.last().unwrap()[col("time")] > 0.049);
    // The summary counts this run's own steps: 0.03 s at 2e-6 s, not the bed's as well.
    let summary = read_summary(&out);
    assert_eq!(summary["steps"], 15_000);
    let gas = &summary["gas"];
    let per_gas_step = gas["dem_steps_per_gas_step"].as_f64().unwrap();
    let gas_steps = gas["gas_steps"].as_f64().unwrap();
    assert!((per_gas_step * gas_steps - 15_000.0).abs() < 1e-6, "{gas}");
    let bed_summary = read_summary(&bed_out);
    let builds = summary["neighbour_builds"].as_u64().unwrap();
    assert!(builds > 0 && builds < 15_000, "{builds}");
    assert!(bed_summary["neighbour_builds"].as_u64().unwrap() > 0);
    // Stopped and resumed, it ends on the same step as uninterrupted, and writes the same rows.
    let split = scratch("prepared-blown-split");
    blow(&split, "run.end_time=0.035");
    resume_to(&split, "0.05");
    assert!(
        fs::read(out.join("series.csv")).unwrap() == fs::read(split.join("series.csv")).unwrap(),
        "series.csv differs after resume"
    );
    // A checkpoint that is not there is bad input naming the key.
    let missing = raceway(&[
        "check",
        blown.to_str().unwrap(),
        "--set",
        "particles.from_checkpoint=no/such/checkpoint.bin",
    ]);
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(2));
    assert!(err.contains("particles.from_checkpoint"), "{err}");
}

/// Ctrl-C (SIGINT) and a scheduler's first word (SIGTERM) stop a run at the next step: exit 130,
/// one line saying when, a checkpoint and a summary marked interrupted. Resumed, the run writes
/// what a run never stopped writes, byte for byte.
#[test]
fn a_signal_stops_the_run_with_a_checkpoint_that_resumes() {
    let path = write_scenario("signal", &checkpointed_column());
    let p = path.to_str().unwrap();
    for signal in ["INT", "TERM"] {
        let split = scratch(&format!("signal-{signal}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_raceway"))
            .args(["run", p, "--out", split.to_str().unwrap(), "--quiet"])
            .args(["--threads", "1", "--set", "run.end_time=100"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Past the blast's start (10 ms) and the first schedule checkpoint (20 ms), so that the
        // checkpoint resumed from is the one the signal wrote.
        let rows = || fs::read_to_string(split.join("series.csv")).map_or(0, |s| s.lines().count());
        let started = std::time::Instant::now();
        while rows() < 25 && started.elapsed().as_secs() < 120 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let sent = Command::new("kill")
            .args(["-s", signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let (status, stderr) = common::finish_within(
            &mut child,
            std::time::Duration::from_secs(60),
            &format!("SIG{signal}: the run went on for a minute"),
        );
        assert_eq!(status.code(), Some(130), "SIG{signal}: {stderr}");
        assert!(stderr.contains("interrupted at t = "), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        let summary = read_summary(&split);
        assert_eq!(summary["status"], "interrupted");
        let stopped = summary["end_time"].as_f64().unwrap();
        assert!(stopped > 0.02 && stopped < 100.0, "stopped at {stopped}");

        // Two series rows later, on the series' own 1 ms grid.
        let end = format!("{:.3}", (stopped * 1e3).floor() * 1e-3 + 2e-3);
        let whole = scratch(&format!("signal-{signal}-whole"));
        let set_end = format!("run.end_time={end}");
        let full = raceway(&[
            "run",
            p,
            "--out",
            whole.to_str().unwrap(),
            "--quiet",
            "--set",
            &set_end,
        ]);
        assert!(
            full.status.success(),
            "{}",
            String::from_utf8_lossy(&full.stderr)
        );
        resume_to(&split, &end);
        for file in ["series.csv", "tracks.csv", "snapshots/particles.pvd"] {
            assert!(
                fs::read(whole.join(file)).unwrap() == fs::read(split.join(file)).unwrap(),
                "SIG{signal}: {file} differs after resume"
            );
        }
        assert_eq!(read_summary(&split)["status"], "completed");
    }
}

/// A finished run in the output directory is replaced (a rerun after an edit); one that stopped
/// short, which `resume` could continue, is refused with exit 2 and left as it was, unless
/// `--force`.
#[test]
fn a_finished_run_is_replaced_and_an_unfinished_one_kept() {
    let path = write_scenario("replace", &checkpointed_column());
    let dir = scratch("replace-run");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            path.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ];
        args.extend_from_slice(&["--quiet", "--set", "run.end_time=0.021"]);
        args.extend_from_slice(extra);
        raceway(&args)
    };
    assert!(run(&[]).status.success());
    fs::write(dir.join("plots"), "stale").unwrap();
    let again = run(&[]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert!(
        !dir.join("plots").exists(),
        "an earlier run's files are removed"
    );

    // Stopped short: a summary that says so, or none at all (killed).
    let summary = fs::read_to_string(dir.join("summary.json")).unwrap();
    let stopped = summary.replace("\"completed\"", "\"interrupted\"");
    assert_ne!(stopped, summary);
    for state in [Some(stopped.as_str()), None] {
        match state {
            Some(text) => fs::write(dir.join("summary.json"), text).unwrap(),
            None => fs::remove_file(dir.join("summary.json")).unwrap(),
        }
        let series = fs::read(dir.join("series.csv")).unwrap();
        let refused = run(&[]);
        let err = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{err}");
        assert!(
            err.contains("did not finish") && err.contains("raceway resume"),
            "{err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert_eq!(
            fs::read(dir.join("series.csv")).unwrap(),
            series,
            "left as it was"
        );
    }
    assert!(run(&["--force"]).status.success());
    assert_eq!(read_summary(&dir)["status"], "completed");
}
