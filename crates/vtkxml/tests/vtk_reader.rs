//! Checks the writers against VTK's own XML readers (those ParaView uses),
//! through `tests/read_vtk.py` and the `vtk` package from PyPI.
//!
//! If `python3` cannot import `vtk`, the test installs it into a virtual environment under the
//! target folder (once); where that is impossible (offline) it says so in one loud line and skips.
//! Set `RACEWAY_SKIP_VTK=1` to skip it deliberately.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use vtkxml::{write_points, write_rectilinear_grid, Array, Data, PvdSeries};

mod support {
    pub mod python_vtk;
}
use support::python_vtk::python_with_vtk;

/// What VTK saw, keyed by (file name, fact), as printed by read_vtk.py.
struct Facts(HashMap<(String, String), Vec<String>>);

impl Facts {
    fn read(python: &Path, files: &[PathBuf]) -> Self {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_vtk.py");
        let out = Command::new(python)
            .arg(script)
            .args(files)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
        let stdout = String::from_utf8(out.stdout).unwrap();
        assert!(
            out.status.success(),
            "read_vtk.py failed:\n{}\n{stdout}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut facts = HashMap::new();
        for line in stdout.lines() {
            let mut words = line.split_whitespace().map(str::to_string);
            let (file, key) = (words.next().unwrap(), words.next().unwrap());
            facts.insert((file, key), words.collect());
        }
        Self(facts)
    }

    fn get(&self, file: &str, key: &str) -> &[String] {
        self.0
            .get(&(file.to_string(), key.to_string()))
            .unwrap_or_else(|| panic!("VTK reported no {key} for {file}"))
    }

    fn parsed<T: std::str::FromStr>(&self, file: &str, key: &str) -> Vec<T>
    where
        T::Err: std::fmt::Debug,
    {
        self.get(file, key)
            .iter()
            .map(|v| v.parse().unwrap())
            .collect()
    }

    fn count(&self, file: &str, key: &str) -> usize {
        let v: Vec<usize> = self.parsed(file, key);
        assert_eq!(v.len(), 1, "{file} {key}");
        v[0]
    }

    /// (components, numpy dtype, flattened values) of a data array.
    fn array<T: std::str::FromStr>(&self, file: &str, name: &str) -> (usize, String, Vec<T>)
    where
        T::Err: std::fmt::Debug,
    {
        let words = self.get(file, &format!("array:{name}"));
        let values = words[2..].iter().map(|v| v.parse().unwrap()).collect();
        (words[0].parse().unwrap(), words[1].clone(), values)
    }

    fn array_names(&self, file: &str) -> Vec<String> {
        let mut names: Vec<String> = self
            .0
            .keys()
            .filter(|(f, _)| f == file)
            .filter_map(|(_, k)| k.strip_prefix("array:").map(str::to_string))
            .collect();
        names.sort();
        names
    }
}

#[test]
fn vtk_reads_what_we_write() {
    let Some(python) = python_with_vtk() else {
        return;
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("vtk_reader");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let written = Written {
        particles: write_particles(&dir),
        gas: write_gas(&dir),
    };
    let mut files = vec![
        dir.join("particles_2.vtp"),
        dir.join("particles_0.vtp"),
        dir.join("particles_1.vtp"),
        dir.join("gas_0.vtr"),
    ];
    files.push(write_series(&dir));
    let facts = Facts::read(&python, &files);
    eprintln!("VTK version {}", facts.get("vtk", "version")[0]);
    check_particles(&facts, &written.particles);
    check_gas(&facts, &written.gas);
    check_series(&facts);
}

/// What the test wrote, to compare with what VTK reads.
struct Written {
    particles: Particles,
    gas: Gas,
}

struct Particles {
    points: [[f64; 3]; 5],
    ids: [u64; 5],
    signed: [i64; 5],
    diameter: [f64; 5],
    velocity: [[f64; 3]; 5],
    omega: [[f64; 3]; 5],
    temperature: [f32; 5],
    material: [i32; 5],
}

struct Gas {
    nodes: [Vec<f64>; 3],
    cells: [usize; 3],
    voidage: Vec<f64>,
    pressure: Vec<f64>,
    velocity: Vec<[f64; 3]>,
}

/// The code each gas cell's voidage carries: its (i, j, k).
fn code(i: usize, j: usize, k: usize) -> f64 {
    (100 * i + 10 * j + k) as f64
}

/// Particles: ids beyond i64/f64 precision, negative signed ids, all kinds; and files of zero and
/// one point.
fn write_particles(dir: &Path) -> Particles {
    let points = [
        [0.0, 0.0, 0.0],
        [1.0, 2.0, 3.0],
        [-1.5, 0.25, 1e-9],
        [4.0, 5.0, 6.0],
        [7.0, -8.0, 9.5],
    ];
    let ids: [u64; 5] = [0, 1, 2, (1 << 53) + 1, u64::MAX];
    let signed: [i64; 5] = [i64::MIN, -1, 0, 1, i64::MAX];
    let diameter = [1e-3, 1.5e-3, 2e-3, 2.5e-3, 0.1];
    let velocity = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.1, 0.2, 0.3],
        [-1.0, -2.0, -3.0],
    ];
    let omega = [
        [10.0, 0.0, 0.0],
        [0.0, 20.0, 0.0],
        [0.0, 0.0, 30.0],
        [1.0, 2.0, 3.0],
        [0.5, 0.5, 0.5],
    ];
    let temperature = [300.5f32, 301.0, 302.25, 303.0, 304.125];
    let material = [0i32, 1, -1, i32::MAX, i32::MIN];
    let vtp = dir.join("particles_2.vtp");
    write_points(
        &vtp,
        &points,
        &[
            Array::new("id", Data::U64(&ids)),
            Array::new("id_signed", Data::I64(&signed)),
            Array::new("diameter", Data::F64(&diameter)),
            Array::new("velocity", Data::Vec3F64(&velocity)),
            Array::new("angular_velocity", Data::Vec3F64(&omega)),
            Array::new("temperature", Data::F32(&temperature)),
            Array::new("material", Data::I32(&material)),
        ],
    )
    .unwrap();
    let empty = dir.join("particles_0.vtp");
    write_points(&empty, &[], &[Array::new("diameter", Data::F64(&[]))]).unwrap();
    let single = dir.join("particles_1.vtp");
    write_points(
        &single,
        &[[0.5, 0.5, 0.5]],
        &[
            Array::new("id", Data::U64(&[7])),
            Array::new("velocity", Data::Vec3F64(&[[1.0, 2.0, 3.0]])),
        ],
    )
    .unwrap();
    Particles {
        points,
        ids,
        signed,
        diameter,
        velocity,
        omega,
        temperature,
        material,
    }
}

/// Gas: a non-uniform 3x4x2 grid; each cell's voidage encodes its (i, j, k).
fn write_gas(dir: &Path) -> Gas {
    let (x, y, z) = (
        [0.0, 0.1, 0.3, 0.6],
        [0.0, 1.0, 2.0, 4.0, 8.0],
        [-1.0, 0.0, 0.5],
    );
    let (nx, ny, nz) = (3, 4, 2);
    let mut voidage = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                voidage.push(code(i, j, k));
            }
        }
    }
    let pressure: Vec<f64> = (0..nx * ny * nz).map(|c| 1e5 + c as f64 * 0.5).collect();
    let gas_velocity: Vec<[f64; 3]> = (0..nx * ny * nz)
        .map(|c| [c as f64, -(c as f64), 0.25])
        .collect();
    let vtr = dir.join("gas_0.vtr");
    write_rectilinear_grid(
        &vtr,
        &x,
        &y,
        &z,
        &[
            Array::new("voidage", Data::F64(&voidage)),
            Array::new("pressure", Data::F64(&pressure)),
            Array::new("velocity", Data::Vec3F64(&gas_velocity)),
        ],
    )
    .unwrap();
    Gas {
        nodes: [x.to_vec(), y.to_vec(), z.to_vec()],
        cells: [nx, ny, nz],
        voidage,
        pressure,
        velocity: gas_velocity,
    }
}

/// A series written, partly dropped by a "resume" at t = 0.1, then extended; returns its path.
fn write_series(dir: &Path) -> std::path::PathBuf {
    let pvd = dir.join("particles.pvd");
    let mut series = PvdSeries::new(&pvd);
    series.push(0.0, "particles_0.vtp").unwrap();
    series.push(0.1, "particles_1.vtp").unwrap();
    series
        .push(0.2, "stale_frame_that_resume_drops.vtp")
        .unwrap();
    let mut series = PvdSeries::open_existing(&pvd, 0.1).unwrap();
    series.push(0.2, "particles_2.vtp").unwrap();
    pvd
}

fn check_particles(facts: &Facts, w: &Particles) {
    let Particles {
        points,
        ids,
        signed,
        diameter,
        velocity,
        omega,
        temperature,
        material,
    } = w;
    let f = "particles_2.vtp";
    assert_eq!(facts.count(f, "npoints"), 5);
    assert_eq!(facts.count(f, "nverts"), 5);
    assert_eq!(facts.count(f, "ncells"), 5);
    assert_eq!(facts.parsed::<f64>(f, "points"), points.as_flattened());
    assert_eq!(
        facts.array_names(f),
        [
            "angular_velocity",
            "diameter",
            "id",
            "id_signed",
            "material",
            "temperature",
            "velocity"
        ]
    );
    assert_eq!(
        facts.array::<u64>(f, "id"),
        (1, "uint64".into(), ids.to_vec())
    );
    assert_eq!(
        facts.array::<i64>(f, "id_signed"),
        (1, "int64".into(), signed.to_vec())
    );
    assert_eq!(
        facts.array::<f64>(f, "diameter"),
        (1, "float64".into(), diameter.to_vec())
    );
    assert_eq!(
        facts.array::<f64>(f, "velocity"),
        (3, "float64".into(), velocity.as_flattened().to_vec())
    );
    assert_eq!(
        facts.array::<f64>(f, "angular_velocity"),
        (3, "float64".into(), omega.as_flattened().to_vec())
    );
    assert_eq!(
        facts.array::<f32>(f, "temperature"),
        (1, "float32".into(), temperature.to_vec())
    );
    assert_eq!(
        facts.array::<i32>(f, "material"),
        (1, "int32".into(), material.to_vec())
    );

    // --- zero and one point
    let f = "particles_0.vtp";
    assert_eq!(
        (facts.count(f, "npoints"), facts.count(f, "nverts")),
        (0, 0)
    );
    assert_eq!(
        facts.array::<f64>(f, "diameter"),
        (1, "float64".into(), vec![])
    );
    let f = "particles_1.vtp";
    assert_eq!(
        (facts.count(f, "npoints"), facts.count(f, "nverts")),
        (1, 1)
    );
    assert_eq!(facts.parsed::<f64>(f, "points"), [0.5, 0.5, 0.5]);
    assert_eq!(facts.array::<u64>(f, "id"), (1, "uint64".into(), vec![7]));
    assert_eq!(
        facts.array::<f64>(f, "velocity"),
        (3, "float64".into(), vec![1.0, 2.0, 3.0])
    );
}

fn check_gas(facts: &Facts, w: &Gas) {
    let ([x, y, z], [nx, ny, nz]) = (&w.nodes, w.cells);
    let (pressure, gas_velocity) = (&w.pressure, &w.velocity);
    let f = "gas_0.vtr";
    assert_eq!(facts.parsed::<usize>(f, "dims"), [nx + 1, ny + 1, nz + 1]);
    assert_eq!(facts.count(f, "ncells"), nx * ny * nz);
    assert_eq!(facts.parsed::<f64>(f, "coords_x"), *x);
    assert_eq!(facts.parsed::<f64>(f, "coords_y"), *y);
    assert_eq!(facts.parsed::<f64>(f, "coords_z"), *z);
    assert_eq!(facts.array_names(f), ["pressure", "velocity", "voidage"]);
    assert_eq!(
        facts.array::<f64>(f, "pressure"),
        (1, "float64".into(), pressure.clone())
    );
    assert_eq!(
        facts.array::<f64>(f, "velocity"),
        (3, "float64".into(), gas_velocity.as_flattened().to_vec())
    );
    // The documented ordering (x fastest, then y, then z) is VTK's: the cell
    // VTK puts at id c is geometrically cell (i, j, k), and carries its code.
    let (_, _, read_voidage) = facts.array::<f64>(f, "voidage");
    assert_eq!(read_voidage, w.voidage);
    let centers: Vec<f64> = facts.parsed(f, "cell_centers");
    let locate =
        |nodes: &[f64], c: f64| nodes.windows(2).position(|w| w[0] < c && c < w[1]).unwrap();
    for (id, center) in centers.chunks(3).enumerate() {
        let (i, j, k) = (
            locate(x, center[0]),
            locate(y, center[1]),
            locate(z, center[2]),
        );
        assert_eq!(id, i + nx * (j + ny * k), "cell id of ({i}, {j}, {k})");
        assert_eq!(
            read_voidage[id],
            code(i, j, k),
            "voidage of cell ({i}, {j}, {k})"
        );
    }
}

fn check_series(facts: &Facts) {
    let f = "particles.pvd";
    assert_eq!(facts.parsed::<f64>(f, "times"), [0.0, 0.1, 0.2]);
    assert_eq!(
        facts.get(f, "files"),
        ["particles_0.vtp", "particles_1.vtp", "particles_2.vtp"]
    );
    assert_eq!(facts.parsed::<usize>(f, "npoints"), [0, 1, 5]);
    let reader = &facts.get(f, "reader")[0];
    eprintln!("PVD checked with {reader}");
    if reader == "vtkPVDReader" {
        assert_eq!(facts.count(f, "reader_timesteps"), 3);
    }
}
