//! `raceway sweep` against the contract: bad sweep files, a tiny real study with a shared
//! preparation and its restart, and the Slurm scripts.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;

use common::study::{case_statuses, slot, slot_study, sweep_args};
use common::{is_sweep, raceway, root, scratch_dir as scratch};

/// Every bad sweep file exits 2 with one line naming the file and the key, and leaves no
/// output directory.
#[test]
fn bad_sweeps_exit_2_naming_the_key() {
    let dir = scratch("sweep-bad");
    fs::write(dir.join("broken.toml"), "[run\nend_time = 1\n").unwrap();
    let slot = slot();
    let cases = [
        (
            "unknown-axis-key",
            format!("base = '{slot}'\n[axes]\n\"gas.inlet.0.diamter\" = [0.006]\n"),
            "gas.inlet.0.diamter",
        ),
        (
            "empty-axis",
            format!("base = '{slot}'\n[axes]\n\"gas.inlet.0.blast_volume\" = []\n"),
            "gas.inlet.0.blast_volume",
        ),
        (
            "base-does-not-parse",
            "base = 'broken.toml'\n[axes]\n\"gas.inlet.0.blast_volume\" = [1.0]\n".to_owned(),
            "base",
        ),
        (
            "follower-of-no-axis",
            format!(
                "base = '{slot}'\n[axes]\n\"gas.inlet.0.blast_volume\" = [1e-3]\n\
                 [with.\"gas.inlet.0.ramp\"]\n\"gas.inlet.0.diameter\" = [0.006]\n"
            ),
            "[with.\"gas.inlet.0.ramp\"]",
        ),
        (
            "follower-of-another-length",
            format!(
                "base = '{slot}'\n[axes]\n\"gas.inlet.0.blast_volume\" = [1e-3, 2e-3]\n\
                 [with.\"gas.inlet.0.blast_volume\"]\n\"gas.inlet.0.diameter\" = [0.006]\n"
            ),
            "[with.\"gas.inlet.0.blast_volume\"] gas.inlet.0.diameter",
        ),
        (
            "follower-out-of-range",
            format!(
                "base = '{slot}'\n[axes]\n\"gas.inlet.0.blast_volume\" = [1e-3]\n\
                 [with.\"gas.inlet.0.blast_volume\"]\n\"gas.inlet.0.diameter\" = [-1.0]\n"
            ),
            "[with.\"gas.inlet.0.blast_volume\"] gas.inlet.0.diameter",
        ),
        (
            "unknown-top-level-key",
            format!("base = '{slot}'\naxis = 1\n[axes]\n\"gas.inlet.0.blast_volume\" = [1.0]\n"),
            "axis",
        ),
    ];
    for (name, text, key) in cases {
        let path = dir.join(format!("{name}.toml"));
        fs::write(&path, text).unwrap();
        let out_dir = dir.join(format!("out-{name}"));
        let out = raceway(&[
            "sweep",
            path.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(
            stderr.trim().lines().count(),
            1,
            "{name}: one line: {stderr}"
        );
        assert!(stderr.contains(path.to_str().unwrap()), "{name}: {stderr}");
        assert!(stderr.contains(&format!(" {key}: ")), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(!out_dir.exists(), "{name} left {}", out_dir.display());
    }
}

/// Two cases side by side from one shared preparation: the contract's table with two
/// completed rows, the page, each case's analysis; run again, both are skipped untouched.
#[test]
fn tiny_study_runs_shares_its_preparation_and_restarts() {
    let dir = scratch("sweep-slot");
    let sweep = dir.join("slot-study.toml");
    fs::write(&sweep, slot_study()).unwrap();
    let out_dir = dir.join("out");
    let args = sweep_args(&sweep, &out_dir, "2");
    let first = Instant::now();
    let out = raceway(&args);
    let first = first.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("preparation shared: the base runs once"),
        "{stderr}"
    );
    assert!(out_dir.join("prep/checkpoint.bin").is_file());

    let csv = fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    assert_two_completed_rows(&csv);
    assert!(out_dir.join("sweep.html").is_file());

    let cases: Vec<PathBuf> = ["blast_volume-0.003", "blast_volume-0.004"]
        .iter()
        .map(|c| out_dir.join("cases").join(c))
        .collect();
    let mut before = Vec::new();
    for c in &cases {
        assert!(c.join("analysis.json").is_file(), "{}", c.display());
        // From the prepared bed: the series begins at the blast start, not at 0.
        let series = fs::read_to_string(c.join("series.csv")).unwrap();
        let t0: f64 = series
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(t0 >= 0.005 - 1e-6, "{}: starts at {t0}", c.display());
        before.push((
            fs::read(c.join("summary.json")).unwrap(),
            fs::metadata(c.join("summary.json"))
                .unwrap()
                .modified()
                .unwrap(),
            fs::read(c.join("run.log")).unwrap(),
        ));
    }

    run_again_touches_nothing(&args, &cases, before, first);
    let csv_again = fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    assert_eq!(csv_again, csv);
    defaults_written_out_are_the_same_study(&sweep, &args, &cases[0]);

    a_new_window_or_format_is_analysed_anew(&sweep, &args, &cases);
    kept_runs_of_another_scenario_are_refused(&sweep, &args, &cases);
}

/// `sweep.csv` of the slot study: the contract's columns and two completed rows.
fn assert_two_completed_rows(csv: &str) {
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    for col in [
        "case",
        "gas.inlet.0.blast_volume",
        "status",
        "verdict",
        "long_term_share",
        "pressure_kinetic_correlation",
        "efficiency",
        "blast_energy",
        "depth_mean",
    ] {
        assert!(header.contains(&col), "no column {col}: {}", lines[0]);
    }
    assert_eq!(lines.len(), 3, "{csv}");
    let status = header.iter().position(|c| *c == "status").unwrap();
    for (row, volume) in lines[1..].iter().zip(["0.003", "0.004"]) {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[1], volume, "{row}");
        assert_eq!(cells[status], "completed", "{row}");
    }
}

/// What each case's files were after the first pass: the summary, its time, the log.
type Kept = (Vec<u8>, std::time::SystemTime, Vec<u8>);

/// The same sweep run again starts nothing, touches no case's files and takes less time than
/// the first pass (`first`).
fn run_again_touches_nothing(args: &[&str], cases: &[PathBuf], before: Vec<Kept>, first: Duration) {
    let again = Instant::now();
    let out = raceway(args);
    let again = again.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("started"), "nothing runs again: {stderr}");
    assert!(
        stderr.contains("no case of this call starts from it"),
        "{stderr}"
    );
    for (c, (summary, modified, log)) in cases.iter().zip(before) {
        assert_eq!(fs::read(c.join("summary.json")).unwrap(), summary);
        let now = fs::metadata(c.join("summary.json"))
            .unwrap()
            .modified()
            .unwrap();
        assert_eq!(now, modified, "{}", c.display());
        assert_eq!(fs::read(c.join("run.log")).unwrap(), log, "{}", c.display());
    }
    assert!(
        again < first,
        "the second pass took {again:?}, the first {first:?}"
    );
}

/// A new analysis window runs nothing again but analyses every case anew, on disk too; so
/// does an `analysis.json` of an earlier format.
fn a_new_window_or_format_is_analysed_anew(sweep: &Path, args: &[&str], cases: &[PathBuf]) {
    fs::write(sweep, slot_study().replace("from = 0.01", "from = 0.015")).unwrap();
    let out = raceway(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("started"), "nothing runs again: {stderr}");
    assert!(
        stderr.contains("no case of this call starts from it"),
        "{stderr}"
    );
    for c in cases {
        let a: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(c.join("analysis.json")).unwrap()).unwrap();
        let from = a["window"][0].as_f64().unwrap();
        assert!(
            (from - 0.015).abs() < 1e-12,
            "{}: window from {from}",
            c.display()
        );
    }

    // An analysis.json of an earlier format (without the field `format`) is written anew.
    let path = cases[0].join("analysis.json");
    let mut old: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    let format = old["format"].clone();
    assert!(format.as_u64().is_some(), "{old}");
    old.as_object_mut().unwrap().remove("format");
    fs::write(&path, old.to_string()).unwrap();
    let out = raceway(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let new: serde_json::Value = serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(new["format"], format);
}

/// The study with its defaults written out (the step at t_c/50 of its particles, the blast
/// temperature, the discharge's start, the fed particles' diameter) asks for the same runs, so
/// nothing runs again; a step a tenth smaller is another study, refused naming `run.dt`.
fn defaults_written_out_are_the_same_study(sweep: &Path, args: &[&str], case: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(case.join("summary.json")).unwrap()).unwrap();
    assert!(summary["scenario"]["run"]["dt"].is_null(), "{summary}");
    let dt = summary["derived"]["dt"].as_f64().unwrap();
    let written = |dt: f64| {
        let set = format!(
            "\"run.dt\" = {dt:?}\n\"gas.inlet.0.temperature\" = 293.15\n\
             \"discharge.0.start\" = 0.0\n\"feed.0.diameter\" = 0.006\n[axes]"
        );
        slot_study().replace("[axes]", &set)
    };
    fs::write(sweep, written(dt)).unwrap();
    let out = raceway(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("started"), "nothing runs again: {stderr}");
    assert!(
        stderr.contains("no case of this call starts from it"),
        "{stderr}"
    );
    fs::write(sweep, written(0.9 * dt)).unwrap();
    let out = raceway(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("run.dt: "), "{stderr}");
    assert!(!stderr.contains("started"), "nothing runs: {stderr}");
    fs::write(sweep, slot_study()).unwrap();
}

/// A kept case of another scenario than the study now asks for stops the sweep before anything
/// runs, exit 2, naming the sweep file, the key, the directory and both values; read from its
/// summary, or from its checkpoint when the summary has no scenario. An output key is not
/// held against the preparation, which makes only the bed.
fn kept_runs_of_another_scenario_are_refused(sweep: &Path, args: &[&str], cases: &[PathBuf]) {
    let summary = cases[0].join("summary.json");
    let mut s: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&summary).unwrap()).unwrap();
    s.as_object_mut().unwrap().remove("scenario");
    fs::write(&summary, s.to_string()).unwrap();
    fs::remove_file(cases[1].join("checkpoint.bin")).unwrap();
    let out = raceway(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "each source reads as the same scenario: {stderr}"
    );
    assert!(
        !stderr.contains("warning") && !stderr.contains("started"),
        "{stderr}"
    );

    let before: Vec<Vec<u8>> = cases
        .iter()
        .map(|c| fs::read(c.join("summary.json")).unwrap())
        .collect();
    let changed = slot_study().replace(
        "\"output.series_interval\" = 2e-4",
        "\"output.series_interval\" = 4e-4",
    );
    // Then with a later end: the first case would be resumed from its checkpoint, the second,
    // without one, run afresh (`run --force` clears what it left), so only the first is kept.
    let later = changed.replace("= 0.03\n", "= 0.035\n");
    let kept = ["blast_volume-0.003", "blast_volume-0.004"];
    for (text, kept) in [(changed, &kept[..]), (later, &kept[..1])] {
        fs::write(sweep, text).unwrap();
        let out = raceway(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(lines.len(), kept.len(), "{kept:?}: {stderr}");
        for (line, dir) in lines.iter().zip(kept) {
            assert!(line.contains(sweep.to_str().unwrap()), "{line}");
            assert!(line.contains(&format!("{dir} was run with")), "{line}");
            assert!(
                line.contains("output.series_interval = 0.0002, where this study asks for 0.0004"),
                "{line}"
            );
        }
        assert!(!stderr.contains("started"), "nothing runs: {stderr}");
    }
    for (c, summary) in cases.iter().zip(before) {
        assert_eq!(fs::read(c.join("summary.json")).unwrap(), summary);
    }

    // A case of the same scenario run from a bed settled under another friction: its own
    // scenario matches, the bed's does not.
    fs::write(sweep, slot_study()).unwrap();
    let study = cases[0].parent().unwrap().parent().unwrap();
    let bed = study.join("other-bed");
    let common = [
        "--set",
        "output.series_interval=2e-4",
        "--set",
        "output.efficiency_window=[0.01, 0.03]",
    ];
    let slot = slot();
    let mut run = vec!["run", &slot, "--out", bed.to_str().unwrap(), "--quiet"];
    run.extend(common);
    run.extend(["--set", "run.end_time=0.005"]);
    run.extend(["--set", "contact.particle.friction=0.5"]);
    assert!(raceway(&run).status.success());
    fs::remove_dir_all(&cases[0]).unwrap();
    let from = format!(
        "particles.from_checkpoint='{}'",
        bed.join("checkpoint.bin").display()
    );
    let mut run = vec!["run", &slot, "--out", cases[0].to_str().unwrap(), "--quiet"];
    run.extend(common);
    run.extend([
        "--set",
        "run.end_time=0.03",
        "--set",
        "gas.inlet.0.blast_volume=3.0e-3",
    ]);
    run.extend(["--set", &from]);
    assert!(raceway(&run).status.success());
    let out = raceway(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].contains("blast_volume-0.003 began from the bed")
            && lines[0].contains("contact.particle.friction = 0.5, where this study asks for 0.3"),
        "{}",
        lines[0]
    );
}

/// A case run on to a later end resumes from its checkpoint, and says so with the checkpoint's
/// time, not with a series row written after it (as a run killed before its next checkpoint
/// leaves); the series is cut back to the checkpoint and runs on in order.
#[test]
fn a_resumed_case_names_its_checkpoint_time() {
    let dir = scratch("sweep-resume");
    let sweep = dir.join("slot-study.toml");
    let one = slot_study().replace("[3.0e-3, 4.0e-3]", "[3.0e-3]");
    fs::write(&sweep, &one).unwrap();
    let out_dir = dir.join("out");
    let args = sweep_args(&sweep, &out_dir, "1");
    let out = raceway(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let case = out_dir.join("cases/blast_volume-0.003");
    let series = case.join("series.csv");
    let text = fs::read_to_string(&series).unwrap();
    let last = text.lines().last().unwrap().to_owned();
    let (t, rest) = last.split_once(',').unwrap();
    // The run ends within a step of its end time.
    assert!((t.parse::<f64>().unwrap() - 0.03).abs() < 1e-5, "{last}");
    fs::write(&series, format!("{text}0.0312,{rest}\n")).unwrap();

    fs::write(&sweep, one.replace("= 0.03\n", "= 0.034\n")).unwrap();
    let out = raceway(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("started blast_volume-0.003: resume from t = 0.0300 s"),
        "{stderr}"
    );
    let times: Vec<f64> = fs::read_to_string(&series)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    assert!((times.last().unwrap() - 0.034).abs() < 1e-5, "{times:?}");
}

/// `--emit slurm` writes the job array (one task per case) and the preparation's job, and runs
/// nothing.
#[test]
fn emit_slurm_writes_scripts_only() {
    let dir = scratch("sweep-slurm");
    let sweep = dir.join("slot-study.toml");
    fs::write(&sweep, slot_study()).unwrap();
    let out_dir = dir.join("out dir");
    let out = raceway(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--emit",
        "slurm",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("sbatch --dependency=afterok:$jid"),
        "{stdout}"
    );
    let script = fs::read_to_string(out_dir.join("sweep.slurm")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1\n"), "{script}");
    assert!(script.contains("#SBATCH --cpus-per-task="), "{script}");
    assert!(script.contains("--cutoff 200"), "{script}");
    assert!(out_dir.join("prep.slurm").is_file());
    assert!(!out_dir.join("cases").exists());
    assert!(!out_dir.join("prep").exists());
    // Resumes go on from another build's checkpoints only when asked.
    let resume = "resume \"$dir\" --end-time \"$end\" --threads";
    assert!(script.contains(resume), "{script}");
    let other_dir = dir.join("other");
    emit_slurm_with(&sweep, &other_dir, &["--other-build"]);
    for s in ["sweep.slurm", "prep.slurm"] {
        let text = fs::read_to_string(other_dir.join(s)).unwrap();
        assert!(
            text.contains("--end-time \"$end\" --other-build --threads"),
            "{s}: {text}"
        );
    }
    // Both scripts are valid bash, quoting included (the directory has a space).
    for s in ["sweep.slurm", "prep.slurm"] {
        if let Ok(check) = Command::new("bash").arg("-n").arg(out_dir.join(s)).output() {
            assert!(
                check.status.success(),
                "{s}: {}",
                String::from_utf8_lossy(&check.stderr)
            );
        }
    }
}

/// `raceway sweep SWEEP --out OUT --emit slurm`, which must succeed: its standard output.
fn emit_slurm(sweep: &Path, out_dir: &Path) -> String {
    emit_slurm_with(sweep, out_dir, &[])
}

/// [`emit_slurm`] with more options after it.
fn emit_slurm_with(sweep: &Path, out_dir: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--emit",
        "slurm",
    ];
    args.extend_from_slice(extra);
    let out = raceway(&args);
    assert!(
        out.status.success(),
        "{}: {}",
        sweep.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `[with."AXIS"]`: a follower takes its k-th value with the axis's k-th in every case, and a
/// follower that changes the bed stops the shared preparation as an axis would.
#[test]
fn followers_move_with_their_axis() {
    let dir = scratch("sweep-with");
    let emit = |name: &str, follower: &str, values: &str| {
        let sweep = dir.join(format!("{name}.toml"));
        let text = slot_study().replace(
            "[analysis]",
            &format!("[with.\"gas.inlet.0.blast_volume\"]\n\"{follower}\" = {values}\n[analysis]"),
        );
        fs::write(&sweep, text).unwrap();
        let out_dir = dir.join(name);
        let stdout = emit_slurm(&sweep, &out_dir);
        let script = fs::read_to_string(out_dir.join("sweep.slurm")).unwrap();
        (stdout, script, out_dir)
    };
    let (stdout, script, out_dir) = emit("diameter", "gas.inlet.0.diameter", "[0.006, 0.008]");
    assert!(script.contains("#SBATCH --array=0-1\n"), "{script}");
    for pair in [
        "gas.inlet.0.blast_volume=0.003 --set gas.inlet.0.diameter=0.006",
        "gas.inlet.0.blast_volume=0.004 --set gas.inlet.0.diameter=0.008",
    ] {
        assert!(script.contains(pair), "{pair} in {script}");
    }
    assert!(out_dir.join("prep.slurm").is_file(), "{stdout}");
    let (stdout, _, out_dir) = emit("friction", "contact.particle.friction", "[0.3, 0.2]");
    assert!(
        stdout.contains("the follower `contact.particle.friction` may change the bed"),
        "{stdout}"
    );
    assert!(stdout.contains("each case runs from t = 0\n"), "{stdout}");
    assert!(!out_dir.join("prep.slurm").exists());
    // With a bed named for every case, the cases begin from it.
    let sweep = dir.join("bed.toml");
    let bed = dir.join("bed/checkpoint.bin");
    let text = slot_study()
        .replace(
            "[axes]",
            &format!(
                "\"particles.from_checkpoint\" = '{}'\n[axes]",
                bed.display()
            ),
        )
        .replace(
            "[analysis]",
            "[with.\"gas.inlet.0.blast_volume\"]\n\"run.seed\" = [1, 2]\n[analysis]",
        );
    fs::write(&sweep, text).unwrap();
    let stdout = emit_slurm(&sweep, &dir.join("bed"));
    let words = format!("each case runs from the bed it names, {}\n", bed.display());
    assert!(stdout.contains(&words), "{stdout}");
}

/// Every shipped sweep file validates (its cases against their base).
#[test]
fn shipped_sweeps_validate() {
    let dir = scratch("sweep-shipped");
    let mut n = 0;
    for entry in fs::read_dir(root().join("examples")).unwrap() {
        let path = entry.unwrap().path();
        let text = fs::read_to_string(&path).unwrap_or_default();
        if path.extension().is_some_and(|e| e == "toml") && is_sweep(&text) {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            let out_dir = dir.join(stem);
            emit_slurm(&path, &out_dir);
            assert!(out_dir.join("sweep.slurm").is_file());
            n += 1;
        }
    }
    assert!(n >= 2, "the lab and furnace studies");
}

/// `--only` runs the cases it names and leaves the others as they are; a pattern that names no
/// case is refused before anything runs; the full sweep afterwards keeps what `--only` ran.
#[test]
fn only_runs_the_selected_cases_and_keeps_the_rest() {
    let dir = scratch("sweep-only");
    let sweep = dir.join("slot-study.toml");
    fs::write(&sweep, slot_study()).unwrap();
    let out_dir = dir.join("out");
    let args = sweep_args(&sweep, &out_dir, "1");

    let out = raceway(&[&args[..], &["--only", "0.0005"]].concat());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--only 0.0005: no case's name contains it; the cases: blast_volume-0.003, blast_volume-0.004"),
        "{stderr}"
    );
    assert!(!out_dir.exists(), "nothing written");

    for (only, says) in [
        (
            "0.004",
            "these patterns select tasks 1: sbatch --array=1 ...",
        ),
        ("0.0005", "--only 0.0005: no case's name contains it"),
    ] {
        let out = raceway(&[&args[..], &["--only", only, "--emit", "slurm"]].concat());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(says), "{stderr}");
        assert!(!out_dir.exists(), "nothing written");
    }

    let out = raceway(&[&args[..], &["--only", "0.004"]].concat());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("not selected by --only, left as they are: blast_volume-0.003"),
        "{stderr}"
    );
    let statuses = || -> Vec<String> {
        let rows = case_statuses(&out_dir).unwrap();
        rows.into_iter().map(|(_, status)| status).collect()
    };
    assert_eq!(statuses(), ["pending", "completed"]);
    assert!(!out_dir.join("cases/blast_volume-0.003/series.csv").exists());

    let out = raceway(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("blast_volume-0.004: done before"),
        "{stderr}"
    );
    assert!(stderr.contains("started blast_volume-0.003"), "{stderr}");
    assert_eq!(statuses(), ["completed", "completed"]);
}
