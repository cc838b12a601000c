//! Checkpoints: everything a run needs to continue bit for bit, in one versioned file.
//!
//! The file is `MAGIC`, the format version (u32, little-endian), the body's length (u64) and its
//! CRC-32 (u32), then a postcard body: the version of the binary that wrote it, the scenario text (overrides applied), the DEM state with
//! its contact springs, the coupling with the gas solver, and the run loop's own state (schedules,
//! file positions, sources, recorders). It is written to a temporary name and renamed, so a stop
//! while writing leaves the previous checkpoint intact; the length and checksum refuse a file
//! damaged or changed after it was written, which the decoder alone could read as valid nonsense.

use crate::coupling::Coupling;
use crate::output::WritersState;
use dem::{Energy, SystemState};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::Path;

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"RACEWAY\x01";
/// Bumped whenever the layout of [`Checkpoint`] changes.
pub const FORMAT: u32 = 10;
/// The oldest format still read. Format 4's neighbour lists were built with one skin for all
/// particles, and carry no half-skins (see [`dem::neighbour::without_half_skins`]); formats 4
/// and 5 hold the coupling's footprint scratch, which is read and dropped; formats 4 to 6 lack
/// the run's start ([`RunStart`]); formats 4 to 7 hold the pressure sweep's δp scratch
/// ([`gas::with_sweep_dp_stored`]); formats 4 to 8 lack the gas steps per exchange, which were one
/// ([`crate::coupling::CouplingParams::substeps`]); formats 4 to 9 have no checksum and lack the
/// derived blast numbers ([`derived_since_format_10`]).
const OLDEST_FORMAT: u32 = 4;
const FORMAT_UNIFORM_SKIN: u32 = 4;
const LAST_FORMAT_WITH_FOOTPRINT: u32 = 5;
const FIRST_FORMAT_WITH_START: u32 = 7;
const LAST_FORMAT_WITH_SWEEP_DP: u32 = 7;
const FIRST_FORMAT_WITH_SUBSTEPS: u32 = 9;
const FIRST_FORMAT_WITH_CHECKSUM: u32 = 10;
/// Bytes before the body: magic, format, and from format 10 the body's length and CRC-32.
const HEADER: usize = 8 + 4 + 8 + 4;

thread_local! {
    /// The format of the checkpoint being read; [`FORMAT`] outside a read.
    static READING: std::cell::Cell<u32> = const { std::cell::Cell::new(FORMAT) };
}

/// Whether the checkpoint being read holds the coupling's footprint (formats 4 and 5).
pub(crate) fn footprint_stored() -> bool {
    READING.with(std::cell::Cell::get) <= LAST_FORMAT_WITH_FOOTPRINT
}

/// Runs `read`, a deserialisation of a checkpoint of format `format`, so that the fields that
/// format lacks or stored differently are read as it wrote them.
pub(crate) fn reading<R>(format: u32, read: impl FnOnce() -> R) -> R {
    READING.with(|f| f.set(format));
    let out = read();
    READING.with(|f| f.set(FORMAT));
    out
}
/// The binary's version; a checkpoint from another version is refused rather than misread.
pub const BINARY: &str = env!("CARGO_PKG_VERSION");
/// Name of the checkpoint in a run directory.
pub const FILE: &str = "checkpoint.bin";

/// A whole run, stopped between two steps, as read back.
#[derive(Deserialize)]
pub struct Checkpoint {
    pub binary: String,
    /// The scenario as parsed (overrides applied) and the file it came from.
    pub scenario_text: String,
    pub scenario_file: String,
    pub system: SystemState,
    pub coupling: Option<Coupling>,
    pub run: LoopState,
}

/// The same, borrowed from a running simulation to be written (postcard is positional, so the
/// two read and write the same bytes).
#[derive(Serialize)]
pub struct CheckpointRef<'a> {
    pub binary: &'a str,
    pub scenario_text: &'a str,
    pub scenario_file: &'a str,
    pub system: SystemState,
    pub coupling: Option<&'a Coupling>,
    pub run: &'a LoopState,
}

/// What the run loop carries from step to step besides the model.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopState {
    /// Next due times of the series, track, snapshot and checkpoint schedules.
    pub next: [f64; 4],
    /// Steps of the series row written last (the end row is written off the schedule).
    pub last_row: Option<u64>,
    pub writers: WritersState,
    /// Ledger at the start of the run (for the summary's closure).
    pub initial: Energy,
    /// Particle-steps and wall seconds spent stepping, so that throughput spans the whole run.
    pub particle_steps: f64,
    pub stepping_seconds: f64,
    pub wall_seconds: f64,
    /// The DEM configuration (box, walls, laws, skin) and the derived numbers (Δt) of the run.
    pub config: dem::Config,
    #[serde(deserialize_with = "derived_since_format_10")]
    pub derived: crate::build::Derived,
    /// Budgets and latest batches of the discharges, feeds and consumes.
    pub sources: crate::sources::Sources,
    /// The ledger at the ends of the efficiency window, where passed.
    pub efficiency: crate::efficiency::Recorder,
    #[serde(deserialize_with = "start_since_format_7")]
    pub start: RunStart,
}

/// Where this run began on the DEM's clock and counters. A run from a prepared bed inherits the
/// bed's time, steps and neighbour builds; its summary counts its own, and its resume ends on the
/// step it would have ended on uninterrupted, whatever the bed's Δt.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct RunStart {
    pub time: f64,
    pub steps: u64,
    pub neighbour_builds: u64,
}

impl RunStart {
    /// The counters of `system` now.
    pub fn of(system: &dem::System) -> Self {
        RunStart {
            time: system.time(),
            steps: system.steps(),
            neighbour_builds: system.neighbour_builds(),
        }
    }
}

/// Formats before 7 do not store the start: it reads as t = 0 with no steps, which is right for
/// every run but one from a prepared bed (whose counters then include the bed's, as those
/// formats reported them).
fn start_since_format_7<'de, D: serde::Deserializer<'de>>(d: D) -> Result<RunStart, D::Error> {
    if READING.with(std::cell::Cell::get) < FIRST_FORMAT_WITH_START {
        Ok(RunStart::default())
    } else {
        RunStart::deserialize(d)
    }
}

/// Formats before 10 lack the derived blast numbers (tuyeres, full blast, margin): they read as
/// empty, and [`crate::run::resume`] derives them again from the scenario.
fn derived_since_format_10<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<crate::build::Derived, D::Error> {
    if READING.with(std::cell::Cell::get) < FIRST_FORMAT_WITH_CHECKSUM {
        crate::build::DerivedBefore10::deserialize(d).map(Into::into)
    } else {
        crate::build::Derived::deserialize(d)
    }
}

/// Formats before 9 exchanged with the particles at every gas step: one gas step per exchange.
pub(crate) fn substeps_since_format_9<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<usize, D::Error> {
    if READING.with(std::cell::Cell::get) < FIRST_FORMAT_WITH_SUBSTEPS {
        Ok(1)
    } else {
        usize::deserialize(d)
    }
}

/// Why a checkpoint could not be read or written.
#[derive(Debug)]
pub enum CheckpointError {
    Io(std::path::PathBuf, io::Error),
    NotACheckpoint(std::path::PathBuf),
    Format {
        path: std::path::PathBuf,
        found: u32,
    },
    Binary {
        path: std::path::PathBuf,
        found: String,
    },
    Corrupt(std::path::PathBuf, String),
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            CheckpointError::NotACheckpoint(p) => {
                write!(f, "{}: not a raceway checkpoint", p.display())
            }
            CheckpointError::Format { path, found } => write!(
                f,
                "{}: checkpoint format {found}, this binary reads formats {OLDEST_FORMAT} to \
                 {FORMAT}",
                path.display()
            ),
            CheckpointError::Binary { path, found } => write!(
                f,
                "{}: written by raceway {found}, this is raceway {BINARY}; resume it with that \
                 version",
                path.display()
            ),
            CheckpointError::Corrupt(p, e) => {
                write!(f, "{}: the checkpoint is damaged ({e})", p.display())
            }
        }
    }
}

impl std::error::Error for CheckpointError {}

/// Writes `ck` to `path` atomically.
pub fn write(path: &Path, ck: &CheckpointRef) -> Result<(), CheckpointError> {
    let io_err = |e| CheckpointError::Io(path.to_path_buf(), e);
    let body = postcard::to_stdvec(ck)
        .map_err(|e| CheckpointError::Corrupt(path.to_path_buf(), e.to_string()))?;
    let mut bytes = Vec::with_capacity(HEADER + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    bytes.extend_from_slice(&body);
    let tmp = path.with_extension("bin.tmp");
    std::fs::write(&tmp, &bytes).map_err(io_err)?;
    std::fs::rename(&tmp, path).map_err(io_err)
}

/// Reads the checkpoint at `path`, refusing files of another format or binary version.
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let p = || path.to_path_buf();
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(p(), e))?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::NotACheckpoint(p()));
    }
    let found = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if !(OLDEST_FORMAT..=FORMAT).contains(&found) {
        return Err(CheckpointError::Format { path: p(), found });
    }
    let body = body(&bytes, found).map_err(|e| CheckpointError::Corrupt(p(), e))?;
    // The binary version leads the body, so it can be checked before the rest is decoded.
    let (binary, _): (String, _) = postcard::take_from_bytes(body)
        .map_err(|e| CheckpointError::Corrupt(p(), e.to_string()))?;
    if binary != BINARY {
        return Err(CheckpointError::Binary {
            path: p(),
            found: binary,
        });
    }
    let read = || reading(found, || postcard::from_bytes(body));
    let decode = || {
        if found <= LAST_FORMAT_WITH_SWEEP_DP {
            gas::with_sweep_dp_stored(read)
        } else {
            read()
        }
    };
    let decoded = if found == FORMAT_UNIFORM_SKIN {
        dem::neighbour::without_half_skins(decode)
    } else {
        decode()
    };
    decoded.map_err(|e| CheckpointError::Corrupt(p(), e.to_string()))
}

/// The body of a checkpoint of format `found`: from format 10 it must be exactly as long as its
/// header says and match its checksum.
fn body(bytes: &[u8], found: u32) -> Result<&[u8], String> {
    if found < FIRST_FORMAT_WITH_CHECKSUM {
        return Ok(&bytes[12..]);
    }
    if bytes.len() < HEADER {
        return Err(format!("{} bytes, shorter than its header", bytes.len()));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
    let body = &bytes[HEADER..];
    if body.len() as u64 != len {
        return Err(format!(
            "its body is {} bytes where its header says {len}: the file was cut short or added to",
            body.len()
        ));
    }
    if crc32fast::hash(body) != crc {
        return Err("its checksum does not match: it was changed after it was written".into());
    }
    Ok(body)
}

/// The particles of a checkpoint and the Verlet skin they were run with: a prepared bed that
/// another scenario starts from (`particles.from_checkpoint`).
pub fn read_bed(path: &Path) -> Result<(SystemState, f64), CheckpointError> {
    let ck = read(path)?;
    Ok((ck.system, ck.run.config.skin))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A format before 7 ends without the start: it reads as the start of time, and the bytes
    /// around it read as written.
    #[test]
    fn a_missing_start_reads_as_time_zero() {
        #[derive(Serialize, Deserialize)]
        struct Around {
            before: u32,
            #[serde(deserialize_with = "start_since_format_7")]
            start: RunStart,
            after: f64,
        }
        let start = RunStart {
            time: 0.6,
            steps: 80_000,
            neighbour_builds: 900,
        };
        let now = postcard::to_stdvec(&Around {
            before: 7,
            start,
            after: 2.5,
        })
        .unwrap();
        let back: Around = postcard::from_bytes(&now).unwrap();
        assert_eq!((back.before, back.after), (7, 2.5));
        assert_eq!(
            (
                back.start.time,
                back.start.steps,
                back.start.neighbour_builds
            ),
            (0.6, 80_000, 900)
        );
        let old = postcard::to_stdvec(&(7u32, 2.5f64)).unwrap();
        let back: Around = reading(6, || postcard::from_bytes(&old)).unwrap();
        assert_eq!((back.before, back.after), (7, 2.5));
        assert_eq!((back.start.time, back.start.steps), (0.0, 0));
        assert!(!footprint_stored());
    }
}
