//! Minimal, dependency-free writers for the VTK XML formats that ParaView opens:
//! particle clouds as PolyData (`.vtp`), gas fields as RectilinearGrid (`.vtr`)
//! and time series as PVD collections (`.pvd`); and a reader of the `.vtp` and `.pvd` files
//! it writes ([`read`]).
//!
//! # Format choices
//!
//! * **Appended raw binary** (`<AppendedData encoding="raw">`): the XML part
//!   holds only metadata; every number goes after a single `_` marker as raw
//!   bytes. Compared with inline ASCII or base64 this is the smallest and
//!   fastest encoding that needs no compression library, so a 100k-particle
//!   frame is a handful of `memcpy`s into a buffered file.
//! * **`header_type="UInt64"`**: each appended block is prefixed by its byte
//!   count as a `u64`, so arrays past 4 GiB stay representable and there is
//!   a single code path. This needs file `version="1.0"`, which every
//!   ParaView since 5.0 reads.
//! * **`byte_order="LittleEndian"`**: values are written with `to_le_bytes`,
//!   so the output is byte-identical whatever the host's endianness.
//! * **Atomic files**: every file is written to a sibling `<name>.tmp` and
//!   then renamed over the final name, so a run that stops mid-write never
//!   leaves a truncated file that ParaView would choke on. (No `fsync`: this
//!   guards against the process stopping, not against power loss.)
//!
//! # Example
//!
//! ```no_run
//! use std::path::Path;
//! use vtkxml::{write_points, Array, Data, PvdSeries};
//!
//! let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
//! let diameter = [1e-3, 2e-3];
//! write_points(
//!     Path::new("out/particles_0001.vtp"),
//!     &points,
//!     &[Array::new("diameter", Data::F64(&diameter))],
//! )?;
//! let mut series = PvdSeries::new("out/particles.pvd");
//! series.push(0.01, "particles_0001.vtp")?;
//! # Ok::<(), std::io::Error>(())
//! ```

mod atomic;
mod data;
mod polydata;
mod pvd;
pub mod read;
mod rectilinear;
#[cfg(test)]
mod testutil;
mod xml;

pub use data::{Array, Data};
pub use polydata::write_points;
pub use pvd::PvdSeries;
pub use read::{read_collection, read_points, PointArray, PointCloud};
pub use rectilinear::write_rectilinear_grid;
