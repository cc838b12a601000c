//! The efficiency of the energy transfer from gas to particles, η = E_loss/E_b^in over a window
//! (paper eqs. 15–19, docs/physics.md, "Energy ledger"): the window, the ledger at its two ends,
//! and the report.
//!
//! E_loss is the ledger's dissipation (eq. 19, walls included) and E_b^in the blast energy of the
//! inlets (eq. 18), both accumulated inside the window. Definitions and defaults:
//! docs/physics.md ("Efficiency").

use crate::coupling::Coupling;
use crate::scenario::Scenario;
use dem::System;
use serde::{Deserialize, Serialize};

/// The window of eq. 17, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub from: f64,
    pub to: f64,
}

/// Why there is no window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoWindow {
    NoGas,
    /// `output.efficiency_window` starts at or after the end of the run.
    StartsAfterEnd {
        start: f64,
        end: f64,
    },
    /// Full blast plus the margin is at or after the end of the run.
    DefaultEmpty {
        full_blast: f64,
        margin: f64,
        end: f64,
    },
}

impl std::fmt::Display for NoWindow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            NoWindow::NoGas => write!(f, "there is no [gas]: nothing blows"),
            NoWindow::StartsAfterEnd { start, end } => write!(
                f,
                "output.efficiency_window starts at {start} s, not before the end of the run at \
                 {end} s"
            ),
            NoWindow::DefaultEmpty {
                full_blast,
                margin,
                end,
            } => write!(
                f,
                "the default window is empty: full blast at {full_blast} s plus the margin of \
                 {margin} s (output.efficiency_margin) is not before the end of the run at {end} s"
            ),
        }
    }
}

/// The window for `sc`: `output.efficiency_window` as given (its end clipped to the end of the
/// run); else from full blast ([`Scenario::full_blast`]) plus
/// `output.efficiency_margin` to the end of the run.
pub fn window(sc: &Scenario) -> Result<Window, NoWindow> {
    let full_blast = sc.full_blast().ok_or(NoWindow::NoGas)?;
    let end = sc.run.end_time;
    match sc.output.efficiency_window {
        Some([start, _]) if start >= end => Err(NoWindow::StartsAfterEnd { start, end }),
        Some([from, to]) => Ok(Window {
            from,
            to: to.min(end),
        }),
        None => {
            let margin = sc.output.margin();
            if full_blast + margin >= end {
                return Err(NoWindow::DefaultEmpty {
                    full_blast,
                    margin,
                    end,
                });
            }
            Ok(Window {
                from: full_blast + margin,
                to: end,
            })
        }
    }
}

/// A run's window, fixed when the run starts (or resumes, perhaps with another end), so that the
/// step loop does not ask the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    window: Result<Window, NoWindow>,
    /// The end of the run, s.
    end: f64,
}

impl Plan {
    pub fn of(sc: &Scenario) -> Self {
        Plan {
            window: window(sc),
            end: sc.run.end_time,
        }
    }
}

/// The cumulative ledger at one step, J (the values of that step's `series.csv` row).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Sample {
    time: f64,
    blast_energy: f64,
    dissipated: f64,
    gas_work: f64,
    kinetic: f64,
    /// Gravitational plus elastic: the paper's E_p of eq. 15.
    potential: f64,
    /// The ledger total, whose change is the closure error.
    total: f64,
}

impl Sample {
    fn of(system: &System, coupling: &Coupling) -> Self {
        let e = system.energy();
        Sample {
            time: system.time(),
            blast_energy: coupling.blast_energy(),
            dissipated: e.dissipated,
            gas_work: e.external_work,
            kinetic: e.kinetic(),
            potential: e.potential + e.elastic,
            total: e.total(),
        }
    }
}

/// The ledger at the two ends of the window, as the run passes them. Only these two samples are
/// state (they go into a checkpoint); the window itself is derived from the scenario each time.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    start: Option<Sample>,
    end: Option<Sample>,
}

impl Recorder {
    /// Call at every step of `dt`, before it is taken: keeps the ledger at the first step within
    /// half a step of the window's start or after it (the step of the `series.csv` row there),
    /// and likewise at its end when the window closes before the run does (otherwise the end is
    /// the run's last state, see [`Recorder::report`]).
    pub fn observe(
        &mut self,
        plan: &Plan,
        (system, coupling): (&System, Option<&Coupling>),
        dt: f64,
    ) {
        if self.end.is_some() {
            return;
        }
        let (Some(c), Ok(w)) = (coupling, plan.window) else {
            return;
        };
        let t = system.time() + 0.5 * dt;
        if self.start.is_none() && t >= w.from {
            self.start = Some(Sample::of(system, c));
        }
        if self.start.is_some() && w.to < plan.end && t >= w.to {
            self.end = Some(Sample::of(system, c));
        }
    }

    /// η over the window, with its terms, once the run has stopped (`system` is its last state).
    pub fn report(&self, plan: &Plan, system: &System, coupling: Option<&Coupling>) -> Report {
        let w = plan.window;
        let planned = w.as_ref().ok().map(|w| [w.from, w.to]);
        let none = |reason: String| Report {
            efficiency: None,
            window: planned,
            reason: Some(reason),
            ledger: None,
        };
        let c = match (coupling, w) {
            (_, Err(why)) => return none(why.to_string()),
            (None, Ok(_)) => return none("there is no gas".to_owned()),
            (Some(c), Ok(_)) => c,
        };
        let Some(start) = self.start else {
            return none(format!(
                "the run stopped at {} s, before the window opened",
                system.time()
            ));
        };
        let end = self.end.unwrap_or_else(|| Sample::of(system, c));
        let ledger = Ledger {
            blast_energy: end.blast_energy - start.blast_energy,
            dissipated_energy: end.dissipated - start.dissipated,
            gas_work: end.gas_work - start.gas_work,
            kinetic_energy_change: end.kinetic - start.kinetic,
            potential_energy_change: end.potential - start.potential,
            closure_error: end.total - start.total,
        };
        let (efficiency, reason) = if ledger.blast_energy > 0.0 {
            (Some(ledger.dissipated_energy / ledger.blast_energy), None)
        } else {
            (
                None,
                Some("no blast energy entered in the window".to_owned()),
            )
        };
        Report {
            efficiency,
            window: Some([start.time, end.time]),
            reason,
            ledger: Some(ledger),
        }
    }
}

/// What `summary.json` says about the efficiency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// η = E_loss/E_b^in (paper eq. 17); `None` with a `reason`.
    pub efficiency: Option<f64>,
    /// The times of the two ledger samples, s (the planned window when there are none).
    pub window: Option<[f64; 2]>,
    pub reason: Option<String>,
    pub ledger: Option<Ledger>,
}

/// The ledger's changes over the window, J.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ledger {
    /// E_b^in (eq. 18).
    pub blast_energy: f64,
    /// E_loss (eq. 19, walls included).
    pub dissipated_energy: f64,
    /// Work of the gas on the particles, ΔE_g→s of eq. 15.
    pub gas_work: f64,
    /// ΔE_k.
    pub kinetic_energy_change: f64,
    /// ΔE_p: gravitational plus elastic.
    pub potential_energy_change: f64,
    /// Change of the ledger total: gas work = ΔE_k + ΔE_p + E_loss + (removed − added particles'
    /// energy) − this.
    pub closure_error: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::parse_str;

    /// A slot with a uniform inlet and a tuyere, ending at `end`, with `output` keys.
    fn scenario(end: f64, output: &str, gas: bool) -> Scenario {
        let gas = if gas {
            r#"
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [10, 1, 20]

[[gas.inlet]]
face = "z-"
velocity = 0.1
start = 0.05
ramp = 0.05

[[gas.inlet]]
face = "x-"
center = [0.0, 0.015, 0.05]
diameter = 0.008
blast_volume = 1e-3
start = 0.1
ramp = 0.2

[[gas.outlet]]
face = "z+"
"#
        } else {
            ""
        };
        let text = format!(
            r#"
[run]
end_time = {end}

[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.03, 0.2]

[particles]
diameter = 0.006
density = 1000.0

[[particles.insert]]
position = [0.05, 0.015, 0.05]

[contact.particle]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3

[contact.wall]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3

[output]
{output}
{gas}"#
        );
        parse_str("window.toml", &text, &[]).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_default_window_opens_after_full_blast_and_a_margin() {
        // Full blast at 0.1 + 0.2 = 0.3 s (the latest inlet), plus the default 0.2 s.
        let w = window(&scenario(1.0, "", true)).unwrap();
        assert_eq!(w, Window { from: 0.5, to: 1.0 });
        let w = window(&scenario(1.0, "efficiency_margin = 0.05", true)).unwrap();
        assert!((w.from - 0.35).abs() < 1e-15 && w.to == 1.0, "{w:?}");
        match window(&scenario(0.45, "", true)) {
            Err(NoWindow::DefaultEmpty {
                full_blast,
                margin,
                end,
            }) => {
                assert!((full_blast - 0.3).abs() < 1e-15);
                assert_eq!((margin, end), (crate::scenario::DEFAULT_MARGIN, 0.45));
            }
            w => panic!("{w:?}"),
        }
    }

    #[test]
    fn a_given_window_is_kept_and_clipped_to_the_run() {
        let w = window(&scenario(1.0, "efficiency_window = [0.1, 0.6]", true)).unwrap();
        assert_eq!(w, Window { from: 0.1, to: 0.6 });
        let w = window(&scenario(1.0, "efficiency_window = [0.6, 2.0]", true)).unwrap();
        assert_eq!(w, Window { from: 0.6, to: 1.0 });
        assert_eq!(
            window(&scenario(1.0, "efficiency_window = [1.0, 2.0]", true)),
            Err(NoWindow::StartsAfterEnd {
                start: 1.0,
                end: 1.0
            })
        );
    }

    #[test]
    fn without_gas_there_is_no_window() {
        let sc = scenario(1.0, "efficiency_window = [0.1, 0.6]", false);
        assert_eq!(window(&sc), Err(NoWindow::NoGas));
    }
}
