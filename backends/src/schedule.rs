//! Activation schedules: piecewise-constant or piecewise-linear activations
//! per muscle over time, optionally periodic.

use crate::BackendError;

/// A limb of antagonist pairs' activations (one per muscle, joint by
/// joint, flexor then extensor) as its records and the paper's figures
/// give them: `[aA, aB]` per joint.
pub fn in_pairs(act: &[f64]) -> Vec<[f64; 2]> {
    act.chunks(2)
        .map(|c| [c[0], c.get(1).copied().unwrap_or(0.0)])
        .collect()
}

/// How activation goes from one keyframe to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Constant until the next keyframe (a switch there).
    #[default]
    Hold,
    /// A linear ramp to the next keyframe's values.
    Linear,
}

/// Activations of every muscle from time `t` on, in the model's muscle
/// order ([`crate::LimbModel::muscles`]: for a limb of antagonist pairs,
/// joint by joint, flexor A then extensor B).
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframe {
    /// Time (s), `≥ 0`; the first keyframe is at 0.
    pub t: f64,
    /// One activation per muscle, each in `[0, 1]`.
    pub activation: Vec<f64>,
    /// How activation goes from here to the next keyframe.
    pub interpolation: Interpolation,
}

/// A schedule of keyframes. Between keyframes activation is held or ramped;
/// after the last keyframe it is held, unless the schedule is periodic with
/// period `P` (all keyframes in `[0, P)`), in which case the last keyframe
/// leads back to the first at `P` and the pattern repeats.
///
/// Every keyframe time is a breakpoint: integrators restart there and never
/// step across a switch.
#[derive(Debug, Clone, PartialEq)]
pub struct ActivationSchedule {
    keyframes: Vec<Keyframe>,
    period: Option<f64>,
}

/// One smooth piece of a schedule: `a(t) = a0 + slope · (t − t0)` on `[t0, t1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start (s).
    pub t0: f64,
    /// End (s); `f64::INFINITY` for the hold after a non-periodic schedule.
    pub t1: f64,
    /// Each muscle's activation at `t0`.
    pub a0: Vec<f64>,
    /// Each muscle's `da/dt` (1/s).
    pub slope: Vec<f64>,
}

impl Segment {
    /// Activations at `t` (within the segment).
    pub fn at(&self, t: f64, out: &mut [f64]) {
        let dt = t - self.t0;
        for ((o, a), s) in out.iter_mut().zip(&self.a0).zip(&self.slope) {
            *o = (a + s * dt).clamp(0.0, 1.0);
        }
    }
}

impl ActivationSchedule {
    /// Constant activations, one per muscle.
    pub fn constant(activation: Vec<f64>) -> Result<Self, BackendError> {
        Self::new(
            vec![Keyframe {
                t: 0.0,
                activation,
                interpolation: Interpolation::Hold,
            }],
            None,
        )
    }

    /// A validated schedule: keyframes start at 0, times strictly increase,
    /// every activation in `[0, 1]`, all keyframes the same muscle count, and a
    /// period (if any) later than the last keyframe.
    pub fn new(keyframes: Vec<Keyframe>, period: Option<f64>) -> Result<Self, BackendError> {
        let bad = |field: String, value: f64, allowed: &'static str| {
            Err(BackendError::InvalidParameter {
                field,
                value,
                allowed,
            })
        };
        let Some(first) = keyframes.first() else {
            return Err(BackendError::Invalid {
                what: "an activation schedule",
                rule: "it needs at least one keyframe",
            });
        };
        if first.t != 0.0 {
            return bad("keyframes[0].t".into(), first.t, "= 0");
        }
        let n = first.activation.len();
        for (k, kf) in keyframes.iter().enumerate() {
            if kf.activation.len() != n {
                return Err(BackendError::SizeMismatch {
                    what: format!("keyframes[{k}].activation"),
                    got: kf.activation.len(),
                    expected: n,
                    rule: "as many muscles as keyframes[0]",
                });
            }
            if k > 0 && !(kf.t > keyframes[k - 1].t && kf.t.is_finite()) {
                return bad(
                    format!("keyframes[{k}].t"),
                    kf.t,
                    "finite and > the previous keyframe's t",
                );
            }
            for (m, &a) in kf.activation.iter().enumerate() {
                if trilimb_muscles::check_activation(a).is_err() {
                    return bad(format!("keyframes[{k}].activation[{m}]"), a, "in [0, 1]");
                }
            }
        }
        if let Some(p) = period {
            let last = keyframes.last().map_or(0.0, |k| k.t);
            if !(p.is_finite() && p > last) {
                return bad("period".into(), p, "finite and > the last keyframe's t");
            }
        }
        Ok(Self { keyframes, period })
    }

    /// Number of muscles the schedule drives.
    pub fn n_muscles(&self) -> usize {
        self.keyframes[0].activation.len()
    }

    /// The keyframes.
    pub fn keyframes(&self) -> &[Keyframe] {
        &self.keyframes
    }

    /// The period, if periodic.
    pub fn period(&self) -> Option<f64> {
        self.period
    }

    /// Whether the activations never change (every keyframe holds the
    /// first one's values).
    pub fn is_constant(&self) -> bool {
        let first = &self.keyframes[0].activation;
        self.keyframes.iter().all(|k| &k.activation == first)
    }

    /// Whether every activation is zero at all times (a passive limb).
    pub fn is_passive(&self) -> bool {
        self.keyframes
            .iter()
            .all(|k| k.activation.iter().all(|&a| a == 0.0))
    }

    /// Activations at time `t ≥ 0`.
    pub fn at(&self, t: f64) -> Vec<f64> {
        let seg = self
            .segments()
            .find(|s| t < s.t1)
            .expect("a schedule's last segment is unbounded or periodic");
        let mut out = vec![0.0; self.n_muscles()];
        seg.at(t, &mut out);
        out
    }

    /// The smooth pieces in time order, without end (the last one of a
    /// non-periodic schedule has `t1 = ∞`).
    pub fn segments(&self) -> Segments<'_> {
        Segments {
            schedule: self,
            cycle: 0,
            index: 0,
            done: false,
        }
    }
}

/// Iterator over a schedule's [`Segment`]s (see [`ActivationSchedule::segments`]).
#[derive(Debug, Clone)]
pub struct Segments<'s> {
    schedule: &'s ActivationSchedule,
    cycle: u64,
    index: usize,
    done: bool,
}

impl Iterator for Segments<'_> {
    type Item = Segment;

    fn next(&mut self) -> Option<Segment> {
        if self.done {
            return None;
        }
        let kfs = &self.schedule.keyframes;
        let this = &kfs[self.index];
        let offset = self.schedule.period.map_or(0.0, |p| p * self.cycle as f64);
        let t0 = offset + this.t;
        // The keyframe this piece leads to, and when.
        let next = if self.index + 1 < kfs.len() {
            Some((&kfs[self.index + 1], offset + kfs[self.index + 1].t))
        } else {
            self.schedule.period.map(|p| (&kfs[0], offset + p))
        };
        let seg = match next {
            None => {
                self.done = true;
                Segment {
                    t0,
                    t1: f64::INFINITY,
                    a0: this.activation.clone(),
                    slope: vec![0.0; this.activation.len()],
                }
            }
            Some((to, t1)) => {
                let slope = match this.interpolation {
                    Interpolation::Hold => vec![0.0; this.activation.len()],
                    Interpolation::Linear => this
                        .activation
                        .iter()
                        .zip(&to.activation)
                        .map(|(a, b)| (b - a) / (t1 - t0))
                        .collect(),
                };
                Segment {
                    t0,
                    t1,
                    a0: this.activation.clone(),
                    slope,
                }
            }
        };
        self.index += 1;
        if self.index == kfs.len() {
            self.index = 0;
            self.cycle += 1;
        }
        Some(seg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kf(t: f64, a: f64, b: f64, i: Interpolation) -> Keyframe {
        Keyframe {
            t,
            activation: vec![a, b],
            interpolation: i,
        }
    }

    #[test]
    fn constant_schedule_is_one_unbounded_segment() {
        let s = ActivationSchedule::constant(vec![0.3, 0.1]).unwrap();
        let segs: Vec<_> = s.segments().collect();
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].t1, f64::INFINITY);
        assert_eq!(s.at(123.0), vec![0.3, 0.1]);
    }

    #[test]
    fn periodic_swap_repeats_with_exact_breakpoints() {
        let s = ActivationSchedule::new(
            vec![
                kf(0.0, 0.3, 0.1, Interpolation::Hold),
                kf(2.0, 0.1, 0.3, Interpolation::Hold),
            ],
            Some(4.0),
        )
        .unwrap();
        let t: Vec<_> = s.segments().take(6).map(|g| (g.t0, g.t1)).collect();
        assert_eq!(
            t,
            vec![
                (0.0, 2.0),
                (2.0, 4.0),
                (4.0, 6.0),
                (6.0, 8.0),
                (8.0, 10.0),
                (10.0, 12.0)
            ]
        );
        assert_eq!(s.at(5.0), vec![0.3, 0.1]);
        assert_eq!(s.at(7.0), vec![0.1, 0.3]);
        // 24 h of 2 s switches stays exact.
        let last = s.segments().nth(43_199).unwrap();
        assert_eq!((last.t0, last.t1), (86_398.0, 86_400.0));
    }

    #[test]
    fn linear_ramp_interpolates_and_then_holds() {
        let s = ActivationSchedule::new(
            vec![
                kf(0.0, 0.0, 1.0, Interpolation::Linear),
                kf(2.0, 1.0, 0.0, Interpolation::Hold),
            ],
            None,
        )
        .unwrap();
        let a = s.at(0.5);
        assert!((a[0] - 0.25).abs() < 1e-15 && (a[1] - 0.75).abs() < 1e-15);
        assert_eq!(s.at(10.0), vec![1.0, 0.0]);
    }

    #[test]
    fn invalid_schedules_name_the_field() {
        let e = ActivationSchedule::constant(vec![1.5, 0.0]).unwrap_err();
        assert!(e.to_string().contains("keyframes[0].activation[0]"), "{e}");
        let e = ActivationSchedule::new(
            vec![
                kf(0.0, 0.0, 0.0, Interpolation::Hold),
                kf(0.0, 0.0, 0.0, Interpolation::Hold),
            ],
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("keyframes[1].t"), "{e}");
        let e = ActivationSchedule::new(vec![kf(0.0, 0.0, f64::NAN, Interpolation::Hold)], None)
            .unwrap_err();
        assert!(e.to_string().contains("activation[1]"), "{e}");
    }
}
