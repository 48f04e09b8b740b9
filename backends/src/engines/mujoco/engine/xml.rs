//! The limb as an MJCF model: a planar chain of hinge joints about `z`,
//! each link a body with its exact mass and the rod's inertia `m L² / 12`
//! about its centre, gravity in the plane, and nothing else — no contacts,
//! no joint limits, no MuJoCo damping or springs (the muscles and the
//! model's `kf`, `kτ` damping enter as forces of the passive callback).
//!
//! Reference configuration (`qpos = 0`): every link hanging straight down
//! (`ψ_i = −π/2`), so that `q_i = θ_i − π` (docs/model.md §4) and
//! `q̇_i = ω_i`, as on the rapier multibody.

use crate::LimbModel;
use std::fmt::Write;

/// MuJoCo's integrators, by the names variants use
/// (`mujoco@integrator=rk4`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Integrator {
    /// Classic fourth-order Runge–Kutta; the muscles see every stage.
    Rk4,
    /// Semi-implicit Euler.
    Euler,
    /// Euler, implicit in the velocity-dependent forces MuJoCo computes
    /// (here none: the muscles' are explicit).
    Implicit,
    /// The fast variant of `implicit`.
    ImplicitFast,
}

impl Integrator {
    /// Every integrator, RK4 (the default) first.
    pub const ALL: [Integrator; 4] = [
        Integrator::Rk4,
        Integrator::Euler,
        Integrator::Implicit,
        Integrator::ImplicitFast,
    ];

    /// The variant name (`rk4`).
    pub fn as_str(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::Euler => "euler",
            Integrator::Implicit => "implicit",
            Integrator::ImplicitFast => "implicitfast",
        }
    }

    /// The MJCF `integrator` attribute.
    fn mjcf(self) -> &'static str {
        match self {
            Integrator::Rk4 => "RK4",
            Integrator::Euler => "Euler",
            Integrator::Implicit => "implicit",
            Integrator::ImplicitFast => "implicitfast",
        }
    }

    /// The names, for error messages.
    pub fn names() -> String {
        Self::ALL.map(Self::as_str).join(", ")
    }
}

impl std::str::FromStr for Integrator {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        Self::ALL.into_iter().find(|i| i.as_str() == s).ok_or(())
    }
}

impl serde::Serialize for Integrator {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// The MJCF text of `model` with time step `dt` (s) and `integrator`.
pub(super) fn mjcf(model: &LimbModel, dt: f64, integrator: Integrator) -> String {
    let [gx, gy] = model.gravity();
    let mut s = String::new();
    // `{:e}` prints every f64 exactly (shortest round-trip form).
    let _ = writeln!(
        s,
        "<mujoco model=\"trilimb\">\n  <compiler angle=\"radian\" autolimits=\"false\" inertiafromgeom=\"false\"/>\n  \
         <option timestep=\"{dt:e}\" integrator=\"{}\" gravity=\"{gx:e} {gy:e} 0\">\n    \
         <flag contact=\"disable\" constraint=\"disable\" limit=\"disable\" equality=\"disable\" frictionloss=\"disable\" \
         actuation=\"disable\"/>\n  </option>\n  <worldbody>",
        integrator.mjcf()
    );
    let b = model.base_offset();
    let mut indent = String::from("    ");
    for (i, link) in model.links().iter().enumerate() {
        // The body's frame sits at its proximal pivot; the link hangs
        // along −y. Link 1's pivot is `b` from its centre along the link
        // (−c at the proximal tip, 0 at the centre); each later pivot is
        // the previous link's distal tip.
        let pos = if i == 0 {
            0.0
        } else {
            let prev = &model.links()[i - 1];
            if i == 1 {
                -(prev.distal() - b)
            } else {
                -prev.length
            }
        };
        let centre = if i == 0 { b } else { -link.com };
        let inertia = link.inertia;
        let _ = writeln!(
            s,
            "{indent}<body name=\"link{i}\" pos=\"0 {pos:e} 0\">\n{indent}  \
             <joint name=\"joint{i}\" type=\"hinge\" axis=\"0 0 1\" pos=\"0 0 0\"/>\n{indent}  \
             <inertial pos=\"0 {centre:e} 0\" mass=\"{m:e}\" diaginertia=\"{inertia:e} {inertia:e} {inertia:e}\"/>",
            m = link.mass,
            // Only I_zz acts in the plane; the other two, equal to it,
            // satisfy MuJoCo's triangle inequality and its floor (1e-15).
        );
        indent.push_str("  ");
    }
    for _ in model.links() {
        indent.truncate(indent.len() - 2);
        let _ = writeln!(s, "{indent}</body>");
    }
    s.push_str("  </worldbody>\n</mujoco>\n");
    s
}
