//! Stick figures of the limb: postures drawn as polylines, in a grid of
//! panels (Figs 6 and 7).

use crate::plot::{self, DrawResult, Series, colour, legend, range_of};
use plotters::coord::Shift;
use plotters::prelude::*;
use trilimb_backends::LimbModel;

plot::drawable!(
    StickGrid => draw_stick_grid,
);

/// The limb's joint positions (m) at joint angles `theta`: the proximal end
/// of link 1, then every link's distal tip (the base pivot at the origin).
pub(crate) fn stick(model: &LimbModel, theta: &[f64]) -> Vec<(f64, f64)> {
    let mut psi = vec![0.0; theta.len()];
    model.orientations(theta, &mut psi);
    let links = model.links();
    let back = links[0].com + model.base_offset();
    let mut p = (-back * psi[0].cos(), -back * psi[0].sin());
    let mut out = vec![p];
    for (l, &s) in links.iter().zip(&psi) {
        p = (p.0 + l.length * s.cos(), p.1 + l.length * s.sin());
        out.push(p);
    }
    out
}

/// One limb drawn as a polyline.
pub(super) struct Limb {
    pub(super) points: Vec<(f64, f64)>,
    pub(super) colour: RGBColor,
    pub(super) alpha: f64,
    pub(super) width: u32,
}

impl Limb {
    pub(super) fn new(points: Vec<(f64, f64)>, colour: RGBColor, alpha: f64, width: u32) -> Self {
        Self {
            points,
            colour,
            alpha,
            width,
        }
    }
}

pub(super) struct Sticks {
    pub(super) title: String,
    pub(super) limbs: Vec<Limb>,
    pub(super) reach: f64,
}

pub(super) struct StickGrid {
    pub(super) cols: usize,
    pub(super) panels: Vec<Sticks>,
    /// A time series panel at the end: (title, series (label, points), y label).
    pub(super) series: Option<(String, Vec<Series>, &'static str)>,
}

pub(super) fn draw_sticks<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Sticks,
) -> DrawResult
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

pub(super) fn draw_stick_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    g: &StickGrid,
) -> DrawResult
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

pub(super) fn reach(model: &LimbModel) -> f64 {
    model.links().iter().map(|l| l.length).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use trilimb_backends::scenario::Scenario;
    use trilimb_backends::{Backend, Reduced};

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
}
