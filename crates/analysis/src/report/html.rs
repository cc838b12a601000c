//! The pieces that the run report and the study page share: escaping, number formatting, the
//! page frame with its style sheet, tables, verdict badges and inlined figures. Everything a
//! page needs is in the page itself (no network, no file beside it but the optional SVGs), so
//! that a report can be mailed or archived as one file.

use crate::error::AnalysisError;
use crate::plots::Figure;
use crate::verdict::Verdict;
use base64::engine::general_purpose::STANDARD;
use base64::Engine as _;
use std::fmt::Write as _;
use std::path::Path;

/// What a missing value prints as.
pub(crate) const NONE: &str = "—";

/// Escapes text for HTML content and double- or single-quoted attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Percent-encodes a relative URL path (keeping `/`), so that any directory name makes a
/// working link.
pub(crate) fn url_path(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(char::from(b));
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    out
}

/// A number to four significant digits in its shortest form: `1234`, `0.1235`, `1.235e-5`;
/// `n/a` for a value that is not finite.
pub(crate) fn num(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".to_owned();
    }
    let r: f64 = format!("{v:.3e}").parse().unwrap_or(v);
    if r == 0.0 {
        "0".to_owned()
    } else if (1e-3..1e6).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

/// `num` of `v` scaled by `factor`, or [`NONE`].
pub(crate) fn opt(v: Option<f64>, factor: f64) -> String {
    v.map_or_else(|| NONE.to_owned(), |v| num(factor * v))
}

/// A fraction as a percentage with one decimal, or [`NONE`].
pub(crate) fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| NONE.to_owned(), |v| format!("{:.1}%", 100.0 * v))
}

/// `mean ± std` scaled by `factor`.
pub(crate) fn pm(mean: f64, std: f64, factor: f64) -> String {
    format!("{} ± {}", num(factor * mean), num(factor * std))
}

/// The CSS class of a verdict, which colours it.
pub(crate) fn verdict_class(v: Verdict) -> &'static str {
    match v {
        Verdict::Stable => "stable",
        Verdict::Unstable => "unstable",
        Verdict::None => "none",
    }
}

/// A small coloured verdict label.
pub(crate) fn badge(v: Verdict) -> String {
    format!(
        "<span class=\"badge {}\">{}</span>",
        verdict_class(v),
        escape(&v.to_string())
    )
}

/// A table; `head` is text (no header row when empty), `rows` are HTML (escape text before).
/// It scrolls sideways rather than overflow the page when it is wider.
pub(crate) fn table(class: &str, head: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!("<div class=\"scroll\"><table class=\"{class}\">\n");
    if !head.is_empty() {
        out.push_str("<thead><tr>");
        for h in head {
            let _ = write!(out, "<th>{}</th>", breakable(&escape(h), '.'));
        }
        out.push_str("</tr></thead>\n");
    }
    out.push_str("<tbody>\n");
    for row in rows {
        out.push_str("<tr>");
        for cell in row {
            let _ = write!(out, "<td>{cell}</td>");
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table></div>\n");
    out
}

/// `html` with a line-break opportunity after every `at`, so that a dotted scenario key or a
/// case's name wraps in a narrow column; `<wbr>` adds no character to copied text.
pub(crate) fn breakable(html: &str, at: char) -> String {
    html.replace(at, &format!("{at}<wbr>"))
}

/// A two-column table of names (text) and values (HTML).
pub(crate) fn pairs(rows: &[(&str, String)]) -> String {
    let rows: Vec<Vec<String>> = rows
        .iter()
        .map(|(k, v)| vec![escape(k), v.clone()])
        .collect();
    table("pairs", &[], &rows)
}

/// A figure: its PNG inlined as base64, its caption, and a link to its SVG when that lies under
/// the page's directory `base`.
pub(crate) fn figure(f: &Figure, base: &Path) -> Result<String, AnalysisError> {
    let png = std::fs::read(&f.png).map_err(|e| AnalysisError::write(&f.png, e))?;
    let caption = escape(&f.caption);
    let svg = f
        .svg
        .strip_prefix(base)
        .ok()
        .and_then(|p| p.to_str())
        .map(|p| format!(" <a href=\"{}\">SVG</a>", escape(&url_path(p))))
        .unwrap_or_default();
    Ok(format!(
        "<figure id=\"{}\">\n<img src=\"data:image/png;base64,{}\" alt=\"{caption}\">\n\
         <figcaption>{caption}{svg}</figcaption>\n</figure>\n",
        escape(&f.name),
        STANDARD.encode(png)
    ))
}

/// The whole page: `title` (text) and `body` (HTML).
pub(crate) fn page(title: &str, body: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<main>\n{body}</main>\n\
         </body>\n</html>\n",
        escape(title)
    )
}

/// The style sheet: local fonts only, readable line lengths, quiet tables, verdict colours.
const STYLE: &str = r#"
:root { --ink: #1d2330; --muted: #5b6475; --rule: #d9dde5; --panel: #f5f7fa;
        --stable: #1e7b34; --unstable: #b3261e; --none: #6b7280; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #fff;
       font: 16px/1.5 system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; }
main { max-width: 1240px; margin: 0 auto; padding: 24px 32px 64px; }
h1 { font-size: 1.9rem; margin: 0 0 4px; }
h2 { font-size: 1.3rem; margin: 36px 0 12px; padding-bottom: 4px;
     border-bottom: 1px solid var(--rule); }
h3 { font-size: 1.05rem; margin: 8px 0 4px; }
p.meta { color: var(--muted); margin: 0 0 20px; }
code { font-family: "DejaVu Sans Mono", ui-monospace, monospace; font-size: 0.92em; }
.verdict { border-left: 8px solid var(--none); background: var(--panel);
           padding: 16px 24px; border-radius: 6px; }
.verdict .word { font-size: 2.6rem; font-weight: 700; letter-spacing: 0.04em;
                 text-transform: uppercase; color: var(--none); }
.verdict ul { margin: 8px 0 0; padding-left: 20px; }
.verdict p.caveat { margin: 10px 0 0; font-style: italic; color: var(--muted); }
.verdict.stable { border-color: var(--stable); }
.verdict.stable .word { color: var(--stable); }
.verdict.unstable { border-color: var(--unstable); }
.verdict.unstable .word { color: var(--unstable); }
.badge { display: inline-block; padding: 1px 10px; border-radius: 10px; color: #fff;
         font-weight: 600; font-size: 0.9em; background: var(--none); }
.badge.stable { background: var(--stable); }
.badge.unstable { background: var(--unstable); }
.grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(360px, 1fr));
        gap: 8px 32px; align-items: start; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: 8px 0 16px; font-variant-numeric: tabular-nums; }
th, td { padding: 5px 12px; border-bottom: 1px solid var(--rule); text-align: left;
         vertical-align: top; }
th { background: var(--panel); font-weight: 600; }
table.pairs td:first-child { color: var(--muted); }
table.pairs td:last-child { white-space: nowrap; }
table.cases td, table.stats td { white-space: nowrap; }
table.cases { font-size: 0.88em; }
table.cases th, table.cases td { padding: 5px 8px; }
table.cases td:first-child { white-space: normal; min-width: 9em; }
table.cases th:first-child, table.cases td:first-child { position: sticky; left: 0; z-index: 1; }
table.cases th:first-child { background: var(--panel); }
table.cases td:first-child { background: #fff; }
span.by { color: var(--muted); font-size: 0.9em; }
span.note { display: inline-block; white-space: normal; min-width: 240px; max-width: 420px;
            color: var(--muted); }
figure { margin: 24px 0; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--rule); }
figcaption { color: var(--muted); margin-top: 6px; max-width: 80ch; }
a { color: #1f5fbf; }
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_numbers_are_short() {
        assert_eq!(
            escape("<a href='x'>&\"</a>"),
            "&lt;a href=&#39;x&#39;&gt;&amp;&quot;&lt;/a&gt;"
        );
        assert_eq!(url_path("cases/d 0.008/ä#"), "cases/d%200.008/%C3%A4%23");
        assert_eq!(num(1234.5678), "1235");
        assert_eq!(num(0.123456), "0.1235");
        assert_eq!(num(1.23456e-5), "1.235e-5");
        assert_eq!(num(f64::NAN), "n/a");
        assert_eq!(num(-0.0), "0");
        assert_eq!(opt(None, 1.0), NONE);
        assert_eq!(opt(Some(0.05), 1e3), "50");
        assert_eq!(pct(Some(0.256)), "25.6%");
        assert_eq!(pm(0.05, 0.002, 1e3), "50 ± 2");
    }
}
