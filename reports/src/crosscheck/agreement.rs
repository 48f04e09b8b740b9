//! Agreement: Exp 1's joint angles on every backend against the reference,
//! and the fixed-step engines' time-step study.

use super::*;

/// Agreement: Exp 1's joint angles on every backend minus the reference's.
pub(crate) fn agreement(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp1_cmp;
    let floor = 1e-12;
    let mut panels = deviation_panels(c, floor);
    let study = dt_study(c, floor);
    panels.push(LinePanel {
        title: "fixed-step engines, Exp 1 medium: max deviation vs dt".into(),
        labels: ("time step dt (s)", "max deviation (°)"),
        series: study.clone(),
        levels: vec![],
        levels_match_series: false,
        markers: true,
        axes: (Axis::Log10, Axis::Log10),
        legend_at: SeriesLabelPosition::LowerRight,
    });
    let f = FigureFile::new(
        "agreement",
        "Agreement on Exp 1: the largest joint-angle difference from the reduced-coordinate reference over time, per condition (log scale; 1e-12 where identical), and each fixed-step engine's deviation against its time step (first order: halving dt halves it).",
    );
    save(ctx.dir, &f.name, (1400, 940), &LinePanels(panels))?;
    let mut rows = Vec::new();
    let mut table_json = Vec::new();
    for (name, rs) in &c.variants {
        for r in rs {
            rows.push(vec![
                esc(&html::variant_name(name)),
                esc(&r.condition),
                format!("{:.2e}", r.max_dev.to_degrees()),
                format!("{:.2e}", r.final_dev.to_degrees()),
                format!("{:.3}", r.same_as_reference),
            ]);
            table_json.push(json!({
                "backend": name,
                "condition": r.condition,
                "max_dev_deg": sig(r.max_dev.to_degrees()),
                "final_dev_deg": sig(r.final_dev.to_degrees()),
                "same_as_reference": r.same_as_reference,
            }));
        }
    }
    let mut h = html::para(&summary(c, &study));
    h.push_str(&html::figure(&f));
    h.push_str(&html::table(
        &[
            "backend",
            "condition",
            "max dev (°)",
            "final dev (°)",
            "same posture",
        ],
        &rows,
    ));
    Ok(Section {
        key: "agreement",
        title: "Agreement: every backend against the reference".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "scenario": "exp1",
            "reference": c.reference,
            "variants": table_json,
            "dt_study_medium": study.iter().map(|(n, pts)| json!({
                "backend": n,
                "order": slope(pts).map(sig),
                "dt_s": pts.iter().map(|p| sig(10f64.powf(p.0))).collect::<Vec<_>>(),
                "max_dev_deg": pts.iter().map(|p| sig(10f64.powf(p.1))).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        }),
    })
}

/// One panel per condition: each engine's largest joint-angle difference
/// from the reference over time (log10 of degrees, `floor` where equal).
fn deviation_panels(c: &Comparison, floor: f64) -> Vec<LinePanel> {
    c.reference_results()
        .iter()
        .map(|r| {
            let series = engine_names()[1..]
                .iter()
                .filter_map(|b| {
                    let mine = condition(c.results_of(b)?, &r.condition)?;
                    let dev = deviation(&mine.example, &r.example);
                    Some((
                        b.to_string(),
                        dev.iter()
                            .map(|&(t, d)| (t, log10_floor(d, floor)))
                            .collect(),
                    ))
                })
                .collect();
            LinePanel {
                title: format!("Exp 1 {}: |θ − θ_reduced|", r.condition),
                labels: ("time (s)", "max over joints (°)"),
                series,
                levels: vec![],
                levels_match_series: false,
                markers: false,
                axes: (Axis::Linear, Axis::Log10),
                legend_at: SeriesLabelPosition::LowerRight,
            }
        })
        .collect()
}

/// The fixed-step engines' time-step study (the scenario's `@dt=`
/// variants): per engine, `(log10 dt, log10 max deviation °)` on the
/// medium condition, by dt.
fn dt_study(c: &Comparison, floor: f64) -> Vec<(String, Vec<(f64, f64)>)> {
    let default_dt = trilimb_backends::FixedStepSettings::default().dt;
    let studied = engines_with(|caps| caps.stepping == trilimb_backends::Stepping::FixedStep)
        .into_iter()
        .filter(|e| {
            let prefix = format!("{e}@");
            c.variants.iter().any(|(n, _)| {
                n.strip_prefix(&prefix)
                    .and_then(|_| n.parse::<Variant>().ok()?.dt())
                    .is_some()
            })
        });
    let mut study = Vec::new();
    for family in studied {
        let mut pts: Vec<(f64, f64)> = c
            .variants
            .iter()
            .filter(|(n, _)| n == family || n.starts_with(&format!("{family}@")))
            .filter_map(|(n, rs)| {
                let dt = if n == family {
                    default_dt
                } else {
                    n.parse::<Variant>().ok()?.dt()?
                };
                let r = condition(rs, "medium")?;
                Some((dt.log10(), log10_floor(r.max_dev.to_degrees(), floor)))
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        study.push((family.to_string(), pts));
    }
    study
}

/// The section's opening paragraph: each engine's worst differences, and
/// the time-step study's orders.
fn summary(c: &Comparison, study: &[(String, Vec<(f64, f64)>)]) -> String {
    let worst = |b: &str, f: fn(&ConditionResult) -> f64| {
        c.results_of(b)
            .map(|rs| rs.iter().map(f).fold(0.0, f64::max).to_degrees())
    };
    let mut summary = String::from(
        "The same scenario on every backend, each measured against reduced coordinates (the reference: exact joints, adaptive Dormand–Prince at rtol 1e-6). Largest joint-angle difference over time and in the final posture, over all conditions:",
    );
    for b in &engine_names()[1..] {
        if let (Some(m), Some(fin)) = (worst(b, |r| r.max_dev), worst(b, |r| r.final_dev)) {
            summary.push_str(&format!(" {b} {m:.2e}° and {fin:.2e}°;"));
        }
    }
    summary.pop();
    summary.push('.');
    for (n, pts) in study {
        if let Some(p) = slope(pts) {
            summary.push_str(&format!(
                " {n}'s deviation scales as dt^{p:.2} over the time-step study (1 for a first-order method)."
            ));
        }
    }
    summary
}
