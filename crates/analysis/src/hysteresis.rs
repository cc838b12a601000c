//! The raceway against a blast schedule: where the blast volume holds still, the settled depth
//! at that blast, on the way up and on the way down. Cold-model studies of raceways report the
//! cavity larger on the way down than on the way up at the same blast (hysteresis, from the bed's
//! friction); this measures it in a run whose tuyere follows a schedule (`series.csv`'s
//! `blast_volume` column).

use crate::signal::{mean_std, slope};
use serde::Serialize;

/// The shortest stretch of constant blast that counts as a hold, s.
pub const MIN_HOLD: f64 = 0.1;
/// The part of a hold at its start left out of its means, so that the cavity has settled to the
/// new blast.
pub const SETTLE_FRACTION: f64 = 0.5;
/// Two blast volumes within this fraction of the larger are the same level.
const SAME_LEVEL: f64 = 1e-9;

/// Whether a hold's blast is above or below the hold before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Leg {
    Up,
    Down,
}

/// One stretch of constant blast.
#[derive(Debug, Clone, Serialize)]
pub struct Hold {
    /// Nm³/s.
    pub blast_volume: f64,
    /// The whole hold, s.
    pub from: f64,
    pub to: f64,
    pub leg: Leg,
    /// Over the hold's settled part (its last 1 − [`SETTLE_FRACTION`]), m.
    pub depth_mean: f64,
    pub depth_std: f64,
    /// The least-squares slope of the depth over the same part, m/s: near zero where the cavity
    /// has settled to the blast, so a hold too short to settle shows in it.
    pub depth_drift: f64,
    pub height_mean: f64,
    pub samples: usize,
}

/// A blast held on both legs: the settled depths there, m.
#[derive(Debug, Clone, Serialize)]
pub struct Pair {
    pub blast_volume: f64,
    pub depth_up: f64,
    pub depth_down: f64,
    /// depth_down − depth_up, m: positive where the cavity is larger on the way down.
    pub down_minus_up: f64,
}

/// Every hold of a run, and the levels held on both legs.
#[derive(Debug, Clone, Serialize)]
pub struct Hysteresis {
    pub holds: Vec<Hold>,
    pub pairs: Vec<Pair>,
    pub min_hold: f64,
    pub settle_fraction: f64,
}

/// The holds of the series `time`/`blast` (Nm³/s) with the raceway's `depth` and `height` (m);
/// `None` when the blast never holds for [`MIN_HOLD`] at a level above zero.
pub fn hysteresis(
    time: &[f64],
    blast: &[f64],
    depth: &[f64],
    height: &[f64],
) -> Option<Hysteresis> {
    let mut holds: Vec<Hold> = Vec::new();
    let mut start = 0;
    for k in 1..=time.len() {
        let ends = k == time.len() || !same(blast[k], blast[start]);
        if !ends {
            continue;
        }
        let (from, to) = (time[start], time[k - 1]);
        if blast[start] > 0.0 && to - from >= MIN_HOLD {
            let settled = from + SETTLE_FRACTION * (to - from);
            let part: Vec<usize> = (start..k).filter(|&i| time[i] >= settled).collect();
            let pick = |v: &[f64]| part.iter().map(|&i| v[i]).collect::<Vec<f64>>();
            let (depth_mean, depth_std) = mean_std(&pick(depth));
            let depth_drift = slope(&pick(time), &pick(depth));
            let (height_mean, _) = mean_std(&pick(height));
            let leg = match holds.last() {
                Some(h) if blast[start] < h.blast_volume => Leg::Down,
                Some(h) if same(blast[start], h.blast_volume) => h.leg,
                _ => Leg::Up,
            };
            holds.push(Hold {
                blast_volume: blast[start],
                from,
                to,
                leg,
                depth_mean,
                depth_std,
                depth_drift,
                height_mean,
                samples: part.len(),
            });
        }
        start = k;
    }
    if holds.is_empty() {
        return None;
    }
    let pairs = pairs(&holds);
    Some(Hysteresis {
        holds,
        pairs,
        min_hold: MIN_HOLD,
        settle_fraction: SETTLE_FRACTION,
    })
}

/// The levels held on both legs, in rising blast: the first hold up and the last hold down at
/// each.
fn pairs(holds: &[Hold]) -> Vec<Pair> {
    let mut out: Vec<Pair> = Vec::new();
    for up in holds.iter().filter(|h| h.leg == Leg::Up) {
        if out.iter().any(|p| same(p.blast_volume, up.blast_volume)) {
            continue;
        }
        let down = holds
            .iter()
            .rev()
            .find(|h| h.leg == Leg::Down && same(h.blast_volume, up.blast_volume));
        if let Some(down) = down {
            out.push(Pair {
                blast_volume: up.blast_volume,
                depth_up: up.depth_mean,
                depth_down: down.depth_mean,
                down_minus_up: down.depth_mean - up.depth_mean,
            });
        }
    }
    out.sort_by(|a, b| a.blast_volume.total_cmp(&b.blast_volume));
    out
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_LEVEL * a.abs().max(b.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Up through 1, 2, 3 and down through 2, 1 (×1e-3 Nm³/s), each held 0.4 s after a short
    /// ramp, with a depth that settles to 10 mm per unit of blast plus 4 mm on the way down: the
    /// settled means are those values exactly, the pairs differ by 4 mm, and the ramps and the
    /// unsettled first halves do not count.
    #[test]
    fn holds_and_pairs_by_hand() {
        let levels = [1.0, 2.0, 3.0, 2.0, 1.0];
        let (mut time, mut blast, mut depth) = (Vec::new(), Vec::new(), Vec::new());
        let dt = 1e-3;
        let mut t: f64 = 0.0;
        for (n, &v) in levels.iter().enumerate() {
            let down = n > 2;
            let settled = 0.01 * v + if down { 0.004 } else { 0.0 };
            for _ in 0..50 {
                // a ramp: the blast moving, the depth anywhere
                time.push(t);
                blast.push(v * 1e-3 * (0.5 + t.fract() * 0.1));
                depth.push(0.5);
                t += dt;
            }
            for k in 0..400 {
                time.push(t);
                blast.push(v * 1e-3);
                // Far off in the first half of the hold, settled in the second.
                depth.push(if k < 150 { 9.0 } else { settled });
                t += dt;
            }
        }
        let height: Vec<f64> = depth.iter().map(|d| 2.0 * d).collect();
        let h = hysteresis(&time, &blast, &depth, &height).unwrap();
        let legs: Vec<Leg> = h.holds.iter().map(|h| h.leg).collect();
        assert_eq!(legs, [Leg::Up, Leg::Up, Leg::Up, Leg::Down, Leg::Down]);
        for (hold, &v) in h.holds.iter().zip(&levels) {
            let want = 0.01 * v + if hold.leg == Leg::Down { 0.004 } else { 0.0 };
            assert!((hold.depth_mean - want).abs() < 1e-15, "{hold:?}");
            assert!(hold.depth_std < 1e-15);
            assert!(hold.depth_drift.abs() < 1e-12, "{hold:?}");
            assert!((hold.height_mean - 2.0 * want).abs() < 1e-15);
            assert_eq!(hold.blast_volume, v * 1e-3);
            assert!(
                hold.samples >= 199 && hold.samples <= 201,
                "{}",
                hold.samples
            );
        }
        let levels: Vec<f64> = h.pairs.iter().map(|p| p.blast_volume).collect();
        assert_eq!(levels, [1e-3, 2e-3]);
        for p in &h.pairs {
            assert!((p.down_minus_up - 0.004).abs() < 1e-15, "{p:?}");
        }
    }

    /// A cavity still deepening at 50 mm/s through a hold's settled half: its drift is that
    /// slope, and its mean the line's value at the half's middle.
    #[test]
    fn a_hold_that_has_not_settled_shows_its_drift() {
        let time: Vec<f64> = (0..=400).map(|k| k as f64 * 1e-3).collect();
        let blast = vec![2e-3; time.len()];
        let depth: Vec<f64> = time.iter().map(|t| 0.02 + 0.05 * t).collect();
        let h = hysteresis(&time, &blast, &depth, &depth).unwrap();
        let hold = &h.holds[0];
        assert!((hold.depth_drift - 0.05).abs() < 1e-12, "{hold:?}");
        assert!(
            (hold.depth_mean - (0.02 + 0.05 * 0.3)).abs() < 1e-12,
            "{hold:?}"
        );
        assert_eq!(slope(&[1.0, 1.0], &[0.0, 5.0]), 0.0);
    }

    /// A constant blast is one hold and no pair; a blast that never holds, or holds at zero,
    /// gives nothing.
    #[test]
    fn no_loop_no_pairs() {
        let time: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-3).collect();
        let ones = vec![1.0; 1000];
        let h = hysteresis(&time, &vec![2e-3; 1000], &ones, &ones).unwrap();
        assert_eq!((h.holds.len(), h.pairs.len()), (1, 0));
        let moving: Vec<f64> = time.iter().map(|t| 1e-3 * (1.0 + t)).collect();
        assert!(hysteresis(&time, &moving, &ones, &ones).is_none());
        assert!(hysteresis(&time, &vec![0.0; 1000], &ones, &ones).is_none());
    }
}
