//! Cost: work and wall time per backend.

use super::*;

/// Cost: steps or right-hand sides per backend (wall times in timings.json).
pub(crate) fn cost(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let timings = ctx
        .timings
        .lock()
        .expect("no panic while holding the lock")
        .clone();
    let mut rows = Vec::new();
    let mut out = Vec::new();
    for (label, c, sc) in [
        ("exp1", &runs.exp1_cmp, &runs.exp1),
        ("exp2", &runs.exp2_cmp, &runs.exp2),
        ("drift", &runs.drift_cmp, &runs.drift),
    ] {
        // Every engine, and the drift pilot's variants beyond them (the
        // Newton–Euler method without joint-springs).
        let names: Vec<String> = engine_names().iter().map(|s| s.to_string()).collect();
        let extra = drift_variants().into_iter().filter(|v| !names.contains(v));
        for b in names.iter().cloned().chain(extra) {
            let b = b.as_str();
            let Some(rs) = c.results_of(b) else { continue };
            let evals: u64 = rs.iter().map(|r| r.rhs_evals).sum();
            let count: usize = rs.iter().map(|r| r.statuses.len()).sum();
            let wall = timings.get(&format!("cost.{label}.{b}")).copied();
            rows.push(vec![
                esc(label),
                esc(&html::variant_name(b)),
                count.to_string(),
                format!("{:.0}", sc.simulation().duration),
                evals.to_string(),
                opt(wall, |w| format!("{w:.3}")),
                opt(wall, |w| format!("{:.2}", 1e3 * w / count.max(1) as f64)),
            ]);
            out.push(json!({
                "scenario": label,
                "backend": b,
                "runs": count,
                "simulated_s_per_run": sc.simulation().duration,
                "steps_or_rhs": evals,
            }));
        }
    }
    let mut h = html::para(
        "Work per backend: right-hand-side evaluations for the adaptive integrators (reduced, newton-euler), steps for rapier (1/240 s by default). Wall times are this run's, summed over runs on all threads; they are in timings.json, not results.json, since they vary from run to run. `cargo bench` measures them properly.",
    );
    h.push_str(&html::table(
        &[
            "scenario",
            "backend",
            "runs",
            "simulated s / run",
            "steps or RHS",
            "wall s (sum)",
            "ms / run",
        ],
        &rows,
    ));
    Ok(Section {
        key: "cost",
        title: "Cost: work and wall time per backend".into(),
        html: h,
        figures: vec![],
        results: json!({"runs": out}),
    })
}
