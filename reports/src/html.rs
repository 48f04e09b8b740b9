//! The report page: one self-contained HTML file with inline CSS, figures
//! linked as SVG (PNG beside them), tables and plain notes.

use crate::published;
use crate::{FigureFile, Options, Section};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Escapes text for HTML.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A figure with its caption and a link to the PNG.
pub(crate) fn figure(f: &FigureFile) -> String {
    format!(
        "<figure><a href=\"{n}.svg\"><img src=\"{n}.svg\" alt=\"{c}\" loading=\"lazy\"></a>\
         <figcaption>{c} <a href=\"{n}.png\">PNG</a></figcaption></figure>\n",
        n = esc(&f.name),
        c = esc(&f.caption)
    )
}

/// Tables with more rows than this are folded (`<details>`), below their
/// figures, so that a section reads figure first.
pub(crate) const FOLD_ROWS: usize = 20;

/// A table a section printed, kept to be written as CSV beside the page.
pub(crate) struct TableFile {
    /// The file's name (`precision-2.csv`).
    pub name: String,
    /// The column headers.
    pub headers: Vec<String>,
    /// The cells, as text (markup removed, entities decoded).
    pub rows: Vec<Vec<String>>,
}

thread_local! {
    /// The section being built (sections are built one at a time, on the
    /// report's thread), and the tables it has printed.
    static TABLES: std::cell::RefCell<(String, Vec<TableFile>)> =
        const { std::cell::RefCell::new((String::new(), Vec::new())) };
}

/// Starts collecting the tables of section `key`.
pub(crate) fn begin_tables(key: &str) {
    TABLES.with(|t| *t.borrow_mut() = (key.to_string(), Vec::new()));
}

/// The tables printed since [`begin_tables`].
pub(crate) fn take_tables() -> Vec<TableFile> {
    TABLES.with(|t| std::mem::take(&mut t.borrow_mut().1))
}

/// A table; cells are HTML (escape text first with [`esc`]). Each table is
/// also kept as a CSV file (`{section}-{k}.csv`, linked under it); one of
/// more than [`FOLD_ROWS`] rows is folded.
pub(crate) fn table(headers: &[&str], rows: &[Vec<String>]) -> String {
    let csv = TABLES.with(|t| {
        let mut t = t.borrow_mut();
        let name = format!("{}-{}.csv", t.0, t.1.len() + 1);
        t.1.push(TableFile {
            name: name.clone(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: rows
                .iter()
                .map(|r| r.iter().map(|c| plain(c)).collect())
                .collect(),
        });
        name
    });
    let mut s = String::from("<table><thead><tr>");
    for h in headers {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr></thead><tbody>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            if is_numeric(c) {
                let _ = write!(s, "<td class=\"num\">{c}</td>");
            } else {
                let _ = write!(s, "<td>{c}</td>");
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table>\n");
    let link = format!("<a href=\"{0}\">{0}</a>", esc(&csv));
    if rows.len() > FOLD_ROWS {
        format!(
            "<details><summary>The table: {} rows (also as {link})</summary>\n{s}</details>\n",
            rows.len()
        )
    } else {
        format!("{s}<p class=\"csv\">As CSV: {link}</p>\n")
    }
}

/// A cell's text: its markup removed and the entities [`esc`] writes
/// decoded.
fn plain(cell: &str) -> String {
    let mut out = String::with_capacity(cell.len());
    let mut in_tag = false;
    for ch in cell.chars() {
        match ch {
            '<' => in_tag = true,
            '>' if in_tag => in_tag = false,
            c if !in_tag => out.push(c),
            _ => {}
        }
    }
    out.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// `rows` under `headers` as CSV (RFC 4180: a field with a comma, a quote
/// or a line break quoted, its quotes doubled).
pub(crate) fn csv(headers: &[String], rows: &[Vec<String>]) -> String {
    let field = |f: &str| {
        if f.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", f.replace('"', "\"\""))
        } else {
            f.to_string()
        }
    };
    let line = |r: &[String]| r.iter().map(|f| field(f)).collect::<Vec<_>>().join(",");
    let mut s = line(headers);
    s.push_str("\r\n");
    for r in rows {
        s.push_str(&line(r));
        s.push_str("\r\n");
    }
    s
}

/// A cell of numbers (right-aligned): digits, signs, exponents, lists.
fn is_numeric(cell: &str) -> bool {
    !cell.is_empty()
        && cell.chars().any(|c| c.is_ascii_digit())
        && cell
            .chars()
            .all(|c| c.is_ascii_digit() || " .,-+e±i%/—".contains(c))
}

/// A table cell coloured by grade (`pass`, `warn`, `fail`) showing `text`.
pub(crate) fn grade_cell(grade: &str, text: &str) -> String {
    format!("<span class=\"g g-{}\">{}</span>", esc(grade), esc(text))
}

/// A paragraph of text (escaped).
pub(crate) fn para(text: &str) -> String {
    format!("<p>{}</p>\n", esc(text))
}

/// A highlighted note where our result differs from the paper's.
pub(crate) fn differs(text: &str) -> String {
    format!(
        "<p class=\"differs\"><strong>Differs from the paper:</strong> {}</p>\n",
        esc(text)
    )
}

/// One row of a "paper vs trilimb" table: the value the paper printed, ours,
/// and whether ours rounds to the printed value.
pub(crate) struct Published {
    pub quantity: String,
    /// The paper's value as printed.
    pub printed: String,
    pub ours: f64,
    /// Digits after the decimal point the paper printed.
    pub decimals: i32,
}

impl Published {
    pub(crate) fn new(quantity: impl Into<String>, printed: &str, ours: f64) -> Self {
        Self {
            quantity: quantity.into(),
            printed: printed.to_string(),
            ours,
            decimals: published::decimals(printed),
        }
    }

    /// The paper's value.
    pub(crate) fn paper(&self) -> f64 {
        published::value(&self.printed)
    }

    /// Ours rounds to the printed value (half a unit of its last digit).
    pub(crate) fn agrees(&self) -> bool {
        published::agrees(&self.printed, self.ours)
    }

    pub(crate) fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "quantity": self.quantity,
            "paper": self.paper(),
            "ours": crate::sig(self.ours),
            "agrees_to_printed_digits": self.agrees(),
        })
    }
}

/// The "paper vs trilimb" table, and a note for each value that differs.
pub(crate) fn published_table(rows: &[Published]) -> String {
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|p| {
            let shown = if p.decimals == 0 && p.ours.fract() == 0.0 {
                format!("{}", p.ours)
            } else {
                format!("{:.*}", (p.decimals + 3) as usize, p.ours)
            };
            vec![
                esc(&p.quantity),
                esc(&p.printed),
                shown,
                if p.agrees() {
                    "<span class=\"pass\">agrees</span>".into()
                } else {
                    format!(
                        "<span class=\"fail\">differs by {}</span>",
                        signed(p.ours - p.paper())
                    )
                },
            ]
        })
        .collect();
    table(
        &["quantity", "paper", "trilimb", "to the printed digits"],
        &body,
    )
}

/// A difference with its sign, in 3 significant digits.
fn signed(d: f64) -> String {
    if d.abs() >= 0.01 {
        format!("{d:+.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{d:+.2e}")
    }
}

/// A backend variant for people: `rapier-impulse@dt=0.0166…` as
/// `rapier-impulse, dt = 1/60 s`.
pub(crate) fn variant_name(spec: &str) -> String {
    let Some((name, settings)) = spec.split_once('@') else {
        return spec.to_string();
    };
    let shown: Vec<String> = settings
        .split(',')
        .map(|kv| match kv.split_once('=') {
            Some(("dt", v)) => match v.parse::<f64>() {
                Ok(dt) if dt > 0.0 && ((1.0 / dt) - (1.0 / dt).round()).abs() < 1e-6 => {
                    format!("dt = 1/{} s", (1.0 / dt).round())
                }
                _ => format!("dt = {v} s"),
            },
            Some((k, v)) => format!("{k} = {v}"),
            None => kv.to_string(),
        })
        .collect();
    format!("{name}, {}", shown.join(", "))
}

/// `[re, im]` as `re ± im i`.
pub(crate) fn complex(re: f64, im: f64) -> String {
    if im.abs() < 1e-12 {
        format!("{re:.5}")
    } else {
        format!("{re:.5} ± {:.5}i", im.abs())
    }
}

/// A float in a table cell, or a dash.
pub(crate) fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "—".to_string(), f)
}

const CSS: &str = "
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:0 auto;padding:0 24px 48px;color:#222;line-height:1.5}
h1{margin-top:28px;font-size:1.8em}h2{margin-top:2.2em;border-bottom:1px solid #ddd;padding-bottom:4px}h3{margin-top:1.4em}
nav{background:#f6f8fa;border:1px solid #e1e4e8;border-radius:6px;padding:8px 14px;margin:16px 0}
p.csv{font-size:.85em;color:#555;margin-top:-.4em}details{margin:.6em 0}details>summary{cursor:pointer;color:#0366d6}
nav a{margin-right:14px;white-space:nowrap}
figure{margin:18px 0}figure img{width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.92em;color:#555;margin-top:4px}
table{border-collapse:collapse;margin:12px 0;font-size:.9em}
th,td{border:1px solid #ddd;padding:4px 9px;text-align:left;font-variant-numeric:tabular-nums}
th{background:#f6f8fa}td.num{text-align:right}
.g{display:inline-block;min-width:5.5em;padding:1px 6px;border-radius:3px;text-align:center}
.g-pass{background:#dafbe1;color:#116329}.g-warn{background:#fff1c5;color:#7d4e00}.g-fail{background:#ffdcd7;color:#a40e26;font-weight:600}
.pass{color:#1a7f37;font-weight:600}.fail{color:#cf222e;font-weight:600}.warn{color:#9a6700;font-weight:600}
p.differs{background:#fff8e1;border-left:4px solid #e0a800;padding:6px 10px}
footer{margin-top:3em;font-size:.85em;color:#666;border-top:1px solid #ddd;padding-top:8px}
code{background:#f6f8fa;padding:1px 4px;border-radius:3px}
";

/// The whole page.
pub(crate) fn page(
    sections: &[Section],
    options: &Options,
    timings: &BTreeMap<String, f64>,
) -> String {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    s.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    s.push_str("<title>trilimb report</title>\n<style>");
    s.push_str(CSS);
    s.push_str("</style></head><body>\n");
    s.push_str("<h1>trilimb: the muscle-driven limb of Heitmann, Ferns &amp; Breakspear (2012), reproduced and cross-checked</h1>\n");
    s.push_str(&para(
        "Each section regenerates one of the paper's figures, or compares the backends on one measure, \
         from the built-in scenarios. Where the paper printed a value, it stands beside ours; where they \
         differ, a note says so. Every number on this page is in results.json.",
    ));
    if options.quick {
        s.push_str(&differs(
            "this is a --quick report (fewer runs, shorter durations); numbers differ from the full report.",
        ));
    }
    s.push_str("<nav>");
    for sec in sections {
        let _ = writeln!(s, "<a href=\"#{}\">{}</a>", sec.key, esc(&sec.title));
    }
    s.push_str("</nav>\n");
    for sec in sections {
        let _ = writeln!(
            s,
            "<section id=\"{}\"><h2>{}</h2>",
            sec.key,
            esc(&sec.title)
        );
        s.push_str(&sec.html);
        s.push_str("</section>\n");
    }
    let total = timings.get("total").copied().unwrap_or(0.0);
    let st = &options.stamp;
    let text = |v: &serde_json::Value| v.as_str().unwrap_or("unknown").to_string();
    let crates: Vec<String> = st["crates"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| {
                    let versions: Vec<String> = v
                        .as_array()
                        .map(|a| a.iter().map(text).collect())
                        .unwrap_or_default();
                    format!("{k} {}", versions.join("/"))
                })
                .collect()
        })
        .unwrap_or_default();
    let scenarios: Vec<String> = st["scenarios"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|x| format!("{} {}", text(&x["name"]), text(&x["content_hash"])))
                .collect()
        })
        .unwrap_or_default();
    let _ = write!(
        s,
        "<footer>trilimb {} · commit <code>{}</code>{} · {} · generated by <code>trilimb report{}</code> in {:.1} s · \
         numbers in <a href=\"results.json\">results.json</a> (its <code>meta.stamp</code> has everything needed to rerun a figure), wall times in \
         <a href=\"timings.json\">timings.json</a><br>scenarios (FNV-1a content hash): {}</footer>\n</body></html>\n",
        env!("CARGO_PKG_VERSION"),
        esc(&text(&st["commit"])),
        if st["dirty"] == serde_json::Value::Bool(true) {
            " (with uncommitted changes)"
        } else {
            ""
        },
        esc(&crates.join(", ")),
        if options.quick { " --quick" } else { "" },
        total,
        esc(&scenarios.join(", "))
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_printed_value_agrees_when_ours_rounds_to_it() {
        assert!(Published::new("x", "0.171", 0.1714).agrees());
        assert!(!Published::new("x", "0.171", 0.17229).agrees());
        assert!(Published::new("x", "76", 75.67).agrees());
        assert!(Published::new("x", "1", 0.968).agrees());
        assert!(!Published::new("x", "-0.1314", -0.13147).agrees());
    }

    #[test]
    fn variants_read_as_settings() {
        assert_eq!(
            variant_name("rapier-impulse@dt=0.016666666666666666"),
            "rapier-impulse, dt = 1/60 s"
        );
        assert_eq!(
            variant_name("newton-euler@ks=0,kd=0"),
            "newton-euler, ks = 0, kd = 0"
        );
        assert_eq!(variant_name("reduced"), "reduced");
        assert!(is_numeric("1.5e-3") && is_numeric("0.121/0.000, 0.5") && !is_numeric("medium"));
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
