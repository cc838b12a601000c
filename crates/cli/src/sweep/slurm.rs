//! `--emit slurm`: the study as a Slurm job array, one task per case, each doing what the local
//! sweep does for it (skip when completed, resume from a checkpoint, else run; then analyse),
//! and a job for the shared preparation that the array waits on. `raceway sweep` run afterwards
//! on the same directory collects the results, skipping the completed cases.

use super::plan::Plan;
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

/// CPUs (threads) of each task; the scripts say to edit it to the cluster's nodes.
const CPUS_PER_TASK: usize = 8;

/// Writes `DIR/sweep.slurm` (and `DIR/prep.slurm` when the preparation is shared) and prints how
/// to submit them. Nothing runs.
pub fn emit(plan: &Plan, exe: &Path) -> ExitCode {
    let written = std::fs::create_dir_all(&plan.out).and_then(|()| {
        let sweep = plan.out.join("sweep.slurm");
        std::fs::write(&sweep, sweep_script(plan, exe))?;
        let prep = plan.out.join("prep.slurm");
        if plan.prep.is_some() {
            std::fs::write(&prep, prep_script(plan, exe))?;
        }
        Ok((sweep, prep))
    });
    let (sweep, prep) = match written {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", plan.out.display());
            return ExitCode::from(1);
        }
    };
    let (sweep, prep) = (sh(&sweep.to_string_lossy()), sh(&prep.to_string_lossy()));
    println!("wrote {sweep} ({} tasks)", plan.cases.len());
    if plan.prep.is_some() {
        println!("wrote {prep} (the shared preparation; the array waits for it)");
        println!("submit with:");
        println!("  jid=$(sbatch --parsable {prep}); sbatch --dependency=afterok:$jid {sweep}");
    } else {
        if let Some(why) = &plan.not_shared {
            println!(
                "preparation not shared: {why}; each case runs {}",
                super::own_start(plan)
            );
        }
        println!("submit with:");
        println!("  sbatch {sweep}");
    }
    println!(
        "then collect the results with: raceway sweep {} --out {} (it skips the completed cases)",
        sh(&plan.spec.file),
        sh(&plan.out.to_string_lossy())
    );
    ExitCode::SUCCESS
}

/// `s` as one bash word: single-quoted, with each `'` closed, escaped and reopened.
pub fn sh(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-+=.,/:@%".contains(c));
    if plain {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn words(args: &[String]) -> String {
    args.iter().map(|a| sh(a)).collect::<Vec<_>>().join(" ")
}

/// The lines every script begins with: the job's name, its CPUs and log, and the programs.
fn header(plan: &Plan, exe: &Path, job: &str, array: Option<usize>) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(
        s,
        "# Written by `raceway sweep {} --emit slurm`; see docs/sweep.md.",
        plan.spec.file
    );
    let _ = writeln!(s, "#SBATCH --job-name={}", slurm_safe(job));
    if let Some(n) = array {
        let _ = writeln!(s, "#SBATCH --array=0-{}", n.saturating_sub(1));
    }
    let _ = writeln!(
        s,
        "# The threads of each run; edit to suit the nodes (a case scales to about 8-16).\n\
         #SBATCH --cpus-per-task={CPUS_PER_TASK}\n\
         # Add a time limit that fits one case: an interrupted case resumes when submitted again.\n\
         ##SBATCH --time=24:00:00"
    );
    // Slurm reads #SBATCH lines itself, without a shell: only a plain path can go there.
    let log = plan.out.to_string_lossy();
    if slurm_safe(&log) == log {
        let name = if array.is_some() { "%x-%A_%a" } else { "%x-%j" };
        let _ = writeln!(s, "#SBATCH --output={log}/slurm-{name}.out");
    }
    let _ = writeln!(
        s,
        "set -euo pipefail\n\
         raceway=${{RACEWAY:-{}}}\n\
         threads=${{SLURM_CPUS_PER_TASK:-{CPUS_PER_TASK}}}\n\
         base={}\n\
         out={}\n\
         \n\
         completed() {{ [ -f \"$1/summary.json\" ] && grep -q '\"status\": *\"completed\"' \"$1/summary.json\"; }}\n",
        sh(&exe.to_string_lossy()),
        sh(&plan.base.to_string_lossy()),
        sh(&plan.out.to_string_lossy()),
    );
    s
}

/// Characters Slurm takes in a job name or path of an `#SBATCH` line (no spaces, no `%`).
fn slurm_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-+.,/:".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Skip when completed, resume from a checkpoint, else run afresh with `--force`, which clears
/// what an earlier attempt left but for its `run.log`, under the run's own lock (as the local
/// sweep does): the body of both scripts. `$dir`, `$end` and the array `set_args` are set before
/// it. With `--other-build` the resume goes on from another build's checkpoint.
fn run_or_resume(plan: &Plan) -> String {
    let other = if plan.other_build {
        " --other-build"
    } else {
        ""
    };
    format!(
        r#"mkdir -p "$dir"
if completed "$dir"; then
  echo "$dir: completed already"
elif [ -f "$dir/checkpoint.bin" ]; then
  "$raceway" resume "$dir" --end-time "$end"{other} --threads "$threads" --quiet >>"$dir/run.log" 2>&1
else
  "$raceway" run "$base" --out "$dir" --force "${{set_args[@]}}" --threads "$threads" --quiet >>"$dir/run.log" 2>&1
fi
"#
    )
}

/// `prep.slurm`: the base with `[set]` to the blast start.
fn prep_script(plan: &Plan, exe: &Path) -> String {
    let Some(prep) = &plan.prep else {
        return String::new();
    };
    let mut s = header(plan, exe, &format!("{}-prep", plan.spec.name), None);
    let sets: Vec<String> = prep
        .sets
        .iter()
        .flat_map(|a| ["--set".to_owned(), a.clone()])
        .collect();
    let _ = writeln!(
        s,
        "dir=\"$out/prep\"\nend={}\nset_args=({})\n{}",
        prep.end_time,
        words(&sets),
        run_or_resume(plan)
    );
    s
}

/// `sweep.slurm`: one task per case, run or resumed, then analysed with the study's options.
fn sweep_script(plan: &Plan, exe: &Path) -> String {
    let mut s = header(plan, exe, &plan.spec.name, Some(plan.cases.len()));
    s.push_str("# The cases, their end times and their --set arguments (sets_<task>).\ncases=(\n");
    for c in &plan.cases {
        let _ = writeln!(s, "  {}", sh(&c.name));
    }
    s.push_str(")\nends=(");
    let ends: Vec<String> = plan.cases.iter().map(|c| c.end_time.to_string()).collect();
    let _ = writeln!(s, "{})", ends.join(" "));
    for (i, c) in plan.cases.iter().enumerate() {
        let sets: Vec<String> = c
            .sets
            .iter()
            .flat_map(|a| ["--set".to_owned(), a.clone()])
            .collect();
        let _ = writeln!(s, "sets_{i}=({})", words(&sets));
    }
    let _ = writeln!(
        s,
        "\ni=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}}\n\
         dir=\"$out/cases/${{cases[$i]}}\"\n\
         end=${{ends[$i]}}\n\
         sets_var=\"sets_${{i}}[@]\"\n\
         set_args=(\"${{!sets_var}}\")\n\
         {}\"$raceway\" analyze \"$dir\" {} >>\"$dir/run.log\" 2>&1",
        run_or_resume(plan),
        words(&analyze_args(plan))
    );
    s
}

/// The options of `raceway analyze` that give each case the study's analysis.
fn analyze_args(plan: &Plan) -> Vec<String> {
    let a = &plan.spec.analysis;
    let mut args = Vec::new();
    let mut opt = |name: &str, v: Option<String>| {
        if let Some(v) = v {
            args.extend([name.to_owned(), v]);
        }
    };
    opt("--cutoff", plan.cutoff.map(|c| c.to_string()));
    opt("--from", a.from.map(|t| t.to_string()));
    opt("--to", a.to.map(|t| t.to_string()));
    opt("--probe", a.probe.clone());
    for t in &a.threshold_args {
        args.extend(["--threshold".to_owned(), t.clone()]);
    }
    args
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting() {
        assert_eq!(sh("run.end_time=3.6"), "run.end_time=3.6");
        assert_eq!(sh("a b"), "'a b'");
        assert_eq!(sh("it's"), r"'it'\''s'");
        assert_eq!(sh(""), "''");
        assert_eq!(sh("k=\"x-\""), "'k=\"x-\"'");
        assert_eq!(sh("$HOME"), "'$HOME'");
    }
}
