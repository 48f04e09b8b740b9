//! `[muscles]`: each joint's antagonist pair, built from the raw table —
//! an identical pair given once in joint angles, or each muscle in its own
//! coordinate; Voigt or Hill; with or without activation dynamics.

use super::error::{Built, FieldError};
use super::raw::{RawMuscle, RawMuscleModel, RawMuscles, RawPair};
use super::values::{check, non_negative, number, per_item, positive};
use std::f64::consts::PI;
use std::sync::Arc;
use toml::Value;
use trilimb_muscles::{
    AntagonistPair, HillParams, Muscle, MuscleError, MuscleSpec, Voigt, VoigtParams,
    curves::default_kl,
};

/// Per-joint muscle parameters shared by both muscles unless overridden.
struct Common {
    fmax: Vec<f64>,
    kpe: Vec<f64>,
    kv: Vec<f64>,
    kl: Vec<f64>,
}

impl Common {
    /// Joint `j`'s muscle with these shared values and its own lengths.
    fn params(&self, j: usize, x0: f64, xmin: f64, xmax: f64) -> VoigtParams {
        VoigtParams {
            fmax: self.fmax[j],
            x0,
            xmin,
            xmax,
            kl: self.kl[j],
            kpe: self.kpe[j],
            kv: self.kv[j],
        }
    }
}

fn common(
    prefix: &str,
    n: usize,
    fmax: Option<&Value>,
    kpe: Option<&Value>,
    kv: Option<&Value>,
    kl: Option<&Value>,
    defaults: Option<&Common>,
) -> Built<Common> {
    let get = |v: Option<&Value>, name: &str, d: Option<&Vec<f64>>, dflt: f64| match (v, d) {
        (None, Some(d)) => Ok(d.clone()),
        _ => per_item(v, &format!("{prefix}{name}"), n, dflt),
    };
    let c = Common {
        fmax: get(fmax, "Fmax", defaults.map(|d| &d.fmax), 1.0)?,
        kpe: get(kpe, "kpe", defaults.map(|d| &d.kpe), 0.1)?,
        kv: get(kv, "kv", defaults.map(|d| &d.kv), 0.2)?,
        kl: get(kl, "kl", defaults.map(|d| &d.kl), default_kl())?,
    };
    check(
        &format!("{prefix}Fmax"),
        &c.fmax,
        positive,
        "> 0 and finite",
    )?;
    check(
        &format!("{prefix}kpe"),
        &c.kpe,
        non_negative,
        ">= 0 and finite",
    )?;
    check(
        &format!("{prefix}kv"),
        &c.kv,
        non_negative,
        ">= 0 and finite",
    )?;
    check(&format!("{prefix}kl"), &c.kl, positive, "> 0 and finite")?;
    Ok(c)
}

impl RawMuscles {
    /// Each joint's pair; none at all for `pair = "none"`.
    pub(super) fn build(&self, n: usize, length: &[f64]) -> Built<Vec<AntagonistPair>> {
        if self.pair == RawPair::None {
            return self.no_pairs().map(|()| Vec::new());
        }
        let phi = per_item(self.phi.as_ref(), "muscles.phi", n, 0.2)?;
        check("muscles.phi", &phi, |p| p > 0.0 && p < PI, "in (0, π) rad")?;
        let muscles = if self.pair == RawPair::Spec {
            self.specs_given(n)?
        } else {
            self.specs_of_table(n)?
        };
        let mut pairs = Vec::with_capacity(n);
        for (j, [fa, fb]) in muscles.into_iter().enumerate() {
            let (pa, pb) = (fa.length_range(), fb.length_range());
            let r = 0.5 * length[j] * phi[j].sin();
            let pair = AntagonistPair::new(fa, fb, r).map_err(|_| {
                FieldError::invalid(
                    "muscles",
                    format!(
                        "joint {}: the flexor's range ({:.4}, {:.4}) and the extensor's range reflected to joint angles ({:.4}, {:.4}) do not overlap",
                        j + 1,
                        pa.0,
                        pa.1,
                        2.0 * PI - pb.1,
                        2.0 * PI - pb.0
                    ),
                )
            })?;
            pairs.push(pair);
        }
        Ok(pairs)
    }

    /// The table's muscle parameters that are given, by name: what
    /// `pair = "spec"` and `pair = "none"` leave to other tables.
    fn parameters_given(&self) -> Option<&'static str> {
        [
            ("model", self.model.is_some()),
            ("Fmax", self.fmax.is_some()),
            ("kpe", self.kpe.is_some()),
            ("kv", self.kv.is_some()),
            ("kl", self.kl.is_some()),
            ("theta0", self.theta0.is_some()),
            ("theta_min", self.theta_min.is_some()),
            ("theta_max", self.theta_max.is_some()),
            ("kT", self.k_t.is_some()),
            ("tendon_toe", self.tendon_toe.is_some()),
            ("beta", self.beta.is_some()),
            ("tau_act", self.tau_act.is_some()),
            ("tau_deact", self.tau_deact.is_some()),
            ("A", self.a.is_some()),
            ("B", self.b.is_some()),
        ]
        .into_iter()
        .find_map(|(name, given)| given.then_some(name))
    }

    /// `pair = "none"`: the table holds nothing else.
    fn no_pairs(&self) -> Built<()> {
        let extra = [
            ("phi", self.phi.is_some()),
            ("joints", self.joints.is_some()),
        ]
        .into_iter()
        .find_map(|(name, given)| given.then_some(name));
        if let Some(name) = self.parameters_given().or(extra) {
            return Err(FieldError::invalid(
                format!("muscles.{name}"),
                "pair = \"none\" has no pairs: every muscle is a [[muscle]]",
            ));
        }
        Ok(())
    }

    /// `pair = "spec"`: each joint's flexor and extensor from
    /// `[[muscles.joints]]`, any model `MuscleSpec` has; of the table's
    /// other fields only `phi` applies.
    fn specs_given(&self, n: usize) -> Built<Vec<[Arc<dyn Muscle>; 2]>> {
        if let Some(name) = self.parameters_given() {
            return Err(FieldError::invalid(
                format!("muscles.{name}"),
                "pair = \"spec\" gives every muscle parameter in [[muscles.joints]]; of the [muscles] table only phi applies",
            ));
        }
        let joints = self.joints.as_deref().unwrap_or_default();
        if joints.len() != n {
            return Err(FieldError::invalid(
                "muscles.joints",
                format!(
                    "pair = \"spec\" needs one [[muscles.joints]] per joint: {n}, found {}",
                    joints.len()
                ),
            ));
        }
        let one = |v: &Value, field: String| -> Built<Arc<dyn Muscle>> {
            let spec: MuscleSpec =
                numbers(v, &field)?
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        FieldError::invalid(
                            field.clone(),
                            format!(
                                "not a muscle spec ({}): a table named by its model",
                                e.message().trim()
                            ),
                        )
                    })?;
            spec.build()
                .map_err(|e| FieldError::invalid(field, e.to_string()))
        };
        joints
            .iter()
            .enumerate()
            .map(|(j, m)| {
                Ok([
                    one(&m.flexor, format!("muscles.joints[{j}].flexor"))?,
                    one(&m.extensor, format!("muscles.joints[{j}].extensor"))?,
                ])
            })
            .collect()
    }

    /// `pair = "identical"` or `"per_muscle"`: the flat table, one model for
    /// every muscle.
    fn specs_of_table(&self, n: usize) -> Built<Vec<[Arc<dyn Muscle>; 2]>> {
        if self.joints.is_some() {
            return Err(FieldError::invalid(
                "muscles.joints",
                "[[muscles.joints]] belongs to pair = \"spec\"",
            ));
        }
        let hill = self.tendons(n)?;
        let activation_dynamics = self.activation_dynamics(n)?;
        let shared = common(
            "muscles.",
            n,
            self.fmax.as_ref(),
            self.kpe.as_ref(),
            self.kv.as_ref(),
            self.kl.as_ref(),
            None,
        )?;
        // (flexor, extensor) parameters per joint, with the field prefix of each.
        let (params, prefixes) = match self.pair {
            RawPair::Identical => (self.identical(n, &shared)?, ["muscles.", "muscles."]),
            RawPair::PerMuscle | RawPair::Spec | RawPair::None => {
                (self.per_muscle(n, &shared)?, ["muscles.A.", "muscles.B."])
            }
        };
        let mut muscles = Vec::with_capacity(n);
        for (j, [pa, pb]) in params.into_iter().enumerate() {
            let field = |m: usize, name: &str| {
                let name = match (self.pair, name) {
                    (RawPair::Identical, "x0") => "theta0",
                    (RawPair::Identical, "xmin") => "theta_min",
                    (RawPair::Identical, "xmax") => "theta_max",
                    (_, other) => other,
                };
                let idx = if n > 1 {
                    format!("[{j}]")
                } else {
                    String::new()
                };
                format!("{}{name}{idx}", prefixes[m])
            };
            // The fibres first, so that their errors name the field that
            // set them; then the whole muscle from its spec.
            Voigt::new(pa).map_err(|e| describe(&e, &field(0, name_of(&e))))?;
            Voigt::new(pb).map_err(|e| describe(&e, &field(1, name_of(&e))))?;
            let muscle = |fibre: VoigtParams| -> Built<Arc<dyn Muscle>> {
                let base = match &hill {
                    None => MuscleSpec::Voigt(fibre),
                    Some((k, toe, beta)) => MuscleSpec::Hill(HillParams {
                        fibre,
                        tendon_stiffness: k[j],
                        tendon_toe_force: toe[j],
                        fibre_damping: beta[j],
                    }),
                };
                let spec = match &activation_dynamics {
                    None => base,
                    Some((ta, td)) => MuscleSpec::ActivationDynamics {
                        tau_act: ta[j],
                        tau_deact: td[j],
                        inner: Box::new(base),
                    },
                };
                spec.build().map_err(|e| in_muscles(&e))
            };
            muscles.push([muscle(pa)?, muscle(pb)?]);
        }
        Ok(muscles)
    }

    /// The tendons of `model = "hill"` (kT, the toe force and the fibres'
    /// damping, per joint); `None` for Voigt muscles, which refuse them.
    fn tendons(&self, n: usize) -> Built<Option<Tendons>> {
        match self.model.unwrap_or_default() {
            RawMuscleModel::Voigt => {
                for (v, name) in [
                    (&self.k_t, "kT"),
                    (&self.tendon_toe, "tendon_toe"),
                    (&self.beta, "beta"),
                ] {
                    if v.is_some() {
                        return Err(FieldError::invalid(
                            format!("muscles.{name}"),
                            "a tendon parameter, for model = \"hill\" only (this is model = \"voigt\")",
                        ));
                    }
                }
                Ok(None)
            }
            RawMuscleModel::Hill => {
                let Some(k_t) = &self.k_t else {
                    return Err(FieldError::missing(
                        "muscles.kT",
                        "model = \"hill\" needs the tendon stiffness kT (Fmax per rad, > 0)",
                    ));
                };
                let k_t = per_item(Some(k_t), "muscles.kT", n, 0.0)?;
                check(
                    "muscles.kT",
                    &k_t,
                    |k| k > 0.0 && k <= 1e12,
                    "in (0, 1e12] Fmax/rad",
                )?;
                let toe = per_item(self.tendon_toe.as_ref(), "muscles.tendon_toe", n, 0.1)?;
                check(
                    "muscles.tendon_toe",
                    &toe,
                    |k| k > 0.0 && k <= 1e6,
                    "in (0, 1e6] Fmax",
                )?;
                let beta = per_item(self.beta.as_ref(), "muscles.beta", n, 0.1)?;
                check(
                    "muscles.beta",
                    &beta,
                    |k| k > 0.0 && k <= 1e6,
                    "in (0, 1e6] Fmax·s/rad",
                )?;
                Ok(Some((k_t, toe, beta)))
            }
        }
    }

    /// The activation dynamics' time constants (τ_act, τ_deact per joint),
    /// if given: both or neither.
    fn activation_dynamics(&self, n: usize) -> Built<Option<(Vec<f64>, Vec<f64>)>> {
        match (&self.tau_act, &self.tau_deact) {
            (None, None) => Ok(None),
            (Some(a), Some(d)) => {
                let a = per_item(Some(a), "muscles.tau_act", n, 0.0)?;
                check(
                    "muscles.tau_act",
                    &a,
                    |t| t > 0.0 && t <= 1e3,
                    "in (0, 1000] s",
                )?;
                let d = per_item(Some(d), "muscles.tau_deact", n, 0.0)?;
                check(
                    "muscles.tau_deact",
                    &d,
                    |t| t > 0.0 && t <= 1e3,
                    "in (0, 1000] s",
                )?;
                Ok(Some((a, d)))
            }
            _ => Err(FieldError::invalid(
                "muscles",
                "activation dynamics need both tau_act and tau_deact (s)",
            )),
        }
    }

    /// `pair = "identical"`: each joint's flexor in joint angles, its
    /// extensor the mirror image.
    fn identical(&self, n: usize, shared: &Common) -> Built<Vec<[VoigtParams; 2]>> {
        if self.a.is_some() || self.b.is_some() {
            return Err(FieldError::invalid(
                "muscles",
                "pair = \"identical\" takes theta0, theta_min, theta_max; [muscles.A] and [muscles.B] belong to pair = \"per_muscle\"",
            ));
        }
        fn req<'v>(v: &'v Option<Value>, name: &str) -> Built<&'v Value> {
            v.as_ref().ok_or_else(|| {
                FieldError::missing(
                    format!("muscles.{name}"),
                    "pair = \"identical\" needs theta0, theta_min and theta_max (joint angles, rad)",
                )
            })
        }
        let t0 = per_item(Some(req(&self.theta0, "theta0")?), "muscles.theta0", n, 0.0)?;
        let lo = per_item(
            Some(req(&self.theta_min, "theta_min")?),
            "muscles.theta_min",
            n,
            0.0,
        )?;
        let hi = per_item(
            Some(req(&self.theta_max, "theta_max")?),
            "muscles.theta_max",
            n,
            0.0,
        )?;
        Ok((0..n)
            .map(|j| {
                let a = shared.params(j, t0[j], lo[j], hi[j]);
                [a, a.reflected()]
            })
            .collect())
    }

    /// `pair = "per_muscle"`: `[muscles.A]` and `[muscles.B]` in their own
    /// coordinates, the shared fields as their defaults.
    fn per_muscle(&self, n: usize, shared: &Common) -> Built<Vec<[VoigtParams; 2]>> {
        if self.theta0.is_some() || self.theta_min.is_some() || self.theta_max.is_some() {
            return Err(FieldError::invalid(
                "muscles",
                "pair = \"per_muscle\" takes [muscles.A] and [muscles.B] in own coordinates; theta0, theta_min, theta_max belong to pair = \"identical\"",
            ));
        }
        let (Some(ra), Some(rb)) = (&self.a, &self.b) else {
            return Err(FieldError::invalid(
                "muscles",
                "pair = \"per_muscle\" needs both [muscles.A] and [muscles.B]",
            ));
        };
        let one = |r: &RawMuscle, name: &str| -> Built<Vec<VoigtParams>> {
            let prefix = format!("muscles.{name}.");
            let c = common(
                &prefix,
                n,
                r.fmax.as_ref(),
                r.kpe.as_ref(),
                r.kv.as_ref(),
                r.kl.as_ref(),
                Some(shared),
            )?;
            let x0 = per_item(Some(&r.x0), &format!("{prefix}x0"), n, 0.0)?;
            let xmin = per_item(Some(&r.xmin), &format!("{prefix}xmin"), n, 0.0)?;
            let xmax = per_item(Some(&r.xmax), &format!("{prefix}xmax"), n, 0.0)?;
            Ok((0..n)
                .map(|j| c.params(j, x0[j], xmin[j], xmax[j]))
                .collect())
        };
        let (pa, pb) = (one(ra, "A")?, one(rb, "B")?);
        Ok(pa.into_iter().zip(pb).map(|(a, b)| [a, b]).collect())
    }
}

/// kT, the tendon's toe force and the fibres' damping, per joint.
type Tendons = (Vec<f64>, Vec<f64>, Vec<f64>);

/// `v` with every leaf a number: a number or an expression string is
/// evaluated (`x0 = "pi - 1"`), tables are walked, anything else is refused
/// under its field.
pub(super) fn numbers(v: &Value, field: &str) -> Built<Value> {
    Ok(match v {
        Value::Table(t) => Value::Table(
            t.iter()
                .map(|(k, v)| Ok((k.clone(), numbers(v, &format!("{field}.{k}"))?)))
                .collect::<Built<_>>()?,
        ),
        v => Value::Float(number(v, field)?),
    })
}

fn name_of(e: &MuscleError) -> &'static str {
    match e {
        MuscleError::InvalidParameter { name, .. } => name,
    }
}

/// A muscle's own parameter out of range, under `muscles.` (the tendon and
/// activation parameters, one value per joint).
fn in_muscles(e: &MuscleError) -> FieldError {
    match e {
        MuscleError::InvalidParameter {
            name,
            value,
            allowed,
        } => FieldError::out_of_range(format!("muscles.{name}"), value, *allowed),
    }
}

/// A fibre parameter out of range, under the field that set it.
fn describe(e: &MuscleError, field: &str) -> FieldError {
    match e {
        MuscleError::InvalidParameter { value, allowed, .. } => {
            // `> xmin` names the muscle's parameter; say which field it is.
            let partner = field
                .replace("xmax", "xmin")
                .replace("theta_max", "theta_min");
            let allowed = if partner != field {
                allowed.replace("xmin", &partner)
            } else {
                allowed.to_string()
            };
            FieldError::out_of_range(field, value, allowed)
        }
    }
}
