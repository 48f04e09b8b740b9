//! `[[muscle]]`: a muscle on a path of its own (docs/model.md §9,
//! docs/scenarios.md), and the activations of a condition by muscle name.

use super::error::{Built, FieldError};
use super::muscles::numbers;
use super::raw::{RawAttachment, RawPathKind, RawSide, RawSpanningMuscle};
use super::values::{number, per_item};
use crate::path::{Attachment, Body, MusclePath, Side};
use crate::{BaseAnchor, LimbModel, LimbMuscle, Link};
use toml::Value;
use trilimb_muscles::MuscleSpec;

/// Samples per crossed joint when a two-point path is checked for a zero
/// length over its joints' ranges.
const ZERO_LENGTH_GRID: usize = 24;

impl RawSpanningMuscle {
    /// The muscle, `k`-th of the `[[muscle]]` tables, on the limb of
    /// `links` pinned at `base`.
    /// `limits`: the joints' stated limits, if any (else `(0, 2π)`).
    pub(super) fn build(
        &self,
        k: usize,
        links: &[Link],
        base: BaseAnchor,
        limits: Option<&[(f64, f64)]>,
    ) -> Built<LimbMuscle> {
        let n = links.len();
        if self.name.trim().is_empty() {
            return Err(FieldError::invalid(
                format!("muscle[{k}].name"),
                "must not be empty",
            ));
        }
        let field = format!("muscle.{}", self.name);
        let spec = self.spec(&field)?;
        let reference = self.reference(&field, n, limits)?;
        let path = match self.path {
            RawPathKind::Joint => self.joint_path(&field, n)?,
            RawPathKind::Arms => self.arms_path(&field, n, reference.as_deref(), &spec)?,
            RawPathKind::Points => self.points_path(&field, n)?,
        };
        let spec = match (spec, &reference, self.path) {
            (MuscleSpec::Exponential(p), Some(r), RawPathKind::Points) => {
                self.in_metres(p, &field, &path, r, links, base)?
            }
            (s, _, _) => s,
        };
        let muscle = self
            .short_range(spec, &field)?
            .build()
            .map_err(|e| FieldError::invalid(format!("{field}.spec"), e.to_string()))?;
        Ok(LimbMuscle {
            name: self.name.clone(),
            muscle,
            path,
        })
    }

    /// The `spec` table as a [`MuscleSpec`].
    fn spec(&self, field: &str) -> Built<MuscleSpec> {
        numbers(&self.spec, &format!("{field}.spec"))?
            .try_into()
            .map_err(|e: toml::de::Error| {
                FieldError::invalid(
                    format!("{field}.spec"),
                    format!(
                        "not a muscle spec ({}): a table named by its model",
                        e.message().trim()
                    ),
                )
            })
    }

    /// The `reference` posture, if given, each angle within its joint's
    /// limits.
    fn reference(
        &self,
        field: &str,
        n: usize,
        limits: Option<&[(f64, f64)]>,
    ) -> Built<Option<Vec<f64>>> {
        let Some(r) = &self.reference else {
            return Ok(None);
        };
        let r = per_item(Some(r), &format!("{field}.reference"), n, 0.0)?;
        for (j, &t) in r.iter().enumerate() {
            let (lo, hi) = limits.map_or((0.0, 2.0 * std::f64::consts::PI), |l| l[j]);
            if !(t >= lo && t <= hi) {
                return Err(FieldError::out_of_range(
                    format!("{field}.reference[{j}]"),
                    t,
                    format!("a joint angle within the joint's limits [{lo:.6}, {hi:.6}] rad"),
                ));
            }
        }
        Ok(Some(r))
    }

    /// `path = "joint"`: one joint, one side, a constant moment arm.
    fn joint_path(&self, field: &str, n: usize) -> Built<MusclePath> {
        refuse_others(
            field,
            &[
                ("arms", self.arms.is_some()),
                ("scale", self.scale.is_some()),
                ("at", self.at.is_some()),
                ("reference", self.reference.is_some()),
                ("origin", self.origin.is_some()),
                ("insertion", self.insertion.is_some()),
            ],
            "\"arms\" or \"points\"",
        )?;
        let joint = joint_index(self.joint, &format!("{field}.joint"), n)?;
        let side = match self.side {
            Some(RawSide::Flexor) => Side::Flexor,
            Some(RawSide::Extensor) => Side::Extensor,
            None => {
                return Err(FieldError::missing(
                    format!("{field}.side"),
                    "\"flexor\" or \"extensor\"",
                ));
            }
        };
        let r = match &self.moment_arm {
            Some(v) => number(v, &format!("{field}.moment_arm"))?,
            None => {
                return Err(FieldError::missing(
                    format!("{field}.moment_arm"),
                    "the moment arm r (m), > 0",
                ));
            }
        };
        MusclePath::joint(joint, side, r)
            .map_err(|e| FieldError::invalid(format!("{field}.moment_arm"), e.to_string()))
    }

    /// `path = "arms"`: a constant moment arm at every joint, the muscle's
    /// coordinate `at` in the `reference` posture.
    fn arms_path(
        &self,
        field: &str,
        n: usize,
        reference: Option<&[f64]>,
        spec: &MuscleSpec,
    ) -> Built<MusclePath> {
        refuse_others(
            field,
            &[
                ("joint", self.joint.is_some()),
                ("side", self.side.is_some()),
                ("moment_arm", self.moment_arm.is_some()),
                ("origin", self.origin.is_some()),
                ("insertion", self.insertion.is_some()),
            ],
            "\"joint\" or \"points\"",
        )?;
        let Some(arms) = &self.arms else {
            return Err(FieldError::missing(
                format!("{field}.arms"),
                "the moment arm at every joint (m), 0 where the muscle does not cross",
            ));
        };
        let arms = per_item(Some(arms), &format!("{field}.arms"), n, 0.0)?;
        for (j, d) in arms.iter().enumerate() {
            if !d.is_finite() || d.abs() > 10.0 {
                return Err(FieldError::out_of_range(
                    format!("{field}.arms[{j}]"),
                    d,
                    "finite, in [-10, 10] m",
                ));
            }
        }
        let Some(reference) = reference else {
            return Err(FieldError::missing(
                format!("{field}.reference"),
                "the joint angles (rad) where the muscle's coordinate is `at`",
            ));
        };
        let scale = scale(self.scale.as_ref(), field)?;
        let at = match (&self.at, spec) {
            (Some(v), _) => number(v, &format!("{field}.at"))?,
            (None, MuscleSpec::Exponential(p)) => p.l0,
            (None, _) => {
                return Err(FieldError::missing(
                    format!("{field}.at"),
                    "the muscle's own coordinate at `reference`",
                ));
            }
        };
        let arms: Vec<(usize, f64)> = arms.into_iter().enumerate().collect();
        MusclePath::arms(&arms, scale, at, reference).map_err(|e| path_error(field, e))
    }

    /// `path = "points"`: straight between an origin and an insertion.
    fn points_path(&self, field: &str, n: usize) -> Built<MusclePath> {
        refuse_others(
            field,
            &[
                ("joint", self.joint.is_some()),
                ("side", self.side.is_some()),
                ("moment_arm", self.moment_arm.is_some()),
                ("arms", self.arms.is_some()),
                ("at", self.at.is_some()),
            ],
            "\"joint\" or \"arms\"",
        )?;
        let (Some(o), Some(i)) = (&self.origin, &self.insertion) else {
            return Err(FieldError::missing(
                format!("{field}.origin"),
                "origin and insertion, each { body = \"ground\" or a link number, point = [x, y] }",
            ));
        };
        let origin = attachment(o, &format!("{field}.origin"), n)?;
        let insertion = attachment(i, &format!("{field}.insertion"), n)?;
        let scale = scale(self.scale.as_ref(), field)?;
        MusclePath::points(origin, insertion, scale).map_err(|e| path_error(field, e))
    }

    /// The reference length of a muscle in metres on a two-point path: its
    /// length at `reference`, on the limb of these links with this muscle
    /// alone.
    fn in_metres(
        &self,
        mut p: trilimb_muscles::ExponentialParams,
        field: &str,
        path: &MusclePath,
        reference: &[f64],
        links: &[Link],
        base: BaseAnchor,
    ) -> Built<MuscleSpec> {
        let draft = links
            .iter()
            .fold(LimbModel::builder().base(base), |b, l| b.segment(*l))
            .muscle(LimbMuscle {
                name: self.name.clone(),
                muscle: MuscleSpec::Exponential(p)
                    .build()
                    .map_err(|e| FieldError::invalid(format!("{field}.spec"), e.to_string()))?,
                path: path.clone(),
            })
            .build()
            .map_err(|e| path_error(field, e))?;
        p.l0 = path.coordinate(&draft, reference) * path.scale();
        Ok(MuscleSpec::Exponential(p))
    }

    /// `short_range`, a muscle in metres' short-range stiffness as a
    /// multiple of its force per reference length.
    fn short_range(&self, spec: MuscleSpec, field: &str) -> Built<MuscleSpec> {
        match (spec, &self.short_range) {
            (MuscleSpec::Exponential(mut p), Some(g)) => {
                let f = format!("{field}.short_range");
                let g = number(g, &f)?;
                if !(g.is_finite() && g > 0.0 && g <= 1e3) {
                    return Err(FieldError::out_of_range(f, g, "in (0, 1000]"));
                }
                p.stiffness = g / p.l0;
                Ok(MuscleSpec::Exponential(p))
            }
            (_, Some(_)) => Err(FieldError::invalid(
                format!("{field}.short_range"),
                "applies to a muscle in metres (spec = { exponential = … })",
            )),
            (s, None) => Ok(s),
        }
    }
}

/// A field of another kind of path, given: refused, naming the kinds it
/// belongs to.
fn refuse_others(field: &str, given: &[(&str, bool)], kinds: &str) -> Built<()> {
    match given.iter().find(|(_, present)| *present) {
        Some((name, _)) => Err(FieldError::invalid(
            format!("{field}.{name}"),
            format!("belongs to path = {kinds}"),
        )),
        None => Ok(()),
    }
}

fn path_error(field: &str, e: crate::BackendError) -> FieldError {
    FieldError::invalid(field, e.to_string())
}

fn scale(v: Option<&Value>, field: &str) -> Built<f64> {
    let s = v.map_or(Ok(1.0), |v| number(v, &format!("{field}.scale")))?;
    if !(s.is_finite() && (1e-6..=1e3).contains(&s)) {
        return Err(FieldError::out_of_range(
            format!("{field}.scale"),
            s,
            "in [1e-6, 1000] m per unit of the muscle's own coordinate",
        ));
    }
    Ok(s)
}

/// A joint number counting from 1, as 0-based.
fn joint_index(v: Option<i64>, field: &str, n: usize) -> Built<usize> {
    match v {
        Some(j) if j >= 1 && (j as usize) <= n => Ok(j as usize - 1),
        Some(j) => Err(FieldError::out_of_range(
            field,
            j,
            format!("a joint of the limb, 1 to {n}"),
        )),
        None => Err(FieldError::missing(
            field,
            "the joint it crosses, counting from 1",
        )),
    }
}

fn attachment(a: &RawAttachment, field: &str, n: usize) -> Built<Attachment> {
    let body = match &a.body {
        Value::String(s) if s == "ground" => Body::Ground,
        Value::Integer(k) if *k >= 1 && (*k as usize) <= n => Body::Link(*k as usize - 1),
        Value::Integer(k) => {
            return Err(FieldError::out_of_range(
                format!("{field}.body"),
                k,
                format!("\"ground\" or a link of the limb, 1 to {n}"),
            ));
        }
        _ => {
            return Err(FieldError::invalid(
                format!("{field}.body"),
                "\"ground\" or a link number (counting from 1)",
            ));
        }
    };
    let point = match &a.point {
        Value::Array(p) if p.len() == 2 => [
            number(&p[0], &format!("{field}.point[0]"))?,
            number(&p[1], &format!("{field}.point[1]"))?,
        ],
        _ => {
            return Err(FieldError::invalid(
                format!("{field}.point"),
                "expected [x, y] (m) in the body's frame",
            ));
        }
    };
    for (i, x) in point.iter().enumerate() {
        if !(x.is_finite() && x.abs() <= 1e3) {
            return Err(FieldError::out_of_range(
                format!("{field}.point[{i}]"),
                x,
                "finite, in [-1000, 1000] m",
            ));
        }
    }
    Ok(Attachment { body, point })
}

/// Checks every spanning muscle of `model` for a path of zero length
/// anywhere in its joints' ranges (on a grid of [`ZERO_LENGTH_GRID`] points
/// per crossed joint, up to three joints).
pub(super) fn check_paths(model: &LimbModel) -> Built<()> {
    let mid: Vec<f64> = model
        .joint_ranges()
        .iter()
        .map(|&(lo, hi)| 0.5 * (lo + hi))
        .collect();
    for &k in model.spanning() {
        let m = &model.muscles()[k];
        if m.path.attachments().is_none() {
            continue;
        }
        let crossed = m.path.crossed();
        let dims = crossed.len().min(3);
        let total = ZERO_LENGTH_GRID.pow(dims as u32);
        let mut theta = mid.clone();
        let mut shortest = f64::INFINITY;
        for cell in 0..total {
            let mut c = cell;
            for &j in crossed.iter().take(dims) {
                let (lo, hi) = model.joint_range(j);
                let i = c % ZERO_LENGTH_GRID;
                c /= ZERO_LENGTH_GRID;
                theta[j] = lo + (hi - lo) * (i as f64 + 0.5) / ZERO_LENGTH_GRID as f64;
            }
            shortest = shortest.min(m.path.coordinate(model, &theta) * m.path.scale());
        }
        let scale: f64 = model.links().iter().map(|l| l.length).sum();
        if shortest <= 1e-6 * scale {
            return Err(FieldError::invalid(
                format!("muscle.{}", m.name),
                format!(
                    "its path's length comes to {shortest:.3e} m within its joints' ranges: a muscle of zero length has no direction"
                ),
            ));
        }
    }
    Ok(())
}

/// One activation per muscle of `model` from a condition's or keyframe's
/// `aA`, `aB` (per joint, for a limb with a pair at every joint) and `a`
/// (by muscle name); a muscle given neither is at 0.
pub(super) fn activations(
    model: &LimbModel,
    a_a: Option<&Value>,
    a_b: Option<&Value>,
    a: Option<&Value>,
    field: &str,
) -> Built<Vec<f64>> {
    let n = model.n();
    let mut act = vec![0.0; model.n_muscles()];
    match (a_a, a_b) {
        (None, None) => {}
        (Some(va), Some(vb)) => {
            if model.joint_pairs().iter().any(Option::is_none) {
                return Err(FieldError::invalid(
                    format!("{field}.aA"),
                    "aA and aB give each joint's pair, and this limb has a joint without one: give `a` by muscle name",
                ));
            }
            let aa = per_item(Some(va), &format!("{field}.aA"), n, 0.0)?;
            let ab = per_item(Some(vb), &format!("{field}.aB"), n, 0.0)?;
            for (name, values) in [("aA", &aa), ("aB", &ab)] {
                super::values::check(
                    &format!("{field}.{name}"),
                    values,
                    |x| (0.0..=1.0).contains(&x),
                    "in [0, 1]",
                )?;
            }
            for (j, p) in model.joint_pairs().iter().enumerate() {
                let [ia, ib] = p.as_ref().expect("checked above").muscles;
                act[ia] = aa[j];
                act[ib] = ab[j];
            }
        }
        _ => {
            return Err(FieldError::invalid(
                field,
                "give aA and aB together (each joint's pair)",
            ));
        }
    }
    if let Some(a) = a {
        let Value::Table(t) = a else {
            return Err(FieldError::invalid(
                format!("{field}.a"),
                "expected a table of activations by muscle name, { name = value, … }",
            ));
        };
        for (name, v) in t {
            let f = format!("{field}.a.{name}");
            let Some(k) = model.muscles().iter().position(|m| &m.name == name) else {
                let known: Vec<&str> = model.muscles().iter().map(|m| m.name.as_str()).collect();
                return Err(FieldError::invalid(
                    f,
                    format!("no muscle of that name (known: {})", known.join(", ")),
                ));
            };
            let x = number(v, &f)?;
            if !(0.0..=1.0).contains(&x) {
                return Err(FieldError::out_of_range(f, x, "in [0, 1]"));
            }
            act[k] = x;
        }
    }
    Ok(act)
}
