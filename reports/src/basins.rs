//! "Basins of attraction": which of Exp 2 extreme's six stable postures
//! each posture released at rest ends in — a slice over joints 1–2 drawn as
//! a colour map, each basin's share of the admissible box by Monte Carlo,
//! and a check of the early stop against full runs.
//!
//! [`compute`] runs them and gives the typed [`BasinsResults`] (what
//! `results.json` holds under `basins`) and the maps the figure draws.

use crate::html::{self, esc};
use crate::plot::{self, DrawResult, FigureFile, colour, drawable, okabe_ito, save};
use crate::{Context, ReportError, Section, degs, rounded};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use trilimb_analysis::basins::{
    BasinSettings, BasinSlice, Basins, Outcome, ShareRecord, SliceSpec, tally,
};
use trilimb_backends::REFERENCE;
use trilimb_backends::Reduced;
use trilimb_backends::scenario::Scenario;

/// Basin maps side by side (one per fixed joint-3 angle), with the
/// equilibria projected onto them and one key.
pub(crate) struct BasinMaps {
    panels: Vec<BasinPanel>,
    /// Outcome names, in [`Outcome::index`] order.
    names: Vec<String>,
    /// Stable equilibria `(x°, y°)`, labelled.
    attractors: Vec<(f64, f64, String)>,
    /// Unstable equilibria `(x°, y°)`.
    saddles: Vec<(f64, f64)>,
}

pub(crate) struct BasinPanel {
    title: String,
    slice: BasinSlice,
}

drawable!(BasinMaps => draw_basin_maps);

/// Basin colours (Okabe–Ito, colour-blind safe; neighbouring basins of Exp 2
/// get distinct hues).
const BASIN_COLOURS: [RGBColor; 6] = [
    okabe_ito::BLUE,
    okabe_ito::ORANGE,
    okabe_ito::GREEN,
    okabe_ito::PURPLE,
    okabe_ito::VERMILLION,
    okabe_ito::YELLOW,
];

/// Marker colour of attractor `i`.
fn attractor_colour(i: usize) -> RGBColor {
    if i < BASIN_COLOURS.len() {
        BASIN_COLOURS[i]
    } else {
        colour(i)
    }
}

/// Cell colour of outcome `i` of `k` attractors.
fn outcome_colour(i: usize, k: usize) -> RGBColor {
    match i {
        i if i < k => {
            let RGBColor(r, g, b) = attractor_colour(i);
            // Lightened so that the markers stand out.
            let l = |c: u8| (c as f64 + 0.4 * (255.0 - c as f64)).round() as u8;
            RGBColor(l(r), l(g), l(b))
        }
        i if i == k => RGBColor(200, 200, 200),
        i if i == k + 1 => RGBColor(60, 60, 60),
        _ => RGBColor(220, 30, 30),
    }
}

fn draw_basin_maps<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &BasinMaps) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let k = m.attractors.len();
    let width = root.dim_in_pixel().0;
    let (maps, key) = root.split_horizontally(width - 190);
    let areas = maps.split_evenly((1, m.panels.len()));
    for (area, p) in areas.iter().zip(&m.panels) {
        let s = &p.slice;
        let g = s.spec.grid;
        let deg = |v: &[f64]| -> Vec<f64> { v.iter().map(|t| t.to_degrees()).collect() };
        let (x, y) = (deg(&s.x), deg(&s.y));
        let half = |v: &[f64]| {
            if v.len() > 1 {
                0.5 * (v[1] - v[0])
            } else {
                1.0
            }
        };
        let (hx, hy) = (half(&x), half(&y));
        let mut c = plot::chart(
            area,
            &p.title,
            x[0] - hx..x[g - 1] + hx,
            y[0] - hy..y[g - 1] + hy,
            ("joint 1 at release (°)", "joint 2 at release (°)"),
        )?;
        // One rectangle per run of equal cells in a row (a 1.7 MB SVG of
        // single cells shrinks ~20×, and shows no seams between them).
        let mut runs = Vec::new();
        for (row, cells) in s.outcomes.chunks(g).enumerate() {
            let mut start = 0;
            for col in 1..=g {
                if col == g || cells[col] != cells[start] {
                    runs.push((row, start, col - 1, cells[start].index(k)));
                    start = col;
                }
            }
        }
        c.draw_series(runs.iter().map(|&(row, first, last, i)| {
            Rectangle::new(
                [(x[first] - hx, y[row] - hy), (x[last] + hx, y[row] + hy)],
                outcome_colour(i, k).filled(),
            )
        }))?;
        c.draw_series(
            m.saddles
                .iter()
                .map(|&(a, b)| Cross::new((a, b), 6, BLACK.stroke_width(2))),
        )?;
        let span = (x[g - 1] - x[0]).max(1.0);
        for (i, (a, b, label)) in m.attractors.iter().enumerate() {
            c.draw_series([Circle::new((*a, *b), 8, attractor_colour(i).filled())])?;
            c.draw_series([Circle::new((*a, *b), 8, BLACK.stroke_width(2))])?;
            // Of near-coincident projections, the upper one is labelled
            // above, the others below.
            let near = |o: &&(f64, f64, String)| {
                (o.0 - a).abs() < 0.04 * span && (o.1 - b).abs() < 0.04 * span
            };
            let upper = m.attractors.iter().filter(near).all(|o| o.1 <= *b);
            let dy = if upper { 0.035 } else { -0.015 } * span;
            c.draw_series([Text::new(
                label.clone(),
                (*a + 0.02 * span, *b + dy),
                plot::font(17),
            )])?;
        }
    }
    // The key: every outcome that occurs, then the markers.
    let present: Vec<usize> = (0..m.names.len())
        .filter(|&i| {
            i < k
                || m.panels
                    .iter()
                    .any(|p| p.slice.outcomes.iter().any(|o| o.index(k) == i))
        })
        .collect();
    let rows = key.split_evenly((present.len() + 4, 1));
    for (row, &i) in present.iter().enumerate() {
        let a = &rows[row + 1];
        a.draw(&Rectangle::new(
            [(8, 6), (32, 26)],
            outcome_colour(i, k).filled(),
        ))?;
        a.draw(&Text::new(m.names[i].clone(), (40, 6), plot::font(18)))?;
    }
    let a = &rows[present.len() + 1];
    a.draw(&Circle::new((20, 16), 7, BLACK.stroke_width(2)))?;
    a.draw(&Text::new("stable (projected)", (36, 6), plot::font(16)))?;
    let a = &rows[present.len() + 2];
    a.draw(&Cross::new((20, 16), 6, BLACK.stroke_width(2)))?;
    a.draw(&Text::new("unstable (projected)", (36, 6), plot::font(16)))?;
    Ok(())
}

/// The numerical settings of the basins' runs.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct RunSettings {
    rtol: f64,
    atol: f64,
    max_duration_s: f64,
    capture_rays: usize,
    capture_safety: f64,
}

/// A stable equilibrium and its capture region.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct AttractorRecord {
    /// `E1`, `E2`, …
    label: String,
    /// Its joint angles (°).
    theta_deg: Vec<f64>,
    /// The capture region's reach at rest per joint (°).
    capture_reach_deg: Vec<f64>,
    /// Its joint angles (rad), for the page.
    #[serde(skip)]
    theta: Vec<f64>,
    /// The same reach (rad), for the page.
    #[serde(skip)]
    reach: Vec<f64>,
    /// The real part of its slowest eigenvalue (1/s), for the page.
    #[serde(skip)]
    slowest_re: f64,
}

/// One outcome's share of a slice's cells.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct SliceShare {
    outcome: String,
    #[serde(serialize_with = "rounded::value")]
    share: f64,
}

/// One slice over joints 1 and 2.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct SliceRecord {
    /// The joints on the axes (from 1).
    axes: [usize; 2],
    /// Joint 3's fixed angle (°).
    #[serde(serialize_with = "rounded::value")]
    joint3_deg: f64,
    /// Cells per axis.
    grid: usize,
    /// Every outcome's share of the cells, in [`Outcome::index`] order.
    shares: Vec<SliceShare>,
    #[serde(serialize_with = "rounded::value")]
    rhs_per_run: f64,
}

/// The Monte-Carlo estimate of the shares of the admissible box.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct MonteCarloRecord {
    samples: usize,
    seed: u64,
    #[serde(serialize_with = "rounded::all")]
    shares: Vec<ShareRecord>,
    #[serde(serialize_with = "rounded::value")]
    mean_simulated_s: f64,
    #[serde(serialize_with = "rounded::value")]
    rhs_per_run: f64,
}

/// The early stop against full runs from the same starts.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct EarlyStopCheck {
    samples: usize,
    agree: usize,
    #[serde(serialize_with = "rounded::value")]
    rhs_per_run_early: f64,
    #[serde(serialize_with = "rounded::value")]
    rhs_per_run_full: f64,
}

/// The section's results: `results.json`'s `basins`.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct BasinsResults {
    scenario: &'static str,
    condition: &'static str,
    backend: &'static str,
    settings: RunSettings,
    attractors: Vec<AttractorRecord>,
    unstable_count: usize,
    slices: Vec<SliceRecord>,
    monte_carlo: MonteCarloRecord,
    early_stop_check: EarlyStopCheck,
}

/// Joint 3's angle in each slice (°): near each group of equilibria's third
/// angle (82–85° and 231–246°), joints 1 and 2 over their ranges.
const JOINT3_DEG: [f64; 2] = [85.0, 240.0];

/// Runs the slices, the Monte Carlo and the early-stop check (`quick`:
/// smaller), timing each stage in `ctx`.
pub(crate) fn compute(ctx: &Context) -> Result<(BasinsResults, BasinMaps), ReportError> {
    let (grid, samples, checked) = if ctx.options.quick {
        (16, 400, 40)
    } else {
        (100, 20_000, 300)
    };
    let sc = Scenario::builtin("exp2")?;
    let model = sc.model();
    let condition = "extreme";
    let act = sc.condition(condition)?.schedule.at(0.0);
    let settings = BasinSettings::default();
    let t = std::time::Instant::now();
    let basins = Basins::new(model, &Reduced, &act, &settings)?;
    ctx.time("basins.setup", t.elapsed().as_secs_f64());
    let k = basins.attractors().len();
    // The page's progress bar counts sections: these runs are not ticked.
    let tick = |_: usize| {};
    let slices = JOINT3_DEG
        .iter()
        .map(|&t3| {
            basins.slice(
                &SliceSpec {
                    axes: [0, 1],
                    fixed: vec![PI, PI, t3.to_radians()],
                    grid,
                },
                &tick,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mc = basins.monte_carlo(samples, 1, &tick)?;
    ctx.time(
        "basins.slices",
        slices.iter().map(|s| s.cost.wall_s).sum::<f64>(),
    );
    ctx.time("basins.monte_carlo", mc.cost.wall_s);

    // The early stop against full 60-s runs at rtol 1e-8 from the same starts.
    let mut full = BasinSettings {
        early_stop: false,
        ..settings.clone()
    };
    full.solver.rtol = 1e-8;
    full.solver.atol = 1e-10;
    let reference = Basins::new(model, &Reduced, &act, &full)?;
    let starts: Vec<Vec<f64>> = (0..checked).map(|i| basins.sample_posture(77, i)).collect();
    let t = std::time::Instant::now();
    // In batches, so that both run in SIMD lanes.
    let pairs: Vec<_> = starts
        .par_chunks(trilimb_backends::BATCH)
        .map(|c| {
            let ours = basins.classify_batch(c)?;
            let full = reference.classify_batch(c)?;
            Ok(ours.into_iter().zip(full).collect::<Vec<_>>())
        })
        .collect::<Result<Vec<_>, trilimb_analysis::AnalysisError>>()?
        .into_iter()
        .flatten()
        .collect();
    ctx.time("basins.check", t.elapsed().as_secs_f64());
    let per_run = |total: u64| total as f64 / checked as f64;

    let project = |theta: &[f64]| (theta[0].to_degrees(), theta[1].to_degrees());
    let maps = BasinMaps {
        panels: slices
            .iter()
            .map(|s| BasinPanel {
                title: format!("joint 3 at {:.0}°", s.spec.fixed[2].to_degrees()),
                slice: s.clone(),
            })
            .collect(),
        names: outcome_names(k),
        attractors: basins
            .attractors()
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let (x, y) = project(&a.equilibrium.theta);
                (x, y, Outcome::Attractor(i).label())
            })
            .collect(),
        saddles: basins
            .unstable()
            .iter()
            .map(|e| project(&e.theta))
            .collect(),
    };
    let results = BasinsResults {
        scenario: "exp2",
        condition,
        backend: REFERENCE,
        settings: RunSettings {
            rtol: settings.solver.rtol,
            atol: settings.solver.atol,
            max_duration_s: basins.max_duration(),
            capture_rays: settings.capture.rays,
            capture_safety: settings.capture.safety,
        },
        attractors: basins
            .attractors()
            .iter()
            .enumerate()
            .map(|(i, a)| AttractorRecord {
                label: Outcome::Attractor(i).label(),
                theta_deg: degs(&a.equilibrium.theta),
                capture_reach_deg: degs(&a.rest_reach),
                theta: a.equilibrium.theta.clone(),
                reach: a.rest_reach.clone(),
                slowest_re: a.equilibrium.eigenvalues[0].re,
            })
            .collect(),
        unstable_count: basins.unstable().len(),
        slices: slices
            .iter()
            .map(|sl| {
                let cells = sl.outcomes.len() as f64;
                SliceRecord {
                    axes: [1, 2],
                    joint3_deg: sl.spec.fixed[2].to_degrees(),
                    grid,
                    shares: Outcome::all(k)
                        .iter()
                        .zip(tally(&sl.outcomes, k))
                        .map(|(o, c)| SliceShare {
                            outcome: o.label(),
                            share: c as f64 / cells,
                        })
                        .collect(),
                    rhs_per_run: sl.cost.rhs_evals as f64 / sl.cost.runs as f64,
                }
            })
            .collect(),
        monte_carlo: MonteCarloRecord {
            samples,
            seed: mc.seed,
            shares: mc.shares.iter().map(ShareRecord::from).collect(),
            mean_simulated_s: mc.cost.simulated_s / mc.cost.runs as f64,
            rhs_per_run: mc.cost.rhs_evals as f64 / mc.cost.runs as f64,
        },
        early_stop_check: EarlyStopCheck {
            samples: checked,
            agree: pairs.iter().filter(|(a, b)| a.outcome == b.outcome).count(),
            rhs_per_run_early: per_run(pairs.iter().map(|p| p.0.cost.rhs_evals).sum()),
            rhs_per_run_full: per_run(pairs.iter().map(|p| p.1.cost.rhs_evals).sum()),
        },
    };
    Ok((results, maps))
}

/// The outcomes' names in [`Outcome::index`] order, as the page shows them.
fn outcome_names(k: usize) -> Vec<String> {
    Outcome::all(k)
        .iter()
        .map(|o| o.label().replace('_', " "))
        .collect()
}

/// The section's page: the method, the figure, the shares table and the
/// early-stop check.
fn page(r: &BasinsResults, fig: &FigureFile) -> String {
    let k = r.attractors.len();
    let fmt_deg = |v: &[f64]| {
        v.iter()
            .map(|t| format!("{:.2}", t.to_degrees()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut rows = Vec::new();
    for (i, name) in outcome_names(k).iter().enumerate() {
        let share = &r.monte_carlo.shares[i];
        if i >= k && share.count == 0 && r.slices.iter().all(|sl| sl.shares[i].share == 0.0) {
            continue;
        }
        let (eq, slowest, reach) = match r.attractors.get(i) {
            Some(a) => (
                fmt_deg(&a.theta),
                format!("{:.4}", a.slowest_re),
                fmt_deg(&a.reach),
            ),
            None => ("—".into(), "—".into(), "—".into()),
        };
        let mut row = vec![esc(name), eq, slowest, reach];
        row.extend(
            r.slices
                .iter()
                .map(|sl| format!("{:.4}", sl.shares[i].share)),
        );
        row.push(format!(
            "{:.4} ({:.4}–{:.4})",
            share.share, share.ci95[0], share.ci95[1]
        ));
        rows.push(row);
    }
    let s = &r.settings;
    let mut h = html::para(&format!(
        "Exp 2's limb under extreme co-contraction has {k} stable equilibria (and {} unstable ones). Which one a posture released at rest ends in is its basin of attraction. Each stable equilibrium gets a capture region: an ellipsoid in the state space [θ, ω] from a quadratic Lyapunov function of its linearisation (AᵀP + PA = −Q, the rates' weight in Q chosen for the largest region), its level the largest on which V̇ < 0 along {} sampled rays, halved in radius for safety. A run ends as soon as it enters one; the runs use rtol {:e}, with at most {} s each. The slice releases the limb from a grid over joints 1 and 2; the Monte Carlo from {} postures uniform over the whole admissible box (every joint in its muscles' range), with Wilson 95 % intervals.",
        r.unstable_count, s.capture_rays, s.rtol, s.max_duration_s, r.monte_carlo.samples,
    ));
    h.push_str(&html::figure(fig));
    let slice_headers: Vec<String> = JOINT3_DEG
        .iter()
        .map(|t| format!("slice share, joint 3 at {t:.0}°"))
        .collect();
    let mut headers = vec![
        "outcome",
        "equilibrium (°)",
        "slowest Re λ (1/s)",
        "capture reach at rest (°)",
    ];
    headers.extend(slice_headers.iter().map(String::as_str));
    headers.push("Monte-Carlo share of the box (95 % CI)");
    h.push_str(&html::table(&headers, &rows));
    let c = &r.early_stop_check;
    let agreement = format!(
        "Early stop against full 60-s runs at rtol 1e-8 from {checked} further random postures: the same equilibrium for {agree} of {checked}, at {early:.0} right-hand sides per run instead of {full:.0} ({:.1} % of the work). Runs were captured after {:.2} s of simulated time on average (Monte Carlo).",
        100.0 * c.rhs_per_run_early / c.rhs_per_run_full,
        r.monte_carlo.mean_simulated_s,
        checked = c.samples,
        agree = c.agree,
        early = c.rhs_per_run_early,
        full = c.rhs_per_run_full,
    );
    if c.agree == c.samples {
        h.push_str(&html::para(&agreement));
    } else {
        h.push_str(&html::differs(&agreement));
    }
    h
}

/// The section.
pub(crate) fn basins(ctx: &Context) -> Result<Section, ReportError> {
    let (results, maps) = compute(ctx)?;
    save(ctx.dir, "basins", (1500, 700), &maps)?;
    let grid = results.slices.first().map_or(0, |s| s.grid);
    let fig = FigureFile::new(
        "basins",
        &format!(
            "Where Exp 2 extreme's limb, released at rest, comes to rest: {grid}×{grid} grids over joints 1 and 2 with joint 3 at 85° and at 240° (near the two groups of equilibria's third angle); the equilibria, which have their own joint-3 angles, projected onto the plane."
        ),
    );
    Ok(Section {
        key: "basins",
        title: "Basins of attraction".into(),
        html: page(&results, &fig),
        figures: vec![fig],
        results: crate::results_value(&results),
    })
}
