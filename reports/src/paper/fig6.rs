//! Fig 6: Exp 1's trajectories and tip heights.

use super::*;
use crate::crosscheck::Runs;
use crate::html::{self, esc};
use crate::plot::{colour, save};
use crate::{Context, FigureFile, ReportError, Section, degs, sig};
use plotters::prelude::*;
use serde_json::json;
use trilimb_backends::REFERENCE;

/// Fig 6: Exp 1's trajectories and tip heights.
pub(crate) fn fig6(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let sc = &runs.exp1;
    let model = sc.model();
    let reference = runs.exp1_cmp.reference_results();
    let mut panels = Vec::new();
    let mut series = Vec::new();
    let mut cond_json = serde_json::Map::new();
    let mut finals = Vec::new();
    for (k, r) in reference.iter().enumerate() {
        let t = &r.example;
        let stride = ((0.1 / sc.simulation().sample_interval).round() as usize).max(1);
        let mut limbs = Vec::new();
        let shown: Vec<usize> = (0..t.len())
            .step_by(stride)
            .take_while(|&i| t.time[i] <= 4.0)
            .collect();
        for (j, &i) in shown.iter().enumerate() {
            let u = j as f64 / shown.len().max(1) as f64;
            limbs.push(Limb::new(
                stick(model, t.theta_at(i)),
                colour(k),
                0.15 + 0.35 * u,
                1,
            ));
        }
        limbs.push(Limb::new(stick(model, &t.final_state.theta), BLACK, 1.0, 3));
        panels.push(Sticks {
            title: format!("{}: {}", ["A", "B", "C"][k.min(2)], r.condition),
            limbs,
            reach: reach(model),
        });
        let n = t.n;
        series.push((
            r.condition.clone(),
            (0..t.len())
                .map(|i| (t.time[i], t.tips_at(i)[n - 1][1]))
                .collect::<Vec<_>>(),
        ));
        finals.push(t.final_state.theta.clone());
        cond_json.insert(
            r.condition.clone(),
            json!({
                "final_deg": degs(&t.final_state.theta),
                "decay_rate": r.decay_rate.map(sig),
                "tip_height_final_m": sig(t.tips_at(t.len() - 1)[n - 1][1]),
            }),
        );
    }
    let same_final = finals.windows(2).all(|w| {
        w[0].iter()
            .zip(&w[1])
            .all(|(a, b)| (a - b).abs() < 1f64.to_radians())
    });
    let rates: Vec<Option<f64>> = reference.iter().map(|r| r.decay_rate).collect();
    let damping_grows = rates
        .windows(2)
        .all(|w| matches!((w[0], w[1]), (Some(a), Some(b)) if b > a));
    let grid = StickGrid {
        cols: 2,
        panels,
        series: Some(("D: tip height".into(), series, "tip height y (m)")),
    };
    let f = FigureFile::new(
        "fig6",
        "Fig 6: Exp 1 on the reduced-coordinate reference. A–C: the limb every 0.1 s over the first 4 s (lighter earlier) and its final posture (black), released hanging straight under medium, strong and extreme co-contraction. D: the height of the limb's tip.",
    );
    save(ctx.dir, &f.name, (1200, 900), &grid)?;
    let mut h = html::para(
        "The full limb under gravity: the paper reports that damping grows with co-contraction and that every condition ends in the same posture.",
    );
    h.push_str(&html::figure(&f));
    let rows: Vec<Vec<String>> = reference
        .iter()
        .map(|r| {
            vec![
                esc(&r.condition),
                r.example
                    .final_state
                    .theta
                    .iter()
                    .map(|x| format!("{:.2}", x.to_degrees()))
                    .collect::<Vec<_>>()
                    .join(", "),
                html::opt(r.decay_rate, |x| format!("{x:.4}")),
            ]
        })
        .collect();
    h.push_str(&html::table(
        &["condition", "final posture (°)", "decay rate (1/s)"],
        &rows,
    ));
    h.push_str(&html::para(&format!(
        "Same final posture in every condition (within 1°): {}. Decay rate grows with co-contraction: {}.",
        if same_final { "yes, as in the paper" } else { "no" },
        if damping_grows { "yes, as in the paper" } else { "no" }
    )));
    if !same_final || !damping_grows {
        h.push_str(&html::differs("see the table: the paper reports one final posture and damping growing with co-contraction."));
    }
    Ok(Section {
        key: "fig6",
        title: "Fig 6: co-contraction damps the full limb (Exp 1)".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "backend": REFERENCE,
            "conditions": cond_json,
            "same_final_posture": same_final,
            "damping_grows_with_cocontraction": damping_grows,
        }),
    })
}
