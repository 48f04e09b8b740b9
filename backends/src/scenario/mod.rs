//! Scenario files: one TOML file per paper figure or experiment, embedded in
//! the binary as defaults; a user may load their own by path.
//!
//! A file names a limb (`[model]`), its muscles (`[muscles]`), the initial
//! postures (`[initial]`), numerical settings (`[simulation]`) and the
//! activation conditions (`[[conditions]]`). Every number may be written as
//! an expression string (`"0.95*pi"`, `"pi - 1"`, `"76*deg"`); every per-link
//! or per-joint value may be one number for all or an array with one per
//! link. Angles are radians. Unknown keys are errors. The README lists every
//! field with its default.

mod expr;

use crate::schedule::{ActivationSchedule, Interpolation, Keyframe};
use crate::{BackendError, BaseAnchor, LimbModel, LimbState, Link, Method, Run, SolverSettings};
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;
use std::sync::Arc;
use toml::Value;
use trilimb_muscles::{
    ActivationDynamics, AntagonistPair, Hill, HillParams, Muscle, Voigt, VoigtParams,
    curves::default_kl,
};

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
}

impl Scenario {
    /// The built-in scenario `name`.
    pub fn builtin(name: &str) -> Result<Self, BackendError> {
        let (n, text) = BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            BackendError::Setup(format!(
                "no built-in scenario `{name}` (built-in: {})",
                builtin_names().join(", ")
            ))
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
            return Err(BackendError::Setup(format!(
                "{name_or_path}: no such file, and no built-in scenario of that name (built-in: {})",
                builtin_names().join(", ")
            )));
        }
        Self::from_path(path)
    }

    /// A scenario file: a regular file of at most [`MAX_FILE_BYTES`].
    pub fn from_path(path: &Path) -> Result<Self, BackendError> {
        let origin = path.display().to_string();
        let refuse = |message: String| BackendError::Scenario {
            location: origin.clone(),
            message,
        };
        // Only a regular file: a FIFO or a device would block or never end.
        let meta =
            std::fs::metadata(path).map_err(|e| refuse(format!("cannot read the file: {e}")))?;
        if !meta.is_file() {
            return Err(refuse("not a regular file".into()));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(refuse(format!(
                "{} bytes: a scenario file may have at most {MAX_FILE_BYTES}",
                meta.len()
            )));
        }
        let bytes =
            std::fs::read(path).map_err(|e| refuse(format!("cannot read the file: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|e| BackendError::Scenario {
            location: origin.clone(),
            message: format!(
                "the file is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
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
            let message = shorten_literals(&e.message().trim().replace('\n', "; "));
            let message = match e.span().and_then(|span| key_path_at(text, span.start)) {
                Some(key) => format!("{key}: {message}"),
                None => message,
            };
            BackendError::Scenario { location, message }
        })?;
        raw.build(text, origin)
            .map_err(|message| BackendError::Scenario {
                location: origin.to_string(),
                message,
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

    /// The continuation analysis the scenario asks for.
    pub fn continuation(&self) -> &ContinuationSpec {
        &self.continuation
    }

    /// The value of a numeric field (`muscles.A.x0`), as the file gives it
    /// (expressions evaluated).
    pub fn field_value(&self, path: &str) -> Result<f64, BackendError> {
        let err = |message: String| BackendError::Scenario {
            location: self.origin.clone(),
            message: format!("{path}: {message}"),
        };
        let root: toml::Table = toml::from_str(&self.text).map_err(|e| err(e.to_string()))?;
        let mut v = Value::Table(root);
        for part in path.split('.') {
            let (key, index) = match part.find('[') {
                Some(i) if part.ends_with(']') => (
                    &part[..i],
                    Some(
                        part[i + 1..part.len() - 1]
                            .parse::<usize>()
                            .map_err(|_| err("bad index".into()))?,
                    ),
                ),
                _ => (part, None),
            };
            v = v
                .get(key)
                .cloned()
                .ok_or_else(|| err(format!("no field `{key}`")))?;
            if let Some(i) = index {
                v = v
                    .get(i)
                    .cloned()
                    .ok_or_else(|| err(format!("no item [{i}]")))?;
            }
        }
        number(&v, path).map_err(err)
    }

    /// The scenario with fields set to values, e.g.
    /// `[("muscles.A.x0", 2.0), ("model.mass[1]", 0.5)]`: dotted paths into
    /// the TOML file, `[k]` indexing an array. The result is validated like a
    /// file. This is how analyses vary any scenario parameter.
    pub fn with_overrides(&self, overrides: &[(&str, f64)]) -> Result<Scenario, BackendError> {
        let err = |message: String| BackendError::Scenario {
            location: self.origin.clone(),
            message,
        };
        let mut root: toml::Table = toml::from_str(&self.text).map_err(|e| err(e.to_string()))?;
        for (path, value) in overrides {
            set_path(&mut root, path, *value).map_err(|m| err(format!("{path}: {m}")))?;
        }
        let text = toml::to_string(&root).map_err(|e| err(e.to_string()))?;
        let raw: RawScenario = Value::Table(root)
            .try_into()
            .map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        raw.build(&text, &self.origin).map_err(err)
    }

    /// The condition `name`, or an error listing the known ones.
    pub fn condition(&self, name: &str) -> Result<&Condition, BackendError> {
        self.conditions
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| {
                BackendError::Setup(format!(
                    "scenario `{}` has no condition `{name}` (conditions: {})",
                    self.name,
                    self.conditions
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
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
        Ok(self)
    }

    /// A copy whose runs use `method` (on the adaptive backends), whatever
    /// the file says.
    pub fn with_method(mut self, method: Method) -> Self {
        self.simulation.solver.method = Some(method);
        self
    }

    /// A copy with only the first `count` initial postures (at least one).
    pub fn with_postures(mut self, count: usize) -> Self {
        self.initial.truncate(count.max(1));
        self
    }

    /// A copy with another model (same joint count), e.g. other joint-springs.
    pub fn with_model(mut self, model: LimbModel) -> Result<Self, BackendError> {
        if model.n() != self.model.n() {
            return Err(BackendError::Setup(format!(
                "the new model has {} joints, the scenario {}",
                model.n(),
                self.model.n()
            )));
        }
        self.model = model;
        Ok(self)
    }
}

/// Names of the built-in scenarios.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// Deterministic uniform numbers in `[0, 1)`: SplitMix64 (Steele, Lea &
/// Flood 2014), top 53 bits. Fixed here so that seeded postures never change
/// with a dependency's version.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// The generator from `seed` after `draws` numbers have been drawn: lets
    /// parallel workers take disjoint pieces of one stream.
    pub fn skipped(seed: u64, draws: u64) -> Self {
        Self(seed.wrapping_add(draws.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
    }
    /// The next number in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Sets `path` (`a.b[2].c`) in a TOML table to `value`. Intermediate tables
/// must exist; the leaf may be new.
fn set_path(root: &mut toml::Table, path: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut table = root;
    for (k, part) in parts.iter().enumerate() {
        let (key, index) = match part.find('[') {
            Some(i) if part.ends_with(']') => {
                let idx: usize = part[i + 1..part.len() - 1]
                    .parse()
                    .map_err(|_| format!("bad index in `{part}`"))?;
                (&part[..i], Some(idx))
            }
            _ => (*part, None),
        };
        let last = k + 1 == parts.len();
        if last && index.is_none() {
            table.insert(key.to_string(), Value::Float(value));
            return Ok(());
        }
        let entry = table
            .get_mut(key)
            .ok_or_else(|| format!("no field `{key}`"))?;
        let entry = match index {
            Some(i) => match entry {
                Value::Array(items) => {
                    let len = items.len();
                    items
                        .get_mut(i)
                        .ok_or_else(|| format!("`{key}` has {len} items, no [{i}]"))?
                }
                _ => return Err(format!("`{key}` is not an array")),
            },
            None => entry,
        };
        if last {
            *entry = Value::Float(value);
            return Ok(());
        }
        table = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{key}` is not a table"))?;
    }
    Err("empty path".into())
}

// ---------------------------------------------------------------- raw file

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    title: String,
    #[serde(default)]
    description: String,
    model: RawModel,
    muscles: RawMuscles,
    #[serde(default)]
    initial: RawInitial,
    #[serde(default)]
    simulation: RawSimulation,
    conditions: Vec<RawCondition>,
    continuation: Option<RawContinuation>,
    compare: Option<RawCompare>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCompare {
    backends: Vec<String>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawAnalysis {
    Joint,
    CuspVsX0,
    CocontractionPath,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContinuation {
    analysis: RawAnalysis,
    x0_range: Option<[Value; 2]>,
    parameters: Option<Vec<String>>,
    from: Option<String>,
    to: Option<String>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawBase {
    #[default]
    ProximalTip,
    Centre,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    links: i64,
    mass: Option<Value>,
    length: Option<Value>,
    #[serde(default)]
    base: RawBase,
    gravity: Option<Value>,
    kf: Option<Value>,
    ktau: Option<Value>,
    ks: Option<Value>,
    kd: Option<Value>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
enum RawMuscleModel {
    /// docs/model.md §1: contractile and parallel elastic elements, no tendon.
    #[default]
    Voigt,
    /// The Voigt fibre in series with an elastic tendon (Millard et al. 2012).
    Hill,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawPair {
    /// Given once in joint angles; the extensor is the flexor reflected.
    Identical,
    /// Given per muscle, each in its own coordinate.
    PerMuscle,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMuscles {
    #[serde(default)]
    model: RawMuscleModel,
    pair: RawPair,
    phi: Option<Value>,
    #[serde(rename = "Fmax")]
    fmax: Option<Value>,
    kpe: Option<Value>,
    kv: Option<Value>,
    kl: Option<Value>,
    theta0: Option<Value>,
    theta_min: Option<Value>,
    theta_max: Option<Value>,
    /// Hill only: tendon stiffness (Fmax per rad), per joint.
    #[serde(rename = "kT")]
    k_t: Option<Value>,
    /// Hill only: force at the end of the tendon's toe (Fmax), per joint.
    tendon_toe: Option<Value>,
    /// Hill only: fibre damping (Fmax·s/rad), per joint.
    beta: Option<Value>,
    /// First-order activation dynamics (any model): time constants (s).
    tau_act: Option<Value>,
    tau_deact: Option<Value>,
    #[serde(rename = "A")]
    a: Option<RawMuscle>,
    #[serde(rename = "B")]
    b: Option<RawMuscle>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMuscle {
    x0: Value,
    xmin: Value,
    xmax: Value,
    #[serde(rename = "Fmax")]
    fmax: Option<Value>,
    kpe: Option<Value>,
    kv: Option<Value>,
    kl: Option<Value>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    theta: Option<Value>,
    omega: Option<Value>,
    random: Option<RawRandom>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRandom {
    count: i64,
    seed: i64,
    low: Value,
    high: Value,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    duration: Option<Value>,
    sample_interval: Option<Value>,
    store_every: Option<i64>,
    rtol: Option<Value>,
    atol: Option<Value>,
    method: Option<String>,
    dt: Option<Value>,
    substeps: Option<i64>,
    max_steps: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCondition {
    name: String,
    #[serde(rename = "aA")]
    a_a: Option<Value>,
    #[serde(rename = "aB")]
    a_b: Option<Value>,
    keyframes: Option<Vec<RawKeyframe>>,
    period: Option<Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframe {
    t: Value,
    #[serde(rename = "aA")]
    a_a: Value,
    #[serde(rename = "aB")]
    a_b: Value,
    #[serde(default)]
    interpolation: RawInterpolation,
}

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum RawInterpolation {
    #[default]
    Hold,
    Linear,
}

// ---------------------------------------------------------------- values

type Res<T> = Result<T, String>;

/// A number: TOML float or integer, or an expression string.
fn number(v: &Value, field: &str) -> Res<f64> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        Value::String(s) => expr::eval(s).map_err(|e| format!("{field}: {e}"))?,
        other => {
            return Err(format!(
                "{field}: expected a number or an expression string, found a {}",
                other.type_str()
            ));
        }
    };
    if x.is_nan() {
        return Err(format!("{field} is NaN: must be a number"));
    }
    Ok(x)
}

fn number_or(v: Option<&Value>, field: &str, default: f64) -> Res<f64> {
    v.map_or(Ok(default), |v| number(v, field))
}

/// One value for all `n` items, or an array of exactly `n`.
fn per_item(v: Option<&Value>, field: &str, n: usize, default: f64) -> Res<Vec<f64>> {
    match v {
        None => Ok(vec![default; n]),
        Some(Value::Array(items)) => {
            if items.len() != n {
                return Err(format!(
                    "{field} has {} values; the limb has {n} joints (give one value for all, or {n})",
                    items.len()
                ));
            }
            items
                .iter()
                .enumerate()
                .map(|(i, x)| number(x, &format!("{field}[{i}]")))
                .collect()
        }
        Some(x) => Ok(vec![number(x, field)?; n]),
    }
}

/// Checks `pred` on every value, naming the failing one.
fn check(field: &str, values: &[f64], pred: impl Fn(f64) -> bool, allowed: &str) -> Res<()> {
    for (i, &x) in values.iter().enumerate() {
        if !pred(x) {
            let name = if values.len() > 1 {
                format!("{field}[{i}]")
            } else {
                field.to_string()
            };
            return Err(format!("{name} = {x} is out of range: must be {allowed}"));
        }
    }
    Ok(())
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}
fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

fn count(v: i64, field: &str, lo: i64, hi: i64) -> Res<usize> {
    if v < lo || v > hi {
        return Err(format!(
            "{field} = {v} is out of range: must be in [{lo}, {hi}]"
        ));
    }
    Ok(v as usize)
}

// ---------------------------------------------------------------- build

impl RawScenario {
    fn build(self, text: &str, origin: &str) -> Res<Scenario> {
        if self.name.trim().is_empty() {
            return Err("name must not be empty".into());
        }
        let n = count(self.model.links, "model.links", 1, 1000)?;
        let model = self.build_model(n)?;
        let initial = self.initial.build(&model)?;
        let simulation = self.simulation.build(n)?;
        if self.conditions.is_empty() {
            return Err("conditions: a scenario needs at least one [[conditions]]".into());
        }
        let mut conditions = Vec::with_capacity(self.conditions.len());
        for (k, c) in self.conditions.iter().enumerate() {
            let field = format!("conditions[{k}]");
            if conditions.iter().any(|d: &Condition| d.name == c.name) {
                return Err(format!("{field}.name: `{}` appears twice", c.name));
            }
            conditions.push(c.build(&field, n)?);
        }
        let continuation = self.build_continuation(n, &conditions)?;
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
            compare: self.compare.map(|c| c.backends).unwrap_or_default(),
        })
    }

    fn build_continuation(&self, n: usize, conditions: &[Condition]) -> Res<ContinuationSpec> {
        let known = |name: &str, field: &str| {
            if conditions.iter().any(|c| c.name == name) {
                Ok(name.to_string())
            } else {
                Err(format!("{field}: no condition `{name}`"))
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
                Err(format!(
                    "continuation.analysis = \"{what}\" needs a one-joint scenario; this one has {n}"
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
                    return Err(
                        "continuation.x0_range is missing: cusp_vs_x0 needs [lo, hi] (rad)".into(),
                    );
                };
                let (lo, hi) = (
                    number(lo, "continuation.x0_range[0]")?,
                    number(hi, "continuation.x0_range[1]")?,
                );
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(format!(
                        "continuation.x0_range = [{lo}, {hi}] is out of range: must be finite with lo < hi"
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

    fn build_model(&self, n: usize) -> Res<LimbModel> {
        let m = &self.model;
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
        let gravity = match &m.gravity {
            None => [0.0, -9.81],
            Some(Value::Array(g)) if g.len() == 2 => [
                number(&g[0], "model.gravity[0]")?,
                number(&g[1], "model.gravity[1]")?,
            ],
            Some(_) => return Err("model.gravity: expected [gx, gy] (m/s²)".into()),
        };
        check(
            "model.gravity",
            &gravity,
            |g| g.abs() <= 1e6,
            "in [-1e6, 1e6] m/s²",
        )?;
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
        let pairs = self.muscles.build(n, &length)?;
        let mut b = LimbModel::builder()
            .gravity(gravity)
            .damping(damping[0], damping[1])
            .joint_springs(damping[2], damping[3])
            .base(match m.base {
                RawBase::ProximalTip => BaseAnchor::ProximalTip,
                RawBase::Centre => BaseAnchor::Centre,
            });
        for (i, pair) in pairs.into_iter().enumerate() {
            b = b.link(
                Link {
                    mass: mass[i],
                    length: length[i],
                },
                pair,
            );
        }
        b.build().map_err(|e| e.to_string())
    }
}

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
) -> Res<Common> {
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
    fn build(&self, n: usize, length: &[f64]) -> Res<Vec<AntagonistPair>> {
        let hill = match self.model {
            RawMuscleModel::Voigt => {
                for (v, name) in [
                    (&self.k_t, "kT"),
                    (&self.tendon_toe, "tendon_toe"),
                    (&self.beta, "beta"),
                ] {
                    if v.is_some() {
                        return Err(format!(
                            "muscles.{name}: a tendon parameter, for model = \"hill\" only (this is model = \"voigt\")"
                        ));
                    }
                }
                None
            }
            RawMuscleModel::Hill => {
                let Some(k_t) = &self.k_t else {
                    return Err("muscles.kT is missing: model = \"hill\" needs the tendon stiffness kT (Fmax per rad, > 0)".into());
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
                Some((k_t, toe, beta))
            }
        };
        let activation_dynamics = match (&self.tau_act, &self.tau_deact) {
            (None, None) => None,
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
                Some((a, d))
            }
            _ => {
                return Err(
                    "muscles: activation dynamics need both tau_act and tau_deact (s)".into(),
                );
            }
        };
        let phi = per_item(self.phi.as_ref(), "muscles.phi", n, 0.2)?;
        check("muscles.phi", &phi, |p| p > 0.0 && p < PI, "in (0, π) rad")?;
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
        let mut params: Vec<[VoigtParams; 2]> = Vec::with_capacity(n);
        let prefixes: [&str; 2] = match self.pair {
            RawPair::Identical => {
                if self.a.is_some() || self.b.is_some() {
                    return Err(
                        "muscles: pair = \"identical\" takes theta0, theta_min, theta_max; [muscles.A] and [muscles.B] belong to pair = \"per_muscle\"".into(),
                    );
                }
                fn req<'v>(v: &'v Option<Value>, name: &str) -> Res<&'v Value> {
                    v.as_ref().ok_or_else(|| {
                        format!("muscles.{name} is missing: pair = \"identical\" needs theta0, theta_min and theta_max (joint angles, rad)")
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
                for j in 0..n {
                    let a = shared.params(j, t0[j], lo[j], hi[j]);
                    params.push([a, a.reflected()]);
                }
                ["muscles.", "muscles."]
            }
            RawPair::PerMuscle => {
                if self.theta0.is_some() || self.theta_min.is_some() || self.theta_max.is_some() {
                    return Err("muscles: pair = \"per_muscle\" takes [muscles.A] and [muscles.B] in own coordinates; theta0, theta_min, theta_max belong to pair = \"identical\"".into());
                }
                let (Some(ra), Some(rb)) = (&self.a, &self.b) else {
                    return Err(
                        "muscles: pair = \"per_muscle\" needs both [muscles.A] and [muscles.B]"
                            .into(),
                    );
                };
                let one = |r: &RawMuscle, name: &str| -> Res<Vec<VoigtParams>> {
                    let prefix = format!("muscles.{name}.");
                    let c = common(
                        &prefix,
                        n,
                        r.fmax.as_ref(),
                        r.kpe.as_ref(),
                        r.kv.as_ref(),
                        r.kl.as_ref(),
                        Some(&shared),
                    )?;
                    let x0 = per_item(Some(&r.x0), &format!("{prefix}x0"), n, 0.0)?;
                    let xmin = per_item(Some(&r.xmin), &format!("{prefix}xmin"), n, 0.0)?;
                    let xmax = per_item(Some(&r.xmax), &format!("{prefix}xmax"), n, 0.0)?;
                    Ok((0..n)
                        .map(|j| c.params(j, x0[j], xmin[j], xmax[j]))
                        .collect())
                };
                let (pa, pb) = (one(ra, "A")?, one(rb, "B")?);
                params.extend(pa.into_iter().zip(pb).map(|(a, b)| [a, b]));
                ["muscles.A.", "muscles.B."]
            }
        };
        let mut pairs = Vec::with_capacity(n);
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
            let fa = Voigt::new(pa).map_err(|e| describe(&e, &field(0, name_of(&e))))?;
            let fb = Voigt::new(pb).map_err(|e| describe(&e, &field(1, name_of(&e))))?;
            let muscle = |voigt: Voigt, fibre: VoigtParams| -> Res<Arc<dyn Muscle>> {
                let m: Arc<dyn Muscle> = match (&hill, &activation_dynamics) {
                    (None, None) => Arc::new(voigt),
                    (None, Some((ta, td))) => Arc::new(
                        ActivationDynamics::new(voigt, ta[j], td[j]).map_err(|e| e.to_string())?,
                    ),
                    (Some((k, toe, beta)), dynamics) => {
                        let h = Hill::new(HillParams {
                            fibre,
                            tendon_stiffness: k[j],
                            tendon_toe_force: toe[j],
                            fibre_damping: beta[j],
                        })
                        .map_err(|e| format!("muscles.{e}"))?;
                        match dynamics {
                            None => Arc::new(h),
                            Some((ta, td)) => Arc::new(
                                ActivationDynamics::new(h, ta[j], td[j])
                                    .map_err(|e| e.to_string())?,
                            ),
                        }
                    }
                };
                Ok(m)
            };
            let (fa, fb) = (muscle(fa, pa)?, muscle(fb, pb)?);
            let r = 0.5 * length[j] * phi[j].sin();
            let pair = AntagonistPair::new(fa, fb, r).map_err(|_| {
                format!(
                    "joint {}: the flexor's range ({:.4}, {:.4}) and the extensor's range reflected to joint angles ({:.4}, {:.4}) do not overlap",
                    j + 1,
                    pa.xmin,
                    pa.xmax,
                    2.0 * PI - pb.xmax,
                    2.0 * PI - pb.xmin
                )
            })?;
            pairs.push(pair);
        }
        Ok(pairs)
    }
}

fn name_of(e: &trilimb_muscles::MuscleError) -> &'static str {
    match e {
        trilimb_muscles::MuscleError::InvalidParameter { name, .. } => name,
    }
}

fn describe(e: &trilimb_muscles::MuscleError, field: &str) -> String {
    match e {
        trilimb_muscles::MuscleError::InvalidParameter { value, allowed, .. } => {
            // `> xmin` names the muscle's parameter; say which field it is.
            let partner = field
                .replace("xmax", "xmin")
                .replace("theta_max", "theta_min");
            let allowed = if partner != field {
                allowed.replace("xmin", &partner)
            } else {
                allowed.to_string()
            };
            format!("{field} = {value} is out of range: must be {allowed}")
        }
    }
}

impl RawInitial {
    fn build(&self, model: &LimbModel) -> Res<Vec<LimbState>> {
        let n = model.n();
        let postures: Vec<Vec<f64>> = match &self.random {
            Some(r) => {
                if self.theta.is_some() {
                    return Err("initial: give either theta or [initial.random], not both".into());
                }
                let count = count(r.count, "initial.random.count", 1, 100_000)?;
                let (lo, hi) = (
                    number(&r.low, "initial.random.low")?,
                    number(&r.high, "initial.random.high")?,
                );
                check("initial.random.low", &[lo], f64::is_finite, "finite")?;
                if !(hi.is_finite() && hi > lo) {
                    return Err(format!(
                        "initial.random.high = {hi} is out of range: must be finite and > low = {lo}"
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
                let (lo, hi) = model.joints()[j].joint_range();
                let which = if self.random.is_some() {
                    format!("initial.random (posture {k}), joint {}", j + 1)
                } else if n > 1 {
                    format!("initial.theta[{j}]")
                } else {
                    "initial.theta".to_string()
                };
                return Err(format!(
                    "{which} = {:.6} rad is out of range: must be inside the joint's muscle range ({:.6}, {:.6}) rad, set by the muscles' xmin and xmax (theta_min and theta_max of an identical pair)",
                    theta[j], lo, hi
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
    fn build(&self, n: usize) -> Res<Simulation> {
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
                format!(
                    "simulation.method = \"{name}\" is not a method: expected {}",
                    Method::names()
                )
            })?),
        };
        // The ranges are the solver settings' own (SolverSettings::validate),
        // the same for a file, a variant and an option; only the types are
        // checked here.
        let solver = SolverSettings {
            method,
            rtol: number_or(self.rtol.as_ref(), "simulation.rtol", d.rtol)?,
            atol: number_or(self.atol.as_ref(), "simulation.atol", d.atol)?,
            max_steps: count(
                self.max_steps.unwrap_or(i64::from(d.max_steps)),
                "simulation.max_steps",
                0,
                i64::from(u32::MAX),
            )? as u32,
            dt: number_or(self.dt.as_ref(), "simulation.dt", d.dt)?,
            substeps: count(
                self.substeps.unwrap_or(d.substeps as i64),
                "simulation.substeps",
                0,
                i64::from(u32::MAX),
            )?,
        };
        solver.validate().map_err(|e| format!("simulation.{e}"))?;
        crate::check_sampling(duration, sample_interval, store_every, n)
            .map_err(|e| format!("simulation: {e}"))?;
        Ok(Simulation {
            duration,
            sample_interval,
            store_every,
            solver,
        })
    }
}

fn activations(a: &Value, b: &Value, field: &str, n: usize) -> Res<Vec<[f64; 2]>> {
    let aa = per_item(Some(a), &format!("{field}.aA"), n, 0.0)?;
    let ab = per_item(Some(b), &format!("{field}.aB"), n, 0.0)?;
    check(
        &format!("{field}.aA"),
        &aa,
        |x| (0.0..=1.0).contains(&x),
        "in [0, 1]",
    )?;
    check(
        &format!("{field}.aB"),
        &ab,
        |x| (0.0..=1.0).contains(&x),
        "in [0, 1]",
    )?;
    Ok(aa.into_iter().zip(ab).map(|(x, y)| [x, y]).collect())
}

impl RawCondition {
    fn build(&self, field: &str, n: usize) -> Res<Condition> {
        if self.name.trim().is_empty() {
            return Err(format!("{field}.name must not be empty"));
        }
        let field = format!("conditions.{}", self.name);
        let schedule = match (&self.a_a, &self.a_b, &self.keyframes) {
            (Some(a), Some(b), None) => {
                if self.period.is_some() {
                    return Err(format!("{field}.period applies to keyframes only"));
                }
                ActivationSchedule::constant(activations(a, b, &field, n)?)
            }
            (None, None, Some(kfs)) => {
                let mut frames = Vec::with_capacity(kfs.len());
                for (k, kf) in kfs.iter().enumerate() {
                    let f = format!("{field}.keyframes[{k}]");
                    frames.push(Keyframe {
                        t: number(&kf.t, &format!("{f}.t"))?,
                        activation: activations(&kf.a_a, &kf.a_b, &f, n)?,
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
                return Err(format!(
                    "{field}: give either aA and aB (constant activations) or [[keyframes]], not both or neither"
                ));
            }
        }
        .map_err(|e| format!("{field}.{e}"))?;
        Ok(Condition {
            name: self.name.clone(),
            schedule,
        })
    }
}

/// The dotted key (`muscles.A.x0`, `conditions.aA`) whose line holds byte
/// `offset` of a TOML text: the bare key before `=` on that line, or on the
/// nearest line above (for a value spread over lines), under the nearest
/// table header above it.
fn key_path_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_no = text[..offset].matches('\n').count();
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return None;
    }
    let bare = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-. ".contains(c))
    };
    let (key_line, key) = (0..=line_no.min(lines.len().saturating_sub(1)))
        .rev()
        .find_map(|i| {
            let (k, _) = lines[i].split_once('=')?;
            let k = k.trim();
            bare(k).then(|| (i, k.replace(' ', "")))
        })?;
    let header = lines[..key_line].iter().rev().find_map(|l| {
        let t = l.trim();
        let inner = t
            .strip_prefix("[[")
            .and_then(|r| r.split_once("]]").map(|x| x.0))
            .or_else(|| {
                t.strip_prefix('[')
                    .and_then(|r| r.split_once(']').map(|x| x.0))
            })?;
        bare(inner).then(|| inner.trim().to_string())
    });
    Some(match header {
        Some(h) => format!("{h}.{key}"),
        None => key,
    })
}

/// Cuts runs of more than 24 digits (a 300-digit float literal echoed back)
/// to their first 12 and an ellipsis.
fn shorten_literals(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut run = String::new();
    let flush = |run: &mut String, out: &mut String| {
        if run.len() > 24 {
            out.push_str(&run[..12]);
            out.push('…');
        } else {
            out.push_str(run);
        }
        run.clear();
    };
    for c in message.chars() {
        if c.is_ascii_digit() {
            run.push(c);
        } else {
            flush(&mut run, &mut out);
            out.push(c);
        }
    }
    flush(&mut run, &mut out);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_skipped_generator_continues_the_stream() {
        let mut one = super::SplitMix64::new(42);
        let first: Vec<f64> = (0..7).map(|_| one.next_f64()).collect();
        let mut later = super::SplitMix64::skipped(42, 4);
        assert_eq!(later.next_f64(), first[4]);
        assert_eq!(later.next_f64(), first[5]);
    }

    #[test]
    fn a_toml_error_is_placed_at_its_dotted_key() {
        let text = "name = \"x\"\n[muscles.A]\nx0 = [1,\n  2]\n[[conditions]]\naA = 0.5\n";
        let at = |needle: &str| super::key_path_at(text, text.find(needle).unwrap());
        assert_eq!(at("\"x\"").as_deref(), Some("name"));
        assert_eq!(at("[1").as_deref(), Some("muscles.A.x0"));
        assert_eq!(at("2]").as_deref(), Some("muscles.A.x0"));
        assert_eq!(at("0.5").as_deref(), Some("conditions.aA"));
        assert_eq!(
            super::shorten_literals(&format!("`1{}.0` x", "0".repeat(40))),
            "`100000000000….0` x"
        );
    }

    use super::*;

    #[test]
    fn every_builtin_scenario_loads() {
        for name in builtin_names() {
            let s = Scenario::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name(), name);
            assert!(!s.conditions().is_empty());
        }
    }

    #[test]
    fn splitmix_is_the_published_sequence() {
        // First output of SplitMix64 seeded with 0 is 0xE220A8397B1DCDAF.
        let mut r = SplitMix64::new(0);
        let expected = (0xE220_A839_7B1D_CDAFu64 >> 11) as f64 / (1u64 << 53) as f64;
        assert_eq!(r.next_f64(), expected);
    }

    #[test]
    fn exp1_in_own_coordinates_matches_spec() {
        let s = Scenario::builtin("exp1").unwrap();
        let p = &s.model().joints()[0];
        let (lo, hi) = p.extensor().length_range();
        assert!((lo - 0.4 * PI).abs() < 1e-12 && (hi - 1.7 * PI).abs() < 1e-12);
        assert!((p.moment_arm() - 0.5 * 0.2_f64.sin()).abs() < 1e-15);
    }
}
