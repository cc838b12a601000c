//! Range checks after strict parsing: each error names the key and its line. Checks that need derived
//! numbers (Δt against the contact time) belong to the modules that derive them, through
//! [`Scenario::error`].

use std::collections::HashMap;

use ::gas::{BcFault, Grid, TuyereFault};

use super::{ContactParams, Face, Gas, Inlet, Scenario, ScenarioError};
use crate::memory;

pub(super) type Check = Result<(), ScenarioError>;

pub(super) const AXES: [&str; 3] = ["x", "y", "z"];

/// The most gas cells a scenario may ask for. The solver keeps about 200 bytes per cell, so this is
/// some 20 GB already; more is a typo, and would fail in the allocator instead of here.
const MAX_GAS_CELLS: i64 = 100_000_000;

/// Runs every check, in file order; the first failure is returned.
pub(super) fn check(s: &Scenario) -> Check {
    let c = Checker(s);
    c.run()?;
    c.domain()?;
    c.particles()?;
    c.contact("contact.particle", &s.contact.particle)?;
    c.contact("contact.wall", &s.contact.wall)?;
    c.face_contacts()?;
    c.output()?;
    c.gas()?;
    c.probes()?;
    c.sources()?;
    c.walls_hold_the_particles()?;
    c.memory()
}

/// The checks, over the scenario; `sources.rs` adds its own.
pub(super) struct Checker<'a>(pub(super) &'a Scenario);

impl Checker<'_> {
    /// The estimate of [`crate::memory`] within the machine's memory, where that is known: a
    /// grid or a bed too large is refused before anything is allocated.
    fn memory(&self) -> Check {
        let s = self.0;
        let e = s.memory_estimate();
        let Some(machine) = memory::machine_memory() else {
            return Ok(());
        };
        if e.total() <= machine {
            return Ok(());
        }
        let (key, what) = if e.gas >= e.particles {
            let cells = s.gas.as_ref().map_or([0; 3], |g| g.cells);
            let need = memory::human_bytes(e.gas);
            ("gas.cells", format!("{cells:?} cells need about {need}"))
        } else {
            let need = memory::human_bytes(e.particles);
            (
                "particles",
                format!("{} particles need about {need}", s.particle_count()),
            )
        };
        self.fail(
            key,
            format!(
                "{what}, {} in all, more than this machine's {} of memory",
                memory::human_bytes(e.total()),
                memory::human_bytes(machine)
            ),
        )
    }

    pub(super) fn fail(&self, key: &str, message: String) -> Check {
        Err(self.0.error(key, message))
    }

    pub(super) fn finite(&self, key: &str, v: f64) -> Check {
        if v.is_finite() {
            Ok(())
        } else {
            self.fail(key, format!("must be a finite number, got {v:?}"))
        }
    }

    pub(super) fn positive(&self, key: &str, v: f64) -> Check {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be > 0, got {v:?}"))
        }
    }

    pub(super) fn non_negative(&self, key: &str, v: f64) -> Check {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be >= 0, got {v:?}"))
        }
    }

    /// In (lo, hi], or in (lo, hi) when `hi_open`.
    pub(super) fn between(&self, key: &str, v: f64, lo: f64, hi: f64, hi_open: bool) -> Check {
        self.finite(key, v)?;
        let below_hi = if hi_open { v < hi } else { v <= hi };
        if v > lo && below_hi {
            Ok(())
        } else {
            let close = if hi_open { ')' } else { ']' };
            self.fail(key, format!("must be in ({lo}, {hi}{close}, got {v:?}"))
        }
    }

    /// An integer count of at least `min`.
    fn at_least(&self, key: &str, v: i64, min: i64) -> Check {
        if v >= min {
            Ok(())
        } else {
            self.fail(key, format!("must be at least {min}, got {v}"))
        }
    }

    /// An error about the absent `key`, at the line of the table `table` that lacks it.
    fn fail_missing(&self, key: &str, table: &str, message: String) -> Check {
        Err(self.0.source.error_at(key, table, message))
    }

    fn finite3(&self, key: &str, v: [f64; 3]) -> Check {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            self.fail(key, format!("must be finite numbers, got {v:?}"))
        }
    }

    /// `max` exceeds `min` on every axis (a box with volume).
    pub(super) fn ordered(
        &self,
        min_key: &str,
        min: [f64; 3],
        max_key: &str,
        max: [f64; 3],
    ) -> Check {
        self.finite3(min_key, min)?;
        self.finite3(max_key, max)?;
        match (0..3).find(|&a| max[a] <= min[a]) {
            None => Ok(()),
            Some(a) => self.fail(
                max_key,
                format!(
                    "must be greater than {min_key} on every axis, got {} <= {} on {}",
                    max[a], min[a], AXES[a]
                ),
            ),
        }
    }

    fn run(&self) -> Check {
        let run = &self.0.run;
        self.positive("run.end_time", run.end_time)?;
        if let Some(dt) = run.dt {
            self.positive("run.dt", dt)?;
        }
        self.finite("run.max_overlap", run.max_overlap)?;
        if run.max_overlap > 0.0 && run.max_overlap < 1.0 {
            Ok(())
        } else {
            self.fail(
                "run.max_overlap",
                format!("must be in (0, 1), got {:?}", run.max_overlap),
            )
        }
    }

    /// Between two walls of one axis the particles' box must be wider than any particle: the
    /// model gives a particle one wall spring per axis, and one wider than the box would touch
    /// both walls at once. The particles are the inserts, fills and feeds, each of its own
    /// diameter or `particles.diameter`; a prepared bed's are checked when it is read.
    fn walls_hold_the_particles(&self) -> Check {
        let s = self.0;
        let p = &s.particles;
        let own = |d: Option<f64>, key: String| match d {
            Some(d) => (key, d),
            None => ("particles.diameter".to_owned(), p.diameter),
        };
        let initial = p.from_checkpoint.is_none();
        let inserts = (p.insert.iter().enumerate())
            .filter(|_| initial)
            .map(|(k, i)| own(i.diameter, format!("particles.insert.{k}.diameter")));
        let fills = (p.fill.iter().enumerate())
            .filter(|_| initial)
            .map(|(k, f)| own(f.diameter, format!("particles.fill.{k}.diameter")));
        let feeds = (s.feeds.iter().enumerate())
            .map(|(k, f)| own(f.diameter, format!("feed.{k}.diameter")));
        let Some((key, largest)) =
            inserts
                .chain(fills)
                .chain(feeds)
                .reduce(|a, b| if b.1 > a.1 { b } else { a })
        else {
            return Ok(());
        };
        match s.particle_box().too_narrow_for(s.particle_walls(), largest) {
            Some((a, width)) => self.fail(
                "domain.walls",
                format!(
                    "the particles' box is {width} m along {} between two walls, not wider than \
                     the largest particle ({largest} m, {key}): it would touch both",
                    AXES[a]
                ),
            ),
            None => Ok(()),
        }
    }

    fn domain(&self) -> Check {
        let d = &self.0.domain;
        self.ordered("domain.min", d.min, "domain.max", d.max)?;
        for (i, face) in d.walls.iter().enumerate() {
            if d.walls[..i].contains(face) {
                return self.fail(
                    &format!("domain.walls.{i}"),
                    format!("`{}` is listed twice", face.name()),
                );
            }
        }
        self.finite3("domain.gravity", d.gravity)
    }

    pub(super) fn inside_domain(&self, key: &str, p: [f64; 3], what: &str) -> Check {
        let d = &self.0.domain;
        if (0..3).all(|a| p[a] >= d.min[a] && p[a] <= d.max[a]) {
            Ok(())
        } else {
            self.fail(
                key,
                format!(
                    "{what} {p:?} lies outside the domain {:?} .. {:?}",
                    d.min, d.max
                ),
            )
        }
    }

    fn particles(&self) -> Check {
        let p = &self.0.particles;
        self.positive("particles.diameter", p.diameter)?;
        self.positive("particles.density", p.density)?;
        if let Some(d) = p.drag_diameter {
            self.positive("particles.drag_diameter", d)?;
        }
        for (i, ins) in p.insert.iter().enumerate() {
            let key = |k: &str| format!("particles.insert.{i}.{k}");
            self.finite3(&key("position"), ins.position)?;
            self.inside_domain(&key("position"), ins.position, "the position")?;
            self.finite3(&key("velocity"), ins.velocity)?;
            self.finite3(&key("angular_velocity"), ins.angular_velocity)?;
            if let Some(d) = ins.diameter {
                self.positive(&key("diameter"), d)?;
            }
        }
        for (i, fill) in p.fill.iter().enumerate() {
            let key = |k: &str| format!("particles.fill.{i}.{k}");
            self.ordered(&key("min"), fill.min, &key("max"), fill.max)?;
            self.inside_domain(&key("min"), fill.min, "the corner")?;
            self.inside_domain(&key("max"), fill.max, "the corner")?;
            if fill.count == 0 {
                return self.fail(&key("count"), "must be > 0, got 0".to_owned());
            }
            if let Some(d) = fill.diameter {
                self.positive(&key("diameter"), d)?;
            }
        }
        // A prepared bed brings its own particles (checked when it is read).
        if p.from_checkpoint.is_none() && self.0.particle_count() == 0 {
            return self.fail(
                "particles",
                "there are no particles: add [[particles.insert]] or [[particles.fill]]".to_owned(),
            );
        }
        Ok(())
    }

    fn contact(&self, table: &str, c: &ContactParams) -> Check {
        let key = |k: &str| format!("{table}.{k}");
        self.positive(&key("stiffness"), c.stiffness)?;
        self.finite(&key("restitution"), c.restitution)?;
        if !(c.restitution > 0.0 && c.restitution <= 1.0) {
            return self.fail(
                &key("restitution"),
                format!("must be in (0, 1], got {:?}", c.restitution),
            );
        }
        self.non_negative(&key("friction"), c.friction)?;
        self.positive(&key("stiffness_ratio"), c.stiffness_ratio)
    }

    /// `[contact.face.<face>]`: only on a wall, and the merged law must be valid.
    fn face_contacts(&self) -> Check {
        for name in self.0.contact.face.keys() {
            let table = format!("contact.face.{name}");
            let Some(face) = Face::ALL.into_iter().find(|f| f.name() == name) else {
                return self.fail(
                    &table,
                    format!("no face is called {name:?}: the faces are x-, x+, y-, y+, z-, z+"),
                );
            };
            if !self.0.domain.walls.contains(&face) {
                return self.fail(
                    &table,
                    format!(
                        "the {} face is not a wall (see domain.walls): no particle touches it",
                        face.name()
                    ),
                );
            }
            self.contact(&table, &self.0.contact.wall_on(face))?;
        }
        Ok(())
    }

    fn output(&self) -> Check {
        let o = &self.0.output;
        self.positive("output.series_interval", o.series_interval)?;
        self.positive("output.track_interval", o.track_interval)?;
        self.non_negative("output.snapshot_interval", o.snapshot_interval)?;
        self.non_negative("output.checkpoint_interval", o.checkpoint_interval)?;
        self.efficiency_and_raceway()?;
        let count = self.0.particle_count();
        // A prepared bed's particles are known only once it is read, where they are checked.
        let placed_here = self.0.particles.from_checkpoint.is_none();
        for (i, &id) in o.track.iter().enumerate() {
            let key = format!("output.track.{i}");
            if placed_here && usize::try_from(id).map_or(true, |id| id >= count) {
                return self.fail(
                    &key,
                    format!(
                        "there is no particle {id}: the scenario has {count} (ids 0 to {})",
                        count.saturating_sub(1)
                    ),
                );
            }
            if o.track[..i].contains(&id) {
                return self.fail(&key, format!("particle {id} is listed twice"));
            }
        }
        Ok(())
    }
}

/// `x` to 12 significant digits, so that a message shows the 0.005 the user meant rather than
/// the 0.005000000000000001 of the arithmetic.
pub(super) fn rounded(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// `[gas]` and `[[probe]]`. These mirror every check of `gas::GasSolver::with_params`, so that the
/// solver never rejects a validated scenario.
impl Checker<'_> {
    fn gas(&self) -> Check {
        let Some(g) = &self.0.gas else {
            return Ok(());
        };
        self.positive("gas.density", g.density)?;
        self.positive("gas.viscosity", g.viscosity)?;
        for (a, &n) in g.cells.iter().enumerate() {
            if n < 1 {
                return self.fail(
                    &format!("gas.cells.{a}"),
                    format!(
                        "the number of cells along {} must be at least 1, got {n}",
                        AXES[a]
                    ),
                );
            }
        }
        let total = g.cells.iter().try_fold(1_i64, |acc, &n| acc.checked_mul(n));
        if total.filter(|&t| t <= MAX_GAS_CELLS).is_none() {
            return self.fail(
                "gas.cells",
                format!("{:?} is more than {MAX_GAS_CELLS} cells in all", g.cells),
            );
        }
        self.between("gas.min_voidage", g.min_voidage, 0.0, 1.0, true)?;
        self.non_negative("gas.smoothing", g.smoothing)?;
        self.between("gas.omega", g.omega, 0.0, 2.0, true)?;
        self.positive("gas.tolerance", g.tolerance)?;
        self.at_least("gas.max_iterations", g.max_iterations, 1)?;
        self.between("gas.courant", g.courant, 0.0, 1.0, false)?;
        self.between("gas.alpha", g.alpha, 0.0, 1.0, false)?;
        self.at_least("gas.max_unconverged_steps", g.max_unconverged_steps, 1)?;
        self.at_least("gas.substeps", g.substeps, 1)?;
        let most = crate::coupling::MAX_SUBCYCLE as i64;
        if g.substeps > most {
            return self.fail(
                "gas.substeps",
                format!(
                    "must be at most {most} (the most DEM steps between two exchanges), got {}",
                    g.substeps
                ),
            );
        }
        let grid = g
            .grid(self.0.domain.min, self.0.domain.max)
            .map_err(|e| self.0.error("gas.cells", e.to_string()))?;
        for (i, inlet) in g.inlet.iter().enumerate() {
            self.inlet(i, inlet, &grid)?;
        }
        for (i, outlet) in g.outlet.iter().enumerate() {
            self.finite(&format!("gas.outlet.{i}.pressure"), outlet.pressure)?;
        }
        self.gas_faces(g)?;
        // The solver's own rules, which the key checks above anticipate for every value.
        match g.boundary_conditions(&grid).validate(&grid) {
            Ok(()) => Ok(()),
            Err(BcFault::NoOutlet) => self.fail_missing(
                "gas.outlet",
                "gas",
                "there are inlets but no [[gas.outlet]]: the incompressible gas has nowhere to go"
                    .to_owned(),
            ),
            Err(fault) => self.fail("gas", fault.to_string()),
        }
    }

    /// One `[[gas.inlet]]`: exactly one kind, then its values.
    fn inlet(&self, i: usize, inlet: &Inlet, grid: &Grid) -> Check {
        let table = format!("gas.inlet.{i}");
        let key = |k: &str| format!("{table}.{k}");
        let either = "give either `velocity` (a uniform inlet over the whole face) or `center`, \
                      `diameter` and `blast_volume` (a tuyere)";
        let tuyere_keys = [
            ("center", inlet.center.is_some()),
            ("diameter", inlet.diameter.is_some()),
            ("blast_volume", inlet.blast_volume.is_some()),
            ("temperature", inlet.temperature.is_some()),
        ];
        if let Some(v) = inlet.velocity {
            if let Some((k, _)) = tuyere_keys.iter().find(|(_, given)| *given) {
                return self.fail(
                    &key(k),
                    format!("`{k}` is a tuyere key, but `velocity` makes this a uniform inlet: {either}"),
                );
            }
            self.non_negative(&key("velocity"), v)?;
        } else if !inlet.is_tuyere() {
            return self.fail(&table, format!("the inlet has no kind: {either}"));
        } else if let Some((k, _)) = tuyere_keys[..3].iter().find(|(_, given)| !given) {
            return self.fail_missing(
                &key(k),
                &table,
                format!("a tuyere needs `center`, `diameter` and `blast_volume`; `{k}` is missing"),
            );
        }
        self.non_negative(&key("start"), inlet.start)?;
        self.non_negative(&key("ramp"), inlet.ramp)?;
        self.tuyere(i, inlet, grid)
    }

    /// The values and the geometry of `gas.inlet.{i}` if it is a (complete) tuyere.
    fn tuyere(&self, i: usize, inlet: &Inlet, grid: &Grid) -> Check {
        let (Some(center), Some(diameter), Some(blast_volume)) =
            (inlet.center, inlet.diameter, inlet.blast_volume)
        else {
            return Ok(());
        };
        let key = |k: &str| format!("gas.inlet.{i}.{k}");
        let face = inlet.face;
        self.finite3(&key("center"), center)?;
        self.positive(&key("diameter"), diameter)?;
        self.positive(&key("blast_volume"), blast_volume)?;
        if let Some(t) = inlet.temperature {
            self.positive(&key("temperature"), t)?;
        }
        let Some(tuyere) = inlet.tuyere() else {
            return Ok(());
        };
        let u_g = tuyere.flow().velocity;
        if !u_g.is_finite() {
            return self.fail(
                &key("blast_volume"),
                format!("gives a tuyere velocity of {u_g} m/s through {diameter} m"),
            );
        }
        let Err(fault) = tuyere.fits(grid) else {
            return Ok(());
        };
        let (a, name) = (face.axis(), face.name());
        match fault {
            TuyereFault::TooFewCells { cells } => self.fail(
                &format!("gas.cells.{a}"),
                format!(
                    "must be at least 2 for the tuyere gas.inlet.{i} on face `{name}`, got {cells}: \
                     the jet enters through the inlet cell and needs a cell in front of it"
                ),
            ),
            TuyereFault::OffPlane { plane } => self.fail(
                &key("center"),
                format!(
                    "{center:?} is not on face `{name}`: its {} must be {plane}, the plane of the face",
                    AXES[a]
                ),
            ),
            TuyereFault::OffFace {
                axis,
                reach,
                span,
                too_wide,
            } => self.fail(
                &key(if too_wide { "diameter" } else { "center" }),
                format!(
                    "the opening (center {center:?}, diameter {diameter}) reaches {} = {} .. {} \
                     but face `{name}` spans {} .. {}: the tuyere is off its face or larger than it",
                    AXES[axis],
                    rounded(reach[0]),
                    rounded(reach[1]),
                    span[0],
                    span[1]
                ),
            ),
        }
    }

    /// A face takes at most one uniform inlet or outlet, and a tuyere only a face that has neither
    /// (the rest of a tuyere's face is a wall).
    fn gas_faces(&self, g: &Gas) -> Check {
        let mut owner: HashMap<Face, String> = HashMap::new();
        let uniform = g
            .inlet
            .iter()
            .enumerate()
            .filter(|(_, inl)| !inl.is_tuyere());
        let whole_faces = uniform
            .map(|(i, inl)| (format!("gas.inlet.{i}"), "uniform inlet", inl.face))
            .chain(
                g.outlet
                    .iter()
                    .enumerate()
                    .map(|(i, o)| (format!("gas.outlet.{i}"), "outlet", o.face)),
            );
        for (table, what, face) in whole_faces {
            if let Some(first) = owner.get(&face) {
                return self.fail(
                    &format!("{table}.face"),
                    format!(
                        "face `{}` is already taken by {first}; a face holds one uniform inlet or one \
                         outlet",
                        face.name()
                    ),
                );
            }
            owner.insert(face, format!("the {what} {table}"));
        }
        for (i, inlet) in g.inlet.iter().enumerate() {
            if let Some(first) = owner.get(&inlet.face).filter(|_| inlet.is_tuyere()) {
                return self.fail(
                    &format!("gas.inlet.{i}.face"),
                    format!(
                        "a tuyere opens in a wall, but face `{}` is taken by {first}",
                        inlet.face.name()
                    ),
                );
            }
        }
        Ok(())
    }

    fn probes(&self) -> Check {
        let s = self.0;
        if s.gas.is_none() && !s.probes.is_empty() {
            return self.fail(
                "probe.0",
                "a probe reads the gas pressure, but there is no [gas] section".to_owned(),
            );
        }
        for (i, probe) in s.probes.iter().enumerate() {
            let key = |k: &str| format!("probe.{i}.{k}");
            let name = &probe.name;
            if name.is_empty() {
                return self.fail(&key("name"), "must not be empty".to_owned());
            }
            if let Some(c) = name
                .chars()
                .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
            {
                return self.fail(
                    &key("name"),
                    format!(
                        "{name:?} contains {c:?}: a probe name (the column pressure_<name> of \
                         series.csv) takes only ASCII letters, digits, `_` and `-`"
                    ),
                );
            }
            if let Some(j) = s.probes[..i].iter().position(|p| &p.name == name) {
                return self.fail(
                    &key("name"),
                    format!("{name:?} is already the name of probe.{j}"),
                );
            }
            self.finite3(&key("position"), probe.position)?;
            self.inside_domain(&key("position"), probe.position, "the position")?;
        }
        Ok(())
    }
}

/// `output.efficiency_window`, `output.efficiency_margin` and `output.raceway_voidage`.
impl Checker<'_> {
    fn efficiency_and_raceway(&self) -> Check {
        let o = &self.0.output;
        if let Some(w) = o.efficiency_window {
            for (i, &t) in w.iter().enumerate() {
                self.non_negative(&format!("output.efficiency_window.{i}"), t)?;
            }
            if w[1] <= w[0] {
                return self.fail(
                    "output.efficiency_window.1",
                    format!(
                        "the window must end after it starts, got [{:?}, {:?}]",
                        w[0], w[1]
                    ),
                );
            }
            if o.efficiency_margin.is_some() {
                return self.fail(
                    "output.efficiency_margin",
                    "the margin sets the start of the default window, but output.efficiency_window \
                     is given: give one or the other"
                        .to_owned(),
                );
            }
        }
        if let Some(m) = o.efficiency_margin {
            self.non_negative("output.efficiency_margin", m)?;
        }
        self.between("output.raceway_voidage", o.raceway_voidage, 0.0, 1.0, true)
    }
}
