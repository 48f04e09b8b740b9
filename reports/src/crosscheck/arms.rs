//! The published arms (docs/model.md §9): `selen-arm` (constant moment arms)
//! and `arm9` (two-point muscles) released on every engine that takes their
//! muscle paths, beside the reference, and each condition's stable
//! equilibrium against where the reference's release ends.

use super::*;
use trilimb_backends::all_backends;
use trilimb_backends::scenario::NotRun;

/// The built-in arms this section crosses.
const ARMS: [&str; 2] = ["selen-arm", "arm9"];

/// The engines that take `sc`'s limb, at their default comparison
/// variants, and the reference's own other variants: those to run, and
/// the scenario's `[compare] not_run` entries among them.
fn variants_for(sc: &Scenario) -> (Vec<String>, Vec<&NotRun>) {
    let all: Vec<String> = all_backends()
        .iter()
        .filter(|b| b.capabilities().check_model(sc.model()).is_ok())
        .flat_map(|b| b.capabilities().comparison_variants(b.name()))
        .chain(trilimb_backends::scenario::reference_variants())
        .collect();
    let skipped: Vec<&NotRun> = (sc.not_run().iter())
        .filter(|n| all.contains(&n.backend))
        .collect();
    let run = all
        .into_iter()
        .filter(|v| !skipped.iter().any(|n| &n.backend == v))
        .collect();
    (run, skipped)
}

pub(crate) fn arms(ctx: &Context) -> Result<Section, ReportError> {
    let mut rows = Vec::new();
    let mut eq_rows = Vec::new();
    let mut out = Vec::new();
    for name in ARMS {
        let sc = Scenario::builtin(name)?;
        let (to_run, not_run) = variants_for(&sc);
        let cmp = run_comparison(ctx, &sc, &to_run)?;
        let variants = deviations(name, &cmp, &mut rows);
        let refused: Vec<&str> = all_backends()
            .iter()
            .filter(|b| b.capabilities().check_model(sc.model()).is_err())
            .map(|b| b.name())
            .collect();
        // Each condition's stable equilibria, and how far the reference's
        // release ends from the nearest (the scenario's 3 s run).
        let reference = cmp.results_of(REFERENCE).unwrap_or(&[]);
        let equilibria = equilibria(name, &sc, reference, &mut eq_rows)?;
        let not_run: Vec<_> = (not_run.iter())
            .map(|n| json!({"backend": n.backend, "why": n.why}))
            .collect();
        out.push(json!({
            "scenario": name,
            "refused": refused,
            "not_run": not_run,
            "variants": variants,
            "equilibria": equilibria,
        }));
    }
    let mut h = html::para(
        "The two published arms of docs/model.md §9 — Selen, Franklin & Wolpert 2009 (six muscles on constant moment arms, two biarticular) and Stanev & Moustakas 2019 (nine straight two-point muscles, three biarticular) — released from their reference postures for 3 s under each condition on every engine that takes their muscle paths: the largest and the final joint-angle deviation from the reduced reference (°). MuJoCo runs the spanning muscles through its own fixed and spatial tendons, OpenSim the two-point ones through its own point-to-point force and those on constant arms through a path force along a function-based path; an engine that cannot express a path is listed as refusing it.",
    );
    h.push_str(&html::table(
        &[
            "arm",
            "backend",
            "condition",
            "max dev (°)",
            "final dev (°)",
        ],
        &rows,
    ));
    for arm in &out {
        let refused = arm["refused"].as_array().map_or(0, |a| a.len());
        if refused > 0 {
            h.push_str(&html::para(&format!(
                "{}: refused by {}.",
                arm["scenario"].as_str().unwrap_or(""),
                arm["refused"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter_map(|v| v.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        for n in arm["not_run"].as_array().into_iter().flatten() {
            h.push_str(&html::para(&format!(
                "{}: {} is not run. {}.",
                esc(arm["scenario"].as_str().unwrap_or("")),
                esc(n["backend"].as_str().unwrap_or("")),
                esc(n["why"].as_str().unwrap_or(""))
            )));
        }
    }
    h.push_str(&html::para(
        "Each condition's equilibria by the deflated Newton search (256 starts), and how far the reference's 3-s release ends from the nearest stable one (°): the release has not finished settling where that distance is large.",
    ));
    h.push_str(&html::table(
        &[
            "arm",
            "condition",
            "stable",
            "unstable",
            "stable posture (°)",
            "release end off (°)",
        ],
        &eq_rows,
    ));
    Ok(Section {
        key: "arms",
        title: "The published arms across engines".into(),
        html: h,
        figures: vec![],
        results: json!({"arms": out}),
    })
}

/// Each variant's deviations from the reference on arm `name`: their rows
/// (pushed to `rows`) and their JSON.
fn deviations(name: &str, cmp: &Comparison, rows: &mut Vec<Vec<String>>) -> Vec<serde_json::Value> {
    let mut variants = Vec::new();
    for (variant, conds) in &cmp.variants {
        if variant == REFERENCE {
            continue;
        }
        for r in conds {
            rows.push(vec![
                esc(name),
                esc(&html::variant_name(variant)),
                esc(&r.condition),
                format!("{:.2e}", r.max_dev),
                format!("{:.2e}", r.final_dev),
            ]);
            variants.push(json!({
                "backend": variant,
                "condition": r.condition,
                "max_dev_deg": sig(r.max_dev),
                "final_dev_deg": sig(r.final_dev),
            }));
        }
    }
    variants
}

/// Each condition's stable equilibria on arm `name`, and how far the
/// reference's release (`reference`, the scenario's 3 s run) ends from the
/// nearest: their rows (pushed to `rows`) and their JSON.
fn equilibria(
    name: &str,
    sc: &Scenario,
    reference: &[ConditionResult],
    rows: &mut Vec<Vec<String>>,
) -> Result<Vec<serde_json::Value>, ReportError> {
    let mut equilibria = Vec::new();
    for c in sc.conditions() {
        let act = c.schedule.at(0.0);
        let set = limb_equilibria(sc.model(), &act, &SearchSettings::default())?;
        let end = condition(reference, &c.name).and_then(|r| r.finals.first());
        let off = end.and_then(|end| {
            set.stable
                .iter()
                .map(|e| {
                    e.theta
                        .iter()
                        .zip(end)
                        .map(|(a, b)| (a - b).abs().to_degrees())
                        .fold(0.0, f64::max)
                })
                .min_by(f64::total_cmp)
        });
        let at: Vec<f64> = set.stable.first().map_or(Vec::new(), |e| {
            e.theta.iter().map(|t| t.to_degrees()).collect()
        });
        rows.push(vec![
            esc(name),
            esc(&c.name),
            set.stable.len().to_string(),
            set.unstable.len().to_string(),
            at.iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            off.map_or("—".into(), |o| format!("{o:.2e}")),
        ]);
        equilibria.push(json!({
            "condition": c.name,
            "stable": set.stable.len(),
            "unstable": set.unstable.len(),
            "stable_deg": sigs(&at),
            "release_end_off_deg": off.map(sig),
        }));
    }
    Ok(equilibria)
}
