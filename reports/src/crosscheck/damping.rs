//! Damping: decay rates of the settling motion beside the eigenvalues.

use super::*;

/// Damping: fitted decay rates per backend against the linearisation.
pub(crate) fn damping(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp1_cmp;
    let sc = &runs.exp1;
    let eq = ReducedEquations::new(sc.model());
    let mut rows = Vec::new();
    let mut out = Vec::new();
    let names = engine_names();
    let mut rates: Vec<Vec<Option<f64>>> = vec![Vec::new(); names.len()];
    for r in c.reference_results() {
        let act = sc.condition(&r.condition)?.schedule.at(0.0);
        let e = equilibrium_at(&eq, &act, &r.example.final_state.theta)?;
        let slowest = e.eigenvalues.first().copied();
        let mut row = vec![
            esc(&r.condition),
            opt(slowest.map(|l| -l.re), |x| format!("{x:.4}")),
            slowest.map_or("—".into(), |l| html::complex(l.re, l.im)),
        ];
        let mut fitted = serde_json::Map::new();
        for (k, b) in names.iter().enumerate() {
            let rate = c
                .results_of(b)
                .and_then(|rs| condition(rs, &r.condition))
                .and_then(|x| x.decay_rate);
            rates[k].push(rate);
            row.push(opt(rate, |x| format!("{x:.4}")));
            fitted.insert(b.to_string(), json!(rate.map(sig)));
        }
        rows.push(row);
        out.push(json!({
            "condition": r.condition,
            "eigenvalues": e.eigenvalues.iter().map(|l| [sig(l.re), sig(l.im)]).collect::<Vec<_>>(),
            "slowest_mode_decay_rate": slowest.map(|l| sig(-l.re)),
            "fitted_decay_rate": fitted,
        }));
    }
    let mut headers = vec!["condition", "−Re λ slowest (1/s)", "slowest eigenvalue"];
    headers.extend(names.iter().copied());
    let growing: Vec<&str> = names
        .iter()
        .zip(&rates)
        .filter(|(_, r)| {
            r.windows(2)
                .all(|w| matches!((w[0], w[1]), (Some(a), Some(b)) if b > a))
        })
        .map(|(b, _)| *b)
        .collect();
    let mut h = html::para(&format!(
        "Co-contraction as damping: the decay rate of the settling motion fitted to each backend's Exp 1 run (slope of the log distance to the final posture), beside the slowest mode of the reference's linearisation at that posture. The fitted rate grows from medium to strong to extreme co-contraction on {} of {} backends{}.",
        growing.len(),
        names.len(),
        if growing.len() == names.len() {
            ""
        } else {
            " (see the table)"
        }
    ));
    h.push_str(&html::table(&headers, &rows));
    Ok(Section {
        key: "damping",
        title: "Damping: decay rates and eigenvalues".into(),
        html: h,
        figures: vec![],
        results: json!({
            "scenario": "exp1",
            "conditions": out,
            "rate_grows_with_cocontraction": growing,
        }),
    })
}
