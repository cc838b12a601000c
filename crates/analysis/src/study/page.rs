//! `sweep.html`: the study's page, self-contained like a run's report: the table of cases, each
//! linked to its own report, and the study's figures inlined.

use super::replicates::{self, Group, Spread};
use super::{Axis, Case};
use crate::analyze::write_atomic;
use crate::error::AnalysisError;
use crate::plots::Figure;
use crate::report::html::{self, badge, breakable, escape, opt, pct, table, url_path, NONE};
use crate::study::CaseResult;
use crate::verdict::Verdict;
use std::fmt::Write as _;
use std::path::Path;

/// Writes the study's page to `path`; the cases' reports are linked as
/// `cases/<name>/report.html` relative to it.
pub fn write_html(
    path: &Path,
    title: &str,
    axes: &[Axis],
    cases: &[Case],
    figures: &[Figure],
) -> Result<(), AnalysisError> {
    let keys: Vec<String> = axes
        .iter()
        .map(|a| format!("<code>{}</code>", escape(&a.key)))
        .collect();
    let mut body = format!(
        "<h1>{}</h1>\n<p class=\"meta\">{} cases over {}: {}</p>\n",
        escape(title),
        cases.len(),
        if keys.is_empty() {
            "no axis".to_owned()
        } else {
            keys.join(" × ")
        },
        counts(cases)
    );
    let _ = write!(body, "<h2>Cases</h2>\n{}", case_table(axes, cases));
    body.push_str(&replicate_section(axes, cases));
    if !figures.is_empty() {
        body.push_str("<h2>Figures</h2>\n");
    }
    let base = path.parent().unwrap_or(Path::new(""));
    for f in figures {
        body.push_str(&html::figure(f, base)?);
    }
    write_atomic(path, html::page(title, &body).as_bytes())
}

/// The verdict's badge, and under an unstable one what made it so.
fn verdict_cell(r: &CaseResult) -> String {
    let by: Vec<&str> = r.unstable_by.iter().map(|c| c.words()).collect();
    if by.is_empty() {
        return badge(r.verdict);
    }
    format!(
        "{}<br><span class=\"by\">{}</span>",
        badge(r.verdict),
        escape(&by.join(" + "))
    )
}

/// How many cases have each verdict, and how many have none yet.
fn counts(cases: &[Case]) -> String {
    let mut parts: Vec<String> = [Verdict::Stable, Verdict::Unstable, Verdict::None]
        .iter()
        .map(|&v| {
            let n = cases
                .iter()
                .filter(|c| c.result.as_ref().is_some_and(|r| r.verdict == v))
                .count();
            format!("{n} {}", badge(v))
        })
        .collect();
    let without = cases.iter().filter(|c| c.result.is_none()).count();
    if without > 0 {
        parts.push(format!("{without} without a result"));
    }
    parts.join(" · ")
}

fn case_table(axes: &[Axis], cases: &[Case]) -> String {
    let mut head: Vec<&str> = vec!["Case"];
    head.extend(axes.iter().map(|a| a.key.as_str()));
    head.extend([
        "Status",
        "Verdict",
        "Long-term share",
        "P–KE correlation",
        "Efficiency η",
        "Blast energy (J)",
        "Blast power (W)",
        "Depth (mm)",
        "Depth change",
        "Stoppages",
        "Stopped",
        "Roof's long-term swing (mm)",
        "Roof falls",
        "Note",
    ]);
    let rows: Vec<Vec<String>> = cases.iter().map(|c| row(axes, c)).collect();
    table("cases", &head, &rows)
}

fn row(axes: &[Axis], c: &Case) -> Vec<String> {
    let name = breakable(&escape(&c.name), '_');
    let link = if c.result.is_some() {
        let href = url_path(&format!("cases/{}/report.html", c.name));
        format!("<a href=\"{}\">{name}</a>", escape(&href))
    } else {
        name
    };
    let mut cells = vec![link];
    cells.extend((0..axes.len()).map(|i| {
        c.values
            .get(i)
            .map_or_else(|| NONE.to_owned(), |v| escape(v))
    }));
    let r = c.result.as_ref();
    cells.extend([
        escape(&c.status),
        r.map_or_else(|| NONE.to_owned(), verdict_cell),
        pct(r.and_then(|r| r.long_term_share)),
        opt(r.and_then(|r| r.pressure_kinetic_correlation), 1.0),
        opt(r.and_then(|r| r.efficiency), 1.0),
        opt(r.and_then(|r| r.blast_energy), 1.0),
        opt(r.and_then(|r| r.blast_power), 1.0),
        opt(r.and_then(|r| r.depth_mean), 1e3),
        r.and_then(|r| r.depth_change)
            .map_or_else(|| NONE.to_owned(), |c| format!("{:+.1}%", 100.0 * c)),
        r.and_then(|r| r.stoppages)
            .map_or_else(|| NONE.to_owned(), |n| n.to_string()),
        pct(r.and_then(|r| r.stopped_fraction)),
        opt(r.and_then(|r| r.height_long_term_std), 1e3),
        r.and_then(|r| r.roof_falls)
            .map_or_else(|| NONE.to_owned(), |n| n.to_string()),
    ]);
    let note = c.error.as_deref().map_or_else(String::new, |e| {
        format!("<span class=\"note\">{}</span>", escape(e))
    });
    cells.push(note);
    cells
}

/// Where an axis is the seed: the cases of each combination of the other axes taken together,
/// how many runs had each verdict and how far their numbers spread.
fn replicate_section(axes: &[Axis], cases: &[Case]) -> String {
    let (Some(others), Some(groups)) = (
        replicates::other_axes(axes),
        replicates::groups(axes, cases),
    ) else {
        return String::new();
    };
    let mut head: Vec<&str> = others.iter().map(|a| a.key.as_str()).collect();
    head.extend([
        "Runs",
        "Verdicts",
        "Long-term share: mean ± std (range)",
        "Efficiency η: mean ± std",
        "Depth (mm): mean ± std",
    ]);
    let rows: Vec<Vec<String>> = groups
        .iter()
        .map(|g| {
            let mut cells: Vec<String> = g.values.iter().map(|v| escape(v)).collect();
            cells.extend([
                match g.missing {
                    0 => g.runs.to_string(),
                    m => format!("{} ({m} without a result)", g.runs),
                },
                verdict_counts(g),
                share(g.long_term_share),
                scaled(g.efficiency, 1.0),
                scaled(g.depth_mean, 1e3),
            ]);
            cells
        })
        .collect();
    format!(
        "<h2>Replicates</h2>\n<p>The cases of each combination of the other axes, one per value of \
         <code>{}</code>: each run starts from a bed filled another way, so they are realizations of \
         one set-up. The standard deviation is the sample's (n − 1); the standard error of the mean \
         is it over √n.</p>\n{}",
        replicates::SEED_KEY,
        table("replicates", &head, &rows)
    )
}

/// The long-term share's mean ± std and range in percent, or its one value.
fn share(s: Option<Spread>) -> String {
    let pct = |v: f64| format!("{:.1}%", 100.0 * v);
    s.map_or_else(
        || NONE.to_owned(),
        |s| match s.std {
            Some(std) => format!(
                "{} ± {} ({:.1}–{:.1}%)",
                pct(s.mean),
                pct(std),
                100.0 * s.min,
                100.0 * s.max
            ),
            None => pct(s.mean),
        },
    )
}

/// A spread's mean ± std scaled by `factor` ([`mean_pm`]), or its one value.
fn scaled(s: Option<Spread>, factor: f64) -> String {
    s.map_or_else(
        || NONE.to_owned(),
        |s| match s.std {
            Some(std) => mean_pm(factor * s.mean, factor * std),
            None => html::num(factor * s.mean),
        },
    )
}

/// `mean ± std` in one notation, to the std's second significant figure: `0.01050 ± 0.00013`,
/// or with a common power of ten where the mean is under 1e-3 or from 1e6 (`(3.60 ± 0.12)e-8`).
fn mean_pm(mean: f64, std: f64) -> String {
    if !(std.is_finite() && std > 0.0 && mean.is_finite()) {
        return html::num(mean);
    }
    let decimals = |s: f64| (1 - s.log10().floor() as i32).clamp(0, 12) as usize;
    let e = if mean == 0.0 { std } else { mean.abs() }.log10().floor() as i32;
    if (-3..6).contains(&e) {
        let d = decimals(std);
        format!("{mean:.d$} ± {std:.d$}")
    } else {
        let p = 10f64.powi(e);
        let (m, s) = (mean / p, std / p);
        let d = decimals(s);
        format!("({m:.d$} ± {s:.d$})e{e}")
    }
}

/// "2 stable · 1 unstable", leaving out the verdicts no run had.
fn verdict_counts(g: &Group) -> String {
    let parts: Vec<String> = [
        (g.stable, Verdict::Stable),
        (g.unstable, Verdict::Unstable),
        (g.none, Verdict::None),
    ]
    .iter()
    .filter(|(n, _)| *n > 0)
    .map(|&(n, v)| format!("{n} {}", badge(v)))
    .collect();
    if parts.is_empty() {
        NONE.to_owned()
    } else {
        parts.join(" · ")
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::sample;
    use super::*;

    /// By hand: std 1.2755e-4 has its second significant figure at 1e-5, five decimals; std
    /// 0.874 at 1e-2, two; a mean of 3.6e-8 takes the power e-8, its std 0.12 of it.
    #[test]
    fn a_mean_and_its_spread_share_one_notation() {
        assert_eq!(
            mean_pm(0.010500783550788477, 1.2755e-4),
            "0.01050 ± 0.00013"
        );
        assert_eq!(mean_pm(74.77112626313337, 0.8743), "74.77 ± 0.87");
        assert_eq!(mean_pm(3.6e-8, 1.2e-9), "(3.60 ± 0.12)e-8");
        assert_eq!(mean_pm(1250.0, 30.0), "1250 ± 30");
        assert_eq!(mean_pm(0.5, 0.0), "0.5");
    }

    #[test]
    fn the_page_links_cases_and_inlines_figures() {
        let (axes, cases) = sample();
        let dir = crate::plots::tests::scratch("sweep-page");
        let figures = super::super::draw(&dir, &axes, &cases).unwrap();
        let path = dir.join("sweep.html");
        write_html(&path, "Sweep <tuyere>", &axes, &cases, &figures).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("<h1>Sweep &lt;tuyere&gt;</h1>"));
        assert!(text.contains("href=\"cases/d0.008-v10/report.html\""));
        assert!(text.contains(
            "<span class=\"badge unstable\">unstable</span><br><span class=\"by\">stoppages</span>"
        ));
        assert!(text.contains("no such file &amp; more"));
        assert!(text.contains("<th>Depth change</th>") && text.contains("<td>+2.0%</td>"));
        // Long keys wrap at their dots, in the markup only.
        assert!(text.contains("<th>gas.<wbr>inlet.<wbr>0.<wbr>diameter</th>"));
        assert_eq!(breakable("d0.008_v10", '_'), "d0.008_<wbr>v10");
        assert_eq!(
            text.matches("src=\"data:image/png;base64,").count(),
            figures.len()
        );
        assert!(!text.contains("src=\"http") && !text.contains("href=\"http"));
        assert!(!text.contains("Replicates"), "no seed axis, no replicates");
    }

    /// The sample's second axis renamed to the seed: each diameter's three cases are one
    /// group. At 0.008 the shares are none, 0.3 and 0.6 (mean 45.0%, std 0.15·√2 = 21.2%).
    #[test]
    fn a_seed_axis_adds_the_replicates_table() {
        let (mut axes, cases) = sample();
        axes[1].key = replicates::SEED_KEY.into();
        let dir = crate::plots::tests::scratch("sweep-page-replicates");
        let path = dir.join("sweep.html");
        write_html(&path, "Seeds", &axes, &cases, &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("<h2>Replicates</h2>"));
        assert!(
            text.contains("<td>45.0% ± 21.2% (30.0–60.0%)</td>"),
            "{text}"
        );
        let label = |v: &str| format!("<span class=\"badge {v}\">{v}</span>");
        let all = format!(
            "1 {} · 1 {} · 1 {}",
            label("stable"),
            label("unstable"),
            label("none")
        );
        assert!(
            text.contains(&format!("<td>3</td><td>{all}</td>")),
            "{text}"
        );
        // At 0.012 one case failed, and one share (the other run has none): no spread to give.
        let two = format!("1 {} · 1 {}", label("stable"), label("none"));
        let row =
            format!("<td>0.012</td><td>2 (1 without a result)</td><td>{two}</td><td>30.0%</td>");
        assert!(text.contains(&row), "{text}");
    }
}
