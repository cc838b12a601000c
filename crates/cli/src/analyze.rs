//! `raceway analyze RUN_DIR`: the verdict, statistics, plots and report of one run.

use analysis::words::counted;
use analysis::{analyze_and_write, Analysis, Options, Thresholds};
use std::path::Path;
use std::process::ExitCode;

/// The command's options, as clap parsed them.
pub struct Args<'a> {
    pub dir: &'a Path,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub cutoff: Option<f64>,
    pub probe: Option<String>,
    pub thresholds: &'a [String],
    pub pictures: Option<Vec<f64>>,
}

/// The analysis options from the command line; a bad `--threshold` is exit status 2.
pub fn options(args: &Args) -> Result<Options, ExitCode> {
    let mut thresholds = Thresholds::default();
    for t in args.thresholds {
        thresholds.set(t).map_err(|e| {
            eprintln!("error: --threshold {e}");
            ExitCode::from(2)
        })?;
    }
    Ok(Options {
        from: args.from,
        to: args.to,
        cutoff: args.cutoff,
        probe: args.probe.clone(),
        thresholds,
        pictures: args.pictures.clone(),
    })
}

pub fn command(args: &Args) -> ExitCode {
    let opts = match options(args) {
        Ok(o) => o,
        Err(code) => return code,
    };
    if !args.dir.join("series.csv").exists() && !args.dir.is_dir() {
        eprintln!("error: {}: no such run directory", args.dir.display());
        return ExitCode::from(2);
    }
    match analyze_and_write(args.dir, &opts) {
        Ok(a) => {
            print_summary(&a);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// A few lines for the terminal; the last one begins with `verdict:`.
fn print_summary(a: &Analysis) {
    let line = |label: &str, value: String| println!("{label:<22}{value}");
    line(
        "window",
        format!(
            "{:.4} to {:.4} s ({} samples)",
            a.window[0], a.window[1], a.samples
        ),
    );
    line("cutoff", format!("{:.3} Hz ({})", a.cutoff, a.cutoff_basis));
    if let (Some(p), Some(name)) = (&a.pressure, &a.probe) {
        line(
            &format!("pressure_{name}"),
            format!(
                "{:.1} ± {:.1} Pa, long-term share {:.2}, periods {}",
                p.mean,
                p.std,
                p.long_term_share,
                periods(&p.dominant_periods)
            ),
        );
    }
    if a.probes.len() > 1 {
        let each: Vec<String> = a
            .probes
            .iter()
            .map(|p| {
                let word = if p.long_term { "long-term" } else { "none" };
                format!(
                    "{} {:.0}%, {:.1}% ({word})",
                    p.name,
                    100.0 * p.long_term_share,
                    100.0 * p.long_term_amplitude
                )
            })
            .collect();
        line(
            "every probe",
            format!("{} (long-term share, amplitude)", each.join("; ")),
        );
    }
    let k = &a.kinetic_energy;
    line(
        "kinetic energy",
        format!(
            "{:.4e} ± {:.2e} J, long-term share {:.2}, periods {}",
            k.mean,
            k.std,
            k.long_term_share,
            periods(&k.dominant_periods)
        ),
    );
    if let Some(r) = a.pressure_kinetic_correlation {
        line("p-KE correlation", format!("{r:+.2} (long-term parts)"));
    }
    if let Some(r) = &a.raceway {
        let nomura = r
            .depth_over_nomura
            .map_or(String::new(), |x| format!(", {x:.2} of Nomura's"));
        line(
            "raceway",
            format!(
                "depth {:.1} ± {:.1} mm{nomura}, height {:.1} mm, open {:.0}% of the time, \
                 {}",
                1e3 * r.depth_mean,
                1e3 * r.depth_std,
                1e3 * r.height_mean,
                100.0 * r.open_fraction,
                match (r.roof_falls.count, r.roof_falls.mean_interval) {
                    (n, Some(p)) => format!("{n} roof falls, every {p:.2} s"),
                    (n, _) => counted(n, "1 roof fall", "roof falls"),
                }
            ),
        );
        if let Some(words) = r.roof_falls.across() {
            line("across a fall", words);
        }
    }
    if let Some(mean) = a.burden_mean_descent {
        let travel = a
            .burden_travel
            .map_or(String::new(), |t| format!(" ({t:.2} particle diameters)"));
        let stops = a.burden.as_ref().map_or_else(
            || "stoppages not judged".to_owned(),
            |b| {
                format!(
                    "{} stoppages, stopped {:.0}% of the time",
                    b.stoppages,
                    100.0 * b.stopped_fraction
                )
            },
        );
        line(
            "burden",
            format!("descent {:.2} mm/s{travel}, {stops}", 1e3 * mean),
        );
    }
    if let Some(eta) = a.efficiency {
        line("efficiency", format!("{eta:.4e} (eq. 17 over the window)"));
    }
    for r in &a.reasons {
        println!("  - {r}");
    }
    for c in &a.caveats {
        println!("  caveat: {c}");
    }
    println!("verdict: {}", a.verdict);
}

fn periods(p: &[f64]) -> String {
    if p.is_empty() {
        return "none".to_owned();
    }
    let s: Vec<String> = p.iter().map(|t| format!("{t:.3}")).collect();
    format!("{} s", s.join(", "))
}
