//! From the raw file to a [`Scenario`]: the model, the initial postures, the
//! simulation settings, the conditions and the continuation, each validated
//! with the field's name and allowed range in its error.

use super::error::{Built, FieldError};
use super::family::ModelTables;
use super::raw::{
    RawAnalysis, RawBase, RawCondition, RawInitial, RawInterpolation, RawModel, RawScenario,
    RawSimulation,
};
use super::rng::SplitMix64;
use super::spanning::activations;
use super::values::{check, count, number, number_or, per_item, positive};
use super::{Condition, ContinuationSpec, Scenario, Simulation};
use crate::schedule::{ActivationSchedule, Interpolation, Keyframe};
use crate::{
    AdaptiveSettings, BaseAnchor, FixedStepSettings, LimbModel, LimbState, Link, Method,
    SolverSettings,
};
use std::f64::consts::PI;
use std::sync::Arc;
use toml::Value;

impl RawScenario {
    pub(super) fn build(self, text: &str, origin: &str) -> Built<Scenario> {
        if self.name.trim().is_empty() {
            return Err(FieldError::invalid("name", "must not be empty"));
        }
        let tables = ModelTables {
            model: self.model.clone(),
            muscles: self.muscles.clone(),
            spanning: self.spanning.clone(),
        };
        let model = tables.build()?;
        let n = model.n();
        let initial = self.initial.build(&model)?;
        let simulation = self.simulation.build(n)?;
        if self.conditions.is_empty() {
            return Err(FieldError::invalid(
                "conditions",
                "a scenario needs at least one [[conditions]]",
            ));
        }
        let mut conditions = Vec::with_capacity(self.conditions.len());
        for (k, c) in self.conditions.iter().enumerate() {
            let field = format!("conditions[{k}]");
            if conditions.iter().any(|d: &Condition| d.name == c.name) {
                return Err(FieldError::invalid(
                    format!("{field}.name"),
                    format!("`{}` appears twice", c.name),
                ));
            }
            conditions.push(c.build(&field, &model)?);
        }
        let continuation = self.build_continuation(n, &conditions)?;
        let compare = self.compare.unwrap_or_default();
        Ok(Scenario {
            name: self.name,
            title: self.title,
            description: self.description,
            origin: origin.to_string(),
            text: text.to_string(),
            model,
            initial,
            simulation,
            conditions,
            continuation,
            not_run: compare.not_run,
            compare: compare.backends,
            tables: Arc::new(tables),
            edits: super::Edits::default(),
        })
    }

    fn build_continuation(&self, n: usize, conditions: &[Condition]) -> Built<ContinuationSpec> {
        let known = |name: &str, field: &str| {
            if conditions.iter().any(|c| c.name == name) {
                Ok(name.to_string())
            } else {
                Err(FieldError::invalid(field, format!("no condition `{name}`")))
            }
        };
        let Some(c) = &self.continuation else {
            return Ok(if n == 1 {
                ContinuationSpec::Joint
            } else {
                ContinuationSpec::CoContractionPath {
                    from: conditions[0].name.clone(),
                    to: conditions[conditions.len() - 1].name.clone(),
                }
            });
        };
        let only_joint = |what: &str| {
            if n == 1 {
                Ok(())
            } else {
                Err(FieldError::invalid(
                    "continuation.analysis",
                    format!("\"{what}\" needs a one-joint scenario; this one has {n}"),
                ))
            }
        };
        Ok(match c.analysis {
            RawAnalysis::Joint => {
                only_joint("joint")?;
                ContinuationSpec::Joint
            }
            RawAnalysis::CuspVsX0 => {
                only_joint("cusp_vs_x0")?;
                let Some([lo, hi]) = &c.x0_range else {
                    return Err(FieldError::missing(
                        "continuation.x0_range",
                        "cusp_vs_x0 needs [lo, hi] (rad)",
                    ));
                };
                let (lo, hi) = (
                    number(lo, "continuation.x0_range[0]")?,
                    number(hi, "continuation.x0_range[1]")?,
                );
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(FieldError::out_of_range(
                        "continuation.x0_range",
                        format!("[{lo}, {hi}]"),
                        "finite with lo < hi",
                    ));
                }
                ContinuationSpec::CuspVsX0 {
                    range: (lo, hi),
                    parameters: c
                        .parameters
                        .clone()
                        .unwrap_or_else(|| vec!["muscles.A.x0".into(), "muscles.B.x0".into()]),
                }
            }
            RawAnalysis::CocontractionPath => ContinuationSpec::CoContractionPath {
                from: known(
                    c.from.as_deref().unwrap_or(&conditions[0].name),
                    "continuation.from",
                )?,
                to: known(
                    c.to.as_deref()
                        .unwrap_or(&conditions[conditions.len() - 1].name),
                    "continuation.to",
                )?,
            },
        })
    }
}

impl ModelTables {
    /// The model these tables describe.
    pub(super) fn build(&self) -> Built<LimbModel> {
        let n = count(self.model.links, "model.links", 1, 1000)?;
        let m = &self.model;
        let links = m.links(n)?;
        let gravity = m.gravity()?;
        let damping = m.damping()?;
        let length: Vec<f64> = links.iter().map(|l| l.length).collect();
        let pairs = self.muscles.build(n, &length)?;
        if pairs.is_empty() && self.spanning.is_empty() {
            return Err(FieldError::invalid(
                "muscle",
                "pair = \"none\" needs at least one [[muscle]]",
            ));
        }
        let limits = m.limits(n)?;
        let base = match m.base {
            RawBase::ProximalTip => BaseAnchor::ProximalTip,
            RawBase::Centre => BaseAnchor::Centre,
        };
        let mut b = LimbModel::builder()
            .gravity(gravity)
            .damping(damping[0], damping[1])
            .joint_springs(damping[2], damping[3])
            .base(base);
        if pairs.is_empty() {
            for l in &links {
                b = b.segment(*l);
            }
        } else {
            for (l, pair) in links.iter().zip(pairs) {
                b = b.link(*l, pair);
            }
        }
        for (k, raw) in self.spanning.iter().enumerate() {
            b = b.muscle(raw.build(k, &links, base, limits.as_deref())?);
        }
        if let Some(limits) = limits {
            b = b.limits(limits);
        }
        let model = b.build().map_err(|e| FieldError::within("model", e))?;
        super::spanning::check_paths(&model)?;
        Ok(model)
    }
}

impl RawModel {
    /// The links: masses, lengths, centres of mass and inertias.
    fn links(&self, n: usize) -> Built<Vec<Link>> {
        let m = self;
        // Physically meaningful ranges: outside them the equations are
        // degenerate in double precision (a 1e-320 kg link has no inertia).
        let mass = per_item(m.mass.as_ref(), "model.mass", n, 1.0)?;
        check(
            "model.mass",
            &mass,
            |x| (1e-9..=1e9).contains(&x),
            "in [1e-9, 1e9] kg",
        )?;
        let length = per_item(m.length.as_ref(), "model.length", n, 1.0)?;
        check(
            "model.length",
            &length,
            |x| (1e-6..=1e6).contains(&x),
            "in [1e-6, 1e6] m",
        )?;
        // A uniform rod unless stated: the centre of mass at L/2 and
        // I = m L²/12 about it (docs/model.md §4).
        let rods: Vec<Link> = (0..n).map(|i| Link::rod(mass[i], length[i])).collect();
        let com = match &m.com {
            None => rods.iter().map(|l| l.com).collect(),
            Some(v) => per_item(Some(v), "model.com", n, 0.0)?,
        };
        for (i, (&c, &l)) in com.iter().zip(&length).enumerate() {
            if !(c.is_finite() && (0.0..=l).contains(&c)) {
                let name = if n > 1 {
                    format!("model.com[{i}]")
                } else {
                    "model.com".into()
                };
                return Err(FieldError::out_of_range(
                    name,
                    c,
                    "in [0, the link's length] m (from its proximal tip)",
                ));
            }
        }
        let inertia = match &m.inertia {
            None => rods.iter().map(|l| l.inertia).collect(),
            Some(v) => per_item(Some(v), "model.inertia", n, 0.0)?,
        };
        check(
            "model.inertia",
            &inertia,
            |x| (1e-12..=1e12).contains(&x),
            "in [1e-12, 1e12] kg·m² (about the centre of mass)",
        )?;
        Ok((0..n)
            .map(|i| Link {
                com: com[i],
                inertia: inertia[i],
                ..rods[i]
            })
            .collect())
    }

    /// Gravity `[gx, gy]` (m/s²).
    fn gravity(&self) -> Built<[f64; 2]> {
        let m = self;
        let gravity = match &m.gravity {
            None => [0.0, -9.81],
            Some(Value::Array(g)) if g.len() == 2 => [
                number(&g[0], "model.gravity[0]")?,
                number(&g[1], "model.gravity[1]")?,
            ],
            Some(_) => {
                return Err(FieldError::invalid(
                    "model.gravity",
                    "expected [gx, gy] (m/s²)",
                ));
            }
        };
        check(
            "model.gravity",
            &gravity,
            |g| g.abs() <= 1e6,
            "in [-1e6, 1e6] m/s²",
        )?;
        Ok(gravity)
    }

    /// `[kf, ktau, ks, kd]`: the damping and the joint-springs.
    fn damping(&self) -> Built<[f64; 4]> {
        let m = self;
        let mut damping = [0.0; 4];
        for (k, (name, v, default)) in [
            ("model.kf", &m.kf, 0.0),
            ("model.ktau", &m.ktau, 0.0),
            ("model.ks", &m.ks, 1.0),
            ("model.kd", &m.kd, 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            damping[k] = number_or(v.as_ref(), name, default)?;
            check(
                name,
                &[damping[k]],
                |x| (0.0..=1e12).contains(&x),
                "in [0, 1e12]",
            )?;
        }
        Ok(damping)
    }

    /// The joints' stated limits, if any.
    fn limits(&self, n: usize) -> Built<Option<Vec<(f64, f64)>>> {
        let m = self;
        Ok(match (&m.joint_min, &m.joint_max) {
            (None, None) => None,
            (lo, hi) => {
                let lo = per_item(lo.as_ref(), "model.joint_min", n, 0.0)?;
                let hi = per_item(hi.as_ref(), "model.joint_max", n, 2.0 * PI)?;
                for (j, (&a, &b)) in lo.iter().zip(&hi).enumerate() {
                    if !(0.0..2.0 * PI).contains(&a) {
                        return Err(FieldError::out_of_range(
                            format!("model.joint_min[{j}]"),
                            a,
                            "in [0, 2π) rad",
                        ));
                    }
                    if !(b > a && b <= 2.0 * PI) {
                        return Err(FieldError::out_of_range(
                            format!("model.joint_max[{j}]"),
                            b,
                            "in (joint_min, 2π] rad",
                        ));
                    }
                }
                Some(lo.into_iter().zip(hi).collect::<Vec<_>>())
            }
        })
    }
}

impl RawInitial {
    pub(super) fn build(&self, model: &LimbModel) -> Built<Vec<LimbState>> {
        let n = model.n();
        let postures: Vec<Vec<f64>> = match &self.random {
            Some(r) => {
                if self.theta.is_some() {
                    return Err(FieldError::invalid(
                        "initial",
                        "give either theta or [initial.random], not both",
                    ));
                }
                let count = count(r.count, "initial.random.count", 1, 100_000)?;
                let (lo, hi) = (
                    number(&r.low, "initial.random.low")?,
                    number(&r.high, "initial.random.high")?,
                );
                check("initial.random.low", &[lo], f64::is_finite, "finite")?;
                if !(hi.is_finite() && hi > lo) {
                    return Err(FieldError::out_of_range(
                        "initial.random.high",
                        hi,
                        format!("finite and > low = {lo}"),
                    ));
                }
                let mut rng = SplitMix64::new(r.seed as u64);
                (0..count)
                    .map(|_| (0..n).map(|_| lo + (hi - lo) * rng.next_f64()).collect())
                    .collect()
            }
            None => vec![per_item(self.theta.as_ref(), "initial.theta", n, PI)?],
        };
        let omega = per_item(self.omega.as_ref(), "initial.omega", n, 0.0)?;
        check("initial.omega", &omega, f64::is_finite, "finite")?;
        let mut out = Vec::with_capacity(postures.len());
        for (k, theta) in postures.into_iter().enumerate() {
            if let Some(j) = model.first_joint_out_of_range(&theta) {
                let (lo, hi) = model.joint_range(j);
                let which = if self.random.is_some() {
                    format!("initial.random (posture {k}), joint {}", j + 1)
                } else if n > 1 {
                    format!("initial.theta[{j}]")
                } else {
                    "initial.theta".to_string()
                };
                let by = if model.pair(j).is_some() && model.spanning().is_empty() {
                    "set by the muscles' xmin and xmax (theta_min and theta_max of an identical pair)"
                        .to_string()
                } else {
                    // The joint's limits, and the muscles linear in it alone,
                    // or a spanning muscle's length range.
                    let names: Vec<&str> = model
                        .muscles()
                        .iter()
                        .filter(|m| m.path.crossed().contains(&j))
                        .map(|m| m.name.as_str())
                        .collect();
                    format!(
                        "set by model.joint_min and joint_max and the length ranges of the muscles that cross it ({})",
                        names.join(", ")
                    )
                };
                return Err(FieldError::out_of_range(
                    which,
                    format!("{:.6} rad", theta[j]),
                    format!("inside the joint's range ({lo:.6}, {hi:.6}) rad, {by}"),
                ));
            }
            out.push(LimbState {
                theta,
                omega: omega.clone(),
                muscle_state: Vec::new(),
            });
        }
        Ok(out)
    }
}

impl RawSimulation {
    pub(super) fn build(&self, n: usize) -> Built<Simulation> {
        let d = SolverSettings::default();
        let duration = number_or(self.duration.as_ref(), "simulation.duration", 10.0)?;
        check(
            "simulation.duration",
            &[duration],
            positive,
            "> 0 and finite",
        )?;
        let sample_interval = number_or(
            self.sample_interval.as_ref(),
            "simulation.sample_interval",
            0.01,
        )?;
        check(
            "simulation.sample_interval",
            &[sample_interval],
            positive,
            "> 0 and finite",
        )?;
        let store_every = count(
            self.store_every.unwrap_or(1),
            "simulation.store_every",
            1,
            i64::from(u32::MAX),
        )?;
        let method = match &self.method {
            None => None,
            Some(name) => Some(name.parse::<Method>().map_err(|_| {
                FieldError::invalid(
                    "simulation.method",
                    format!("\"{name}\" is not a method: expected {}", Method::names()),
                )
            })?),
        };
        // The ranges are the solver settings' own (SolverSettings::validate),
        // the same for a file, a variant and an option; only the types are
        // checked here.
        let solver = SolverSettings {
            adaptive: AdaptiveSettings {
                method,
                rtol: number_or(self.rtol.as_ref(), "simulation.rtol", d.adaptive.rtol)?,
                atol: number_or(self.atol.as_ref(), "simulation.atol", d.adaptive.atol)?,
            },
            max_steps: count(
                self.max_steps.unwrap_or(i64::from(d.max_steps)),
                "simulation.max_steps",
                0,
                i64::from(u32::MAX),
            )? as u32,
            fixed: FixedStepSettings {
                dt: number_or(self.dt.as_ref(), "simulation.dt", d.fixed.dt)?,
                substeps: count(
                    self.substeps.unwrap_or(d.fixed.substeps as i64),
                    "simulation.substeps",
                    0,
                    i64::from(u32::MAX),
                )?,
                rest_tolerance: match &self.rest_tolerance_deg {
                    None => None,
                    Some(v) => {
                        let field = "simulation.rest_tolerance_deg";
                        let deg = number(v, field)?;
                        if !(deg > 0.0 && deg <= 1.0) {
                            return Err(FieldError::out_of_range(field, deg, "in (0, 1] degree"));
                        }
                        Some(deg.to_radians())
                    }
                },
            },
        };
        solver
            .validate()
            .map_err(|e| FieldError::within("simulation", e))?;
        crate::check_sampling(duration, sample_interval, store_every, n)
            .map_err(|e| FieldError::invalid("simulation", e.to_string()))?;
        Ok(Simulation {
            duration,
            sample_interval,
            store_every,
            solver,
        })
    }
}

impl RawCondition {
    fn build(&self, field: &str, model: &LimbModel) -> Built<Condition> {
        if self.name.trim().is_empty() {
            return Err(FieldError::invalid(
                format!("{field}.name"),
                "must not be empty",
            ));
        }
        let field = format!("conditions.{}", self.name);
        let constant = (self.a_a.is_some() && self.a_b.is_some()) || self.a.is_some();
        let partial = self.a_a.is_some() != self.a_b.is_some();
        let schedule = match (constant && !partial, &self.keyframes) {
            (true, None) => {
                if self.period.is_some() {
                    return Err(FieldError::invalid(
                        format!("{field}.period"),
                        "applies to keyframes only",
                    ));
                }
                ActivationSchedule::constant(activations(
                    model,
                    self.a_a.as_ref(),
                    self.a_b.as_ref(),
                    self.a.as_ref(),
                    &field,
                )?)
            }
            (false, Some(kfs)) if !partial => {
                let mut frames = Vec::with_capacity(kfs.len());
                for (k, kf) in kfs.iter().enumerate() {
                    let f = format!("{field}.keyframes[{k}]");
                    frames.push(Keyframe {
                        t: number(&kf.t, &format!("{f}.t"))?,
                        activation: activations(
                            model,
                            kf.a_a.as_ref(),
                            kf.a_b.as_ref(),
                            kf.a.as_ref(),
                            &f,
                        )?,
                        interpolation: match kf.interpolation {
                            RawInterpolation::Hold => Interpolation::Hold,
                            RawInterpolation::Linear => Interpolation::Linear,
                        },
                    });
                }
                let period = self
                    .period
                    .as_ref()
                    .map(|p| number(p, &format!("{field}.period")))
                    .transpose()?;
                ActivationSchedule::new(frames, period)
            }
            _ => {
                return Err(FieldError::invalid(
                    &field,
                    "give either aA and aB or a (constant activations) or [[keyframes]], not both or neither",
                ));
            }
        }
        .map_err(|e| FieldError::within(&field, e))?;
        Ok(Condition {
            name: self.name.clone(),
            schedule,
        })
    }
}
