//! `raceway`: the command line. Parses arguments, sets up threads and the progress bar, and maps
//! failures to exit codes: 2 for bad input, 1 for a failure during the run.

mod analyze;
mod lock;
mod progress;
mod sweep;

use clap::{Parser, Subcommand};
use gas::{BoxFace, FaceBc};
use progress::Reporter;
use sim::build::{prepare, Prepared};
use sim::derived::Derived;
use sim::memory;
use sim::run::{estimate_wall_time, resume, run, Outcome, ResumeOptions, RunError};
use sim::scenario::{self, GasSetup, Scenario, ScenarioError, Voidage};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "raceway",
    version,
    about = "CFD-DEM simulation of raceways in front of tuyeres"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write its outputs.
    Run {
        scenario: PathBuf,
        /// Output directory (default: runs/NAME, NAME the scenario file's stem).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scalar key by its dotted path, e.g. run.end_time=0.5.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar and no log lines.
        #[arg(long)]
        quiet: bool,
        /// Off a terminal, seconds of wall time between two log lines (0: none).
        #[arg(long, default_value_t = progress::DEFAULT_LOG_INTERVAL)]
        log_interval: f64,
        /// Overwrite a run in the output directory that did not finish (a finished one is
        /// replaced without it).
        #[arg(long)]
        force: bool,
    },
    /// Continue a run from the checkpoint in its output directory, appending to its outputs.
    Resume {
        dir: PathBuf,
        /// Run to this simulated time instead of the scenario's end_time, s.
        #[arg(long)]
        end_time: Option<f64>,
        /// Continue a checkpoint written by another build of raceway. The run goes on, but not
        /// bit for bit as it would have with the build that started it.
        #[arg(long)]
        other_build: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar and no log lines.
        #[arg(long)]
        quiet: bool,
        /// Off a terminal, seconds of wall time between two log lines (0: none).
        #[arg(long, default_value_t = progress::DEFAULT_LOG_INTERVAL)]
        log_interval: f64,
    },
    /// The stability verdict, statistics, plots and report of a run.
    Analyze {
        dir: PathBuf,
        /// Start of the window, s (default: full blast plus the efficiency margin).
        #[arg(long)]
        from: Option<f64>,
        /// End of the window, s (default: the end of the series).
        #[arg(long)]
        to: Option<f64>,
        /// Between long-term and short-term fluctuation, Hz (default: from the tuyere diameter).
        #[arg(long)]
        cutoff: Option<f64>,
        /// The pressure probe (default: the first).
        #[arg(long)]
        probe: Option<String>,
        /// Override a threshold of the verdict, e.g. long_term_share=0.6 (docs/analysis.md).
        #[arg(long = "threshold", value_name = "NAME=VALUE")]
        thresholds: Vec<String>,
        /// Times of the particle pictures, s, comma-separated (default: four across the window).
        #[arg(long, value_delimiter = ',')]
        pictures: Option<Vec<f64>>,
    },
    /// Validate a scenario and print the derived numbers, without running.
    Check {
        scenario: PathBuf,
        /// Override a scalar key by its dotted path, e.g. run.end_time=0.5.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Do not time the first steps for the wall-time estimate.
        #[arg(long)]
        no_estimate: bool,
    },
    /// A study: every case of a grid of overrides, run side by side and analysed (docs/sweep.md).
    Sweep {
        sweep: PathBuf,
        /// The study's directory (default: runs/NAME, NAME the sweep's `name` or file stem).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Cases at once; each gets cores/jobs threads (default: one case per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Write job scripts for a batch system instead of running.
        #[arg(long, value_enum)]
        emit: Option<sweep::Emit>,
        /// Run only the cases whose names contain PATTERN (repeatable); the others are left as
        /// they are, and those already done still appear in the results.
        #[arg(long, value_name = "PATTERN")]
        only: Vec<String>,
        /// Continue cases (and the preparation) from checkpoints written by another build of
        /// raceway, as `raceway resume --other-build` does: they go on, but not bit for bit as
        /// with the build that started them.
        #[arg(long)]
        other_build: bool,
    },
}

/// A reader that goes away (`raceway check … | head`) ends the process quietly, as it ends
/// `cat`: Rust ignores SIGPIPE, and `println!` would panic on the broken pipe instead. A run's
/// outputs are written to files, flushed row by row, so a run ended this way resumes as after
/// SIGKILL.
fn quit_on_closed_pipe() {
    // SAFETY: resetting a signal's disposition to its default before any thread starts.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    quit_on_closed_pipe();
    match Cli::parse().command {
        Command::Run {
            scenario,
            out,
            sets,
            threads,
            quiet,
            log_interval,
            force,
        } => run_command(
            &scenario,
            out,
            &sets,
            RunOpts {
                threads,
                quiet,
                log_interval,
                force,
            },
        ),
        Command::Resume {
            dir,
            end_time,
            other_build,
            threads,
            quiet,
            log_interval,
        } => resume_command(
            &dir,
            ResumeOptions {
                end_time,
                other_build,
            },
            RunOpts {
                threads,
                quiet,
                log_interval,
                force: false,
            },
        ),
        Command::Check {
            scenario,
            sets,
            no_estimate,
        } => check_command(&scenario, &sets, !no_estimate),
        Command::Sweep {
            sweep,
            out,
            jobs,
            emit,
            only,
            other_build,
        } => sweep::command(&sweep::Args {
            sweep: &sweep,
            out: out.as_deref(),
            jobs,
            emit,
            only: &only,
            other_build,
        }),
        Command::Analyze {
            dir,
            from,
            to,
            cutoff,
            probe,
            thresholds,
            pictures,
        } => analyze::command(&analyze::Args {
            dir: &dir,
            from,
            to,
            cutoff,
            probe,
            thresholds: &thresholds,
            pictures,
        }),
    }
}

/// How a run or resume is driven.
#[derive(Clone, Copy)]
struct RunOpts {
    threads: Option<usize>,
    quiet: bool,
    log_interval: f64,
    force: bool,
}

/// The files and folders a run writes (and `analyze` adds) in its directory. A log the caller
/// redirects into the directory (`run.log`, as `raceway sweep` keeps one) is theirs, not the
/// run's, and stays.
const RUN_OUTPUTS: [&str; 8] = [
    "series.csv",
    "tracks.csv",
    "summary.json",
    "checkpoint.bin",
    "snapshots",
    "analysis.json",
    "plots",
    "report.html",
];

/// Whether the run in `dir` finished: its summary says so.
fn completed(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|s| s["status"] == "completed")
}

/// Makes room for a run in `dir`, removing an earlier run's files first, so that no stale
/// snapshot or analysis outlives it. A finished run is replaced, as a rerun after an edit
/// expects; one that stopped short (interrupted, crashed, diverged), which `resume` may still
/// want, is refused (exit 2) unless `force`.
fn clear_run_dir(dir: &Path, force: bool, quiet: bool) -> Result<(), ExitCode> {
    let held: Vec<&str> = RUN_OUTPUTS[..4]
        .iter()
        .copied()
        .filter(|f| dir.join(f).exists())
        .collect();
    if held.is_empty() {
        return Ok(());
    }
    if !force && !completed(dir) {
        eprintln!(
            "error: {} holds a run that did not finish ({}); continue it with `raceway resume \
             {}`, or give --force to overwrite it",
            dir.display(),
            held.join(", "),
            dir.display()
        );
        return Err(ExitCode::from(2));
    }
    if !quiet {
        eprintln!("replacing the run in {}", dir.display());
    }
    for f in RUN_OUTPUTS {
        let p = dir.join(f);
        let removed = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else if p.exists() {
            std::fs::remove_file(&p)
        } else {
            Ok(())
        };
        if let Err(e) = removed {
            eprintln!("error: cannot remove {}: {e}", p.display());
            return Err(ExitCode::from(1));
        }
    }
    Ok(())
}

fn bad_input(e: ScenarioError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// Loads, validates and builds a scenario; bad input becomes exit status 2. The scenario's warnings
/// go to stderr only once it is known to be good, so that bad input still gives one message.
fn load_and_prepare(path: &Path, sets: &[String]) -> Result<(Scenario, Prepared), ExitCode> {
    let sc = scenario::load(path, sets).map_err(bad_input)?;
    let prepared = prepare(&sc).map_err(bad_input)?;
    for w in sc.warnings() {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok((sc, prepared))
}

fn check_command(path: &Path, sets: &[String], estimate: bool) -> ExitCode {
    let (sc, prepared) = match load_and_prepare(path, sets) {
        Ok(v) => v,
        Err(code) => return code,
    };
    let d = &prepared.derived;
    println!("scenario        {}", sc.name);
    println!("particles       {}", d.particles);
    if let Some(path) = &sc.particles.from_checkpoint {
        println!(
            "prepared bed    {path} at t = {:.6e} s (the scenario's inserts and fills are not used)",
            prepared.model.system.time()
        );
    }
    println!("total mass      {:.6e} kg", d.total_mass);
    println!(
        "contact time    {:.6e} s (shortest, particle-particle or wall)",
        d.contact_time
    );
    println!(
        "time step       {:.6e} s (t_c/{:.1})",
        d.dt,
        1.0 / d.dt_over_contact_time
    );
    println!("steps           {}", d.steps);
    println!("verlet skin     {:.6e} m", d.skin);
    let m = sc.memory_estimate();
    println!(
        "memory          about {} at the start (gas {}, particles {}){}",
        memory::human_bytes(m.total()),
        memory::human_bytes(m.gas),
        memory::human_bytes(m.particles),
        memory::machine_memory().map_or(String::new(), |b| format!(
            "; this machine has {}",
            memory::human_bytes(b)
        ))
    );
    if let Some(g) = sc.gas_setup() {
        print_gas(&g, d);
    }
    for (i, v) in d.fixed_bed_voidage.iter().enumerate() {
        let when = match sc.fixed_beds[i].voidage {
            Voidage::Initial => {
                " (the bed as placed; taken again from the bed when the blast starts)"
            }
            Voidage::Value(_) => "",
        };
        println!("{:<16}voidage {v:.6}{when}", format!("fixed bed {i}"));
    }
    if estimate {
        print_wall_estimate(prepared);
    }
    ExitCode::SUCCESS
}

/// Times the first steps of the model on this machine's threads (for at most a few seconds, but
/// a first step that feeds many particles takes what it takes) and prints the whole run's wall
/// time at that rate.
fn print_wall_estimate(prepared: Prepared) {
    let threads = rayon::current_num_threads();
    let coupled = prepared.model.coupling.is_some();
    match estimate_wall_time(prepared, std::time::Duration::from_secs(3)) {
        Ok(w) => println!(
            "wall time       about {} on {threads} threads ({:.3e} s per step over {} \
             timed steps{} after a warm-up; a loose fill or a gas before its blast runs faster \
             than the packed, blown bed, so read it as a lower bound then)",
            human_duration(w.total_seconds),
            w.seconds_per_step,
            w.steps_timed,
            match (coupled, w.gas_steps_timed) {
                (false, _) => String::new(),
                (true, 0) => " with no gas step among them, so without the gas's cost".to_owned(),
                (true, g) => format!(" with {g} gas steps"),
            }
        ),
        Err(e) => println!("wall time       not estimated: the first steps failed: {e}"),
    }
}

/// A duration as "3.2 h", "12 min" or "45 s".
fn human_duration(s: f64) -> String {
    if s >= 5400.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 90.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{s:.0} s")
    }
}

/// The gas lines of `raceway check`: the grid, the gas, and what each inlet delivers.
fn print_gas(g: &GasSetup, d: &Derived) {
    let line = |label: &str, value: String| println!("{label:<15} {value}");
    let [nx, ny, nz] = g.grid.n;
    let [dx, dy, dz] = g.grid.dx;
    line(
        "gas grid",
        format!("{nx} x {ny} x {nz} cells of {dx:.6e} x {dy:.6e} x {dz:.6e} m"),
    );
    line("gas density", format!("{:.6e} kg/m^3", g.props.density));
    line("gas viscosity", format!("{:.6e} Pa s", g.props.viscosity));
    line("drag diameter", format!("{:.6e} m", g.drag_diameter));
    let law = match g.drag {
        gas::drag::Closure::Switch => {
            "Ergun up to a voidage of 0.8, Wen & Yu above (gas.drag = \"switch\")"
        }
        gas::drag::Closure::Blend => {
            "Ergun and Wen & Yu blended around a voidage of 0.8 (gas.drag = \"blend\")"
        }
    };
    line("drag law", law.to_owned());
    line(
        "gas substeps",
        format!("{} gas steps per exchange with the particles", g.substeps),
    );
    for (f, bc) in BoxFace::ALL.iter().zip(&g.bcs.faces) {
        if let FaceBc::Inlet { velocity, .. } = bc {
            line(
                &format!("inlet {f}"),
                format!("superficial velocity {velocity:.6e} m/s"),
            );
        }
    }
    for (i, t) in d.tuyeres.iter().enumerate() {
        print_tuyere(i, t, &g.bcs.tuyeres[i].ramp);
    }
}

/// One tuyere's lines of `raceway check`: where it is, what it delivers, and into which cells.
fn print_tuyere(i: usize, t: &sim::derived::TuyereNumbers, ramp: &gas::Ramp) {
    let line = |label: &str, value: String| println!("{label:<15} {value}");
    line(
        &format!("tuyere {i}"),
        format!(
            "face {}, center {:?}, diameter {:.6e} m",
            t.face, t.center, t.diameter
        ),
    );
    line(
        &format!("tuyere {i} flow"),
        format!(
            "{:.6e} m^3/s actual ({:.6e} Nm^3/s at {} K)",
            t.actual_volume_flow, t.blast_volume, t.temperature
        ),
    );
    line(
        &format!("tuyere {i} u_g"),
        format!(
            "{:.6e} m/s, Mach {:.3} at the blast temperature",
            t.velocity,
            gas::exit_mach(t.velocity, t.temperature)
        ),
    );
    if !ramp.schedule.is_empty() {
        line(
            &format!("tuyere {i} blast"),
            format!(
                "on a schedule of {} points, first blowing at {} s, first at its peak (the \
                 flow above) at {} s",
                ramp.schedule.len(),
                ramp.first_on().map_or("never".into(), |t| format!("{t}")),
                ramp.first_full()
            ),
        );
    }
    let rf = |rf: Option<f64>| match rf {
        Some(rf) => format!("{rf:.6e}"),
        None => "undefined without gravity".to_owned(),
    };
    line(
        &format!("tuyere {i} RF"),
        format!(
            "{} (raceway factor rho_g u_g^2/(rho_p g d_p), d_p = {:.6e} m, the DEM diameter)",
            rf(t.raceway_factor),
            t.dem_diameter
        ),
    );
    line(
        &format!("tuyere {i} RF drag"),
        format!(
            "{} (the same with the drag diameter, d_p = {:.6e} m)",
            rf(t.raceway_factor_drag),
            t.drag_diameter
        ),
    );
    let opening = gas::tuyere_flow(t.blast_volume, t.temperature, t.diameter).area;
    line(
        &format!("tuyere {i} cells"),
        format!(
            "the opening ({opening:.6e} m^2) blows into {} cell(s), {:.6e} m^2 of cell face \
             ({:.2} times the opening); the cavity's depth depends on the cells across the \
             jet: compare cases on one grid (docs/scenario.md, \"Choosing the gas grid\")",
            t.open_cells,
            t.open_cell_area,
            t.open_cell_area / opening
        ),
    );
}

/// More threads than this per core only cost time (each one a stack and a share of every
/// parallel pass), so a larger `--threads` is surely a typo.
const MAX_THREADS_PER_CORE: usize = 4;

/// Sets up the thread pool; 0 threads or a pool that cannot start is an error with its exit code.
fn threads_setup(threads: Option<usize>) -> Result<(), ExitCode> {
    let Some(n) = threads else { return Ok(()) };
    if n == 0 {
        eprintln!("error: --threads must be at least 1");
        return Err(ExitCode::from(2));
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if n > MAX_THREADS_PER_CORE * cores {
        eprintln!(
            "error: --threads {n} is more than {MAX_THREADS_PER_CORE} per core on this machine's \
             {cores} cores"
        );
        return Err(ExitCode::from(2));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| {
            eprintln!("error: cannot start {n} threads: {e}");
            ExitCode::from(1)
        })
}

/// Runs `work` on a thread of the pool, so that its parallel loops start there: from outside,
/// each loop would hand its work to the pool and sleep until woken, a cost every pass pays.
fn on_pool<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| work())
}

/// Ctrl-C asks the run to stop at the next step, after writing a checkpoint.
fn stop_flag() -> &'static AtomicBool {
    static STOP: AtomicBool = AtomicBool::new(false);
    // Without a handler (e.g. one is already installed) Ctrl-C simply ends the process.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    &STOP
}

/// Reports the end of a run and maps it to an exit status: 0, 1 for a failure during the run,
/// 130 for Ctrl-C, 2 for a checkpoint or resume option that cannot be used.
fn finish(result: Result<Outcome, RunError>, out: &Path, quiet: bool) -> ExitCode {
    match result {
        Ok(o) => {
            if !quiet {
                eprintln!(
                    "done: {} steps in {:.1} s ({:.3e} particle-steps/s); output in {}",
                    o.steps,
                    o.wall_seconds,
                    o.particle_steps_per_second,
                    out.display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e @ (RunError::Checkpoint(_) | RunError::Scenario(_))) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(e @ RunError::Interrupted(_)) => {
            eprintln!("{e}; output in {}", out.display());
            ExitCode::from(130)
        }
        Err(e) if !out.is_dir() => {
            eprintln!(
                "error: {e}; the output directory {} is gone, with what was written to it",
                out.display()
            );
            ExitCode::from(1)
        }
        Err(e) => {
            let gone = match &e {
                RunError::Output(o) => missing_below(out, &o.path),
                _ => None,
            };
            match gone {
                Some(dir) => eprintln!(
                    "error: {e}; the directory {} is gone, with what was written to it; the rest \
                     of the output is kept in {}",
                    dir.display(),
                    out.display()
                ),
                None => eprintln!(
                    "error: {e}; the output written so far is kept in {}",
                    out.display()
                ),
            }
            ExitCode::from(1)
        }
    }
}

/// The outermost directory between `out` and the file `path` inside it that no longer exists.
fn missing_below(out: &Path, path: &Path) -> Option<PathBuf> {
    let inner = path.parent()?.strip_prefix(out).ok()?;
    let mut dir = out.to_path_buf();
    for part in inner.components() {
        dir.push(part);
        if !dir.is_dir() {
            return Some(dir);
        }
    }
    None
}

/// Holds the run directory `dir` for this process, or says who holds it (exit 2).
fn lock_run_dir(dir: &Path) -> Result<lock::Held, ExitCode> {
    let held = lock::take(dir, lock::RUN).map_err(|e| {
        eprintln!("error: {}", e.message(dir, "run"));
        ExitCode::from(e.exit_code())
    })?;
    if let Some(w) = held.unguarded() {
        eprintln!("warning: {w}");
    }
    Ok(held)
}

fn run_command(path: &Path, out: Option<PathBuf>, sets: &[String], opts: RunOpts) -> ExitCode {
    let RunOpts {
        threads,
        quiet,
        log_interval,
        force,
    } = opts;
    if let Err(code) = threads_setup(threads) {
        return code;
    }
    let (sc, prepared) = match load_and_prepare(path, sets) {
        Ok(v) => v,
        Err(code) => return code,
    };
    let out = out.unwrap_or_else(|| Path::new("runs").join(&sc.name));
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!(
            "error: cannot create the output directory {}: {e}",
            out.display()
        );
        return ExitCode::from(1);
    }
    let _lock = match lock_run_dir(&out) {
        Ok(l) => l,
        Err(code) => return code,
    };
    if let Err(code) = clear_run_dir(&out, force, quiet) {
        return code;
    }
    let mut reporter = Reporter::new(quiet, log_interval);
    let result = on_pool(|| run(&sc, prepared, &out, &mut |p| reporter.show(p), stop_flag()));
    reporter.finish();
    finish(result, &out, quiet)
}

fn resume_command(dir: &Path, options: ResumeOptions, opts: RunOpts) -> ExitCode {
    let RunOpts {
        threads,
        quiet,
        log_interval,
        ..
    } = opts;
    if let Err(code) = threads_setup(threads) {
        return code;
    }
    // A directory that is not there has no run to resume; `resume` says so.
    let _lock = if dir.is_dir() {
        match lock_run_dir(dir) {
            Ok(l) => Some(l),
            Err(code) => return code,
        }
    } else {
        None
    };
    let mut reporter = Reporter::new(quiet, log_interval);
    let result =
        on_pool(|| resume(dir, options, &mut |p| reporter.show(p), stop_flag()).map(|(_, o)| o));
    reporter.finish();
    finish(result, dir, quiet)
}
