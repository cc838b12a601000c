//! `sweep.html`: the study's page, self-contained like a run's report: the table of cases, each
//! linked to its own report, and the study's figures inlined.

use super::{Axis, Case};
use crate::analyze::write_atomic;
use crate::error::AnalysisError;
use crate::plots::Figure;
use crate::report::html::{self, badge, breakable, escape, opt, pct, table, url_path, NONE};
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
    if !figures.is_empty() {
        body.push_str("<h2>Figures</h2>\n");
    }
    let base = path.parent().unwrap_or(Path::new(""));
    for f in figures {
        body.push_str(&html::figure(f, base)?);
    }
    write_atomic(path, html::page(title, &body).as_bytes())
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
        r.map_or_else(|| NONE.to_owned(), |r| badge(r.verdict)),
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
    ]);
    let note = c.error.as_deref().map_or_else(String::new, |e| {
        format!("<span class=\"note\">{}</span>", escape(e))
    });
    cells.push(note);
    cells
}

#[cfg(test)]
mod tests {
    use super::super::tests::sample;
    use super::*;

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
        assert!(text.contains("<span class=\"badge unstable\">unstable</span>"));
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
    }
}
