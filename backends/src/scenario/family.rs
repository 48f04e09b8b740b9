//! A scenario's model as some of its numeric fields vary together: the
//! fields are resolved once to typed places in the raw file, and each value
//! builds the model from those raw tables with the same checks a file gets,
//! without reading or writing TOML again. Continuation and sweeps of a model
//! parameter evaluate it inside every residual.

use super::error::FieldError;
use super::raw::{RawModel, RawMuscles};
use crate::{BackendError, LimbModel};
use std::sync::Arc;
use toml::Value;

/// Where a field's value sits in the raw file. An absent optional field is
/// created (so `muscles.kT` may be set on a file that leaves it out); a
/// field of an absent table (`muscles.A.x0` on an identical pair) is `None`.
type Place = fn(&mut ModelTables) -> Option<&mut Value>;

/// The raw tables that shape the model, as the file gives them.
#[derive(Debug, Clone)]
pub(super) struct ModelTables {
    pub(super) model: RawModel,
    pub(super) muscles: RawMuscles,
    pub(super) spanning: Vec<super::raw::RawSpanningMuscle>,
}

/// Declares the model fields a family may vary: `(dotted name, place)`.
macro_rules! places {
    ($($name:literal => |$r:ident| $place:expr),* $(,)?) => {
        &[$(($name, |$r: &mut ModelTables| -> Option<&mut Value> { $place })),*]
    };
}

fn optional(v: &mut Option<Value>) -> Option<&mut Value> {
    Some(v.get_or_insert(Value::Float(0.0)))
}

/// Every numeric field of `[model]` and `[muscles]`: the fields that shape
/// the model (initial postures, settings and conditions do not).
const PLACES: &[(&str, Place)] = places! {
    "model.mass" => |r| optional(&mut r.model.mass),
    "model.length" => |r| optional(&mut r.model.length),
    "model.com" => |r| optional(&mut r.model.com),
    "model.inertia" => |r| optional(&mut r.model.inertia),
    "model.gravity" => |r| optional(&mut r.model.gravity),
    "model.kf" => |r| optional(&mut r.model.kf),
    "model.ktau" => |r| optional(&mut r.model.ktau),
    "model.ks" => |r| optional(&mut r.model.ks),
    "model.kd" => |r| optional(&mut r.model.kd),
    "muscles.phi" => |r| optional(&mut r.muscles.phi),
    "muscles.Fmax" => |r| optional(&mut r.muscles.fmax),
    "muscles.kpe" => |r| optional(&mut r.muscles.kpe),
    "muscles.kv" => |r| optional(&mut r.muscles.kv),
    "muscles.kl" => |r| optional(&mut r.muscles.kl),
    "muscles.theta0" => |r| optional(&mut r.muscles.theta0),
    "muscles.theta_min" => |r| optional(&mut r.muscles.theta_min),
    "muscles.theta_max" => |r| optional(&mut r.muscles.theta_max),
    "muscles.kT" => |r| optional(&mut r.muscles.k_t),
    "muscles.tendon_toe" => |r| optional(&mut r.muscles.tendon_toe),
    "muscles.beta" => |r| optional(&mut r.muscles.beta),
    "muscles.tau_act" => |r| optional(&mut r.muscles.tau_act),
    "muscles.tau_deact" => |r| optional(&mut r.muscles.tau_deact),
    "muscles.A.x0" => |r| r.muscles.a.as_mut().map(|m| &mut m.x0),
    "muscles.A.xmin" => |r| r.muscles.a.as_mut().map(|m| &mut m.xmin),
    "muscles.A.xmax" => |r| r.muscles.a.as_mut().map(|m| &mut m.xmax),
    "muscles.A.Fmax" => |r| r.muscles.a.as_mut().and_then(|m| optional(&mut m.fmax)),
    "muscles.A.kpe" => |r| r.muscles.a.as_mut().and_then(|m| optional(&mut m.kpe)),
    "muscles.A.kv" => |r| r.muscles.a.as_mut().and_then(|m| optional(&mut m.kv)),
    "muscles.A.kl" => |r| r.muscles.a.as_mut().and_then(|m| optional(&mut m.kl)),
    "muscles.B.x0" => |r| r.muscles.b.as_mut().map(|m| &mut m.x0),
    "muscles.B.xmin" => |r| r.muscles.b.as_mut().map(|m| &mut m.xmin),
    "muscles.B.xmax" => |r| r.muscles.b.as_mut().map(|m| &mut m.xmax),
    "muscles.B.Fmax" => |r| r.muscles.b.as_mut().and_then(|m| optional(&mut m.fmax)),
    "muscles.B.kpe" => |r| r.muscles.b.as_mut().and_then(|m| optional(&mut m.kpe)),
    "muscles.B.kv" => |r| r.muscles.b.as_mut().and_then(|m| optional(&mut m.kv)),
    "muscles.B.kl" => |r| r.muscles.b.as_mut().and_then(|m| optional(&mut m.kl)),
};

/// One resolved field: its place, and the array item it sets (`[k]`), or
/// the whole value (one number for every joint).
#[derive(Clone, Copy)]
struct Resolved {
    place: Place,
    item: Option<usize>,
}

impl Resolved {
    /// Sets the field of `raw` to `value`. The place and item were checked
    /// to exist when resolved, and setting a value changes no structure.
    fn set(&self, raw: &mut ModelTables, value: f64) {
        let Some(v) = (self.place)(raw) else {
            unreachable!("resolved against this raw file")
        };
        match (self.item, v) {
            (Some(k), Value::Array(items)) => items[k] = Value::Float(value),
            (Some(_), _) => unreachable!("resolved as an array"),
            (None, v) => *v = Value::Float(value),
        }
    }
}

/// A scenario's model with the fields `parameters` all set to one value
/// `p`: the family behind continuation in a model parameter (`muscles.A.x0`
/// and `muscles.B.x0` for Fig 5's cusp against the optimum length).
/// Built by [`Scenario::model_family`](super::Scenario::model_family).
#[derive(Clone)]
pub struct ModelFamily {
    raw: Arc<ModelTables>,
    origin: String,
    parameters: Vec<(String, Resolved)>,
}

impl std::fmt::Debug for ModelFamily {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelFamily")
            .field("origin", &self.origin)
            .field(
                "parameters",
                &self.parameters.iter().map(|(p, _)| p).collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl ModelFamily {
    pub(super) fn new(
        raw: Arc<ModelTables>,
        origin: &str,
        paths: &[impl AsRef<str>],
    ) -> Result<Self, BackendError> {
        let refuse = |problem: FieldError| BackendError::Scenario {
            location: origin.to_string(),
            problem: Box::new(problem),
        };
        let mut parameters = Vec::with_capacity(paths.len());
        for path in paths {
            let path = path.as_ref();
            let (name, item) = match path.find('[') {
                Some(i) if path.ends_with(']') => {
                    let k = path[i + 1..path.len() - 1].parse::<usize>().map_err(|_| {
                        refuse(FieldError::invalid(path, format!("bad index in `{path}`")))
                    })?;
                    (&path[..i], Some(k))
                }
                _ => (path, None),
            };
            let place = PLACES
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, p)| *p)
                .ok_or_else(|| {
                    refuse(FieldError::invalid(
                        path,
                        format!(
                            "not a model parameter (one of: {})",
                            PLACES
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ))
                })?;
            let mut probe = ModelTables::clone(&raw);
            match (place(&mut probe), item) {
                (None, _) => {
                    let table = &name[..name.rfind('.').unwrap_or(0)];
                    return Err(refuse(FieldError::invalid(
                        path,
                        format!("the file has no [{table}]"),
                    )));
                }
                (Some(Value::Array(items)), Some(k)) if k >= items.len() => {
                    return Err(refuse(FieldError::invalid(
                        path,
                        format!("`{name}` has {} items, no [{k}]", items.len()),
                    )));
                }
                (Some(Value::Array(_)), Some(_)) | (Some(_), None) => {}
                (Some(_), Some(_)) => {
                    return Err(refuse(FieldError::invalid(
                        path,
                        format!("`{name}` is not an array"),
                    )));
                }
            }
            parameters.push((path.to_string(), Resolved { place, item }));
        }
        let family = Self {
            raw,
            origin: origin.to_string(),
            parameters,
        };
        Ok(family)
    }

    /// The dotted paths of the fields, as given.
    pub fn parameters(&self) -> impl Iterator<Item = &str> {
        self.parameters.iter().map(|(p, _)| p.as_str())
    }

    /// The model with every field set to `value`, checked as a file is: a
    /// value out of a field's range is the error a file with it would give.
    pub fn model_at(&self, value: f64) -> Result<LimbModel, BackendError> {
        let mut raw = ModelTables::clone(&self.raw);
        for (_, p) in &self.parameters {
            p.set(&mut raw, value);
        }
        raw.build().map_err(|problem| BackendError::Scenario {
            location: self.origin.clone(),
            problem: Box::new(problem),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::ReducedEquations;
    use crate::scenario::Scenario;

    /// The right-hand side of `model` at a few states, for comparing models.
    fn fingerprint(model: &crate::LimbModel) -> Vec<f64> {
        let eq = ReducedEquations::new(model);
        let mut out = Vec::new();
        for (theta, omega) in [(3.0, 0.0), (3.3, 0.4), (2.7, -0.8)] {
            let y = [theta, omega];
            let mut dy = [0.0; 2];
            eq.derivative(&[0.3, 0.6], &y, &mut dy).unwrap();
            out.extend(dy);
        }
        out
    }

    #[test]
    fn a_family_member_is_the_overridden_scenario_s_model() {
        let fig5 = Scenario::builtin("fig5").unwrap();
        let x0 = ["muscles.A.x0", "muscles.B.x0"];
        let family = fig5.model_family(&x0).unwrap();
        for p in [2.2, 2.6, 3.0] {
            let by_toml = fig5.with_overrides(&[(x0[0], p), (x0[1], p)]).unwrap();
            assert_eq!(
                fingerprint(&family.model_at(p).unwrap()),
                fingerprint(by_toml.model()),
                "x0 = {p}"
            );
        }
        // A value a file may not hold is the file's error, naming the field.
        let e = family.model_at(f64::NAN).unwrap_err().to_string();
        assert!(e.contains("muscles.A.x0"), "{e}");
    }

    #[test]
    fn a_path_that_is_no_model_field_is_refused_when_resolved() {
        let fig4 = Scenario::builtin("fig4").unwrap();
        for (path, says) in [
            ("initial.theta", "not a model parameter"),
            ("muscles.A.x0[3]", "is not an array"),
            ("muscles.A.x0[x]", "bad index"),
        ] {
            let e = fig4.model_family(&[path]).unwrap_err().to_string();
            assert!(e.contains(path) && e.contains(says), "{path}: {e}");
        }
        let fig3 = Scenario::builtin("fig3").unwrap();
        let e = fig3
            .model_family(&["muscles.A.x0"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("no [muscles.A]"), "{e}");
    }
}
