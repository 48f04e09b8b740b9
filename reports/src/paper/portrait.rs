//! Phase portraits of a one-joint scenario: trajectories, the ω-nullcline
//! and the equilibria, one panel per condition (Figs 3 and 4).

use crate::plot::{self, Chart, DrawResult, Segment, colour, legend};
use crate::{ReportError, degs, sig};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use trilimb_analysis::equilibria::{Equilibrium, joint_equilibria};
use trilimb_analysis::nullcline::omega_nullcline;
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Backend, LimbModel, LimbState, Reduced, Trajectory};

plot::drawable!(
    Panels => draw_panels,
);

/// One condition's phase portrait of a one-joint scenario.
pub(super) struct Portrait {
    pub(super) title: String,
    /// (θ°, ω) per trajectory.
    pub(super) trajectories: Vec<Vec<(f64, f64)>>,
    /// The ω-nullcline: segments in (θ°, ω).
    pub(super) nullcline: Vec<Segment>,
    /// (θ°, stable).
    pub(super) equilibria: Vec<(f64, bool)>,
    pub(super) omega_range: (f64, f64),
    pub(super) theta_range: (f64, f64),
}

/// The ω-nullcline `τ(θ, ω) = 0` of joint 0 over a 241 × 161 grid, in (θ°, ω).
pub(super) fn nullcline(
    model: &LimbModel,
    act: [f64; 2],
    theta_range: (f64, f64),
    omega_range: (f64, f64),
) -> Result<Vec<Segment>, ReportError> {
    let theta = (theta_range.0.to_radians(), theta_range.1.to_radians());
    Ok(omega_nullcline(model, act, theta, omega_range, (241, 161))?
        .into_iter()
        .map(|[a, b]| [(a.0.to_degrees(), a.1), (b.0.to_degrees(), b.1)])
        .collect())
}

pub(super) fn simulate_from(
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

pub(super) fn portrait(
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
        nullcline: nullcline(sc.model(), [act[0], act[1]], theta_range, (-w, w))?,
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

pub(super) fn draw_portrait<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Portrait,
) -> DrawResult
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

pub(super) fn nullcline_series<DB: DrawingBackend>(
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
pub(super) fn equilibrium_marks<DB: DrawingBackend>(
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

pub(super) struct Panels(pub(super) Vec<Portrait>);

pub(super) fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Panels,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let areas = root.split_evenly((1, p.0.len()));
    for (a, q) in areas.iter().zip(&p.0) {
        draw_portrait(a, q)?;
    }
    Ok(())
}

pub(super) fn eig_json(e: &Equilibrium) -> serde_json::Value {
    json!({
        "angle_deg": degs(&e.theta),
        "stable": e.is_stable(),
        "stability": e.stability.as_str(),
        "eigenvalues": e.eigenvalues.iter().map(|l| [sig(l.re), sig(l.im)]).collect::<Vec<_>>(),
    })
}
