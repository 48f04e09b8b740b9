//! Conformance: every variant graded against the tolerance bands.

use super::*;

/// Conformance: every backend variant graded on every measure against the
/// default tolerance bands, per scenario.
pub(crate) fn conformance(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    use trilimb_analysis::conformance::{Measure, Tolerances, grade, worst};
    let tol = Tolerances::default();
    let mut headers = vec!["scenario", "backend"];
    headers.extend(Measure::ALL.iter().map(|m| m.label()));
    headers.push("overall");
    let mut rows = Vec::new();
    let mut out = Vec::new();
    for (label, c) in [
        ("exp1", &runs.exp1_cmp),
        ("exp2", &runs.exp2_cmp),
        ("drift", &runs.drift_cmp),
    ] {
        let grades = grade(c, &tol);
        let mut names: Vec<&str> = Vec::new();
        for g in &grades {
            if !names.contains(&g.backend.as_str()) {
                names.push(&g.backend);
            }
        }
        for name in names {
            let mine: Vec<_> = grades
                .iter()
                .filter(|g| g.backend == name)
                .cloned()
                .collect();
            let mut row = vec![esc(label), esc(&html::variant_name(name))];
            for m in Measure::ALL {
                let of: Vec<_> = mine.iter().filter(|g| g.measure == m).cloned().collect();
                row.push(
                    match of
                        .iter()
                        .max_by(|a, b| a.grade.cmp(&b.grade).then(a.value.total_cmp(&b.value)))
                    {
                        None => "—".into(),
                        Some(g) => html::grade_cell(g.grade.as_str(), &format!("{:.2e}", g.value)),
                    },
                );
            }
            let w = worst(&mine);
            row.push(html::grade_cell(w.as_str(), w.as_str()));
            rows.push(row);
            out.push(json!({
                "scenario": label,
                "backend": name,
                "overall": w,
                "grades": mine.iter().map(|g| json!({
                    "condition": g.condition,
                    "measure": g.measure,
                    "value": sig(g.value),
                    "tolerance": g.tolerance,
                    "grade": g.grade,
                })).collect::<Vec<_>>(),
            }));
        }
    }
    let mut h = html::para(&format!(
        "Each backend variant against the reduced-coordinate reference, graded per measure: pass within the tolerance, warn within {}×, fail beyond (the worst condition shown, its value in the cell). Default tolerances: max dev {}°, final dev {}°, other posture {}, decay rate {} relative, max gap {} m, passive energy {} relative, unfinished {}. `trilimb compare … --check` exits 3 on any fail; `--tolerances FILE` sets the bands.",
        tol.warn_factor,
        tol.max_dev_deg,
        tol.final_dev_deg,
        tol.other_posture,
        tol.decay_rate_rel,
        tol.max_gap_m,
        tol.energy_rel,
        tol.unfinished
    ));
    h.push_str(&html::table(&headers, &rows));
    Ok(Section {
        key: "conformance",
        title: "Conformance grades".into(),
        html: h,
        figures: vec![],
        results: json!({"tolerances": tol, "variants": out}),
    })
}
