//! `[gas]`, `[[gas.inlet]]`, `[[gas.outlet]]` and `[[probe]]`: the gas phase as the user writes it,
//! and its conversion to the types of the `gas` crate ([`GasSetup`]).
//!
//! The checks live in `validate.rs` with the others; they mirror every check of
//! `gas::GasSolver::with_params`, so that a validated scenario never meets a `GasError` later.

use serde::{Deserialize, Serialize};

use ::gas::{BoundaryConditions, BoxFace, FaceBc, GasProps, Grid, Ramp, SolaParams, Tuyere};

use super::{Face, Scenario};

/// Blast temperature of a tuyere that gives none, K (20 °C, the laboratory rig of the paper).
pub const DEFAULT_BLAST_TEMPERATURE: f64 = 293.15;

/// `[gas]`: the gas, its grid over the domain, the numerics of the SOLA method and the coupling.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gas {
    /// ρ_g, kg/m³.
    pub density: f64,
    /// μ_g, Pa·s (only the drag closures use it).
    pub viscosity: f64,
    /// Cells along x, y, z over the domain box. Signed, so that a negative count gets the range
    /// message of the checks rather than a serde type error.
    pub cells: [i64; 3],
    /// Whole-face uniform inlets and tuyeres, in file order.
    #[serde(default)]
    pub inlet: Vec<Inlet>,
    /// Constant-pressure faces.
    #[serde(default)]
    pub outlet: Vec<Outlet>,
    /// Lower clamp ε_min of the void fraction, so that a densely packed cell keeps a finite drag.
    #[serde(default = "default_min_voidage")]
    pub min_voidage: f64,
    /// Standard deviation of the conservative smoothing of the solid volume, m; 0 = none.
    #[serde(default)]
    pub smoothing: f64,
    /// Over-relaxation ω of the pressure iteration, in (0, 2).
    #[serde(default = "default_omega")]
    pub omega: f64,
    /// Convergence tolerance of the pressure iteration (relative to U_ref/Δx_min).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Sweeps after which one gas step gives up as not converged.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: i64,
    /// Courant number of the gas time step.
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// Donor-cell weight of SOLA's advection (1 = full upwind).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Consecutive non-converged gas steps after which the run fails: one is a hiccup, many in a
    /// row mean the gas solution is no longer trustworthy.
    #[serde(default = "default_max_unconverged_steps")]
    pub max_unconverged_steps: i64,
    /// Gas steps per exchange with the particles ([`crate::coupling::CouplingParams::substeps`]).
    #[serde(default = "default_substeps")]
    pub substeps: i64,
}

/// `[[gas.inlet]]`: either a uniform inlet over a whole face (`velocity`) or a tuyere (`center`,
/// `diameter`, `blast_volume`). Kept flat, as written, so that errors name the keys the user wrote;
/// the checks enforce exactly one kind.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inlet {
    pub face: Face,
    /// Superficial velocity into the domain, m/s (uniform inlet).
    #[serde(default)]
    pub velocity: Option<f64>,
    /// Centre of the opening on the face, m (tuyere).
    #[serde(default)]
    pub center: Option<[f64; 3]>,
    /// Diameter of the opening, m (tuyere).
    #[serde(default)]
    pub diameter: Option<f64>,
    /// Blast volume, Nm³/s at 0 °C and 101.325 kPa (tuyere).
    #[serde(default)]
    pub blast_volume: Option<f64>,
    /// Blast temperature for the Nm³ conversion, K (tuyere); `None` means
    /// [`DEFAULT_BLAST_TEMPERATURE`].
    #[serde(default)]
    pub temperature: Option<f64>,
    /// Time the flow starts, s.
    #[serde(default)]
    pub start: f64,
    /// Time of the linear ramp to full flow, s (0 = a step).
    #[serde(default)]
    pub ramp: f64,
}

impl Inlet {
    /// True for a tuyere (any of its keys given), false for a uniform inlet. On a validated
    /// scenario a tuyere has all three of `center`, `diameter` and `blast_volume`.
    pub fn is_tuyere(&self) -> bool {
        self.center.is_some() || self.diameter.is_some() || self.blast_volume.is_some()
    }

    /// The blast temperature, K, with its default.
    pub fn temperature(&self) -> f64 {
        self.temperature.unwrap_or(DEFAULT_BLAST_TEMPERATURE)
    }

    fn ramp(&self) -> Ramp {
        Ramp {
            start: self.start,
            duration: self.ramp,
        }
    }
}

/// `[[gas.outlet]]`: a face held at a constant gauge pressure.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outlet {
    pub face: Face,
    /// Gauge pressure, Pa.
    #[serde(default)]
    pub pressure: f64,
}

/// `[[probe]]`: a point whose gas pressure becomes the column `pressure_<name>` of `series.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    pub name: String,
    /// m, inside the domain.
    pub position: [f64; 3],
}

/// Everything the coupler needs to build the gas solver, in the `gas` crate's types.
#[derive(Debug, Clone)]
pub struct GasSetup {
    pub grid: Grid,
    pub props: GasProps,
    pub params: SolaParams,
    /// Tuyeres in file order of the tuyere entries of `[[gas.inlet]]` (uniform inlets skipped):
    /// that order is the tuyere index of the `gas` crate.
    pub bcs: BoundaryConditions,
    /// ε_min of the clamp ε ≥ ε_min.
    pub min_voidage: f64,
    /// Standard deviation of the solid-volume smoothing, m; 0 = none.
    pub smoothing: f64,
    pub max_unconverged_steps: usize,
    pub substeps: usize,
    /// D_p of the drag closures, m.
    pub drag_diameter: f64,
    /// Name and position of each probe, in file order.
    pub probes: Vec<(String, [f64; 3])>,
}

impl From<Face> for BoxFace {
    fn from(face: Face) -> Self {
        match face {
            Face::XMin => BoxFace::XMin,
            Face::XMax => BoxFace::XMax,
            Face::YMin => BoxFace::YMin,
            Face::YMax => BoxFace::YMax,
            Face::ZMin => BoxFace::ZMin,
            Face::ZMax => BoxFace::ZMax,
        }
    }
}

impl Gas {
    /// The grid of `cells` over the box `min`..`max`, built as `gas::Grid::new` does (the same dx,
    /// bit for bit), without its `Result`: the counts and the box are checked before this is used.
    pub(super) fn grid(&self, min: [f64; 3], max: [f64; 3]) -> Grid {
        let n = self.cells.map(|c| usize::try_from(c).unwrap_or(0));
        let dx = std::array::from_fn(|a| (max[a] - min[a]) / n[a] as f64);
        Grid { n, min, max, dx }
    }

    fn params(&self) -> SolaParams {
        SolaParams {
            alpha: self.alpha,
            omega: self.omega,
            tolerance: self.tolerance,
            max_iterations: usize::try_from(self.max_iterations).unwrap_or(0),
            courant: self.courant,
            ..SolaParams::default()
        }
    }
}

fn default_min_voidage() -> f64 {
    0.2
}

fn default_omega() -> f64 {
    SolaParams::default().omega
}

fn default_tolerance() -> f64 {
    SolaParams::default().tolerance
}

fn default_max_iterations() -> i64 {
    i64::try_from(SolaParams::default().max_iterations).unwrap_or(i64::MAX)
}

fn default_courant() -> f64 {
    SolaParams::default().courant
}

fn default_alpha() -> f64 {
    SolaParams::default().alpha
}

fn default_max_unconverged_steps() -> i64 {
    20
}

fn default_substeps() -> i64 {
    1
}

/// The factor of the cell-size warning: a cell should span at least this many particle diameters.
const MIN_CELLS_PER_DIAMETER: f64 = 1.5;

impl Scenario {
    /// The gas solver's inputs, or `None` without `[gas]`. On a validated scenario
    /// `gas::GasSolver::with_params(grid, props, bcs, params)` accepts them.
    pub fn gas_setup(&self) -> Option<GasSetup> {
        let g = self.gas.as_ref()?;
        let grid = g.grid(self.domain.min, self.domain.max);
        let mut bcs = BoundaryConditions::walls();
        for inlet in &g.inlet {
            let face = BoxFace::from(inlet.face);
            match (
                inlet.velocity,
                inlet.center,
                inlet.diameter,
                inlet.blast_volume,
            ) {
                (_, Some(mut center), Some(diameter), Some(blast_volume)) => {
                    // The checks allow 1e-9 of the domain off the plane; the solver wants it on.
                    let a = face.axis();
                    center[a] = if face.is_max() {
                        grid.max[a]
                    } else {
                        grid.min[a]
                    };
                    bcs.tuyeres.push(Tuyere {
                        face,
                        center,
                        diameter,
                        blast_volume,
                        temperature: inlet.temperature(),
                        ramp: inlet.ramp(),
                    });
                }
                (Some(velocity), ..) => {
                    bcs.faces[face.index()] = FaceBc::Inlet {
                        velocity,
                        ramp: inlet.ramp(),
                    };
                }
                // Rejected by the checks: neither kind, or an incomplete tuyere.
                _ => {}
            }
        }
        for outlet in &g.outlet {
            bcs.faces[BoxFace::from(outlet.face).index()] = FaceBc::Outlet {
                pressure: outlet.pressure,
            };
        }
        Some(GasSetup {
            grid,
            props: GasProps {
                density: g.density,
                viscosity: g.viscosity,
            },
            params: g.params(),
            bcs,
            min_voidage: g.min_voidage,
            smoothing: g.smoothing,
            max_unconverged_steps: usize::try_from(g.max_unconverged_steps).unwrap_or(0),
            substeps: usize::try_from(g.substeps).unwrap_or(1),
            drag_diameter: self.drag_diameter(),
            probes: self
                .probes
                .iter()
                .map(|p| (p.name.clone(), p.position))
                .collect(),
        })
    }

    /// The gas grid's advice for [`Scenario::warnings`]: cells too small for the particles.
    pub(super) fn gas_warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(g) = &self.gas {
            let grid = g.grid(self.domain.min, self.domain.max);
            let d = self.largest_diameter();
            for a in (0..3).filter(|&a| grid.n[a] > 1) {
                if grid.dx[a] < MIN_CELLS_PER_DIAMETER * d {
                    out.push(format!(
                        "gas.cells: the cell size along {} ({:.6e} m) is below {MIN_CELLS_PER_DIAMETER} \
                         times the largest particle diameter ({d:.6e} m): the void fraction of a cell \
                         then fluctuates strongly as single particles cross it; the averaged equations \
                         assume cells of a few particle diameters",
                        ["x", "y", "z"][a],
                        grid.dx[a]
                    ));
                }
            }
        }
        out
    }

    /// The largest diameter of any initial particle (inserts and fills may set their own).
    fn largest_diameter(&self) -> f64 {
        let p = &self.particles;
        let own = p
            .insert
            .iter()
            .map(|i| i.diameter)
            .chain(p.fill.iter().map(|f| f.diameter));
        own.map(|d| d.unwrap_or(p.diameter)).fold(0.0, f64::max)
    }
}
