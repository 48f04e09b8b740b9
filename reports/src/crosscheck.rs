//! The cross-backend sections: agreement, drift, damping, equilibria, cost
//! and inverse statics. The heavy runs (three comparisons) are made once, in
//! [`Runs::compute`], and shared with the paper's Figs 6 and 7.

use crate::html::{self, esc, opt};
use crate::plot::{self, Axis, DrawResult, LinePanel, LinePanels, Series, log10_floor, save};
use crate::{Context, FigureFile, ReportError, Section, degs, sig};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::json;
use std::time::Instant;
use trilimb_analysis::compare::{Comparison, ConditionResult, Variant, compare};
use trilimb_analysis::equilibria::{SearchSettings, equilibrium_at, limb_equilibria};
use trilimb_analysis::statics::{
    Aim, MapCell, StaticsSettings, StaticsSolver, StaticsStatus, posture_map, verify,
};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{ReducedEquations, Trajectory};

/// Backends at their default settings, reference first.
const BACKENDS: [&str; 4] = [
    "reduced",
    "newton-euler",
    "rapier-multibody",
    "rapier-impulse",
];

/// Exp 2 on other methods than the backends' defaults (graded in the
/// conformance section).
const EXP2_METHOD_VARIANTS: [&str; 3] = [
    "reduced@method=bdf",
    "reduced@method=rodas5p",
    "newton-euler@method=bdf",
];

/// The drift pilot's variants: the paper's Newton–Euler method with and
/// without joint-springs, and rapier's impulse joints.
const DRIFT_VARIANTS: [&str; 3] = ["newton-euler", "newton-euler@ks=0,kd=0", "rapier-impulse"];

/// The drift pilot's simulated time in a full report (s): 30 minutes keeps
/// the whole report within its minute on 2 cores. The scenario's 24 h stays
/// available to `trilimb compare drift` (about 19 minutes).
const DRIFT_DURATION: f64 = 1_800.0;
const DRIFT_DURATION_QUICK: f64 = 60.0;

/// The comparisons every cross-backend section reads.
pub(crate) struct Runs {
    pub exp1: Scenario,
    pub exp1_cmp: Comparison,
    pub exp2: Scenario,
    pub exp2_cmp: Comparison,
    pub drift: Scenario,
    pub drift_cmp: Comparison,
}

fn run_comparison(
    ctx: &Context,
    sc: &Scenario,
    specs: &[String],
) -> Result<Comparison, ReportError> {
    let variants = specs
        .iter()
        .map(|s| Variant::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let others = variants.iter().filter(|v| v.name != "reduced").count();
    let per_variant = sc.conditions().len() * sc.initial_states().len() + 1;
    ctx.progress
        .begin(sc.name(), ((others + 1) * per_variant) as u64);
    let t = Instant::now();
    let c = compare(sc, &variants, &|| ctx.progress.tick())?;
    ctx.time(format!("compare.{}", sc.name()), t.elapsed().as_secs_f64());
    for (name, conds) in &c.variants {
        let wall: f64 = conds.iter().map(|r| r.wall_s).sum();
        ctx.time(format!("cost.{}.{name}", sc.name()), wall);
    }
    Ok(c)
}

impl Runs {
    pub(crate) fn compute(ctx: &Context) -> Result<Self, ReportError> {
        let quick = ctx.options.quick;
        let exp1 = Scenario::builtin("exp1")?;
        let exp1_cmp = run_comparison(ctx, &exp1, exp1.compare_backends())?;
        let mut exp2 = Scenario::builtin("exp2")?;
        if quick {
            exp2 = exp2.with_postures(20);
        }
        // The backends, and the implicit methods beside the default, so
        // that the conformance grades cover them on Exp 2's postures too.
        let specs: Vec<String> = BACKENDS[1..]
            .iter()
            .chain(&EXP2_METHOD_VARIANTS)
            .map(|s| s.to_string())
            .collect();
        let exp2_cmp = run_comparison(ctx, &exp2, &specs)?;
        let drift = Scenario::builtin("drift")?.with_duration(if quick {
            DRIFT_DURATION_QUICK
        } else {
            DRIFT_DURATION
        })?;
        let specs: Vec<String> = DRIFT_VARIANTS.iter().map(|s| s.to_string()).collect();
        let drift_cmp = run_comparison(ctx, &drift, &specs)?;
        Ok(Self {
            exp1,
            exp1_cmp,
            exp2,
            exp2_cmp,
            drift,
            drift_cmp,
        })
    }
}

plot::drawable!(Map => draw_map);

/// `max_j |θ_j − θ_ref,j|` (°) per common sample.
fn deviation(a: &Trajectory, reference: &Trajectory) -> Vec<(f64, f64)> {
    let k = a.len().min(reference.len());
    (0..k)
        .map(|i| {
            let d = a
                .theta_at(i)
                .iter()
                .zip(reference.theta_at(i))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            (reference.time[i], d.to_degrees())
        })
        .collect()
}

fn condition<'a>(rs: &'a [ConditionResult], name: &str) -> Option<&'a ConditionResult> {
    rs.iter().find(|r| r.condition == name)
}

/// Agreement: Exp 1's joint angles on every backend minus the reference's.
pub(crate) fn agreement(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp1_cmp;
    let reference = c.reference_results();
    let mut panels = Vec::new();
    let floor = 1e-12;
    for r in reference {
        let series = BACKENDS[1..]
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
        panels.push(LinePanel {
            title: format!("Exp 1 {}: |θ − θ_reduced|", r.condition),
            labels: ("time (s)", "max over joints (°)"),
            series,
            levels: vec![],
            levels_match_series: false,
            markers: false,
            axes: (Axis::Linear, Axis::Log10),
            legend_at: SeriesLabelPosition::LowerRight,
        });
    }
    // rapier's time-step study: max deviation against dt.
    let default_dt = trilimb_backends::SolverSettings::default().dt;
    let mut study = Vec::new();
    for family in ["rapier-multibody", "rapier-impulse"] {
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
    panels.push(LinePanel {
        title: "rapier, Exp 1 medium: max deviation vs dt".into(),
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
        "Agreement on Exp 1: the largest joint-angle difference from the reduced-coordinate reference over time, per condition (log scale; 1e-12 where identical), and rapier's deviation against its time step (first order: halving dt halves it).",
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
    let worst = |b: &str, f: fn(&ConditionResult) -> f64| {
        c.results_of(b)
            .map(|rs| rs.iter().map(f).fold(0.0, f64::max).to_degrees())
    };
    let mut summary = String::from(
        "The same scenario on every backend, each measured against reduced coordinates (the reference: exact joints, adaptive Dormand–Prince at rtol 1e-6). Largest joint-angle difference over time and in the final posture, over all conditions:",
    );
    for b in &BACKENDS[1..] {
        if let (Some(m), Some(fin)) = (worst(b, |r| r.max_dev), worst(b, |r| r.final_dev)) {
            summary.push_str(&format!(" {b} {m:.2e}° and {fin:.2e}°;"));
        }
    }
    summary.pop();
    summary.push('.');
    for (n, pts) in &study {
        if let Some(p) = slope(pts) {
            summary.push_str(&format!(
                " {n}'s deviation scales as dt^{p:.2} over the time-step study (1 for a first-order method)."
            ));
        }
    }
    let mut h = html::para(&summary);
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

/// The least-squares slope of `y` against `x`.
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Drift: joint gaps over the pilot and the passive energy error.
pub(crate) fn drift(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.drift_cmp;
    let floor = 1e-12;
    let duration = runs.drift.simulation().duration;
    let gap_series: Vec<Series> = DRIFT_VARIANTS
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
    let panels = vec![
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
    ];
    let f = FigureFile::new(
        "drift",
        &format!(
            "Drift over {} s of the paper's pilot (Exp 1's limb, activations swapped every 2 s, rtol 1e-3 as MATLAB's ode45): the largest joint gap of Newton–Euler with joint-springs, without them, and of rapier's impulse joints; and the energy error of a passive, undamped run on each backend (a run that ends early hit a joint limit). Each curve shows the largest value in each 1/400 of the run.",
            duration
        ),
    );
    save(ctx.dir, &f.name, (1500, 500), &LinePanels(panels))?;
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

/// Damping: fitted decay rates per backend against the linearisation.
pub(crate) fn damping(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp1_cmp;
    let sc = &runs.exp1;
    let eq = ReducedEquations::new(sc.model());
    let mut rows = Vec::new();
    let mut out = Vec::new();
    let mut rates: Vec<Vec<Option<f64>>> = vec![Vec::new(); BACKENDS.len()];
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
        for (k, b) in BACKENDS.iter().enumerate() {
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
    headers.extend(BACKENDS.iter().copied());
    let growing: Vec<&str> = BACKENDS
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
        BACKENDS.len(),
        if growing.len() == BACKENDS.len() {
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

/// Equilibria: Exp 2's final postures per backend, and the equilibrium search.
pub(crate) fn equilibria(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let c = &runs.exp2_cmp;
    let sc = &runs.exp2;
    let mut rows = Vec::new();
    let mut out = Vec::new();
    for b in BACKENDS {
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
            ]);
            out.push(json!({
                "backend": b,
                "condition": r.condition,
                "distinct": r.distinct.len(),
                "group_sizes": sizes,
                "same_as_reference": r.same_as_reference,
                "unfinished_runs": unfinished,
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
    let mut h = html::para(&format!(
        "Exp 2's {} runs per condition on every backend: distinct final postures (every joint within 1°), their sizes, and the fraction of runs that end in the same posture as the reference run from the same start.",
        sc.initial_states().len()
    ));
    h.push_str(&html::table(
        &[
            "backend",
            "condition",
            "distinct",
            "runs per posture",
            "same as reference",
            "unfinished",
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
            "backends": out,
            "search": {"starts": settings.starts, "seed": settings.seed, "conditions": search},
        }),
    })
}

/// Conformance: every backend variant graded on every measure against the
/// default tolerance bands, per scenario.
pub(crate) fn conformance(_ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    use trilimb_analysis::conformance::{Tolerances, grade, worst};
    let tol = Tolerances::default();
    let measures = [
        ("max_dev_deg", "max dev (°)"),
        ("final_dev_deg", "final dev (°)"),
        ("other_posture", "other posture"),
        ("decay_rate_rel", "decay rate (rel)"),
        ("max_gap_m", "max gap (m)"),
        ("energy_rel", "passive energy (rel)"),
        ("unfinished", "unfinished"),
    ];
    let mut headers = vec!["scenario", "backend"];
    headers.extend(measures.iter().map(|m| m.1));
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
            for (m, _) in measures {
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
        for b in BACKENDS.iter().chain(DRIFT_VARIANTS.iter().skip(1).take(1)) {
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

struct Map {
    cells: Vec<MapCell>,
    grid: usize,
    x: (f64, f64),
    y: (f64, f64),
    examples: Vec<(f64, f64, bool)>,
}

fn draw_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &Map) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let dx = (m.x.1 - m.x.0) / (m.grid - 1) as f64;
    let dy = (m.y.1 - m.y.0) / (m.grid - 1) as f64;
    let (plot_area, key) = root.split_horizontally(root.dim_in_pixel().0 * 3 / 4);
    let mut c = plot::chart(
        &plot_area,
        "Exp 1 limb: targets over joints 1–2 (joint 3 at 180°)",
        m.x.0 - dx / 2.0..m.x.1 + dx / 2.0,
        m.y.0 - dy / 2.0..m.y.1 + dy / 2.0,
        ("joint 1 target (°)", "joint 2 target (°)"),
    )?;
    let kinds = [
        ("unreachable", RGBColor(235, 235, 235)),
        ("held, not stably", RGBColor(250, 200, 140)),
        ("stable, not unique", RGBColor(150, 195, 235)),
        ("stable and unique", RGBColor(40, 110, 180)),
    ];
    let kind = |cell: &MapCell| match (cell.feasible, cell.stable, cell.unique) {
        (_, true, true) => 3,
        (_, true, false) => 2,
        (true, false, _) => 1,
        _ => 0,
    };
    c.draw_series(m.cells.iter().map(|cell| {
        let (x, y) = (cell.theta[0].to_degrees(), cell.theta[1].to_degrees());
        Rectangle::new(
            [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
            kinds[kind(cell)].1.filled(),
        )
    }))?;
    c.draw_series(m.examples.iter().map(|&(x, y, solved)| {
        Cross::new((x, y), 8, if solved { BLACK } else { RED }.stroke_width(3))
    }))?;
    let rows = key.split_evenly((8, 1));
    for (k, (label, col)) in kinds.iter().enumerate() {
        let a = &rows[k + 1];
        a.draw(&Rectangle::new([(10, 8), (34, 28)], col.filled()))?;
        a.draw(&Text::new(*label, (42, 10), plot::font(14)))?;
    }
    rows[6].draw(&Text::new("× examples below", (10, 10), plot::font(14)))?;
    Ok(())
}

/// Inverse statics: worked examples with their verification, and the map.
pub(crate) fn statics(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let sc = &runs.exp1;
    let model = sc.model();
    let settings = StaticsSettings::for_model(model);
    let examples: [(&str, [f64; 3], Vec<Aim>); 4] = [
        (
            "least effort",
            [150.0, 200.0, 160.0],
            vec![Aim::Effort { weight: 1.0 }],
        ),
        (
            "co-contraction 0.5",
            [150.0, 200.0, 160.0],
            vec![Aim::CoContraction {
                level: 0.5,
                weight: 1.0,
            }],
        ),
        (
            "least effort, stiffness ≥ 30 N·m/rad",
            [200.0, 160.0, 200.0],
            vec![Aim::Effort { weight: 1.0 }, Aim::MinStiffness { min: 30.0 }],
        ),
        (
            "least effort (out of reach)",
            [80.0, 180.0, 180.0],
            vec![Aim::Effort { weight: 1.0 }],
        ),
    ];
    let mut solver = StaticsSolver::new();
    let mut rows = Vec::new();
    let mut out = Vec::new();
    let mut marks = Vec::new();
    for (label, target_deg, aims) in &examples {
        let theta: Vec<f64> = target_deg.iter().map(|d| d.to_radians()).collect();
        let s = solver.solve(model, &theta, aims, &settings)?;
        ctx.time(format!("statics.{label}"), s.solve_s);
        let solved = s.status == StaticsStatus::Solved;
        marks.push((target_deg[0], target_deg[1], solved));
        let v = if solved {
            Some(verify(model, &theta, &s.activation, 3.0)?)
        } else {
            None
        };
        let reason = match &s.status {
            StaticsStatus::Solved => String::new(),
            StaticsStatus::Infeasible(why) => why.to_string(),
            StaticsStatus::NumericalError(m) => m.to_string(),
        };
        rows.push(vec![
            esc(label),
            target_deg
                .iter()
                .map(|d| format!("{d:.0}"))
                .collect::<Vec<_>>()
                .join(", "),
            esc(s.status.as_str()),
            if solved {
                s.activation
                    .iter()
                    .map(|a| format!("{:.3}/{:.3}", a[0], a[1]))
                    .collect::<Vec<_>>()
                    .join(", ")
            } else {
                esc(&reason)
            },
            if solved {
                format!("{:.1}", s.stiffness_min_eig)
            } else {
                "—".into()
            },
            v.as_ref().map_or("—".into(), |v| {
                format!(
                    "{:.1e}",
                    v.max_dev
                        .iter()
                        .map(|d| d.1.to_degrees())
                        .fold(0.0, f64::max)
                )
            }),
            v.as_ref().map_or("—".into(), |v| {
                format!(
                    "{} stable{}, {}",
                    v.stable_equilibria,
                    if v.unique { " (unique)" } else { "" },
                    if v.returns_from_perturbation {
                        "returns from ±5°"
                    } else {
                        "does not return from ±5°"
                    }
                )
            }),
        ]);
        out.push(json!({
            "example": label,
            "target_deg": target_deg,
            "status": s.status.as_str(),
            "reason": (!reason.is_empty()).then_some(reason),
            "activation": s.activation.iter().map(|a| [sig(a[0]), sig(a[1])]).collect::<Vec<_>>(),
            "stiffness_min_eig": solved.then(|| sig(s.stiffness_min_eig)),
            "cuts": s.cuts,
            "verification": v.as_ref().map(|v| json!({
                "max_dev_deg": v.max_dev.iter().map(|(n, d)| json!({"backend": n, "max_dev_deg": sig(d.to_degrees())})).collect::<Vec<_>>(),
                "stable_equilibria": v.stable_equilibria,
                "unique": v.unique,
                "returns_from_perturbation": v.returns_from_perturbation,
            })),
        }));
    }
    let grid = if ctx.options.quick { 12 } else { 40 };
    let axis = |j: usize| -> Vec<f64> {
        let (lo, hi) = model.joints()[j].joint_range();
        let m = 0.02 * (hi - lo);
        plot::linspace(lo + m, hi - m, grid)
    };
    let (xs, ys) = (axis(0), axis(1));
    let fixed = vec![std::f64::consts::PI; model.n()];
    let t = Instant::now();
    let cells = posture_map(
        model,
        &fixed,
        [(0, xs.clone()), (1, ys.clone())],
        settings.margin,
    )?;
    ctx.time("statics.map", t.elapsed().as_secs_f64());
    let count = |f: fn(&MapCell) -> bool| cells.iter().filter(|c| f(c)).count();
    let (feasible, stable, unique) = (
        count(|c| c.feasible),
        count(|c| c.stable),
        count(|c| c.unique),
    );
    let map = Map {
        grid,
        x: (xs[0].to_degrees(), xs[grid - 1].to_degrees()),
        y: (ys[0].to_degrees(), ys[grid - 1].to_degrees()),
        examples: marks
            .into_iter()
            .filter(|m| m.0 >= xs[0].to_degrees())
            .collect(),
        cells,
    };
    let f = FigureFile::new(
        "statics_map",
        &format!(
            "Inverse statics over a {grid} × {grid} grid of targets for joints 1 and 2 (joint 3 at 180°) on Exp 1's limb: unreachable (no activations in [0, 1] balance gravity), held but not stably, held stably by several equilibria, or as the only stable equilibrium with the least-effort activations."
        ),
    );
    save(ctx.dir, &f.name, (1100, 640), &map)?;
    let mut h = html::para(
        "Which activations hold a target posture, stably: a convex program (Clarabel) over the 2n activations with the torque balance as equality constraints and the stiffness matrix kept positive definite (cutting planes). Each solution is checked on every backend: held from rest at the target for 3 s (largest drift), the equilibrium search at those activations, and ±5° perturbations of each joint.",
    );
    h.push_str(&html::table(
        &[
            "aim",
            "target (°)",
            "status",
            "aA/aB per joint, or why not",
            "λmin(K) (N·m/rad)",
            "max drift on any backend (°)",
            "verification",
        ],
        &rows,
    ));
    h.push_str(&html::figure(&f));
    h.push_str(&html::para(&format!(
        "Of {} targets: {feasible} can be held, {stable} stably, {unique} as the only stable equilibrium.",
        grid * grid
    )));
    Ok(Section {
        key: "statics",
        title: "Inverse statics: holding a posture, stably".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "scenario": "exp1",
            "margin": sig(settings.margin),
            "examples": out,
            "map": {
                "grid": grid,
                "fixed_deg": degs(&fixed),
                "joint1_deg": degs(&xs),
                "joint2_deg": degs(&ys),
                "feasible": feasible,
                "stable": stable,
                "unique": unique,
                "cells": map.cells.iter().map(|c| json!([c.feasible, c.stable, c.unique, c.min_cocontraction.map(sig)])).collect::<Vec<_>>(),
            },
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::slope;
    use trilimb_analysis::compare::Variant;

    #[test]
    fn the_slope_of_a_line_is_its_slope() {
        assert!((slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(slope(&[(1.0, 1.0)]), None);
    }

    #[test]
    fn the_time_step_is_read_from_a_variant_name() {
        let dt = |s: &str| s.parse::<Variant>().unwrap().dt();
        assert_eq!(dt("rapier-impulse@dt=0.001"), Some(0.001));
        assert_eq!(dt("newton-euler@ks=0,kd=0"), None);
        assert_eq!(dt("rapier-impulse"), None);
    }
}
