//! The scenario file: the user-facing TOML schema (see `docs/scenario.md`), strict parsing, `--set`
//! overrides and range checks.
//!
//! Parsing is strict (`deny_unknown_fields` everywhere) so that a misspelt key is an error instead of a
//! silently ignored setting. Every error names the file, the dotted key and, where known, its line.
//!
//! Each section is a field of [`Scenario`] with its checks in `validate.rs`; the gas keys live in
//! `gas.rs`, the sources, sinks and fixed beds in `sources.rs` (with their checks).

mod error;
mod gas;
mod overrides;
mod resolved;
mod source;
mod sources;
mod validate;

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use error::ScenarioError;
pub use gas::{Gas, GasSetup, Inlet, Outlet, Probe, DEFAULT_BLAST_TEMPERATURE};
use overrides::Override;
use source::Source;
pub use sources::{boxes_overlap, Feed, FixedBed, ParticleBox, Sink, Slab, Voidage, Zone};

/// A parsed and validated scenario, with every default filled in.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The file stem, e.g. `settle-box`; names the default output directory.
    #[serde(skip_deserializing)]
    pub name: String,
    pub run: Run,
    pub domain: Domain,
    pub particles: Particles,
    pub contact: Contact,
    #[serde(default)]
    pub output: Output,
    /// `[gas]`; `None` is a DEM-only run.
    #[serde(default)]
    pub gas: Option<Gas>,
    /// `[[probe]]`: points whose gas pressure is written to `series.csv`.
    #[serde(default, rename = "probe")]
    pub probes: Vec<Probe>,
    /// `[[discharge]]`, `[[feed]]`, `[[consume]]` and `[[fixed_bed]]` (`sources.rs`).
    #[serde(default, rename = "discharge")]
    pub discharges: Vec<Sink>,
    #[serde(default, rename = "feed")]
    pub feeds: Vec<Feed>,
    #[serde(default, rename = "consume")]
    pub consumes: Vec<Sink>,
    #[serde(default, rename = "fixed_bed")]
    pub fixed_beds: Vec<FixedBed>,
    /// Kept so that errors found after parsing can still point at a file and line.
    #[serde(skip)]
    source: Source,
    /// The TOML text as parsed, overrides applied: a checkpoint keeps it to rebuild the scenario.
    #[serde(skip)]
    text: String,
}

/// `[run]`: how long to simulate and how.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Run {
    /// Simulated time to run to, s.
    pub end_time: f64,
    /// Time step, s; `None` means the default t_c/50, derived from the contact law.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Seed of every random choice (fill placement), so that a run is reproducible.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Largest allowed overlap as a fraction of the smaller diameter before the run is declared diverged.
    #[serde(default = "default_max_overlap")]
    pub max_overlap: f64,
}

/// `[domain]`: the axis-aligned box that holds the particles.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
    /// Faces that stop particles; a particle leaving through any other face is removed.
    #[serde(default = "default_walls")]
    pub walls: Vec<Face>,
    /// m/s^2; z is up.
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
}

/// A face of the domain box, written `"x-"`, `"x+"`, ... in the file.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Serialize, Deserialize)]
pub enum Face {
    #[serde(rename = "x-")]
    XMin,
    #[serde(rename = "x+")]
    XMax,
    #[serde(rename = "y-")]
    YMin,
    #[serde(rename = "y+")]
    YMax,
    #[serde(rename = "z-")]
    ZMin,
    #[serde(rename = "z+")]
    ZMax,
}

impl Face {
    /// All six faces, in file-name order; the default set of walls.
    pub const ALL: [Face; 6] = [
        Face::XMin,
        Face::XMax,
        Face::YMin,
        Face::YMax,
        Face::ZMin,
        Face::ZMax,
    ];

    /// The axis the face is normal to: 0 = x, 1 = y, 2 = z.
    pub fn axis(self) -> usize {
        match self {
            Face::XMin | Face::XMax => 0,
            Face::YMin | Face::YMax => 1,
            Face::ZMin | Face::ZMax => 2,
        }
    }

    /// True for the face at the upper end of its axis.
    pub fn is_max(self) -> bool {
        matches!(self, Face::XMax | Face::YMax | Face::ZMax)
    }

    /// Index of the face in `dem`'s order (x-, x+, y-, y+, z-, z+).
    pub fn index(self) -> usize {
        2 * self.axis() + usize::from(self.is_max())
    }

    /// The name used in scenario files, e.g. `"x-"`.
    pub fn name(self) -> &'static str {
        match self {
            Face::XMin => "x-",
            Face::XMax => "x+",
            Face::YMin => "y-",
            Face::YMax => "y+",
            Face::ZMin => "z-",
            Face::ZMax => "z+",
        }
    }
}

/// `[particles]`: the material and the initial particles.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Default diameter, m.
    pub diameter: f64,
    /// kg/m^3.
    pub density: f64,
    /// Diameter D_p of the drag closures, m; `None` means `diameter`. Coarse-grained DEM particles
    /// may be larger than the real ones whose drag they carry (docs/physics.md, "Drag and forces").
    #[serde(default)]
    pub drag_diameter: Option<f64>,
    /// Positions never change (a fixed bed).
    #[serde(default)]
    pub frozen: bool,
    /// Explicit particles: ids 0, 1, 2, ... in file order, before any fill.
    #[serde(default)]
    pub insert: Vec<Insert>,
    /// Random non-overlapping placements in boxes, after the inserts.
    #[serde(default)]
    pub fill: Vec<Fill>,
    /// A prepared bed: the particles, their contact springs and the clock come from this
    /// checkpoint (written by an earlier run, e.g. `runs/lab-bed/checkpoint.bin`) instead of from
    /// `insert` and `fill`. The path is relative to the working directory.
    #[serde(default)]
    pub from_checkpoint: Option<String>,
}

impl Particles {
    /// The diameter of an insert, a fill or a feed: its own, else `diameter`, m.
    pub fn diameter_of(&self, own: Option<f64>) -> f64 {
        own.unwrap_or(self.diameter)
    }
}

/// `[[particles.insert]]`: one explicit particle.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Insert {
    /// Centre, m.
    pub position: [f64; 3],
    /// m/s.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// rad/s.
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// m; `None` means `particles.diameter`.
    #[serde(default)]
    pub diameter: Option<f64>,
}

/// `[[particles.fill]]`: `count` particles placed at random, without overlap, in a box.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fill {
    /// Lower corner of the region, m.
    pub min: [f64; 3],
    /// Upper corner of the region, m.
    pub max: [f64; 3],
    pub count: usize,
    /// m; `None` means `particles.diameter`.
    #[serde(default)]
    pub diameter: Option<f64>,
}

/// `[contact]`: the linear spring-dashpot laws (docs/physics.md, "Particles and contacts"),
/// particle-particle and particle-wall.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    pub particle: ContactParams,
    pub wall: ContactParams,
    /// `[contact.face.<face>]`: what differs from `wall` on one face, e.g. smooth front and back
    /// walls of a slot that stands for a quasi-two-dimensional rig.
    /// Keyed by the face's name (`"y-"`), checked in validation, so that a bad key in a face's
    /// table is reported with its path and line.
    #[serde(default)]
    pub face: BTreeMap<String, FaceContact>,
}

/// A face's own particle–wall constants; each one left out is `contact.wall`'s.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceContact {
    pub stiffness: Option<f64>,
    pub restitution: Option<f64>,
    pub friction: Option<f64>,
    pub stiffness_ratio: Option<f64>,
}

impl Contact {
    /// The particle–wall law on `face`.
    pub fn wall_on(&self, face: Face) -> ContactParams {
        let w = self.wall;
        let Some(f) = self.face.get(face.name()) else {
            return w;
        };
        ContactParams {
            stiffness: f.stiffness.unwrap_or(w.stiffness),
            restitution: f.restitution.unwrap_or(w.restitution),
            friction: f.friction.unwrap_or(w.friction),
            stiffness_ratio: f.stiffness_ratio.unwrap_or(w.stiffness_ratio),
        }
    }
}

/// The parameters of one contact law, with k_t/k_n defaulting to [`MINDLIN_RATIO`].
pub use dem::ContactParams;
pub use dem::MINDLIN_RATIO;

/// `[output]`: what is written, and how often.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "RawOutput")]
pub struct Output {
    /// s between rows of `series.csv`.
    pub series_interval: f64,
    /// Ids of the particles written to `tracks.csv`.
    pub track: Vec<u64>,
    /// s between rows of `tracks.csv`.
    pub track_interval: f64,
    /// s between VTK snapshots; 0 = none.
    pub snapshot_interval: f64,
    /// The window [t0, t1] of the efficiency (paper eq. 17), s; `None`: the default window, from
    /// full blast plus `efficiency_margin` to the end of the run.
    pub efficiency_window: Option<[f64; 2]>,
    /// s after full blast before the default window opens; `None`:
    /// [`DEFAULT_MARGIN`].
    pub efficiency_margin: Option<f64>,
    /// Voidage above which a gas cell belongs to the raceway cavity.
    pub raceway_voidage: f64,
    /// s between checkpoints; 0 = none (one is still written at the end and on Ctrl-C).
    pub checkpoint_interval: f64,
}

/// `[output]` as written: `track_interval` defaults to `series_interval`, which a serde default
/// cannot express, so it is resolved in the conversion to [`Output`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    #[serde(default = "default_series_interval")]
    series_interval: f64,
    #[serde(default)]
    track: Vec<u64>,
    #[serde(default)]
    track_interval: Option<f64>,
    #[serde(default)]
    snapshot_interval: f64,
    #[serde(default)]
    efficiency_window: Option<[f64; 2]>,
    #[serde(default)]
    efficiency_margin: Option<f64>,
    #[serde(default = "default_raceway_voidage")]
    raceway_voidage: f64,
    #[serde(default)]
    checkpoint_interval: f64,
}

impl From<RawOutput> for Output {
    fn from(raw: RawOutput) -> Self {
        Output {
            series_interval: raw.series_interval,
            track: raw.track,
            track_interval: raw.track_interval.unwrap_or(raw.series_interval),
            snapshot_interval: raw.snapshot_interval,
            efficiency_window: raw.efficiency_window,
            efficiency_margin: raw.efficiency_margin,
            raceway_voidage: raw.raceway_voidage,
            checkpoint_interval: raw.checkpoint_interval,
        }
    }
}

impl Default for Output {
    fn default() -> Self {
        RawOutput {
            series_interval: default_series_interval(),
            track: Vec::new(),
            track_interval: None,
            snapshot_interval: 0.0,
            efficiency_window: None,
            efficiency_margin: None,
            raceway_voidage: default_raceway_voidage(),
            checkpoint_interval: 0.0,
        }
        .into()
    }
}

/// Default settling margin after full blast before the default efficiency window opens, s
/// (`output.efficiency_margin`): the laboratory raceway forms within about 0.2 s of full blast.
pub const DEFAULT_MARGIN: f64 = 0.2;

impl Output {
    /// The settling margin before the default efficiency window opens, with its default, s.
    pub fn margin(&self) -> f64 {
        self.efficiency_margin.unwrap_or(DEFAULT_MARGIN)
    }
}

fn default_seed() -> u64 {
    1
}

fn default_max_overlap() -> f64 {
    0.25
}

fn default_walls() -> Vec<Face> {
    Face::ALL.to_vec()
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

fn default_series_interval() -> f64 {
    1e-3
}

fn default_raceway_voidage() -> f64 {
    crate::raceway::DEFAULT_VOIDAGE
}

impl Scenario {
    /// Advice that does not stop the run, one line each (the CLI prefixes `warning: FILE: `).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = self.gas_warnings();
        for (k, f) in self.particles.fill.iter().enumerate() {
            let d = self.particles.diameter_of(f.diameter);
            let solids = crate::fill::solids_fraction(f.min.into(), f.max.into(), d, f.count);
            if solids > crate::fill::RANDOM_SOLIDS {
                out.push(format!(
                    "particles.fill.{k}: {solids:.3} of the region is solids, above the {} that \
                     random placement reaches, so the particles start on a jittered lattice and \
                     settle into a crystal (solids near 0.66) rather than a random packing (near \
                     0.6); a taller region gives a random bed",
                    crate::fill::RANDOM_SOLIDS
                ));
            }
        }
        out
    }

    /// An error about `key` (a dotted path such as `run.dt` or `particles.fill.0.count`), located in
    /// this scenario's file: for checks that need more than the file itself (e.g. Δt against t_c/10).
    pub fn error(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        self.source.error(key, message.into())
    }

    /// D_p of the drag closures, m: `particles.drag_diameter`, else `particles.diameter`.
    pub fn drag_diameter(&self) -> f64 {
        self.particles
            .drag_diameter
            .unwrap_or(self.particles.diameter)
    }

    /// The TOML text as parsed, `--set` overrides applied.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The file as named on the command line.
    pub fn file_label(&self) -> &str {
        self.source.file()
    }

    /// Number of particles at the start: inserts plus every fill's count (saturating, so that absurd
    /// counts are reported by the checks instead of overflowing).
    pub fn particle_count(&self) -> usize {
        self.particles
            .fill
            .iter()
            .fold(self.particles.insert.len(), |n, f| {
                n.saturating_add(f.count)
            })
    }

    /// Memory at the start of the run ([`crate::memory`]): the gas grid and the particles placed
    /// (a prepared bed's are not counted: they are not known before it is read).
    pub fn memory_estimate(&self) -> crate::memory::Estimate {
        let cells = self.gas.as_ref().map_or(0.0, |g| {
            g.cells.iter().map(|&c| c.max(0) as f64).product::<f64>()
        });
        crate::memory::Estimate::new(cells, self.particle_count())
    }
}

/// Reads the scenario at `path`, applies the `--set KEY=VALUE` overrides in `sets`, parses strictly and
/// checks every range.
pub fn load(path: &Path, sets: &[String]) -> Result<Scenario, ScenarioError> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: label.clone(),
        key: None,
        line: None,
        message: format!("cannot read the scenario: {e}"),
    })?;
    parse_str(&label, &text, sets)
}

/// [`load`] without the filesystem: `file_label` names the file in errors, and its stem names the
/// scenario.
pub fn parse_str(file_label: &str, text: &str, sets: &[String]) -> Result<Scenario, ScenarioError> {
    let overrides = sets
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let source = Source::new(file_label, text, overrides);
    let final_text = if source.overrides().is_empty() {
        Cow::Borrowed(text)
    } else {
        Cow::Owned(source.apply()?)
    };
    let deserializer = toml::Deserializer::new(&final_text);
    let mut scenario: Scenario =
        serde_path_to_error::deserialize(deserializer).map_err(|e| source.parse_error(&e))?;
    scenario.name = Path::new(file_label).file_stem().map_or_else(
        || file_label.to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    scenario.text = final_text.into_owned();
    scenario.source = source;
    scenario.lower_schedules()?;
    validate::check(&scenario)?;
    Ok(scenario)
}

#[cfg(test)]
mod tests;
