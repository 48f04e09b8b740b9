//! Scenario files: one TOML file per paper figure or experiment, embedded in
//! the binary as defaults; a user may load their own by path.
//!
//! A file names a limb (`[model]`), its muscles (`[muscles]`), the initial
//! postures (`[initial]`), numerical settings (`[simulation]`) and the
//! activation conditions (`[[conditions]]`). Every number may be written as
//! an expression string (`"0.95*pi"`, `"pi - 1"`, `"76*deg"`); every per-link
//! or per-joint value may be one number for all or an array with one per
//! link. Angles are radians. Unknown keys are errors. docs/scenarios.md lists every
//! field with its default.
//!
//! The loader is one file per stage: `raw.rs` (the file's shape, as serde
//! reads it), `values.rs` (numbers, per-joint values and their ranges),
//! `build.rs` and `muscles.rs` (raw tables to a validated [`Scenario`]),
//! `error.rs` (what can be wrong, typed), `keys.rs` (dotted paths into the
//! TOML), `family.rs` (a model parameter resolved once, for continuation),
//! `rng.rs` (seeded postures) and `expr.rs` (expression strings).

mod build;
mod error;
mod expr;
mod family;
mod keys;
mod muscles;
mod raw;
mod rng;
mod spanning;
mod values;

pub use error::{FieldError, FileError};
pub use family::ModelFamily;
pub use rng::SplitMix64;

use crate::schedule::ActivationSchedule;
use crate::{BackendError, LimbModel, LimbState, Method, Run, SolverSettings};
use raw::RawScenario;
use std::path::Path;
use std::sync::Arc;
use toml::Value;

/// The largest scenario file read (bytes).
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The scenarios built into trilimb, by name, with their TOML text.
pub const BUILTIN: &[(&str, &str)] = &[
    ("fig3", include_str!("../../../scenarios/fig3.toml")),
    ("fig4", include_str!("../../../scenarios/fig4.toml")),
    ("fig5", include_str!("../../../scenarios/fig5.toml")),
    ("exp1", include_str!("../../../scenarios/exp1.toml")),
    ("exp2", include_str!("../../../scenarios/exp2.toml")),
    ("drift", include_str!("../../../scenarios/drift.toml")),
    (
        "fig4-tendon",
        include_str!("../../../scenarios/fig4-tendon.toml"),
    ),
    (
        "fig5-tendon",
        include_str!("../../../scenarios/fig5-tendon.toml"),
    ),
    (
        "selen-arm",
        include_str!("../../../scenarios/selen-arm.toml"),
    ),
    ("arm9", include_str!("../../../scenarios/arm9.toml")),
];

/// One named activation condition of a scenario.
#[derive(Debug, Clone)]
pub struct Condition {
    /// Name (`medium`, `a0.25`, …).
    pub name: String,
    /// Activations over time.
    pub schedule: ActivationSchedule,
}

/// Numerical settings of a scenario's runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simulation {
    /// Simulated time (s). Default 10.
    pub duration: f64,
    /// Sampling interval (s). Default 0.01.
    pub sample_interval: f64,
    /// Store every k-th sample. Default 1.
    pub store_every: usize,
    /// Solver settings (defaults of [`SolverSettings`]).
    pub solver: SolverSettings,
}

/// Which continuation analysis a scenario asks for (`[continuation]`).
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuationSpec {
    /// One-joint scenarios (the default there): equilibrium branches along
    /// the balanced path `aA = aB = a` and, for every condition with
    /// `aA ≠ aB`, along `aA` with `aB` held; the fold curve in `(aA, aB)`
    /// with its cusp.
    Joint,
    /// The cusp point as the muscles' optimum `x0` varies over `range`
    /// (rad); `parameters` are the scenario fields set to `x0`.
    CuspVsX0 {
        /// The `x0` interval (rad).
        range: (f64, f64),
        /// Scenario fields set to `x0` (default both muscles' `x0`).
        parameters: Vec<String>,
    },
    /// Many-joint scenarios (the default there): the equilibria along the
    /// straight path in activation space from condition `from` to `to`.
    CoContractionPath {
        /// Start condition.
        from: String,
        /// End condition.
        to: String,
    },
}

/// A backend variant the report's sections that run every variant do not
/// run on a scenario (`[compare] not_run`), and the measured reason.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NotRun {
    /// The variant, as `--backends` names it.
    pub backend: String,
    /// Why, in a sentence.
    pub why: String,
}

/// A loaded, validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    name: String,
    title: String,
    description: String,
    origin: String,
    text: String,
    model: LimbModel,
    initial: Vec<LimbState>,
    simulation: Simulation,
    conditions: Vec<Condition>,
    continuation: ContinuationSpec,
    compare: Vec<String>,
    not_run: Vec<NotRun>,
    /// The raw `[model]` and `[muscles]` tables, for [`Self::model_family`].
    tables: Arc<family::ModelTables>,
    /// What the `with_*` methods changed since the file was read, so that
    /// [`Self::with_overrides`], which rebuilds from the file's text, keeps it.
    edits: Edits,
}

/// The changes the `with_*` methods made to a loaded scenario.
#[derive(Debug, Clone, Default)]
struct Edits {
    method: Option<Method>,
    duration: Option<f64>,
    postures: Option<usize>,
    /// The model was replaced ([`Scenario::with_model`]).
    model: bool,
}

impl Scenario {
    /// The built-in scenario `name`.
    pub fn builtin(name: &str) -> Result<Self, BackendError> {
        let (n, text) =
            BUILTIN
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| BackendError::Unknown {
                    kind: "built-in scenario".into(),
                    name: name.to_string(),
                    known: builtin_names().join(", "),
                })?;
        Self::from_toml(text, &format!("{n}.toml"))
    }

    /// A built-in scenario by name, or else a scenario file by path.
    pub fn load(name_or_path: &str) -> Result<Self, BackendError> {
        if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
            return Self::builtin(name_or_path);
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(BackendError::ScenarioFile {
                path: name_or_path.to_string(),
                problem: FileError::NotFound {
                    builtin: builtin_names().join(", "),
                },
            });
        }
        Self::from_path(path)
    }

    /// A scenario file: a regular file of at most [`MAX_FILE_BYTES`].
    pub fn from_path(path: &Path) -> Result<Self, BackendError> {
        let origin = path.display().to_string();
        let refuse = |problem: FileError| BackendError::ScenarioFile {
            path: origin.clone(),
            problem,
        };
        let unreadable = |e: std::io::Error| refuse(FileError::Unreadable(e.to_string()));
        // Only a regular file: a FIFO or a device would block or never end.
        let meta = std::fs::metadata(path).map_err(unreadable)?;
        if !meta.is_file() {
            return Err(refuse(FileError::NotRegular));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(refuse(FileError::TooLarge {
                bytes: meta.len(),
                limit: MAX_FILE_BYTES,
            }));
        }
        let bytes = std::fs::read(path).map_err(unreadable)?;
        let text = String::from_utf8(bytes).map_err(|e| {
            refuse(FileError::NotUtf8 {
                offset: e.utf8_error().valid_up_to(),
            })
        })?;
        Self::from_toml(&text, &origin)
    }

    /// A scenario from TOML text; `origin` names it in error messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, BackendError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let location = match e.span() {
                Some(span) => {
                    let before = &text[..span.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                    format!("{origin}:{line}:{col}")
                }
                None => origin.to_string(),
            };
            let problem = FieldError::Syntax {
                key: e
                    .span()
                    .and_then(|span| keys::key_path_at(text, span.start)),
                message: keys::shorten_literals(&e.message().trim().replace('\n', "; ")),
            };
            BackendError::Scenario {
                location,
                problem: Box::new(problem),
            }
        })?;
        raw.build(text, origin)
            .map_err(|problem| BackendError::Scenario {
                location: origin.to_string(),
                problem: Box::new(problem),
            })
    }

    /// Name (`exp1`).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// One-line title.
    pub fn title(&self) -> &str {
        &self.title
    }
    /// Longer description.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Where it came from (`exp1.toml` or a path).
    pub fn origin(&self) -> &str {
        &self.origin
    }
    /// The TOML text it was loaded from.
    pub fn text(&self) -> &str {
        &self.text
    }
    /// The limb.
    pub fn model(&self) -> &LimbModel {
        &self.model
    }
    /// The initial postures (one, or the random set of `[initial.random]`).
    pub fn initial_states(&self) -> &[LimbState] {
        &self.initial
    }
    /// Numerical settings.
    pub fn simulation(&self) -> &Simulation {
        &self.simulation
    }
    /// The conditions, in file order.
    pub fn conditions(&self) -> &[Condition] {
        &self.conditions
    }

    /// The backend variants `compare` runs by default (`[compare] backends`),
    /// empty for every backend at the scenario's settings.
    pub fn compare_backends(&self) -> &[String] {
        &self.compare
    }

    /// The variants the report's sections that run every variant leave out
    /// on this scenario (`[compare] not_run`), each with why.
    pub fn not_run(&self) -> &[NotRun] {
        &self.not_run
    }

    /// The scenario's own `[compare]` list, followed by every other engine
    /// this build has that the list does not name (the reference aside),
    /// and takes the limb, each with its default comparison variants
    /// ([`crate::Capabilities::comparison_variants`]), and the reference's
    /// own other variants ([`reference_variants`]); empty when the file
    /// gives no list.
    pub fn compare_variants(&self) -> Vec<String> {
        if self.compare.is_empty() {
            return Vec::new();
        }
        let named = |engine: &str| {
            engine == crate::REFERENCE
                || self
                    .compare
                    .iter()
                    .any(|v| v.split('@').next() == Some(engine))
        };
        let mut out = self.compare.clone();
        for b in crate::all_backends() {
            if !named(b.name()) && b.capabilities().check_model(self.model()).is_ok() {
                out.extend(b.capabilities().comparison_variants(b.name()));
            }
        }
        out.extend(reference_variants());
        out
    }

    /// The continuation analysis the scenario asks for.
    pub fn continuation(&self) -> &ContinuationSpec {
        &self.continuation
    }

    /// The value of a numeric field (`muscles.A.x0`), as the file gives it
    /// (expressions evaluated).
    pub fn field_value(&self, path: &str) -> Result<f64, BackendError> {
        let err = |problem: FieldError| BackendError::Scenario {
            location: self.origin.clone(),
            problem: Box::new(problem),
        };
        let root: Value = toml::from_str(&self.text)
            .map_err(|e| err(FieldError::invalid(path, e.to_string())))?;
        let v = keys::get_path(&root, path).map_err(err)?;
        values::number(v, path).map_err(err)
    }

    /// The scenario with fields set to values, e.g.
    /// `[("muscles.A.x0", 2.0), ("model.mass[1]", 0.5)]`: dotted paths into
    /// the TOML file, `[k]` indexing an array. The result is validated like a
    /// file. This is how analyses vary any scenario parameter. A method,
    /// duration or posture count set earlier by a `with_*` method is kept;
    /// after [`Self::with_model`] it is an error, as the overrides would
    /// rebuild the model that call replaced.
    pub fn with_overrides(&self, overrides: &[(&str, f64)]) -> Result<Scenario, BackendError> {
        let err = |problem: FieldError| BackendError::Scenario {
            location: self.origin.clone(),
            problem: Box::new(problem),
        };
        let syntax = |message: String| err(FieldError::Syntax { key: None, message });
        let mut root: toml::Table =
            toml::from_str(&self.text).map_err(|e| syntax(e.to_string()))?;
        for (path, value) in overrides {
            keys::set_path(&mut root, path, *value).map_err(err)?;
        }
        if self.edits.model {
            return Err(BackendError::Invalid {
                what: "with_overrides after with_model",
                rule: "with_overrides rebuilds the model from the file, which would drop the replaced model: set the fields before replacing the model",
            });
        }
        let text = toml::to_string(&root).map_err(|e| syntax(e.to_string()))?;
        let raw: RawScenario = Value::Table(root)
            .try_into()
            .map_err(|e: toml::de::Error| syntax(e.message().to_string()))?;
        let mut sc = raw.build(&text, &self.origin).map_err(err)?;
        // What the with_* methods changed, again, in the same way, unless
        // an override (the later change) sets the same thing.
        let overridden = |prefix: &str| overrides.iter().any(|(p, _)| p.starts_with(prefix));
        if let Some(m) = self.edits.method {
            sc = sc.with_method(m);
        }
        if let (Some(d), false) = (self.edits.duration, overridden("simulation.duration")) {
            sc = sc.with_duration(d)?;
        }
        if let (Some(n), false) = (self.edits.postures, overridden("initial")) {
            sc = sc.with_postures(n);
        }
        Ok(sc)
    }

    /// The scenario's model as the numeric fields `parameters` (dotted
    /// paths into `[model]` and `[muscles]`, e.g. `muscles.A.x0`,
    /// `model.mass[1]`) all take one value: each path is resolved once,
    /// here, and [`ModelFamily::model_at`] then builds the model without
    /// reading TOML. The model [`Self::with_overrides`] would give, for the
    /// analyses that vary a parameter inside every residual.
    pub fn model_family(
        &self,
        parameters: &[impl AsRef<str>],
    ) -> Result<ModelFamily, BackendError> {
        ModelFamily::new(self.tables.clone(), &self.origin, parameters)
    }

    /// The condition `name`, or an error listing the known ones.
    pub fn condition(&self, name: &str) -> Result<&Condition, BackendError> {
        self.conditions
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| BackendError::Unknown {
                kind: "condition".into(),
                name: name.to_string(),
                known: format!(
                    "{} in `{}`",
                    self.conditions
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                    self.name
                ),
            })
    }

    /// The run of condition `name` from the first initial posture.
    pub fn run(&self, condition: &str) -> Result<Run, BackendError> {
        let c = self.condition(condition)?;
        Ok(self.run_from(c, &self.initial[0]))
    }

    /// The runs of condition `name`, one per initial posture.
    pub fn runs(&self, condition: &str) -> Result<Vec<Run>, BackendError> {
        let c = self.condition(condition)?;
        Ok(self.initial.iter().map(|s| self.run_from(c, s)).collect())
    }

    fn run_from(&self, c: &Condition, initial: &LimbState) -> Run {
        let s = &self.simulation;
        Run {
            initial: initial.clone(),
            activation: c.schedule.clone(),
            duration: s.duration,
            sample_interval: s.sample_interval,
            store_every: s.store_every,
            solver: s.solver,
            stop: None,
        }
    }

    /// A copy with another duration (s), which must be `> 0`.
    pub fn with_duration(mut self, duration: f64) -> Result<Self, BackendError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(BackendError::InvalidParameter {
                field: "duration".into(),
                value: duration,
                allowed: "> 0 and finite",
            });
        }
        let s = &self.simulation;
        crate::check_sampling(duration, s.sample_interval, s.store_every, self.model.n())?;
        self.simulation.duration = duration;
        self.edits.duration = Some(duration);
        Ok(self)
    }

    /// A copy whose runs use `method` (on the adaptive backends), whatever
    /// the file says.
    pub fn with_method(mut self, method: Method) -> Self {
        self.simulation.solver.adaptive.method = Some(method);
        self.edits.method = Some(method);
        self
    }

    /// A copy with only the first `count` initial postures (at least one).
    pub fn with_postures(mut self, count: usize) -> Self {
        self.initial.truncate(count.max(1));
        self.edits.postures = Some(self.edits.postures.map_or(count, |n| n.min(count)).max(1));
        self
    }

    /// A copy with another model (same joint count), e.g. other joint-springs.
    pub fn with_model(mut self, model: LimbModel) -> Result<Self, BackendError> {
        if model.n() != self.model.n() {
            return Err(BackendError::SizeMismatch {
                what: "the new model's joints".into(),
                got: model.n(),
                expected: self.model.n(),
                rule: "the scenario's joints",
            });
        }
        self.model = model;
        self.edits.model = true;
        Ok(self)
    }
}

/// Names of the built-in scenarios.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// The reference's variants other than itself (`reduced@lanes=off`, its
/// scalar path): every default comparison sets them beside the others.
pub fn reference_variants() -> Vec<String> {
    crate::backend_by_name(crate::REFERENCE)
        .map(|b| b.capabilities().comparison_variants(b.name()))
        .unwrap_or_default()
        .into_iter()
        .skip(1)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use trilimb_muscles::MuscleSpec;

    /// Fig 4 with its muscles given as specs, in `[[muscles.joints]]`.
    fn fig4_spec(flexor: &str, extensor: &str, extra: &str) -> String {
        let fig4 = BUILTIN.iter().find(|(n, _)| *n == "fig4").unwrap().1;
        let (head, rest) = fig4.split_once("[muscles]").unwrap();
        let (_, tail) = rest.split_once("[initial]").unwrap();
        format!(
            "{head}[muscles]\npair = \"spec\"\nphi = 0.2\n{extra}\n[[muscles.joints]]\nflexor = {flexor}\nextensor = {extensor}\n\n[initial]{tail}"
        )
    }

    const FIG4_VOIGT: &str = r#"{ voigt = { fmax = 1, x0 = "pi - 1", xmin = 0, xmax = "2*pi", kl = 4.2865, kpe = 0.1, kv = 2 } }"#;

    #[test]
    fn muscles_given_as_specs_are_the_table_s_muscles() {
        let table = Scenario::builtin("fig4").unwrap();
        let Some(MuscleSpec::Voigt(fibre)) = table.model().pair(0).unwrap().flexor().spec() else {
            panic!("fig4's muscles are Voigt muscles");
        };
        let kl = fibre.kl;
        let voigt = FIG4_VOIGT.replace("4.2865", &format!("{kl:e}"));
        let spec = Scenario::from_toml(&fig4_spec(&voigt, &voigt, ""), "spec.toml").unwrap();
        let (a, b) = (
            &table.model().pair(0).unwrap(),
            &spec.model().pair(0).unwrap(),
        );
        assert_eq!(a.flexor().spec(), b.flexor().spec());
        assert_eq!(a.extensor().spec(), b.extensor().spec());
        assert_eq!(a.moment_arm(), b.moment_arm());
        for theta in [1.0, PI, 4.5] {
            let [ta, tb] = [a, b].map(|p| p.torque(theta, 0.3, [0.5, 0.2], [&[], &[]]));
            assert_eq!(ta.to_bits(), tb.to_bits());
        }
        // Any model: a Hill flexor behind activation dynamics, a Voigt extensor.
        let hill = r#"{ activation_dynamics = { tau_act = 0.01, tau_deact = 0.04, inner = { hill = { fibre = { fmax = 1, x0 = 2.1, xmin = 0, xmax = 6.2, kl = 4, kpe = 0.1, kv = 2 }, tendon_stiffness = 5, tendon_toe_force = 0.1, fibre_damping = 0.1 } } } }"#;
        let mixed = Scenario::from_toml(&fig4_spec(hill, &voigt, ""), "spec.toml").unwrap();
        let j = &mixed.model().pair(0).unwrap();
        assert_eq!(j.flexor().state_dim(), 2);
        assert_eq!(j.extensor().state_dim(), 0);
    }

    #[test]
    fn a_bad_muscle_spec_names_its_field() {
        let err = |flexor: &str, extra: &str| {
            Scenario::from_toml(&fig4_spec(flexor, FIG4_VOIGT, extra), "spec.toml")
                .unwrap_err()
                .to_string()
        };
        let cases = [
            (
                FIG4_VOIGT.replace("fmax = 1", "fmax = -1"),
                "",
                "muscles.joints[0].flexor: Fmax = -1 is out of range: must be > 0",
            ),
            (
                FIG4_VOIGT.replace("voigt", "tendon"),
                "",
                "muscles.joints[0].flexor: not a muscle spec",
            ),
            (
                FIG4_VOIGT.replace("kpe", "kpee"),
                "",
                "muscles.joints[0].flexor: not a muscle spec",
            ),
            (
                FIG4_VOIGT.replace("\"pi - 1\"", "\"pi -\""),
                "",
                "muscles.joints[0].flexor.voigt.x0",
            ),
            (
                FIG4_VOIGT.to_string(),
                "kpe = 0.2",
                "muscles.kpe: pair = \"spec\" gives every muscle parameter",
            ),
        ];
        for (flexor, extra, want) in cases {
            let e = err(&flexor, extra);
            assert!(
                e.contains("spec.toml") && e.contains(want),
                "{e}\nwants {want}"
            );
        }
        let none =
            fig4_spec(FIG4_VOIGT, FIG4_VOIGT, "").replace("[[muscles.joints]]", "[muscles.x]");
        let e = Scenario::from_toml(&none, "spec.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("muscles"), "{e}");
    }

    // with_overrides re-read the file's text and dropped these silently.
    #[test]
    fn overrides_keep_the_method_duration_and_postures_set_before() {
        let sc = Scenario::builtin("exp2")
            .unwrap()
            .with_method(Method::Tsit45)
            .with_duration(2.5)
            .unwrap()
            .with_postures(7);
        let o = sc.with_overrides(&[("muscles.kpe", 0.2)]).unwrap();
        assert_eq!(o.simulation().solver.adaptive.method, Some(Method::Tsit45));
        assert_eq!(o.simulation().duration, 2.5);
        assert_eq!(o.initial_states().len(), 7);
        assert_eq!(o.initial_states(), sc.initial_states());
        // Twice over, the same.
        let oo = o.with_overrides(&[("muscles.kpe", 0.3)]).unwrap();
        assert_eq!(oo.simulation().duration, 2.5);
        assert_eq!(oo.initial_states().len(), 7);
        // A later override of the same field wins.
        let d = sc.with_overrides(&[("simulation.duration", 4.0)]).unwrap();
        assert_eq!(d.simulation().duration, 4.0);
        // After with_model, overrides would rebuild the replaced model.
        let m = sc.model().with_joint_springs(2.0, 2.0).unwrap();
        let replaced = sc.with_model(m).unwrap();
        assert!(replaced.with_overrides(&[("muscles.kpe", 0.2)]).is_err());
    }

    #[test]
    fn every_builtin_scenario_loads() {
        for name in builtin_names() {
            let s = Scenario::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name(), name);
            assert!(!s.conditions().is_empty());
        }
    }

    #[test]
    fn exp1_in_own_coordinates_matches_spec() {
        let s = Scenario::builtin("exp1").unwrap();
        let p = &s.model().pair(0).unwrap();
        let (lo, hi) = p.extensor().length_range();
        assert!((lo - 0.4 * PI).abs() < 1e-12 && (hi - 1.7 * PI).abs() < 1e-12);
        assert!((p.moment_arm() - 0.5 * 0.2_f64.sin()).abs() < 1e-15);
    }
}
