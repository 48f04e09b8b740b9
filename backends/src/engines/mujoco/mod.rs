//! `mujoco`: the limb in MuJoCo 3.17 (through mujoco-rs 7.0, feature
//! `mujoco`), integrated by one of MuJoCo's integrators
//! (`mujoco@integrator=rk4|euler|implicit|implicitfast`, RK4 by default) at
//! the run's fixed step `dt` (docs/backends.md).
//!
//! The model is generated from the [`LimbModel`] (`xml.rs`): a planar chain
//! of hinges with the exact masses and inertias, gravity, and no contacts,
//! limits or MuJoCo damping. The muscle torques, and the model's `kf`, `kτ`
//! damping, are generalised forces added by MuJoCo's passive-force callback
//! (`callback.rs`), which MuJoCo calls in every forward pass — once per
//! stage of RK4 — so the torques see each stage's state and time, not the
//! state at the step's start (as `qfrc_applied` would hold them).
//!
//! As on every backend, a run that reaches a muscle's range ends with
//! `joint_limit`; a state MuJoCo finds diverging (its bad-`qpos`, `qvel` or
//! `qacc` warnings, after which it resets the state) ends the run with
//! `non_finite`, as a non-finite state does on rapier. Muscles with
//! internal state (Hill fibres, activation dynamics) step by explicit
//! Euler beside MuJoCo's step, as on rapier (`callback.rs`).

#[cfg(feature = "mujoco")]
mod engine;
#[cfg(feature = "mujoco")]
pub use engine::*;

use super::{Registration, Unavailable};

/// MuJoCo's entry in the registry: built with the feature, otherwise
/// missing with the setup commands.
pub(crate) const REGISTRATION: Registration = Registration {
    name: "mujoco",
    build,
    crates: &["mujoco-rs"],
    found: None,
};

#[cfg(feature = "mujoco")]
fn build() -> Result<Box<dyn crate::Backend>, Unavailable> {
    Ok(Box::new(Mujoco::default()))
}

#[cfg(not(feature = "mujoco"))]
fn build() -> Result<Box<dyn crate::Backend>, Unavailable> {
    Err(Unavailable {
        reason: "this build has no MuJoCo (cargo feature `mujoco`)".into(),
        setup: "bash scripts/setup-mujoco.sh, then cargo build --release --features mujoco",
    })
}
