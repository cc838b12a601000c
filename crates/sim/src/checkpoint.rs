//! Persistence: checkpoints, and the one place that knows their file format.
//!
//! A checkpoint is `MAGIC`, the format (u32, little-endian), the identity of the build that wrote
//! it (u16 length, then UTF-8: [`build`]), the body's length (u64) and its CRC-32 (u32), then a
//! postcard body: the scenario text (overrides applied) and its file, the model's state (the DEM
//! state with its contact springs, the DEM configuration, the coupling with the gas solver, the
//! sources), and the run loop's own state (schedules, file positions, recorders). It is written to a temporary name and renamed, so a stop while
//! writing leaves the previous checkpoint intact; the length and checksum refuse a file damaged or
//! changed after it was written, which the decoder alone could read as valid nonsense.
//!
//! The policy:
//! - A run resumes only from a checkpoint of this format, written by this build: another build
//!   would not continue it bit for bit, which is what a resume promises. A user can still ask to
//!   go on with another build, knowingly.
//! - A prepared bed (`particles.from_checkpoint`) needs only the particles, their springs and their
//!   clock, which lead the body. Those are read from every format since 5, so that a bed prepared
//!   once serves later versions.
//! - The engines know nothing of files: what changed between formats is decoded here.

use crate::model::{ModelState, ModelStateRef};
use crate::output::WritersState;
use dem::{Energy, SystemState};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"RACEWAY\x01";
/// Bumped whenever the layout of [`Checkpoint`] changes.
pub const FORMAT: u32 = 14;
/// The oldest format whose particles are read as a prepared bed. Format 4's neighbour lists
/// carry no per-particle half-skins.
const OLDEST_BED_FORMAT: u32 = 5;
/// From format 10 the header holds the body's length and checksum; from 11 the build identity,
/// which before lay at the start of the body.
const FIRST_FORMAT_WITH_CHECKSUM: u32 = 10;
const FIRST_FORMAT_WITH_BUILD: u32 = 11;
/// Name of the checkpoint in a run directory.
pub const FILE: &str = "checkpoint.bin";

/// The identity of this build: the crate version and the CRC-32 of the executable, so that any
/// change to the code, the compiler or its options tells apart two binaries of one version.
pub fn build() -> &'static str {
    static BUILD: OnceLock<String> = OnceLock::new();
    BUILD.get_or_init(|| {
        let exe = std::env::current_exe().and_then(std::fs::read);
        match exe {
            Ok(bytes) => format!(
                "{} {:08x}",
                env!("CARGO_PKG_VERSION"),
                crc32fast::hash(&bytes)
            ),
            Err(_) => format!("{} (executable unreadable)", env!("CARGO_PKG_VERSION")),
        }
    })
}

/// A whole run, stopped between two steps, as read back.
#[derive(Deserialize)]
pub struct Checkpoint {
    /// The scenario as parsed (overrides applied) and the file it came from.
    pub scenario_text: String,
    pub scenario_file: String,
    pub model: ModelState,
    pub run: LoopState,
}

/// The same, borrowed from a running simulation to be written (postcard is positional, so the
/// two read and write the same bytes).
#[derive(Serialize)]
pub struct CheckpointRef<'a> {
    pub scenario_text: &'a str,
    pub scenario_file: &'a str,
    pub model: ModelStateRef<'a>,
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
    /// The derived numbers (Δt, the last step) of the run.
    pub derived: crate::derived::Derived,
    /// The ledger at the ends of the efficiency window, where passed.
    pub efficiency: crate::efficiency::Recorder,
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

/// Why a checkpoint could not be read or written.
#[derive(Debug)]
pub enum CheckpointError {
    Io(PathBuf, io::Error),
    NotACheckpoint(PathBuf),
    /// A format this binary cannot read at all.
    Format {
        path: PathBuf,
        found: u32,
    },
    /// An older format, whose particles can still serve as a prepared bed.
    Older {
        path: PathBuf,
        found: u32,
    },
    /// Written by another build.
    Build {
        path: PathBuf,
        found: String,
    },
    Corrupt(PathBuf, String),
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            CheckpointError::NotACheckpoint(p) => {
                write!(f, "{}: not a raceway checkpoint", p.display())
            }
            CheckpointError::Format { path, found } => {
                let newer = if *found > FORMAT {
                    ", written by a newer raceway: read it with that one"
                } else {
                    ""
                };
                write!(
                    f,
                    "{}: checkpoint format {found}, this binary reads format {FORMAT} (and \
                     prepared beds from format {OLDEST_BED_FORMAT}){newer}",
                    path.display()
                )
            }
            CheckpointError::Older { path, found } => write!(
                f,
                "{}: checkpoint format {found} was written by an older raceway, and this one \
                 resumes format {FORMAT} only; finish the run with the binary that wrote it, or \
                 start a new run from its particles (particles.from_checkpoint)",
                path.display()
            ),
            CheckpointError::Build { path, found } => write!(
                f,
                "{}: written by raceway {found}, this is raceway {}, which would not continue it \
                 bit for bit; resume with the binary that wrote it, or pass --other-build to go \
                 on anyway",
                path.display(),
                build()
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
    let id = build().as_bytes();
    let mut bytes = Vec::with_capacity(8 + 4 + 2 + id.len() + 12 + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(id.len() as u16).to_le_bytes());
    bytes.extend_from_slice(id);
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    bytes.extend_from_slice(&body);
    let tmp = path.with_extension("bin.tmp");
    std::fs::write(&tmp, &bytes).map_err(io_err)?;
    std::fs::rename(&tmp, path).map_err(io_err)
}

/// A checkpoint file taken apart: its format, the build that wrote it (from format 11) and its
/// body, checked against its length and checksum where the format has them.
struct Parts<'a> {
    format: u32,
    build: Option<String>,
    body: &'a [u8],
}

/// The format of a checkpoint file, or `None` if it is not one.
fn format_of(bytes: &[u8]) -> Option<u32> {
    (bytes.len() >= 12 && &bytes[..8] == MAGIC)
        .then(|| u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")))
}

fn parts<'a>(path: &Path, bytes: &'a [u8]) -> Result<Parts<'a>, CheckpointError> {
    let corrupt = |e: String| CheckpointError::Corrupt(path.to_path_buf(), e);
    let format =
        format_of(bytes).ok_or_else(|| CheckpointError::NotACheckpoint(path.to_path_buf()))?;
    if !(OLDEST_BED_FORMAT..=FORMAT).contains(&format) {
        let path = path.to_path_buf();
        return Err(CheckpointError::Format {
            path,
            found: format,
        });
    }
    if format < FIRST_FORMAT_WITH_CHECKSUM {
        let body = &bytes[12..];
        return Ok(Parts {
            format,
            build: None,
            body,
        });
    }
    let mut at = 12;
    let mut take = |n: usize| -> Result<&'a [u8], CheckpointError> {
        let field = bytes
            .get(at..at + n)
            .ok_or_else(|| corrupt(format!("{} bytes, shorter than its header", bytes.len())))?;
        at += n;
        Ok(field)
    };
    let build = if format >= FIRST_FORMAT_WITH_BUILD {
        let len = u16::from_le_bytes(take(2)?.try_into().expect("2 bytes"));
        let id = std::str::from_utf8(take(len as usize)?)
            .map_err(|_| corrupt("its build identity is not text".into()))?;
        Some(id.to_string())
    } else {
        None
    };
    let len = u64::from_le_bytes(take(8)?.try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(take(4)?.try_into().expect("4 bytes"));
    let body = &bytes[at..];
    if body.len() as u64 != len {
        return Err(corrupt(format!(
            "its body is {} bytes where its header says {len}: the file was cut short or added to",
            body.len()
        )));
    }
    if crc32fast::hash(body) != crc {
        return Err(corrupt(
            "its checksum does not match: it was changed after it was written".into(),
        ));
    }
    Ok(Parts {
        format,
        build,
        body,
    })
}

/// The parts of a checkpoint in this binary's format. An older format that still serves as a
/// bed is named as older from its format number alone, before the rest of its header is read.
fn current_parts<'a>(path: &Path, bytes: &'a [u8]) -> Result<Parts<'a>, CheckpointError> {
    if let Some(found) = format_of(bytes).filter(|f| (OLDEST_BED_FORMAT..FORMAT).contains(f)) {
        let path = path.to_path_buf();
        return Err(CheckpointError::Older { path, found });
    }
    parts(path, bytes)
}

/// Reads the checkpoint at `path` to resume it: this format only, from this build unless
/// `any_build`. The state is checked to fit together before anything steps it.
pub fn read(path: &Path, any_build: bool) -> Result<Checkpoint, CheckpointError> {
    let corrupt = |e: String| CheckpointError::Corrupt(path.to_path_buf(), e);
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(path.to_path_buf(), e))?;
    let parts = current_parts(path, &bytes)?;
    let found = parts.build.unwrap_or_default();
    if !any_build && found != build() {
        let path = path.to_path_buf();
        return Err(CheckpointError::Build { path, found });
    }
    let ck: Checkpoint = postcard::from_bytes(parts.body).map_err(|e| corrupt(e.to_string()))?;
    ck.model.system.check().map_err(corrupt)?;
    if let Some(c) = &ck.model.coupling {
        c.check().map_err(corrupt)?;
    }
    Ok(ck)
}

/// The scenario a checkpoint of this format was written under, as text with its overrides
/// applied, and the file it came from: what a resume would run, from any build. Only the body's
/// two leading strings are decoded.
pub fn scenario(path: &Path) -> Result<(String, String), CheckpointError> {
    let corrupt = |e: String| CheckpointError::Corrupt(path.to_path_buf(), e);
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(path.to_path_buf(), e))?;
    let parts = current_parts(path, &bytes)?;
    let (text, rest): (String, _) =
        postcard::take_from_bytes(parts.body).map_err(|e| corrupt(e.to_string()))?;
    let (file, _): (String, _) =
        postcard::take_from_bytes(rest).map_err(|e| corrupt(e.to_string()))?;
    Ok((text, file))
}

/// The particles of a checkpoint of any format since 5 and the Verlet skin they were run with:
/// a prepared bed that another scenario starts from (`particles.from_checkpoint`). Before
/// format 11 the body began with the writer's version string; format 12 moved the DEM
/// configuration and the sources from the loop's state to the model's, after the particles, and
/// 13 grouped the coupling's fields.
pub fn read_bed(path: &Path) -> Result<(SystemState, f64), CheckpointError> {
    let corrupt = |e: String| CheckpointError::Corrupt(path.to_path_buf(), e);
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(path.to_path_buf(), e))?;
    let parts = parts(path, &bytes)?;
    let system = if parts.format >= FIRST_FORMAT_WITH_BUILD {
        let (bed, _): ((String, String, SystemState), _) =
            postcard::take_from_bytes(parts.body).map_err(|e| corrupt(e.to_string()))?;
        bed.2
    } else {
        let (bed, _): ((String, String, String, SystemState), _) =
            postcard::take_from_bytes(parts.body).map_err(|e| corrupt(e.to_string()))?;
        bed.3
    };
    system.check().map_err(corrupt)?;
    let skin = system.skin();
    Ok((system, skin))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem::{ContactParams, NewParticle};
    use glam::DVec3;

    fn bed() -> dem::System {
        let contact = ContactParams {
            stiffness: 1.6e4,
            restitution: 0.9,
            friction: 0.3,
            stiffness_ratio: dem::MINDLIN_RATIO,
        };
        let config = dem::Config {
            domain_min: DVec3::ZERO,
            domain_max: DVec3::splat(0.1),
            walls: [true; 6],
            gravity: DVec3::new(0.0, 0.0, -9.81),
            particle_contact: contact,
            wall_contact: [contact; 6],
            max_overlap: 0.25,
            skin: 6e-4,
            frozen: false,
        };
        let ball = |id: u64, z: f64| NewParticle {
            id,
            pos: DVec3::new(0.05, 0.05, z),
            vel: DVec3::ZERO,
            omega: DVec3::ZERO,
            diameter: 0.006,
            density: 1000.0,
        };
        dem::System::new(config, [ball(0, 0.003), ball(1, 0.0089)]).unwrap()
    }

    /// A bed is read from the body layouts of formats 9 (no checksum, version string first),
    /// 10 (checksum, version string first), 11 to 14 (build in the header), with whatever
    /// followed the particles left unread; a resume of the older ones is refused as older, and
    /// neither format 4 nor a newer one is read at all. The current format's scenario is read
    /// alone.
    #[test]
    fn beds_are_read_from_every_format_since_5() {
        let sys = bed();
        let state = sys.state();
        let trailing = [7u8; 40];
        let old_body = {
            let mut b = postcard::to_stdvec(&("0.1.0", "text", "bed.toml", &state)).unwrap();
            b.extend_from_slice(&trailing);
            b
        };
        let new_body = {
            let mut b = postcard::to_stdvec(&("text", "bed.toml", &state)).unwrap();
            b.extend_from_slice(&trailing);
            b
        };
        let file = |format: u32, build: Option<&str>, body: &[u8], checksum: bool| {
            let mut f = MAGIC.to_vec();
            f.extend_from_slice(&format.to_le_bytes());
            if let Some(id) = build {
                f.extend_from_slice(&(id.len() as u16).to_le_bytes());
                f.extend_from_slice(id.as_bytes());
            }
            if checksum {
                f.extend_from_slice(&(body.len() as u64).to_le_bytes());
                f.extend_from_slice(&crc32fast::hash(body).to_le_bytes());
            }
            f.extend_from_slice(body);
            f
        };
        let dir = std::env::temp_dir().join(format!("raceway-beds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(FILE);
        let bits = |s: &SystemState| -> Vec<u64> {
            s.particles()
                .pos
                .iter()
                .flat_map(|p| p.to_array())
                .map(f64::to_bits)
                .collect()
        };
        for (format, bytes) in [
            (9, file(9, None, &old_body, false)),
            (10, file(10, None, &old_body, true)),
            (11, file(11, Some(build()), &new_body, true)),
            (12, file(12, Some(build()), &new_body, true)),
            (13, file(13, Some(build()), &new_body, true)),
            (14, file(14, Some(build()), &new_body, true)),
        ] {
            std::fs::write(&path, &bytes).unwrap();
            let (back, skin) = read_bed(&path).unwrap_or_else(|e| panic!("format {format}: {e}"));
            assert_eq!(bits(&back), bits(&state), "format {format}");
            assert_eq!(skin, 6e-4);
            if format < FORMAT {
                let e = read(&path, true).err().expect("an older format resumes");
                assert!(matches!(e, CheckpointError::Older { found, .. } if found == format));
                let e = scenario(&path).expect_err("an older format's scenario is read");
                assert!(matches!(e, CheckpointError::Older { found, .. } if found == format));
            } else {
                let (text, file) = scenario(&path).unwrap();
                assert_eq!((text.as_str(), file.as_str()), ("text", "bed.toml"));
            }
        }
        // A newer format is neither resumed nor read as a bed, and is named as newer.
        std::fs::write(&path, file(FORMAT + 1, Some(build()), &new_body, true)).unwrap();
        for e in [
            read(&path, true).err().expect("a newer format resumes"),
            scenario(&path).expect_err("a newer format's scenario is read"),
            read_bed(&path).expect_err("a newer format is read as a bed"),
        ] {
            assert!(matches!(e, CheckpointError::Format { found, .. } if found == FORMAT + 1));
            assert!(e.to_string().contains("written by a newer raceway"), "{e}");
        }
        std::fs::write(&path, file(4, None, &old_body, false)).unwrap();
        let e = read_bed(&path).expect_err("format 4 is read");
        assert!(e.to_string().contains("checkpoint format 4"), "{e}");
        assert!(!e.to_string().contains("newer"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
