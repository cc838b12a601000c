//! `raceway analyze` end to end: known answers on synthetic runs, and bad input.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn raceway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raceway"))
        .args(args)
        .output()
        .expect("run raceway")
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// Deterministic noise in [-1, 1) (a 64-bit LCG with Knuth's MMIX constants).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A synthetic laboratory run, 0 to 3 s at 1 ms, whose tap pressure is 1800 Pa plus a 1.5 Hz
/// swing of `slow` Pa and uniform noise of ±`fast` Pa, and whose kinetic energy swings in
/// anti-phase. The burden descends at 20 mm/s, stopping for 0.2 s at each of `stops` (s).
fn synthetic_run(dir: &Path, slow: f64, fast: f64, stops: &[f64]) {
    descending_run(dir, slow, fast, stops, 20e-3);
}

/// [`synthetic_run`] with the burden descending at `speed` m/s between its stops.
fn descending_run(dir: &Path, slow: f64, fast: f64, stops: &[f64], speed: f64) {
    let mut noise = Noise(11);
    let mut csv = String::from(
        "time,particles,kinetic_energy,dissipated_energy,blast_energy,raceway_depth,\
         raceway_height,raceway_volume,burden_descent,pressure_tap\n",
    );
    for i in 0..=3000 {
        let t = i as f64 * 1e-3;
        let phase = (2.0 * std::f64::consts::PI * 1.5 * t).sin();
        let p = 1800.0 + slow * phase + fast * noise.next();
        let ke = 0.08 - 0.01 * (slow / 200.0) * phase + 0.002 * noise.next();
        let stopped = stops.iter().any(|&s| t >= s && t < s + 0.2);
        let descent = if stopped { 0.0 } else { speed } + 0.1 * speed * noise.next();
        let _ = writeln!(
            csv,
            "{t},60000,{ke},{},{},0.1,0.05,0.0002,{descent},{p}",
            0.02 * t,
            2.0 * t
        );
    }
    fs::write(dir.join("series.csv"), csv).unwrap();
    let summary = r#"{
        "scenario": {"name": "synthetic", "domain": {"gravity": [0.0, 0.0, -9.81]}},
        "derived": {
            "full_blast": 0.8, "efficiency_margin": 0.2,
            "tuyeres": [{"face": "x-", "center": [0.0, 0.025, 0.105], "diameter": 0.008,
                         "blast_volume": 0.0133, "velocity": 284.0, "raceway_factor": 1650.0,
                         "raceway_factor_drag": 3300.0, "dem_diameter": 0.006,
                         "drag_diameter": 0.003}]
        },
        "efficiency": 0.011, "efficiency_window": [1.0, 3.0]
    }"#;
    fs::write(dir.join("summary.json"), summary).unwrap();
}

/// Runs `raceway analyze DIR ARGS...` and checks that its last line is `verdict: WANT`.
fn assert_verdict(dir: &Path, args: &[&str], want: &str) {
    let mut all = vec!["analyze", dir.to_str().unwrap()];
    all.extend_from_slice(args);
    let out = raceway(&all);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let want = format!("verdict: {want}");
    assert_eq!(
        stdout.trim().lines().last(),
        Some(want.as_str()),
        "{stdout}"
    );
}

fn analysis(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(dir.join("analysis.json")).unwrap()).unwrap()
}

/// A large slow swing is a long-term fluctuation: unstable, with pressure and kinetic energy in
/// anti-phase, over the default window from full blast plus the margin (1.0 s) to the end.
#[test]
fn long_term_swing_is_unstable() {
    let dir = scratch("analyze-unstable");
    synthetic_run(&dir, 200.0, 70.0, &[]);
    let out = raceway(&["analyze", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.trim().lines().last(),
        Some("verdict: unstable"),
        "{stdout}"
    );
    let a = analysis(&dir);
    assert_eq!(a["window"][0].as_f64(), Some(1.0));
    assert!((a["window"][1].as_f64().unwrap() - 3.0).abs() < 1e-9);
    assert!((a["cutoff"].as_f64().unwrap() - 8.754).abs() < 1e-3);
    // Variances: 200²/2 = 20000 slow, 70²/3 = 1633 noise, of which about 2% below the cutoff.
    let share = a["pressure"]["long_term_share"].as_f64().unwrap();
    assert!((share - 0.925).abs() < 0.02, "{share}");
    // Welch's segments are half the 2 s window, so its peak is placed only to within half its
    // resolution of 1/(1 s): 1.5 ± 0.5 Hz. The autocorrelation's first peak gives the period
    // itself, 1/1.5 Hz = 0.667 s.
    let period = a["pressure"]["dominant_periods"][0].as_f64().unwrap();
    assert!((1.0 / period - 1.5).abs() < 0.5, "{period}");
    let lag = a["pressure"]["autocorrelation_peak"][0].as_f64().unwrap();
    assert!((lag - 1.0 / 1.5).abs() < 0.01, "{lag}");
    assert!(a["pressure_kinetic_correlation"].as_f64().unwrap() < -0.9);
    // η over the window: 0.02 J/s of dissipation over 2 J/s of blast.
    assert!((a["efficiency"].as_f64().unwrap() - 0.01).abs() < 1e-9);
    // D_R = 0.315·1650^0.587·0.008 = 0.1950 m; the depth is 0.1 m.
    let r = a["raceway"]["depth_over_nomura"].as_f64().unwrap();
    assert!((r - 0.1 / 0.1950).abs() < 0.005, "{r}");
    for file in ["report.html", "plots"] {
        assert!(dir.join(file).exists(), "{file}");
    }
}

/// Rows as a run writes them, at the first 7.5e-6 s step within half a step of each 1 ms
/// (gaps of 0.9975 and 1.005 ms, two to one), carrying a 1.5 Hz swing of `swing` Pa (a cosine,
/// which the detrending leaves whole over the window's three periods) and an alternation of
/// ±200 Pa from row to row, over a constant kinetic energy and a still cavity (50 mm deep, 40 mm high, 1e-4 m³). `interval`
/// is the summary's `output` entry, or empty for none.
fn snapped_run(dir: &Path, interval: &str, swing: f64) {
    let dt = 7.5e-6;
    let mut csv = String::from(
        "time,kinetic_energy,raceway_depth,raceway_height,raceway_volume,pressure_tap\n",
    );
    let mut step = 0u64;
    for k in 0..=3000u64 {
        while (step as f64 + 0.5) * dt < k as f64 * 1e-3 {
            step += 1;
        }
        let t = step as f64 * dt;
        let slow = swing * (2.0 * std::f64::consts::PI * 1.5 * t).cos();
        let alternation = if k % 2 == 0 { 200.0 } else { -200.0 };
        let p = 1800.0 + slow + alternation;
        let _ = writeln!(csv, "{t},0.08,0.05,0.04,1e-4,{p}");
    }
    fs::write(dir.join("series.csv"), csv).unwrap();
    let summary = format!(
        r#"{{"scenario": {{{interval} "domain": {{"gravity": [0.0, 0.0, -9.81]}}}},
            "derived": {{"full_blast": 0.8, "efficiency_margin": 0.2}}}}"#
    );
    fs::write(dir.join("summary.json"), summary).unwrap();
    let out = raceway(&["analyze", dir.to_str().unwrap(), "--cutoff", "8.754"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A swing of 200 Pa against the alternation: variances 200²/2 = 20000 long-term and 40000
/// short-term, a share of 1/3. On a base of the median gap, which slides across the rows, the
/// interpolation kept about a third of the alternation's variance and read 0.6.
#[test]
fn rows_on_the_step_keep_their_short_term_variance() {
    for (name, interval) in [
        ("known", "\"output\": {\"series_interval\": 0.001},"),
        ("mean", ""),
    ] {
        let dir = scratch(&format!("analyze-snapped-{name}"));
        snapped_run(&dir, interval, 200.0);
        let a = analysis(&dir);
        let share = a["pressure"]["long_term_share"].as_f64().unwrap();
        assert!((share - 1.0 / 3.0).abs() < 0.01, "{name}: {share}");
        let base = a["sample_interval"].as_f64().unwrap();
        assert!((base - 1e-3).abs() < 1e-9, "{name}: {base}");
        // The kinetic energy is constant: no long-term part, so no correlation to report.
        assert!(a["pressure_kinetic_correlation"].is_null(), "{name}");
        // 1/3 is 17 points from the threshold: not marginal.
        let caveats = a["caveats"].to_string();
        assert!(!caveats.contains("share_margin"), "{caveats}");
    }
}

/// A swing of 200·√2 Pa: long-term variance 40000, as much as the short-term part, a share of
/// 1/2, on the threshold. With a raceway and no burden columns the verdict turns on it, so it
/// carries the caveat.
#[test]
fn a_share_on_the_threshold_is_flagged() {
    let dir = scratch("analyze-marginal");
    snapped_run(
        &dir,
        "\"output\": {\"series_interval\": 0.001},",
        200.0 * 2f64.sqrt(),
    );
    let a = analysis(&dir);
    let share = a["pressure"]["long_term_share"].as_f64().unwrap();
    assert!((share - 0.5).abs() < 0.01, "{share}");
    assert_eq!(a["verdict"], "unstable");
    let caveats = a["caveats"].to_string();
    assert!(caveats.contains("share_margin"), "{caveats}");
    assert!(
        !caveats.contains("  "),
        "one sentence, no runs of spaces: {caveats}"
    );
}

/// Short-term noise alone is stable; planted stoppages of the burden make it unstable.
#[test]
fn noise_is_stable_and_repeated_stoppages_are_not() {
    let dir = scratch("analyze-stable");
    synthetic_run(&dir, 20.0, 150.0, &[]);
    assert_verdict(&dir, &[], "stable");
    assert_eq!(analysis(&dir)["burden"]["stoppages"].as_u64(), Some(0));

    let dir = scratch("analyze-stoppages");
    synthetic_run(&dir, 20.0, 150.0, &[1.3, 1.9, 2.5]);
    assert_verdict(&dir, &[], "unstable");
    let b = &analysis(&dir)["burden"];
    assert_eq!(b["stoppages"].as_u64(), Some(3), "{b}");
    // Planted: 3 × 0.2 s of 2 s. The moving mean over w = 0.25/8.754 Hz = 28.6 ms turns each
    // edge into a ramp from 0 to 20 mm/s across w, which crosses the threshold (0.2 × the mean of
    // 14 mm/s = 2.8 mm/s, 0.14 of the ramp) 0.36·w inside the planted stop: each stoppage is
    // 0.2 − 0.72·w = 0.1794 s long, 0.269 of the window in all.
    let f = b["stopped_fraction"].as_f64().unwrap();
    assert!((f - 0.269).abs() < 0.005, "{f}");
    // A threshold from the command line changes the verdict and is recorded.
    assert_verdict(&dir, &["--threshold", "min_stoppages=4"], "stable");
    assert_eq!(
        analysis(&dir)["thresholds"]["min_stoppages"].as_f64(),
        Some(4.0)
    );
}

/// A burden that stands nearly still has no descent to stop: at 0.2 mm/s its mean descent
/// carries it 0.28 mm over the 2 s window, 0.047 of the 6 mm particles, under `min_travel` = 1,
/// so the planted stoppages are not judged; with `min_travel=0` they are.
#[test]
fn a_burden_standing_still_has_no_stoppages_to_judge() {
    let dir = scratch("analyze-still");
    descending_run(&dir, 20.0, 150.0, &[1.3, 1.9, 2.5], 0.2e-3);
    assert_verdict(&dir, &[], "stable");
    let a = analysis(&dir);
    assert!(a["burden"].is_null(), "{}", a["burden"]);
    let reason = a["reasons"][1].as_str().unwrap();
    assert!(reason.contains("stands nearly still"), "{reason}");
    assert!(reason.contains("0.05 particle diameters"), "{reason}");
    // The descent is still reported: 0.28 mm over 2 s, and 0.047 diameters of 6 mm.
    let mean = a["burden_mean_descent"].as_f64().unwrap();
    assert!((mean - 0.14e-3).abs() < 0.01e-3, "{mean}");
    let travel = a["burden_travel"].as_f64().unwrap();
    assert!((travel - mean * 2.0 / 0.006).abs() < 1e-3, "{travel}");
    let out = raceway(&["analyze", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("descent 0.14 mm/s (0.05 particle diameters), stoppages not judged"),
        "{stdout}"
    );
    let report = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(report.contains("<td>not judged</td>"), "{report}");
    assert_verdict(&dir, &["--threshold", "min_travel=0"], "unstable");
    assert_eq!(analysis(&dir)["burden"]["stoppages"].as_u64(), Some(3));
}

/// Rewrites the `raceway_height` column of `dir`'s series, each row's height h at time t
/// becoming `height(t, h)`.
fn rewrite_height(dir: &Path, height: impl Fn(f64, f64) -> f64) {
    let path = dir.join("series.csv");
    let text = fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap();
    let column = head.split(',').position(|c| c == "raceway_height").unwrap();
    let mut out = format!("{head}\n");
    for line in lines {
        let mut fields: Vec<String> = line.split(',').map(str::to_owned).collect();
        let t: f64 = fields[0].parse().unwrap();
        let h: f64 = fields[column].parse().unwrap();
        fields[column] = format!("{}", height(t, h));
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    fs::write(&path, out).unwrap();
}

/// cos 2π·`frequency`·(t − 2 s): a swing about the window's middle.
fn cosine(t: f64, frequency: f64) -> f64 {
    (2.0 * std::f64::consts::PI * frequency * (t - 2.0)).cos()
}

/// The roof's rise and fall is measured as a signal and reported, not judged. Over the window
/// 1–3 s a cosine about t = 2 s has no linear part and a mean of zero over its four whole
/// periods, so the detrended height is the swing itself: its long-term part (2 Hz, below the
/// cutoff of 8.754 Hz) has the standard deviation A/√2 (7.0711 mm; the window's 2,001 samples,
/// both ends included, give 7.0728), and the autocorrelation's first peak is near the period,
/// 0.5 s. A constant height has no swing and no long-term share.
#[test]
fn a_cycling_roof_is_measured_and_not_judged() {
    let dir = scratch("analyze-roof");
    synthetic_run(&dir, 20.0, 150.0, &[]);
    assert_verdict(&dir, &[], "stable");
    let h = &analysis(&dir)["raceway"]["height"];
    assert_eq!(h["long_term_std"].as_f64(), Some(0.0), "{h}");
    assert_eq!(h["long_term_share"].as_f64(), Some(0.0), "{h}");
    rewrite_height(&dir, |t, _| 0.05 + 0.01 * cosine(t, 2.0));
    assert_verdict(&dir, &[], "stable");
    let a = analysis(&dir);
    let h = &a["raceway"]["height"];
    let swing = h["long_term_std"].as_f64().unwrap();
    assert!((swing - 0.01 / 2f64.sqrt()).abs() < 0.01 * 0.00707, "{h}");
    let share = h["long_term_share"].as_f64().unwrap();
    assert!(share > 0.99, "{h}");
    // Its steepest drop in a cutoff period, 20·sin(π·2·0.114) = 13 mm, is under the floor of
    // 30% of its 60 mm top: a swing, not a fall.
    assert_eq!(a["raceway"]["roof_falls"]["count"].as_u64(), Some(0));
    // The autocorrelation is the biased estimate, (1 − τ/2 s)·cos 4πτ for this swing, whose
    // first peak lies a little before the period (0.496 s), at about 0.75.
    let lag = h["autocorrelation_peak"][0].as_f64().unwrap();
    assert!((lag - 0.496).abs() < 0.005, "{h}");
    let peak = h["autocorrelation_peak"][1].as_f64().unwrap();
    assert!((peak - 0.75).abs() < 0.01, "{h}");
    // Welch's segments are 1 s long, so 2 Hz falls on a bin: the period is 0.5 s.
    let period = h["dominant_periods"][0].as_f64().unwrap();
    assert!((period - 0.5).abs() < 0.01, "{h}");
    let report = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        report.contains("long-term swing (mm)</td><td>7.073"),
        "{report}"
    );

    // A rise of 20 mm/s and a 20 Hz flutter of 4 mm amplitude on top: the line is removed
    // before the split and the flutter lies above the cutoff, so the swing stays A/√2 and the
    // flutter is the short-term part, 4/√2 mm; the share is 0.01²/(0.01² + 0.004²) = 0.862.
    rewrite_height(&dir, |t, h| h + 0.02 * t + 0.004 * cosine(t, 20.0));
    assert_verdict(&dir, &[], "stable");
    let a = analysis(&dir);
    let h = &a["raceway"]["height"];
    let swing = h["long_term_std"].as_f64().unwrap();
    assert!((swing - 0.0070728).abs() < 0.01 * 0.00707, "{h}");
    let flutter = h["short_term_std"].as_f64().unwrap();
    assert!(
        (flutter - 0.004 / 2f64.sqrt()).abs() < 0.02 * 0.00283,
        "{h}"
    );
    let share = h["long_term_share"].as_f64().unwrap();
    assert!((share - 0.862).abs() < 0.005, "{h}");
}

/// A sawtooth roof: the height climbs from 50 mm by 0.25 mm a row and drops back every 0.4 s
/// (rows 1200, 1600, ..., 2800 in the window 1–3 s). The floors are 30% of the peak (44.9 mm)
/// and two 6 mm particles, within one cutoff period, 0.114 s. Five falls, each from 149.75 mm
/// at the row before the drop to 50 mm, 0.4 s apart; the raceway reads stable on its pressure,
/// so a caveat says its roof falls repeatedly, unless `min_falls` asks for more than five.
#[test]
fn a_sawtooth_roof_falls_and_a_stable_verdict_says_so() {
    let dir = scratch("analyze-roof-falls");
    synthetic_run(&dir, 20.0, 150.0, &[]);
    rewrite_height(&dir, |t, _| {
        let row = (t * 1e3).round() as i64;
        0.05 + 0.1 * (row % 400) as f64 / 400.0
    });
    let out = raceway(&["analyze", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("5 roof falls, every 0.40 s"), "{stdout}");
    assert!(stdout.contains("over 5 falls, pressure"), "{stdout}");
    assert_eq!(
        stdout.trim().lines().last(),
        Some("verdict: stable"),
        "{stdout}"
    );
    let a = analysis(&dir);
    let falls = &a["raceway"]["roof_falls"];
    assert_eq!(falls["count"].as_u64(), Some(5), "{falls}");
    assert_eq!(falls["pressure"]["falls"].as_u64(), Some(5), "{falls}");
    assert_eq!(
        falls["kinetic_energy"]["falls"].as_u64(),
        Some(5),
        "{falls}"
    );
    for (k, f) in falls["falls"].as_array().unwrap().iter().enumerate() {
        let at = f["at"].as_f64().unwrap();
        assert!((at - (1.199 + 0.4 * k as f64)).abs() < 1e-6, "{falls}");
        let trough = f["trough_at"].as_f64().unwrap();
        assert!((trough - at - 0.001).abs() < 1e-6, "{falls}");
        assert!(
            (f["from"].as_f64().unwrap() - 0.14975).abs() < 1e-9,
            "{falls}"
        );
        assert!((f["to"].as_f64().unwrap() - 0.05).abs() < 1e-9, "{falls}");
    }
    let interval = falls["mean_interval"].as_f64().unwrap();
    assert!((interval - 0.4).abs() < 1e-6, "{falls}");
    assert!((falls["min_drop"].as_f64().unwrap() - 0.012).abs() < 1e-12);
    let caveats = a["caveats"].to_string();
    assert!(
        caveats.contains("the roof falls repeatedly: 5 times"),
        "{caveats}"
    );
    let report = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(report.contains("Roof falls</td><td>5, every"), "{report}");
    assert!(
        report.contains("<p>Across a fall, before its peak against after its trough")
            && report.contains("over 5 falls, pressure"),
        "{report}"
    );
    assert_verdict(&dir, &["--threshold", "min_falls=6"], "stable");
    let caveats = analysis(&dir)["caveats"].to_string();
    assert!(!caveats.contains("roof falls"), "{caveats}");
}

/// The same sawtooth roof over a burden that rises at 10 mm/s, as it does over a cavity that
/// climbs: its stoppages cannot be judged, so the five falls are the hang-and-slip cycle and
/// the raceway is unstable, with no caveat about the falls. Asking for six makes it stable.
#[test]
fn a_sawtooth_roof_over_a_rising_burden_hangs_and_slips() {
    let dir = scratch("analyze-hang-and-slip");
    descending_run(&dir, 20.0, 150.0, &[], -0.01);
    rewrite_height(&dir, |t, _| {
        let row = (t * 1e3).round() as i64;
        0.05 + 0.1 * (row % 400) as f64 / 400.0
    });
    assert_verdict(&dir, &[], "unstable");
    let a = analysis(&dir);
    assert_eq!(
        a["unstable_by"],
        serde_json::json!(["hang_and_slip"]),
        "{a}"
    );
    let reasons = a["reasons"].to_string();
    assert!(
        reasons.contains("the burden does not descend on average")
            && reasons.contains("hang and slip: the cavity grows under a burden")
            && reasons.contains("gives way 5 times (min_falls 2)"),
        "{reasons}"
    );
    assert!(
        !a["caveats"].to_string().contains("roof falls"),
        "{}",
        a["caveats"]
    );
    assert_verdict(&dir, &["--threshold", "min_falls=6"], "stable");
    let reasons = analysis(&dir)["reasons"].to_string();
    assert!(
        reasons.contains("no hang and slip: the roof falls 5 times (min_falls 6)"),
        "{reasons}"
    );
}

/// Without a summary the quantities that need the scenario are null and the window is the
/// whole series.
#[test]
fn without_a_summary_the_scenario_numbers_are_null() {
    let dir = scratch("analyze-no-summary");
    synthetic_run(&dir, 200.0, 70.0, &[]);
    fs::remove_file(dir.join("summary.json")).unwrap();
    let out = raceway(&["analyze", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = analysis(&dir);
    assert_eq!(a["window"][0].as_f64(), Some(0.0));
    assert!(a["efficiency"].is_null());
    assert!(a["raceway"]["depth_over_nomura"].is_null());
}

/// Each bad input exits 2 with one message naming the problem, and writes no analysis.
#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = scratch("analyze-bad");
    synthetic_run(&dir, 200.0, 70.0, &[]);
    let d = dir.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["--from", "5"], "outside the series"),
        (&["--from", "2", "--to", "1"], "empty"),
        (&["--probe", "nope"], "no probe `nope`; it has tap"),
        (&["--from", "2.9"], "too short for the cutoff"),
        (&["--cutoff", "600"], "Nyquist"),
        (&["--threshold", "bogus=1"], "no threshold `bogus`"),
    ];
    for (args, expect) in cases {
        let mut all = vec!["analyze", d];
        all.extend_from_slice(args);
        let out = raceway(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!dir.join("analysis.json").exists(), "{args:?}");
    }
    // A pressure that is not a number inside the window is named, with its time.
    let text = fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut rows: Vec<String> = text.lines().map(str::to_owned).collect();
    let row = &mut rows[1501];
    let comma = row.rfind(',').unwrap();
    row.replace_range(comma + 1.., "NaN");
    fs::write(dir.join("series.csv"), rows.join("\n") + "\n").unwrap();
    let out = raceway(&["analyze", d]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("`pressure_tap` is not a finite number at t = 1.5 s, inside the window"),
        "{stderr}"
    );
    assert!(!dir.join("analysis.json").exists());
    fs::write(dir.join("series.csv"), &text).unwrap();
    // A truncated last row, as a killed run could leave it, names its line.
    fs::write(dir.join("series.csv"), &text[..text.len() - 30]).unwrap();
    let out = raceway(&["analyze", d]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("series.csv: line 3002"), "{stderr}");
    // No series at all.
    let empty = scratch("analyze-empty");
    let out = raceway(&["analyze", empty.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("series.csv"), "{stderr}");
    assert!(!empty.join("analysis.json").exists());
}
