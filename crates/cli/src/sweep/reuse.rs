//! A run kept from before must be a run of its case. The sweep keeps every completed case and
//! resumes every interrupted one, so a directory left by an earlier version of the sweep file,
//! or copied in from another study, is checked against the case's scenario before anything runs.
//! A mismatch would otherwise put another scenario's numbers in the case's row.

use super::plan::Plan;
use super::results::{self, State};
use serde_json::Value;
use sim::scenario::{self, Scenario};
use std::path::Path;

/// Keys a kept run may differ in. The end time: a raised one resumes the run. The bed it began
/// from: a case run from t = 0 passes through the shared preparation's state, the same
/// physics either way. The name: the base file's stem, a label.
const FREE: [&str; 3] = ["name", "run.end_time", "particles.from_checkpoint"];

/// Where a kept run's scenario differs from the one the study asks for.
#[derive(Debug, PartialEq)]
struct Difference {
    key: String,
    kept: String,
    asked: String,
}

/// One line for each kept run (the preparation and the cases) that was run under another
/// scenario than the study asks for, naming the sweep file, the key and both values. A kept
/// run whose scenario cannot be read gets a warning and is kept unchecked.
pub fn conflicts(plan: &Plan) -> Vec<String> {
    let prep = plan
        .prep
        .iter()
        .map(|p| (plan.prep_dir(), p.end_time, &p.scenario));
    let cases = plan
        .cases
        .iter()
        .map(|c| (plan.case_dir(c), c.end_time, &c.scenario));
    let mut out = Vec::new();
    for (dir, end_time, asked) in prep.chain(cases) {
        if results::state(&dir, end_time) == State::Fresh {
            continue;
        }
        let kept = match kept(&dir) {
            Ok(k) => k,
            Err(why) => {
                eprintln!("warning: {}: {why}; kept without a check", dir.display());
                continue;
            }
        };
        let asked = serde_json::to_value(asked).expect("a scenario serialises");
        if let Some(d) = difference("", &kept, &asked) {
            out.push(format!(
                "{}: {}: {} was run with {} = {}, where this study asks for {}; move the \
                 directory away to run it again, or set the key back",
                plan.spec.file,
                d.key,
                dir.display(),
                d.key,
                d.kept,
                d.asked
            ));
        }
    }
    out
}

/// The scenario the run in `dir` was run under, read by this build so that a key added since
/// takes its default on both sides: from its checkpoint (what a resume would run), else from
/// its summary (a checkpoint of an older format).
fn kept(dir: &Path) -> Result<Value, String> {
    let sc: Scenario = match sim::checkpoint::scenario(&dir.join(sim::checkpoint::FILE)) {
        Ok((text, file)) => scenario::parse_str(&file, &text, &[])
            .map_err(|e| format!("its checkpoint's scenario does not load: {e}"))?,
        Err(ck) => {
            let text = std::fs::read_to_string(dir.join("summary.json"))
                .map_err(|_| format!("no scenario to compare ({ck})"))?;
            let summary: Value = serde_json::from_str(&text)
                .map_err(|e| format!("summary.json does not parse ({e})"))?;
            let Some(Value::Object(mut sc)) = summary.get("scenario").cloned() else {
                return Err(format!("no scenario to compare ({ck})"));
            };
            // Written for the reader, not read back.
            sc.remove("name");
            serde_json::from_value(Value::Object(sc))
                .map_err(|e| format!("its summary's scenario does not read ({e})"))?
        }
    };
    Ok(serde_json::to_value(&sc).expect("a scenario serialises"))
}

/// The first key, dotted as `--set` writes it, where `kept` and `asked` differ, skipping
/// [`FREE`]. An array of plain values (a point, a list of times) is one value.
fn difference(key: &str, kept: &Value, asked: &Value) -> Option<Difference> {
    if FREE.contains(&key) {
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
                difference(
                    &join(k),
                    a.get(k).unwrap_or(&null),
                    b.get(k).unwrap_or(&null),
                )
            })
        }
        (Value::Array(a), Value::Array(b))
            if a.len() == b.len() && a.iter().chain(b).any(compound) =>
        {
            (0..a.len()).find_map(|i| difference(&join(&i.to_string()), &a[i], &b[i]))
        }
        _ if same(kept, asked) => None,
        _ => Some(Difference {
            key: key.to_owned(),
            kept: shown(kept),
            asked: shown(asked),
        }),
    }
}

fn compound(v: &Value) -> bool {
    v.is_object() || v.is_array()
}

/// Equal, numbers to their last two bits: a summary's JSON is parsed at serde_json's
/// best-effort precision, which may miss the last bit of a float.
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) => (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs()),
            _ => x == y,
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

fn shown(v: &Value) -> String {
    match v {
        Value::Null => "nothing (the default)".to_owned(),
        v => v.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn diff(kept: Value, asked: Value) -> Option<(String, String, String)> {
        difference("", &kept, &asked).map(|d| (d.key, d.kept, d.asked))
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

    #[test]
    fn the_end_time_the_bed_and_the_name_are_free() {
        let kept = json!({"name": "a", "run": {"end_time": 1.0, "dt": 1e-5},
            "particles": {"from_checkpoint": null, "density": 1000.0}});
        let asked = json!({"name": "b", "run": {"end_time": 2.0, "dt": 1e-5},
            "particles": {"from_checkpoint": "prep/checkpoint.bin", "density": 1000.0000000000001}});
        assert_eq!(diff(kept.clone(), asked.clone()), None);
        let mut other = asked;
        other["run"]["dt"] = json!(2e-5);
        assert_eq!(diff(kept, other).unwrap().0, "run.dt");
    }
}
