use super::*;
use crate::analyze::{analyze, Options};
use crate::plots::tests::{is_png, is_svg, synthetic_run};
use vtkxml::{write_points, Array, Data, PvdSeries};

/// Writes two snapshots of a bed of 6 mm particles on a lattice, 0.06 s apart: at rest, then
/// blown from the tuyere (x−, at z = 35 mm) with speeds falling off with the distance from it.
fn write_snapshots(dir: &Path) {
    let snaps = dir.join("snapshots");
    std::fs::create_dir_all(&snaps).unwrap();
    let mut pvd = PvdSeries::new(snaps.join("particles.pvd"));
    let mut points = Vec::new();
    for i in 0..20 {
        for j in 0..3 {
            for k in 0..25 {
                let x = 0.003 + 0.006 * i as f64;
                let y = 0.004 + 0.006 * j as f64;
                points.push([x, y, 0.003 + 0.006 * k as f64]);
            }
        }
    }
    let diameter = vec![0.006; points.len()];
    for (index, time) in [0.0, 0.06].into_iter().enumerate() {
        let velocity: Vec<[f64; 3]> = points
            .iter()
            .map(|p| {
                let r = ((p[0]).powi(2) + (p[2] - 0.035).powi(2)).sqrt();
                let s = if index == 0 {
                    0.0
                } else {
                    2.0 * (-r / 0.03).exp()
                };
                [
                    s * p[0] / r.max(1e-9),
                    0.0,
                    s * (p[2] - 0.035) / r.max(1e-9),
                ]
            })
            .collect();
        let name = format!("particles_{index:06}.vtp");
        write_points(
            &snaps.join(&name),
            &points,
            &[
                Array::new("diameter", Data::F64(&diameter)),
                Array::new("velocity", Data::Vec3F64(&velocity)),
            ],
        )
        .unwrap();
        pvd.push(time, name).unwrap();
    }
}

#[test]
fn snapshots_become_pictures() {
    let dir = synthetic_run("particles");
    write_snapshots(&dir);
    let (a, _) = analyze(&dir, &Options::default()).unwrap();
    let figures = pictures(&dir, &dir, &a, &[0.01, 0.02, 0.05, 0.07]).unwrap();
    let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["particles-t0ms", "particles-t60ms"]);
    for f in &figures {
        assert!(is_png(&f.png), "{}", f.png.display());
        assert!(is_svg(&f.svg), "{}", f.svg.display());
        assert!(f.caption.contains("y = 10.0 ± 3.0 mm"), "{}", f.caption);
    }
}

#[test]
fn no_snapshots_no_pictures_and_a_bad_one_is_bad_input() {
    let dir = synthetic_run("particles-none");
    let (a, _) = analyze(&dir, &Options::default()).unwrap();
    assert!(pictures(&dir, &dir, &a, &[0.5]).unwrap().is_empty());
    write_snapshots(&dir);
    std::fs::write(
        dir.join("snapshots/particles_000001.vtp"),
        b"<VTKFile>garbage",
    )
    .unwrap();
    let err = pictures(&dir, &dir, &a, &[0.06]).unwrap_err();
    assert_eq!(err.exit_code(), 2, "{err}");
    assert!(err.to_string().contains("particles_000001.vtp"), "{err}");
}

#[test]
fn nearest_snapshots_once_each_at_most_four() {
    let entries: Vec<(f64, String)> = (0..10).map(|i| (0.1 * i as f64, format!("{i}"))).collect();
    let picked = nearest(&entries, &[0.52, 0.0, f64::NAN, 0.49, 0.9, 0.31, 0.7]);
    let files: Vec<&str> = picked.iter().map(|p| p.1).collect();
    assert_eq!(files, ["0", "3", "5", "7"]);
    assert!(nearest(&[], &[1.0]).is_empty());
}

#[test]
fn file_names_differ() {
    assert_eq!(
        file_names(&[0.0, 0.060000991]),
        ["particles-t0ms", "particles-t60ms"]
    );
    assert_eq!(
        file_names(&[0.0101, 0.0102]),
        ["particles-t10.1ms", "particles-t10.2ms"]
    );
    assert_eq!(
        file_names(&[0.01, 0.01]),
        ["particles-t10.000000ms-0", "particles-t10.000000ms-1"]
    );
}

/// A second analysis at other times leaves only its own pictures in `plots/`, and the other
/// plots in place.
#[test]
fn a_new_analysis_removes_the_pictures_of_an_earlier_one() {
    let dir = synthetic_run("particles-again");
    write_snapshots(&dir);
    let listing = || {
        let mut names: Vec<String> = std::fs::read_dir(dir.join("plots"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("particles-t"))
            .collect();
        names.sort();
        names
    };
    for (times, want) in [(0.0, "particles-t0ms"), (0.06, "particles-t60ms")] {
        let opts = Options {
            pictures: Some(vec![times]),
            ..Options::default()
        };
        let (a, t) = analyze(&dir, &opts).unwrap();
        crate::outputs::write_outputs(&dir, &a, &t, &opts).unwrap();
        assert_eq!(listing(), [format!("{want}.png"), format!("{want}.svg")]);
    }
    assert!(dir.join("plots/pressure-kinetic.png").exists());
}
