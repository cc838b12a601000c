//! Every shipped scenario with a blast runs a few milliseconds of it without diverging.
//!
//! As shipped, the blast starts after the fill and settling (0.6 s of a 60,000-particle bed, many
//! minutes), so here it starts 0.5 ms after the particles are placed and ramps up over 0.5 ms,
//! and a fill of more than [`MAX_FILL`] particles is cut to that many (minutes of CI otherwise):
//! the geometry, grid, tuyere, sources and sinks of each file meet 3.5 ms of full blast (more
//! than 150 DEM steps at the furnace scenarios' 2.35e-5 s).

use std::path::PathBuf;

mod common;

use common::{raceway, read_summary, root, scratch};

/// The most particles a fill keeps here.
const MAX_FILL: u64 = 3000;

/// The count of the scenario's first fill, if it has one.
fn fill_count(text: &str) -> Option<u64> {
    let fill = text.split("[[particles.fill]]").nth(1)?;
    let line = fill.lines().find(|l| l.trim_start().starts_with("count"))?;
    line.split('=')
        .nth(1)?
        .split('#')
        .next()?
        .trim()
        .parse()
        .ok()
}

/// The shipped scenarios (not the sweeps) that blow.
fn blown() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(root().join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            text.contains("[[gas.inlet]]") && !common::is_sweep(&text)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn each_shipped_blast_runs_without_diverging() {
    let scenarios = blown();
    assert!(scenarios.len() >= 5, "{scenarios:?}");
    for path in scenarios {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let out = scratch(&format!("shipped-{name}"));
        let text = std::fs::read_to_string(&path).unwrap();
        let mut args: Vec<String> = ["run", path.to_str().unwrap(), "--out"]
            .into_iter()
            .map(String::from)
            .collect();
        args.push(out.to_str().unwrap().into());
        args.push("--quiet".into());
        // A scheduled blast gets the same start and ramp as a schedule of its own.
        let blast: &[&str] = if text.contains("schedule = [") {
            &["gas.inlet.0.schedule=[[0.0005, 0.0], [0.001, 3e-3]]"]
        } else {
            &["gas.inlet.0.start=0.0005", "gas.inlet.0.ramp=0.0005"]
        };
        for set in blast.iter().chain(&["run.end_time=0.0045"]) {
            args.extend(["--set".into(), set.to_string()]);
        }
        if fill_count(&text).is_some_and(|n| n > MAX_FILL) {
            args.extend(["--set".into(), format!("particles.fill.0.count={MAX_FILL}")]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = raceway(&args);
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let summary = read_summary(&out);
        assert_eq!(summary["status"], "completed", "{name}");
        assert!(
            summary["steps"].as_u64().unwrap() > 150,
            "{name}: {summary}"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
