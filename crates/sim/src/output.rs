//! Output writers: `series.csv`, `tracks.csv`, VTK snapshots and `summary.json`.
//!
//! Rows are flushed as they are written, so a run that stops keeps everything up to its last row.
//! Whole files (snapshots, the summary) are written to a temporary name and renamed.

use crate::coupling::Coupling;
use crate::raceway;
use dem::{Energy, System};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use vtkxml::{Array, Data, PvdSeries};

/// Columns of `series.csv`, in order, before [`RACEWAY_COLUMNS`] (with a tuyere) and one
/// `pressure_<name>` per probe.
pub const SERIES_COLUMNS: [&str; 15] = [
    "time",
    "particles",
    "kinetic_energy",
    "rotational_energy",
    "potential_energy",
    "elastic_energy",
    "dissipated_energy",
    "removed_energy",
    "ledger_total",
    "particles_lost",
    "gas_work",
    "blast_energy",
    "added_energy",
    "removed_mass",
    "added_mass",
];

/// Columns of `series.csv` after [`SERIES_COLUMNS`] when the gas has a tuyere: the raceway in
/// front of the first tuyere (`crate::raceway`).
pub const RACEWAY_COLUMNS: [&str; 4] = [
    "raceway_depth",
    "raceway_height",
    "raceway_volume",
    "burden_descent",
];

/// Column of `series.csv` after the raceway's when a tuyere follows a schedule: the blast volume
/// of all tuyeres at that time, Nm³/s.
pub const BLAST_COLUMN: &str = "blast_volume";

/// An I/O failure with the path it concerns.
#[derive(Debug)]
pub struct OutputError {
    pub path: PathBuf,
    pub source: io::Error,
}

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for OutputError {}

pub(crate) fn at(path: &Path) -> impl Fn(io::Error) -> OutputError + '_ {
    move |source| OutputError {
        path: path.to_path_buf(),
        source,
    }
}

/// A CSV file written row by row.
struct Csv {
    path: PathBuf,
    w: BufWriter<File>,
}

impl Csv {
    fn create(path: PathBuf, header: &[&str]) -> Result<Self, OutputError> {
        let f = File::create(&path).map_err(at(&path))?;
        let mut csv = Self {
            w: BufWriter::new(f),
            path,
        };
        csv.row(|w| write!(w, "{}", header.join(",")))?;
        Ok(csv)
    }

    /// Reopens a file written before, cut back to its first `len` bytes, to append to it.
    fn reopen(path: PathBuf, len: u64) -> Result<Self, OutputError> {
        let mut f = OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(at(&path))?;
        f.set_len(len)
            .and_then(|_| f.seek(SeekFrom::End(0)))
            .map_err(at(&path))?;
        Ok(Self {
            w: BufWriter::new(f),
            path,
        })
    }

    /// Bytes written so far, everything flushed.
    fn len(&mut self) -> Result<u64, OutputError> {
        self.flush()?;
        self.w.get_mut().stream_position().map_err(at(&self.path))
    }

    fn row(
        &mut self,
        f: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
    ) -> Result<(), OutputError> {
        let r = f(&mut self.w).and_then(|_| writeln!(self.w));
        r.map_err(at(&self.path))
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        self.w.flush().map_err(at(&self.path))
    }
}

/// What the latest `series.csv` row said, for the log line of a run off a terminal.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RowSummary {
    /// J.
    pub kinetic_energy: f64,
    /// The first probe's gauge pressure, Pa.
    pub pressure: Option<f64>,
    /// The raceway's depth, m.
    pub raceway_depth: Option<f64>,
}

/// All the files of one run directory.
pub struct Writers {
    series: Csv,
    probes: Vec<[f64; 3]>,
    /// The opening whose raceway the series follows, and the cavity's voidage threshold.
    raceway: Option<(raceway::Opening, f64)>,
    /// Whether the series has [`BLAST_COLUMN`].
    blast: bool,
    tracks: Option<(Csv, Vec<u64>)>,
    snapshots: Option<Snapshots>,
}

/// Where the files of a run stand, for a checkpoint: the lengths of the CSV files (a resumed run
/// cuts them back to these, dropping rows written after the checkpoint) and the snapshot count.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WritersState {
    series_len: u64,
    tracks_len: Option<u64>,
    snapshots: usize,
}

/// The snapshot directory, its series and the next index.
struct Snapshots {
    dir: PathBuf,
    particles: PvdSeries,
    gas: Option<PvdSeries>,
    index: usize,
}

impl Writers {
    /// Creates the output directory and opens its files. `probes` are names and positions;
    /// `gas` says whether gas snapshots go with the particle ones; `raceway`, the opening whose
    /// raceway the series follows and the cavity's voidage threshold, adds [`RACEWAY_COLUMNS`];
    /// `blast` adds [`BLAST_COLUMN`].
    pub fn create(
        dir: &Path,
        track: &[u64],
        probes: &[(String, [f64; 3])],
        snapshots: bool,
        gas: bool,
        (raceway, blast): (Option<(raceway::Opening, f64)>, bool),
    ) -> Result<Self, OutputError> {
        std::fs::create_dir_all(dir).map_err(at(dir))?;
        let probe_columns: Vec<String> = probes
            .iter()
            .map(|(name, _)| format!("pressure_{name}"))
            .collect();
        let header: Vec<&str> = SERIES_COLUMNS
            .iter()
            .copied()
            .chain(raceway.iter().flat_map(|_| RACEWAY_COLUMNS))
            .chain(blast.then_some(BLAST_COLUMN))
            .chain(probe_columns.iter().map(String::as_str))
            .collect();
        let series = Csv::create(dir.join("series.csv"), &header)?;
        let tracks = if track.is_empty() {
            None
        } else {
            let header = [
                "time", "id", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz",
            ];
            Some((
                Csv::create(dir.join("tracks.csv"), &header)?,
                track.to_vec(),
            ))
        };
        let snapshots = if snapshots {
            let sdir = dir.join("snapshots");
            std::fs::create_dir_all(&sdir).map_err(at(&sdir))?;
            Some(Snapshots {
                particles: PvdSeries::new(sdir.join("particles.pvd")),
                gas: gas.then(|| PvdSeries::new(sdir.join("gas.pvd"))),
                dir: sdir,
                index: 0,
            })
        } else {
            None
        };
        Ok(Self {
            series,
            probes: probes.iter().map(|(_, x)| *x).collect(),
            raceway,
            blast,
            tracks,
            snapshots,
        })
    }

    /// Flushes everything and says where the files stand.
    pub fn state(&mut self) -> Result<WritersState, OutputError> {
        Ok(WritersState {
            series_len: self.series.len()?,
            tracks_len: match &mut self.tracks {
                Some((csv, _)) => Some(csv.len()?),
                None => None,
            },
            snapshots: self.snapshots.as_ref().map_or(0, |s| s.index),
        })
    }

    /// Reopens the files of `dir` as they stood at `state`, taken at simulated time `time`, to
    /// continue appending (the arguments as for [`Writers::create`]).
    pub fn reopen(
        dir: &Path,
        track: &[u64],
        probes: &[(String, [f64; 3])],
        gas: bool,
        (raceway, blast): (Option<(raceway::Opening, f64)>, bool),
        (state, time): (&WritersState, f64),
    ) -> Result<Self, OutputError> {
        let series = Csv::reopen(dir.join("series.csv"), state.series_len)?;
        let tracks = match state.tracks_len {
            Some(len) => Some((Csv::reopen(dir.join("tracks.csv"), len)?, track.to_vec())),
            None => None,
        };
        let sdir = dir.join("snapshots");
        let open = |name: &str| {
            let path = sdir.join(name);
            PvdSeries::open_existing(&path, time).or_else(|e| match e.kind() {
                io::ErrorKind::NotFound => Ok(PvdSeries::new(&path)),
                _ => Err(OutputError { path, source: e }),
            })
        };
        let snapshots = if sdir.is_dir() {
            Some(Snapshots {
                particles: open("particles.pvd")?,
                gas: if gas { Some(open("gas.pvd")?) } else { None },
                dir: sdir,
                index: state.snapshots,
            })
        } else {
            None
        };
        Ok(Self {
            series,
            probes: probes.iter().map(|(_, x)| *x).collect(),
            raceway,
            blast,
            tracks,
            snapshots,
        })
    }

    /// Writes one row of `series.csv` and returns the few of its values that the run's log
    /// line shows.
    pub fn series_row(
        &mut self,
        sys: &System,
        e: &Energy,
        gas: Option<&Coupling>,
    ) -> Result<RowSummary, OutputError> {
        let n = sys.particles.len();
        let mut summary = RowSummary {
            kinetic_energy: e.kinetic(),
            pressure: None,
            raceway_depth: None,
        };
        let blast = gas.map_or(0.0, Coupling::blast_energy);
        let (probes, followed, blast_column) = (&self.probes, self.raceway, self.blast);
        self.series.row(|w| {
            write!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                sys.time(),
                n,
                e.kinetic(),
                e.rotational,
                e.potential,
                e.elastic,
                e.dissipated,
                e.removed,
                e.total(),
                sys.lost(),
                e.external_work,
                blast,
                e.added,
                sys.removed_mass(),
                sys.added_mass()
            )?;
            if let (Some(c), Some((opening, theta))) = (gas, followed) {
                let cavity = raceway::cavity(c.void_fraction(), c.gas().grid(), &opening, theta);
                let roof = raceway::roof(&cavity, &opening);
                let descent = raceway::burden_descent(&sys.particles, &opening, roof);
                write!(
                    w,
                    ",{},{},{},{descent}",
                    cavity.depth, cavity.height, cavity.volume
                )?;
                summary.raceway_depth = Some(cavity.depth);
            }
            if let (Some(c), true) = (gas, blast_column) {
                let t = sys.time();
                let tuyeres = &c.gas().boundary_conditions().tuyeres;
                let now: f64 = tuyeres
                    .iter()
                    .map(|y| y.blast_volume * y.ramp.factor(t))
                    .sum();
                write!(w, ",{now}")?;
            }
            if let Some(c) = gas {
                for x in probes {
                    let p = c.pressure_at(*x);
                    summary.pressure.get_or_insert(p);
                    write!(w, ",{p}")?;
                }
            }
            Ok(())
        })?;
        self.series.flush()?;
        Ok(summary)
    }

    pub fn track_rows(&mut self, sys: &System) -> Result<(), OutputError> {
        let Some((csv, ids)) = &mut self.tracks else {
            return Ok(());
        };
        let p = &sys.particles;
        let mut slot = vec![usize::MAX; ids.len()];
        for (i, id) in p.id.iter().enumerate() {
            if let Some(k) = ids.iter().position(|t| t == id) {
                slot[k] = i;
            }
        }
        for (k, &i) in slot.iter().enumerate() {
            if i == usize::MAX {
                continue; // removed from the system
            }
            let (x, v, w) = (p.pos[i], p.vel[i], p.omega[i]);
            csv.row(|out| {
                write!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{}",
                    sys.time(),
                    ids[k],
                    x.x,
                    x.y,
                    x.z,
                    v.x,
                    v.y,
                    v.z,
                    w.x,
                    w.y,
                    w.z
                )
            })?;
        }
        // Flushed at every time, as series.csv is, so that a killed run's tracks keep up.
        csv.flush()
    }

    /// Writes `particles_NNNNNN.vtp` and, with gas, `gas_NNNNNN.vtr`, and adds them to their
    /// `.pvd` series.
    pub fn snapshot(&mut self, sys: &System, gas: Option<&Coupling>) -> Result<(), OutputError> {
        let Some(snaps) = &mut self.snapshots else {
            return Ok(());
        };
        let p = &sys.particles;
        let name = format!("particles_{:06}.vtp", snaps.index);
        let path = snaps.dir.join(&name);
        let pts: Vec<[f64; 3]> = p.pos.iter().map(|v| v.to_array()).collect();
        let vel: Vec<[f64; 3]> = p.vel.iter().map(|v| v.to_array()).collect();
        let omega: Vec<[f64; 3]> = p.omega.iter().map(|v| v.to_array()).collect();
        let diameter: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
        let force: Vec<[f64; 3]> = p.external.iter().map(|v| v.to_array()).collect();
        vtkxml::write_points(
            &path,
            &pts,
            &[
                Array::new("id", Data::U64(&p.id)),
                Array::new("diameter", Data::F64(&diameter)),
                Array::new("velocity", Data::Vec3F64(&vel)),
                Array::new("angular_velocity", Data::Vec3F64(&omega)),
                Array::new("gas_force", Data::Vec3F64(&force)),
            ],
        )
        .map_err(at(&path))?;
        let pvd_path = snaps.particles.path().to_path_buf();
        snaps
            .particles
            .push(sys.time(), name)
            .map_err(at(&pvd_path))?;
        if let (Some(c), Some(series)) = (gas, &mut snaps.gas) {
            let name = format!("gas_{:06}.vtr", snaps.index);
            let path = snaps.dir.join(&name);
            write_gas(&path, c).map_err(at(&path))?;
            let pvd_path = series.path().to_path_buf();
            series.push(sys.time(), name).map_err(at(&pvd_path))?;
        }
        snaps.index += 1;
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.series.flush()?;
        if let Some((csv, _)) = &mut self.tracks {
            csv.flush()?;
        }
        Ok(())
    }
}

/// The gas field as a rectilinear grid: cell data `voidage`, `pressure` (gauge, Pa), `velocity`
/// (interstitial, at the cell centre, m/s) and `superficial_velocity` (ε·u, m/s).
fn write_gas(path: &Path, c: &Coupling) -> io::Result<()> {
    let gas = c.gas();
    let g = gas.grid();
    let nodes = |a: usize| -> Vec<f64> {
        (0..=g.n[a])
            .map(|i| g.min[a] + i as f64 * g.dx[a])
            .collect()
    };
    let eps: Vec<f64> = c.void_fraction().values().collect();
    let pressure: Vec<f64> = gas.pressure().values().collect();
    let mut velocity = Vec::with_capacity(eps.len());
    for k in 0..g.n[2] {
        for j in 0..g.n[1] {
            for i in 0..g.n[0] {
                velocity.push(gas.velocity_at_cell_centre(i, j, k));
            }
        }
    }
    let superficial: Vec<[f64; 3]> = velocity
        .iter()
        .zip(&eps)
        .map(|(u, e)| u.map(|x| e * x))
        .collect();
    vtkxml::write_rectilinear_grid(
        path,
        &nodes(0),
        &nodes(1),
        &nodes(2),
        &[
            Array::new("voidage", Data::F64(&eps)),
            Array::new("pressure", Data::F64(&pressure)),
            Array::new("velocity", Data::Vec3F64(&velocity)),
            Array::new("superficial_velocity", Data::Vec3F64(&superficial)),
        ],
    )
}

/// Writes `value` as pretty JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), OutputError> {
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).expect("JSON values always serialise");
    std::fs::write(&tmp, text + "\n").map_err(at(&tmp))?;
    std::fs::rename(&tmp, path).map_err(at(path))
}
