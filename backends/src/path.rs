//! A muscle's path over the joints (docs/model.md §9): how the joint angles
//! set the muscle's own length coordinate, and its moment arms.
//!
//! A path maps the joint angles `θ` to the muscle's own coordinate
//! `x(θ)`, in which its model works ([`trilimb_muscles::Muscle`]), and has a
//! length scale `s`: the muscle's physical length changes by `s dx`. Its
//! moment arm at joint `j` is `r_j = s ∂x/∂θ_j` (m), the partial of its
//! length, and a tension `F` opens joint `j` by the torque
//! `τ_j = −r_j F` (virtual work: a muscle that lengthens as the joint opens
//! resists the opening). The muscle lengthens at `v = Σ_j ∂x/∂θ_j ω_j`.
//!
//! Three kinds ([`PathKind`]):
//! * [`MusclePath::joint`]: one member of today's antagonist pair at a
//!   joint, `x = θ_j` (flexor) or `x = 2π − θ_j` (extensor), in radians,
//!   with `s = r` (docs/model.md §2);
//! * [`MusclePath::arms`]: constant moment arms `d_j` (m) at a set of
//!   joints, `x = x_ref + Σ_j (d_j / s) (θ_j − θ_ref,j)`: with `s = 1` the
//!   muscle's length in metres, as a muscle in SI lengths takes it;
//! * [`MusclePath::points`]: a straight line between an origin and an
//!   insertion, each on the ground or on a link, `x = |p_I − p_O| / s`
//!   (`s = 1`: metres); its moment arms change with posture.
//!
//! A `joint` path is the `arms` path with one arm `±r`, `s = r`, `θ_ref = 0`
//! and `x_ref = 0` (flexor) or `2π` (extensor), and the limb treats either
//! as a member of its joint's pair ([`MusclePath::side`]).
//!
//! Attachment points are given in their body's frame ([`Attachment`]).
//! The first two kinds are linear in `θ`; for the third the second partials
//! `∂²x/∂θ_j∂θ_k` (the geometric stiffness's source) are exact, from the
//! chain's rotation about each joint.

use crate::model::BASE_ORIENTATION;
use crate::{BackendError, LimbModel};
use std::f64::consts::PI;
use trilimb_muscles::Real;

/// The body a point is fixed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// The ground: its frame has its origin at the base pivot and its
    /// x-axis along `ψ₀ = −π/2` (down), where link 1 points when `θ₁ = π`.
    Ground,
    /// Link `i` (0-based, proximal first): its frame has its origin at the
    /// link's proximal tip and its x-axis along the link, towards the
    /// distal tip.
    Link(usize),
}

impl Body {
    /// 0 for the ground, `i + 1` for link `i`: the number of joints between
    /// the ground and the body.
    fn depth(self) -> usize {
        match self {
            Body::Ground => 0,
            Body::Link(i) => i + 1,
        }
    }
}

/// A point fixed to a body, in that body's frame ([`Body`]): `point[0]`
/// along the frame's x-axis, `point[1]` a quarter turn counter-clockwise
/// from it (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// The body.
    pub body: Body,
    /// The point in the body's frame (m).
    pub point: [f64; 2],
}

/// Which kind of path a muscle has: what an engine declares it takes
/// ([`crate::Capabilities::paths`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    /// A member of an antagonist pair at one joint.
    Joint,
    /// Constant moment arms at a set of joints.
    Arms,
    /// A straight line between two attachment points.
    Points,
}

impl PathKind {
    /// Every kind.
    pub const ALL: [PathKind; 3] = [PathKind::Joint, PathKind::Arms, PathKind::Points];

    /// The name scenario files use (`joint`, `arms`, `points`).
    pub fn name(self) -> &'static str {
        match self {
            PathKind::Joint => "joint",
            PathKind::Arms => "arms",
            PathKind::Points => "points",
        }
    }
}

impl std::fmt::Display for PathKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which member of a pair at a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The flexor A: `x = θ`, closing the joint.
    Flexor,
    /// The extensor B: `x = 2π − θ`, opening it.
    Extensor,
}

#[derive(Debug, Clone, PartialEq)]
enum Geometry {
    /// `x = offset + Σ c_j θ_j`.
    Linear {
        offset: f64,
        coefficients: Vec<(usize, f64)>,
    },
    /// `x = |p_I(θ) − p_O(θ)|`.
    Points {
        origin: Attachment,
        insertion: Attachment,
    },
}

/// A muscle's path: its own coordinate `x(θ)`, its length scale `s` and the
/// joints it crosses (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MusclePath {
    kind: PathKind,
    geometry: Geometry,
    scale: f64,
    crossed: Vec<usize>,
}

/// `x`, its gradient and its Hessian over the joints a path crosses, at one
/// posture: `gradient[a] = ∂x/∂θ_{crossed[a]}`, `hessian[a][b]` likewise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// The muscle's own coordinate `x`.
    pub x: f64,
    /// `∂x/∂θ_j` over the crossed joints, in their order ([`MusclePath::crossed`]).
    pub gradient: [f64; MAX_CROSSED],
    /// `∂²x/∂θ_j∂θ_k` over the crossed joints.
    pub hessian: [[f64; MAX_CROSSED]; MAX_CROSSED],
}

/// The most joints one path may cross.
pub const MAX_CROSSED: usize = 8;

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl MusclePath {
    /// A member of the antagonist pair at `joint` (0-based) with moment arm
    /// `r > 0` (m): `x = θ_j` for the flexor, `2π − θ_j` for the extensor
    /// (docs/model.md §2).
    pub fn joint(joint: usize, side: Side, moment_arm: f64) -> Result<Self, BackendError> {
        if !(moment_arm.is_finite() && moment_arm > 0.0) {
            return Err(BackendError::InvalidParameter {
                field: "moment_arm".into(),
                value: moment_arm,
                allowed: "> 0 and finite",
            });
        }
        let (offset, c) = match side {
            Side::Flexor => (0.0, 1.0),
            Side::Extensor => (2.0 * PI, -1.0),
        };
        Ok(Self {
            kind: PathKind::Joint,
            geometry: Geometry::Linear {
                offset,
                coefficients: vec![(joint, c)],
            },
            scale: moment_arm,
            crossed: vec![joint],
        })
    }

    /// Constant moment arms `arms = [(joint, d_j)]` (m, 0-based joints),
    /// the length scale `scale` (m per unit of own coordinate, 1 for a muscle
    /// in metres) and the own coordinate `at` at the joint angles `reference`
    /// (rad, one per joint of the limb):
    /// `x = at + Σ (d_j / scale) (θ_j − reference_j)`. Zero arms are dropped;
    /// at least one must remain.
    pub fn arms(
        arms: &[(usize, f64)],
        scale: f64,
        at: f64,
        reference: &[f64],
    ) -> Result<Self, BackendError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(BackendError::InvalidParameter {
                field: "scale".into(),
                value: scale,
                allowed: "> 0 and finite (m per unit of the muscle's coordinate)",
            });
        }
        let mut coefficients: Vec<(usize, f64)> = Vec::new();
        for &(j, d) in arms {
            if !d.is_finite() {
                return Err(BackendError::InvalidParameter {
                    field: format!("arms[{j}]"),
                    value: d,
                    allowed: "finite (m)",
                });
            }
            if j >= reference.len() {
                return Err(BackendError::NoSuch {
                    what: "joint",
                    index: j,
                    count: reference.len(),
                });
            }
            if coefficients.iter().any(|&(k, _)| k == j) {
                return Err(BackendError::Invalid {
                    what: "a muscle's moment arms",
                    rule: "each joint at most once",
                });
            }
            if d != 0.0 {
                coefficients.push((j, d / scale));
            }
        }
        coefficients.sort_by_key(|&(j, _)| j);
        Self::linear_checked(coefficients, scale, at, reference)
    }

    fn linear_checked(
        coefficients: Vec<(usize, f64)>,
        scale: f64,
        at: f64,
        reference: &[f64],
    ) -> Result<Self, BackendError> {
        if coefficients.is_empty() {
            return Err(BackendError::Invalid {
                what: "a muscle's path",
                rule: "it must cross at least one joint (a nonzero moment arm)",
            });
        }
        if coefficients.len() > MAX_CROSSED {
            return Err(BackendError::TooLarge {
                what: "the joints one muscle crosses".into(),
                count: coefficients.len() as f64,
                limit: MAX_CROSSED as f64,
                hint: "split the muscle",
            });
        }
        if let Some(&r) = reference.iter().find(|r| !r.is_finite()) {
            return Err(BackendError::InvalidParameter {
                field: "reference".into(),
                value: r,
                allowed: "finite (rad)",
            });
        }
        if !at.is_finite() {
            return Err(BackendError::InvalidParameter {
                field: "length".into(),
                value: at,
                allowed: "finite",
            });
        }
        let offset = coefficients
            .iter()
            .fold(at, |acc, &(j, c)| acc - c * reference[j]);
        Ok(Self {
            kind: PathKind::Arms,
            crossed: coefficients.iter().map(|&(j, _)| j).collect(),
            geometry: Geometry::Linear {
                offset,
                coefficients,
            },
            scale,
        })
    }

    /// A straight line from `origin` to `insertion`, in units of `scale` (m
    /// per unit of own coordinate, 1 for a muscle in metres); it crosses
    /// every joint between their bodies, and must cross at least one.
    pub fn points(
        origin: Attachment,
        insertion: Attachment,
        scale: f64,
    ) -> Result<Self, BackendError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(BackendError::InvalidParameter {
                field: "scale".into(),
                value: scale,
                allowed: "> 0 and finite (m per unit of the muscle's coordinate)",
            });
        }
        for (what, a) in [("origin", origin), ("insertion", insertion)] {
            if !(a.point[0].is_finite() && a.point[1].is_finite()) {
                return Err(BackendError::InvalidParameter {
                    field: format!("{what}.point"),
                    value: if a.point[0].is_finite() {
                        a.point[1]
                    } else {
                        a.point[0]
                    },
                    allowed: "finite (m)",
                });
            }
        }
        let (lo, hi) = {
            let (a, b) = (origin.body.depth(), insertion.body.depth());
            (a.min(b), a.max(b))
        };
        if lo == hi {
            return Err(BackendError::Invalid {
                what: "a muscle's attachment points",
                rule: "the origin and the insertion are on the same body, so the muscle crosses no joint",
            });
        }
        if hi - lo > MAX_CROSSED {
            return Err(BackendError::TooLarge {
                what: "the joints one muscle crosses".into(),
                count: (hi - lo) as f64,
                limit: MAX_CROSSED as f64,
                hint: "split the muscle",
            });
        }
        Ok(Self {
            kind: PathKind::Points,
            geometry: Geometry::Points { origin, insertion },
            scale,
            // Joint j (0-based) sits between depth j and depth j + 1.
            crossed: (lo..hi).collect(),
        })
    }

    /// The path's kind.
    pub fn kind(&self) -> PathKind {
        self.kind
    }

    /// Which member of its joint's pair the path makes a muscle: the
    /// flexor for `x = θ_j`, the extensor for `x = 2π − θ_j` (a `joint`
    /// path, or an `arms` path equal to one); `None` otherwise.
    pub fn side(&self) -> Option<Side> {
        match &self.geometry {
            Geometry::Linear {
                offset,
                coefficients,
            } => match (coefficients.as_slice(), *offset) {
                ([(_, c)], o) if *c == 1.0 && o == 0.0 => Some(Side::Flexor),
                ([(_, c)], o) if *c == -1.0 && o == 2.0 * PI => Some(Side::Extensor),
                _ => None,
            },
            Geometry::Points { .. } => None,
        }
    }

    /// The joints it crosses (0-based, increasing).
    pub fn crossed(&self) -> &[usize] {
        &self.crossed
    }

    /// The length scale `s` (m per unit of `x`): `r` for a pair member, 1
    /// for the paths in metres.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The attachment points, for a [`PathKind::Points`] path.
    pub fn attachments(&self) -> Option<(Attachment, Attachment)> {
        match self.geometry {
            Geometry::Points { origin, insertion } => Some((origin, insertion)),
            Geometry::Linear { .. } => None,
        }
    }

    /// The constant coefficients `(joint, ∂x/∂θ_j)` and the offset of a
    /// path linear in `θ` (`joint` and `arms`): `x = offset + Σ c_j θ_j`.
    pub fn linear(&self) -> Option<(f64, &[(usize, f64)])> {
        match &self.geometry {
            Geometry::Linear {
                offset,
                coefficients,
            } => Some((*offset, coefficients)),
            Geometry::Points { .. } => None,
        }
    }

    /// Whether every attachment lies on the ground or on one of the
    /// model's `links` links.
    pub(crate) fn check_bodies(&self, links: usize) -> Result<(), BackendError> {
        if let Some((o, i)) = self.attachments() {
            for a in [o, i] {
                if let Body::Link(k) = a.body
                    && k >= links
                {
                    return Err(BackendError::NoSuch {
                        what: "link",
                        index: k,
                        count: links,
                    });
                }
            }
        }
        if let Some(&last) = self.crossed.last()
            && last >= links
        {
            return Err(BackendError::NoSuch {
                what: "joint",
                index: last,
                count: links,
            });
        }
        Ok(())
    }

    /// `x`, `∂x/∂θ` and `∂²x/∂θ²` over the crossed joints of `model`'s limb
    /// at joint angles `theta`.
    pub fn evaluate(&self, model: &LimbModel, theta: &[f64]) -> PathPoint {
        let mut out = PathPoint {
            x: 0.0,
            gradient: [0.0; MAX_CROSSED],
            hessian: [[0.0; MAX_CROSSED]; MAX_CROSSED],
        };
        match &self.geometry {
            Geometry::Linear {
                offset,
                coefficients,
            } => {
                let mut x = *offset;
                for (a, &(j, c)) in coefficients.iter().enumerate() {
                    x += c * theta[j];
                    out.gradient[a] = c;
                }
                out.x = x;
            }
            Geometry::Points { origin, insertion } => {
                let (po, pi, joints) = self.place_of(model, origin, insertion, theta);
                // d = p_I − p_O; every crossed joint turns the distal body's
                // point about itself and leaves the proximal one.
                let (distal, dp) = if insertion.body.depth() > origin.body.depth() {
                    (pi, 1.0)
                } else {
                    (po, -1.0)
                };
                let d = sub(pi, po);
                let len = dot(d, d).sqrt();
                out.x = len / self.scale;
                // ∂d/∂θ_j = dp · perp(p_distal − J_j);
                // ∂²d/∂θ_j∂θ_k = −dp · (p_distal − J_max(j,k)).
                let m = self.crossed.len();
                let mut dd = [[0.0; 2]; MAX_CROSSED];
                // ∂ℓ/∂θ_a, then x's partials are ℓ's over the scale.
                let mut g = [0.0; MAX_CROSSED];
                for a in 0..m {
                    let r = sub(distal, joints[a]);
                    dd[a] = [-dp * r[1], dp * r[0]];
                    g[a] = dot(d, dd[a]) / len;
                    out.gradient[a] = g[a] / self.scale;
                }
                for a in 0..m {
                    for b in 0..=a {
                        let r = sub(distal, joints[a.max(b)]);
                        let d2 = [-dp * r[0], -dp * r[1]];
                        let h = ((dot(dd[a], dd[b]) + dot(d, d2)) - g[a] * g[b]) / len;
                        out.hessian[a][b] = h / self.scale;
                        out.hessian[b][a] = h / self.scale;
                    }
                }
            }
        }
        out
    }

    /// The own coordinate `x` alone at `theta`.
    pub fn coordinate(&self, model: &LimbModel, theta: &[f64]) -> f64 {
        let mut grad = [0.0; MAX_CROSSED];
        self.coordinate_of(model, theta, &mut grad)
    }

    /// `x` and `∂x/∂θ` over the crossed joints (into `grad`) in any number
    /// type: one posture in `f64`, eight in lanes. Allocates nothing.
    #[inline]
    pub(crate) fn coordinate_of<T: Real>(
        &self,
        model: &LimbModel,
        theta: &[T],
        grad: &mut [T; MAX_CROSSED],
    ) -> T {
        match &self.geometry {
            Geometry::Linear {
                offset,
                coefficients,
            } => {
                let mut x = T::splat(*offset);
                for (a, &(j, c)) in coefficients.iter().enumerate() {
                    x += theta[j] * c;
                    grad[a] = T::splat(c);
                }
                x
            }
            Geometry::Points { origin, insertion } => {
                let (po, pi, joints) = self.place_of(model, origin, insertion, theta);
                let (distal, dp) = if insertion.body.depth() > origin.body.depth() {
                    (pi, 1.0)
                } else {
                    (po, -1.0)
                };
                let d = [pi[0] - po[0], pi[1] - po[1]];
                let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
                let per = T::splat(1.0) / (len * self.scale);
                for a in 0..self.crossed.len() {
                    let r = [distal[0] - joints[a][0], distal[1] - joints[a][1]];
                    // d · dp perp(r) / (ℓ s)
                    grad[a] = (d[1] * r[0] - d[0] * r[1]) * dp * per;
                }
                len * (1.0 / self.scale)
            }
        }
    }

    /// The world positions of the origin, the insertion and each crossed
    /// joint at `theta`, walked from the base pivot (docs/model.md §4:
    /// `ψ_i = ψ_{i−1} + θ_i − π`, link 1's proximal tip `−(c₁ + b)` along
    /// it, each later tip the previous link's distal tip).
    #[inline]
    #[allow(clippy::type_complexity)]
    fn place_of<T: Real>(
        &self,
        model: &LimbModel,
        origin: &Attachment,
        insertion: &Attachment,
        theta: &[T],
    ) -> ([T; 2], [T; 2], [[T; 2]; MAX_CROSSED]) {
        let zero = T::splat(0.0);
        let at = |tip: [T; 2], e: [T; 2], p: [f64; 2]| -> [T; 2] {
            // tip + p₀ e + p₁ e⊥, e⊥ = (−e₁, e₀)
            [
                tip[0] + e[0] * p[0] - e[1] * p[1],
                tip[1] + e[1] * p[0] + e[0] * p[1],
            ]
        };
        let ground = |p: [f64; 2]| [T::splat(p[1]), T::splat(-p[0])];
        let mut po = [zero; 2];
        let mut pi = [zero; 2];
        if origin.body == Body::Ground {
            po = ground(origin.point);
        }
        if insertion.body == Body::Ground {
            pi = ground(insertion.point);
        }
        let mut joints = [[zero; 2]; MAX_CROSSED];
        let lo = self.crossed[0];
        let depth = origin.body.depth().max(insertion.body.depth());
        let links = model.links();
        let mut psi = T::splat(BASE_ORIENTATION);
        let mut q = [zero; 2];
        for (k, link) in links.iter().enumerate().take(depth) {
            psi = (psi + theta[k]) - PI;
            let (sn, cs) = psi.sin_cos();
            let e = [cs, sn];
            let tip = if k == 0 {
                let back = -(link.com + model.base_offset());
                [cs * back, sn * back]
            } else {
                q
            };
            if k >= lo && k - lo < self.crossed.len() {
                joints[k - lo] = q;
            }
            if origin.body == Body::Link(k) {
                po = at(tip, e, origin.point);
            }
            if insertion.body == Body::Link(k) {
                pi = at(tip, e, insertion.point);
            }
            q = [tip[0] + cs * link.length, tip[1] + sn * link.length];
        }
        (po, pi, joints)
    }
}
