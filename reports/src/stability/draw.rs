//! The section's figures: the cost curves, the maps of the extra activation
//! for ζ ≥ 0.3, and the hand's ellipses.

use super::ZETAS;
use super::compute::{EllipseSet, ScenarioCosts};
use crate::plot::{self, DrawResult};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct Curves<'a>(pub(crate) &'a [ScenarioCosts]);
pub(crate) struct Maps<'a>(pub(crate) &'a [ScenarioCosts]);
pub(crate) struct Ellipses<'a>(pub(crate) &'a [EllipseSet]);

plot::drawable!(Curves<'_> => draw_curves, Maps<'_> => draw_maps, Ellipses<'_> => draw_ellipses);

fn draw_curves<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Curves) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let lines: Vec<(&str, Vec<(f64, f64)>)> =
        c.0.iter()
            .map(|m| {
                let pts = ZETAS
                    .iter()
                    .zip(&m.aims)
                    .filter_map(|(z, a)| a.mean_extra.map(|x| (*z, x)))
                    .collect();
                (m.scenario, pts)
            })
            .collect();
    let top = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let mut ch = plot::chart(
        root,
        "What damping costs: extra Σa beyond least effort",
        0.0..0.55,
        0.0..top * 1.1,
        (
            "least damping ratio asked for, ζ",
            "extra total activation Σa",
        ),
    )?;
    for (i, (name, pts)) in lines.iter().enumerate() {
        let col = plot::colour(i);
        ch.draw_series(LineSeries::new(pts.clone(), col.stroke_width(3)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3)));
        ch.draw_series(pts.iter().map(|&p| Circle::new(p, 5, col.filled())))?;
    }
    ch.configure_series_labels()
        .label_font(plot::font(16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
}

fn draw_maps<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &Maps) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let panels = root.split_evenly((2, 2));
    for (area, s) in panels.iter().zip(m.0) {
        let Some(aim) = s.aims.iter().find(|a| a.aim == "damping-ratio=0.3") else {
            continue;
        };
        let (xs, ys) = (&s.joint1_deg, &s.joint2_deg);
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (dx, dy) = (step(xs), step(ys));
        let top = aim
            .cells
            .iter()
            .flatten()
            .fold(0.0f64, |a, b| a.max(*b))
            .max(1e-9);
        let mut ch = plot::chart(
            area,
            &format!("{}: extra Σa for ζ ≥ 0.3 (max {top:.3})", s.scenario),
            xs[0] - dx / 2.0..xs[xs.len() - 1] + dx / 2.0,
            ys[0] - dy / 2.0..ys[ys.len() - 1] + dy / 2.0,
            ("joint 1 target (°)", "joint 2 target (°)"),
        )?;
        ch.draw_series(aim.cells.iter().enumerate().map(|(k, v)| {
            let (x, y) = (xs[k % s.grid], ys[k / s.grid]);
            let col = match v {
                Some(v) => plot::ramp((v / top).clamp(0.0, 1.0)),
                None => RGBColor(225, 225, 225),
            };
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                col.filled(),
            )
        }))?;
    }
    Ok(())
}

fn draw_ellipses<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, e: &Ellipses) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let panels = root.split_evenly((1, e.0.len().max(1)));
    for (area, set) in panels.iter().zip(e.0) {
        let xs: Vec<f64> = set.hands.iter().map(|h| h.position_m[0]).collect();
        let ys: Vec<f64> = set.hands.iter().map(|h| h.position_m[1]).collect();
        let (x, y) = (
            plot::range_of(xs.iter().copied()),
            plot::range_of(ys.iter().copied()),
        );
        // Every ellipse's size relative to the panel's median major axis.
        let mut majors: Vec<f64> = set
            .hands
            .iter()
            .flat_map(|h| h.ellipses.iter().flatten().map(|e| e.major_n_per_m))
            .collect();
        majors.sort_by(f64::total_cmp);
        let median = majors.get(majors.len() / 2).copied().unwrap_or(1.0);
        let span = (x.end - x.start).max(y.end - y.start).max(0.05);
        let unit = 0.12 * span;
        let pad = 1.5 * unit;
        let mut ch = plot::chart(
            area,
            &format!("{}: the hand's stiffness ellipses", set.scenario),
            x.start - pad..x.end + pad,
            y.start - pad..y.end + pad,
            ("x (m)", "y (m)"),
        )?;
        for (k, name) in set.conditions.iter().enumerate() {
            let col = plot::colour(k);
            let shapes: Vec<Vec<(f64, f64)>> = set
                .hands
                .iter()
                .filter_map(|h| {
                    let e = h.ellipses[k]?;
                    // The true shape; the size clamped to the panel.
                    let a = (e.major_n_per_m / median).clamp(0.25, 2.0) * unit;
                    let b = a * e.minor_n_per_m / e.major_n_per_m;
                    let (s, c) = e.orientation_deg.to_radians().sin_cos();
                    Some(
                        (0..=48)
                            .map(|i| {
                                let t = i as f64 / 48.0 * std::f64::consts::TAU;
                                let (u, v) = (a * t.cos(), b * t.sin());
                                (
                                    h.position_m[0] + c * u - s * v,
                                    h.position_m[1] + s * u + c * v,
                                )
                            })
                            .collect(),
                    )
                })
                .collect();
            let mut first = true;
            for pts in shapes {
                let drawn = ch.draw_series(LineSeries::new(pts, col.stroke_width(2)))?;
                if first {
                    drawn.label(name.as_str()).legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], col.stroke_width(2))
                    });
                    first = false;
                }
            }
        }
        ch.configure_series_labels()
            .label_font(plot::font(14))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}
