//! A run kept from before must be a run of its case. The sweep keeps every completed case and
//! resumes every interrupted one, so a directory left by an earlier version of the sweep file,
//! or copied in from another study, is checked against the case's scenario before anything runs.
//! A mismatch would otherwise put another scenario's numbers in the case's row.

use super::plan::{self, Plan};
use super::results::{self, State};
use serde_json::Value;
use sim::scenario::{self, Scenario};
use std::path::{Path, PathBuf};

/// Keys left out of the comparison. The end time is compared apart: a raised one resumes the
/// run, a lowered one is a difference. The name is the base file's stem, a label. The bed a
/// run began from is compared by the scenario of the run that made it ([`bed_difference`]).
const FREE: [&str; 3] = ["name", "run.end_time", "particles.from_checkpoint"];

/// Where a kept run's scenario differs from the one the study asks for.
#[derive(Debug, PartialEq)]
struct Difference {
    key: String,
    kept: String,
    asked: String,
}

/// The study's shared preparation: its checkpoint and the scenario that writes it.
struct Bed {
    path: PathBuf,
    run: Spelt,
}

/// A scenario as written and with its defaults written out ([`Scenario::resolved`]). Whether
/// two differ is decided on the second; which key to name, on the first.
#[derive(Clone)]
struct Spelt {
    written: Value,
    resolved: Value,
}

impl Spelt {
    fn of(sc: &Scenario) -> Spelt {
        let value = |sc: &Scenario| serde_json::to_value(sc).expect("a scenario serialises");
        Spelt {
            written: value(sc),
            resolved: value(&sc.resolved()),
        }
    }
}

/// One kept run to check: its directory, the scenario asked of it, the shared preparation its
/// bed must match (for a case), and the keys that cannot matter to it.
struct Check<'a> {
    dir: PathBuf,
    asked: &'a Scenario,
    prep: Option<&'a Bed>,
    skip: fn(&str) -> bool,
}

/// One line for each kept run that was run under another scenario than the study asks for, or
/// began from another bed, naming the sweep file, the key and both values. The preparation is
/// checked only when a case will start from it, and only on what it makes before the blast. A
/// kept run whose scenario cannot be read gets a warning and is kept unchecked.
pub fn conflicts(plan: &Plan) -> Vec<String> {
    let bed = plan.prep.as_ref().map(|p| Bed {
        path: plan.prep_dir().join(sim::checkpoint::FILE),
        run: Spelt::of(&p.scenario),
    });
    let mut checks = Vec::new();
    let fresh = |dir: &Path, end: f64| results::state(dir, end) == State::Fresh;
    let any_fresh = plan
        .cases
        .iter()
        .any(|c| fresh(&plan.case_dir(c), c.end_time));
    if let Some(p) = plan
        .prep
        .as_ref()
        .filter(|p| any_fresh && !fresh(&plan.prep_dir(), p.end_time))
    {
        checks.push(Check {
            dir: plan.prep_dir(),
            asked: &p.scenario,
            prep: None,
            skip: plan::after_blast,
        });
    }
    for c in plan
        .cases
        .iter()
        .filter(|c| !fresh(&plan.case_dir(c), c.end_time))
    {
        checks.push(Check {
            dir: plan.case_dir(c),
            asked: &c.scenario,
            prep: bed.as_ref(),
            skip: |_| false,
        });
    }
    checks
        .iter()
        .filter_map(|c| {
            let (d, what) = c.difference()?;
            Some(format!(
                "{}: {}: {what} run with {} = {}, where this study asks for {}; move the \
                 directory away to run it again, or set the key back",
                plan.spec.file, d.key, d.key, d.kept, d.asked
            ))
        })
        .collect()
}

impl Check<'_> {
    /// The first difference, with the words that say what was run with it; a warning when the
    /// kept run cannot be read.
    fn difference(&self) -> Option<(Difference, String)> {
        let warn = |why: String| {
            eprintln!(
                "warning: {}: {why}; kept without a check",
                self.dir.display()
            );
        };
        let mut kept = kept(&self.dir).map_err(warn).ok()?;
        let mut asked = Spelt::of(self.asked);
        same_step(&mut kept, &mut asked, || step_of_run(&self.dir));
        let this = format!("{} was", self.dir.display());
        if let Some(d) = later_end(&kept.written, &asked.written) {
            return Some((d, this));
        }
        if let Some(d) = first_difference(&kept, &asked, self.skip) {
            return Some((d, this));
        }
        bed_difference(&self.dir, &kept, &asked, self.prep)
            .map_err(warn)
            .ok()?
    }
}

/// A kept run that went past the end asked for: its series and its default windows reach
/// beyond the case's. One reaching short of it is resumed.
fn later_end(kept: &Value, asked: &Value) -> Option<Difference> {
    let end = |sc: &Value| sc["run"]["end_time"].as_f64();
    let (k, a) = (end(kept)?, end(asked)?);
    (k > a * (1.0 + 1e-12)).then(|| Difference {
        key: "run.end_time".into(),
        kept: k.to_string(),
        asked: a.to_string(),
    })
}

/// Whether a kept run began from the bed the study would give it, compared by the scenario of
/// the run that wrote each bed: the shared preparation's (`prep`), else the bed the case's
/// scenario names, else the case's own scenario (a bed of the same scenario is the same run).
/// A run that began at t = 0 passes through the preparation's state, so it matches whenever
/// the case would not start from a bed of the base's. The difference comes with the words that
/// say what was run with it.
fn bed_difference(
    dir: &Path,
    kept: &Spelt,
    asked: &Spelt,
    prep: Option<&Bed>,
) -> Result<Option<(Difference, String)>, String> {
    let bed = |sc: &Spelt| {
        sc.written["particles"]["from_checkpoint"]
            .as_str()
            .map(str::to_owned)
    };
    let (kept_bed, asked_bed) = (bed(kept), bed(asked));
    let Some(path) = kept_bed else {
        return Ok(match (prep, &asked_bed) {
            (None, Some(b)) => Some((
                Difference {
                    key: "particles.from_checkpoint".into(),
                    kept: shown(&Value::Null),
                    asked: shown(&Value::String(b.clone())),
                },
                format!("{} began at t = 0, not from a bed; it was", dir.display()),
            )),
            _ => None,
        });
    };
    let same_file = match prep {
        Some(p) => p.path == Path::new(&path),
        None => asked_bed.as_deref() == Some(path.as_str()),
    };
    if same_file {
        return Ok(None);
    }
    let of = |p: &str| {
        from_checkpoint(Path::new(p)).map_err(|e| format!("the bed it began from, {p}: {e}"))
    };
    let mut kept_run = of(&path)?;
    // A bed is made before the blast, so what matters only after it is left out.
    let mut asked_run = match (prep, asked_bed) {
        (Some(p), _) => p.run.clone(),
        (None, Some(b)) => of(&b)?,
        (None, None) => asked.clone(),
    };
    same_step(&mut kept_run, &mut asked_run, || {
        step_of_checkpoint(Path::new(&path))
    });
    let words = format!("{} began from the bed {path}, which was", dir.display());
    Ok(first_difference(&kept_run, &asked_run, plan::after_blast).map(|d| (d, words)))
}

/// The time step a run ran at and its shortest contact time t_c, s.
struct Step {
    dt: f64,
    contact_time: f64,
}

/// Where one side leaves `run.dt` to its default (t_c/50 of its particles) and the other writes
/// it, both resolved forms get the step they run at: the kept run's as it ran (`step`), the
/// other's as written or t_c/50 of the kept run's t_c. That t_c is the other side's too only if
/// the particles, the contact laws and the bed are the same; where they are not, that
/// difference is found as well (a different bed by [`bed_difference`]), though `run.dt` may be
/// the key named. Without a step to read, the two are compared as written.
fn same_step(kept: &mut Spelt, asked: &mut Spelt, step: impl FnOnce() -> Option<Step>) {
    let given = |v: &Value| v["run"]["dt"].is_number();
    if given(&kept.written) == given(&asked.written) {
        return;
    }
    let Some(s) = step() else {
        return;
    };
    kept.resolved["run"]["dt"] = s.dt.into();
    if !given(&asked.written) {
        asked.resolved["run"]["dt"] = (s.contact_time / sim::build::STEPS_PER_CONTACT).into();
    }
}

/// The step of the run in `dir`, from its summary's derived numbers, else its checkpoint's.
fn step_of_run(dir: &Path) -> Option<Step> {
    let from_summary = || {
        let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
        let summary: Value = serde_json::from_str(&text).ok()?;
        let d = &summary["derived"];
        Some(Step {
            dt: d["dt"].as_f64()?,
            contact_time: d["contact_time"].as_f64()?,
        })
    };
    from_summary().or_else(|| step_of_checkpoint(&dir.join(sim::checkpoint::FILE)))
}

/// The step of the run that wrote the checkpoint at `path`, read whole, from any build.
fn step_of_checkpoint(path: &Path) -> Option<Step> {
    let d = sim::checkpoint::read(path, true).ok()?.run.derived;
    Some(Step {
        dt: d.dt,
        contact_time: d.contact_time,
    })
}

/// The scenario a checkpoint of this format was written under, read by this build.
fn from_checkpoint(path: &Path) -> Result<Spelt, String> {
    let (text, file) = sim::checkpoint::scenario(path).map_err(|e| e.to_string())?;
    let sc = scenario::parse_str(&file, &text, &[])
        .map_err(|e| format!("its checkpoint's scenario does not load: {e}"))?;
    Ok(Spelt::of(&sc))
}

/// The scenario the run in `dir` was run under: from its summary, whose values are those the
/// writing build filled in (so a default changed since shows; a summary written before
/// summaries held the resolved scenario takes this build's optional defaults), read back by this
/// build so that a key added since takes its default; else from its checkpoint (a run stopped
/// before it wrote a summary), its text parsed by this build.
fn kept(dir: &Path) -> Result<Spelt, String> {
    let summary = from_summary(dir);
    summary.or_else(|s| {
        from_checkpoint(&dir.join(sim::checkpoint::FILE))
            .map_err(|c| format!("no scenario to compare ({s}; {c})"))
    })
}

fn from_summary(dir: &Path) -> Result<Spelt, String> {
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .map_err(|e| format!("summary.json: {e}"))?;
    let summary: Value =
        serde_json::from_str(&text).map_err(|e| format!("summary.json does not parse: {e}"))?;
    let Some(Value::Object(mut sc)) = summary.get("scenario").cloned() else {
        return Err("summary.json has no scenario".into());
    };
    // Written for the reader, not read back.
    sc.remove("name");
    let sc: Scenario = serde_json::from_value(Value::Object(sc))
        .map_err(|e| format!("summary.json's scenario does not read: {e}"))?;
    Ok(Spelt::of(&sc))
}

/// The first difference of two scenarios. Whether they differ is decided on their resolved
/// forms; the key named is the first where the forms as written differ and the resolved ones
/// do too, so that a changed `particles.diameter` is named rather than a feed's diameter that
/// follows it by default.
fn first_difference(kept: &Spelt, asked: &Spelt, skip: fn(&str) -> bool) -> Option<Difference> {
    let mut real = |d: Difference| {
        let (k, a) = (at(&kept.resolved, &d.key), at(&asked.resolved, &d.key));
        difference(&d.key, k, a, skip)
    };
    find_difference("", &kept.written, &asked.written, skip, &mut real)
        .or_else(|| difference("", &kept.resolved, &asked.resolved, skip))
}

/// The value at a dotted key, null where there is none.
fn at<'a>(v: &'a Value, key: &str) -> &'a Value {
    static NULL: Value = Value::Null;
    key.split('.')
        .try_fold(v, |v, k| match v {
            Value::Object(m) => m.get(k),
            Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get(i)),
            _ => None,
        })
        .unwrap_or(&NULL)
}

/// The first key, dotted as `--set` writes it, where `kept` and `asked` differ, leaving out
/// [`FREE`] and the keys `skip` names. An array of plain values (a point, a list of times) is
/// one value.
fn difference(
    key: &str,
    kept: &Value,
    asked: &Value,
    skip: fn(&str) -> bool,
) -> Option<Difference> {
    find_difference(key, kept, asked, skip, &mut Some)
}

/// As [`difference`], the first difference that `accept` turns into the one to report.
fn find_difference(
    key: &str,
    kept: &Value,
    asked: &Value,
    skip: fn(&str) -> bool,
    accept: &mut dyn FnMut(Difference) -> Option<Difference>,
) -> Option<Difference> {
    if FREE.contains(&key) || (!key.is_empty() && skip(key)) {
        return None;
    }
    let join = |k: &str| {
        if key.is_empty() {
            k.to_owned()
        } else {
            format!("{key}.{k}")
        }
    };
    match (kept, asked) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let null = Value::Null;
                let (x, y) = (a.get(k).unwrap_or(&null), b.get(k).unwrap_or(&null));
                find_difference(&join(k), x, y, skip, accept)
            })
        }
        (Value::Array(a), Value::Array(b))
            if a.len() == b.len() && a.iter().chain(b).any(compound) =>
        {
            (0..a.len())
                .find_map(|i| find_difference(&join(&i.to_string()), &a[i], &b[i], skip, accept))
        }
        _ if same(kept, asked) => None,
        _ => accept(Difference {
            key: key.to_owned(),
            kept: shown(kept),
            asked: shown(asked),
        }),
    }
}

fn compound(v: &Value) -> bool {
    v.is_object() || v.is_array()
}

/// Equal, floats to their last two bits: a summary's JSON is parsed at serde_json's best-effort
/// precision, which may miss the last bit of a float. Integers compare exactly.
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) if x.is_f64() || y.is_f64() => {
            match (x.as_f64(), y.as_f64()) {
                (Some(x), Some(y)) => (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs()),
                _ => false,
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

/// A value as one short line: a whole table (a `[gas]` present on one side only) is cut.
fn shown(v: &Value) -> String {
    const LONGEST: usize = 80;
    match v {
        Value::Null => "nothing (the default)".to_owned(),
        v => {
            let text = v.to_string();
            match text.char_indices().nth(LONGEST) {
                Some((at, _)) => format!("{}…", &text[..at]),
                None => text,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn diff(kept: Value, asked: Value) -> Option<(String, String, String)> {
        difference("", &kept, &asked, |_| false).map(|d| (d.key, d.kept, d.asked))
    }

    /// A scenario whose defaults are all written already.
    fn plain(v: Value) -> Spelt {
        Spelt {
            written: v.clone(),
            resolved: v,
        }
    }

    fn named(kept: &Spelt, asked: &Spelt) -> Option<(String, String, String)> {
        first_difference(kept, asked, |_| false).map(|d| (d.key, d.kept, d.asked))
    }

    /// The difference is decided on the resolved forms and named by the key as written: a
    /// changed diameter is named, not the feed's diameter that follows it; a default spelt
    /// out is no difference.
    #[test]
    fn the_key_named_is_the_one_written() {
        let spelt = |d: f64, feed: Value| Spelt {
            written: json!({"feed": [{"diameter": feed}], "particles": {"diameter": d}}),
            resolved: json!({"feed": [{"diameter": feed.as_f64().unwrap_or(d)}],
                "particles": {"diameter": d}}),
        };
        assert_eq!(
            named(&spelt(0.006, Value::Null), &spelt(0.008, Value::Null)),
            Some(("particles.diameter".into(), "0.006".into(), "0.008".into()))
        );
        assert_eq!(
            named(&spelt(0.006, Value::Null), &spelt(0.006, json!(0.006))),
            None
        );
        let written = spelt(0.006, json!(0.004));
        assert_eq!(
            named(&spelt(0.006, Value::Null), &written),
            Some(("feed.0.diameter".into(), "0.006".into(), "0.004".into()))
        );
        let face = |friction: Value| Spelt {
            written: json!({"contact": {"face": {"y-": {"friction": friction}}}}),
            resolved: json!({"contact": {"face": {}}}),
        };
        assert_eq!(named(&face(json!(0.3)), &face(Value::Null)), None);
    }

    #[test]
    fn the_first_differing_key_is_named_with_both_values() {
        let kept = json!({"gas": {"inlet": [{"diameter": 0.1, "center": [0.0, 0.2, 0.5]}]}});
        let asked = json!({"gas": {"inlet": [{"diameter": 0.15, "center": [0.0, 0.2, 0.5]}]}});
        assert_eq!(
            diff(kept, asked),
            Some(("gas.inlet.0.diameter".into(), "0.1".into(), "0.15".into()))
        );
        let kept = json!({"domain": {"max": [0.5, 0.05, 0.9]}});
        let asked = json!({"domain": {"max": [0.5, 0.06, 0.9]}});
        assert_eq!(
            diff(kept, asked),
            Some((
                "domain.max".into(),
                "[0.5,0.05,0.9]".into(),
                "[0.5,0.06,0.9]".into()
            ))
        );
        let kept = json!({"probe": []});
        let asked = json!({"probe": [{"position": [0.1, 0.0, 0.2]}]});
        assert_eq!(diff(kept, asked).unwrap().0, "probe");
        let kept = json!({"contact": {"face": {}}});
        let asked = json!({"contact": {"face": {"y-": {"friction": 0.0}}}});
        let d = diff(kept, asked).unwrap();
        assert_eq!(d.0, "contact.face.y-");
        assert_eq!(d.1, "nothing (the default)");
    }

    /// Without reading a file: a run from t = 0 matches a shared preparation, not a base's bed;
    /// a run from the preparation's own checkpoint matches it; an unreadable bed is an error.
    #[test]
    fn beds_are_matched_by_what_made_them() {
        let at_zero = json!({"particles": {"from_checkpoint": null}});
        let from = |p: &str| json!({"particles": {"from_checkpoint": p}});
        let prep = Bed {
            path: PathBuf::from("/study/prep/checkpoint.bin"),
            run: plain(json!({})),
        };
        let dir = Path::new("/study/cases/a");
        let d = |kept: &Value, asked: &Value, prep: Option<&Bed>| {
            bed_difference(dir, &plain(kept.clone()), &plain(asked.clone()), prep)
                .map(|d| d.map(|(d, _)| d.key))
        };
        assert_eq!(d(&at_zero, &at_zero, Some(&prep)), Ok(None));
        assert_eq!(d(&at_zero, &at_zero, None), Ok(None));
        assert_eq!(
            d(&at_zero, &from("/beds/b.bin"), None),
            Ok(Some("particles.from_checkpoint".into()))
        );
        let own = from("/study/prep/checkpoint.bin");
        assert_eq!(d(&own, &at_zero, Some(&prep)), Ok(None));
        assert_eq!(
            d(&from("/beds/b.bin"), &from("/beds/b.bin"), None),
            Ok(None)
        );
        let e = d(&from("/no/such/bed.bin"), &at_zero, Some(&prep)).unwrap_err();
        assert!(e.contains("/no/such/bed.bin"), "{e}");
    }

    /// A run that went past the asked end differs; one short of it is resumed. The
    /// preparation's comparison leaves out what matters only once the blast is on.
    #[test]
    fn a_lowered_end_differs_and_the_preparation_skips_the_blast() {
        let end = |t: f64| json!({"run": {"end_time": t}});
        let d = later_end(&end(4.0), &end(3.6)).unwrap();
        assert_eq!(
            (d.key.as_str(), d.kept.as_str(), d.asked.as_str()),
            ("run.end_time", "4", "3.6")
        );
        assert_eq!(later_end(&end(3.6), &end(4.0)), None);
        assert_eq!(later_end(&end(3.6), &end(3.6)), None);
        let kept = json!({"output": {"series_interval": 1e-3},
            "gas": {"inlet": [{"blast_volume": 2.2, "start": 1.2}]}});
        let mut asked = json!({"output": {"series_interval": 2e-3},
            "gas": {"inlet": [{"blast_volume": 2.6, "start": 1.2}]}});
        assert_eq!(difference("", &kept, &asked, plan::after_blast), None);
        assert_eq!(
            difference("", &kept, &asked, |_| false).unwrap().key,
            "gas.inlet.0.blast_volume"
        );
        asked["gas"]["inlet"][0]["start"] = json!(1.0);
        let d = difference("", &kept, &asked, plan::after_blast).unwrap();
        assert_eq!(d.key, "gas.inlet.0.start");
    }

    #[test]
    fn the_end_time_and_the_name_are_left_out_and_the_bed_is_compared_apart() {
        let kept = json!({"name": "a", "run": {"end_time": 1.0, "dt": 1e-5},
            "particles": {"from_checkpoint": null, "density": 1000.0}});
        let asked = json!({"name": "b", "run": {"end_time": 2.0, "dt": 1e-5},
            "particles": {"from_checkpoint": "prep/checkpoint.bin", "density": 1000.0000000000001}});
        assert_eq!(diff(kept.clone(), asked.clone()), None);
        let mut other = asked;
        other["run"]["dt"] = json!(2e-5);
        assert_eq!(diff(kept, other).unwrap().0, "run.dt");
    }

    /// A step left to its default compares as the t_c/50 the kept run's particles give; with
    /// nothing to read it from, as written.
    #[test]
    fn a_step_left_to_its_default_reads_as_the_step_it_runs_at() {
        let run = |dt: Value| plain(json!({"run": {"dt": dt}}));
        let ran = |dt: f64| {
            move || {
                Some(Step {
                    dt,
                    contact_time: 1e-4,
                })
            }
        };
        let (mut k, mut a) = (run(Value::Null), run(json!(2e-6)));
        same_step(&mut k, &mut a, ran(2e-6));
        assert_eq!(named(&k, &a), None);
        let (mut k, mut a) = (run(json!(3e-6)), run(Value::Null));
        same_step(&mut k, &mut a, ran(3e-6));
        assert_eq!(
            named(&k, &a),
            Some(("run.dt".into(), "3e-6".into(), "2e-6".into()))
        );
        let (mut k, mut a) = (run(Value::Null), run(json!(2e-6)));
        same_step(&mut k, &mut a, || None);
        assert_eq!(named(&k, &a).unwrap().0, "run.dt");
    }
}
