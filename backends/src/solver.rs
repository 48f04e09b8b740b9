//! The solver settings of a run: the integration method of the adaptive
//! backends, tolerances, the fixed step of rapier, and their limits.

use crate::BackendError;

/// The integration method of the adaptive backends (`reduced`,
/// `newton-euler`). Each is adaptive, with a continuous output for
/// sampling; `docs/solvers.md` compares their cost and accuracy on this
/// model and says why each backend has the default it has
/// ([`Capabilities::default_method`](crate::Capabilities::default_method)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Dormand–Prince 5(4), explicit, with Hairer's 4th-order dense output
    /// (written in this crate, allocation-free).
    Dopri5,
    /// Tsitouras 5(4), explicit (diffsol).
    Tsit45,
    /// Variable-order BDF (orders 1–5), implicit (diffsol).
    Bdf,
    /// ESDIRK 3(4), an L-stable singly diagonally implicit Runge–Kutta
    /// method (diffsol).
    Esdirk34,
    /// TR-BDF2, a 2nd-order SDIRK (diffsol).
    TrBdf2,
    /// Rodas5P, a stiffly accurate Rosenbrock method of order 5(4) with the
    /// exact Jacobian (Steinebach 2023; written in this crate).
    Rodas5P,
}

impl Method {
    /// Every method, in the order tables list them.
    pub const ALL: [Method; 6] = [
        Method::Dopri5,
        Method::Tsit45,
        Method::Bdf,
        Method::Esdirk34,
        Method::TrBdf2,
        Method::Rodas5P,
    ];

    /// The name scenarios, variants and options use (`tr-bdf2`).
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Dopri5 => "dopri5",
            Method::Tsit45 => "tsit45",
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk34",
            Method::TrBdf2 => "tr-bdf2",
            Method::Rodas5P => "rodas5p",
        }
    }

    /// Whether the method solves implicit stage equations (with a
    /// Jacobian).
    pub fn is_implicit(self) -> bool {
        matches!(
            self,
            Method::Bdf | Method::Esdirk34 | Method::TrBdf2 | Method::Rodas5P
        )
    }

    /// The names, for error messages: `dopri5 | tsit45 | …`.
    pub fn names() -> String {
        Method::ALL.map(Method::as_str).join(" | ")
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// `--method`'s values are the methods' names ([`Method::as_str`]).
#[cfg(feature = "cli")]
impl clap::ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &Method::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.as_str()))
    }
}

/// A method from its name ([`Method::as_str`]); another name is an error
/// listing them.
impl<'de> serde::Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

impl std::str::FromStr for Method {
    type Err = BackendError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| BackendError::Unknown {
                kind: "method".into(),
                name: s.to_string(),
                known: Method::names(),
            })
    }
}

/// Numerical settings of a run: the adaptive engines' and the fixed-step
/// engines' apart (each kind reads only its own), and the step budget both
/// keep. [`SolverSettings::builder`] sets them and checks every range, as
/// [`SolverSettings::validate`] does wherever they come from.
///
/// ```
/// use trilimb_backends::{Method, SolverSettings};
/// let s = SolverSettings::builder().method(Method::Bdf).rtol(1e-8).build().unwrap();
/// assert_eq!((s.adaptive.rtol, s.fixed.dt), (1e-8, 1.0 / 240.0));
/// assert!(SolverSettings::builder().dt(-1.0).build().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// What the adaptive engines read (fixed-step engines ignore it).
    pub adaptive: AdaptiveSettings,
    /// What the fixed-step engines read (adaptive engines ignore it).
    pub fixed: FixedStepSettings,
    /// Step budget, default `1e7`: adaptive backends take at most this many
    /// steps per smooth piece of the schedule (then end with
    /// [`RunStatus::MaxSteps`](crate::RunStatus::MaxSteps)); a fixed-step
    /// run that would take more steps in all is refused before it starts
    /// ([`Run::validate_fixed_step`](crate::Run::validate_fixed_step)).
    pub max_steps: u32,
}

/// The adaptive engines' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveSettings {
    /// Integration method; `None` (the default) uses the backend's own
    /// default ([`Capabilities::default_method`](crate::Capabilities::default_method)).
    pub method: Option<Method>,
    /// Relative tolerance, default `1e-6`, in `[1e-14, 1)`.
    pub rtol: f64,
    /// Absolute tolerance, default `1e-8`, in `[1e-300, ∞)`.
    pub atol: f64,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        Self {
            method: None,
            rtol: 1e-6,
            atol: 1e-8,
        }
    }
}

/// The fixed-step engines' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedStepSettings {
    /// Time step (s), default `1/240`.
    pub dt: f64,
    /// Solver substeps per step (rapier's `num_solver_iterations`), default
    /// 4, at most [`MAX_SUBSTEPS`].
    pub substeps: usize,
    /// The tolerance (rad) of the at-rest hold, `None` (the default) steps
    /// every run to its end. A run is at rest at a sample when, over the
    /// last [`AT_REST_WINDOW`] of samples, no joint angle (rad) and no
    /// muscle state has moved more than this from its value at that
    /// sample, and the activations are constant from there to the end; the
    /// run then holds that state to the end (its samples repeat it) instead
    /// of stepping on, and
    /// [`Diagnostics::at_rest`](crate::Diagnostics::at_rest) says from
    /// when. In `(0, π/180]` (1°).
    pub rest_tolerance: Option<f64>,
}

impl Default for FixedStepSettings {
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            substeps: 4,
            rest_tolerance: None,
        }
    }
}

/// The window (s) over which a fixed-step run must have stayed within
/// [`FixedStepSettings::rest_tolerance`] to be at rest: at least one sampling
/// interval.
pub const AT_REST_WINDOW: f64 = 1.0;

/// The largest state an implicit method integrates: it factorises a dense
/// `dim × dim` Jacobian (600 states: 2.9 MB, a 100-link Newton–Euler
/// limb). Larger models use an explicit method.
pub const MAX_IMPLICIT_STATES: usize = 600;

/// Checks that `method` can integrate a state of `states` values.
pub(crate) fn check_method(method: Method, states: usize) -> Result<(), BackendError> {
    if method.is_implicit() && states > MAX_IMPLICIT_STATES {
        return Err(BackendError::TooLarge {
            what: format!("the states whose dense Jacobian {method} factorises"),
            count: states as f64,
            limit: MAX_IMPLICIT_STATES as f64,
            hint: "use dopri5 or tsit45 for so large a limb",
        });
    }
    Ok(())
}

/// The most solver substeps (iterations) per fixed step.
pub const MAX_SUBSTEPS: usize = 1000;

impl SolverSettings {
    /// Checks every setting's range, whatever set it (a scenario file, a
    /// `compare` variant, a command-line option, library code). The error's
    /// `field` is the setting's bare name (`rtol`); callers prefix it with
    /// where it came from.
    ///
    /// Ranges: `rtol` in `[1e-14, 1)`, `atol` in `[1e-300, ∞)` and finite,
    /// `dt > 0` and finite, `max_steps ≥ 1`, `substeps` in `[1, 1000]`,
    /// `rest_tolerance` in `(0, π/180]` rad (1°).
    pub fn validate(&self) -> Result<(), BackendError> {
        let bad = |field: &str, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field: field.into(),
                value,
                allowed,
            })
        };
        if !(1e-14..1.0).contains(&self.adaptive.rtol) {
            return bad("rtol", self.adaptive.rtol, "in [1e-14, 1)");
        }
        if !(self.adaptive.atol >= 1e-300 && self.adaptive.atol.is_finite()) {
            return bad("atol", self.adaptive.atol, "in [1e-300, inf) and finite");
        }
        if !(self.fixed.dt > 0.0 && self.fixed.dt.is_finite()) {
            return bad("dt", self.fixed.dt, "> 0 and finite");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, ">= 1");
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.fixed.substeps) {
            return bad("substeps", self.fixed.substeps as f64, "in [1, 1000]");
        }
        if let Some(tol) = self.fixed.rest_tolerance
            && !(tol > 0.0 && tol <= 1f64.to_radians())
        {
            return bad("rest_tolerance", tol, "in (0, 0.01745] rad (1 degree)");
        }
        Ok(())
    }

    /// A builder from the defaults; [`SolverSettingsBuilder::build`] checks
    /// every range.
    pub fn builder() -> SolverSettingsBuilder {
        SolverSettingsBuilder::default()
    }
}

/// Sets [`SolverSettings`] one by one from the defaults, and checks them
/// all at [`build`](Self::build).
#[derive(Debug, Clone, Copy, Default)]
pub struct SolverSettingsBuilder {
    settings: SolverSettings,
}

impl SolverSettingsBuilder {
    /// The adaptive engines' method.
    pub fn method(mut self, method: Method) -> Self {
        self.settings.adaptive.method = Some(method);
        self
    }
    /// The relative tolerance.
    pub fn rtol(mut self, rtol: f64) -> Self {
        self.settings.adaptive.rtol = rtol;
        self
    }
    /// The absolute tolerance.
    pub fn atol(mut self, atol: f64) -> Self {
        self.settings.adaptive.atol = atol;
        self
    }
    /// The step budget.
    pub fn max_steps(mut self, max_steps: u32) -> Self {
        self.settings.max_steps = max_steps;
        self
    }
    /// The fixed step (s).
    pub fn dt(mut self, dt: f64) -> Self {
        self.settings.fixed.dt = dt;
        self
    }
    /// The fixed-step engines' substeps.
    pub fn substeps(mut self, substeps: usize) -> Self {
        self.settings.fixed.substeps = substeps;
        self
    }
    /// The at-rest hold's tolerance (rad).
    pub fn rest_tolerance(mut self, tolerance: f64) -> Self {
        self.settings.fixed.rest_tolerance = Some(tolerance);
        self
    }
    /// The settings, every range checked ([`SolverSettings::validate`]).
    pub fn build(self) -> Result<SolverSettings, BackendError> {
        self.settings.validate()?;
        Ok(self.settings)
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            adaptive: AdaptiveSettings::default(),
            fixed: FixedStepSettings::default(),
            max_steps: 10_000_000,
        }
    }
}
