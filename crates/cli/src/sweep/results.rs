//! What is on disk: where a run directory stands (to skip, resume or start it), each case's
//! analysis, and the study's collected results.

use super::plan::Plan;
use analysis::study::{Case, CaseResult};
use analysis::{analyze, write_outputs, Analysis, Options, Thresholds};
use std::path::Path;

/// Where a run directory stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// `summary.json` says completed, at or beyond the end time asked for.
    Done,
    /// A checkpoint to continue from.
    Resume,
    /// Nothing usable: start afresh.
    Fresh,
}

/// Where the run in `dir` stands against the end time `end_time`. A completed run that stopped
/// short of it (the study's end time was raised) is resumed from its final checkpoint.
pub fn state(dir: &Path, end_time: f64) -> State {
    let summary = read_json(&dir.join("summary.json"));
    let status = summary.as_ref().and_then(|s| s["status"].as_str());
    let reached = summary.as_ref().is_some_and(|s| {
        let (t, dt) = (s["end_time"].as_f64(), s["dt"].as_f64().unwrap_or(0.0));
        t.is_some_and(|t| t >= end_time - dt.max(1e-12 * end_time.abs()))
    });
    if status == Some("completed") && reached {
        State::Done
    } else if dir.join(sim::checkpoint::FILE).is_file() {
        State::Resume
    } else {
        State::Fresh
    }
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// The analysis options of every case: `[analysis]` with the study's one cutoff.
pub fn options(plan: &Plan) -> Options {
    let a = &plan.spec.analysis;
    Options {
        from: a.from,
        to: a.to,
        cutoff: plan.cutoff,
        probe: a.probe.clone(),
        thresholds: a.thresholds,
        pictures: None,
    }
}

/// Analyses a finished case. Its outputs (`analysis.json`, plots, report) are written when
/// `fresh` (it has just run) or when its `analysis.json` is missing or was made over another
/// window, with another cutoff or with other thresholds; otherwise the numbers are only
/// computed again from its series (a fraction of a second), for the table.
pub fn analyse(dir: &Path, opts: &Options, fresh: bool) -> Result<CaseResult, String> {
    let (a, traces) = analyze(dir, opts).map_err(|e| e.to_string())?;
    if fresh || stale(dir, &a) {
        write_outputs(dir, &a, &traces, opts).map_err(|e| e.to_string())?;
    }
    Ok(CaseResult::of(&a))
}

/// True unless `analysis.json` exists in this build's format, with the window, the cutoff and
/// the thresholds of `a`.
fn stale(dir: &Path, a: &Analysis) -> bool {
    let Some(on_disk) = read_json(&dir.join("analysis.json")) else {
        return true;
    };
    if on_disk["format"].as_u64() != Some(u64::from(a.format)) {
        return true;
    }
    let near = |have: &serde_json::Value, want: f64| {
        have.as_f64()
            .is_some_and(|h| (h - want).abs() <= 1e-9 * want.abs().max(1.0))
    };
    let window = (0..2).all(|k| near(&on_disk["window"][k], a.window[k]));
    let thresholds: Option<Thresholds> = serde_json::from_value(on_disk["thresholds"].clone()).ok();
    !(window && near(&on_disk["cutoff"], a.cutoff) && thresholds == Some(a.thresholds))
}

/// A case's row after its run ended one way or another.
pub fn record(case: &mut Case, status: &str, result: Option<CaseResult>, error: Option<String>) {
    case.status = status.to_owned();
    case.result = result;
    case.error = error;
}

/// Analyses a completed case into its row: `completed`, or `analysis failed` with why.
pub fn completed(case: &mut Case, dir: &Path, opts: &Options, fresh: bool) {
    match analyse(dir, opts, fresh) {
        Ok(r) => record(case, "completed", Some(r), None),
        Err(e) => record(case, "analysis failed", None, Some(e)),
    }
}

/// The words of a case's end line: its status and verdict, or why it failed.
pub fn words(case: &Case) -> String {
    match (&case.result, &case.error) {
        (Some(r), _) => format!("{}, verdict {}", case.status, r.verdict),
        (None, Some(e)) => format!("{}: {e}", case.status),
        (None, None) => case.status.clone(),
    }
}

/// Writes `sweep.csv`, `replicates.csv` where an axis is the seed, the study's plots and
/// `sweep.html`. The tables are the record: failing to write them is an error (false); the plots
/// and the page only warn.
pub fn write(plan: &Plan, cases: &[Case]) -> bool {
    let axes = plan.axes();
    let csv = plan.out.join("sweep.csv");
    if let Err(e) = analysis::study::write_csv(&csv, &axes, cases) {
        eprintln!("error: {e}");
        return false;
    }
    let replicates = plan.out.join("replicates.csv");
    if let Err(e) = analysis::study::write_replicates(&replicates, &axes, cases) {
        eprintln!("error: {e}");
        return false;
    }
    let plots = plan.out.join("plots");
    let figures = std::fs::create_dir_all(&plots)
        .map_err(|e| format!("{}: {e}", plots.display()))
        .and_then(|()| analysis::study::draw(&plots, &axes, cases).map_err(|e| e.to_string()));
    let figures = figures.unwrap_or_else(|e| {
        eprintln!("warning: the study's plots: {e}");
        Vec::new()
    });
    let html = plan.out.join("sweep.html");
    if let Err(e) = analysis::study::write_html(&html, &plan.spec.name, &axes, cases, &figures) {
        eprintln!("warning: {e}");
    }
    true
}
