//! `raceway sweep SWEEP.toml`: a study over a grid of scenario overrides (docs/sweep.md). The
//! sweep file is checked whole, every case loaded and every kept run checked against its case,
//! before anything runs; then the shared preparation (when the axes allow one), the cases side
//! by side as child processes, each analysed as it ends, and the collected table, plots and
//! page after every case.

mod exec;
mod plan;
mod results;
mod reuse;
mod slurm;
mod spec;

use crate::lock;
use analysis::study::Case;
use exec::{Ended, Event, Pool, Task};
use plan::{CasePlan, Plan};
use results::State;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Cores per case of the default `--jobs`: with 1, as many cases at once as there are cores,
/// one thread each. Cases are independent, so side by side they scale perfectly, where one
/// run's threads do not; more threads per case trade throughput for the first results sooner.
pub const CORES_PER_DEFAULT_JOB: usize = 1;

/// The exit status of an interrupted study, as of an interrupted run.
const INTERRUPTED: u8 = 130;

/// The status of a case that another process is running (its run directory is locked).
const RUNNING_ELSEWHERE: &str = "running elsewhere";

/// Why a case was not started after all: another process ran it while it waited.
const CHANGED: &str = "another process ran it while it waited; run the sweep again";

/// What `--emit` writes instead of running.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Emit {
    /// A Slurm job-array script (and one for the preparation), then exit.
    Slurm,
}

/// The command's options, as clap parsed them.
pub struct Args<'a> {
    pub sweep: &'a Path,
    pub out: Option<&'a Path>,
    pub jobs: Option<usize>,
    pub emit: Option<Emit>,
    /// `--only`: patterns of the case names to run (empty: every case).
    pub only: &'a [String],
    /// `--other-build`: continue checkpoints written by another build.
    pub other_build: bool,
}

pub fn command(args: &Args) -> ExitCode {
    if args.jobs == Some(0) {
        eprintln!("error: --jobs must be at least 1");
        return ExitCode::from(2);
    }
    let mut plan = match spec::load(args.sweep).and_then(|s| plan::build(s, args.out)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    plan.other_build = args.other_build;
    let conflicts = reuse::conflicts(&plan);
    if !conflicts.is_empty() {
        for c in &conflicts {
            eprintln!("error: {c}");
        }
        return ExitCode::from(2);
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find this program to run the cases: {e}");
            return ExitCode::from(1);
        }
    };
    let selected = match select(&plan, args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {}: {e}", args.sweep.display());
            return ExitCode::from(2);
        }
    };
    match args.emit {
        Some(Emit::Slurm) => slurm::emit(&plan, &exe),
        None => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let jobs = args.jobs.unwrap_or((cores / CORES_PER_DEFAULT_JOB).max(1));
            execute(&plan, &exe, jobs, cores, &selected)
        }
    }
}

/// Which cases `--only` lets run: every case without it. A pattern that matches no case is an
/// error (a typo would otherwise run nothing and say so only in the closing count).
fn select(plan: &Plan, args: &Args) -> Result<Vec<bool>, String> {
    let picked = |name: &str| args.only.iter().any(|p| name.contains(p.as_str()));
    if args.only.is_empty() {
        return Ok(vec![true; plan.cases.len()]);
    }
    let missing =
        (args.only.iter()).find(|p| !plan.cases.iter().any(|c| c.name.contains(p.as_str())));
    if let Some(p) = missing {
        let names: Vec<&str> = plan.cases.iter().map(|c| c.name.as_str()).collect();
        return Err(format!(
            "--only {p}: no case's name contains it; the cases: {}",
            names.join(", ")
        ));
    }
    if args.emit.is_some() {
        let tasks: Vec<String> = (plan.cases.iter().enumerate())
            .filter(|(_, c)| picked(&c.name))
            .map(|(i, _)| i.to_string())
            .collect();
        return Err(format!(
            "--only selects the cases to run here; the array runs each case as its own task, so \
             submit the tasks wanted instead (these patterns select tasks {0}: sbatch --array={0} ...)",
            tasks.join(",")
        ));
    }
    Ok(plan.cases.iter().map(|c| picked(&c.name)).collect())
}

/// The sweep's own Ctrl-C and SIGTERM: stop starting cases, forward SIGINT to the running ones.
fn stop_flag() -> &'static AtomicBool {
    static STOP: AtomicBool = AtomicBool::new(false);
    if let Err(e) = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed)) {
        eprintln!("warning: cannot catch Ctrl-C ({e}); an interrupt stops the study abruptly");
    }
    &STOP
}

/// Runs the study: what is done is kept, the preparation if a fresh case needs it, then the
/// cases. The exit status: 0 when every case completed, 130 when interrupted, else 1.
fn execute(plan: &Plan, exe: &Path, jobs: usize, cores: usize, selected: &[bool]) -> ExitCode {
    let stop = stop_flag();
    let cases_dir = plan.out.join(plan::CASES);
    if let Err(e) = std::fs::create_dir_all(&cases_dir) {
        eprintln!("error: {}: {e}", cases_dir.display());
        return ExitCode::from(1);
    }
    let _lock = match lock::take(&plan.out, lock::SWEEP) {
        Ok(l) => {
            if let Some(w) = l.unguarded() {
                eprintln!("warning: {w}");
            }
            l
        }
        Err(e) => {
            eprintln!("error: {}", e.message(&plan.out, "sweep"));
            return ExitCode::from(e.exit_code());
        }
    };
    announce(plan, jobs);
    let opts = results::options(plan);
    let mut cases: Vec<Case> = plan
        .cases
        .iter()
        .map(|c| Case {
            name: c.name.clone(),
            values: c.labels.clone(),
            status: "pending".to_owned(),
            result: None,
            error: None,
        })
        .collect();
    let (tasks, before) = sort_out(plan, selected, &opts, &mut cases);
    let fresh = tasks.iter().any(|t| t.fresh);
    announce_prep(plan, fresh);
    let mut pool = Pool {
        exe,
        jobs,
        cores,
        done: before,
        total: before + tasks.len(),
        stop,
    };
    // Only a case that starts afresh needs the prepared bed; resumed ones have their own.
    if let (true, Some(prep)) = (fresh, &plan.prep) {
        let waiting: Vec<usize> = tasks.iter().filter(|t| t.fresh).map(|t| t.id).collect();
        if let Err(code) = prepare(plan, prep, &mut pool, &mut cases, &waiting) {
            return code;
        }
    }
    if !results::write(plan, &cases) {
        return ExitCode::from(1);
    }
    pool.run(tasks, &mut |task, event| {
        let case = &mut cases[task.id];
        let Event::Ended(ended) = event else {
            case.status = "running".to_owned();
            results::write(plan, &cases);
            return String::new();
        };
        match ended {
            Ended::Completed => results::completed(case, &task.dir, &opts, true),
            Ended::Interrupted => results::record(case, "interrupted", None, None),
            Ended::Failed(e) => results::record(case, "failed", None, Some(e)),
            Ended::Elsewhere(pid) => results::record(case, RUNNING_ELSEWHERE, None, held_by(pid)),
            Ended::Changed => results::record(case, "pending", None, Some(CHANGED.to_owned())),
        }
        let words = results::words(case);
        results::write(plan, &cases);
        words
    });
    let wrote = results::write(plan, &cases);
    finish(plan, &cases, selected, stop.load(Ordering::Relaxed), wrote)
}

/// Sorts the cases out before anything runs: those done before are collected (analysed where
/// needed), those not selected and those another process holds are left alone, and the rest
/// become the tasks, run afresh or resumed. Also returns how many of the selected cases were
/// done before (the progress lines count the selected cases).
fn sort_out(
    plan: &Plan,
    selected: &[bool],
    opts: &analysis::Options,
    cases: &mut [Case],
) -> (Vec<Task>, usize) {
    let mut tasks = Vec::new();
    let mut before = 0;
    let mut left = Vec::new();
    for (i, c) in plan.cases.iter().enumerate() {
        let dir = plan.case_dir(c);
        let state = results::state(&dir, c.end_time);
        let busy = (state != State::Done && selected[i])
            .then(|| lock::in_use(&dir, lock::RUN))
            .flatten();
        match (state, busy) {
            (State::Done, _) => {
                before += usize::from(selected[i]);
                results::completed(&mut cases[i], &dir, opts, false);
                eprintln!("{}: done before; {}", c.name, results::words(&cases[i]));
            }
            _ if !selected[i] => left.push(c.name.as_str()),
            (_, Some(pid)) => {
                results::record(&mut cases[i], RUNNING_ELSEWHERE, None, held_by(pid));
                eprintln!("{}: {}; left alone", c.name, results::words(&cases[i]));
            }
            (state, None) => tasks.push(case_task(plan, i, c, state)),
        }
    }
    if !left.is_empty() {
        eprintln!(
            "not selected by --only, left as they are: {}",
            left.join(", ")
        );
    }
    (tasks, before)
}

/// How many cases have the status `status`.
fn count(cases: &[Case], status: &str) -> usize {
    cases.iter().filter(|c| c.status == status).count()
}

/// The study's opening lines: its size and its cutoff.
fn announce(plan: &Plan, jobs: usize) {
    eprintln!(
        "study {}: {} case(s), up to {jobs} at once, in {}",
        plan.spec.name,
        plan.cases.len(),
        plan.out.display()
    );
    match plan.cutoff {
        Some(c) => eprintln!("cutoff {c:.4} Hz ({})", plan.cutoff_basis),
        None => eprintln!("cutoff: {}", plan.cutoff_basis),
    }
}

/// What becomes of the shared preparation in this call, once the cases are sorted out: run,
/// resumed, done before, or not needed because no case of the call starts afresh.
fn announce_prep(plan: &Plan, fresh: bool) {
    match (&plan.prep, &plan.not_shared) {
        (Some(p), _) => {
            let path = plan.prep_dir();
            let dir = path.display();
            let Some(state) = fresh.then(|| results::state(&path, p.end_time)) else {
                eprintln!("preparation shared, in {dir}: no case of this call starts from it");
                return;
            };
            let how = match state {
                State::Fresh => "the base runs once to the blast start",
                State::Resume => "the base resumes to the blast start",
                State::Done => "done before, to the blast start",
            };
            eprintln!("preparation shared: {how}, t = {} s, in {dir}", p.end_time);
        }
        (None, Some(why)) => eprintln!(
            "preparation not shared: {why}; each case runs {}",
            own_start(plan)
        ),
        (None, None) => {}
    }
}

/// Where the cases begin without a shared preparation: at t = 0, or from the bed they name.
fn own_start(plan: &Plan) -> String {
    let bed = |c: &CasePlan| c.scenario.particles.from_checkpoint.clone();
    let first = plan.cases.first().and_then(bed);
    match first {
        None if plan.cases.iter().all(|c| bed(c).is_none()) => "from t = 0".into(),
        Some(b) if plan.cases.iter().all(|c| bed(c).as_ref() == Some(&b)) => {
            format!("from the bed it names, {b}")
        }
        _ => "from t = 0 or from the bed it names".into(),
    }
}

/// Where a resume in `dir` starts: its checkpoint's time, not the series' last row, since a run
/// killed after its last checkpoint redoes the steps since and its series is cut back to it.
fn resume_time(dir: &Path) -> Option<f64> {
    sim::checkpoint::read_bed(&dir.join(sim::checkpoint::FILE))
        .map(|(bed, _)| bed.time())
        .ok()
        .or_else(|| exec::series_time(dir))
}

/// The task of a case that is not done: resumed from its checkpoint or run afresh.
fn case_task(plan: &Plan, id: usize, c: &CasePlan, state: State) -> Task {
    let dir = plan.case_dir(c);
    let (args, how, start_time) = if state == State::Resume {
        let args = resume_args(&dir, c.end_time, plan.other_build);
        let from = resume_time(&dir).unwrap_or(c.start_time);
        (args, format!("resume from t = {from:.4} s"), from)
    } else {
        let how = if plan.prep.is_some() {
            "run from the prepared bed"
        } else {
            "run"
        };
        let args = run_args(plan, &dir, &c.sets);
        (args, how.to_owned(), c.start_time)
    };
    Task {
        id,
        label: c.name.clone(),
        dir,
        args,
        how,
        fresh: state == State::Fresh,
        start_time,
        end_time: c.end_time,
    }
}

/// `raceway run` of the base into `dir`, with `--force`: what an earlier attempt left there (no
/// checkpoint, or it would be resumed) goes, but for `run.log`, which keeps every attempt. The
/// child clears it under its own lock, so a directory that another process holds is not touched.
fn run_args(plan: &Plan, dir: &Path, sets: &[String]) -> Vec<String> {
    let mut args = vec![
        "run".to_owned(),
        plan.base.to_string_lossy().into_owned(),
        "--out".to_owned(),
        dir.to_string_lossy().into_owned(),
        "--force".to_owned(),
    ];
    for s in sets {
        args.extend(["--set".to_owned(), s.clone()]);
    }
    args
}

/// `raceway resume` of `dir` to `end_time`, and with `--other-build` where the study was
/// asked to go on from another build's checkpoints.
fn resume_args(dir: &Path, end_time: f64, other_build: bool) -> Vec<String> {
    let mut args = vec![
        "resume".to_owned(),
        dir.to_string_lossy().into_owned(),
        "--end-time".to_owned(),
        end_time.to_string(),
    ];
    if other_build {
        args.push("--other-build".to_owned());
    }
    args
}

/// Runs the shared preparation unless it is done, with every core. If it does not complete,
/// the study ends here: interrupted (130), failed (1) with every case of `waiting` (those that
/// were to start from it), or taken by another process (1).
fn prepare(
    plan: &Plan,
    prep: &plan::Prep,
    pool: &mut Pool,
    cases: &mut [Case],
    waiting: &[usize],
) -> Result<(), ExitCode> {
    let dir = plan.prep_dir();
    let state = results::state(&dir, prep.end_time);
    let (args, how) = match state {
        State::Done => return Ok(()),
        State::Resume => (resume_args(&dir, prep.end_time, plan.other_build), "resume"),
        State::Fresh => (run_args(plan, &dir, &prep.sets), "run"),
    };
    let task = Task {
        id: usize::MAX,
        label: "prep".to_owned(),
        dir: dir.clone(),
        args,
        how: format!("{how} to the blast start"),
        fresh: state == State::Fresh,
        start_time: resume_time(&dir).unwrap_or(0.0),
        end_time: prep.end_time,
    };
    let (done, total, jobs) = (pool.done, pool.total, pool.jobs);
    (pool.done, pool.total, pool.jobs) = (0, 1, 1);
    let mut outcome = Ended::Interrupted;
    pool.run(vec![task], &mut |_, event| {
        let Event::Ended(ended) = event else {
            return String::new();
        };
        let words = match &ended {
            Ended::Completed => "completed".to_owned(),
            Ended::Interrupted => "interrupted".to_owned(),
            Ended::Failed(e) => format!("failed: {e}"),
            Ended::Elsewhere(pid) => {
                let by = held_by(*pid).map_or(String::new(), |b| format!(": {b}"));
                format!("not started, {RUNNING_ELSEWHERE}{by}")
            }
            Ended::Changed => format!("not started: {CHANGED}"),
        };
        outcome = ended;
        words
    });
    (pool.done, pool.total, pool.jobs) = (done, total, jobs);
    match outcome {
        Ended::Completed => Ok(()),
        Ended::Interrupted => {
            results::write(plan, cases);
            eprintln!("interrupted during the preparation; run the sweep again to continue");
            Err(ExitCode::from(INTERRUPTED))
        }
        Ended::Failed(e) => {
            let why = format!("the preparation failed ({}): {e}", dir.display());
            for &i in waiting {
                results::record(&mut cases[i], "failed", None, Some(why.clone()));
            }
            results::write(plan, cases);
            eprintln!("error: {why}");
            Err(ExitCode::from(1))
        }
        Ended::Elsewhere(_) | Ended::Changed => {
            results::write(plan, cases);
            eprintln!(
                "the preparation ({}) was taken by another raceway process; run the sweep again \
                 once it has ended",
                dir.display()
            );
            Err(ExitCode::from(1))
        }
    }
}

/// Who holds a directory, where the lock file names a pid.
fn held_by(pid: Option<u32>) -> Option<String> {
    pid.map(|p| format!("its directory is held by raceway process {p}"))
}

/// The closing line and the exit status: success when every selected case completed.
fn finish(plan: &Plan, cases: &[Case], selected: &[bool], stopped: bool, wrote: bool) -> ExitCode {
    let with = |s: &str| count(cases, s);
    let completed = with("completed");
    eprintln!(
        "{completed} of {} case(s) completed; results in {}",
        cases.len(),
        plan.out.join("sweep.html").display()
    );
    let elsewhere = with(RUNNING_ELSEWHERE);
    if elsewhere > 0 {
        eprintln!(
            "{elsewhere} case(s) running in another process; run the sweep again once they end"
        );
    }
    let all_done = (cases.iter().zip(selected)).all(|(c, &s)| !s || c.status == "completed");
    if stopped || with("interrupted") > 0 {
        eprintln!("interrupted; run the sweep again to continue where it stopped");
        ExitCode::from(INTERRUPTED)
    } else if all_done && wrote {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resume_takes_another_build_only_when_asked() {
        let dir = Path::new("runs/study/cases/a");
        let plain = resume_args(dir, 3.6, false);
        assert_eq!(plain, ["resume", "runs/study/cases/a", "--end-time", "3.6"]);
        let other = resume_args(dir, 3.6, true);
        assert_eq!(other.last().map(String::as_str), Some("--other-build"));
    }
}
