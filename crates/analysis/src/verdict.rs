//! The stability verdict and the table of its thresholds (documented in `docs/analysis.md`;
//! each can be set on the command line as `--threshold NAME=VALUE`).
//!
//! The criteria are the paper's two signatures of an unstable raceway (its conclusions 1 and 2):
//! a long-term fluctuation of the pressure in front of the tuyere on top of the short-term one,
//! and the burden's cycle of stoppage, cavity expansion and slip. Either one makes the verdict
//! "unstable": the paper reads each alone as the raceway's unsteadiness (its Fig. 4 from the
//! pressure alone, its Figs. 6 and 8 from the particles' motion).
//!
//! The cycle is read from the burden's descent where the burden descends: repeated stoppages.
//! A burden that does not descend on average (it hangs, or rides up on a growing cavity) has no
//! descent to stop, so there the cycle is read from the cavity: repeated falls of its roof,
//! the slips that end each hang.

use crate::words::counted;
use serde::{Deserialize, Serialize};

/// Every threshold of the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// A raceway exists when the cavity is open (depth > 0) in at least this fraction of the
    /// window's samples.
    pub open_fraction: f64,
    /// ... and its mean depth is at least this many tuyere diameters.
    pub min_depth: f64,
    /// The long-term fluctuation is present when the share of the detrended pressure variance
    /// below the cutoff is at least this ...
    pub long_term_share: f64,
    /// ... and the long-term part's standard deviation is at least this fraction of the mean
    /// pressure (so that a quiet signal's slow wander does not count).
    pub long_term_amplitude: f64,
    /// The burden is stopped while its smoothed descent is below this fraction of the window's
    /// mean descent ...
    pub stop_fraction: f64,
    /// ... for at least this many cutoff periods (1/f_c) ...
    pub stop_duration: f64,
    /// ... after a centred moving mean over this many cutoff periods.
    pub stop_smoothing: f64,
    /// Stoppages are repeated when there are at least this many ...
    pub min_stoppages: f64,
    /// ... covering at least this fraction of the window.
    pub min_stopped_fraction: f64,
    /// Stoppages are judged only when the mean descent carries the burden at least this many
    /// particle diameters over the window: a burden that stands still has no descent to stop.
    pub min_travel: f64,
    /// Not part of the verdict: the raceway counts as still developing, and the analysis says
    /// so among its caveats, when its mean depth over the window's last third differs from that
    /// over its first third by more than this fraction of the window's mean depth.
    pub settle_change: f64,
    /// Not part of the verdict: where it turns on the pressure's long-term share, and the share
    /// lies within this of `long_term_share`, a caveat says another realization of the bed may
    /// turn it. Between beds filled from different seeds the quick slot's shares scattered by
    /// a sample std of 0.05, so the default is two of those.
    pub share_margin: f64,
    /// The roof falls where the raceway's height drops by at least this fraction of its peak ...
    pub fall_fraction: f64,
    /// ... and by at least this many particle diameters ...
    pub fall_drop: f64,
    /// ... within this many cutoff periods: faster than the long-term swing the cutoff
    /// separates.
    pub fall_within: f64,
    /// The roof falls repeatedly with at least this many falls in the window. Where the burden's
    /// stoppages are not judged (see `min_travel`) that is the hang-and-slip cycle, and the
    /// raceway is unstable; where they are, a raceway read stable gets a caveat instead.
    pub min_falls: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            open_fraction: 0.5,
            min_depth: 1.0,
            long_term_share: 0.5,
            long_term_amplitude: 0.05,
            stop_fraction: 0.2,
            stop_duration: 0.5,
            stop_smoothing: 0.25,
            min_stoppages: 2.0,
            min_stopped_fraction: 0.05,
            min_travel: 1.0,
            settle_change: 0.1,
            share_margin: 0.1,
            fall_fraction: 0.3,
            fall_drop: 2.0,
            fall_within: 1.0,
            min_falls: 2.0,
        }
    }
}

impl Thresholds {
    /// Whether a pressure with this long-term share of its variance and this long-term amplitude
    /// (std over |mean|) fluctuates long-term: both at or above their thresholds.
    pub fn long_term(&self, share: f64, amplitude: f64) -> bool {
        share >= self.long_term_share && amplitude >= self.long_term_amplitude
    }

    /// The names, as `--threshold` takes them, in table order.
    pub const NAMES: [&'static str; 16] = [
        "open_fraction",
        "min_depth",
        "long_term_share",
        "long_term_amplitude",
        "stop_fraction",
        "stop_duration",
        "stop_smoothing",
        "min_stoppages",
        "min_stopped_fraction",
        "min_travel",
        "settle_change",
        "share_margin",
        "fall_fraction",
        "fall_drop",
        "fall_within",
        "min_falls",
    ];

    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "open_fraction" => &mut self.open_fraction,
            "min_depth" => &mut self.min_depth,
            "long_term_share" => &mut self.long_term_share,
            "long_term_amplitude" => &mut self.long_term_amplitude,
            "stop_fraction" => &mut self.stop_fraction,
            "stop_duration" => &mut self.stop_duration,
            "stop_smoothing" => &mut self.stop_smoothing,
            "min_stoppages" => &mut self.min_stoppages,
            "min_stopped_fraction" => &mut self.min_stopped_fraction,
            "min_travel" => &mut self.min_travel,
            "settle_change" => &mut self.settle_change,
            "share_margin" => &mut self.share_margin,
            "fall_fraction" => &mut self.fall_fraction,
            "fall_drop" => &mut self.fall_drop,
            "fall_within" => &mut self.fall_within,
            "min_falls" => &mut self.min_falls,
            _ => return None,
        })
    }

    /// Applies one `NAME=VALUE`; the error says what is wrong with it.
    pub fn set(&mut self, assignment: &str) -> Result<(), String> {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| format!("`{assignment}` is not NAME=VALUE"))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("{name}: `{value}` is not a number"))?;
        if !value.is_finite() || value < 0.0 {
            return Err(format!("{name}: {value} is not a finite number ≥ 0"));
        }
        let names = Self::NAMES.join(", ");
        let slot = self
            .slot(name.trim())
            .ok_or_else(|| format!("no threshold `{name}`; there are {names}"))?;
        *slot = value;
        Ok(())
    }
}

/// The three verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Stable,
    Unstable,
    /// No raceway formed.
    None,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Stable => "stable",
            Verdict::Unstable => "unstable",
            Verdict::None => "none",
        })
    }
}

/// A criterion of instability, as `analysis.json`'s `unstable_by` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The pressure's long-term fluctuation (the paper's conclusion 2).
    LongTerm,
    /// Repeated stoppages of a descending burden (conclusion 1).
    Stoppages,
    /// Repeated roof falls over a burden that does not descend (conclusion 1).
    HangAndSlip,
}

impl Criterion {
    /// In words, for a page.
    pub fn words(self) -> &'static str {
        match self {
            Criterion::LongTerm => "pressure",
            Criterion::Stoppages => "stoppages",
            Criterion::HangAndSlip => "hang and slip",
        }
    }

    /// Its name in `analysis.json` and `sweep.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::LongTerm => "long_term",
            Criterion::Stoppages => "stoppages",
            Criterion::HangAndSlip => "hang_and_slip",
        }
    }
}

/// The measured quantities that the verdict reads.
#[derive(Debug, Clone, Copy, Default)]
pub struct Evidence {
    /// Fraction of samples with an open cavity; `None` without the raceway columns.
    pub open_fraction: Option<f64>,
    /// Mean depth in tuyere diameters; `None` without a tuyere.
    pub depth_in_diameters: Option<f64>,
    /// The pressure's long-term share and long-term std over |mean|; `None` without a probe.
    pub long_term: Option<(f64, f64)>,
    /// Stoppage count and stopped fraction; `None` where they are not judged: no burden
    /// reading, or a burden that does not descend, or by less than `min_travel` diameters.
    pub stoppages: Option<(usize, f64)>,
    /// The burden's mean descent, m/s; `None` without a reading (no descent column, or no
    /// finite sample: no particle above the roof, or a tuyere in a floor or ceiling).
    pub burden_mean: Option<f64>,
    /// How far the mean descent carries the burden over the window, in particle diameters;
    /// `None` when the series has no descent or the run no particle diameter.
    pub burden_travel: Option<f64>,
    /// Falls of the roof over the window; `None` without the raceway's height.
    pub roof_falls: Option<usize>,
}

/// The verdict, its reasons (one sentence each, with the numbers against the thresholds) and
/// the criteria that made it unstable (none for a stable raceway or none).
pub fn judge(e: &Evidence, th: &Thresholds) -> (Verdict, Vec<String>, Vec<Criterion>) {
    let mut reasons = Vec::new();
    let Some(open) = e.open_fraction else {
        reasons.push("the series has no raceway columns (no tuyere): no raceway to judge".into());
        return (Verdict::None, reasons, Vec::new());
    };
    if open < th.open_fraction {
        reasons.push(format!(
            "the cavity is open in {:.0}% of the window, under the {:.0}% a raceway needs \
             (open_fraction)",
            100.0 * open,
            100.0 * th.open_fraction
        ));
        return (Verdict::None, reasons, Vec::new());
    }
    if let Some(d) = e.depth_in_diameters.filter(|&d| d < th.min_depth) {
        reasons.push(format!(
            "the mean depth is {d:.2} tuyere diameters, under the {:.2} a raceway needs \
             (min_depth)",
            th.min_depth
        ));
        return (Verdict::None, reasons, Vec::new());
    }
    let held = [
        (Criterion::LongTerm, long_term_reason(e, th, &mut reasons)),
        (Criterion::Stoppages, stoppage_reason(e, th, &mut reasons)),
        (Criterion::HangAndSlip, slip_reason(e, th, &mut reasons)),
    ];
    let by: Vec<Criterion> = (held.into_iter()).filter(|h| h.1).map(|h| h.0).collect();
    let verdict = if by.is_empty() {
        Verdict::Stable
    } else {
        Verdict::Unstable
    };
    (verdict, reasons, by)
}

/// Whether the long-term fluctuation is present, with its reason.
fn long_term_reason(e: &Evidence, th: &Thresholds, reasons: &mut Vec<String>) -> bool {
    let Some((share, amplitude)) = e.long_term else {
        reasons.push("no pressure probe: the long-term fluctuation is not judged".into());
        return false;
    };
    let present = th.long_term(share, amplitude);
    reasons.push(format!(
        "{}: {:.0}% of the pressure's variance is long-term (long_term_share {:.0}%), with a \
         long-term amplitude of {:.1}% of the mean pressure (long_term_amplitude {:.1}%)",
        if present {
            "long-term fluctuation present"
        } else {
            "no long-term fluctuation"
        },
        100.0 * share,
        100.0 * th.long_term_share,
        100.0 * amplitude,
        100.0 * th.long_term_amplitude
    ));
    present
}

/// A caveat where a raceway's verdict turns on the pressure's long-term share (its amplitude is
/// past its floor, and the burden neither stops repeatedly nor hangs and slips) and the share
/// lies within `share_margin` of its threshold: one run's share is a sample, and near the
/// threshold another bed may read the other side of it.
pub fn marginal_share(e: &Evidence, verdict: Verdict, th: &Thresholds) -> Option<String> {
    let (share, amplitude) = e.long_term?;
    let turns_on_share = verdict != Verdict::None
        && amplitude >= th.long_term_amplitude
        && !repeated_stoppages(e, th)
        && !hang_and_slip(e, th);
    (turns_on_share && (share - th.long_term_share).abs() < th.share_margin).then(|| {
        format!(
            "the verdict turns on the pressure's long-term share, {:.0}%, within {:.0} points of \
             the {:.0}% threshold (share_margin): one run's share is a sample, and another \
             realization of the bed may read the other side of it; run replicates (`run.seed` \
             as a sweep axis) before reading this verdict as a finding",
            100.0 * share,
            100.0 * th.share_margin,
            100.0 * th.long_term_share
        )
    })
}

/// Whether the burden stops repeatedly: enough stoppages over enough of the window.
fn repeated_stoppages(e: &Evidence, th: &Thresholds) -> bool {
    e.stoppages.is_some_and(|(count, fraction)| {
        count as f64 >= th.min_stoppages && fraction >= th.min_stopped_fraction
    })
}

/// Whether the burden stops repeatedly, with its reason.
fn stoppage_reason(e: &Evidence, th: &Thresholds, reasons: &mut Vec<String>) -> bool {
    let Some((count, fraction)) = e.stoppages else {
        reasons.push(match (e.burden_mean, e.burden_travel) {
            (None, _) => "no reading of the burden above the roof: stoppages are not judged".into(),
            (Some(_), Some(travel)) if travel > 0.0 => format!(
                "the burden stands nearly still: its mean descent carries it {travel:.2} particle \
                 diameters over the window (min_travel {}), so stoppages are not judged",
                th.min_travel
            ),
            _ => "the burden does not descend on average: stoppages are not judged".into(),
        });
        return false;
    };
    let present = repeated_stoppages(e, th);
    reasons.push(format!(
        "{}: {count} stoppages of the burden descent (min_stoppages {}), stopped {:.0}% of the \
         window (min_stopped_fraction {:.0}%)",
        if present {
            "repeated burden stoppages"
        } else {
            "no repeated burden stoppages"
        },
        th.min_stoppages,
        100.0 * fraction,
        100.0 * th.min_stopped_fraction
    ));
    present
}

/// The roof falls over a burden that is read but whose stoppages are not judged (it does not
/// descend on average, or by less than `min_travel` diameters), if there is such a burden.
fn falls_over_a_hanging_burden(e: &Evidence) -> Option<usize> {
    match (e.stoppages, e.burden_mean) {
        (None, Some(_)) => e.roof_falls,
        _ => None,
    }
}

/// Whether the burden hangs and slips: the roof falls at least `min_falls` times over a burden
/// whose stoppages are not judged.
fn hang_and_slip(e: &Evidence, th: &Thresholds) -> bool {
    falls_over_a_hanging_burden(e).is_some_and(|n| n as f64 >= th.min_falls)
}

/// Whether the burden hangs and slips, with its reason; no reason where the burden's stoppages
/// are judged (the falls are then reported, and a stable verdict gets a caveat), nor without a
/// burden reading.
fn slip_reason(e: &Evidence, th: &Thresholds, reasons: &mut Vec<String>) -> bool {
    let Some(falls) = falls_over_a_hanging_burden(e) else {
        return false;
    };
    let present = hang_and_slip(e, th);
    let what = match falls {
        n if present => format!(
            "hang and slip: the cavity grows under a burden that does not come down, and its \
             roof gives way {}",
            counted(n, "once", "times")
        ),
        0 => "no hang and slip: the roof does not fall".to_owned(),
        n => format!(
            "no hang and slip: the roof falls {}",
            counted(n, "once", "times")
        ),
    };
    reasons.push(format!("{what} (min_falls {})", th.min_falls));
    present
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evidence() -> Evidence {
        Evidence {
            open_fraction: Some(1.0),
            depth_in_diameters: Some(10.0),
            long_term: Some((0.2, 0.01)),
            stoppages: Some((0, 0.0)),
            burden_mean: Some(0.13),
            burden_travel: Some(20.0),
            roof_falls: Some(0),
        }
    }

    #[test]
    fn quiet_raceway_is_stable() {
        let (v, r, _) = judge(&evidence(), &Thresholds::default());
        assert_eq!(v, Verdict::Stable, "{r:?}");
        assert_eq!(r.len(), 2);
    }

    #[test]
    fn either_signature_makes_it_unstable() {
        let th = Thresholds::default();
        let mut e = evidence();
        e.long_term = Some((0.7, 0.08));
        assert_eq!(judge(&e, &th).0, Verdict::Unstable);
        // A large share of a tiny fluctuation is not one.
        e.long_term = Some((0.7, 0.01));
        assert_eq!(judge(&e, &th).0, Verdict::Stable);
        e.stoppages = Some((3, 0.2));
        assert_eq!(judge(&e, &th).0, Verdict::Unstable);
        // One stoppage is not repeated.
        e.stoppages = Some((1, 0.2));
        assert_eq!(judge(&e, &th).0, Verdict::Stable);
    }

    /// Roof falls decide only over a burden whose stoppages are not judged: there two falls
    /// (min_falls) are the hang-and-slip cycle, one is not; over a descending burden any number
    /// of falls leaves a quiet raceway stable.
    #[test]
    fn roof_falls_decide_over_a_burden_that_does_not_descend() {
        let th = Thresholds::default();
        let mut e = evidence();
        e.roof_falls = Some(6);
        let (v, r, _) = judge(&e, &th);
        assert_eq!(v, Verdict::Stable, "the descent is judged: {r:?}");
        assert_eq!(r.len(), 2, "no reason about the falls: {r:?}");
        e.stoppages = None;
        e.burden_mean = Some(-0.03);
        e.burden_travel = Some(-25.0);
        let (v, r, _) = judge(&e, &th);
        assert_eq!(v, Verdict::Unstable, "{r:?}");
        assert!(r[1].contains("does not descend on average"), "{r:?}");
        assert!(
            r[2].starts_with("hang and slip: the cavity grows under a burden")
                && r[2].ends_with("gives way 6 times (min_falls 2)"),
            "{r:?}"
        );
        e.roof_falls = Some(2);
        assert_eq!(judge(&e, &th).0, Verdict::Unstable, "two falls repeat");
        e.roof_falls = Some(1);
        let (v, r, _) = judge(&e, &th);
        assert_eq!(v, Verdict::Stable, "{r:?}");
        assert_eq!(r[2], "no hang and slip: the roof falls once (min_falls 2)");
        e.roof_falls = Some(0);
        assert_eq!(
            judge(&e, &th).1[2],
            "no hang and slip: the roof does not fall (min_falls 2)"
        );
        // A burden that barely moves down is not judged either.
        e.burden_mean = Some(0.001);
        e.burden_travel = Some(0.5);
        e.roof_falls = Some(3);
        assert_eq!(judge(&e, &th).0, Verdict::Unstable);
        // No height series, no falls to read.
        e.roof_falls = None;
        let (v, r, _) = judge(&e, &th);
        assert_eq!((v, r.len()), (Verdict::Stable, 2), "{r:?}");
        // No burden reading (a tuyere in the floor, or no particle above the roof): nothing
        // hangs, so the falls do not decide.
        e.roof_falls = Some(6);
        e.burden_mean = None;
        e.burden_travel = None;
        let (v, r, _) = judge(&e, &th);
        assert_eq!((v, r.len()), (Verdict::Stable, 2), "{r:?}");
        assert!(r[1].starts_with("no reading of the burden"), "{r:?}");
    }

    /// The criteria that held are named, in table order, and only for an unstable verdict.
    #[test]
    fn the_criteria_that_held_are_named() {
        let th = Thresholds::default();
        let mut e = evidence();
        assert_eq!(judge(&e, &th).2, vec![]);
        e.long_term = Some((0.7, 0.08));
        assert_eq!(judge(&e, &th).2, vec![Criterion::LongTerm]);
        e.stoppages = Some((3, 0.2));
        assert_eq!(
            judge(&e, &th).2,
            vec![Criterion::LongTerm, Criterion::Stoppages]
        );
        e.stoppages = None;
        e.burden_mean = Some(-0.03);
        e.burden_travel = Some(-25.0);
        e.roof_falls = Some(3);
        let (v, _, by) = judge(&e, &th);
        assert_eq!(
            (v, by),
            (
                Verdict::Unstable,
                vec![Criterion::LongTerm, Criterion::HangAndSlip]
            )
        );
        e.open_fraction = Some(0.1);
        assert_eq!(judge(&e, &th), (Verdict::None, judge(&e, &th).1, vec![]));
        let names: Vec<&str> = [
            Criterion::LongTerm,
            Criterion::Stoppages,
            Criterion::HangAndSlip,
        ]
        .map(Criterion::name)
        .to_vec();
        assert_eq!(names, ["long_term", "stoppages", "hang_and_slip"]);
        assert_eq!(
            serde_json::to_string(&Criterion::HangAndSlip).unwrap(),
            "\"hang_and_slip\""
        );
    }

    /// A verdict made unstable by the roof's falls does not turn on the pressure's share.
    #[test]
    fn a_hang_and_slip_is_not_marginal_on_the_share() {
        let th = Thresholds::default();
        let mut e = evidence();
        e.long_term = Some((0.45, 0.08));
        e.stoppages = None;
        e.burden_mean = Some(-0.03);
        e.burden_travel = Some(-25.0);
        e.roof_falls = Some(1);
        assert!(marginal_share(&e, judge(&e, &th).0, &th).is_some());
        e.roof_falls = Some(4);
        assert!(marginal_share(&e, judge(&e, &th).0, &th).is_none());
    }

    /// The caveat comes where the share decides and lies within 0.1 of 0.5, on either side; not
    /// where the amplitude is under its floor, nor where stoppages make it unstable anyway.
    #[test]
    fn a_share_near_its_threshold_is_marginal() {
        let th = Thresholds::default();
        let mut e = evidence();
        let caveat = |e: &Evidence| marginal_share(e, judge(e, &th).0, &th);
        for (share, marginal) in [(0.45, true), (0.55, true), (0.39, false), (0.61, false)] {
            e.long_term = Some((share, 0.08));
            assert_eq!(caveat(&e).is_some(), marginal, "{share}");
        }
        e.long_term = Some((0.45, 0.01));
        assert!(caveat(&e).is_none(), "the amplitude decides");
        e.long_term = Some((0.45, 0.08));
        e.stoppages = Some((3, 0.2));
        assert!(
            caveat(&e).is_none(),
            "unstable by stoppages whatever the share"
        );
        e.stoppages = None;
        let text = caveat(&e).unwrap();
        assert!(
            text.contains("45%") && text.contains("share_margin"),
            "{text}"
        );
        e.open_fraction = Some(0.1);
        assert!(caveat(&e).is_none(), "no raceway, no verdict to turn");
    }

    #[test]
    fn no_cavity_is_none() {
        let th = Thresholds::default();
        let mut e = evidence();
        e.open_fraction = Some(0.3);
        assert_eq!(judge(&e, &th).0, Verdict::None);
        e.open_fraction = Some(1.0);
        e.depth_in_diameters = Some(0.5);
        assert_eq!(judge(&e, &th).0, Verdict::None);
        e.open_fraction = None;
        assert_eq!(judge(&e, &th).0, Verdict::None);
    }

    #[test]
    fn thresholds_are_set_by_name() {
        let mut th = Thresholds::default();
        th.set("long_term_share=0.6").unwrap();
        assert_eq!(th.long_term_share, 0.6);
        assert!(th.set("nope=1").unwrap_err().contains("open_fraction"));
        assert!(th.set("min_depth=x").is_err());
        assert!(th.set("min_depth=-1").is_err());
        assert!(th.set("min_depth").is_err());
    }
}
