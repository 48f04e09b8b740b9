//! Equilibria: Exp 2's distinct final postures per backend, beside the
//! exhaustive equilibrium search.

use super::*;

/// Equilibria: Exp 2's final postures per backend, and the equilibrium search.
pub(crate) fn equilibria(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp2_cmp;
    let sc = &runs.exp2;
    let mut rows = Vec::new();
    let mut out = Vec::new();
    for b in engine_names() {
        let Some(rs) = c.results_of(b) else { continue };
        for r in rs {
            let unfinished = r.statuses.iter().filter(|s| !s.is_finished()).count();
            let sizes: Vec<usize> = r.distinct.iter().map(|g| g.members.len()).collect();
            rows.push(vec![
                esc(b),
                esc(&r.condition),
                r.distinct.len().to_string(),
                sizes
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                format!("{:.3}", r.same_as_reference),
                unfinished.to_string(),
                r.held_at_rest.to_string(),
            ]);
            out.push(json!({
                "backend": b,
                "condition": r.condition,
                "distinct": r.distinct.len(),
                "group_sizes": sizes,
                "same_as_reference": r.same_as_reference,
                "unfinished_runs": unfinished,
                "held_at_rest": r.held_at_rest,
                "postures_deg": r.distinct.iter().map(|g| degs(&g.representative)).collect::<Vec<_>>(),
            }));
        }
    }
    let mut search_rows = Vec::new();
    let mut search = Vec::new();
    let settings = SearchSettings::default();
    for cond in sc.conditions() {
        let set = limb_equilibria(sc.model(), &cond.schedule.at(0.0), &settings)?;
        search_rows.push(vec![
            esc(&cond.name),
            set.stable.len().to_string(),
            set.unstable.len().to_string(),
        ]);
        search.push(json!({
            "condition": cond.name,
            "stable": set.stable.len(),
            "unstable": set.unstable.len(),
            "stable_deg": set.stable.iter().map(|e| degs(&e.theta)).collect::<Vec<_>>(),
        }));
    }
    let rest_deg = sc
        .simulation()
        .solver
        .fixed
        .rest_tolerance
        .map_or(String::from("off"), |r| {
            format!("{:e}°", sig(r.to_degrees()))
        });
    let mut h = html::para(&format!(
        "Exp 2's {} runs per condition on every backend: distinct final postures (every joint within 1°), their sizes, and the fraction of runs that end in the same posture as the reference run from the same start. The fixed-step backends hold a run at rest (tolerance {rest_deg}): once every joint angle has stayed within a band that wide over the last {} s of samples, with the activations constant from there on, the run keeps that state to its end instead of stepping on (`simulation.rest_tolerance_deg`, docs/scenarios.md); \"held\" counts those runs. Their final postures stay within {:e}° of full 30-s runs (tested on every run, tests/at_rest.rs), so their differences from the reference's finals are that size too. The adaptive backends run to the end.",
        sc.initial_states().len(),
        trilimb_backends::AT_REST_WINDOW,
        super::EXP2_HELD_FINALS_DEG,
    ));
    h.push_str(&html::table(
        &[
            "backend",
            "condition",
            "distinct",
            "runs per posture",
            "same as reference",
            "unfinished",
            "held",
        ],
        &rows,
    ));
    h.push_str(&html::para(&format!(
        "All equilibria at rest, from the deflated Newton search ({} starts): the stable ones are what the runs can reach.",
        settings.starts
    )));
    h.push_str(&html::table(
        &["condition", "stable", "unstable"],
        &search_rows,
    ));
    Ok(Section {
        key: "equilibria",
        title: "Equilibria: final postures per backend".into(),
        html: h,
        figures: vec![],
        results: json!({
            "scenario": "exp2",
            "runs_per_condition": sc.initial_states().len(),
            "rest_tolerance_deg": sc.simulation().solver.fixed.rest_tolerance.map(f64::to_degrees),
            "backends": out,
            "search": {"starts": settings.starts, "seed": settings.seed, "conditions": search},
        }),
    })
}
