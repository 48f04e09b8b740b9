//! "Series elasticity and bistability": the paper's open question, answered
//! with the Hill musculotendon (a Voigt fibre in series with an elastic
//! tendon of stiffness kT). How the cusp of bistability, the bistable range
//! of Fig 4F and the damping of co-contraction depend on kT.
//!
//! [`compute`] gives the typed [`TendonResults`] (what `results.json`
//! holds under `tendon`); the figure and the tables render them.

use crate::html::{self, esc};
use crate::plot::{Axis, LinePanel, LinePanels, save};
use crate::{Context, FigureFile, ReportError, Section, rounded};
use plotters::prelude::*;
use serde::Serialize;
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
    let e = equilibrium_at(&eq, &[a, a], &[std::f64::consts::PI])?;
    let l = e
        .eigenvalues
        .iter()
        .min_by(|x, y| x.norm().total_cmp(&y.norm()))
        .copied()
        .unwrap_or_default();
    Ok((-l.re, -l.re / l.norm().max(f64::MIN_POSITIVE)))
}

/// The cusp of the bistability map against the tendon stiffness, at one
/// optimum length `x0` of both muscles.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct CuspAgainstStiffness {
    /// The figure's legend.
    #[serde(skip)]
    label: &'static str,
    /// The rigid-tendon level's legend.
    #[serde(skip)]
    rigid_label: &'static str,
    /// Both muscles' optimum (rad).
    x0: f64,
    /// The cusp's co-contraction with rigid tendons (the Voigt muscle).
    #[serde(serialize_with = "rounded::option")]
    rigid_tendon_cusp_a: Option<f64>,
    /// The stiffnesses (Fmax/rad), from stiff to compliant.
    #[serde(rename = "kT", serialize_with = "rounded::values")]
    kt: Vec<f64>,
    /// The cusp's flexor activation at each, `None` from where the
    /// continuation first failed on.
    #[serde(serialize_with = "rounded::options")]
    cusp_a: Vec<Option<f64>>,
}

/// Fig 4's cusp and Fig 4F's folds at one tendon stiffness.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct FoldsAtStiffness {
    /// The stiffness (Fmax/rad); `None` is the rigid tendon.
    #[serde(rename = "kT")]
    kt: Option<f64>,
    /// The cusp's flexor activation (x0 = π − 1).
    #[serde(serialize_with = "rounded::option")]
    cusp_a: Option<f64>,
    /// The flexor activations of the folds at `aB = 0.5`, in increasing
    /// order (two where the joint is bistable).
    #[serde(rename = "limit_points_aA", serialize_with = "rounded::values")]
    limit_points_a_a: Vec<f64>,
}

impl FoldsAtStiffness {
    /// The width of the bistable range of `aA`, where there are two folds.
    fn bistable_range(&self) -> Option<f64> {
        let l = &self.limit_points_a_a;
        (l.len() == 2).then(|| l[1] - l[0])
    }

    fn label(&self) -> String {
        self.kt
            .map_or("rigid (Voigt, Fig 4)".into(), |k| format!("kT = {k}"))
    }
}

/// The slowest mode of Fig 3's joint against co-contraction, at one
/// tendon stiffness.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct DampingCurve {
    /// The stiffness (Fmax/rad); `None` is the Voigt muscle.
    #[serde(rename = "kT")]
    kt: Option<f64>,
    /// The co-contractions `a = aA = aB`.
    cocontraction: Vec<f64>,
    /// `−Re λ` of the slowest mode (1/s).
    #[serde(serialize_with = "rounded::values")]
    decay_rate: Vec<f64>,
    /// Its damping ratio `−Re λ / |λ|`.
    #[serde(serialize_with = "rounded::values")]
    damping_ratio: Vec<f64>,
}

impl DampingCurve {
    fn label(&self) -> String {
        self.kt
            .map_or("rigid (Voigt)".to_string(), |k| format!("kT = {k}"))
    }

    /// `(decay rate, damping ratio)` at co-contraction `a`, if computed.
    fn at(&self, a: f64) -> Option<(f64, f64)> {
        self.cocontraction
            .iter()
            .position(|&x| (x - a).abs() < 1e-9)
            .map(|i| (self.decay_rate[i], self.damping_ratio[i]))
    }
}

/// The section's results: `results.json`'s `tendon`.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TendonResults {
    /// The musculotendon model, in words.
    model: &'static str,
    /// The cusp against kT at x0 = π − 1 and at x0 = 2.86.
    #[serde(rename = "cusp_vs_kT")]
    cusp_vs_kt: Vec<CuspAgainstStiffness>,
    /// The cusp and folds at [`TABLE_KT`], then rigid.
    #[serde(rename = "folds_vs_kT")]
    folds_vs_kt: Vec<FoldsAtStiffness>,
    /// Damping against co-contraction: rigid, then kT = 10⁴, 100, 10, 3.
    damping_vs_cocontraction: Vec<DampingCurve>,
    /// The answer to the paper's question, from these numbers.
    conclusion: String,
}

/// Computes the section's numbers (`quick`: fewer stiffnesses and
/// co-contractions).
pub(crate) fn compute(quick: bool) -> Result<TendonResults, ReportError> {
    let sc = Scenario::builtin("fig4-tendon")?;
    let voigt = Scenario::builtin("fig4")?;
    let kt_param = vec!["muscles.kT".to_string()];
    // The cusp against kT, from stiff to compliant, at x0 = π − 1 and 2.86.
    let count = if quick { 9 } else { 41 };
    let kts: Vec<f64> = (0..count)
        .map(|k| 10f64.powf(4.0 - 4.3 * k as f64 / (count - 1) as f64))
        .collect();
    let mut cusp_vs_kt = Vec::new();
    for (label, rigid_label, x0) in [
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
        cusp_vs_kt.push(CuspAgainstStiffness {
            label,
            rigid_label,
            x0: x0.unwrap_or(std::f64::consts::PI - 1.0),
            rigid_tendon_cusp_a: joint_report(&rigid)?.cusps.first().map(|c| c.a_a),
            kt: curve.iter().map(|(k, _)| *k).collect(),
            cusp_a: curve.iter().map(|(_, c)| c.map(|c| c.a_a)).collect(),
        });
    }
    // Fig 4's cusp and folds against kT, then rigid.
    let folds_of =
        |kt: Option<f64>, r: &trilimb_analysis::bifurcation::JointReport| FoldsAtStiffness {
            kt,
            cusp_a: r.cusps.first().map(|c| c.a_a),
            limit_points_a_a: r
                .imbalanced
                .first()
                .map(|p| p.limit_points.iter().map(|l| l.activation[0]).collect())
                .unwrap_or_default(),
        };
    let mut folds_vs_kt = Vec::new();
    for &k in &TABLE_KT {
        let r = joint_report(&sc.with_overrides(&[("muscles.kT", k)])?)?;
        folds_vs_kt.push(folds_of(Some(k), &r));
    }
    folds_vs_kt.push(folds_of(None, &joint_report(&voigt)?));
    // Damping of co-contraction, with and without tendon (Fig 3's joint).
    // A stiff tendon (kT = 10⁴) separates the fibre damping β, which the
    // Hill model adds, from the tendon's compliance.
    let steps = if quick { 5 } else { 21 };
    let acts: Vec<f64> = (0..steps).map(|k| k as f64 / (steps - 1) as f64).collect();
    let mut damping = Vec::new();
    for kt in [None, Some(1e4), Some(100.0), Some(10.0), Some(3.0)] {
        let s = fig3_with_tendon(kt)?;
        let modes: Vec<(f64, f64)> = acts
            .iter()
            .map(|&a| slow_mode(&s, a))
            .collect::<Result<_, _>>()?;
        damping.push(DampingCurve {
            kt,
            cocontraction: acts.clone(),
            decay_rate: modes.iter().map(|m| m.0).collect(),
            damping_ratio: modes.iter().map(|m| m.1).collect(),
        });
    }
    let mut results = TendonResults {
        model: "Hill musculotendon (Millard et al. 2012 damped equilibrium), toe 0.1 Fmax, beta 0.1",
        cusp_vs_kt,
        folds_vs_kt,
        damping_vs_cocontraction: damping,
        conclusion: String::new(),
    };
    results.conclusion = conclusion(&results);
    Ok(results)
}

/// The answer to the paper's open question, in words, from the numbers.
fn conclusion(r: &TendonResults) -> String {
    let folds_at = |k: f64| r.folds_vs_kt.iter().find(|f| f.kt == Some(k));
    let cusp_at = |k: f64| folds_at(k).and_then(|f| f.cusp_a);
    let range_at = |k: Option<f64>| {
        r.folds_vs_kt
            .iter()
            .find(|f| f.kt == k)
            .and_then(FoldsAtStiffness::bistable_range)
    };
    let rigid_cusp = |i: usize| r.cusp_vs_kt.get(i).and_then(|c| c.rigid_tendon_cusp_a);
    let (c_rigid, c_phys, c_soft) = (rigid_cusp(0), cusp_at(10.0), cusp_at(1.0));
    let pct = |x: Option<f64>, base: Option<f64>| match (x, base) {
        (Some(x), Some(b)) => format!("{:+.1} %", 100.0 * (x - b) / b),
        _ => "—".into(),
    };
    let bistable_everywhere = r
        .folds_vs_kt
        .iter()
        .all(|f| f.cusp_a.is_some() && f.limit_points_a_a.len() == 2);
    let decay_at_half = |i: usize| r.damping_vs_cocontraction[i].at(0.5).map(|m| m.0);
    let (d_voigt, d_stiff, d_10) = (decay_at_half(0), decay_at_half(1), decay_at_half(3));
    // Fig 5B's point B (x0 = 2.86): the tracked cusp nearest kT = 10.
    let b_rigid = rigid_cusp(1);
    let b = &r.cusp_vs_kt[1];
    let (b_kt, b_10) =
        b.kt.iter()
            .zip(&b.cusp_a)
            .filter_map(|(k, c)| c.map(|c| (k.log10(), c)))
            .min_by(|a, b| (a.0 - 1.0).abs().total_cmp(&(b.0 - 1.0).abs()))
            .map_or((None, None), |p| (Some(10f64.powf(p.0)), Some(p.1)));
    format!(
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
        html::opt(range_at(None), |x| format!("{x:.4}")),
        html::opt(range_at(Some(10.0)), |x| format!("{x:.4}")),
        html::opt(range_at(Some(1.0)), |x| format!("{x:.4}")),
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
    )
}

/// The section's figure: the cusp, the folds and the damping against kT.
fn figure(r: &TendonResults) -> LinePanels {
    let cusp_series = r
        .cusp_vs_kt
        .iter()
        .map(|c| {
            let points =
                c.kt.iter()
                    .zip(&c.cusp_a)
                    .filter_map(|(k, a)| a.map(|a| (k.log10(), a)))
                    .collect::<Vec<_>>();
            (c.label.to_string(), points)
        })
        .collect();
    let levels = r
        .cusp_vs_kt
        .iter()
        .filter_map(|c| {
            c.rigid_tendon_cusp_a
                .map(|a| (c.rigid_label.to_string(), a))
        })
        .collect();
    let (mut lower, mut upper) = (Vec::new(), Vec::new());
    for f in &r.folds_vs_kt {
        if let (Some(k), [lo, hi]) = (f.kt, f.limit_points_a_a.as_slice()) {
            lower.push((k.log10(), *lo));
            upper.push((k.log10(), *hi));
        }
    }
    let rigid_lps = r
        .folds_vs_kt
        .iter()
        .find(|f| f.kt.is_none())
        .map(|f| f.limit_points_a_a.clone())
        .unwrap_or_default();
    let damping_series = r
        .damping_vs_cocontraction
        .iter()
        .map(|d| {
            let points = d
                .cocontraction
                .iter()
                .zip(&d.decay_rate)
                .map(|(&a, &rate)| (a, rate))
                .collect::<Vec<_>>();
            (d.label(), points)
        })
        .collect();
    LinePanels(vec![
        LinePanel {
            title: "A: the cusp against tendon stiffness".into(),
            labels: ("tendon stiffness kT (Fmax/rad)", "cusp co-contraction a"),
            series: cusp_series,
            levels,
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
            series: damping_series,
            levels: vec![],
            levels_match_series: true,
            markers: true,
            axes: (Axis::Linear, Axis::Linear),
            legend_at: SeriesLabelPosition::UpperLeft,
        },
    ])
}

/// The section's page: the figure, the conclusion and two tables.
fn page(r: &TendonResults, f: &FigureFile) -> String {
    let fold_rows: Vec<Vec<String>> = r
        .folds_vs_kt
        .iter()
        .map(|fold| {
            let lps = &fold.limit_points_a_a;
            vec![
                esc(&fold.label()),
                html::opt(fold.cusp_a, |a| format!("{a:.5}")),
                lps.first().map_or("—".into(), |a| format!("{a:.4}")),
                lps.get(1).map_or("—".into(), |a| format!("{a:.4}")),
                html::opt(fold.bistable_range(), |x| format!("{x:.4}")),
            ]
        })
        .collect();
    let damping_rows: Vec<Vec<String>> = r
        .damping_vs_cocontraction
        .iter()
        .map(|d| {
            vec![
                esc(&d.label()),
                html::opt(d.at(0.5).map(|m| m.0), |x| format!("{x:.4}")),
                html::opt(d.at(0.5).map(|m| m.1), |x| format!("{x:.4}")),
                html::opt(d.at(1.0).map(|m| m.0), |x| format!("{x:.4}")),
            ]
        })
        .collect();
    let mut h = html::para(
        "The paper leaves open whether musculotendon series elasticity changes where bistability emerges. Each Voigt muscle is replaced by a Hill musculotendon: the same fibre (fl, fv, fpe of docs/model.md §1) in series with an elastic tendon of stiffness kT (Fmax per rad of muscle length; toe up to 0.1 Fmax), integrated as the damped equilibrium model of Millard et al. (2012) with fibre damping β = 0.1. As kT → ∞ it is the Voigt muscle (a test checks equilibria and eigenvalues to 1e-4). The cusp is followed in kT by natural-parameter continuation from kT = 10⁴ down.",
    );
    h.push_str(&html::figure(f));
    h.push_str(&format!("<p><strong>{}</strong></p>\n", esc(&r.conclusion)));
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
    h
}

/// The section.
pub(crate) fn tendon(ctx: &Context) -> Result<Section, ReportError> {
    let results = compute(ctx.options.quick)?;
    let f = FigureFile::new(
        "tendon",
        "Series elasticity and bistability. A: the cusp of the bistability map (the least balanced co-contraction that makes the joint bistable) as the tendon stiffens, at Fig 4's optimum x0 = π − 1 and at x0 = 2.86; dashed, the rigid-tendon (Voigt) values. B: the two folds bounding the bistable range of aA at aB = 0.5 (Fig 4F). C: the decay rate of the slowest mode of Fig 3's identical joint at its equilibrium, against co-contraction, rigid and with tendons.",
    );
    save(ctx.dir, &f.name, (1500, 540), &figure(&results))?;
    Ok(Section {
        key: "tendon",
        title: "Series elasticity and bistability".into(),
        html: page(&results, &f),
        figures: vec![f],
        results: crate::results_value(&results),
    })
}
