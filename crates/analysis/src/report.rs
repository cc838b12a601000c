//! `report.html`: one self-contained page (images inlined) with the run's key numbers, the
//! verdict and its reasons, the table of statistics and every plot.

pub(crate) mod html;

use crate::analyze::{write_atomic, Analysis, SignalStats};
use crate::error::AnalysisError;
use crate::plots::Figure;
use crate::roof::RoofFalls;
use crate::verdict::Thresholds;
use html::{escape, num, opt, pairs, pct, pm, table, NONE};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the report of one run to `path`.
pub fn write_run(path: &Path, a: &Analysis, figures: &[Figure]) -> Result<(), AnalysisError> {
    let name = title_name(a);
    let mut body = format!(
        "<h1>Raceway report: {}</h1>\n<p class=\"meta\">Run <code>{}</code> · window {}–{} s · \
         {} samples every {} s</p>\n",
        escape(&name),
        escape(&a.run),
        num(a.window[0]),
        num(a.window[1]),
        a.samples,
        num(a.sample_interval)
    );
    body.push_str(&verdict(a));
    let _ = write!(
        body,
        "<h2>Scenario and analysis</h2>\n<div class=\"grid\">\n{}{}</div>\n",
        tuyere(a),
        analysis_numbers(a)
    );
    let _ = write!(body, "<h2>Pressure and kinetic energy</h2>\n{}", signals(a));
    let _ = write!(
        body,
        "<h2>Raceway, burden and energy</h2>\n<div class=\"grid\">\n{}{}{}</div>\n",
        raceway(a),
        burden(a),
        energy(a)
    );
    body.push_str(&roof_falls(a));
    body.push_str(&schedule(a));
    let _ = write!(
        body,
        "<h2>Thresholds of the verdict</h2>\n{}",
        thresholds(&a.thresholds)
    );
    body.push_str("<h2>Figures</h2>\n");
    if !figures.iter().any(|f| f.name.starts_with("particles")) {
        body.push_str(
            "<p class=\"meta\">No particle pictures: the run wrote no particle snapshots \
             (<code>snapshots/particles.pvd</code>).</p>\n",
        );
    }
    let base = path.parent().unwrap_or(Path::new(""));
    for f in figures {
        body.push_str(&html::figure(f, base)?);
    }
    let title = format!("Raceway report: {name}");
    write_atomic(path, html::page(&title, &body).as_bytes())
}

/// The scenario's name, and the run directory's where it says more: a study's cases share their
/// base's name and differ by their directories (`lab-d8mm, diameter-0.012_blast_volume-0.0133`).
fn title_name(a: &Analysis) -> String {
    let dir = Path::new(&a.run).file_name().map(|d| d.to_string_lossy());
    match (a.scenario.as_deref(), dir) {
        (Some(name), Some(dir)) if dir != name => format!("{name}, {dir}"),
        (Some(name), _) => name.to_owned(),
        (None, _) => a.run.clone(),
    }
}

/// The verdict, big and coloured, and its reasons.
fn verdict(a: &Analysis) -> String {
    let mut out = format!(
        "<section class=\"verdict {}\">\n<div class=\"word\">{}</div>\n<ul>\n",
        html::verdict_class(a.verdict),
        escape(&a.verdict.to_string())
    );
    for r in &a.reasons {
        let _ = writeln!(out, "<li>{}</li>", escape(r));
    }
    out.push_str("</ul>\n");
    for c in &a.caveats {
        let _ = writeln!(out, "<p class=\"caveat\">Caveat: {}</p>", escape(c));
    }
    out.push_str("</section>\n");
    out
}

/// The tuyere's numbers and Nomura's depths.
fn tuyere(a: &Analysis) -> String {
    let Some(t) = &a.tuyere else {
        return "<div><p>No tuyere in the run's <code>summary.json</code>.</p></div>\n".into();
    };
    let nomura = a.raceway.as_ref().and_then(|r| r.nomura.as_ref());
    let centre = t.center.map(num).join(", ");
    let rows = [
        ("Tuyere face", escape(&t.face)),
        ("Tuyere centre (m)", format!("({centre})")),
        ("Tuyere diameter D_T (mm)", num(1e3 * t.diameter)),
        ("Blast volume (m³/s)", num(t.blast_volume)),
        ("Blast velocity (m/s)", num(t.velocity)),
        (
            "Exit Mach number at the blast temperature",
            opt(t.mach, 1.0),
        ),
        (
            "Particle diameter, DEM / drag (mm)",
            format!(
                "{} / {}",
                num(1e3 * t.dem_diameter),
                num(1e3 * t.drag_diameter)
            ),
        ),
        (
            "Raceway factor RF, DEM diameter",
            opt(t.raceway_factor, 1.0),
        ),
        (
            "Raceway factor RF, drag diameter",
            opt(t.raceway_factor_drag, 1.0),
        ),
        (
            "Nomura depth, DEM diameter (mm)",
            opt(nomura.map(|n| n.depth_dem), 1e3),
        ),
        (
            "Nomura depth, drag diameter (mm)",
            opt(nomura.map(|n| n.depth_drag), 1e3),
        ),
    ];
    format!("<div>\n{}</div>\n", pairs(&rows))
}

/// The window, the cutoff and how it was chosen, the probe.
fn analysis_numbers(a: &Analysis) -> String {
    let rows = [
        (
            "Window (s)",
            format!("{} – {}", num(a.window[0]), num(a.window[1])),
        ),
        (
            "Samples",
            format!("{} every {} s", a.samples, num(a.sample_interval)),
        ),
        ("Cutoff (Hz)", num(a.cutoff)),
        ("Cutoff basis", escape(&a.cutoff_basis)),
        (
            "Pressure probe",
            a.probe.as_deref().map_or_else(|| NONE.to_owned(), escape),
        ),
    ];
    format!("<div>\n{}</div>\n", pairs(&rows))
}

/// The statistics of the pressure and the kinetic energy side by side, and their correlation.
fn signals(a: &Analysis) -> String {
    let p = a.pressure.as_ref();
    let k = Some(&a.kinetic_energy);
    let both =
        |f: &dyn Fn(&SignalStats) -> String| [p, k].map(|s| s.map_or_else(|| NONE.to_owned(), f));
    let row = |name: &str, f: &dyn Fn(&SignalStats) -> String| {
        let [p, k] = both(f);
        vec![escape(name), p, k]
    };
    let rows = vec![
        row("Mean", &|s| num(s.mean)),
        row("Standard deviation", &|s| num(s.std)),
        row("Long-term share of the variance", &|s| {
            pct(Some(s.long_term_share))
        }),
        row("Long-term std", &|s| num(s.long_term_std)),
        row("Short-term std", &|s| num(s.short_term_std)),
        row("Long-term / short-term std", &|s| {
            if s.short_term_std > 0.0 {
                num(s.long_term_std / s.short_term_std)
            } else {
                NONE.to_owned()
            }
        }),
        row("Dominant periods (s)", &|s| {
            if s.dominant_periods.is_empty() {
                NONE.to_owned()
            } else {
                s.dominant_periods
                    .iter()
                    .map(|&t| num(t))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        }),
        row("Autocorrelation's first peak: lag (s), value", &|s| {
            s.autocorrelation_peak.map_or_else(
                || NONE.to_owned(),
                |[lag, r]| format!("{}, {}", num(lag), num(r)),
            )
        }),
    ];
    let probe = a.probe.as_deref().unwrap_or("no probe");
    let pressure = format!("Pressure at {probe} (Pa)");
    format!(
        "{}<p>Correlation of the long-term parts of pressure and kinetic energy: <b>{}</b></p>\n{}",
        table("stats", &["", &pressure, "Kinetic energy (J)"], &rows),
        opt(a.pressure_kinetic_correlation, 1.0),
        probes(a)
    )
}

/// The long-term evidence at every probe, where there is more than one: the verdict reads one.
fn probes(a: &Analysis) -> String {
    if a.probes.len() < 2 {
        return String::new();
    }
    let rows: Vec<Vec<String>> = a
        .probes
        .iter()
        .map(|p| {
            let chosen = a.probe.as_deref() == Some(p.name.as_str());
            vec![
                format!(
                    "{}{}",
                    escape(&p.name),
                    if chosen { " (the verdict's)" } else { "" }
                ),
                num(p.mean),
                pct(Some(p.long_term_share)),
                pct(Some(p.long_term_amplitude)),
                if p.long_term { "present" } else { "none" }.to_owned(),
            ]
        })
        .collect();
    format!(
        "<h3>Every probe</h3>\n{}",
        table(
            "stats",
            &[
                "Probe",
                "Mean (Pa)",
                "Long-term share",
                "Long-term amplitude",
                "Long-term fluctuation"
            ],
            &rows
        )
    )
}

fn raceway(a: &Analysis) -> String {
    let Some(r) = &a.raceway else {
        return "<div><h3>Raceway</h3><p>The series has no raceway columns.</p></div>\n".into();
    };
    let rows = [
        ("Depth (mm)", pm(r.depth_mean, r.depth_std, 1e3)),
        ("Height (mm)", pm(r.height_mean, r.height_std, 1e3)),
        (
            "Roof's long-term swing (mm)",
            num(1e3 * r.height.long_term_std),
        ),
        (
            "Its share of the height's variance",
            pct(Some(r.height.long_term_share)),
        ),
        (
            "Roof's strongest period (s)",
            r.height
                .dominant_periods
                .first()
                .map_or_else(|| NONE.to_owned(), |p| num(*p)),
        ),
        (
            "Roof's autocorrelation peak: lag (s), value",
            r.height.autocorrelation_peak.map_or_else(
                || NONE.to_owned(),
                |[lag, v]| format!("{}, {}", num(lag), num(v)),
            ),
        ),
        ("Roof falls", falls(&r.roof_falls)),
        ("Volume (cm³)", pm(r.volume_mean, r.volume_std, 1e6)),
        ("Open in", pct(Some(r.open_fraction))),
        (
            "Depth / Nomura, DEM diameter",
            opt(r.depth_over_nomura, 1.0),
        ),
        (
            "Depth / Nomura, drag diameter",
            opt(r.depth_over_nomura_drag, 1.0),
        ),
        (
            "Depth change, first third to last",
            a.depth_change
                .map_or_else(|| NONE.to_owned(), |c| format!("{:+.1}%", 100.0 * c)),
        ),
    ];
    format!("<div>\n<h3>Raceway</h3>\n{}</div>\n", pairs(&rows))
}

/// How many times the roof fell, and how often, for the raceway's table.
fn falls(r: &RoofFalls) -> String {
    match (r.count, r.mean_interval) {
        (0, _) => "none".to_owned(),
        (n, Some(p)) => format!("{n}, every {} s", num(p)),
        (n, None) => n.to_string(),
    }
}

/// Each fall of the roof, where there are any: when, from what height to what.
fn roof_falls(a: &Analysis) -> String {
    let Some(r) = a
        .raceway
        .as_ref()
        .map(|r| &r.roof_falls)
        .filter(|r| r.count > 0)
    else {
        return String::new();
    };
    let rows: Vec<Vec<String>> = (r.falls.iter())
        .map(|f| {
            vec![
                num(f.at),
                num(1e3 * f.from),
                num(1e3 * f.to),
                format!("{:.0}%", 100.0 * (f.from - f.to) / f.from),
            ]
        })
        .collect();
    format!(
        "<h2>Roof falls</h2>\n<p>Drops of the raceway's height by at least {:.0}% of its peak and \
         {} mm within {} s, after which it stays below the peak less half the larger of the two \
         for as long (<code>fall_fraction</code>, <code>fall_drop</code>, \
         <code>fall_within</code>): the cavity giving way, or a void pinching off its roof. Where the \
         burden does not descend (or by less than <code>min_travel</code>), the verdict reads \
         them as hang and slip.</p>\n{}{}",
        100.0 * r.fraction,
        num(1e3 * r.min_drop),
        num(r.within),
        r.across().map_or_else(String::new, |w| format!(
            "<p>Across a fall, before its peak against after its trough, one cutoff period \
             each: {}.</p>\n",
            escape(&w)
        )),
        table(
            "stats",
            &["Peak at (s)", "Peak (mm)", "Trough (mm)", "Drop"],
            &rows
        )
    )
}

/// The holds of a scheduled blast, where the run has them: each held blast's settled depth on
/// its leg, then the blasts held both ways.
fn schedule(a: &Analysis) -> String {
    let Some(h) = &a.hysteresis else {
        return String::new();
    };
    let holds: Vec<Vec<String>> = h
        .holds
        .iter()
        .map(|x| {
            vec![
                format!("{}–{}", num(x.from), num(x.to)),
                num(x.blast_volume),
                format!("{:?}", x.leg).to_lowercase(),
                pm(x.depth_mean, x.depth_std, 1e3),
                num(1e3 * x.depth_drift),
                num(1e3 * x.height_mean),
            ]
        })
        .collect();
    let pairs: Vec<Vec<String>> = h
        .pairs
        .iter()
        .map(|p| {
            vec![
                num(p.blast_volume),
                num(1e3 * p.depth_up),
                num(1e3 * p.depth_down),
                num(1e3 * p.down_minus_up),
            ]
        })
        .collect();
    format!(
        "<h2>Blast schedule</h2>\n<p>Each stretch of constant blast of at least {} s, with the \
         raceway over its last {:.0}%, and how fast its depth still moved there: a drift far \
         from zero is a hold too short for the cavity to settle.</p>\n{}{}",
        num(h.min_hold),
        100.0 * (1.0 - h.settle_fraction),
        table(
            "stats",
            &[
                "Held (s)",
                "Blast (Nm³/s)",
                "Leg",
                "Depth (mm)",
                "Drift (mm/s)",
                "Height (mm)"
            ],
            &holds
        ),
        table(
            "stats",
            &[
                "Blast (Nm³/s)",
                "Depth up (mm)",
                "Depth down (mm)",
                "Down − up (mm)"
            ],
            &pairs
        )
    )
}

fn burden(a: &Analysis) -> String {
    let Some(b) = &a.burden else {
        let Some(mean) = a.burden_mean_descent else {
            return "<div><h3>Burden</h3><p>The series has no burden descent.</p></div>\n".into();
        };
        let rows = [
            ("Mean descent (mm/s)", num(1e3 * mean)),
            (
                "Travel over the window (particle diameters)",
                a.burden_travel.map_or(NONE.to_owned(), num),
            ),
            ("Stoppages", "not judged".to_owned()),
        ];
        return format!(
            "<div>\n<h3>Burden</h3>\n{}<p>The burden does not descend on average, or its mean \
             descent carries it less than <code>min_travel</code> = {} particle diameters over \
             the window: no stoppages to count.</p></div>\n",
            pairs(&rows),
            num(a.thresholds.min_travel)
        );
    };
    let episodes = if b.episodes.is_empty() {
        NONE.to_owned()
    } else {
        let t0 = a.window[0];
        b.episodes
            .iter()
            .map(|e| format!("{}–{}", num(t0 + e[0]), num(t0 + e[1])))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let rows = [
        ("Mean descent (mm/s)", num(1e3 * b.mean_descent)),
        ("Stoppages", b.stoppages.to_string()),
        ("Stopped", pct(Some(b.stopped_fraction))),
        ("Stoppages at (s)", episodes),
        ("Stopped below (mm/s)", num(1e3 * b.threshold)),
        (
            "Shortest stoppage, smoothing (s)",
            format!("{}, {}", num(b.min_duration), num(b.smoothing)),
        ),
    ];
    format!("<div>\n<h3>Burden</h3>\n{}</div>\n", pairs(&rows))
}

fn energy(a: &Analysis) -> String {
    let run_window = a.run_efficiency_window.map_or_else(
        || NONE.to_owned(),
        |w| format!("{} – {}", num(w[0]), num(w[1])),
    );
    let rows = [
        (
            "Blast energy E_b over the window (J)",
            opt(a.energy.as_ref().map(|e| e.blast_energy), 1.0),
        ),
        (
            "Dissipated energy E_loss (J)",
            opt(a.energy.as_ref().map(|e| e.dissipated_energy), 1.0),
        ),
        ("Efficiency η over the window", opt(a.efficiency, 1.0)),
        ("Run's own η", opt(a.run_efficiency, 1.0)),
        ("Run's η window (s)", run_window),
    ];
    format!("<div>\n<h3>Energy</h3>\n{}</div>\n", pairs(&rows))
}

/// The thresholds by name, as `--threshold NAME=VALUE` takes them.
fn thresholds(th: &Thresholds) -> String {
    let values = serde_json::to_value(th).unwrap_or_default();
    let rows: Vec<Vec<String>> = Thresholds::NAMES
        .iter()
        .map(|&n| {
            let v = values.get(n).and_then(|v| v.as_f64());
            vec![format!("<code>{}</code>", escape(n)), opt(v, 1.0)]
        })
        .collect();
    table("stats", &["Threshold", "Value"], &rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyze::{analyze, Options};
    use crate::plots::draw_run;
    use crate::plots::tests::synthetic_run;

    #[test]
    fn the_report_is_self_contained_and_shows_the_verdict() {
        let dir = synthetic_run("report");
        let (a, t) = analyze(&dir, &Options::default()).unwrap();
        let figures = draw_run(&dir, &a, &t).unwrap();
        let path = dir.join("report.html");
        write_run(&path, &a, &figures).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<!doctype html>"));
        assert!(text.contains(&format!("<div class=\"word\">{}</div>", a.verdict)));
        for r in &a.reasons {
            assert!(text.contains(&escape(r)), "{r}");
        }
        // A run at one blast: the one caveat is its cavity's slow swing (1 Hz, a window of
        // 1.4 periods), which the window cannot tell from a trend.
        assert_eq!(a.caveats.len(), 1, "{:?}", a.caveats);
        assert!(a.caveats[0].contains("it shallows from a mean depth of 53.6 mm"));
        assert!(text.contains(&escape(&a.caveats[0])));
        let change = format!("<td>{:+.1}%</td>", 100.0 * a.depth_change.unwrap());
        assert!(
            change.starts_with("<td>-1") && text.contains(&change),
            "{change}"
        );
        // The scenario's name is escaped, never raw markup; the run directory's name follows it
        // where it differs, as a study's cases' names do.
        let dir_name = dir.file_name().unwrap().to_string_lossy();
        assert!(text.contains(&format!(
            "<h1>Raceway report: synthetic &lt;slot&gt; &amp; co, {dir_name}</h1>"
        )));
        assert!(!text.contains("<slot>"));
        for remote in [
            "src=\"http",
            "href=\"http",
            "src='http",
            "url(http",
            "@import",
        ] {
            assert!(!text.contains(remote), "{remote}");
        }
        assert_eq!(
            text.matches("src=\"data:image/png;base64,").count(),
            figures.len()
        );
        assert!(text.contains("href=\"pressure-kinetic.svg\""));
        assert!(text.contains("No particle pictures"));
        assert!(text.contains("<code>long_term_share</code>"));
    }

    /// Two taps of one run, one fluctuating long-term and one not: both are read, the caveat
    /// names both, and the report lists them. The verdict reads the first; `--probe` the other.
    #[test]
    fn every_probe_is_read_and_a_disagreement_is_a_caveat() {
        let dir = synthetic_run("report-probes");
        let series = dir.join("series.csv");
        let text = std::fs::read_to_string(&series).unwrap();
        let mut lines = text.lines();
        let mut csv = format!("{},pressure_calm\n", lines.next().unwrap());
        for (i, l) in lines.enumerate() {
            // Only a 45 Hz ripple, far above the cutoff (10.1 Hz for the 6 mm tuyere).
            let t = i as f64 * 1e-3;
            let calm = 1500.0 + 300.0 * (2.0 * std::f64::consts::PI * 45.0 * t).sin();
            csv.push_str(&format!("{l},{calm}\n"));
        }
        std::fs::write(&series, csv).unwrap();
        let (a, t) = analyze(&dir, &Options::default()).unwrap();
        let names: Vec<&str> = a.probes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["tap", "calm"]);
        let (tap, calm) = (&a.probes[0], &a.probes[1]);
        // The tap: 300 Pa at 2 Hz over 50 Pa at 45 Hz, share 300²/(300² + 50²) = 0.973,
        // amplitude 300/√2/1500 = 14.1% (the low-pass part keeps a little less: 13.9%).
        assert!(
            tap.long_term && (tap.long_term_share - 0.973).abs() < 0.02,
            "{tap:?}"
        );
        assert!((tap.long_term_amplitude - 0.141).abs() < 0.01, "{tap:?}");
        assert!(!calm.long_term && calm.long_term_share < 0.02, "{calm:?}");
        assert_eq!(a.verdict, crate::Verdict::Unstable);
        let caveat = a.caveats.iter().find(|c| c.contains("the probes disagree"));
        let caveat = caveat.unwrap_or_else(|| panic!("{:?}", a.caveats));
        assert!(
            caveat.contains("at tap (97%, 13.9%), none at calm (0%, 0.4%)"),
            "{caveat}"
        );
        assert!(caveat.contains("the verdict reads tap"), "{caveat}");
        let path = dir.join("report.html");
        write_run(&path, &a, &draw_run(&dir, &a, &t).unwrap()).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();
        assert!(html.contains("<h3>Every probe</h3>"));
        assert!(html.contains("tap (the verdict&#39;s)") || html.contains("tap (the verdict's)"));
        // Read at the calm tap, the pressure shows none, and the run is judged on the rest.
        let at_calm = Options {
            probe: Some("calm".into()),
            ..Options::default()
        };
        let (b, _) = analyze(&dir, &at_calm).unwrap();
        assert_eq!(b.probe.as_deref(), Some("calm"));
        assert!(b
            .reasons
            .iter()
            .any(|r| r.starts_with("no long-term fluctuation")));
    }

    /// A scheduled run's holds and the blasts held both ways are tabled, each value in its
    /// unit; a run at one blast has no such section.
    #[test]
    fn the_blast_schedule_is_tabled_hold_by_hold() {
        use crate::hysteresis::{Hold, Hysteresis, Leg, Pair};
        let dir = synthetic_run("report-schedule");
        let (mut a, _) = analyze(&dir, &Options::default()).unwrap();
        let path = dir.join("report.html");
        write_run(&path, &a, &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(!text.contains("Blast schedule"));
        let hold = |from, to, leg, depth, drift| Hold {
            blast_volume: 0.0106,
            from,
            to,
            leg,
            depth_mean: depth,
            depth_std: 0.0021,
            depth_drift: drift,
            height_mean: 0.0512,
            samples: 60,
        };
        a.hysteresis = Some(Hysteresis {
            holds: vec![
                hold(0.6, 1.2, Leg::Up, 0.0345, 0.0384),
                hold(2.4, 3.0, Leg::Down, 0.0536, -0.0019),
            ],
            pairs: vec![Pair {
                blast_volume: 0.0106,
                depth_up: 0.0345,
                depth_down: 0.0536,
                down_minus_up: 0.0191,
            }],
            min_hold: 0.3,
            settle_fraction: 0.5,
        });
        write_run(&path, &a, &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("<h2>Blast schedule</h2>"));
        assert!(text.contains("of at least 0.3 s, with the raceway over its last 50%"));
        assert!(text.contains(
            "<th>Held (s)</th><th>Blast (Nm³/s)</th><th>Leg</th><th>Depth (mm)</th>\
             <th>Drift (mm/s)</th><th>Height (mm)</th>"
        ));
        for row in [
            "<tr><td>0.6–1.2</td><td>0.0106</td><td>up</td><td>34.5 ± 2.1</td><td>38.4</td>\
             <td>51.2</td></tr>",
            "<tr><td>2.4–3</td><td>0.0106</td><td>down</td><td>53.6 ± 2.1</td><td>-1.9</td>\
             <td>51.2</td></tr>",
            "<tr><td>0.0106</td><td>34.5</td><td>53.6</td><td>19.1</td></tr>",
        ] {
            assert!(text.contains(row), "{row}");
        }
    }

    /// Without a probe, a raceway, a burden or a tuyere every value prints as a dash.
    #[test]
    fn missing_values_print_as_dashes() {
        let dir = synthetic_run("report-missing");
        let (mut a, _) = analyze(&dir, &Options::default()).unwrap();
        a.pressure = None;
        a.probe = None;
        a.raceway = None;
        a.burden = None;
        a.burden_mean_descent = None;
        a.burden_travel = None;
        a.tuyere = None;
        a.efficiency = None;
        a.energy = None;
        a.pressure_kinetic_correlation = None;
        let path = dir.join("report.html");
        write_run(&path, &a, &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("No tuyere"));
        assert!(text.contains("no raceway columns"));
        assert!(text.contains("no burden descent"));
        assert!(text.contains(&format!("<b>{NONE}</b>")));
        assert!(!text.contains("<img"));
    }
}
