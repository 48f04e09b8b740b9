//! "Series elasticity and bistability": the paper's open question, answered
//! with the Hill musculotendon (a Voigt fibre in series with an elastic
//! tendon of stiffness kT). How the cusp of bistability, the bistable range
//! of Fig 4F and the damping of co-contraction depend on kT.

use crate::html::{self, esc};
use crate::plot::{Axis, LinePanel, LinePanels, save};
use crate::{Context, FigureFile, ReportError, Section, sig};
use plotters::prelude::*;
use serde_json::json;
use trilimb_analysis::bifurcation::{cusp_along, joint_report};
use trilimb_analysis::equilibria::equilibrium_at;
use trilimb_backends::ReducedEquations;
use trilimb_backends::scenario::Scenario;

/// Tendon stiffnesses of the damping and equilibria tables (Fmax/rad).
const TABLE_KT: [f64; 5] = [1.0, 3.0, 10.0, 100.0, 1000.0];

/// `fig3`'s identical joint, its muscles made Hill musculotendons of
/// stiffness `kt` (or Voigt for `None`).
fn fig3_with_tendon(kt: Option<f64>) -> Result<Scenario, ReportError> {
    let base = Scenario::builtin("fig3")?;
    let Some(k) = kt else {
        return Ok(base);
    };
    let text = base.text().replace(
        "pair = \"identical\"",
        &format!("model = \"hill\"\nkT = {k:e}\npair = \"identical\""),
    );
    Ok(Scenario::from_toml(&text, "fig3-tendon.toml")?)
}

/// The slowest (skeletal) mode at the joint's equilibrium `θ = π`.
fn slow_mode(sc: &Scenario, a: f64) -> Result<(f64, f64), ReportError> {
    let eq = ReducedEquations::new(sc.model());
    let e = equilibrium_at(&eq, &[[a, a]], &[std::f64::consts::PI])?;
    let l = e
        .eigenvalues
        .iter()
        .min_by(|x, y| x.norm().total_cmp(&y.norm()))
        .copied()
        .unwrap_or_default();
    Ok((-l.re, -l.re / l.norm().max(f64::MIN_POSITIVE)))
}

/// The section.
pub(crate) fn tendon(ctx: &Context) -> Result<Section, ReportError> {
    let quick = ctx.options.quick;
    let sc = Scenario::builtin("fig4-tendon")?;
    let voigt = Scenario::builtin("fig4")?;
    let kt_param = vec!["muscles.kT".to_string()];
    // The cusp against kT, from stiff to compliant, at x0 = π − 1 and 2.86.
    let count = if quick { 9 } else { 41 };
    let kts: Vec<f64> = (0..count)
        .map(|k| 10f64.powf(4.0 - 4.3 * k as f64 / (count - 1) as f64))
        .collect();
    let voigt_cusp = |s: &Scenario| -> Result<Option<f64>, ReportError> {
        Ok(joint_report(s)?.cusps.first().map(|c| c.a_a))
    };
    let mut cusp_series = Vec::new();
    let mut cusp_json = Vec::new();
    let mut levels = Vec::new();
    for (label, short, x0) in [
        ("x0 = π − 1 (Figs 4–5A)", "rigid, x0 = π − 1", None),
        (
            "x0 = 2.86 (Fig 5B's point B)",
            "rigid, x0 = 2.86",
            Some(2.86),
        ),
    ] {
        let (hill, rigid) = match x0 {
            None => (sc.clone(), voigt.clone()),
            Some(x) => {
                let o = [("muscles.A.x0", x), ("muscles.B.x0", x)];
                (sc.with_overrides(&o)?, voigt.with_overrides(&o)?)
            }
        };
        let curve = cusp_along(&hill, &kt_param, &kts)?;
        let rigid_a = voigt_cusp(&rigid)?;
        if let Some(a) = rigid_a {
            levels.push((short.to_string(), a));
        }
        cusp_series.push((
            label.to_string(),
            curve
                .iter()
                .filter_map(|(k, c)| c.map(|c| (k.log10(), c.a_a)))
                .collect::<Vec<_>>(),
        ));
        cusp_json.push(json!({
            "x0": x0.unwrap_or(std::f64::consts::PI - 1.0),
            "rigid_tendon_cusp_a": rigid_a.map(sig),
            "kT": curve.iter().map(|(k, _)| sig(*k)).collect::<Vec<_>>(),
            "cusp_a": curve.iter().map(|(_, c)| c.map(|c| sig(c.a_a))).collect::<Vec<_>>(),
        }));
    }
    // Fig 4's equilibria and folds against kT.
    let mut fold_rows = Vec::new();
    let mut fold_json = Vec::new();
    // (kT, cusp a, Fig 4F's folds in aA) per tendon; kT `None` is rigid.
    let mut folds: Vec<(Option<f64>, Option<f64>, Vec<f64>)> = Vec::new();
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    let rigid = joint_report(&voigt)?;
    let fold_of = |r: &trilimb_analysis::bifurcation::JointReport| {
        let lps: Vec<f64> = r
            .imbalanced
            .first()
            .map(|p| p.limit_points.iter().map(|l| l.activation[0][0]).collect())
            .unwrap_or_default();
        (r.cusps.first().map(|c| c.a_a), lps)
    };
    let mut push_row =
        |label: String, r: &trilimb_analysis::bifurcation::JointReport, kt: Option<f64>| {
            let (cusp, lps) = fold_of(r);
            fold_rows.push(vec![
                esc(&label),
                html::opt(cusp, |a| format!("{a:.5}")),
                lps.first().map_or("—".into(), |a| format!("{a:.4}")),
                lps.get(1).map_or("—".into(), |a| format!("{a:.4}")),
                if lps.len() == 2 {
                    format!("{:.4}", lps[1] - lps[0])
                } else {
                    "—".into()
                },
            ]);
            fold_json.push(json!({
                "kT": kt,
                "cusp_a": cusp.map(sig),
                "limit_points_aA": lps.iter().map(|a| sig(*a)).collect::<Vec<_>>(),
            }));
            folds.push((kt, cusp, lps.clone()));
            lps
        };
    for &k in &TABLE_KT {
        let r = joint_report(&sc.with_overrides(&[("muscles.kT", k)])?)?;
        let lps = push_row(format!("kT = {k}"), &r, Some(k));
        if lps.len() == 2 {
            lower.push((k.log10(), lps[0]));
            upper.push((k.log10(), lps[1]));
        }
    }
    let rigid_lps = push_row("rigid (Voigt, Fig 4)".into(), &rigid, None);
    // Damping of co-contraction, with and without tendon (Fig 3's joint).
    let steps = if quick { 5 } else { 21 };
    let acts: Vec<f64> = (0..steps).map(|k| k as f64 / (steps - 1) as f64).collect();
    let mut damping_series = Vec::new();
    let mut damping_json = Vec::new();
    let mut damping_rows = Vec::new();
    // A stiff tendon (kT = 10⁴) separates the fibre damping β, which the
    // Hill model adds, from the tendon's compliance.
    for kt in [None, Some(1e4), Some(100.0), Some(10.0), Some(3.0)] {
        let s = fig3_with_tendon(kt)?;
        let modes: Vec<(f64, f64)> = acts
            .iter()
            .map(|&a| slow_mode(&s, a))
            .collect::<Result<_, _>>()?;
        let label = kt.map_or("rigid (Voigt)".to_string(), |k| format!("kT = {k}"));
        damping_series.push((
            label.clone(),
            acts.iter()
                .zip(&modes)
                .map(|(&a, m)| (a, m.0))
                .collect::<Vec<_>>(),
        ));
        let at = |a: f64| {
            acts.iter()
                .position(|&x| (x - a).abs() < 1e-9)
                .map(|i| modes[i])
        };
        damping_rows.push(vec![
            esc(&label),
            html::opt(at(0.5).map(|m| m.0), |x| format!("{x:.4}")),
            html::opt(at(0.5).map(|m| m.1), |x| format!("{x:.4}")),
            html::opt(at(1.0).map(|m| m.0), |x| format!("{x:.4}")),
        ]);
        damping_json.push(json!({
            "kT": kt,
            "cocontraction": acts,
            "decay_rate": modes.iter().map(|m| sig(m.0)).collect::<Vec<_>>(),
            "damping_ratio": modes.iter().map(|m| sig(m.1)).collect::<Vec<_>>(),
        }));
    }
    let panels = LinePanels(vec![
        LinePanel {
            title: "A: the cusp against tendon stiffness".into(),
            labels: ("tendon stiffness kT (Fmax/rad)", "cusp co-contraction a"),
            series: cusp_series.clone(),
            levels: levels.clone(),
            levels_match_series: true,
            markers: true,
            axes: (Axis::Log10Plain, Axis::Linear),
            legend_at: SeriesLabelPosition::UpperRight,
        },
        LinePanel {
            title: "B: Fig 4F's folds (aB = 0.5)".into(),
            labels: (
                "tendon stiffness kT (Fmax/rad)",
                "flexor activation aA at the fold",
            ),
            series: vec![("lower fold".into(), lower), ("upper fold".into(), upper)],
            levels: rigid_lps
                .iter()
                .zip(["rigid: lower", "rigid: upper"])
                .map(|(a, l)| (l.to_string(), *a))
                .collect(),
            levels_match_series: true,
            markers: true,
            axes: (Axis::Log10Plain, Axis::Linear),
            legend_at: SeriesLabelPosition::MiddleRight,
        },
        LinePanel {
            title: "C: damping of co-contraction (Fig 3's joint)".into(),
            labels: ("co-contraction a = aA = aB", "decay rate −Re λ (1/s)"),
            series: damping_series.clone(),
            levels: vec![],
            levels_match_series: true,
            markers: true,
            axes: (Axis::Linear, Axis::Linear),
            legend_at: SeriesLabelPosition::UpperLeft,
        },
    ]);
    let f = FigureFile::new(
        "tendon",
        "Series elasticity and bistability. A: the cusp of the bistability map (the least balanced co-contraction that makes the joint bistable) as the tendon stiffens, at Fig 4's optimum x0 = π − 1 and at x0 = 2.86; dashed, the rigid-tendon (Voigt) values. B: the two folds bounding the bistable range of aA at aB = 0.5 (Fig 4F). C: the decay rate of the slowest mode of Fig 3's identical joint at its equilibrium, against co-contraction, rigid and with tendons.",
    );
    save(ctx.dir, &f.name, (1500, 540), &panels)?;

    // The conclusion, from the numbers.
    let at_kt = |k: f64| folds.iter().find(|f| f.0 == Some(k));
    let cusp_at = |k: f64| at_kt(k).and_then(|f| f.1);
    let lps_at = |k: f64| at_kt(k).map(|f| f.2.clone()).unwrap_or_default();
    let (c_rigid, c_phys, c_soft) = (levels.first().map(|l| l.1), cusp_at(10.0), cusp_at(1.0));
    let pct = |x: Option<f64>, base: Option<f64>| match (x, base) {
        (Some(x), Some(b)) => format!("{:+.1} %", 100.0 * (x - b) / b),
        _ => "—".into(),
    };
    let range = |lps: &[f64]| (lps.len() == 2).then(|| lps[1] - lps[0]);
    let (kt10, kt1) = (lps_at(10.0), lps_at(1.0));
    let bistable_everywhere = folds.iter().all(|f| f.1.is_some() && f.2.len() == 2);
    let at_half = |i: usize| {
        damping_series[i]
            .1
            .iter()
            .find(|p| (p.0 - 0.5).abs() < 1e-9)
            .map(|p| p.1)
    };
    let (d_voigt, d_stiff, d_10) = (at_half(0), at_half(1), at_half(3));
    // Fig 5B's point B (x0 = 2.86): the tracked cusp nearest kT = 10.
    let b_rigid = levels.get(1).map(|l| l.1);
    let (b_kt, b_10) = cusp_series[1]
        .1
        .iter()
        .min_by(|a, b| (a.0 - 1.0).abs().total_cmp(&(b.0 - 1.0).abs()))
        .map_or((None, None), |p| (Some(10f64.powf(p.0)), Some(p.1)));
    let conclusion = format!(
        "Answer to the paper's open question, from these numbers: {} At Fig 5B's point B (x0 = 2.86), where rigid muscles become bistable at a = {}, a tendon of kT = {} moves the cusp to {} ({}): where the optimum is near the middle of the range, compliance pushes bistability towards the top of the range of co-contraction. The cusp (the least balanced co-contraction that makes the joint bistable, x0 = π − 1) is {} with rigid tendons, {} at kT = 10 Fmax/rad ({}) and {} at kT = 1 ({}): a stiff tendon barely moves it, a very compliant one raises it. The bistable range of aA at aB = 0.5 (Fig 4F) narrows with compliance: {} wide with rigid tendons, {} at kT = 10 and {} at kT = 1. Damping at a = 0.5: {} 1/s for the Voigt muscle, {} 1/s for the Hill muscle with a stiff tendon (kT = 10⁴; the difference is its fibre damping β) and {} 1/s at kT = 10 ({} against the stiff tendon): tendon compliance {} the damping that co-contraction buys.",
        if bistable_everywhere {
            "series elasticity does not remove bistability at any tendon stiffness computed (kT ≥ 1 Fmax/rad); it moves where bistability appears and shrinks the bistable region."
        } else {
            "at some tendon stiffnesses computed the joint is no longer bistable (see the table)."
        },
        html::opt(b_rigid, |x| format!("{x:.4}")),
        html::opt(b_kt, |x| format!("{x:.3}")),
        html::opt(b_10, |x| format!("{x:.4}")),
        pct(b_10, b_rigid),
        html::opt(c_rigid, |x| format!("{x:.4}")),
        html::opt(c_phys, |x| format!("{x:.4}")),
        pct(c_phys, c_rigid),
        html::opt(c_soft, |x| format!("{x:.4}")),
        pct(c_soft, c_rigid),
        html::opt(range(&rigid_lps), |x| format!("{x:.4}")),
        html::opt(range(&kt10), |x| format!("{x:.4}")),
        html::opt(range(&kt1), |x| format!("{x:.4}")),
        html::opt(d_voigt, |x| format!("{x:.4}")),
        html::opt(d_stiff, |x| format!("{x:.4}")),
        html::opt(d_10, |x| format!("{x:.4}")),
        pct(d_10, d_stiff),
        match (d_10, d_stiff) {
            (Some(a), Some(b)) if (a - b).abs() < 0.01 * b.abs() => "barely changes (< 1 %)",
            (Some(a), Some(b)) if a < b => "reduces",
            (Some(a), Some(b)) if a > b => "increases",
            _ => "leaves unchanged",
        }
    );
    let mut h = html::para(
        "The paper leaves open whether musculotendon series elasticity changes where bistability emerges. Each Voigt muscle is replaced by a Hill musculotendon: the same fibre (fl, fv, fpe of docs/model.md §1) in series with an elastic tendon of stiffness kT (Fmax per rad of muscle length; toe up to 0.1 Fmax), integrated as the damped equilibrium model of Millard et al. (2012) with fibre damping β = 0.1. As kT → ∞ it is the Voigt muscle (a test checks equilibria and eigenvalues to 1e-4). The cusp is followed in kT by natural-parameter continuation from kT = 10⁴ down.",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&format!("<p><strong>{}</strong></p>\n", esc(&conclusion)));
    h.push_str(&html::table(
        &[
            "tendon",
            "cusp a (x0 = π − 1)",
            "lower fold aA",
            "upper fold aA",
            "bistable range",
        ],
        &fold_rows,
    ));
    h.push_str(&html::table(
        &[
            "tendon (Fig 3's joint)",
            "decay rate at a = 0.5 (1/s)",
            "damping ratio at a = 0.5",
            "decay rate at a = 1 (1/s)",
        ],
        &damping_rows,
    ));
    Ok(Section {
        key: "tendon",
        title: "Series elasticity and bistability".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "model": "Hill musculotendon (Millard et al. 2012 damped equilibrium), toe 0.1 Fmax, beta 0.1",
            "cusp_vs_kT": cusp_json,
            "folds_vs_kT": fold_json,
            "damping_vs_cocontraction": damping_json,
            "conclusion": conclusion,
        }),
    })
}
