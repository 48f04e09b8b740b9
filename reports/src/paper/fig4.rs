//! Fig 4: bistability of the asymmetric joint — the portraits, the
//! equilibrium families and the bifurcation diagram.

use super::*;
use crate::html::{self, Published};
use crate::plot::{self, DrawResult, Segment, colour, font, legend, ramp, range_of, save};
use crate::published;
use crate::{Context, FigureFile, ReportError, Section, sig, sigs};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use trilimb_analysis::bifurcation::{JointReport, PathReport, joint_report};
use trilimb_analysis::equilibria::Equilibrium;
use trilimb_backends::LimbModel;
use trilimb_backends::scenario::Scenario;

plot::drawable!(
    Grid => draw_grid,
);

pub(super) struct Family {
    title: String,
    /// (parameter value, nullcline segments).
    curves: Vec<(f64, Vec<Segment>)>,
    label: &'static str,
    theta_range: (f64, f64),
    omega_range: (f64, f64),
}

pub(super) fn draw_family<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &Family,
) -> DrawResult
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

pub(super) struct Bifurcation {
    title: String,
    xlabel: &'static str,
    /// Per branch: runs of (x, θ°) of one stability.
    runs: Vec<(bool, Vec<(f64, f64)>)>,
    /// (x, θ°, label).
    special: Vec<(f64, f64, String)>,
    x_range: (f64, f64),
    theta_range: (f64, f64),
}

pub(super) fn bifurcation(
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

pub(super) fn draw_bifurcation<DB: DrawingBackend>(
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

pub(super) enum Panel {
    Portrait(Portrait),
    Family(Family),
    Bifurcation(Bifurcation),
}

pub(super) struct Grid {
    cols: usize,
    panels: Vec<Panel>,
}

pub(super) fn draw_grid<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, g: &Grid) -> DrawResult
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

pub(super) fn family(
    model: &LimbModel,
    title: String,
    label: &'static str,
    acts: Vec<(f64, [f64; 2])>,
) -> Result<Family, ReportError> {
    let theta_range = (20.0, 340.0);
    let omega_range = (-0.6, 0.6);
    Ok(Family {
        title,
        curves: acts
            .par_iter()
            .map(|&(a, act)| Ok((a, nullcline(model, act, theta_range, omega_range)?)))
            .collect::<Result<_, ReportError>>()?,
        label,
        theta_range,
        omega_range,
    })
}

/// The paper's printed values beside ours: A's and D's equilibria, C's
/// branch point `bp` and F's limit points `lps`.
fn published_rows(
    eq_bal: &[Equilibrium],
    eq_imb: &[Equilibrium],
    bp: Option<f64>,
    lps: &[f64],
) -> Vec<Published> {
    let mut rows = Vec::new();
    let printed_bal = published::FIG4_BALANCED_EQUILIBRIA_DEG;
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
            published::FIG4_IMBALANCED_EQUILIBRIUM_DEG,
            e.theta[0].to_degrees(),
        ));
    }
    if let Some(a) = bp {
        rows.push(Published::new(
            "C: branch point a",
            published::FIG4_BRANCH_POINT,
            a,
        ));
    }
    for (lp, printed) in lps.iter().zip(published::FIG4_LIMIT_POINTS) {
        rows.push(Published::new("F: limit point aA", printed, *lp));
    }
    rows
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
    )?;
    let fe = family(
        model,
        "E: nullclines, aB = 0.5".into(),
        "aA",
        tenths.iter().map(|&a| (a, [a, 0.5])).collect(),
    )?;
    let report: JointReport = joint_report(&sc)?;
    let imb = report.imbalanced.first().ok_or_else(|| ReportError::Plot {
        figure: "fig4".into(),
        message: "the fig4 scenario has no imbalanced path".into(),
    })?;
    let bc = bifurcation(
        &report.balanced,
        |p| p.activation[0],
        "C: pitchfork along aA = aB = a".into(),
        "co-contraction a",
    );
    let bf = bifurcation(
        imb,
        |p| p.activation[0],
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
        .map(|p| p.activation[0]);
    let lps: Vec<f64> = imb.limit_points.iter().map(|p| p.activation[0]).collect();
    let rows = published_rows(&eq_bal, &eq_imb, bp, &lps);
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
