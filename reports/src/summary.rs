//! The verdict, first: the report's opening section, read from the other
//! sections' results. Per engine, whether it agrees with the reference on
//! each cross-check (the conformance grades: the worst measure against its
//! tolerance, linked to its section); and every value the paper printed
//! that trilimb does not reproduce to the printed digits.

use crate::html::{self, esc};
use crate::{ReportError, Section};
use serde_json::{Map, Value, json};
use trilimb_backends::engines::REGISTRY;

/// The summary of `results` (the other sections', by key).
pub(crate) fn summary(results: &Map<String, Value>) -> Result<Section, ReportError> {
    let (engine_rows, engines) = engine_verdicts(results);
    let (paper_rows, differences, agreeing) = paper_differences(results);
    let mut h = html::para(
        "The verdict, before the details. Each engine at its defaults against the reference (reduced coordinates) on each cross-check scenario, graded by the conformance section's tolerances: the grade, and the measure closest to (or furthest past) its tolerance. Variants (other methods, time steps, integrators) are graded in that section.",
    );
    let mut headers = vec!["engine".to_string()];
    headers.extend(scenarios(results).into_iter().map(|s| s.to_string()));
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    h.push_str(&html::table(&headers, &engine_rows));
    h.push_str(&html::para(&format!(
        "The paper's printed values: {agreeing} reproduced to the printed digits, {} not. Those that differ, each with its section's explanation:",
        differences.len()
    )));
    h.push_str(&html::table(
        &["section", "quantity", "paper", "trilimb"],
        &paper_rows,
    ));
    Ok(Section {
        key: "summary",
        title: "Summary: what agrees, and what does not".into(),
        html: h,
        figures: vec![],
        results: json!({
            "engines": engines,
            "paper_differences": differences,
            "paper_agreeing": agreeing,
        }),
    })
}

/// The conformance section's scenarios, in its order.
fn scenarios(results: &Map<String, Value>) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for v in variants(results) {
        if let Some(s) = v["scenario"].as_str()
            && !out.contains(&s)
        {
            out.push(s);
        }
    }
    out
}

fn variants(results: &Map<String, Value>) -> &[Value] {
    results
        .get("conformance")
        .and_then(|c| c["variants"].as_array())
        .map_or(&[], Vec::as_slice)
}

/// One row per registered engine: its grade on each scenario at its
/// defaults (the variant named as the engine), with the worst measure;
/// the reference, and an engine this build or machine lacks, say so.
fn engine_verdicts(results: &Map<String, Value>) -> (Vec<Vec<String>>, Vec<Value>) {
    let scenarios = scenarios(results);
    let mut rows = Vec::new();
    let mut records = Vec::new();
    for (k, r) in REGISTRY.iter().enumerate() {
        let mut row = vec![esc(r.name)];
        if k == 0 {
            row.extend(scenarios.iter().map(|_| "the reference".to_string()));
            rows.push(row);
            continue;
        }
        if let Err(missing) = (r.build)() {
            row.extend(
                scenarios
                    .iter()
                    .map(|_| format!("not set up ({})", esc(missing.setup))),
            );
            rows.push(row);
            records.push(json!({"engine": r.name, "available": false}));
            continue;
        }
        let mut grades = Vec::new();
        for s in &scenarios {
            let found = variants(results)
                .iter()
                .find(|v| v["backend"] == r.name && v["scenario"] == *s);
            let Some(v) = found else {
                row.push("—".into());
                continue;
            };
            let overall = v["overall"].as_str().unwrap_or("");
            let worst = worst_measure(v);
            let text = match &worst {
                Some((measure, Some(value), tolerance)) => {
                    format!("{overall}: {measure} {value:.2e} (≤ {tolerance:e})")
                }
                Some((measure, None, _)) => format!("{overall}: {measure} not measured"),
                None => overall.to_string(),
            };
            row.push(format!(
                "<a href=\"#conformance\">{}</a>",
                html::grade_cell(overall, &text)
            ));
            grades.push(json!({
                "scenario": s,
                "grade": overall,
                "worst": worst.map(|(m, v, t)| json!({"measure": m, "value": v, "tolerance": t})),
            }));
        }
        rows.push(row);
        records.push(json!({"engine": r.name, "available": true, "grades": grades}));
    }
    (rows, records)
}

/// The measure of a graded variant that decides its grade: the worst
/// graded (fail, then warn, then pass), and among those the largest value
/// against its tolerance, a measure that could not be taken (a run that did
/// not finish: value `None`) only where no other is as bad;
/// `(measure, value, tolerance)`.
fn worst_measure(v: &Value) -> Option<(String, Option<f64>, f64)> {
    let rank = |g: &str| match g {
        "fail" => 2,
        "warn" => 1,
        _ => 0,
    };
    let grades = v["grades"].as_array()?;
    grades
        .iter()
        .filter_map(|g| {
            let value = g["value"].as_f64();
            let tolerance = g["tolerance"].as_f64()?;
            let ratio = match value {
                None => -1.0,
                Some(x) if tolerance > 0.0 => x / tolerance,
                Some(x) if x > 0.0 => f64::INFINITY,
                Some(_) => 0.0,
            };
            let grade = rank(g["grade"].as_str().unwrap_or(""));
            Some((
                (grade, ratio),
                g["measure"].as_str()?.to_string(),
                value,
                tolerance,
            ))
        })
        .max_by(|a, b| a.0.0.cmp(&b.0.0).then(a.0.1.total_cmp(&b.0.1)))
        .map(|(_, m, v, t)| (m, v, t))
}

/// Every printed value (a section's `published` rows) that trilimb does
/// not reproduce to the printed digits, linked to its section; and how many
/// it does.
fn paper_differences(results: &Map<String, Value>) -> (Vec<Vec<String>>, Vec<Value>, usize) {
    let (mut rows, mut records, mut agreeing) = (Vec::new(), Vec::new(), 0);
    for (key, section) in results {
        let Some(published) = section.get("published").and_then(Value::as_array) else {
            continue;
        };
        for p in published {
            if p["agrees_to_printed_digits"] == true {
                agreeing += 1;
                continue;
            }
            let quantity = p["quantity"].as_str().unwrap_or("");
            rows.push(vec![
                format!("<a href=\"#{0}\">{0}</a>", esc(key)),
                esc(quantity),
                p["paper"].as_f64().map_or("—".into(), |x| format!("{x}")),
                p["ours"].as_f64().map_or("—".into(), trimmed),
            ]);
            records.push(json!({"section": key, "quantity": quantity, "paper": p["paper"], "ours": p["ours"]}));
        }
    }
    (rows, records, agreeing)
}

/// `x` to 6 decimals, without trailing zeros (`1`, `0.172288`).
fn trimmed(x: f64) -> String {
    let s = format!("{x:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
