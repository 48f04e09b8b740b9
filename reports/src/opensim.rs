//! "OpenSim": the field's standard engine on the same limb — Exp 1 at a
//! tight accuracy against the reference, and OpenSim's StaticOptimization
//! beside trilimb's QP over the posture maps of Exp 1 and of the
//! multistable Exp 2 limb, with trilimb's linearisation at OpenSim's
//! answers. Where OpenSim is not set up, the section says how. Every other
//! cross-check picks OpenSim up from the registry by itself.

use crate::plot::{self, FigureFile, save};
use crate::{Context, ReportError, Section, html, rounded};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use trilimb_analysis::statics::{
    LeastEffortComparison, compare_least_effort, default_margin, map_axis, map_targets,
};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, REFERENCE, backend_by_name};

/// The section.
pub(crate) fn opensim(ctx: &Context) -> Result<Section, ReportError> {
    match trilimb_backends::engines::engine(KEY) {
        Some(Ok(engine)) => section(ctx, engine.as_ref()),
        None => Err(unknown(KEY)),
        Some(Err(missing)) => Ok(Section {
            key: "opensim",
            title: "OpenSim".into(),
            html: html::para(&format!(
                "OpenSim 4.6 is not set up on this machine ({}). To add it to every cross-check and to set its StaticOptimization beside trilimb's inverse statics in this section: `{}`, then run the report again.",
                missing.reason, missing.setup
            )),
            figures: vec![],
            results: serde_json::json!({"available": false, "setup": missing.setup}),
        }),
    }
}

/// The engine this section is about (its registry name).
pub(crate) const KEY: &str = "opensim";

fn unknown(name: &str) -> ReportError {
    ReportError::Backend(trilimb_backends::BackendError::Unknown {
        kind: "backend".into(),
        name: name.into(),
        known: trilimb_backends::engine_names().join(", "),
    })
}

/// Exp 1 on OpenSim at one accuracy against a tight reference run.
#[derive(Serialize)]
struct Exp1Record {
    condition: String,
    #[serde(serialize_with = "rounded::value")]
    end_deg: f64,
    #[serde(serialize_with = "rounded::value")]
    max_deg: f64,
    rhs_evals: u64,
    /// Wall time (s), for the page; `timings.json` has it, not
    /// `results.json` (whose bytes repeat).
    #[serde(skip)]
    wall_s: f64,
}

/// One posture map's comparison.
#[derive(Serialize)]
struct MapRecord {
    scenario: &'static str,
    grid: usize,
    postures: usize,
    both_feasible: usize,
    qp_only: usize,
    opensim_only: usize,
    #[serde(serialize_with = "rounded::value")]
    max_difference: f64,
    answered: usize,
    unstable: usize,
    not_settling_back: usize,
    #[serde(serialize_with = "rounded::option")]
    damping_ratio_min: Option<f64>,
    #[serde(serialize_with = "rounded::option")]
    damping_ratio_median: Option<f64>,
    /// Wall times (s), for the page and `timings.json`.
    #[serde(skip)]
    opensim_s: f64,
    #[serde(skip)]
    qp_s: f64,
}

#[derive(Serialize)]
struct Results {
    available: bool,
    accuracy: f64,
    exp1: Vec<Exp1Record>,
    maps: Vec<MapRecord>,
}

/// The map's postures: joints 1–2 over a `k` × `k` grid, the others at
/// π (as the statics section's map).
fn postures(sc: &Scenario, k: usize) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let model = sc.model();
    let (xs, ys) = (map_axis(model, 0, k), map_axis(model, 1, k));
    let all = map_targets(&vec![PI; model.n()], [(0, &xs), (1, &ys)]);
    (xs, ys, all)
}

fn map_record(scenario: &'static str, grid: usize, c: &LeastEffortComparison) -> MapRecord {
    let (answered, unstable, unsettled) = c.unstable_and_unsettled();
    let mut zetas: Vec<f64> = c
        .rows
        .iter()
        .filter_map(|r| r.at_engine.map(|b| b.damping_ratio))
        .collect();
    zetas.sort_by(f64::total_cmp);
    MapRecord {
        scenario,
        grid,
        postures: c.rows.len(),
        both_feasible: c.both().count(),
        qp_only: c.qp_only(),
        opensim_only: c.engine_only(),
        max_difference: c.max_difference(),
        answered,
        unstable,
        not_settling_back: unsettled,
        damping_ratio_min: zetas.first().copied(),
        damping_ratio_median: zetas.get(zetas.len() / 2).copied(),
        opensim_s: c.engine_s,
        qp_s: c.qp_s,
    }
}

/// Both maps, coloured by the damping ratio of OpenSim's answer.
struct Maps(Vec<(String, Vec<f64>, Vec<f64>, LeastEffortComparison)>);

plot::drawable!(Maps => draw_maps);

fn draw_maps<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &Maps) -> plot::DrawResult
where
    DB::ErrorType: 'static,
{
    let (panels, key) = root.split_horizontally(root.dim_in_pixel().0 * 5 / 6);
    let areas = panels.split_evenly((1, m.0.len()));
    let top =
        m.0.iter()
            .flat_map(|(_, _, _, c)| c.rows.iter().filter_map(|r| r.at_engine))
            .map(|b| b.damping_ratio)
            .fold(0.0, f64::max)
            .max(1e-3);
    for (area, (title, xs, ys, c)) in areas.iter().zip(&m.0) {
        let deg = |v: &[f64]| v.iter().map(|x| x.to_degrees()).collect::<Vec<_>>();
        let (xd, yd) = (deg(xs), deg(ys));
        let dx = (xd[xd.len() - 1] - xd[0]) / (xd.len() - 1) as f64;
        let dy = (yd[yd.len() - 1] - yd[0]) / (yd.len() - 1) as f64;
        let mut chart = plot::chart(
            area,
            title,
            xd[0] - dx / 2.0..xd[xd.len() - 1] + dx / 2.0,
            yd[0] - dy / 2.0..yd[yd.len() - 1] + dy / 2.0,
            ("joint 1 (°)", "joint 2 (°)"),
        )?;
        chart.draw_series(c.rows.iter().map(|r| {
            let (x, y) = (r.theta[0].to_degrees(), r.theta[1].to_degrees());
            let colour = match r.at_engine {
                None => RGBColor(235, 235, 235),
                Some(b) if !b.stable => RGBColor(200, 30, 30),
                Some(b) if !b.settles_back => RGBColor(250, 170, 60),
                Some(b) => shade(b.damping_ratio / top),
            };
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                colour.filled(),
            )
        }))?;
    }
    let rows = key.split_evenly((9, 1));
    let entries = [
        ("no answer".to_string(), RGBColor(235, 235, 235)),
        ("unstable".to_string(), RGBColor(200, 30, 30)),
        ("does not settle".to_string(), RGBColor(250, 170, 60)),
        ("ζ = 0".to_string(), shade(0.0)),
        (format!("ζ = {:.2}", top / 2.0), shade(0.5)),
        (format!("ζ = {top:.2}"), shade(1.0)),
    ];
    for (k, (label, col)) in entries.iter().enumerate() {
        let a = &rows[k + 1];
        a.draw(&Rectangle::new([(10, 8), (34, 28)], col.filled()))?;
        a.draw(&Text::new(label.as_str(), (42, 10), plot::font(14)))?;
    }
    Ok(())
}

/// A blue shade for a damping ratio's share `u` of the largest: light at
/// 0, dark at 1 (apart from the red and orange of the failures).
fn shade(u: f64) -> RGBColor {
    let u = u.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * u).round() as u8;
    RGBColor(lerp(215.0, 20.0), lerp(230.0, 60.0), lerp(245.0, 140.0))
}

/// Ipopt's iterations per posture on the maps. Every answer that
/// converges on them does so within 150, and is the same as with
/// OpenSim's 1000 (docs/backends.md, "Static optimisation"); the
/// infeasible postures stop sooner (one of Exp 1's took 26 s at 1000).
const MAP_ITERATIONS: &str = "200";

fn section(ctx: &Context, engine: &dyn Backend) -> Result<Section, ReportError> {
    let accuracy = 1e-10;
    let tight = engine.with_setting("accuracy", "1e-10")?;
    let for_maps = engine.with_setting("max-iterations", MAP_ITERATIONS)?;
    let reference = backend_by_name(REFERENCE).ok_or_else(|| unknown(REFERENCE))?;
    let exp1_rows = exp1_rows(ctx, tight.as_ref(), reference.as_ref())?;
    let grid = if ctx.options.quick { 8 } else { 16 };
    let mut maps = Vec::new();
    let mut records = Vec::new();
    for (name, title) in [
        ("exp1", "Exp 1 limb (joint 3 at 180°)"),
        ("exp2", "Exp 2 limb, multistable (joint 3 at 180°)"),
    ] {
        let sc = Scenario::builtin(name)?;
        let (xs, ys, all) = postures(&sc, grid);
        let t = std::time::Instant::now();
        let c = compare_least_effort(
            sc.model(),
            for_maps.as_ref(),
            &all,
            default_margin(sc.model()),
        )?;
        ctx.time(format!("opensim.statics.{name}"), t.elapsed().as_secs_f64());
        ctx.time(format!("opensim.statics.{name}.opensim"), c.engine_s);
        ctx.time(format!("opensim.statics.{name}.qp"), c.qp_s);
        records.push(map_record(name, grid, &c));
        maps.push((title.to_string(), xs, ys, c));
    }
    let f = FigureFile::new(
        "opensim_statics",
        &format!(
            "OpenSim's StaticOptimization over {grid} × {grid} targets of joints 1 and 2 (joint 3 at 180°), each cell its least-effort answer judged by trilimb's linearisation: no answer (the posture cannot be held), unstable, stable but not settling back from a 1° release, or stable with the least damping ratio ζ of its modes (colour)."
        ),
    );
    save(ctx.dir, &f.name, (1300, 560), &Maps(maps))?;
    let mut h = html::para(&format!(
        "OpenSim 4.6 runs the same limb: pin joints, each joint's Voigt pair as one expression-based coordinate force written from the muscles' parameters, integrated by its Manager (Runge–Kutta–Merson) through a Python worker (docs/backends.md). It is in every cross-check above. Here, Exp 1 at accuracy {accuracy:e} against `{REFERENCE}` at rtol 1e-12:"
    ));
    h.push_str(&exp1_table(&exp1_rows));
    h.push_str(&html::para(&format!(
        "Static optimisation, as biomechanics does it: OpenSim's StaticOptimization (an AnalyzeTool with two CoordinateActuators per joint whose optimal force is the pair's r·Fmax·fl at the posture, exact for Voigt muscles at rest) finds the least-effort activations that hold each target, with {MAP_ITERATIONS} Ipopt iterations per target (`opensim@max-iterations`; OpenSim's 1000 give the same answers on these maps). trilimb's QP with the effort aim and no stability constraint answers the same question; the table sets them side by side, and judges OpenSim's answers by trilimb's linearisation and by releasing the limb 1° off each joint.",
    )));
    h.push_str(&maps_table(&records));
    h.push_str(&html::figure(&f));
    let unstable: usize = records
        .iter()
        .map(|r| r.unstable + r.not_settling_back)
        .sum();
    h.push_str(&html::para(&if unstable == 0 {
        "Finding: on these maps every least-effort answer is stable and the limb settles back to it, on the multistable Exp 2 limb too. Least effort activates one muscle of each pair, and the Exp 2 limb is multistable only under co-contraction (docs/model.md §5), so the stability constraint of trilimb's statics adds nothing here. What least effort gives up is damping: its least damping ratios are the table's, where Exp 1's medium, strong and extreme co-contraction hold the same posture with 0.16, 0.40 and 0.63 (`trilimb linearize exp1 --condition …`); the aims `cocontraction=` and `damping=` buy damping at the cost of activation (the statics section's examples).".to_string()
    } else {
        format!(
            "Finding: {unstable} of OpenSim's least-effort answers are unstable or do not settle back; `trilimb statics --target … --compare-with opensim` shows one posture, and the QP's stability constraint the activation it costs."
        )
    }));
    Ok(Section {
        key: "opensim",
        title: "OpenSim".into(),
        html: h,
        figures: vec![f],
        results: crate::results_value(&Results {
            available: true,
            accuracy,
            exp1: exp1_rows,
            maps: records,
        }),
    })
}

/// Exp 1 on OpenSim at its tight accuracy (`tight`) against the reference
/// at rtol 1e-12, per condition.
fn exp1_rows(
    ctx: &Context,
    tight: &dyn Backend,
    reference: &dyn Backend,
) -> Result<Vec<Exp1Record>, ReportError> {
    let exp1 = Scenario::builtin("exp1")?;
    let mut exp1_rows = Vec::new();
    for c in exp1.conditions() {
        let mut run = exp1.run(&c.name)?;
        let ours = tight.simulate(exp1.model(), &run)?;
        run.solver.adaptive.rtol = 1e-12;
        run.solver.adaptive.atol = 1e-14;
        let exact = reference.simulate(exp1.model(), &run)?;
        ctx.time(format!("opensim.exp1.{}", c.name), ours.cost.wall_s);
        let diff = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                .to_degrees()
        };
        exp1_rows.push(Exp1Record {
            condition: c.name.clone(),
            end_deg: diff(&ours.final_state.theta, &exact.final_state.theta),
            max_deg: if ours.time == exact.time {
                diff(&ours.theta, &exact.theta)
            } else {
                f64::NAN
            },
            wall_s: ours.cost.wall_s,
            rhs_evals: ours.cost.rhs_evals,
        });
    }
    Ok(exp1_rows)
}

/// The table of [`exp1_rows`].
fn exp1_table(exp1_rows: &[Exp1Record]) -> String {
    html::table(
        &[
            "condition",
            "final posture (°)",
            "largest over the run (°)",
            "OpenSim wall (s)",
            "right-hand sides",
        ],
        &exp1_rows
            .iter()
            .map(|r| {
                vec![
                    r.condition.clone(),
                    format!("{:.2e}", r.end_deg),
                    format!("{:.2e}", r.max_deg),
                    format!("{:.3}", r.wall_s),
                    r.rhs_evals.to_string(),
                ]
            })
            .collect::<Vec<_>>(),
    )
}

/// The table of the statics maps' records.
fn maps_table(records: &[MapRecord]) -> String {
    html::table(
        &[
            "limb",
            "targets",
            "both hold",
            "only the QP / only OpenSim",
            "largest activation difference",
            "OpenSim's answers unstable",
            "not settling back",
            "least / median ζ",
            "OpenSim / QP time (s)",
        ],
        &records
            .iter()
            .map(|r| {
                let z = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.3}"));
                vec![
                    r.scenario.to_string(),
                    r.postures.to_string(),
                    r.both_feasible.to_string(),
                    format!("{} / {}", r.qp_only, r.opensim_only),
                    format!("{:.1e}", r.max_difference),
                    format!("{} of {}", r.unstable, r.answered),
                    format!("{} of {}", r.not_settling_back, r.answered),
                    format!("{} / {}", z(r.damping_ratio_min), z(r.damping_ratio_median)),
                    format!("{:.2} / {:.3}", r.opensim_s, r.qp_s),
                ]
            })
            .collect::<Vec<_>>(),
    )
}
