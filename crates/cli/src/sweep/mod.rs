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
}

pub fn command(args: &Args) -> ExitCode {
    if args.jobs == Some(0) {
        eprintln!("error: --jobs must be at least 1");
        return ExitCode::from(2);
    }
    let plan = match spec::load(args.sweep).and_then(|s| plan::build(s, args.out)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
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
    match args.emit {
        Some(Emit::Slurm) => slurm::emit(&plan, &exe),
        None => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let jobs = args.jobs.unwrap_or((cores / CORES_PER_DEFAULT_JOB).max(1));
            execute(&plan, &exe, jobs, cores)
        }
    }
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
fn execute(plan: &Plan, exe: &Path, jobs: usize, cores: usize) -> ExitCode {
    let stop = stop_flag();
    let cases_dir = plan.out.join(plan::CASES);
    if let Err(e) = std::fs::create_dir_all(&cases_dir) {
        eprintln!("error: {}: {e}", cases_dir.display());
        return ExitCode::from(1);
    }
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
    let mut tasks = Vec::new();
    let mut fresh = false;
    for (i, c) in plan.cases.iter().enumerate() {
        let dir = plan.case_dir(c);
        match results::state(&dir, c.end_time) {
            State::Done => {
                results::completed(&mut cases[i], &dir, &opts, false);
                eprintln!("{}: done before; {}", c.name, results::words(&cases[i]));
            }
            state => {
                fresh |= state == State::Fresh;
                tasks.push(case_task(plan, i, c, state));
            }
        }
    }
    let mut pool = Pool {
        exe,
        jobs,
        cores,
        done: cases.len() - tasks.len(),
        total: cases.len(),
        stop,
    };
    // Only a case that starts afresh needs the prepared bed; resumed ones have their own.
    if let (true, Some(prep)) = (fresh, &plan.prep) {
        if let Err(code) = prepare(plan, prep, &mut pool, &mut cases) {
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
        }
        let words = results::words(case);
        results::write(plan, &cases);
        words
    });
    let wrote = results::write(plan, &cases);
    finish(plan, &cases, stop.load(Ordering::Relaxed), wrote)
}

/// The study's opening lines: its size, its cutoff and whether the preparation is shared.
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
    match (&plan.prep, &plan.not_shared) {
        (Some(p), _) => eprintln!(
            "preparation shared: the base runs once to the blast start, t = {} s, in {}",
            p.end_time,
            plan.prep_dir().display()
        ),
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
        let args = resume_args(&dir, c.end_time);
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

/// `raceway run` of the base into `dir`. No `--force`: it would remove `run.log`, which the
/// child is writing; the pool empties a fresh task's directory but for its log instead.
fn run_args(plan: &Plan, dir: &Path, sets: &[String]) -> Vec<String> {
    let mut args = vec![
        "run".to_owned(),
        plan.base.to_string_lossy().into_owned(),
        "--out".to_owned(),
        dir.to_string_lossy().into_owned(),
    ];
    for s in sets {
        args.extend(["--set".to_owned(), s.clone()]);
    }
    args
}

fn resume_args(dir: &Path, end_time: f64) -> Vec<String> {
    vec![
        "resume".to_owned(),
        dir.to_string_lossy().into_owned(),
        "--end-time".to_owned(),
        end_time.to_string(),
    ]
}

/// Runs the shared preparation unless it is done, with every core. If it does not complete,
/// the study ends here: interrupted (130), or failed (1) with every case that waited on it.
fn prepare(
    plan: &Plan,
    prep: &plan::Prep,
    pool: &mut Pool,
    cases: &mut [Case],
) -> Result<(), ExitCode> {
    let dir = plan.prep_dir();
    let state = results::state(&dir, prep.end_time);
    let (args, how) = match state {
        State::Done => return Ok(()),
        State::Resume => (resume_args(&dir, prep.end_time), "resume"),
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
            for c in cases.iter_mut().filter(|c| c.status != "completed") {
                results::record(c, "failed", None, Some(why.clone()));
            }
            results::write(plan, cases);
            eprintln!("error: {why}");
            Err(ExitCode::from(1))
        }
    }
}

/// The closing line and the exit status.
fn finish(plan: &Plan, cases: &[Case], stopped: bool, wrote: bool) -> ExitCode {
    let count = |s: &str| cases.iter().filter(|c| c.status == s).count();
    let completed = count("completed");
    eprintln!(
        "{completed} of {} case(s) completed; results in {}",
        cases.len(),
        plan.out.join("sweep.html").display()
    );
    if stopped || count("interrupted") > 0 {
        eprintln!("interrupted; run the sweep again to continue where it stopped");
        ExitCode::from(INTERRUPTED)
    } else if completed == cases.len() && wrote {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
