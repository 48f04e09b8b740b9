//! The limb model of docs/model.md §4: a chain of links pinned at the origin,
//! driven by muscles, each on its path over the joints (docs/model.md §9):
//! an antagonist pair at a joint, or muscles that cross several.

use crate::BackendError;
use crate::path::{MusclePath, PathKind, Side};
use std::f64::consts::PI;
use std::sync::Arc;
use trilimb_muscles::{AntagonistPair, Muscle};

/// Orientation of the base, `ψ₀ = −π/2`: a hanging straight limb has every
/// joint angle at `π`.
pub const BASE_ORIENTATION: f64 = -PI / 2.0;

/// One link: a rigid segment from its proximal tip to its distal tip, with
/// its centre of mass on the line between them (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass `m` (kg), `> 0`.
    pub mass: f64,
    /// Length `L` (m) from the proximal to the distal tip, `> 0`.
    pub length: f64,
    /// Distance `c` (m) of the centre of mass from the proximal tip, along
    /// the link, in `[0, L]`; `L/2` for a uniform rod.
    pub com: f64,
    /// Moment of inertia `I` about the centre of mass (kg·m²), `> 0`;
    /// `m L²/12` for a uniform rod.
    pub inertia: f64,
}

impl Link {
    /// A uniform rod: centre of mass at `L/2`, `I = m L²/12` (docs/model.md §4).
    pub fn rod(mass: f64, length: f64) -> Self {
        Self {
            mass,
            length,
            com: 0.5 * length,
            inertia: mass * length * length / 12.0,
        }
    }

    /// Distance (m) from the centre of mass to the distal tip, `L − c`.
    pub fn distal(&self) -> f64 {
        self.length - self.com
    }
}

/// Where link 1 is pinned to the ground at the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BaseAnchor {
    /// Link 1's proximal tip (the limb of docs/model.md §4).
    #[default]
    ProximalTip,
    /// Link 1's centre of mass: the isolated segment of docs/model.md §3, which turns
    /// about its centre with `I = m L²/12` (its [`Link::inertia`]).
    Centre,
}

/// One muscle of a limb: its model, in its own coordinate, and its path
/// over the joints.
#[derive(Debug, Clone)]
pub struct LimbMuscle {
    /// Its name, unique in the limb (`A1`, `B1`, … for the pair of joint 1).
    pub name: String,
    /// The muscle model.
    pub muscle: Arc<dyn Muscle>,
    /// Its path: its own coordinate and its moment arms.
    pub path: MusclePath,
}

/// One muscle at rest at a posture ([`LimbModel::muscles_at`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleAt {
    /// Its own coordinate `x` (its model's unit: rad for a pair member, m for
    /// a muscle in metres).
    pub coordinate: f64,
    /// Its tension at rest, `F` (N), internal states in equilibrium.
    pub force: f64,
    /// Its stiffness along its length at rest, `∂F/∂ℓ = (∂F/∂x) / s` (N/m).
    pub stiffness: f64,
    /// Its moment arm at every joint, `r_j = ∂ℓ/∂θ_j` (m; 0 where it does
    /// not cross): the row of the moment-arm matrix `R(θ)`.
    pub moment_arms: Vec<f64>,
    /// `∂r_j/∂θ_k` (m/rad, `n × n`), the source of the geometric stiffness.
    pub arm_partials: Vec<Vec<f64>>,
}

/// An antagonist pair at one joint found among a limb's muscles: a flexor
/// and an extensor with `joint` paths of one moment arm, evaluated as
/// [`AntagonistPair`] (docs/model.md §2).
#[derive(Debug, Clone)]
pub struct JointPair {
    /// The pair.
    pub pair: AntagonistPair,
    /// The flexor's and the extensor's index in [`LimbModel::muscles`].
    pub muscles: [usize; 2],
}

/// A chain of `n ≥ 1` links, joint `i` between link `i−1` (the ground for
/// `i = 1`) and link `i`, driven by muscles ([`LimbMuscle`]).
///
/// The muscles are in one order, which every activation vector follows
/// (one activation per muscle). A joint whose muscles include a flexor and
/// an extensor on `joint` paths has that pair ([`LimbModel::pair`]); the
/// paper's limbs have one at every joint, and their muscles in the order
/// `A1, B1, A2, B2, …`. Every other muscle spans its joints
/// ([`LimbModel::spanning`]).
///
/// Built with [`LimbModel::builder`]; every field has a documented default.
#[derive(Debug, Clone)]
pub struct LimbModel {
    links: Vec<Link>,
    muscles: Vec<LimbMuscle>,
    pairs: Vec<Option<JointPair>>,
    spanning: Vec<usize>,
    limits: Vec<(f64, f64)>,
    ranges: Vec<(f64, f64)>,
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
    /// The muscles, in the order of every activation vector.
    pub fn muscles(&self) -> &[LimbMuscle] {
        &self.muscles
    }
    /// Number of muscles: the length of an activation vector.
    pub fn n_muscles(&self) -> usize {
        self.muscles.len()
    }
    /// The antagonist pair at joint `j` (0-based), if its muscles include
    /// one.
    pub fn pair(&self, j: usize) -> Option<&AntagonistPair> {
        self.pairs.get(j)?.as_ref().map(|p| &p.pair)
    }
    /// Each joint's antagonist pair, if it has one, with its muscles'
    /// indices.
    pub fn joint_pairs(&self) -> &[Option<JointPair>] {
        &self.pairs
    }
    /// The indices of the muscles that are not in a joint's pair: they act
    /// through their path on every joint they cross.
    pub fn spanning(&self) -> &[usize] {
        &self.spanning
    }
    /// Whether every joint has its pair, no muscle spans, and the muscles
    /// are in the paper's order `A1, B1, A2, B2, …` (so that an activation
    /// vector reads as `[aA, aB]` per joint, as records print it).
    pub fn is_pairs_only(&self) -> bool {
        self.spanning.is_empty()
            && self
                .pairs
                .iter()
                .enumerate()
                .all(|(j, p)| p.as_ref().is_some_and(|p| p.muscles == [2 * j, 2 * j + 1]))
    }
    /// The path kinds the muscles use.
    pub fn path_kinds(&self) -> Vec<PathKind> {
        let mut kinds: Vec<PathKind> = Vec::new();
        for m in &self.muscles {
            if !kinds.contains(&m.path.kind()) {
                kinds.push(m.path.kind());
            }
        }
        kinds
    }
    /// The open range `(lo, hi)` (rad) of joint `j`'s angle: its stated
    /// limits ([`LimbModelBuilder::limits`], `(0, 2π)` unless stated)
    /// narrowed by every muscle that crosses only this joint and whose
    /// length range bounds it (a pair's shared range, docs/model.md §2).
    pub fn joint_range(&self, j: usize) -> (f64, f64) {
        self.ranges[j]
    }
    /// Every joint's [`joint_range`](Self::joint_range), proximal first.
    pub fn joint_ranges(&self) -> &[(f64, f64)] {
        &self.ranges
    }
    /// How messages name muscle `m`'s activation: for a limb of pairs
    /// `aA[j]` or `aB[j]` (the flexor or extensor of joint `j`, counting from
    /// 0, as scenario files index their arrays); otherwise the muscle's name.
    pub fn activation_name(&self, m: usize) -> String {
        if self.is_pairs_only() {
            let side = if m.is_multiple_of(2) { "aA" } else { "aB" };
            format!("{side}[{}]", m / 2)
        } else {
            format!("of muscle `{}`", self.muscles[m].name)
        }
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

    /// Offset `b` (m) of the base pivot from link 1's centre of mass, along
    /// the link (`−c₁` at the proximal tip, `−L₁/2` for a uniform rod; 0 at
    /// the centre).
    pub fn base_offset(&self) -> f64 {
        match self.base {
            BaseAnchor::ProximalTip => -self.links[0].com,
            BaseAnchor::Centre => 0.0,
        }
    }

    /// Total number of muscle state variables, and each muscle's offset into
    /// that block, in the muscles' order.
    pub fn muscle_state_layout(&self) -> (usize, Vec<usize>) {
        let mut off = 0;
        let layout = self
            .muscles
            .iter()
            .map(|m| {
                let a = off;
                off += m.muscle.state_dim();
                a
            })
            .collect();
        (off, layout)
    }

    /// Whether every muscle's internal state fits the SIMD lanes' per-muscle
    /// buffer ([`trilimb_muscles::lanes::MAX_LANE_STATE`] values). A model
    /// with a larger muscle runs on the scalar path, with the same results.
    pub fn fits_lanes(&self) -> bool {
        self.muscles
            .iter()
            .all(|m| m.muscle.state_dim() <= trilimb_muscles::lanes::MAX_LANE_STATE)
    }

    /// Every muscle at rest at joint angles `theta` under activations `act`
    /// (one per muscle): its own coordinate, tension, stiffness and moment
    /// arms, exact through its path (docs/model.md §9).
    pub fn muscles_at(&self, theta: &[f64], act: &[f64]) -> Vec<MuscleAt> {
        let n = self.n();
        self.muscles
            .iter()
            .zip(act)
            .map(|(m, &a)| {
                let p = m.path.evaluate(self, theta);
                let s = m.path.scale();
                let f = m.muscle.static_force(p.x, a);
                let mut arms = vec![0.0; n];
                let mut arm_partials = vec![vec![0.0; n]; n];
                for (i, &j) in m.path.crossed().iter().enumerate() {
                    arms[j] = s * p.gradient[i];
                    for (l, &k) in m.path.crossed().iter().enumerate() {
                        arm_partials[j][k] = s * p.hessian[i][l];
                    }
                }
                MuscleAt {
                    coordinate: p.x,
                    force: f.force,
                    stiffness: f.d_length / s,
                    moment_arms: arms,
                    arm_partials,
                }
            })
            .collect()
    }

    /// Absolute orientations `ψ_i = ψ_{i−1} + θ_i − π` (rad), `ψ₀ = −π/2`.
    pub fn orientations(&self, theta: &[f64], psi: &mut [f64]) {
        let mut prev = BASE_ORIENTATION;
        for (p, &t) in psi.iter_mut().zip(theta) {
            prev += t - PI;
            *p = prev;
        }
    }

    /// Index of the first joint whose angle is outside its range
    /// ([`joint_range`](Self::joint_range)), or, all inside, the first joint
    /// crossed by the first spanning muscle whose own coordinate is outside
    /// its length range.
    pub fn first_joint_out_of_range(&self, theta: &[f64]) -> Option<usize> {
        if let Some(j) = self
            .ranges
            .iter()
            .zip(theta)
            .position(|(&(lo, hi), &t)| !(t > lo && t < hi))
        {
            return Some(j);
        }
        self.spanning_out_of_range(theta)
    }

    /// The first joint crossed by the first spanning muscle whose own
    /// coordinate at `theta` is outside its length range (`None` when every
    /// one is inside, or there is none).
    pub fn spanning_out_of_range(&self, theta: &[f64]) -> Option<usize> {
        if self.spanning.is_empty() {
            return None;
        }
        self.spanning.iter().find_map(|&k| {
            let m = &self.muscles[k];
            let (lo, hi) = m.muscle.length_range();
            let x = m.path.coordinate(self, theta);
            (!(x > lo && x < hi)).then(|| m.path.crossed()[0])
        })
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
                muscles: Vec::new(),
                pairs: Vec::new(),
                spanning: Vec::new(),
                limits: Vec::new(),
                ranges: Vec::new(),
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
    /// Appends link `i` and the muscle pair of joint `i` (its proximal
    /// joint): its flexor `A{i}` and extensor `B{i}` (counting from 1) on
    /// `joint` paths of the pair's moment arm.
    pub fn link(mut self, link: Link, joint: AntagonistPair) -> Self {
        let j = self.model.links.len();
        self.model.links.push(link);
        let r = joint.moment_arm();
        for (side, name, muscle) in [
            (Side::Flexor, "A", joint.flexor_arc()),
            (Side::Extensor, "B", joint.extensor_arc()),
        ] {
            self.model.muscles.push(LimbMuscle {
                name: format!("{name}{}", j + 1),
                muscle,
                // A pair's arm is positive and finite (AntagonistPair::new).
                path: MusclePath::joint(j, side, r).expect("a pair's moment arm is valid"),
            });
        }
        self
    }
    /// Appends link `i` with no muscles of its own: a segment that
    /// [`muscle`](Self::muscle)s act on.
    pub fn segment(mut self, link: Link) -> Self {
        self.model.links.push(link);
        self
    }
    /// Appends a muscle; its index is the number of muscles before it.
    pub fn muscle(mut self, muscle: LimbMuscle) -> Self {
        self.model.muscles.push(muscle);
        self
    }
    /// Each joint's limits `(lo, hi)` (rad, in `[0, 2π]`); by default
    /// `(0, 2π)`, narrowed by the muscles (docs/model.md §9).
    pub fn limits(mut self, limits: Vec<(f64, f64)>) -> Self {
        self.model.limits = limits;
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
            if !(l.com.is_finite() && (0.0..=l.length).contains(&l.com)) {
                return bad(
                    &format!("links[{i}].com"),
                    l.com,
                    "in [0, the link's length]",
                );
            }
            if !(l.inertia.is_finite() && l.inertia > 0.0) {
                return bad(&format!("links[{i}].inertia"), l.inertia, "> 0 and finite");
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
        let mut m = m;
        m.arrange_muscles()?;
        Ok(m)
    }
}

impl LimbModel {
    /// Checks the muscles against the links, finds each joint's pair, the
    /// spanning muscles and the joints' ranges.
    fn arrange_muscles(&mut self) -> Result<(), BackendError> {
        let n = self.links.len();
        if self.muscles.is_empty() {
            return Err(BackendError::Invalid {
                what: "the limb",
                rule: "it needs at least one muscle",
            });
        }
        for (k, m) in self.muscles.iter().enumerate() {
            m.path.check_bodies(n)?;
            if self.muscles[..k].iter().any(|o| o.name == m.name) {
                return Err(BackendError::Duplicate {
                    what: "muscle name",
                    name: m.name.clone(),
                });
            }
        }
        if self.limits.is_empty() {
            self.limits = vec![(0.0, 2.0 * PI); n];
        }
        if self.limits.len() != n {
            return Err(BackendError::SizeMismatch {
                what: "the joint limits".into(),
                got: self.limits.len(),
                expected: n,
                rule: "one (lo, hi) per joint",
            });
        }
        for (j, &(lo, hi)) in self.limits.iter().enumerate() {
            if !((0.0..2.0 * PI).contains(&lo) && hi > lo && hi <= 2.0 * PI) {
                return Err(BackendError::InvalidParameter {
                    field: format!("limits[{j}]"),
                    value: if (0.0..2.0 * PI).contains(&lo) {
                        hi
                    } else {
                        lo
                    },
                    allowed: "0 <= lo < hi <= 2π (rad)",
                });
            }
        }
        // A joint's pair: its first flexor and first extensor on `joint`
        // paths of one moment arm.
        let mut pairs: Vec<Option<JointPair>> = vec![None; n];
        let mut paired = vec![false; self.muscles.len()];
        for (j, slot) in pairs.iter_mut().enumerate() {
            let side_of = |k: usize| -> Option<Side> {
                let p = &self.muscles[k].path;
                (p.crossed() == [j]).then(|| p.side())?
            };
            let flexor = (0..self.muscles.len()).find(|&k| side_of(k) == Some(Side::Flexor));
            let extensor = (0..self.muscles.len()).find(|&k| side_of(k) == Some(Side::Extensor));
            if let (Some(a), Some(b)) = (flexor, extensor)
                && self.muscles[a].path.scale() == self.muscles[b].path.scale()
            {
                let pair = AntagonistPair::new(
                    self.muscles[a].muscle.clone(),
                    self.muscles[b].muscle.clone(),
                    self.muscles[a].path.scale(),
                )
                .map_err(|e| BackendError::Muscle {
                    what: format!("the pair of joint {}", j + 1),
                    problem: e,
                })?;
                paired[a] = true;
                paired[b] = true;
                *slot = Some(JointPair {
                    pair,
                    muscles: [a, b],
                });
            }
        }
        self.spanning = (0..self.muscles.len()).filter(|&k| !paired[k]).collect();
        // The spanning code integrates no muscle state (docs/model.md §9).
        if let Some(&k) = self
            .spanning
            .iter()
            .find(|&&k| self.muscles[k].muscle.state_dim() > 0)
        {
            return Err(BackendError::Muscle {
                what: format!("muscle `{}`", self.muscles[k].name),
                problem: trilimb_muscles::MuscleError::InvalidParameter {
                    name: "internal state",
                    value: self.muscles[k].muscle.state_dim() as f64,
                    allowed: "0 outside a joint's pair: a muscle that spans joints has no tendon or activation dynamics yet",
                },
            });
        }
        // Each joint's range: its limits, narrowed by a pair and by every
        // other muscle linear in this joint alone.
        let mut ranges = self.limits.clone();
        for (j, r) in ranges.iter_mut().enumerate() {
            if let Some(p) = &pairs[j] {
                let (lo, hi) = p.pair.joint_range();
                *r = (r.0.max(lo), r.1.min(hi));
            }
        }
        for &k in &self.spanning {
            let m = &self.muscles[k];
            if let Some((offset, &[(j, c)])) = m.path.linear() {
                let (lo, hi) = m.muscle.length_range();
                let (a, b) = ((lo - offset) / c, (hi - offset) / c);
                let r = &mut ranges[j];
                *r = (r.0.max(a.min(b)), r.1.min(a.max(b)));
            }
        }
        for (j, &(lo, hi)) in ranges.iter().enumerate() {
            if lo >= hi || lo.is_nan() || hi.is_nan() {
                return Err(BackendError::InvalidParameter {
                    field: format!("the range of joint {}", j + 1),
                    value: hi - lo,
                    allowed: "non-empty: the joint's limits and its muscles' length ranges must overlap",
                });
            }
        }
        self.pairs = pairs;
        self.ranges = ranges;
        Ok(())
    }
}
