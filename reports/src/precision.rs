//! Work-precision: every adaptive backend × method × tolerance on Exp 1
//! (the whole transient) and Exp 2 (the angles at t = 1 s and the final
//! postures), against a rtol 1e-11 Dopri5 reference of the same backend;
//! drawn as work-precision diagrams (error against right-hand sides and
//! against wall time, one line per method) and checked against the
//! accuracy guard of the backends' default methods.

use crate::html::{self, esc};
use crate::plot::{Axis, LinePanel, LinePanels, log10_floor, save};
use crate::{Context, FigureFile, ReportError, Section, sig};
use plotters::prelude::SeriesLabelPosition;
use serde::Serialize;
use trilimb_analysis::precision::{PointOutcome, PrecisionSettings, WorkPrecision, work_precision};
use trilimb_backends::engines_with;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, Method};

/// The accuracy guard on the default methods at the scenarios' rtol 1e-6
/// (issue 15): Exp 1's whole transient within 1e-3° of the reference, its
/// end within 1e-5°.
const GUARD_RTOL: f64 = 1e-6;
const GUARD_TRANSIENT_DEG: f64 = 1e-3;
const GUARD_FINAL_DEG: f64 = 1e-5;

/// One point as `results.json` keeps it (no wall time: it varies run to
/// run and lives in `timings.json`).
#[derive(Serialize)]
struct PointRecord {
    backend: String,
    method: Method,
    rtol: f64,
    /// `finished`, or how many runs did not and why.
    outcome: String,
    transient_deg: Option<f64>,
    final_deg: Option<f64>,
    probe_deg: Option<f64>,
    rhs_per_run: f64,
    jacobians_per_run: f64,
    steps_per_run: f64,
}

#[derive(Serialize)]
struct StudyRecord {
    scenario: String,
    runs_per_point: usize,
    probe_time_s: f64,
    reference: String,
    points: Vec<PointRecord>,
}

/// A backend's default method against the guard.
#[derive(Serialize)]
struct GuardRecord {
    backend: String,
    method: Method,
    rtol: f64,
    transient_deg: Option<f64>,
    transient_limit_deg: f64,
    final_deg: Option<f64>,
    final_limit_deg: f64,
    within: bool,
}

#[derive(Serialize)]
struct Results {
    studies: Vec<StudyRecord>,
    default_method_guard: Vec<GuardRecord>,
}

fn outcome_text(o: &PointOutcome) -> String {
    match o {
        PointOutcome::Finished => "finished".into(),
        PointOutcome::Failed {
            failed,
            runs,
            first,
        } => format!("{failed} of {runs} runs did not finish: {first}"),
    }
}

fn record(w: &WorkPrecision) -> StudyRecord {
    let per = |v: u64| sig(v as f64 / w.runs.max(1) as f64);
    StudyRecord {
        scenario: w.scenario.clone(),
        runs_per_point: w.runs,
        probe_time_s: w.probe_time,
        reference: format!(
            "{} at rtol {:e}, atol {:e}, on the same backend",
            w.reference_method,
            w.reference_rtol,
            w.reference_rtol * 1e-2
        ),
        points: w
            .points
            .iter()
            .map(|p| PointRecord {
                backend: p.backend.clone(),
                method: p.method,
                rtol: p.rtol,
                outcome: outcome_text(&p.outcome),
                transient_deg: p.transient_deg.map(sig),
                final_deg: p.final_deg.map(sig),
                probe_deg: p.probe_deg.map(sig),
                rhs_per_run: per(p.rhs_evals),
                jacobians_per_run: per(p.jacobians),
                steps_per_run: per(p.steps),
            })
            .collect(),
    }
}

/// Error (x, log10 °) against cost (y, log10), one series per method.
fn panels(
    w: &WorkPrecision,
    error: fn(&trilimb_analysis::precision::WorkPoint) -> Option<f64>,
    what: &str,
) -> Vec<LinePanel> {
    let mut out = Vec::new();
    let floor = 1e-12;
    for backend in engines_with(|c| !c.methods().is_empty()) {
        for (cost_label, wall) in [
            ("right-hand sides per run", false),
            ("wall ms per run (one core)", true),
        ] {
            let series = Method::ALL
                .iter()
                .map(|&m| {
                    let pts = w
                        .line(backend, m)
                        .into_iter()
                        .filter_map(|p| {
                            let e = error(p)?;
                            let cost = if wall {
                                1e3 * p.wall_s / w.runs.max(1) as f64
                            } else {
                                p.rhs_evals as f64 / w.runs.max(1) as f64
                            };
                            Some((log10_floor(e, floor), cost.max(1e-9).log10()))
                        })
                        .collect();
                    (m.to_string(), pts)
                })
                .collect();
            out.push(LinePanel {
                title: format!(
                    "{} {backend}: {what} vs {}",
                    w.scenario,
                    if wall { "wall time" } else { "work" }
                ),
                labels: ("error (°)", cost_label),
                series,
                levels: vec![],
                levels_match_series: false,
                markers: true,
                axes: (Axis::Log10, Axis::Log10Plain),
                legend_at: SeriesLabelPosition::UpperRight,
            });
        }
    }
    out
}

fn table(w: &WorkPrecision) -> String {
    let runs = w.runs.max(1) as f64;
    let e = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2e}"));
    let rows: Vec<Vec<String>> = w
        .points
        .iter()
        .map(|p| {
            vec![
                esc(&p.backend),
                esc(p.method.as_str()),
                format!("{:.0e}", p.rtol),
                e(p.transient_deg),
                e(p.probe_deg),
                e(p.final_deg),
                format!("{:.0}", p.rhs_evals as f64 / runs),
                format!("{:.1}", p.jacobians as f64 / runs),
                format!("{:.3}", 1e3 * p.wall_s / runs),
                esc(&outcome_text(&p.outcome)),
            ]
        })
        .collect();
    html::table(
        &[
            "backend",
            "method",
            "rtol",
            "transient (°)",
            &format!("at t = {} s (°)", w.probe_time),
            "final (°)",
            "RHS / run",
            "Jacobians / run",
            "ms / run",
            "outcome",
        ],
        &rows,
    )
}

/// The section.
pub(crate) fn precision(ctx: &Context) -> Result<Section, ReportError> {
    let quick = ctx.options.quick;
    // Every engine with trilimb's methods (a fixed-step one has no
    // tolerance to vary, one with its own integrators none of the methods).
    let owned: Vec<Box<dyn Backend>> = trilimb_backends::all_backends()
        .into_iter()
        .filter(|b| !b.capabilities().methods().is_empty())
        .collect();
    let backends: Vec<&dyn Backend> = owned.iter().map(|b| b.as_ref()).collect();
    let settings = PrecisionSettings {
        rtols: if quick {
            vec![1e-3, 1e-6, 1e-9]
        } else {
            PrecisionSettings::default().rtols
        },
        ..PrecisionSettings::default()
    };
    let studies = studies(ctx, &backends, &settings)?;
    let (w1, w2) = (&studies[0], &studies[1]);
    let f1 = FigureFile::new(
        "work_precision_exp1",
        "Work-precision on Exp 1 (3 conditions, 10 s): the largest joint-angle error over the whole transient against a rtol 1e-11 reference of the same backend, against right-hand sides (left) and the time of one run on one core (right); one line per method, points at rtol 1e-3 … 1e-9 (atol 1e-2 of it). Lower left is better.",
    );
    save(
        ctx.dir,
        &f1.name,
        (1400, 1000),
        &LinePanels(panels(w1, |p| p.transient_deg, "transient error")),
    )?;
    let f2 = FigureFile::new(
        "work_precision_exp2",
        "Work-precision on Exp 2 (the first postures of each condition, 30 s): the largest joint-angle error at t = 1 s (mid-transient) against the reference, against right-hand sides (left) and the time of one run on one core (right).",
    );
    save(
        ctx.dir,
        &f2.name,
        (1400, 1000),
        &LinePanels(panels(w2, |p| p.probe_deg, "error at t = 1 s")),
    )?;
    let guard = guard(&backends, w1);
    let mut h = html::para(
        "Each adaptive backend integrates the same scenario with every method at every tolerance, and each point is measured against a tight reference of the same backend (Dopri5 at rtol 1e-11), so that what is measured is the method's error, not the backend's. A point where a run did not finish is listed with its status and has no error; nothing is dropped. The methods: Dopri5 (explicit, written here, allocation-free), Tsit45 (explicit, diffsol), BDF (variable order, diffsol), ESDIRK34 and TR-BDF2 (singly diagonally implicit Runge–Kutta, diffsol) and Rodas5P (a Rosenbrock method with the exact Jacobian, written here). docs/solvers.md explains the defaults.",
    );
    h.push_str(&html::para(&format!(
        "Accuracy guard on each backend's default method at the scenarios' rtol {GUARD_RTOL:e} (Exp 1): the whole transient within {GUARD_TRANSIENT_DEG:e}° of the reference and the end within {GUARD_FINAL_DEG:e}°."
    )));
    h.push_str(&guard_table(&guard));
    h.push_str(&html::figure(&f1));
    h.push_str(&table(w1));
    h.push_str(&html::figure(&f2));
    h.push_str(&table(w2));
    Ok(Section {
        key: "precision",
        title: "Work-precision: every method at every tolerance".into(),
        html: h,
        figures: vec![f1, f2],
        results: crate::results_value(&Results {
            studies: studies.iter().map(record).collect(),
            default_method_guard: guard,
        }),
    })
}

/// The work-precision studies of Exp 1 (every posture) and Exp 2 (its
/// first postures).
fn studies(
    ctx: &Context,
    backends: &[&dyn Backend],
    settings: &PrecisionSettings,
) -> Result<Vec<WorkPrecision>, ReportError> {
    let quick = ctx.options.quick;
    let exp1 = Scenario::builtin("exp1")?;
    let exp2 = Scenario::builtin("exp2")?;
    let mut studies = Vec::new();
    for (sc, postures) in [(&exp1, None), (&exp2, Some(if quick { 2 } else { 5 }))] {
        let t = std::time::Instant::now();
        let w = work_precision(
            sc,
            backends,
            &PrecisionSettings {
                max_postures: postures,
                ..settings.clone()
            },
        )?;
        ctx.time(
            format!("precision.{}", sc.name()),
            t.elapsed().as_secs_f64(),
        );
        for p in &w.points {
            ctx.time(
                format!(
                    "precision.{}.{}.{}.{:e}",
                    sc.name(),
                    p.backend,
                    p.method,
                    p.rtol
                ),
                p.wall_s,
            );
        }
        studies.push(w);
    }
    Ok(studies)
}

/// The accuracy guard on each backend's default method, from Exp 1's study.
fn guard(backends: &[&dyn Backend], w1: &WorkPrecision) -> Vec<GuardRecord> {
    backends
        .iter()
        .filter_map(|b| {
            let m = b.capabilities().default_method()?;
            let p = w1
                .line(b.name(), m)
                .into_iter()
                .find(|p| p.rtol == GUARD_RTOL)?;
            Some(GuardRecord {
                backend: b.name().to_string(),
                method: m,
                rtol: GUARD_RTOL,
                transient_deg: p.transient_deg.map(sig),
                transient_limit_deg: GUARD_TRANSIENT_DEG,
                final_deg: p.final_deg.map(sig),
                final_limit_deg: GUARD_FINAL_DEG,
                within: p.transient_deg.is_some_and(|e| e <= GUARD_TRANSIENT_DEG)
                    && p.final_deg.is_some_and(|e| e <= GUARD_FINAL_DEG),
            })
        })
        .collect()
}

/// The guard's table.
fn guard_table(guard: &[GuardRecord]) -> String {
    let guard_rows: Vec<Vec<String>> = guard
        .iter()
        .map(|g| {
            let e = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2e}"));
            vec![
                esc(&g.backend),
                esc(g.method.as_str()),
                e(g.transient_deg),
                e(g.final_deg),
                if g.within {
                    "within".into()
                } else {
                    "OUTSIDE".into()
                },
            ]
        })
        .collect();
    html::table(
        &[
            "backend",
            "default method",
            "transient (°)",
            "final (°)",
            "guard",
        ],
        &guard_rows,
    )
}
