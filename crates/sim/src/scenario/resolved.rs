//! The scenario with each optional key's default written out, so that a key left out and the
//! same key set to its default's value compare equal: they are one physics.

use super::{FaceContact, Scenario};

impl Scenario {
    /// This scenario with every default that the scenario alone decides filled in, with the
    /// values the run takes (the tests build both and compare):
    /// - the drag diameter and the inserts', fills' and feeds' diameters
    ///   ([`super::Particles::diameter_of`]);
    /// - each face's contact constants (`contact.wall`'s), a face then equal to the wall left
    ///   out;
    /// - a tuyere's blast temperature, each sink's start and each consume's zone;
    /// - the efficiency window's margin, when no window is given;
    /// - the walls in face order, since only which faces are walls matters.
    ///
    /// The time step is not filled: its default, t_c/50, needs the particles' masses, which a
    /// prepared bed holds (a run's `derived.dt` says what it ran at).
    pub fn resolved(&self) -> Scenario {
        let mut sc = self.clone();
        sc.domain.walls.sort_by_key(|f| f.index());
        sc.domain.walls.dedup();
        let p = &self.particles;
        sc.particles.drag_diameter = Some(self.drag_diameter());
        for i in &mut sc.particles.insert {
            i.diameter = Some(p.diameter_of(i.diameter));
        }
        for f in &mut sc.particles.fill {
            f.diameter = Some(p.diameter_of(f.diameter));
        }
        for f in &mut sc.feeds {
            f.diameter = Some(p.diameter_of(f.diameter));
        }
        let wall = sc.contact.wall;
        sc.contact.face = (super::Face::ALL.iter())
            .filter(|f| self.contact.face.contains_key(f.name()))
            .map(|&f| (f, self.contact.wall_on(f)))
            .filter(|(_, c)| *c != wall)
            .map(|(f, c)| {
                let own = FaceContact {
                    stiffness: Some(c.stiffness),
                    restitution: Some(c.restitution),
                    friction: Some(c.friction),
                    stiffness_ratio: Some(c.stiffness_ratio),
                };
                (f.name().to_owned(), own)
            })
            .collect();
        for inlet in sc.gas.iter_mut().flat_map(|g| g.inlet.iter_mut()) {
            if inlet.is_tuyere() {
                inlet.temperature = Some(inlet.temperature());
            }
        }
        for s in &mut sc.discharges {
            s.start = Some(self.sink_start(s, false));
        }
        for s in &mut sc.consumes {
            s.start = Some(self.sink_start(s, true));
            s.zone = Some(self.consume_zone(s));
        }
        if sc.output.efficiency_window.is_none() {
            sc.output.efficiency_margin = Some(sc.output.margin());
        }
        sc
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::parse_str;
    use serde_json::Value;

    /// The minimal scenario of the module's tests with a tuyere, an outlet and two sinks.
    fn base() -> String {
        format!(
            "{}{}",
            crate::scenario::tests::MINIMAL,
            r#"
[gas]
density = 1.205
viscosity = 1.81e-5
cells = [10, 10, 10]

[[gas.inlet]]
face = "x-"
center = [0.0, 0.045, 0.025]
diameter = 0.008
blast_volume = 1.0e-3
start = 0.05
ramp = 0.02

[[gas.outlet]]
face = "z+"
pressure = 0.0

[[consume]]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.1, 0.05]
rate = 1e-3

[[discharge]]
min = [0.04, 0.0, 0.0]
max = [0.08, 0.1, 0.01]
rate = 1e-3

[output]
series_interval = 1e-3
"#
        )
    }

    fn resolved(extra: &str) -> Value {
        let sc = parse_str("t.toml", &format!("{}{extra}", base()), &[]).unwrap();
        serde_json::to_value(sc.resolved()).unwrap()
    }

    #[test]
    fn a_default_written_out_reads_as_the_key_left_out() {
        let plain = resolved("");
        let written = resolved(
            r#"
[contact.face."y-"]
friction = 0.3
restitution = 0.9
"#,
        );
        assert_eq!(plain, written);
        let sets = |s: &[&str]| {
            let sets: Vec<String> = s.iter().map(|s| s.to_string()).collect();
            let sc = parse_str("t.toml", &base(), &sets).unwrap();
            serde_json::to_value(sc.resolved()).unwrap()
        };
        let spelt = sets(&[
            "particles.drag_diameter=0.006",
            "particles.fill.0.diameter=0.006",
            "particles.insert.0.diameter=0.006",
            "gas.inlet.0.temperature=293.15",
            "consume.0.start=0.05",
            "consume.0.zone=\"raceway\"",
            "discharge.0.start=0.0",
            "output.efficiency_margin=0.2",
        ]);
        assert_eq!(plain, spelt);
    }

    /// The resolved scenario builds the same model: the same particles, the same derived
    /// numbers (step, tuyere, efficiency margin) and the same gas.
    #[test]
    fn the_resolved_scenario_builds_the_same_model() {
        let sc = parse_str(
            "t.toml",
            &format!("{}\n[[feed]]\nmin = [0.0, 0.0, 0.07]\nmax = [0.1, 0.1, 0.09]\nstock_level = 0.07\n", base()),
            &[],
        )
        .unwrap();
        let (a, b) = (
            crate::build::prepare(&sc).unwrap(),
            crate::build::prepare(&sc.resolved()).unwrap(),
        );
        let json = |d: &crate::derived::Derived| serde_json::to_value(d).unwrap();
        assert_eq!(json(&a.derived), json(&b.derived));
        let (p, q) = (&a.model.system.particles, &b.model.system.particles);
        assert_eq!((&p.pos, &p.radius, &p.mass), (&q.pos, &q.radius, &q.mass));
        let walls = |s: &crate::scenario::Scenario| s.domain.walls.clone();
        assert_eq!(walls(&sc), walls(&sc.resolved()));
    }

    /// A summary's scenario, as written before and as written now (resolved), is read back
    /// and resolved; either must equal the scenario resolved before it was written.
    #[test]
    fn a_scenario_read_back_resolves_as_before() {
        use crate::scenario::Scenario;
        let sc = parse_str("t.toml", &base(), &[]).unwrap();
        let unnamed = |s: &Scenario| {
            let mut v = serde_json::to_value(s.resolved()).unwrap();
            v.as_object_mut().unwrap().remove("name");
            v
        };
        for written in [sc.clone(), sc.resolved()] {
            let mut v = serde_json::to_value(&written).unwrap();
            v.as_object_mut().unwrap().remove("name");
            let back: Scenario = serde_json::from_value(v).unwrap();
            assert_eq!(unnamed(&back), unnamed(&sc));
        }
    }

    #[test]
    fn the_defaults_written_out_are_the_documented_ones() {
        let v = resolved("");
        assert_eq!(v["particles"]["drag_diameter"], 0.006);
        assert_eq!(v["particles"]["fill"][0]["diameter"], 0.006);
        assert_eq!(v["gas"]["inlet"][0]["temperature"], 293.15);
        assert_eq!(v["consume"][0]["start"], 0.05);
        assert_eq!(v["particles"]["insert"][0]["diameter"], 0.006);
        assert_eq!(v["consume"][0]["zone"], "raceway");
        assert_eq!(v["discharge"][0]["start"], 0.0);
        assert_eq!(v["output"]["efficiency_margin"], 0.2);
        assert_eq!(v["contact"]["face"], serde_json::json!({}));
    }

    #[test]
    fn a_face_that_differs_from_the_wall_keeps_all_its_constants() {
        let v = resolved(
            r#"
[contact.face."y+"]
friction = 0.0
"#,
        );
        let face = &v["contact"]["face"]["y+"];
        assert_eq!(face["friction"], 0.0);
        assert_eq!(face["restitution"], 0.9);
        assert_eq!(face["stiffness"], 1.6e4);
        assert_eq!(v["contact"]["face"].as_object().unwrap().len(), 1);
    }
}
