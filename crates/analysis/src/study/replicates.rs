//! Replicates: where one of a study's axes is the seed (`run.seed`), every combination of the
//! other axes runs once per seed, each from a bed filled another way. A raceway's long-term
//! statistics scatter between such realizations, so one run's verdict near a threshold says
//! little; what a user needs is how many runs came out each way and how far the numbers spread.
//! `replicates.csv` and the page's table give that per combination of the other axes.

use super::{Axis, Case, CaseResult};
use crate::verdict::Verdict;
use std::fmt::Write as _;

/// The key whose values make replicates rather than another case.
pub const SEED_KEY: &str = "run.seed";

/// A number over the runs of a group that have it (finite): the mean, the sample standard
/// deviation (n − 1 in the denominator; `None` for one run) and the range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    pub n: usize,
    pub mean: f64,
    pub std: Option<f64>,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Option<Spread> {
        let values: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        Some(Spread {
            n,
            mean,
            std: (n > 1).then(|| (ss / (n - 1) as f64).sqrt()),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One combination of the axes other than the seed, over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The other axes' values, in axis order, as written in the sweep file.
    pub values: Vec<String>,
    /// Runs with a result, and how many of them had each verdict.
    pub runs: usize,
    pub stable: usize,
    pub unstable: usize,
    pub none: usize,
    /// Cases of the group without a result yet (pending, running, failed).
    pub missing: usize,
    /// Over the runs that opened a raceway (verdict stable or unstable): a run without one has
    /// a depth of 0 and a share of a still bed's noise, which would blur the others.
    pub long_term_share: Option<Spread>,
    pub efficiency: Option<Spread>,
    pub depth_mean: Option<Spread>,
}

impl Group {
    fn of(values: Vec<String>, members: &[&Case]) -> Group {
        let results: Vec<&CaseResult> = members.iter().filter_map(|c| c.result.as_ref()).collect();
        let count = |v: Verdict| results.iter().filter(|r| r.verdict == v).count();
        let open: Vec<&CaseResult> = (results.iter().copied())
            .filter(|r| r.verdict != Verdict::None)
            .collect();
        let spread = |f: fn(&CaseResult) -> Option<f64>| {
            Spread::of(&open.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
        };
        Group {
            values,
            runs: results.len(),
            stable: count(Verdict::Stable),
            unstable: count(Verdict::Unstable),
            none: count(Verdict::None),
            missing: members.len() - results.len(),
            long_term_share: spread(|r| r.long_term_share),
            efficiency: spread(|r| r.efficiency),
            depth_mean: spread(|r| r.depth_mean),
        }
    }
}

/// The axes other than the seed, in order, or `None` where no axis is the seed.
pub fn other_axes(axes: &[Axis]) -> Option<Vec<&Axis>> {
    axes.iter()
        .any(|a| a.key == SEED_KEY)
        .then(|| axes.iter().filter(|a| a.key != SEED_KEY).collect())
}

/// The study's cases grouped by their values on every axis but the seed, in the order the
/// groups first appear; `None` where no axis is the seed.
pub fn groups(axes: &[Axis], cases: &[Case]) -> Option<Vec<Group>> {
    let seed = axes.iter().position(|a| a.key == SEED_KEY)?;
    let key = |c: &Case| -> Vec<String> {
        (c.values.iter().enumerate())
            .filter(|&(i, _)| i != seed)
            .map(|(_, v)| v.clone())
            .collect()
    };
    let mut order: Vec<Vec<String>> = Vec::new();
    for c in cases {
        let k = key(c);
        if !order.contains(&k) {
            order.push(k);
        }
    }
    Some(
        order
            .into_iter()
            .map(|k| {
                let members: Vec<&Case> = cases.iter().filter(|c| key(c) == k).collect();
                Group::of(k, &members)
            })
            .collect(),
    )
}

/// The counts of `replicates.csv` after the other axes' keys; then `<number>_mean`, `_std`,
/// `_min` and `_max` of each of [`NUMBERS`].
pub const COUNTS: [&str; 5] = ["runs", "stable", "unstable", "none", "missing"];

/// The numbers whose spread `replicates.csv` gives (the depth is each run's mean depth, m).
pub const NUMBERS: [&str; 3] = ["long_term_share", "efficiency", "depth"];

/// The text of `replicates.csv`: one row per group, the other axes' values, then [`COUNTS`]
/// and the spread of each of [`NUMBERS`]; empty fields where no run of the group has the
/// number (a standard deviation needs two).
pub fn csv(axes: &[Axis], groups: &[Group]) -> String {
    let mut head: Vec<String> = (axes.iter())
        .filter(|a| a.key != SEED_KEY)
        .map(|a| a.key.clone())
        .chain(COUNTS.iter().map(|c| (*c).to_owned()))
        .collect();
    for n in NUMBERS {
        head.extend(["mean", "std", "min", "max"].map(|s| format!("{n}_{s}")));
    }
    let mut out = head.join(",");
    out.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for g in groups {
        let mut fields: Vec<String> = g.values.iter().map(|v| v.replace(',', ";")).collect();
        fields.extend([g.runs, g.stable, g.unstable, g.none, g.missing].map(|n| n.to_string()));
        for s in [g.long_term_share, g.efficiency, g.depth_mean] {
            fields.extend([
                num(s.map(|s| s.mean)),
                num(s.and_then(|s| s.std)),
                num(s.map(|s| s.min)),
                num(s.map(|s| s.max)),
            ]);
        }
        let _ = writeln!(out, "{}", fields.join(","));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(d: &str, seed: &str, verdict: Option<Verdict>, share: f64, depth: f64) -> Case {
        Case {
            name: format!("diameter-{d}_seed-{seed}"),
            values: vec![d.into(), seed.into()],
            status: if verdict.is_some() {
                "completed"
            } else {
                "pending"
            }
            .into(),
            result: verdict.map(|verdict| CaseResult {
                verdict,
                long_term_share: Some(share),
                pressure_kinetic_correlation: None,
                efficiency: Some(0.01),
                blast_energy: None,
                blast_power: None,
                depth_mean: Some(depth),
                depth_change: None,
                stoppages: None,
                stopped_fraction: None,
                height_long_term_std: None,
                roof_falls: None,
                burden_travel: None,
                unstable_by: Vec::new(),
            }),
            error: None,
        }
    }

    fn axes() -> Vec<Axis> {
        vec![
            Axis {
                key: "gas.inlet.0.diameter".into(),
                values: vec!["0.005".into(), "0.006".into()],
            },
            Axis {
                key: SEED_KEY.into(),
                values: vec!["1".into(), "2".into(), "3".into()],
            },
        ]
    }

    /// Hand values: shares 0.4, 0.5 and 0.9 have mean 0.6 and sample variance
    /// (0.04 + 0.01 + 0.09) / 2 = 0.07, std 0.264575; depths 0.06, 0.07 and 0.08 mean 0.07, std
    /// 0.01. One run alone has no std, and a run without a raceway is counted, not spread.
    #[test]
    fn a_group_counts_its_verdicts_and_spreads_its_numbers() {
        let cases = vec![
            case("0.005", "1", Some(Verdict::Stable), 0.4, 0.06),
            case("0.006", "1", Some(Verdict::Stable), 0.3, 0.05),
            case("0.005", "2", Some(Verdict::Stable), 0.5, 0.07),
            case("0.006", "2", None, 0.0, 0.0),
            case("0.005", "3", Some(Verdict::Unstable), 0.9, 0.08),
            case("0.006", "3", Some(Verdict::None), 0.7, 0.0),
        ];
        let g = groups(&axes(), &cases).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].values, ["0.005"]);
        let counts = |g: &Group| (g.runs, g.stable, g.unstable, g.none, g.missing);
        assert_eq!(counts(&g[0]), (3, 2, 1, 0, 0));
        let s = g[0].long_term_share.unwrap();
        assert!((s.mean - 0.6).abs() < 1e-12, "{s:?}");
        assert!((s.std.unwrap() - 0.07f64.sqrt()).abs() < 1e-12, "{s:?}");
        assert_eq!((s.min, s.max, s.n), (0.4, 0.9, 3));
        let d = g[0].depth_mean.unwrap();
        assert!((d.mean - 0.07).abs() < 1e-12 && (d.std.unwrap() - 0.01).abs() < 1e-12);
        assert_eq!(counts(&g[1]), (2, 1, 0, 1, 1));
        let one = g[1].long_term_share.unwrap();
        assert_eq!((one.n, one.mean, one.std), (1, 0.3, None));

        let text = csv(&axes(), &g);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "gas.inlet.0.diameter,runs,stable,unstable,none,missing,\
             long_term_share_mean,long_term_share_std,long_term_share_min,long_term_share_max,\
             efficiency_mean,efficiency_std,efficiency_min,efficiency_max,\
             depth_mean,depth_std,depth_min,depth_max"
        );
        let std = 0.07f64.sqrt();
        let depth = format!("{},{},0.06,0.08", d.mean, d.std.unwrap());
        assert_eq!(
            lines[1],
            format!(
                "0.005,3,2,1,0,0,{},{std},0.4,0.9,0.01,0,0.01,0.01,{depth}",
                s.mean
            )
        );
        assert_eq!(
            lines[2],
            "0.006,2,1,0,1,1,0.3,,0.3,0.3,0.01,,0.01,0.01,0.05,,0.05,0.05"
        );
    }

    /// The seed first, a value with a comma, and a share that is not a number.
    #[test]
    fn the_seed_may_be_any_axis() {
        let mut axes = axes();
        axes.reverse();
        axes[1].values = vec!["a,b".into()];
        let mut cases = vec![
            case("a,b", "1", Some(Verdict::Stable), 0.2, 0.05),
            case("a,b", "2", Some(Verdict::Stable), f64::NAN, 0.05),
        ];
        for c in &mut cases {
            c.values.reverse();
        }
        let g = groups(&axes, &cases).unwrap();
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].values, ["a,b"]);
        assert_eq!(g[0].long_term_share.unwrap().n, 1, "NaN left out");
        let text = csv(&axes, &g);
        assert!(text.starts_with("gas.inlet.0.diameter,runs,"), "{text}");
        assert!(
            text.lines()
                .nth(1)
                .unwrap()
                .starts_with("a;b,2,2,0,0,0,0.2,,"),
            "{text}"
        );
    }

    #[test]
    fn without_a_seed_axis_there_are_no_replicates() {
        let mut axes = axes();
        axes.pop();
        assert!(groups(&axes, &[]).is_none());
        assert!(other_axes(&axes).is_none());
        assert_eq!(other_axes(&self::axes()).unwrap().len(), 1);
    }
}
