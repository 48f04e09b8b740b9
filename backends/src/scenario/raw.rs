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
    /// Muscles on paths of their own (docs/model.md §9), after the pairs.
    #[serde(default, rename = "muscle")]
    pub(super) spanning: Vec<RawSpanningMuscle>,
    #[serde(default)]
    pub(super) initial: RawInitial,
    #[serde(default)]
    pub(super) simulation: RawSimulation,
    pub(super) conditions: Vec<RawCondition>,
    pub(super) continuation: Option<RawContinuation>,
    pub(super) compare: Option<RawCompare>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCompare {
    #[serde(default)]
    pub(super) backends: Vec<String>,
    #[serde(default)]
    pub(super) not_run: Vec<super::NotRun>,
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
    pub(super) com: Option<Value>,
    pub(super) inertia: Option<Value>,
    /// Each joint's limits (rad), narrowed by its muscles.
    pub(super) joint_min: Option<Value>,
    pub(super) joint_max: Option<Value>,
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
    /// No pair at any joint: every muscle is a `[[muscle]]`.
    None,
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
    /// Activations by muscle name.
    pub(super) a: Option<Value>,
    pub(super) keyframes: Option<Vec<RawKeyframe>>,
    pub(super) period: Option<Value>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawKeyframe {
    pub(super) t: Value,
    #[serde(rename = "aA")]
    pub(super) a_a: Option<Value>,
    #[serde(rename = "aB")]
    pub(super) a_b: Option<Value>,
    /// Activations by muscle name.
    pub(super) a: Option<Value>,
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

/// A `[[muscle]]`: a muscle on its own path (docs/model.md §9).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpanningMuscle {
    pub(super) name: String,
    /// Its model and parameters, as a muscle spec (a table named by its
    /// model).
    pub(super) spec: Value,
    pub(super) path: RawPathKind,
    /// `joint`: the joint (counting from 1), the side and the moment arm.
    pub(super) joint: Option<i64>,
    pub(super) side: Option<RawSide>,
    pub(super) moment_arm: Option<Value>,
    /// `arms`: the moment arm at every joint (m, 0 where it does not cross).
    pub(super) arms: Option<Value>,
    /// `arms`, `points`: metres per unit of the muscle's own coordinate.
    pub(super) scale: Option<Value>,
    /// `arms`: the own coordinate at `reference`.
    pub(super) at: Option<Value>,
    /// The joint angles (rad) at which the muscle has its reference length.
    pub(super) reference: Option<Value>,
    /// Short-range stiffness `γ`: a muscle in metres gets the stiffness
    /// per force `γ / ℓ₀` (Stanev & Moustakas 2019: 23.5).
    pub(super) short_range: Option<Value>,
    /// `points`: the two attachments.
    pub(super) origin: Option<RawAttachment>,
    pub(super) insertion: Option<RawAttachment>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawPathKind {
    Joint,
    Arms,
    Points,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawSide {
    Flexor,
    Extensor,
}

/// A point fixed to the ground (`body = "ground"`) or to a link (`body = k`,
/// counting from 1), in that body's frame (m).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAttachment {
    pub(super) body: Value,
    pub(super) point: Value,
}
