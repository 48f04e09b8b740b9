//! Fig 7: Exp 2's initial and final postures.

use super::*;
use crate::crosscheck::Runs;
use crate::html::{self, Published};
use crate::plot::{colour, save};
use crate::{Context, FigureFile, ReportError, Section, degs, sig};
use plotters::prelude::*;
use serde_json::json;
use trilimb_analysis::bifurcation::{ContinuationReport, continuation_report};
use trilimb_backends::REFERENCE;

/// Fig 7: Exp 2's initial and final postures.
pub(crate) fn fig7(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let sc = &runs.exp2;
    let model = sc.model();
    let reference = runs.exp2_cmp.reference_results();
    let initial: Vec<Limb> = sc
        .initial_states()
        .iter()
        .map(|s| Limb::new(stick(model, &s.theta), RGBColor(60, 60, 60), 0.25, 1))
        .collect();
    let mut panels = vec![Sticks {
        title: format!("A: {} initial postures", sc.initial_states().len()),
        limbs: initial,
        reach: reach(model),
    }];
    let printed = crate::published::FIG7_DISTINCT_POSTURES;
    let mut rows = Vec::new();
    let mut cond_json = serde_json::Map::new();
    for (k, r) in reference.iter().enumerate() {
        let mut limbs = Vec::new();
        for (g, group) in r.distinct.iter().enumerate() {
            for &m in &group.members {
                limbs.push(Limb::new(stick(model, &r.finals[m]), colour(g), 0.6, 2));
            }
        }
        panels.push(Sticks {
            title: format!(
                "{}: {}, {} distinct",
                ["B", "C", "D"][k.min(2)],
                r.condition,
                r.distinct.len()
            ),
            limbs,
            reach: reach(model),
        });
        if let Some((_, p)) = printed.iter().find(|(n, _)| *n == r.condition) {
            rows.push(Published::new(
                format!("{}: distinct final postures", r.condition),
                p,
                r.distinct.len() as f64,
            ));
        }
        cond_json.insert(
            r.condition.clone(),
            json!({
                "distinct": r.distinct.iter().map(|g| json!({
                    "angles_deg": degs(&g.representative),
                    "runs": g.members.len(),
                })).collect::<Vec<_>>(),
                "unfinished_runs": r.statuses.iter().filter(|s| !s.is_finished()).count(),
            }),
        );
    }
    let grid = StickGrid {
        cols: 2,
        panels,
        series: None,
    };
    let f = FigureFile::new(
        "fig7",
        "Fig 7: Exp 2 on the reduced-coordinate reference. A: the seeded random initial postures. B–D: the final postures after 30 s under medium, strong and extreme co-contraction, coloured by distinct posture (every joint within 1°).",
    );
    save(ctx.dir, &f.name, (1200, 900), &grid)?;
    let first_fold = match continuation_report(sc)? {
        ContinuationReport::Path { report, .. } => report.limit_points.first().map(|p| p.lambda),
        _ => None,
    };
    let mut h = html::para(
        "The full limb with asymmetric muscles, released at rest from random postures: the number of distinct final postures measures its multistability.",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::published_table(&rows));
    let fold = first_fold.map_or("no fold".to_string(), |s| {
        format!("its first fold at s = {s:.4}")
    });
    for r in rows.iter().filter(|r| !r.agrees()) {
        h.push_str(&html::differs(&format!(
            "{}: the paper finds {}, we find {} (on every backend: see Equilibria). Continuation of the equilibria along the straight path from medium (s = 0) to extreme (s = 1) activations, on which strong is s = 0.5, finds {fold}: the limb only becomes multistable above strong co-contraction.",
            r.quantity, r.printed, r.ours
        )));
    }
    Ok(Section {
        key: "fig7",
        title: "Fig 7: asymmetric muscles make the full limb multistable (Exp 2)".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "backend": REFERENCE,
            "runs_per_condition": sc.initial_states().len(),
            "first_fold_medium_to_extreme_s": first_fold.map(sig),
            "initial_deg": sc.initial_states().iter().map(|s| degs(&s.theta)).collect::<Vec<_>>(),
            "conditions": cond_json,
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}
