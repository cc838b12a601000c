//! The model: the particles, the gas coupled to them, and the sources and sinks that change the
//! bed, with the one step that the run, the tests and the benches all take.

use crate::coupling::{Coupling, GasFailure};
use crate::sources::Sources;
use dem::{Divergence, System, SystemState};
use serde::{Deserialize, Serialize};

/// Everything that evolves from step to step, and nothing about files or schedules.
pub struct Model {
    pub system: System,
    /// The gas and its exchange with the particles, if the scenario has a gas.
    pub coupling: Option<Coupling>,
    /// The discharges, feeds and consumes.
    pub sources: Sources,
}

/// Why a step could not be taken.
#[derive(Debug)]
pub enum StepError {
    /// The gas step failed (its pressure solve diverged, or stayed unconverged too long).
    Gas(GasFailure),
    /// A particle left the physical range (NaN, a runaway velocity, a too-deep overlap).
    Diverged(Divergence),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Gas(g) => write!(f, "{g}"),
            StepError::Diverged(d) => write!(f, "{d}"),
        }
    }
}

impl std::error::Error for StepError {}

impl Model {
    /// One DEM step of `dt`: the sources and sinks first, so that the gas sees the bed as it will
    /// be stepped; then the gas step, when a sub-cycle has just ended; then the particles, under
    /// the drag of the latest gas step.
    pub fn step(&mut self, dt: f64) -> Result<(), StepError> {
        let acted = self
            .sources
            .before_dem_step(&mut self.system, dt, self.coupling.as_ref());
        if let (true, Some(c)) = (acted, self.coupling.as_mut()) {
            let (removed, added) = self.sources.changed();
            c.convert_solids(removed, added);
        }
        if let Some(c) = self.coupling.as_mut() {
            c.before_dem_step(&mut self.system, dt)
                .map_err(StepError::Gas)?;
        }
        self.system.step(dt).map_err(StepError::Diverged)
    }

    /// The state to persist, borrowed where it can be.
    pub fn state(&self) -> ModelStateRef<'_> {
        ModelStateRef {
            system: self.system.state(),
            config: self.system.config(),
            coupling: self.coupling.as_ref(),
            sources: &self.sources,
        }
    }

    /// The model again from a persisted state: stepping it goes on bit for bit.
    pub fn from_state(state: ModelState) -> Self {
        let ModelState {
            system,
            config,
            coupling,
            sources,
        } = state;
        Model {
            system: System::from_state(config, system),
            coupling,
            sources,
        }
    }
}

/// A model's state as read back. The particles lead, so that a reader of prepared beds can stop
/// after them.
#[derive(Deserialize)]
pub struct ModelState {
    pub system: SystemState,
    /// The DEM configuration: box, walls, laws and skin.
    pub config: dem::Config,
    pub coupling: Option<Coupling>,
    pub sources: Sources,
}

/// The same, borrowed from a running model to be written (postcard is positional, so the two read
/// and write the same bytes).
#[derive(Serialize)]
pub struct ModelStateRef<'a> {
    pub system: SystemState,
    pub config: &'a dem::Config,
    pub coupling: Option<&'a Coupling>,
    pub sources: &'a Sources,
}
