//! The engines, one folder each, and the one registry of them.
//!
//! Every consumer (`list`, `compare`'s default variants, conformance, the
//! report's sections, `bench`, work-precision, the stamp, the Python
//! package, the tests) iterates [`REGISTRY`] and reads each engine's
//! [`Capabilities`]; none names an engine. Adding one is a folder here, its
//! line in [`REGISTRY`] and its entry in docs/backends.md. An optional engine
//! (a cargo feature, a run-time dependency) registers the same way: its
//! `build` says why it is missing, and how to set it up.

pub mod mujoco;
pub(crate) mod newton_euler;
pub mod opensim;
pub(crate) mod rapier;
pub(crate) mod reduced;

use crate::path::PathKind;
use crate::{Backend, BackendError, ExportFormat, LimbModel, Method};

/// Every engine trilimb knows, in the order reports list them, the
/// reference ([`crate::REFERENCE`]) first. One line per engine.
pub static REGISTRY: &[Registration] = &[
    reduced::REGISTRATION,
    newton_euler::REGISTRATION,
    rapier::MULTIBODY,
    rapier::IMPULSE,
    mujoco::REGISTRATION,
    opensim::REGISTRATION,
];

/// An engine's entry in the [`REGISTRY`].
#[derive(Debug, Clone, Copy)]
pub struct Registration {
    /// The CLI name (`newton-euler`).
    pub name: &'static str,
    /// Builds the engine at its defaults, or says why this build or machine
    /// lacks it.
    pub build: fn() -> Result<Box<dyn Backend>, Unavailable>,
    /// The crates only this engine computes with (`mujoco-rs`): the
    /// reproducibility stamp lists them only when the engine is available.
    pub crates: &'static [&'static str],
    /// Where the engine found what it needs at run time, in words
    /// (`python /…/.opensim/venv/bin/python (next to the binary)`), for
    /// `list`; `None` for an engine that needs nothing outside the binary.
    pub found: Option<fn() -> Option<String>>,
}

/// Why an engine is missing, and how to get it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unavailable {
    /// One line: what is missing (`this build has no MuJoCo: …`).
    pub reason: String,
    /// The commands that set it up.
    pub setup: &'static str,
}

/// What an engine can do, declared by the engine
/// ([`Backend::capabilities`]) and read by everything that must know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capabilities {
    /// How it steps.
    pub stepping: Stepping,
    /// Whether it integrates the muscles' internal states (Hill fibre
    /// lengths, activation dynamics); if not, it refuses such muscles.
    pub muscle_state: bool,
    /// How its joints hold.
    pub joints: Joints,
    /// Whether its joints are held by the model's joint-springs (`ks`,
    /// `kd`, docs/model.md §4a), which a variant's `@ks=`, `@kd=` set (0:
    /// the paper's plain method).
    pub joint_springs: bool,
    /// Its own settings beyond the solver's (`mujoco@integrator=euler`).
    pub settings: &'static [Setting],
    /// Whether it has its own least-effort static optimisation
    /// ([`Backend::static_optimization`]), to set beside trilimb's QP.
    pub static_optimization: bool,
    /// The muscle path kinds it takes (docs/model.md §9); an engine without
    /// [`PathKind::Arms`] takes `joint` paths only as members of a joint's
    /// antagonist pair.
    pub paths: &'static [PathKind],
    /// The file formats it writes the limb in ([`Backend::export`]), from
    /// the code it builds the limb with.
    pub exports: &'static [ExportFormat],
}

impl Capabilities {
    /// The method a run gets when its settings name none; `None` on a
    /// fixed-step engine.
    pub fn default_method(&self) -> Option<Method> {
        match self.stepping {
            Stepping::Adaptive { default, .. } => Some(default),
            Stepping::OwnIntegrators | Stepping::FixedStep => None,
        }
    }

    /// The trilimb methods it takes (`@method=`, the work-precision
    /// study); none on a fixed-step engine or one with its own
    /// integrators.
    pub fn methods(&self) -> &'static [Method] {
        match self.stepping {
            Stepping::Adaptive { methods, .. } => methods,
            Stepping::OwnIntegrators | Stepping::FixedStep => &[],
        }
    }

    /// Whether it is tolerance-controlled.
    pub fn is_adaptive(&self) -> bool {
        matches!(
            self.stepping,
            Stepping::Adaptive { .. } | Stepping::OwnIntegrators
        )
    }

    /// Its setting `key`, if it has one.
    pub fn setting(&self, key: &str) -> Option<&'static Setting> {
        self.settings.iter().find(|s| s.key == key)
    }

    /// Whether it takes every path kind, and so every limb.
    pub fn takes_every_path(&self) -> bool {
        PathKind::ALL.iter().all(|k| self.paths.contains(k))
    }

    /// Refuses a `model` whose muscles have internal state when the engine
    /// cannot integrate it, or whose muscles' paths it cannot take. The
    /// message names the engines that can, not this one: its caller does.
    pub fn check_model(&self, model: &LimbModel) -> Result<(), BackendError> {
        if !self.muscle_state && model.muscle_state_layout().0 > 0 {
            return Err(BackendError::Unsupported {
                what: "muscles with internal state (Hill fibres, activation dynamics)",
                instead: engines_with(|c| c.muscle_state).join(" or "),
            });
        }
        let kinds = model.path_kinds();
        if let Some(k) = kinds.iter().find(|k| !self.paths.contains(k)) {
            return Err(BackendError::Unsupported {
                what: match k {
                    PathKind::Joint => "muscles on `joint` paths",
                    PathKind::Arms => "muscles on `arms` paths (constant moment arms)",
                    PathKind::Points => "muscles on `points` paths (between attachment points)",
                },
                instead: engines_with(|c| c.paths.contains(k)).join(" or "),
            });
        }
        // Without `arms` an engine has no general linear path: a muscle on
        // a `joint` path must be a member of its joint's pair.
        let linear_spanning = model
            .spanning()
            .iter()
            .any(|&k| model.muscles()[k].path.linear().is_some());
        if !self.paths.contains(&PathKind::Arms) && linear_spanning {
            return Err(BackendError::Unsupported {
                what: "muscles on joint paths that are not one antagonist pair at a joint",
                instead: engines_with(|c| c.paths.contains(&PathKind::Arms)).join(" or "),
            });
        }
        Ok(())
    }

    /// The variants a default comparison runs of the engine: it at its
    /// defaults, then at every other value of each choice setting
    /// (`mujoco`, `mujoco@integrator=euler`, …).
    pub fn comparison_variants(&self, engine: &str) -> Vec<String> {
        let mut out = vec![engine.to_string()];
        for s in self.settings {
            for v in s.choices.iter().filter(|v| **v != s.default) {
                out.push(format!("{engine}@{}={v}", s.key));
            }
        }
        out
    }
}

/// How an engine steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stepping {
    /// Adaptive, tolerance-controlled, with a choice of method.
    Adaptive {
        /// The method a run gets unless it names one.
        default: Method,
        /// The methods it takes.
        methods: &'static [Method],
    },
    /// Adaptive, tolerance-controlled (by the run's `rtol` unless a
    /// setting of its own says otherwise), with the engine's own
    /// integrators (a setting), not trilimb's methods.
    OwnIntegrators,
    /// A fixed step (`dt`, `substeps`), no choice of method.
    FixedStep,
}

/// How an engine's joints hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Joints {
    /// In joint coordinates: the joints cannot open.
    Exact,
    /// Held by constraints or springs: the joints open by a small gap,
    /// which the trajectory reports.
    Gaps,
}

/// One of an engine's own settings: a key with a fixed set of values, or
/// a number in a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The key (`integrator`).
    pub key: &'static str,
    /// The values it takes: a set of names, or an empty set for a number
    /// in `range`.
    pub choices: &'static [&'static str],
    /// The value at the engine's defaults, as written (`rk4`; for a number,
    /// what it follows from, `the run's rtol`).
    pub default: &'static str,
    /// For a number: its closed range `[min, max]`.
    pub range: Option<(f64, f64)>,
}

impl Setting {
    /// `integrator = rk4 (default), euler, …` or `accuracy = a number in
    /// [1e-14, 0.1] (default: the run's rtol)`, for `list` and messages.
    pub fn describe(&self) -> String {
        if let Some((lo, hi)) = self.range {
            return format!(
                "{} = a number in [{lo:e}, {hi:e}] (default: {})",
                self.key, self.default
            );
        }
        let values: Vec<String> = self
            .choices
            .iter()
            .map(|v| {
                if *v == self.default {
                    format!("{v} (default)")
                } else {
                    v.to_string()
                }
            })
            .collect();
        format!("{} = {}", self.key, values.join(", "))
    }

    /// Whether `value` is one this setting takes.
    pub fn admits(&self, value: &str) -> bool {
        match self.range {
            Some((lo, hi)) => value.parse::<f64>().is_ok_and(|x| (lo..=hi).contains(&x)),
            None => self.choices.contains(&value),
        }
    }
}

/// The registered engine called `name`, built, or why it is missing;
/// `None` if no engine has that name.
pub fn engine(name: &str) -> Option<Result<Box<dyn Backend>, Unavailable>> {
    REGISTRY
        .iter()
        .find(|r| r.name == name)
        .map(|r| (r.build)())
}

/// Every engine this build and machine have, in [`REGISTRY`] order.
pub fn all_backends() -> Vec<Box<dyn Backend>> {
    REGISTRY.iter().filter_map(|r| (r.build)().ok()).collect()
}

/// The names of every engine this build and machine have, in [`REGISTRY`]
/// order.
pub fn engine_names() -> Vec<&'static str> {
    engines_with(|_| true)
}

/// The engines this build and machine have whose capabilities `pred`
/// accepts, by name, in [`REGISTRY`] order: how a consumer picks engines
/// (never by name).
pub fn engines_with(pred: impl Fn(&Capabilities) -> bool) -> Vec<&'static str> {
    all_backends()
        .iter()
        .filter(|b| pred(&b.capabilities()))
        .map(|b| b.name())
        .collect()
}

/// An adaptive engine of this crate: every method, `default` unless a run
/// names one, muscle states integrated, no settings of its own.
pub(crate) const fn adaptive(default: Method, joints: Joints) -> Capabilities {
    Capabilities {
        stepping: Stepping::Adaptive {
            default,
            methods: &Method::ALL,
        },
        muscle_state: true,
        joints,
        // trilimb's own formulation with gaps (Newton–Euler) holds them by
        // the joint-springs.
        joint_springs: matches!(joints, Joints::Gaps),
        settings: &[],
        static_optimization: false,
        paths: &PathKind::ALL,
        exports: &[],
    }
}

/// An engine of this crate that integrates its Dopri5 runs in SIMD lanes
/// (docs/solvers.md, "Lanes"): trilimb's own equations (the reference's
/// and Newton–Euler's), so its [`Backend`] impl is this one, below, and
/// differs only by these constants; its `lanes` setting, `on` (the
/// default) or `off`, and its scalar path ([`ScalarPath`]) come from here.
pub(crate) trait LaneEngine: Copy + Default + Send + Sync + 'static {
    /// Its registered name.
    const NAME: &'static str;
    /// The method a run gets unless it names one (docs/solvers.md has the
    /// measurements behind the choice).
    const DEFAULT_METHOD: Method;
    /// How its joints hold.
    const JOINTS: Joints;
    /// Its state's length per joint (θ, ω: 2; a free body's position,
    /// orientation and their rates: 6), for the implicit methods' limit.
    const STATES_PER_JOINT: usize;
    /// The formats it writes ([`Backend::export`]); none unless it says.
    const EXPORTS: &'static [ExportFormat] = &[];
    /// [`Backend::export`] of a format in [`LaneEngine::EXPORTS`].
    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        let _ = (scenario, activation);
        Err(crate::export::refused(format))
    }
    /// Every run of `runs`, in order: the Dopri5 runs in lanes if `lanes`,
    /// the others (and all of them if not) one by one.
    fn simulate_runs(
        &self,
        model: &LimbModel,
        runs: &[crate::Run],
        lanes: bool,
    ) -> Vec<Result<crate::Trajectory, BackendError>>;
    /// [`Backend::right_hand_side`].
    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &crate::LimbState,
        act: &[f64],
    ) -> Box<dyn FnMut() + 'm>;
}

impl<E: LaneEngine> Backend for E {
    fn name(&self) -> &'static str {
        E::NAME
    }

    fn capabilities(&self) -> Capabilities {
        lane_capabilities(self, true)
    }

    fn check(&self, model: &LimbModel, run: &crate::Run) -> Result<(), BackendError> {
        let method = self.method_for(&run.solver).unwrap_or(E::DEFAULT_METHOD);
        check_adaptive(model, run, method, E::STATES_PER_JOINT)
    }

    fn simulate(
        &self,
        model: &LimbModel,
        run: &crate::Run,
    ) -> Result<crate::Trajectory, BackendError> {
        self.simulate_runs(model, std::slice::from_ref(run), true)
            .pop()
            .expect("one result per run")
    }

    fn simulate_batch(
        &self,
        model: &LimbModel,
        runs: &[crate::Run],
    ) -> Vec<Result<crate::Trajectory, BackendError>> {
        self.simulate_runs(model, runs, true)
    }

    fn batch_size(&self) -> usize {
        crate::BATCH
    }

    fn with_setting(&self, key: &str, value: &str) -> Result<Box<dyn Backend>, BackendError> {
        with_lanes_setting(self, key, value)
    }

    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &crate::LimbState,
        act: &[f64],
    ) -> Option<Box<dyn FnMut() + 'm>> {
        Some(LaneEngine::right_hand_side(self, model, state, act))
    }

    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        LaneEngine::export(self, scenario, activation, format)
    }
}

/// `engine`'s capabilities with its `lanes` setting at `on` or `off`.
pub(crate) fn lane_capabilities<E: LaneEngine>(_engine: &E, on: bool) -> Capabilities {
    static ON: [Setting; 1] = [lanes_setting("on")];
    static OFF: [Setting; 1] = [lanes_setting("off")];
    Capabilities {
        settings: if on { &ON } else { &OFF },
        exports: E::EXPORTS,
        ..adaptive(E::DEFAULT_METHOD, E::JOINTS)
    }
}

/// `engine@key=value` for an engine whose one setting is `lanes`.
pub(crate) fn with_lanes_setting<E: LaneEngine>(
    engine: &E,
    key: &str,
    value: &str,
) -> Result<Box<dyn Backend>, BackendError> {
    match (key, value) {
        ("lanes", "on") => Ok(Box::new(*engine)),
        ("lanes", "off") => Ok(Box::new(ScalarPath(*engine))),
        _ => Err(unknown_setting(
            engine.name(),
            &lane_capabilities(engine, true),
            key,
            value,
        )),
    }
}

/// `engine@lanes=off`: the same equations and methods, each run alone
/// through the scalar driver (libm's elementary functions): the reference
/// the lanes are checked against.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ScalarPath<E>(pub E);

impl<E: LaneEngine> Backend for ScalarPath<E> {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn capabilities(&self) -> Capabilities {
        lane_capabilities(&self.0, false)
    }

    fn check(&self, model: &LimbModel, run: &crate::Run) -> Result<(), BackendError> {
        self.0.check(model, run)
    }

    fn simulate(
        &self,
        model: &LimbModel,
        run: &crate::Run,
    ) -> Result<crate::Trajectory, BackendError> {
        self.0
            .simulate_runs(model, std::slice::from_ref(run), false)
            .pop()
            .expect("one result per run")
    }

    fn with_setting(&self, key: &str, value: &str) -> Result<Box<dyn Backend>, BackendError> {
        with_lanes_setting(&self.0, key, value)
    }

    fn right_hand_side<'m>(
        &self,
        model: &'m LimbModel,
        state: &crate::LimbState,
        act: &[f64],
    ) -> Option<Box<dyn FnMut() + 'm>> {
        Backend::right_hand_side(&self.0, model, state, act)
    }

    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        LaneEngine::export(&self.0, scenario, activation, format)
    }
}

/// The `lanes` setting: `on` (the default) or `off`, the scalar driver, one
/// run at a time, kept as the reference the lanes are checked against.
const fn lanes_setting(default: &'static str) -> Setting {
    Setting {
        key: "lanes",
        choices: &["on", "off"],
        default,
        range: None,
    }
}

/// The error for a setting `key=value` an engine does not take, naming
/// the settings it does.
pub(crate) fn unknown_setting(
    engine: &str,
    caps: &Capabilities,
    key: &str,
    value: &str,
) -> BackendError {
    let known: Vec<String> = caps.settings.iter().map(Setting::describe).collect();
    BackendError::Unknown {
        kind: format!("setting of {engine}"),
        name: format!("{key}={value}"),
        known: known.join("; "),
    }
}

/// The check of an adaptive engine of this crate: the run, then `method`'s
/// limit on a state of `body_states` values per link plus the muscles'.
pub(crate) fn check_adaptive(
    model: &LimbModel,
    run: &crate::Run,
    method: Method,
    body_states: usize,
) -> Result<(), BackendError> {
    run.validate(model)?;
    crate::check_method(
        method,
        body_states * model.n() + model.muscle_state_layout().0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_registry_starts_with_the_reference_and_names_are_unique() {
        assert_eq!(REGISTRY[0].name, crate::REFERENCE);
        let mut names: Vec<_> = REGISTRY.iter().map(|r| r.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), REGISTRY.len());
        for b in all_backends() {
            let r = REGISTRY.iter().find(|r| r.name == b.name());
            assert!(
                r.is_some(),
                "{} is built under its registered name",
                b.name()
            );
        }
    }

    #[test]
    fn comparison_variants_list_every_non_default_choice() {
        static S: [Setting; 1] = [Setting {
            key: "integrator",
            choices: &["rk4", "euler"],
            default: "rk4",
            range: None,
        }];
        let c = Capabilities {
            stepping: Stepping::FixedStep,
            muscle_state: false,
            joints: Joints::Exact,
            joint_springs: false,
            settings: &S,
            static_optimization: false,
            paths: &[PathKind::Joint],
            exports: &[],
        };
        assert_eq!(c.comparison_variants("m"), ["m", "m@integrator=euler"]);
        assert_eq!(S[0].describe(), "integrator = rk4 (default), euler");
        assert!(S[0].admits("euler") && !S[0].admits("rk5"));
        let number = Setting {
            key: "accuracy",
            choices: &[],
            default: "the run's rtol",
            range: Some((1e-14, 0.1)),
        };
        assert!(number.admits("1e-10") && !number.admits("1") && !number.admits("x"));
        assert_eq!(
            number.describe(),
            "accuracy = a number in [1e-14, 1e-1] (default: the run's rtol)"
        );
        assert_eq!(c.default_method(), None);
    }
}
