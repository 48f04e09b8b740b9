//! The paper's figures 2–7, regenerated from the built-in scenarios, each
//! beside the values the paper printed.

use crate::crosscheck::Runs;
use crate::html::{self, Published, esc};
use crate::plot::{
    self, Chart, DrawResult, Segment, Series, colour, font, legend, linspace, ramp, range_of, save,
};
use crate::{Context, FigureFile, ReportError, Section, degs, sig, sigs};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use trilimb_analysis::bifurcation::{
    ContinuationReport, CuspReport, JointReport, PathReport, continuation_report, joint_report,
};
use trilimb_analysis::equilibria::{Equilibrium, joint_equilibria};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LimbModel, LimbState, Reduced, Trajectory};
use trilimb_muscles::curves::{default_kl, force_length, force_velocity, parallel_elastic};

plot::drawable!(
    Fig2 => draw_fig2,
    Panels => draw_panels,
    Grid => draw_grid,
    Fig5 => draw_fig5,
    StickGrid => draw_stick_grid,
);

// ---------------------------------------------------------------- Fig 2 --

struct Fig2 {
    x: Vec<f64>,
    fl: Vec<f64>,
    fpe: Vec<f64>,
    v: Vec<f64>,
    fv: Vec<f64>,
    x0: f64,
    range: (f64, f64),
}

fn draw_fig2<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &Fig2) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    let mut c = plot::chart(
        &left,
        "B: force-length (CE) and parallel elastic (PE)",
        d.range.0..d.range.1,
        0.0..1.6,
        ("muscle length x (rad)", "force / Fmax"),
    )?;
    c.draw_series(LineSeries::new(
        d.x.iter().zip(&d.fl).map(|(&x, &f)| (x, f)),
        colour(0).stroke_width(2),
    ))?
    .label("fl(x), CE")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], colour(0).stroke_width(2)));
    c.draw_series(LineSeries::new(
        d.x.iter()
            .zip(&d.fpe)
            .filter(|(_, f)| **f <= 1.6)
            .map(|(&x, &f)| (x, f)),
        colour(2).stroke_width(2),
    ))?
    .label("fpe(x), PE")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], colour(2).stroke_width(2)));
    c.draw_series(std::iter::once(PathElement::new(
        [(d.x0, 0.0), (d.x0, 1.6)],
        RGBColor(150, 150, 150).stroke_width(1),
    )))?;
    legend(&mut c, SeriesLabelPosition::UpperLeft)?;
    let mut c = plot::chart(
        &right,
        "C: force-velocity (CE)",
        d.v[0]..d.v[d.v.len() - 1],
        0.0..1.4,
        ("lengthening velocity v (rad/s)", "fv(v)"),
    )?;
    c.draw_series(LineSeries::new(
        d.v.iter().zip(&d.fv).map(|(&x, &f)| (x, f)),
        colour(1).stroke_width(2),
    ))?;
    c.draw_series(std::iter::once(PathElement::new(
        [(d.v[0], 1.0), (d.v[d.v.len() - 1], 1.0)],
        RGBColor(150, 150, 150).stroke_width(1),
    )))?;
    Ok(())
}

/// Fig 2: the muscle curves of docs/model.md §1 for Fig 3's muscle.
pub(crate) fn fig2(ctx: &Context) -> Result<Section, ReportError> {
    let sc = Scenario::builtin("fig3")?;
    let x0 = sc.field_value("muscles.theta0")?;
    let lo = sc.field_value("muscles.theta_min")?;
    let hi = sc.field_value("muscles.theta_max")?;
    let kpe = sc.field_value("muscles.kpe")?;
    let kv = sc.field_value("muscles.kv")?;
    let kl = default_kl();
    let x: Vec<f64> = linspace(lo, hi, 401)[..400].to_vec();
    let fl: Vec<f64> = x.iter().map(|&x| force_length(x, x0, kl).0).collect();
    let fpe: Vec<f64> = x
        .iter()
        .map(|&x| parallel_elastic(x, kpe, lo, hi).0)
        .collect();
    let v = linspace(-3.0, 3.0, 241);
    let fv: Vec<f64> = v.iter().map(|&v| force_velocity(v, kv).0).collect();
    let d = Fig2 {
        x,
        fl,
        fpe,
        v,
        fv,
        x0,
        range: (lo, hi),
    };
    let f = FigureFile::new(
        "fig2",
        "Fig 2B–C: the force-length curve fl (Gaussian, width kl = −π²/ln 0.1), the parallel elastic curve fpe (hyperbolic, singular at xmax) and the force-velocity curve fv = coth(1)·tanh(exp(kv·v)), for Fig 3's muscle (x0 = π, range (0, 2π), kpe = 0.1, kv = 2).",
    );
    save(ctx.dir, &f.name, (1200, 460), &d)?;
    let mut h = html::para(
        "The Voigt muscle's curves (docs/model.md §1), dimensionless multiples of Fmax. Panel A of the paper is a schematic and is not redrawn.",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::table(
        &["quantity", "value"],
        &[
            vec![
                "fl(x0)".into(),
                format!("{:.6}", force_length(x0, x0, kl).0),
            ],
            vec![
                "fl(x0 ± π)".into(),
                format!("{:.6}", force_length(x0 + std::f64::consts::PI, x0, kl).0),
            ],
            vec!["fv(0)".into(), format!("{:.6}", force_velocity(0.0, kv).0)],
            vec![
                "fv(+∞) = coth 1".into(),
                format!("{:.6}", trilimb_muscles::curves::COTH_1),
            ],
            vec![
                "fpe(x0)".into(),
                format!("{:.6}", parallel_elastic(x0, kpe, lo, hi).0),
            ],
        ],
    ));
    Ok(Section {
        key: "fig2",
        title: "Fig 2: muscle curves".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "muscle": {"x0": sig(x0), "xmin": sig(lo), "xmax": sig(hi), "kpe": kpe, "kv": kv, "kl": sig(kl)},
            "fl_at_x0": sig(force_length(x0, x0, kl).0),
            "fl_at_x0_plus_pi": sig(force_length(x0 + std::f64::consts::PI, x0, kl).0),
            "fv_at_0": sig(force_velocity(0.0, kv).0),
            "fpe_at_x0": sig(parallel_elastic(x0, kpe, lo, hi).0),
            "force_length": {"x": sigs(&d.x), "fl": sigs(&d.fl), "fpe": sigs(&d.fpe)},
            "force_velocity": {"v": sigs(&d.v), "fv": sigs(&d.fv)},
        }),
    })
}

// ------------------------------------------------------ phase portraits --

/// One condition's phase portrait of a one-joint scenario.
struct Portrait {
    title: String,
    /// (θ°, ω) per trajectory.
    trajectories: Vec<Vec<(f64, f64)>>,
    /// The ω-nullcline: segments in (θ°, ω).
    nullcline: Vec<Segment>,
    /// (θ°, stable).
    equilibria: Vec<(f64, bool)>,
    omega_range: (f64, f64),
    theta_range: (f64, f64),
}

/// The ω-nullcline `τ(θ, ω) = 0` of joint 0 over a grid, in (θ°, ω).
fn nullcline(
    model: &LimbModel,
    act: [f64; 2],
    theta_range: (f64, f64),
    omega_range: (f64, f64),
) -> Vec<Segment> {
    let pair = &model.joints()[0];
    let (lo, hi) = pair.joint_range();
    let eps = 1e-3 * (hi - lo);
    let ts = linspace(
        theta_range.0.to_radians().max(lo + eps),
        theta_range.1.to_radians().min(hi - eps),
        241,
    );
    let ws = linspace(omega_range.0, omega_range.1, 161);
    let f: Vec<Vec<f64>> = ws
        .iter()
        .map(|&w| {
            ts.iter()
                .map(|&t| pair.torque(t, w, act, [&[], &[]]))
                .collect()
        })
        .collect();
    plot::zero_contour(&ts, &ws, &f)
        .into_iter()
        .map(|[a, b]| [(a.0.to_degrees(), a.1), (b.0.to_degrees(), b.1)])
        .collect()
}

fn simulate_from(
    sc: &Scenario,
    condition: &str,
    theta: f64,
    duration: f64,
) -> Result<Trajectory, ReportError> {
    let mut run = sc.run(condition)?;
    run.initial = LimbState::at_rest(vec![theta]);
    run.duration = duration;
    Ok(Reduced.simulate(sc.model(), &run)?)
}

fn portrait(
    sc: &Scenario,
    condition: &str,
    title: String,
    starts_deg: &[f64],
    duration: f64,
    theta_range: (f64, f64),
) -> Result<(Portrait, Vec<Equilibrium>), ReportError> {
    let act = sc.condition(condition)?.schedule.at(0.0);
    let trajs: Vec<Trajectory> = starts_deg
        .par_iter()
        .map(|&t| simulate_from(sc, condition, t.to_radians(), duration))
        .collect::<Result<_, _>>()?;
    let trajectories: Vec<Vec<(f64, f64)>> = trajs
        .iter()
        .map(|t| {
            (0..t.len())
                .map(|k| (t.theta_at(k)[0].to_degrees(), t.omega_at(k)[0]))
                .collect()
        })
        .collect();
    let w = trajectories
        .iter()
        .flatten()
        .map(|p| p.1.abs())
        .fold(0.05, f64::max)
        * 1.15;
    let eq = joint_equilibria(sc.model(), &act)?;
    let p = Portrait {
        title,
        nullcline: nullcline(sc.model(), act[0], theta_range, (-w, w)),
        trajectories,
        equilibria: eq
            .iter()
            .map(|e| (e.theta[0].to_degrees(), e.is_stable()))
            .collect(),
        omega_range: (-w, w),
        theta_range,
    };
    Ok((p, eq))
}

fn draw_portrait<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Portrait) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut c = plot::chart(
        area,
        &p.title,
        p.theta_range.0..p.theta_range.1,
        p.omega_range.0..p.omega_range.1,
        ("joint angle θ (°)", "ω (rad/s)"),
    )?;
    nullcline_series(&mut c, &p.nullcline, RGBColor(200, 30, 30), "ω-nullcline")?;
    for (i, t) in p.trajectories.iter().enumerate() {
        let s = c.draw_series(LineSeries::new(
            t.iter().copied(),
            colour(i).stroke_width(2),
        ))?;
        if i == 0 {
            s.label("trajectories").legend(|(x, y)| {
                PathElement::new([(x, y), (x + 18, y)], colour(0).stroke_width(2))
            });
        }
    }
    equilibrium_marks(&mut c, p.equilibria.iter().map(|&(t, s)| (t, 0.0, s)))?;
    legend(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

fn nullcline_series<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    segments: &[Segment],
    col: RGBColor,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    c.draw_series(
        segments
            .iter()
            .map(|s| PathElement::new(vec![s[0], s[1]], col.stroke_width(2))),
    )?
    .label(label)
    .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    Ok(())
}

/// Stable equilibria as filled black dots, unstable ones as open circles.
fn equilibrium_marks<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    points: impl Iterator<Item = (f64, f64, bool)>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    c.draw_series(points.map(|(x, y, stable)| {
        if stable {
            Circle::new((x, y), 5, BLACK.filled())
        } else {
            Circle::new((x, y), 5, BLACK.stroke_width(2))
        }
    }))?;
    Ok(())
}

struct Panels(Vec<Portrait>);

fn draw_panels<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &Panels) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let areas = root.split_evenly((1, p.0.len()));
    for (a, q) in areas.iter().zip(&p.0) {
        draw_portrait(a, q)?;
    }
    Ok(())
}

fn eig_json(e: &Equilibrium) -> serde_json::Value {
    json!({
        "angle_deg": degs(&e.theta),
        "stable": e.is_stable(),
        "stability": e.stability.as_str(),
        "eigenvalues": e.eigenvalues.iter().map(|l| [sig(l.re), sig(l.im)]).collect::<Vec<_>>(),
    })
}

// ---------------------------------------------------------------- Fig 3 --

/// Fig 3: the isolated joint's phase portraits under 0, 25 and 50 %
/// co-contraction, with their eigenvalues.
pub(crate) fn fig3(ctx: &Context) -> Result<Section, ReportError> {
    let sc = Scenario::builtin("fig3")?;
    let published = [
        ("a0", "0", "0.174"),
        ("a0.25", "-0.0657", "0.161"),
        ("a0.5", "-0.1314", "0.114"),
    ];
    let duration = sc.simulation().duration;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut cond_json = serde_json::Map::new();
    for (k, (name, re, im)) in published.iter().enumerate() {
        let (mut p, eq) = portrait(
            &sc,
            name,
            String::new(),
            &[90.0, 130.0, 160.0],
            duration,
            (60.0, 300.0),
        )?;
        let e = &eq[0];
        let l = e.eigenvalues[0];
        p.title = format!(
            "{}: aA = aB = {}, λ = {}",
            ["A", "B", "C"][k],
            &name[1..],
            html::complex(l.re, l.im).replace("0.00000 ± ", "±")
        );
        rows.push(Published::new(format!("{name}: Re λ"), re, l.re));
        rows.push(Published::new(format!("{name}: |Im λ|"), im, l.im.abs()));
        cond_json.insert(
            name.to_string(),
            json!({"equilibria": eq.iter().map(eig_json).collect::<Vec<_>>()}),
        );
        panels.push(p);
    }
    let f = FigureFile::new(
        "fig3",
        "Fig 3: phase portraits of the isolated joint (identical muscles) under 0, 25 and 50 % co-contraction, from θ = 90°, 130° and 160° at rest: closed orbits without co-contraction, spirals with it. Red: the ω-nullcline; the equilibrium at 180° is filled where asymptotically stable, open where not (a centre without co-contraction).",
    );
    save(ctx.dir, &f.name, (1500, 470), &Panels(panels))?;
    let mut h = html::para(
        "Co-contraction adds damping to the joint without moving its equilibrium (θ = 180°). The eigenvalues of the linearisation at the equilibrium, against the values printed in the paper's text:",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::published_table(&rows));
    let differ: Vec<&Published> = rows.iter().filter(|r| !r.agrees()).collect();
    for r in &differ {
        h.push_str(&html::differs(&format!(
            "{}: the paper's text prints {}, we get {:.5}, which rounds to {:.4} (the value docs/model.md §3 gives). The difference is in the last printed digit, consistent with the paper truncating rather than rounding.",
            r.quantity, r.printed, r.ours, r.ours
        )));
    }
    Ok(Section {
        key: "fig3",
        title: "Fig 3: co-contraction damps the isolated joint".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "conditions": cond_json,
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}

// ---------------------------------------------------------------- Fig 4 --

struct Family {
    title: String,
    /// (parameter value, nullcline segments).
    curves: Vec<(f64, Vec<Segment>)>,
    label: &'static str,
    theta_range: (f64, f64),
    omega_range: (f64, f64),
}

fn draw_family<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &Family) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut c = plot::chart(
        area,
        &f.title,
        f.theta_range.0..f.theta_range.1,
        f.omega_range.0..f.omega_range.1,
        ("joint angle θ (°)", "ω on the nullcline (rad/s)"),
    )?;
    for (k, (a, segs)) in f.curves.iter().enumerate() {
        let col = ramp(*a);
        let s = c.draw_series(
            segs.iter()
                .map(move |s| PathElement::new(vec![s[0], s[1]], col.stroke_width(2))),
        )?;
        if k == 0 || k + 1 == f.curves.len() {
            s.label(format!("{} = {a:.1}", f.label))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
        }
    }
    c.draw_series(std::iter::once(PathElement::new(
        [(f.theta_range.0, 0.0), (f.theta_range.1, 0.0)],
        BLACK.stroke_width(1),
    )))?;
    legend(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

struct Bifurcation {
    title: String,
    xlabel: &'static str,
    /// Per branch: runs of (x, θ°) of one stability.
    runs: Vec<(bool, Vec<(f64, f64)>)>,
    /// (x, θ°, label).
    special: Vec<(f64, f64, String)>,
    x_range: (f64, f64),
    theta_range: (f64, f64),
}

fn bifurcation(
    path: &PathReport,
    x_of: impl Fn(&trilimb_analysis::bifurcation::PathPoint) -> f64,
    title: String,
    xlabel: &'static str,
) -> Bifurcation {
    let mut runs: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    for b in &path.branches {
        let mut current: Option<(bool, Vec<(f64, f64)>)> = None;
        for p in &b.points {
            let pt = (x_of(p), p.theta[0].to_degrees());
            match current.as_mut() {
                Some((s, v)) if *s == p.stable => v.push(pt),
                Some((_, v)) => {
                    v.push(pt);
                    let done = current.take().expect("current run");
                    runs.push(done);
                    current = Some((p.stable, vec![pt]));
                }
                None => current = Some((p.stable, vec![pt])),
            }
        }
        runs.extend(current);
    }
    let mut special: Vec<(f64, f64, String)> = path
        .branch_points
        .iter()
        .map(|p| (x_of(p), p.theta[0].to_degrees(), "BP".to_string()))
        .collect();
    special.extend(
        path.limit_points
            .iter()
            .map(|p| (x_of(p), p.theta[0].to_degrees(), "LP".to_string())),
    );
    let theta_range = {
        let r = range_of(runs.iter().flat_map(|r| r.1.iter().map(|p| p.1)));
        (r.start, r.end)
    };
    Bifurcation {
        title,
        xlabel,
        runs,
        special,
        x_range: (0.0, 1.0),
        theta_range,
    }
}

fn draw_bifurcation<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    b: &Bifurcation,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut c = plot::chart(
        area,
        &b.title,
        b.x_range.0..b.x_range.1,
        b.theta_range.0..b.theta_range.1,
        (b.xlabel, "equilibrium θ (°)"),
    )?;
    let (mut stable_labelled, mut unstable_labelled) = (false, false);
    for (stable, pts) in &b.runs {
        if *stable {
            let s = c.draw_series(LineSeries::new(
                pts.iter().copied(),
                colour(0).stroke_width(3),
            ))?;
            if !stable_labelled {
                s.label("stable").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], colour(0).stroke_width(3))
                });
                stable_labelled = true;
            }
        } else {
            let s = c.draw_series(DashedLineSeries::new(
                pts.iter().copied(),
                6,
                4,
                colour(1).stroke_width(2),
            ))?;
            if !unstable_labelled {
                s.label("unstable").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], colour(1).stroke_width(2))
                });
                unstable_labelled = true;
            }
        }
    }
    c.draw_series(
        b.special
            .iter()
            .map(|(x, y, _)| EmptyElement::at((*x, *y)) + Circle::new((0, 0), 6, RED.filled())),
    )?;
    c.draw_series(b.special.iter().map(|(x, y, l)| {
        EmptyElement::at((*x, *y))
            + Text::new(
                format!("{l} {x:.3}"),
                if *x > 0.8 { (-80, -22) } else { (8, -18) },
                font(13).color(&RED),
            )
    }))?;
    legend(&mut c, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

enum Panel {
    Portrait(Portrait),
    Family(Family),
    Bifurcation(Bifurcation),
}

struct Grid {
    cols: usize,
    panels: Vec<Panel>,
}

fn draw_grid<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, g: &Grid) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let rows = g.panels.len().div_ceil(g.cols);
    let areas = root.split_evenly((rows, g.cols));
    for (a, p) in areas.iter().zip(&g.panels) {
        match p {
            Panel::Portrait(q) => draw_portrait(a, q)?,
            Panel::Family(f) => draw_family(a, f)?,
            Panel::Bifurcation(b) => draw_bifurcation(a, b)?,
        }
    }
    Ok(())
}

fn family(
    model: &LimbModel,
    title: String,
    label: &'static str,
    acts: Vec<(f64, [f64; 2])>,
) -> Family {
    let theta_range = (20.0, 340.0);
    let omega_range = (-0.6, 0.6);
    Family {
        title,
        curves: acts
            .par_iter()
            .map(|&(a, act)| (a, nullcline(model, act, theta_range, omega_range)))
            .collect(),
        label,
        theta_range,
        omega_range,
    }
}

/// Fig 4: bistability of the asymmetric joint.
pub(crate) fn fig4(ctx: &Context) -> Result<Section, ReportError> {
    let sc = Scenario::builtin("fig4")?;
    let model = sc.model();
    let duration = sc.simulation().duration;
    let starts = [40.0, 100.0, 150.0, 175.0, 185.0, 210.0, 260.0, 320.0];
    let (pa, eq_bal) = portrait(
        &sc,
        "balanced",
        "A: aA = aB = 0.5".into(),
        &starts,
        duration,
        (20.0, 340.0),
    )?;
    let (pd, eq_imb) = portrait(
        &sc,
        "imbalanced",
        "D: aA = 0, aB = 0.5".into(),
        &starts,
        duration,
        (20.0, 340.0),
    )?;
    let tenths: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
    let fb = family(
        model,
        "B: nullclines, aA = aB = a".into(),
        "a",
        tenths.iter().map(|&a| (a, [a, a])).collect(),
    );
    let fe = family(
        model,
        "E: nullclines, aB = 0.5".into(),
        "aA",
        tenths.iter().map(|&a| (a, [a, 0.5])).collect(),
    );
    let report: JointReport = joint_report(&sc)?;
    let imb = report.imbalanced.first().ok_or_else(|| ReportError::Plot {
        figure: "fig4".into(),
        message: "the fig4 scenario has no imbalanced path".into(),
    })?;
    let bc = bifurcation(
        &report.balanced,
        |p| p.activation[0][0],
        "C: pitchfork along aA = aB = a".into(),
        "co-contraction a",
    );
    let bf = bifurcation(
        imb,
        |p| p.activation[0][0],
        "F: folds along aA, aB = 0.5".into(),
        "flexor activation aA",
    );
    let f = FigureFile::new(
        "fig4",
        "Fig 4: the joint with asymmetric muscles (x0 = π − 1). A, D: phase portraits with the ω-nullcline (red) and equilibria (dots stable, circles unstable). B, E: ω-nullclines for activations 0 to 1 in steps of 0.1 (light blue to dark red). C: the pitchfork at the branch point BP. F: the folds LP that bound the bistable range of aA.",
    );
    let grid = Grid {
        cols: 3,
        panels: vec![
            Panel::Portrait(pa),
            Panel::Family(fb),
            Panel::Bifurcation(bc),
            Panel::Portrait(pd),
            Panel::Family(fe),
            Panel::Bifurcation(bf),
        ],
    };
    save(ctx.dir, &f.name, (1500, 940), &grid)?;
    let bp = report
        .balanced
        .branch_points
        .first()
        .map(|p| p.activation[0][0]);
    let lps: Vec<f64> = imb
        .limit_points
        .iter()
        .map(|p| p.activation[0][0])
        .collect();
    let mut rows = Vec::new();
    let printed_bal = ["76", "180", "284"];
    for (e, printed) in eq_bal.iter().zip(printed_bal) {
        rows.push(Published::new(
            format!("A: equilibrium ({})", e.stability.as_str()),
            printed,
            e.theta[0].to_degrees(),
        ));
    }
    if let Some(e) = eq_imb.first() {
        rows.push(Published::new(
            "D: the one equilibrium (°)",
            "292",
            e.theta[0].to_degrees(),
        ));
    }
    if let Some(a) = bp {
        rows.push(Published::new("C: branch point a", "0.17", a));
    }
    for (lp, printed) in lps.iter().zip(["0.338", "0.998"]) {
        rows.push(Published::new("F: limit point aA", printed, *lp));
    }
    let mut h = html::para(
        "With both muscles' force-length optima shifted by 1 rad, balanced co-contraction above the branch point splits the joint's one equilibrium into two stable ones flanking an unstable one (a supercritical pitchfork); with aB held at 0.5, the bistable range of aA is bounded by two folds.",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::published_table(&rows));
    if eq_bal.len() != 3 || eq_imb.len() != 1 {
        h.push_str(&html::differs(&format!(
            "the paper has 3 equilibria at aA = aB = 0.5 and 1 at aA = 0, aB = 0.5; we find {} and {}.",
            eq_bal.len(),
            eq_imb.len()
        )));
    }
    Ok(Section {
        key: "fig4",
        title: "Fig 4: asymmetric muscles make the joint bistable".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "balanced": {"equilibria": eq_bal.iter().map(eig_json).collect::<Vec<_>>()},
            "imbalanced": {"equilibria": eq_imb.iter().map(eig_json).collect::<Vec<_>>()},
            "branch_point_a": bp.map(sig),
            "limit_points_aA": sigs(&lps),
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}

// ---------------------------------------------------------------- Fig 5 --

struct Fig5 {
    folds: Vec<Vec<(f64, f64)>>,
    cusp: Option<(f64, f64)>,
    conditions: Vec<(String, f64, f64)>,
    curve: Vec<(f64, f64)>,
    minimum: Option<(f64, f64)>,
    paper_points: Vec<(String, f64, f64)>,
}

fn draw_fig5<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &Fig5) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    let mut c = plot::chart(
        &left,
        "A: bistability map, x0 = π − 1",
        0.0..1.0,
        0.0..1.0,
        ("flexor activation aA", "extensor activation aB"),
    )?;
    for (k, f) in d.folds.iter().enumerate() {
        let s = c.draw_series(LineSeries::new(
            f.iter().copied(),
            colour(0).stroke_width(2),
        ))?;
        if k == 0 {
            s.label("fold curves (bistable inside)").legend(|(x, y)| {
                PathElement::new([(x, y), (x + 18, y)], colour(0).stroke_width(2))
            });
        }
    }
    c.draw_series(DashedLineSeries::new(
        [(0.0, 0.0), (1.0, 1.0)],
        3,
        5,
        BLACK.stroke_width(1),
    ))?
    .label("aA = aB")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(1)));
    if let Some((a, b)) = d.cusp {
        c.draw_series([Circle::new((a, b), 6, RED.filled())])?;
        c.draw_series([Text::new(
            format!("CP {a:.3}"),
            (a + 0.03, b - 0.01),
            font(13).color(&RED),
        )])?;
    }
    c.draw_series(
        d.conditions
            .iter()
            .map(|(_, a, b)| TriangleMarker::new((*a, *b), 7, colour(2).filled())),
    )?;
    c.draw_series(
        d.conditions
            .iter()
            .map(|(l, a, b)| Text::new(l.clone(), (*a + 0.02, *b + 0.02), font(13))),
    )?;
    legend(&mut c, SeriesLabelPosition::LowerRight)?;
    let xr = range_of(d.curve.iter().map(|p| p.0));
    let mut c = plot::chart(
        &right,
        "B: the cusp against the optimum x0",
        xr,
        0.0..1.1,
        ("force-length optimum x0 (rad)", "cusp co-contraction a"),
    )?;
    c.draw_series(LineSeries::new(
        d.curve.iter().copied(),
        colour(0).stroke_width(2),
    ))?
    .label("trilimb")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], colour(0).stroke_width(2)));
    c.draw_series(
        d.paper_points
            .iter()
            .map(|(_, x, y)| Cross::new((*x, *y), 7, RED.stroke_width(2))),
    )?
    .label("paper (A, B, CP)")
    .legend(|(x, y)| Cross::new((x + 9, y), 6, RED.stroke_width(2)));
    c.draw_series(
        d.paper_points
            .iter()
            .map(|(l, x, y)| Text::new(l.clone(), (*x - 0.12, *y + 0.05), font(13).color(&RED))),
    )?;
    if let Some((x, a)) = d.minimum {
        c.draw_series([Circle::new((x, a), 5, BLACK.filled())])?;
        c.draw_series([Text::new(
            format!("min {a:.4} at {x:.3}"),
            (x - 0.2, a - 0.06),
            font(13),
        )])?;
    }
    legend(&mut c, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

/// Linear interpolation of `a` at `x` on a curve sorted by `x`.
fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((x0, a0), (x1, a1)) = (w[0], w[1]);
        (x0 <= x && x <= x1 && x1 > x0).then(|| a0 + (a1 - a0) * (x - x0) / (x1 - x0))
    })
}

/// Where the curve first crosses `a` (interpolated); a curve that ends on
/// `a` (to 1e-9, as a continuation stopped at an activation bound) crosses it
/// there.
fn crossing(curve: &[(f64, f64)], a: f64) -> Option<f64> {
    let crossed = curve.windows(2).find_map(|w| {
        let ((x0, a0), (x1, a1)) = (w[0], w[1]);
        ((a0 - a) * (a1 - a) <= 0.0 && a1 != a0).then(|| x0 + (x1 - x0) * (a - a0) / (a1 - a0))
    });
    crossed.or_else(|| curve.iter().find(|p| (p.1 - a).abs() < 1e-9).map(|p| p.0))
}

/// Fig 5: the bistability map and the cusp's migration.
pub(crate) fn fig5(ctx: &Context) -> Result<Section, ReportError> {
    let fig4 = Scenario::builtin("fig4")?;
    let report = joint_report(&fig4)?;
    let sc = Scenario::builtin("fig5")?;
    let cusp: CuspReport = match continuation_report(&sc)? {
        ContinuationReport::Cusp { report, .. } => report,
        _ => {
            return Err(ReportError::Plot {
                figure: "fig5".into(),
                message: "the fig5 scenario is not a cusp continuation".into(),
            });
        }
    };
    let exp2 = Scenario::builtin("exp2")?;
    let mut conditions = Vec::new();
    for c in exp2.conditions() {
        let act = c.schedule.at(0.0);
        let letter = match c.name.as_str() {
            "medium" => "M",
            "strong" => "S",
            "extreme" => "X",
            other => other,
        };
        let mut seen: Vec<[f64; 2]> = Vec::new();
        for a in act {
            if !seen
                .iter()
                .any(|s| (s[0] - a[0]).abs() < 1e-9 && (s[1] - a[1]).abs() < 1e-9)
            {
                seen.push(a);
                conditions.push((letter.to_string(), a[0], a[1]));
            }
        }
    }
    let curve: Vec<(f64, f64)> = cusp
        .curve
        .iter()
        .map(|p| (p.x0, 0.5 * (p.cusp.a_a + p.cusp.a_b)))
        .collect();
    let cp = report.cusps.first().map(|c| (c.a_a, c.a_b));
    let at_300 = interpolate(&curve, 3.0);
    let at_286 = interpolate(&curve, 2.86);
    let x_at_1 = crossing(&curve, 1.0);
    let x_at_half = crossing(&curve, 0.5);
    let d = Fig5 {
        folds: report
            .fold_curves
            .iter()
            .map(|f| f.iter().map(|p| (p.a_a, p.a_b)).collect())
            .collect(),
        cusp: cp,
        conditions,
        curve: curve.clone(),
        minimum: cusp
            .minimum
            .map(|m| (m.x0, 0.5 * (m.cusp.a_a + m.cusp.a_b))),
        paper_points: vec![
            ("A".into(), 3.00, 1.0),
            ("B".into(), 2.86, 0.5),
            ("CP".into(), std::f64::consts::PI - 1.0, 0.171),
        ],
    };
    let f = FigureFile::new(
        "fig5",
        "Fig 5: A, the bistability map of the asymmetric joint: inside the fold curves the joint has two stable equilibria; CP, the cusp; M, S, X, Exp 2's medium, strong and extreme activations of its three joints. B, the cusp's co-contraction as both optima x0 move, with the paper's points A, B and CP (red crosses).",
    );
    save(ctx.dir, &f.name, (1300, 560), &d)?;
    let mut rows = Vec::new();
    if let Some((a, _)) = cp {
        rows.push(Published::new("A: cusp a at x0 = π − 1", "0.171", a));
    }
    if let Some(a) = at_300 {
        rows.push(Published::new("B: cusp a at x0 = 3.00 (point A)", "1", a));
    }
    if let Some(x) = x_at_1 {
        rows.push(Published::new(
            "B: x0 where the cusp reaches a = 1",
            "3.00",
            x,
        ));
    }
    if let Some(a) = at_286 {
        rows.push(Published::new("B: cusp a at x0 = 2.86 (point B)", "0.5", a));
    }
    if let Some(x) = x_at_half {
        rows.push(Published::new(
            "B: x0 where the cusp reaches a = 0.5",
            "2.86",
            x,
        ));
    }
    let mut h = html::para(
        "The bistable region of the (aA, aB) plane is bounded by two fold curves that meet at a cusp on the diagonal. Moving both optima towards the muscles' mid-range (x0 → π) pushes the cusp to higher co-contraction.",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::published_table(&rows));
    if let Some((a, _)) = cp.filter(|&(a, _)| !Published::new("", "0.171", a).agrees()) {
        h.push_str(&html::differs(&format!(
            "the cusp at x0 = π − 1 is at a = {a:.5}; the paper prints 0.171. The closed form a = fpe′(π)/(−fl′(π)) at the symmetric point agrees with our continuation, and with the branch point of Fig 4C ({a:.5}); the paper's own Fig 4C gives 0.17."
        )));
    }
    if let Some(m) = &d.minimum {
        h.push_str(&html::para(&format!(
            "The cusp's lowest co-contraction is a = {:.6} at x0 = {:.6}: below that no balanced co-contraction makes the joint bistable, whatever the optimum.",
            m.1, m.0
        )));
    }
    Ok(Section {
        key: "fig5",
        title: "Fig 5: the bistability map and the cusp".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "cusp": cp.map(|(a, b)| json!({"aA": sig(a), "aB": sig(b)})),
            "fold_curves": d.folds.iter().map(|f| f.iter().map(|p| [sig(p.0), sig(p.1)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "cusp_vs_x0": curve.iter().map(|p| [sig(p.0), sig(p.1)]).collect::<Vec<_>>(),
            "cusp_min": d.minimum.map(|(x, a)| json!({"x0": sig(x), "a": sig(a)})),
            "cusp_a_at_x0_3.00": at_300.map(sig),
            "cusp_a_at_x0_2.86": at_286.map(sig),
            "x0_at_cusp_a_1": x_at_1.map(sig),
            "x0_at_cusp_a_0.5": x_at_half.map(sig),
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}

// ------------------------------------------------------- stick figures --

/// The limb's joint positions (m) at joint angles `theta`: the proximal end
/// of link 1, then every link's distal tip (the base pivot at the origin).
pub(crate) fn stick(model: &LimbModel, theta: &[f64]) -> Vec<(f64, f64)> {
    let mut psi = vec![0.0; theta.len()];
    model.orientations(theta, &mut psi);
    let links = model.links();
    let back = 0.5 * links[0].length + model.base_offset();
    let mut p = (-back * psi[0].cos(), -back * psi[0].sin());
    let mut out = vec![p];
    for (l, &s) in links.iter().zip(&psi) {
        p = (p.0 + l.length * s.cos(), p.1 + l.length * s.sin());
        out.push(p);
    }
    out
}

/// One limb drawn as a polyline.
struct Limb {
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    alpha: f64,
    width: u32,
}

impl Limb {
    fn new(points: Vec<(f64, f64)>, colour: RGBColor, alpha: f64, width: u32) -> Self {
        Self {
            points,
            colour,
            alpha,
            width,
        }
    }
}

struct Sticks {
    title: String,
    limbs: Vec<Limb>,
    reach: f64,
}

struct StickGrid {
    cols: usize,
    panels: Vec<Sticks>,
    /// A time series panel at the end: (title, series (label, points), y label).
    series: Option<(String, Vec<Series>, &'static str)>,
}

fn draw_sticks<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Sticks) -> DrawResult
where
    DB::ErrorType: 'static,
{
    // Equal scales on both axes: widen x to the plot area's aspect (the
    // chart's label areas and caption take the pixels subtracted here).
    let r = s.reach * 1.05;
    let (w, h) = area.dim_in_pixel();
    let aspect = (w as f64 - 98.0).max(1.0) / (h as f64 - 112.0).max(1.0);
    let rx = r * aspect.max(1.0);
    let ry = r / aspect.min(1.0);
    let mut c = plot::chart(area, &s.title, -rx..rx, -ry..ry, ("x (m)", "y (m)"))?;
    for l in &s.limbs {
        c.draw_series(std::iter::once(PathElement::new(
            l.points.clone(),
            l.colour.mix(l.alpha).stroke_width(l.width),
        )))?;
    }
    c.draw_series([Circle::new((0.0, 0.0), 4, BLACK.filled())])?;
    Ok(())
}

fn draw_stick_grid<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, g: &StickGrid) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n = g.panels.len() + usize::from(g.series.is_some());
    let areas = root.split_evenly((n.div_ceil(g.cols), g.cols));
    for (a, s) in areas.iter().zip(&g.panels) {
        draw_sticks(a, s)?;
    }
    if let Some((title, series, ylabel)) = &g.series {
        let a = &areas[g.panels.len()];
        let xr = range_of(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
        let yr = range_of(series.iter().flat_map(|s| s.1.iter().map(|p| p.1)));
        let mut c = plot::chart(a, title, xr, yr, ("time (s)", ylabel))?;
        for (i, (label, pts)) in series.iter().enumerate() {
            let col = colour(i);
            c.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}

fn reach(model: &LimbModel) -> f64 {
    model.links().iter().map(|l| l.length).sum()
}

// ---------------------------------------------------------------- Fig 6 --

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
            "backend": "reduced",
            "conditions": cond_json,
            "same_final_posture": same_final,
            "damping_grows_with_cocontraction": damping_grows,
        }),
    })
}

// ---------------------------------------------------------------- Fig 7 --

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
    let printed = [("medium", "1"), ("strong", "2"), ("extreme", "6")];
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
            "backend": "reduced",
            "runs_per_condition": sc.initial_states().len(),
            "first_fold_medium_to_extreme_s": first_fold.map(sig),
            "initial_deg": sc.initial_states().iter().map(|s| degs(&s.theta)).collect::<Vec<_>>(),
            "conditions": cond_json,
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stick_figure_tips_match_the_simulated_tips() {
        let sc = Scenario::builtin("exp1").unwrap();
        let run = sc.run("strong").unwrap();
        let t = Reduced.simulate(sc.model(), &run).unwrap();
        for k in [0, t.len() / 3, t.len() - 1] {
            let pts = stick(sc.model(), t.theta_at(k));
            for (p, q) in pts[1..].iter().zip(t.tips_at(k)) {
                assert!(
                    (p.0 - q[0]).abs() < 1e-9 && (p.1 - q[1]).abs() < 1e-9,
                    "{p:?} vs {q:?}"
                );
            }
        }
        // Fig 3's segment turns about its centre: the base sits mid-link.
        let fig3 = Scenario::builtin("fig3").unwrap();
        let pts = stick(fig3.model(), &[std::f64::consts::PI]);
        assert!(
            (pts[0].1 - 0.5).abs() < 1e-12 && (pts[1].1 + 0.5).abs() < 1e-12,
            "{pts:?}"
        );
    }

    #[test]
    fn interpolation_and_crossing_invert_each_other() {
        let c = [(0.0, 0.0), (1.0, 2.0), (2.0, 3.0)];
        assert_eq!(interpolate(&c, 0.5), Some(1.0));
        assert_eq!(crossing(&c, 2.5), Some(1.5));
        assert_eq!(crossing(&[(0.0, 0.5), (1.0, 1.0 - 1e-12)], 1.0), Some(1.0));
        assert_eq!(interpolate(&c, 3.0), None);
    }
}
