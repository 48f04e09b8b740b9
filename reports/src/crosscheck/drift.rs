//! Drift: joint gaps over the pilot, and the passive energy error.

use super::*;

/// Drift: joint gaps over the pilot and the passive energy error.
pub(crate) fn drift(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.drift_cmp;
    let floor = 1e-12;
    let duration = runs.drift.simulation().duration;
    let panels = drift_panels(c, floor);
    let f = FigureFile::new(
        "drift",
        &format!(
            "Drift over {} s of the paper's pilot (Exp 1's limb, activations swapped every 2 s, rtol 1e-3 as MATLAB's ode45): the largest joint gap of Newton–Euler with joint-springs, without them, and of rapier's impulse joints; and the energy error of a passive, undamped run on each backend (a run that ends early hit a joint limit). Each curve shows the largest value in each 1/400 of the run.",
            duration
        ),
    );
    save(ctx.dir, &f.name, (1500, 500), &LinePanels(panels))?;
    let (rows, gaps_json) = gap_table(c);
    let (energy_rows, energy_json) = energy_table(c);
    let mut h = html::para(&format!(
        "The paper holds its Newton–Euler joints together with joint-springs (docs/model.md §4a) and reports 95.9 % of joint gaps below 1 mm over 24 h. This report runs {duration} s; `trilimb compare drift` runs the full 24 h (measured: 97.17 % below 1 mm, max 1.69 mm, in about 19 minutes)."
    ));
    h.push_str(&html::figure(&f));
    h.push_str(&html::table(
        &["backend", "condition", "max gap (m)", "gaps below 1 mm"],
        &rows,
    ));
    h.push_str(&html::para(
        "Passive, undamped run from the pilot's posture (energy is conserved exactly):",
    ));
    h.push_str(&html::table(
        &[
            "backend",
            "max |E − E0| (J)",
            "relative",
            "simulated (s)",
            "status",
        ],
        &energy_rows,
    ));
    Ok(Section {
        key: "drift",
        title: "Drift: joint-springs against dislocation".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "scenario": "drift",
            "duration_s": duration,
            "gaps": gaps_json,
            "passive_energy": energy_json,
        }),
    })
}

/// The medium condition's largest joint gap over time per variant, and the
/// passive runs' energy error (log10, `floor` where zero; envelopes).
fn drift_panels(c: &Comparison, floor: f64) -> Vec<LinePanel> {
    let gap_series: Vec<Series> = drift_variants()
        .iter()
        .filter_map(|v| {
            let r = condition(c.results_of(v)?, "medium")?;
            let t = &r.example;
            let gaps: Vec<(f64, f64)> = (0..t.len())
                .map(|i| {
                    let g = t.gaps_at(i).iter().cloned().fold(0.0, f64::max);
                    (t.time[i], log10_floor(g, floor))
                })
                .collect();
            Some((html::variant_name(v), plot::envelope(&gaps, 400)))
        })
        .collect();
    let energy_series: Vec<Series> = c
        .passive
        .iter()
        .map(|(n, p)| {
            let t = &p.trajectory;
            let e0 = t.energy.first().copied().unwrap_or(0.0);
            let err: Vec<(f64, f64)> = t
                .time
                .iter()
                .zip(&t.energy)
                .map(|(&s, &e)| (s, log10_floor((e - e0).abs(), floor)))
                .collect();
            (html::variant_name(n), plot::envelope(&err, 400))
        })
        .collect();
    vec![
        LinePanel {
            title: "Drift pilot, medium: largest joint gap".into(),
            labels: ("time (s)", "max joint gap (m)"),
            series: gap_series,
            levels: vec![("1 mm".into(), -3.0)],
            levels_match_series: false,
            markers: false,
            axes: (Axis::Linear, Axis::Log10),
            legend_at: SeriesLabelPosition::LowerRight,
        },
        LinePanel {
            title: "Passive run (no activation): energy error".into(),
            labels: ("time (s)", "|E(t) − E(0)| (J)"),
            series: energy_series,
            levels: vec![],
            levels_match_series: false,
            markers: false,
            axes: (Axis::Linear, Axis::Log10),
            legend_at: SeriesLabelPosition::LowerRight,
        },
    ]
}

/// Each variant's largest joint gap and share below 1 mm, per condition:
/// the table's rows and their JSON.
fn gap_table(c: &Comparison) -> (Vec<Vec<String>>, Vec<serde_json::Value>) {
    let mut rows = Vec::new();
    let mut gaps_json = Vec::new();
    for (name, rs) in &c.variants {
        for r in rs {
            let Some(g) = r.max_gap else { continue };
            rows.push(vec![
                esc(&html::variant_name(name)),
                esc(&r.condition),
                format!("{g:.3e}"),
                opt(r.gap_fraction_below_1mm, |x| format!("{:.2} %", 100.0 * x)),
            ]);
            gaps_json.push(json!({
                "backend": name,
                "condition": r.condition,
                "max_gap_m": sig(g),
                "fraction_below_1mm": r.gap_fraction_below_1mm.map(sig),
            }));
        }
    }
    (rows, gaps_json)
}

/// Each variant's passive energy error: the table's rows and their JSON.
fn energy_table(c: &Comparison) -> (Vec<Vec<String>>, Vec<serde_json::Value>) {
    let mut energy_rows = Vec::new();
    let mut energy_json = Vec::new();
    for (name, p) in &c.passive {
        energy_rows.push(vec![
            esc(&html::variant_name(name)),
            format!("{:.3e}", p.energy_drift),
            format!("{:.3e}", p.energy_drift / p.initial_energy.abs().max(1.0)),
            format!("{:.1}", p.duration),
            esc(p.status.as_str()),
        ]);
        energy_json.push(json!({
            "backend": name,
            "energy_error_j": sig(p.energy_drift),
            "initial_energy_j": sig(p.initial_energy),
            "duration_s": sig(p.duration),
            "status": p.status.as_str(),
        }));
    }
    (energy_rows, energy_json)
}
