//! What a run shows while it goes: a progress bar on a terminal; off one (a batch job, nohup),
//! a log line at a fixed wall-clock interval, as LIGGGHTS's thermo output does.

use indicatif::{ProgressBar, ProgressStyle};
use sim::run::Progress;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Default wall-clock interval between two log lines, s.
pub const DEFAULT_LOG_INTERVAL: f64 = 60.0;

pub enum Reporter {
    Bar(ProgressBar),
    Log { every: Duration, last: Instant },
    Silent,
}

impl Reporter {
    /// A bar when stderr is a terminal, else log lines every `log_interval` s (0: none); nothing
    /// with `quiet`.
    pub fn new(quiet: bool, log_interval: f64) -> Reporter {
        if quiet {
            return Reporter::Silent;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {msg} ETA {eta}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            return Reporter::Bar(bar);
        }
        if log_interval > 0.0 {
            Reporter::Log {
                every: Duration::from_secs_f64(log_interval),
                last: Instant::now(),
            }
        } else {
            Reporter::Silent
        }
    }

    pub fn show(&mut self, p: &Progress<'_>) {
        match self {
            Reporter::Bar(bar) => {
                bar.set_position((1000.0 * p.time / p.end_time) as u64);
                bar.set_message(format!(
                    "t = {:.4}/{} s, {:.2e} particle-steps/s",
                    p.time, p.end_time, p.particle_steps_per_second
                ));
            }
            Reporter::Log { every, last } => {
                if last.elapsed() >= *every {
                    *last = Instant::now();
                    eprintln!("{}", log_line(p));
                }
            }
            Reporter::Silent => {}
        }
    }

    pub fn finish(&self) {
        if let Reporter::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }
}

/// One log line: simulated time, particles, kinetic energy, the first probe's pressure, the
/// raceway's depth, throughput and the time left.
pub fn log_line(p: &Progress<'_>) -> String {
    let mut line = format!(
        "t {:.4}/{} s  particles {}  KE {:.4e} J",
        p.time, p.end_time, p.particles, p.latest.kinetic_energy
    );
    if let (Some(name), Some(pressure)) = (p.probe, p.latest.pressure) {
        line.push_str(&format!("  p_{name} {pressure:.1} Pa"));
    }
    if let Some(d) = p.latest.raceway_depth {
        line.push_str(&format!("  raceway {:.1} mm", 1e3 * d));
    }
    line.push_str(&format!(
        "  {:.3e} particle-steps/s  {:.3} simulated s/h  ETA {}",
        p.particle_steps_per_second,
        3600.0 * p.simulated_per_wall_second,
        eta(p)
    ));
    line
}

/// The wall time left at the rate so far, as h:mm:ss.
fn eta(p: &Progress<'_>) -> String {
    if p.simulated_per_wall_second <= 0.0 {
        return "unknown".to_owned();
    }
    let s = ((p.end_time - p.time).max(0.0) / p.simulated_per_wall_second).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::output::RowSummary;

    #[test]
    fn log_line_has_the_numbers() {
        let p = Progress {
            time: 1.0,
            end_time: 3.0,
            particle_steps_per_second: 5.0e6,
            simulated_per_wall_second: 1e-3,
            particles: 60000,
            latest: RowSummary {
                kinetic_energy: 0.08,
                pressure: Some(1811.0),
                raceway_depth: Some(0.079),
            },
            probe: Some("tap"),
        };
        let line = log_line(&p);
        for part in [
            "t 1.0000/3 s",
            "60000",
            "8.0000e-2 J",
            "p_tap 1811.0 Pa",
            "raceway 79.0 mm",
        ] {
            assert!(line.contains(part), "{line}");
        }
        // 2 simulated seconds at 1e-3 per wall second: 2000 s.
        assert!(line.ends_with("ETA 0:33:20"), "{line}");
    }
}
