//! The sweep tests' study: the golden tuyere slot at two blast volumes, and reading its table.

use super::root;
use std::fs;
use std::path::Path;

/// The golden tuyere slot: 900 particles, its blast starting at 0.005 s.
pub fn slot() -> String {
    let p = root().join("tests/scenarios/golden/tuyere-slot.toml");
    fs::canonicalize(p).unwrap().to_string_lossy().into_owned()
}

/// A study of the slot at two blast volumes, 25 ms of blast each: the analysis window of
/// 20 ms at 0.2 ms rows holds 100 samples and three periods of the 200 Hz cutoff.
pub fn slot_study() -> String {
    format!(
        r#"base = '{}'
name = "slot-study"
[set]
"run.end_time" = 0.03
"output.series_interval" = 2e-4
"output.efficiency_window" = [0.01, 0.03]
[axes]
"gas.inlet.0.blast_volume" = [3.0e-3, 4.0e-3]
[analysis]
cutoff = 200
from = 0.01
"#,
        slot()
    )
}

/// `raceway sweep SWEEP --out OUT --jobs JOBS`.
pub fn sweep_args<'a>(sweep: &'a Path, out: &'a Path, jobs: &'a str) -> [&'a str; 6] {
    let (sweep, out) = (sweep.to_str().unwrap(), out.to_str().unwrap());
    ["sweep", sweep, "--out", out, "--jobs", jobs]
}

/// `sweep.csv`'s rows as (case, status), once the table is written.
pub fn case_statuses(out_dir: &Path) -> Option<Vec<(String, String)>> {
    let csv = fs::read_to_string(out_dir.join("sweep.csv")).ok()?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let col = header.iter().position(|c| *c == "status")?;
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            Some((cells.first()?.to_string(), cells.get(col)?.to_string()))
        })
        .collect()
}
