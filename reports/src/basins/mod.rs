//! "Basins of attraction": which of Exp 2 extreme's six stable postures
//! each posture released at rest ends in — a slice over joints 1–2 drawn as
//! a colour map, each basin's share of the admissible box by Monte Carlo,
//! and a check of the early stop against full runs.
//!
//! `compute.rs` runs them and gives the typed [`BasinsResults`] (what
//! `results.json` holds under `basins`, the `basins` command's own records
//! where they are the same thing) and the maps `draw.rs` draws; this file
//! writes the page and the section.

mod compute;
mod draw;

use crate::html::{self, esc};
use crate::plot::{FigureFile, save};
use crate::{Context, ReportError, Section};
use compute::{BasinsResults, JOINT3_DEG, compute};
use trilimb_analysis::basins::Outcome;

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
            .map(|t| format!("{t:.2}"))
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
                fmt_deg(&a.theta_deg),
                // The slowest mode: eigenvalues come largest real part first.
                format!("{:.4}", a.eigenvalues[0][0]),
                fmt_deg(&a.capture_reach_deg),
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
