//! Range checks after strict parsing: each error names the key and its line. Checks that need derived
//! numbers (Δt against the contact time) belong to the modules that derive them, through
//! [`Scenario::error`].

use super::{ContactParams, Scenario, ScenarioError};

type Check = Result<(), ScenarioError>;

const AXES: [&str; 3] = ["x", "y", "z"];

/// Runs every check, in file order; the first failure is returned.
pub(super) fn check(s: &Scenario) -> Check {
    let c = Checker(s);
    c.run()?;
    c.domain()?;
    c.particles()?;
    c.contact("contact.particle", &s.contact.particle)?;
    c.contact("contact.wall", &s.contact.wall)?;
    c.output()
}

struct Checker<'a>(&'a Scenario);

impl Checker<'_> {
    fn fail(&self, key: &str, message: String) -> Check {
        Err(self.0.error(key, message))
    }

    fn finite(&self, key: &str, v: f64) -> Check {
        if v.is_finite() {
            Ok(())
        } else {
            self.fail(key, format!("must be a finite number, got {v:?}"))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Check {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be > 0, got {v:?}"))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Check {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("must be >= 0, got {v:?}"))
        }
    }

    fn finite3(&self, key: &str, v: [f64; 3]) -> Check {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            self.fail(key, format!("must be finite numbers, got {v:?}"))
        }
    }

    /// `max` exceeds `min` on every axis (a box with volume).
    fn ordered(&self, min_key: &str, min: [f64; 3], max_key: &str, max: [f64; 3]) -> Check {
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

    fn inside_domain(&self, key: &str, p: [f64; 3], what: &str) -> Check {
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
        if self.0.particle_count() == 0 {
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

    fn output(&self) -> Check {
        let o = &self.0.output;
        self.positive("output.series_interval", o.series_interval)?;
        self.positive("output.track_interval", o.track_interval)?;
        self.non_negative("output.snapshot_interval", o.snapshot_interval)?;
        let count = self.0.particle_count();
        for (i, &id) in o.track.iter().enumerate() {
            let key = format!("output.track.{i}");
            if usize::try_from(id).map_or(true, |id| id >= count) {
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
