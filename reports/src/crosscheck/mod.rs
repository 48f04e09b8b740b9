//! The cross-backend sections, one file each: agreement, drift, damping,
//! equilibria, the published arms, conformance, cost and inverse statics. The heavy runs (three
//! comparisons) are made once, here in [`Runs::compute`], and shared with the
//! paper's Figs 6 and 7; so are the helpers the sections have in common.

use crate::html::{self, esc, opt};
use crate::plot::{self, Axis, DrawResult, LinePanel, LinePanels, Series, log10_floor, save};
use crate::{Context, FigureFile, ReportError, Section, degs, sig, sigs};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::json;
use std::time::Instant;
use trilimb_analysis::compare::{Comparison, ConditionResult, Variant, compare};
use trilimb_analysis::equilibria::{SearchSettings, equilibrium_at, limb_equilibria};
use trilimb_analysis::statics::{
    Aim, MapCell, StaticsSettings, StaticsSolver, StaticsStatus, map_axis, posture_map, verify,
};
use trilimb_backends::scenario::Scenario;
use trilimb_backends::{Joints, Method, REFERENCE, engine_names, engines_with};
use trilimb_backends::{ReducedEquations, Trajectory};

mod agreement;
mod arms;
mod conformance;
mod cost;
mod damping;
mod drift;
mod equilibria;
mod statics;

pub(crate) use agreement::agreement;
pub(crate) use arms::arms;
pub(crate) use conformance::conformance;
pub(crate) use cost::cost;
pub(crate) use damping::damping;
pub(crate) use drift::drift;
pub(crate) use equilibria::equilibria;
pub(crate) use statics::statics;

/// Exp 2 on the implicit methods beside the defaults, graded in the
/// conformance section: the reference on BDF and Rodas5P, every other
/// engine with trilimb's methods on BDF.
fn exp2_method_variants() -> Vec<String> {
    let mut out: Vec<String> = [Method::Bdf, Method::Rodas5P]
        .iter()
        .map(|m| format!("{REFERENCE}@method={m}"))
        .collect();
    for name in engines_with(|c| c.methods().contains(&Method::Bdf)) {
        if name != REFERENCE {
            out.push(format!("{name}@method={}", Method::Bdf));
        }
    }
    out
}

/// The at-rest hold of Exp 2's fixed-step runs (°): 1e-3°, ten times below
/// the conformance grades' warning line (0.01° on the finals) and a
/// thousand below the 1° that tells postures apart. Their final postures
/// stay within [`EXP2_HELD_FINALS_DEG`] of full runs (tests/at_rest.rs on
/// every run: 6.2e-4° at most), at about 40 % of the steps.
pub(crate) const EXP2_REST_TOLERANCE_DEG: f64 = 1e-3;

/// How far a held Exp 2 run's final posture may be from the full run's
/// (°): the band's width, as tests/at_rest.rs checks.
pub(crate) const EXP2_HELD_FINALS_DEG: f64 = EXP2_REST_TOLERANCE_DEG;

/// The drift pilot's variants: every engine whose joints open, and each one
/// held by joint-springs also without them (the paper's Newton–Euler
/// method with and without joint-springs, rapier's impulse joints).
fn drift_variants() -> Vec<String> {
    let mut out = Vec::new();
    for b in trilimb_backends::all_backends() {
        let c = b.capabilities();
        if c.joints == Joints::Gaps {
            out.push(b.name().to_string());
            if c.joint_springs {
                out.push(format!("{}@ks=0,kd=0", b.name()));
            }
        }
    }
    out
}

/// The drift pilot's simulated time in a full report (s): 30 minutes keeps
/// the whole report within its minute on 2 cores. The scenario's 24 h stays
/// available to `trilimb compare drift` (about 19 minutes).
const DRIFT_DURATION: f64 = 1_800.0;
const DRIFT_DURATION_QUICK: f64 = 60.0;

/// The comparisons every cross-backend section reads.
pub(crate) struct Runs {
    pub exp1: Scenario,
    pub exp1_cmp: Comparison,
    pub exp2: Scenario,
    pub exp2_cmp: Comparison,
    pub drift: Scenario,
    pub drift_cmp: Comparison,
}

fn run_comparison(
    ctx: &Context,
    sc: &Scenario,
    specs: &[String],
) -> Result<Comparison, ReportError> {
    let variants = specs
        .iter()
        .map(|s| Variant::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let others = variants.iter().filter(|v| v.name != REFERENCE).count();
    let per_variant = sc.conditions().len() * sc.initial_states().len() + 1;
    ctx.progress
        .begin(sc.name(), ((others + 1) * per_variant) as u64);
    let c = ctx.timed(format!("compare.{}", sc.name()), || {
        compare(sc, &variants, &|| ctx.progress.tick())
    })?;
    for (name, conds) in &c.variants {
        let wall: f64 = conds.iter().map(|r| r.wall_s).sum();
        ctx.time(format!("cost.{}.{name}", sc.name()), wall);
    }
    Ok(c)
}

impl Runs {
    pub(crate) fn compute(ctx: &Context) -> Result<Self, ReportError> {
        let quick = ctx.options.quick;
        let exp1 = Scenario::builtin("exp1")?;
        let exp1_cmp = run_comparison(ctx, &exp1, &exp1.compare_variants())?;
        // The fixed-step runs (rapier's, MuJoCo's) held once at rest
        // ([`EXP2_REST_TOLERANCE_DEG`]); the MuJoCo section reads its
        // Exp 2 groups from them.
        let mut exp2 = Scenario::builtin("exp2")?
            .with_overrides(&[("simulation.rest_tolerance_deg", EXP2_REST_TOLERANCE_DEG)])?;
        if quick {
            exp2 = exp2.with_postures(20);
        }
        // The engines at their defaults, the implicit methods beside the
        // default, so that the conformance grades cover them on Exp 2's
        // postures too, and the reference's scalar path beside its lanes.
        let specs: Vec<String> = engine_names()[1..]
            .iter()
            .map(|s| s.to_string())
            .chain(exp2_method_variants())
            .chain(trilimb_backends::scenario::reference_variants())
            .collect();
        let exp2_cmp = run_comparison(ctx, &exp2, &specs)?;
        let drift = Scenario::builtin("drift")?.with_duration(if quick {
            DRIFT_DURATION_QUICK
        } else {
            DRIFT_DURATION
        })?;
        let drift_cmp = run_comparison(ctx, &drift, &drift_variants())?;
        Ok(Self {
            exp1,
            exp1_cmp,
            exp2,
            exp2_cmp,
            drift,
            drift_cmp,
        })
    }
}

/// `max_j |θ_j − θ_ref,j|` (°) per common sample.
pub(crate) fn deviation(a: &Trajectory, reference: &Trajectory) -> Vec<(f64, f64)> {
    let k = a.len().min(reference.len());
    (0..k)
        .map(|i| {
            let d = a
                .theta_at(i)
                .iter()
                .zip(reference.theta_at(i))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            (reference.time[i], d.to_degrees())
        })
        .collect()
}

fn condition<'a>(rs: &'a [ConditionResult], name: &str) -> Option<&'a ConditionResult> {
    rs.iter().find(|r| r.condition == name)
}

/// The least-squares slope of `y` against `x`.
pub(crate) fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::slope;
    use trilimb_analysis::compare::Variant;

    #[test]
    fn the_slope_of_a_line_is_its_slope() {
        assert!((slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(slope(&[(1.0, 1.0)]), None);
    }

    #[test]
    fn the_time_step_is_read_from_a_variant_name() {
        let dt = |s: &str| s.parse::<Variant>().unwrap().dt();
        assert_eq!(dt("rapier-impulse@dt=0.001"), Some(0.001));
        assert_eq!(dt("newton-euler@ks=0,kd=0"), None);
        assert_eq!(dt("rapier-impulse"), None);
    }
}
