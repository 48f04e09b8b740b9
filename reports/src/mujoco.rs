//! "MuJoCo": the limb in the engine most of this field's users pick, against
//! the reduced reference — each integrator's agreement on Exp 1 and its
//! order from a time-step study, passive energy, Exp 2's postures and
//! basins, and the cost beside the other backends. Built with the `mujoco`
//! feature; without it the section says how to enable it.

use crate::crosscheck::Runs;
use crate::{Context, ReportError, Section};

/// The section's key (its engine's name).
pub(crate) const KEY: &str = "mujoco";

/// The commands that enable the section.
const ENABLE: &str =
    "bash scripts/setup-mujoco.sh && cargo run --release --features mujoco -- report";

/// The section.
pub(crate) fn mujoco(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    #[cfg(feature = "mujoco")]
    {
        with_mujoco::section(ctx, runs)
    }
    #[cfg(not(feature = "mujoco"))]
    {
        let _ = (ctx, runs);
        Ok(Section {
            key: KEY,
            title: "MuJoCo".into(),
            html: crate::html::para(&format!(
                "This binary was built without the optional MuJoCo backend. To add MuJoCo 3.17 (RK4, Euler, implicit and implicitfast) to every cross-check and this section: `{ENABLE}`."
            )),
            figures: vec![],
            results: serde_json::json!({ "available": false, "enable": ENABLE }),
        })
    }
}

#[cfg(feature = "mujoco")]
mod with_mujoco {
    use super::{ENABLE, KEY, Runs};
    use crate::html::{self, esc};
    use crate::plot::{Axis, LinePanel, LinePanels, save};
    use crate::{Context, FigureFile, ReportError, Section, rounded};
    use plotters::prelude::*;
    use rayon::prelude::*;
    use serde::Serialize;
    use trilimb_analysis::basins::{BasinSettings, Basins};
    use trilimb_analysis::compare::Comparison;
    use trilimb_analysis::equilibria::joint_equilibria;
    use trilimb_backends::mujoco::{
        ActuatorJoint, Integrator, MUJOCO_VERSION, Mujoco, MuscleGeometry,
    };
    use trilimb_backends::scenario::Scenario;
    use trilimb_backends::{Backend, Reduced, Trajectory, all_backends};

    /// Steps of the time-step study (s).
    const STUDY_DT: [f64; 5] = [8e-3, 4e-3, 2e-3, 1e-3, 5e-4];

    /// One integrator's agreement with `reduced` on Exp 1 at `dt = 1e-3`.
    #[derive(Debug, Serialize)]
    struct Agreement {
        integrator: Integrator,
        /// Worst final-posture difference over the conditions (°).
        #[serde(serialize_with = "rounded::value")]
        final_dev_deg: f64,
        /// Worst difference over the transient (°).
        #[serde(serialize_with = "rounded::value")]
        max_dev_deg: f64,
    }

    /// One integrator's time-step study.
    #[derive(Debug, Serialize)]
    struct StepStudy {
        integrator: Integrator,
        dt: Vec<f64>,
        /// Exp 1 strong over 2 s: the largest joint-angle error against a
        /// tight reduced run (°), per step.
        #[serde(serialize_with = "rounded::options")]
        error_deg: Vec<Option<f64>>,
        /// The fitted order: the slope of log error against log dt.
        #[serde(serialize_with = "rounded::option")]
        order: Option<f64>,
        /// Fig 3's passive joint over 100 s: the largest energy error over
        /// the initial energy, per step.
        #[serde(serialize_with = "rounded::options")]
        passive_energy_rel: Vec<Option<f64>>,
    }

    /// Exp 2 on MuJoCo RK4 at its default step.
    #[derive(Debug, Serialize)]
    struct Exp2 {
        condition: String,
        distinct_postures: usize,
        group_sizes: Vec<usize>,
        #[serde(serialize_with = "rounded::value")]
        same_as_reference: f64,
    }

    /// One outcome's Monte-Carlo share on two backends.
    #[derive(Debug, Serialize)]
    struct BasinShare {
        outcome: String,
        #[serde(serialize_with = "rounded::value")]
        reduced: f64,
        #[serde(serialize_with = "rounded::value")]
        mujoco: f64,
    }

    /// What one Exp 1 run costs on a backend.
    #[derive(Debug, Serialize)]
    struct CostRow {
        backend: String,
        #[serde(serialize_with = "rounded::value")]
        wall_ms_per_run: f64,
        steps_per_run: u64,
    }

    /// Fig 3's joint at its equilibrium θ = π under co-contraction `a`:
    /// the joint's stiffness `−∂τ/∂θ` (N·m/rad) and damping `−∂τ/∂ω`
    /// (N·m·s/rad) with MuJoCo's muscle actuator and with the Voigt muscle.
    #[derive(Debug, Serialize)]
    struct ActuatorDamping {
        a: f64,
        #[serde(serialize_with = "rounded::value")]
        stiffness_mujoco_muscle: f64,
        #[serde(serialize_with = "rounded::value")]
        damping_mujoco_muscle: f64,
        #[serde(serialize_with = "rounded::value")]
        stiffness_voigt: f64,
        #[serde(serialize_with = "rounded::value")]
        damping_voigt: f64,
    }

    /// Fig 4's asymmetric joint on MuJoCo's muscle actuator: the stable
    /// equilibria under balanced co-contraction `a`, beside the Voigt's.
    #[derive(Debug, Serialize)]
    struct ActuatorStability {
        a: f64,
        stable_mujoco_muscle: usize,
        stable_voigt: usize,
    }

    /// MuJoCo's own muscle on Figs 3 and 4 (beyond the paper: a finding).
    #[derive(Debug, Serialize)]
    struct MuscleActuatorStudy {
        fig3_damping: Vec<ActuatorDamping>,
        fig4_stability: Vec<ActuatorStability>,
        finding: String,
    }

    /// The section's results: `results.json`'s `mujoco`.
    #[derive(Debug, Serialize)]
    struct MujocoResults {
        available: bool,
        mujoco: &'static str,
        enable: &'static str,
        exp1_agreement: Vec<Agreement>,
        step_study: Vec<StepStudy>,
        exp2: Vec<Exp2>,
        basin_samples: usize,
        basin_shares: Vec<BasinShare>,
        muscle_actuator: MuscleActuatorStudy,
        /// Wall times vary from run to run: in `timings.json`, not here.
        #[serde(skip)]
        cost: Vec<CostRow>,
    }

    fn mj(integrator: Integrator) -> Mujoco {
        Mujoco { integrator }
    }

    /// The largest joint-angle difference over the run (°).
    fn max_dev(a: &Trajectory, b: &Trajectory) -> f64 {
        crate::crosscheck::deviation(a, b)
            .iter()
            .map(|p| p.1)
            .fold(0.0, f64::max)
    }

    fn compute(ctx: &Context, runs: &Runs) -> Result<MujocoResults, ReportError> {
        let quick = ctx.options.quick;
        let exp1 = Scenario::builtin("exp1")?;
        let exp2 = &runs.exp2;
        let samples = if quick { 100 } else { 2000 };
        Ok(MujocoResults {
            available: true,
            mujoco: MUJOCO_VERSION,
            enable: ENABLE,
            exp1_agreement: ctx.timed("mujoco.exp1_agreement", || exp1_agreement(&exp1))?,
            step_study: ctx.timed("mujoco.step_study", || step_study(&exp1, quick))?,
            exp2: exp2_groups(&runs.exp2_cmp),
            basin_samples: samples,
            basin_shares: ctx.timed("mujoco.basin_shares", || basin_shares(exp2, samples))?,
            muscle_actuator: ctx.timed("mujoco.muscle_actuator", actuator_study)?,
            cost: ctx.timed("mujoco.cost", || cost(ctx, &exp1))?,
        })
    }

    /// Exp 1 at dt = 1 ms, every integrator, every condition: the largest
    /// final and running difference from the reference. The integrators
    /// run in parallel.
    fn exp1_agreement(exp1: &Scenario) -> Result<Vec<Agreement>, ReportError> {
        // Each condition's run and the reference's trajectory, once for
        // every integrator.
        let references = exp1
            .conditions()
            .iter()
            .map(|c| {
                let mut run = exp1.run(&c.name)?;
                run.solver.fixed.dt = 1e-3;
                let r = Reduced.simulate(exp1.model(), &run)?;
                Ok((run, r))
            })
            .collect::<Result<Vec<_>, ReportError>>()?;
        Integrator::ALL
            .par_iter()
            .map(|&integrator| {
                let (mut fin, mut max) = (0.0f64, 0.0f64);
                for (run, r) in &references {
                    let m = mj(integrator).simulate(exp1.model(), run)?;
                    for (x, y) in m.final_state.theta.iter().zip(&r.final_state.theta) {
                        fin = fin.max((x - y).abs().to_degrees());
                    }
                    max = max.max(max_dev(&m, r));
                }
                Ok(Agreement {
                    integrator,
                    final_dev_deg: fin,
                    max_dev_deg: max,
                })
            })
            .collect()
    }

    /// The time-step study: Exp 1 strong for 2 s against a tight reference,
    /// and a passive Fig 3 joint's energy error, per integrator and dt. The
    /// integrators run in parallel.
    fn step_study(exp1: &Scenario, quick: bool) -> Result<Vec<StepStudy>, ReportError> {
        let mut strong = exp1.run("strong")?;
        strong.duration = 2.0;
        strong.solver.adaptive.rtol = 1e-12;
        strong.solver.adaptive.atol = 1e-14;
        let reference = Reduced.simulate(exp1.model(), &strong)?;
        let fig3 = Scenario::builtin("fig3")?;
        let mut passive = fig3.run("a0")?;
        passive.duration = if quick { 20.0 } else { 100.0 };
        passive.initial.theta = vec![2.2];
        let dts: &[f64] = if quick { &STUDY_DT[..3] } else { &STUDY_DT };
        Integrator::ALL
            .par_iter()
            .map(|&integrator| {
                let mut error_deg = Vec::new();
                let mut passive_energy_rel = Vec::new();
                for &dt in dts {
                    let mut r = strong.clone();
                    r.solver.fixed.dt = dt;
                    let t = mj(integrator).simulate(exp1.model(), &r)?;
                    error_deg.push(t.status.is_finished().then(|| max_dev(&t, &reference)));
                    let mut p = passive.clone();
                    p.solver.fixed.dt = dt;
                    let t = mj(integrator).simulate(fig3.model(), &p)?;
                    let d = &t.diagnostics;
                    passive_energy_rel.push(
                        t.status
                            .is_finished()
                            .then(|| d.max_energy_error / d.initial_energy.abs()),
                    );
                }
                let points: Vec<(f64, f64)> = dts
                    .iter()
                    .zip(&error_deg)
                    .filter_map(|(dt, e)| e.filter(|e| *e > 0.0).map(|e| (dt.log10(), e.log10())))
                    .collect();
                Ok(StepStudy {
                    integrator,
                    dt: dts.to_vec(),
                    error_deg,
                    order: crate::crosscheck::slope(&points),
                    passive_energy_rel,
                })
            })
            .collect()
    }

    /// Exp 2's postures on RK4 at the default step, from the cross-checks'
    /// comparison (`cmp`): the final postures' groups per condition.
    fn exp2_groups(cmp: &Comparison) -> Vec<Exp2> {
        cmp.variants
            .iter()
            .find(|(n, _)| n == "mujoco")
            .map(|(_, r)| r.as_slice())
            .unwrap_or_default()
            .iter()
            .map(|r| Exp2 {
                condition: r.condition.clone(),
                distinct_postures: r.distinct.len(),
                group_sizes: r.distinct.iter().map(|g| g.members.len()).collect(),
                same_as_reference: r.same_as_reference,
            })
            .collect()
    }

    /// Exp 2 extreme's basins, Monte Carlo on both backends: the shares of
    /// the outcomes either reaches.
    fn basin_shares(exp2: &Scenario, samples: usize) -> Result<Vec<BasinShare>, ReportError> {
        let act = exp2.condition("extreme")?.schedule.at(0.0);
        let settings = BasinSettings::default();
        let tick = |_: usize| {};
        let on = |b: &dyn Backend| -> Result<Vec<(String, f64)>, ReportError> {
            let basins = Basins::new(exp2.model(), b, &act, &settings)?;
            let mc = basins.monte_carlo(samples, 1, &tick)?;
            Ok(mc
                .shares
                .iter()
                .map(|s| (s.outcome.label(), s.share))
                .collect())
        };
        let (r, m) = (on(&Reduced)?, on(&Mujoco::default())?);
        let basin_shares = r
            .iter()
            .zip(&m)
            .filter(|(a, b)| a.1 > 0.0 || b.1 > 0.0)
            .map(|(a, b)| BasinShare {
                outcome: a.0.clone(),
                reduced: a.1,
                mujoco: b.1,
            })
            .collect();
        Ok(basin_shares)
    }

    /// Cost: one Exp 1 run per backend and integrator.
    fn cost(ctx: &Context, exp1: &Scenario) -> Result<Vec<CostRow>, ReportError> {
        let run = exp1.run("extreme")?;
        let mut cost = Vec::new();
        let mut backends: Vec<(String, Box<dyn Backend>)> = all_backends()
            .into_iter()
            .filter(|b| b.name() != "mujoco")
            .map(|b| (b.name().to_string(), b))
            .collect();
        for i in Integrator::ALL {
            backends.push((format!("mujoco@integrator={i}"), Box::new(mj(i))));
        }
        for (name, b) in &backends {
            let t = b.simulate(exp1.model(), &run)?;
            ctx.time(format!("mujoco.cost.{name}"), t.cost.wall_s);
            cost.push(CostRow {
                backend: name.clone(),
                wall_ms_per_run: 1e3 * t.cost.wall_s,
                steps_per_run: t.cost.steps,
            });
        }
        Ok(cost)
    }

    /// The muscle geometry of a one-joint scenario's pair, from its file:
    /// an identical pair (`theta0`, …, the extensor reflected) or one given
    /// per muscle.
    fn geometry(sc: &Scenario) -> Result<[MuscleGeometry; 2], ReportError> {
        let field = |p: &str, default: f64| sc.field_value(p).unwrap_or(default);
        let fmax = field("muscles.Fmax", 1.0);
        if let Ok(t0) = sc.field_value("muscles.theta0") {
            let (lo, hi) = (
                sc.field_value("muscles.theta_min")?,
                sc.field_value("muscles.theta_max")?,
            );
            let two_pi = 2.0 * std::f64::consts::PI;
            return Ok([
                MuscleGeometry {
                    x0: t0,
                    xmin: lo,
                    xmax: hi,
                    fmax,
                },
                MuscleGeometry {
                    x0: two_pi - t0,
                    xmin: two_pi - hi,
                    xmax: two_pi - lo,
                    fmax,
                },
            ]);
        }
        let one = |m: &str| -> Result<MuscleGeometry, ReportError> {
            Ok(MuscleGeometry {
                x0: sc.field_value(&format!("muscles.{m}.x0"))?,
                xmin: sc.field_value(&format!("muscles.{m}.xmin"))?,
                xmax: sc.field_value(&format!("muscles.{m}.xmax"))?,
                fmax: field(&format!("muscles.{m}.Fmax"), fmax),
            })
        };
        Ok([one("A")?, one("B")?])
    }

    /// A joint's equilibria at rest under `act`: the sign changes of
    /// `τ(θ, 0)` over the joint's range, refined by bisection, each with its
    /// stiffness `−∂τ/∂θ` and damping `−∂τ/∂ω` (central differences).
    fn actuator_equilibria(
        joint: &mut ActuatorJoint,
        range: (f64, f64),
        act: [f64; 2],
    ) -> Vec<(f64, f64, f64)> {
        let n = 2000;
        let (lo, hi) = (range.0 + 1e-6, range.1 - 1e-6);
        let theta = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
        let mut out = Vec::new();
        let mut at = |t: f64, joint: &mut ActuatorJoint| {
            let (k, d) = joint.stiffness_and_damping(t, act);
            out.push((t, k, d));
        };
        let mut prev = joint.torque(theta(0), 0.0, act);
        for k in 1..=n {
            let now = joint.torque(theta(k), 0.0, act);
            if now == 0.0 {
                // On a grid point (a symmetric pair's θ = π).
                at(theta(k), joint);
            } else if prev != 0.0 && prev.signum() != now.signum() {
                let (mut a, mut b) = (theta(k - 1), theta(k));
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if joint.torque(m, 0.0, act).signum() == prev.signum() {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                at(0.5 * (a + b), joint);
            }
            prev = now;
        }
        out
    }

    fn actuator_study() -> Result<MuscleActuatorStudy, ReportError> {
        use std::f64::consts::PI;
        let fig3 = Scenario::builtin("fig3")?;
        let [a, b] = geometry(&fig3)?;
        let pair = &fig3.model().pair(0).unwrap();
        let mut joint = ActuatorJoint::new(a, b, pair.moment_arm())?;
        let mut fig3_damping = Vec::new();
        for level in [0.0, 0.25, 0.5] {
            let act = [level, level];
            let (k, d) = joint.stiffness_and_damping(PI, act);
            let voigt = pair.torque_partials(PI, 0.0, act, [&[], &[]]);
            fig3_damping.push(ActuatorDamping {
                a: level,
                stiffness_mujoco_muscle: k,
                damping_mujoco_muscle: d,
                stiffness_voigt: -voigt.d_theta,
                damping_voigt: -voigt.d_omega,
            });
        }
        let fig4 = Scenario::builtin("fig4")?;
        let [a, b] = geometry(&fig4)?;
        let pair = &fig4.model().pair(0).unwrap();
        let mut joint = ActuatorJoint::new(a, b, pair.moment_arm())?;
        let mut fig4_stability = Vec::new();
        for k in 0..=20 {
            let level = k as f64 / 20.0;
            let eq = actuator_equilibria(&mut joint, pair.joint_range(), [level, level]);
            let voigt = joint_equilibria(fig4.model(), &[level, level])?;
            fig4_stability.push(ActuatorStability {
                a: level,
                // Asymptotically stable: stiff and damped.
                stable_mujoco_muscle: eq.iter().filter(|e| e.1 > 0.0 && e.2 > 0.0).count(),
                stable_voigt: voigt.iter().filter(|e| e.is_stable()).count(),
            });
        }
        let onset = |f: &dyn Fn(&ActuatorStability) -> usize| {
            fig4_stability.iter().find(|s| f(s) >= 2).map(|s| s.a)
        };
        let (m_on, v_on) = (
            onset(&|s| s.stable_mujoco_muscle),
            onset(&|s| s.stable_voigt),
        );
        let f3 = &fig3_damping;
        let adds = f3[2].damping_mujoco_muscle > f3[0].damping_mujoco_muscle;
        let stiff = f3
            .iter()
            .map(|x| x.stiffness_mujoco_muscle.abs())
            .fold(0.0, f64::max);
        let finding = format!(
            "With MuJoCo's own muscle (its piecewise-quadratic force–length and force–velocity curves and its passive force, the optimum placed where the Voigt muscle's is), co-contraction {} damping on Fig 3's joint: −∂τ/∂ω at θ = π is {:.4}, {:.4} and {:.4} N·m·s/rad at a = 0, 0.25 and 0.5 (Voigt: {:.4}, {:.4}, {:.4}). But the joint has {} stiffness there: {:.2e} N·m/rad at most (Voigt: {:.4}, {:.4}, {:.4}), because MuJoCo's force–length curve is flat at its optimum and its passive force starts only beyond it, so near θ = π the joint is neutrally stable: released there, it comes to rest wherever its damping stops it. Fig 4's asymmetric optima {}: {}. MuJoCo's passive force grows past its lmax = 1.6 optimal lengths over this joint's range and dominates the active forces.",
            if adds { "still adds" } else { "does not add" },
            f3[0].damping_mujoco_muscle,
            f3[1].damping_mujoco_muscle,
            f3[2].damping_mujoco_muscle,
            f3[0].damping_voigt,
            f3[1].damping_voigt,
            f3[2].damping_voigt,
            if stiff < 1e-6 { "no" } else { "little" },
            stiff,
            f3[0].stiffness_voigt,
            f3[1].stiffness_voigt,
            f3[2].stiffness_voigt,
            if m_on.is_some() {
                "still make the joint bistable"
            } else {
                "do not make the joint bistable at any balanced co-contraction"
            },
            match (m_on, v_on) {
                (Some(m), Some(v)) => format!(
                    "two stable equilibria from a = {m:.2} on, against a = {v:.2} for the Voigt muscle (on a grid of 0.05)"
                ),
                (Some(m), None) => format!(
                    "two stable equilibria from a = {m:.2} on (the Voigt muscle: none on this grid)"
                ),
                (None, Some(v)) => format!(
                    "one stable equilibrium at every a > 0, where the Voigt muscle is bistable from a = {v:.2}"
                ),
                (None, None) => "neither is bistable on this grid".into(),
            }
        );
        Ok(MuscleActuatorStudy {
            fig3_damping,
            fig4_stability,
            finding,
        })
    }

    fn figure(r: &MujocoResults) -> LinePanels {
        let series = |f: &dyn Fn(&StepStudy) -> &Vec<Option<f64>>| {
            r.step_study
                .iter()
                .map(|s| {
                    let points =
                        s.dt.iter()
                            .zip(f(s))
                            .filter_map(|(dt, e)| {
                                e.filter(|e| *e > 0.0).map(|e| (dt.log10(), e.log10()))
                            })
                            .collect();
                    (s.integrator.to_string(), points)
                })
                .collect()
        };
        LinePanels(vec![
            LinePanel {
                title: "A: Exp 1 (strong, 2 s): error against the reference".into(),
                labels: ("time step dt (s)", "largest joint-angle error (°)"),
                series: series(&|s| &s.error_deg),
                levels: vec![],
                levels_match_series: false,
                markers: true,
                axes: (Axis::Log10, Axis::Log10),
                legend_at: SeriesLabelPosition::LowerRight,
            },
            LinePanel {
                title: "B: Fig 3's passive joint: energy error".into(),
                labels: ("time step dt (s)", "max |ΔE| / E₀"),
                series: series(&|s| &s.passive_energy_rel),
                levels: vec![],
                levels_match_series: false,
                markers: true,
                axes: (Axis::Log10, Axis::Log10),
                legend_at: SeriesLabelPosition::LowerRight,
            },
        ])
    }

    fn page(r: &MujocoResults, f: &FigureFile) -> String {
        let mut h = html::para(&format!(
            "The limb in MuJoCo {} (mujoco-rs 7.0): a planar chain of hinges with the exact masses and inertias, no contacts, limits or MuJoCo damping. The muscles are the same models as on every backend; their torques are added in MuJoCo's passive-force callback, which MuJoCo calls in every forward pass — once per RK4 stage — so that they follow each stage's state. (Held over the step, as through qfrc_applied, they would make RK4 first order.) A run that reaches a muscle's range ends with joint_limit, as on every backend.",
            r.mujoco
        ));
        h.push_str(&html::figure(f));
        let rows: Vec<Vec<String>> = r
            .exp1_agreement
            .iter()
            .zip(&r.step_study)
            .map(|(a, s)| {
                vec![
                    esc(a.integrator.as_str()),
                    format!("{:.2e}", a.final_dev_deg),
                    format!("{:.2e}", a.max_dev_deg),
                    html::opt(s.order, |o| format!("{o:.2}")),
                    html::opt(s.passive_energy_rel.last().copied().flatten(), |e| {
                        format!("{e:.2e}")
                    }),
                ]
            })
            .collect();
        h.push_str(&html::table(
            &[
                "integrator",
                "Exp 1 final dev at dt = 1 ms (°)",
                "Exp 1 max dev (°)",
                "fitted order",
                "passive energy error, smallest dt",
            ],
            &rows,
        ));
        let rows: Vec<Vec<String>> = r
            .exp2
            .iter()
            .map(|e| {
                vec![
                    esc(&e.condition),
                    e.distinct_postures.to_string(),
                    e.group_sizes
                        .iter()
                        .map(|g| g.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    format!("{:.3}", e.same_as_reference),
                ]
            })
            .collect();
        h.push_str(&html::table(
            &[
                "Exp 2 on MuJoCo RK4 (dt = 1/240 s, the cross-checks' runs)",
                "distinct postures",
                "runs per posture",
                "same posture as reduced",
            ],
            &rows,
        ));
        let rows: Vec<Vec<String>> = r
            .basin_shares
            .iter()
            .map(|s| {
                vec![
                    esc(&s.outcome),
                    format!("{:.3}", s.reduced),
                    format!("{:.3}", s.mujoco),
                ]
            })
            .collect();
        h.push_str(&html::table(
            &[
                &format!(
                    "Exp 2 extreme's basins ({} Monte-Carlo samples)",
                    r.basin_samples
                ),
                "share, reduced",
                "share, MuJoCo RK4",
            ],
            &rows,
        ));
        let rows: Vec<Vec<String>> = r
            .cost
            .iter()
            .map(|c| {
                vec![
                    esc(&c.backend),
                    format!("{:.2}", c.wall_ms_per_run),
                    c.steps_per_run.to_string(),
                ]
            })
            .collect();
        h.push_str(&html::table(
            &["one Exp 1 run (10 s)", "wall (ms)", "steps"],
            &rows,
        ));
        h.push_str(&html::para(&format!(
            "Beyond the paper, MuJoCo's own muscle actuator on Figs 3 and 4 (a different muscle model, so a finding, not a conformance test): {}",
            r.muscle_actuator.finding
        )));
        h
    }

    pub(super) fn section(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
        let results = compute(ctx, runs)?;
        let f = FigureFile::new(
            "mujoco",
            "MuJoCo's integrators against the reduced reference. A: the largest joint-angle error on Exp 1's strong transient (2 s) against a rtol 1e-12 reduced run, per time step; the slope is the order. B: the largest energy error of Fig 3's passive joint over the run, relative to its initial energy.",
        );
        save(ctx.dir, &f.name, (1300, 520), &figure(&results))?;
        Ok(Section {
            key: KEY,
            title: "MuJoCo".into(),
            html: page(&results, &f),
            figures: vec![f],
            results: crate::results_value(&results),
        })
    }
}
