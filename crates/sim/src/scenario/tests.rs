//! Unit tests of `--set`, line lookup, defaults and robustness. The good/bad file corpus lives in
//! `crates/sim/tests/scenario_corpus.rs`.

use super::error::line_of_key;
use super::gas::DEFAULT_BLAST_TEMPERATURE;
use super::*;

pub(super) const MINIMAL: &str = r#"[run]
end_time = 0.1

[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]

[particles]
diameter = 0.006
density = 1000.0

[[particles.insert]]
position = [0.05, 0.05, 0.05]

[[particles.fill]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.05]
count = 10

[contact.particle]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3

[contact.wall]
stiffness = 1.6e4
restitution = 0.9
friction = 0.3
"#;

fn parse(sets: &[&str]) -> Result<Scenario, ScenarioError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    parse_str("dir/box.toml", MINIMAL, &sets)
}

fn parse_err(sets: &[&str]) -> ScenarioError {
    parse(sets).expect_err("should fail")
}

#[test]
fn defaults_are_filled_in() {
    let s = parse(&[]).unwrap();
    assert_eq!(s.name, "box");
    assert_eq!(s.run.dt, None);
    assert_eq!(s.run.seed, 1);
    assert_eq!(s.run.max_overlap, 0.25);
    assert_eq!(s.domain.walls, Face::ALL);
    assert_eq!(s.domain.gravity, [0.0, 0.0, -9.81]);
    assert!(!s.particles.frozen);
    assert_eq!(s.particles.insert[0].velocity, [0.0; 3]);
    assert_eq!(s.particles.insert[0].diameter, None);
    assert!((s.contact.wall.stiffness_ratio - 0.8235294117647058).abs() < 1e-15);
    assert_eq!(s.output.series_interval, 1e-3);
    assert_eq!(s.output.track_interval, 1e-3);
    assert_eq!(s.output.snapshot_interval, 0.0);
    assert_eq!(s.output.efficiency_window, None);
    assert_eq!(s.output.efficiency_margin, None);
    assert_eq!(s.output.raceway_voidage, crate::raceway::DEFAULT_VOIDAGE);
    assert_eq!(s.particle_count(), 11);
}

#[test]
fn track_interval_defaults_to_series_interval() {
    let text = format!("{MINIMAL}\n[output]\nseries_interval = 0.01\n");
    let s = parse_str("a.toml", &text, &[]).unwrap();
    assert_eq!(s.output.track_interval, 0.01);
}

#[test]
fn summary_json_has_the_defaults() {
    let json = serde_json::to_value(parse(&[]).unwrap()).unwrap();
    assert_eq!(json["name"], "box");
    assert_eq!(json["run"]["seed"], 1);
    assert_eq!(json["domain"]["walls"][1], "x+");
    assert_eq!(json["output"]["track_interval"], 1e-3);
}

#[test]
fn face_names_match_serde() {
    for face in Face::ALL {
        let json = serde_json::to_string(&face).unwrap();
        assert_eq!(json, format!("\"{}\"", face.name()));
        assert_eq!(face.is_max(), face.name().ends_with('+'));
        assert_eq!(["x", "y", "z"][face.axis()], &face.name()[..1]);
    }
}

#[test]
fn set_overrides_a_scalar() {
    let s = parse(&["run.end_time=0.5", "run.seed=7"]).unwrap();
    assert_eq!(s.run.end_time, 0.5);
    assert_eq!(s.run.seed, 7);
}

#[test]
fn set_adds_an_absent_known_key() {
    let s = parse(&["run.dt = 1e-6"]).unwrap();
    assert_eq!(s.run.dt, Some(1e-6));
}

#[test]
fn set_indexes_arrays_of_tables_and_arrays() {
    let s = parse(&["particles.fill.0.count=5", "domain.max.2=0.2"]).unwrap();
    assert_eq!(s.particles.fill[0].count, 5);
    assert_eq!(s.domain.max, [0.1, 0.1, 0.2]);
    let s = parse(&["particles.insert.0.velocity=[1, 2, 3]"]).unwrap();
    assert_eq!(s.particles.insert[0].velocity, [1.0, 2.0, 3.0]);
}

#[test]
fn set_takes_arrays_and_bare_strings() {
    let s = parse(&[r#"domain.walls=["x-","z-"]"#]).unwrap();
    assert_eq!(s.domain.walls, [Face::XMin, Face::ZMin]);
    let s = parse(&[r#"domain.walls=["x-","z-"]"#, "domain.walls.1=z+"]).unwrap();
    assert_eq!(s.domain.walls, [Face::XMin, Face::ZMax]);
    let s = parse(&["particles.frozen=true"]).unwrap();
    assert!(s.particles.frozen);
}

#[test]
fn set_value_goes_through_the_checks() {
    let e = parse_err(&["contact.particle.restitution=1.5"]);
    assert_eq!(e.key.as_deref(), Some("contact.particle.restitution"));
    assert_eq!(e.line, None, "the bad value is not on any line of the file");
    assert_eq!(
        e.to_string(),
        "dir/box.toml: contact.particle.restitution: must be in (0, 1], got 1.5 \
         (from --set contact.particle.restitution=1.5)"
    );
    let e = parse_err(&["run.end_time=soon"]);
    assert!(e.message.contains("invalid type: string \"soon\""), "{e}");
}

#[test]
fn set_of_an_unknown_key_is_rejected_by_strict_parsing() {
    let e = parse_err(&["run.typo=1"]);
    assert_eq!(e.key.as_deref(), Some("run.typo"));
    assert!(e.message.starts_with("unknown field `typo`"), "{e}");
    assert!(e.message.ends_with("(from --set run.typo=1)"), "{e}");
    let e = parse_err(&["x=foo"]);
    assert_eq!(e.key.as_deref(), Some("x"));
}

#[test]
fn set_through_a_missing_table_is_an_error() {
    let e = parse_err(&["gas.inlet.0.blast_volume=2.6"]);
    assert_eq!(e.file, "--set");
    assert_eq!(e.key.as_deref(), Some("gas.inlet.0.blast_volume"));
    assert_eq!(
        e.to_string(),
        "--set: gas.inlet.0.blast_volume: there is no `gas` in dir/box.toml"
    );
    let e = parse_err(&["output.track=[0]"]);
    assert!(e.message.contains("there is no `output`"), "{e}");
}

/// A face's own contact law may be set where the file has none: `contact.face` and the face's
/// table are created (their names are fixed), and nothing else is.
#[test]
fn set_creates_a_face_contact_table_and_nothing_else() {
    let s = parse(&["contact.face.y-.friction=0", "contact.face.y+.friction=0.1"]).unwrap();
    assert_eq!(s.contact.wall_on(Face::YMin).friction, 0.0);
    assert_eq!(s.contact.wall_on(Face::YMax).friction, 0.1);
    assert_eq!(s.contact.wall_on(Face::ZMin).friction, 0.3);
    assert_eq!(s.contact.wall_on(Face::YMin).stiffness, 1.6e4);
    let e = parse_err(&["contact.face.y0.friction=0"]);
    assert!(e.message.contains("there is no `contact.face.y0`"), "{e}");
    let e = parse_err(&["contact.fase.y-.friction=0"]);
    assert!(e.message.contains("there is no `contact.fase`"), "{e}");
}

#[test]
fn set_with_a_bad_index_is_an_error() {
    let e = parse_err(&["particles.fill.3.count=5"]);
    assert_eq!(e.file, "--set");
    assert!(
        e.message
            .contains("no `particles.fill.3`: the array has 1 entries"),
        "{e}"
    );
    let e = parse_err(&["particles.fill.first.count=5"]);
    assert!(e.message.contains("`first` is not an array index"), "{e}");
    let e = parse_err(&["domain.max.3=1"]);
    assert!(
        e.message
            .contains("no `domain.max.3`: the array has 3 entries"),
        "{e}"
    );
    let e = parse_err(&["run.end_time.x=1"]);
    assert!(e.message.contains("`run.end_time` is not a table"), "{e}");
    let e = parse_err(&["particles.fill.0=1"]);
    assert!(e.message.contains("is a table"), "{e}");
}

#[test]
fn set_without_equals_or_with_an_empty_key_is_an_error() {
    let e = parse_err(&["run.end_time"]);
    assert_eq!(
        e.to_string(),
        "--set: expected KEY=VALUE, got `run.end_time`"
    );
    let e = parse_err(&["=1"]);
    assert_eq!(e.file, "--set");
    let e = parse_err(&["run..end_time=1"]);
    assert!(e.message.contains("not a dotted key"), "{e}");
}

#[test]
fn set_on_a_file_with_a_syntax_error_reports_the_syntax_error() {
    let e = parse_str("a.toml", "[run\nend_time = 1", &["run.end_time=2".into()]).unwrap_err();
    assert_eq!(e.file, "a.toml");
    assert_eq!(e.line, Some(1));
    assert!(e.message.contains("invalid table header"), "{e}");
}

#[test]
fn line_of_key_walks_tables_arrays_and_inline_tables() {
    let text = r#"# comment
[run]
end_time = 1.0

[contact]
particle.stiffness = 1.0
wall = { stiffness = 2.0, friction = 0.3 }


[[particles.fill]]
count = 1

[[particles.fill]]
min = [0.0,
       0.5,
       1.0]
"#;
    let line = |k| line_of_key(text, k);
    assert_eq!(line("run"), Some(2));
    assert_eq!(line("run.end_time"), Some(3));
    assert_eq!(line("contact.particle.stiffness"), Some(6));
    assert_eq!(line("contact.wall.friction"), Some(7));
    assert_eq!(line("particles.fill.0.count"), Some(11));
    assert_eq!(line("particles.fill.1"), Some(13));
    assert_eq!(line("particles.fill.1.min.2"), Some(16));
    // `particles` is only implicit; its first mention is in the first header.
    assert_eq!(line("particles"), Some(10));
    assert_eq!(line("run.dt"), None);
    assert_eq!(line("particles.fill.2"), None);
    assert_eq!(line("run.end_time.0"), None);
    assert_eq!(line_of_key("[run", "run"), None);
}

#[test]
fn scenario_error_locates_keys_for_later_checks() {
    let s = parse(&[]).unwrap();
    let e = s.error("contact.wall.stiffness", "too soft for run.dt");
    assert_eq!(
        e.to_string(),
        "dir/box.toml: line 26: contact.wall.stiffness: too soft for run.dt"
    );
    let e = s.error("run.dt", "above t_c/10 = 1e-5");
    assert_eq!(e.line, None);
    let s = parse(&["run.dt=1e-3"]).unwrap();
    let e = s.error("run.dt", "above t_c/10 = 1e-5");
    assert!(e.to_string().ends_with("(from --set run.dt=1e-3)"), "{e}");
}

#[test]
fn unknown_key_named_like_its_table() {
    let text = MINIMAL.replace("end_time = 0.1", "end_time = 0.1\nrun = 1");
    let e = parse_str("a.toml", &text, &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("run.run"));
    assert_eq!(e.line, Some(3));
}

#[test]
fn errors_inside_output_name_the_key() {
    let text = format!("{MINIMAL}\n[output]\ntrack = [0, -1]\n");
    let e = parse_str("a.toml", &text, &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("output.track.1"));
    assert_eq!(e.line, Some(31));
    let text = format!("{MINIMAL}\n[output]\ntrak = [0]\n");
    let e = parse_str("a.toml", &text, &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("output.trak"));
}

#[test]
fn a_key_missing_from_a_set_table_names_the_override() {
    let e = parse_err(&["contact.wall={ stiffness = 1.0 }"]);
    assert_eq!(e.key.as_deref(), Some("contact.wall.restitution"));
    assert_eq!(e.line, None);
    assert!(
        e.message
            .ends_with("(from --set contact.wall={ stiffness = 1.0 })"),
        "{e}"
    );
}

#[test]
fn a_missing_table_is_named() {
    let text = MINIMAL.replace("[run]\nend_time = 0.1\n", "");
    let e = parse_str("a.toml", &text, &[]).unwrap_err();
    assert_eq!(e.to_string(), "a.toml: run: missing field `run`");
}

#[test]
fn many_inserts_parse() {
    // The size the benchmark script writes: 20,000 inserts with position and velocity.
    let s = parse_str("bench.toml", &many_inserts(20_000), &["run.seed=2".into()]).unwrap();
    assert_eq!(s.particle_count(), 20_000);
    assert_eq!(s.particles.insert[19_999].velocity, [0.0, 0.0, -0.5]);
}

/// A scenario with `n` explicit particles on a lattice.
pub(super) fn many_inserts(n: usize) -> String {
    let mut text = String::from(
        "[run]\nend_time = 0.1\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n\
         [particles]\ndiameter = 0.01\ndensity = 1000.0\n",
    );
    for i in 0..n {
        let (x, y, z) = (i % 50, (i / 50) % 50, i / 2500);
        text.push_str(&format!(
            "[[particles.insert]]\nposition = [{}, {}, {}]\nvelocity = [0.0, 0.0, -0.5]\n",
            0.01 + 0.02 * x as f64,
            0.01 + 0.02 * y as f64,
            0.01 + 0.02 * z as f64
        ));
    }
    text.push_str(
        "[contact.particle]\nstiffness = 1e4\nrestitution = 0.9\nfriction = 0.3\n\
         [contact.wall]\nstiffness = 1e4\nrestitution = 0.9\nfriction = 0.3\n",
    );
    text
}

#[test]
fn no_panic_on_truncated_or_garbled_input() {
    let cut: Vec<usize> = (0..=MINIMAL.len())
        .filter(|&i| MINIMAL.is_char_boundary(i))
        .collect();
    for &i in &cut {
        let text = &MINIMAL[..i];
        let _ = parse_str("a.toml", text, &[]);
        let _ = parse_str("a.toml", text, &["run.end_time=1".into()]);
        let garbled = format!("{}\u{0}é]]=[{}", &MINIMAL[..i], &MINIMAL[i..]);
        let _ = parse_str("a.toml", &garbled, &[]);
    }
    for set in [
        "",
        "=",
        ".=",
        "a.0.1=",
        "particles.insert.0.position.9=1",
        "run={x=1}",
    ] {
        let _ = parse(&[set]);
    }
}

/// [`MINIMAL`] in a slot with a gas grid, a tuyere in x- and an outlet at z+; `extra` goes after.
fn with_gas(extra: &str) -> String {
    let slot = MINIMAL
        .replace("max = [0.1, 0.1, 0.1]", "max = [0.3, 0.03, 0.6]")
        .replace("max = [0.1, 0.1, 0.05]", "max = [0.3, 0.03, 0.3]")
        .replace("[0.05, 0.05, 0.05]", "[0.1, 0.015, 0.05]");
    format!(
        "{slot}
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [30, 1, 60]

[[gas.inlet]]
face = \"x-\"
center = [0.0, 0.015, 0.1]
diameter = 0.008
blast_volume = 1.33e-2

[[gas.outlet]]
face = \"z+\"
{extra}"
    )
}

/// The gas solver accepts what the scenario accepted (the checks mirror its own).
fn solver_accepts(s: &Scenario) {
    let g = s.gas_setup().expect("a [gas] section");
    if let Err(e) = ::gas::GasSolver::with_params(g.grid, g.props, g.bcs, g.params) {
        panic!("the gas solver rejects a validated scenario: {e}");
    }
}

#[test]
fn gas_defaults_are_filled_in() {
    let s = parse_str("slot.toml", &with_gas(""), &[]).unwrap();
    let g = s.gas.as_ref().unwrap();
    let sola = ::gas::SolaParams::default();
    assert_eq!(g.min_voidage, 0.2);
    assert_eq!(g.smoothing, 0.0);
    assert_eq!(g.omega, sola.omega);
    assert_eq!(g.tolerance, sola.tolerance);
    assert_eq!(g.max_iterations as usize, sola.max_iterations);
    assert_eq!(g.courant, sola.courant);
    assert_eq!(g.alpha, sola.alpha);
    assert_eq!(g.max_unconverged_steps, 20);
    let t = &g.inlet[0];
    assert!(t.is_tuyere());
    assert_eq!((t.start, t.ramp), (0.0, 0.0));
    assert_eq!(t.temperature, None);
    assert_eq!(t.temperature(), DEFAULT_BLAST_TEMPERATURE);
    assert_eq!(g.outlet[0].pressure, 0.0);
    assert_eq!(s.drag_diameter(), 0.006);
    assert!(s.probes.is_empty());
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["gas"]["cells"][0], 30);
    assert_eq!(json["gas"]["max_unconverged_steps"], 20);
    assert_eq!(json["gas"]["inlet"][0]["face"], "x-");
    assert_eq!(json["probe"], serde_json::json!([]));
    // Without [gas] there is nothing to set up, and nothing to warn about.
    let s = parse(&[]).unwrap();
    assert!(s.gas.is_none() && s.gas_setup().is_none());
    assert!(s.warnings().is_empty());
}

#[test]
fn gas_setup_converts_every_key() {
    let extra = "
[[gas.inlet]]
face = \"z-\"
velocity = 0.5
start = 0.4
ramp = 0.2

[[gas.inlet]]
face = \"x+\"
center = [0.3, 0.015, 0.2]
diameter = 0.01
blast_volume = 2e-2
temperature = 400.0
start = 0.5
ramp = 0.1

[[probe]]
name = \"tap-1\"
position = [0.1, 0.015, 0.1]
";
    let text = with_gas(extra)
        .replace("density = 1000.0", "density = 1000.0\ndrag_diameter = 0.003")
        .replace("face = \"z+\"", "face = \"z+\"\npressure = 12.5")
        .replace("cells = [30, 1, 60]", "cells = [30, 1, 60]\nmin_voidage = 0.3\nsmoothing = 0.01\nomega = 1.5\ntolerance = 1e-5\nmax_iterations = 500\ncourant = 0.2\nalpha = 0.8\nmax_unconverged_steps = 3");
    let s = parse_str("slot.toml", &text, &[]).unwrap();
    let g = s.gas_setup().unwrap();
    assert_eq!(g.grid.n, [30, 1, 60]);
    assert_eq!(g.grid.dx, [0.3 / 30.0, 0.03, 0.6 / 60.0]);
    assert_eq!(
        g.grid,
        ::gas::Grid::new([30, 1, 60], [0.0; 3], [0.3, 0.03, 0.6]).unwrap()
    );
    assert_eq!(g.props.density, 1.205);
    assert_eq!(g.props.viscosity, 1.81e-5);
    assert_eq!(
        (g.params.omega, g.params.tolerance, g.params.max_iterations),
        (1.5, 1e-5, 500)
    );
    assert_eq!((g.params.courant, g.params.alpha), (0.2, 0.8));
    assert_eq!(
        (g.min_voidage, g.smoothing, g.max_unconverged_steps),
        (0.3, 0.01, 3)
    );
    assert_eq!(g.drag_diameter, 0.003);
    assert_eq!(
        g.drag,
        ::gas::drag::Closure::Switch,
        "the paper's switch by default"
    );
    let blend = parse_str("slot.toml", &text, &["gas.drag=\"blend\"".to_string()]).unwrap();
    let params = blend.gas_setup().unwrap().coupling_params([0.0; 3]);
    assert_eq!(params.drag, ::gas::drag::Closure::Blend);
    use ::gas::{BoxFace, FaceBc, Ramp};
    assert_eq!(
        g.bcs.face(BoxFace::ZMin),
        &FaceBc::Inlet {
            velocity: 0.5,
            ramp: Ramp::linear(0.4, 0.2)
        }
    );
    assert_eq!(
        g.bcs.face(BoxFace::ZMax),
        &FaceBc::Outlet { pressure: 12.5 }
    );
    assert_eq!(g.bcs.face(BoxFace::XMin), &FaceBc::Wall);
    // Tuyeres in file order of the tuyere entries; the uniform inlet between them is skipped.
    assert_eq!(g.bcs.tuyeres.len(), 2);
    let (t0, t1) = (&g.bcs.tuyeres[0], &g.bcs.tuyeres[1]);
    assert_eq!(
        (t0.face, t0.diameter, t0.blast_volume),
        (BoxFace::XMin, 0.008, 1.33e-2)
    );
    assert_eq!(t0.temperature, DEFAULT_BLAST_TEMPERATURE);
    assert_eq!(t0.ramp, Ramp::default());
    assert_eq!((t1.face, t1.center), (BoxFace::XMax, [0.3, 0.015, 0.2]));
    assert_eq!(
        (t1.temperature, t1.ramp.start, t1.ramp.duration),
        (400.0, 0.5, 0.1)
    );
    assert_eq!(g.probes, vec![("tap-1".to_owned(), [0.1, 0.015, 0.1])]);
    solver_accepts(&s);
}

#[test]
fn set_overrides_a_tuyere_key() {
    let s = parse_str(
        "slot.toml",
        &with_gas(""),
        &["gas.inlet.0.blast_volume=2.6".into()],
    )
    .unwrap();
    assert_eq!(s.gas_setup().unwrap().bcs.tuyeres[0].blast_volume, 2.6);
    let e = parse_str("slot.toml", &with_gas(""), &["gas.cells.1=-2".into()]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("gas.cells.1"));
    assert!(e.message.contains("at least 1, got -2"), "{e}");
}

/// Tuyeres at the very edge of what the checks allow still satisfy the solver: the mirrored checks
/// agree with it at their boundaries, and a centre a rounding error off the plane is put on it.
#[test]
fn edge_tuyeres_that_pass_the_checks_pass_the_solver() {
    let cases = [
        // Touching the y- edge of the slot, then filling the slot's depth exactly.
        (
            "center = [0.0, 0.015, 0.1]",
            "center = [0.0, 0.004, 0.1]",
            "diameter = 0.008",
        ),
        (
            "center = [0.0, 0.015, 0.1]",
            "center = [0.0, 0.015, 0.1]",
            "diameter = 0.03",
        ),
        // 1e-10 of the domain off the plane: accepted, and snapped onto it.
        (
            "center = [0.0, 0.015, 0.1]",
            "center = [3e-11, 0.015, 0.1]",
            "diameter = 0.008",
        ),
        // In a corner of the face, along z as well.
        (
            "center = [0.0, 0.015, 0.1]",
            "center = [0.0, 0.015, 0.596]",
            "diameter = 0.008",
        ),
    ];
    for (old, new, diameter) in cases {
        let text = with_gas("")
            .replace(old, new)
            .replace("diameter = 0.008", diameter);
        let s = parse_str("slot.toml", &text, &[]).unwrap_or_else(|e| panic!("{new}: {e}"));
        assert_eq!(s.gas_setup().unwrap().bcs.tuyeres[0].center[0], 0.0);
        solver_accepts(&s);
    }
    for new in ["center = [0.0, 0.0039, 0.1]", "center = [1e-9, 0.015, 0.1]"] {
        let text = with_gas("").replace("center = [0.0, 0.015, 0.1]", new);
        let e = parse_str("slot.toml", &text, &[]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("gas.inlet.0.center"), "{new}: {e}");
    }
}

#[test]
fn gas_face_rules() {
    // Two tuyeres may share a wall face; an outlet and a uniform inlet may not share one.
    let two = "
[[gas.inlet]]
face = \"x-\"
center = [0.0, 0.015, 0.3]
diameter = 0.008
blast_volume = 1e-2
";
    let s = parse_str("slot.toml", &with_gas(two), &[]).unwrap();
    solver_accepts(&s);
    let outlets = "
[[gas.outlet]]
face = \"x+\"

[[gas.outlet]]
face = \"x+\"
";
    let e = parse_str("slot.toml", &with_gas(outlets), &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("gas.outlet.2.face"));
    assert!(
        e.message
            .contains("already taken by the outlet gas.outlet.1"),
        "{e}"
    );
    // Gas without any inlet is at rest, and needs no outlet.
    let text = with_gas("")
        .replace("[[gas.inlet]]\nface = \"x-\"\ncenter = [0.0, 0.015, 0.1]\ndiameter = 0.008\nblast_volume = 1.33e-2\n", "")
        .replace("[[gas.outlet]]\nface = \"z+\"\n", "");
    let s = parse_str("slot.toml", &text, &[]).unwrap();
    assert!(s.gas.as_ref().unwrap().inlet.is_empty());
    solver_accepts(&s);
}

#[test]
fn small_cells_warn_along_their_axis() {
    let s = parse_str("slot.toml", &with_gas(""), &[]).unwrap();
    assert!(s.warnings().is_empty(), "{:?}", s.warnings());
    // 5 mm cells against 6 mm particles along x and z; y has one cell and cannot fluctuate less.
    let s = parse_str(
        "slot.toml",
        &with_gas(""),
        &["gas.cells=[60, 1, 120]".into()],
    )
    .unwrap();
    let w = s.warnings();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w[0].starts_with("gas.cells: the cell size along x (5.000000e-3 m)"),
        "{}",
        w[0]
    );
    assert!(w[0].contains("largest particle diameter (6.000000e-3 m)"));
    assert!(w[0].contains("fluctuates strongly"));
    assert!(w[1].contains("along z"));
    // An insert larger than the default diameter sets the bound.
    let text = with_gas("").replace(
        "position = [0.1, 0.015, 0.05]",
        "position = [0.1, 0.015, 0.05]\ndiameter = 0.008",
    );
    let w = parse_str("slot.toml", &text, &[]).unwrap().warnings();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].contains("(8.000000e-3 m)"), "{}", w[0]);
}

#[test]
fn a_fill_too_dense_for_random_placement_warns() {
    // 10 particles in 0.1 x 0.1 x 0.05 m is 0.2% solids: random placement, no warning.
    assert!(parse(&[]).unwrap().warnings().is_empty());
    // 1800 in the same box: 1800 x 1.131e-7 / 5e-4 = 0.407 solids, above 0.32.
    let s = parse_str(
        "dense.toml",
        MINIMAL,
        &["particles.fill.0.count=1800".into()],
    )
    .unwrap();
    let w = s.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("particles.fill.0: 0.407 of the region is solids"),
        "{}",
        w[0]
    );
    assert!(w[0].contains("settle into a crystal"));
}

/// `[contact.face.<face>]` overrides only the constants it names, on its own face, and reaches
/// the DEM model.
#[test]
fn a_face_overrides_the_wall_law_on_that_face_only() {
    let text = format!("{MINIMAL}\n[contact.face.y-]\nfriction = 0.0\n");
    let sc = parse_str("dir/box.toml", &text, &[]).unwrap();
    let (y_min, floor) = (
        sc.contact.wall_on(Face::YMin),
        sc.contact.wall_on(Face::ZMin),
    );
    assert_eq!(y_min.friction, 0.0);
    assert_eq!(y_min.stiffness, sc.contact.wall.stiffness);
    assert_eq!(floor, sc.contact.wall);
    let built = crate::build::prepare(&sc).unwrap();
    let laws = built.model.system.config().wall_contact;
    assert_eq!(laws[2], y_min);
    assert_eq!(laws[3], sc.contact.wall);
}

/// A tuyere's schedule lowers to the gas crate's factors (values over the peak) and fills in
/// the full blast volume; the blast starts where the schedule first blows, and is full at its
/// first peak. A uniform inlet's schedule gives its velocity.
#[test]
fn a_schedule_lowers_to_factors_of_its_peak() {
    let text = with_gas("").replace(
        "blast_volume = 1.33e-2",
        "schedule = [[0.3, 0.0], [0.5, 1.0e-2], [0.9, 2.0e-2], [1.3, 1.0e-2]]",
    );
    let s = parse_str("slot.toml", &text, &[]).unwrap();
    let inlet = &s.gas.as_ref().unwrap().inlet[0];
    assert_eq!(inlet.blast_volume, Some(2.0e-2));
    let g = s.gas_setup().unwrap();
    let ramp = &g.bcs.tuyeres[0].ramp;
    assert_eq!(
        ramp.schedule,
        vec![[0.3, 0.0], [0.5, 0.5], [0.9, 1.0], [1.3, 0.5]]
    );
    assert_eq!(g.bcs.tuyeres[0].blast_volume, 2.0e-2);
    assert_eq!((s.blast_start(), s.full_blast()), (Some(0.3), Some(0.9)));
    solver_accepts(&s);
    let uniform = with_gas("").replace(
        "center = [0.0, 0.015, 0.1]\ndiameter = 0.008\nblast_volume = 1.33e-2",
        "schedule = [[0.0, 0.2], [1.0, 0.8]]",
    );
    let s = parse_str("slot.toml", &uniform, &[]).unwrap();
    assert_eq!(s.gas.as_ref().unwrap().inlet[0].velocity, Some(0.8));
    solver_accepts(&s);
}
