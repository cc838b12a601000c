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

/// A number over the runs of a group that have it: the mean, the sample standard deviation
/// (n − 1 in the denominator; `None` for one run) and the range.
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
    pub long_term_share: Option<Spread>,
    pub efficiency: Option<Spread>,
    pub depth_mean: Option<Spread>,
}

impl Group {
    fn of(values: Vec<String>, members: &[&Case]) -> Group {
        let results: Vec<&CaseResult> = members.iter().filter_map(|c| c.result.as_ref()).collect();
        let count = |v: Verdict| results.iter().filter(|r| r.verdict == v).count();
        let spread = |f: fn(&CaseResult) -> Option<f64>| {
            Spread::of(&results.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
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

/// The columns of `replicates.csv` after the other axes' keys.
pub const COLUMNS: [&str; 14] = [
    "runs",
    "stable",
    "unstable",
    "none",
    "missing",
    "long_term_share_mean",
    "long_term_share_std",
    "long_term_share_min",
    "long_term_share_max",
    "efficiency_mean",
    "efficiency_std",
    "depth_mean",
    "depth_std",
    "depth_range",
];

/// The text of `replicates.csv`: one row per group, the other axes' values, then [`COLUMNS`];
/// empty fields where no run of the group has the number (a standard deviation needs two).
pub fn csv(axes: &[Axis], groups: &[Group]) -> String {
    let others: Vec<&str> = axes
        .iter()
        .filter(|a| a.key != SEED_KEY)
        .map(|a| a.key.as_str())
        .collect();
    let mut out = others
        .iter()
        .chain(COLUMNS.iter())
        .copied()
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for g in groups {
        for v in &g.values {
            let _ = write!(out, "{},", v.replace(',', ";"));
        }
        let (s, e, d) = (g.long_term_share, g.efficiency, g.depth_mean);
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            g.runs,
            g.stable,
            g.unstable,
            g.none,
            g.missing,
            num(s.map(|s| s.mean)),
            num(s.and_then(|s| s.std)),
            num(s.map(|s| s.min)),
            num(s.map(|s| s.max)),
            num(e.map(|s| s.mean)),
            num(e.and_then(|s| s.std)),
            num(d.map(|s| s.mean)),
            num(d.and_then(|s| s.std)),
            num(d.map(|s| s.max - s.min)),
        );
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
                burden_travel: None,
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
    /// (0.04 + 0.01 + 0.09) / 2 = 0.07, std 0.264575; one run alone has no std.
    #[test]
    fn a_group_counts_its_verdicts_and_spreads_its_numbers() {
        let cases = vec![
            case("0.005", "1", Some(Verdict::Stable), 0.4, 0.06),
            case("0.006", "1", Some(Verdict::Stable), 0.3, 0.05),
            case("0.005", "2", Some(Verdict::Stable), 0.5, 0.07),
            case("0.006", "2", None, 0.0, 0.0),
            case("0.005", "3", Some(Verdict::Unstable), 0.9, 0.08),
            case("0.006", "3", None, 0.0, 0.0),
        ];
        let g = groups(&axes(), &cases).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].values, ["0.005"]);
        assert_eq!(
            (g[0].runs, g[0].stable, g[0].unstable, g[0].none),
            (3, 2, 1, 0)
        );
        assert_eq!(g[0].missing, 0);
        let s = g[0].long_term_share.unwrap();
        assert!((s.mean - 0.6).abs() < 1e-12, "{s:?}");
        assert!((s.std.unwrap() - 0.07f64.sqrt()).abs() < 1e-12, "{s:?}");
        assert_eq!((s.min, s.max, s.n), (0.4, 0.9, 3));
        assert_eq!((g[1].runs, g[1].missing), (1, 2));
        assert_eq!(g[1].long_term_share.unwrap().std, None);

        let text = csv(&axes(), &g);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "gas.inlet.0.diameter,runs,stable,unstable,none,missing,long_term_share_mean,\
             long_term_share_std,long_term_share_min,long_term_share_max,efficiency_mean,\
             efficiency_std,depth_mean,depth_std,depth_range"
        );
        assert!(lines[1].starts_with("0.005,3,2,1,0,0,0.6"), "{}", lines[1]);
        assert_eq!(lines[2], "0.006,1,1,0,0,2,0.3,,0.3,0.3,0.01,,0.05,,0");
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
