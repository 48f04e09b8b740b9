//! What stability costs (docs/model.md §6a, §10): on Exp 1's and Exp 2's
//! limb and on the two arms, over a posture map, the extra activation that
//! damping-ratio aims and a floor on the hand's stiffness take beyond least
//! effort; and the hand's stiffness ellipses over a grid of hand positions
//! at least effort, under co-contraction of the monoarticular muscles and
//! of the biarticular ones (Gomi & Osu 1998).
//!
//! `compute.rs` solves, `draw.rs` draws; this file writes the section.

mod compute;
mod draw;

use crate::html;
use crate::plot::save;
use crate::{Context, FigureFile, ReportError, Section};
use compute::{EllipseSet, EngineBeside, ScenarioCosts};

/// The damping ratios the section asks for.
pub(crate) const ZETAS: [f64; 4] = [0.1, 0.2, 0.3, 0.5];
/// The floor on the hand's stiffness in every direction (N/m).
pub(crate) const HAND_FLOOR: f64 = 10.0;
/// The lower bound of the co-contracted group's activations.
pub(crate) const COCONTRACTION: f64 = 0.02;
/// The limbs of the section.
const SCENARIOS: [&str; 4] = ["exp1", "exp2", "selen-arm", "arm9"];

#[derive(serde::Serialize)]
struct Results {
    zetas: [f64; 4],
    hand_floor_n_per_m: f64,
    cocontraction: f64,
    maps: Vec<ScenarioCosts>,
    ellipses: Vec<EllipseSet>,
    /// An engine's own static optimisation beside the QP on each limb.
    engine_beside: Vec<EngineBeside>,
}

/// The section.
pub(crate) fn stability(ctx: &Context) -> Result<Section, ReportError> {
    let grid = if ctx.options.quick { 5 } else { 10 };
    let mut maps = Vec::new();
    for name in SCENARIOS {
        maps.push(ctx.timed(format!("stability.{name}"), || compute::costs(name, grid))?);
    }
    let beside_grid = if ctx.options.quick { 4 } else { 6 };
    let mut beside = Vec::new();
    for name in SCENARIOS {
        beside.push(ctx.timed(format!("stability.{name}.engine"), || {
            compute::engine_beside(name, beside_grid)
        })?);
    }
    let ellipse_grid = if ctx.options.quick { 3 } else { 4 };
    let ellipses = ["selen-arm", "arm9"]
        .into_iter()
        .map(|name| compute::ellipses(name, ellipse_grid))
        .collect::<Result<Vec<_>, _>>()?;
    let [curves, heat, shapes] = figures(ctx, &maps, &ellipses)?;
    let mut h = html::para(&format!(
        "What a stable, damped posture costs in activation. On each limb's posture map (joints 1 and 2 over a {grid} × {grid} grid, the others at mid-range), inverse statics is solved for least effort, then for least effort with every mode's damping ratio ≥ ζ (docs/model.md §6a: an answer that meets it by its eigenvalues, whose cost bounds the least from above), and with the hand's stiffness ≥ {HAND_FLOOR} N/m in every direction. Where an engine has a static optimisation of its own (OpenSim's), it is set beside trilimb's least effort on each limb, with the stability of its answers in trilimb's forward model."
    ));
    h.push_str(&html::table(
        &[
            "limb",
            "targets",
            "held",
            "held stably",
            "the only stable posture",
            "least effort unstable",
            "least effort's median ζ",
        ],
        &maps
            .iter()
            .map(compute::ScenarioCosts::row)
            .collect::<Vec<_>>(),
    ));
    let mut headers = vec!["limb".to_string()];
    headers.extend(ZETAS.iter().map(|z| format!("ζ ≥ {z}")));
    headers.push(format!("hand ≥ {HAND_FLOOR} N/m"));
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    h.push_str(&html::para(
        "The extra total activation Σa beyond least effort, mean over the targets both solve (monoarticular / biarticular muscles where the limb has both), and how many targets the aim holds:",
    ));
    h.push_str(&html::table(
        &headers,
        &maps
            .iter()
            .map(compute::ScenarioCosts::cost_row)
            .collect::<Vec<_>>(),
    ));
    h.push_str(&html::para(&format!(
        "An engine's own least-effort static optimisation beside the effort-only QP ({beside_grid} × {beside_grid} map):"
    )));
    h.push_str(&html::table(
        &[
            "limb",
            "engine",
            "both hold",
            "largest difference",
            "its answers in trilimb's forward model",
        ],
        &beside.iter().map(EngineBeside::row).collect::<Vec<_>>(),
    ));
    h.push_str(&html::figure(&curves));
    h.push_str(&html::figure(&heat));
    h.push_str(&html::table(
        &[
            "arm",
            "condition",
            "hands",
            "major (N/m, median)",
            "minor (N/m, median)",
            "shape (median)",
            "turn from least effort (°, median |Δ|)",
            "to the shoulder line (°, median)",
        ],
        &ellipses
            .iter()
            .flat_map(compute::EllipseSet::rows)
            .collect::<Vec<_>>(),
    ));
    h.push_str(&html::figure(&shapes));
    for finding in compute::findings(&maps, &ellipses, &beside) {
        h.push_str(&html::para(&finding));
    }
    Ok(Section {
        key: "stability",
        title: "What stability costs".into(),
        html: h,
        figures: vec![curves, heat, shapes],
        results: crate::results_value(&Results {
            zetas: ZETAS,
            hand_floor_n_per_m: HAND_FLOOR,
            cocontraction: COCONTRACTION,
            maps,
            ellipses,
            engine_beside: beside,
        }),
    })
}

/// The section's figures: the costs' curves, their map and the hand's
/// ellipses.
fn figures(
    ctx: &Context,
    maps: &[compute::ScenarioCosts],
    ellipses: &[EllipseSet],
) -> Result<[FigureFile; 3], ReportError> {
    let curves = FigureFile::new(
        "stability_costs",
        "The extra total activation Σa beyond least effort (the mean over the targets where both are solved) for every mode's damping ratio to reach ζ, on each limb's posture map.",
    );
    save(ctx.dir, &curves.name, (1000, 620), &draw::Curves(maps))?;
    let heat = FigureFile::new(
        "stability_map",
        "The extra total activation for damping ratio ≥ 0.3 over each limb's posture map (joints 1 and 2; grey: no answer).",
    );
    save(ctx.dir, &heat.name, (1200, 1000), &draw::Maps(maps))?;
    let shapes = FigureFile::new(
        "stability_ellipses",
        &format!(
            "The hand's stiffness ellipses over a grid of hand positions about each arm's initial posture at least effort, with the monoarticular muscles' activations at least {COCONTRACTION}, and with the biarticular muscles' at least {COCONTRACTION} (each ellipse scaled by the panel's median major stiffness)."
        ),
    );
    save(
        ctx.dir,
        &shapes.name,
        (1200, 620),
        &draw::Ellipses(ellipses),
    )?;
    Ok([curves, heat, shapes])
}
