//! Fig 2: the muscle curves (force–length, force–velocity, parallel
//! elastic) of Fig 3's muscle.

use crate::html::{self};
use crate::plot::{self, DrawResult, colour, legend, linspace, save};
use crate::{Context, FigureFile, ReportError, Section, sig, sigs};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::json;
use trilimb_backends::scenario::Scenario;
use trilimb_muscles::curves::{default_kl, force_length, force_velocity, parallel_elastic};

plot::drawable!(
    Fig2 => draw_fig2,
);

pub(super) struct Fig2 {
    x: Vec<f64>,
    fl: Vec<f64>,
    fpe: Vec<f64>,
    v: Vec<f64>,
    fv: Vec<f64>,
    x0: f64,
    range: (f64, f64),
}

pub(super) fn draw_fig2<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &Fig2) -> DrawResult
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
