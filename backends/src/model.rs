//! The limb model of docs/model.md §4: a chain of uniform rods pinned at the origin,
//! each joint driven by an antagonist muscle pair.

use crate::BackendError;
use std::f64::consts::PI;
use trilimb_muscles::AntagonistPair;

/// Orientation of the base, `ψ₀ = −π/2`: a hanging straight limb has every
/// joint angle at `π`.
pub const BASE_ORIENTATION: f64 = -PI / 2.0;

/// One link: a uniform rod.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass `m` (kg), `> 0`.
    pub mass: f64,
    /// Length `L` (m), `> 0`.
    pub length: f64,
}

impl Link {
    /// Moment of inertia about the centre of mass, `I = m L² / 12` (kg·m²).
    pub fn inertia(&self) -> f64 {
        self.mass * self.length * self.length / 12.0
    }
}

/// Where link 1 is pinned to the ground at the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BaseAnchor {
    /// Link 1's proximal tip (the limb of docs/model.md §4).
    #[default]
    ProximalTip,
    /// Link 1's centre of mass: the isolated segment of docs/model.md §3, which turns
    /// about its centre with `I = m L²/12`.
    Centre,
}

/// A chain of `n ≥ 1` links, joint `i` between link `i−1` (the ground for
/// `i = 1`) and link `i`, each joint with its muscle pair.
///
/// Built with [`LimbModel::builder`]; every field has a documented default.
#[derive(Debug, Clone)]
pub struct LimbModel {
    links: Vec<Link>,
    joints: Vec<AntagonistPair>,
    gravity: [f64; 2],
    kf: f64,
    ktau: f64,
    ks: f64,
    kd: f64,
    base: BaseAnchor,
}

impl LimbModel {
    /// A builder with the defaults of docs/model.md §4: gravity `(0, −9.81)`, no damping,
    /// joint-springs `ks = kd = 1`, pinned at the proximal tip.
    pub fn builder() -> LimbModelBuilder {
        LimbModelBuilder::default()
    }

    /// Number of links (= number of joints).
    pub fn n(&self) -> usize {
        self.links.len()
    }
    /// The links, proximal first.
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    /// The muscle pair of each joint, proximal first.
    pub fn joints(&self) -> &[AntagonistPair] {
        &self.joints
    }
    /// Gravitational acceleration `g` (m/s²).
    pub fn gravity(&self) -> [f64; 2] {
        self.gravity
    }
    /// Translational damping `kf` (N·s/m): force `−kf v` on every link.
    pub fn kf(&self) -> f64 {
        self.kf
    }
    /// Angular damping `kτ` (N·m·s/rad): torque `−kτ ω` on every link.
    pub fn ktau(&self) -> f64 {
        self.ktau
    }
    /// Joint-spring stiffness `ks` (1/s², docs/model.md §4a); 0 for the plain
    /// Newton–Euler method.
    pub fn ks(&self) -> f64 {
        self.ks
    }
    /// Joint-spring damping `kd` (1/s, docs/model.md §4a).
    pub fn kd(&self) -> f64 {
        self.kd
    }
    /// Where link 1 is pinned.
    pub fn base(&self) -> BaseAnchor {
        self.base
    }

    /// A copy with other joint-spring constants (to compare the paper's
    /// Appendix A and B methods on one limb).
    pub fn with_joint_springs(&self, ks: f64, kd: f64) -> Result<Self, BackendError> {
        LimbModelBuilder {
            model: Self {
                ks,
                kd,
                ..self.clone()
            },
        }
        .build()
    }

    /// Offset `b` (m) of the base pivot from link 1's centre, along the link
    /// (`−L₁/2` at the proximal tip, 0 at the centre).
    pub fn base_offset(&self) -> f64 {
        match self.base {
            BaseAnchor::ProximalTip => -0.5 * self.links[0].length,
            BaseAnchor::Centre => 0.0,
        }
    }

    /// Total number of muscle state variables, and each muscle's offset into
    /// that block, as `[flexor, extensor]` per joint.
    pub fn muscle_state_layout(&self) -> (usize, Vec<[usize; 2]>) {
        let mut off = 0;
        let layout = self
            .joints
            .iter()
            .map(|p| {
                let a = off;
                off += p.flexor().state_dim();
                let b = off;
                off += p.extensor().state_dim();
                [a, b]
            })
            .collect();
        (off, layout)
    }

    /// Absolute orientations `ψ_i = ψ_{i−1} + θ_i − π` (rad), `ψ₀ = −π/2`.
    pub fn orientations(&self, theta: &[f64], psi: &mut [f64]) {
        let mut prev = BASE_ORIENTATION;
        for (p, &t) in psi.iter_mut().zip(theta) {
            prev += t - PI;
            *p = prev;
        }
    }

    /// Index of the first joint whose angle is outside its muscles' range.
    pub fn first_joint_out_of_range(&self, theta: &[f64]) -> Option<usize> {
        self.joints
            .iter()
            .zip(theta)
            .position(|(p, &t)| !p.admits(t))
    }
}

/// Wraps an angle into `[0, 2π)`: the joint-angle convention of docs/model.md §4.
#[inline]
pub fn wrap_joint_angle(theta: f64) -> f64 {
    theta.rem_euclid(2.0 * PI)
}

/// Builder for [`LimbModel`]: the model under construction, validated by
/// [`build`](Self::build).
#[derive(Debug, Clone)]
pub struct LimbModelBuilder {
    model: LimbModel,
}

impl Default for LimbModelBuilder {
    fn default() -> Self {
        Self {
            model: LimbModel {
                links: Vec::new(),
                joints: Vec::new(),
                gravity: [0.0, -9.81],
                kf: 0.0,
                ktau: 0.0,
                ks: 1.0,
                kd: 1.0,
                base: BaseAnchor::ProximalTip,
            },
        }
    }
}

impl LimbModelBuilder {
    /// Appends link `i` and the muscle pair of joint `i` (its proximal joint).
    pub fn link(mut self, link: Link, joint: AntagonistPair) -> Self {
        self.model.links.push(link);
        self.model.joints.push(joint);
        self
    }
    /// Gravitational acceleration (m/s²), default `(0, −9.81)`.
    pub fn gravity(mut self, g: [f64; 2]) -> Self {
        self.model.gravity = g;
        self
    }
    /// Translational `kf` and angular `kτ` damping, default 0.
    pub fn damping(mut self, kf: f64, ktau: f64) -> Self {
        self.model.kf = kf;
        self.model.ktau = ktau;
        self
    }
    /// Joint-spring constants `ks`, `kd`, default 1, 1.
    pub fn joint_springs(mut self, ks: f64, kd: f64) -> Self {
        self.model.ks = ks;
        self.model.kd = kd;
        self
    }
    /// Where link 1 is pinned, default its proximal tip.
    pub fn base(mut self, base: BaseAnchor) -> Self {
        self.model.base = base;
        self
    }

    /// Validates and builds.
    pub fn build(self) -> Result<LimbModel, BackendError> {
        let m = self.model;
        let bad = |field: &str, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field: field.to_string(),
                value,
                allowed,
            })
        };
        if m.links.is_empty() {
            return bad("links (their count)", 0.0, ">= 1");
        }
        for (i, l) in m.links.iter().enumerate() {
            if !(l.mass.is_finite() && l.mass > 0.0) {
                return bad(&format!("links[{i}].mass"), l.mass, "> 0 and finite");
            }
            if !(l.length.is_finite() && l.length > 0.0) {
                return bad(&format!("links[{i}].length"), l.length, "> 0 and finite");
            }
        }
        for (k, &g) in m.gravity.iter().enumerate() {
            if !g.is_finite() {
                return bad(&format!("gravity[{k}]"), g, "finite");
            }
        }
        for (name, v) in [("kf", m.kf), ("ktau", m.ktau), ("ks", m.ks), ("kd", m.kd)] {
            if !(0.0..=1e12).contains(&v) {
                return bad(name, v, "in [0, 1e12]");
            }
        }
        Ok(m)
    }
}
