//! The simulation: owns the clock, the output schedules and the stop criteria around the model.

use crate::build::Prepared;
use crate::checkpoint::{self, CheckpointError, CheckpointRef, LoopState, RunStart};
use crate::coupling::Coupling;
use crate::derived::Derived;
use crate::efficiency::{Plan, Recorder};
use crate::model::{Model, StepError};
use crate::output::{write_json, OutputError, RowSummary, Writers};
use crate::raceway;
use crate::scenario::{Scenario, ScenarioError};
use dem::Energy;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What a progress display or a log line needs.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    pub time: f64,
    pub end_time: f64,
    pub particle_steps_per_second: f64,
    /// Simulated seconds per wall second since this process started the run.
    pub simulated_per_wall_second: f64,
    pub particles: usize,
    /// From the latest `series.csv` row.
    pub latest: RowSummary,
    /// The first probe's name, whose pressure `latest` holds.
    pub probe: Option<&'a str>,
}

/// Why a run stopped early.
#[derive(Debug)]
pub enum RunError {
    /// A step could not be taken: a divergence of the particles or a failure of the gas.
    Step(StepError),
    Output(OutputError),
    /// Stopped on request (Ctrl-C) at this simulated time, after writing a checkpoint.
    Interrupted(f64),
    /// A checkpoint could not be read or written.
    Checkpoint(CheckpointError),
    /// The scenario inside a checkpoint, or a resume option, is not valid.
    Scenario(ScenarioError),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Step(e) => write!(f, "{e}"),
            RunError::Output(e) => write!(f, "cannot write output: {e}"),
            RunError::Interrupted(t) => write!(
                f,
                "interrupted at t = {t:.6e} s; a checkpoint was written (continue with `raceway \
                 resume`)"
            ),
            RunError::Checkpoint(e) => write!(f, "{e}"),
            RunError::Scenario(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<StepError> for RunError {
    fn from(e: StepError) -> Self {
        RunError::Step(e)
    }
}

impl From<OutputError> for RunError {
    fn from(e: OutputError) -> Self {
        RunError::Output(e)
    }
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// DEM steps of this run (from a prepared bed: from the bed's end; resumed: from the start).
    pub steps: u64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    pub initial: Energy,
    pub last: Energy,
    /// Wall time of the DEM steps, and of the coupling (void fraction, drag, forces) and the gas
    /// solver inside the gas steps, s.
    pub dem_seconds: f64,
    pub coupling_seconds: f64,
    pub sola_seconds: f64,
}

/// A recurring event every `interval` of simulated time, due at t = 0, interval, 2·interval, ...
struct Schedule {
    interval: f64,
    next: f64,
}

impl Schedule {
    fn new(interval: f64) -> Option<Self> {
        (interval > 0.0).then_some(Self {
            interval,
            next: 0.0,
        })
    }

    /// True once per interval, at the first step within half a step of the due time. An
    /// interval tiny against the step makes a row at every step; it must not spin: past a
    /// thousand intervals the due time jumps to the first multiple beyond the step, and an
    /// interval below the resolution of the time moves it just past the step.
    fn due(&mut self, t: f64, dt: f64) -> bool {
        let target = t + 0.5 * dt;
        if target < self.next {
            return false;
        }
        if target - self.next > 1000.0 * self.interval {
            self.next = ((target / self.interval).floor() + 1.0) * self.interval;
        }
        while self.next <= target {
            let stepped = self.next + self.interval;
            self.next = if stepped > self.next {
                stepped
            } else {
                target.next_up()
            };
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::Schedule;

    /// Due at 0, then at the first step within half a step of each multiple of the interval.
    #[test]
    fn schedule_falls_on_the_nearest_step() {
        let mut s = Schedule::new(1e-3).unwrap();
        let dt = 3e-4;
        let due: Vec<usize> = (0..12).filter(|&k| s.due(k as f64 * dt, dt)).collect();
        // Steps at 0, 0.9, 2.1, 3.0 ms (within 0.15 ms of 0, 1, 2, 3 ms).
        assert_eq!(due, vec![0, 3, 7, 10]);
    }

    /// An interval of 1e-300 s against a step of 1e-6 s is due at every step and returns at
    /// once (it spun for ever before).
    #[test]
    fn a_tiny_interval_does_not_spin() {
        for interval in [1e-300, 1e-12, f64::MIN_POSITIVE] {
            let mut s = Schedule::new(interval).unwrap();
            for k in 0..5 {
                let t = 1.0 + k as f64 * 1e-6;
                assert!(s.due(t, 1e-6), "{interval}: step {k}");
                assert!(!s.due(t, 1e-6), "{interval}: due twice at step {k}");
            }
        }
    }
}

/// A run in progress: the model, its files and its schedules. [`run`] starts one, [`resume`]
/// continues one from its checkpoint; both then drive it with the same loop.
struct Simulation {
    sc: Scenario,
    model: Model,
    derived: Derived,
    out: PathBuf,
    writers: Writers,
    series: Schedule,
    tracks: Schedule,
    snaps: Option<Schedule>,
    checkpoints: Option<Schedule>,
    last_row: Option<u64>,
    initial: Energy,
    particle_steps: f64,
    stepping: Duration,
    /// Wall time of the segments before a resume.
    earlier_wall: f64,
    efficiency: Recorder,
    start: RunStart,
}

/// Runs the prepared model to `run.end_time`, writing into `out`. The summary is written even
/// when the run diverges, with what happened. When `stop` becomes true (Ctrl-C) the run writes a
/// checkpoint and returns [`RunError::Interrupted`].
pub fn run(
    sc: &Scenario,
    prepared: Prepared,
    out: &Path,
    progress: &mut dyn FnMut(&Progress<'_>),
    stop: &AtomicBool,
) -> Result<Outcome, RunError> {
    let Prepared {
        model,
        probes,
        derived,
    } = prepared;
    let writers = Writers::create(
        out,
        &sc.output.track,
        &probes,
        sc.output.snapshot_interval > 0.0,
        model.coupling.is_some(),
        (followed_raceway(sc, model.coupling.as_ref()), scheduled(sc)),
    )?;
    let o = &sc.output;
    let sim = Simulation {
        initial: model.system.energy(),
        start: RunStart::of(&model.system),
        sc: sc.clone(),
        model,
        derived,
        out: out.to_path_buf(),
        writers,
        series: Schedule::new(o.series_interval).expect("validated > 0"),
        tracks: Schedule::new(o.track_interval).expect("validated > 0"),
        snaps: Schedule::new(o.snapshot_interval),
        checkpoints: Schedule::new(o.checkpoint_interval),
        last_row: None,
        particle_steps: 0.0,
        stepping: Duration::ZERO,
        earlier_wall: 0.0,
        efficiency: Recorder::default(),
    };
    sim.drive(progress, stop)
}

/// How to continue a run ([`resume`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ResumeOptions {
    /// Run to this time instead of the scenario's `end_time`, s.
    pub end_time: Option<f64>,
    /// Accept a checkpoint written by another build ([`checkpoint::read`]).
    pub other_build: bool,
}

/// Continues the run in `dir` from its checkpoint, appending to its outputs, to `end_time` (or
/// the scenario's own). The result is the same, row for row, as a run never interrupted.
pub fn resume(
    dir: &Path,
    options: ResumeOptions,
    progress: &mut dyn FnMut(&Progress<'_>),
    stop: &AtomicBool,
) -> Result<(Scenario, Outcome), RunError> {
    let ResumeOptions {
        end_time,
        other_build,
    } = options;
    let ck =
        checkpoint::read(&dir.join(checkpoint::FILE), other_build).map_err(RunError::Checkpoint)?;
    let mut sc = crate::scenario::parse_str(&ck.scenario_file, &ck.scenario_text, &[])
        .map_err(RunError::Scenario)?;
    let state = ck.run;
    if let Some(t) = end_time {
        if !t.is_finite() {
            return Err(RunError::Scenario(
                sc.error("--end-time", format!("{t} is not a finite time in s")),
            ));
        }
        sc.run.end_time = t;
    }
    let model = Model::from_state(ck.model);
    if sc.run.end_time <= model.system.time() {
        return Err(RunError::Scenario(sc.error(
            "run.end_time",
            format!(
                "{} s is not after the checkpoint at t = {} s; pass --end-time to run further",
                sc.run.end_time,
                model.system.time()
            ),
        )));
    }
    let mut derived = state.derived;
    // As `build::prepare` counts them, from where this run began.
    let start = state.start;
    derived.steps = crate::build::last_step((start.time, start.steps), sc.run.end_time, derived.dt);
    let probes = sc.gas_setup().map(|g| g.probes).unwrap_or_default();
    let writers = Writers::reopen(
        dir,
        &sc.output.track,
        &probes,
        model.coupling.is_some(),
        (
            followed_raceway(&sc, model.coupling.as_ref()),
            scheduled(&sc),
        ),
        (&state.writers, model.system.time()),
    )?;
    let o = &sc.output;
    let at = |interval: f64, next: f64| Schedule::new(interval).map(|s| Schedule { next, ..s });
    let sim = Simulation {
        series: at(o.series_interval, state.next[0]).expect("validated > 0"),
        tracks: at(o.track_interval, state.next[1]).expect("validated > 0"),
        snaps: at(o.snapshot_interval, state.next[2]),
        checkpoints: at(o.checkpoint_interval, state.next[3]),
        sc: sc.clone(),
        model,
        derived,
        out: dir.to_path_buf(),
        writers,
        last_row: state.last_row,
        initial: state.initial,
        particle_steps: state.particle_steps,
        stepping: Duration::from_secs_f64(state.stepping_seconds),
        earlier_wall: state.wall_seconds,
        efficiency: state.efficiency,
        start,
    };
    Ok((sc, sim.drive(progress, stop)?))
}

impl Simulation {
    /// The loop: due outputs at the current time, a checkpoint if due, then one step.
    fn drive(
        mut self,
        progress: &mut dyn FnMut(&Progress<'_>),
        stop: &AtomicBool,
    ) -> Result<Outcome, RunError> {
        let dt = self.derived.dt;
        let started = Instant::now();
        let mut last_report = Instant::now();
        let mut failure = None;
        let (t_started, mut latest) = (self.model.system.time(), RowSummary::default());
        let probe = self.sc.probes.first().map(|p| p.name.clone());
        let plan = Plan::of(&self.sc);
        loop {
            let t = self.model.system.time();
            self.efficiency.observe(
                &plan,
                (&self.model.system, self.model.coupling.as_ref()),
                dt,
            );
            if self.series.due(t, dt) {
                let e = self.model.system.energy();
                latest = self.writers.series_row(
                    &self.model.system,
                    &e,
                    self.model.coupling.as_ref(),
                )?;
                self.last_row = Some(self.model.system.steps());
            }
            if self.tracks.due(t, dt) {
                self.writers.track_rows(&self.model.system)?;
            }
            if self.snaps.as_mut().is_some_and(|s| s.due(t, dt)) {
                self.writers
                    .snapshot(&self.model.system, self.model.coupling.as_ref())?;
            }
            if self.checkpoints.as_mut().is_some_and(|s| s.due(t, dt)) {
                self.checkpoint(started)?;
            }
            if self.model.system.steps() >= self.derived.steps {
                break;
            }
            if stop.load(Ordering::Relaxed) {
                failure = Some(RunError::Interrupted(t));
                break;
            }
            let n = self.model.system.particles.len() as f64;
            let t0 = Instant::now();
            let result = self.model.step(dt);
            self.stepping += t0.elapsed();
            self.particle_steps += n;
            if let Err(e) = result {
                failure = Some(e.into());
                break;
            }
            if last_report.elapsed() > Duration::from_millis(200) {
                last_report = Instant::now();
                progress(&self.progress((t_started, started), latest, probe.as_deref()));
            }
        }
        // A finished or interrupted run can be continued: checkpoint before the end row, which
        // is off the schedule and would not be in a longer run.
        if matches!(failure, None | Some(RunError::Interrupted(_))) {
            self.checkpoint(started)?;
        }
        if self.last_row != Some(self.model.system.steps()) {
            let e = self.model.system.energy();
            self.writers
                .series_row(&self.model.system, &e, self.model.coupling.as_ref())?;
        }
        self.writers.flush()?;
        let (coupling_seconds, sola_seconds) = self
            .model
            .coupling
            .as_ref()
            .map_or((0.0, 0.0), |c| c.timing().map(|d| d.as_secs_f64()).into());
        let outcome = Outcome {
            steps: self.model.system.steps() - self.start.steps,
            wall_seconds: self.earlier_wall + started.elapsed().as_secs_f64(),
            particle_steps_per_second: self.particle_steps / self.stepping.as_secs_f64().max(1e-12),
            initial: self.initial,
            last: self.model.system.energy(),
            dem_seconds: self.stepping.as_secs_f64() - coupling_seconds - sola_seconds,
            coupling_seconds,
            sola_seconds,
        };
        write_summary(
            &self.out,
            &self.sc,
            &self.derived,
            (&self.model.system, self.model.coupling.as_ref()),
            (&outcome, &self.efficiency, &plan),
            self.start,
            failure.as_ref(),
        )?;
        match failure {
            Some(e) => Err(e),
            None => Ok(outcome),
        }
    }

    /// Where the run stands, for its progress bar or log line: `since` is the simulated time and
    /// the wall clock at which this process took it up.
    fn progress<'a>(
        &self,
        since: (f64, Instant),
        latest: RowSummary,
        probe: Option<&'a str>,
    ) -> Progress<'a> {
        let time = self.model.system.time();
        Progress {
            time,
            end_time: self.sc.run.end_time,
            particle_steps_per_second: self.particle_steps / self.stepping.as_secs_f64().max(1e-12),
            simulated_per_wall_second: (time - since.0)
                / since.1.elapsed().as_secs_f64().max(1e-12),
            particles: self.model.system.particles.len(),
            latest,
            probe,
        }
    }

    /// Writes `checkpoint.bin` for the state between two steps.
    fn checkpoint(&mut self, started: Instant) -> Result<(), RunError> {
        let run = LoopState {
            next: [
                self.series.next,
                self.tracks.next,
                self.snaps.as_ref().map_or(0.0, |s| s.next),
                self.checkpoints.as_ref().map_or(0.0, |s| s.next),
            ],
            last_row: self.last_row,
            writers: self.writers.state()?,
            initial: self.initial,
            particle_steps: self.particle_steps,
            stepping_seconds: self.stepping.as_secs_f64(),
            wall_seconds: self.earlier_wall + started.elapsed().as_secs_f64(),
            derived: self.derived.clone(),
            efficiency: self.efficiency.clone(),
            start: self.start,
        };
        let ck = CheckpointRef {
            scenario_text: self.sc.text(),
            scenario_file: self.sc.file_label(),
            model: self.model.state(),
            run: &run,
        };
        // A checkpoint the run cannot write is output it failed to write (exit 1), not bad input.
        checkpoint::write(&self.out.join(checkpoint::FILE), &ck).map_err(|e| match e {
            CheckpointError::Io(path, source) => RunError::Output(OutputError { path, source }),
            other => RunError::Checkpoint(other),
        })
    }
}

/// Whether a tuyere follows a schedule, so that `series.csv` records the blast volume.
fn scheduled(sc: &Scenario) -> bool {
    (sc.gas.iter().flat_map(|g| &g.inlet)).any(|i| i.is_tuyere() && i.schedule.is_some())
}

/// The opening whose raceway `series.csv` follows, with the cavity's voidage threshold.
fn followed_raceway(sc: &Scenario, c: Option<&Coupling>) -> Option<(raceway::Opening, f64)> {
    let opening = raceway::followed(c?.gas().boundary_conditions())?;
    Some((opening, sc.output.raceway_voidage))
}

/// A measured estimate of a run's wall time (for `raceway check`).
#[derive(Debug, Clone, Copy)]
pub struct WallEstimate {
    /// Steps timed, and their mean wall time, s.
    pub steps_timed: u64,
    pub seconds_per_step: f64,
    /// Gas steps among the timed steps; 0 with a gas means its cost is not in the figure.
    pub gas_steps_timed: u64,
    /// The whole run at that rate, s.
    pub total_seconds: f64,
}

/// Steps the prepared model and extrapolates its wall time per step to the run's steps. A
/// warm-up of one gas step and 20 DEM steps is not timed: the first neighbour build, the gas's
/// first pressure solve from rest and the thread pool's start cost far more than a step of the
/// run. Then the steps are timed until three more gas steps have been taken (a gas step falls
/// every few to a hundred DEM steps, and it must be in the mix) or `budget` has passed. The
/// warm-up has a third of `budget` and the timing the rest, at least one step: a quiet gas
/// before its blast may step only every hundred DEM steps, more than a slow machine takes in
/// the whole budget. The steps timed stand for the whole run: a loose fill is cheaper than the
/// bed it packs into, and a gas before its blast takes fewer steps than a blown one, so for
/// such a scenario this is a lower bound.
pub fn estimate_wall_time(prepared: Prepared, budget: Duration) -> Result<WallEstimate, RunError> {
    let Prepared {
        mut model, derived, ..
    } = prepared;
    let dt = derived.dt;
    let remaining = derived.steps.saturating_sub(model.system.steps());
    let gas_steps = |m: &Model| m.coupling.as_ref().map(|c| c.gas_steps().0);
    let mut taken = 0;
    // Steps until `gas` more gas steps (any, without a gas) and at least `at_least` DEM steps,
    // or until `within` has passed, but at least `min` steps.
    let mut until = |gas: u64, at_least: u64, within: Duration, min: u64| {
        let (started, gas0, mut n) = (Instant::now(), gas_steps(&model), 0u64);
        while taken < remaining {
            let done_gas = gas_steps(&model).zip(gas0).map_or(gas, |(g, g0)| g - g0);
            let enough = n >= at_least && done_gas >= gas;
            if n >= min && (enough || started.elapsed() >= within) {
                break;
            }
            model.step(dt)?;
            (taken, n) = (taken + 1, n + 1);
        }
        let gas_taken = gas_steps(&model).zip(gas0).map_or(0, |(g, g0)| g - g0);
        Ok::<_, RunError>((n, gas_taken, started.elapsed()))
    };
    until(1, 20, budget / 3, 0)?;
    let (timed, gas_timed, elapsed) = until(3, 20, budget - budget / 3, 1)?;
    let per_step = elapsed.as_secs_f64() / timed.max(1) as f64;
    Ok(WallEstimate {
        steps_timed: timed,
        seconds_per_step: per_step,
        gas_steps_timed: gas_timed,
        total_seconds: per_step * remaining as f64,
    })
}

fn write_summary(
    out: &Path,
    sc: &Scenario,
    derived: &Derived,
    (system, coupling): (&dem::System, Option<&Coupling>),
    (o, efficiency, plan): (&Outcome, &Recorder, &Plan),
    start: RunStart,
    failure: Option<&RunError>,
) -> Result<(), OutputError> {
    let eta = efficiency.report(plan, system, coupling);
    // `"initial"` fixed beds are resolved when the blast starts: report what the gas saw.
    let mut derived = derived.clone();
    if let Some(c) = coupling {
        derived.fixed_bed_voidage = c.fixed_bed_voidage();
    }
    let released = o.initial.kinetic() + o.initial.potential + o.initial.elastic
        - (o.last.kinetic() + o.last.potential + o.last.elastic);
    let gas = coupling.map(|c| {
        let (steps, sweeps) = c.gas_steps();
        json!({
            "gas_steps": steps,
            "pressure_sweeps_per_gas_step": sweeps as f64 / steps.max(1) as f64,
            "dem_steps_per_gas_step": o.steps as f64 / steps.max(1) as f64,
            "unconverged_gas_steps": c.unconverged_steps(),
            "blast_energy": c.blast_energy(),
            "gas_work": o.last.external_work,
        })
    });
    let summary = json!({
        "status": match failure {
            None => "completed",
            Some(RunError::Interrupted(_)) => "interrupted",
            Some(_) => "diverged",
        },
        "error": failure.map(|d| d.to_string()),
        "steps": o.steps,
        "dt": derived.dt,
        "end_time": system.time(),
        "wall_seconds": o.wall_seconds,
        "particle_steps_per_second": o.particle_steps_per_second,
        "timing": {
            "dem_seconds": o.dem_seconds,
            "coupling_seconds": o.coupling_seconds,
            "sola_seconds": o.sola_seconds,
        },
        "particles": system.particles.len(),
        "particles_lost": system.lost(),
        "neighbour_builds": system.neighbour_builds() - start.neighbour_builds,
        "neighbour_pairs": system.pair_count(),
        "memory_bytes_per_particle": system.memory_bytes() as f64 / system.particles.len().max(1) as f64,
        "energy": {
            "initial_total": o.initial.total(),
            "final_total": o.last.total(),
            "released": released,
            "closure_error": o.last.total() - o.initial.total(),
        },
        "gas": gas,
        "efficiency": eta.efficiency,
        "efficiency_window": eta.window,
        "efficiency_reason": eta.reason,
        "efficiency_ledger": eta.ledger,
        "derived": &derived,
        // With its defaults written out, so that a later build reads this build's defaults.
        "scenario": sc.resolved(),
    });
    write_json(&out.join("summary.json"), &summary)
}
