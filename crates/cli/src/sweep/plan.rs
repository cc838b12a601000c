//! From a checked sweep file to the study: its cases, each validated against the base scenario,
//! whether they can share one preparation, and the one cutoff of every analysis.

use super::spec::{case_keys, related, Spec, SpecError};
use sim::scenario::{self, Scenario, ScenarioError};
use std::path::{Path, PathBuf};

/// The folder of every case under the study's directory.
pub const CASES: &str = "cases";
/// The folder of the shared preparation.
pub const PREP: &str = "prep";

/// A study ready to run.
#[derive(Debug, Clone)]
pub struct Plan {
    pub spec: Spec,
    /// The study's directory, absolute (children and Slurm tasks may run elsewhere).
    pub out: PathBuf,
    /// The base scenario, absolute.
    pub base: PathBuf,
    pub cases: Vec<CasePlan>,
    /// The shared preparation, if the axes allow one.
    pub prep: Option<Prep>,
    /// Why there is no shared preparation.
    pub not_shared: Option<String>,
    /// Hz: one cutoff for every case, so that their long-term shares compare; `None` only
    /// without a tuyere (each case then falls back on its own window).
    pub cutoff: Option<f64>,
    /// How the cutoff was chosen, for the user.
    pub cutoff_basis: String,
    /// `--other-build`: resumes go on from checkpoints another build wrote.
    pub other_build: bool,
}

/// One case: a point of the grid.
#[derive(Debug, Clone)]
pub struct CasePlan {
    /// Its directory name under `cases/`.
    pub name: String,
    /// Its value on each axis, as written.
    pub labels: Vec<String>,
    /// Every `--set` of its run: `[set]`, its axis values, and the prepared bed when shared.
    pub sets: Vec<String>,
    /// Simulated time it starts from (the blast start when the preparation is shared) and runs
    /// to, s.
    pub start_time: f64,
    pub end_time: f64,
    /// Its scenario as loaded, before any prepared bed: what a run kept from before must match.
    pub scenario: Scenario,
}

/// The shared preparation: the base with `[set]`, run to the blast start.
#[derive(Debug, Clone)]
pub struct Prep {
    pub sets: Vec<String>,
    pub end_time: f64,
    pub scenario: Scenario,
}

impl Plan {
    pub fn case_dir(&self, case: &CasePlan) -> PathBuf {
        self.out.join(CASES).join(&case.name)
    }

    pub fn prep_dir(&self) -> PathBuf {
        self.out.join(PREP)
    }

    /// The axes for the study's table.
    pub fn axes(&self) -> Vec<analysis::study::Axis> {
        self.spec
            .axes
            .iter()
            .map(|a| analysis::study::Axis {
                key: a.key.clone(),
                values: a.labels.clone(),
            })
            .collect()
    }
}

/// Checks every case against the base scenario and plans the study in `out` (default
/// `runs/<name>`). Nothing is written.
pub fn build(spec: Spec, out: Option<&Path>) -> Result<Plan, SpecError> {
    let set_args: Vec<String> = spec.sets.iter().map(|s| s.arg()).collect();
    let base_sc = scenario::load(&spec.base, &set_args).map_err(|e| blame_base(&spec, &e))?;
    let cases = cases(&spec, &set_args)?;
    let base = std::fs::canonicalize(&spec.base)
        .map_err(|e| spec.error("base", format!("{}: {e}", spec.base.display())))?;
    let out = out.map_or_else(|| Path::new("runs").join(&spec.name), Path::to_path_buf);
    let out = std::path::absolute(&out)
        .map_err(|e| spec.error("--out", format!("{}: {e}", out.display())))?;
    let (cutoff, cutoff_basis) = study_cutoff(&spec, &base_sc);
    let mut plan = Plan {
        spec,
        out,
        base,
        cases,
        prep: None,
        not_shared: None,
        cutoff,
        cutoff_basis,
        other_build: false,
    };
    match shared_start(&plan.spec, &base_sc) {
        Ok(start) => share(&mut plan, start)?,
        Err(why) => plan.not_shared = Some(why),
    }
    Ok(plan)
}

/// The full grid in row-major order of the axes, each case loaded to check it.
fn cases(spec: &Spec, set_args: &[String]) -> Result<Vec<CasePlan>, SpecError> {
    let n: usize = spec.axes.iter().map(|a| a.values.len()).product();
    let mut out: Vec<CasePlan> = Vec::with_capacity(n);
    for k in 0..n {
        let mut rest = k;
        let mut pick = vec![0; spec.axes.len()];
        for (i, a) in spec.axes.iter().enumerate().rev() {
            pick[i] = rest % a.values.len();
            rest /= a.values.len();
        }
        let mut sets = set_args.to_vec();
        let mut labels = Vec::new();
        for (a, &j) in spec.axes.iter().zip(&pick) {
            sets.extend(a.args(j));
            labels.push(a.labels[j].clone());
        }
        let mut name = case_name(spec, &labels);
        if out.iter().any(|c| c.name == name) {
            name = format!("{name}_{k}");
        }
        let sc = scenario::load(&spec.base, &sets).map_err(|e| blame_case(spec, &name, &e))?;
        out.push(CasePlan {
            name,
            labels,
            sets,
            start_time: 0.0,
            end_time: sc.run.end_time,
            scenario: sc,
        });
    }
    Ok(out)
}

/// `diameter-0.008_blast_volume-0.0133`: the last segment of each key (two when the last is an
/// index, `center.2`) and the value, in characters that are safe in a path and in a shell.
fn case_name(spec: &Spec, labels: &[String]) -> String {
    let parts: Vec<String> = spec
        .axes
        .iter()
        .zip(labels)
        .map(|(a, v)| {
            let segs: Vec<&str> = a.key.split('.').collect();
            let take = match segs.as_slice() {
                [.., _, last] if last.parse::<usize>().is_ok() => 2,
                _ => 1,
            };
            let key = segs[segs.len().saturating_sub(take)..].join(".");
            format!("{}-{}", safe(&key), safe(v))
        })
        .collect();
    let name = parts.join("_");
    // File names are limited to 255 bytes; a long grid point keeps its start (the suffix added
    // on a clash keeps it unique).
    name.chars().take(200).collect()
}

/// Letters, digits and `._+-` kept; every run of anything else becomes one `-` between them.
fn safe(s: &str) -> String {
    let mut out = String::new();
    let mut gap = false;
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || "._+-".contains(c) {
            if gap && !out.is_empty() {
                out.push('-');
            }
            out.push(c);
            gap = false;
        } else {
            gap = true;
        }
    }
    if out.is_empty() {
        out.push('x');
    }
    out
}

/// A base that does not load: blamed on the `[set]` key it is about, else on `base`.
fn blame_base(spec: &Spec, e: &ScenarioError) -> SpecError {
    let set = e
        .key
        .as_deref()
        .and_then(|k| spec.sets.iter().find(|s| related(&s.key, k)));
    match set {
        Some(s) => spec.error(format!("[set] {}", s.key), e.to_string()),
        None => spec.error("base", e.to_string()),
    }
}

/// A case that does not load: blamed on the axis or follower its key is about (the very key if
/// one is, else the deepest related one), else on the case.
fn blame_case(spec: &Spec, name: &str, e: &ScenarioError) -> SpecError {
    let keys = case_keys(&spec.axes);
    let blamed = e.key.as_deref().and_then(|k| {
        let exact = keys.iter().find(|(_, key)| *key == k);
        exact.or_else(|| {
            keys.iter()
                .filter(|(_, key)| related(key, k))
                .max_by_key(|(_, key)| key.split('.').count())
        })
    });
    match blamed {
        Some((section, key)) => spec.error(format!("{section} {key}"), e.to_string()),
        None => spec.error(format!("case {name}"), e.to_string()),
    }
}

/// The `[analysis]` cutoff, else 1/4·√(|g|/D_T) of the base scenario's first tuyere (the
/// default of `raceway analyze` for that tuyere): one value for every case, so that a case with
/// a wider tuyere is not judged on a different band.
fn study_cutoff(spec: &Spec, base: &Scenario) -> (Option<f64>, String) {
    if let Some(c) = spec.analysis.cutoff {
        return (Some(c), "given in [analysis]".to_owned());
    }
    let tuyere = base
        .gas
        .as_ref()
        .and_then(|g| g.inlet.iter().find(|i| i.is_tuyere()))
        .and_then(|i| i.diameter);
    let g = base.domain.gravity;
    let g = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    match tuyere {
        Some(d) if g > 0.0 => (
            Some(analysis::scale::default_cutoff(d, g)),
            format!("1/4·sqrt(|g|/D_T) with the base's first tuyere, D_T = {d} m, for every case"),
        ),
        _ => (
            None,
            "no tuyere or no gravity in the base: each case chooses its own".to_owned(),
        ),
    }
}

/// Whether a key matters only once the blast is on: the tuyeres' and inlets' flow, the end and
/// the outputs. Any other key (the bed, the contact law, the gas grid, an inlet's `start`)
/// changes the particles before the blast, and each case must then prepare its own bed.
pub(super) fn after_blast(key: &str) -> bool {
    const INLET: [&str; 6] = [
        "diameter",
        "blast_volume",
        "velocity",
        "temperature",
        "ramp",
        "center",
    ];
    let s: Vec<&str> = key.split('.').collect();
    match s.as_slice() {
        ["run", "end_time"] => true,
        ["output", ..] => true,
        ["gas", "inlet", i, field, ..] => i.parse::<usize>().is_ok() && INLET.contains(field),
        _ => false,
    }
}

/// The blast start the cases can share a preparation up to, or why they cannot.
fn shared_start(spec: &Spec, base: &Scenario) -> Result<f64, String> {
    for a in &spec.axes {
        if let Some(k) = a.keys().find(|k| !after_blast(k)) {
            let what = if k == a.key { "axis" } else { "follower" };
            return Err(format!(
                "the {what} `{k}` may change the bed before the blast starts"
            ));
        }
    }
    if base.particles.from_checkpoint.is_some() {
        return Err("the base starts from a prepared bed (particles.from_checkpoint)".into());
    }
    let start = base
        .gas
        .as_ref()
        .and_then(|g| g.inlet.iter().map(|i| i.start).reduce(f64::min));
    match start {
        None => Err("the base has no gas inlet".into()),
        Some(t) if t <= 0.0 => Err("the blast starts at t = 0".into()),
        Some(t) => Ok(t),
    }
}

/// Plans the preparation to `start` and points every case at its checkpoint.
fn share(plan: &mut Plan, start: f64) -> Result<(), SpecError> {
    let end = toml::Value::Float(start).to_string();
    // `[set]` without its own end time, which the cases keep.
    let mut sets: Vec<String> = plan
        .spec
        .sets
        .iter()
        .filter(|s| s.key != "run.end_time")
        .map(|s| s.arg())
        .collect();
    sets.push(format!("run.end_time={end}"));
    let scenario = scenario::load(&plan.spec.base, &sets).map_err(|e| {
        plan.spec
            .error("base", format!("the preparation to the blast start: {e}"))
    })?;
    let checkpoint = plan.prep_dir().join(sim::checkpoint::FILE);
    let bed = toml::Value::String(checkpoint.to_string_lossy().into_owned()).to_string();
    for c in &mut plan.cases {
        if c.end_time <= start {
            let key = case_keys(&plan.spec.axes)
                .into_iter()
                .find(|(_, k)| *k == "run.end_time")
                .map_or("[set] run.end_time".to_owned(), |(section, k)| {
                    format!("{section} {k}")
                });
            return Err(plan.spec.error(
                key,
                format!(
                    "case {}: {} s is not after the blast start at {start} s",
                    c.name, c.end_time
                ),
            ));
        }
        c.sets.push(format!("particles.from_checkpoint={bed}"));
        c.start_time = start;
    }
    plan.prep = Some(Prep {
        sets,
        end_time: start,
        scenario,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_safe() {
        assert_eq!(safe("0.008"), "0.008");
        assert_eq!(safe("[0.0, 0.025, 0.105]"), "0.0-0.025-0.105");
        assert_eq!(safe("a/b c"), "a-b-c");
        assert_eq!(safe("\"\""), "x");
    }

    #[test]
    fn the_whitelist() {
        assert!(after_blast("gas.inlet.0.diameter"));
        assert!(after_blast("gas.inlet.1.center.2"));
        assert!(after_blast("output.snapshot_interval"));
        assert!(after_blast("run.end_time"));
        assert!(!after_blast("gas.inlet.0.start"));
        assert!(!after_blast("gas.inlet.x.diameter"));
        assert!(!after_blast("run.dt"));
        assert!(!after_blast("particles.diameter"));
    }
}
