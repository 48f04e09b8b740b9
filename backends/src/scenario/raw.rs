//! The file's raw shape, as serde reads it: every number still a TOML value
//! (a number or an expression string), nothing validated. `build.rs` and
//! `muscles.rs` turn it into a [`Scenario`](super::Scenario).

use serde::Deserialize;
use toml::Value;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) name: String,
    #[serde(default)]
    pub(super) title: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) model: RawModel,
    pub(super) muscles: RawMuscles,
    #[serde(default)]
    pub(super) initial: RawInitial,
    #[serde(default)]
    pub(super) simulation: RawSimulation,
    pub(super) conditions: Vec<RawCondition>,
    pub(super) continuation: Option<RawContinuation>,
    pub(super) compare: Option<RawCompare>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCompare {
    pub(super) backends: Vec<String>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawAnalysis {
    Joint,
    CuspVsX0,
    CocontractionPath,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawContinuation {
    pub(super) analysis: RawAnalysis,
    pub(super) x0_range: Option<[Value; 2]>,
    pub(super) parameters: Option<Vec<String>>,
    pub(super) from: Option<String>,
    pub(super) to: Option<String>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawBase {
    #[default]
    ProximalTip,
    Centre,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawModel {
    pub(super) links: i64,
    pub(super) mass: Option<Value>,
    pub(super) length: Option<Value>,
    #[serde(default)]
    pub(super) base: RawBase,
    pub(super) gravity: Option<Value>,
    pub(super) kf: Option<Value>,
    pub(super) ktau: Option<Value>,
    pub(super) ks: Option<Value>,
    pub(super) kd: Option<Value>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawMuscleModel {
    /// docs/model.md §1: contractile and parallel elastic elements, no tendon.
    #[default]
    Voigt,
    /// The Voigt fibre in series with an elastic tendon (Millard et al. 2012).
    Hill,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawPair {
    /// Given once in joint angles; the extensor is the flexor reflected.
    Identical,
    /// Given per muscle, each in its own coordinate.
    PerMuscle,
    /// Each joint's two muscles given as muscle specs, any model, in
    /// `[[muscles.joints]]`.
    Spec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMuscles {
    pub(super) model: Option<RawMuscleModel>,
    pub(super) pair: RawPair,
    pub(super) phi: Option<Value>,
    #[serde(rename = "Fmax")]
    pub(super) fmax: Option<Value>,
    pub(super) kpe: Option<Value>,
    pub(super) kv: Option<Value>,
    pub(super) kl: Option<Value>,
    pub(super) theta0: Option<Value>,
    pub(super) theta_min: Option<Value>,
    pub(super) theta_max: Option<Value>,
    /// Hill only: tendon stiffness (Fmax per rad), per joint.
    #[serde(rename = "kT")]
    pub(super) k_t: Option<Value>,
    /// Hill only: force at the end of the tendon's toe (Fmax), per joint.
    pub(super) tendon_toe: Option<Value>,
    /// Hill only: fibre damping (Fmax·s/rad), per joint.
    pub(super) beta: Option<Value>,
    /// First-order activation dynamics (any model): time constants (s).
    pub(super) tau_act: Option<Value>,
    pub(super) tau_deact: Option<Value>,
    #[serde(rename = "A")]
    pub(super) a: Option<RawMuscle>,
    #[serde(rename = "B")]
    pub(super) b: Option<RawMuscle>,
    /// `pair = "spec"` only: each joint's two muscles as specs.
    pub(super) joints: Option<Vec<RawJointMuscles>>,
}

/// One joint's muscles as `trilimb_muscles::MuscleSpec`s, in their own
/// coordinates (flexor x = θ, extensor x = 2π − θ).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawJointMuscles {
    pub(super) flexor: Value,
    pub(super) extensor: Value,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMuscle {
    pub(super) x0: Value,
    pub(super) xmin: Value,
    pub(super) xmax: Value,
    #[serde(rename = "Fmax")]
    pub(super) fmax: Option<Value>,
    pub(super) kpe: Option<Value>,
    pub(super) kv: Option<Value>,
    pub(super) kl: Option<Value>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInitial {
    pub(super) theta: Option<Value>,
    pub(super) omega: Option<Value>,
    pub(super) random: Option<RawRandom>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRandom {
    pub(super) count: i64,
    pub(super) seed: i64,
    pub(super) low: Value,
    pub(super) high: Value,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSimulation {
    pub(super) duration: Option<Value>,
    pub(super) sample_interval: Option<Value>,
    pub(super) store_every: Option<i64>,
    pub(super) rtol: Option<Value>,
    pub(super) atol: Option<Value>,
    pub(super) method: Option<String>,
    pub(super) dt: Option<Value>,
    pub(super) substeps: Option<i64>,
    pub(super) max_steps: Option<i64>,
    pub(super) rest_tolerance_deg: Option<Value>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCondition {
    pub(super) name: String,
    #[serde(rename = "aA")]
    pub(super) a_a: Option<Value>,
    #[serde(rename = "aB")]
    pub(super) a_b: Option<Value>,
    pub(super) keyframes: Option<Vec<RawKeyframe>>,
    pub(super) period: Option<Value>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawKeyframe {
    pub(super) t: Value,
    #[serde(rename = "aA")]
    pub(super) a_a: Value,
    #[serde(rename = "aB")]
    pub(super) a_b: Value,
    #[serde(default)]
    pub(super) interpolation: RawInterpolation,
}

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawInterpolation {
    #[default]
    Hold,
    Linear,
}
