//! Fig 5: the bistability map in (aA, aB) and the cusp's migration with
//! the muscles' optimum length.

use crate::html::{self, Published};
use crate::plot::{self, DrawResult, colour, font, legend, range_of, save};
use crate::published::{FIG5_CUSP_AT_PI_MINUS_1, FIG5_POINT_A, FIG5_POINT_B};
use crate::{Context, FigureFile, ReportError, Section, sig};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::json;
use trilimb_analysis::bifurcation::{
    ContinuationReport, CuspReport, continuation_report, joint_report,
};
use trilimb_backends::scenario::Scenario;

plot::drawable!(
    Fig5 => draw_fig5,
);

pub(super) struct Fig5 {
    folds: Vec<Vec<(f64, f64)>>,
    cusp: Option<(f64, f64)>,
    conditions: Vec<(String, f64, f64)>,
    curve: Vec<(f64, f64)>,
    minimum: Option<(f64, f64)>,
    paper_points: Vec<(String, f64, f64)>,
}

pub(super) fn draw_fig5<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &Fig5) -> DrawResult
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
pub(super) fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((x0, a0), (x1, a1)) = (w[0], w[1]);
        (x0 <= x && x <= x1 && x1 > x0).then(|| a0 + (a1 - a0) * (x - x0) / (x1 - x0))
    })
}

/// Where the curve first crosses `a` (interpolated); a curve that ends on
/// `a` (to 1e-9, as a continuation stopped at an activation bound) crosses it
/// there.
pub(super) fn crossing(curve: &[(f64, f64)], a: f64) -> Option<f64> {
    let crossed = curve.windows(2).find_map(|w| {
        let ((x0, a0), (x1, a1)) = (w[0], w[1]);
        ((a0 - a) * (a1 - a) <= 0.0 && a1 != a0).then(|| x0 + (x1 - x0) * (a - a0) / (a1 - a0))
    });
    crossed.or_else(|| curve.iter().find(|p| (p.1 - a).abs() < 1e-9).map(|p| p.0))
}

/// Exp 2's distinct activation pairs, each with its condition's letter
/// (M, S, X), for the map.
fn exp2_activations(exp2: &Scenario) -> Vec<(String, f64, f64)> {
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
        for a in trilimb_backends::schedule::in_pairs(&act) {
            if !seen
                .iter()
                .any(|s| (s[0] - a[0]).abs() < 1e-9 && (s[1] - a[1]).abs() < 1e-9)
            {
                seen.push(a);
                conditions.push((letter.to_string(), a[0], a[1]));
            }
        }
    }
    conditions
}

/// The paper's printed values beside ours: the cusp at x0 = π − 1
/// (`cusp_a`), and Fig 5B's points A and B read both ways.
fn published_rows(
    cusp_a: Option<f64>,
    at_300: Option<f64>,
    x_at_1: Option<f64>,
    at_286: Option<f64>,
    x_at_half: Option<f64>,
) -> Vec<Published> {
    let mut rows = Vec::new();
    if let Some(a) = cusp_a {
        rows.push(Published::new(
            "A: cusp a at x0 = π − 1",
            FIG5_CUSP_AT_PI_MINUS_1,
            a,
        ));
    }
    if let Some(a) = at_300 {
        rows.push(Published::new(
            "B: cusp a at x0 = 3.00 (point A)",
            FIG5_POINT_A.1,
            a,
        ));
    }
    if let Some(x) = x_at_1 {
        rows.push(Published::new(
            "B: x0 where the cusp reaches a = 1",
            FIG5_POINT_A.0,
            x,
        ));
    }
    if let Some(a) = at_286 {
        rows.push(Published::new(
            "B: cusp a at x0 = 2.86 (point B)",
            FIG5_POINT_B.1,
            a,
        ));
    }
    if let Some(x) = x_at_half {
        rows.push(Published::new(
            "B: x0 where the cusp reaches a = 0.5",
            FIG5_POINT_B.0,
            x,
        ));
    }
    rows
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
    let conditions = exp2_activations(&Scenario::builtin("exp2")?);
    let curve: Vec<(f64, f64)> = cusp
        .curve
        .iter()
        .map(|p| (p.x0, 0.5 * (p.cusp.a_a + p.cusp.a_b)))
        .collect();
    let cp = report.cusps.first().map(|c| (c.a_a, c.a_b));
    let value = crate::published::value;
    let at_300 = interpolate(&curve, value(FIG5_POINT_A.0));
    let at_286 = interpolate(&curve, value(FIG5_POINT_B.0));
    let x_at_1 = crossing(&curve, value(FIG5_POINT_A.1));
    let x_at_half = crossing(&curve, value(FIG5_POINT_B.1));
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
            ("A".into(), value(FIG5_POINT_A.0), value(FIG5_POINT_A.1)),
            ("B".into(), value(FIG5_POINT_B.0), value(FIG5_POINT_B.1)),
            (
                "CP".into(),
                std::f64::consts::PI - 1.0,
                value(FIG5_CUSP_AT_PI_MINUS_1),
            ),
        ],
    };
    let f = FigureFile::new(
        "fig5",
        "Fig 5: A, the bistability map of the asymmetric joint: inside the fold curves the joint has two stable equilibria; CP, the cusp; M, S, X, Exp 2's medium, strong and extreme activations of its three joints. B, the cusp's co-contraction as both optima x0 move, with the paper's points A, B and CP (red crosses).",
    );
    save(ctx.dir, &f.name, (1300, 560), &d)?;
    let rows = published_rows(cp.map(|c| c.0), at_300, x_at_1, at_286, x_at_half);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_crossing_invert_each_other() {
        let c = [(0.0, 0.0), (1.0, 2.0), (2.0, 3.0)];
        assert_eq!(interpolate(&c, 0.5), Some(1.0));
        assert_eq!(crossing(&c, 2.5), Some(1.5));
        assert_eq!(crossing(&[(0.0, 0.5), (1.0, 1.0 - 1e-12)], 1.0), Some(1.0));
        assert_eq!(interpolate(&c, 3.0), None);
    }
}
