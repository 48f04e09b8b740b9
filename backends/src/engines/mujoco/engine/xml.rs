//! The limb as an MJCF model: a planar chain of hinge joints about `z`,
//! each link a body with its exact mass and the rod's inertia `m L² / 12`
//! about its centre, gravity in the plane, and nothing else — no contacts,
//! no joint limits, no MuJoCo damping or springs (the muscles and the
//! model's `kf`, `kτ` damping enter as forces of the passive callback).
//!
//! Reference configuration (`qpos = 0`): every link hanging straight down
//! (`ψ_i = −π/2`), so that `q_i = θ_i − π` (docs/model.md §4) and
//! `q̇_i = ω_i`, as on the rapier multibody.
//!
//! Each muscle that spans joints (docs/model.md §9) is one of MuJoCo's own
//! tendons, `t{k}` in the order of [`LimbModel::spanning`], whose length and
//! moment arms MuJoCo computes and the passive callback reads: a path
//! linear in `θ` (`joint`, `arms`) is a fixed tendon `L = Σ s c_j q_j`, a
//! two-point path a spatial tendon between a site on each body. The
//! muscle's own coordinate is then `x = shift + L / s` ([`tendon_shift`]).

use crate::LimbModel;
use crate::path::{Attachment, Body};
use std::f64::consts::PI;
use std::fmt::Write;

/// `x − L/s` of spanning muscle `k`'s tendon: `offset + π Σ c_j` for a
/// linear path (its fixed tendon's length is `s Σ c_j q_j`, `q = θ − π`),
/// 0 for a two-point path (its spatial tendon's length is `s x`).
pub(super) fn tendon_shift(model: &LimbModel, k: usize) -> f64 {
    match model.muscles()[k].path.linear() {
        Some((offset, coefficients)) => offset + PI * coefficients.iter().map(|c| c.1).sum::<f64>(),
        None => 0.0,
    }
}

/// An attachment's position in its MuJoCo body's frame. A trilimb body
/// frame has `x` along the link (down the ground's `ψ₀`) and `y` a quarter
/// turn counter-clockwise; MuJoCo's link hangs along `−y` with its frame at
/// the proximal pivot, so `(p₀, p₁) → (p₁, −p₀)`, shifted on link 1 by its
/// proximal tip's place above the base pivot, `c₁ + b`.
fn site_position(model: &LimbModel, a: &Attachment) -> [f64; 2] {
    let [p0, p1] = a.point;
    match a.body {
        Body::Link(0) => [p1, model.links()[0].com + model.base_offset() - p0],
        Body::Ground | Body::Link(_) => [p1, -p0],
    }
}

/// The sites on `body` of the spanning muscles' two-point paths.
fn sites_on(model: &LimbModel, body: Body, indent: &str) -> String {
    let mut s = String::new();
    for &k in model.spanning() {
        if let Some((o, i)) = model.muscles()[k].path.attachments() {
            for (end, a) in [("o", o), ("i", i)] {
                if a.body == body {
                    let [x, y] = site_position(model, &a);
                    let _ = writeln!(
                        s,
                        "{indent}<site name=\"m{k}{end}\" pos=\"{x:e} {y:e} 0\"/>"
                    );
                }
            }
        }
    }
    s
}

/// The `<tendon>` block of the spanning muscles (empty without any).
fn tendons(model: &LimbModel) -> String {
    if model.spanning().is_empty() {
        return String::new();
    }
    let mut s = String::from("  <tendon>\n");
    for (t, &k) in model.spanning().iter().enumerate() {
        let path = &model.muscles()[k].path;
        match path.linear() {
            Some((_, coefficients)) => {
                let _ = writeln!(s, "    <fixed name=\"t{t}\">");
                for &(j, c) in coefficients {
                    let coef = path.scale() * c;
                    let _ = writeln!(s, "      <joint joint=\"joint{j}\" coef=\"{coef:e}\"/>");
                }
                s.push_str("    </fixed>\n");
            }
            None => {
                let _ = writeln!(
                    s,
                    "    <spatial name=\"t{t}\">\n      <site site=\"m{k}o\"/>\n      <site site=\"m{k}i\"/>\n    </spatial>"
                );
            }
        }
    }
    s.push_str("  </tendon>\n");
    s
}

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
    s.push_str(&sites_on(model, Body::Ground, &indent));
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
        s.push_str(&sites_on(model, Body::Link(i), &format!("{indent}  ")));
        indent.push_str("  ");
    }
    for _ in model.links() {
        indent.truncate(indent.len() - 2);
        let _ = writeln!(s, "{indent}</body>");
    }
    s.push_str("  </worldbody>\n");
    s.push_str(&tendons(model));
    s.push_str("</mujoco>\n");
    s
}
