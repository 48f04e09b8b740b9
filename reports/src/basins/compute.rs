//! The basins' runs: the slices, the Monte Carlo and the early-stop check,
//! and their records.

use super::draw::{BasinMaps, BasinPanel};
use super::outcome_names;
use crate::{Context, ReportError, rounded};
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use trilimb_analysis::basins::{
    BasinSettings, BasinSlice, Basins, Classified, Outcome, ShareRecord, SliceSpec, tally,
};
use trilimb_backends::LimbModel;
use trilimb_backends::REFERENCE;
use trilimb_backends::Reduced;
use trilimb_backends::scenario::Scenario;
use trilimb_commands::basins::{AttractorRecord, SettingsRecord};

/// One outcome's share of a slice's cells.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct SliceShare {
    pub(crate) outcome: String,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) share: f64,
}

/// One slice over joints 1 and 2.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct SliceRecord {
    /// The joints on the axes (from 1).
    pub(crate) axes: [usize; 2],
    /// Joint 3's fixed angle (°).
    #[serde(serialize_with = "rounded::value")]
    pub(crate) joint3_deg: f64,
    /// Cells per axis.
    pub(crate) grid: usize,
    /// Every outcome's share of the cells, in [`Outcome::index`] order.
    pub(crate) shares: Vec<SliceShare>,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) rhs_per_run: f64,
}

/// The Monte-Carlo estimate of the shares of the admissible box.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct MonteCarloRecord {
    pub(crate) samples: usize,
    pub(crate) seed: u64,
    #[serde(serialize_with = "rounded::all")]
    pub(crate) shares: Vec<ShareRecord>,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) mean_simulated_s: f64,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) rhs_per_run: f64,
}

/// The early stop against full runs from the same starts.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct EarlyStopCheck {
    pub(crate) samples: usize,
    pub(crate) agree: usize,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) rhs_per_run_early: f64,
    #[serde(serialize_with = "rounded::value")]
    pub(crate) rhs_per_run_full: f64,
}

/// The section's results: `results.json`'s `basins`.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct BasinsResults {
    pub(crate) scenario: &'static str,
    pub(crate) condition: &'static str,
    pub(crate) backend: &'static str,
    #[serde(serialize_with = "rounded::all")]
    pub(crate) settings: SettingsRecord,
    #[serde(serialize_with = "rounded::all")]
    pub(crate) attractors: Vec<AttractorRecord>,
    pub(crate) unstable_count: usize,
    pub(crate) slices: Vec<SliceRecord>,
    pub(crate) monte_carlo: MonteCarloRecord,
    pub(crate) early_stop_check: EarlyStopCheck,
}

/// Joint 3's angle in each slice (°): near each group of equilibria's third
/// angle (82–85° and 231–246°), joints 1 and 2 over their ranges.
pub(crate) const JOINT3_DEG: [f64; 2] = [85.0, 240.0];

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
    let basins = ctx.timed("basins.setup", || {
        Basins::new(model, &Reduced, &act, &settings)
    })?;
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

    let pairs = early_stop_pairs(ctx, &basins, model, &act, &settings, checked)?;
    let per_run = |total: u64| total as f64 / checked as f64;

    let maps = maps(&basins, &slices);
    let results = BasinsResults {
        scenario: "exp2",
        condition,
        backend: REFERENCE,
        settings: SettingsRecord::of(&basins, &settings),
        attractors: AttractorRecord::all(&basins),
        unstable_count: basins.unstable().len(),
        slices: slices.iter().map(|sl| slice_record(sl, grid, k)).collect(),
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

/// The early stop's outcomes beside full 60-s runs at rtol 1e-8 from the
/// same `checked` starts, in batches so that both run in SIMD lanes.
fn early_stop_pairs(
    ctx: &Context,
    basins: &Basins,
    model: &LimbModel,
    act: &[f64],
    settings: &BasinSettings,
    checked: usize,
) -> Result<Vec<(Classified, Classified)>, ReportError> {
    let mut full = BasinSettings {
        early_stop: false,
        ..settings.clone()
    };
    full.solver.adaptive.rtol = 1e-8;
    full.solver.adaptive.atol = 1e-10;
    let reference = Basins::new(model, &Reduced, act, &full)?;
    let starts: Vec<Vec<f64>> = (0..checked).map(|i| basins.sample_posture(77, i)).collect();
    let t = std::time::Instant::now();
    let pairs: Vec<(Classified, Classified)> = starts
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
    Ok(pairs)
}

/// The figure's data: each slice, the attractors and saddles projected on
/// joints 1 and 2.
fn maps(basins: &Basins, slices: &[BasinSlice]) -> BasinMaps {
    let project = |theta: &[f64]| (theta[0].to_degrees(), theta[1].to_degrees());
    BasinMaps {
        panels: slices
            .iter()
            .map(|s| BasinPanel {
                title: format!("joint 3 at {:.0}°", s.spec.fixed[2].to_degrees()),
                slice: s.clone(),
            })
            .collect(),
        names: outcome_names(basins.attractors().len()),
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
    }
}

/// A slice's record: its outcomes' shares and cost.
fn slice_record(sl: &BasinSlice, grid: usize, k: usize) -> SliceRecord {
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
}
